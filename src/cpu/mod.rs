//! The f64 CPU twin of every GPU entry point: the test oracle and the no-GPU backend.

mod unproject;

pub use unproject::unproject_map;
