//! Undistorts the bundled 185° fisheye photo into a 100° pinhole view and writes a PNG.
//!
//! `cargo run --release --example undistort_image` writes `omniwarp-examples/undistorted_100deg.png`
//! on the GPU when there is an adapter (lavapipe counts), else on the f64 CPU twin.

use omniwarp::Camera;
use std::time::Instant;

use omniwarp::{Engine, Pinhole, Projection, SampleOptions, View};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = Camera::from(omniwarp::assets::sample_model());
    let photo = omniwarp::io::image::decode_bytes(omniwarp::assets::SAMPLE_IMAGE_JPEG, "sample")?;
    println!(
        "fisheye: {}x{} photo, {:.1}° horizontal field of view",
        photo.width,
        photo.height,
        model.field_of_view().horizontal_deg
    );

    let backend = Engine::gpu().unwrap_or_else(|e| {
        println!("no GPU ({e}); using the native CPU backend");
        Engine::Native
    });
    println!("backend: {}", backend.name());

    // A forward-looking virtual pinhole camera, 100° across, square pixels, centred.
    let (width, height) = (1280, 960);
    let k = Pinhole::from_hfov(width, height, 100f64.to_radians())?;
    let view = View::pinhole(k, width, height)?;
    let t = Instant::now();
    let out = backend.undistort(
        &model,
        &view,
        Projection::Exact,
        &photo,
        &SampleOptions::default(),
    )?;
    println!(
        "undistorted to {width}x{height} (fx = fy = {:.1} px) in {:.1} ms",
        k.fx,
        t.elapsed().as_secs_f64() * 1e3
    );

    let dir = std::path::Path::new("omniwarp-examples");
    std::fs::create_dir_all(dir)?;
    let path = dir.join("undistorted_100deg.png");
    omniwarp::io::image::write(&out, &path)?;
    println!("wrote {}", path.display());
    Ok(())
}
