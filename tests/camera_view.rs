//! The camera view (`ViewKind::Camera`): an image rendered into another camera model. (1) A
//! camera rendered as itself is the identity pixel grid (f64 reference to 1e-9 px, native and
//! GPU to 1e-3 px); (2) a synthetic scene seen through camera A, converted to camera B, matches
//! the scene rendered through B directly; (3) every model as the target, with OCamCalib, kb4
//! and double-sphere sources, on every engine against the f64 reference. GPU tests:
//! `OMNIWARP_REQUIRE_GPU=1` makes a missing adapter a failure.

mod common;

use glam::DVec2;
use omniwarp::camera::{DoubleSphere, Eucm, Fov, Kb4, Mei, Radtan, Ucm};
use omniwarp::image::NO_SOURCE;
use omniwarp::{Border, Camera, Engine, Interp, LensParams, Projection, SampleOptions, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// A camera rendered as itself by the f64 reference: cam2world then the exact world2cam, a
/// round trip whose error is the models' f64 solvers' (Newton to convergence), far below this.
const IDENTITY_F64_TOL_PX: f64 = 1e-9;

/// The engines' contract for every view: the f32 (GPU) or fast (native) LUT within 1e-3 px of
/// the f64 reference.
const LUT_TOL_PX: f64 = 1e-3;

/// A pixel is next to a model's edge when moving it by this much (px) changes whether the f64
/// target has a ray, or moving its ray by `EDGE_TOL_RAD` changes whether the source sees it:
/// only there may an engine and the reference disagree on whether it has a source.
const EDGE_TOL_PX: f64 = 1e-3;
/// See [`EDGE_TOL_PX`].
const EDGE_TOL_RAD: f64 = 1e-5;

/// Where the target's unprojection is ill-conditioned (radtan next to the fold of its
/// distortion, where d r_d / d r goes to 0), an f32 ray is as uncertain as moving its pixel by
/// this much (px), as in tests/gpu_models.rs: a pixel beyond [`LUT_TOL_PX`] is allowed only
/// within `LUT_TOL_PX` plus what such a move does to the f64 source.
const COND_TOL_PX: f64 = 1e-4;

fn engines() -> Vec<(&'static str, Engine)> {
    let mut out = vec![("native", Engine::Native)];
    if let Some(g) = common::gpu_engine() {
        out.push(("gpu", g));
    }
    out
}

/// A target of every model (OpenCV conventions, odd sizes; OCamCalib: the bundled 185° lens
/// resampled to 401 x 301).
fn targets() -> Result<Vec<(&'static str, Camera)>, omniwarp::Error> {
    let ocam = omniwarp::assets::sample_camera();
    let s = 401.0 / f64::from(ocam.width());
    let ocam = ocam.scaled(s, 401, (f64::from(ocam.height()) * s).round() as u32)?;
    let lenses = [
        (
            "kb4",
            LensParams::Kb4(Kb4 {
                width: 321,
                height: 241,
                fx: 95.0,
                fy: 94.0,
                cx: 160.3,
                cy: 120.6,
                k: [-0.02, 0.004, -0.001, 0.0001],
            }),
        ),
        (
            "radtan",
            LensParams::Radtan(Radtan {
                width: 323,
                height: 239,
                fx: 180.0,
                fy: 178.0,
                cx: 161.6,
                cy: 118.9,
                skew: 0.4,
                dist: vec![-0.25, 0.07, 0.001, -0.0015, -0.01],
            }),
        ),
        (
            "mei",
            LensParams::Mei(Mei {
                width: 325,
                height: 243,
                fx: 150.0,
                fy: 151.0,
                cx: 162.2,
                cy: 121.1,
                skew: 0.2,
                xi: 1.2,
                dist: [-0.05, 0.01, 0.0005, -0.0003],
            }),
        ),
        (
            "ucm",
            LensParams::Ucm(Ucm {
                width: 319,
                height: 241,
                fx: 95.0,
                fy: 94.5,
                cx: 159.4,
                cy: 121.3,
                alpha: 0.6,
            }),
        ),
        (
            "eucm",
            LensParams::Eucm(Eucm {
                width: 319,
                height: 243,
                fx: 95.0,
                fy: 94.0,
                cx: 158.4,
                cy: 121.3,
                alpha: 0.6,
                beta: 1.2,
            }),
        ),
        (
            "ds",
            LensParams::Ds(DoubleSphere {
                width: 323,
                height: 241,
                fx: 85.0,
                fy: 85.5,
                cx: 161.9,
                cy: 119.6,
                xi: -0.15,
                alpha: 0.58,
            }),
        ),
        (
            "fov",
            LensParams::Fov(Fov {
                width: 317,
                height: 243,
                fx: 110.0,
                fy: 109.0,
                cx: 158.2,
                cy: 121.5,
                w: 0.9,
            }),
        ),
    ];
    let mut out = vec![("ocamcalib", ocam)];
    for (name, p) in lenses {
        out.push((name, Camera::new(p)?));
    }
    Ok(out)
}

/// Whether (row, col) is next to the edge of `target`'s unprojection.
fn near_pixel_edge(target: &Camera, row: f64, col: f64) -> bool {
    let here = target.cam2world(row, col).is_some();
    (0..8).any(|k| {
        let phi = f64::from(k) * std::f64::consts::PI / 4.0;
        let (r, c) = (row + EDGE_TOL_PX * phi.sin(), col + EDGE_TOL_PX * phi.cos());
        target.cam2world(r, c).is_some() != here
    })
}

/// Whether moving `view`'s ray of (row, col) by `EDGE_TOL_RAD` changes whether `source` sees it.
fn near_ray_edge(source: &Camera, view: &View, row: f64, col: f64) -> bool {
    let Some(ray) = view.ray(row, col) else {
        return false;
    };
    let ray = ray.normalize();
    let a = ray.any_orthonormal_vector();
    let b = ray.cross(a);
    let seen = |r| source.world2cam(r, Projection::Exact).is_some();
    let here = seen(ray);
    (0..16).any(|k| {
        let phi = f64::from(k) * std::f64::consts::PI / 8.0;
        seen(ray + (a * phi.cos() + b * phi.sin()) * EDGE_TOL_RAD.tan()) != here
    })
}

/// How far the f64 source of (row, col) moves when the pixel moves by [`COND_TOL_PX`].
fn conditioning(
    proj: &omniwarp::camera::Projector<'_>,
    view: &View,
    p: Projection,
    row: f64,
    col: f64,
) -> f64 {
    let Some(here) = view.source(proj, p, row, col) else {
        return 0.0;
    };
    (0..8)
        .filter_map(|k| {
            let phi = f64::from(k) * std::f64::consts::PI / 4.0;
            let (r, c) = (row + COND_TOL_PX * phi.sin(), col + COND_TOL_PX * phi.cos());
            view.source(proj, p, r, c).map(|q| q.distance(here))
        })
        .fold(0.0, f64::max)
}

/// The worst |engine - f64| over the pixels with a source inside `source`'s image, and how
/// many were compared; a pixel with a source on one side only must be next to an edge, one
/// beyond [`LUT_TOL_PX`] where the mapping is ill-conditioned ([`COND_TOL_PX`]).
fn compare(
    label: &str,
    engine: &Engine,
    source: &Camera,
    view: &View,
    projection: Projection,
) -> Result<(f64, u64), Box<dyn std::error::Error>> {
    let target = view.target_camera().ok_or("a camera view")?;
    let got = engine.lut(source, view, projection)?;
    let want = omniwarp::reference::lut_f64(source, view, projection)?;
    let (w, h) = (f64::from(source.width()), f64::from(source.height()));
    let (mut worst, mut at, mut compared, mut edge) = (0.0f64, (0, 0), 0u64, 0u64);
    let (mut ill, mut worst_ill) = (0u64, 0.0f64);
    let proj = source.projector();
    for y in 0..view.height {
        for x in 0..view.width {
            let g = got.at(x, y);
            let (row, col) = (f64::from(y), f64::from(x));
            match (want[(y * view.width + x) as usize], g[0] != NO_SOURCE) {
                (Some(c), true) => {
                    if c.x < -1.0 || c.y < -1.0 || c.x > w || c.y > h {
                        continue; // samples the border either way
                    }
                    compared += 1;
                    let err = DVec2::new(g[0].into(), g[1].into()).distance(c);
                    if err > LUT_TOL_PX {
                        let cond = conditioning(&proj, view, projection, row, col);
                        assert!(
                            err <= LUT_TOL_PX + cond,
                            "{label}: pixel (x {x}, y {y}): engine {g:?} vs f64 {c:?}: {err:e} \
                             px (conditioning {cond:e} px)"
                        );
                        ill += 1;
                        worst_ill = worst_ill.max(err);
                    } else if err > worst {
                        (worst, at) = (err, (x, y));
                    }
                }
                (None, false) => {}
                (c, _) => {
                    assert!(
                        near_pixel_edge(target, row, col) || near_ray_edge(source, view, row, col),
                        "{label}: pixel (x {x}, y {y}) has a source on one side only: engine \
                         {g:?}, f64 {c:?}"
                    );
                    edge += 1;
                }
            }
        }
    }
    println!(
        "{label}: worst |engine - f64| {worst:.3e} px at (x {}, y {}), {compared} pixels \
         compared, {edge} validity mismatches next to an edge; {ill} ill-conditioned pixels \
         beyond {LUT_TOL_PX:e} px (worst {worst_ill:.3e} px)",
        at.0, at.1
    );
    Ok((worst, compared))
}

/// (1) Every model rendered as itself, no rotation: the identity grid.
#[test]
fn a_camera_rendered_as_itself_is_the_identity() -> TestResult {
    let mut sources = targets()?;
    sources.push((
        "wide 224° ocamcalib",
        Camera::from(common::wide_lens()).scaled(0.25, 350, 350)?,
    ));
    for (name, cam) in sources {
        let view = View::camera(cam.clone())?;
        assert_eq!((view.width, view.height), (cam.width(), cam.height()));
        let map = omniwarp::reference::lut_f64(&cam, &view, Projection::Exact)?;
        let (mut worst, mut n, mut none) = (0.0f64, 0u64, 0u64);
        for y in 0..view.height {
            for x in 0..view.width {
                let (row, col) = (f64::from(y), f64::from(x));
                match map[(y * view.width + x) as usize] {
                    Some(p) => {
                        worst = worst.max(p.distance(DVec2::new(col, row)));
                        n += 1;
                    }
                    // Only a pixel without a ray has no source.
                    None => {
                        assert!(
                            cam.cam2world(row, col).is_none(),
                            "{name}: pixel (x {x}, y {y}) has a ray but no source"
                        );
                        none += 1;
                    }
                }
            }
        }
        println!(
            "{name}: f64 identity worst {worst:.3e} px over {n} pixels ({none} without a ray)"
        );
        assert!(n > 10_000, "{name}: only {n} pixels");
        assert!(
            worst < IDENTITY_F64_TOL_PX,
            "{name}: identity off by {worst:e} px"
        );
        for (ename, engine) in engines() {
            let lut = engine.lut(&cam, &view, Projection::Exact)?;
            let mut worst = 0.0f64;
            for y in 0..view.height {
                for x in 0..view.width {
                    let g = lut.at(x, y);
                    if g[0] != NO_SOURCE {
                        let d = DVec2::new(g[0].into(), g[1].into())
                            .distance(DVec2::new(f64::from(x), f64::from(y)));
                        worst = worst.max(d);
                    }
                }
            }
            println!("{name} on {ename}: identity worst {worst:.3e} px");
            assert!(worst < LUT_TOL_PX, "{name} on {ename}: {worst:e} px");
        }
    }
    Ok(())
}

/// (2) A synthetic scene through the bundled 185° OCamCalib lens, converted into a
/// double-sphere and a kb4 camera turned 20° left, against the scene rendered through them.
#[test]
fn a_converted_image_matches_the_scene_seen_by_the_target() -> TestResult {
    let src_cam = omniwarp::assets::sample_camera();
    let src = common::render(src_cam.width(), src_cam.height(), |r, c| {
        src_cam.cam2world(r, c)
    });
    let rotation = omniwarp::view::rotation_from_ypr(20f64.to_radians(), 0.0, 0.0);
    let opts = SampleOptions {
        interp: Interp::Bicubic,
        border: Border::Constant,
        ..Default::default()
    };
    for (name, target) in targets()? {
        if !matches!(name, "ds" | "kb4" | "eucm") {
            continue;
        }
        let view = View::camera(target.clone())?.rotated(rotation);
        let truth = common::render(target.width(), target.height(), |r, c| view.ray(r, c));
        let map = omniwarp::reference::lut_f64(&src_cam, &view, Projection::Exact)?;
        let (w, h) = (f64::from(src_cam.width()), f64::from(src_cam.height()));
        // Pixels whose source is well inside the image (bicubic reads 2 px around).
        let inside = |x: u32, y: u32| {
            map[(y * view.width + x) as usize]
                .is_some_and(|p| p.x > 2.0 && p.y > 2.0 && p.x < w - 3.0 && p.y < h - 3.0)
        };
        for (ename, engine) in engines() {
            let out = engine.undistort(&src_cam, &view, Projection::Exact, &src, &opts)?;
            let (mut sum, mut n) = (0.0, 0u64);
            for y in 0..view.height {
                for x in 0..view.width {
                    if inside(x, y) {
                        for ch in 0..3 {
                            sum += (out.get(x, y, ch) - truth.get(x, y, ch)).abs();
                        }
                        n += 1;
                    }
                }
            }
            let mean = sum / (3 * n.max(1)) as f64;
            let (psnr, _) = common::psnr(&out, &truth, inside);
            println!(
                "ocamcalib -> {name} on {ename}: mean |converted - truth| {mean:.3} levels, \
                 PSNR {psnr:.1} dB over {n} pixels"
            );
            assert!(n > 30_000, "{name}: only {n} pixels");
            // The source is 1600 px over 185°, the targets ~320 px: the error is the source's
            // point sampling and bicubic interpolation of its 8-bit pixels, about one level
            // (measured); a wrong axis, rotation or scale gives tens.
            assert!(
                mean < 2.0,
                "ocamcalib -> {name} on {ename}: mean error {mean} levels"
            );
        }
    }
    Ok(())
}

/// (3) Every model as the target, from OCamCalib (invpol and exact), kb4 and double-sphere
/// sources, rotated, on every engine against the f64 reference.
#[test]
fn every_target_model_on_every_engine_matches_f64() -> TestResult {
    let all = targets()?;
    let source = |n: &str| {
        all.iter()
            .find(|(name, _)| *name == n)
            .map(|(_, c)| c.clone())
            .ok_or("a source")
    };
    let sources = [
        (
            "ocamcalib 185°",
            omniwarp::assets::sample_camera(),
            Projection::Invpol,
        ),
        (
            "ocamcalib 185° exact",
            omniwarp::assets::sample_camera(),
            Projection::Exact,
        ),
        ("kb4", source("kb4")?, Projection::Exact),
        ("ds", source("ds")?, Projection::Exact),
    ];
    let rotation = SO3::from_euler_zyx(0.1, -0.2, 0.05);
    for (sname, src, projection) in &sources {
        for (tname, target) in &all {
            let view = View::camera(target.clone())?.rotated(rotation);
            for (ename, engine) in engines() {
                let label = format!("{sname} -> {tname} on {ename}");
                let (worst, compared) = compare(&label, &engine, src, &view, *projection)?;
                assert!(compared > 5_000, "{label}: only {compared} pixels compared");
                assert!(worst < LUT_TOL_PX, "{label}: worst {worst:e} px");
            }
        }
    }
    Ok(())
}

/// The spec: `view = camera` with a target; its size, resampling and the JSON description.
#[test]
fn the_spec_resolves_a_camera_view() -> TestResult {
    use omniwarp::view::{view_json, ViewName, ViewSpec};
    use std::sync::Arc;
    let model = omniwarp::assets::sample_camera();
    let (_, target) = targets()?.remove(6); // ds
    let spec = ViewSpec {
        view: ViewName::Camera,
        target: Some(Arc::new(target.clone())),
        yaw: 10.0,
        ..Default::default()
    };
    let views = spec.resolve(&model)?;
    let view = &views[0].view;
    assert_eq!(view.target_camera(), Some(&target));
    assert_eq!((view.width, view.height), (target.width(), target.height()));
    assert_eq!(view.name(), ViewName::Camera);
    let text = view_json(&views, Projection::Invpol)?;
    let v: serde_json::Value = serde_json::from_str(&text)?;
    assert_eq!(v["kind"], "camera");
    assert_eq!(v["model"], "ds");
    assert_eq!(v["params"]["xi"], -0.15);
    // --size resamples the target (aspect ratio kept).
    let big = ViewSpec {
        size: Some(omniwarp::image::Size {
            width: 646,
            height: 482,
        }),
        ..spec.clone()
    }
    .resolve(&model)?;
    let scaled = target.scaled(646.0 / 323.0, 646, 482)?;
    assert_eq!(big[0].view.target_camera(), Some(&scaled));
    let bad = ViewSpec {
        size: Some(omniwarp::image::Size {
            width: 646,
            height: 300,
        }),
        ..spec.clone()
    };
    match bad.resolve(&model) {
        Err(omniwarp::Error::Spec(m)) => assert!(m.contains("aspect ratio"), "{m}"),
        other => panic!("expected a spec error, got {other:?}"),
    }
    // From JSON and a query string: the path or the id, never the camera itself.
    let json: ViewSpec = serde_json::from_str(r#"{"view": "camera", "view_calib": "ds.yaml"}"#)?;
    assert_eq!(
        json.view_calib.as_deref(),
        Some(std::path::Path::new("ds.yaml"))
    );
    assert_eq!(
        serde_json::to_string(&json)?,
        r#"{"view":"camera","view_calib":"ds.yaml","method":"invpol"}"#
    );
    let query: ViewSpec = serde_urlencoded::from_str("view=camera&view_camera=ds1&yaw=5")?;
    assert_eq!(
        (query.view_camera.as_deref(), query.yaw),
        (Some("ds1"), 5.0)
    );
    assert!(serde_json::to_string(&spec)?.find("target").is_none());
    let none = ViewSpec {
        view: ViewName::Camera,
        ..Default::default()
    };
    match none.resolve(&model) {
        Err(omniwarp::Error::Spec(m)) => assert!(m.contains("--view-calib"), "{m}"),
        other => panic!("expected a spec error, got {other:?}"),
    }
    Ok(())
}
