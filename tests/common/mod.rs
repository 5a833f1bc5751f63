//! Shared test support: the GPU context for GPU tests; `lie` and `sampling` hold the helpers of
//! the Lie group and sampling tests.
#![allow(dead_code)]

pub mod lie;
pub mod sampling;

#[cfg(feature = "gpu")]
use std::sync::{Arc, OnceLock};

#[cfg(feature = "gpu")]
use omniwarp::gpu::{GpuContext, GpuOptions};

/// Set to 1 (CI does) to make a missing adapter a test failure instead of a skip.
pub const REQUIRE_GPU_ENV: &str = "OMNIWARP_REQUIRE_GPU";

/// The shared GPU context, or `None` (with a note on stderr) when there is no adapter and
/// `OMNIWARP_REQUIRE_GPU` is not set. Panics (fails the test) when it is set.
#[cfg(feature = "gpu")]
static CTX: OnceLock<Option<Arc<GpuContext>>> = OnceLock::new();

#[cfg(feature = "gpu")]
pub fn gpu() -> Option<&'static GpuContext> {
    CTX.get_or_init(|| match GpuContext::new(&GpuOptions::default()) {
        Ok(ctx) => {
            eprintln!("GPU tests on {}", ctx.adapter());
            Some(Arc::new(ctx))
        }
        Err(e) => {
            if std::env::var(REQUIRE_GPU_ENV).is_ok_and(|v| v == "1") {
                panic!("{REQUIRE_GPU_ENV}=1 but no GPU: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    })
    .as_deref()
}

/// The shared GPU context as an engine (see [`gpu`]).
#[cfg(feature = "gpu")]
pub fn gpu_engine() -> Option<omniwarp::Engine> {
    gpu()?;
    CTX.get().cloned().flatten().map(omniwarp::Engine::Gpu)
}

/// Without the `gpu` feature there is no GPU engine to test (not a failure, even with
/// `OMNIWARP_REQUIRE_GPU=1`: the build has no GPU support by choice).
#[cfg(not(feature = "gpu"))]
pub fn gpu_engine() -> Option<omniwarp::Engine> {
    None
}

/// A procedural scene on the sphere of directions (values 0..255): sums of plane waves of a
/// unit ray with periods from 1.7° to 30°, so that it has detail at every scale the views see
/// (the finest is about 14 px in the 1600 px, 185° fisheye: no alias, but bilinear
/// interpolation error is visible).
pub fn scene(d: glam::DVec3) -> [f64; 3] {
    let d = d.normalize();
    let wave = |a: f64, b: f64, c: f64, phase: f64| (a * d.x + b * d.y + c * d.z + phase).sin();
    let r = 0.5
        + 0.17 * wave(12.0, 3.0, -2.0, 0.3)
        + 0.15 * wave(-35.0, 60.0, 10.0, 1.1)
        + 0.1 * wave(150.0, -120.0, 90.0, 0.5);
    let g = 0.5 + 0.2 * wave(4.0, -14.0, 6.0, 2.0) + 0.2 * wave(50.0, 20.0, -45.0, 0.7);
    let b = 0.5 + 0.25 * wave(-9.0, 7.0, 11.0, 0.1) + 0.15 * wave(30.0, -70.0, 25.0, 2.4);
    [r * 255.0, g * 255.0, b * 255.0]
}

/// An RGB8 image of `scene` seen through `ray(row, col)` (None: black), point-sampled.
pub fn render(
    width: u32,
    height: u32,
    ray: impl Fn(f64, f64) -> Option<glam::DVec3>,
) -> omniwarp::ImageBuf {
    let mut img =
        omniwarp::ImageBuf::new(width, height, omniwarp::PixelFormat::Rgb8).expect("valid size");
    for y in 0..height {
        for x in 0..width {
            if let Some(d) = ray(y as f64, x as f64) {
                for (c, v) in scene(d).into_iter().enumerate() {
                    img.set(x, y, c as u32, omniwarp::image::quantize(img.format, v));
                }
            }
        }
    }
    img
}

/// PSNR (dB, peak 255) over the pixels where `mask` is true, and how many there were.
pub fn psnr(
    a: &omniwarp::ImageBuf,
    b: &omniwarp::ImageBuf,
    mask: impl Fn(u32, u32) -> bool,
) -> (f64, u64) {
    let (mut sum, mut n) = (0.0, 0u64);
    for y in 0..a.height {
        for x in 0..a.width {
            if !mask(x, y) {
                continue;
            }
            for c in 0..a.format.channels() {
                let d = a.get(x, y, c) - b.get(x, y, c);
                sum += d * d;
            }
            n += 1;
        }
    }
    let mse = sum / (n.max(1) * u64::from(a.format.channels())) as f64;
    (10.0 * (255.0 * 255.0 / mse.max(1e-12)).log10(), n)
}

/// A synthetic 1400 x 1400 lens with a 224° horizontal field of view: ss = -300 + 1.2e-3 rho²
/// crosses the image plane (90° off axis) at rho = 500 and reaches 112° at the edge midpoints.
pub fn wide_lens() -> omniwarp::OcamModel {
    let m = omniwarp::OcamModel::new(omniwarp::OcamCoeffs {
        ss: vec![-300.0, 0.0, 1.2e-3],
        invpol: vec![0.0],
        xc: 699.5,
        yc: 699.5,
        c: 1.0,
        d: 0.0,
        e: 0.0,
        height: 1400,
        width: 1400,
    })
    .expect("the synthetic lens is valid");
    let fit = m
        .fit_inverse_polynomial(&omniwarp::camera::InvpolFitOptions::default())
        .expect("the synthetic lens can be fitted");
    omniwarp::OcamModel::new(omniwarp::OcamCoeffs {
        invpol: fit.invpol,
        ..m.into_coeffs()
    })
    .expect("the fitted lens is valid")
}
