//! The native fused undistortion: each band computes its rows of the LUT into a band-sized
//! buffer and samples them at once, so the LUT never exists whole and stays in cache.

use crate::camera::Camera;
use crate::error::Result;
use crate::image::{ImageBuf, ImageRef, SampleOptions};
use crate::view::{Projection, View};

use super::band::{self, Map};
use super::lut::Mapper;

/// Undistorts `src` into `view`, into `out` (already checked: `view`'s size, `src`'s format, holding what a
/// Transparent border keeps) for callers that reuse their output, e.g. the frame loop.
pub(crate) fn undistort_into(
    model: &Camera,
    view: &View,
    projection: Projection,
    src: ImageRef<'_>,
    opts: &SampleOptions,
    out: &mut ImageBuf,
) {
    with_view_map(model, view, projection, |map| {
        band::run(src, map, view.width as usize, opts, out)
    });
}

/// Undistorts `src` into a new image of `view`'s size (not zeroed first: see
/// [`band::run_new`]).
pub(crate) fn undistort_new(
    model: &Camera,
    view: &View,
    projection: Projection,
    src: ImageRef<'_>,
    opts: &SampleOptions,
) -> Result<ImageBuf> {
    with_view_map(model, view, projection, |map| {
        band::run_new(src, map, view.width, view.height, opts)
    })
}

/// `f` of the band map that computes `view`'s source coordinates through `model` per band.
fn with_view_map<R>(
    model: &Camera,
    view: &View,
    projection: Projection,
    f: impl FnOnce(&Map<'_>) -> R,
) -> R {
    let proj = model.projector();
    let mapper = Mapper::new(&proj, view, projection);
    f(&Map::View(&mapper))
}

/// Samples `src` through the LUT entries `map` (`out`'s size, row-major) into `out`, the native remap
/// (also the frame loop's LUT mode with a reused output).
pub(crate) fn remap_into(
    src: ImageRef<'_>,
    map: &[[f32; 2]],
    opts: &SampleOptions,
    out: &mut ImageBuf,
) {
    let width = out.width as usize;
    band::run(src, &Map::Table(map), width, opts, out);
}
