//! `lut`, `undistort` and `remap`: views, sampling options and backends from the command line.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use omniwarp::image::{Border, Interp, PixelFormat, SampleOptions};
use omniwarp::io::image::{Decoded, ReadOptions};
use omniwarp::{Engine, Undistorter};

use crate::batch;
use crate::calib::CalibArgs;
use crate::viewargs::{usage_if_spec, ViewArgs};
use crate::{open_backend, usage, Reported, BACKEND_HELP};
use omniwarp::batch::OutputFormat;
use omniwarp::io::outputs::{check_outputs, suffixed};
use omniwarp::EngineChoice;

/// `WxH`, width first, as in ffmpeg and ImageMagick (the library's [`omniwarp::image::Size`]).
pub use omniwarp::image::Size;

/// `--size WxH` (clap value parser).
pub fn parse_size(s: &str) -> Result<Size, String> {
    Size::parse_message(s)
}

/// A clap value parser for a library enum: exactly its spellings ([`omniwarp::Spelling`]),
/// listed in `--help` and in clap's "possible values" (aliases accepted, not listed), parsed
/// by its `FromStr`.
pub fn choice<T: omniwarp::Spelling>() -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser as _};
    PossibleValuesParser::new(
        T::values()
            .iter()
            .map(|&v| PossibleValue::new(v.spelling()).aliases(v.aliases().iter().copied())),
    )
    .try_map(|s| s.parse::<T>())
}

/// How the source is sampled.
#[derive(Debug, Args)]
pub struct SampleArgs {
    /// Interpolation. `area` averages the source over each output pixel's footprint where the
    /// view minifies (bilinear exactly where it does not): the anti-aliased choice for views
    /// smaller or wider than the fisheye.
    #[arg(long, value_parser = choice::<Interp>(), default_value_t)]
    interp: Interp,
    /// `--interp area`'s bound on the footprint, in source pixels per output pixel (1 to 64):
    /// a view that minifies more takes at most ceil(PX)^2 bicubic samples per pixel (256 at 16).
    #[arg(long, value_name = "PX", default_value_t = omniwarp::footprint::DEFAULT_MAX_FOOTPRINT)]
    max_footprint: f64,
    /// What samples outside the source read: the --fill value, the nearest edge pixel, the
    /// mirror image with the edge repeated (OpenCV BORDER_REFLECT), or the output pixel left
    /// as it was (the fill value on a new output).
    #[arg(long, value_parser = choice::<Border>(), default_value_t)]
    border: Border,
    /// The constant border value in the image's units (0..255 for 8-bit): one value, or one per
    /// channel separated by commas (grey + alpha images take the RGBA form G,G,G,A).
    #[arg(long, value_name = "V", default_value = "0")]
    fill: String,
}

impl SampleArgs {
    pub fn options(&self) -> anyhow::Result<SampleOptions> {
        let max = omniwarp::footprint::MAX_FOOTPRINT;
        if !(1.0..=max).contains(&self.max_footprint) {
            return Err(usage(format!(
                "--max-footprint {}: must be 1 to {max} source pixels",
                self.max_footprint
            )));
        }
        Ok(SampleOptions {
            interp: self.interp,
            border: self.border,
            fill: omniwarp::image::parse_fill(&self.fill).map_err(usage_if_spec)?,
            max_footprint: self.max_footprint,
        })
    }
}

/// Arguments of `omniwarp lut`.
#[derive(Debug, Args)]
pub struct LutArgs {
    #[command(flatten)]
    calib: CalibArgs,
    /// The output .npy: float32 (H, W, 2), [..., 0] = mapx (source column), [..., 1] = mapy
    /// (source row); pixels with no source hold -1e6 in both. A name ending in .exr writes an
    /// STMap instead (float32 OpenEXR, Nuke's and gyroflow's convention): red = (mapx + 0.5) /
    /// source width, green = 1 - (mapy + 0.5) / source height, blue 0, alpha 1 (0 and red =
    /// green = -1e6 where there is no source).
    #[arg(long, value_name = "FILE.npy|FILE.exr")]
    out: PathBuf,
    /// Write the inverse map: for every fisheye pixel (the calibration's size), the output-view
    /// pixel (col, row) it lands on, -1e6 where none (no ray, not in the view, or outside the
    /// output image); exact (f64 on the CPU whatever --backend). --mask-out and --view-json
    /// still describe the view.
    #[arg(long)]
    inverse: bool,
    /// Also write the footprint of each (forward) LUT: float32 (H, W, 2) .npy, per output
    /// pixel the singular values (major, minor) of the mapping's Jacobian from the LUT's
    /// differences, in source pixels per output pixel (> 1: the view minifies there; what
    /// `--interp area` filters over); NaN where there is no source.
    #[arg(long, value_name = "FILE.npy")]
    footprint: Option<PathBuf>,
    #[command(flatten)]
    view: ViewArgs,
    #[arg(long, help = BACKEND_HELP, value_parser = choice::<EngineChoice>(), default_value_t)]
    backend: EngineChoice,
}

/// Arguments of `omniwarp undistort`.
#[derive(Debug, Args)]
#[command(after_help = "\
One INPUT file: written to -o OUTPUT, or next to it as NAME.undistorted.png (--format picks \
the extension). Several inputs, a directory (the .png/.jpg/.jpeg/.tif/.tiff files directly \
inside, sorted) or a quoted glob pattern ('frames/*.jpg') need --out-dir DIR: each image is \
written there as NAME.png (NAME.jpg, NAME.tiff with --format). An input is never overwritten. \
A bad file (unreadable, corrupt, wrong size, unwritable output) does not stop the batch: the \
failures are listed at the end as `error: PATH: reason` and the exit status is 1.")]
pub struct UndistortArgs {
    #[command(flatten)]
    calib: CalibArgs,
    /// Fisheye images (PNG, JPEG, TIFF; 8 or 16 bits, gray or colour), directories of them, or
    /// quoted glob patterns; all of the calibration's size.
    #[arg(value_name = "INPUT", required = true, num_args = 1..)]
    inputs: Vec<PathBuf>,
    /// The output image of a single INPUT (.png, .jpg, .tiff); default INPUT's name with
    /// `.undistorted.png`.
    #[arg(short, long, value_name = "OUTPUT", conflicts_with = "out_dir")]
    output: Option<PathBuf>,
    /// Write every output into DIR (created if missing) as NAME.png (or --format's extension);
    /// needed for several inputs, a directory or a pattern.
    #[arg(long, value_name = "DIR")]
    out_dir: Option<PathBuf>,
    /// Format of the outputs that omniwarp names (default png; -o's extension picks its own).
    #[arg(long, value_parser = choice::<OutputFormat>())]
    format: Option<OutputFormat>,
    #[command(flatten)]
    view: ViewArgs,
    #[command(flatten)]
    sample: SampleArgs,
    /// Decode a truncated or corrupt JPEG anyway (libjpeg fills the missing part with grey),
    /// with one `warning:` line, instead of failing on it.
    #[arg(long)]
    allow_truncated: bool,
    /// With --out-dir: print where the batch's time went (decode, warp, encode, each summed
    /// over its threads, and the wall time) as one `timings:` line on stderr.
    #[arg(long, requires = "out_dir")]
    timings: bool,
    #[arg(long, help = BACKEND_HELP, value_parser = choice::<EngineChoice>(), default_value_t)]
    backend: EngineChoice,
}

/// Arguments of `omniwarp remap`.
#[derive(Debug, Args)]
pub struct RemapArgs {
    /// A LUT .npy as `omniwarp lut` writes it (float32 or float64, shape (H, W, 2)).
    #[arg(long, value_name = "FILE.npy")]
    lut: PathBuf,
    /// The source image.
    input: PathBuf,
    /// The output image (.png, .jpg, .tiff).
    #[arg(short, long, value_name = "OUTPUT")]
    output: PathBuf,
    #[command(flatten)]
    sample: SampleArgs,
    /// Decode a truncated or corrupt JPEG anyway (libjpeg fills the missing part with grey),
    /// with one `warning:` line, instead of failing on it.
    #[arg(long)]
    allow_truncated: bool,
    #[arg(long, help = BACKEND_HELP, value_parser = choice::<EngineChoice>(), default_value_t)]
    backend: EngineChoice,
}

fn with_backend<T>(
    arg: EngineChoice,
    f: impl FnOnce(&Engine) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    f(&open_backend(arg)?)
}

pub fn lut(a: LutArgs) -> anyhow::Result<()> {
    let model = a.calib.load()?;
    let views = a.view.views(&model)?;
    let projection = a.view.projection(&model)?;
    let names: Vec<_> = views.iter().map(|(n, _)| n.clone()).collect();
    let side = a.view.side_outputs();
    let mut outputs = side.with_main(&a.out, "--out", &names);
    if let Some(fp) = &a.footprint {
        outputs.extend(
            names
                .iter()
                .map(|n| (suffixed(fp, n.as_deref()), "--footprint")),
        );
    }
    check_outputs(&outputs, &[(a.calib.path(), "calibration")])?;
    let encode = |lut: &omniwarp::RemapLut, (w, h): (u32, u32)| {
        if omniwarp::io::stmap::is_stmap_path(&a.out) {
            omniwarp::io::stmap::encode_stmap(lut, w, h)
        } else {
            omniwarp::io::npy::encode_lut(lut)
        }
    };
    if a.inverse && !side.any() && a.footprint.is_none() {
        // The inverse is computed in f64 on the CPU: no engine to open.
        let mut staged = omniwarp::io::outputs::Staged::new();
        for (name, view) in &views {
            let inv = omniwarp::view::inverse_lut(&model, view)?;
            let bytes = encode(&inv, (view.width, view.height))?;
            staged.add(suffixed(&a.out, name.as_deref()), &bytes)?;
        }
        return Ok(staged.commit()?);
    }
    with_backend(a.backend, |b| {
        let mut luts = vec![];
        let mut staged = omniwarp::io::outputs::Staged::new();
        for (name, view) in &views {
            let lut = b.lut(&model, view, projection)?;
            let bytes = if a.inverse {
                let inv = omniwarp::view::inverse_lut(&model, view)?;
                encode(&inv, (view.width, view.height))?
            } else {
                encode(&lut, (model.width(), model.height()))?
            };
            staged.add(suffixed(&a.out, name.as_deref()), &bytes)?;
            if let Some(fp) = &a.footprint {
                let bytes = omniwarp::io::npy::encode_footprint(&lut)?;
                staged.add(suffixed(fp, name.as_deref()), &bytes)?;
            }
            luts.push(lut);
        }
        let views: Vec<_> = views
            .iter()
            .zip(&luts)
            .map(|((n, v), l)| (n.clone(), v.clone(), l))
            .collect();
        side.stage(&model, &views, projection, &mut staged)?;
        Ok(staged.commit()?)
    })
}

/// `--fill` against the pixel format it will be written in (a whole number within its range):
/// a usage error.
pub fn check_fill(opts: &SampleOptions, format: PixelFormat) -> anyhow::Result<()> {
    opts.validate(format)
        .map_err(|e| usage(format!("--fill: {e}")))
}

pub fn undistort(a: UndistortArgs) -> anyhow::Result<()> {
    let batch = a.inputs.len() > 1
        || a.out_dir.is_some()
        || a.inputs
            .iter()
            .any(|i| i.is_dir() || omniwarp::batch::is_pattern(i));
    if batch && a.output.is_some() {
        return Err(usage(
            "-o names the output of one input file; for several inputs, a directory or a \
             pattern use --out-dir DIR",
        ));
    }
    let Some(out_dir) = a.out_dir.clone() else {
        if batch {
            return Err(usage(
                "several inputs, a directory or a pattern need --out-dir DIR",
            ));
        }
        return undistort_one(a);
    };
    let started = std::time::Instant::now();
    let model = a.calib.load()?;
    let views = a.view.views(&model)?;
    let projection = a.view.projection(&model)?;
    let opts = a.sample.options()?;
    let view = match &views[..] {
        [(None, v)] => v.clone(),
        _ => {
            return Err(usage(
                "--faces gives several views: use it with one input and -o",
            ))
        }
    };
    let (inputs, mut failures) = omniwarp::batch::expand_inputs(&a.inputs);
    // The side outputs (one mask / view description for the batch) may overwrite no input.
    let side = a.view.side_outputs();
    let side_paths = side.paths(&[None]);
    {
        let mut ins: Vec<(&Path, &str)> = vec![(a.calib.path(), "calibration")];
        ins.extend(inputs.iter().map(|i| (i.as_path(), "input image")));
        check_outputs(&side_paths, &ins)?;
    }
    let side_refs: Vec<&Path> = side_paths.iter().map(|(p, _)| p.as_path()).collect();
    let mut not_outputs = vec![a.calib.path()];
    not_outputs.extend(side_refs);
    let extension = a.format.unwrap_or_default().extension();
    let (jobs, refused) = omniwarp::batch::plan_outputs(inputs, &out_dir, extension, &not_outputs)?;
    failures.extend(refused);
    let (failed, times) = if jobs.is_empty() {
        (Vec::new(), None)
    } else {
        std::fs::create_dir_all(&out_dir)
            .with_context(|| format!("{}: cannot create the output folder", out_dir.display()))?;
        with_backend(a.backend, |b| {
            // One plan for every image (on the CPU engines it computes the LUT once).
            let plan = Undistorter::new(b.clone(), model.clone(), view.clone(), projection, opts)
                .context("computing the view's LUT")?;
            if side.any() {
                // The same view for every image: one mask / view description for the batch.
                let mut staged = omniwarp::io::outputs::Staged::new();
                let views = [(None, view, plan.lut()?)];
                side.stage(&model, &views, projection, &mut staged)?;
                staged.commit()?;
            }
            let read = read_options(a.allow_truncated);
            let (failed, times) = batch::run(&plan, &jobs, a.calib.path(), read);
            Ok((failed, Some(times)))
        })?
    };
    let written = jobs.len() - failed.len();
    failures.extend(failed);
    batch::report(written, &failures, &out_dir, started);
    if let Some(t) = times.filter(|_| a.timings) {
        batch::print_times(&t);
    }
    if failures.is_empty() {
        Ok(())
    } else {
        Err(Reported.into())
    }
}

/// One input file, written to `-o` or next to it (one file per view with `--faces`): any
/// failure is the command's one error.
fn undistort_one(a: UndistortArgs) -> anyhow::Result<()> {
    let input = &a.inputs[0];
    let model = a.calib.load()?;
    let views = a.view.views(&model)?;
    let projection = a.view.projection(&model)?;
    let opts = a.sample.options()?;
    let format = a.format.unwrap_or_default();
    let output = match &a.output {
        Some(o) => {
            let from_name = omniwarp::io::image::format_for(o)?;
            if a.format.is_some_and(|f| f.image_format() != from_name) {
                return Err(usage(format!(
                    "-o {} and --format {} disagree; -o's extension picks the format",
                    o.display(),
                    format.extension()
                )));
            }
            o.clone()
        }
        None => omniwarp::io::outputs::undistorted_name(input, format.extension()),
    };
    let names: Vec<_> = views.iter().map(|(n, _)| n.clone()).collect();
    let side = a.view.side_outputs();
    check_outputs(
        &side.with_main(&output, "output", &names),
        &[(input, "input image"), (a.calib.path(), "calibration")],
    )?;
    let src = batch::read_for(
        input,
        &model,
        a.calib.path(),
        &read_options(a.allow_truncated),
    )?;
    check_fill(&opts, src.image.format)?;
    let side_outputs = side.any();
    with_backend(a.backend, |b| {
        let mut luts = vec![];
        let mut staged = omniwarp::io::outputs::Staged::new();
        for (name, view) in &views {
            let plan = Undistorter::new(b.clone(), model.clone(), view.clone(), projection, opts)?;
            let out = plan.run(&src.image)?;
            let path = suffixed(&output, name.as_deref());
            let bytes = omniwarp::io::image::encode_for_path(&out, &path, src.layout)?;
            staged.add(&path, &bytes)?;
            if side_outputs {
                luts.push(plan.lut()?.clone());
            }
        }
        if side_outputs {
            let views: Vec<_> = views
                .iter()
                .zip(&luts)
                .map(|((n, v), l)| (n.clone(), v.clone(), l))
                .collect();
            side.stage(&model, &views, projection, &mut staged)?;
        }
        Ok(staged.commit()?)
    })
}

pub fn remap(a: RemapArgs) -> anyhow::Result<()> {
    let opts = a.sample.options()?;
    omniwarp::io::image::format_for(&a.output)?;
    check_outputs(
        &[(a.output.clone(), "output")],
        &[(&a.input, "input image"), (&a.lut, "LUT")],
    )?;
    let lut = omniwarp::io::npy::read_lut(&a.lut)?;
    let src = read_image(&a.input, &read_options(a.allow_truncated))?;
    check_fill(&opts, src.image.format)?;
    let out = with_backend(a.backend, |b| Ok(b.remap(&src.image, &lut, &opts, None)?))?;
    omniwarp::io::image::write_as(&out, &a.output, src.layout)?;
    Ok(())
}

/// `--allow-truncated` as the library's read options.
pub fn read_options(allow_truncated: bool) -> ReadOptions {
    ReadOptions { allow_truncated }
}

/// Reads an image, printing the one `warning:` line of a damaged file read with
/// `--allow-truncated`.
pub fn read_image(path: &Path, opts: &ReadOptions) -> anyhow::Result<Decoded> {
    let d = omniwarp::io::image::read_with(path, opts)?;
    if let Some(w) = &d.warning {
        eprintln!("warning: {}", w.replace('\n', " "));
    }
    Ok(d)
}
