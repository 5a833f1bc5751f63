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
    /// camchain, ROS camera_info, basalt calibration JSON, COLMAP cameras.txt or MATLAB fisheyeIntrinsics JSON (told from the
    /// content).
    #[arg(long, value_name = "FILE")]
    pub calib: PathBuf,
    /// The camera of a multi-camera file: Kalibr's camN (default cam0), basalt's index
    /// (default 0), COLMAP's CAMERA_ID (default the first).
    #[arg(long, value_name = "NAME")]
    pub camera: Option<String>,
    /// The model, where the file leaves it open: an OpenCV vector of 4 coefficients is kb4 or
    /// radtan (for any other file it must agree with the file).
    #[arg(long, value_name = "MODEL", value_parser = choice::<ModelKind>())]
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

/// The projection `--method` asks for on `camera` ([`Camera::projection_for`]), its error a
/// usage error.
pub fn projection_for(
    method: Option<Projection>,
    camera: &Camera,
    what: &str,
) -> Result<Projection, UsageError> {
    camera
        .projection_for(method, what)
        .map_err(|e| UsageError(e.to_string()))
}
