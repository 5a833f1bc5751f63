//! What a calibration holds and how well its inverse polynomial works: the report that
//! `omniwarp info` prints (as text or JSON), computed once.
//!
//! ```no_run
//! use omniwarp::report::CalibrationReport;
//! let model = omniwarp::io::ocamcalib::read("calib_results.txt")?;
//! let report = CalibrationReport::new(model);
//! println!("invpol round trip: max {:.3e} px", report.invpol.max_px);
//! println!("{}", report.to_json("calib_results.txt"));
//! # Ok::<(), omniwarp::Error>(())
//! ```

use serde_json::json;

use crate::camera::{FieldOfView, OcamModel, RoundTripError};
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
    pub model: OcamModel,
    /// Its fields of view.
    pub fov: FieldOfView,
    /// The round trip pixel -> ray -> pixel through the inverse polynomial.
    pub invpol: RoundTripError,
    /// The same round trip through the exact (solved) inverse.
    pub exact: RoundTripError,
    /// (strategy name, fitted forward perspective view at the calibration's size; `None`
    /// when the lens does not see forward), one per [`REPORTED_FITS`].
    pub fits: Vec<(&'static str, Option<View>)>,
    /// The round trips visit every `stride`-th row and column (1: every pixel).
    pub stride: u32,
}

impl CalibrationReport {
    /// Computes the report of `model`.
    pub fn new(model: OcamModel) -> Self {
        let exact_inv = model.exact_inverse();
        let fits = REPORTED_FITS
            .into_iter()
            .map(|(name, fit)| {
                let v = fit_view(
                    &model,
                    FitKind::Perspective,
                    fit,
                    model.width,
                    model.height,
                    SO3::identity(),
                );
                (name, v.ok())
            })
            .collect();
        let stride = round_trip_stride(model.width, model.height);
        CalibrationReport {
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

    /// The report as `omniwarp info --json` prints it; `file` names the calibration file.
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
        let report = CalibrationReport::new(crate::assets::sample_model());
        assert_eq!(report.stride, 1);
        assert_eq!(report.fits.len(), REPORTED_FITS.len());
        let m = &report.model;
        assert_eq!(
            report.invpol.count,
            u64::from(m.width) * u64::from(m.height)
        );
        assert_eq!(report.exact.count, report.invpol.count);
        assert!(report.invpol.max_px.is_finite() && report.exact.max_px.is_finite());
        let v = report.to_json("calib.txt");
        assert_eq!(v["file"], "calib.txt");
        assert_eq!(v["width"], m.width);
        assert_eq!(v["ss_len"], m.ss.len());
        assert_eq!(v["invpol_round_trip"]["max_px"], report.invpol.max_px);
        assert_eq!(v["new_camera_matrix"]["fits"][2]["fit"], "balance 0.5");
        let k = &v["new_camera_matrix"]["fits"][0]["K"];
        assert!(k.is_null() || k[2][2] == 1.0, "{k}");
    }
}
