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

use super::area::{AreaTable, Boxes};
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
    /// A whole LUT with tables prepared from it (`crate::engine::PreparedLut`), each used
    /// where it applies, with the same result as [`Map::Table`]'s: its nearest texels
    /// ([`nearest_table`]: nearest sampling copies the texel an entry names and samples the
    /// LUT's point only where the entry is [`OUTSIDE`]), and the area filter's decisions
    /// ([`AreaTable`], used where its bound is the options' one).
    Prepared {
        map: &'a [[f32; 2]],
        nearest: Option<&'a [u32]>,
        area: Option<&'a AreaTable>,
    },
}

/// A [`nearest_table`] entry whose point does not lie inside the source's pixel centres (or
/// has no source): nearest sampling takes it through the LUT's point and the border.
pub(crate) const OUTSIDE: u32 = u32::MAX;

/// The nearest texel of every entry of `map` over a `width` x `height` source, as the index
/// y * width + x of the texel that nearest sampling copies where the point lies inside the
/// pixel centres ([`Source::nearest_texel`], every border samples that texel there), else
/// [`OUTSIDE`]. `None` where the source has `u32::MAX` texels or more (no index would fit).
/// Half the bytes of the LUT: a remap through it reads 4 bytes per output pixel, not 8.
pub(crate) fn nearest_table(map: &[[f32; 2]], width: u32, height: u32) -> Option<Vec<u32>> {
    nearest_table_with(map, width, height, true)
}

/// [`nearest_table`], eight entries at a time in AVX2 where `simd` and the CPU has it.
fn nearest_table_with(map: &[[f32; 2]], width: u32, height: u32, simd: bool) -> Option<Vec<u32>> {
    if u64::from(width) * u64::from(height) >= u64::from(OUTSIDE) {
        return None;
    }
    let mut table = Vec::new();
    super::pages::reserve(&mut table, map.len(), "nearest table").ok()?;
    let spare = &mut table.spare_capacity_mut()[..map.len()];
    let (wm, hm) = ((width - 1) as f32, (height - 1) as f32);
    const CHUNK: usize = 1 << 14;
    spare
        .par_chunks_mut(CHUNK)
        .zip(map.par_chunks(CHUNK))
        .for_each(|(t, m)| {
            let mut done = 0;
            #[cfg(target_arch = "x86_64")]
            if simd && std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2; the size was checked above (and sides are at
                // most 2^16 by the callers' image checks).
                done = unsafe { super::simd8::nearest_table_avx2(m, width, height, t) };
            }
            let (t, m) = (&mut t[done..], &m[done..]);
            // `Source::nearest_texel` without branches (a loop the compiler vectorises): the
            // point clamped into the image (NaN to 0) is the point itself where it lies
            // inside, and a valid index elsewhere, where OUTSIDE replaces it.
            for (t, &[col, row]) in t.iter_mut().zip(m) {
                let inside = (col >= 0.0) & (row >= 0.0) & (col <= wm) & (row <= hm);
                let (c, r) = (col.max(0.0).min(wm), row.max(0.0).min(hm));
                // SAFETY: c and r are finite, in 0..=65535 (the image sides are at most 2^16).
                let (ix, iy) =
                    unsafe { (c.to_int_unchecked::<i32>(), r.to_int_unchecked::<i32>()) };
                let x = ix as u32 + u32::from(c - ix as f32 >= 0.5);
                let y = iy as u32 + u32::from(r - iy as f32 >= 0.5);
                // x <= width - 1 and y <= height - 1 (a fraction >= 0.5 needs room above), so
                // y * width + x < width * height < OUTSIDE.
                t.write(if inside { y * width + x } else { OUTSIDE });
            }
        });
    // SAFETY: every one of the `map.len()` entries was written above.
    unsafe { table.set_len(map.len()) };
    Some(table)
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
    // The band's nearest texels, where the map has them.
    let indexed = match map {
        Map::Prepared { nearest, .. } if I == NEAREST => *nearest,
        _ => None,
    };
    // The area filter's decisions, where the map has them for this bound.
    let listed = match map {
        Map::Prepared { area: Some(t), .. } if area == Some(t.max) => Some(*t),
        _ => None,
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
                Map::Table(t) | Map::Prepared { map: t, .. } => (t, row0),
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
                done = match (indexed, px) {
                    (Some(t), _) => {
                        let texels = &t[row0 * width..(row0 + rows) * width];
                        match px {
                            1 => copy_texels::<1>(&source, out, texels, coords, single),
                            2 => copy_texels::<2>(&source, out, texels, coords, single),
                            3 => copy_texels::<3>(&source, out, texels, coords, single),
                            4 => copy_texels::<4>(&source, out, texels, coords, single),
                            8 => copy_texels::<8>(&source, out, texels, coords, single),
                            _ => 0,
                        }
                    }
                    (None, 1) => nearest::<1>(&source, out, coords, simd, single),
                    (None, 2) => nearest::<2>(&source, out, coords, simd, single),
                    (None, 3) => nearest::<3>(&source, out, coords, simd, single),
                    (None, 4) => nearest::<4>(&source, out, coords, simd, single),
                    (None, 8) => nearest::<8>(&source, out, coords, simd, single),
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
                let boxes = match listed {
                    Some(l) => Boxes::Listed(l),
                    None => Boxes::Decide(max),
                };
                super::area::band::<T, C>(&source, table, width, first, out, boxes);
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

/// Nearest sampling through a band's [`nearest_table`] entries `texels` (`P` bytes per
/// texel): a copy of the texel an entry names, `single(out, col, row)` at the LUT's point
/// `coords` where the entry is [`OUTSIDE`]. Byte for byte [`nearest`]'s result (the same
/// texel where the point lies inside, the same call elsewhere). Returns the points done (all).
fn copy_texels<const P: usize>(
    source: &Source<'_>,
    out: &mut [Out],
    texels: &[u32],
    coords: &[[f32; 2]],
    single: impl Fn(&mut [Out], f32, f32),
) -> usize {
    let data = source.data();
    // Texels below `n` lie wholly in the data (an entry of another source's size is not
    // copied: it takes the LUT's point, so a stale table cannot read out of bounds).
    let n = data.len() / P;
    let one = |o: &mut [Out], k: usize, e: u32| {
        let e = e as usize;
        if e < n {
            // SAFETY: e < n = len / P, so e * P + P <= len.
            put(o, unsafe { data.get_unchecked(e * P..e * P + P) });
        } else if let Some(&[col, row]) = coords.get(k) {
            single(o, col, row);
        }
    };
    // Eight at a time, one test of the group's largest entry (OUTSIDE is the largest).
    let groups = out.chunks_exact_mut(8 * P).zip(texels.chunks_exact(8));
    for (g, (o, t)) in groups.enumerate() {
        let Ok(t) = <&[u32; 8]>::try_from(t) else {
            continue;
        };
        if (t.iter().fold(0, |m, &e| m.max(e)) as usize) < n {
            let dst = o.as_mut_ptr().cast::<u8>();
            for (k, &e) in t.iter().enumerate() {
                // SAFETY: e < n, so e * P + P <= data.len(); k * P + P <= o.len() = 8 * P.
                unsafe {
                    std::ptr::copy_nonoverlapping(
                        data.as_ptr().add(e as usize * P),
                        dst.add(k * P),
                        P,
                    )
                };
            }
        } else {
            for (k, (o, &e)) in o.chunks_exact_mut(P).zip(t).enumerate() {
                one(o, 8 * g + k, e);
            }
        }
    }
    let done = texels.len() / 8 * 8;
    for (k, (o, &e)) in out[done * P..]
        .chunks_exact_mut(P)
        .zip(&texels[done..])
        .enumerate()
    {
        one(o, done + k, e);
    }
    texels.len()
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
    /// [`a_new_output_gets_every_byte_written`]'s LUT over a 13 x 9 source: points inside, on
    /// and beyond the edges, far outside, NaN, infinite and NO_SOURCE, stretches and jumps.
    fn odd_map(w: usize, h: usize) -> Vec<[f32; 2]> {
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
        (0..h)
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
            .collect()
    }

    /// A `sw` x `sh` source of `format`: bytes in a pattern, or for f32 values with -0.0 and
    /// NaN among them.
    fn odd_source(sw: u32, sh: u32, format: PixelFormat) -> Vec<u8> {
        let n = (sw * sh) as usize * format.pixel_bytes() as usize;
        if format == PixelFormat::GrayF32 {
            (0..n / 4)
                .map(|i| match i % 11 {
                    3 => -0.0,
                    7 => f32::NAN,
                    _ => (i * 37 % 101) as f32 / 100.0,
                })
                .flat_map(f32::to_le_bytes)
                .collect()
        } else {
            (0..n).map(|i| (i * 73 % 251) as u8).collect()
        }
    }

    /// The odd cases' source size and output width and height.
    const ODD: (u32, u32, usize, usize) = (13, 9, 37, 19);

    /// Calls `f(src, opts, sample)` for every format, interpolation and border on a 13 x 9
    /// [`odd_source`], where `sample(map, fill, zero)` samples it through `map` (37 x 19 entries)
    /// with those options into a buffer of `fill` bytes (`dispatch`'s `zero`) and returns the
    /// bytes.
    fn each_odd_case(
        mut f: impl FnMut(ImageRef<'_>, SampleOptions, &dyn Fn(&Map<'_>, u8, bool) -> Vec<u8>),
    ) {
        let (sw, sh, w, h) = ODD;
        for format in PixelFormat::ALL {
            let data = odd_source(sw, sh, format);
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
                    let sample = |m: &Map<'_>, fill: u8, zero: bool| {
                        let mut buf = vec![MaybeUninit::new(fill); len];
                        dispatch(src, m, w, &opts, &mut buf, zero);
                        // SAFETY: the buffer was initialised (`fill`) before.
                        buf.iter()
                            .map(|b| unsafe { b.assume_init() })
                            .collect::<Vec<u8>>()
                    };
                    f(src, opts, &sample);
                }
            }
        }
    }

    #[test]
    fn a_new_output_gets_every_byte_written() {
        // 37 columns: groups of 8 and 4 with tails.
        let (_, _, w, h) = ODD;
        let map = odd_map(w, h);
        each_odd_case(|src, opts, sample| {
            let (a, b) = (
                sample(&Map::Table(&map), 0xa5, true),
                sample(&Map::Table(&map), 0x5a, true),
            );
            let first = a.iter().zip(&b).position(|(a, b)| a != b);
            assert!(
                first.is_none(),
                "{:?} {opts:?}: byte {first:?} not written",
                src.format
            );
        });
    }

    /// The prepared tables give the LUT's result byte for byte (`copy_texels` against
    /// `nearest`, `area::band`'s listed boxes against its decided ones), for every format and
    /// border, new outputs and kept ones, on the odd LUT; an area table of another bound is
    /// not used.
    #[test]
    fn the_nearest_table_gives_the_lut_bytes() {
        let (sw, sh, w, h) = ODD;
        let map = odd_map(w, h);
        let table = nearest_table(&map, sw, sh).unwrap();
        assert!(table.contains(&OUTSIDE) && table.iter().any(|&e| e != OUTSIDE));
        // The area decisions under the options' bound (4), and under another one (ignored).
        let area = super::super::area::area_table(&map, w, 4.0).unwrap();
        let other = super::super::area::area_table(&map, w, 2.0).unwrap();
        assert!(area.bytes() > 0);
        each_odd_case(|src, opts, sample| {
            for zero in [true, false] {
                let want = sample(&Map::Table(&map), 0x3c, zero);
                for area in [&area, &other] {
                    let prepared = Map::Prepared {
                        map: &map,
                        nearest: Some(&table),
                        area: Some(area),
                    };
                    let got = sample(&prepared, 0x3c, zero);
                    let first = want.iter().zip(&got).position(|(a, b)| a != b);
                    assert!(
                        first.is_none(),
                        "{:?} {opts:?} zero {zero} bound {}: byte {first:?}",
                        src.format,
                        area.max
                    );
                }
            }
        });
    }

    /// The table names the texel `Source::nearest_offset` finds, and OUTSIDE where it finds
    /// none; a source too large for 32-bit indices gets no table.
    #[test]
    fn the_nearest_table_holds_the_nearest_texels() {
        let (sw, sh, w, h) = ODD;
        let map = odd_map(w, h);
        let table = nearest_table(&map, sw, sh).unwrap();
        let data = vec![0u8; (sw * sh) as usize];
        let source = Source::new(&data, sw, sh, 1, &SampleOptions::default());
        for (&[col, row], &e) in map.iter().zip(&table) {
            let want = source
                .nearest_offset(col, row, 1)
                .map_or(OUTSIDE, |o| o as u32);
            assert_eq!(e, want, "({col}, {row})");
        }
        // The scalar loop gives the vector loop's entries.
        assert_eq!(nearest_table_with(&map, sw, sh, false).unwrap(), table);
        assert!(nearest_table(&map, 65536, 65536).is_none());
        assert!(nearest_table(&map, 65535, 65535).is_some());
    }
}
