//! The unified camera model in basalt's alpha form.

// Validity tests are written `!(a > b)`: a NaN fails them (and gets no pixel or ray).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use super::lens::{check_intrinsics, in_range, named_intrinsics, Lens, Limits};
use crate::error::Result;

/// A UCM lens: d = |P|, m = (x, y) / (alpha d + (1 - alpha) z).
#[derive(Debug, Clone, PartialEq)]
pub struct Ucm {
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
}

/// The validity bound w of the alpha models: alpha / (1 - alpha) up to alpha = 0.5, then
/// (1 - alpha) / alpha; a point is valid iff z > -w |P| (UCM; EUCM and DS scale |P|).
#[inline]
pub(crate) fn alpha_w(alpha: f64) -> f64 {
    if alpha <= 0.5 {
        alpha / (1.0 - alpha)
    } else {
        (1.0 - alpha) / alpha
    }
}

/// The largest |m| the alpha models accept: 1 / sqrt(scale (2 alpha - 1)) past alpha = 0.5,
/// else unbounded.
pub(crate) fn alpha_m_radius(alpha: f64, scale: f64) -> f64 {
    if alpha > 0.5 {
        1.0 / (scale * (2.0 * alpha - 1.0)).sqrt()
    } else {
        f64::INFINITY
    }
}

impl Lens for Ucm {
    const NAME: &'static str = "ucm";

    super::lens::intrinsic_members!();

    fn params(&self) -> Vec<(&'static str, f64)> {
        named_intrinsics(
            [self.fx, self.fy, self.cx, self.cy],
            [("alpha", self.alpha)],
        )
    }

    /// alpha in [0, 1]. The valid rays are z > -w |P|, so the largest off-axis angle is
    /// arccos(-w); the inverse needs r^2 (2 alpha - 1) < 1 on the unscaled m (the bound basalt
    /// states, (1 - alpha)^2 / (2 alpha - 1), on its (1 - alpha)-scaled m; its code checks the
    /// scaled radius against 1 / (2 alpha - 1) and returns NaN in between).
    fn check(&self) -> Result<Limits> {
        check_intrinsics(self.size(), self.fx, self.fy, self.cx, self.cy)?;
        let alpha = in_range("alpha", self.alpha, 0.0, 1.0)?;
        Ok(Limits {
            max_off_axis: (-alpha_w(alpha)).acos(),
            max_m_radius: alpha_m_radius(alpha, 1.0),
        })
    }

    /// m = (x, y) / (alpha |P| + (1 - alpha) z); `None` unless z > -w |P|.
    #[inline]
    fn project(&self, _lim: &Limits, p: DVec3) -> Option<DVec2> {
        let alpha = self.alpha;
        let d = p.length();
        if !(p.z > -alpha_w(alpha) * d) {
            return None;
        }
        let den = alpha * d + (1.0 - alpha) * p.z;
        if !(den > 0.0) {
            // Only within rounding of the validity bound, where den vanishes.
            return None;
        }
        let uv = DVec2::new(self.fx * p.x / den + self.cx, self.fy * p.y / den + self.cy);
        uv.is_finite().then_some(uv)
    }

    /// The unit ray from the quadratic in z (closed form); `None` where r^2 (2 alpha - 1) >= 1.
    #[inline]
    fn unproject(&self, _lim: &Limits, uv: DVec2) -> Option<DVec3> {
        let alpha = self.alpha;
        let m = DVec2::new((uv.x - self.cx) / self.fx, (uv.y - self.cy) / self.fy);
        let s = m.length_squared();
        let disc = 1.0 + s * (1.0 - 2.0 * alpha);
        if !(disc > 0.0) {
            return None;
        }
        let b = 1.0 - alpha;
        let z = (disc.sqrt() - s * alpha * b) / (1.0 + s * b * b);
        let scale = alpha + b * z;
        Some(DVec3::new(m.x * scale, m.y * scale, z))
    }
}
