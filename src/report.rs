//! What a calibration holds and how well its inverse polynomial works: the report that
//! `omniwarp info` prints (as text or JSON), computed once.
//!
//! ```no_run
//! use omniwarp::report::CalibrationReport;
//! let model = omniwarp::io::read_camera("calib_results.txt")?; // any supported format
//! let report = CalibrationReport::new(model);
//! println!("exact round trip: max {:.3e} px", report.exact.max_px);
//! if let Some(invpol) = &report.invpol {
//!     println!("invpol round trip: max {:.3e} px", invpol.max_px); // OCamCalib only
//! }
//! println!("{}", report.to_json("calib_results.txt"));
//! # Ok::<(), omniwarp::Error>(())
//! ```

use serde_json::json;

use crate::camera::{Camera, FieldOfView, Projection, RoundTripError};
use crate::lie::SO3;
use crate::view::fit::{fit_view, Fit, FitKind};
use crate::view::View;

/// Above this many pixels the round-trip statistics are sampled on a regular grid of about
/// this many pixels (every `stride`-th row and column), and the report says so.
pub const ROUND_TRIP_PIXEL_BUDGET: u64 = 1 << 24;

/// The grid step that keeps a `width` x `height` round trip within
/// [`ROUND_TRIP_PIXEL_BUDGET`] (1: every pixel).
pub fn round_trip_stride(width: u32, height: u32) -> u32 {
    let pixels = u64::from(width) * u64::from(height);
    let mut stride = 1u64;
    while pixels.div_ceil(stride * stride) > ROUND_TRIP_PIXEL_BUDGET {
        stride += 1;
    }
    stride.min(u64::from(u32::MAX)) as u32
}

/// The fit strategies the report lists, by the name `--fit` gives them.
pub const REPORTED_FITS: [(&str, Fit); 3] = [
    ("valid", Fit::Valid),
    ("all", Fit::All),
    ("balance 0.5", Fit::Balance(0.5)),
];

/// Everything the calibration report holds.
#[derive(Debug, Clone)]
pub struct CalibrationReport {
    /// The calibration.
    pub model: Camera,
    /// Its fields of view.
    pub fov: FieldOfView,
    /// The round trip pixel -> ray -> pixel through OCamCalib's inverse polynomial (`None`
    /// for the other models: they have none).
    pub invpol: Option<RoundTripError>,
    /// The same round trip through the exact projection (OCamCalib: its solved inverse).
    pub exact: RoundTripError,
    /// (strategy name, fitted forward perspective view at the calibration's size; `None`
    /// when the lens does not see forward), one per [`REPORTED_FITS`].
    pub fits: Vec<(&'static str, Option<View>)>,
    /// The round trips visit every `stride`-th row and column (1: every pixel).
    pub stride: u32,
}

impl CalibrationReport {
    /// Computes the report of `model`.
    pub fn new(model: Camera) -> Self {
        let fits = REPORTED_FITS
            .into_iter()
            .map(|(name, fit)| {
                let v = fit_view(
                    &model,
                    FitKind::Perspective,
                    fit,
                    model.width(),
                    model.height(),
                    SO3::identity(),
                );
                (name, v.ok())
            })
            .collect();
        let stride = round_trip_stride(model.width(), model.height());
        CalibrationReport {
            fits,
            fov: model.field_of_view(),
            invpol: model
                .ocam()
                .map(|_| model.round_trip_error(stride, Projection::Invpol)),
            exact: model.round_trip_error(stride, Projection::Exact),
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

    /// The report as `omniwarp info` prints it without `--json`: one aligned `label value`
    /// line per item; `file` names the calibration file.
    pub fn write_text(&self, out: &mut impl std::io::Write, file: &str) -> std::io::Result<()> {
        let (r, m) = (self, &self.model);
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
            m.width(),
            m.height()
        )?;
        match m.ocam() {
            Some(o) => {
                writeln!(out, "centre           row {}, col {}", o.xc, o.yc)?;
                writeln!(out, "affine           c {}, d {}, e {}", o.c, o.d, o.e)?;
                writeln!(
                    out,
                    "ss               {} coefficients, a0 = {}",
                    o.ss.len(),
                    o.ss[0]
                )?;
                writeln!(out, "invpol           {} coefficients", o.invpol.len())?;
            }
            None => {
                writeln!(out, "model            {}", m.kind())?;
                let params: Vec<String> = m
                    .named_params()
                    .iter()
                    .map(|(k, v)| format!("{k} {v}"))
                    .collect();
                writeln!(out, "parameters       {}", params.join(", "))?;
                let c = m.centre();
                writeln!(out, "centre           row {}, col {}", c.x, c.y)?;
            }
        }
        writeln!(
            out,
            "field of view    {:.2}° horizontal, {:.2}° vertical, {:.2}° diagonal; \
             largest off-axis angle {:.2}°",
            r.fov.horizontal_deg, r.fov.vertical_deg, r.fov.diagonal_deg, r.fov.max_off_axis_deg
        )?;
        if let Some(invpol) = &r.invpol {
            writeln!(out, "invpol round trip {}", rt(invpol))?;
        }
        writeln!(out, "exact round trip  {}", rt(&r.exact))?;
        if r.stride > 1 {
            writeln!(
                out,
                "                 (sampled: every {}th row and column, {} pixels, as the image has \
                 more than {ROUND_TRIP_PIXEL_BUDGET})",
                r.stride, r.exact.count
            )?;
        }
        for (name, v) in &r.fits {
            match v.as_ref().and_then(|v| v.pinhole_intrinsics()) {
                Some(k) => writeln!(
                    out,
                    "K --fit {name:11} fx = fy = {:.3}, cx {}, cy {} ({}x{} forward perspective, {:.1}° across)",
                    k.fx,
                    k.cx,
                    k.cy,
                    m.width(),
                    m.height(),
                    k.hfov(m.width()).to_degrees()
                )?,
                None => writeln!(out, "K --fit {name:11} none (the lens does not see forward)")?,
            }
        }
        Ok(())
    }

    /// The report as `omniwarp info --json` prints it; `file` names the calibration file.
    ///
    /// Every model: `file`, `model`, `params` (name -> value), `width`, `height`, `centre`
    /// (the optical axis' pixel), `fov_deg`, `exact_round_trip` and the fits; OCamCalib adds
    /// `affine`, `ss`, `invpol`, their lengths, `max_radius_px` and `invpol_round_trip`.
    pub fn to_json(&self, file: &str) -> serde_json::Value {
        let m = &self.model;
        let centre = m.centre();
        let params: serde_json::Map<String, serde_json::Value> = m
            .named_params()
            .into_iter()
            .map(|(k, v)| (k, json!(v)))
            .collect();
        let mut out = json!({
            "file": file,
            "model": m.kind().name(),
            "params": params,
            "width": m.width(), "height": m.height(),
            "centre": {"row": centre.x, "col": centre.y},
            "fov_deg": {
                "max_off_axis": self.fov.max_off_axis_deg,
                "horizontal": self.fov.horizontal_deg,
                "vertical": self.fov.vertical_deg,
                "diagonal": self.fov.diagonal_deg,
            },
            "round_trip_stride": self.stride,
            "exact_round_trip": Self::rt_json(&self.exact),
            "new_camera_matrix": {
                "view": format!("perspective {}x{}, forward, square pixels, centred", m.width(), m.height()),
                "fits": self.fits.iter().map(|(name, v)| {
                    let k = v.as_ref().and_then(|v| v.pinhole_intrinsics());
                    json!({"fit": name, "K": k.map(|k| {
                        let r = k.k();
                        [r.row(0).to_array(), r.row(1).to_array(), r.row(2).to_array()]
                    })})
                }).collect::<Vec<_>>(),
            },
        });
        if let (Some(o), serde_json::Value::Object(map)) = (m.ocam(), &mut out) {
            map.insert("affine".into(), json!({"c": o.c, "d": o.d, "e": o.e}));
            map.insert("ss".into(), json!(o.ss));
            map.insert("invpol".into(), json!(o.invpol));
            map.insert("ss_len".into(), json!(o.ss.len()));
            map.insert("invpol_len".into(), json!(o.invpol.len()));
            map.insert("max_radius_px".into(), json!(o.max_radius()));
        }
        if let (Some(rt), serde_json::Value::Object(map)) = (&self.invpol, &mut out) {
            map.insert("invpol_round_trip".into(), Self::rt_json(rt));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stride_keeps_the_budget() {
        assert_eq!(round_trip_stride(1000, 1000), 1);
        assert_eq!(round_trip_stride(4096, 4096), 1);
        assert_eq!(round_trip_stride(4097, 4096), 2);
        for (w, h) in [(10_000, 10_000), (u32::MAX, 3), (65_536, 65_536)] {
            let s = u64::from(round_trip_stride(w, h));
            let pixels = u64::from(w) * u64::from(h);
            assert!(pixels.div_ceil(s * s) <= ROUND_TRIP_PIXEL_BUDGET);
            assert!(s == 1 || pixels.div_ceil((s - 1) * (s - 1)) > ROUND_TRIP_PIXEL_BUDGET);
        }
    }

    #[test]
    fn sample_report_json_matches_the_fields() {
        let report = CalibrationReport::new(crate::assets::sample_camera());
        assert_eq!(report.stride, 1);
        assert_eq!(report.fits.len(), REPORTED_FITS.len());
        let m = &report.model;
        let invpol = report.invpol.expect("an OCamCalib report has invpol");
        assert_eq!(invpol.count, u64::from(m.width()) * u64::from(m.height()));
        assert_eq!(report.exact.count, invpol.count);
        assert!(invpol.max_px.is_finite() && report.exact.max_px.is_finite());
        let mut text = vec![];
        report
            .write_text(&mut text, "calib.txt")
            .expect("writes to a Vec");
        let text = String::from_utf8(text).expect("UTF-8");
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "calibration      calib.txt");
        assert_eq!(lines[1], "image size       1600x1600 (width x height)");
        assert_eq!(
            lines[2],
            format!(
                "centre           row {}, col {}",
                m.centre().x,
                m.centre().y
            )
        );
        assert!(
            lines
                .iter()
                .any(|l| l.starts_with("invpol round trip max ")),
            "{text}"
        );
        assert_eq!(lines.len(), 9 + REPORTED_FITS.len(), "{text}");
        let v = report.to_json("calib.txt");
        assert_eq!(v["file"], "calib.txt");
        assert_eq!(v["model"], "ocamcalib");
        assert_eq!(v["params"]["xc"], m.centre().x);
        assert_eq!(v["width"], m.width());
        assert_eq!(v["ss_len"], crate::assets::sample_model().ss.len());
        assert_eq!(v["invpol_round_trip"]["max_px"], invpol.max_px);
        assert_eq!(v["new_camera_matrix"]["fits"][2]["fit"], "balance 0.5");
        let k = &v["new_camera_matrix"]["fits"][0]["K"];
        assert!(k.is_null() || k[2][2] == 1.0, "{k}");
    }
}
