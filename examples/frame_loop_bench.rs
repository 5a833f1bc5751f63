//! Frames per second of the frame loop: RGB8 frames of the bundled 185° lens (scaled so its
//! image circle fills the frame's height, as in `omniwarp bench`: [`omniwarp::workloads`]),
//! undistorted into a 90° perspective view of the same size whose pan changes every frame,
//! against the one-shot calls a loop without the frame loop would make.
//!
//! `cargo run --release --example frame_loop_bench [-- --frames N --sizes 1920x1080,3840x2160
//! --backends gpu,native --depth 2]`: for each size, backend and mode (fused, lut) it times
//! N frames (after 2 warm-up frames) and prints frames/s. `--write-calib DIR` also writes each
//! size's calibration as `DIR/WxH/calib_results.txt`, for timing `omniwarp stream` on the same
//! workload (BENCHMARKS.md).

use omniwarp::Camera;
use std::time::Instant;

use omniwarp::image::PixelFormat;
use omniwarp::realtime::{FrameLoop, FrameLoopConfig, LoopMode};
use omniwarp::view::rotation_from_ypr;
use omniwarp::{workloads, Engine};

/// Frames not timed at the start of each run.
const WARMUP: usize = 2;

fn arg(name: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let frames: usize = arg("--frames").map_or(Ok(10), |s| s.parse())?;
    let depth: usize = arg("--depth").map_or(Ok(2), |s| s.parse())?;
    let sizes = arg("--sizes").unwrap_or_else(|| "1920x1080,3840x2160".into());
    let backends = arg("--backends").unwrap_or_else(|| "gpu,native".into());
    let gpu = if backends.contains("gpu") {
        Some(Engine::gpu()?)
    } else {
        None
    };
    println!("| size | backend | mode | frame loop (frames/s) | one-shot calls (frames/s) |");
    println!("|---|---|---|---|---|");
    for size in sizes.split(',') {
        let (w, h) = size.split_once('x').ok_or("--sizes: WxH,...")?;
        let (w, h): (u32, u32) = (w.parse()?, h.parse()?);
        let ocam = workloads::model(w, h)?;
        if let Some(dir) = arg("--write-calib") {
            let d = std::path::Path::new(&dir).join(format!("{w}x{h}"));
            std::fs::create_dir_all(&d)?;
            omniwarp::io::ocamcalib::write(&ocam, d.join("calib_results.txt"))?;
        }
        let model = Camera::from(ocam);
        let src = workloads::image(w, h, PixelFormat::Rgb8)?;
        let view = workloads::frame_loop_view(w, h)?;
        let mut list: Vec<Engine> = vec![];
        if let Some(gpu) = &gpu {
            list.push(gpu.clone());
        }
        if backends.contains("native") {
            list.push(Engine::Native);
        }
        for backend in list {
            for mode in [LoopMode::Fused, LoopMode::Lut] {
                let mut config = FrameLoopConfig::new(&model, &view, PixelFormat::Rgb8);
                config.mode = mode;
                config.depth = depth;
                let pose = |k: usize| rotation_from_ypr((k as f64 * 0.5).to_radians(), 0.1, 0.0);
                // The frame loop, frames overlapping up to `depth`.
                let mut fl = FrameLoop::new(&backend, &config)?;
                let mut t0 = Instant::now();
                for k in 0..WARMUP + frames {
                    if k == WARMUP {
                        while let Some(out) = fl.next_output()? {
                            fl.recycle(out.image);
                        }
                        t0 = Instant::now();
                    }
                    if let Some(out) = fl.submit(&src, pose(k))? {
                        fl.recycle(out.image);
                    }
                }
                while let Some(out) = fl.next_output()? {
                    fl.recycle(out.image);
                }
                let looped = frames as f64 / t0.elapsed().as_secs_f64();
                // One-shot calls per frame (new buffers and bind groups each time, no overlap).
                let mut t1 = Instant::now();
                for k in 0..WARMUP + frames {
                    if k == WARMUP {
                        t1 = Instant::now();
                    }
                    let v = view.clone().rotated(pose(k));
                    let _out = match mode {
                        LoopMode::Fused => backend.undistort(
                            &model,
                            &v,
                            config.projection,
                            &src,
                            &config.sample,
                        )?,
                        LoopMode::Lut => {
                            let lut = backend.lut(&model, &v, config.projection)?;
                            backend.remap(&src, &lut, &config.sample, None)?
                        }
                    };
                }
                let once = frames as f64 / t1.elapsed().as_secs_f64();
                let name = match backend.gpu_context() {
                    Some(ctx) => ctx.adapter().name.clone(),
                    None => backend.name(),
                };
                println!("| {w}x{h} | {name} | {mode:?} | {looped:.2} | {once:.2} |");
            }
        }
    }
    Ok(())
}
