//! The native unprojection map: the unit ray of every fisheye pixel, rows in parallel.

use glam::Vec3;
use rayon::prelude::*;

use crate::camera::OcamModel;
use crate::error::Result;
use crate::lie::SO3;

/// The unit ray of every pixel of the model's image, rotated by `rotation`, row-major, as
/// [`crate::cpu::unproject_map`] computes it (in f64) but stored in f32 like the GPU kernel's.
pub fn unproject_map(model: &OcamModel, rotation: &SO3) -> Result<Vec<Vec3>> {
    model.validate()?;
    let r = rotation.matrix();
    let w = model.width as usize;
    let mut out = vec![Vec3::ZERO; w * model.height as usize];
    out.par_chunks_mut(w).enumerate().for_each(|(row, line)| {
        for (col, o) in line.iter_mut().enumerate() {
            *o = (r * model.cam2world(row as f64, col as f64)).as_vec3();
        }
    });
    Ok(out)
}
