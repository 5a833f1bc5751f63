//! The sampling contract's shared arithmetic, used by the f64 reference, the native path and
//! the GPU drivers alike: the coordinate clamp, the bicubic weights, border index mapping and
//! footprints (the WGSL twin is `shaders/common/sample.wgsl`).
//!
//! The contract (identical on every engine):
//! - pixel centres lie at integer coordinates (OpenCV `remap`); values are in the format's
//!   units (0..255, 0..65535, raw f32);
//! - a point with a NaN coordinate, or a coordinate equal to [`NO_SOURCE`], has no source
//!   ([`is_no_source`]): it reads the fill value (borders Constant, Replicate, Reflect) or
//!   leaves the destination pixel unchanged (Transparent);
//! - other coordinates are clamped to +-[`COORD_LIMIT`], then Nearest takes the pixel at
//!   floor(c + 0.5), Bilinear the pixels at floor and floor + 1, Bicubic OpenCV's a = -0.75
//!   kernel over floor - 1 ..= floor + 2 ([`footprint`], [`cubic_weights`]);
//! - a neighbour outside the image reads, per [`Border`] ([`border_index`]): Constant the fill
//!   value, Replicate the clamped index, Reflect the mirrored index ([`reflect_index`]).

use std::ops::{Add, Mul, Sub};

use crate::image::{Border, Interp, NO_SOURCE};

/// Coordinates are clamped to +-2^24 before sampling: beyond every image side, exactly
/// representable in f32, and far from i32 overflow in index arithmetic (GPU and CPU alike).
pub(crate) const COORD_LIMIT: f64 = 16_777_216.0;

/// OpenCV's bicubic parameter (`INTER_CUBIC`).
pub(crate) const CUBIC_A: f64 = -0.75;

/// The bicubic convolution kernel w(t) with a = [`CUBIC_A`].
#[cfg(test)]
pub(crate) fn cubic_kernel(t: f64) -> f64 {
    let a = CUBIC_A;
    let t = t.abs();
    if t <= 1.0 {
        ((a + 2.0) * t - (a + 3.0)) * t * t + 1.0
    } else if t < 2.0 {
        ((a * t - 5.0 * a) * t + 8.0 * a) * t - 4.0 * a
    } else {
        0.0
    }
}

/// A float the sampling arithmetic runs in: f64 for the reference, f32 for the native path.
pub(crate) trait Float:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + From<f32>
{
}

impl Float for f32 {}
impl Float for f64 {}

/// Bicubic weights of the neighbours at floor - 1, floor, floor + 1, floor + 2 for the fraction
/// `t` in [0, 1): w(1 + t), w(t), w(1 - t), w(2 - t) of the a = [`CUBIC_A`] kernel (the same
/// operations in f64 and f32, so each is bit for bit its own precision's kernel).
#[inline(always)]
pub(crate) fn cubic_weights<T: Float>(t: T) -> [T; 4] {
    let a = T::from(CUBIC_A as f32);
    let one = T::from(1.0);
    let (two, three, four, five, eight) = (
        T::from(2.0),
        T::from(3.0),
        T::from(4.0),
        T::from(5.0),
        T::from(8.0),
    );
    // |s| <= 1 and 1 <= |s| <= 2 (both give 0 at the ends, so the split point is free).
    let near = |s: T| ((a + two) * s - (a + three)) * s * s + one;
    let far = |s: T| ((a * s - five * a) * s + eight * a) * s - four * a;
    [far(one + t), near(t), near(one - t), far(two - t)]
}

/// OpenCV BORDER_REFLECT (`cba|abcd|dcb`) of index `i` into 0..n, repeated for any distance.
pub(crate) fn reflect_index(i: i64, n: i64) -> i64 {
    if n <= 1 {
        return 0;
    }
    let m = i.rem_euclid(2 * n);
    if m >= n {
        2 * n - 1 - m
    } else {
        m
    }
}

/// Index `i` mapped into 0..n by `border`, or `None` where it reads the fill value (Constant
/// outside). Transparent maps like Replicate (its outside points never get here).
pub(crate) fn border_index(i: i64, n: i64, border: Border) -> Option<i64> {
    match border {
        Border::Constant => (0..n).contains(&i).then_some(i),
        Border::Replicate | Border::Transparent => Some(i.clamp(0, n - 1)),
        Border::Reflect => Some(reflect_index(i, n)),
    }
}

/// Whether a coordinate pair has no source (NaN or [`NO_SOURCE`] in either coordinate).
pub(crate) fn is_no_source(col: f64, row: f64) -> bool {
    col.is_nan() || row.is_nan() || col == f64::from(NO_SOURCE) || row == f64::from(NO_SOURCE)
}

/// The range of raw (pre-border) neighbour indices along one axis that `interp` reads for
/// coordinate `c` (already clamped to [`COORD_LIMIT`]).
pub(crate) fn footprint(c: f64, interp: Interp) -> (i64, i64) {
    let n = c.floor();
    let i = n as i64;
    match interp {
        Interp::Nearest => {
            let k = i + i64::from(c - n >= 0.5);
            (k, k)
        }
        // Area's point sample (no footprint known) is bilinear's.
        Interp::Bilinear | Interp::Area => (i, i + 1),
        Interp::Bicubic => (i - 1, i + 2),
    }
}

/// The smallest range of image indices (0..n) that raw indices `lo..=hi` read under `border`,
/// `None` when they read only the fill value.
#[cfg(any(feature = "gpu", test))]
pub(crate) fn border_range(lo: i64, hi: i64, n: i64, border: Border) -> Option<(i64, i64)> {
    match border {
        Border::Constant => {
            let (a, b) = (lo.max(0), hi.min(n - 1));
            (a <= b).then_some((a, b))
        }
        Border::Replicate | Border::Transparent => Some((lo.clamp(0, n - 1), hi.clamp(0, n - 1))),
        Border::Reflect => {
            if hi - lo + 1 >= 2 * n {
                return Some((0, n - 1));
            }
            let (mut a, mut b) = (i64::MAX, i64::MIN);
            for i in lo..=hi {
                let m = reflect_index(i, n);
                a = a.min(m);
                b = b.max(m);
            }
            Some((a, b))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_weights_sum_to_one_and_interpolate() {
        for k in 0..=1000 {
            let f = f64::from(k) / 1000.0 * 0.999_999;
            let w = cubic_weights(f);
            let k = [
                cubic_kernel(1.0 + f),
                cubic_kernel(f),
                cubic_kernel(1.0 - f),
                cubic_kernel(2.0 - f),
            ];
            assert_eq!(w, k, "f {f}");
            // f32: the far weights cancel terms of size ~3, so a few f32 ulps of 3 (measured
            // 1.1e-6 at most).
            let w32 = cubic_weights(f as f32);
            for (a, b) in w32.iter().zip(w) {
                assert!((f64::from(*a) - b).abs() < 4e-6, "f {f}: {w32:?} vs {w:?}");
            }
            let sum: f64 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "f {f}: weights {w:?} sum {sum}");
        }
        assert_eq!(cubic_weights(0.0f64), [0.0, 1.0, 0.0, 0.0]);
        assert_eq!(cubic_weights(0.0f32), [0.0, 1.0, 0.0, 0.0]);
        // OpenCV's coefficients at x = 0.5: A (x+1)^3 - 5A (x+1)^2 + 8A (x+1) - 4A, ...
        let w = cubic_weights(0.5f64);
        let expect = [-0.09375, 0.59375, 0.59375, -0.09375];
        for (a, b) in w.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15, "{w:?}");
        }
    }

    #[test]
    fn reflect_matches_opencv_border_reflect() {
        // cba|abcd|dcb for n = 4, and repeated reflection: ...dcba|abcd|dcba|abcd...
        let got: Vec<i64> = (-9..=12).map(|i| reflect_index(i, 4)).collect();
        let want = vec![
            0, 0, 1, 2, 3, 3, 2, 1, 0, /* | */ 0, 1, 2, 3, /* | */ 3, 2, 1, 0, 0, 1, 2,
            3, 3,
        ];
        assert_eq!(got, want);
        assert_eq!(reflect_index(-3, 1), 0);
        assert_eq!(reflect_index(7, 1), 0);
        // n = 5 from -3 to W+2: "cba|abcde|edc".
        let got: Vec<i64> = (-3..=7).map(|i| reflect_index(i, 5)).collect();
        assert_eq!(got, vec![2, 1, 0, 0, 1, 2, 3, 4, 4, 3, 2]);
    }

    #[test]
    fn each_border_from_minus_three_to_w_plus_two() {
        let n = 5;
        let idx = -3..=n + 2;
        let constant: Vec<_> = idx
            .clone()
            .map(|i| border_index(i, n, Border::Constant))
            .collect();
        let none = None;
        assert_eq!(
            constant,
            vec![
                none,
                none,
                none,
                Some(0),
                Some(1),
                Some(2),
                Some(3),
                Some(4),
                none,
                none,
                none
            ]
        );
        for b in [Border::Replicate, Border::Transparent] {
            let got: Vec<_> = idx
                .clone()
                .map(|i| border_index(i, n, b).unwrap())
                .collect();
            assert_eq!(got, vec![0, 0, 0, 0, 1, 2, 3, 4, 4, 4, 4], "{b:?}");
        }
        let got: Vec<_> = idx
            .clone()
            .map(|i| border_index(i, n, Border::Reflect).unwrap())
            .collect();
        assert_eq!(got, vec![2, 1, 0, 0, 1, 2, 3, 4, 4, 3, 2]);
    }

    #[test]
    fn border_ranges_cover_every_mapped_index() {
        for border in [
            Border::Constant,
            Border::Replicate,
            Border::Reflect,
            Border::Transparent,
        ] {
            for n in [1, 2, 5] {
                for lo in -12..12 {
                    for hi in lo..lo + 12 {
                        let mapped: Vec<i64> = (lo..=hi)
                            .filter_map(|i| border_index(i, n, border))
                            .collect();
                        let r = border_range(lo, hi, n, border);
                        match r {
                            None => assert!(mapped.is_empty()),
                            Some((a, b)) => {
                                assert_eq!(a, *mapped.iter().min().unwrap());
                                assert_eq!(b, *mapped.iter().max().unwrap());
                            }
                        }
                    }
                }
            }
        }
    }
}
