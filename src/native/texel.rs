//! One channel sample of each pixel format: load as f32, store rounded half up and clamped
//! (integer formats) or as is (f32), as [`crate::image::quantize`] does.

/// A channel sample type, read from and written to little-endian bytes.
pub(crate) trait Texel: Copy + Send + Sync + 'static {
    /// Bytes per sample.
    const BYTES: usize;
    /// The sample at byte offset `i`.
    fn load(d: &[u8], i: usize) -> f32;
    /// Writes `v` (rounded and clamped for integer formats) at byte offset `i`.
    fn store(d: &mut [u8], i: usize, v: f32);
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
    fn store(d: &mut [u8], i: usize, v: f32) {
        d[i] = (v + 0.5) as u8;
    }
}

impl Texel for U16 {
    const BYTES: usize = 2;
    #[inline(always)]
    fn load(d: &[u8], i: usize) -> f32 {
        f32::from(u16::from_le_bytes([d[i], d[i + 1]]))
    }
    #[inline(always)]
    fn store(d: &mut [u8], i: usize, v: f32) {
        d[i..i + 2].copy_from_slice(&((v + 0.5) as u16).to_le_bytes());
    }
}

impl Texel for F32 {
    const BYTES: usize = 4;
    #[inline(always)]
    fn load(d: &[u8], i: usize) -> f32 {
        f32::from_le_bytes([d[i], d[i + 1], d[i + 2], d[i + 3]])
    }
    #[inline(always)]
    fn store(d: &mut [u8], i: usize, v: f32) {
        d[i..i + 4].copy_from_slice(&v.to_le_bytes());
    }
}
