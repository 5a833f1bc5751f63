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
//! [`NO_SOURCE`]), zero along an axis where neither neighbour has one.
//! The same arithmetic serves every op: a remap through an external LUT (`remap --lut`) has
//! nothing else, and the fused undistortion gives the same numbers from its own mapping (an
//! analytic Jacobian of each model and view would need 8 lens models x 7 projections of
//! derivatives, for a result that differs from the central difference by O(h^2) of a smooth map).
//! The singular values s1 >= s2 of J are the footprint's axes in source pixels per output pixel
//! ([`singular_values`], `omniwarp lut --footprint`): s1 > 1 means the view minifies along
//! some direction.
//!
//! # The filter: the box the source's pixels leave, bilinear where the view does not minify
//!
//! An output pixel's value is the mean of the scene over the pixel (the ground truth of the
//! quality table is exactly that: the scene supersampled over each output pixel). Its source
//! footprint is, to first order, the parallelogram P = m(x, y) + J [-1/2, 1/2]^2, whose
//! second moments are J J^T / 12. But each source pixel is already the mean of the scene over
//! that pixel (a camera's sensor integrates, and so does the table's render): moments I / 12.
//! Averaging a reconstruction of the source over all of P would blur by both, so the filter
//! averages over the box that is left: the rectangle along J J^T's eigenvectors u1, u2 (the
//! footprint's axes) with sides sqrt(s_k^2 - 1), whose moments add up with the pixel's to
//! P's exactly (a side is 0 where s_k <= 1). It is a midpoint rule of n1 x n2 bicubic samples
//! (OpenCV's a = -0.75, the same samples as `Interp::Bicubic`)
//!
//! ```text
//!     B_k  = sqrt(max(s_k^2 - 1, 0)) u_k               n_k = max(1, ceil(s_k - 1/1024))
//!     p_ij = m + ((i + 1/2) / n1 - 1/2) B_1 + ((j + 1/2) / n2 - 1/2) B_2
//!     value = mean_ij bicubic(p_ij)
//! ```
//!
//! one sample per source pixel of the footprint's axis (at least one per pixel of the box), so
//! the rule resolves the detail the source has. Without the correction (the box over all of
//! P, J's columns as its sides: this module's previous rule, OpenCV's `INTER_AREA` for any
//! mapping) the quality table's gain over bilinear (400 x 400) was 0.3-3.4 dB lower in every
//! minifying view but the checkerboard thumbnail (0.6 dB higher there, s = 4, whose squares
//! are all above the output's Nyquist limit).
//!
//! Where s1 <= 1 the result **is bilinear's** (the same code path, exactly): a magnified or 1:1
//! source needs no prefilter, so `area` costs nothing there beyond the footprint (four LUT
//! reads and a test of J J^T's larger eigenvalue against 1, which needs no square root: the
//! native engine runs it sixteen pixels at a time, 1.1-1.3x bilinear's time and 1.18x its
//! instructions in BENCHMARKS.md) and can be the safe choice everywhere. Between s1 = 1
//! and s1 = 1 + [`BLEND`] the result blends linearly from bilinear to the box mean
//! (t = (s1 - 1) / BLEND), so the filter is continuous in the mapping. Pixels outside the
//! image read per the border, as bicubic's neighbours do (Constant: the fill; Transparent:
//! the pixel is left where its own point is outside, as bilinear's, and the samples read the
//! nearest edge pixel).
//!
//! Why a box and bicubic samples: in the quality table (README, `antialias_table`) the
//! measured alternatives did worse against the supersampled truth: a Gaussian EWA (the
//! earlier design of this module) gained 0.3-1.1 dB over bilinear on the mildly minified
//! views where this filter gains 3.7-6.5 dB (zone plate, cylinder and bird's-eye), because
//! bilinear's own blur of near-Nyquist detail, not aliasing, is most of bilinear's error
//! there; bilinear samples over the box add that blur again (worse than bilinear alone below
//! 3x).
//!
//! # The bound
//!
//! Each side B_k, and the length s_k that sets its samples, is shortened to at most
//! [`SampleOptions::max_footprint`](crate::SampleOptions)
//! source pixels (default [`DEFAULT_MAX_FOOTPRINT`] = 16, allowed 1 to [`MAX_FOOTPRINT`]), so
//! a pixel takes at most ceil(m)^2 bicubic samples (256 at the default: 4096 texel reads),
//! within [`max_reach`] (m + 2) pixels of its point, whatever the view (a degenerate view, a
//! LUT with jumps, an infinite coordinate). A view that minifies more aliases again, less.
//!
//! # Why not a mip pyramid
//!
//! Trilinear/anisotropic probes into a pyramid cost O(1) per pixel after building the pyramid
//! (4/3 of the source), but the pyramid's box levels are axis-aligned and isotropic: a fisheye
//! periphery in an equirect view is minified along one direction only and rotated, which a
//! pyramid either blurs (level from s1) or aliases (from s2) unless it takes many probes along
//! the major axis, and its result near s1 = 1 is not bilinear's without a special case anyway.
//! The box rule is exact for its filter on every engine with no extra buffers (the GPU needs
//! no pyramid textures), at a cost that grows with the footprint's area: measured in
//! `omniwarp bench` (the `area` workloads, BENCHMARKS.md).

use std::ops::{Div, Neg};

use crate::image::{RemapLut, NO_SOURCE};
use crate::sampling::Float;

/// The width of the blend from bilinear (s1 = 1) to the box mean (s1 = 1 + BLEND).
pub const BLEND: f64 = 0.125;

/// Jacobian entries are clamped to +-this before the eigen-decomposition.
pub(crate) const JACOBIAN_LIMIT: f64 = 1_048_576.0;

/// The bound on the footprint's sides (defined beside [`SampleOptions`](crate::SampleOptions),
/// which carries it).
pub use crate::image::{DEFAULT_MAX_FOOTPRINT, MAX_FOOTPRINT};

/// The farthest a pixel's filter reads from its sample point under the bound `max_footprint`,
/// in source pixels along each axis: m / 2 + m / 2 for the samples, 2 for bicubic's taps.
pub fn max_reach(max_footprint: f64) -> f64 {
    max_footprint + 2.0
}

/// A float the footprint arithmetic runs in: f64 (reference) or f32 (native).
pub(crate) trait AreaFloat:
    Float + Div<Output = Self> + Neg<Output = Self> + PartialOrd
{
    fn sqrt(self) -> Self;
    fn of(v: f64) -> Self;
    fn of32(v: f32) -> Self;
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
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn of32(v: f32) -> Self {
                v as $t
            }
            /// The ceiling, exactly (but -0.0 for -1 < x < 0 is +0.0), without a call: `ceil`
            /// is a libm call on x86-64 below SSE4.1, which was 6% of the instructions of a
            /// minifying area remap.
            #[inline(always)]
            fn ceil(self) -> Self {
                // At and beyond 2^(digits - 1) every float is an integer.
                let big = (1u64 << (<$t>::MANTISSA_DIGITS - 1)) as $t;
                // (Not below 2^(digits - 1), NaN included: the input is its own ceiling.)
                if self.is_nan() || self.abs() >= big {
                    return self;
                }
                let t = self as i64 as $t;
                if t < self {
                    t + 1.0
                } else {
                    t
                }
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
        (Some(a), Some(b)) => central(a, b),
        (None, Some(b)) => [d(b, c, 0), d(b, c, 1)],
        (Some(a), None) => [d(c, a, 0), d(c, a, 1)],
        (None, None) => [T::of(0.0); 2],
    }
}

/// The central difference (b - a) / 2 of the entries before (`a`) and after (`b`) a pixel.
#[inline(always)]
fn central<T: AreaFloat>(a: [f32; 2], b: [f32; 2]) -> [T; 2] {
    let half = T::of(0.5);
    [
        (T::of32(b[0]) - T::of32(a[0])) * half,
        (T::of32(b[1]) - T::of32(a[1])) * half,
    ]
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
    // Inside, with every neighbour usable (nearly every pixel): the central differences, as
    // `diff` computes them.
    if x > 0 && x + 1 < width && y > 0 && y + 1 < height {
        let (l, r, u, d) = (map[i - 1], map[i + 1], map[i - width], map[i + width]);
        if usable(l) && usable(r) && usable(u) && usable(d) {
            let ([a, b], [cc, e]) = (central::<T>(l, r), central::<T>(u, d));
            return Some([a, b, cc, e]);
        }
    }
    let left = (x > 0).then(|| map[i - 1]);
    let right = (x + 1 < width).then(|| map[i + 1]);
    let up = (y > 0).then(|| map[i - width]);
    let down = (y + 1 < height).then(|| map[i + width]);
    let [a, b] = diff::<T>(left, c, right);
    let [cc, d] = diff::<T>(up, c, down);
    Some([a, b, cc, d])
}

/// J J^T = [m00 m01; m01 m11] of a Jacobian [dcol/dx, drow/dx, dcol/dy, drow/dy] as
/// [m, dd, m01, h]: m = (m00 + m11) / 2, dd = (m00 - m11) / 2, h = sqrt(dd^2 + m01^2); its
/// eigenvalues are m + h and m - h.
#[inline(always)]
fn moments<T: AreaFloat>(j: [T; 4]) -> [T; 4] {
    let [jxc, jxr, jyc, jyr] = j;
    let m00 = jxc * jxc + jyc * jyc;
    let m11 = jxr * jxr + jyr * jyr;
    let m01 = jxc * jxr + jyc * jyr;
    let half = T::of(0.5);
    let m = (m00 + m11) * half;
    let dd = (m00 - m11) * half;
    [m, dd, m01, (dd * dd + m01 * m01).sqrt()]
}

/// The eigenvalues l1 >= l2 of J J^T.
#[inline(always)]
fn eigen<T: AreaFloat>(j: [T; 4]) -> (T, T) {
    let [m, _, _, h] = moments(j);
    (m + h, (m - h).max(T::of(0.0)))
}

/// The singular values (major, minor) of a Jacobian.
#[inline(always)]
pub(crate) fn axes<T: AreaFloat>(j: [T; 4]) -> [T; 2] {
    let (l1, l2) = eigen(j);
    [l1.sqrt(), l2.sqrt()]
}

/// The box filter of one output pixel where it minifies.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BoxFilter<T> {
    /// The blend from bilinear (0) to the box mean (1).
    pub(crate) t: T,
    /// The box's sides in the source: the footprint's major and minor axes (J J^T's
    /// eigenvectors), each sqrt(s^2 - 1) long for the footprint's axis s, shortened to the
    /// bound (module docs).
    pub(crate) side: [[T; 2]; 2],
    /// Samples along each side.
    pub(crate) n: [u32; 2],
}

impl<T: AreaFloat> BoxFilter<T> {
    /// The sample point (i, j) of the midpoint rule around `c` (module docs).
    #[inline(always)]
    pub(crate) fn point(&self, c: [T; 2], i: u32, j: u32) -> [T; 2] {
        let half = T::of(0.5);
        let u = (T::of(f64::from(i)) + half) / T::of(f64::from(self.n[0])) - half;
        let v = (T::of(f64::from(j)) + half) / T::of(f64::from(self.n[1])) - half;
        let [a, b] = self.side;
        [c[0] + u * a[0] + v * b[0], c[1] + u * a[1] + v * b[1]]
    }
}

/// The filter of a pixel with Jacobian `j`: `None` where the footprint's major axis is at
/// most 1 source pixel (bilinear exactly), else the box that the source's own pixels leave to
/// integrate, its sides shortened to `max_footprint` (module docs).
#[inline(always)]
pub(crate) fn box_filter<T: AreaFloat>(j: [T; 4], max_footprint: T) -> Option<BoxFilter<T>> {
    // Entries beyond 2^20 px per px (a jump, an infinity) are clamped first, so the squares
    // below stay finite in f32.
    let lim = T::of(JACOBIAN_LIMIT);
    let j = j.map(|v| v.max(-lim).min(lim));
    let [m, dd, m01, h] = moments(j);
    let (zero, one) = (T::of(0.0), T::of(1.0));
    let (l1, l2) = (m + h, (m - h).max(zero));
    let s1 = l1.sqrt();
    // Not greater (NaN included): bilinear.
    if s1.partial_cmp(&one) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let t = ((s1 - one) / T::of(BLEND)).min(one);
    // The major axis u (J J^T's eigenvector of l1, from whichever row of J J^T - l1 I is
    // better conditioned) and the minor one, u rotated by 90 degrees.
    let (ux, uy) = if h > zero {
        let (x, y) = if dd >= zero {
            (dd + h, m01)
        } else {
            (m01, h - dd)
        };
        let n = (x * x + y * y).sqrt();
        (x / n, y / n)
    } else {
        (one, zero)
    };
    // Axis (x, y) of the footprint, l its squared length: the box's side sqrt(l - 1), and one
    // sample per source pixel of the footprint's own length sqrt(l), both bounded.
    let side = |x: T, y: T, l: T| -> ([T; 2], u32) {
        let len = (l - one).max(zero).sqrt().min(max_footprint);
        let n = (l.sqrt().min(max_footprint) - T::of(1.0 / 1024.0))
            .ceil()
            .max(one)
            .to_i64() as u32;
        ([x * len, y * len], n)
    };
    let (a, na) = side(ux, uy, l1);
    let (b, nb) = side(-uy, ux, l2);
    Some(BoxFilter {
        t,
        side: [a, b],
        n: [na, nb],
    })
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

    /// The call-free ceiling is the standard one (up to the sign of a zero) on integers,
    /// halves, neighbours of 2^23 and 2^52, large and tiny values, infinities and NaN.
    #[test]
    fn ceil_is_the_standard_ceiling() {
        fn agree<T: AreaFloat + std::fmt::Display>(mut v: Vec<T>, ceil: fn(T) -> T) {
            v.extend((0..2000).map(|k| T::of((f64::from(k) - 1000.0) * 0.0371)));
            for x in v {
                let (got, want) = (AreaFloat::ceil(x), ceil(x));
                // (NaN is the only value unequal to itself.)
                let both_nan = got.partial_cmp(&got).is_none() && want.partial_cmp(&want).is_none();
                assert!(got == want || both_nan, "{x}: {got} vs {want}");
            }
        }
        agree::<f32>(
            vec![
                0.0,
                -0.0,
                0.5,
                -0.5,
                1.0,
                -1.0,
                1.0 + f32::EPSILON,
                2.5,
                -2.5,
                15.999,
                16.0,
                8388607.5,
                8388608.0,
                -8388607.5,
                1e30,
                -1e30,
                f32::MIN_POSITIVE,
                1e-40,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::NAN,
            ],
            f32::ceil,
        );
        agree::<f64>(
            vec![
                0.5,
                -0.5,
                4503599627370495.5,
                4503599627370496.0,
                -4503599627370495.5,
                1e300,
                f64::INFINITY,
                f64::NAN,
                3.0 - 1e-15,
            ],
            f64::ceil,
        );
    }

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
        assert!(box_filter(j, 16.0).is_none());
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
    fn the_box_is_bounded_whatever_the_jacobian() {
        for j in [
            [1e30f64, 0.0, 0.0, 1e30],
            [1e6, 3e5, -2e6, 7.0],
            [f64::MAX, 0.0, 0.0, 0.0],
        ] {
            let e = box_filter(j, DEFAULT_MAX_FOOTPRINT).unwrap();
            for k in 0..2 {
                let len = e.side[k][0].hypot(e.side[k][1]);
                assert!(len <= DEFAULT_MAX_FOOTPRINT * (1.0 + 1e-12), "{j:?}: {e:?}");
                assert!(e.n[k] <= 16, "{j:?}: {e:?}");
            }
            assert_eq!(e.t, 1.0);
        }
        // NaN: bilinear.
        assert!(box_filter([f64::NAN, 0.0, 0.0, 1.0], 16.0).is_none());
        // An integer downscale takes one sample per source pixel of the footprint, over a box
        // of sides sqrt(s^2 - 1) (the source's pixels average over one already).
        let e = box_filter([4.0f64, 0.0, 0.0, 2.0], 16.0).unwrap();
        assert_eq!(e.n, [4, 2]);
        assert_eq!(e.side, [[15f64.sqrt(), 0.0], [0.0, 3f64.sqrt()]]);
        let p = e.point([10.0, 20.0], 0, 0);
        assert!(
            (p[0] - (10.0 - 0.375 * 15f64.sqrt())).abs() < 1e-12,
            "{p:?}"
        );
        assert!((p[1] - (20.0 - 0.25 * 3f64.sqrt())).abs() < 1e-12, "{p:?}");
        let q = e.point([10.0, 20.0], 3, 1);
        assert!((q[0] + p[0] - 20.0).abs() < 1e-12 && (q[1] + p[1] - 40.0).abs() < 1e-12);
        // A rotated, anisotropic footprint (30 degrees, axes 3 and 0.5): the box lies along
        // the major axis, sqrt(8) long, and is a line (no extent across: 0.5 < 1).
        let (sn, cs) = 30f64.to_radians().sin_cos();
        let e = box_filter([3.0 * cs, 3.0 * sn, -0.5 * sn, 0.5 * cs], 16.0).unwrap();
        assert_eq!(e.n, [3, 1]);
        let [a, b] = e.side;
        assert!((a[0].hypot(a[1]) - 8f64.sqrt()).abs() < 1e-12, "{a:?}");
        assert!(
            (a[0] * sn - a[1] * cs).abs() < 1e-12,
            "{a:?} not along the major axis"
        );
        assert_eq!(b[0].hypot(b[1]), 0.0);
        // Isotropic: any axes, the same box.
        let e = box_filter([3.0f64, 0.0, 0.0, 3.0], 16.0).unwrap();
        assert_eq!(e.side, [[8f64.sqrt(), 0.0], [0.0, 8f64.sqrt()]]);
        let j = [2.7, 0.3, -1.1, 4.2];
        let (a, b) = (
            box_filter(j, 16.0).unwrap(),
            box_filter(j.map(|v| v as f32), 16.0).unwrap(),
        );
        assert_eq!(a.n, b.n);
        assert!((a.t - f64::from(b.t)).abs() < 1e-6);
        // Just past s1 = 1: a small blend.
        let e = box_filter([1.01f64, 0.0, 0.0, 0.5], 16.0).unwrap();
        assert!((e.t - 0.08).abs() < 1e-9, "{}", e.t);
        assert_eq!(e.n, [2, 1]);
    }
}
