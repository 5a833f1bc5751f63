//! The native [`Interp::Area`](crate::Interp::Area): the f32 twin of the reference's
//! footprint + box mean ([`crate::footprint`]), rows in parallel, run after `band.rs`'s
//! bilinear pass over the whole output: pixels whose footprint does not minify keep that
//! bilinear value; the others get the f32 bilinear blended with the box mean, within 1 level of
//! the reference on 8-bit images.

use rayon::prelude::*;

use crate::footprint::{box_filter, jacobian};
use crate::image::{ImageBuf, ImageRef, PixelFormat, SampleOptions};

use super::sample::{Source, BILINEAR};
use super::texel::{Texel, F32, U16, U8};

/// Overwrites the pixels of `out` (bilinear already, or what a Transparent border keeps) whose
/// footprint in the whole table `map` (`width` per row, `out`'s size) minifies with the area
/// filter's value.
pub(crate) fn run(
    src: ImageRef<'_>,
    map: &[[f32; 2]],
    width: usize,
    opts: &SampleOptions,
    out: &mut ImageBuf,
) {
    match src.format {
        PixelFormat::Gray8 => rows::<U8, 1>(src, map, width, opts, out),
        PixelFormat::Rgb8 => rows::<U8, 3>(src, map, width, opts, out),
        PixelFormat::Rgba8 => rows::<U8, 4>(src, map, width, opts, out),
        PixelFormat::Gray16 => rows::<U16, 1>(src, map, width, opts, out),
        PixelFormat::Rgba16 => rows::<U16, 4>(src, map, width, opts, out),
        PixelFormat::GrayF32 => rows::<F32, 1>(src, map, width, opts, out),
    }
}

fn rows<T: Texel, const C: usize>(
    src: ImageRef<'_>,
    map: &[[f32; 2]],
    width: usize,
    opts: &SampleOptions,
    out: &mut ImageBuf,
) {
    let source = Source::new(src.data, src.width, src.height, C * T::BYTES, opts);
    let px = C * T::BYTES;
    let height = map.len() / width.max(1);
    let max = opts.max_footprint as f32;
    out.data
        .par_chunks_mut(width * px)
        .enumerate()
        .for_each(|(y, line)| {
            for (x, o) in line.chunks_exact_mut(px).enumerate() {
                let [col, row] = map[y * width + x];
                let e = jacobian::<f32>(map, width, height, x, y).and_then(|j| box_filter(j, max));
                // Not minified: the bilinear pass's value stays.
                let Some(e) = e else {
                    continue;
                };
                let Some(b) = source.sample::<T, C, BILINEAR>(col, row) else {
                    continue;
                };
                let a = source.box_mean::<T, C>(col, row, &e);
                for c in 0..C {
                    T::store(o, c * T::BYTES, b[c] + e.t * (a[c] - b[c]));
                }
            }
        });
}
