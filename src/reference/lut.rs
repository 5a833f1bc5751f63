//! f64 twin of `shaders/lut.wgsl`: the remap LUT of a view.

use glam::DVec2;

use crate::camera::Camera;
use crate::error::Result;
use crate::image::{RemapLut, NO_SOURCE};
use crate::view::{Projection, View};

/// For every output pixel of a checked `view`, the fisheye pixel (col, row) it shows, in f64.
pub(super) fn map(camera: &Camera, view: &View, projection: Projection) -> Vec<Option<DVec2>> {
    let proj = camera.projector();
    let mut out = Vec::with_capacity(view.width as usize * view.height as usize);
    for i in 0..view.height {
        for j in 0..view.width {
            out.push(view.source(&proj, projection, i as f64, j as f64));
        }
    }
    out
}

/// The same LUT as f32 (mapx, mapy) with [`NO_SOURCE`] where there is no source: with
/// [`ViewKind::PerspectiveSf`](crate::view::ViewKind::PerspectiveSf) and the default size this
/// is the toolbox's `create_perspecive_undistortion_LUT`.
pub(super) fn lut(camera: &Camera, view: &View, projection: Projection) -> Result<RemapLut> {
    let map = map(camera, view, projection)
        .into_iter()
        .map(|p| p.map_or([NO_SOURCE; 2], |p| [p.x as f32, p.y as f32]))
        .collect();
    RemapLut::new(view.width, view.height, map)
}
