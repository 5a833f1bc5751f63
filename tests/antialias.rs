//! Issue 19's quality measurement at small sizes (a 400 x 400 fisheye, every view scaled by
//! 1/4; `cargo run --release --example antialias_table` prints the full-size table): PSNR of
//! nearest, bilinear, bicubic and area against the supersampled ground truth
//! (tests/common/antialias.rs), with a floor per case; and area on every engine within 1 level
//! of the f64 reference.

#[path = "common/antialias.rs"]
mod antialias;
mod common;

use antialias::{camera, cases, measure, source, table};
use omniwarp::{Engine, Interp, Projection, SampleOptions};

const SIDE: u32 = 400;

#[test]
fn area_beats_bilinear_where_the_view_minifies_and_equals_it_where_not() {
    let model = camera(SIDE);
    let src = source(SIDE);
    let engine = Engine::Native;
    let rows: Vec<_> = cases(SIDE)
        .iter()
        .map(|c| measure(&engine, &model, &src, c))
        .collect();
    println!("{}", table(&rows));
    for r in &rows {
        assert!(r.pixels > 1000, "{}: {} pixels compared", r.name, r.pixels);
        let gain = r.psnr[3] - r.psnr[1];
        if r.minifies {
            assert!(
                r.minified > 0.5,
                "{}: {:.0}% minified",
                r.name,
                100.0 * r.minified
            );
            assert!(gain >= 3.0, "{}: area - bilinear = {gain:.2} dB", r.name);
        } else {
            assert_eq!(r.minified, 0.0, "{}", r.name);
            assert!(
                gain.abs() <= 0.1,
                "{}: area - bilinear = {gain:.2} dB",
                r.name
            );
        }
    }
}

/// Area on `engine` against the f64 reference, every format's 8-bit kind and every border, on
/// two minifying views (and one that does not minify): the largest difference in levels.
fn max_level_diff(engine: &Engine) -> f64 {
    let model = camera(200);
    let gray = source(200);
    let mut rgba = omniwarp::ImageBuf::new(200, 200, omniwarp::PixelFormat::Rgba8).unwrap();
    for (k, v) in gray.data.iter().enumerate() {
        rgba.data[4 * k..4 * k + 4].copy_from_slice(&[*v, 255 - *v, v / 2, 200]);
    }
    let views = [
        omniwarp::View::full_sphere(160, 80).unwrap(),
        omniwarp::View::perspective_sf(4.0, 64, 48).unwrap(),
        omniwarp::View::perspective_sf(1.0, 90, 70).unwrap(),
    ];
    let mut worst = 0.0f64;
    for view in &views {
        let lut = Engine::Reference
            .lut(&model, view, Projection::Exact)
            .unwrap();
        for src in [&gray, &rgba] {
            for border in omniwarp::Border::ALL {
                let opts = SampleOptions {
                    interp: Interp::Area,
                    border,
                    fill: [17.0; 4],
                    ..Default::default()
                };
                let want = Engine::Reference.remap(src, &lut, &opts, None).unwrap();
                let got = engine.remap(src, &lut, &opts, None).unwrap();
                for (a, b) in want.data.iter().zip(&got.data) {
                    worst = worst.max((f64::from(*a) - f64::from(*b)).abs());
                }
                // The fused op gives the remap of its own LUT.
                if border == omniwarp::Border::Constant && src.format == gray.format {
                    let fused = engine.undistort(&model, view, Projection::Exact, src, &opts);
                    let fused = fused.unwrap();
                    for (a, b) in want.data.iter().zip(&fused.data) {
                        worst = worst.max((f64::from(*a) - f64::from(*b)).abs());
                    }
                }
            }
        }
    }
    worst
}

#[test]
fn native_area_is_within_one_level_of_the_reference() {
    let d = max_level_diff(&Engine::Native);
    println!("native area vs reference: at most {d} level(s)");
    assert!(d <= 1.0, "{d}");
}

#[test]
fn gpu_area_is_within_one_level_of_the_reference() {
    let Some(engine) = common::gpu_engine() else {
        return;
    };
    let d = max_level_diff(&engine);
    println!("GPU area vs reference: at most {d} level(s)");
    assert!(d <= 1.0, "{d}");
}
