//! The native CPU fast path: f32, multi-threaded (rayon over row bands) versions of the LUT,
//! remap and undistortion entry points, for machines whose only GPU is a software one (Mesa's
//! lavapipe) or none at all.
//!
//! The accuracy contract is the GPU kernels': LUT entries within 1e-3 px of the f64 twin
//! ([`crate::cpu::lut`]), 8- and 16-bit samples within 1 level of [`crate::cpu::remap`]
//! (the same neighbours, border rules and round-half-up), gray f32 within a small relative
//! bound. Input is validated exactly as by the twins.
//!
//! Design: [`band`] cuts the output into bands of rows, one rayon task each; the mapping is
//! computed in f64 per pixel ([`crate::view::View::source`], the exact projection through an
//! elevation table and Newton steps) and stored in f32; [`sample`] is the twin's sampler in f32,
//! monomorphised per format and interpolation, with in-image fast paths (8-bit bilinear in fixed
//! point, RGBA8 bilinear and gray8 bicubic in SSE2) and the twin's border rules elsewhere.

mod band;
mod invpol;
mod lut;
mod remap;
mod rig;
mod sample;
#[cfg(target_arch = "x86_64")]
mod simd4;
#[cfg(target_arch = "x86_64")]
mod simd8;
mod texel;
mod undistort;
mod unproject;

pub use lut::lut;
pub(crate) use lut::lut_into;
pub use remap::remap;
pub use rig::rig_map;
pub use undistort::undistort;
pub(crate) use undistort::{remap_into, undistort_into};
pub use unproject::unproject_map;

/// The number of worker threads the native backend uses (rayon's global pool).
pub fn threads() -> usize {
    rayon::current_num_threads()
}
