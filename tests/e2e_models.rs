//! End to end with ground truth for every camera model other than OCamCalib (which
//! tests/e2e_synthetic.rs covers): a fisheye image of the procedural scene rendered through the
//! exact model (supersampled), undistorted to perspective views (and, for the lenses beyond
//! 180°, an equirectangular and a cylindrical view reaching past 90° off axis), against the
//! same scene rendered directly in those views (supersampled the same way). On Reference,
//! Native and (where there is an adapter) the GPU.

mod common;

use glam::DVec3;
use omniwarp::camera::{DoubleSphere, Eucm, Fov, Kb4, Mei, Radtan, Ucm};
use omniwarp::image::{quantize, SampleOptions, NO_SOURCE};
use omniwarp::{Camera, Engine, ImageBuf, LensParams, Pinhole, PixelFormat, Projection, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The OCamCalib test's bound inside the valid region (tests/e2e_synthetic.rs); each model's
/// own floor (see [`lenses`]) is at least this.
const MIN_PSNR_DB: f64 = 35.0;

/// A view rendered half a pixel off must score below this (as in tests/e2e_synthetic.rs).
const SHIFTED_MAX_DB: f64 = 45.0;

/// Output pixels whose source is within this many pixels of the fisheye image's edge, or of a
/// fisheye pixel without a ray, are left out of the valid region (bilinear mixes them in).
const EDGE_MARGIN_PX: f64 = 2.0;

/// Samples per pixel side of the supersampled renders.
const SUPERSAMPLE: u32 = 2;

/// An RGB8 image of the scene through `ray(row, col)`, each pixel the mean of SUPERSAMPLE²
/// samples over its square (the samples without a ray left out; none: black).
fn render(width: u32, height: u32, ray: impl Fn(f64, f64) -> Option<DVec3>) -> ImageBuf {
    let mut img = ImageBuf::new(width, height, PixelFormat::Rgb8).expect("valid size");
    let n = SUPERSAMPLE;
    let off = |k: u32| (f64::from(k) + 0.5) / f64::from(n) - 0.5;
    for y in 0..height {
        for x in 0..width {
            let (mut sum, mut count) = ([0.0; 3], 0u32);
            for i in 0..n {
                for j in 0..n {
                    if let Some(d) = ray(f64::from(y) + off(i), f64::from(x) + off(j)) {
                        for (s, v) in sum.iter_mut().zip(common::scene(d)) {
                            *s += v;
                        }
                        count += 1;
                    }
                }
            }
            if count > 0 {
                for (c, s) in sum.into_iter().enumerate() {
                    img.set(x, y, c as u32, quantize(img.format, s / f64::from(count)));
                }
            }
        }
    }
    img
}

fn camera(p: LensParams) -> Camera {
    Camera::new(p).expect("the test lens is valid")
}

/// Every model, past 220° where it reaches (kb4, mei with xi > 1, ucm, eucm, ds, fov), with
/// its name, whether it sees beyond 180°, and its PSNR floor (dB): 3 dB or so below the lowest
/// PSNR measured over its views and engines (Reference, Native, lavapipe), which were kb4 48.8,
/// radtan 55.0, mei 48.5, ucm 47.7, eucm 48.2, ds 49.8, fov 48.8 dB (`cargo test --test
/// e2e_models -- --nocapture`). The wide lenses score lower than radtan, and than OCamCalib's
/// 1600 px lens in tests/e2e_synthetic.rs (~55 dB): their 800 px images hold the scene's
/// finest waves in ~6 px periods, where bilinear interpolation loses more (point-sampled
/// renders score the same within 3 dB, so it is not the supersampling).
fn lenses() -> Vec<(&'static str, Camera, bool, f64)> {
    let (w, h, c) = (800, 800, 399.5);
    vec![
        (
            "kb4",
            camera(LensParams::Kb4(Kb4 {
                width: w,
                height: h,
                fx: 200.0,
                fy: 200.5,
                cx: c,
                cy: c - 0.7,
                k: [-0.01, 0.002, -0.0003, 0.00001],
            })),
            true,
            45.0,
        ),
        (
            "radtan5",
            camera(LensParams::Radtan(Radtan {
                width: 640,
                height: 480,
                fx: 400.0,
                fy: 401.0,
                cx: 319.3,
                cy: 239.8,
                skew: 0.0,
                dist: vec![-0.28, 0.07, 0.0012, -0.0007, -0.008],
            })),
            false,
            52.0,
        ),
        (
            "mei xi 1.6",
            camera(LensParams::Mei(Mei {
                width: w,
                height: h,
                fx: 500.0,
                fy: 499.0,
                cx: c,
                cy: c + 0.4,
                skew: 0.0,
                xi: 1.6,
                dist: [-0.05, 0.01, 0.0004, -0.0003],
            })),
            true,
            45.0,
        ),
        (
            "ucm",
            camera(LensParams::Ucm(Ucm {
                width: w,
                height: h,
                fx: 180.0,
                fy: 180.5,
                cx: c,
                cy: c,
                alpha: 0.6,
            })),
            true,
            44.0,
        ),
        (
            "eucm",
            camera(LensParams::Eucm(Eucm {
                width: w,
                height: h,
                fx: 190.0,
                fy: 189.5,
                cx: c,
                cy: c,
                alpha: 0.6,
                beta: 1.1,
            })),
            true,
            45.0,
        ),
        (
            "ds",
            camera(LensParams::Ds(DoubleSphere {
                width: w,
                height: h,
                fx: 170.0,
                fy: 170.5,
                cx: c,
                cy: c,
                xi: -0.2,
                alpha: 0.6,
            })),
            true,
            46.0,
        ),
        (
            "fov",
            camera(LensParams::Fov(Fov {
                width: w,
                height: h,
                fx: 190.0,
                fy: 190.0,
                cx: c,
                cy: c,
                w: 1.0,
            })),
            true,
            45.0,
        ),
    ]
}

fn views(wide: bool) -> Result<Vec<(&'static str, View)>, omniwarp::Error> {
    if !wide {
        let k = Pinhole::from_hfov(400, 300, 70f64.to_radians())?;
        return Ok(vec![
            ("front", View::pinhole(k, 400, 300)?),
            (
                "rotated",
                View::pinhole(k, 400, 300)?.rotated(SO3::from_euler_zyx(0.1, 0.15, -0.3)),
            ),
        ]);
    }
    let k = Pinhole::from_hfov(400, 300, 100f64.to_radians())?;
    Ok(vec![
        ("front", View::pinhole(k, 400, 300)?),
        (
            "rotated",
            View::pinhole(k, 400, 300)?.rotated(SO3::from_euler_zyx(0.4, 0.7, -0.3)),
        ),
        // Up to 106° off axis.
        (
            "equirect",
            View::equirect((-1.85, 1.85), (-1.0, 1.0), 480, 260)?,
        ),
        ("cylindrical", View::cylindrical(3.6, Some(1.4), 480, 240)?),
    ])
}

#[test]
fn every_model_undistorts_to_the_directly_rendered_scene() -> TestResult {
    let mut engines = vec![Engine::Reference, Engine::Native];
    if let Some(e) = common::gpu_engine() {
        engines.push(e);
    }
    for (model, lens, wide, floor_db) in lenses() {
        assert!(floor_db >= MIN_PSNR_DB);
        let fov = lens.field_of_view();
        println!(
            "{model}: {}x{}, field of view {:.1}° (max off axis {:.1}°)",
            lens.width(),
            lens.height(),
            fov.diagonal_deg,
            fov.max_off_axis_deg
        );
        if wide {
            assert!(
                fov.max_off_axis_deg > 106.0,
                "{model}: not a lens past 212°"
            );
        }
        let fisheye = render(lens.width(), lens.height(), |r, c| lens.cam2world(r, c));
        let (w, h) = (f64::from(lens.width()), f64::from(lens.height()));
        let m = EDGE_MARGIN_PX;
        // A source is usable where it is inside the image and its neighbourhood has rays.
        let usable = |c: f64, r: f64| {
            c >= m
                && r >= m
                && c <= w - 1.0 - m
                && r <= h - 1.0 - m
                && [(-m, -m), (-m, m), (m, -m), (m, m)]
                    .iter()
                    .all(|(dr, dc)| lens.cam2world(r + dr, c + dc).is_some())
        };
        for (name, view) in views(wide)? {
            let truth = render(view.width, view.height, |r, c| view.ray(r, c));
            let lut = Engine::Reference.lut(&lens, &view, Projection::Exact)?;
            let valid_map: Vec<bool> = (0..view.height)
                .flat_map(|y| (0..view.width).map(move |x| (x, y)))
                .map(|(x, y)| {
                    let [c, r] = lut.at(x, y);
                    c != NO_SOURCE && usable(f64::from(c), f64::from(r))
                })
                .collect();
            let valid = |x: u32, y: u32| valid_map[(y * view.width + x) as usize];
            // The comparison can fail: the scene rendered half a pixel off scores far lower.
            let shifted = render(view.width, view.height, |r, c| view.ray(r + 0.5, c));
            let cpu = Engine::Reference.undistort(
                &lens,
                &view,
                Projection::Exact,
                &fisheye,
                &SampleOptions::default(),
            )?;
            let (off_db, _) = common::psnr(&cpu, &shifted, valid);
            println!("{model} {name}: half a pixel off: PSNR {off_db:.2} dB");
            assert!(
                off_db < SHIFTED_MAX_DB,
                "{model} {name}: a 0.5 px shift still scores {off_db:.2} dB"
            );
            for engine in &engines {
                let out = engine.undistort(
                    &lens,
                    &view,
                    Projection::Exact,
                    &fisheye,
                    &SampleOptions::default(),
                )?;
                let (db, n) = common::psnr(&out, &truth, valid);
                println!(
                    "{model} {name} {}x{} ({}): PSNR {db:.2} dB over {n} valid pixels",
                    view.width,
                    view.height,
                    engine.name()
                );
                assert!(n > 40_000, "{model} {name}: only {n} valid pixels");
                assert!(
                    db >= floor_db,
                    "{model} {name} ({}): PSNR {db:.2} dB < {floor_db}",
                    engine.name()
                );
            }
        }
    }
    Ok(())
}
