//! End to end with ground truth: a fisheye image of a procedural scene rendered through the
//! exact model, undistorted to perspective views, against the same scene rendered directly by
//! those pinholes.

mod common;

use omniwarp::image::{SampleOptions, NO_SOURCE};
use omniwarp::Camera;
use omniwarp::{Engine, Pinhole, Projection, View, SO3};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The bound inside the valid region.
const MIN_PSNR_DB: f64 = 35.0;

/// A view rendered half a pixel off must score below this (measured 39-42 dB), while the
/// undistortion scores ~55 dB (8-bit quantisation of both images alone limits it to ~56 dB).
const SHIFTED_MAX_DB: f64 = 45.0;

/// Output pixels whose source is within this many pixels of the fisheye image's edge are left
/// out of the valid region (bilinear there mixes in the border).
const EDGE_MARGIN_PX: f32 = 2.0;

#[test]
fn undistorted_views_match_the_directly_rendered_scene() -> TestResult {
    let model = Camera::from(omniwarp::assets::sample_model());
    let fisheye = common::render(model.width(), model.height(), |r, c| model.cam2world(r, c));
    let k = Pinhole::from_hfov(640, 480, 100f64.to_radians())?;
    let views = [
        ("front", View::pinhole(k, 640, 480)?),
        (
            "rotated",
            View::pinhole(k, 640, 480)?.rotated(SO3::from_euler_zyx(0.4, 0.9, -0.3)),
        ),
        ("sf=4", View::perspective_sf(4.0, 800, 800)?),
        (
            "equirect",
            View::equirect((-1.6, 1.6), (-1.2, 1.0), 720, 540)?,
        ),
        ("full sphere", View::full_sphere(1024, 512)?),
        ("cylindrical", View::cylindrical(3.2, Some(1.6), 800, 400)?),
    ];
    let mut backends = vec![Engine::Reference, Engine::Native];
    if let Some(e) = common::gpu_engine() {
        backends.push(e);
    }
    for (name, view) in views {
        let truth = common::render(view.width, view.height, |r, c| view.ray(r, c));
        // The valid region: pixels whose exact source lies inside the fisheye image.
        let lut = omniwarp::Engine::Reference.lut(&model, &view, Projection::Exact)?;
        let (w, h) = (model.width() as f32, model.height() as f32);
        let valid = |x: u32, y: u32| {
            let [c, r] = lut.at(x, y);
            c != NO_SOURCE
                && c >= EDGE_MARGIN_PX
                && r >= EDGE_MARGIN_PX
                && c <= w - 1.0 - EDGE_MARGIN_PX
                && r <= h - 1.0 - EDGE_MARGIN_PX
        };
        // The comparison can fail: the scene rendered half a pixel off scores far lower.
        let shifted = common::render(view.width, view.height, |r, c| view.ray(r + 0.5, c));
        let cpu = Engine::Reference.undistort(
            &model,
            &view,
            Projection::Exact,
            &fisheye,
            &SampleOptions::default(),
        )?;
        let (off_db, _) = common::psnr(&cpu, &shifted, valid);
        println!("{name}: half a pixel off: PSNR {off_db:.2} dB");
        assert!(
            off_db < SHIFTED_MAX_DB,
            "{name}: a 0.5 px shift still scores {off_db:.2} dB"
        );
        for backend in &backends {
            for projection in [Projection::Exact, Projection::Invpol] {
                let out = backend.undistort(
                    &model,
                    &view,
                    projection,
                    &fisheye,
                    &SampleOptions::default(),
                )?;
                let (db, n) = common::psnr(&out, &truth, valid);
                println!(
                    "{name} {}x{} ({projection:?}, {}): PSNR {db:.2} dB over {n} valid pixels",
                    view.width,
                    view.height,
                    backend.name()
                );
                assert!(n > 40_000, "{name}: only {n} valid pixels");
                assert!(
                    db >= MIN_PSNR_DB,
                    "{name} ({projection:?}, {}): PSNR {db:.2} dB < {MIN_PSNR_DB}",
                    backend.name()
                );
            }
        }
    }
    Ok(())
}
