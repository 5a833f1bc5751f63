//! The native remap: validation of the twin, then the band driver over the LUT.

use crate::error::Result;
use crate::image::{ImageBuf, RemapLut, SampleOptions};

use super::band::{self, Map};

/// Remaps `src` through `lut` like [`crate::cpu::remap`] (same contract, same errors), in f32
/// on every core: 8- and 16-bit results within 1 level of the twin, f32 within ~1e-5 relative.
///
/// ```
/// use omniwarp::image::{ImageBuf, PixelFormat, RemapLut, SampleOptions};
/// let src = ImageBuf::from_bytes(2, 1, PixelFormat::Gray8, vec![10, 20])?;
/// let lut = RemapLut::new(1, 1, vec![[0.25, 0.0]])?;
/// let out = omniwarp::native::remap(&src, &lut, &SampleOptions::default(), None)?;
/// assert_eq!(out.data, vec![13]);
/// # Ok::<(), omniwarp::Error>(())
/// ```
pub fn remap(
    src: &ImageBuf,
    lut: &RemapLut,
    opts: &SampleOptions,
    dst: Option<&ImageBuf>,
) -> Result<ImageBuf> {
    let mut out = crate::cpu::checked_output(src, lut, opts, dst)?;
    band::run(
        src,
        &Map::Table(&lut.map),
        lut.width as usize,
        opts,
        &mut out,
    );
    Ok(out)
}
