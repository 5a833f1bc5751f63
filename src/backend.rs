//! The library's entry points with an explicit backend: the GPU, the native f32 CPU path, or
//! the f64 CPU twin.

use crate::camera::OcamModel;
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::image::{ImageBuf, RemapLut, SampleOptions};
use crate::view::{Projection, View};

/// Where per-pixel work runs.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Backend<'a> {
    /// The WGSL kernels on a wgpu device.
    Gpu(&'a GpuContext),
    /// The f64 CPU twin (the test oracle; no GPU needed).
    Cpu,
    /// The native CPU fast path ([`crate::native`]): f32 on every core, within the GPU
    /// kernels' accuracy contract; the choice when the only GPU is a software one.
    Native,
}

impl Backend<'_> {
    /// A short name for messages: the adapter, or "CPU".
    pub fn name(&self) -> String {
        match self {
            Backend::Gpu(ctx) => ctx.adapter().to_string(),
            Backend::Cpu => "CPU (f64 reference)".into(),
            Backend::Native => format!("native CPU (f32, {} threads)", crate::native::threads()),
        }
    }

    /// The remap LUT of `view`: for every output pixel, the fisheye (col, row) it shows.
    pub fn lut(&self, model: &OcamModel, view: &View, projection: Projection) -> Result<RemapLut> {
        match self {
            Backend::Gpu(ctx) => crate::gpu::lut::lut(ctx, model, view, projection),
            Backend::Cpu => crate::cpu::lut(model, view, projection),
            Backend::Native => crate::native::lut(model, view, projection),
        }
    }

    /// Samples `src` through `lut` (`dst` is the starting destination for transparent borders).
    pub fn remap(
        &self,
        src: &ImageBuf,
        lut: &RemapLut,
        opts: &SampleOptions,
        dst: Option<&ImageBuf>,
    ) -> Result<ImageBuf> {
        opts.validate(src.format)?;
        match self {
            Backend::Gpu(ctx) => crate::gpu::remap::remap(ctx, src, lut, opts, dst),
            Backend::Cpu => crate::cpu::remap(src, lut, opts, dst),
            Backend::Native => crate::native::remap(src, lut, opts, dst),
        }
    }

    /// Undistorts `src` into `view`: on the GPU the fused kernel (mapping computed per pixel,
    /// no LUT in memory), natively the mapping per band of rows then its sampling (in cache),
    /// on the f64 CPU twin the LUT then the remap.
    pub fn undistort(
        &self,
        model: &OcamModel,
        view: &View,
        projection: Projection,
        src: &ImageBuf,
        opts: &SampleOptions,
    ) -> Result<ImageBuf> {
        opts.validate(src.format)?;
        match self {
            Backend::Gpu(ctx) => {
                crate::gpu::undistort::undistort(ctx, model, view, projection, src, opts, None)
            }
            Backend::Cpu => {
                let lut = crate::cpu::lut(model, view, projection)?;
                crate::cpu::remap(src, &lut, opts, None)
            }
            Backend::Native => crate::native::undistort(model, view, projection, src, opts),
        }
    }
}
