//! Driver of `shaders/unproject.wgsl`. The twin is [`crate::reference::unproject_map`].

use glam::Vec3;

use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::tiles::run_row_tiles;
use crate::gpu::uniforms::{mat3, CameraParams, UnprojectParams};
use crate::gpu::{shaders, GpuContext};
use crate::lie::SO3;

/// Bytes per ray in the unprojection output (vec4<f32>).
const RAY_BYTES: u64 = 16;

/// The unprojection map on the GPU: the unit ray of every pixel of the model's image, rotated
/// by `rotation` (camera frame -> target frame), row-major; NaN where the model has no ray.
pub(crate) fn unproject_map(ctx: &GpuContext, model: &Camera, rotation: &SO3) -> Result<Vec<Vec3>> {
    let (w, h) = (model.width(), model.height());
    let pipeline = ctx.pipeline(shaders::UNPROJECT.name, &shaders::UNPROJECT.source(), &[])?;
    let cam = ctx.uniform("ocam", &CameraParams::new(model));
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
    Ok(rays
        .iter()
        .map(|r| match r[3] {
            0.0 => Vec3::NAN,
            _ => Vec3::new(r[0], r[1], r[2]),
        })
        .collect())
}
