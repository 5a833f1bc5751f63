//! `omniwarp bench`: the standard workloads on the chosen backend, so one command measures any
//! machine. Times are end to end (upload, compute, readback) per call, after one warm-up call
//! (pipeline compilation, buffer pool); on a GPU also the compute passes alone (timestamp
//! queries where the adapter has them, else submit-to-done).

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use omniwarp::workloads::{
    cpu_bandwidth, gpu_bandwidth, gpu_timing_source, time, Timing, Workloads, STREAM_ELEMENTS,
};

/// The buffers of the GPU's bandwidth copy: 256 MiB each, far beyond any GPU's cache (an
/// H100 has 50 MB of L2), within the buffer limit of common drivers (clamped to it).
const GPU_BANDWIDTH_BYTES: u64 = 256 << 20;
use serde_json::json;

use crate::open_backend;
use crate::warp::{parse_size, Size};
use omniwarp::EngineChoice;

/// Arguments of `omniwarp bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Fewer runs and only the smallest size (a quick check that everything works).
    #[arg(long)]
    quick: bool,
    /// Output sizes WxH, comma separated.
    #[arg(long, value_name = "WxH,...", default_value = "1920x1080,3840x2160")]
    sizes: String,
    /// Timed runs per workload (default 7, or 3 with --quick).
    #[arg(long, value_name = "N")]
    runs: Option<usize>,
    #[arg(long, help = crate::BACKEND_HELP, value_parser = crate::warp::choice::<EngineChoice>(), default_value_t)]
    backend: EngineChoice,
    /// Also write each size's workload (calibration, source image, LUT .npy) into DIR, so other
    /// tools (bench/compare_opencv.py) can time the very same work.
    #[arg(long, value_name = "DIR")]
    write_workload: Option<PathBuf>,
    /// The camera model of the workloads' lens (a synthetic 185° lens of that model filling
    /// the frame's height; radtan 120°).
    #[arg(long, value_parser = crate::warp::choice::<omniwarp::ModelKind>(), default_value = "ocamcalib")]
    model: omniwarp::ModelKind,
}

pub fn run(a: BenchArgs) -> anyhow::Result<()> {
    let mut sizes: Vec<Size> = a
        .sizes
        .split(',')
        .map(|s| parse_size(s.trim()).map_err(|e| crate::UsageError(format!("--sizes: {e}"))))
        .collect::<Result<_, _>>()?;
    if a.quick {
        sizes.truncate(1);
    }
    let runs = a.runs.unwrap_or(if a.quick { 3 } else { 7 }).max(1);
    let backend = open_backend(a.backend)?;
    // The limit: this machine's memory bandwidth (the CPU engines) or the device memory's
    // (a GPU), measured in this run. --quick: arrays of 1/8 the size, a rough figure.
    let bandwidth = if backend.is_gpu() {
        let bytes = GPU_BANDWIDTH_BYTES / if a.quick { 8 } else { 1 };
        gpu_bandwidth(&backend, bytes, runs.min(5))?
    } else {
        let elements = STREAM_ELEMENTS / if a.quick { 8 } else { 1 };
        Some(cpu_bandwidth(elements, runs.min(5))?)
    };
    let mut results = vec![];
    let mut out = std::io::stdout().lock();
    if !a.json {
        writeln!(out, "backend: {}", backend.name())?;
        writeln!(out, "lens: {}", a.model)?;
        writeln!(
            out,
            "end to end per call (upload, compute, readback), median of {runs} after a warm-up"
        )?;
        if let Some(source) = gpu_timing_source(&backend) {
            writeln!(out, "gpu: the compute passes alone ({source})")?;
        }
        if let Some(bw) = &bandwidth {
            let triad = bw
                .triad_gbs
                .map_or(String::new(), |t| format!(", triad {t:.1}"));
            writeln!(
                out,
                "memory bandwidth: {:.1} GB/s (copy {:.1}{triad}: {})",
                bw.best_gbs(),
                bw.copy_gbs,
                bw.method
            )?;
        }
    }
    for size in sizes {
        let (w, h) = (size.width, size.height);
        // The standard workloads (omniwarp::workloads), shared with the criterion benches.
        let data = Workloads::with_model(&backend, a.model, w, h)?;
        if let Some(dir) = &a.write_workload {
            let d = dir.join(format!("{w}x{h}"));
            std::fs::create_dir_all(&d).with_context(|| format!("creating {}", d.display()))?;
            data.write_files(&d)?;
        }
        let workloads: Vec<(&str, &str, u64, Timing)> = data
            .list(&backend)
            .into_iter()
            .map(|w| Ok((w.name, w.variant, w.bytes, time(&backend, runs, &w.run)?)))
            .collect::<anyhow::Result<_>>()?;
        if !a.json {
            writeln!(out, "{w}x{h}:")?;
        }
        for (name, variant, bytes, s) in workloads {
            let mpix = (w as f64 * h as f64) / s.median_ms / 1e3;
            // On a GPU the share of the compute passes' time (the transfers are PCIe's).
            let pct = bandwidth.map(|bw| bw.percent(bytes, s.gpu_median_ms.unwrap_or(s.median_ms)));
            if !a.json {
                let gpu = s
                    .gpu_median_ms
                    .map_or(String::new(), |g| format!("  gpu {g:.1} ms"));
                let pct = pct.map_or(String::new(), |p| format!("  {p:5.1}% of bandwidth"));
                writeln!(
                    out,
                    "  {:34} {:8.1} ms  (min {:.1}, max {:.1})  {:7.1} Mpixel/s{pct}{gpu}",
                    format!("{name} {variant}"),
                    s.median_ms,
                    s.min_ms,
                    s.max_ms,
                    mpix
                )?;
            }
            results.push(json!({
                "workload": name, "variant": variant, "width": w, "height": h,
                "median_ms": s.median_ms, "min_ms": s.min_ms, "max_ms": s.max_ms,
                "mpix_per_s": mpix, "gpu_median_ms": s.gpu_median_ms,
                "bytes": bytes, "pct_of_bandwidth": pct,
            }));
        }
    }
    if a.json {
        let v = json!({
            "backend": backend.name(),
            "model": a.model.name(),
            "adapter": backend.gpu_context().map(|c| c.adapter().to_string()),
            "runs": runs,
            "timing": "end to end per call: upload, compute, readback",
            "gpu_timing": gpu_timing_source(&backend),
            "bandwidth_gbs": bandwidth.map(|bw| bw.best_gbs()),
            "bandwidth": bandwidth.map(|bw| json!({
                "method": bw.method,
                "copy_gbs": bw.copy_gbs, "triad_gbs": bw.triad_gbs,
                "bytes_per_array": bw.elements * 4,
            })),
            "pct_of_bandwidth_time": if backend.is_gpu() { "gpu_median_ms (the compute passes; median_ms where absent)" } else { "median_ms" },
            "bytes": "source read once + LUT read (8 bytes per output pixel) + output written once",
            "results": results,
        });
        serde_json::to_writer_pretty(&mut out, &v)?;
        writeln!(out)?;
    }
    Ok(())
}
