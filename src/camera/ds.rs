//! The double sphere model of Usenko et al. (basalt and Kalibr ds).

// Validity tests are written `!(a > b)`: a NaN fails them (and gets no pixel or ray).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use super::lens::{check_intrinsics, in_range, named_intrinsics, Lens, Limits};
use super::ucm::{alpha_m_radius, alpha_w};
use crate::error::{Error, Result};

/// A double sphere lens: d1 = |P|, k = xi d1 + z, d2 = |(x, y, k)|, m = (x, y) / (alpha d2 + (1 - alpha) k).
#[derive(Debug, Clone, PartialEq)]
pub struct DoubleSphere {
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
    /// xi in [-1, 1].
    pub xi: f64,
    /// alpha in [0, 1].
    pub alpha: f64,
}

/// The cosine c of the largest off-axis angle: a point is valid iff z > c |P|.
///
/// The first projection moves the unit-sphere point Xs to s = Xs + (0, 0, xi); the second (the
/// alpha model) needs s_z > -w1 |s|. On the unit sphere that is cos(theta) > c with
/// c = -xi (1 - w1^2) - w1 sqrt(1 - xi^2 (1 - w1^2)), the root of
/// (c + xi)^2 = w1^2 (1 + 2 xi c + xi^2) with c + xi <= 0 (derived here; checked numerically
/// against the fold of the projection). basalt's bound -w2, w2 = (w1 + xi) /
/// sqrt(2 w1 xi + xi^2 + 1), differs from it (for its EuRoC calibration xi = -0.241,
/// alpha = 0.567: -0.629 against the model's -0.654), so basalt refuses rays whose pixels its
/// own unprojection returns.
#[inline]
fn cos_limit(xi: f64, alpha: f64) -> f64 {
    let w1 = alpha_w(alpha);
    let q = 1.0 - w1 * w1;
    (-xi * q - w1 * (1.0 - xi * xi * q).sqrt()).max(-1.0)
}

impl Lens for DoubleSphere {
    const NAME: &'static str = "ds";

    super::lens::intrinsic_members!();

    fn params(&self) -> Vec<(&'static str, f64)> {
        named_intrinsics(
            [self.fx, self.fy, self.cx, self.cy],
            [("xi", self.xi), ("alpha", self.alpha)],
        )
    }

    /// xi in (-1, 1] (at xi = -1 the optical axis has no single pixel: every ray near it
    /// lands near the circle |m| = 1 / alpha), alpha in [0, 1]. Valid rays: z > c |P| (see
    /// `cos_limit`), so the largest off-axis angle is arccos(c); the inverse needs
    /// r^2 (2 alpha - 1) < 1.
    fn check(&self) -> Result<Limits> {
        check_intrinsics(self.size(), self.fx, self.fy, self.cx, self.cy)?;
        let xi = in_range("xi", self.xi, -1.0, 1.0)?;
        if xi == -1.0 {
            return Err(Error::param(
                "xi",
                "-1 (must be in (-1, 1]: at -1 the optical axis has no pixel)",
            ));
        }
        let alpha = in_range("alpha", self.alpha, 0.0, 1.0)?;
        Ok(Limits {
            max_off_axis: cos_limit(xi, alpha).acos(),
            max_m_radius: alpha_m_radius(alpha, 1.0),
        })
    }

    /// d1 = |P|, k = xi d1 + z, d2 = |(x, y, k)|, m = (x, y) / (alpha d2 + (1 - alpha) k);
    /// `None` unless z > c d1.
    #[inline]
    fn project(&self, _lim: &Limits, p: DVec3) -> Option<DVec2> {
        let (xi, alpha) = (self.xi, self.alpha);
        let d1 = p.length();
        if !(p.z > cos_limit(xi, alpha) * d1) {
            return None;
        }
        let k = xi * d1 + p.z;
        let d2 = (p.x * p.x + p.y * p.y + k * k).sqrt();
        let den = alpha * d2 + (1.0 - alpha) * k;
        if !(den > 0.0) {
            // Only within rounding of the validity bound, where den vanishes.
            return None;
        }
        let uv = DVec2::new(self.fx * p.x / den + self.cx, self.fy * p.y / den + self.cy);
        uv.is_finite().then_some(uv)
    }

    /// basalt's closed form; `None` where r^2 (2 alpha - 1) >= 1.
    #[inline]
    fn unproject(&self, _lim: &Limits, uv: DVec2) -> Option<DVec3> {
        let (xi, alpha) = (self.xi, self.alpha);
        let m = DVec2::new((uv.x - self.cx) / self.fx, (uv.y - self.cy) / self.fy);
        let s = m.length_squared();
        let disc = 1.0 - (2.0 * alpha - 1.0) * s;
        if !(disc > 0.0) {
            return None;
        }
        let mz = (1.0 - alpha * alpha * s) / (alpha * disc.sqrt() + 1.0 - alpha);
        let mz2 = mz * mz;
        let k = (mz * xi + (mz2 + (1.0 - xi * xi) * s).sqrt()) / (mz2 + s);
        Some(DVec3::new(k * m.x, k * m.y, k * mz - xi))
    }
}
