//! Driver of `shaders/lut.wgsl`. The twin is [`crate::reference::lut_f64`].

use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::tiles::run_row_tiles;
use crate::gpu::uniforms::{CameraParams, ViewParams};
use crate::gpu::{shaders, GpuContext};
use crate::image::RemapLut;
use crate::view::{Projection, View};

/// Bytes per LUT entry (vec2<f32>).
const ENTRY_BYTES: u64 = 8;

/// The remap LUT of `view` on the GPU, in row tiles that fit the binding limit.
pub(crate) fn lut(
    ctx: &GpuContext,
    model: &Camera,
    view: &View,
    projection: Projection,
) -> Result<RemapLut> {
    let pipeline = ctx.pipeline(shaders::LUT.name, &shaders::LUT.source(), &[])?;
    let cam = ctx.uniform("ocam", &CameraParams::new(model));
    let params = |row0, rows| ctx.uniform("view", &ViewParams::new(view, projection, row0, rows));
    let size = (view.width, view.height);
    let map = run_row_tiles(ctx, &pipeline, "lut", size, ENTRY_BYTES, &cam, params)?;
    RemapLut::new(view.width, view.height, map)
}
