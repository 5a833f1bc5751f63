//! `omniwarp convert`: fit a calibration into another camera model and write it in any
//! format, with the error report of the file as written ([`omniwarp::convert`]); with `--rig`,
//! a Kalibr camchain to an omniwarp rig file and back.

use std::io::Write;
use std::path::{Path, PathBuf};

use clap::Args;
use omniwarp::camera::ModelKind;
use omniwarp::convert::{self, FitOptions, FitReport};
use omniwarp::io::calib::{kalibr, Format, Select};
use omniwarp::io::outputs::check_outputs;
use omniwarp::lie::CameraPose;

use crate::warp::choice;
use crate::UsageError;

/// Arguments of `omniwarp convert`.
#[derive(Debug, Args)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["calib", "rig"])))]
pub struct ConvertArgs {
    /// The calibration to convert (any format `--calib` reads).
    #[arg(long, value_name = "FILE")]
    calib: Option<PathBuf>,
    /// The camera of a multi-camera --calib file (as everywhere: Kalibr's camN, basalt's
    /// index, COLMAP's CAMERA_ID).
    #[arg(long, value_name = "NAME", requires = "calib")]
    camera: Option<String>,
    /// The model of --calib where the file leaves it open (an OpenCV 4-vector: kb4 or radtan).
    #[arg(long, value_name = "MODEL", requires = "calib", value_parser = choice::<ModelKind>())]
    calib_model: Option<ModelKind>,
    /// A rig instead: a Kalibr camchain (-o RIG.toml writes an omniwarp rig file; -o
    /// CHAIN.yaml with --to converts every camera) or an omniwarp rig file (.toml; -o writes a
    /// Kalibr camchain).
    #[arg(long, value_name = "FILE", conflicts_with = "format")]
    rig: Option<PathBuf>,
    /// The target camera model (with --rig: optional, every camera converted).
    #[arg(long, value_name = "MODEL", required_unless_present = "rig", value_parser = choice::<ModelKind>())]
    to: Option<ModelKind>,
    /// The output file.
    #[arg(short = 'o', long = "out", value_name = "OUT")]
    out: PathBuf,
    /// The output format; default from OUT's name: .txt ocamcalib, .json basalt, .yaml/.yml
    /// opencv (.xml: OpenCV XML).
    #[arg(long, value_parser = choice::<Format>())]
    format: Option<Format>,
    /// Cover only rays within DEG degrees of the optical axis (default: the lens' image
    /// circle, the largest disc about the axis inside the frame).
    #[arg(long, value_name = "DEG", value_parser = crate::viewargs::positive_f64)]
    max_angle: Option<f64>,
    /// Cover the whole frame (every pixel with a ray) instead of the image circle.
    #[arg(long)]
    full_frame: bool,
    /// Refuse (exit 1, nothing written) a fit whose RMS error exceeds PX pixels.
    #[arg(long, value_name = "PX", value_parser = crate::viewargs::positive_f64)]
    max_rms: Option<f64>,
    /// OCamCalib source: return the roll its affine (c, d, e) holds as a rotation of the
    /// camera frame (printed; applied to the poses of a rig) instead of leaving it in the error.
    #[arg(long)]
    absorb_roll: bool,
    /// --rig from a camchain: cam0's pose in the vehicle frame as camera-to-vehicle
    /// translation (metres) and yaw, pitch, roll (degrees, forward-left-up axes as a rig
    /// file's `axes = "flu"`); default: the vehicle frame is cam0's forward-left-up frame.
    #[arg(
        long,
        value_name = "X,Y,Z,YAW,PITCH,ROLL",
        requires = "rig",
        allow_hyphen_values = true
    )]
    cam0_pose: Option<String>,
    /// Print the report as one JSON object on stdout (the text report goes to stderr).
    #[arg(long)]
    json: bool,
}

/// The report as printed: the fit's, with the format and file written.
#[derive(serde::Serialize)]
struct Printed<'a> {
    #[serde(flatten)]
    report: &'a FitReport,
    format: Format,
    out: String,
}

/// `omniwarp convert`.
pub fn run(a: ConvertArgs) -> anyhow::Result<()> {
    if let Some(rig) = a.rig.clone() {
        return run_rig(&a, &rig);
    }
    let calib = a.calib.as_deref().expect("clap: --calib or --rig");
    let to = a.to.expect("clap: --to without --rig");
    let format = out_format(&a)?;
    if !format.holds(to) {
        return Err(cannot_hold(format, to).into());
    }
    check_outputs(&[(&a.out, "output")], &[(calib, "calibration")])?;
    let sel = Select {
        camera: a.camera.clone(),
        model: a.calib_model,
    };
    let source = omniwarp::io::read_camera_with(calib, &sel)?;
    let opts = options(&a, format);
    let fit = convert::fit(&source, to, &opts)?;
    if let Err(e) = convert::check_max_rms(&fit.report, a.max_rms, "") {
        print_text(&fit.report, None, &a.out)?;
        return Err(e.into());
    }
    // The report is the written file's, read back and evaluated afresh.
    let report = convert::write_fit(&source, &fit, &a.out, format, &opts)?;
    print_text(&report, Some(format), &a.out)?;
    if a.json {
        let p = Printed {
            report: &report,
            format,
            out: a.out.display().to_string(),
        };
        print_json(&p)?;
    }
    Ok(())
}

/// The output format: `--format`, else from OUT's name.
fn out_format(a: &ConvertArgs) -> Result<Format, UsageError> {
    match a.format {
        Some(f) => Ok(f),
        None => Format::from_path(&a.out).ok_or_else(|| {
            UsageError(format!(
                "-o {}: cannot tell the format from the name (.txt ocamcalib, .json basalt, \
                 .yaml/.yml/.xml opencv); give --format ({})",
                a.out.display(),
                Format::ALL.map(Format::name).join(", ")
            ))
        }),
    }
}

fn cannot_hold(format: Format, to: ModelKind) -> UsageError {
    let can: Vec<&str> = Format::holding(to).iter().map(|f| f.name()).collect();
    UsageError(format!(
        "--to {to}: the {format} format cannot hold {to} cameras; formats that can: {}",
        can.join(", ")
    ))
}

fn options(a: &ConvertArgs, format: Format) -> FitOptions {
    FitOptions {
        max_angle_deg: a.max_angle,
        full_frame: a.full_frame,
        absorb_roll: a.absorb_roll,
        colmap_offset: format == Format::Colmap,
        ..FitOptions::default()
    }
}

fn print_json(v: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    serde_json::to_writer(&mut out, v)?;
    writeln!(out)?;
    Ok(())
}

/// The text report, on stderr; `format` is `None` for a fit that was not written.
fn print_text(r: &FitReport, format: Option<Format>, out: &Path) -> anyhow::Result<()> {
    let mut e = std::io::stderr().lock();
    match format {
        Some(f) => writeln!(e, "wrote {} ({f}, {})", out.display(), r.model)?,
        None => writeln!(e, "not written: {} ({})", out.display(), r.model)?,
    }
    writeln!(
        e,
        "  rms {:.4} px, max {:.4} px at (row {:.1}, col {:.1}, {:.2}° off axis), p99 {:.4} px, rms {:.5}° of ray angle",
        r.rms_px, r.max_px, r.max_at.row, r.max_at.col, r.max_at.angle_deg, r.p99_px, r.rms_deg
    )?;
    writeln!(
        e,
        "  covered {:.2}° off axis ({}), {} samples (every {} rows and columns)",
        r.max_angle_deg, r.coverage, r.samples, r.stride
    )?;
    if let Some(roll) = r.roll_deg {
        writeln!(
            e,
            "  roll absorbed {roll:.6}° about the optical axis: the converted camera's frame is \
             turned by it (apply it to the camera's pose)"
        )?;
    }
    if let Some(px) = r.affine_residual_px {
        writeln!(
            e,
            "  affine residual {px:.4} px: OCamCalib's skew, which no other model holds"
        )?;
    }
    let params: Vec<String> = r.params.iter().map(|(k, v)| format!("{k} {v}")).collect();
    writeln!(e, "  params {}", params.join(", "))?;
    Ok(())
}

/// One converted rig camera in the `--json` report.
#[derive(serde::Serialize)]
struct RigPrinted<'a> {
    name: &'a str,
    #[serde(flatten)]
    report: &'a FitReport,
}

/// `convert --rig`.
fn run_rig(a: &ConvertArgs, input: &Path) -> anyhow::Result<()> {
    check_outputs(&[(&a.out, "output")], &[(input, "rig")])?;
    let is_toml = |p: &Path| {
        p.extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("toml"))
    };
    let cam0 = a.cam0_pose.as_deref().map(parse_cam0_pose).transpose()?;
    let usage = |m: String| Err(UsageError(m).into());
    if is_toml(input) {
        if cam0.is_some() {
            return usage("--cam0-pose: the rig file gives every camera's pose already".into());
        }
        if is_toml(&a.out) {
            return usage(format!(
                "-o {}: from a rig file, --rig writes a Kalibr camchain (.yaml)",
                a.out.display()
            ));
        }
        return write_chain(a, omniwarp::io::rig_toml::read(input)?);
    }
    if is_toml(&a.out) {
        if a.to.is_some() {
            return usage(
                "--to with a rig file output: convert the camchain first (--rig CHAIN --to \
                 MODEL -o NEW.yaml), then --rig NEW.yaml -o RIG.toml"
                    .into(),
            );
        }
        let rig = convert::write_rig_file(input, &a.out, cam0.as_ref())?;
        eprintln!(
            "wrote {} (an omniwarp rig file of {} cameras from {})",
            a.out.display(),
            rig.cameras.len(),
            input.display()
        );
        return Ok(());
    }
    let text = omniwarp::io::calib::read_text(input)?;
    let rig = kalibr::rig_from_camchain(&text, &input.display().to_string(), cam0.as_ref())?;
    write_chain(a, rig)
}

/// Writes `rig` as a Kalibr camchain, every camera converted with `--to` first, and reports
/// each camera's fit as the written file gives it.
fn write_chain(a: &ConvertArgs, mut rig: omniwarp::rig::Rig) -> anyhow::Result<()> {
    if let Some(f) = a.format.filter(|f| *f != Format::Kalibr) {
        return Err(UsageError(format!("--format {f}: --rig writes a Kalibr camchain")).into());
    }
    let opts = options(a, Format::Kalibr);
    let fits = match a.to {
        Some(to) if !Format::Kalibr.holds(to) => return Err(cannot_hold(Format::Kalibr, to).into()),
        Some(to) => convert::fit_rig(&mut rig, to, &opts, a.max_rms)?,
        None => Vec::new(),
    };
    let reports = convert::write_camchain(&rig, &fits, &a.out, &opts)?;
    eprintln!(
        "wrote {} (a Kalibr camchain of {} cameras)",
        a.out.display(),
        rig.cameras.len()
    );
    for (name, r) in &reports {
        eprint!("{name}: ");
        print_text(r, Some(Format::Kalibr), &a.out)?;
    }
    if a.json {
        let list: Vec<RigPrinted> = reports
            .iter()
            .map(|(name, report)| RigPrinted { name, report })
            .collect();
        print_json(
            &serde_json::json!({ "format": "kalibr", "out": a.out.display().to_string(), "cameras": list }),
        )?;
    }
    Ok(())
}

/// `--cam0-pose X,Y,Z,YAW,PITCH,ROLL`: camera-to-vehicle in forward-left-up camera axes.
fn parse_cam0_pose(s: &str) -> Result<CameraPose, UsageError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .ok()
        .filter(|v: &Vec<f64>| v.len() == 6 && v.iter().all(|x| x.is_finite()))
        .ok_or_else(|| {
            UsageError(format!(
                "--cam0-pose {}: expected six finite numbers X,Y,Z,YAW,PITCH,ROLL",
                omniwarp::error::clip(s)
            ))
        })?;
    Ok(convert::pose_from_flu(
        [v[0], v[1], v[2]],
        [v[3], v[4], v[5]],
    ))
}
