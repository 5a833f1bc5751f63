//! 8-bit bilinear sampling of four output pixels at a time in SSE2 (x86-64's baseline), with
//! the very arithmetic of [`Source::bilinear_u8`] (the same pixel index, fixed-point fractions,
//! 2^-14 weights and rounding, so the same bytes), but the four points' bounds test,
//! fixed-point conversion, weights and sums in vector lanes: only the source loads stay scalar.

use std::arch::x86_64::*;

use super::sample::{Source, FRAC_BITS, WEIGHT_BITS};
use super::texel::{put, Out};

/// The four points' `(col, row)` in fixed point (units of 2^-FRAC_BITS px), when all four
/// footprints lie inside a `w` x `h` image with `bilinear_u8`'s margin (false for NaN and
/// no-source points).
#[inline(always)]
unsafe fn fixed_points(coords: &[[f32; 2]; 4], w: i32, h: i32) -> Option<(__m128i, __m128i)> {
    let scale = (1u32 << FRAC_BITS) as f32;
    let margin = 1.0 / scale;
    let p = coords.as_ptr().cast::<f32>();
    let a = _mm_loadu_ps(p); // c0 r0 c1 r1
    let b = _mm_loadu_ps(p.add(4)); // c2 r2 c3 r3
    let col = _mm_shuffle_ps::<0b10_00_10_00>(a, b);
    let row = _mm_shuffle_ps::<0b11_01_11_01>(a, b);
    let zero = _mm_setzero_ps();
    let inside = _mm_and_ps(
        _mm_and_ps(_mm_cmpge_ps(col, zero), _mm_cmpge_ps(row, zero)),
        _mm_and_ps(
            _mm_cmplt_ps(col, _mm_set1_ps((w - 1) as f32 - margin)),
            _mm_cmplt_ps(row, _mm_set1_ps((h - 1) as f32 - margin)),
        ),
    );
    if _mm_movemask_ps(inside) != 0b1111 {
        return None;
    }
    let half = _mm_set1_ps(0.5);
    let s = _mm_set1_ps(scale);
    Some((
        _mm_cvttps_epi32(_mm_add_ps(_mm_mul_ps(col, s), half)),
        _mm_cvttps_epi32(_mm_add_ps(_mm_mul_ps(row, s), half)),
    ))
}

/// Lane `M` (as a shuffle immediate: 0x00, 0x55, 0xaa, 0xff) of `v` in every lane.
#[inline(always)]
unsafe fn lane_i<const M: i32>(v: __m128i) -> __m128i {
    _mm_shuffle_epi32::<M>(v)
}

/// One RGBA pixel's four channels (32-bit lanes, before rounding) from the 2 x 2 footprint
/// whose top-left byte is at `top`, with lane `M` of the packed weights `wl` = (w00, w10) of
/// its left column and `wr` = (w01, w11) of its right one: the top and bottom pixel pairs
/// interleaved byte by byte, so each multiply-add pairs a pixel with the one below it.
///
/// # Safety
/// `top` and `top + stride` must be valid for reading 8 bytes.
#[inline(always)]
unsafe fn rgba_footprint<const M: i32>(
    top: *const u8,
    stride: usize,
    wl: __m128i,
    wr: __m128i,
) -> __m128i {
    let t = _mm_loadl_epi64(top.cast());
    let b = _mm_loadl_epi64(top.add(stride).cast());
    // p00.r p10.r p00.g p10.g p00.b p10.b p00.a p10.a p01.r p11.r ... p01.a p11.a
    let x = _mm_unpacklo_epi8(t, b);
    let z = _mm_setzero_si128();
    _mm_add_epi32(
        _mm_madd_epi16(_mm_unpacklo_epi8(x, z), lane_i::<M>(wl)),
        _mm_madd_epi16(_mm_unpackhi_epi8(x, z), lane_i::<M>(wr)),
    )
}

/// The 2-D weights of [`super::sample::weight_q14`] in 32-bit lanes from per-lane `a`, `b`
/// (each at most 2^FRAC_BITS, so their product is one 16 x 16-bit multiply-add).
#[inline(always)]
unsafe fn weight_q14(a: __m128i, b: __m128i) -> __m128i {
    const SHIFT: i32 = (2 * FRAC_BITS - WEIGHT_BITS) as i32;
    _mm_srli_epi32::<SHIFT>(_mm_add_epi32(
        _mm_madd_epi16(a, b),
        _mm_set1_epi32(1 << (SHIFT - 1)),
    ))
}

impl Source<'_> {
    /// Bilinear of four points (`coords[k]` = (col, row)) of an 8-bit image with `C` = 1 or 4
    /// channels into `out` (4 * `C` bytes), when all four footprints lie inside the image with
    /// [`Source::bilinear_u8`]'s margin: then byte for byte what it gives; `false` (and `out`
    /// untouched) otherwise.
    #[inline(always)]
    pub(crate) fn bilinear4_u8<const C: usize>(
        &self,
        coords: &[[f32; 2]; 4],
        out: &mut [Out],
    ) -> bool {
        let (w, h) = self.size();
        let (data, stride) = (self.data(), self.stride());
        if out.len() != 4 * C || !(C == 1 || C == 4) {
            return false;
        }
        // SAFETY: SSE2 is x86-64's baseline, and this module is compiled for x86-64 only. The
        // raw accesses are the 32 bytes of `coords` (a reference to 4 [f32; 2]), the 16 or 4
        // bytes stored into `out` (length checked above), and the source footprints, each
        // inside `data` by the integer check before the loads.
        unsafe {
            let Some((cx, cy)) = fixed_points(coords, w, h) else {
                return false;
            };
            let fmask = _mm_set1_epi32((1 << FRAC_BITS) - 1);
            let one = _mm_set1_epi32(1 << FRAC_BITS);
            let (wx1, wy1) = (_mm_and_si128(cx, fmask), _mm_and_si128(cy, fmask));
            let (wx0, wy0) = (_mm_sub_epi32(one, wx1), _mm_sub_epi32(one, wy1));
            let pack = |a, b| _mm_or_si128(a, _mm_slli_epi32::<16>(b));
            let (w00, w01) = (weight_q14(wx0, wy0), weight_q14(wx1, wy0));
            let (w10, w11) = (weight_q14(wx0, wy1), weight_q14(wx1, wy1));
            let ix = _mm_srli_epi32::<{ FRAC_BITS as i32 }>(cx);
            let iy = _mm_srli_epi32::<{ FRAC_BITS as i32 }>(cy);
            // The bounds test implies ix <= w - 2 and iy <= h - 2; checked again in integers
            // (four lanes at once), since the raw loads below rely on it.
            let ok = _mm_and_si128(
                _mm_cmplt_epi32(ix, _mm_set1_epi32(w - 1)),
                _mm_cmplt_epi32(iy, _mm_set1_epi32(h - 1)),
            );
            if _mm_movemask_epi8(ok) != 0xffff || data.len() < h as usize * stride {
                return false;
            }
            let mut x = [0i32; 4];
            let mut y = [0i32; 4];
            _mm_storeu_si128(x.as_mut_ptr().cast(), ix);
            _mm_storeu_si128(y.as_mut_ptr().cast(), iy);
            // Footprint k's top-left byte; its 2 x 2 pixels end at most at the last byte of
            // row iy + 1 <= h - 1 (column ix + 1 <= w - 1), inside `data`.
            let top: [*const u8; 4] = std::array::from_fn(|k| {
                data.as_ptr()
                    .add(y[k] as usize * stride + x[k] as usize * C)
            });
            let half = _mm_set1_epi32(1 << (WEIGHT_BITS - 1));
            let round = |v| _mm_srli_epi32::<{ WEIGHT_BITS as i32 }>(_mm_add_epi32(v, half));
            if C == 4 {
                // Packed 16-bit weight pairs per lane: a footprint's left and right columns.
                let (wl, wr) = (pack(w00, w10), pack(w01, w11));
                let lo = _mm_packs_epi32(
                    round(rgba_footprint::<0x00>(top[0], stride, wl, wr)),
                    round(rgba_footprint::<0x55>(top[1], stride, wl, wr)),
                );
                let hi = _mm_packs_epi32(
                    round(rgba_footprint::<0xaa>(top[2], stride, wl, wr)),
                    round(rgba_footprint::<0xff>(top[3], stride, wl, wr)),
                );
                _mm_storeu_si128(out.as_mut_ptr().cast(), _mm_packus_epi16(lo, hi));
            } else {
                // The top pixel pairs in 16-bit lanes 0..4, the bottom ones in 4..8, then
                // widened: (p00, p01) per 32-bit lane, and (p10, p11).
                let pair = |p: *const u8| i32::from(p.cast::<u16>().read_unaligned());
                let v = _mm_setzero_si128();
                let v = _mm_insert_epi16::<0>(v, pair(top[0]));
                let v = _mm_insert_epi16::<1>(v, pair(top[1]));
                let v = _mm_insert_epi16::<2>(v, pair(top[2]));
                let v = _mm_insert_epi16::<3>(v, pair(top[3]));
                let v = _mm_insert_epi16::<4>(v, pair(top[0].add(stride)));
                let v = _mm_insert_epi16::<5>(v, pair(top[1].add(stride)));
                let v = _mm_insert_epi16::<6>(v, pair(top[2].add(stride)));
                let v = _mm_insert_epi16::<7>(v, pair(top[3].add(stride)));
                let z = _mm_setzero_si128();
                let (wt, wb) = (pack(w00, w01), pack(w10, w11));
                let sum = _mm_add_epi32(
                    _mm_madd_epi16(_mm_unpacklo_epi8(v, z), wt),
                    _mm_madd_epi16(_mm_unpackhi_epi8(v, z), wb),
                );
                let r = round(sum);
                let r = _mm_packs_epi32(r, r);
                let bytes = _mm_cvtsi128_si32(_mm_packus_epi16(r, r)) as u32;
                put(out, &bytes.to_le_bytes()[..4 * C]);
            }
        }
        true
    }
}
