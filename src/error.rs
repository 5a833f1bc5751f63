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
    /// A rig file (TOML) could not be read or is malformed.
    #[error("{}: {}{msg}", path.display(), line.map(|l| format!("line {l}: ")).unwrap_or_default())]
    RigFile {
        /// The file (or the name given for text parsed from a string).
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
    /// A request (a [`ViewSpec`](crate::view::ViewSpec), a fill value) that contradicts
    /// itself, names something unknown or is out of range: the caller's mistake (the CLI's
    /// exit status 2, the service's 400). The message names options as the CLI's flags
    /// (`--sf`), which are the serde field names with `-` for `_`.
    #[error("{0}")]
    Spec(String),
    /// A Lie-group constructor was given something that is not a group element.
    #[error(transparent)]
    Lie(#[from] crate::lie::LieError),
    /// A GPU operation failed: no adapter, no device, a binding limit, a validation error,
    /// a lost device or a failed readback ([`GpuErrorKind`]).
    #[error("{detail}")]
    Gpu {
        /// What kind of failure.
        kind: GpuErrorKind,
        /// The operation that failed (`"lut"`, `"remap"`, `"readback"`, `"frame loop"`, ...).
        op: &'static str,
        /// The message, naming the operation and what went wrong.
        detail: String,
    },
    /// A command's outputs would overwrite one of its inputs or each other.
    #[error("{0}")]
    OutputClash(String),
    /// A file could not be read or written: the message names the file, the I/O error is the
    /// [`source`](std::error::Error::source) (so a report of the chain, such as anyhow's
    /// `{:#}`, reads `path: error`).
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        error: std::io::Error,
    },
}

/// What kind of GPU failure an [`Error::Gpu`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum GpuErrorKind {
    /// No GPU adapter could be found (or the library was built without the `gpu` feature).
    NoAdapter,
    /// An adapter was found but no device could be created on it.
    Device,
    /// The work does not fit the device's storage binding limit.
    BindingLimit,
    /// The driver reported a validation error.
    Validation,
    /// The driver ran out of memory.
    OutOfMemory,
    /// Waiting for the device failed (a lost device, a timeout).
    Wait,
    /// Mapping a buffer for readback or upload failed.
    Map,
    /// An internal invariant failed (a poisoned lock, a lost frame): a bug.
    Internal,
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::Gpu`] whose message is `detail`.
    pub(crate) fn gpu(kind: GpuErrorKind, op: &'static str, detail: impl Into<String>) -> Self {
        Error::Gpu {
            kind,
            op,
            detail: detail.into(),
        }
    }

    /// An [`Error::InvalidParameter`].
    pub(crate) fn param(what: &'static str, msg: impl Into<String>) -> Self {
        Error::InvalidParameter {
            what,
            msg: msg.into(),
        }
    }
}

impl Error {
    /// An [`Error::Spec`].
    pub(crate) fn spec(msg: impl Into<String>) -> Self {
        Error::Spec(msg.into())
    }
}

/// The longest run of non-blank characters an error message echoes from its input.
pub const MAX_ECHOED_CHARS: usize = 80;

/// `text` with every run of non-blank characters longer than [`MAX_ECHOED_CHARS`] cut to that
/// length plus `...(N chars)`, so that an error about a huge token stays one short line.
///
/// ```
/// let long = "x".repeat(1000);
/// let msg = omniwarp::error::clip(&format!("--yaw {long} is not a number"));
/// assert!(msg.len() < 120 && msg.ends_with("...(1000 chars) is not a number"));
/// ```
pub fn clip(text: &str) -> String {
    let mut out = String::with_capacity(text.len().min(4 * MAX_ECHOED_CHARS));
    let mut run = 0usize;
    let mut cut = 0usize;
    let flush = |out: &mut String, cut: &mut usize, run: usize| {
        if *cut > 0 {
            out.push_str(&format!("...({run} chars)"));
            *cut = 0;
        }
    };
    for c in text.chars() {
        if c.is_whitespace() {
            flush(&mut out, &mut cut, run);
            run = 0;
            out.push(c);
            continue;
        }
        run += 1;
        if run <= MAX_ECHOED_CHARS {
            out.push(c);
        } else {
            cut += 1;
        }
    }
    flush(&mut out, &mut cut, run);
    out
}
