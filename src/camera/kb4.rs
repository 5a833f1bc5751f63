//! Kannala-Brandt with four coefficients (OpenCV fisheye, Kalibr pinhole-equidistant, basalt kb4, COLMAP OPENCV_FISHEYE), in the atan2 form so lenses past 180° work.

// Validity tests are written `!(a > b)`: a NaN fails them (and gets no pixel or ray).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use super::lens::{check_intrinsics, finite, first_positive_root, named_intrinsics, Lens, Limits};
use crate::error::Result;

/// A Kannala-Brandt lens: theta = atan2(r, z), d(theta) = theta (1 + k1 theta^2 + ... + k4 theta^8), m = (x, y) d / r.
#[derive(Debug, Clone, PartialEq)]
pub struct Kb4 {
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
    /// k1..k4.
    pub k: [f64; 4],
}

impl Kb4 {
    /// d(theta) = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8).
    #[inline]
    fn d(&self, theta: f64) -> f64 {
        let [k1, k2, k3, k4] = self.k;
        let t = theta * theta;
        theta * (1.0 + t * (k1 + t * (k2 + t * (k3 + t * k4))))
    }

    /// d'(theta).
    #[inline]
    fn d_prime(&self, theta: f64) -> f64 {
        let [k1, k2, k3, k4] = self.k;
        let t = theta * theta;
        1.0 + t * (3.0 * k1 + t * (5.0 * k2 + t * (7.0 * k3 + t * 9.0 * k4)))
    }

    /// The theta in [0, theta_max] with d(theta) = rho, for 0 <= rho <= d(theta_max): Newton
    /// safeguarded by bisection on the bracket (d is increasing there), to the last bit.
    fn solve_theta(&self, rho: f64, theta_max: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, theta_max);
        let mut theta = rho.min(theta_max);
        for _ in 0..MAX_ITER {
            let f = self.d(theta) - rho;
            if f == 0.0 {
                break;
            }
            if f < 0.0 {
                lo = theta;
            } else {
                hi = theta;
            }
            let mut next = theta - f / self.d_prime(theta);
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if next == theta || hi - lo <= f64::EPSILON * hi {
                theta = next;
                break;
            }
            theta = next;
        }
        theta
    }
}

/// The most Newton/bisection steps of the inverse (each at least halves the bracket once
/// Newton leaves it, so this is far more than the 1e-16 the f64 bracket resolves).
const MAX_ITER: usize = 200;

impl Lens for Kb4 {
    const NAME: &'static str = "kb4";

    super::lens::intrinsic_members!();

    /// Any finite k; theta_max is the first root of d'(theta) on (0, pi] (pi if none), so d
    /// is increasing on [0, theta_max].
    fn check(&self) -> Result<Limits> {
        check_intrinsics(self.size(), self.fx, self.fy, self.cx, self.cy)?;
        for (name, v) in ["k1", "k2", "k3", "k4"].into_iter().zip(self.k) {
            finite(name, v)?;
        }
        let [k1, k2, k3, k4] = self.k;
        // d'(theta) as a polynomial in t = theta^2.
        let dp = [1.0, 3.0 * k1, 5.0 * k2, 7.0 * k3, 9.0 * k4];
        let pi2 = std::f64::consts::PI * std::f64::consts::PI;
        let theta_max = first_positive_root(&dp, pi2).map_or(std::f64::consts::PI, f64::sqrt);
        Ok(Limits {
            max_off_axis: theta_max,
            max_m_radius: self.d(theta_max),
        })
    }

    /// theta = atan2(r, z); `None` past theta_max (and on the optical axis behind the camera).
    #[inline]
    fn project(&self, lim: &Limits, p: DVec3) -> Option<DVec2> {
        let r = p.x.hypot(p.y);
        let theta = r.atan2(p.z);
        if !(theta <= lim.max_off_axis) {
            return None;
        }
        let m = if r > 0.0 {
            DVec2::new(p.x, p.y) * (self.d(theta) / r)
        } else if p.z > 0.0 {
            DVec2::ZERO
        } else {
            return None;
        };
        let uv = DVec2::new(self.fx * m.x + self.cx, self.fy * m.y + self.cy);
        uv.is_finite().then_some(uv)
    }

    /// `None` where |m| > d(theta_max).
    #[inline]
    fn unproject(&self, lim: &Limits, uv: DVec2) -> Option<DVec3> {
        let m = DVec2::new((uv.x - self.cx) / self.fx, (uv.y - self.cy) / self.fy);
        let rho = m.length();
        if !(rho <= lim.max_m_radius) {
            return None;
        }
        if rho == 0.0 {
            return Some(DVec3::Z);
        }
        let theta = self.solve_theta(rho, lim.max_off_axis);
        let (s, c) = theta.sin_cos();
        Some(DVec3::new(m.x * (s / rho), m.y * (s / rho), c))
    }

    fn params(&self) -> Vec<(&'static str, f64)> {
        let [k1, k2, k3, k4] = self.k;
        let k = [("k1", k1), ("k2", k2), ("k3", k3), ("k4", k4)];
        named_intrinsics([self.fx, self.fy, self.cx, self.cy], k)
    }
}
