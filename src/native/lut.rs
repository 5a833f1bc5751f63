//! The native LUT: every view kind and both projections, rows in parallel.

use rayon::prelude::*;

use crate::camera::ocam::ExactInverse;
use crate::camera::OcamModel;
use crate::error::Result;
use crate::image::{RemapLut, NO_SOURCE};
use crate::view::{Projection, View};

use super::band::BAND_ROWS;

/// Maps output pixels of one view to fisheye pixels, a band of rows at a time.
pub(crate) struct Mapper<'a> {
    model: &'a OcamModel,
    exact: &'a ExactInverse<'a>,
    view: &'a View,
    projection: Projection,
}

impl<'a> Mapper<'a> {
    /// A mapper of a validated `model`; `exact` must be `model.exact_inverse()`.
    pub(crate) fn new(
        model: &'a OcamModel,
        exact: &'a ExactInverse<'a>,
        view: &'a View,
        projection: Projection,
    ) -> Self {
        Mapper {
            model,
            exact,
            view,
            projection,
        }
    }

    /// The (col, row) of output rows `row0..` into `out` (whole rows of the view's width).
    pub(crate) fn rows(&self, row0: usize, out: &mut [[f32; 2]]) {
        let w = self.view.width as usize;
        for (k, row) in out.chunks_exact_mut(w).enumerate() {
            let i = (row0 + k) as f64;
            for (j, o) in row.iter_mut().enumerate() {
                *o = self
                    .view
                    .source(self.model, self.exact, self.projection, i, j as f64)
                    .map_or([NO_SOURCE; 2], |p| [p.x as f32, p.y as f32]);
            }
        }
    }
}

/// The remap LUT of `view`, as [`crate::cpu::lut`] (same errors), on every core.
pub fn lut(model: &OcamModel, view: &View, projection: Projection) -> Result<RemapLut> {
    model.validate()?;
    crate::image::check_size("output size", view.width, view.height)?;
    let exact = model.exact_inverse();
    let mapper = Mapper::new(model, &exact, view, projection);
    let w = view.width as usize;
    let mut map = vec![[0.0f32; 2]; w * view.height as usize];
    map.par_chunks_mut(w * BAND_ROWS)
        .enumerate()
        .for_each(|(b, band)| mapper.rows(b * BAND_ROWS, band));
    RemapLut::new(view.width, view.height, map)
}
