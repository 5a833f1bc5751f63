//! Issue 19's quality measurement at small sizes (a 400 x 400 fisheye, every view scaled by
//! 1/4; `cargo run --release --example antialias_table` prints the full-size table): PSNR and
//! SSIM of nearest, bilinear, bicubic and area against the supersampled ground truth
//! (tests/common/antialias.rs), with a floor per case; and area on every engine within 1 level
//! of the f64 reference.

#[path = "common/antialias.rs"]
mod antialias;
mod common;

use antialias::{camera, cases, measure, source, table, Texture};
use omniwarp::{Engine, Interp, Projection, SampleOptions};

const SIDE: u32 = 400;

#[test]
fn area_beats_bilinear_where_the_view_minifies_and_equals_it_where_not() {
    let model = camera(SIDE);
    let engine = Engine::Native;
    let mut rows = Vec::new();
    for (t, tex) in Texture::ALL.into_iter().enumerate() {
        let src = source(tex, SIDE);
        for c in cases(SIDE) {
            rows.push((
                measure(&engine, &model, tex, &src, &c),
                c.minifies,
                c.floor[t],
            ));
        }
    }
    println!(
        "{}",
        table(&rows.iter().map(|r| r.0.clone()).collect::<Vec<_>>())
    );
    for (r, minifies, floor) in &rows {
        let what = format!("{} ({})", r.name, r.texture.name());
        assert!(r.pixels > 1000, "{what}: {} pixels compared", r.pixels);
        let gain = r.psnr[3] - r.psnr[1];
        // The case's label agrees with its measured footprints.
        assert_eq!(
            *minifies,
            r.median_s1 > 1.0,
            "{what}: median s1 {}",
            r.median_s1
        );
        // SSIM: area above bilinear by at least 0.01 wherever the view minifies (0.019 to
        // 0.318 measured), the same within 0.005 where it does not (0.003 at most).
        let ssim_gain = r.ssim[3] - r.ssim[1];
        if *minifies {
            assert!(
                gain >= *floor,
                "{what}: area - bilinear = {gain:.2} dB < {floor}"
            );
            assert!(
                ssim_gain >= 0.01,
                "{what}: SSIM area - bilinear = {ssim_gain:.4}"
            );
        } else {
            assert!(gain.abs() <= 0.1, "{what}: area - bilinear = {gain:.2} dB");
            assert!(
                ssim_gain.abs() <= 0.005,
                "{what}: SSIM area - bilinear = {ssim_gain:.4}"
            );
        }
    }
}

#[test]
fn masked_ssim_is_one_for_the_truth_and_falls_with_noise_and_blur() {
    let (w, h) = (40, 30);
    let img: Vec<u8> = (0..w * h)
        .map(|k| ((k % w) * 6 + (k / w) * 3) as u8 ^ ((k * 7) as u8 & 0x30))
        .collect();
    let mut truth: Vec<Option<f64>> = img.iter().map(|v| Some(f64::from(*v))).collect();
    // A masked corner is not compared, whatever the image has there.
    truth[0] = None;
    let mut other = img.clone();
    other[0] = 255 - other[0];
    let one = antialias::ssim(&other, &truth, w, h);
    assert!((one - 1.0).abs() < 1e-9, "{one}");
    let noisy: Vec<u8> = img
        .iter()
        .enumerate()
        .map(|(k, v)| v.saturating_add(((k * 2654435761) % 41) as u8))
        .collect();
    let blurred: Vec<u8> = (0..w * h)
        .map(|k| {
            let (a, b) = (img[k], img[if k % w + 1 < w { k + 1 } else { k }]);
            ((u16::from(a) + u16::from(b)) / 2) as u8
        })
        .collect();
    let (n, b) = (
        antialias::ssim(&noisy, &truth, w, h),
        antialias::ssim(&blurred, &truth, w, h),
    );
    assert!(
        n < 0.95 && b < 0.99 && n > 0.0 && b > 0.0,
        "noise {n}, blur {b}"
    );
}

/// Area on `engine` against the f64 reference, every format's 8-bit kind and every border, on
/// two minifying views (and one that does not minify): the largest difference in levels.
fn max_level_diff(engine: &Engine) -> f64 {
    let model = camera(200);
    let gray = source(Texture::ZonePlate, 200);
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
                // The fused op gives the remap of its own LUT (every border and format: the
                // native bands compute a halo row each side for the footprint).
                let fused = engine.undistort(&model, view, Projection::Exact, src, &opts);
                for (a, b) in want.data.iter().zip(&fused.unwrap().data) {
                    worst = worst.max((f64::from(*a) - f64::from(*b)).abs());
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
