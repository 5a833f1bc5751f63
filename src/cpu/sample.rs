//! f64 twin of `shaders/common/sample.wgsl`: border index mapping, nearest / bilinear / bicubic
//! sampling of an [`ImageBuf`] at a (col, row) point. Shared by every sampling kernel's twin.
//!
//! The contract (identical on the GPU):
//! - pixel centres lie at integer coordinates (OpenCV `remap`); values are in the format's
//!   units (0..255, 0..65535, raw f32);
//! - a point with a NaN coordinate, or a coordinate equal to [`NO_SOURCE`], has no source: it
//!   reads the fill value (borders Constant, Replicate, Reflect) or leaves the destination pixel
//!   unchanged (Transparent); no source pixel is read for it;
//! - other coordinates are clamped to +-[`COORD_LIMIT`] (infinities become far outside), then
//!   Nearest takes the pixel at floor(c + 0.5), Bilinear the pixels at floor and floor + 1,
//!   Bicubic OpenCV's a = -0.75 kernel over floor - 1 ..= floor + 2;
//! - a neighbour outside the image reads, per [`Border`]: Constant the fill value (exactly the
//!   fill where the whole footprint is outside), Replicate the
//!   clamped index, Reflect the mirrored index (OpenCV BORDER_REFLECT, repeated for far
//!   indices); Transparent leaves the destination pixel unchanged when the point lies outside
//!   the pixel-centre rectangle [0, W-1] x [0, H-1] and reads neighbours as Replicate inside it.

use crate::error::{Error, Result};
use crate::image::{Border, ImageBuf, Interp, SampleOptions, NO_SOURCE};

/// Coordinates are clamped to +-2^24 before sampling: beyond every image side, exactly
/// representable in f32, and far from i32 overflow in index arithmetic (GPU and CPU alike).
pub const COORD_LIMIT: f64 = 16_777_216.0;

/// OpenCV's bicubic parameter (`INTER_CUBIC`).
pub const CUBIC_A: f64 = -0.75;

/// The bicubic convolution kernel w(t) with a = [`CUBIC_A`].
pub fn cubic_kernel(t: f64) -> f64 {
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

/// Bicubic weights of the neighbours at floor - 1, floor, floor + 1, floor + 2 for the fraction
/// `f` in [0, 1).
pub fn cubic_weights(f: f64) -> [f64; 4] {
    [
        cubic_kernel(1.0 + f),
        cubic_kernel(f),
        cubic_kernel(1.0 - f),
        cubic_kernel(2.0 - f),
    ]
}

/// OpenCV BORDER_REFLECT (`cba|abcd|dcb`) of index `i` into 0..n, repeated for any distance.
pub fn reflect_index(i: i64, n: i64) -> i64 {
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
pub fn border_index(i: i64, n: i64, border: Border) -> Option<i64> {
    match border {
        Border::Constant => (0..n).contains(&i).then_some(i),
        Border::Replicate | Border::Transparent => Some(i.clamp(0, n - 1)),
        Border::Reflect => Some(reflect_index(i, n)),
    }
}

/// Whether a coordinate pair has no source (NaN or [`NO_SOURCE`] in either coordinate).
pub fn is_no_source(col: f64, row: f64) -> bool {
    col.is_nan() || row.is_nan() || col == f64::from(NO_SOURCE) || row == f64::from(NO_SOURCE)
}

/// The range of raw (pre-border) neighbour indices along one axis that `interp` reads for
/// coordinate `c` (already clamped to [`COORD_LIMIT`]).
pub fn footprint(c: f64, interp: Interp) -> (i64, i64) {
    let n = c.floor();
    let i = n as i64;
    match interp {
        Interp::Nearest => {
            let k = i + i64::from(c - n >= 0.5);
            (k, k)
        }
        Interp::Bilinear => (i, i + 1),
        Interp::Bicubic => (i - 1, i + 2),
    }
}

/// The smallest range of image indices (0..n) that raw indices `lo..=hi` read under `border`,
/// `None` when they read only the fill value.
pub fn border_range(lo: i64, hi: i64, n: i64, border: Border) -> Option<(i64, i64)> {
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

/// Checks that an image's data length matches its size and format.
pub fn check_image(what: &'static str, img: &ImageBuf) -> Result<()> {
    crate::image::check_size(what, img.width, img.height)?;
    let want = img.stride() * img.height as usize;
    if img.data.len() != want {
        return Err(Error::param(
            what,
            format!(
                "{} bytes for a {}x{} {:?} image (expected {want})",
                img.data.len(),
                img.width,
                img.height,
                img.format
            ),
        ));
    }
    Ok(())
}

/// Samples one (checked) image with fixed options.
#[derive(Debug, Clone, Copy)]
pub struct Sampler<'a> {
    src: &'a ImageBuf,
    opts: SampleOptions,
    channels: usize,
}

impl<'a> Sampler<'a> {
    /// A sampler of `src` (its data length must match its size, see [`check_image`]).
    pub fn new(src: &'a ImageBuf, opts: &SampleOptions) -> Self {
        Sampler {
            src,
            opts: *opts,
            channels: src.format.channels() as usize,
        }
    }

    /// Adds `w` times the pixel at raw index (`ix`, `iy`) (border-mapped) to `acc`.
    fn add(&self, acc: &mut [f64; 4], ix: i64, iy: i64, w: f64) {
        let (width, height) = (i64::from(self.src.width), i64::from(self.src.height));
        let border = self.opts.border;
        match (
            border_index(ix, width, border),
            border_index(iy, height, border),
        ) {
            (Some(x), Some(y)) => {
                for (c, a) in acc.iter_mut().enumerate().take(self.channels) {
                    *a += w * self.src.get(x as u32, y as u32, c as u32);
                }
            }
            _ => {
                for (a, f) in acc.iter_mut().zip(&self.opts.fill).take(self.channels) {
                    *a += w * f;
                }
            }
        }
    }

    /// The value at (`col`, `row`) in `out` (channels beyond the format's are left alone), or
    /// `false` where the destination pixel is to stay unchanged (Transparent border).
    pub fn sample(&self, col: f64, row: f64, out: &mut [f64; 4]) -> bool {
        let transparent = self.opts.border == Border::Transparent;
        if is_no_source(col, row) {
            *out = self.opts.fill;
            return !transparent;
        }
        let col = col.clamp(-COORD_LIMIT, COORD_LIMIT);
        let row = row.clamp(-COORD_LIMIT, COORD_LIMIT);
        let inside = (0.0..=f64::from(self.src.width - 1)).contains(&col)
            && (0.0..=f64::from(self.src.height - 1)).contains(&row);
        if transparent && !inside {
            return false;
        }
        if self.opts.border == Border::Constant {
            // A footprint wholly outside reads exactly the fill (not fill * sum of weights).
            let (x0, x1) = footprint(col, self.opts.interp);
            let (y0, y1) = footprint(row, self.opts.interp);
            if x1 < 0
                || y1 < 0
                || x0 >= i64::from(self.src.width)
                || y0 >= i64::from(self.src.height)
            {
                *out = self.opts.fill;
                return true;
            }
        }
        *out = [0.0; 4];
        let (fx, fy) = (col.floor(), row.floor());
        let (ix, iy) = (fx as i64, fy as i64);
        let (tx, ty) = (col - fx, row - fy);
        match self.opts.interp {
            Interp::Nearest => {
                let (x, _) = footprint(col, Interp::Nearest);
                let (y, _) = footprint(row, Interp::Nearest);
                self.add(out, x, y, 1.0);
            }
            Interp::Bilinear => {
                let wx = [1.0 - tx, tx];
                let wy = [1.0 - ty, ty];
                for (j, wy) in wy.iter().enumerate() {
                    for (i, wx) in wx.iter().enumerate() {
                        self.add(out, ix + i as i64, iy + j as i64, wx * wy);
                    }
                }
            }
            Interp::Bicubic => {
                let wx = cubic_weights(tx);
                let wy = cubic_weights(ty);
                for (j, wy) in wy.iter().enumerate() {
                    for (i, wx) in wx.iter().enumerate() {
                        self.add(out, ix - 1 + i as i64, iy - 1 + j as i64, wx * wy);
                    }
                }
            }
        }
        true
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
            let sum: f64 = w.iter().sum();
            assert!((sum - 1.0).abs() < 1e-14, "f {f}: weights {w:?} sum {sum}");
        }
        assert_eq!(cubic_weights(0.0), [0.0, 1.0, 0.0, 0.0]);
        // OpenCV's coefficients at x = 0.5: A (x+1)^3 - 5A (x+1)^2 + 8A (x+1) - 4A, ...
        let w = cubic_weights(0.5);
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
