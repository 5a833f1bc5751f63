//! Driver of `shaders/rig_map.wgsl`. The twin is [`crate::reference::rig_map_f64`].

use crate::error::Result;
use crate::gpu::tiles::run_row_tiles;
use crate::gpu::uniforms::{surface_kind, CameraParams, RigParams, RigSetup};
use crate::gpu::{shaders, GpuContext};
use crate::image::RemapLut;
use crate::rig::{BlendOptions, CameraMap, OutputSurface, RigCamera, SurroundProjection};
use crate::view::Projection;

/// Bytes per map entry (vec4<f32>: col, row, weight, 0).
const ENTRY_BYTES: u64 = 16;

/// The plain numbers of `camera` seeing `surface` that the kernel's uniform packs.
fn setup(
    camera: &RigCamera,
    surface: &OutputSurface,
    blend: &BlendOptions,
    projection: Projection,
) -> RigSetup {
    let (w, h) = surface.size();
    let (kind, k, k2) = match surface {
        OutputSurface::Birdseye(b) => (
            surface_kind::BIRDSEYE,
            [
                b.x[1],
                (b.x[1] - b.x[0]) / f64::from(h),
                b.y[1],
                (b.y[1] - b.y[0]) / f64::from(w),
            ],
            [b.z, 0.0, 0.0, 0.0],
        ),
        OutputSurface::Surround(s) => {
            let dlon = (s.lon[1] - s.lon[0]) / f64::from(w);
            let centre = [s.centre.x, s.centre.y, s.centre.z, s.radius];
            match s.projection {
                SurroundProjection::Equirect => (
                    surface_kind::EQUIRECT,
                    [
                        s.lon[0],
                        dlon,
                        s.lat[1],
                        (s.lat[1] - s.lat[0]) / f64::from(h),
                    ],
                    centre,
                ),
                SurroundProjection::Cylindrical => {
                    let (h0, h1) = (s.lat[0].tan(), s.lat[1].tan());
                    (
                        surface_kind::CYLINDRICAL,
                        [s.lon[0], dlon, h1, (h1 - h0) / f64::from(h)],
                        centre,
                    )
                }
            }
        }
    };
    let motion = camera.pose.vehicle_to_camera();
    RigSetup {
        rotation: motion.rotation,
        translation: motion.translation,
        src_size: (camera.model.width(), camera.model.height()),
        kind,
        k,
        k2,
        width: w,
        blend: [blend.feather_px, blend.angle_power, camera.max_off_axis],
        projection,
    }
}

/// The map of `camera` onto `surface` on the GPU, in row tiles that fit the binding limit.
pub(crate) fn rig_map(
    ctx: &GpuContext,
    camera: &RigCamera,
    surface: &OutputSurface,
    blend: &BlendOptions,
    projection: Projection,
) -> Result<CameraMap> {
    let pipeline = ctx.pipeline(shaders::RIG_MAP.name, &shaders::RIG_MAP.source(), &[])?;
    let cam = ctx.uniform("ocam", &CameraParams::new(&camera.model));
    let setup = setup(camera, surface, blend, projection);
    let params = |row0, rows| ctx.uniform("rig", &RigParams::new(&setup, row0, rows));
    let size = surface.size();
    let entries: Vec<[f32; 4]> =
        run_row_tiles(ctx, &pipeline, "rig_map", size, ENTRY_BYTES, &cam, params)?;
    let (map, weight) = entries.iter().map(|e| ([e[0], e[1]], e[2])).unzip();
    Ok(CameraMap {
        lut: RemapLut::new(size.0, size.1, map)?,
        weight,
    })
}
