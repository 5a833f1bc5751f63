//! f64 twin of `shaders/unproject.wgsl`.

use glam::DVec3;

use crate::camera::OcamModel;
use crate::lie::SO3;

/// The unit ray of every pixel of a checked model's image, rotated by `rotation`, row-major.
pub(super) fn map(model: &OcamModel, rotation: &SO3) -> Vec<DVec3> {
    let r = rotation.matrix();
    let mut out = Vec::with_capacity(model.width as usize * model.height as usize);
    for row in 0..model.height {
        for col in 0..model.width {
            out.push(r * model.cam2world(row as f64, col as f64));
        }
    }
    out
}
