//! f64 twin of `shaders/rig_map.wgsl`: one rig camera's map onto an output surface.

use glam::DVec2;

use crate::error::Result;
use crate::image::{RemapLut, NO_SOURCE};
use crate::rig::{BlendOptions, CameraMap, OutputSurface, RigCamera};
use crate::view::Projection;

/// For every output pixel of `surface`, the fisheye (col, row) of `camera` that shows its
/// point and the blend weight, in f64, on checked inputs.
pub(super) fn map(
    camera: &RigCamera,
    surface: &OutputSurface,
    blend: &BlendOptions,
    projection: Projection,
) -> Vec<Option<(DVec2, f64)>> {
    let proj = camera.model.projector();
    let (w, h) = surface.size();
    let mut out = Vec::with_capacity(w as usize * h as usize);
    for i in 0..h {
        for j in 0..w {
            let p = surface.point(f64::from(i), f64::from(j));
            out.push(camera.source(&proj, p, projection, blend));
        }
    }
    out
}

/// The same map as f32: [`NO_SOURCE`] and weight 0 where the camera does not see the point.
pub(super) fn rig_map(
    camera: &RigCamera,
    surface: &OutputSurface,
    blend: &BlendOptions,
    projection: Projection,
) -> Result<CameraMap> {
    let (w, h) = surface.size();
    let (map, weight) = map(camera, surface, blend, projection)
        .into_iter()
        .map(|s| match s {
            Some((p, wt)) => ([p.x as f32, p.y as f32], wt as f32),
            None => ([NO_SOURCE; 2], 0.0),
        })
        .unzip();
    Ok(CameraMap {
        lut: RemapLut::new(w, h, map)?,
        weight,
    })
}
