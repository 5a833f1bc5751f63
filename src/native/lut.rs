//! The native LUT: every view kind and both projections, rows in parallel.

use rayon::prelude::*;

use crate::camera::ocam::ExactInverse;
use crate::camera::{Camera, OcamModel, Projector};
use crate::error::Result;
use crate::image::NO_SOURCE;
use crate::view::{Projection, View};

use super::band::{Rows, BAND_ROWS};
use super::invpol::InvpolRows;
use super::lens_rows::LensRows;

/// Cells of the exact projection's table of the sensor radius over the ray elevation
/// theta in [-pi/2, pi/2]: 4096 cells of 7.7e-4 rad, where the linear guess is within about
/// 1e-4 px of the root for the bundled lens, so two Newton steps reach f64 precision.
const EXACT_CELLS: usize = 4096;

/// Newton steps from the table's guess.
const EXACT_NEWTON_STEPS: usize = 2;

/// A cell whose radii differ by more than this fraction of the lens domain holds a jump of
/// the smallest root (a lens whose elevation curve is not monotonic): solved from scratch.
const EXACT_JUMP: f64 = 0.01;

/// The exact inverse as a function of the ray's elevation theta = atan2(z, n) alone: the
/// smallest root rho(theta) of n ss(rho) - z rho on a uniform grid, refined per ray by Newton
/// from the linear guess. Rays whose cell has an invisible end or a jump go to the exact
/// solver itself, so visibility is decided exactly as by the twin.
struct ExactTable {
    rho: Vec<f64>,
    rho_max: f64,
}

impl ExactTable {
    fn new(exact: &ExactInverse<'_>) -> Self {
        let rho = (0..=EXACT_CELLS)
            .map(|k| {
                let theta = Self::theta(k as f64);
                exact
                    .solve_radius(theta.cos(), theta.sin())
                    .unwrap_or(f64::NAN)
            })
            .collect();
        ExactTable {
            rho,
            rho_max: exact.rho_max(),
        }
    }

    fn theta(k: f64) -> f64 {
        let pi = std::f64::consts::PI;
        -pi / 2.0 + pi * k / EXACT_CELLS as f64
    }

    /// The root for a ray with n = |(x, y)| > 0, or `None` to ask the exact solver.
    #[inline]
    fn radius(&self, ss: &[f64], n: f64, z: f64) -> Option<f64> {
        let u = (z.atan2(n) + std::f64::consts::FRAC_PI_2)
            * (EXACT_CELLS as f64 / std::f64::consts::PI);
        let k = (u.floor() as usize).min(EXACT_CELLS - 1);
        let (r0, r1) = (self.rho[k], self.rho[k + 1]);
        if !(r0.is_finite() && r1.is_finite()) || (r1 - r0).abs() > EXACT_JUMP * self.rho_max {
            return None;
        }
        let mut r = r0 + (r1 - r0) * (u - k as f64);
        for _ in 0..EXACT_NEWTON_STEPS {
            let (mut v, mut dv) = (0.0, 0.0);
            for &a in ss.iter().rev() {
                dv = dv * r + v;
                v = v * r + a;
            }
            let d = n * dv - z;
            if d == 0.0 {
                return None;
            }
            r -= (n * v - z * r) / d;
        }
        (r.is_finite() && (0.0..=self.rho_max).contains(&r)).then_some(r)
    }
}

/// Maps output pixels of one view to fisheye pixels, a band of rows at a time.
pub(crate) struct Mapper<'a> {
    camera: &'a Projector<'a>,
    view: &'a View,
    projection: Projection,
    /// OCamCalib's exact projection through its table.
    table: Option<(&'a OcamModel, ExactTable)>,
    /// The f32 row passes, for invpol perspective views.
    fast: Option<InvpolRows>,
    /// The f32 row passes of kb4 and double-sphere perspective views.
    lens_fast: Option<LensRows>,
}

impl<'a> Mapper<'a> {
    /// A mapper of `camera` (its projector).
    pub(crate) fn new(camera: &'a Projector<'a>, view: &'a View, projection: Projection) -> Self {
        let ocam = camera.camera().ocam();
        let table = match (ocam, camera.ocam_exact()) {
            (Some(m), Some(exact)) if projection == Projection::Exact => {
                Some((m, ExactTable::new(exact)))
            }
            _ => None,
        };
        let fast = ocam
            .filter(|_| projection == Projection::Invpol)
            .and_then(|m| InvpolRows::new(m, view));
        let lens_fast = LensRows::new(camera.camera(), view);
        Mapper {
            fast,
            lens_fast,
            camera,
            view,
            projection,
            table,
        }
    }

    /// [`View::source`], with the exact projection through the table.
    #[inline]
    fn source(&self, row: f64, col: f64) -> Option<glam::DVec2> {
        if let (Some((model, table)), Some(p)) = (&self.table, self.view.ray(row, col)) {
            let n = (p.x * p.x + p.y * p.y).sqrt();
            if n > 0.0 && p.is_finite() {
                if let Some(rho) = table.radius(&model.ss, n, p.z) {
                    let s = rho / n;
                    let px = model.affine(p.x * s, p.y * s);
                    return Some(glam::DVec2::new(px.y, px.x));
                }
            }
        }
        self.view.source(self.camera, self.projection, row, col)
    }
}

impl Rows for Mapper<'_> {
    /// The (col, row) of output rows `row0..` into `out` (whole rows of the view's width).
    fn rows(&self, row0: usize, out: &mut [[f32; 2]]) {
        let w = self.view.width as usize;
        if let Some(fast) = &self.fast {
            fast.rows(row0, w, out);
            return;
        }
        if let Some(fast) = &self.lens_fast {
            fast.rows(row0, w, out);
            return;
        }
        for (k, row) in out.chunks_exact_mut(w).enumerate() {
            let i = (row0 + k) as f64;
            for (j, o) in row.iter_mut().enumerate() {
                *o = self
                    .source(i, j as f64)
                    .map_or([NO_SOURCE; 2], |p| [p.x as f32, p.y as f32]);
            }
        }
    }
}

/// The LUT entries of `view` (a validated model, a checked size) into `map`, resized to the
/// view's pixel count: the native LUT (also for callers that reuse the table, e.g. the frame loop);
/// an error only when a new table cannot be allocated.
pub(crate) fn lut_into(
    model: &Camera,
    view: &View,
    projection: Projection,
    map: &mut Vec<[f32; 2]>,
) -> Result<()> {
    let proj = model.projector();
    let mapper = Mapper::new(&proj, view, projection);
    let w = view.width as usize;
    let n = w * view.height as usize;
    if map.len() == n {
        map.par_chunks_mut(w * BAND_ROWS)
            .enumerate()
            .for_each(|(b, band)| mapper.rows(b * BAND_ROWS, band));
        return Ok(());
    }
    // A new table: reserved unwritten, each band zeroed and computed by its thread.
    map.clear();
    super::pages::reserve(map, n, "LUT")?;
    map.spare_capacity_mut()[..n]
        .par_chunks_mut(w * BAND_ROWS)
        .enumerate()
        .for_each(|(b, band)| mapper.rows(b * BAND_ROWS, super::pages::zeroed(band)));
    // SAFETY: every one of the `n` entries was zeroed (then computed) above.
    unsafe { map.set_len(n) };
    Ok(())
}
