//! The unified omnidirectional model of Mei (OpenCV omnidir, Kalibr omni-radtan): xi, then radial-tangential k1 k2 p1 p2, and skew.

// Validity tests are written `!(a > b)`: a NaN fails them (and gets no pixel or ray).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use super::lens::{check_intrinsics, finite, named_intrinsics, Lens, Limits};
use super::radtan::{distort, undistort, valid_limit_sq, Coeffs};
use crate::error::{Error, Result};

/// A Mei lens: Xs = P / |P|, m = Xs.xy / (Xs.z + xi), then radtan (k1, k2, p1, p2), u = fx xd + skew yd + cx.
#[derive(Debug, Clone, PartialEq)]
pub struct Mei {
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
    /// Skew (OpenCV omnidir's K(0,1)).
    pub skew: f64,
    /// The mirror parameter xi (>= 0).
    pub xi: f64,
    /// k1, k2, p1, p2.
    pub dist: [f64; 4],
}

/// Directions sampled on the boundary of the valid region for [`Limits::max_m_radius`].
const BOUNDARY_SAMPLES: usize = 4096;

/// Names of the distortion coefficients.
const DIST_NAMES: [&str; 4] = ["k1", "k2", "p1", "p2"];

impl Mei {
    /// k1 k2 p1 p2 as radtan coefficients.
    #[inline]
    fn coeffs(&self) -> Coeffs {
        let [k1, k2, p1, p2] = self.dist;
        [k1, k2, p1, p2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    }

    /// The squared bound on the undistorted radius: where r (1 + k1 r^2 + k2 r^4) stops
    /// increasing (or, with p1, p2, the Jacobian of the distortion first vanishes) and, for
    /// xi > 1, Kalibr's 1 / (xi^2 - 1) (where the sphere lift ends).
    fn r2_max(&self) -> f64 {
        let lift = if self.xi > 1.0 {
            1.0 / (self.xi * self.xi - 1.0)
        } else {
            f64::INFINITY
        };
        valid_limit_sq(&self.coeffs()).min(lift)
    }

    /// The unit ray of the undistorted point `p` (closed form; valid for r^2 below the lift's
    /// bound).
    #[inline]
    fn lift(&self, p: DVec2) -> DVec3 {
        let xi = self.xi;
        let s = p.length_squared();
        // Clamped: the radius bound recovered from the limits may pass the fold by an ulp.
        let k = (xi + (1.0 + (1.0 - xi * xi) * s).max(0.0).sqrt()) / (1.0 + s);
        DVec3::new(k * p.x, k * p.y, k - xi)
    }

    /// The squared undistorted radius limit from the limits.
    #[inline]
    fn r2_from(&self, lim: &Limits) -> f64 {
        let (s, c) = lim.max_off_axis.sin_cos();
        let den = c + self.xi;
        if den > 0.0 {
            (s / den) * (s / den)
        } else {
            f64::INFINITY
        }
    }
}

impl Lens for Mei {
    const NAME: &'static str = "mei";

    super::lens::intrinsic_members!(skew);

    /// xi finite and >= 0, k1 k2 p1 p2 and the skew finite. Valid rays are Kalibr's
    /// (z > -fovp |P|, fovp = xi up to 1, else 1 / xi), further bounded where the radial part
    /// r (1 + k1 r^2 + k2 r^4) of the distortion stops increasing.
    fn check(&self) -> Result<Limits> {
        check_intrinsics(self.size(), self.fx, self.fy, self.cx, self.cy)?;
        finite("skew", self.skew)?;
        let xi = finite("xi", self.xi)?;
        if !(xi >= 0.0) {
            return Err(Error::param("xi", format!("{xi} (must be >= 0)")));
        }
        for (name, v) in DIST_NAMES.into_iter().zip(self.dist) {
            finite(name, v)?;
        }
        let r2 = self.r2_max();
        let (max_off_axis, max_m_radius) = if r2.is_finite() {
            let r = r2.sqrt();
            let k = self.coeffs();
            let m = (0..BOUNDARY_SAMPLES)
                .map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / BOUNDARY_SAMPLES as f64;
                    let (s, c) = a.sin_cos();
                    distort(&k, DVec2::new(c, s) * r).0.length()
                })
                .fold(0.0f64, f64::max);
            let theta = if xi > 1.0 && r2 == 1.0 / (xi * xi - 1.0) {
                // The lift's own bound: Kalibr's arccos(-1 / xi) (the lift is a fold there,
                // so the angle from it would lose half the digits).
                (-1.0 / xi).acos()
            } else {
                let ray = self.lift(DVec2::new(r, 0.0));
                ray.x.atan2(ray.z)
            };
            (theta, m)
        } else {
            ((-xi).acos(), f64::INFINITY)
        };
        Ok(Limits {
            max_off_axis,
            max_m_radius,
        })
    }

    /// Xs = P / |P|, m = Xs.xy / (Xs.z + xi), radtan, u = fx xd + skew yd + cx; `None` unless
    /// the ray is within the largest off-axis angle (Kalibr's z > -fovp |P| where the
    /// distortion does not bound it first).
    #[inline]
    fn project(&self, lim: &Limits, p: DVec3) -> Option<DVec2> {
        let d = p.length();
        if !(p.z > lim.max_off_axis.cos() * d) {
            return None;
        }
        let den = p.z + self.xi * d;
        if !(den > 0.0) {
            // Only within an ulp of Kalibr's bound (cos(arccos(-xi)) may round below -xi).
            return None;
        }
        let q = DVec2::new(p.x / den, p.y / den);
        let (m, _) = distort(&self.coeffs(), q);
        let uv = DVec2::new(
            self.fx * m.x + self.skew * m.y + self.cx,
            self.fy * m.y + self.cy,
        );
        uv.is_finite().then_some(uv)
    }

    /// Newton on the radtan part (exact), then the closed-form lift; `None` where the
    /// undistorted radius is past the limit (Kalibr's r^2 <= 1 / (xi^2 - 1) for xi > 1).
    #[inline]
    fn unproject(&self, lim: &Limits, uv: DVec2) -> Option<DVec3> {
        let y = (uv.y - self.cy) / self.fy;
        let x = (uv.x - self.cx - self.skew * y) / self.fx;
        let p = undistort(&self.coeffs(), DVec2::new(x, y), self.r2_from(lim))?;
        Some(self.lift(p))
    }

    fn params(&self) -> Vec<(&'static str, f64)> {
        let [k1, k2, p1, p2] = self.dist;
        let rest = [
            ("xi", self.xi),
            ("k1", k1),
            ("k2", k2),
            ("p1", p1),
            ("p2", p2),
        ];
        let mut v = named_intrinsics([self.fx, self.fy, self.cx, self.cy], rest);
        if self.skew != 0.0 {
            v.push(("skew", self.skew));
        }
        v
    }
}
