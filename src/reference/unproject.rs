//! f64 twin of `shaders/unproject.wgsl`.

use glam::DVec3;

use crate::camera::Camera;
use crate::lie::SO3;

/// The unit ray of every pixel of a camera's image, rotated by `rotation`, row-major; NaN
/// where the model has no ray for the pixel.
pub(super) fn map(camera: &Camera, rotation: &SO3) -> Vec<DVec3> {
    let r = rotation.matrix();
    let mut out = Vec::with_capacity(camera.width() as usize * camera.height() as usize);
    for row in 0..camera.height() {
        for col in 0..camera.width() {
            out.push(
                camera
                    .cam2world(f64::from(row), f64::from(col))
                    .map_or(DVec3::NAN, |ray| r * ray),
            );
        }
    }
    out
}
