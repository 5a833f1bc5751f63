//! Composes the bundled synthetic rig (`assets/synthetic_rig/`: four fisheye cameras around a
//! vehicle) into a bird's-eye view of the ground and a 360° surround panorama.
//!
//! `cargo run --release --example rig` writes `omniwarp-examples/rig/birdseye.png` and
//! `surround.png`, on the GPU when there is an adapter, else the native CPU backend. The same
//! as `omniwarp rig --rig assets/synthetic_rig/rig.toml assets/synthetic_rig/{front,left,rear,right}.png -o OUT`.

use std::path::Path;
use std::time::Instant;

use omniwarp::rig::{OutputSurface, RigOptions};
use omniwarp::Engine;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/synthetic_rig");
    let rig = omniwarp::io::rig_toml::read(dir.join("rig.toml"))?;
    // The images in the rig file's camera order.
    let images = rig
        .cameras
        .iter()
        .map(|c| omniwarp::io::image::read(dir.join(format!("{}.png", c.name))))
        .collect::<Result<Vec<_>, _>>()?;
    let backend = Engine::gpu().unwrap_or_else(|e| {
        println!("no GPU ({e}); using the native CPU backend");
        Engine::Native
    });
    println!("backend: {}", backend.name());
    for c in &rig.cameras {
        let p = c.pose.camera_centre_in_vehicle();
        println!(
            "camera {:>5}: centre ({:.2}, {:.2}, {:.2}) m",
            c.name, p.x, p.y, p.z
        );
    }
    let out_dir = Path::new("omniwarp-examples").join("rig");
    std::fs::create_dir_all(&out_dir)?;
    let outputs = [
        (
            "birdseye",
            OutputSurface::Birdseye(rig.birdseye.ok_or("no [birdseye]")?),
        ),
        (
            "surround",
            OutputSurface::Surround(rig.surround.ok_or("no [surround]")?),
        ),
    ];
    for (name, surface) in outputs {
        let t = Instant::now();
        let out = backend.render_rig(&rig, &surface, &images, &RigOptions::default())?;
        let covered = out.weight_sum.iter().filter(|&&w| w > 0.0).count();
        let path = out_dir.join(format!("{name}.png"));
        omniwarp::io::image::write(&out.image, &path)?;
        println!(
            "{}: {}x{}, {:.1}% covered, {:.1} ms",
            path.display(),
            out.image.width,
            out.image.height,
            100.0 * covered as f64 / out.weight_sum.len() as f64,
            t.elapsed().as_secs_f64() * 1e3
        );
    }
    Ok(())
}
