//! Conversions written to files, each with the report of the file as written: [`write_fit`]
//! writes one fitted camera in any [`Format`] and evaluates the file read back;
//! [`fit_rig`] converts every camera of a rig (an absorbed roll applied to the camera's pose)
//! and [`write_camchain`] writes the rig as a Kalibr camchain with each camera's report from
//! the camchain read back; [`write_rig_file`] turns a camchain into an omniwarp rig file.
//! `omniwarp convert` is these calls and its printing.

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::{evaluate, fit, Fit, FitOptions, FitReport};
use crate::camera::{Camera, ModelKind};
use crate::error::{Error, Result};
use crate::io::calib::{kalibr, write_camera, Format};
use crate::io::outputs::Staged;
use crate::lie::{CameraPose, SE3, SO3};
use crate::rig::Rig;

/// Writes `fit`'s camera to `out` in `format` (atomically) and returns the report of the file
/// as written: read back and evaluated against `source` afresh, so it includes whatever the
/// format rounds or shifts.
pub fn write_fit(
    source: &Camera,
    fit: &Fit,
    out: &Path,
    format: Format,
    opts: &FitOptions,
) -> Result<FitReport> {
    write_camera(out, &fit.camera, format)?;
    let written = crate::io::read_camera(out).map_err(|e| reread(out, e))?;
    evaluate(source, &written, fit.roll.as_ref(), opts)
}

/// An error unless the report's RMS error is within `limit` pixels (none: no limit);
/// `what` names the camera in the message ("" for a single camera).
pub fn check_max_rms(report: &FitReport, limit: Option<f64>, what: &str) -> Result<()> {
    match limit {
        Some(limit) if !(report.rms_px <= limit) => Err(Error::spec(format!(
            "{what}the {} fit's RMS error {:.4} px exceeds --max-rms {limit} px; nothing written",
            report.model, report.rms_px
        ))),
        _ => Ok(()),
    }
}

/// One rig camera converted by [`fit_rig`]: the camera as it was, and the roll the fit
/// absorbed (already applied to the converted camera's pose).
#[derive(Debug, Clone)]
pub struct RigFit {
    /// The camera before conversion.
    pub source: Camera,
    /// [`Fit::roll`]: new camera frame from old.
    pub roll: Option<SO3>,
}

/// Converts every camera of `rig` into `to` in place, in order: each model replaced by its
/// fit, each pose turned by the roll the fit absorbed ([`FitOptions::absorb_roll`]). Fails,
/// leaving `rig` partly converted, on the first camera that cannot be fitted or whose RMS
/// error exceeds `max_rms`.
pub fn fit_rig(
    rig: &mut Rig,
    to: ModelKind,
    opts: &FitOptions,
    max_rms: Option<f64>,
) -> Result<Vec<RigFit>> {
    let mut fits = Vec::with_capacity(rig.cameras.len());
    for c in &mut rig.cameras {
        let what = format!("rig camera {}: ", c.name);
        let f = fit(&c.model, to, opts).map_err(|e| Error::spec(format!("{what}{e}")))?;
        check_max_rms(&f.report, max_rms, &what)?;
        if let Some(roll) = f.roll {
            c.pose = c.pose.with_camera_axes(roll);
        }
        let source = std::mem::replace(&mut c.model, f.camera);
        fits.push(RigFit {
            source,
            roll: f.roll,
        });
    }
    Ok(fits)
}

/// Writes `rig` to `out` as a Kalibr camchain (atomically) and, for cameras converted by
/// [`fit_rig`] (`fits`, in the rig's order; empty when none were), returns each camera's
/// name and the report of the camchain as written, read back.
pub fn write_camchain(
    rig: &Rig,
    fits: &[RigFit],
    out: &Path,
    opts: &FitOptions,
) -> Result<Vec<(String, FitReport)>> {
    let text = kalibr::camchain_from_rig(rig)?;
    let mut staged = Staged::new();
    staged.add(out, text.as_bytes())?;
    staged.commit()?;
    let read = crate::io::calib::read_text(out)?;
    let chain =
        kalibr::read_chain(&read, &out.display().to_string()).map_err(|e| reread(out, e))?;
    if chain.len() != rig.cameras.len() {
        return Err(reread(
            out,
            format!("{} cameras, not {}", chain.len(), rig.cameras.len()),
        ));
    }
    let mut reports = Vec::with_capacity(fits.len());
    for ((c, f), rc) in chain.into_iter().zip(fits).zip(&rig.cameras) {
        let written = Camera::new(c.params)?;
        let r = evaluate(&f.source, &written, f.roll.as_ref(), opts)?;
        reports.push((rc.name.clone(), r));
    }
    Ok(reports)
}

/// Writes the omniwarp rig file (TOML) of the Kalibr camchain at `chain` to `out`
/// (atomically; [`kalibr::rig_toml_from_camchain`], naming the camchain as
/// [`calib_path_for`] does) and returns the rig read back from it.
pub fn write_rig_file(chain: &Path, out: &Path, cam0_pose: Option<&CameraPose>) -> Result<Rig> {
    let text = crate::io::calib::read_text(chain)?;
    let calib = calib_path_for(out, chain)?;
    let toml =
        kalibr::rig_toml_from_camchain(&text, &chain.display().to_string(), &calib, cam0_pose)?;
    let mut staged = Staged::new();
    staged.add(out, toml.as_bytes())?;
    staged.commit()?;
    crate::io::rig_toml::read(out).map_err(|e| reread(out, e))
}

/// How a rig file at `rig_file` names the calibration `calib`: its file name where both are in
/// one folder, else its absolute path.
pub fn calib_path_for(rig_file: &Path, calib: &Path) -> Result<String> {
    let dir = |p: &Path| -> PathBuf {
        let parent = p
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::canonicalize(parent).unwrap_or_else(|_| parent.to_path_buf())
    };
    let name = calib
        .file_name()
        .ok_or_else(|| Error::spec(format!("{}: names no file", calib.display())))?;
    if dir(rig_file) == dir(calib) {
        return Ok(name.to_string_lossy().into_owned());
    }
    let abs = std::fs::canonicalize(calib).map_err(|error| Error::Io {
        path: calib.to_path_buf(),
        error,
    })?;
    Ok(abs.to_string_lossy().into_owned())
}

/// A camera's pose in the vehicle frame from its camera-to-vehicle translation (metres) and
/// yaw, pitch, roll (degrees, R = Rz(yaw) Ry(pitch) Rx(roll)), both in forward-left-up axes
/// (a rig file's `axes = "flu"`): `convert --cam0-pose`.
pub fn pose_from_flu(translation: [f64; 3], ypr_deg: [f64; 3]) -> CameraPose {
    let [y, p, r] = ypr_deg.map(f64::to_radians);
    let motion = SE3::new(SO3::from_euler_zyx(y, p, r), DVec3::from_array(translation));
    CameraPose::from_camera_to_vehicle(motion).with_camera_axes(crate::view::ocam_from_flu())
}

fn reread(out: &Path, e: impl std::fmt::Display) -> Error {
    Error::spec(format!("re-reading {}: {e}", out.display()))
}
