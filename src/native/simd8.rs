//! 8-bit bilinear sampling of eight output pixels at a time in AVX2 (picked at run time where
//! the CPU has it): [`Source::bilinear_u8`]'s arithmetic (the same pixel index, fixed-point
//! fractions, 2^-14 weights and rounding, so the same bytes) with the footprints fetched by
//! scalar loads into vector lanes. Groups that fail the bounds test fall back to the
//! four-pixel SSE2 path, then to single pixels. Nearest sampling (every format) computes
//! eight texel offsets at a time and copies the texels.
//!
//! No gathers: `vpgatherdd` is microcoded on the many Intel CPUs with the Gather Data Sampling
//! mitigation (Skylake to Tiger Lake, most cloud hosts). On the Cascade Lake VM this was
//! measured on, an eight-word gather took about 28 cycles against about 7 for eight scalar loads
//! put into lanes, and the 4K RGBA8 bilinear remap went from 57 to 35 ms (2 threads) when its
//! four gathers per eight pixels became sixteen 64-bit loads.

use std::arch::x86_64::*;

use super::sample::{Source, CUBIC_A_F32, FRAC_BITS, WEIGHT_BITS};
use super::texel::{put, Out};

/// Samples `coords` into `out` (`C` bytes per point) eight at a time where all eight
/// footprints lie inside, calling `single(out, point)` for the others. Returns the number of
/// points done (a multiple of 8); the caller does the rest.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn bilinear_u8_avx2<const C: usize>(
    source: &Source<'_>,
    out: &mut [Out],
    coords: &[[f32; 2]],
    single: impl Fn(&mut [Out], &[[f32; 2]; 4]),
) -> usize {
    let n = coords.len() / 8 * 8;
    for (o, c) in out.chunks_exact_mut(8 * C).zip(coords.chunks_exact(8)) {
        let Ok(c) = <&[[f32; 2]; 8]>::try_from(c) else {
            continue;
        };
        if !bilinear8::<C>(source, c, o) {
            for (o, c) in o.chunks_exact_mut(4 * C).zip(c.chunks_exact(4)) {
                if let Ok(c) = <&[[f32; 2]; 4]>::try_from(c) {
                    single(o, c);
                }
            }
        }
    }
    n
}

/// The eight points' columns and rows, in order.
#[inline(always)]
unsafe fn load8(coords: &[[f32; 2]; 8]) -> (__m256, __m256) {
    let p = coords.as_ptr().cast::<f32>();
    let a = _mm256_loadu_ps(p); // c0 r0 c1 r1 | c2 r2 c3 r3
    let b = _mm256_loadu_ps(p.add(8)); // c4 r4 c5 r5 | c6 r6 c7 r7
                                       // In-lane shuffles give points 0 1 4 5 | 2 3 6 7; the 64-bit permute restores the order.
    let order =
        |v: __m256| _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(v)));
    (
        order(_mm256_shuffle_ps::<0b10_00_10_00>(a, b)),
        order(_mm256_shuffle_ps::<0b11_01_11_01>(a, b)),
    )
}

/// Lanes of the points (`col`, `row`) in [0, `wm`] x [0, `hm`] (all ones), false for NaN.
#[inline(always)]
unsafe fn inside8(col: __m256, row: __m256, wm: __m256, hm: __m256) -> __m256 {
    let zero = _mm256_setzero_ps();
    _mm256_and_ps(
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GE_OQ>(col, zero),
            _mm256_cmp_ps::<_CMP_GE_OQ>(row, zero),
        ),
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LE_OQ>(col, wm),
            _mm256_cmp_ps::<_CMP_LE_OQ>(row, hm),
        ),
    )
}

/// The nearest index of non-negative lanes `v`: truncated, plus 1 where the fraction is at
/// least `half` (0.5 in every lane; the compare's all-ones lanes are -1).
#[inline(always)]
unsafe fn round8(v: __m256, half: __m256) -> __m256i {
    let i = _mm256_cvttps_epi32(v);
    let up = _mm256_cmp_ps::<_CMP_GE_OQ>(_mm256_sub_ps(v, _mm256_cvtepi32_ps(i)), half);
    _mm256_sub_epi32(i, _mm256_castps_si256(up))
}

/// The eight lanes of `off` as byte offsets (non-negative, checked by the caller).
#[inline(always)]
unsafe fn offsets(off: __m256i) -> [usize; 8] {
    let mut o = [0u32; 8];
    _mm256_storeu_si256(o.as_mut_ptr().cast(), off);
    o.map(|v| v as usize)
}

/// The unaligned 32-bit words at `base + o[k] + add`, lane k: `_mm256_i32gather_epi32::<1>`
/// by scalar loads.
///
/// # Safety
/// Every word must lie inside the allocation `base` points into.
#[inline(always)]
unsafe fn words(base: *const u8, o: &[usize; 8], add: usize) -> __m256i {
    let l = |k: usize| base.add(o[k] + add).cast::<i32>().read_unaligned();
    _mm256_setr_epi32(l(0), l(1), l(2), l(3), l(4), l(5), l(6), l(7))
}

/// The unaligned 64-bit words at `base + o[k]` for the four points `k` of `pick`, in that
/// order (two per 128-bit lane: one load into each half).
///
/// # Safety
/// Every word must lie inside the allocation `base` points into.
#[inline(always)]
unsafe fn quads(base: *const u8, o: &[usize; 8], pick: [usize; 4]) -> __m256i {
    let at = |k: usize| base.add(o[pick[k]]);
    let two = |a: *const u8, b: *const u8| {
        let lo = _mm_castsi128_pd(_mm_loadl_epi64(a.cast()));
        _mm_castpd_si128(_mm_loadh_pd(lo, b.cast()))
    };
    _mm256_inserti128_si256::<1>(_mm256_castsi128_si256(two(at(0), at(1))), two(at(2), at(3)))
}

/// Bilinear of eight points (1, 3 or 4 channels) into `out`, when all footprints lie inside the
/// image with `bilinear_u8`'s margin and every word loaded lies inside the data; `false`
/// (and `out` untouched) otherwise.
#[inline(always)]
unsafe fn bilinear8<const C: usize>(
    s: &Source<'_>,
    coords: &[[f32; 2]; 8],
    out: &mut [Out],
) -> bool {
    let (w, h) = s.size();
    let (data, stride) = (s.data(), s.stride());
    // Offsets live in 32-bit lanes.
    if out.len() != 8 * C || !(C == 1 || C == 3 || C == 4) || data.len() > i32::MAX as usize {
        return false;
    }
    let scale = (1u32 << FRAC_BITS) as f32;
    let margin = 1.0 / scale;
    let (col, row) = load8(coords);
    let zero = _mm256_setzero_ps();
    let inside = _mm256_and_ps(
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GE_OQ>(col, zero),
            _mm256_cmp_ps::<_CMP_GE_OQ>(row, zero),
        ),
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LT_OQ>(col, _mm256_set1_ps((w - 1) as f32 - margin)),
            _mm256_cmp_ps::<_CMP_LT_OQ>(row, _mm256_set1_ps((h - 1) as f32 - margin)),
        ),
    );
    if _mm256_movemask_ps(inside) != 0xff {
        return false;
    }
    let half = _mm256_set1_ps(0.5);
    let sc = _mm256_set1_ps(scale);
    let cx = _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(col, sc), half));
    let cy = _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(row, sc), half));
    let ix = _mm256_srli_epi32::<{ FRAC_BITS as i32 }>(cx);
    let iy = _mm256_srli_epi32::<{ FRAC_BITS as i32 }>(cy);
    // Each footprint's top-left byte; the last word loaded (the bottom pair: 4 bytes for gray,
    // 8 for RGB and RGBA) must end inside the data.
    let ixc = match C {
        4 => _mm256_slli_epi32::<2>(ix),
        3 => _mm256_add_epi32(ix, _mm256_slli_epi32::<1>(ix)),
        _ => ix,
    };
    let off = _mm256_add_epi32(
        _mm256_mullo_epi32(iy, _mm256_set1_epi32(stride as i32)),
        ixc,
    );
    let last = data.len() as i64 - stride as i64 - if C == 1 { 4 } else { 8 };
    let ok = _mm256_and_si256(
        _mm256_and_si256(
            _mm256_cmpgt_epi32(_mm256_set1_epi32(w - 1), ix),
            _mm256_cmpgt_epi32(_mm256_set1_epi32(h - 1), iy),
        ),
        _mm256_cmpgt_epi32(
            _mm256_set1_epi32(last.clamp(-1, i32::MAX as i64) as i32 + 1),
            off,
        ),
    );
    if last < 0 || _mm256_movemask_epi8(ok) != -1 {
        return false;
    }
    let fmask = _mm256_set1_epi32((1 << FRAC_BITS) - 1);
    let one = _mm256_set1_epi32(1 << FRAC_BITS);
    let (wx1, wy1) = (_mm256_and_si256(cx, fmask), _mm256_and_si256(cy, fmask));
    let (wx0, wy0) = (_mm256_sub_epi32(one, wx1), _mm256_sub_epi32(one, wy1));
    const SHIFT: i32 = (2 * FRAC_BITS - WEIGHT_BITS) as i32;
    // (Both factors are at most 2^FRAC_BITS < 2^15 in the low half of their lanes: one 16-bit
    // multiply-add is their 32-bit product, cheaper than `_mm256_mullo_epi32`.)
    const _: () = assert!(FRAC_BITS < 15);
    let wq = |a, b| {
        _mm256_srli_epi32::<SHIFT>(_mm256_add_epi32(
            _mm256_madd_epi16(a, b),
            _mm256_set1_epi32(1 << (SHIFT - 1)),
        ))
    };
    let (w00, w01, w10, w11) = (wq(wx0, wy0), wq(wx1, wy0), wq(wx0, wy1), wq(wx1, wy1));
    let pack = |a, b| _mm256_or_si256(a, _mm256_slli_epi32::<16>(b));
    let (wt, wb) = (pack(w00, w01), pack(w10, w11));
    let base = data.as_ptr();
    // (In bounds: every offset is at most `last`.)
    let o = offsets(off);
    let hw = _mm256_set1_epi32(1 << (WEIGHT_BITS - 1));
    let round = |v| _mm256_srli_epi32::<{ WEIGHT_BITS as i32 }>(_mm256_add_epi32(v, hw));
    let z = _mm256_setzero_si256();
    if C == 1 {
        // The pair (p00, p01) of each point as 16-bit lanes, and (p10, p11).
        let pairs = |g: __m256i| {
            let m = _mm256_set1_epi32(0xff);
            _mm256_or_si256(
                _mm256_and_si256(g, m),
                _mm256_slli_epi32::<8>(_mm256_and_si256(g, _mm256_set1_epi32(0xff00))),
            )
        };
        let t = pairs(words(base, &o, 0));
        let b = pairs(words(base, &o, stride));
        let r = round(_mm256_add_epi32(
            _mm256_madd_epi16(t, wt),
            _mm256_madd_epi16(b, wb),
        ));
        // 8 x i32 -> bytes: packs within lanes give r0..3 r0..3 | r4..7 r4..7.
        let r = _mm256_packs_epi32(r, r);
        let r = _mm256_packus_epi16(r, r);
        let lo = _mm_cvtsi128_si32(_mm256_castsi256_si128(r)) as u32;
        let hi = _mm_cvtsi128_si32(_mm256_extracti128_si256::<1>(r)) as u32;
        let bytes = (u64::from(hi) << 32 | u64::from(lo)).to_le_bytes();
        put(out, &bytes[..8 * C]);
    } else {
        // Each point's top pair (and bottom pair) as one 64-bit word: the left pixel's 4 bytes
        // then the right one's (RGB: bytes 0..3 and 3..6 of the word, the fourth byte of each
        // being a neighbour's red, a fourth channel dropped at the end), bytes of the two
        // pixels interleaved: points 0 1 | 4 5 in `t01`, 2 3 | 6 7 in `t23`.
        let ctl = if C == 4 {
            _mm256_setr_epi8(
                0, 4, 1, 5, 2, 6, 3, 7, 8, 12, 9, 13, 10, 14, 11, 15, //
                0, 4, 1, 5, 2, 6, 3, 7, 8, 12, 9, 13, 10, 14, 11, 15,
            )
        } else {
            _mm256_setr_epi8(
                0, 3, 1, 4, 2, 5, 3, 6, 8, 11, 9, 12, 10, 13, 11, 14, //
                0, 3, 1, 4, 2, 5, 3, 6, 8, 11, 9, 12, 10, 13, 11, 14,
            )
        };
        let bottom = base.add(stride);
        let pairs = |row, pick| _mm256_shuffle_epi8(quads(row, &o, pick), ctl);
        let (t01, t23) = (pairs(base, [0, 1, 4, 5]), pairs(base, [2, 3, 6, 7]));
        let (b01, b23) = (pairs(bottom, [0, 1, 4, 5]), pairs(bottom, [2, 3, 6, 7]));
        // Point k (and k + 4 in the high lane): its channels as (left, right) 16-bit pairs,
        // times lane k's packed weights, top plus bottom.
        let sum = |t: __m256i, b: __m256i, wt: __m256i, wb: __m256i| {
            round(_mm256_add_epi32(
                _mm256_madd_epi16(t, wt),
                _mm256_madd_epi16(b, wb),
            ))
        };
        let s0 = sum(
            _mm256_unpacklo_epi8(t01, z),
            _mm256_unpacklo_epi8(b01, z),
            _mm256_shuffle_epi32::<0x00>(wt),
            _mm256_shuffle_epi32::<0x00>(wb),
        );
        let s1 = sum(
            _mm256_unpackhi_epi8(t01, z),
            _mm256_unpackhi_epi8(b01, z),
            _mm256_shuffle_epi32::<0x55>(wt),
            _mm256_shuffle_epi32::<0x55>(wb),
        );
        let s2 = sum(
            _mm256_unpacklo_epi8(t23, z),
            _mm256_unpacklo_epi8(b23, z),
            _mm256_shuffle_epi32::<0xaa>(wt),
            _mm256_shuffle_epi32::<0xaa>(wb),
        );
        let s3 = sum(
            _mm256_unpackhi_epi8(t23, z),
            _mm256_unpackhi_epi8(b23, z),
            _mm256_shuffle_epi32::<0xff>(wt),
            _mm256_shuffle_epi32::<0xff>(wb),
        );
        // Points 0 1 | 4 5 and 2 3 | 6 7 as 16-bit, then bytes 0 1 2 3 | 4 5 6 7: in order.
        let r = _mm256_packus_epi16(_mm256_packs_epi32(s0, s1), _mm256_packs_epi32(s2, s3));
        if C == 4 {
            _mm256_storeu_si256(out.as_mut_ptr().cast(), r);
        } else {
            // RGB: drop every fourth byte, 12 bytes from each 128-bit lane.
            let keep = _mm256_setr_epi8(
                0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1, //
                0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1,
            );
            let mut bytes = [0u8; 32];
            _mm256_storeu_si256(bytes.as_mut_ptr().cast(), _mm256_shuffle_epi8(r, keep));
            put(out, &bytes[..12]);
            put(&mut out[12..], &bytes[16..28]);
        }
    }
    true
}

/// The nearest table's entries ([`super::band::nearest_table`]) of `coords` eight at a time
/// into `out`: y * width + x of the texel `Source::nearest_texel` finds (the same
/// truncation, fraction test and bounds), `OUTSIDE` where it finds none (NaN and far
/// points: every compare is false). Returns the number of entries done (a multiple of 8).
///
/// # Safety
/// The CPU must have AVX2; `width` x `height` must be at most 2^16 x 2^16 with
/// width * height < `OUTSIDE`.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn nearest_table_avx2(
    coords: &[[f32; 2]],
    width: u32,
    height: u32,
    out: &mut [std::mem::MaybeUninit<u32>],
) -> usize {
    let n = coords.len().min(out.len()) / 8 * 8;
    let (wm, hm) = (
        _mm256_set1_ps((width - 1) as f32),
        _mm256_set1_ps((height - 1) as f32),
    );
    let half = _mm256_set1_ps(0.5);
    let (w, outside) = (
        _mm256_set1_epi32(width as i32),
        _mm256_set1_epi32(super::band::OUTSIDE as i32),
    );
    for (o, c) in out[..n]
        .chunks_exact_mut(8)
        .zip(coords[..n].chunks_exact(8))
    {
        let Ok(c) = <&[[f32; 2]; 8]>::try_from(c) else {
            continue;
        };
        let (col, row) = load8(c);
        let inside = inside8(col, row, wm, hm);
        // Index + (fraction >= 0.5), as `nearest_avx2`; lanes outside are replaced below.
        let round = |v: __m256| round8(v, half);
        let e = _mm256_add_epi32(_mm256_mullo_epi32(round(row), w), round(col));
        let e = _mm256_blendv_epi8(outside, e, _mm256_castps_si256(inside));
        _mm256_storeu_si256(o.as_mut_ptr().cast(), e);
    }
    n
}

/// Nearest sampling of `coords` (`P` bytes per texel, any format) eight points at a time:
/// the nearest texels' byte offsets as [`Source::nearest_offset`] computes them (the same
/// truncation, fraction test and bounds) and a copy of each texel; the points of a group with
/// one outside go to `one(out, col, row)`. Returns the number of points done (a multiple of 8).
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn nearest_avx2<const P: usize>(
    s: &Source<'_>,
    out: &mut [Out],
    coords: &[[f32; 2]],
    one: &impl Fn(&mut [Out], f32, f32),
) -> usize {
    let (w, h) = s.size();
    let (data, stride) = (s.data(), s.stride());
    let n = coords.len() / 8 * 8;
    // Offsets live in 32-bit lanes.
    if data.len() > i32::MAX as usize || out.len() < n * P {
        return 0;
    }
    let (wm, hm) = (
        _mm256_set1_ps((w - 1) as f32),
        _mm256_set1_ps((h - 1) as f32),
    );
    let half = _mm256_set1_ps(0.5);
    // Offsets below `end` have their P bytes inside the data.
    let Ok(end) = i32::try_from(data.len() + 1 - P.min(data.len() + 1)) else {
        return 0;
    };
    let end = _mm256_set1_epi32(end);
    for (o, c) in out.chunks_exact_mut(8 * P).zip(coords[..n].chunks_exact(8)) {
        let Ok(c) = <&[[f32; 2]; 8]>::try_from(c) else {
            continue;
        };
        let (col, row) = load8(c);
        let inside = inside8(col, row, wm, hm);
        if _mm256_movemask_ps(inside) != 0xff {
            for (o, &[col, row]) in o.chunks_exact_mut(P).zip(c) {
                one(o, col, row);
            }
            continue;
        }
        // Index + (fraction >= 0.5): the compare's all-ones lanes are -1.
        let round = |v: __m256| round8(v, half);
        let (x, y) = (round(col), round(row));
        // (At most (h - 1) * stride + (w - 1) * P <= i32::MAX: no overflow.)
        let off = _mm256_add_epi32(
            _mm256_mullo_epi32(y, _mm256_set1_epi32(stride as i32)),
            _mm256_mullo_epi32(x, _mm256_set1_epi32(P as i32)),
        );
        // Every texel must end inside the data (true for a whole image; checked once per
        // group so that the copies need no check).
        if _mm256_movemask_epi8(_mm256_cmpgt_epi32(end, off)) != -1 {
            for (o, &[col, row]) in o.chunks_exact_mut(P).zip(c) {
                one(o, col, row);
            }
            continue;
        }
        let (at, dst) = (offsets(off), o.as_mut_ptr().cast::<u8>());
        for (k, &i) in at.iter().enumerate() {
            // SAFETY: i + P <= data.len() (checked above) and k * P + P <= o.len() = 8 * P.
            std::ptr::copy_nonoverlapping(data.as_ptr().add(i), dst.add(k * P), P);
        }
    }
    n
}

/// Samples `coords` of an 8-bit image with `C` = 1 (gray) or 4 (RGBA) channels into `out` by
/// bicubic, eight points at a time where all eight 4 x 4 footprints lie inside, calling
/// `single(out, col, row)` for the points of the other groups. Returns the number of points
/// done (a multiple of 8).
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn bicubic_u8_avx2<const C: usize>(
    source: &Source<'_>,
    out: &mut [Out],
    coords: &[[f32; 2]],
    single: impl Fn(&mut [Out], f32, f32),
) -> usize {
    let n = coords.len() / 8 * 8;
    for (o, c) in out.chunks_exact_mut(8 * C).zip(coords.chunks_exact(8)) {
        let Ok(c) = <&[[f32; 2]; 8]>::try_from(c) else {
            continue;
        };
        let done = match C {
            1 => bicubic8(source, c, o),
            4 => bicubic8_rgba(source, c, o),
            _ => false,
        };
        if !done {
            for (o, &[col, row]) in o.chunks_exact_mut(C).zip(c) {
                single(o, col, row);
            }
        }
    }
    n
}

/// The bicubic weights of `cubic_weights` (sample.rs) for eight fractions: the same
/// operations in the same order, so the same bits.
#[inline(always)]
unsafe fn cubic_weights8(t: __m256) -> [__m256; 4] {
    const A: f32 = CUBIC_A_F32;
    let (add, sub, mul, c) = (_mm256_add_ps, _mm256_sub_ps, _mm256_mul_ps, _mm256_set1_ps);
    let near = |s: __m256| add(mul(mul(sub(mul(c(A + 2.0), s), c(A + 3.0)), s), s), c(1.0));
    let far = |s: __m256| {
        sub(
            mul(add(mul(sub(mul(c(A), s), c(5.0 * A)), s), c(8.0 * A)), s),
            c(4.0 * A),
        )
    };
    let one = c(1.0);
    [
        far(add(one, t)),
        near(t),
        near(sub(one, t)),
        far(sub(c(2.0), t)),
    ]
}

/// A bicubic group of eight points of a `C`-byte-per-pixel image: the byte offset of each
/// footprint's top-left pixel (row iy - 1, column ix - 1) and the horizontal and vertical
/// weights, when all eight footprints lie inside (1 <= col < w - 2 and 1 <= row < h - 2, so
/// every tap is inside the image) and the data fits 32-bit offsets; `None` otherwise.
#[inline(always)]
unsafe fn bicubic_group<const C: usize>(
    s: &Source<'_>,
    coords: &[[f32; 2]; 8],
) -> Option<(__m256i, [__m256; 4], [__m256; 4])> {
    let (w, h) = s.size();
    let (data, stride) = (s.data(), s.stride());
    if data.len() > i32::MAX as usize || data.len() < h as usize * stride {
        return None;
    }
    let (col, row) = load8(coords);
    let one = _mm256_set1_ps(1.0);
    let inside = _mm256_and_ps(
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_GE_OQ>(col, one),
            _mm256_cmp_ps::<_CMP_GE_OQ>(row, one),
        ),
        _mm256_and_ps(
            _mm256_cmp_ps::<_CMP_LT_OQ>(col, _mm256_set1_ps((w - 2) as f32)),
            _mm256_cmp_ps::<_CMP_LT_OQ>(row, _mm256_set1_ps((h - 2) as f32)),
        ),
    );
    if _mm256_movemask_ps(inside) != 0xff {
        return None;
    }
    let (ix, iy) = (_mm256_cvttps_epi32(col), _mm256_cvttps_epi32(row));
    let wx = cubic_weights8(_mm256_sub_ps(col, _mm256_cvtepi32_ps(ix)));
    let wy = cubic_weights8(_mm256_sub_ps(row, _mm256_cvtepi32_ps(iy)));
    let one_i = _mm256_set1_epi32(1);
    let off = _mm256_add_epi32(
        _mm256_mullo_epi32(
            _mm256_sub_epi32(iy, one_i),
            _mm256_set1_epi32(stride as i32),
        ),
        _mm256_mullo_epi32(_mm256_sub_epi32(ix, one_i), _mm256_set1_epi32(C as i32)),
    );
    Some((off, wx, wy))
}

/// Bicubic of eight points of a gray 8-bit image into `out` (8 bytes) when all footprints
/// lie inside (`bicubic_gray8`'s test); `false` (and `out` untouched) otherwise.
#[inline(always)]
unsafe fn bicubic8(s: &Source<'_>, coords: &[[f32; 2]; 8], out: &mut [Out]) -> bool {
    let Some(sum) = bicubic8_gray_values(s, coords).filter(|_| out.len() == 8) else {
        return false;
    };
    // + 0.5, truncated and saturated to a byte.
    let r = _mm256_cvttps_epi32(_mm256_add_ps(sum, _mm256_set1_ps(0.5)));
    let r = _mm256_packs_epi32(r, r);
    let r = _mm256_packus_epi16(r, r);
    let lo = _mm_cvtsi128_si32(_mm256_castsi256_si128(r)) as u32;
    let hi = _mm_cvtsi128_si32(_mm256_extracti128_si256::<1>(r)) as u32;
    put(out, &(u64::from(hi) << 32 | u64::from(lo)).to_le_bytes());
    true
}

/// The bicubic values (not rounded) of eight points of a gray 8-bit image when all
/// footprints lie inside, `bicubic_gray8`'s arithmetic: per tap column the rows' weighted
/// sum, then (a0 + a2) + (a1 + a3).
#[inline(always)]
unsafe fn bicubic8_gray_values(s: &Source<'_>, coords: &[[f32; 2]; 8]) -> Option<__m256> {
    let (data, stride) = (s.data(), s.stride());
    let (off, wx, wy) = bicubic_group::<1>(s, coords)?;
    let (base, o) = (data.as_ptr(), offsets(off));
    let byte = _mm256_set1_epi32(0xff);
    let mut acc = [_mm256_setzero_ps(); 4];
    for (j, wy) in wy.iter().enumerate() {
        let g = words(base, &o, j * stride);
        let taps = [
            _mm256_and_si256(g, byte),
            _mm256_and_si256(_mm256_srli_epi32::<8>(g), byte),
            _mm256_and_si256(_mm256_srli_epi32::<16>(g), byte),
            _mm256_srli_epi32::<24>(g),
        ];
        for k in 0..4 {
            let v = _mm256_mul_ps(_mm256_cvtepi32_ps(taps[k]), wx[k]);
            acc[k] = _mm256_add_ps(acc[k], _mm256_mul_ps(v, *wy));
        }
    }
    Some(_mm256_add_ps(
        _mm256_add_ps(acc[0], acc[2]),
        _mm256_add_ps(acc[1], acc[3]),
    ))
}

/// The bicubic values (not rounded) of `coords` of an 8-bit image with `C` = 1 (gray) or 4
/// (RGBA) channels into `out`, eight points at a time where all eight footprints lie inside,
/// calling `single(point, out)` for the points of the other groups. Returns the number of
/// points done (a multiple of 8); the caller does the rest.
///
/// # Safety
/// The CPU must have AVX2.
#[target_feature(enable = "avx2")]
pub(crate) unsafe fn bicubic_values_u8_avx2<const C: usize>(
    source: &Source<'_>,
    coords: &[[f32; 2]],
    out: &mut [[f32; C]],
    single: impl Fn([f32; 2], &mut [f32; C]),
) -> usize {
    let n = coords.len().min(out.len()) / 8 * 8;
    for (o, c) in out[..n].chunks_exact_mut(8).zip(coords.chunks_exact(8)) {
        let Ok(c) = <&[[f32; 2]; 8]>::try_from(c) else {
            continue;
        };
        let mut lanes = [[0.0f32; 8]; 4];
        let done = match C {
            1 => {
                bicubic8_gray_values(source, c).map(|v| _mm256_storeu_ps(lanes[0].as_mut_ptr(), v))
            }
            4 => bicubic8_rgba_values(source, c).map(|v| {
                for (l, v) in lanes.iter_mut().zip(v) {
                    _mm256_storeu_ps(l.as_mut_ptr(), v);
                }
            }),
            _ => None,
        };
        if done.is_none() {
            for (o, &p) in o.iter_mut().zip(c) {
                single(p, o);
            }
            continue;
        }
        for (k, o) in o.iter_mut().enumerate() {
            for (ch, v) in o.iter_mut().enumerate() {
                *v = lanes[ch][k];
            }
        }
    }
    n
}

/// Bicubic of eight points of an RGBA 8-bit image into `out` (32 bytes) when all footprints
/// lie inside; `false` (and `out` untouched) otherwise.
#[inline(always)]
unsafe fn bicubic8_rgba(s: &Source<'_>, coords: &[[f32; 2]; 8], out: &mut [Out]) -> bool {
    let Some(acc) = bicubic8_rgba_values(s, coords).filter(|_| out.len() == 32) else {
        return false;
    };
    // (v + 0.5) truncated and saturated to 0..=255 per channel, then the channels of each
    // point packed into its 4 bytes.
    let (lo, hi) = (_mm256_setzero_si256(), _mm256_set1_epi32(255));
    let q = |v: __m256| {
        let r = _mm256_cvttps_epi32(_mm256_add_ps(v, _mm256_set1_ps(0.5)));
        _mm256_max_epi32(_mm256_min_epi32(r, hi), lo)
    };
    let px = _mm256_or_si256(
        _mm256_or_si256(q(acc[0]), _mm256_slli_epi32::<8>(q(acc[1]))),
        _mm256_or_si256(
            _mm256_slli_epi32::<16>(q(acc[2])),
            _mm256_slli_epi32::<24>(q(acc[3])),
        ),
    );
    _mm256_storeu_si256(out.as_mut_ptr().cast(), px);
    true
}

/// The bicubic values (not rounded) of eight points of an RGBA 8-bit image, one vector per
/// channel, when all footprints lie inside. The f32 operations of the per-pixel path
/// (`Source::sample`) in the same order, per channel, with the eight points in lanes: per
/// footprint row the taps' weighted sum left to right, then the rows' weighted sum top to
/// bottom.
#[inline(always)]
unsafe fn bicubic8_rgba_values(s: &Source<'_>, coords: &[[f32; 2]; 8]) -> Option<[__m256; 4]> {
    let (data, stride) = (s.data(), s.stride());
    let (off, wx, wy) = bicubic_group::<4>(s, coords)?;
    let (base, o) = (data.as_ptr(), offsets(off));
    let byte = _mm256_set1_epi32(0xff);
    let channel = |g: __m256i, c: usize| {
        _mm256_cvtepi32_ps(match c {
            0 => _mm256_and_si256(g, byte),
            1 => _mm256_and_si256(_mm256_srli_epi32::<8>(g), byte),
            2 => _mm256_and_si256(_mm256_srli_epi32::<16>(g), byte),
            _ => _mm256_srli_epi32::<24>(g),
        })
    };
    let mut acc = [_mm256_setzero_ps(); 4];
    for (j, wy) in wy.iter().enumerate() {
        let mut rowacc = [_mm256_setzero_ps(); 4];
        for (i, wx) in wx.iter().enumerate() {
            let g = words(base, &o, j * stride + 4 * i);
            for (c, a) in rowacc.iter_mut().enumerate() {
                *a = _mm256_add_ps(*a, _mm256_mul_ps(*wx, channel(g, c)));
            }
        }
        for (a, r) in acc.iter_mut().zip(&rowacc) {
            *a = _mm256_add_ps(*a, _mm256_mul_ps(*wy, *r));
        }
    }
    Some(acc)
}
