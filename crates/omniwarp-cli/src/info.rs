//! `omniwarp info`: what a calibration holds and how well its inverse polynomial works.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;
use omniwarp::camera::RoundTripError;
use omniwarp::OcamModel;
use serde_json::json;

/// Arguments of `omniwarp info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The OCamCalib calibration file (calib_results.txt).
    #[arg(long, value_name = "FILE")]
    calib: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
    /// Also draw the lens curve and the invpol error against the exact inverse into this PNG.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
}

/// Everything `info` reports, computed once for both output forms.
pub struct Report {
    pub model: OcamModel,
    pub fov: omniwarp::camera::FieldOfView,
    pub invpol: RoundTripError,
    pub exact: RoundTripError,
    /// (strategy, fitted forward perspective view at the calibration's size).
    pub fits: Vec<(&'static str, Option<omniwarp::View>)>,
    /// The round trips visit every `stride`-th row and column (1: every pixel).
    pub stride: u32,
}

/// Above this many pixels the round-trip statistics are sampled on a regular grid of about
/// this many pixels (every `stride`-th row and column), and the output says so.
pub const ROUND_TRIP_PIXEL_BUDGET: u64 = 1 << 24;

/// The grid step that keeps a `width` x `height` round trip within the budget.
pub fn round_trip_stride(width: u32, height: u32) -> u32 {
    let pixels = u64::from(width) * u64::from(height);
    let mut stride = 1u64;
    while pixels.div_ceil(stride * stride) > ROUND_TRIP_PIXEL_BUDGET {
        stride += 1;
    }
    stride.min(u64::from(u32::MAX)) as u32
}

impl Report {
    pub fn new(model: OcamModel) -> Self {
        let exact_inv = model.exact_inverse();
        use omniwarp::fit::{fit_view, Fit, FitKind};
        let fits = [
            ("valid", Fit::Valid),
            ("all", Fit::All),
            ("balance 0.5", Fit::Balance(0.5)),
        ]
        .into_iter()
        .map(|(name, fit)| {
            let v = fit_view(
                &model,
                FitKind::Perspective,
                fit,
                model.width,
                model.height,
                omniwarp::SO3::identity(),
            );
            (name, v.ok())
        })
        .collect();
        let stride = round_trip_stride(model.width, model.height);
        Report {
            fits,
            fov: model.field_of_view(),
            invpol: model.round_trip_error(stride, |r| Some(model.world2cam(r))),
            exact: model.round_trip_error(stride, |r| exact_inv.world2cam(r)),
            stride,
            model,
        }
    }

    fn rt_json(e: &RoundTripError) -> serde_json::Value {
        json!({
            "max_px": e.max_px, "rms_px": e.rms_px,
            "worst_pixel": {"row": e.worst.0, "col": e.worst.1},
            "pixels": e.count, "unmapped": e.failures,
        })
    }

    pub fn to_json(&self, file: &str) -> serde_json::Value {
        let m = &self.model;
        json!({
            "file": file,
            "width": m.width, "height": m.height,
            "centre": {"row": m.xc, "col": m.yc},
            "affine": {"c": m.c, "d": m.d, "e": m.e},
            "ss": m.ss, "invpol": m.invpol,
            "ss_len": m.ss.len(), "invpol_len": m.invpol.len(),
            "fov_deg": {
                "max_off_axis": self.fov.max_off_axis_deg,
                "horizontal": self.fov.horizontal_deg,
                "vertical": self.fov.vertical_deg,
                "diagonal": self.fov.diagonal_deg,
            },
            "max_radius_px": m.max_radius(),
            "round_trip_stride": self.stride,
            "invpol_round_trip": Self::rt_json(&self.invpol),
            "exact_round_trip": Self::rt_json(&self.exact),
            "new_camera_matrix": {
                "view": format!("perspective {}x{}, forward, square pixels, centred", m.width, m.height),
                "fits": self.fits.iter().map(|(name, v)| {
                    let k = v.and_then(|v| v.pinhole_intrinsics());
                    json!({"fit": name, "K": k.map(|k| {
                        let r = k.k();
                        [r.row(0).to_array(), r.row(1).to_array(), r.row(2).to_array()]
                    })})
                }).collect::<Vec<_>>(),
            },
        })
    }

    pub fn write_text(&self, out: &mut impl Write, file: &str) -> std::io::Result<()> {
        let m = &self.model;
        let rt = |e: &RoundTripError| {
            format!(
                "max {:.3e} px at (row {}, col {}), RMS {:.3e} px over {} pixels{}",
                e.max_px,
                e.worst.0,
                e.worst.1,
                e.rms_px,
                e.count,
                if e.failures > 0 {
                    format!(", {} unmapped", e.failures)
                } else {
                    String::new()
                }
            )
        };
        writeln!(out, "calibration      {file}")?;
        writeln!(
            out,
            "image size       {}x{} (width x height)",
            m.width, m.height
        )?;
        writeln!(out, "centre           row {}, col {}", m.xc, m.yc)?;
        writeln!(out, "affine           c {}, d {}, e {}", m.c, m.d, m.e)?;
        writeln!(
            out,
            "ss               {} coefficients, a0 = {}",
            m.ss.len(),
            m.ss[0]
        )?;
        writeln!(out, "invpol           {} coefficients", m.invpol.len())?;
        writeln!(
            out,
            "field of view    {:.2}° horizontal, {:.2}° vertical, {:.2}° diagonal; \
             largest off-axis angle {:.2}°",
            self.fov.horizontal_deg,
            self.fov.vertical_deg,
            self.fov.diagonal_deg,
            self.fov.max_off_axis_deg
        )?;
        writeln!(out, "invpol round trip {}", rt(&self.invpol))?;
        writeln!(out, "exact round trip  {}", rt(&self.exact))?;
        if self.stride > 1 {
            writeln!(
                out,
                "                 (sampled: every {}th row and column, {} pixels, as the image has \
                 more than {ROUND_TRIP_PIXEL_BUDGET})",
                self.stride, self.invpol.count
            )?;
        }
        for (name, v) in &self.fits {
            match v.and_then(|v| v.pinhole_intrinsics()) {
                Some(k) => writeln!(
                    out,
                    "K --fit {name:11} fx = fy = {:.3}, cx {}, cy {} ({}x{} forward perspective, {:.1}° across)",
                    k.fx,
                    k.cx,
                    k.cy,
                    m.width,
                    m.height,
                    k.hfov(m.width).to_degrees()
                )?,
                None => writeln!(out, "K --fit {name:11} none (the lens does not see forward)")?,
            }
        }
        Ok(())
    }
}

pub fn run(a: InfoArgs) -> anyhow::Result<()> {
    if let Some(path) = &a.plot {
        omniwarp::io::outputs::check_outputs(&[(path, "--plot")], &[(&a.calib, "calibration")])?;
    }
    let model = omniwarp::io::ocamcalib::read(&a.calib)?;
    let report = Report::new(model);
    let file = a.calib.display().to_string();
    // The plot first: a bad plot path fails before anything is printed.
    if let Some(path) = &a.plot {
        crate::plot::write(&report, &file, path)?;
    }
    let mut out = std::io::stdout().lock();
    if a.json {
        serde_json::to_writer_pretty(&mut out, &report.to_json(&file))?;
        writeln!(out)?;
    } else {
        report.write_text(&mut out, &file)?;
        if let Some(path) = &a.plot {
            writeln!(out, "plot             {}", path.display())?;
        }
    }
    Ok(())
}
