//! A virtual pan/tilt (PTZ) camera on the bundled fisheye photo: a pose path of yaw / pitch
//! keyframes, interpolated on SO3, drives a frame loop that undistorts one frame per step.
//!
//! `cargo run --release --example virtual_pan` writes `omniwarp-examples/pan/frame_00.png` ..
//! `frame_23.png`: the camera pans from 60° left to 60° right while tilting down and back up
//! (yaw > 0 turns left, pitch > 0 looks down, as the CLI's `--yaw` / `--pitch`), on the GPU
//! when there is an adapter, else on the native CPU path. The same path as a CSV file drives
//! `omniwarp stream --path` (see the README).

use omniwarp::Camera;
use std::time::Instant;

use omniwarp::realtime::{frame_time, FrameLoop, FrameLoopConfig};
use omniwarp::{Engine, Pinhole, Projection, View};

/// Frames rendered, at FPS frames per second of path time.
const FRAMES: u64 = 24;
const FPS: f64 = 8.0;

/// The PTZ move: t (s), yaw, pitch, roll (degrees), as `omniwarp stream --path` reads it.
const PATH_CSV: &str = "\
t,yaw,pitch,roll
0.0,60,0,0
1.5,0,35,0
3.0,-60,0,0
";

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = Camera::from(omniwarp::assets::sample_model());
    let photo = omniwarp::io::image::decode_bytes(omniwarp::assets::SAMPLE_IMAGE_JPEG, "sample")?;
    let backend = Engine::gpu().unwrap_or_else(|e| {
        println!("no GPU ({e}); using the native CPU backend");
        Engine::Native
    });
    println!("backend: {}", backend.name());

    let (width, height) = (320, 240);
    let view = View::pinhole(
        Pinhole::from_hfov(width, height, 70f64.to_radians())?,
        width,
        height,
    )?;
    let path = omniwarp::io::pose_csv::parse_str(PATH_CSV, "<virtual_pan path>")?;
    let mut config = FrameLoopConfig::new(&model, &view, photo.format);
    config.projection = Projection::Exact;
    let mut frames = FrameLoop::new(&backend, &config)?;
    let dir = std::path::Path::new("omniwarp-examples").join("pan");
    std::fs::create_dir_all(&dir)?;

    let started = Instant::now();
    let write =
        |index: u64, image: &omniwarp::ImageBuf| -> Result<(), Box<dyn std::error::Error>> {
            let p = dir.join(format!("frame_{index:02}.png"));
            omniwarp::io::image::write(image, &p)?;
            println!(
                "frame {index:2} (t {:.2} s): {}",
                frame_time(index, FPS),
                p.display()
            );
            Ok(())
        };
    // A live camera would deliver a new photo each frame; here the same photo is panned over.
    for i in 0..FRAMES {
        let rotation = path.rotation_at(frame_time(i, FPS));
        if let Some(out) = frames.submit(&photo, rotation)? {
            write(out.index, &out.image)?;
            frames.recycle(out.image);
        }
    }
    while let Some(out) = frames.next_output()? {
        write(out.index, &out.image)?;
    }
    println!(
        "{FRAMES} frames of {width}x{height} in {:.2} s (frame loop and PNG writes)",
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
