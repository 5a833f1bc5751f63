//! File formats: calibration files, images, `.npy` LUTs.

pub mod image;
mod jpeg;
pub mod npy;
pub mod ocamcalib;
pub mod outputs;

use std::path::Path;

use crate::error::Result;

/// Writes a file atomically: `write` fills a temporary file in the same folder, which is then
/// renamed over `path`, so a reader never sees a half-written file and a failure leaves any
/// existing file as it was (a [`outputs::Staged`] set of one file).
pub(crate) fn atomic_write(
    path: &Path,
    write: impl FnOnce(std::fs::File) -> std::io::Result<()>,
) -> Result<()> {
    let mut staged = outputs::Staged::new();
    staged.add_with(path, write)?;
    staged.commit()
}
