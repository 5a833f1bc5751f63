//! Copying GPU buffers back to the CPU: the blocking copy of the one-shot kernels
//! ([`read_buffer`]) and the asynchronous map requests of the frame loop ([`request_map`],
//! [`wait_mapping`]), one set of map mechanics for both.

use std::sync::mpsc::{channel, Receiver, TryRecvError};

use crate::error::{Error, GpuErrorKind, Result};
use crate::gpu::GpuContext;

/// The result of a map request, delivered by its callback.
pub(crate) type MapResult = Receiver<std::result::Result<(), wgpu::BufferAsyncError>>;

/// Asks `buffer` to map; the callback's result arrives on the returned receiver.
pub(crate) fn request_map(buffer: &wgpu::Buffer, mode: wgpu::MapMode) -> MapResult {
    let (tx, rx) = channel();
    buffer.map_async(mode, .., move |res| {
        let _ = tx.send(res);
    });
    rx
}

/// Non-blocking polls before [`wait_mapping`] falls back to waiting for all submitted work.
const MAP_SPINS: u32 = 1000;

/// Polls the device until the mapping behind `rx` is done (its buffer's work is complete, so
/// this does not wait for later submissions). `op` and `what` name it in errors.
pub(crate) fn wait_mapping(
    ctx: &GpuContext,
    rx: &MapResult,
    op: &'static str,
    what: &str,
) -> Result<()> {
    let fail =
        |e: &dyn std::fmt::Display| Error::gpu(GpuErrorKind::Map, op, format!("{op}: {what}: {e}"));
    for spin in 0..=MAP_SPINS {
        match rx.try_recv() {
            Ok(r) => return r.map_err(|e| fail(&e)),
            Err(TryRecvError::Disconnected) => return Err(fail(&"the map callback was dropped")),
            Err(TryRecvError::Empty) => {
                let poll = if spin < MAP_SPINS {
                    wgpu::PollType::Poll
                } else {
                    wgpu::PollType::wait_indefinitely()
                };
                ctx.device.poll(poll).map_err(|e| fail(&e))?;
            }
        }
    }
    match rx.try_recv() {
        Ok(r) => r.map_err(|e| fail(&e)),
        Err(_) => Err(fail(&"the buffer never mapped")),
    }
}

/// Copies `size` bytes (a multiple of 4) of `src` into a staging buffer, waits, and returns
/// them as `T`s.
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
    let mapped = request_map(&staging, wgpu::MapMode::Read);
    ctx.wait()?;
    wait_mapping(ctx, &mapped, "readback", "mapping the staging buffer")?;
    let view = staging
        .get_mapped_range(..)
        .map_err(|e| Error::gpu(GpuErrorKind::Map, "readback", format!("readback: {e}")))?;
    let out = bytemuck::cast_slice::<u8, T>(&view).to_vec();
    drop(view);
    staging.unmap();
    ctx.check("readback")?;
    Ok(out)
}
