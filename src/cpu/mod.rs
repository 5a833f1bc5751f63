//! The f64 CPU twin of every GPU entry point: the test oracle and the no-GPU backend.

mod lut;
mod remap;
mod rig;
pub(crate) mod sample;
mod unproject;

pub use lut::{lut, lut_f64};
pub use remap::remap;
pub(crate) use remap::{check_dst, check_lut, checked_output};
pub use rig::{rig_map, rig_map_f64};
pub use unproject::unproject_map;
