//! One channel sample of each pixel format: load as f32, store rounded half up and clamped
//! (integer formats) or as is (f32), as [`crate::image::quantize`] does.
//!
//! Samplers write into [`Out`] bytes: a new output is not written before they fill it (see
//! [`super::band`]), so they never read it and only ever store initialised values.

use std::mem::MaybeUninit;

/// An output byte, initialised or not; samplers only write it.
pub(crate) type Out = MaybeUninit<u8>;

/// Writes `v` into the first `v.len()` bytes of `d` (panics where `d` is shorter).
#[inline(always)]
pub(crate) fn put(d: &mut [Out], v: &[u8]) {
    let d = &mut d[..v.len()];
    // SAFETY: `d` has `v.len()` bytes (the slice above) that `v` cannot overlap (`d` is a
    // unique borrow); a `u8` is a valid `MaybeUninit<u8>`.
    unsafe { std::ptr::copy_nonoverlapping(v.as_ptr(), d.as_mut_ptr().cast::<u8>(), v.len()) };
}

/// Initialised bytes seen as [`Out`], for a sampler to overwrite.
///
/// # Safety
/// Only initialised values may be written through the result (every sampler of this engine
/// stores initialised values only: `put`, `Texel::store`, SIMD stores of computed vectors).
#[inline(always)]
pub(crate) unsafe fn as_out(d: &mut [u8]) -> &mut [Out] {
    // SAFETY: same layout; the caller keeps the bytes initialised.
    &mut *(d as *mut [u8] as *mut [Out])
}

/// A channel sample type, read from and written to little-endian bytes.
pub(crate) trait Texel: Copy + Send + Sync + 'static {
    /// Bytes per sample.
    const BYTES: usize;
    /// The sample at byte offset `i`.
    fn load(d: &[u8], i: usize) -> f32;
    /// Writes `v` (rounded and clamped for integer formats) at byte offset `i`.
    fn store(d: &mut [Out], i: usize, v: f32);
}

/// 8-bit unsigned samples.
#[derive(Clone, Copy)]
pub(crate) struct U8;
/// 16-bit unsigned little-endian samples.
#[derive(Clone, Copy)]
pub(crate) struct U16;
/// f32 little-endian samples.
#[derive(Clone, Copy)]
pub(crate) struct F32;

// Rounding: `(v + 0.5) as u8` is [`crate::image::quantize`] without a `floor` call (a libm
// call on baseline x86-64): the cast truncates, which is floor for v + 0.5 >= 0, and
// saturates (negative and NaN to 0, large to the maximum), which is the clamp.

impl Texel for U8 {
    const BYTES: usize = 1;
    #[inline(always)]
    fn load(d: &[u8], i: usize) -> f32 {
        f32::from(d[i])
    }
    #[inline(always)]
    fn store(d: &mut [Out], i: usize, v: f32) {
        d[i] = MaybeUninit::new((v + 0.5) as u8);
    }
}

impl Texel for U16 {
    const BYTES: usize = 2;
    #[inline(always)]
    fn load(d: &[u8], i: usize) -> f32 {
        f32::from(u16::from_le_bytes([d[i], d[i + 1]]))
    }
    #[inline(always)]
    fn store(d: &mut [Out], i: usize, v: f32) {
        put(&mut d[i..], &((v + 0.5) as u16).to_le_bytes());
    }
}

impl Texel for F32 {
    const BYTES: usize = 4;
    #[inline(always)]
    fn load(d: &[u8], i: usize) -> f32 {
        f32::from_le_bytes([d[i], d[i + 1], d[i + 2], d[i + 3]])
    }
    #[inline(always)]
    fn store(d: &mut [Out], i: usize, v: f32) {
        put(&mut d[i..], &v.to_le_bytes());
    }
}
