//! Every WGSL kernel validated by naga and every uniform layout checked against naga's (no
//! GPU needed: a typo in a shader fails here first).

use std::mem::{offset_of, size_of};

use crate::gpu::shaders;
use crate::gpu::uniforms::{
    AreaParams, CameraParams, PointsParams, RigParams, SampleParams, UnprojectParams, ViewParams,
};

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn parse(k: &shaders::KernelSource) -> Result<naga::Module, String> {
    let src = k.source();
    naga::front::wgsl::parse_str(&src).map_err(|e| e.emit_to_string_with_path(&src, k.name))
}

#[test]
fn every_kernel_is_valid_wgsl() -> TestResult {
    assert!(!shaders::ALL.is_empty());
    for k in shaders::ALL {
        let module = parse(k)?;
        let src = k.source();
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .map_err(|e| e.emit_to_string_with_path(&src, k.name))?;
        assert!(
            module.entry_points.iter().any(|e| e.name == "main"),
            "{}: no `main` entry point",
            k.name
        );
    }
    Ok(())
}

/// Every `.wgsl` file under shaders/ is used by a kernel (nothing unvalidated lies around).
#[test]
fn every_wgsl_file_belongs_to_a_kernel() -> TestResult {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders");
    let all: String = shaders::ALL.iter().map(|k| k.source()).collect();
    let mut files = vec![];
    for sub in ["", "common", "models"] {
        for e in std::fs::read_dir(format!("{dir}/{sub}"))? {
            let p = e?.path();
            if p.extension().is_some_and(|x| x == "wgsl") {
                files.push(p);
            }
        }
    }
    assert!(files.len() >= 2);
    for p in files {
        let text = std::fs::read_to_string(&p)?;
        assert!(
            all.contains(&text),
            "{} is not part of any kernel",
            p.display()
        );
    }
    Ok(())
}

/// (member name, offset) of a WGSL struct, and its size, as naga lays it out.
fn naga_layout(module: &naga::Module, name: &str) -> Option<(Vec<(String, u32)>, u32)> {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).ok()?;
    module.types.iter().find_map(|(h, ty)| match &ty.inner {
        naga::TypeInner::Struct { members, span } if ty.name.as_deref() == Some(name) => {
            assert_eq!(*span, layouter[h].size);
            Some((
                members
                    .iter()
                    .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
                    .collect(),
                *span,
            ))
        }
        _ => None,
    })
}

macro_rules! rust_layout {
    ($t:ty { $($f:ident),* $(,)? }) => {
        (vec![$((stringify!($f).to_string(), offset_of!($t, $f) as u32)),*], size_of::<$t>() as u32)
    };
}

#[test]
fn uniform_structs_match_naga_layouts() -> TestResult {
    let unproject = parse(&shaders::UNPROJECT)?;
    let remap = parse(&shaders::REMAP)?;
    let lut = parse(&shaders::LUT)?;
    let points = parse(&shaders::WORLD2CAM_POINTS)?;
    let rig_map = parse(&shaders::RIG_MAP)?;
    let remap_area = parse(&shaders::REMAP_AREA)?;
    let checks = [
        (
            &remap_area,
            "AreaParams",
            rust_layout!(AreaParams {
                lut_row0,
                lut_height,
                max_footprint,
                blend
            }),
        ),
        (
            &unproject,
            "CameraParams",
            rust_layout!(CameraParams {
                centre,
                inv_det,
                c,
                d,
                e,
                n_ss,
                n_invpol,
                rho_scale,
                max_off_axis,
                invpol_scale,
                model,
                ss,
                invpol,
                lens
            }),
        ),
        (
            &unproject,
            "UnprojectParams",
            rust_layout!(UnprojectParams {
                rotation,
                width,
                rows,
                row0,
                _pad
            }),
        ),
        (
            &lut,
            "ViewParams",
            rust_layout!(ViewParams {
                rotation,
                kind,
                width,
                rows,
                row0,
                method,
                newton_steps,
                lon_j0,
                lat_j0,
                k,
                k2,
                lon_ref,
                lat_ref,
                target_cam
            }),
        ),
        (
            &rig_map,
            "RigParams",
            rust_layout!(RigParams {
                rotation,
                translation,
                kind,
                width,
                rows,
                row0,
                method,
                newton_steps,
                src_width,
                src_height,
                k,
                k2,
                blend
            }),
        ),
        (
            &points,
            "PointsParams",
            rust_layout!(PointsParams {
                count,
                method,
                newton_steps,
                _pad0
            }),
        ),
        (
            &remap,
            "SampleParams",
            rust_layout!(SampleParams {
                fill,
                src_width,
                src_height,
                src_row0,
                src_rows,
                src_stride,
                dst_width,
                dst_rows,
                dst_row0,
                dst_row_words,
                format,
                interp,
                border
            }),
        ),
    ];
    for (module, name, (rust_fields, rust_size)) in checks {
        let (wgsl_fields, wgsl_size) =
            naga_layout(module, name).ok_or(format!("no struct {name} in the WGSL"))?;
        assert_eq!(rust_size, wgsl_size, "{name}: Rust size vs WGSL size");
        // Rust may group padding in one array where WGSL names each word: compare the offsets
        // of the fields both have.
        for (field, offset) in &rust_fields {
            let wgsl = wgsl_fields
                .iter()
                .find(|(n, _)| n == field || (field == "_pad" && n.starts_with("_pad")))
                .ok_or(format!("{name}.{field} is missing in the WGSL"))?;
            assert_eq!(
                *offset, wgsl.1,
                "{name}.{field}: Rust offset vs WGSL offset"
            );
        }
        for (field, _) in &wgsl_fields {
            assert!(
                rust_fields
                    .iter()
                    .any(|(n, _)| n == field || (n == "_pad" && field.starts_with("_pad"))),
                "{name}.{field} is missing in the Rust struct"
            );
        }
    }
    Ok(())
}
