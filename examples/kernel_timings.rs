//! Per-kernel wall-clock timings at 1920x1080 and 3840x2160 on the default adapter (lavapipe in
//! CI), each call end to end (upload, compute, readback), median of several runs.
//!
//! `cargo run --release --example kernel_timings [-- --quick]`
//!
//! The workload: the bundled 185° calibration scaled to each size (a fisheye that fills the
//! frame's height), an OCamCalib sf = 4 perspective view of the same size, and a synthetic
//! source image.

use std::time::Instant;

use omniwarp::gpu::{GpuContext, GpuOptions};
use omniwarp::image::{Border, Interp, SampleOptions};
use omniwarp::{ImageBuf, PixelFormat, Projection, View, SO3};

fn median_ms(runs: usize, mut f: impl FnMut() -> omniwarp::Result<()>) -> omniwarp::Result<f64> {
    f()?; // warm-up: pipeline compilation, buffer pool
    let mut t: Vec<f64> = (0..runs)
        .map(|_| {
            let s = Instant::now();
            f().map(|()| s.elapsed().as_secs_f64() * 1e3)
        })
        .collect::<omniwarp::Result<_>>()?;
    t.sort_by(f64::total_cmp);
    Ok(t[t.len() / 2])
}

fn source(width: u32, height: u32, format: PixelFormat) -> omniwarp::Result<ImageBuf> {
    let mut img = ImageBuf::new(width, height, format)?;
    for (i, b) in img.data.iter_mut().enumerate() {
        *b = (i.wrapping_mul(2_654_435_761) >> 13) as u8;
    }
    Ok(img)
}

fn main() -> omniwarp::Result<()> {
    let quick = std::env::args().any(|a| a == "--quick");
    let runs = if quick { 3 } else { 7 };
    let ctx = GpuContext::new(&GpuOptions::default())?;
    println!("adapter: {}", ctx.adapter());
    let sample = omniwarp::assets::sample_model();
    for (w, h) in [(1920u32, 1080u32), (3840, 2160)] {
        let model = sample.scaled(h as f64 / sample.height as f64, w, h)?;
        // Re-centre horizontally: the scaled lens sits in the middle of the wider frame.
        let model = omniwarp::OcamModel {
            yc: model.yc + (w - h) as f64 / 2.0,
            ..model
        };
        let view = View::perspective_sf(4.0, w, h)?;
        let rgba = source(w, h, PixelFormat::Rgba8)?;
        let gray = source(w, h, PixelFormat::Gray8)?;
        let lut = omniwarp::gpu::lut::lut(&ctx, &model, &view, Projection::Invpol)?;
        let bilinear = SampleOptions::default();
        let bicubic = SampleOptions {
            interp: Interp::Bicubic,
            border: Border::Constant,
            ..Default::default()
        };
        let rows: Vec<(&str, f64)> = vec![
            (
                "unprojection map",
                median_ms(runs, || {
                    omniwarp::gpu::kernels::unproject_map(&ctx, &model, &SO3::identity()).map(drop)
                })?,
            ),
            (
                "LUT invpol",
                median_ms(runs, || {
                    omniwarp::gpu::lut::lut(&ctx, &model, &view, Projection::Invpol).map(drop)
                })?,
            ),
            (
                "LUT exact",
                median_ms(runs, || {
                    omniwarp::gpu::lut::lut(&ctx, &model, &view, Projection::Exact).map(drop)
                })?,
            ),
            (
                "remap rgba8 bilinear",
                median_ms(runs, || {
                    omniwarp::gpu::remap::remap(&ctx, &rgba, &lut, &bilinear, None).map(drop)
                })?,
            ),
            (
                "remap gray8 bilinear",
                median_ms(runs, || {
                    omniwarp::gpu::remap::remap(&ctx, &gray, &lut, &bilinear, None).map(drop)
                })?,
            ),
            (
                "remap rgba8 bicubic",
                median_ms(runs, || {
                    omniwarp::gpu::remap::remap(&ctx, &rgba, &lut, &bicubic, None).map(drop)
                })?,
            ),
            (
                "fused undistort rgba8 bilinear",
                median_ms(runs, || {
                    omniwarp::gpu::undistort::undistort(
                        &ctx,
                        &model,
                        &view,
                        Projection::Invpol,
                        &rgba,
                        &bilinear,
                        None,
                    )
                    .map(drop)
                })?,
            ),
        ];
        println!("{w}x{h} (median of {runs}, end to end incl. upload and readback):");
        for (name, ms) in rows {
            println!(
                "  {name:32} {ms:8.1} ms  {:7.1} Mpixel/s",
                (w * h) as f64 / ms / 1e3
            );
        }
    }
    Ok(())
}
