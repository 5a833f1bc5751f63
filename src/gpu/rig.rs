//! Driver of `shaders/rig_map.wgsl`. The twin is [`crate::cpu::rig_map`].

use crate::error::Result;
use crate::gpu::kernels::run_row_tiles;
use crate::gpu::uniforms::{OcamParams, RigParams};
use crate::gpu::{shaders, GpuContext};
use crate::image::RemapLut;
use crate::rig::{BlendOptions, CameraMap, OutputSurface, RigCamera};
use crate::view::Projection;

/// Bytes per map entry (vec4<f32>: col, row, weight, 0).
const ENTRY_BYTES: u64 = 16;

/// The map of `camera` onto `surface` on the GPU, in row tiles that fit the binding limit.
pub fn rig_map(
    ctx: &GpuContext,
    camera: &RigCamera,
    surface: &OutputSurface,
    blend: &BlendOptions,
    projection: Projection,
) -> Result<CameraMap> {
    camera.model.validate()?;
    surface.validate()?;
    blend.validate()?;
    let pipeline = ctx.pipeline(shaders::RIG_MAP.name, &shaders::RIG_MAP.source(), &[])?;
    let cam = ctx.uniform("ocam", &OcamParams::new(&camera.model));
    let params = |row0, rows| {
        let p = RigParams::new(camera, surface, blend, projection, row0, rows);
        ctx.uniform("rig", &p)
    };
    let size = surface.size();
    let entries: Vec<[f32; 4]> =
        run_row_tiles(ctx, &pipeline, "rig_map", size, ENTRY_BYTES, &cam, params)?;
    let (map, weight) = entries.iter().map(|e| ([e[0], e[1]], e[2])).unzip();
    Ok(CameraMap {
        lut: RemapLut::new(size.0, size.1, map)?,
        weight,
    })
}
