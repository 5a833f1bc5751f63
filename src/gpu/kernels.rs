//! Kernel drivers: upload parameters, dispatch, read back. Nothing geometric lives here.

use glam::Vec3;
use wgpu::util::DeviceExt;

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

fn uniform(ctx: &GpuContext, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    ctx.device
        .create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        })
}

/// The unprojection map on the GPU: the unit ray of every pixel of the model's image, rotated
/// by `rotation` (camera frame -> target frame), row-major. The twin is
/// [`crate::cpu::unproject_map`].
pub fn unproject_map(ctx: &GpuContext, model: &OcamModel, rotation: &SO3) -> Result<Vec<Vec3>> {
    model.validate()?;
    let (w, h) = (model.width, model.height);
    let pipeline = ctx.pipeline(shaders::UNPROJECT.name, &shaders::UNPROJECT.source())?;
    let cam = uniform(ctx, "ocam", bytemuck::bytes_of(&OcamParams::new(model)));
    // Rows per tile so that one tile's output fits the storage binding limit.
    let max_binding = ctx
        .limits
        .max_storage_buffer_binding_size
        .min(ctx.limits.max_buffer_size);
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
        let pbuf = uniform(ctx, "unproject params", bytemuck::bytes_of(&params));
        let rays = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("rays"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let bind = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("unproject"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: cam.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: pbuf.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: rays.as_entire_binding(),
                },
            ],
        });
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(w.div_ceil(WORKGROUP), rows.div_ceil(WORKGROUP), 1);
        }
        ctx.queue.submit([enc.finish()]);
        let tile: Vec<[f32; 4]> = read_buffer(ctx, &rays, size)?;
        out.extend(tile.iter().map(|r| Vec3::new(r[0], r[1], r[2])));
        row0 += rows;
    }
    ctx.check("unproject")?;
    Ok(out)
}
