//! The f64 twin of every kernel: exact, slow, the test oracle. Run it as
//! [`Engine::Reference`](crate::Engine::Reference); the functions here are the few results
//! only the oracle gives (f64 maps, `None` where the lens does not see), for tests that compare
//! an engine against it.

mod lut;
mod remap;
mod rig;
mod sample;
mod unproject;

use glam::{DVec2, DVec3, Vec3};

use crate::camera::Camera;
use crate::error::Result;
use crate::image::{ImageBuf, ImageRef, RemapLut, SampleOptions};
use crate::kernels::Kernels;
use crate::lie::SO3;
use crate::rig::{BlendOptions, CameraMap, OutputSurface, RigCamera};
use crate::view::{Projection, View};

/// For every output pixel of `view`, the fisheye pixel (col, row) it shows, in f64; `None`
/// where the lens does not see the ray (only with [`Projection::Exact`]).
pub fn lut_f64(model: &Camera, view: &View, projection: Projection) -> Result<Vec<Option<DVec2>>> {
    // The camera is not validated again: a `Camera` is valid by construction.
    view.validate()?;
    Ok(lut::map(model, view, projection))
}

/// For every output pixel of `surface`, the fisheye (col, row) of `camera` that shows its
/// point and the blend weight, in f64; `None` where the camera does not see it
/// ([`RigCamera::source`]).
pub fn rig_map_f64(
    camera: &RigCamera,
    surface: &OutputSurface,
    blend: &BlendOptions,
    projection: Projection,
) -> Result<Vec<Option<(DVec2, f64)>>> {
    // The camera is not validated again: a `Camera` is valid by construction.
    surface.validate()?;
    blend.validate()?;
    Ok(rig::map(camera, surface, blend, projection))
}

/// The unit ray of every pixel of the model's image, rotated by `rotation`, row-major, in f64.
pub fn unproject_map(model: &Camera, rotation: &SO3) -> Result<Vec<DVec3>> {
    // The camera is not validated again: a `Camera` is valid by construction.
    Ok(unproject::map(model, rotation))
}

/// The f64 reference as an engine implementation.
pub(crate) struct Reference;

impl Kernels for Reference {
    fn name(&self) -> String {
        "CPU (f64 reference)".into()
    }

    fn lut(&self, model: &Camera, view: &View, projection: Projection) -> Result<RemapLut> {
        lut::lut(model, view, projection)
    }

    fn remap(
        &self,
        src: ImageRef<'_>,
        lut: &RemapLut,
        opts: &SampleOptions,
        dst: Option<&ImageBuf>,
    ) -> Result<ImageBuf> {
        remap::remap(src, lut, opts, dst)
    }

    fn undistort(
        &self,
        model: &Camera,
        view: &View,
        projection: Projection,
        src: ImageRef<'_>,
        opts: &SampleOptions,
    ) -> Result<ImageBuf> {
        let lut = lut::lut(model, view, projection)?;
        remap::remap(src, &lut, opts, None)
    }

    fn unproject(&self, model: &Camera, rotation: &SO3) -> Result<Vec<Vec3>> {
        Ok(unproject::map(model, rotation)
            .into_iter()
            .map(|r| r.as_vec3())
            .collect())
    }

    fn rig_map(
        &self,
        camera: &RigCamera,
        surface: &OutputSurface,
        blend: &BlendOptions,
        projection: Projection,
    ) -> Result<CameraMap> {
        rig::rig_map(camera, surface, blend, projection)
    }
}
