//! `undistort` over many images: inputs (files, directories, glob patterns) to a plan of
//! outputs, then the library's three-stage pipeline ([`omniwarp::batch`]) with progress on
//! stderr, the failures listed at the end.

use std::io::IsTerminal;
use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use omniwarp::batch::{BatchJob, BatchOptions, Event, StageTimes};
use omniwarp::io::image::{Decoded, ReadOptions};
use omniwarp::{Camera, Undistorter};

/// One input that failed, printed at the end as `error: PATH: reason`.
pub use omniwarp::batch::InputFailure as Failure;

/// Reads an image (printing the warning of a damaged file read anyway) and checks that it is
/// one of `model`'s camera.
pub fn read_for(
    input: &Path,
    model: &Camera,
    calib: &Path,
    read: &ReadOptions,
) -> anyhow::Result<Decoded> {
    let src = crate::warp::read_image(input, read)?;
    omniwarp::batch::check_input(model, input, &src.image, Some(calib))?;
    Ok(src)
}

/// A library error as the CLI prints it: its chain on one line.
fn one_line(e: omniwarp::Error) -> String {
    format!("{:#}", anyhow::Error::from(e)).replace('\n', " ")
}

/// Undistorts every job through `plan` (the library's decode / warp / encode pipeline),
/// printing progress: a bar on a terminal, else one line per finished image, and each
/// decode warning as one `warning:` line. Returns the failures in input order.
///
/// On the GPU each image goes through the fused kernel (no LUT in memory or in transfer); on
/// the CPU the plan computed the LUT once and every image is only resampled, which is what
/// `Engine::undistort` does per image, so the result is identical.
pub fn run(
    plan: &Undistorter,
    jobs: &[BatchJob],
    calib: &Path,
    read: ReadOptions,
) -> (Vec<Failure>, StageTimes) {
    let total = jobs.len();
    let bar = std::io::stderr().is_terminal().then(|| {
        let style = ProgressStyle::with_template(
            "{bar:30} {pos}/{len} [{elapsed} elapsed, {eta} left] {wide_msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar());
        ProgressBar::new(total as u64).with_style(style)
    });
    let opts = BatchOptions {
        read,
        calib: Some(calib.to_path_buf()),
        codec_threads: None,
    };
    let (failures, times) = omniwarp::batch::run_timed(plan, jobs, &opts, |p| {
        let (k, job) = (p.done, p.job);
        let line = match p.event {
            Event::Warning(w) => {
                eprintln!("warning: {}", w.replace('\n', " "));
                return;
            }
            Event::Written => format!(
                "[{k}/{total}] {} -> {}",
                job.input.display(),
                job.output.display()
            ),
            Event::Failed(_) => format!("[{k}/{total}] {}: failed", job.input.display()),
        };
        match &bar {
            Some(bar) => {
                bar.set_message(job.input.display().to_string());
                bar.inc(1);
            }
            None => eprintln!("{line}"),
        }
    });
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let failures = failures
        .into_iter()
        .map(|f| Failure::new(&f.input, one_line(f.error)))
        .collect();
    (failures, times)
}

/// `--timings`: where the batch's time went, one line on stderr.
pub fn print_times(t: &StageTimes) {
    eprintln!(
        "timings: decode {:.2} s, warp {:.2} s, encode {:.2} s (each summed over its threads), \
         wall {:.2} s",
        t.decode.as_secs_f64(),
        t.warp.as_secs_f64(),
        t.encode.as_secs_f64(),
        t.wall.as_secs_f64()
    );
}

/// Prints the summary and the failures (`error: PATH: reason`, one a line) on stderr.
pub fn report(written: usize, failures: &[Failure], out_dir: &Path, started: Instant) {
    eprintln!(
        "{written} written to {}, {} failed, in {:.1} s",
        out_dir.display(),
        failures.len(),
        started.elapsed().as_secs_f64()
    );
    for f in failures {
        eprintln!("error: {}", f.to_string().replace('\n', " "));
    }
}
