//! Lie groups for camera extrinsics: rotations [`SO3`], rigid motions [`SE3`],
//! similarities [`Sim3`], and vehicle/camera frame helpers ([`CameraPose`]).
//!
//! All groups use `f64` and glam's `D*` types. Tangent vectors are ordered as in
//! Sophus: translation part first, then rotation (then log-scale for [`Sim3`]).

mod frames;
mod se3;
mod sim3;
mod so3;

pub use frames::{ocam_from_opencv, opencv_from_ocam, CameraPose};
pub use se3::{Twist, SE3};
pub use sim3::{Sim3, SimTwist};
pub use so3::SO3;

/// Errors from the fallible constructors of the Lie-group types.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LieError {
    /// A 3x3 matrix is not (close enough to) a proper rotation.
    #[error(
        "matrix is not a rotation: orthogonality error ‖RᵀR − I‖_F = {orthogonality_error:e} \
         (tolerance {tolerance:e}), determinant = {determinant}"
    )]
    NotARotation {
        /// Frobenius norm of `RᵀR − I` of the input.
        orthogonality_error: f64,
        /// Determinant of the input (must be positive).
        determinant: f64,
        /// Largest orthogonality error that is accepted.
        tolerance: f64,
    },
    /// A quaternion is zero, subnormal or non-finite and cannot be normalised.
    #[error("quaternion cannot be normalised to a rotation: its norm is {norm}")]
    InvalidQuaternion {
        /// Euclidean norm of the offending quaternion.
        norm: f64,
    },
    /// The bottom row of a homogeneous 4x4 matrix is not `[0, 0, 0, 1]`.
    #[error("bottom row of a homogeneous transform must be [0, 0, 0, 1], got {bottom_row:?}")]
    NotHomogeneous {
        /// The bottom row that was found.
        bottom_row: [f64; 4],
    },
    /// A similarity scale is zero, negative or non-finite.
    #[error("similarity scale must be finite and positive, got {scale}")]
    InvalidScale {
        /// The offending scale.
        scale: f64,
    },
    /// An input contains NaN or infinity.
    #[error("{what} contains a non-finite value (NaN or infinity)")]
    NonFinite {
        /// Which input was non-finite.
        what: &'static str,
    },
}
