//! The one interface the engine's implementations share: [`Kernels`], implemented by the f64
//! reference ([`crate::reference`]), the native CPU path ([`crate::native`]) and the GPU
//! (`crate::gpu`). [`Engine`](crate::Engine) checks an op's inputs once
//! (`crate::engine::contract`) and then calls one implementation through this trait, so
//! implementations assume valid inputs and do not check them again.

use glam::{DVec2, DVec3, Vec3};

use crate::camera::Camera;
use crate::error::Result;
use crate::image::{Border, ImageBuf, ImageRef, RemapLut, SampleOptions};
use crate::lie::SO3;
use crate::rig::{BlendOptions, CameraMap, OutputSurface, RigCamera};
use crate::view::{Projection, View};

/// Every per-pixel op of an engine, on inputs the engine has checked (see the module docs).
/// The ops are those of [`Engine`](crate::Engine) of the same name.
pub(crate) trait Kernels {
    /// A short name for messages.
    fn name(&self) -> String;

    /// The remap LUT of `view`.
    fn lut(&self, model: &Camera, view: &View, projection: Projection) -> Result<RemapLut>;

    /// Samples `src` through `lut`, starting from `dst` under a Transparent border.
    fn remap(
        &self,
        src: ImageRef<'_>,
        lut: &RemapLut,
        opts: &SampleOptions,
        dst: Option<&ImageBuf>,
    ) -> Result<ImageBuf>;

    /// Undistorts `src` into `view`.
    fn undistort(
        &self,
        model: &Camera,
        view: &View,
        projection: Projection,
        src: ImageRef<'_>,
        opts: &SampleOptions,
    ) -> Result<ImageBuf>;

    /// The rotated unit ray of every fisheye pixel.
    fn unproject(&self, model: &Camera, rotation: &SO3) -> Result<Vec<Vec3>>;

    /// cam2world for a batch of pixels (row, col), `None` where the model has no ray; by
    /// default the model's f64 arithmetic (the CPU engines: for OCamCalib bit for bit the
    /// toolbox).
    fn cam2world(&self, model: &Camera, pixels: &[DVec2]) -> Result<Vec<Option<DVec3>>> {
        Ok(pixels.iter().map(|p| model.cam2world(p.x, p.y)).collect())
    }

    /// world2cam for a batch of rays; by default in f64 (for OCamCalib the toolbox's invpol
    /// projection, or the exact inverse).
    fn world2cam(
        &self,
        model: &Camera,
        rays: &[DVec3],
        projection: Projection,
    ) -> Result<Vec<Option<DVec2>>> {
        let proj = model.projector();
        Ok(rays
            .iter()
            .map(|&r| proj.world2cam(r, projection))
            .collect())
    }

    /// The map of a rig camera onto a surface.
    fn rig_map(
        &self,
        camera: &RigCamera,
        surface: &OutputSurface,
        blend: &BlendOptions,
        projection: Projection,
    ) -> Result<CameraMap>;
}

/// The destination image a sampling op starts from, if any: `dst` under
/// [`Border::Transparent`] (whose unsampled pixels keep it), else none (a zeroed output).
pub(crate) fn kept_output<'a>(
    opts: &SampleOptions,
    dst: Option<&'a ImageBuf>,
) -> Option<&'a ImageBuf> {
    dst.filter(|_| opts.border == Border::Transparent)
}

/// The starting output of a sampling op over checked inputs: [`kept_output`]'s copy, else a
/// zeroed image of `width` x `height` in the source's format.
pub(crate) fn initial_output(
    src: ImageRef<'_>,
    width: u32,
    height: u32,
    opts: &SampleOptions,
    dst: Option<&ImageBuf>,
) -> Result<ImageBuf> {
    match kept_output(opts, dst) {
        Some(d) => Ok(d.clone()),
        None => ImageBuf::new(width, height, src.format),
    }
}
