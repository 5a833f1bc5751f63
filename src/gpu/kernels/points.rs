//! Drivers of `shaders/cam2world_points.wgsl` and `shaders/world2cam_points.wgsl`: the
//! per-point commands on the GPU, in f32. The twins are `OcamModel::cam2world`,
//! `OcamModel::world2cam` and `OcamModel::world2cam_exact`.

use glam::{DVec2, DVec3};

use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::readback::read_buffer;
use crate::gpu::shaders::{self, KernelSource};
use crate::gpu::uniforms::{CameraParams, PointsParams, EXACT_NEWTON_STEPS};
use crate::gpu::GpuContext;
use crate::view::Projection;

/// Invocations per workgroup of the point kernels.
const WORKGROUP: u32 = 64;

/// Runs a point kernel over `input` (`IN` words per point) giving `[f32; 4]` per point, in
/// chunks that fit the binding limit.
pub(crate) fn run<const IN: usize>(
    ctx: &GpuContext,
    camera: &CameraParams,
    kernel: &KernelSource,
    method: u32,
    input: &[[f32; IN]],
) -> Result<Vec<[f32; 4]>> {
    let pipeline = ctx.pipeline(kernel.name, &kernel.source(), &[])?;
    let cam = ctx.uniform("ocam", camera);
    let chunk = (ctx.binding_limit() / 16).min(u64::from(u32::MAX / 2)) as usize;
    let mut out = Vec::with_capacity(input.len());
    for part in input.chunks(chunk.max(1)) {
        let n = part.len() as u32;
        let params = ctx.uniform(
            "points",
            &PointsParams {
                count: n,
                method,
                newton_steps: EXACT_NEWTON_STEPS,
                _pad0: 0,
            },
        );
        let bytes: &[u8] = bytemuck::cast_slice(part);
        let in_buf = ctx.buffer(
            "points in",
            bytes.len() as u64,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
        );
        ctx.queue.write_buffer(&in_buf, 0, bytes);
        let size = u64::from(n) * 16;
        let out_buf = ctx.buffer(
            "points out",
            size,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        );
        let bind = ctx.bind_group(&pipeline, &[&cam, &params, &in_buf, &out_buf]);
        let mut enc = ctx.encoder();
        ctx.dispatch(&mut enc, &pipeline, &bind, (n.div_ceil(WORKGROUP), 1));
        ctx.submit_compute(enc)?;
        out.extend(read_buffer::<[f32; 4]>(ctx, &out_buf, size)?);
    }
    ctx.check(kernel.name)?;
    Ok(out)
}

/// cam2world on the GPU for pixels (row, col): unit rays (f32 precision), `None` where the
/// model has no ray.
pub(crate) fn cam2world(
    ctx: &GpuContext,
    model: &Camera,
    pixels: &[DVec2],
) -> Result<Vec<Option<DVec3>>> {
    if pixels.is_empty() {
        return Ok(vec![]);
    }
    let input: Vec<[f32; 2]> = pixels.iter().map(|p| [p.x as f32, p.y as f32]).collect();
    let out = run(
        ctx,
        &CameraParams::new(model),
        &shaders::CAM2WORLD_POINTS,
        0,
        &input,
    )?;
    Ok(out
        .iter()
        .map(|r| (r[3] != 0.0).then(|| DVec3::new(r[0].into(), r[1].into(), r[2].into())))
        .collect())
}

/// world2cam on the GPU for rays (any scale): pixels (row, col), `None` where the exact method
/// finds that the lens cannot see the ray.
pub(crate) fn world2cam(
    ctx: &GpuContext,
    model: &Camera,
    rays: &[DVec3],
    projection: Projection,
) -> Result<Vec<Option<DVec2>>> {
    if rays.is_empty() {
        return Ok(vec![]);
    }
    // Rays are scaled to unit length in f64 first, so any scale fits f32.
    let input: Vec<[f32; 4]> = rays
        .iter()
        .map(|r| {
            let u = r.normalize_or_zero();
            [u.x as f32, u.y as f32, u.z as f32, 0.0]
        })
        .collect();
    let method = u32::from(projection == Projection::Exact);
    let out = run(
        ctx,
        &CameraParams::new(model),
        &shaders::WORLD2CAM_POINTS,
        method,
        &input,
    )?;
    Ok(out
        .iter()
        .zip(rays)
        .map(|(p, r)| {
            // The kernel normalises: the zero vector has no direction for the exact inverse.
            let seen = p[2] != 0.0
                && r.is_finite()
                && !(projection == Projection::Exact && *r == DVec3::ZERO);
            seen.then(|| DVec2::new(p[0].into(), p[1].into()))
        })
        .collect())
}
