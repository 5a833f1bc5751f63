//! The extended unified camera model (basalt and Kalibr eucm).

// Validity tests are written `!(a > b)`: a NaN fails them (and gets no pixel or ray).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use super::lens::{check_intrinsics, finite, in_range, named_intrinsics, Lens, Limits};
use super::ucm::{alpha_m_radius, alpha_w};
use crate::error::{Error, Result};

/// An EUCM lens: rho = sqrt(beta (x^2 + y^2) + z^2), m = (x, y) / (alpha rho + (1 - alpha) z).
#[derive(Debug, Clone, PartialEq)]
pub struct Eucm {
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
    /// alpha in [0, 1].
    pub alpha: f64,
    /// beta > 0.
    pub beta: f64,
}

impl Lens for Eucm {
    const NAME: &'static str = "eucm";

    super::lens::intrinsic_members!();

    fn params(&self) -> Vec<(&'static str, f64)> {
        named_intrinsics(
            [self.fx, self.fy, self.cx, self.cy],
            [("alpha", self.alpha), ("beta", self.beta)],
        )
    }

    /// alpha in [0, 1], beta finite and > 0. Valid rays: z > -w rho, so the largest off-axis
    /// angle is pi - atan(sqrt(1 - w^2) / (w sqrt(beta))); the inverse needs
    /// beta r^2 (2 alpha - 1) < 1.
    fn check(&self) -> Result<Limits> {
        check_intrinsics(self.size(), self.fx, self.fy, self.cx, self.cy)?;
        let alpha = in_range("alpha", self.alpha, 0.0, 1.0)?;
        let beta = finite("beta", self.beta)?;
        if !(beta > 0.0) {
            return Err(Error::param("beta", format!("{beta} (must be > 0)")));
        }
        let w = alpha_w(alpha);
        Ok(Limits {
            max_off_axis: (1.0 - w * w).sqrt().atan2(-w * beta.sqrt()),
            max_m_radius: alpha_m_radius(alpha, beta),
        })
    }

    /// rho = sqrt(beta (x^2 + y^2) + z^2), m = (x, y) / (alpha rho + (1 - alpha) z); `None`
    /// unless z > -w rho.
    #[inline]
    fn project(&self, _lim: &Limits, p: DVec3) -> Option<DVec2> {
        let alpha = self.alpha;
        let rho = (self.beta * (p.x * p.x + p.y * p.y) + p.z * p.z).sqrt();
        if !(p.z > -alpha_w(alpha) * rho) {
            return None;
        }
        let den = alpha * rho + (1.0 - alpha) * p.z;
        if !(den > 0.0) {
            // Only within rounding of the validity bound, where den vanishes.
            return None;
        }
        let uv = DVec2::new(self.fx * p.x / den + self.cx, self.fy * p.y / den + self.cy);
        uv.is_finite().then_some(uv)
    }

    /// basalt's closed form; `None` where beta r^2 (2 alpha - 1) >= 1.
    #[inline]
    fn unproject(&self, _lim: &Limits, uv: DVec2) -> Option<DVec3> {
        let (alpha, beta) = (self.alpha, self.beta);
        let m = DVec2::new((uv.x - self.cx) / self.fx, (uv.y - self.cy) / self.fy);
        let s = m.length_squared();
        let disc = 1.0 - (2.0 * alpha - 1.0) * beta * s;
        if !(disc > 0.0) {
            return None;
        }
        let mz = (1.0 - beta * alpha * alpha * s) / (alpha * disc.sqrt() + (1.0 - alpha));
        Some(DVec3::new(m.x, m.y, mz).normalize())
    }
}
