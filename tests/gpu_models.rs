//! Every camera model other than OCamCalib on the GPU (shaders/models/*.wgsl) against the
//! library's f64 models, through the public API only: the LUT of full-sphere, equirect and
//! pinhole views (within 1e-3 px over every valid pixel inside the image, the same validity
//! except next to the model's edge), and cam2world over every pixel (the angle between the f32
//! and f64 rays). Synthetic lenses with strong distortion and odd sizes, beyond 180° where the
//! model reaches it. GPU tests: `OMNIWARP_REQUIRE_GPU=1` makes a missing adapter a failure.

use glam::{DVec2, DVec3};
use omniwarp::camera::{DoubleSphere, Eucm, Fov, Kb4, Mei, Radtan, Ucm};
use omniwarp::image::NO_SOURCE;
use omniwarp::{Camera, Engine, LensParams, Pinhole, Projection, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The contract: GPU (f32) vs f64 LUTs over every pixel with a source inside the image.
const LUT_TOL_PX: f64 = 1e-3;

/// A ray is next to the model's edge when moving it by this angle (rad) changes the f64
/// model's validity: only there may the GPU and f64 disagree on whether it is seen.
const EDGE_TOL_RAD: f64 = 1e-5;

/// A pixel is next to the model's edge when moving it by this much (px) changes whether the
/// f64 model has a ray.
const EDGE_TOL_PX: f64 = 1e-3;

/// cam2world: the GPU's f32 ray within this angle of the f64 ray (rad) ...
const RAY_TOL_RAD: f64 = 2e-6;

/// ... plus what moving the pixel by this much (px) does to the f64 ray, where the model is
/// ill-conditioned (kb4 next to a root of d', the sphere models next to their edge).
const RAY_TOL_PX: f64 = 1e-4;

/// The GPU engine; `None` (a skip, not a failure) without an adapter unless
/// `OMNIWARP_REQUIRE_GPU=1`, and always in a build without the `gpu` feature.
#[cfg(not(feature = "gpu"))]
fn gpu() -> Option<Engine> {
    None
}

/// The GPU engine; `None` (a skip, not a failure) without an adapter unless
/// `OMNIWARP_REQUIRE_GPU=1`, and always in a build without the `gpu` feature.
#[cfg(feature = "gpu")]
fn gpu() -> Option<Engine> {
    match Engine::gpu() {
        Ok(e) => Some(e),
        Err(e) => {
            if std::env::var("OMNIWARP_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("OMNIWARP_REQUIRE_GPU=1 but no GPU: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// The synthetic lenses (OpenCV conventions), all with odd or uneven sizes.
fn lenses() -> Vec<(&'static str, LensParams)> {
    let kb4 = |fx: f64, k: [f64; 4]| {
        LensParams::Kb4(Kb4 {
            width: 641,
            height: 481,
            fx,
            fy: fx * 0.985,
            cx: 320.3,
            cy: 240.7,
            k,
        })
    };
    let radtan = |dist: Vec<f64>| {
        LensParams::Radtan(Radtan {
            width: 643,
            height: 479,
            fx: 300.0,
            fy: 297.0,
            cx: 321.6,
            cy: 238.9,
            skew: 0.7,
            dist,
        })
    };
    let mei = |xi: f64, fx: f64, dist: [f64; 4]| {
        LensParams::Mei(Mei {
            width: 651,
            height: 487,
            fx,
            fy: fx * 1.01,
            cx: 324.2,
            cy: 242.1,
            skew: 0.4,
            xi,
            dist,
        })
    };
    let ucm = |alpha: f64| {
        LensParams::Ucm(Ucm {
            width: 639,
            height: 483,
            fx: 190.0,
            fy: 188.5,
            cx: 318.4,
            cy: 243.3,
            alpha,
        })
    };
    let ds = |xi: f64, alpha: f64| {
        LensParams::Ds(DoubleSphere {
            width: 645,
            height: 481,
            fx: 170.0,
            fy: 171.0,
            cx: 322.9,
            cy: 239.6,
            xi,
            alpha,
        })
    };
    vec![
        ("kb4 220°+", kb4(130.0, [-0.04, 0.012, -0.002, 0.0001])),
        ("kb4 d'=0 at 81°", kb4(170.0, [0.0, -0.05, 0.0, 0.0])),
        ("radtan 5", radtan(vec![-0.3, 0.09, 0.001, -0.0015, -0.01])),
        (
            "radtan 8",
            radtan(vec![0.5, -0.1, 0.002, 0.001, 0.01, 0.8, -0.05, 0.02]),
        ),
        (
            "radtan 14",
            radtan(vec![
                -0.28, 0.07, 0.001, -0.001, -0.008, 0.05, -0.01, 0.002, 0.002, -0.001, 0.0015,
                0.0005, 0.02, -0.015,
            ]),
        ),
        ("mei xi 1.6", mei(1.6, 250.0, [-0.1, 0.02, 0.0005, -0.0003])),
        (
            "mei xi 0.8",
            mei(0.8, 120.0, [-0.05, 0.004, 0.0003, 0.0002]),
        ),
        ("ucm 0.65", ucm(0.65)),
        ("ucm 0.4", ucm(0.4)),
        (
            "eucm 0.6 1.3",
            LensParams::Eucm(Eucm {
                width: 639,
                height: 483,
                fx: 190.0,
                fy: 188.5,
                cx: 318.4,
                cy: 243.3,
                alpha: 0.6,
                beta: 1.3,
            }),
        ),
        ("ds -0.2 0.6", ds(-0.2, 0.6)),
        ("ds 0.5 0.45", ds(0.5, 0.45)),
        (
            "fov 1.0",
            LensParams::Fov(Fov {
                width: 637,
                height: 489,
                fx: 80.0,
                fy: 79.0,
                cx: 318.2,
                cy: 244.5,
                w: 1.0,
            }),
        ),
    ]
}

/// The views: the full sphere (rays beyond 180° included), an equirect window and a rotated
/// pinhole.
fn views() -> Result<Vec<(&'static str, View)>, omniwarp::Error> {
    let k = Pinhole {
        fx: 260.0,
        fy: 255.0,
        cx: 399.5,
        cy: 300.5,
        skew: 0.3,
    };
    Ok(vec![
        ("full sphere 1023x511", View::full_sphere(1023, 511)?),
        (
            "equirect 200x140° 801x561",
            View::equirect(
                (-100f64.to_radians(), 100f64.to_radians()),
                (-60f64.to_radians(), 80f64.to_radians()),
                801,
                561,
            )?,
        ),
        (
            "pinhole tilted 40° 800x600",
            View::pinhole(k, 800, 600)?.rotated(SO3::from_euler_zyx(0.1, 0.7, -0.2)),
        ),
    ])
}

/// Whether moving `ray` by `EDGE_TOL_RAD` in some direction changes the f64 validity.
fn near_ray_edge(cam: &Camera, ray: DVec3) -> bool {
    let ray = ray.normalize();
    let a = ray.any_orthonormal_vector();
    let b = ray.cross(a);
    let seen = |r: DVec3| cam.world2cam(r, Projection::Exact).is_some();
    let here = seen(ray);
    (0..16).any(|k| {
        let phi = f64::from(k) * std::f64::consts::PI / 8.0;
        let off = (a * phi.cos() + b * phi.sin()) * EDGE_TOL_RAD.tan();
        seen(ray + off) != here
    })
}

#[test]
fn every_model_lut_matches_f64_on_every_view() -> TestResult {
    let Some(engine) = gpu() else {
        return Ok(());
    };
    for (name, params) in lenses() {
        let cam = Camera::new(params)?;
        let (w, h) = (f64::from(cam.width()), f64::from(cam.height()));
        for (vname, view) in views()? {
            let gpu = engine.lut(&cam, &view, Projection::Exact)?;
            let cpu = omniwarp::reference::lut_f64(&cam, &view, Projection::Exact)?;
            let (mut worst, mut at, mut compared, mut unseen, mut edge) =
                (0.0f64, (0, 0), 0u64, 0u64, 0u64);
            // Pixels beyond LUT_TOL_PX (none allowed) and their worst error.
            let (mut singular, mut worst_singular) = (0u64, 0.0f64);
            for y in 0..view.height {
                for x in 0..view.width {
                    let g = gpu.at(x, y);
                    match (cpu[(y * view.width + x) as usize], g[0] != NO_SOURCE) {
                        (Some(c), true) => {
                            if c.x < -1.0 || c.y < -1.0 || c.x > w || c.y > h {
                                continue; // samples the border either way
                            }
                            compared += 1;
                            let err = DVec2::new(g[0].into(), g[1].into()).distance(c);
                            if err > LUT_TOL_PX {
                                eprintln!(
                                    "{name} / {vname}: pixel (x {x}, y {y}): GPU {g:?} vs f64 \
                                     {c:?}: {err:e} px"
                                );
                                singular += 1;
                                worst_singular = worst_singular.max(err);
                            } else if err > worst {
                                (worst, at) = (err, (x, y));
                            }
                        }
                        (None, false) => unseen += 1,
                        (c, _) => {
                            let ray = view.ray(f64::from(y), f64::from(x)).ok_or("a ray view")?;
                            assert!(
                                near_ray_edge(&cam, ray),
                                "{name} / {vname}: pixel (x {x}, y {y}) seen on one side only: \
                                 GPU {g:?}, f64 {c:?}"
                            );
                            edge += 1;
                        }
                    }
                }
            }
            println!(
                "{name} / {vname}: worst |GPU - f64| {worst:.3e} px at (x {}, y {}), {compared} \
                 pixels compared, {unseen} unseen, {edge} validity mismatches within \
                 {EDGE_TOL_RAD:e} rad of the edge; {singular} pixels beyond {LUT_TOL_PX:e} px \
                 (worst {worst_singular:.3e} px)",
                at.0, at.1
            );
            assert!(
                compared > 10_000,
                "{name} / {vname}: only {compared} pixels compared"
            );
            assert!(
                singular == 0,
                "{name} / {vname}: {singular} pixels beyond {LUT_TOL_PX:e} px (worst \
                 {worst_singular:.3e} px)"
            );
        }
    }
    Ok(())
}

#[test]
fn every_model_cam2world_matches_f64_on_every_pixel() -> TestResult {
    let Some(engine) = gpu() else {
        return Ok(());
    };
    for (name, params) in lenses() {
        let cam = Camera::new(params)?;
        let mut px = vec![];
        for row in 0..cam.height() {
            for col in 0..cam.width() {
                px.push(DVec2::new(f64::from(row), f64::from(col)));
                px.push(DVec2::new(f64::from(row) + 0.25, f64::from(col) + 0.75));
            }
        }
        let gpu = engine.cam2world(&cam, &px)?;
        let cpu = Engine::Reference.cam2world(&cam, &px)?;
        let (mut worst, mut at, mut compared, mut none, mut edge) =
            (0.0f64, DVec2::ZERO, 0u64, 0u64, 0u64);
        // Pixels beyond RAY_TOL_RAD (where the f64 model is ill-conditioned) and their worst.
        let (mut steep, mut worst_steep) = (0u64, 0.0f64);
        for ((p, g), c) in px.iter().zip(&gpu).zip(&cpu) {
            match (g, c) {
                (Some(g), Some(c)) => {
                    compared += 1;
                    let err = g.angle_between(*c);
                    if err > RAY_TOL_RAD {
                        // The f64 model's sensitivity (rad per px) around this pixel.
                        let sens = [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y]
                            .iter()
                            .filter_map(|o| {
                                let q = *p + *o * 1e-3;
                                cam.cam2world(q.x, q.y)
                            })
                            .map(|r| r.angle_between(*c) / 1e-3)
                            .fold(0.0f64, f64::max);
                        let allowed = RAY_TOL_RAD + sens * RAY_TOL_PX;
                        assert!(
                            err <= allowed,
                            "{name}: pixel {p:?}: GPU {g:?} vs f64 {c:?}: {err:e} rad > {allowed:e}"
                        );
                        steep += 1;
                        worst_steep = worst_steep.max(err);
                    } else if err > worst {
                        (worst, at) = (err, *p);
                    }
                }
                (None, None) => none += 1,
                _ => {
                    let has = |d: DVec2| cam.cam2world(p.x + d.x, p.y + d.y).is_some();
                    let around = [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y, DVec2::ONE]
                        .map(|o| has(o * EDGE_TOL_PX));
                    assert!(
                        around.contains(&true) && around.contains(&false),
                        "{name}: pixel {p:?} has a ray on one side only: GPU {g:?}, f64 {c:?}"
                    );
                    edge += 1;
                }
            }
        }
        println!(
            "{name}: cam2world worst angle |GPU - f64| {worst:.3e} rad at (row, col) {at:?}, \
             {compared} pixels compared, {none} without ray, {edge} validity mismatches \
             within {EDGE_TOL_PX:e} px of the edge; {steep} ill-conditioned pixels beyond \
             {RAY_TOL_RAD:e} rad (worst {worst_steep:.3e} rad)"
        );
        assert!(compared > 10_000, "{name}: only {compared} pixels compared");
    }
    Ok(())
}

/// The unprojection map (every pixel, rotated): NaN exactly where the f64 map is NaN (but
/// next to the model's edge), elsewhere the rays within `RAY_TOL_RAD` (a few pixels where the
/// f64 model is ill-conditioned, counted, within 100x that).
#[test]
fn every_model_unprojection_map_matches_f64() -> TestResult {
    let Some(engine) = gpu() else {
        return Ok(());
    };
    let rotation = SO3::from_euler_zyx(0.4, -0.3, 1.2);
    for (name, params) in lenses() {
        let cam = Camera::new(params)?;
        let gpu = engine.unproject(&cam, &rotation)?;
        let cpu = omniwarp::reference::unproject_map(&cam, &rotation)?;
        assert_eq!(gpu.len(), cpu.len(), "{name}");
        let w = cam.width() as usize;
        let (mut worst, mut compared, mut none, mut edge, mut steep) =
            (0.0f64, 0u64, 0u64, 0u64, 0u64);
        for (i, (g, c)) in gpu.iter().zip(&cpu).enumerate() {
            let (row, col) = ((i / w) as f64, (i % w) as f64);
            match (g.is_nan(), c.is_nan()) {
                (false, false) => {
                    compared += 1;
                    let err = g.as_dvec3().angle_between(*c);
                    assert!(
                        err <= 100.0 * RAY_TOL_RAD,
                        "{name}: pixel (row {row}, col {col}): GPU {g:?} vs f64 {c:?}: {err:e} rad"
                    );
                    if err > RAY_TOL_RAD {
                        steep += 1;
                    }
                    worst = worst.max(err);
                }
                (true, true) => none += 1,
                _ => {
                    let has = |d: DVec2| cam.cam2world(row + d.x, col + d.y).is_some();
                    let around = [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y, DVec2::ONE]
                        .map(|o| has(o * EDGE_TOL_PX));
                    assert!(
                        around.contains(&true) && around.contains(&false),
                        "{name}: pixel (row {row}, col {col}) has a ray on one side only: GPU {g:?}, f64 {c:?}"
                    );
                    edge += 1;
                }
            }
        }
        println!(
            "{name}: unprojection map worst {worst:.3e} rad over {compared} pixels ({steep} beyond \
             {RAY_TOL_RAD:e}), {none} without ray, {edge} validity mismatches within \
             {EDGE_TOL_PX:e} px of the edge"
        );
        assert!(compared > 10_000, "{name}: only {compared} pixels compared");
    }
    Ok(())
}
