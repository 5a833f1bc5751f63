//! The native rig camera map: the f64 twin's per-pixel mapping, rows in parallel.

use rayon::prelude::*;

use crate::error::Result;
use crate::image::RemapLut;
use crate::rig::{map_row, BlendOptions, CameraMap, OutputSurface, RigCamera};
use crate::view::Projection;

/// The rig camera map of the f64 reference on every core (the same f64 mapping per pixel,
/// stored in f32), on checked inputs.
pub(super) fn rig_map(
    camera: &RigCamera,
    surface: &OutputSurface,
    blend: &BlendOptions,
    projection: Projection,
) -> Result<CameraMap> {
    let proj = camera.model.projector();
    let (w, h) = surface.size();
    let mut entries = vec![([0f32; 2], 0f32); w as usize * h as usize];
    entries
        .par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(row, out)| map_row(camera, &proj, surface, blend, projection, row as u32, out));
    let (map, weight) = entries.into_iter().unzip();
    Ok(CameraMap {
        lut: RemapLut::new(w, h, map)?,
        weight,
    })
}
