//! The f64 CPU twin of every GPU entry point: the test oracle and the no-GPU backend.

mod lut;
mod unproject;

pub use lut::{lut, lut_f64};
pub use unproject::unproject_map;
