//! One driver per WGSL kernel, and [`GpuContext`] as an engine implementation.

mod lut;
pub(crate) mod points;
mod remap;
mod rig_map;
mod undistort;
mod unproject;

use glam::{DVec2, DVec3, Vec3};

use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::image::{ImageBuf, ImageRef, Interp, RemapLut, SampleOptions};
use crate::kernels::Kernels;
use crate::lie::SO3;
use crate::rig::{BlendOptions, CameraMap, OutputSurface, RigCamera};
use crate::view::{Projection, View};

pub(crate) use remap::remap_tile_count;

impl Kernels for GpuContext {
    fn name(&self) -> String {
        self.adapter().to_string()
    }

    fn lut(&self, model: &Camera, view: &View, projection: Projection) -> Result<RemapLut> {
        lut::lut(self, model, view, projection)
    }

    fn remap(
        &self,
        src: ImageRef<'_>,
        lut: &RemapLut,
        opts: &SampleOptions,
        dst: Option<&ImageBuf>,
    ) -> Result<ImageBuf> {
        remap::remap(self, src, lut, opts, dst)
    }

    /// The fused kernel: the mapping computed per output pixel, no LUT in memory.
    fn undistort(
        &self,
        model: &Camera,
        view: &View,
        projection: Projection,
        src: ImageRef<'_>,
        opts: &SampleOptions,
    ) -> Result<ImageBuf> {
        if opts.interp == Interp::Area {
            // The footprint needs the neighbours' mapping: the GPU LUT, then the area remap.
            let lut = lut::lut(self, model, view, projection)?;
            return remap::remap(self, src, &lut, opts, None);
        }
        undistort::undistort(self, model, view, projection, src, opts, None)
    }

    fn unproject(&self, model: &Camera, rotation: &SO3) -> Result<Vec<Vec3>> {
        unproject::unproject_map(self, model, rotation)
    }

    fn cam2world(&self, model: &Camera, pixels: &[DVec2]) -> Result<Vec<Option<DVec3>>> {
        points::cam2world(self, model, pixels)
    }

    fn world2cam(
        &self,
        model: &Camera,
        rays: &[DVec3],
        projection: Projection,
    ) -> Result<Vec<Option<DVec2>>> {
        points::world2cam(self, model, rays, projection)
    }

    fn rig_map(
        &self,
        camera: &RigCamera,
        surface: &OutputSurface,
        blend: &BlendOptions,
        projection: Projection,
    ) -> Result<CameraMap> {
        rig_map::rig_map(self, camera, surface, blend, projection)
    }
}
