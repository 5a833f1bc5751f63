//! The f32 sampler: the contract of [`crate::sampling`] (no-source points, coordinate
//! clamp, footprints, borders, exact fill outside) with a fast path for footprints wholly
//! inside the image, which needs no border mapping. Monomorphised per sample type, channel
//! count and interpolation, so the per-channel loops unroll and vectorise.

use crate::footprint::BoxFilter;
use crate::image::{Border, Interp, SampleOptions, NO_SOURCE};
use crate::sampling::{cubic_weights, reflect_index, COORD_LIMIT};

use super::texel::Texel;

/// [`Interp::Nearest`] as a const generic parameter.
pub(crate) const NEAREST: u8 = 0;
/// [`Interp::Bilinear`] as a const generic parameter.
pub(crate) const BILINEAR: u8 = 1;
/// [`Interp::Bicubic`] as a const generic parameter.
pub(crate) const BICUBIC: u8 = 2;

/// The const generic code of `interp`.
pub(crate) fn interp_code(interp: Interp) -> u8 {
    match interp {
        Interp::Nearest => NEAREST,
        Interp::Bilinear => BILINEAR,
        Interp::Bicubic => BICUBIC,
        // Area's point sample is bilinear's (the footprint path is `super::area`).
        Interp::Area => BILINEAR,
    }
}

/// Fraction bits of the fixed-point bilinear weights of 8-bit images.
pub(crate) const FRAC_BITS: u32 = 11;

/// OpenCV's bicubic parameter in f32.
pub(crate) const CUBIC_A_F32: f32 = crate::sampling::CUBIC_A as f32;
/// floor(c) of |c| <= 2^24 as an integer, without a libm call on baseline x86-64.
#[inline(always)]
fn floor(c: f32) -> i32 {
    let t = c as i32;
    t - i32::from(c < t as f32)
}

/// Fraction bits of the 2-D bilinear weights of 8-bit images: each weight wx * wy (in units
/// of 2^-2·FRAC_BITS) rounded to a multiple of 2^-14, so that a weight fits a 16-bit lane
/// (at most 2^14) and a pixel's four products sum in 32 bits (255 * 4 * 2^14 < 2^31).
pub(crate) const WEIGHT_BITS: u32 = 14;

/// The 2-D bilinear weight of the horizontal and vertical weights `wx`, `wy` (each in units of
/// 2^-FRAC_BITS, at most 2^FRAC_BITS), in units of 2^-[`WEIGHT_BITS`], rounded half up.
#[inline(always)]
pub(crate) const fn weight_q14(wx: u32, wy: u32) -> u32 {
    const SHIFT: u32 = 2 * FRAC_BITS - WEIGHT_BITS;
    (wx * wy + (1 << (SHIFT - 1))) >> SHIFT
}

/// OpenCV BORDER_REFLECT of `i` into 0..n, repeated for any distance.
#[inline]
fn reflect(i: i32, n: i32) -> i32 {
    reflect_index(i64::from(i), i64::from(n)) as i32
}

/// A checked source image and sampling options, in the sampler's units.
#[derive(Clone, Copy)]
pub(crate) struct Source<'a> {
    data: &'a [u8],
    w: i32,
    h: i32,
    stride: usize,
    border: Border,
    fill: [f32; 4],
}

impl<'a> Source<'a> {
    /// `data` must hold `width * height` pixels of `channels` samples of `bytes` bytes.
    pub(crate) fn new(
        data: &'a [u8],
        width: u32,
        height: u32,
        pixel_bytes: usize,
        opts: &SampleOptions,
    ) -> Self {
        Source {
            data,
            w: width as i32,
            h: height as i32,
            stride: width as usize * pixel_bytes,
            border: opts.border,
            fill: opts.fill.map(|v| v as f32),
        }
    }

    /// Width and height in pixels.
    #[inline(always)]
    pub(crate) fn size(&self) -> (i32, i32) {
        (self.w, self.h)
    }

    /// Bytes per source row.
    #[inline(always)]
    pub(crate) fn stride(&self) -> usize {
        self.stride
    }

    /// The source bytes, row-major.
    #[inline(always)]
    pub(crate) fn data(&self) -> &[u8] {
        self.data
    }

    /// The fill value's first `C` channels.
    #[inline(always)]
    fn fill<const C: usize>(&self) -> [f32; C] {
        std::array::from_fn(|c| self.fill[c])
    }

    /// The byte offset of the nearest texel (round half up, as [`Source::sample`]) of (`col`,
    /// `row`), `px` bytes per texel, where the point lies in [0, w - 1] x [0, h - 1]: there
    /// every border (Transparent included) samples that texel, so nearest sampling is a copy
    /// of its bytes. `None` elsewhere, NaN and [`NO_SOURCE`] included.
    #[inline(always)]
    pub(crate) fn nearest_offset(&self, col: f32, row: f32, px: usize) -> Option<usize> {
        let (x, y) = self.nearest_texel(col, row)?;
        Some(y as usize * self.stride + x as usize * px)
    }

    /// [`Self::nearest_offset`]'s texel as (x, y), where the point lies inside.
    #[inline(always)]
    pub(crate) fn nearest_texel(&self, col: f32, row: f32) -> Option<(u32, u32)> {
        let (wm, hm) = ((self.w - 1) as f32, (self.h - 1) as f32);
        if !(col >= 0.0 && row >= 0.0 && col <= wm && row <= hm) {
            return None;
        }
        // (Truncation is the floor of these non-negative values; the fraction is exact.)
        let (ix, iy) = (col as u32, row as u32);
        let x = ix + u32::from(col - ix as f32 >= 0.5);
        let y = iy + u32::from(row - iy as f32 >= 0.5);
        Some((x, y))
    }

    /// The pixel at in-image index (x, y).
    #[inline(always)]
    fn pixel<T: Texel, const C: usize>(&self, x: i32, y: i32) -> [f32; C] {
        let i = y as usize * self.stride + x as usize * C * T::BYTES;
        // One bounds check per pixel, none per channel.
        let p = &self.data[i..i + C * T::BYTES];
        std::array::from_fn(|c| T::load(p, c * T::BYTES))
    }

    /// Raw index `i` mapped into 0..n by the border, `None` where it reads the fill.
    #[inline]
    fn map(&self, i: i32, n: i32) -> Option<i32> {
        match self.border {
            Border::Constant => (0..n).contains(&i).then_some(i),
            Border::Replicate | Border::Transparent => Some(i.clamp(0, n - 1)),
            Border::Reflect => Some(reflect(i, n)),
        }
    }

    /// The weighted sum over a `K` x `K` footprint from raw index (x0, y0), through the border.
    #[inline(never)]
    fn footprint_slow<T: Texel, const C: usize, const K: usize>(
        &self,
        x0: i32,
        y0: i32,
        wx: [f32; K],
        wy: [f32; K],
    ) -> [f32; C] {
        let (x1, y1) = (x0 + K as i32 - 1, y0 + K as i32 - 1);
        if self.border == Border::Constant && (x1 < 0 || y1 < 0 || x0 >= self.w || y0 >= self.h) {
            // A footprint wholly outside reads exactly the fill (not fill * sum of weights).
            return self.fill();
        }
        let mut acc = [0.0f32; C];
        for (j, wy) in wy.iter().enumerate() {
            let y = self.map(y0 + j as i32, self.h);
            for (i, wx) in wx.iter().enumerate() {
                let w = wx * wy;
                let p = match (self.map(x0 + i as i32, self.w), y) {
                    (Some(x), Some(y)) => self.pixel::<T, C>(x, y),
                    _ => self.fill(),
                };
                for c in 0..C {
                    acc[c] += w * p[c];
                }
            }
        }
        acc
    }

    /// Bilinear of an 8-bit image (1, 3 or 4 channels) at (`col`, `row`), or `None` unless its
    /// footprint lies inside the image with a margin of 2^-11 px (false for NaN and
    /// [`NO_SOURCE`]; there every border reads the same pixels). In fixed point: the point is
    /// rounded to a multiple of 2^-[`FRAC_BITS`] px, so it moves by at most 2^-12 px per axis
    /// (|error| <= 255 * 2 * 2^-12 = 0.125 level), the four weights are rounded to multiples of
    /// 2^-[`WEIGHT_BITS`] ([`weight_q14`]: |error| <= 255 * 4 * 2^-15 = 0.031 level), and the sum
    /// is exact and rounded half up: within 0.16 + 0.5 level of the exact value, so within the
    /// 1-level bound. The four-pixel SSE2 path (`simd4.rs`) is this arithmetic in vector lanes.
    #[inline(always)]
    pub(crate) fn bilinear_u8<const C: usize>(&self, col: f32, row: f32) -> Option<[u8; C]> {
        let one = 1i32 << FRAC_BITS;
        let scale = one as f32;
        let margin = 1.0 / scale;
        if !(col >= 0.0
            && row >= 0.0
            && col < (self.w - 1) as f32 - margin
            && row < (self.h - 1) as f32 - margin)
        {
            return None;
        }
        // SAFETY: checked above: both lie in [0, MAX_SIDE * 2^11] = [0, 2^27], not NaN.
        let (cx, cy) = unsafe {
            (
                (col * scale + 0.5).to_int_unchecked::<i32>(),
                (row * scale + 0.5).to_int_unchecked::<i32>(),
            )
        };
        let (ix, iy) = ((cx >> FRAC_BITS) as usize, (cy >> FRAC_BITS) as usize);
        let (wx1, wy1) = ((cx & (one - 1)) as u32, (cy & (one - 1)) as u32);
        let (wx0, wy0) = (one as u32 - wx1, one as u32 - wy1);
        let w = [
            weight_q14(wx0, wy0),
            weight_q14(wx1, wy0),
            weight_q14(wx0, wy1),
            weight_q14(wx1, wy1),
        ];
        let i = iy * self.stride + ix * C;
        let top = &self.data[i..i + 2 * C];
        let bottom = &self.data[i + self.stride..i + self.stride + 2 * C];
        let half = 1u32 << (WEIGHT_BITS - 1);
        Some(std::array::from_fn(|c| {
            let acc = u32::from(top[c]) * w[0]
                + u32::from(top[C + c]) * w[1]
                + u32::from(bottom[c]) * w[2]
                + u32::from(bottom[C + c]) * w[3];
            ((acc + half) >> WEIGHT_BITS).min(255) as u8
        }))
    }

    /// Bicubic of a gray 8-bit image at (`col`, `row`), or `None` unless its 4 x 4 footprint
    /// lies inside the image (false for NaN and [`NO_SOURCE`]): the f32 sums of
    /// [`Self::sample`] with the four taps of a row in SSE2 lanes, rounded half up and
    /// saturated to a byte. (For RGBA the lanes of [`Self::sample`]'s channel loop are as
    /// fast.)
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    #[inline(always)]
    pub(crate) fn bicubic_gray8(&self, col: f32, row: f32) -> Option<u8> {
        use std::arch::x86_64::*;
        if !(col >= 1.0 && row >= 1.0 && col < (self.w - 2) as f32 && row < (self.h - 2) as f32) {
            return None;
        }
        let (ix, iy) = (col as usize, row as usize);
        let (wx, wy) = (
            cubic_weights(col - ix as f32),
            cubic_weights(row - iy as f32),
        );
        let rows: [&[u8]; 4] = std::array::from_fn(|j| {
            let start = (iy - 1 + j) * self.stride + ix - 1;
            &self.data[start..start + 4]
        });
        let word = |p: &[u8]| i32::from_le_bytes([p[0], p[1], p[2], p[3]]);
        // SAFETY: register-only SSE2 intrinsics (no memory access); SSE2 is enabled at compile
        // time (checked by the cfg), x86-64's baseline.
        unsafe {
            let zero = _mm_setzero_si128();
            let widen = |v: i32| {
                let b = _mm_unpacklo_epi8(_mm_cvtsi32_si128(v), zero);
                _mm_cvtepi32_ps(_mm_unpacklo_epi16(b, zero))
            };
            let mut acc = _mm_setzero_ps();
            let w = _mm_set_ps(wx[3], wx[2], wx[1], wx[0]);
            for (line, wy) in rows.iter().zip(wy) {
                let v = _mm_mul_ps(widen(word(line)), w);
                acc = _mm_add_ps(acc, _mm_mul_ps(v, _mm_set1_ps(wy)));
            }
            // Horizontal sum of the four taps.
            let hi = _mm_movehl_ps(acc, acc);
            let s2 = _mm_add_ps(acc, hi);
            let s1 = _mm_add_ss(s2, _mm_shuffle_ps::<0b01>(s2, s2));
            Some((_mm_cvtss_f32(s1) + 0.5) as u8)
        }
    }

    /// The source the box mean of [`crate::footprint`] samples by bicubic: this one, a
    /// Transparent border reading the nearest edge pixel instead (so every sample has a value).
    pub(crate) fn box_source(&self) -> Source<'a> {
        Source {
            border: match self.border {
                Border::Transparent => Border::Replicate,
                b => b,
            },
            ..*self
        }
    }

    /// Appends the sample points of `f`'s box mean around (`col`, `row`) (finite coordinates,
    /// clamped here) to `points`, row by row of the midpoint rule.
    #[inline(always)]
    pub(crate) fn box_points(col: f32, row: f32, f: &BoxFilter<f32>, points: &mut Vec<[f32; 2]>) {
        let lim = COORD_LIMIT as f32;
        let c = [col.clamp(-lim, lim), row.clamp(-lim, lim)];
        // [`BoxFilter::point`]'s arithmetic, in its order, on f32 indices.
        let [a, b] = f.side;
        let (n0, n1) = (f.n[0], f.n[1]);
        let (d0, d1) = (n0 as f32, n1 as f32);
        points.reserve(n0 as usize * n1 as usize);
        for j in 0..n1 {
            let v = (j as f32 + 0.5) / d1 - 0.5;
            for i in 0..n0 {
                let u = (i as f32 + 0.5) / d0 - 0.5;
                points.push([c[0] + u * a[0] + v * b[0], c[1] + u * a[1] + v * b[1]]);
            }
        }
    }

    /// Whether [`Source::sample`] at (`col`, `row`) gives `None` (the destination pixel
    /// stays): a Transparent border and a point outside the image, NaN and
    /// [`NO_SOURCE`] included.
    #[inline(always)]
    pub(crate) fn stays(&self, col: f32, row: f32) -> bool {
        self.border == Border::Transparent
            && !(col >= 0.0
                && row >= 0.0
                && col <= (self.w - 1) as f32
                && row <= (self.h - 1) as f32)
    }

    /// The value at (`col`, `row`), or `None` where the destination pixel stays (Transparent).
    #[inline(always)]
    pub(crate) fn sample<T: Texel, const C: usize, const I: u8>(
        &self,
        col: f32,
        row: f32,
    ) -> Option<[f32; C]> {
        let transparent = self.border == Border::Transparent;
        if col.is_nan() || row.is_nan() || col == NO_SOURCE || row == NO_SOURCE {
            return (!transparent).then(|| self.fill());
        }
        let lim = COORD_LIMIT as f32;
        let col = col.clamp(-lim, lim);
        let row = row.clamp(-lim, lim);
        if self.stays(col, row) {
            return None;
        }
        let (ix, iy) = (floor(col), floor(row));
        let (tx, ty) = (col - ix as f32, row - iy as f32);
        Some(match I {
            NEAREST => {
                let x = ix + i32::from(tx >= 0.5);
                let y = iy + i32::from(ty >= 0.5);
                if x >= 0 && y >= 0 && x < self.w && y < self.h {
                    self.pixel::<T, C>(x, y)
                } else {
                    self.footprint_slow::<T, C, 1>(x, y, [1.0], [1.0])
                }
            }
            BILINEAR => {
                if ix >= 0 && iy >= 0 && ix + 1 < self.w && iy + 1 < self.h {
                    let p00 = self.pixel::<T, C>(ix, iy);
                    let p01 = self.pixel::<T, C>(ix + 1, iy);
                    let p10 = self.pixel::<T, C>(ix, iy + 1);
                    let p11 = self.pixel::<T, C>(ix + 1, iy + 1);
                    let mut out = [0.0f32; C];
                    for c in 0..C {
                        let a = p00[c] + (p01[c] - p00[c]) * tx;
                        let b = p10[c] + (p11[c] - p10[c]) * tx;
                        out[c] = a + (b - a) * ty;
                    }
                    out
                } else {
                    self.footprint_slow::<T, C, 2>(ix, iy, [1.0 - tx, tx], [1.0 - ty, ty])
                }
            }
            _ => {
                let (wx, wy) = (cubic_weights(tx), cubic_weights(ty));
                if ix >= 1 && iy >= 1 && ix + 2 < self.w && iy + 2 < self.h {
                    let mut out = [0.0f32; C];
                    let px = C * T::BYTES;
                    let x0 = (ix - 1) as usize * px;
                    for (j, wy) in wy.iter().enumerate() {
                        // One bounds check per footprint row, none per tap.
                        let start = (iy - 1 + j as i32) as usize * self.stride + x0;
                        let line = &self.data[start..start + 4 * px];
                        let mut rowacc = [0.0f32; C];
                        for (i, wx) in wx.iter().enumerate() {
                            for (c, a) in rowacc.iter_mut().enumerate() {
                                *a += wx * T::load(line, i * px + c * T::BYTES);
                            }
                        }
                        for c in 0..C {
                            out[c] += wy * rowacc[c];
                        }
                    }
                    out
                } else {
                    self.footprint_slow::<T, C, 4>(ix - 1, iy - 1, wx, wy)
                }
            }
        })
    }
}
