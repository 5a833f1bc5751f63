//! Many image files through one [`Undistorter`]: a three-stage pipeline (decode threads, the
//! engine on the calling thread, encode threads) that keeps going past bad files, reports
//! each finished file through a callback and returns the failures in input order.
//!
//! ```no_run
//! use omniwarp::batch::{self, BatchJob, BatchOptions, Event};
//! use omniwarp::{Engine, Projection, SampleOptions, Undistorter, View};
//! let model = omniwarp::io::read_camera("calib_results.txt")?; // any supported format
//! let view = View::perspective_sf(4.0, model.width(), model.height())?;
//! let plan = Undistorter::new(Engine::auto(), model, view, Projection::Invpol, SampleOptions::default())?;
//! let jobs = vec![BatchJob::new("in/a.jpg", "out/a.png"), BatchJob::new("in/b.jpg", "out/b.png")];
//! let failures = batch::run(&plan, &jobs, &BatchOptions::default(), |p| {
//!     if let Event::Written = p.event {
//!         println!("[{}/{}] {}", p.done, p.total, p.job.output.display());
//!     }
//! });
//! for f in &failures {
//!     eprintln!("{}: {}", f.input.display(), f.error);
//! }
//! # Ok::<(), omniwarp::Error>(())
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::sync_channel;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::image::ImageBuf;
use crate::io::image::{Decoded, FileLayout, ReadOptions};

use super::plan::Undistorter;

mod inputs;
pub use inputs::{
    expand_inputs, is_image_name, is_pattern, plan_outputs, InputFailure, IMAGE_EXTENSIONS,
};

/// The file format of the outputs a batch names (`NAME.png`, `NAME.jpg`, `NAME.tiff`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum OutputFormat {
    /// Lossless, 8 or 16 bits, gray, RGB or RGBA.
    #[default]
    Png,
    /// 8-bit gray or RGB only (16-bit or alpha images fail, listed).
    Jpeg,
    /// Lossless, 8 or 16 bits, gray, RGB or RGBA.
    Tiff,
}

crate::names::spelled_enum!(OutputFormat, "output format", {
    Png => "png",
    Jpeg => "jpeg" | "jpg",
    Tiff => "tiff" | "tif",
});

impl OutputFormat {
    /// The extension of the output names.
    pub const fn extension(self) -> &'static str {
        match self {
            OutputFormat::Png => "png",
            OutputFormat::Jpeg => "jpg",
            OutputFormat::Tiff => "tiff",
        }
    }

    /// The `image` crate's format (what [`crate::io::image::format_for`] tells from a name).
    pub const fn image_format(self) -> ::image::ImageFormat {
        match self {
            OutputFormat::Png => ::image::ImageFormat::Png,
            OutputFormat::Jpeg => ::image::ImageFormat::Jpeg,
            OutputFormat::Tiff => ::image::ImageFormat::Tiff,
        }
    }
}

/// Decoded or undistorted images waiting between two stages, per queue.
pub const QUEUE_DEPTH: usize = 2;

/// Most decode (and, separately, encode) threads: enough to keep one GPU busy with
/// camera-sized images, few enough to bound memory (each thread holds one image).
pub const MAX_CODEC_THREADS: usize = 4;

/// One image file to undistort and the file to write (its extension picks the format).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BatchJob {
    /// The fisheye image (PNG, JPEG, TIFF).
    pub input: PathBuf,
    /// The output image; written whole or not at all.
    pub output: PathBuf,
}

impl BatchJob {
    /// A job from its two paths.
    pub fn new(input: impl Into<PathBuf>, output: impl Into<PathBuf>) -> Self {
        BatchJob {
            input: input.into(),
            output: output.into(),
        }
    }
}

/// How a batch reads its inputs.
#[derive(Debug, Clone, Default)]
pub struct BatchOptions {
    /// How damaged input files are treated.
    pub read: ReadOptions,
    /// The calibration's file, named in the message about an image of another size.
    pub calib: Option<PathBuf>,
    /// Decode threads (and as many encode threads); `None`: half the cores, 1 to
    /// [`MAX_CODEC_THREADS`].
    pub codec_threads: Option<usize>,
}

/// What happened to one job, as the progress callback sees it.
#[derive(Debug)]
pub enum Event<'a> {
    /// The input was decoded with a warning (a damaged file read with
    /// [`ReadOptions::allow_truncated`]); the job goes on.
    Warning(&'a str),
    /// The output was written.
    Written,
    /// The job failed (it is also among the returned failures).
    Failed(&'a Error),
}

/// One progress report: the job, and how far the batch is.
#[derive(Debug)]
pub struct Progress<'a> {
    /// The job's index in the batch.
    pub index: usize,
    /// The job.
    pub job: &'a BatchJob,
    /// Jobs finished (written or failed) so far, this one included when it just finished.
    pub done: usize,
    /// Jobs in the batch.
    pub total: usize,
    /// What happened.
    pub event: Event<'a>,
}

/// A job that failed and why.
#[derive(Debug)]
pub struct BatchFailure {
    /// The job's index in the batch.
    pub index: usize,
    /// The job's input.
    pub input: PathBuf,
    /// Why it failed.
    pub error: Error,
}

/// Checks that the decoded `image` of `input` is one of `model`'s camera (its size), with
/// the calibration's file `calib` in the message when given: an [`Error::BadFile`] naming
/// `input`.
pub fn check_input(
    model: &Camera,
    input: &Path,
    image: &ImageBuf,
    calib: Option<&Path>,
) -> Result<()> {
    let m = model;
    if (image.width, image.height) == (m.width(), m.height()) {
        return Ok(());
    }
    let calib = calib.map_or(String::new(), |c| format!(" {}", c.display()));
    Err(Error::BadFile {
        path: input.to_path_buf(),
        msg: format!(
            "the image is {}x{} but the calibration{calib} is for {}x{} images",
            image.width,
            image.height,
            m.width(),
            m.height()
        ),
    })
}

/// Serialises the callback and counts finished jobs, so `done` grows by one per report.
struct Reporter<'j, F> {
    total: usize,
    jobs: &'j [BatchJob],
    state: Mutex<(usize, F)>,
    failures: Mutex<Vec<BatchFailure>>,
}

impl<F: FnMut(&Progress<'_>)> Reporter<'_, F> {
    fn warn(&self, index: usize, message: &str) {
        let mut state = self.state.lock().unwrap_or_else(|p| p.into_inner());
        let done = state.0;
        (state.1)(&Progress {
            index,
            job: &self.jobs[index],
            done,
            total: self.total,
            event: Event::Warning(message),
        });
    }

    fn finish(&self, index: usize, result: Result<()>) {
        {
            let mut state = self.state.lock().unwrap_or_else(|p| p.into_inner());
            state.0 += 1;
            let done = state.0;
            let event = match &result {
                Ok(()) => Event::Written,
                Err(e) => Event::Failed(e),
            };
            (state.1)(&Progress {
                index,
                job: &self.jobs[index],
                done,
                total: self.total,
                event,
            });
        }
        if let Err(error) = result {
            self.failures
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .push(BatchFailure {
                    index,
                    input: self.jobs[index].input.clone(),
                    error,
                });
        }
    }
}

/// Reads `job`'s input and checks it against the plan, reporting a decode warning first.
fn decode<F: FnMut(&Progress<'_>)>(
    plan: &Undistorter,
    opts: &BatchOptions,
    reporter: &Reporter<'_, F>,
    index: usize,
) -> Result<Decoded> {
    let input = &reporter.jobs[index].input;
    let d = crate::io::image::read_with(input, &opts.read)?;
    if let Some(w) = &d.warning {
        reporter.warn(index, w);
    }
    check_input(plan.model(), input, &d.image, opts.calib.as_deref())?;
    Ok(d)
}

/// Where a batch's time went: each stage's time summed over the threads that ran it (decode
/// and encode run on [`BatchOptions::codec_threads`] threads each, the warp on the calling
/// thread), and the batch's wall-clock time.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StageTimes {
    /// Reading and decoding the inputs (and checking their size).
    pub decode: Duration,
    /// Undistorting them ([`Undistorter::run`]).
    pub warp: Duration,
    /// Encoding and writing the outputs.
    pub encode: Duration,
    /// From the start of the batch to its end.
    pub wall: Duration,
}

/// Adds the time `f` takes to `total` (nanoseconds).
fn timed<T>(total: &AtomicU64, f: impl FnOnce() -> T) -> T {
    let t = Instant::now();
    let r = f();
    let ns = u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX);
    total.fetch_add(ns, Ordering::Relaxed);
    r
}

/// Undistorts every job through `plan`, decoding and encoding on worker threads while the
/// engine works on the calling thread: image N+1 is decoded while N is undistorted and N-1
/// encoded. `progress` is called (from any of the threads, one call at a time) for each
/// decode warning and once for each finished job. Returns the failures in input order; a
/// failed job writes nothing.
pub fn run<F>(
    plan: &Undistorter,
    jobs: &[BatchJob],
    opts: &BatchOptions,
    progress: F,
) -> Vec<BatchFailure>
where
    F: FnMut(&Progress<'_>) + Send,
{
    run_timed(plan, jobs, opts, progress).0
}

/// [`run`], also returning where the time went.
pub fn run_timed<F>(
    plan: &Undistorter,
    jobs: &[BatchJob],
    opts: &BatchOptions,
    progress: F,
) -> (Vec<BatchFailure>, StageTimes)
where
    F: FnMut(&Progress<'_>) + Send,
{
    let started = Instant::now();
    let (decode_ns, warp_ns, encode_ns) = (AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0));
    let threads = opts
        .codec_threads
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map_or(1, |n| n.get() / 2)
                .clamp(1, MAX_CODEC_THREADS)
        })
        .max(1)
        .min(jobs.len());
    let reporter = Reporter {
        total: jobs.len(),
        jobs,
        state: Mutex::new((0, progress)),
        failures: Mutex::new(Vec::new()),
    };
    let next = AtomicUsize::new(0);
    let (warped_tx, warped_rx) = sync_channel::<(usize, ImageBuf, FileLayout)>(QUEUE_DEPTH);
    let warped_rx = Mutex::new(warped_rx);
    std::thread::scope(|s| {
        let (decoded_tx, decoded_rx) = sync_channel::<(usize, Result<Decoded>)>(QUEUE_DEPTH);
        for _ in 0..threads {
            let (tx, next, reporter, decode_ns) =
                (decoded_tx.clone(), &next, &reporter, &decode_ns);
            s.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= jobs.len() {
                    break;
                }
                let decoded = timed(decode_ns, || decode(plan, opts, reporter, i));
                if tx.send((i, decoded)).is_err() {
                    break;
                }
            });
        }
        drop(decoded_tx);
        for _ in 0..threads {
            let (rx, reporter, encode_ns) = (&warped_rx, &reporter, &encode_ns);
            s.spawn(move || loop {
                let msg = rx.lock().unwrap_or_else(|p| p.into_inner()).recv();
                let Ok((i, img, layout)) = msg else { break };
                let written = timed(encode_ns, || {
                    crate::io::image::write_as(&img, &jobs[i].output, layout)
                });
                reporter.finish(i, written);
            });
        }
        for (i, src) in decoded_rx {
            let warped = timed(&warp_ns, || {
                src.and_then(|src| Ok((plan.run(&src.image)?, src.layout)))
            });
            match warped {
                Ok((img, layout)) => {
                    if warped_tx.send((i, img, layout)).is_err() {
                        break;
                    }
                }
                Err(e) => reporter.finish(i, Err(e)),
            }
        }
        drop(warped_tx);
    });
    let mut failures = reporter
        .failures
        .into_inner()
        .unwrap_or_else(|p| p.into_inner());
    failures.sort_by_key(|f| f.index);
    let times = StageTimes {
        decode: Duration::from_nanos(decode_ns.into_inner()),
        warp: Duration::from_nanos(warp_ns.into_inner()),
        encode: Duration::from_nanos(encode_ns.into_inner()),
        wall: started.elapsed(),
    };
    (failures, times)
}
