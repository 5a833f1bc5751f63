//! The FOV (Devernay-Faugeras, "ATAN") model in basalt's atan2 form (also Kalibr pinhole-fov, COLMAP FOV).

// Validity tests are written `!(a > b)`: a NaN fails them (and gets no pixel or ray).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use super::lens::{check_intrinsics, finite, named_intrinsics, Lens, Limits};
use crate::error::{Error, Result};

/// A FOV lens: r = |(x, y)|, m = (x, y) atan2(2 tan(w/2) r, z) / (r w).
#[derive(Debug, Clone, PartialEq)]
pub struct Fov {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Focal length along u (pixels).
    pub fx: f64,
    /// Focal length along v (pixels).
    pub fy: f64,
    /// Principal point u (column, 0-based, integer = pixel centre).
    pub cx: f64,
    /// Principal point v (row, 0-based).
    pub cy: f64,
    /// w (COLMAP's omega), radians.
    pub w: f64,
}

impl Lens for Fov {
    const NAME: &'static str = "fov";

    super::lens::intrinsic_members!();

    fn params(&self) -> Vec<(&'static str, f64)> {
        named_intrinsics([self.fx, self.fy, self.cx, self.cy], [("w", self.w)])
    }

    /// w in (0, pi). Every ray but the backward optical axis has a pixel (the largest
    /// off-axis angle is pi, open); the inverse needs |m| < pi / w.
    fn check(&self) -> Result<Limits> {
        check_intrinsics(self.size(), self.fx, self.fy, self.cx, self.cy)?;
        let w = finite("w", self.w)?;
        if !(w > 0.0 && w < std::f64::consts::PI) {
            return Err(Error::param("w", format!("{w} (must be in (0, pi))")));
        }
        Ok(Limits {
            max_off_axis: std::f64::consts::PI,
            max_m_radius: std::f64::consts::PI / w,
        })
    }

    /// m = (x, y) atan2(2 tan(w/2) r, z) / (r w); `None` on the optical axis behind the camera.
    #[inline]
    fn project(&self, _lim: &Limits, p: DVec3) -> Option<DVec2> {
        let r = p.x.hypot(p.y);
        let m = if r > 0.0 {
            let factor = (2.0 * (0.5 * self.w).tan() * r).atan2(p.z) / (r * self.w);
            DVec2::new(p.x, p.y) * factor
        } else if p.z > 0.0 {
            DVec2::ZERO
        } else {
            return None;
        };
        let uv = DVec2::new(self.fx * m.x + self.cx, self.fy * m.y + self.cy);
        uv.is_finite().then_some(uv)
    }

    /// ray = (m sin(rd w) / (2 rd tan(w/2)), cos(rd w)) normalised, rd = |m|; `None` where
    /// rd >= pi / w.
    #[inline]
    fn unproject(&self, lim: &Limits, uv: DVec2) -> Option<DVec3> {
        let m = DVec2::new((uv.x - self.cx) / self.fx, (uv.y - self.cy) / self.fy);
        let rd = m.length();
        if !(rd < lim.max_m_radius) {
            return None;
        }
        if rd == 0.0 {
            return Some(DVec3::Z);
        }
        let (s, c) = (rd * self.w).sin_cos();
        let f = s / (2.0 * rd * (0.5 * self.w).tan());
        Some(DVec3::new(m.x * f, m.y * f, c).normalize())
    }
}
