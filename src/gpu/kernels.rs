//! Kernel drivers: upload parameters, dispatch, read back. Nothing geometric lives here.

use glam::Vec3;

use crate::camera::OcamModel;
use crate::error::{Error, Result};
use crate::gpu::readback::read_buffer;
use crate::gpu::uniforms::{mat3, OcamParams, UnprojectParams};
use crate::gpu::{shaders, GpuContext};
use crate::lie::SO3;

/// Workgroup edge of the 2-D kernels (16 x 16 = 256 invocations, the WebGPU default limit).
const WORKGROUP: u32 = 16;

/// Bytes per ray in the unprojection output (vec4<f32>).
const RAY_BYTES: u64 = 16;

/// The unprojection map on the GPU: the unit ray of every pixel of the model's image, rotated
/// by `rotation` (camera frame -> target frame), row-major. The twin is
/// [`crate::cpu::unproject_map`].
pub fn unproject_map(ctx: &GpuContext, model: &OcamModel, rotation: &SO3) -> Result<Vec<Vec3>> {
    model.validate()?;
    let (w, h) = (model.width, model.height);
    let pipeline = ctx.pipeline(shaders::UNPROJECT.name, &shaders::UNPROJECT.source(), &[])?;
    let cam = ctx.uniform("ocam", &OcamParams::new(model));
    // Rows per tile so that one tile's output fits the storage binding limit.
    let max_binding = ctx.binding_limit();
    let row_bytes = u64::from(w) * RAY_BYTES;
    let tile_rows = (max_binding / row_bytes).min(u64::from(h)) as u32;
    if tile_rows == 0 {
        return Err(Error::Gpu(format!(
            "one row of {w} rays ({row_bytes} bytes) exceeds the device's binding limit"
        )));
    }
    let mut out = Vec::with_capacity(w as usize * h as usize);
    let mut row0 = 0;
    while row0 < h {
        let rows = tile_rows.min(h - row0);
        let size = u64::from(rows) * row_bytes;
        let params = UnprojectParams {
            rotation: mat3(rotation),
            width: w,
            rows,
            row0,
            _pad: 0,
        };
        let pbuf = ctx.uniform("unproject params", &params);
        let rays = ctx.buffer(
            "rays",
            size,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let bind = ctx.bind_group(&pipeline, &[&cam, &pbuf, &rays]);
        let mut enc = ctx.encoder();
        let groups = (w.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP));
        ctx.dispatch(&mut enc, &pipeline, &bind, groups);
        ctx.queue.submit([enc.finish()]);
        let tile: Vec<[f32; 4]> = read_buffer(ctx, &rays, size)?;
        out.extend(tile.iter().map(|r| Vec3::new(r[0], r[1], r[2])));
        row0 += rows;
    }
    ctx.check("unproject")?;
    Ok(out)
}
