//! The row-band driver shared by remap and undistortion: the output is cut into bands of
//! [`BAND_ROWS`] rows, one rayon task each; a band reads its rows of a LUT, or computes them
//! into a band-sized buffer first (the fused undistortion: the LUT never exists whole).
//!
//! A new output ([`run_new`]) is reserved without being written ([`super::pages`]) and the
//! samplers write every pixel of it: every border but Transparent gives each pixel a value
//! (the fill where the source has none), so only a Transparent border's bands are zeroed
//! first (the pixels it leaves), each just before it is sampled, while its rows are in cache.
//! The samplers take the output as [`Out`] bytes, which they only write. Not zeroing a
//! buffer that is about to be overwritten took 10-15% off the RGBA8 bilinear and nearest
//! remaps (BENCHMARKS.md).
//!
//! [`Interp::Area`] runs as bilinear (the SIMD groups included), then each band hands its rows
//! to [`super::area`], which overwrites the pixels whose footprint minifies while the band's
//! LUT rows are still in cache. Its footprint reads the neighbouring rows, so a band of a
//! computed map computes one more row above and below (where the image has them).

use std::mem::MaybeUninit;

use rayon::prelude::*;

use crate::error::Result;
use crate::image::{Border, ImageBuf, ImageRef, Interp, PixelFormat, SampleOptions};

use super::sample::{interp_code, Source, BICUBIC, BILINEAR, NEAREST};
use super::texel::{put, Out, Texel, F32, U16, U8};

/// Output rows per task: a few hundred KiB of LUT and output per band at 1080p, many bands
/// per thread for balance.
pub(crate) const BAND_ROWS: usize = 8;

/// Output rows per task of an area-filtered computed map (see `bands`).
const AREA_VIEW_ROWS: usize = 32;

/// Source coordinates computed a band at a time.
pub(crate) trait Rows: Sync {
    /// The (col, row) of output rows `row0..` into `out` (whole rows).
    fn rows(&self, row0: usize, out: &mut [[f32; 2]]);
}

/// Where a band's source coordinates come from.
pub(crate) enum Map<'a> {
    /// A whole LUT, row-major, `width` entries per row.
    Table(&'a [[f32; 2]]),
    /// Computed per band (from a view: the native LUT's mapper).
    View(&'a dyn Rows),
}

/// Samples `src` at every output pixel into `out` (the output image, already holding the
/// destination pixels that a Transparent border keeps), `width` pixels per row.
pub(crate) fn run(
    src: ImageRef<'_>,
    map: &Map<'_>,
    width: usize,
    opts: &SampleOptions,
    out: &mut ImageBuf,
) {
    // SAFETY: `dispatch` only writes initialised values into the bytes.
    let data = unsafe { super::texel::as_out(&mut out.data) };
    dispatch(src, map, width, opts, data, false);
}

/// A new `width` x `height` output of `src`'s format sampled at every pixel, zero where a
/// Transparent border samples nothing: [`run`] into an image that is not written first
/// (zeroed band by band with a Transparent border).
pub(crate) fn run_new(
    src: ImageRef<'_>,
    map: &Map<'_>,
    width: u32,
    height: u32,
    opts: &SampleOptions,
) -> Result<ImageBuf> {
    crate::image::check_size("image size", width, height)?;
    let len = width as usize * height as usize * src.format.pixel_bytes() as usize;
    let mut data = Vec::<u8>::new();
    super::pages::reserve(&mut data, len, "output image")?;
    dispatch(
        src,
        map,
        width as usize,
        opts,
        &mut data.spare_capacity_mut()[..len],
        true,
    );
    // SAFETY: `dispatch` with `zero = true` initialised all `len` bytes: with a Transparent
    // border every band zeroes its rows before sampling into them, with any other border the
    // samplers write every byte (`pixel`: `Source::sample` gives a value unless the border is
    // Transparent).
    unsafe { data.set_len(len) };
    ImageBuf::from_bytes(width, height, src.format, data)
}

/// [`bands`] for `src`'s format and `opts`' interpolation; `zero`: each band's bytes are
/// uninitialised, and are zeroed first where the border is Transparent.
fn dispatch(
    src: ImageRef<'_>,
    map: &Map<'_>,
    width: usize,
    opts: &SampleOptions,
    out: &mut [MaybeUninit<u8>],
    zero: bool,
) {
    let i = interp_code(opts.interp);
    // One monomorphised band loop per format and interpolation.
    macro_rules! go {
        ($t:ty, $c:literal, $i:ident) => {
            bands::<$t, $c, $i>(src, map, width, opts, out, zero)
        };
    }
    match (src.format, i) {
        (PixelFormat::Gray8, NEAREST) => go!(U8, 1, NEAREST),
        (PixelFormat::Gray8, BILINEAR) => go!(U8, 1, BILINEAR),
        (PixelFormat::Gray8, _) => go!(U8, 1, BICUBIC),
        (PixelFormat::Rgb8, NEAREST) => go!(U8, 3, NEAREST),
        (PixelFormat::Rgb8, BILINEAR) => go!(U8, 3, BILINEAR),
        (PixelFormat::Rgb8, _) => go!(U8, 3, BICUBIC),
        (PixelFormat::Rgba8, NEAREST) => go!(U8, 4, NEAREST),
        (PixelFormat::Rgba8, BILINEAR) => go!(U8, 4, BILINEAR),
        (PixelFormat::Rgba8, _) => go!(U8, 4, BICUBIC),
        (PixelFormat::Gray16, NEAREST) => go!(U16, 1, NEAREST),
        (PixelFormat::Gray16, BILINEAR) => go!(U16, 1, BILINEAR),
        (PixelFormat::Gray16, _) => go!(U16, 1, BICUBIC),
        (PixelFormat::Rgba16, NEAREST) => go!(U16, 4, NEAREST),
        (PixelFormat::Rgba16, BILINEAR) => go!(U16, 4, BILINEAR),
        (PixelFormat::Rgba16, _) => go!(U16, 4, BICUBIC),
        (PixelFormat::GrayF32, NEAREST) => go!(F32, 1, NEAREST),
        (PixelFormat::GrayF32, BILINEAR) => go!(F32, 1, BILINEAR),
        (PixelFormat::GrayF32, _) => go!(F32, 1, BICUBIC),
    }
}

fn bands<T: Texel, const C: usize, const I: u8>(
    src: ImageRef<'_>,
    map: &Map<'_>,
    width: usize,
    opts: &SampleOptions,
    out: &mut [MaybeUninit<u8>],
    zero: bool,
) {
    let source = Source::new(src.data, src.width, src.height, C * T::BYTES, opts);
    let stride = width * C * T::BYTES;
    let height = out.len() / stride.max(1);
    // Area's point sample is bilinear's (`interp_code`); its box runs after it per band.
    let area = (opts.interp == Interp::Area).then_some(opts.max_footprint as f32);
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::arch::is_x86_feature_detected!("avx2");
    // A computed map with area computes a row above and below each band: taller bands
    // make that 2 / AREA_VIEW_ROWS more of the mapper's work.
    let band_rows = match map {
        Map::View(_) if area.is_some() => AREA_VIEW_ROWS,
        _ => BAND_ROWS,
    };
    out.par_chunks_mut(stride * band_rows)
        .enumerate()
        .for_each_init(Vec::new, |scratch, (b, out)| {
            if zero && opts.border == Border::Transparent {
                super::pages::zeroed(out);
            }
            let row0 = b * band_rows;
            let rows = out.len() / stride;
            // The table the area filter differences (whole, or the band's rows with one more
            // above and below where the image has them), and the band's first row in it.
            let (table, first): (&[[f32; 2]], usize) = match map {
                Map::Table(t) => (t, row0),
                Map::View(m) => {
                    let halo = usize::from(area.is_some());
                    let start = row0.saturating_sub(halo);
                    let end = (row0 + rows + halo).min(height);
                    scratch.resize((end - start) * width, [0.0; 2]);
                    m.rows(start, scratch);
                    (scratch, row0 - start)
                }
            };
            let coords = &table[first * width..(first + rows) * width];
            let px = C * T::BYTES;
            let mut done = 0;
            // The hot case: 8-bit bilinear, eight (AVX2) or four (SSE2) pixels at a time where
            // all their footprints lie inside (byte for byte the per-pixel fixed point below).
            #[cfg(target_arch = "x86_64")]
            if T::BYTES == 1 && (C == 1 || C == 3 || C == 4) && I == BILINEAR {
                let four = |o: &mut [Out], c: &[[f32; 2]; 4]| {
                    // (SSE2 groups of four for gray and RGBA; RGB one by one.)
                    if C == 3 || !source.bilinear4_u8::<C>(c, o) {
                        for (o, &[col, row]) in o.chunks_exact_mut(px).zip(c) {
                            pixel::<T, C, I>(&source, o, col, row);
                        }
                    }
                };
                if avx2 {
                    // SAFETY: the CPU has AVX2 (detected at run time).
                    done =
                        unsafe { super::simd8::bilinear_u8_avx2::<C>(&source, out, coords, four) };
                }
                for (o, c) in out[done * px..]
                    .chunks_exact_mut(4 * px)
                    .zip(coords[done..].chunks_exact(4))
                {
                    if let Ok(c) = <&[[f32; 2]; 4]>::try_from(c) {
                        four(o, c);
                    }
                }
                done += (coords.len() - done) / 4 * 4;
            }
            // Nearest where the texel lies inside: a copy of its bytes.
            if I == NEAREST {
                let single = |o: &mut [Out], col, row| pixel::<T, C, I>(&source, o, col, row);
                #[cfg(target_arch = "x86_64")]
                let simd = avx2;
                #[cfg(not(target_arch = "x86_64"))]
                let simd = false;
                done = match px {
                    1 => nearest::<1>(&source, out, coords, simd, single),
                    2 => nearest::<2>(&source, out, coords, simd, single),
                    3 => nearest::<3>(&source, out, coords, simd, single),
                    4 => nearest::<4>(&source, out, coords, simd, single),
                    8 => nearest::<8>(&source, out, coords, simd, single),
                    _ => 0,
                };
            }
            #[cfg(target_arch = "x86_64")]
            if T::BYTES == 1 && (C == 1 || C == 4) && I == BICUBIC && avx2 {
                let single = |o: &mut [Out], col, row| pixel::<T, C, I>(&source, o, col, row);
                // SAFETY: the CPU has AVX2 (detected at run time).
                done = unsafe { super::simd8::bicubic_u8_avx2::<C>(&source, out, coords, single) };
            }
            for (o, &[col, row]) in out[done * px..].chunks_exact_mut(px).zip(&coords[done..]) {
                pixel::<T, C, I>(&source, o, col, row);
            }
            // Area: the box mean where the footprint minifies, over the bilinear values just
            // written (`table` holds the rows next to the band's that the image has).
            if let Some(max) = area {
                // SAFETY: the band is initialised: zeroed or initialised before (a Transparent
                // border, `run`), or every byte written above (see `run_new`).
                let out = unsafe { &mut *(out as *mut [Out] as *mut [u8]) };
                super::area::band::<T, C>(&source, table, width, first, out, max);
            }
        });
}

/// Nearest sampling of `coords` into `out`, `P` bytes per pixel: a copy of the nearest texel's
/// bytes where [`Source::nearest_offset`] finds it inside (eight points at a time with
/// `simd`, AVX2), `single(out, col, row)` elsewhere. Returns the number of points done (all).
fn nearest<const P: usize>(
    source: &Source<'_>,
    out: &mut [Out],
    coords: &[[f32; 2]],
    simd: bool,
    single: impl Fn(&mut [Out], f32, f32),
) -> usize {
    let one = |o: &mut [Out], col: f32, row: f32| {
        let texel = source.nearest_offset(col, row, P);
        match texel.and_then(|i| source.data().get(i..i + P)) {
            Some(t) => put(o, t),
            None => single(o, col, row),
        }
    };
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if simd {
        // SAFETY: `simd` is set only where the CPU has AVX2 (detected at run time).
        done = unsafe { super::simd8::nearest_avx2::<P>(source, out, coords, &one) };
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = simd;
    for (o, &[col, row]) in out[done * P..].chunks_exact_mut(P).zip(&coords[done..]) {
        one(o, col, row);
    }
    coords.len()
}

/// Samples one output pixel `o` at (`col`, `row`); leaves it where a Transparent border
/// samples nothing, and only there (new outputs rely on it: [`run_new`]).
#[inline(always)]
pub(super) fn pixel<T: Texel, const C: usize, const I: u8>(
    source: &Source<'_>,
    o: &mut [Out],
    col: f32,
    row: f32,
) {
    // 8-bit bilinear with the footprint inside: in fixed point and straight to bytes (every
    // border reads the same pixels there).
    if T::BYTES == 1 && (C == 1 || C == 3 || C == 4) && I == BILINEAR {
        if let Some(v) = source.bilinear_u8::<C>(col, row) {
            put(o, &v);
            return;
        }
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
    if T::BYTES == 1 && C == 1 && I == BICUBIC {
        if let Some(v) = source.bicubic_gray8(col, row) {
            o[0] = MaybeUninit::new(v);
            return;
        }
    }
    if let Some(v) = source.sample::<T, C, I>(col, row) {
        for (c, v) in v.iter().enumerate() {
            T::store(o, c * T::BYTES, *v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::NO_SOURCE;

    /// A new output is not written before the samplers fill it (`run_new`): every border but
    /// Transparent must write every byte, Transparent's bands are zeroed first. Sampled into
    /// buffers of two different sentinels, the results must agree byte for byte, for every
    /// format, interpolation and border, on points inside, on and beyond the edges, far
    /// outside, NaN, infinite and NO_SOURCE, with minifying stretches and jumps for area.
    #[test]
    fn a_new_output_gets_every_byte_written() {
        let (sw, sh) = (13u32, 9u32);
        let special = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            NO_SOURCE,
            -1e9,
            1e9,
            -0.6,
            -0.5,
            0.0,
            12.0,
            12.4,
            12.6,
            8.0,
            8.6,
        ];
        // 37 columns: groups of 8 and 4 with tails.
        let (w, h) = (37usize, 19usize);
        let map: Vec<[f32; 2]> = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .map(|(x, y)| {
                let (k, xf, yf) = (y * w + x, x as f32, y as f32);
                match (y % 3, k % 5) {
                    (_, 0) => [special[k % special.len()], yf * 0.45],
                    (_, 1) => [xf * 0.33, special[(k / 3) % special.len()]],
                    // A 3x stretch that wraps around (jumps), and a magnified patch.
                    (0, _) => [(xf * 3.0) % 15.0 - 1.0, yf * 0.5],
                    _ => [xf * 0.37 - 0.7, yf * 0.48 - 0.3],
                }
            })
            .collect();
        for format in PixelFormat::ALL {
            let n = (sw * sh) as usize * format.pixel_bytes() as usize;
            let data: Vec<u8> = if format == PixelFormat::GrayF32 {
                (0..n / 4)
                    .flat_map(|i| ((i * 37 % 101) as f32 / 100.0).to_le_bytes())
                    .collect()
            } else {
                (0..n).map(|i| (i * 73 % 251) as u8).collect()
            };
            let src = ImageRef::new(sw, sh, format, &data).unwrap();
            let len = w * h * format.pixel_bytes() as usize;
            for interp in Interp::ALL {
                for border in Border::ALL {
                    let opts = SampleOptions {
                        interp,
                        border,
                        fill: [7.0, 8.0, 9.0, 10.0],
                        max_footprint: 4.0,
                    };
                    let sample = |sentinel: u8| {
                        let mut buf = vec![MaybeUninit::new(sentinel); len];
                        dispatch(src, &Map::Table(&map), w, &opts, &mut buf, true);
                        // SAFETY: the buffer was initialised (the sentinel) before.
                        buf.iter()
                            .map(|b| unsafe { b.assume_init() })
                            .collect::<Vec<u8>>()
                    };
                    let (a, b) = (sample(0xa5), sample(0x5a));
                    let first = a.iter().zip(&b).position(|(a, b)| a != b);
                    assert!(
                        first.is_none(),
                        "{format:?} {interp:?} {border:?}: byte {first:?} not written"
                    );
                }
            }
        }
    }
}
