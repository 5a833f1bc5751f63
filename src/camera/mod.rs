//! Camera models: plain parameter structs with f64 reference methods, and [`Camera`], the
//! validated camera of any model that the engines, views, plans and rigs take.

pub mod chebyshev;
pub mod ds;
pub mod eucm;
pub mod fov;
pub mod kb4;
pub mod lens;
mod lsq;
pub mod mei;
pub mod model;
pub mod ocam;
pub mod pinhole;
pub mod profile;
pub mod radtan;
pub mod ucm;

pub use chebyshev::InvpolChebyshev;
pub use ds::DoubleSphere;
pub use eucm::Eucm;
pub use fov::Fov;
pub use kb4::Kb4;
pub use lens::{Lens, Limits};
pub use mei::Mei;
pub use model::{
    cv_to_ocam, ocam_to_cv, Axes, Camera, LensParams, ModelKind, Projection, Projector,
};
pub use ocam::{FieldOfView, InvpolFit, InvpolFitOptions, OcamCoeffs, OcamModel, RoundTripError};
pub use pinhole::Pinhole;
pub use profile::{LensProfile, ProfileOptions};
pub use radtan::Radtan;
pub use ucm::Ucm;
