//! Rig rendering on an engine: every camera's map and warp, then the blend.

use crate::error::{Error, Result};
use crate::image::{Border, ImageBuf, SampleOptions};
use crate::rig::{blend, OutputSurface, Rig, RigOptions, RigRender};

use super::Engine;

impl Engine {
    /// Renders `surface` from the rig's cameras: `images[i]` is camera i's image (its
    /// calibration's size; all in one pixel format). Per camera its map
    /// ([`Engine::rig_map`]) and the image sampled through it ([`Engine::remap`]), then the
    /// weighted [`blend`].
    pub fn render_rig(
        &self,
        rig: &Rig,
        surface: &OutputSurface,
        images: &[ImageBuf],
        opts: &RigOptions,
    ) -> Result<RigRender> {
        surface.validate()?;
        rig.blend.validate()?;
        if images.len() != rig.cameras.len() {
            return Err(Error::param(
                "rig images",
                format!(
                    "{} images for {} cameras (one per camera, in the rig's order)",
                    images.len(),
                    rig.cameras.len()
                ),
            ));
        }
        let format = images.first().map(|i| i.format);
        for (cam, img) in rig.cameras.iter().zip(images) {
            if (img.width, img.height) != (cam.model.width(), cam.model.height()) {
                return Err(Error::param(
                    "rig images",
                    format!(
                        "the image of camera `{}` is {}x{}, its calibration {}x{}",
                        cam.name,
                        img.width,
                        img.height,
                        cam.model.width(),
                        cam.model.height()
                    ),
                ));
            }
            if Some(img.format) != format {
                return Err(Error::param(
                    "rig images",
                    format!(
                        "the image of camera `{}` is {:?}, the first camera's {:?}: give all in one format",
                        cam.name, img.format, format
                    ),
                ));
            }
        }
        let sample = SampleOptions {
            border: Border::Constant,
            ..opts.sample
        };
        let mut maps = Vec::with_capacity(images.len());
        let mut warped = Vec::with_capacity(images.len());
        for (cam, img) in rig.cameras.iter().zip(images) {
            let map = self.rig_map(cam, surface, &rig.blend, opts.projection)?;
            warped.push(self.remap(img, &map.lut, &sample, None)?);
            maps.push(map);
        }
        blend(&warped, &maps, opts.sample.fill)
    }
}
