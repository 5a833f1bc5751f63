//! Driver of `shaders/undistort.wgsl`: the view's mapping computed per output pixel and sampled
//! in the same pass, with no LUT in memory. The twin is the f64
//! reference's LUT then remap.

use crate::camera::Camera;
use crate::error::Result;
use crate::gpu::sampler::{run_sampler, ExtraBuffer, SamplerJob};
use crate::gpu::uniforms::{CameraParams, ViewParams};
use crate::gpu::{shaders, GpuContext};
use crate::image::{ImageBuf, ImageRef, SampleOptions};
use crate::view::{Projection, View};

/// Source rows beyond the f64 mapping of a band's outline that the band may read: bicubic
/// reaches 2 rows past the sample, and f32 vs f64 mappings differ by < 1e-3 px.
const WINDOW_MARGIN_ROWS: f64 = 3.0;

/// The source rows `(s0, n)` that output rows `row0 .. row0 + rows` of `view` read: the f64
/// mapping of the band's outline bounds the mapping of its inside (the map is continuous and
/// one-to-one where the lens sees); where part of the outline has no source, the whole source.
fn band_source_rows(
    model: &Camera,
    view: &View,
    projection: Projection,
    (row0, rows): (u32, u32),
    src_height: u32,
) -> Option<(u32, u32)> {
    let proj = model.projector();
    let (last_row, last_col) = ((row0 + rows - 1) as f64, (view.width - 1) as f64);
    let outline = (0..view.width)
        .flat_map(|x| [(row0 as f64, x as f64), (last_row, x as f64)])
        .chain((row0..row0 + rows).flat_map(|y| [(y as f64, 0.0), (y as f64, last_col)]));
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (r, c) in outline {
        match view.source(&proj, projection, r, c) {
            Some(p) if p.y.is_finite() => {
                lo = lo.min(p.y);
                hi = hi.max(p.y);
            }
            _ => return Some((0, src_height)),
        }
    }
    let s0 = (lo - WINDOW_MARGIN_ROWS).floor().max(0.0);
    let s1 = (hi + WINDOW_MARGIN_ROWS)
        .ceil()
        .min(src_height as f64 - 1.0);
    (s1 >= s0).then(|| (s0 as u32, (s1 - s0) as u32 + 1))
}

/// Undistorts `src` (an image of `model`'s camera) into `view` in one pass per tile.
/// `dst` is the starting output for [`Border::Transparent`](crate::image::Border::Transparent).
pub(crate) fn undistort(
    ctx: &GpuContext,
    model: &Camera,
    view: &View,
    projection: Projection,
    src: ImageRef<'_>,
    opts: &SampleOptions,
    dst: Option<&ImageBuf>,
) -> Result<ImageBuf> {
    let cam = CameraParams::new(model);
    let extra = |row0: u32, rows: u32| -> Result<Vec<ExtraBuffer<'_>>> {
        Ok(vec![
            ExtraBuffer::Owned(ctx.uniform("ocam", &cam)),
            ExtraBuffer::Owned(ctx.uniform("view", &ViewParams::new(view, projection, row0, rows))),
        ])
    };
    let source_rows =
        |row0: u32, rows: u32| band_source_rows(model, view, projection, (row0, rows), src.height);
    run_sampler(
        ctx,
        &SamplerJob {
            kernel: &shaders::UNDISTORT,
            src,
            out_width: view.width,
            out_height: view.height,
            opts,
            dst,
            source_rows: &source_rows,
            extra_bytes_per_row: 0,
            extra: &extra,
        },
    )
}
