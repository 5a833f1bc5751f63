//! Inverse maps: for every fisheye pixel, the output-view pixel it lands on (the inverse of a
//! view's remap LUT), for moving labels, masks and keypoints from the fisheye image into the
//! view. `omniwarp lut --inverse` writes them.
//!
//! The mapping is exact, in f64: the pixel's ray by the camera's `cam2world` (OCamCalib's ss
//! polynomial, the other models' own unprojection), rotated into the virtual camera's frame and
//! projected by the view's closed-form inverse of [`View::local_ray_cv`] (the panoramic view:
//! the inverse of its polar unwrap around the distortion centre). No [`Projection`] applies: it
//! is the inverse of the forward map with [`Projection::Exact`].
//!
//! An entry is [`NO_SOURCE`] where the camera has no ray for the pixel, where the view cannot
//! show the ray (behind a perspective view, along a cylinder's axis, outside an equirect
//! window) and where the point falls outside the output image's pixel area
//! (-0.5..=W-0.5, -0.5..=H-0.5: it lands on no output pixel). Views that wrap around
//! (cylindrical and equirect longitude) take the turn of 2 pi that falls inside the image.
//!
//! [`Projection`]: crate::Projection
//! [`Projection::Exact`]: crate::Projection::Exact

use std::f64::consts::TAU;

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::{View, ViewKind};
use crate::camera::Camera;
use crate::error::Result;
use crate::image::{RemapLut, NO_SOURCE};

impl View {
    /// The output pixel (col, row) on which a ray of the fisheye camera frame (library axes,
    /// any scale) lands, f64: the inverse of [`View::ray`]; `None` where the view cannot show
    /// the ray or it lands outside the output image (see the [module docs](self)). The
    /// panoramic view has no rays: `None`, use [`View::inverse_pixel`].
    pub fn project_ray(&self, ray: DVec3) -> Option<DVec2> {
        // The virtual camera's frame, OpenCV axes: ocam = (y_cv, x_cv, -z_cv).
        let v = self.rotation.inverse().act(ray);
        let cv = DVec3::new(v.y, v.x, -v.z);
        if !cv.is_finite() || cv == DVec3::ZERO {
            return None;
        }
        let p = match self.kind {
            ViewKind::PerspectiveSf { sf } => {
                if cv.z <= 0.0 {
                    return None;
                }
                let (w, h) = (self.width as f64, self.height as f64);
                let f = w / sf;
                DVec2::new(w / 2.0 + f * cv.x / cv.z, h / 2.0 + f * cv.y / cv.z)
            }
            ViewKind::Pinhole(k) => k.project(cv)?,
            ViewKind::Cylindrical { fx, fy, cx, cy } => {
                let rho = cv.x.hypot(cv.z);
                if rho == 0.0 {
                    return None;
                }
                let row = cy + fy * cv.y / rho;
                let col = self.wrapped_col(cx + fx * cv.x.atan2(cv.z), fx * TAU);
                DVec2::new(col, row)
            }
            ViewKind::Equirect {
                lon_min,
                lon_max,
                lat_min,
                lat_max,
            } => {
                let (w, h) = (self.width as f64, self.height as f64);
                let per_lon = w / (lon_max - lon_min);
                let lon = cv.x.atan2(cv.z);
                let lat = (-cv.y).atan2(cv.x.hypot(cv.z));
                let col = self.wrapped_col((lon - lon_min) * per_lon - 0.5, per_lon * TAU);
                let row = (lat_max - lat) * h / (lat_max - lat_min) - 0.5;
                DVec2::new(col, row)
            }
            ViewKind::Panoramic { .. } => return None,
            // The target camera's own exact projection of the ray (library axes).
            ViewKind::Camera(ref target) => {
                let rc = target.world2cam(v, crate::camera::Projection::Exact)?;
                DVec2::new(rc.y, rc.x)
            }
        };
        self.inside(p).then_some(p)
    }

    /// The output pixel (col, row) on which fisheye pixel (row, col) of `camera` lands, f64;
    /// `None` where there is none (see the [module docs](self)).
    pub fn inverse_pixel(&self, camera: &Camera, row: f64, col: f64) -> Option<DVec2> {
        if let ViewKind::Panoramic { rmin, rmax } = self.kind {
            // The inverse of theta = -j / W 2 pi, rho = rmax - (rmax - rmin) / H i,
            // mapx = yc + rho sin(theta), mapy = xc + rho cos(theta).
            let c = camera.centre();
            let (dx, dy) = (col - c.y, row - c.x);
            let rho = dx.hypot(dy);
            let (w, h) = (self.width as f64, self.height as f64);
            let j = self.wrapped_col(-dx.atan2(dy) / TAU * w, w);
            let i = (rmax - rho) * h / (rmax - rmin);
            let p = DVec2::new(j, i);
            return (rho > 0.0 && self.inside(p)).then_some(p);
        }
        self.project_ray(camera.cam2world(row, col)?)
    }

    /// `col` moved by whole turns (`turn` columns) into the image's pixel area when a turn
    /// does so (as is, otherwise).
    fn wrapped_col(&self, col: f64, turn: f64) -> f64 {
        let lo = -0.5;
        if !(col.is_finite() && turn.is_finite() && turn > 0.0) {
            return col;
        }
        let moved = col - ((col - lo) / turn).floor() * turn;
        if moved <= self.width as f64 - 0.5 {
            moved
        } else {
            col
        }
    }

    /// Whether (col, row) lies in the output image's pixel area.
    fn inside(&self, p: DVec2) -> bool {
        let (w, h) = (self.width as f64 - 0.5, self.height as f64 - 0.5);
        p.x >= -0.5 && p.x <= w && p.y >= -0.5 && p.y <= h
    }
}

/// For every pixel of `camera`'s image (row-major, the camera's size), the output pixel
/// (col, row) of `view` it lands on, f64; `None` where there is none (see the
/// [module docs](self)).
pub fn inverse_map(camera: &Camera, view: &View) -> Result<Vec<Option<DVec2>>> {
    view.validate()?;
    let w = camera.width() as usize;
    let mut out = vec![None; w * camera.height() as usize];
    out.par_chunks_mut(w).enumerate().for_each(|(row, line)| {
        for (col, p) in line.iter_mut().enumerate() {
            *p = view.inverse_pixel(camera, row as f64, col as f64);
        }
    });
    Ok(out)
}

/// The inverse LUT of `view` on `camera`: for every fisheye pixel (the camera's size), the
/// output pixel (col, row) it lands on as f32, [`NO_SOURCE`] where there is none; the `.npy`
/// layout of a forward LUT (H, W, 2), so `cv2.remap(view_image, inv[..., 0], inv[..., 1], ...)`
/// draws the view back into the fisheye image.
///
/// ```
/// # fn main() -> omniwarp::Result<()> {
/// let camera = omniwarp::assets::sample_camera();
/// let view = omniwarp::View::perspective_sf(4.0, 320, 240)?;
/// let inv = omniwarp::view::inverse::inverse_lut(&camera, &view)?;
/// assert_eq!((inv.width, inv.height), (camera.width(), camera.height()));
/// # Ok(()) }
/// ```
pub fn inverse_lut(camera: &Camera, view: &View) -> Result<RemapLut> {
    let map = inverse_map(camera, view)?
        .into_iter()
        .map(|p| p.map_or([NO_SOURCE; 2], |p| [p.x as f32, p.y as f32]))
        .collect();
    RemapLut::new(camera.width(), camera.height(), map)
}
