//! One LUT, many images: [`PreparedLut`], a remap LUT checked once against its source's
//! size, and the tables derived from it that make every later remap cheaper.
//!
//! A remap through an external LUT (OpenCV's `cv2.remap` with float maps, `omniwarp remap
//! --lut`) reads 8 bytes of LUT per output pixel every call. Where the same LUT serves many
//! images of one size (video, a batch), some of that work depends
//! on the LUT alone and can be done once, as OpenCV's `convertMaps` does for its 16SC2 maps,
//! but without giving up any exactness:
//!
//! - **Nearest**: the texel each output pixel copies, as one 32-bit index y * width + x
//!   (4 bytes per pixel, half the LUT's). The native engine's nearest remap then reads the
//!   index and copies the texel; it reads the LUT's point only where the point lies outside
//!   the source's pixel centres (or has none), where the border decides. The result is the
//!   one-shot remap's, byte for byte, for every format and border.
//! - **Area** ([`Interp::Area`]): which output pixels' footprints minify, and each one's box
//!   (the footprint's Jacobian from the LUT's differences, its axes and its samples), under
//!   one footprint bound (that of the remap or `prepare` that builds it; remaps with another
//!   bound decide per pixel as the one-shot remap does). A remap then samples bilinear and the listed boxes
//!   only: where the view does not minify, bilinear's work and nothing else. The same bytes
//!   as the one-shot remap. At most 32 bytes per output pixel (4x the LUT), only for the
//!   pixels that minify (and 24 per row); where that memory cannot be had, remaps go
//!   through the LUT.
//!
//! A table is built by the second remap that can use it (the first goes through the LUT: a
//! LUT that serves one image gains nothing from a table), or at once by
//! [`PreparedLut::prepare`]; it is kept for the LUT's life and shared by clones;
//! [`PreparedLut::table_bytes`] says what they hold. The f64 reference and the GPU remap through the LUT itself.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

use crate::error::{Error, Result};
use crate::image::{ImageRef, Interp, RemapLut, SampleOptions};
use crate::native::AreaTable;

/// A LUT prepared for many remaps of sources of one size: what depends on the LUT alone (on
/// the native engine a nearest texel index per output pixel, 4 bytes instead of the LUT's 8,
/// and the area filter's decisions, up to 32 bytes per minified pixel) is built once, by the
/// second remap that can use it or by [`PreparedLut::prepare`];
/// [`Engine::remap_prepared`](crate::Engine::remap_prepared) through it gives
/// [`Engine::remap`](crate::Engine::remap)'s bytes.
///
/// ```
/// use omniwarp::{Engine, ImageBuf, Interp, PixelFormat, PreparedLut, RemapLut, SampleOptions};
/// // A 2x2 output reading a 4x4 source at (3, 0), (0, 3), (1.4, 1.6) and outside.
/// let lut = RemapLut::new(2, 2, vec![[3.0, 0.0], [0.0, 3.0], [1.4, 1.6], [-5.0, 0.0]])?;
/// let prepared = PreparedLut::new(lut, 4, 4)?;
/// let src = ImageBuf::from_bytes(4, 4, PixelFormat::Gray8, (0..16).collect())?;
/// let opts = SampleOptions { interp: Interp::Nearest, ..Default::default() };
/// let out = Engine::Native.remap_prepared(&src, &prepared, &opts, None)?;
/// assert_eq!(out.data, vec![3, 12, 9, 0]); // the last one outside: the fill
/// // The same bytes as the one-shot remap through the LUT.
/// assert_eq!(out, Engine::Native.remap(&src, prepared.lut(), &opts, None)?);
/// # Ok::<(), omniwarp::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct PreparedLut {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    lut: RemapLut,
    source: (u32, u32),
    /// The nearest texel of every entry (`crate::native` builds and reads it); `None` where
    /// the source has too many texels for a 32-bit index.
    nearest: OnceLock<Option<Vec<u32>>>,
    /// The area filter's decisions under the bound of the remap (or `prepare`) that built
    /// it; `None` where its memory could not be had.
    area: OnceLock<Option<AreaTable>>,
    /// Whether a remap could have used the nearest / area table and found none: the next
    /// one builds it (a LUT that serves one image gains nothing from a table).
    nearest_asked: AtomicBool,
    area_asked: AtomicBool,
}

impl PreparedLut {
    /// `lut` for sources of `source_width` x `source_height`: checks both sizes (and the
    /// LUT's length); derives nothing yet.
    pub fn new(lut: RemapLut, source_width: u32, source_height: u32) -> Result<Self> {
        super::contract::check_lut(&lut)?;
        crate::image::check_size("source size", source_width, source_height)?;
        Ok(PreparedLut {
            inner: Arc::new(Inner {
                lut,
                source: (source_width, source_height),
                nearest: OnceLock::new(),
                area: OnceLock::new(),
                nearest_asked: AtomicBool::new(false),
                area_asked: AtomicBool::new(false),
            }),
        })
    }

    /// The LUT.
    pub fn lut(&self) -> &RemapLut {
        &self.inner.lut
    }

    /// The source size the LUT is prepared for: (width, height).
    pub fn source_size(&self) -> (u32, u32) {
        self.inner.source
    }

    /// Builds now what remaps with `opts` use (the nearest table for [`Interp::Nearest`], the
    /// area table for [`Interp::Area`] under `opts.max_footprint`; nothing for the others),
    /// instead of on the second such remap. An error only where a table's memory cannot be had.
    pub fn prepare(&self, opts: &SampleOptions) -> Result<()> {
        match opts.interp {
            Interp::Nearest => {
                let _ = self.nearest(true);
            }
            Interp::Area => {
                self.area(opts.max_footprint, true)?;
            }
            _ => {}
        }
        Ok(())
    }

    /// The bytes the derived tables hold now (0 before the first one is built).
    pub fn table_bytes(&self) -> usize {
        let nearest = self
            .inner
            .nearest
            .get()
            .and_then(Option::as_ref)
            .map_or(0, |t| std::mem::size_of_val(t.as_slice()));
        let area = self.inner.area.get().and_then(Option::as_ref);
        nearest + area.map_or(0, AreaTable::bytes)
    }

    /// The area table under `max_footprint`, built now (under that bound) where `build` or
    /// where an earlier call found none; `None` where it is not built yet, was built under
    /// another bound, or could not be had (the error, once: later calls find `None`).
    ///
    /// Built outside the `OnceLock`'s initialiser: the build runs on rayon's threads, and a
    /// thread waiting in it may steal another remap through this LUT, which must not find the
    /// lock held by its own thread (a deadlock). Two threads may so both build it; one keeps
    /// its table.
    pub(crate) fn area(&self, max_footprint: f64, build: bool) -> Result<Option<&AreaTable>> {
        let max = max_footprint as f32;
        let table = match self.inner.area.get() {
            Some(t) => t.as_ref(),
            None if !build && !self.inner.area_asked.swap(true, Ordering::Relaxed) => {
                return Ok(None)
            }
            None => {
                let l = &self.inner.lut;
                match crate::native::area_table(&l.map, l.width as usize, max) {
                    Ok(t) => self.inner.area.get_or_init(|| Some(t)).as_ref(),
                    Err(e) => {
                        let _ = self.inner.area.set(None);
                        return Err(e);
                    }
                }
            }
        };
        Ok(table.filter(|t| t.max == max))
    }

    /// The nearest table, built now where `build` or where an earlier call found none.
    pub(crate) fn nearest(&self, build: bool) -> Option<&[u32]> {
        if self.inner.nearest.get().is_none()
            && !build
            && !self.inner.nearest_asked.swap(true, Ordering::Relaxed)
        {
            return None;
        }
        if let Some(t) = self.inner.nearest.get() {
            return t.as_deref();
        }
        // Built outside the initialiser, as the area table (see `area`).
        let (w, h) = self.inner.source;
        let t = crate::native::nearest_table(&self.inner.lut.map, w, h);
        self.inner.nearest.get_or_init(|| t).as_deref()
    }

    /// Checks that `src` has the size the LUT is prepared for.
    pub(crate) fn check_source(&self, src: ImageRef<'_>) -> Result<()> {
        let (w, h) = self.inner.source;
        if (src.width, src.height) != (w, h) {
            return Err(Error::param(
                "source image",
                format!(
                    "the image is {}x{} but the LUT is prepared for {w}x{h} sources",
                    src.width, src.height
                ),
            ));
        }
        Ok(())
    }
}
