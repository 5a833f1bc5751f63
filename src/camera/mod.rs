//! Camera models as plain structs with f64 CPU reference methods.

pub mod chebyshev;
mod lsq;
pub mod ocam;
pub mod pinhole;
pub mod profile;

pub use chebyshev::InvpolChebyshev;
pub use ocam::{FieldOfView, InvpolFit, InvpolFitOptions, OcamCoeffs, OcamModel, RoundTripError};
pub use pinhole::Pinhole;
pub use profile::{LensProfile, ProfileOptions};
