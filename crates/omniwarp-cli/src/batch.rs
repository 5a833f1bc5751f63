//! `undistort` over many images: inputs (files, directories, glob patterns) to a plan of
//! outputs, then the library's three-stage pipeline ([`omniwarp::batch`]) with progress on
//! stderr, the failures listed at the end.

use std::collections::{HashMap, HashSet};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::bail;
use clap::ValueEnum;
use indicatif::{ProgressBar, ProgressStyle};
use omniwarp::batch::{BatchJob, BatchOptions, Event};
use omniwarp::io::image::{Decoded, ReadOptions};
use omniwarp::{OcamModel, Undistorter};

/// Output file format of names that omniwarp chooses (`--out-dir`, or the default name).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum FormatArg {
    /// Lossless, 8 or 16 bits, gray, RGB or RGBA.
    #[default]
    Png,
    /// 8-bit gray or RGB only (16-bit or alpha images fail, listed).
    #[value(alias = "jpg")]
    Jpeg,
    /// Lossless, 8 or 16 bits, gray, RGB or RGBA.
    #[value(alias = "tif")]
    Tiff,
}

impl FormatArg {
    /// The extension of output names.
    pub fn extension(self) -> &'static str {
        match self {
            FormatArg::Png => "png",
            FormatArg::Jpeg => "jpg",
            FormatArg::Tiff => "tiff",
        }
    }

    /// The `image` crate's format.
    pub fn image_format(self) -> image::ImageFormat {
        match self {
            FormatArg::Png => image::ImageFormat::Png,
            FormatArg::Jpeg => image::ImageFormat::Jpeg,
            FormatArg::Tiff => image::ImageFormat::Tiff,
        }
    }
}

/// File extensions a directory or pattern picks up (compared case-insensitively).
const IMAGE_EXTENSIONS: [&str; 5] = ["png", "jpg", "jpeg", "tif", "tiff"];

fn is_image_name(path: &Path) -> bool {
    path.extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.as_str()))
}

/// True for an argument that is neither an existing path nor a plain name: a glob pattern.
pub fn is_pattern(arg: &Path) -> bool {
    !arg.exists() && arg.to_string_lossy().contains(['*', '?', '['])
}

/// One input that failed, printed at the end as `error: PATH: reason`.
#[derive(Debug)]
pub struct Failure {
    path: PathBuf,
    reason: String,
}

impl Failure {
    fn new(path: &Path, reason: impl std::fmt::Display) -> Self {
        // Library errors about the input already start with its path: say it once.
        let reason = reason.to_string();
        let prefix = format!("{}: ", path.display());
        let reason = reason
            .strip_prefix(&prefix)
            .map_or(reason.clone(), str::to_string);
        Failure {
            path: path.to_path_buf(),
            reason,
        }
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.reason)
    }
}

/// The images of `dir` (directly inside, by extension), sorted.
fn list_dir(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let path = entry?.path();
        if path.is_file() && is_image_name(&path) {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// The image files matching a glob pattern, sorted.
fn list_pattern(pattern: &Path) -> Result<Vec<PathBuf>, String> {
    let text = pattern
        .to_str()
        .ok_or("the pattern is not valid UTF-8".to_string())?;
    let paths = glob::glob(text).map_err(|e| format!("not a valid pattern: {e}"))?;
    let mut files = Vec::new();
    for p in paths {
        let p = p.map_err(|e| format!("cannot read {}", e.path().display()))?;
        if p.is_file() && is_image_name(&p) {
            files.push(p);
        }
    }
    files.sort();
    Ok(files)
}

/// Every image the arguments name, in argument order (directories and patterns sorted),
/// each once; arguments that name no image are failures.
pub fn expand_inputs(args: &[PathBuf]) -> (Vec<PathBuf>, Vec<Failure>) {
    let (mut files, mut failures) = (Vec::new(), Vec::new());
    for arg in args {
        if arg.is_dir() {
            match list_dir(arg) {
                Ok(list) if list.is_empty() => failures.push(Failure::new(
                    arg,
                    "no .png, .jpg, .jpeg, .tif or .tiff file in this directory",
                )),
                Ok(list) => files.extend(list),
                Err(e) => failures.push(Failure::new(arg, format!("cannot list: {e}"))),
            }
        } else if is_pattern(arg) {
            match list_pattern(arg) {
                Ok(list) if list.is_empty() => failures.push(Failure::new(
                    arg,
                    "the pattern matches no .png, .jpg, .jpeg, .tif or .tiff file",
                )),
                Ok(list) => files.extend(list),
                Err(e) => failures.push(Failure::new(arg, e)),
            }
        } else if let Err(e) = std::fs::metadata(arg) {
            failures.push(Failure::new(arg, format!("cannot read: {e}")));
        } else {
            files.push(arg.clone());
        }
    }
    let mut seen = HashSet::new();
    files.retain(|f| seen.insert(std::fs::canonicalize(f).unwrap_or_else(|_| f.clone())));
    (files, failures)
}

/// The names by which a path may be reached: as resolved, and with only its folder resolved
/// (a symlink itself, which a rename would replace).
fn identities(path: &Path) -> Vec<PathBuf> {
    let mut ids = vec![std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())];
    if let (Some(dir), Some(name)) = (path.parent(), path.file_name()) {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = std::fs::canonicalize(dir) {
            ids.push(d.join(name));
        }
    }
    ids
}

/// Output names that the file system may treat as one file.
fn collision_key(path: PathBuf) -> PathBuf {
    if cfg!(any(windows, target_os = "macos")) {
        PathBuf::from(path.to_string_lossy().to_lowercase())
    } else {
        path
    }
}

/// The outputs of `inputs` in `out_dir` (`NAME.EXT`). An output that would replace an input
/// (or `protected`) is a failure of that input; two inputs with the same output are an error
/// before any work starts.
pub fn plan(
    inputs: Vec<PathBuf>,
    out_dir: &Path,
    format: FormatArg,
    protected: &[&Path],
) -> anyhow::Result<(Vec<BatchJob>, Vec<Failure>)> {
    let keep: HashSet<PathBuf> = inputs
        .iter()
        .map(PathBuf::as_path)
        .chain(protected.iter().copied())
        .flat_map(identities)
        .collect();
    let dir_key = std::fs::canonicalize(out_dir).unwrap_or_else(|_| out_dir.to_path_buf());
    let (mut jobs, mut failures) = (Vec::new(), Vec::new());
    let mut by_output: HashMap<PathBuf, &Path> = HashMap::new();
    let mut collisions = Vec::new();
    for input in &inputs {
        let Some(stem) = input.file_stem() else {
            failures.push(Failure::new(input, "has no file name"));
            continue;
        };
        let mut name = stem.to_os_string();
        name.push(".");
        name.push(format.extension());
        let output = out_dir.join(&name);
        if keep.contains(&dir_key.join(&name)) {
            failures.push(Failure::new(
                input,
                format!(
                    "{}: the output would overwrite an input; choose another --out-dir or --format",
                    output.display()
                ),
            ));
            continue;
        }
        match by_output.get(&collision_key(dir_key.join(&name))) {
            Some(first) => collisions.push(format!(
                "{} would be written from both {} and {}",
                output.display(),
                first.display(),
                input.display()
            )),
            None => {
                by_output.insert(collision_key(dir_key.join(&name)), input);
                jobs.push(BatchJob::new(input.clone(), output));
            }
        }
    }
    if let Some(first) = collisions.first() {
        let more = match collisions.len() - 1 {
            0 => String::new(),
            n => format!(" (and {n} more outputs named twice)"),
        };
        bail!("{first}{more}; nothing was written (rename the inputs or run them separately)");
    }
    Ok((jobs, failures))
}

/// Reads an image (printing the warning of a damaged file read anyway) and checks that it is
/// one of `model`'s camera.
pub fn read_for(
    input: &Path,
    model: &OcamModel,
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
pub fn run(plan: &Undistorter, jobs: &[BatchJob], calib: &Path, read: ReadOptions) -> Vec<Failure> {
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
    let failures = omniwarp::batch::run(plan, jobs, &opts, |p| {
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
    failures
        .into_iter()
        .map(|f| Failure::new(&f.input, one_line(f.error)))
        .collect()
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
