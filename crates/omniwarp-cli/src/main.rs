//! The omniwarp command-line tool: thin argument parsing over the library.
//!
//! Exit status: 0 on success, 2 for bad usage (clap), 1 for bad input data or a runtime
//! failure, always with one `error: ...` line on stderr (a batch lists one per failed file).
//! Never a panic.

mod batch;
mod bench;
mod calib;
mod convert;
mod demo;
mod info;
mod points;
mod rig;
mod serve;
mod stream;
mod viewargs;
mod warp;

use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use omniwarp::EngineChoice;

/// Undistort fisheye and omnidirectional (OCamCalib) images on the GPU.
#[derive(Debug, Parser)]
#[command(name = "omniwarp", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fit a calibration into another camera model and write it in any format, with the error
    /// report of the written file; --rig: a Kalibr camchain to a rig file and back.
    Convert(convert::ConvertArgs),
    /// Print a calibration's model, size, parameters, field of view and round-trip errors.
    Info(info::InfoArgs),
    /// Pixels to rays: reads `row,col` CSV lines on stdin (`u,v` with --axes opencv), writes
    /// unit rays `x,y,z`.
    Cam2world(points::Cam2worldArgs),
    /// Rays to pixels: reads `X,Y,Z` CSV lines on stdin, writes `row,col` (`u,v` with --axes
    /// opencv; `nan,nan` where the lens cannot see the ray).
    World2cam(points::World2camArgs),
    /// Write the remap LUT of a view as a float32 .npy (H, W, 2): mapx, mapy.
    Lut(warp::LutArgs),
    /// Undistort fisheye images into a perspective view (one file, or many into --out-dir).
    Undistort(warp::UndistortArgs),
    /// Sample an image through a LUT .npy.
    Remap(warp::RemapArgs),
    /// Undistort a stream of raw frames (stdin -> stdout, as ffmpeg's rawvideo), the view
    /// turned along a pose path frame by frame.
    Stream(stream::StreamArgs),
    /// Compose a multi-camera rig's images into a bird's-eye view or a surround panorama.
    Rig(rig::RigArgs),
    /// List the GPU adapters this machine offers.
    Devices,
    /// Time the standard workloads (LUT, remap, fused undistortion, ...) on this machine.
    Bench(bench::BenchArgs),
    /// Run the main job on the bundled sample calibration and image; writes ./omniwarp-demo/.
    Demo(demo::DemoArgs),
    /// Serve undistortion over HTTP: cameras from a calibration directory, images in,
    /// undistorted images or LUTs out.
    Serve(serve::ServeArgs),
}

/// The help of every `--backend`.
pub const BACKEND_HELP: &str = "Where the work runs: auto (a hardware GPU when there is one, \
     else the native CPU path, with one warning line when there is no adapter at all; a \
     software adapter such as lavapipe is skipped quietly), gpu (the GPU, an error when there \
     is none; software adapters included), cpu (the f64 CPU reference), native (the native CPU \
     fast path: f32, every core)";

/// The errors were already printed (a batch lists its failures): exit 1 with nothing more.
#[derive(Debug)]
pub struct Reported;

impl std::fmt::Display for Reported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("errors reported above")
    }
}

impl std::error::Error for Reported {}

/// Points Mesa at a private runtime directory when `XDG_RUNTIME_DIR` is unusable (see
/// [`omniwarp::gpu::use_private_runtime_dir`]); called before any thread starts.
pub fn quiet_gpu_env() {
    omniwarp::gpu::use_private_runtime_dir();
}

/// Opens `backend` ([`omniwarp::Engine::open_with_reason`]); `auto` prints one warning line
/// when no adapter could be opened at all.
pub fn open_backend(backend: EngineChoice) -> anyhow::Result<omniwarp::Engine> {
    if matches!(backend, EngineChoice::Gpu | EngineChoice::Auto) {
        quiet_gpu_env();
    }
    let opened = omniwarp::Engine::open_with_reason(backend)?;
    if let Some(e) = opened.no_gpu {
        eprintln!("warning: {e}; using the native CPU backend");
    }
    Ok(opened.engine)
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Info(a) => info::run(a),
        Command::Convert(a) => convert::run(a),
        Command::Cam2world(a) => points::cam2world(a),
        Command::World2cam(a) => points::world2cam(a),
        Command::Devices => {
            quiet_gpu_env();
            let list = omniwarp::gpu::list_adapters();
            let mut out = std::io::stdout().lock();
            if list.is_empty() {
                writeln!(out, "no adapters ({})", omniwarp::gpu::NO_ADAPTER_HINT)?;
            }
            for (i, a) in list.iter().enumerate() {
                writeln!(out, "{i}: {a}  driver: {}", a.driver)?;
            }
            Ok(())
        }
        Command::Demo(a) => demo::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Lut(a) => warp::lut(a),
        Command::Undistort(a) => warp::undistort(a),
        Command::Remap(a) => warp::remap(a),
        Command::Stream(a) => stream::run(a),
        Command::Serve(a) => serve::run(a),
        Command::Rig(a) => rig::run(a),
    }
}

/// A usage error found after parsing (conflicting or irrelevant options): exit status 2.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// A [`UsageError`] as the command's error.
pub fn usage(msg: impl Into<String>) -> anyhow::Error {
    UsageError(msg.into()).into()
}

/// True when the error is only a closed stdout (e.g. piping into `head`): not a failure.
fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        let pipe = std::io::ErrorKind::BrokenPipe;
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == pipe)
            || c.downcast_ref::<serde_json::Error>()
                .is_some_and(|j| j.io_error_kind() == Some(pipe))
    })
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Usage errors exit 2, --help and --version 0, as clap decides; a usage error echoes
        // at most ~80 characters of any bad token.
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            eprint!("{}", omniwarp::error::clip(&e.to_string()));
            return ExitCode::from(e.exit_code().clamp(0, 255) as u8);
        }
    };
    // A panic is a bug; report it in the same one-line form instead of exit 101.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let at = info
            .location()
            .map(|l| format!(" at {l}"))
            .unwrap_or_default();
        eprintln!("error: internal error (a bug in omniwarp, please report it){at}: {msg}");
    }));
    match std::panic::catch_unwind(|| run(cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Ok(Err(e)) if e.is::<Reported>() => ExitCode::from(1),
        Ok(Err(e)) if e.is::<UsageError>() => {
            eprintln!("error: {}", omniwarp::error::clip(&e.to_string()));
            ExitCode::from(2)
        }
        Ok(Err(e)) => {
            let msg = format!("{e:#}").replace('\n', " ");
            eprintln!("error: {}", omniwarp::error::clip(&msg));
            ExitCode::from(1)
        }
        Err(_) => ExitCode::from(1),
    }
}
