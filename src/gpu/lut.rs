//! Driver of `shaders/lut.wgsl`. The twin is [`crate::cpu::lut`].

use crate::camera::OcamModel;
use crate::error::{Error, Result};
use crate::gpu::readback::read_buffer;
use crate::gpu::uniforms::{OcamParams, ViewParams};
use crate::gpu::{shaders, GpuContext};
use crate::image::RemapLut;
use crate::view::{Projection, View};

/// Workgroup edge of the LUT kernel.
const WORKGROUP: u32 = 16;

/// Bytes per LUT entry (vec2<f32>).
const ENTRY_BYTES: u64 = 8;

/// The remap LUT of `view` on the GPU, in row tiles that fit the binding limit.
pub fn lut(
    ctx: &GpuContext,
    model: &OcamModel,
    view: &View,
    projection: Projection,
) -> Result<RemapLut> {
    model.validate()?;
    crate::image::check_size("output size", view.width, view.height)?;
    let pipeline = ctx.pipeline(shaders::LUT.name, &shaders::LUT.source(), &[])?;
    let cam = ctx.uniform("ocam", &OcamParams::new(model));
    let row_bytes = u64::from(view.width) * ENTRY_BYTES;
    let tile_rows = (ctx.binding_limit() / row_bytes).min(u64::from(view.height)) as u32;
    if tile_rows == 0 {
        return Err(Error::Gpu(format!(
            "one LUT row ({row_bytes} bytes) exceeds the binding limit of {} bytes",
            ctx.binding_limit()
        )));
    }
    let mut map = Vec::with_capacity(view.width as usize * view.height as usize);
    let mut row0 = 0;
    while row0 < view.height {
        let rows = tile_rows.min(view.height - row0);
        let size = u64::from(rows) * row_bytes;
        let params = ctx.uniform("view", &ViewParams::new(view, projection, row0, rows));
        let out = ctx.buffer(
            "lut",
            size,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let bind = ctx.bind_group(&pipeline, &[&cam, &params, &out]);
        let mut enc = ctx.encoder();
        let groups = (view.width.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP));
        ctx.dispatch(&mut enc, &pipeline, &bind, groups);
        ctx.queue.submit([enc.finish()]);
        map.extend(read_buffer::<[f32; 2]>(ctx, &out, size)?);
        row0 += rows;
    }
    ctx.check("lut")?;
    RemapLut::new(view.width, view.height, map)
}
