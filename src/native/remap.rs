//! The native remap: validation of the twin, then the band driver over the LUT.

use crate::cpu::sample::check_image;
use crate::cpu::{check_dst, check_lut};
use crate::error::Result;
use crate::image::{Border, ImageBuf, RemapLut, SampleOptions};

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
    check_image("source image", src)?;
    check_lut(lut)?;
    check_dst(src, lut.width, lut.height, dst)?;
    let mut out = match dst {
        Some(d) if opts.border == Border::Transparent => d.clone(),
        _ => ImageBuf::new(lut.width, lut.height, src.format)?,
    };
    band::run(
        src,
        &Map::Table(&lut.map),
        lut.width as usize,
        opts,
        &mut out,
    );
    Ok(out)
}
