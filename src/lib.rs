//! # omniwarp
//!
//! Undistortion of fisheye and omnidirectional images (OCamCalib, Kannala-Brandt, OpenCV
//! radial-tangential, Mei, UCM, EUCM, double sphere and FOV: [`Camera`]) on the GPU through WebGPU (wgpu + WGSL, the default `gpu` feature), a native SIMD CPU engine, an f64
//! twin of every kernel as test oracle ([`Engine`] runs all three), and camera extrinsics as Lie groups (SO3, SE3, Sim3).
//!
//! ```
//! let model = omniwarp::io::ocamcalib::parse_str(omniwarp::assets::SAMPLE_CALIB, "sample")?;
//! let ray = model.cam2world(model.xc, model.yc); // the optical axis is -z
//! assert!((ray.z + 1.0).abs() < 1e-12);
//! let px = model.world2cam(glam::DVec3::new(0.3, 0.1, -1.0)); // toolbox (invpol) projection
//! let exact = model.world2cam_exact(glam::DVec3::new(0.3, 0.1, -1.0)).unwrap();
//! assert!(px.distance(exact) < 0.1);
//! # Ok::<(), omniwarp::Error>(())
//! ```
//!
//! Conventions: pixels are (row, col), 0-based, integer values at pixel centres; the OCamCalib
//! camera frame has x down the rows, y along the columns and the optical axis along -z.
#![deny(missing_docs)]

pub mod assets;
pub mod camera;
pub mod convert;
pub(crate) mod de;
pub mod engine;
pub mod error;
pub mod footprint;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod image;
pub mod io;
pub(crate) mod kernels;
pub mod lie;
mod names;
pub(crate) mod native;
pub mod realtime;
pub mod reference;
pub mod report;
pub mod rig;
pub(crate) mod sampling;
pub mod view;

pub use camera::{Camera, LensParams, ModelKind, OcamCoeffs, OcamModel, Pinhole, Projection};
pub use engine::{batch, workloads};
pub use engine::{Engine, EngineChoice, PreparedLut, Strategy, Undistorter};
pub use error::{Error, GpuErrorKind, Result};
pub use image::{Border, ImageBuf, ImageRef, Interp, PixelFormat, RemapLut, SampleOptions, Size};
pub use lie::{Sim3, SE3, SO3};
pub use names::Spelling;
pub use rig::{OutputSurface, Rig, RigCamera};
pub use view::fit;
pub use view::{NamedView, View, ViewKind, ViewName, ViewSpec};
