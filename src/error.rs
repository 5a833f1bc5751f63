//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong in omniwarp, each variant naming what was wrong.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A calibration file could not be read or is malformed.
    #[error("{}{}: {msg}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Calib {
        /// The file (or `<memory>` for text parsed from a string).
        path: PathBuf,
        /// The 1-based line, when the problem is on one line.
        line: Option<usize>,
        /// What was expected and what was found.
        msg: String,
    },
    /// A pose path (keyframes CSV) could not be read or is malformed.
    #[error("{}{}: {msg}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    PosePath {
        /// The file (or `<memory>` for text parsed from a string).
        path: PathBuf,
        /// The 1-based line, when the problem is on one line.
        line: Option<usize>,
        /// What was expected and what was found.
        msg: String,
    },
    /// A data file (image, LUT) could not be read or is malformed.
    #[error("{}: {msg}", path.display())]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        msg: String,
    },
    /// A camera model or view parameter is out of its valid range.
    #[error("invalid {what}: {msg}")]
    InvalidParameter {
        /// The parameter's name.
        what: &'static str,
        /// Why it is invalid.
        msg: String,
    },
    /// A Lie-group constructor was given something that is not a group element.
    #[error(transparent)]
    Lie(#[from] crate::lie::LieError),
    /// No GPU adapter was found or the device could not be created.
    #[error("{0}")]
    Gpu(String),
    /// A file could not be read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error (in the message, not chained, so it is said once).
        error: std::io::Error,
    },
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::InvalidParameter`].
    pub(crate) fn param(what: &'static str, msg: impl Into<String>) -> Self {
        Error::InvalidParameter {
            what,
            msg: msg.into(),
        }
    }
}
