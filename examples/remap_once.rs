//! The standard remap workload (RGBA8 bilinear through the sf = 4 invpol LUT, as
//! `omniwarp bench` times it) run N times on the native engine, for instruction counts that
//! machine noise does not change:
//!
//! ```sh
//! cargo build --release --no-default-features --example remap_once
//! RAYON_NUM_THREADS=1 valgrind --tool=callgrind target/release/examples/remap_once 3840 2160 1
//! ```
//!
//! The difference between N = 1 and N = 0 is the cost of one remap call.

use omniwarp::workloads;
use omniwarp::{Camera, Engine, PixelFormat, Projection, SampleOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<u32> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let [w, h, n] = args[..] else {
        return Err("usage: remap_once WIDTH HEIGHT N".into());
    };
    let engine = Engine::Native;
    let model = Camera::from(workloads::model(w, h)?);
    let view = workloads::view(w, h)?;
    let src = workloads::image(w, h, PixelFormat::Rgba8)?;
    let lut = engine.lut(&model, &view, Projection::Invpol)?;
    for _ in 0..n {
        let out = engine.remap(&src, &lut, &SampleOptions::default(), None)?;
        std::hint::black_box(out);
    }
    Ok(())
}
