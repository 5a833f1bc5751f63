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

/// Runs a 2-D kernel with bindings (cam, per-tile params, output) over `width` x `height`
/// items of `item_bytes` each, in row tiles whose output fits the binding limit, and returns
/// the items row-major. `params(row0, rows)` makes the tile's uniform.
pub(crate) fn run_row_tiles<T: bytemuck::Pod>(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    what: &str,
    (width, height): (u32, u32),
    item_bytes: u64,
    cam: &wgpu::Buffer,
    params: impl Fn(u32, u32) -> wgpu::Buffer,
) -> Result<Vec<T>> {
    let row_bytes = u64::from(width) * item_bytes;
    let tile_rows = (ctx.binding_limit() / row_bytes).min(u64::from(height)) as u32;
    if tile_rows == 0 {
        return Err(Error::Gpu(format!(
            "{what}: one row ({row_bytes} bytes) exceeds the binding limit of {} bytes",
            ctx.binding_limit()
        )));
    }
    let mut out = Vec::with_capacity(width as usize * height as usize);
    let mut row0 = 0;
    while row0 < height {
        let rows = tile_rows.min(height - row0);
        let size = u64::from(rows) * row_bytes;
        let pbuf = params(row0, rows);
        let tile = ctx.buffer(
            what,
            size,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let bind = ctx.bind_group(pipeline, &[cam, &pbuf, &tile]);
        let mut enc = ctx.encoder();
        let groups = (width.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP));
        ctx.dispatch(&mut enc, pipeline, &bind, groups);
        ctx.submit_compute(enc)?;
        out.extend(read_buffer::<T>(ctx, &tile, size)?);
        row0 += rows;
    }
    ctx.check(what)?;
    Ok(out)
}

/// The unprojection map on the GPU: the unit ray of every pixel of the model's image, rotated
/// by `rotation` (camera frame -> target frame), row-major. The twin is
/// [`crate::cpu::unproject_map`].
pub fn unproject_map(ctx: &GpuContext, model: &OcamModel, rotation: &SO3) -> Result<Vec<Vec3>> {
    model.validate()?;
    let (w, h) = (model.width, model.height);
    let pipeline = ctx.pipeline(shaders::UNPROJECT.name, &shaders::UNPROJECT.source(), &[])?;
    let cam = ctx.uniform("ocam", &OcamParams::new(model));
    let params = |row0, rows| {
        let p = UnprojectParams {
            rotation: mat3(rotation),
            width: w,
            rows,
            row0,
            _pad: 0,
        };
        ctx.uniform("unproject params", &p)
    };
    let rays: Vec<[f32; 4]> =
        run_row_tiles(ctx, &pipeline, "unproject", (w, h), RAY_BYTES, &cam, params)?;
    Ok(rays.iter().map(|r| Vec3::new(r[0], r[1], r[2])).collect())
}
