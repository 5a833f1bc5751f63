//! Copying GPU buffers back to the CPU.

use crate::error::{Error, Result};
use crate::gpu::GpuContext;

/// Copies `size` bytes (a multiple of 4) of `src` into a staging buffer, waits, and returns them as `T`s.
pub(crate) fn read_buffer<T: bytemuck::Pod>(
    ctx: &GpuContext,
    src: &wgpu::Buffer,
    size: u64,
) -> Result<Vec<T>> {
    let staging = ctx.buffer(
        "readback",
        size,
        wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
    );
    let mut enc = ctx.encoder();
    enc.copy_buffer_to_buffer(src, 0, &staging, 0, size);
    ctx.queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    ctx.wait()?;
    rx.recv()
        .map_err(|_| Error::Gpu("readback: the map callback never ran".into()))?
        .map_err(|e| Error::Gpu(format!("readback: {e}")))?;
    let view = staging
        .get_mapped_range(..)
        .map_err(|e| Error::Gpu(format!("readback: {e}")))?;
    let out = bytemuck::cast_slice::<u8, T>(&view).to_vec();
    drop(view);
    staging.unmap();
    ctx.check("readback")?;
    Ok(out)
}
