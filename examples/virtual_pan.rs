//! Pans a virtual pinhole camera across the bundled fisheye photo, one small PNG per frame.
//!
//! `cargo run --release --example virtual_pan` writes `omniwarp-examples/pan/frame_00.png` ..
//! `frame_11.png`, panning left to right (yaw +60° to -60°; yaw > 0 turns left, as the CLI's
//! `--yaw`), on the GPU when there is an adapter.

use std::time::Instant;

use glam::DVec3;
use omniwarp::gpu::GpuContext;
use omniwarp::{Backend, Pinhole, Projection, SampleOptions, View, SO3};

const FRAMES: u32 = 12;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = omniwarp::assets::sample_model();
    let photo = omniwarp::io::image::decode_bytes(omniwarp::assets::SAMPLE_IMAGE_JPEG, "sample")?;
    let gpu = GpuContext::new(&Default::default())
        .map_err(|e| println!("no GPU ({e}); using the native CPU backend"))
        .ok();
    let backend = gpu.as_ref().map_or(Backend::Native, Backend::Gpu);
    println!("backend: {}", backend.name());

    let (width, height) = (320, 240);
    let view = View::pinhole(
        Pinhole::from_hfov(width, height, 70f64.to_radians())?,
        width,
        height,
    )?;
    let dir = std::path::Path::new("omniwarp-examples").join("pan");
    std::fs::create_dir_all(&dir)?;

    // A view's rotation takes the virtual camera's frame to the fisheye's, both in OCamCalib
    // axes (x down, y right, optical axis -z). Yaw turns about the vertical: a turn to the left
    // is a negative rotation about the downward x axis.
    let started = Instant::now();
    for i in 0..FRAMES {
        let yaw = 60.0 - 120.0 * f64::from(i) / f64::from(FRAMES - 1);
        let rotation = SO3::from_axis_angle(DVec3::X, -yaw.to_radians());
        let t = Instant::now();
        let frame = backend.undistort(
            &model,
            &view.rotated(rotation),
            Projection::Exact,
            &photo,
            &SampleOptions::default(),
        )?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        let path = dir.join(format!("frame_{i:02}.png"));
        omniwarp::io::image::write(&frame, &path)?;
        println!(
            "frame {i:2}: yaw {yaw:+6.1}°  {ms:6.1} ms  {}",
            path.display()
        );
    }
    println!(
        "{FRAMES} frames of {width}x{height} in {:.2} s (undistort and PNG write)",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
