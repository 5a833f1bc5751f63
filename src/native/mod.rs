//! The native CPU fast path: f32, multi-threaded (rayon over row bands) versions of the LUT,
//! remap and undistortion entry points, for machines whose only GPU is a software one (Mesa's
//! lavapipe) or none at all.
//!
//! The accuracy contract is the GPU kernels': LUT entries within 1e-3 px of the f64 twin
//! (the f64 reference, [`crate::reference`]), 8- and 16-bit samples within 1 level of its remap
//! (the same neighbours, border rules and round-half-up), gray f32 within a small relative
//! bound. Inputs arrive checked by the engine (`crate::engine::contract`).
//!
//! Design: `band` cuts the output into bands of rows, one rayon task each; the mapping is
//! computed in f64 per pixel ([`crate::view::View::source`], the exact projection through an
//! elevation table and Newton steps) and stored in f32; `sample` is the twin's sampler in f32,
//! monomorphised per format and interpolation, with in-image fast paths (8-bit bilinear in fixed
//! point, RGBA8 bilinear and gray8 bicubic in SSE2, 8-bit bilinear and bicubic and nearest
//! texel copies in AVX2) and the twin's border rules elsewhere.

mod area;
mod band;
mod invpol;
mod lens_rows;
mod lut;
mod pages;
mod rig;
mod sample;
#[cfg(target_arch = "x86_64")]
mod simd4;
#[cfg(target_arch = "x86_64")]
mod simd8;
mod texel;
mod undistort;

use band::Map;
use glam::Vec3;
use rayon::prelude::*;

use crate::camera::Camera;
use crate::error::Result;
use crate::image::{ImageBuf, ImageRef, RemapLut, SampleOptions};
use crate::kernels::Kernels;
use crate::lie::SO3;
use crate::rig::{BlendOptions, CameraMap, OutputSurface, RigCamera};
use crate::view::{Projection, View};

pub(crate) use area::{area_table, AreaTable};
pub(crate) use band::nearest_table;
pub(crate) use lut::lut_into;
pub(crate) use undistort::{remap_into, undistort_into};

/// The number of worker threads the native engine uses (rayon's global pool).
pub(crate) fn threads() -> usize {
    rayon::current_num_threads()
}

/// The native CPU path as an engine implementation.
pub(crate) struct Native;

impl Kernels for Native {
    fn name(&self) -> String {
        format!("native CPU (f32, {} threads)", threads())
    }

    fn lut(&self, model: &Camera, view: &View, projection: Projection) -> Result<RemapLut> {
        let mut map = Vec::new();
        lut_into(model, view, projection, &mut map)?;
        RemapLut::new(view.width, view.height, map)
    }

    fn remap(
        &self,
        src: ImageRef<'_>,
        lut: &RemapLut,
        opts: &SampleOptions,
        dst: Option<&ImageBuf>,
    ) -> Result<ImageBuf> {
        match crate::kernels::kept_output(opts, dst) {
            Some(d) => {
                let mut out = d.clone();
                remap_into(src, &lut.map, opts, &mut out);
                Ok(out)
            }
            // A new output, not zeroed first (band::run_new).
            None => band::run_new(src, &Map::Table(&lut.map), lut.width, lut.height, opts),
        }
    }

    fn undistort(
        &self,
        model: &Camera,
        view: &View,
        projection: Projection,
        src: ImageRef<'_>,
        opts: &SampleOptions,
    ) -> Result<ImageBuf> {
        undistort::undistort_new(model, view, projection, src, opts)
    }

    /// The f64 rays stored in f32 like the GPU kernel's, rows in parallel.
    fn unproject(&self, model: &Camera, rotation: &SO3) -> Result<Vec<Vec3>> {
        let r = rotation.matrix();
        let w = model.width() as usize;
        let mut out = vec![Vec3::ZERO; w * model.height() as usize];
        out.par_chunks_mut(w).enumerate().for_each(|(row, line)| {
            for (col, o) in line.iter_mut().enumerate() {
                *o = model
                    .cam2world(row as f64, col as f64)
                    .map_or(Vec3::NAN, |ray| (r * ray).as_vec3());
            }
        });
        Ok(out)
    }

    fn rig_map(
        &self,
        camera: &RigCamera,
        surface: &OutputSurface,
        blend: &BlendOptions,
        projection: Projection,
    ) -> Result<CameraMap> {
        rig::rig_map(camera, surface, blend, projection)
    }
}

/// The native remap through `lut` with tables prepared from it (`crate::engine::PreparedLut`,
/// which decides which apply): nearest copies the texels of `nearest`, area takes its boxes
/// from `area` (built under the options' bound); the bytes of [`Native`]'s remap.
pub(crate) fn remap_with_tables(
    src: ImageRef<'_>,
    lut: &RemapLut,
    nearest: Option<&[u32]>,
    area: Option<&AreaTable>,
    opts: &SampleOptions,
    dst: Option<&ImageBuf>,
) -> Result<ImageBuf> {
    let map = Map::Prepared {
        map: &lut.map,
        nearest,
        area,
    };
    match crate::kernels::kept_output(opts, dst) {
        Some(d) => {
            let mut out = d.clone();
            band::run(src, &map, lut.width as usize, opts, &mut out);
            Ok(out)
        }
        None => band::run_new(src, &map, lut.width, lut.height, opts),
    }
}
