//! The pinhole camera, f64, in OpenCV axes (x right, y down, z forward).
//!
//! `K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]]` with `fx = f/δx`, `fy = f/δy` (focal length over
//! pixel size), principal point `(cx, cy)` in (column, row) pixels with integer values at pixel
//! centres, and skew `s`. In the OCamCalib camera frame the same axes are (y, x, -z).

use glam::{DMat3, DVec2, DVec3};

use crate::error::{Error, Result};

/// A pinhole camera: intrinsics only.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pinhole {
    /// Focal length in pixels along x (columns): f/δx.
    pub fx: f64,
    /// Focal length in pixels along y (rows): f/δy.
    pub fy: f64,
    /// Principal point, column.
    pub cx: f64,
    /// Principal point, row.
    pub cy: f64,
    /// Skew (`K[0][1]`).
    pub skew: f64,
}

impl Default for Pinhole {
    /// A 90° horizontal field of view camera for a 640x480 image.
    fn default() -> Self {
        Pinhole::from_hfov(640, 480, 90f64.to_radians()).expect("valid constant")
    }
}

impl Pinhole {
    /// From a focal length and pixel sizes in the same unit (e.g. mm and mm/pixel).
    pub fn from_focal_length(
        f: f64,
        pixel_dx: f64,
        pixel_dy: f64,
        cx: f64,
        cy: f64,
        skew: f64,
    ) -> Result<Self> {
        if !(pixel_dx > 0.0 && pixel_dy > 0.0) {
            return Err(Error::param(
                "pixel size",
                format!("δx = {pixel_dx}, δy = {pixel_dy}: both must be > 0"),
            ));
        }
        Pinhole {
            fx: f / pixel_dx,
            fy: f / pixel_dy,
            cx,
            cy,
            skew,
        }
        .validated()
    }

    /// A camera of `width` x `height` pixels with a horizontal field of view (radians), square
    /// pixels, no skew and the principal point at the image centre ((W-1)/2, (H-1)/2).
    pub fn from_hfov(width: u32, height: u32, hfov: f64) -> Result<Self> {
        Self::check_fov(hfov)?;
        let f = (width as f64 / 2.0) / (hfov / 2.0).tan();
        Self::centred(width, height, f)
    }

    /// As [`from_hfov`](Self::from_hfov) with a vertical field of view (radians).
    pub fn from_vfov(width: u32, height: u32, vfov: f64) -> Result<Self> {
        Self::check_fov(vfov)?;
        let f = (height as f64 / 2.0) / (vfov / 2.0).tan();
        Self::centred(width, height, f)
    }

    fn check_fov(fov: f64) -> Result<()> {
        if fov > 0.0 && fov < std::f64::consts::PI {
            Ok(())
        } else {
            Err(Error::param(
                "field of view",
                format!("{:.6}° (a pinhole needs 0° < fov < 180°)", fov.to_degrees()),
            ))
        }
    }

    fn centred(width: u32, height: u32, f: f64) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(Error::param(
                "image size",
                format!("{width}x{height}: both sides must be > 0"),
            ));
        }
        Pinhole {
            fx: f,
            fy: f,
            cx: (width as f64 - 1.0) / 2.0,
            cy: (height as f64 - 1.0) / 2.0,
            skew: 0.0,
        }
        .validated()
    }

    /// From a 3x3 matrix K (glam is column-major: `K.col(2)` is (cx, cy, 1)).
    pub fn from_k(k: DMat3) -> Result<Self> {
        let r = k.transpose(); // rows of K as columns
        let (r0, r1, r2) = (r.x_axis, r.y_axis, r.z_axis);
        if r1.x != 0.0 || r2 != DVec3::Z {
            return Err(Error::param(
                "K",
                format!("not upper triangular with last row (0 0 1): {k:?}"),
            ));
        }
        Pinhole {
            fx: r0.x,
            skew: r0.y,
            cx: r0.z,
            fy: r1.y,
            cy: r1.z,
        }
        .validated()
    }

    pub(crate) fn validated(self) -> Result<Self> {
        let all = [self.fx, self.fy, self.cx, self.cy, self.skew];
        if all.iter().any(|v| !v.is_finite()) || self.fx <= 0.0 || self.fy <= 0.0 {
            return Err(Error::param(
                "pinhole",
                format!("{self:?}: needs finite values and fx, fy > 0"),
            ));
        }
        Ok(self)
    }

    /// The matrix K.
    pub fn k(&self) -> DMat3 {
        DMat3::from_cols(
            DVec3::new(self.fx, 0.0, 0.0),
            DVec3::new(self.skew, self.fy, 0.0),
            DVec3::new(self.cx, self.cy, 1.0),
        )
    }

    /// Point in camera axes -> pixel (x = column, y = row); `None` behind or on the camera plane.
    pub fn project(&self, p: DVec3) -> Option<DVec2> {
        if p.z.is_nan() || p.z <= 0.0 {
            return None;
        }
        let (x, y) = (p.x / p.z, p.y / p.z);
        Some(DVec2::new(
            self.fx * x + self.skew * y + self.cx,
            self.fy * y + self.cy,
        ))
    }

    /// Pixel (x = column, y = row) -> unit ray in camera axes (z > 0).
    pub fn unproject(&self, px: DVec2) -> DVec3 {
        let y = (px.y - self.cy) / self.fy;
        let x = (px.x - self.cx - self.skew * y) / self.fx;
        DVec3::new(x, y, 1.0).normalize()
    }

    /// Horizontal field of view (radians) of an image `width` pixels wide.
    pub fn hfov(&self, width: u32) -> f64 {
        let w = width as f64;
        ((w - 0.5 - self.cx) / self.fx).atan() + ((self.cx + 0.5) / self.fx).atan()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Round trips of f64 projection lose a few ulps of the pixel coordinates.
    const ROUND_TRIP_TOL_PX: f64 = 1e-9;

    #[test]
    fn textbook_k_and_round_trip() -> Result<()> {
        let cam = Pinhole::from_focal_length(4.0, 0.002, 0.0025, 320.0, 240.0, 0.5)?;
        assert_eq!((cam.fx, cam.fy), (2000.0, 1600.0));
        let k = cam.k();
        assert_eq!(k.row(0), DVec3::new(2000.0, 0.5, 320.0));
        assert_eq!(k.row(1), DVec3::new(0.0, 1600.0, 240.0));
        assert_eq!(k.row(2), DVec3::Z);
        assert_eq!(Pinhole::from_k(k)?, cam);
        for px in [
            DVec2::new(0.0, 0.0),
            DVec2::new(639.0, 479.0),
            DVec2::new(10.5, 300.25),
        ] {
            let ray = cam.unproject(px);
            let back = cam.project(ray).expect("in front");
            assert!(back.distance(px) < ROUND_TRIP_TOL_PX, "{px} -> {back}");
            // K (x/z, y/z, 1) equals the pixel.
            let h = k * (ray / ray.z);
            assert!(h.truncate().distance(px) < ROUND_TRIP_TOL_PX);
        }
        Ok(())
    }

    #[test]
    fn fov_construction() -> Result<()> {
        let cam = Pinhole::from_hfov(1000, 500, 90f64.to_radians())?;
        assert!((cam.fx - 500.0).abs() < 1e-9);
        assert!((cam.hfov(1000) - 90f64.to_radians()).abs() < 1e-12);
        let v = Pinhole::from_vfov(1000, 500, 90f64.to_radians())?;
        assert!((v.fy - 250.0).abs() < 1e-9);
        assert!(Pinhole::from_hfov(10, 10, 180f64.to_radians()).is_err());
        assert!(Pinhole::from_hfov(0, 10, 1.0).is_err());
        assert!(Pinhole::from_focal_length(1.0, 0.0, 1.0, 0.0, 0.0, 0.0).is_err());
        assert!(cam.project(DVec3::new(0.0, 0.0, -1.0)).is_none());
        Ok(())
    }
}
