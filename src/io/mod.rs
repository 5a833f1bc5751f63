//! File formats: calibration files.

pub mod ocamcalib;
