//! The engines' input contract, checked once: [`Engine`](crate::Engine) runs the check of an
//! op here, then hands the inputs to one implementation
//! ([`Kernels`](crate::kernels::Kernels)), which assumes them valid and does not check again.
//!
//! Every check returns an [`Error`] naming the parameter; none panics.

use crate::error::{Error, Result};
use crate::image::{ImageBuf, ImageRef, RemapLut, SampleOptions};
use crate::rig::{BlendOptions, OutputSurface};
use crate::view::View;

/// Checks that an image's size is in range and its data length matches its size and format.
pub(crate) fn check_image(what: &'static str, img: ImageRef<'_>) -> Result<()> {
    crate::image::check_size(what, img.width, img.height)?;
    let want = img.stride() * img.height as usize;
    if img.data.len() != want {
        return Err(Error::param(
            what,
            format!(
                "{} bytes for a {}x{} {:?} image (expected {want})",
                img.data.len(),
                img.width,
                img.height,
                img.format
            ),
        ));
    }
    Ok(())
}

/// Checks a LUT's size and its entry count against it.
pub(crate) fn check_lut(lut: &RemapLut) -> Result<()> {
    crate::image::check_size("LUT size", lut.width, lut.height)?;
    if lut.map.len() != lut.width as usize * lut.height as usize {
        return Err(Error::param(
            "LUT",
            format!("{} entries for {}x{}", lut.map.len(), lut.width, lut.height),
        ));
    }
    Ok(())
}

/// Checks that `dst` (if any) is a whole image of the output's size and the source's format.
pub(crate) fn check_dst(
    src: ImageRef<'_>,
    width: u32,
    height: u32,
    dst: Option<&ImageBuf>,
) -> Result<()> {
    if let Some(d) = dst {
        check_image("destination image", d.into())?;
        if (d.width, d.height, d.format) != (width, height, src.format) {
            return Err(Error::param(
                "destination image",
                format!(
                    "{}x{} {:?}, expected {width}x{height} {:?} (the LUT's size, the source's format)",
                    d.width, d.height, d.format, src.format
                ),
            ));
        }
    }
    Ok(())
}

/// The inputs of a LUT: a valid view (a `Camera` is valid by construction).
pub(crate) fn lut(view: &View) -> Result<()> {
    view.validate()
}

/// The inputs of a remap: options valid for the source's format, a whole source image, a
/// whole LUT and a destination (if any) of the LUT's size and the source's format.
pub(crate) fn remap(
    src: ImageRef<'_>,
    lut: &RemapLut,
    opts: &SampleOptions,
    dst: Option<&ImageBuf>,
) -> Result<()> {
    opts.validate(src.format)?;
    check_image("source image", src)?;
    check_lut(lut)?;
    check_dst(src, lut.width, lut.height, dst)
}

/// The inputs of a fused undistortion: options valid for the source's format, a whole source
/// image, a valid view (a `Camera` is valid by construction).
pub(crate) fn undistort(view: &View, src: ImageRef<'_>, opts: &SampleOptions) -> Result<()> {
    opts.validate(src.format)?;
    check_image("source image", src)?;
    view.validate()
}

/// The inputs of a rig camera map: a valid surface and blend (the camera's `OcamModel` is
/// valid by construction).
pub(crate) fn rig_map(surface: &OutputSurface, blend: &BlendOptions) -> Result<()> {
    surface.validate()?;
    blend.validate()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::PixelFormat;

    #[test]
    fn bad_shapes_are_errors() -> Result<()> {
        let src = ImageBuf::new(4, 3, PixelFormat::GrayF32)?;
        let lut = RemapLut::new(2, 2, vec![[0.0, 0.0]; 4])?;
        let opts = SampleOptions::default();
        let wrong_size = ImageBuf::new(3, 2, PixelFormat::GrayF32)?;
        let wrong_format = ImageBuf::new(2, 2, PixelFormat::Gray8)?;
        assert!(remap((&src).into(), &lut, &opts, Some(&wrong_size)).is_err());
        assert!(remap((&src).into(), &lut, &opts, Some(&wrong_format)).is_err());
        let mut short = src.clone();
        short.data.pop();
        assert!(remap((&short).into(), &lut, &opts, None).is_err());
        let mut bad_lut = lut.clone();
        bad_lut.map.pop();
        assert!(remap((&src).into(), &bad_lut, &opts, None).is_err());
        assert!(remap((&src).into(), &lut, &opts, None).is_ok());
        Ok(())
    }
}
