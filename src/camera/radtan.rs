//! OpenCV's pinhole radial-tangential model with 4, 5, 8, 12 or 14 coefficients (also Kalibr pinhole-radtan, ROS plumb_bob/rational_polynomial, COLMAP PINHOLE/OPENCV/FULL_OPENCV ...).
//!
//! The valid region is where the radial map r -> r (1 + k1 r^2 + k2 r^4 + k3 r^6) /
//! (1 + k4 r^2 + k5 r^4 + k6 r^6) still increases (and its denominator is positive): the
//! pinhole radius r = |(x/z, y/z)| must stay below the first root r_max of its derivative
//! (and, with tangential or thin-prism terms, below the first radius where the 2-D map's
//! Jacobian determinant reaches zero), so [`Limits::max_off_axis`] is atan(r_max) (90° when
//! the map increases everywhere). The inverse
//! is Newton on the 2-D map, iterated to convergence and checked, never a fixed count.

// Validity tests are written `!(a > b)`: a NaN fails them (and gets no pixel or ray).
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use super::lens::{check_intrinsics, finite, first_positive_root, named_intrinsics, Lens, Limits};
use crate::error::{Error, Result};

/// An OpenCV pinhole lens with distortion k1 k2 p1 p2 [k3 [k4 k5 k6 [s1 s2 s3 s4 [taux tauy]]]] and skew from K.
#[derive(Debug, Clone, PartialEq)]
pub struct Radtan {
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
    /// Skew K(0,1): u = fx x'' + skew y'' + cx (OpenCV's projectPoints ignores it; kept for K files that have it).
    pub skew: f64,
    /// The distortion vector in OpenCV's order; 4, 5, 8, 12 or 14 values.
    pub dist: Vec<f64>,
}

/// k1 k2 p1 p2 k3 k4 k5 k6 s1 s2 s3 s4, zero where the distortion vector has fewer.
pub(crate) type Coeffs = [f64; 12];

/// Directions sampled on the boundary of the valid region for [`Limits::max_m_radius`].
const BOUNDARY_SAMPLES: usize = 4096;

/// The most Newton steps of the inverse (a handful near the image; far outside it, where a
/// high power of r dominates, Newton shrinks the radius by a constant factor per step).
const MAX_ITER: usize = 400;

/// The residual (normalised units, relative to max(1, |m|)) the inverse must reach.
const ACCEPT_TOL: f64 = 1e-12;

/// Radial-tangential-thin-prism distortion of the pinhole point `p` (no tilt), with its
/// Jacobian `[dxd/dx, dxd/dy, dyd/dx, dyd/dy]`, as OpenCV's `projectPoints` computes it.
#[inline]
pub(crate) fn distort(k: &Coeffs, p: DVec2) -> (DVec2, [f64; 4]) {
    let [k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4] = *k;
    let (x, y) = (p.x, p.y);
    let t = x * x + y * y;
    let n = 1.0 + t * (k1 + t * (k2 + t * k3));
    let d = 1.0 + t * (k4 + t * (k5 + t * k6));
    let nt = k1 + t * (2.0 * k2 + 3.0 * k3 * t);
    let dt = k4 + t * (2.0 * k5 + 3.0 * k6 * t);
    let inv_d = 1.0 / d;
    let radial = n * inv_d;
    let radial_t = (nt * d - n * dt) * inv_d * inv_d;
    let xy = x * y;
    let xd = x * radial + 2.0 * p1 * xy + p2 * (t + 2.0 * x * x) + t * (s1 + s2 * t);
    let yd = y * radial + p1 * (t + 2.0 * y * y) + 2.0 * p2 * xy + t * (s3 + s4 * t);
    let sx = s1 + 2.0 * s2 * t;
    let sy = s3 + 2.0 * s4 * t;
    let jac = [
        radial + 2.0 * x * x * radial_t + 2.0 * p1 * y + 6.0 * p2 * x + 2.0 * x * sx,
        2.0 * xy * radial_t + 2.0 * p1 * x + 2.0 * p2 * y + 2.0 * y * sx,
        2.0 * xy * radial_t + 2.0 * p1 * x + 2.0 * p2 * y + 2.0 * x * sy,
        radial + 2.0 * y * y * radial_t + 6.0 * p1 * y + 2.0 * p2 * x + 2.0 * y * sy,
    ];
    (DVec2::new(xd, yd), jac)
}

/// The square r_max^2 of the first pinhole radius where r (1 + k1 r^2 + k2 r^4 + k3 r^6) /
/// (1 + k4 r^2 + k5 r^4 + k6 r^6) stops increasing or its denominator reaches zero
/// (infinite when neither happens).
pub(crate) fn radial_limit_sq(k: &Coeffs) -> f64 {
    let [k1, k2, _, _, k3, k4, k5, k6, ..] = *k;
    // (N + r N_r) D - r N D_r in t = r^2: the sign of d(r N / D)/dr where D > 0.
    let a = [1.0, 3.0 * k1, 5.0 * k2, 7.0 * k3];
    let d = [1.0, k4, k5, k6];
    let n = [1.0, k1, k2, k3];
    let dd = [0.0, 2.0 * k4, 4.0 * k5, 6.0 * k6];
    let mut p = [0.0; 7];
    for i in 0..4 {
        for j in 0..4 {
            p[i + j] += a[i] * d[j] - n[i] * dd[j];
        }
    }
    let slope = first_positive_root(&p, f64::INFINITY).unwrap_or(f64::INFINITY);
    let denom = first_positive_root(&d, f64::INFINITY).unwrap_or(f64::INFINITY);
    slope.min(denom)
}

/// Directions and radial steps of the Jacobian scan in [`valid_limit_sq`].
const DET_DIRECTIONS: usize = 512;
const DET_STEPS: usize = 256;

/// The smallest Jacobian determinant of [`distort`] over [`DET_DIRECTIONS`] directions at
/// radius `r`.
fn min_det(k: &Coeffs, r: f64) -> f64 {
    (0..DET_DIRECTIONS)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / DET_DIRECTIONS as f64;
            let (s, c) = a.sin_cos();
            let (_, j) = distort(k, DVec2::new(c, s) * r);
            j[0] * j[3] - j[1] * j[2]
        })
        .fold(f64::INFINITY, f64::min)
}

/// The squared radius r_max^2 of the valid region: the radial limit ([`radial_limit_sq`]),
/// and, where tangential or thin-prism terms are present, the first radius where the
/// Jacobian determinant of the 2-D map reaches zero in some direction (scanned in
/// [`DET_DIRECTIONS`] directions, then bisected), so that the map is locally invertible on
/// the whole disk.
pub(crate) fn valid_limit_sq(k: &Coeffs) -> f64 {
    let radial = radial_limit_sq(k);
    let [_, _, p1, p2, _, _, _, _, s1, s2, s3, s4] = *k;
    if [p1, p2, s1, s2, s3, s4].iter().all(|&c| c == 0.0) {
        return radial;
    }
    let r_at = |i: usize| {
        let f = i as f64 / DET_STEPS as f64;
        if radial.is_finite() {
            radial.sqrt() * f
        } else {
            // 1e-3 .. 1e6, geometrically (89.99994° off axis).
            1e-3 * 1e9f64.powf(f)
        }
    };
    let mut lo = 0.0;
    for i in 1..=DET_STEPS {
        let hi = r_at(i);
        if min_det(k, hi) <= 0.0 {
            let mut hi = hi;
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if min_det(k, mid) > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            return radial.min(lo * lo);
        }
        lo = hi;
    }
    radial
}

/// The pinhole point whose distortion is `target`, with r^2 < `r2_max`: Newton from `target`
/// with a backtracking line search on the residual, until it can no longer shrink; `None`
/// unless the residual is below 1e-12 max(1, |target|) (normalised units).
#[inline]
pub(crate) fn undistort(k: &Coeffs, target: DVec2, r2_max: f64) -> Option<DVec2> {
    if !target.is_finite() {
        return None;
    }
    let mut p = target;
    if !(p.length_squared() < r2_max) {
        // Start inside the valid region, on the same ray.
        p *= 0.5 * r2_max.sqrt() / p.length();
    }
    let (mut f, mut jac) = distort(k, p);
    let mut err = (f - target).length_squared();
    for _ in 0..MAX_ITER {
        if err == 0.0 {
            break;
        }
        let e = f - target;
        let det = jac[0] * jac[3] - jac[1] * jac[2];
        if !(det.is_finite() && det != 0.0) {
            break;
        }
        let step = DVec2::new(jac[3] * e.x - jac[1] * e.y, jac[0] * e.y - jac[2] * e.x) / det;
        let mut lambda = 1.0;
        let mut improved = false;
        while lambda > 1e-6 {
            let cand = p - step * lambda;
            if cand.length_squared() < r2_max {
                let (fc, jc) = distort(k, cand);
                let ec = (fc - target).length_squared();
                if ec < err {
                    (p, f, jac, err) = (cand, fc, jc, ec);
                    improved = true;
                    break;
                }
            }
            lambda *= 0.5;
        }
        if !improved {
            break;
        }
    }
    let tol = ACCEPT_TOL * target.length().max(1.0);
    (err.sqrt() <= tol).then_some(p)
}

/// OpenCV's `computeTiltProjectionMatrix(taux, tauy)`: the tilt matrix and its inverse, rows
/// first.
pub(crate) fn tilt_matrices(taux: f64, tauy: f64) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
    let (sx, cx) = taux.sin_cos();
    let (sy, cy) = tauy.sin_cos();
    // matRotXY = matRotY * matRotX with matRotX = [1 0 0; 0 cx sx; 0 -sx cx] and
    // matRotY = [cy 0 -sy; 0 1 0; sy 0 cy].
    let r = [
        [cy, sy * sx, -sy * cx],
        [0.0, cx, sx],
        [sy, -cy * sx, cy * cx],
    ];
    // matTilt = [r22 0 -r02; 0 r22 -r12; 0 0 1] * matRotXY.
    let mut tilt = [[0.0; 3]; 3];
    for j in 0..3 {
        tilt[0][j] = r[2][2] * r[0][j] - r[0][2] * r[2][j];
        tilt[1][j] = r[2][2] * r[1][j] - r[1][2] * r[2][j];
        tilt[2][j] = r[2][j];
    }
    // invMatTilt = matRotXY^T * [inv 0 inv r02; 0 inv inv r12; 0 0 1], inv = 1 / r22.
    let inv = 1.0 / r[2][2];
    let pz = [
        [inv, 0.0, inv * r[0][2]],
        [0.0, inv, inv * r[1][2]],
        [0.0, 0.0, 1.0],
    ];
    let mut inv_tilt = [[0.0; 3]; 3];
    for (i, row) in inv_tilt.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = (0..3).map(|l| r[l][i] * pz[l][j]).sum();
        }
    }
    (tilt, inv_tilt)
}

/// `m` (x, y, 1) dehomogenised, or `None` where the third coordinate is not positive.
#[inline]
fn homography(m: &[[f64; 3]; 3], p: DVec2) -> Option<DVec2> {
    let w = m[2][0] * p.x + m[2][1] * p.y + m[2][2];
    if !(w > 0.0) {
        return None;
    }
    Some(DVec2::new(
        (m[0][0] * p.x + m[0][1] * p.y + m[0][2]) / w,
        (m[1][0] * p.x + m[1][1] * p.y + m[1][2]) / w,
    ))
}

/// The names of the distortion vector's entries, in OpenCV's order.
const DIST_NAMES: [&str; 14] = [
    "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "taux", "tauy",
];

impl Radtan {
    /// The distortion coefficients other than the tilt, zero where absent.
    #[inline]
    fn coeffs(&self) -> Coeffs {
        let mut k = [0.0; 12];
        let n = self.dist.len().min(12);
        k[..n].copy_from_slice(&self.dist[..n]);
        k
    }

    /// (taux, tauy) when the vector has them and either is nonzero.
    #[inline]
    fn tilt(&self) -> Option<(f64, f64)> {
        match self.dist.get(12..14) {
            Some(&[tx, ty]) if tx != 0.0 || ty != 0.0 => Some((tx, ty)),
            _ => None,
        }
    }

    /// The squared pinhole radius limit from the limits (infinite at 90°).
    #[inline]
    fn r2_max(lim: &Limits) -> f64 {
        if lim.max_off_axis < std::f64::consts::FRAC_PI_2 {
            let r = lim.max_off_axis.tan();
            r * r
        } else {
            f64::INFINITY
        }
    }

    /// The distorted normalised point (x'', y'') of the pinhole point `p`, tilt included.
    #[inline]
    fn distort_full(&self, k: &Coeffs, p: DVec2) -> Option<DVec2> {
        let (d, _) = distort(k, p);
        match self.tilt() {
            Some((tx, ty)) => homography(&tilt_matrices(tx, ty).0, d),
            None => Some(d),
        }
    }
}

impl Lens for Radtan {
    const NAME: &'static str = "radtan";

    super::lens::intrinsic_members!(skew);

    /// 4, 5, 8, 12 or 14 finite coefficients, a finite skew; the tilt angles within ±90°.
    /// [`Limits::max_m_radius`] is the largest |(x'', y'')| over the boundary of the valid
    /// region (sampled in 4096 directions; infinite when the region is unbounded).
    fn check(&self) -> Result<Limits> {
        check_intrinsics(self.size(), self.fx, self.fy, self.cx, self.cy)?;
        finite("skew", self.skew)?;
        if !matches!(self.dist.len(), 4 | 5 | 8 | 12 | 14) {
            return Err(Error::param(
                "dist",
                format!(
                    "{} coefficients (OpenCV's distortion vector has 4, 5, 8, 12 or 14)",
                    self.dist.len()
                ),
            ));
        }
        for (name, &v) in DIST_NAMES.iter().zip(&self.dist) {
            finite(name, v)?;
        }
        if let Some((tx, ty)) = self.tilt() {
            for (name, v) in [("taux", tx), ("tauy", ty)] {
                if !(v.abs() < std::f64::consts::FRAC_PI_2) {
                    return Err(Error::param(name, format!("{v} (must be within ±pi/2)")));
                }
            }
        }
        let k = self.coeffs();
        let r2 = valid_limit_sq(&k);
        let max_off_axis = if r2.is_finite() {
            r2.sqrt().atan()
        } else {
            std::f64::consts::FRAC_PI_2
        };
        let max_m_radius = if r2.is_finite() {
            let r = r2.sqrt();
            (0..BOUNDARY_SAMPLES)
                .filter_map(|i| {
                    let a = std::f64::consts::TAU * i as f64 / BOUNDARY_SAMPLES as f64;
                    let (s, c) = a.sin_cos();
                    self.distort_full(&k, DVec2::new(c, s) * r)
                })
                .fold(0.0f64, |m, d| m.max(d.length()))
        } else {
            f64::INFINITY
        };
        Ok(Limits {
            max_off_axis,
            max_m_radius,
        })
    }

    /// `None` unless z > 0 and the pinhole radius is below r_max.
    #[inline]
    fn project(&self, lim: &Limits, p: DVec3) -> Option<DVec2> {
        if !(p.z > 0.0) {
            return None;
        }
        let q = DVec2::new(p.x / p.z, p.y / p.z);
        if !(q.length_squared() < Self::r2_max(lim)) {
            return None;
        }
        let d = self.distort_full(&self.coeffs(), q)?;
        let uv = DVec2::new(
            self.fx * d.x + self.skew * d.y + self.cx,
            self.fy * d.y + self.cy,
        );
        uv.is_finite().then_some(uv)
    }

    /// The inverse tilt, then Newton; `None` where it does not converge inside the valid
    /// region.
    #[inline]
    fn unproject(&self, lim: &Limits, uv: DVec2) -> Option<DVec3> {
        let y = (uv.y - self.cy) / self.fy;
        let x = (uv.x - self.cx - self.skew * y) / self.fx;
        let mut m = DVec2::new(x, y);
        if let Some((tx, ty)) = self.tilt() {
            m = homography(&tilt_matrices(tx, ty).1, m)?;
        }
        let p = undistort(&self.coeffs(), m, Self::r2_max(lim))?;
        Some(DVec3::new(p.x, p.y, 1.0).normalize())
    }

    fn params(&self) -> Vec<(&'static str, f64)> {
        let mut v = named_intrinsics([self.fx, self.fy, self.cx, self.cy], []);
        v.extend(DIST_NAMES.iter().copied().zip(self.dist.iter().copied()));
        if self.skew != 0.0 {
            v.push(("skew", self.skew));
        }
        v
    }
}
