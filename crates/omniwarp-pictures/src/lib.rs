//! omniwarp's pictures: the lens-profile plot (`omniwarp info --plot`, Python's
//! `Camera.profile_plot`) and contact sheets (`omniwarp demo`), drawn in pure Rust with a font
//! compiled into the crate, so no system font library is needed.
//!
//! ```no_run
//! use std::path::Path;
//! let camera = omniwarp::io::read_camera(Path::new("calib_results.txt"))?;
//! let report = omniwarp::report::CalibrationReport::new(camera);
//! omniwarp_pictures::plot::write(&report, "calib_results.txt", Path::new("profile.png"))?;
//! # Ok::<(), omniwarp_pictures::Error>(())
//! ```

pub mod font;
pub mod plot;
pub mod sheet;

/// What can go wrong drawing a picture.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The lens plot draws OCamCalib's inverse polynomial, which this camera model lacks.
    #[error(
        "the lens plot draws OCamCalib's lens curve and inverse-polynomial error; a {0} \
         calibration has no inverse polynomial"
    )]
    NoInversePolynomial(omniwarp::ModelKind),
    /// Drawing failed (a bug: for example the embedded font did not parse).
    #[error("drawing the picture: {0}")]
    Draw(String),
    /// The library's error (writing the file).
    #[error(transparent)]
    Library(#[from] omniwarp::Error),
}

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>>
    for Error
{
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> Self {
        Error::Draw(e.to_string())
    }
}

/// The crate's result.
pub type Result<T, E = Error> = std::result::Result<T, E>;
