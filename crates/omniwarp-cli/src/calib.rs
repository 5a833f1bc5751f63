//! `--calib FILE [--camera NAME] [--calib-model MODEL]`: the calibration of every command that
//! takes one, loaded by [`CalibArgs::load`]; and the `--method` rule of every model
//! ([`projection_for`]).

use std::path::{Path, PathBuf};

use clap::Args;
use omniwarp::camera::ModelKind;
use omniwarp::io::calib::Select;
use omniwarp::{Camera, Projection};

use crate::warp::choice;
use crate::UsageError;

/// The calibration: a file of any supported format and, where the file leaves it open, which
/// camera and which model.
#[derive(Debug, Args)]
pub struct CalibArgs {
    /// The calibration file: OCamCalib calib_results.txt, OpenCV FileStorage YAML/XML, Kalibr
    /// camchain, ROS camera_info, basalt calibration JSON or COLMAP cameras.txt (told from the
    /// content).
    #[arg(long, value_name = "FILE")]
    pub calib: PathBuf,
    /// The camera of a multi-camera file: Kalibr's camN (default cam0), basalt's index
    /// (default 0), COLMAP's CAMERA_ID (default the first).
    #[arg(long, value_name = "NAME")]
    pub camera: Option<String>,
    /// The model, where the file leaves it open: an OpenCV vector of 4 coefficients is kb4 or
    /// radtan (for any other file it must agree with the file).
    #[arg(long, value_name = "MODEL", value_parser = choice(&ModelKind::ALL, ModelKind::name))]
    pub calib_model: Option<ModelKind>,
}

impl CalibArgs {
    /// The file (for messages and the output checks).
    pub fn path(&self) -> &Path {
        &self.calib
    }

    /// Reads and validates the camera (exit 1 with one error line on a bad file).
    pub fn load(&self) -> anyhow::Result<Camera> {
        let sel = Select {
            camera: self.camera.clone(),
            model: self.calib_model,
        };
        Ok(omniwarp::io::read_camera_with(&self.calib, &sel)?)
    }
}

/// The help of every `--method`.
pub const METHOD_HELP: &str = "How rays become fisheye pixels: invpol (the toolbox's inverse \
     polynomial) or exact (the exact inverse), for OCamCalib; the other models project exactly \
     and take only exact. Default: invpol for OCamCalib, exact otherwise.";

/// The projection `--method` asks for on `camera`: its default (invpol for OCamCalib, exact
/// for every other model, which has no inverse polynomial), or the one given; `invpol` given
/// for a model other than OCamCalib is a usage error naming the model (`what` names the
/// camera in the message, e.g. "the calibration").
pub fn projection_for(
    method: Option<Projection>,
    camera: &Camera,
    what: &str,
) -> Result<Projection, UsageError> {
    let ocam = camera.kind() == ModelKind::Ocamcalib;
    match method {
        None if ocam => Ok(Projection::Invpol),
        None => Ok(Projection::Exact),
        Some(Projection::Invpol) if !ocam => Err(UsageError(format!(
            "--method invpol: {what} is a {} camera, which has no inverse polynomial (only \
             OCamCalib has one); use --method exact or leave --method out",
            camera.kind()
        ))),
        Some(p) => Ok(p),
    }
}
