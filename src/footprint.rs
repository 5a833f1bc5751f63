//! The source footprint of an output pixel, and the anti-aliasing filter over it
//! ([`Interp::Area`](crate::Interp::Area)).
//!
//! # The footprint
//!
//! An output pixel (x, y) samples the source at m(x, y) = (col, row). Its footprint in the
//! source is, to first order, the image of the unit output pixel under the Jacobian
//!
//! ```text
//!     J = [ dcol/dx  dcol/dy ]
//!         [ drow/dx  drow/dy ]
//! ```
//!
//! taken here from **differences of the mapping at the neighbouring output pixels**: central
//! differences `(m(x+1) - m(x-1)) / 2`, one-sided (`m(x+1) - m(x)` or `m(x) - m(x-1)`) at the
//! image edges and where a neighbour has no source (NaN, infinite or
//! [`NO_SOURCE`](crate::image::NO_SOURCE)), zero along an axis where neither neighbour has one.
//! The same arithmetic serves every op: a remap through an external LUT (`remap --lut`) has
//! nothing else, and the fused undistortion gives the same numbers from its own mapping (an
//! analytic Jacobian of each model and view would need 8 lens models x 7 projections of
//! derivatives, for a result that differs from the central difference by O(h^2) of a smooth map).
//! The singular values s1 >= s2 of J are the footprint's axes in source pixels per output pixel
//! ([`singular_values`], `omniwarp lut --footprint`): s1 > 1 means the view minifies along
//! some direction.
//!
//! # The filter: EWA with a Gaussian, bilinear where the view does not minify
//!
//! Where s1 <= 1 the result **is bilinear's** (the same code path, exactly): sampling a
//! magnified or 1:1 source needs no prefilter, so `area` costs nothing extra there beyond the
//! footprint (four LUT reads and a 2 x 2 eigen-decomposition) and can be the safe choice
//! everywhere. Where s1 > 1 the filter is Heckbert's elliptical weighted average (EWA): the
//! source pixels p in the ellipse around the sample point c, weighted by a truncated Gaussian
//!
//! ```text
//!     Sigma = OUT_VAR * J' J'^T + SRC_VAR * I        w(p) = exp(-q / 2) - exp(-R2 / 2),
//!     q = (p - c)^T Sigma^-1 (p - c) < R2            value = sum w(p) v(p) / sum w(p)
//! ```
//!
//! i.e. an output-space Gaussian prefilter of variance [`OUT_VAR`] (about a one-pixel box's
//! 1/12) carried into the source by J, convolved with a source-space reconstruction Gaussian of
//! variance [`SRC_VAR`] (so the ellipse never falls between pixels), cut at Mahalanobis radius
//! sqrt([`R2`]) = 3 (the weight goes to 0 continuously at the cut). J' is J with its singular
//! values clamped to the footprint bound (below). Between s1 = 1 and s1 = 2 the result blends
//! linearly from bilinear to the EWA (`t = s1 - 1`), so the filter is continuous in the mapping:
//! the f32 engines and the f64 reference never take visibly different branches at the seam.
//! Pixels outside the image read per the border, as bilinear's neighbours do (Constant: the fill;
//! an ellipse wholly outside reads exactly the fill).
//!
//! # The bound
//!
//! The singular values are clamped to [`SampleOptions::max_footprint`](crate::SampleOptions)
//! source pixels (default [`DEFAULT_MAX_FOOTPRINT`] = 16, allowed 1 to [`MAX_FOOTPRINT`]), so
//! the ellipse's bounding box is at most 2 * 3 * sqrt(OUT_VAR * m^2 + SRC_VAR) + 1 pixels wide:
//! 31 x 31 = 961 reads for m = 16, whatever the view (a degenerate view, a LUT with jumps, an
//! infinite coordinate). A view that minifies more than m aliases again, less.
//!
//! # Why not a mip pyramid
//!
//! Trilinear/anisotropic probes into a pyramid cost O(1) per pixel after building the pyramid
//! (4/3 of the source), but the pyramid's box levels are axis-aligned and isotropic: a fisheye
//! periphery in an equirect view is minified along one direction only and rotated, which a
//! pyramid either blurs (level from s1) or aliases (from s2) unless it takes many probes along
//! the major axis, and its result near s1 = 1 is not bilinear's without a special case anyway.
//! The EWA is exact for the stated filter on every engine with no extra buffers (the GPU needs
//! no pyramid textures in the frame loop), at a cost that grows with s1 * s2 (the ellipse's
//! area): measured in `omniwarp bench` (the `area` workloads, README).

use std::ops::{Div, Neg};

use crate::image::{RemapLut, NO_SOURCE};
use crate::sampling::Float;

/// Variance of the output-space Gaussian prefilter, in output pixels^2 (a one-pixel box has
/// 1/12).
pub(crate) const OUT_VAR: f64 = 0.09;
/// Variance of the source-space reconstruction Gaussian, in source pixels^2.
pub(crate) const SRC_VAR: f64 = 0.09;
/// The squared Mahalanobis radius at which the Gaussian is cut (3 sigma).
pub(crate) const R2: f64 = 9.0;

/// Jacobian entries are clamped to +-this before the eigen-decomposition.
pub(crate) const JACOBIAN_LIMIT: f64 = 1_048_576.0;

/// The default bound on the footprint's axes, in source pixels per output pixel.
pub const DEFAULT_MAX_FOOTPRINT: f64 = 16.0;
/// The largest bound accepted (a 145 x 145 pixel ellipse).
pub const MAX_FOOTPRINT: f64 = 64.0;

/// The largest half-width of an ellipse's bounding box under the bound `max_footprint`:
/// sqrt(R2 * (OUT_VAR * m^2 + SRC_VAR)) source pixels (15 for the default 16).
pub fn max_half_width(max_footprint: f64) -> f64 {
    (R2 * (OUT_VAR * max_footprint * max_footprint + SRC_VAR)).sqrt()
}

/// A float the footprint arithmetic runs in: f64 (reference) or f32 (native).
pub(crate) trait AreaFloat:
    Float + Div<Output = Self> + Neg<Output = Self> + PartialOrd
{
    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    fn of(v: f64) -> Self;
    fn of32(v: f32) -> Self;
    fn floor(self) -> Self;
    fn ceil(self) -> Self;
    fn to_i64(self) -> i64;
    fn min(self, o: Self) -> Self {
        if o < self {
            o
        } else {
            self
        }
    }
    fn max(self, o: Self) -> Self {
        if o > self {
            o
        } else {
            self
        }
    }
}

macro_rules! area_float {
    ($t:ty) => {
        impl AreaFloat for $t {
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            #[inline(always)]
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn of32(v: f32) -> Self {
                v as $t
            }
            #[inline(always)]
            fn floor(self) -> Self {
                <$t>::floor(self)
            }
            #[inline(always)]
            fn ceil(self) -> Self {
                <$t>::ceil(self)
            }
            #[inline(always)]
            fn to_i64(self) -> i64 {
                self as i64
            }
        }
    };
}
area_float!(f32);
area_float!(f64);

/// Whether a LUT entry has a usable source point for differencing.
#[inline(always)]
fn usable(p: [f32; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite() && p[0] != NO_SOURCE && p[1] != NO_SOURCE
}

/// The derivative along one axis from the entries before (`a`), at (`c`) and after (`b`) the
/// pixel (`None` beyond the image): central, one-sided, or zero.
#[inline(always)]
fn diff<T: AreaFloat>(a: Option<[f32; 2]>, c: [f32; 2], b: Option<[f32; 2]>) -> [T; 2] {
    let (a, b) = (a.filter(|&p| usable(p)), b.filter(|&p| usable(p)));
    let d = |p: [f32; 2], q: [f32; 2], k: usize| T::of32(p[k]) - T::of32(q[k]);
    match (a, b) {
        (Some(a), Some(b)) => {
            let half = T::of(0.5);
            [d(b, a, 0) * half, d(b, a, 1) * half]
        }
        (None, Some(b)) => [d(b, c, 0), d(b, c, 1)],
        (Some(a), None) => [d(c, a, 0), d(c, a, 1)],
        (None, None) => [T::of(0.0); 2],
    }
}

/// The Jacobian of output pixel (`x`, `y`) of a `width`-wide row-major `map` (`height` rows)
/// as [dcol/dx, drow/dx, dcol/dy, drow/dy], or `None` where the pixel itself has no usable
/// source (see the module docs).
#[inline(always)]
pub(crate) fn jacobian<T: AreaFloat>(
    map: &[[f32; 2]],
    width: usize,
    height: usize,
    x: usize,
    y: usize,
) -> Option<[T; 4]> {
    let i = y * width + x;
    let c = map[i];
    if !usable(c) {
        return None;
    }
    let left = (x > 0).then(|| map[i - 1]);
    let right = (x + 1 < width).then(|| map[i + 1]);
    let up = (y > 0).then(|| map[i - width]);
    let down = (y + 1 < height).then(|| map[i + width]);
    let [a, b] = diff::<T>(left, c, right);
    let [cc, d] = diff::<T>(up, c, down);
    Some([a, b, cc, d])
}

/// The eigenvalues l1 >= l2 of J J^T and the unit eigenvector of l1.
#[inline(always)]
fn eigen<T: AreaFloat>(j: [T; 4]) -> (T, T, [T; 2]) {
    let [jxc, jxr, jyc, jyr] = j;
    let m00 = jxc * jxc + jyc * jyc;
    let m11 = jxr * jxr + jyr * jyr;
    let m01 = jxc * jxr + jyc * jyr;
    let half = T::of(0.5);
    let zero = T::of(0.0);
    let m = (m00 + m11) * half;
    let dd = (m00 - m11) * half;
    let h = (dd * dd + m01 * m01).sqrt();
    let l1 = m + h;
    let l2 = (m - h).max(zero);
    let (ux, uy) = if dd >= zero {
        (h + dd, m01)
    } else {
        (m01, h - dd)
    };
    let n = (ux * ux + uy * uy).sqrt();
    let u = if n > zero {
        [ux / n, uy / n]
    } else {
        [T::of(1.0), zero]
    };
    (l1, l2, u)
}

/// The singular values (major, minor) of a Jacobian.
#[inline(always)]
pub(crate) fn axes<T: AreaFloat>(j: [T; 4]) -> [T; 2] {
    let (l1, l2, _) = eigen(j);
    [l1.sqrt(), l2.sqrt()]
}

/// The EWA filter of one output pixel where it minifies.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Ellipse<T> {
    /// The blend from bilinear (0) to the EWA (1).
    pub(crate) t: T,
    /// q(dx, dy) = qa dx^2 + qb dx dy + qc dy^2 (Sigma^-1).
    pub(crate) q: [T; 3],
    /// Half-widths of the bounding box of q < R2, in source pixels (col, row).
    pub(crate) half: [T; 2],
}

/// The filter of a pixel with Jacobian `j`: `None` where the footprint's major axis is at
/// most 1 source pixel (bilinear exactly), else the ellipse with the axes clamped to
/// `max_footprint` (module docs).
#[inline(always)]
pub(crate) fn ellipse<T: AreaFloat>(j: [T; 4], max_footprint: T) -> Option<Ellipse<T>> {
    // Entries beyond 2^20 px per px (a jump, an infinity) are clamped first, so the squares
    // below stay finite in f32.
    let lim = T::of(JACOBIAN_LIMIT);
    let (l1, l2, [ux, uy]) = eigen(j.map(|v| v.max(-lim).min(lim)));
    let s1 = l1.sqrt();
    let one = T::of(1.0);
    // `!(>)` also catches NaN: bilinear.
    if !(s1 > one) {
        return None;
    }
    let t = (s1 - one).min(one);
    let cap = max_footprint * max_footprint;
    let (l1, l2) = (l1.min(cap), l2.min(cap));
    let (ov, sv) = (T::of(OUT_VAR), T::of(SRC_VAR));
    let dl = l1 - l2;
    let a = ov * (l2 + dl * ux * ux) + sv;
    let b = ov * dl * ux * uy;
    let c = ov * (l2 + dl * uy * uy) + sv;
    let det = a * c - b * b;
    let r2 = T::of(R2);
    Some(Ellipse {
        t,
        q: [c / det, -(T::of(2.0) * b) / det, a / det],
        half: [(a * r2).sqrt(), (c * r2).sqrt()],
    })
}

/// The EWA weight at offset (`dx`, `dy`) from the sample point, 0 outside the cut.
#[inline(always)]
pub(crate) fn weight<T: AreaFloat>(e: &Ellipse<T>, dx: T, dy: T) -> T {
    let q = e.q[0] * dx * dx + e.q[1] * dx * dy + e.q[2] * dy * dy;
    let r2 = T::of(R2);
    if q < r2 {
        (-(q * T::of(0.5))).exp() - (-(r2 * T::of(0.5))).exp()
    } else {
        T::of(0.0)
    }
}

/// The raw index range `lo..=hi` of the ellipse's bounding box around `c` along one axis.
#[inline(always)]
pub(crate) fn span<T: AreaFloat>(c: T, half: T) -> (i64, i64) {
    ((c - half).ceil().to_i64(), (c + half).floor().to_i64())
}

/// The singular values (major, minor) of the Jacobian of every output pixel of `lut`, row-major:
/// the footprint's axes in source pixels per output pixel (> 1: the view minifies), from the
/// LUT's differences as [`Interp::Area`](crate::Interp::Area) computes them (module docs), not
/// clamped; NaN where the pixel has no source.
///
/// ```
/// use omniwarp::RemapLut;
/// // A 4x downscale: output pixel (x, y) reads the source at (4x + 1.5, 4y + 1.5).
/// let map = (0..4).flat_map(|y| (0..4).map(move |x| [4.0 * x as f32 + 1.5, 4.0 * y as f32 + 1.5]));
/// let lut = RemapLut::new(4, 4, map.collect())?;
/// assert!(omniwarp::footprint::singular_values(&lut).iter().all(|s| *s == [4.0, 4.0]));
/// # Ok::<(), omniwarp::Error>(())
/// ```
pub fn singular_values(lut: &RemapLut) -> Vec<[f32; 2]> {
    let (w, h) = (lut.width as usize, lut.height as usize);
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            out.push(match jacobian::<f64>(&lut.map, w, h, x, y) {
                Some(j) => axes(j).map(|v| v as f32),
                None => [f32::NAN; 2],
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lut(w: u32, h: u32, f: impl Fn(f32, f32) -> [f32; 2]) -> RemapLut {
        let map = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| f(x as f32, y as f32))
            .collect();
        RemapLut::new(w, h, map).unwrap()
    }

    #[test]
    fn axes_of_scales_rotations_and_shears() {
        // A rotation by 30 degrees and scale 3 x 0.5: singular values 3 and 0.5.
        let (s, c) = 30f64.to_radians().sin_cos();
        let l = lut(9, 7, |x, y| {
            let (x, y) = (f64::from(x) * 3.0, f64::from(y) * 0.5);
            [(c * x - s * y) as f32 + 50.0, (s * x + c * y) as f32 + 50.0]
        });
        for sv in singular_values(&l) {
            assert!(
                (sv[0] - 3.0).abs() < 1e-4 && (sv[1] - 0.5).abs() < 1e-4,
                "{sv:?}"
            );
        }
        // Identity: 1, 1 (no minification: bilinear).
        let id = lut(5, 5, |x, y| [x, y]);
        assert!(singular_values(&id).iter().all(|s| *s == [1.0, 1.0]));
        let j = jacobian::<f64>(&id.map, 5, 5, 2, 2).unwrap();
        assert!(ellipse(j, 16.0).is_none());
    }

    #[test]
    fn one_sided_at_edges_and_missing_neighbours() {
        // x^2 along columns: central difference at x = 2 is 4 (exact for a parabola), one-sided
        // at x = 0 is 1 and at x = 4 is 16 - 9 = 7.
        let mut l = lut(5, 1, |x, _| [x * x, 0.0]);
        let sv = singular_values(&l);
        assert_eq!(sv[2][0], 4.0);
        assert_eq!(sv[0][0], 1.0);
        assert_eq!(sv[4][0], 7.0);
        // A neighbour with no source: one-sided from the other (x = 3: 16 - 9 = 7... with 2
        // missing, 9 -> 16).
        l.map[2] = [NO_SOURCE, NO_SOURCE];
        let sv = singular_values(&l);
        assert!(sv[2][0].is_nan());
        assert_eq!(sv[3][0], 7.0);
        assert_eq!(sv[1][0], 1.0);
        // Infinite neighbours count as missing; an isolated pixel has a zero Jacobian.
        let l = RemapLut::new(
            3,
            1,
            vec![[f32::INFINITY, 0.0], [5.0, 5.0], [f32::NAN, 0.0]],
        )
        .unwrap();
        assert_eq!(singular_values(&l)[1], [0.0, 0.0]);
    }

    #[test]
    fn the_ellipse_is_bounded_whatever_the_jacobian() {
        for j in [
            [1e30f64, 0.0, 0.0, 1e30],
            [1e6, 3e5, -2e6, 7.0],
            [f64::MAX, 0.0, 0.0, 0.0],
        ] {
            let e = ellipse(j, DEFAULT_MAX_FOOTPRINT).unwrap();
            let bound = 3.0 * (OUT_VAR * 256.0 + SRC_VAR).sqrt() + 1e-9;
            assert!(e.half[0] <= bound && e.half[1] <= bound, "{j:?}: {e:?}");
            assert_eq!(e.t, 1.0);
        }
        // NaN: bilinear.
        assert!(ellipse([f64::NAN, 0.0, 0.0, 1.0], 16.0).is_none());
        // f32 and f64 agree.
        let j = [2.7, 0.3, -1.1, 4.2];
        let (a, b) = (
            ellipse(j, 16.0).unwrap(),
            ellipse(j.map(|v| v as f32), 16.0).unwrap(),
        );
        for k in 0..3 {
            assert!((a.q[k] - f64::from(b.q[k])).abs() < 1e-5 * a.q[k].abs().max(1.0));
        }
    }
}
