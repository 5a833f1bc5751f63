//! f64 twin of `shaders/unproject.wgsl`.

use glam::DVec3;

use crate::camera::OcamModel;
use crate::error::Result;
use crate::lie::SO3;

/// The unit ray of every pixel of the model's image, rotated by `rotation`, row-major.
pub fn unproject_map(model: &OcamModel, rotation: &SO3) -> Result<Vec<DVec3>> {
    model.validate()?;
    let r = rotation.matrix();
    let mut out = Vec::with_capacity(model.width as usize * model.height as usize);
    for row in 0..model.height {
        for col in 0..model.width {
            out.push(r * model.cam2world(row as f64, col as f64));
        }
    }
    Ok(out)
}
