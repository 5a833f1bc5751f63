//! `omniwarp stream`: raw frames on stdin, undistorted raw frames on stdout, the view turned
//! along a pose path frame by frame ([`omniwarp::realtime::pipe`]: a reader and a writer thread
//! around the frame loop).

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};
use omniwarp::image::PixelFormat;
use omniwarp::realtime::pipe::pipe;
use omniwarp::realtime::{frame_time, FrameLoop, FrameLoopConfig, InputError, LoopMode, PipeError};
use omniwarp::realtime::{PosePath, MAX_DEPTH};

use crate::viewargs::ViewArgs;
use crate::warp::{parse_size, SampleArgs, Size};
use crate::{open_backend, usage, UsageError};
use omniwarp::EngineChoice;

/// Raw pixel formats, named as ffmpeg's `-pix_fmt`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, Default)]
pub enum PixFmt {
    /// 8-bit gray, 1 byte per pixel.
    Gray,
    /// 8-bit RGB, 3 bytes per pixel.
    #[default]
    Rgb24,
    /// 8-bit RGBA, 4 bytes per pixel.
    Rgba,
}

impl From<PixFmt> for PixelFormat {
    fn from(p: PixFmt) -> Self {
        match p {
            PixFmt::Gray => PixelFormat::Gray8,
            PixFmt::Rgb24 => PixelFormat::Rgb8,
            PixFmt::Rgba => PixelFormat::Rgba8,
        }
    }
}

/// Arguments of `omniwarp stream`.
#[derive(Debug, Args)]
#[command(
    mut_arg("size", |a| a
        .long("out-size")
        .help("Output size WxH (width x height); default: the frame size")),
    // One view per frame, no side files: hidden here (and refused if given).
    mut_arg("faces", |a| a.hide(true)),
    mut_arg("mask_out", |a| a.hide(true)),
    mut_arg("view_json", |a| a.hide(true)),
    after_help = "\
Reads raw frames (rows top to bottom, pixels packed, no header: what `ffmpeg -f rawvideo \
-pix_fmt rgb24 -` writes) from stdin and writes undistorted raw frames of the same pixel format \
to stdout, nothing else. Frame n (0-based) is shown at time n / --fps through the pose path: the \
path's orientation (--path keyframes, or --pan-rate) turns the view, applied before the fixed \
--yaw/--pitch/--roll/--rotvec rotation (so --pan-rate adds to the yaw). The stream ends cleanly \
at the end of input; a short last frame is an error naming its (0-based) number. \
Example: ffmpeg -i in.mp4 -f rawvideo -pix_fmt rgb24 - | omniwarp stream --calib calib.txt \
--pan-rate 10 --out-size 960x540 | ffplay -f rawvideo -pixel_format rgb24 -video_size 960x540 -"
)]
pub struct StreamArgs {
    #[command(flatten)]
    calib: crate::calib::CalibArgs,
    /// Input frame size WxH; default: the calibration's. A size of the calibration's aspect
    /// ratio uses the calibration scaled to it.
    #[arg(id = "frame_size", long = "size", value_name = "WxH", value_parser = parse_size)]
    frame_size: Option<Size>,
    /// Pixel format of the input and output frames (ffmpeg's -pix_fmt names).
    #[arg(long, value_enum, default_value_t)]
    pix_fmt: PixFmt,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    sample: SampleArgs,
    /// Keyframes of the virtual camera's orientation (CSV with a header `t,yaw,pitch,roll`,
    /// `t,rx,ry,rz` or `t,rx,ry,rz,tx,ty,tz`; see the README), interpolated on SO3 / SE3.
    #[arg(long, value_name = "FILE.csv", conflicts_with = "pan_rate")]
    path: Option<PathBuf>,
    /// Pan at a constant rate, degrees per second (> 0 turns left).
    #[arg(long, value_name = "DEG/S", allow_hyphen_values = true)]
    pan_rate: Option<f64>,
    /// Frame rate of the input, for the frame times of the pose path.
    #[arg(long, value_name = "FPS", default_value_t = 30.0)]
    fps: f64,
    /// How each frame is mapped: fused (the fused kernel, mapping and sampling in one pass, no
    /// LUT) or lut (regenerate the LUT every frame, then remap through it).
    #[arg(long, value_parser = crate::warp::choice::<LoopMode>(), default_value_t)]
    mode: LoopMode,
    /// Frames in flight on the GPU (1 to 3).
    #[arg(long, value_name = "N", default_value_t = 2)]
    depth: usize,
    #[arg(long, help = crate::BACKEND_HELP, value_parser = crate::warp::choice::<EngineChoice>(), default_value_t)]
    backend: EngineChoice,
    /// A summary (frames, frames/s) on stderr at the end.
    #[arg(short, long)]
    verbose: bool,
}

pub fn run(mut a: StreamArgs) -> anyhow::Result<()> {
    if a.view.side_outputs().any() {
        return Err(usage("--mask-out and --view-json do not apply to stream"));
    }
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return Err(usage(format!("--fps {}: must be > 0", a.fps)));
    }
    if !(1..=MAX_DEPTH).contains(&a.depth) {
        return Err(usage(format!(
            "--depth {}: must be 1 to {MAX_DEPTH}",
            a.depth
        )));
    }
    let path = match (&a.path, a.pan_rate) {
        (Some(p), _) => Some(omniwarp::io::pose_csv::read(p)?),
        (None, Some(rate)) => {
            Some(PosePath::pan_rate(rate).map_err(|e| UsageError(e.to_string()))?)
        }
        (None, None) => None,
    };
    let model = omniwarp::realtime::camera_for_frames(a.calib.load()?, a.frame_size)
        .map_err(crate::viewargs::usage_if_spec)?;
    a.view.default_size(model.width(), model.height());
    let mut views = a.view.views(&model)?;
    if views.len() != 1 {
        return Err(usage(
            "--faces does not apply to stream (one view per frame)",
        ));
    }
    let (_, view) = views.remove(0);
    let format = PixelFormat::from(a.pix_fmt);
    let mut config = FrameLoopConfig::new(&model, &view, format);
    config.projection = a.view.projection(&model)?;
    config.sample = a.sample.options()?;
    crate::warp::check_fill(&config.sample, format)?;
    config.depth = a.depth;
    config.mode = a.mode;
    let backend = open_backend(a.backend)?;
    let mut frames = FrameLoop::new(&backend, &config)?;

    let (fw, fh) = (model.width(), model.height());
    let started = Instant::now();
    let base = view.rotation;
    let rotation_at = |n| match &path {
        Some(p) => p.rotation_at(frame_time(n, a.fps)) * base,
        None => base,
    };
    let piped = match pipe(
        &mut frames,
        std::io::stdin(),
        std::io::stdout(),
        rotation_at,
    ) {
        Ok(piped) => piped,
        Err(PipeError::Write { index, error }) => {
            return Err(
                anyhow::Error::new(error).context(format!("writing frame {index} to stdout"))
            )
        }
        Err(PipeError::Flush(e)) => return Err(anyhow::Error::new(e).context("flushing stdout")),
        Err(PipeError::Frame(e)) => return Err(e.into()),
        Err(e) => return Err(e.into()),
    };
    let written = piped.written;
    if a.verbose {
        let s = started.elapsed().as_secs_f64();
        eprintln!(
            "stream: {written} frames {fw}x{fh} -> {}x{} {:?} ({:?} mode) on {} in {s:.2} s: {:.2} frames/s",
            view.width,
            view.height,
            a.pix_fmt,
            config.mode,
            backend.name(),
            written as f64 / s.max(1e-9)
        );
    }
    match piped.input {
        None => Ok(()),
        Some(InputError::Short { index, got, want }) => Err(anyhow::anyhow!(
            "frame {index} (0-based) is short: got {got} of {want} bytes ({fw}x{fh} {:?}) \
             before the input ended",
            a.pix_fmt
        )),
        Some(InputError::Read { index, error }) => {
            Err(anyhow::Error::new(error).context(format!("reading frame {index} from stdin")))
        }
    }
}
