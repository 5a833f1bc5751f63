//! The per-engine conformance suite: every engine available (native always, the GPU when
//! there is an adapter; `OMNIWARP_REQUIRE_GPU=1` makes a missing one a failure) against the
//! f64 reference over whole images, with the documented tolerances:
//! - remap for every format x interpolation x border on a LUT mixing a smooth warp, outside
//!   points, exact integers and edges, far-away points, NO_SOURCE and NaN, with and without a
//!   destination; a 1024 x 768 image per format; tiny sources;
//! - the LUT of every view kind and both projections on the bundled calibration;
//! - the fused undistortion; the unprojection map; cam2world / world2cam and rig maps;
//! - bad input gives the same parameter errors on every engine (the reference included).
//!
//! Engine-specific checks follow: the native SIMD group paths, and on the GPU exact bytes on
//! the half-pixel grid and tiling under a small binding limit.

mod common;
#[path = "common/rig_scene.rs"]
mod rig_scene;

use glam::DVec2;
use omniwarp::image::{Border, ImageBuf, Interp, PixelFormat, RemapLut, SampleOptions, NO_SOURCE};
use omniwarp::Camera;
#[cfg(feature = "gpu")]
use omniwarp::GpuErrorKind;
use omniwarp::{Engine, Error, OcamModel, Pinhole, Projection, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

use common::sampling::*;

/// The GPU kernels' bound for f32 vs f64 LUTs over every pixel that has a source (the native
/// path keeps the same contract).
const LUT_TOL_PX: f64 = 1e-3;

/// Pixels whose ray is within this angle (rad) of the lens's field-of-view edge may be judged
/// visible by the GPU (f32) and not by the reference (f64), or the other way (tests/lut.rs).
const FOV_EDGE_TOL_RAD: f64 = 1e-5;

/// The engines under test besides the reference: native, and the GPU when there is one.
fn engines() -> Vec<(&'static str, Engine)> {
    let mut all = vec![("native", Engine::Native)];
    if let Some(gpu) = common::gpu_engine() {
        all.push(("gpu", gpu));
    }
    all
}

/// Every format x interp x border on a 203 x 157 source (rows not word-aligned) and a 201 x 149
/// output; Transparent runs over a random destination. Without a destination the other
/// borders give the same bytes.
#[test]
fn remap_matches_the_reference_for_every_format_interp_and_border() -> TestResult {
    let (sw, sh, w, h) = (203, 157, 201, 149);
    let lut = mixed_lut(w, h, sw, sh, 7);
    for (name, engine) in engines() {
        for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
            let src = random_image(sw, sh, format, 100 + k as u64);
            let dst = random_image(w, h, format, 200 + k as u64);
            let mut line = format!(
                "{name} {format:?}: worst |{name} - reference| (samples differing of {})",
                { w * h * format.channels() * BORDERS.len() as u32 }
            );
            for interp in INTERPS {
                let (mut worst, mut differ) = (0.0f64, 0);
                for border in BORDERS {
                    let o = opts(format, interp, border);
                    let what = format!("{name} {format:?} {interp:?} {border:?}");
                    let got = engine.remap(&src, &lut, &o, Some(&dst))?;
                    let cpu = Engine::Reference.remap(&src, &lut, &o, Some(&dst))?;
                    let ((d, ..), n) = compare(&what, &got, &cpu, &src)?;
                    worst = worst.max(d);
                    differ += n;
                    if border != Border::Transparent {
                        let none = engine.remap(&src, &lut, &o, None)?;
                        if none != got {
                            return Err(
                                format!("{what}: the destination changed the output").into()
                            );
                        }
                    }
                }
                line += &format!(" {interp:?} {worst:.3e} ({differ})");
            }
            println!("{line}");
        }
    }
    Ok(())
}

/// A 1024 x 768 image per format, one interp/border pair each plus Transparent without a
/// destination.
#[test]
fn remap_matches_the_reference_on_a_1024_x_768_image() -> TestResult {
    let (w, h) = (1024, 768);
    let lut = mixed_lut(w, h, w, h, 11);
    let cases = [
        (Interp::Bilinear, Border::Constant),
        (Interp::Bicubic, Border::Reflect),
        (Interp::Nearest, Border::Transparent),
    ];
    for (name, engine) in engines() {
        for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
            let src = random_image(w, h, format, 300 + k as u64);
            let (interp, border) = cases[k % cases.len()];
            let o = opts(format, interp, border);
            let got = engine.remap(&src, &lut, &o, None)?;
            let cpu = Engine::Reference.remap(&src, &lut, &o, None)?;
            let what = format!("{name} 1024x768 {format:?} {interp:?} {border:?}");
            let ((d, ..), differ) = compare(&what, &got, &cpu, &src)?;
            let samples = w * h * format.channels();
            println!("{what}: worst {d:.3e} ({differ} of {samples} samples differ)");
        }
    }
    Ok(())
}

/// One output pixel per case through a tiny source: the reference's doc example, a 1 x 1
/// source (every border degenerates).
#[test]
fn remap_edge_cases() -> TestResult {
    let src = ImageBuf::from_bytes(2, 1, PixelFormat::Gray8, vec![10, 20])?;
    let lut = RemapLut::new(1, 1, vec![[0.25, 0.0]])?;
    let one = ImageBuf::from_bytes(1, 1, PixelFormat::Rgba8, vec![1, 2, 3, 4])?;
    let tiny_lut = mixed_lut(40, 30, 1, 1, 3);
    for (name, engine) in engines() {
        let out = engine.remap(&src, &lut, &SampleOptions::default(), None)?;
        if out.data != vec![13] {
            return Err(format!(
                "{name}: 10 + 0.25 * 10 = 12.5 should round to 13, got {:?}",
                out.data
            )
            .into());
        }
        for interp in INTERPS {
            for border in BORDERS {
                let o = opts(PixelFormat::Rgba8, interp, border);
                let got = engine.remap(&one, &tiny_lut, &o, None)?;
                let cpu = Engine::Reference.remap(&one, &tiny_lut, &o, None)?;
                compare(
                    &format!("{name} 1x1 {interp:?} {border:?}"),
                    &got,
                    &cpu,
                    &one,
                )?;
            }
        }
    }
    Ok(())
}

/// Bad shapes and models are the same parameter errors on every engine: the engine checks
/// its inputs once, before it dispatches.
#[test]
fn bad_input_is_a_parameter_error_on_every_engine() -> TestResult {
    let src = ImageBuf::new(4, 3, PixelFormat::GrayF32)?;
    let lut = RemapLut::new(2, 2, vec![[0.0, 0.0]; 4])?;
    let opts = SampleOptions::default();
    let wrong_size = ImageBuf::new(3, 2, PixelFormat::GrayF32)?;
    let wrong_format = ImageBuf::new(2, 2, PixelFormat::Gray8)?;
    let mut short = src.clone();
    short.data.pop();
    let mut bad_lut = lut.clone();
    bad_lut.map.pop();
    let gray8 = ImageBuf::new(4, 3, PixelFormat::Gray8)?;
    let odd_fill = SampleOptions {
        fill: [128.5; 4],
        ..opts
    };
    // A model without ss cannot reach an engine: `OcamModel::new` refuses it, with the same
    // parameter error every engine used to give.
    let mut bad = omniwarp::assets::sample_model().into_coeffs();
    bad.ss.clear();
    match OcamModel::new(bad) {
        Err(Error::InvalidParameter { what: "ss", .. }) => {}
        other => return Err(format!("a model without ss: got {other:?}").into()),
    }
    let view = View::perspective_sf(4.0, 64, 48)?;
    let mut all = engines();
    all.push(("reference", Engine::Reference));
    for (name, engine) in all {
        let cases = [
            (
                "wrong destination size",
                engine.remap(&src, &lut, &opts, Some(&wrong_size)),
            ),
            (
                "wrong destination format",
                engine.remap(&src, &lut, &opts, Some(&wrong_format)),
            ),
            ("short source", engine.remap(&short, &lut, &opts, None)),
            ("short LUT", engine.remap(&src, &bad_lut, &opts, None)),
            (
                "a fill the format cannot hold",
                engine.remap(&gray8, &lut, &odd_fill, None),
            ),
            (
                "a short source (undistort)",
                engine.undistort(
                    &omniwarp::assets::sample_camera(),
                    &view,
                    Projection::Invpol,
                    &short,
                    &opts,
                ),
            ),
        ];
        for (what, r) in cases {
            match r {
                Err(Error::InvalidParameter { .. }) => {}
                other => {
                    return Err(format!(
                        "{name}: {what}: expected a parameter error, got {other:?}"
                    )
                    .into())
                }
            }
        }
        // A Transparent destination of the wrong shape (the GPU's old own check).
        let rgb = random_image(20, 10, PixelFormat::Rgb8, 1);
        let rgb_lut = mixed_lut(8, 6, 20, 10, 2);
        let o = opts_transparent();
        for dst in [
            ImageBuf::new(8, 7, PixelFormat::Rgb8)?,
            ImageBuf::new(8, 6, PixelFormat::Rgba8)?,
        ] {
            if engine.remap(&rgb, &rgb_lut, &o, Some(&dst)).is_ok() {
                return Err(format!("{name}: a wrong destination was accepted").into());
            }
        }
    }
    Ok(())
}

fn opts_transparent() -> SampleOptions {
    opts(PixelFormat::Rgb8, Interp::Bilinear, Border::Transparent)
}

/// Every view kind of the bundled 185° calibration.
fn views(m: &Camera) -> Result<Vec<(&'static str, View)>, Error> {
    let k = Pinhole::from_hfov(480, 360, 100f64.to_radians())?;
    Ok(vec![
        ("sf=4", View::perspective_sf(4.0, 480, 360)?),
        (
            "pinhole rotated",
            View::pinhole(k, 480, 360)?.rotated(SO3::from_euler_zyx(0.0, 1.05, 0.2)),
        ),
        (
            "cylindrical 200°",
            View::cylindrical(200f64.to_radians(), None, 640, 240)?
                .rotated(omniwarp::view::rotation_from_ypr(0.0, -0.3, 0.0)),
        ),
        ("full sphere", View::full_sphere(640, 320)?),
        (
            "panoramic",
            View::panoramic(50.0, m.height() as f64 / 2.0, 720, 180)?,
        ),
    ])
}

/// The LUT of every view kind and both projections within [`LUT_TOL_PX`] of the f64
/// reference over every pixel with a source, and with the same pixels without one.
#[test]
fn lut_matches_the_reference_for_every_view_kind() -> TestResult {
    let m = Camera::from(omniwarp::assets::sample_model());
    let inside = |p: DVec2| {
        p.x >= -1.0 && p.y >= -1.0 && p.x <= f64::from(m.width()) && p.y <= f64::from(m.height())
    };
    let max_off_axis = m.field_of_view().max_off_axis_deg.to_radians();
    let at_fov_edge = |view: &View, x: u32, y: u32| {
        view.ray(f64::from(y), f64::from(x)).is_some_and(|r| {
            let r = r.normalize();
            (r.x.hypot(r.y).atan2(-r.z) - max_off_axis).abs() < FOV_EDGE_TOL_RAD
        })
    };
    for (engine_name, engine) in engines() {
        // The native LUT is held to every pixel; the GPU to its own contract (tests/lut.rs).
        let gpu = engine_name == "gpu";
        for (name, view) in views(&m)? {
            for projection in [Projection::Invpol, Projection::Exact] {
                let got = engine.lut(&m, &view, projection)?;
                let cpu = omniwarp::reference::lut_f64(&m, &view, projection)?;
                let (mut worst, mut at, mut compared) = (0.0f64, (0, 0), 0u64);
                for y in 0..view.height {
                    for x in 0..view.width {
                        let g = got.at(x, y);
                        match cpu[(y * view.width + x) as usize] {
                            // The GPU's contract (tests/lut.rs): points that land inside the
                            // image (points far outside sample the border either way).
                            Some(c) if gpu && !inside(c) => {}
                            Some(c) if g[0] != NO_SOURCE => {
                                compared += 1;
                                let e = DVec2::new(g[0] as f64, g[1] as f64).distance(c);
                                if e > worst {
                                    (worst, at) = (e, (x, y));
                                }
                            }
                            None if g == [NO_SOURCE; 2] => {}
                            // f32 and f64 may judge a ray at the field-of-view edge differently.
                            _ if gpu && at_fov_edge(&view, x, y) => {}
                            c => {
                                return Err(format!(
                                    "{engine_name} {name} {projection:?}: pixel (x {x}, y {y}): \
                                     {g:?}, reference {c:?}"
                                )
                                .into())
                            }
                        }
                    }
                }
                println!(
                    "{engine_name} {name} {projection:?}: worst {worst:.3e} px at (x {}, y {}), \
                     {compared} pixels",
                    at.0, at.1
                );
                if worst > LUT_TOL_PX {
                    let (x, y) = at;
                    return Err(format!(
                        "{engine_name} {name} {projection:?}: pixel (x {x}, y {y}): {:?} vs \
                         reference {:?}: {worst:e} px > {LUT_TOL_PX:e}",
                        got.at(x, y),
                        cpu[(y * view.width + x) as usize]
                    )
                    .into());
                }
            }
        }
    }
    Ok(())
}

/// The fused undistortion: within the remap bounds of the twin's LUT + remap, and the same
/// bytes as the native LUT + remap.
/// Nearest neighbour: the f32 mapping (within [`LUT_TOL_PX`] of the f64 one) may pick the
/// other pixel where the f64 point lies that close to a pixel boundary (k + 0.5), or to the
/// image's first or last pixel centre (a Transparent border's inside test); nowhere else may
/// the outputs differ. Returns the number of such pixels.
fn nearest_flips(
    what: &str,
    nat: &ImageBuf,
    cpu: &ImageBuf,
    m: &Camera,
    view: &View,
    src: &ImageBuf,
) -> Result<usize, Box<dyn std::error::Error>> {
    let twin = Engine::Reference.lut(m, view, Projection::Invpol)?;
    let near = |c: f64, n: u32| {
        let f = (c - 0.5).rem_euclid(1.0);
        f.min(1.0 - f) < LUT_TOL_PX
            || c.abs() < LUT_TOL_PX
            || (c - f64::from(n - 1)).abs() < LUT_TOL_PX
    };
    let px = nat.format.pixel_bytes() as usize;
    let mut flips = 0;
    for (i, (a, b)) in nat
        .data
        .chunks_exact(px)
        .zip(cpu.data.chunks_exact(px))
        .enumerate()
    {
        if a == b {
            continue;
        }
        let [col, row] = twin.map[i];
        let (col, row) = (f64::from(col), f64::from(row));
        if !(near(col, src.width) || near(row, src.height)) {
            let (x, y) = (i as u32 % nat.width, i as u32 / nat.width);
            return Err(format!(
                "{what}: pixel (x {x}, y {y}) differs ({a:?} vs {b:?}) at source ({col}, {row}), \
                 not within {LUT_TOL_PX} px of a pixel boundary"
            )
            .into());
        }
        flips += 1;
    }
    Ok(flips)
}

/// The native fused undistortion: within the remap bounds of the reference's LUT + remap
/// (nearest: only boundary flips), and the same bytes as the native LUT + remap. (The GPU's
/// fused kernel has its own bounds: tests/undistort.rs.)
#[test]
fn native_undistort_matches_the_reference() -> TestResult {
    let m = Camera::from(omniwarp::assets::sample_model());
    let src = random_image(m.width(), m.height(), PixelFormat::Rgba8, 5);
    for (name, view) in views(&m)?.into_iter().take(3) {
        for (interp, border) in [
            (Interp::Bilinear, Border::Constant),
            (Interp::Bicubic, Border::Reflect),
            (Interp::Nearest, Border::Transparent),
        ] {
            let o = SampleOptions {
                fill: [37.0, 128.0, 255.0, 0.0],
                ..opts(src.format, interp, border)
            };
            let what = format!("undistort {name} {interp:?} {border:?}");
            let nat = Engine::Native.undistort(&m, &view, Projection::Invpol, &src, &o)?;
            let cpu = Engine::Reference.undistort(&m, &view, Projection::Invpol, &src, &o)?;
            if interp == Interp::Nearest {
                let flips = nearest_flips(&what, &nat, &cpu, &m, &view, &src)?;
                println!("{what}: {flips} pixels pick the neighbour across a boundary");
            } else {
                let ((d, ..), differ) = compare(&what, &nat, &cpu, &src)?;
                println!("{what}: worst |native - reference| {d} ({differ} samples differ)");
            }
            let lut = Engine::Native.lut(&m, &view, Projection::Invpol)?;
            if Engine::Native.remap(&src, &lut, &o, None)? != nat {
                return Err(format!("{what}: fused and LUT + remap differ").into());
            }
        }
    }
    Ok(())
}

/// The unprojection map: the reference's rays in f32 (native: rounding only; GPU: a few f32
/// ulps, see tests/gpu_kernels.rs).
#[test]
fn unprojection_matches_the_reference() -> TestResult {
    let m = Camera::from(omniwarp::assets::sample_model());
    let r = SO3::from_euler_zyx(0.1, 0.2, 0.3);
    let cpu = omniwarp::reference::unproject_map(&m, &r)?;
    for (name, engine) in engines() {
        // Native: f32 rounding of unit vectors, 3 components of at most 2^-25 each; GPU: the
        // f32 kernel's bound (tests/gpu_kernels.rs).
        let tol = if name == "native" {
            1e-7
        } else {
            4e-6 * 3f64.sqrt()
        };
        let got = engine.unproject(&m, &r)?;
        let worst = got
            .iter()
            .zip(&cpu)
            .map(|(a, b)| (a.as_dvec3() - *b).length())
            .fold(0.0, f64::max);
        if got.len() != cpu.len() || worst > tol {
            return Err(format!(
                "{name}: {} vs {} rays, worst {worst:e}",
                got.len(),
                cpu.len()
            )
            .into());
        }
    }
    Ok(())
}

/// The CPU engines' point ops and rig maps are the reference's f64 arithmetic: bit for bit.
/// (The GPU's f32 point kernels and rig map have their bounds in tests/undistort.rs and
/// tests/rig.rs.)
#[test]
fn native_points_and_rig_maps_equal_the_reference() -> TestResult {
    let m = Camera::from(omniwarp::assets::sample_model());
    let pixels: Vec<DVec2> = (0..200)
        .map(|i| DVec2::new(f64::from(i) * 7.3, f64::from(i) * 9.1 + 3.0))
        .collect();
    let rays = Engine::Reference.cam2world(&m, &pixels)?;
    if Engine::Native.cam2world(&m, &pixels)? != rays {
        return Err("cam2world: native differs from the reference".into());
    }
    let rays: Vec<glam::DVec3> = rays
        .into_iter()
        .map(|r| r.ok_or("no ray"))
        .collect::<Result<_, _>>()?;
    for projection in [Projection::Invpol, Projection::Exact] {
        let a = Engine::Native.world2cam(&m, &rays, projection)?;
        let b = Engine::Reference.world2cam(&m, &rays, projection)?;
        if a != b {
            return Err(format!("world2cam {projection:?}: native differs").into());
        }
    }
    let small = omniwarp::assets::sample_model().scaled(0.25, m.width() / 4, m.height() / 4)?;
    let cameras = rig_scene::rig_cameras(&small);
    let surface = omniwarp::OutputSurface::Birdseye(omniwarp::rig::Birdseye::with_resolution(
        0.0,
        [-6.0, 6.0],
        [-5.0, 5.0],
        10.0,
    )?);
    let blend = omniwarp::rig::BlendOptions::default();
    for cam in &cameras {
        for projection in [Projection::Invpol, Projection::Exact] {
            let a = Engine::Native.rig_map(cam, &surface, &blend, projection)?;
            let b = Engine::Reference.rig_map(cam, &surface, &blend, projection)?;
            if a != b {
                return Err(format!("rig map {} {projection:?}: native differs", cam.name).into());
            }
        }
    }
    Ok(())
}

/// 8-bit bilinear runs eight (AVX2) or four (SSE2) pixels at a time where all their
/// footprints lie inside, one by one elsewhere, 8-bit bicubic eight at a time (AVX2) or one by
/// one, and nearest (every format) eight at a time (AVX2) or one by one, copying texels where
/// they lie inside: all must give the same bytes (nearest: the twin's bytes). The LUT's rows
/// come in threes: row 3k holds points inside the image (the widest path), row 3k + 1 the same
/// points with every eighth one moved outside (so its groups of eight fail and the first four
/// of each take the four-pixel path), row 3k + 2 with every fourth one outside (the rest go
/// one by one). The width is a multiple of 8, so groups never straddle rows.
#[test]
fn native_group_paths_equal_the_per_pixel_path() -> TestResult {
    let (sw, sh, w, h) = (211u32, 97u32, 64u32, 81u32);
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64
    };
    let outside = |row: &[[f32; 2]], every: usize| -> Vec<[f32; 2]> {
        let moved = |(i, &p): (usize, &[f32; 2])| {
            if i % every == every - 1 {
                [-5.0, 3.0]
            } else {
                p
            }
        };
        row.iter().enumerate().map(moved).collect()
    };
    // Each row starts every 16 points with the `special` ones, the rest random inside.
    let mut lut = |special: &[[f32; 2]]| {
        let mut map = Vec::with_capacity((w * h) as usize);
        for _ in 0..h / 3 {
            let row: Vec<[f32; 2]> = (0..w as usize)
                .map(|i| match special.get(i % 16) {
                    Some(&p) => p,
                    None => [
                        (next() * f64::from(sw - 1)) as f32,
                        (next() * f64::from(sh - 1)) as f32,
                    ],
                })
                .collect();
            map.extend_from_slice(&row);
            map.extend(outside(&row, 8));
            map.extend(outside(&row, 4));
        }
        RemapLut::new(w, h, map)
    };
    // Anywhere inside bilinear's and bicubic's margins, exact integers included.
    let (fw, fh) = ((sw - 1) as f32, (sh - 1) as f32);
    let inside = [[0.0, 0.0], [fw - 1.0, fh - 1.0], [fw - 1e-3, fh - 1e-3]];
    // Nearest's group path takes the last column and row too, and ties round up.
    let below_half = f32::from_bits(0.5f32.to_bits() - 1);
    let nearest = [
        [0.0, 0.0],
        [fw, fh],
        [fw - 0.5, fh - 0.5],
        [10.5, 20.5],
        [below_half, fh - below_half],
        [fw - 1e-3, 0.5],
    ];
    let (lut, lut_nearest) = (lut(&inside)?, lut(&nearest)?);
    let cases = [
        (PixelFormat::Gray8, Interp::Bilinear),
        (PixelFormat::Rgba8, Interp::Bilinear),
        (PixelFormat::Rgb8, Interp::Bilinear),
        (PixelFormat::Gray8, Interp::Bicubic),
        (PixelFormat::Rgba8, Interp::Bicubic),
        (PixelFormat::Gray8, Interp::Nearest),
        (PixelFormat::Rgb8, Interp::Nearest),
        (PixelFormat::Rgba8, Interp::Nearest),
        (PixelFormat::Gray16, Interp::Nearest),
        (PixelFormat::Rgba16, Interp::Nearest),
        (PixelFormat::GrayF32, Interp::Nearest),
    ];
    for (format, interp) in cases {
        let src = random_image(sw, sh, format, 41);
        let px = format.pixel_bytes() as usize;
        let lut = if interp == Interp::Nearest {
            &lut_nearest
        } else {
            &lut
        };
        for border in BORDERS {
            let o = opts(format, interp, border);
            let out = Engine::Native.remap(&src, lut, &o, None)?;
            let cpu = Engine::Reference.remap(&src, lut, &o, None)?;
            compare(
                &format!("{format:?} {interp:?} {border:?}"),
                &out,
                &cpu,
                &src,
            )?;
            // Nearest copies texels: the twin's bytes exactly.
            if interp == Interp::Nearest && out.data != cpu.data {
                return Err(
                    format!("{format:?} nearest {border:?}: bytes differ from the twin").into(),
                );
            }
            let row_bytes = w as usize * px;
            for (k, rows) in out.data.chunks_exact(3 * row_bytes).enumerate() {
                let (wide, rest) = rows.split_at(row_bytes);
                for (r, every) in [(1, 8), (2, 4)] {
                    let other = &rest[(r - 1) * row_bytes..r * row_bytes];
                    let pixels = wide.chunks_exact(px).zip(other.chunks_exact(px));
                    for (i, (a, b)) in pixels.enumerate() {
                        if i % every != every - 1 && a != b {
                            return Err(format!(
                                "{format:?} {interp:?} {border:?}: col {i}: row {} gives {a:?}, row {} \
                                 (every {every}th point outside) {b:?}",
                                3 * k,
                                3 * k + r
                            )
                            .into());
                        }
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(feature = "gpu")]
/// On the half-pixel grid every weight is a short binary fraction (bilinear 1/2, 1/4; bicubic
/// 19/32, -3/32), so the f32 sums are exact wherever they need at most 24 bits: 8-bit formats
/// with every interpolation, 16-bit ones with nearest and bilinear. There the GPU must give the
/// twin's bytes exactly, .5 ties (rounded half up) included.
#[test]
fn gpu_half_pixel_grid_gives_identical_bytes() -> TestResult {
    let Some(gpu) = common::gpu_engine() else {
        return Ok(());
    };
    let (sw, sh) = (23, 17);
    let (w, h) = (2 * sw + 13, 2 * sh + 13);
    let map = (0..h)
        .flat_map(|y| (0..w).map(move |x| [x as f32 / 2.0 - 3.5, y as f32 / 2.0 - 3.0]))
        .collect();
    let lut = RemapLut::new(w, h, map)?;
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let interps: &[Interp] = match format.sample_bytes() {
            1 => &INTERPS,
            2 => &INTERPS[..2],
            _ => &[],
        };
        let src = random_image(sw, sh, format, 600 + k as u64);
        for &interp in interps {
            for border in BORDERS {
                let o = opts(format, interp, border);
                let out = gpu.remap(&src, &lut, &o, None)?;
                let cpu = omniwarp::Engine::Reference.remap(&src, &lut, &o, None)?;
                if out.data != cpu.data {
                    let what = format!("{format:?} {interp:?} {border:?}");
                    let msg = match compare(&what, &out, &cpu, &src) {
                        Ok(((d, x, y, c, g, e), _)) => format!(
                            "{what}: bytes differ; worst at (x {x}, y {y}) channel {c}: GPU {g} \
                             vs CPU {e} (difference {d})"
                        ),
                        Err(msg) => msg,
                    };
                    return Err(msg.into());
                }
            }
        }
    }
    Ok(())
}

#[cfg(feature = "gpu")]
/// A smooth LUT whose bands read only nearby source rows: cols outside on both sides, rows a
/// little outside at the top and bottom, NO_SOURCE and NaN sprinkled in.
fn local_lut(w: u32, h: u32, sw: u32, sh: u32) -> RemapLut {
    let mut rng = Rng(5);
    let mut map = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let u = f64::from(x) / f64::from(w - 1);
            let v = f64::from(y) / f64::from(h - 1);
            let warp = [
                -10.0 + u * (f64::from(sw) + 20.0),
                -3.0 + v * (f64::from(sh) + 6.0) + 1.5 * (7.0 * u).sin(),
            ];
            let p = match rng.below(50) {
                0 => [f64::from(NO_SOURCE); 2],
                1 => [f64::NAN, 0.0],
                2 => warp.map(f64::round),
                _ => warp,
            };
            map.push([p[0] as f32, p[1] as f32]);
        }
    }
    RemapLut::new(w, h, map).expect("valid LUT")
}

#[cfg(feature = "gpu")]
/// Binding limit of the tiling test: below the source, the output and the LUT of every format
/// (smallest: Gray8, 31.9 KB and 29.9 KB; the LUT is 240 KB), so each is split over tiles.
const SMALL_BINDING: u64 = 16 * 1024;

/// A GPU engine of its own with [`SMALL_BINDING`] as its binding limit.
#[cfg(feature = "gpu")]
fn small_gpu() -> Result<Engine, Error> {
    let small = omniwarp::gpu::GpuContext::new(&omniwarp::gpu::GpuOptions {
        max_binding_bytes: Some(SMALL_BINDING),
        ..Default::default()
    })?;
    assert_eq!(small.binding_limit(), SMALL_BINDING);
    Ok(Engine::from(small))
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_tiles_give_the_same_bytes_as_one_tile() -> TestResult {
    let Some(whole_engine) = common::gpu_engine() else {
        return Ok(());
    };
    let small = small_gpu()?;
    let (sw, sh, w, h) = (203, 157, 201, 149);
    let lut = local_lut(w, h, sw, sh);
    let lut_bytes = u64::from(w * h) * 8;
    for (k, format) in PixelFormat::ALL.into_iter().enumerate() {
        let src = random_image(sw, sh, format, 400 + k as u64);
        let dst = random_image(w, h, format, 500 + k as u64);
        let (src_bytes, dst_bytes) = (src.data.len() as u64, dst.data.len() as u64);
        assert!(src_bytes.min(dst_bytes).min(lut_bytes) > SMALL_BINDING);
        let mut counts = vec![];
        for interp in INTERPS {
            for border in BORDERS {
                let o = opts(format, interp, border);
                let what = format!("{format:?} {interp:?} {border:?}");
                let tiles = small
                    .remap_tile_count(&src, &lut, &o)?
                    .ok_or("no tile count")?;
                assert_eq!(
                    whole_engine.remap_tile_count(&src, &lut, &o)?,
                    Some(1),
                    "{what}"
                );
                assert!(
                    tiles as u64 >= lut_bytes / SMALL_BINDING,
                    "{what}: {tiles} tiles"
                );
                counts.push(tiles);
                let tiled = small.remap(&src, &lut, &o, Some(&dst))?;
                let whole = whole_engine.remap(&src, &lut, &o, Some(&dst))?;
                if let Some(i) = (0..whole.data.len()).find(|&i| tiled.data[i] != whole.data[i]) {
                    let px = i / format.pixel_bytes() as usize;
                    return Err(format!(
                        "{what}: tiled and untiled differ first at pixel (x {}, y {}), byte {i}",
                        px % w as usize,
                        px / w as usize
                    )
                    .into());
                }
            }
        }
        println!(
            "tiling {format:?}: source {src_bytes} B, output {dst_bytes} B, LUT {lut_bytes} B, \
             limit {SMALL_BINDING} B: {}..={} tiles, identical bytes",
            counts.iter().min().unwrap_or(&0),
            counts.iter().max().unwrap_or(&0)
        );
    }
    Ok(())
}

#[cfg(feature = "gpu")]
#[test]
fn gpu_a_source_window_over_the_limit_is_a_clear_error() -> TestResult {
    if common::gpu_engine().is_none() {
        return Ok(());
    }
    let small = small_gpu()?;
    let src = random_image(203, 157, PixelFormat::Rgba8, 1);
    // Every output row reads a column of the whole source: 157 rows x 812 B > 16 KiB.
    let map = (0..157 * 8).map(|i| [50.0, (i % 157) as f32]).collect();
    let lut = RemapLut::new(157, 8, map)?;
    match small.remap(&src, &lut, &SampleOptions::default(), None) {
        Err(Error::Gpu {
            kind: GpuErrorKind::BindingLimit,
            detail,
            ..
        }) => assert!(detail.contains("source window"), "{detail}"),
        other => panic!("expected Error::Gpu about the source window, got {other:?}"),
    }
    Ok(())
}
