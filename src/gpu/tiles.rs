//! The row-tile driver of the 2-D kernels whose output is one item per pixel (LUT, rig map,
//! unprojection): upload parameters, dispatch, read back, a tile of rows at a time. Nothing
//! geometric lives here.

use crate::error::{Error, GpuErrorKind, Result};
use crate::gpu::readback::read_buffer;
use crate::gpu::GpuContext;

/// Workgroup edge of the 2-D kernels (16 x 16 = 256 invocations, the WebGPU default limit).
const WORKGROUP: u32 = 16;

/// Runs a 2-D kernel with bindings (cam, per-tile params, output) over `width` x `height`
/// items of `item_bytes` each, in row tiles whose output fits the binding limit, and returns
/// the items row-major. `params(row0, rows)` makes the tile's uniform.
pub(crate) fn run_row_tiles<T: bytemuck::Pod>(
    ctx: &GpuContext,
    pipeline: &wgpu::ComputePipeline,
    what: &'static str,
    (width, height): (u32, u32),
    item_bytes: u64,
    cam: &wgpu::Buffer,
    params: impl Fn(u32, u32) -> wgpu::Buffer,
) -> Result<Vec<T>> {
    let row_bytes = u64::from(width) * item_bytes;
    let tile_rows = (ctx.binding_limit() / row_bytes).min(u64::from(height)) as u32;
    if tile_rows == 0 {
        return Err(Error::gpu(
            GpuErrorKind::BindingLimit,
            what,
            format!(
                "{what}: one row ({row_bytes} bytes) exceeds the binding limit of {} bytes",
                ctx.binding_limit()
            ),
        ));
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
