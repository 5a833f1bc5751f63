//! One view, many images: [`Undistorter`], the plan that checks a camera, a view and the
//! sampling once and then undistorts every image of that camera.

use std::sync::{Arc, OnceLock};

use crate::camera::Camera;
use crate::error::{Error, Result};
use crate::image::{ImageBuf, ImageRef, PixelFormat, RemapLut, SampleOptions};
use crate::view::{Projection, View};

use super::{Engine, PreparedLut};

/// How an [`Undistorter`] turns an image into its view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Strategy {
    /// The fused kernel: the mapping computed per pixel with every image, no LUT in memory
    /// (on a GPU this costs less than uploading an 8-byte-per-pixel LUT would).
    Fused,
    /// The view's LUT computed once, then every image only resampled through it (on the CPU
    /// engines the mapping costs more than the sampling, so this is the faster one).
    CachedLut,
}

impl Strategy {
    /// The faster strategy for many images on `engine`: [`Strategy::Fused`] on a GPU,
    /// [`Strategy::CachedLut`] on the CPU engines.
    pub fn for_engine(engine: &Engine) -> Strategy {
        if engine.is_gpu() {
            Strategy::Fused
        } else {
            Strategy::CachedLut
        }
    }
}

/// One camera, one view and one set of sampling options on one [`Engine`], for many images.
///
/// [`Undistorter::new`] checks the model, the view and the options once; [`Undistorter::run`]
/// then only checks that each image is one of the camera's (its size and, for the fill, its
/// format). The output of `run` is bit for bit what the one-shot calls give on the same
/// engine: [`Engine::undistort`] for [`Strategy::Fused`], [`Engine::lut`] then
/// [`Engine::remap`] for [`Strategy::CachedLut`] (on the CPU engines the two are the same).
///
/// Clones share the plan (and its LUT) through an [`Arc`], and `run` takes `&self`, so one
/// plan can serve a batch's threads or a service's requests.
///
/// ```
/// use omniwarp::{Engine, ImageBuf, PixelFormat, Projection, SampleOptions, Undistorter, View};
/// let model = omniwarp::assets::sample_camera().scaled(0.05, 80, 80)?;
/// let view = View::perspective_sf(4.0, 32, 24)?;
/// let plan = Undistorter::new(
///     Engine::Native,
///     model,
///     view,
///     Projection::Exact,
///     SampleOptions::default(),
/// )?;
/// for _ in 0..3 {
///     let frame = ImageBuf::new(80, 80, PixelFormat::Rgb8)?;
///     let out = plan.run(&frame)?;
///     assert_eq!((out.width, out.height), (32, 24));
/// }
/// # Ok::<(), omniwarp::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Undistorter {
    inner: Arc<Inner>,
}

#[derive(Debug, Clone)]
struct Inner {
    engine: Engine,
    model: Camera,
    view: View,
    projection: Projection,
    opts: SampleOptions,
    strategy: Strategy,
    /// The view's LUT, prepared for the camera's images ([`PreparedLut`]: a nearest remap
    /// copies texels by index): computed by `new` for [`Strategy::CachedLut`], on the first
    /// [`Undistorter::lut`] call for [`Strategy::Fused`].
    lut: OnceLock<PreparedLut>,
    /// Whether remaps through the cached LUT may build its tables ([`PreparedLut`]).
    tables: bool,
}

impl Undistorter {
    /// A plan with the engine's faster strategy ([`Strategy::for_engine`]). Checks the model,
    /// the view and the options (a finite fill; its range is checked against each image's
    /// format by [`run`](Self::run)); with [`Strategy::CachedLut`] it also computes the LUT.
    pub fn new(
        engine: Engine,
        model: Camera,
        view: View,
        projection: Projection,
        opts: SampleOptions,
    ) -> Result<Self> {
        let strategy = Strategy::for_engine(&engine);
        Self::with_strategy(engine, model, view, projection, opts, strategy)
    }

    /// [`Undistorter::new`] with an explicit strategy.
    pub fn with_strategy(
        engine: Engine,
        model: Camera,
        view: View,
        projection: Projection,
        opts: SampleOptions,
        strategy: Strategy,
    ) -> Result<Self> {
        // The camera is not validated again: a `Camera` is valid by construction.
        view.validate()?;
        // The f32 format takes any finite fill: the check that holds for every format.
        opts.validate(PixelFormat::GrayF32)?;
        let lut = OnceLock::new();
        if strategy == Strategy::CachedLut {
            let prepared = PreparedLut::new(
                engine.lut(&model, &view, projection)?,
                model.width(),
                model.height(),
            )?;
            let _ = lut.set(prepared);
        }
        Ok(Undistorter {
            inner: Arc::new(Inner {
                engine,
                model,
                view,
                projection,
                opts,
                strategy,
                lut,
                tables: true,
            }),
        })
    }

    /// Undistorts `src`, an image of the camera (the calibration's size), into the view.
    pub fn run<'a>(&self, src: impl Into<ImageRef<'a>>) -> Result<ImageBuf> {
        self.run_with(src, &self.inner.opts)
    }

    /// [`run`](Self::run) with other sampling options than the plan's: the mapping (and the
    /// LUT) depends only on the camera, the view and the projection, so one plan serves every
    /// interpolation, border and fill (a service caches one plan per view, not one per
    /// sampling). `opts` is checked against `src`'s format like the plan's own in `run`.
    pub fn run_with<'a>(
        &self,
        src: impl Into<ImageRef<'a>>,
        opts: &SampleOptions,
    ) -> Result<ImageBuf> {
        let src = src.into();
        self.check_size(src)?;
        opts.validate(src.format)?;
        let i = &*self.inner;
        match (i.strategy, i.lut.get()) {
            (Strategy::CachedLut, Some(lut)) if i.tables => {
                i.engine.remap_prepared(src, lut, opts, None)
            }
            (Strategy::CachedLut, Some(lut)) => i.engine.remap(src, lut.lut(), opts, None),
            _ => i
                .engine
                .undistort(&i.model, &i.view, i.projection, src, opts),
        }
    }

    /// Checks that `src` is an image of the camera: the calibration's size, and a format that
    /// the fill value fits (what [`run`](Self::run) checks before any work).
    pub fn check_source<'a>(&self, src: impl Into<ImageRef<'a>>) -> Result<()> {
        let src = src.into();
        self.check_size(src)?;
        self.check_format(src.format)
    }

    /// Checks that `src` has the calibration's size.
    fn check_size(&self, src: ImageRef<'_>) -> Result<()> {
        let m = &self.inner.model;
        if (src.width, src.height) != (m.width(), m.height()) {
            return Err(Error::param(
                "source image",
                format!(
                    "the image is {}x{} but the calibration is for {}x{} images",
                    src.width,
                    src.height,
                    m.width(),
                    m.height()
                ),
            ));
        }
        Ok(())
    }

    /// Checks the fill value against images of `format` (a whole number in the format's range
    /// for 8- and 16-bit formats).
    pub fn check_format(&self, format: PixelFormat) -> Result<()> {
        self.inner.opts.validate(format)
    }

    /// The view's remap LUT: the cached one with [`Strategy::CachedLut`]; with
    /// [`Strategy::Fused`] computed on the first call and kept.
    pub fn lut(&self) -> Result<&RemapLut> {
        Ok(self.prepared_lut()?.lut())
    }

    /// The view's LUT as the [`PreparedLut`] the plan remaps through ([`Undistorter::lut`]'s,
    /// with the tables it has built; [`PreparedLut::table_bytes`] says what they hold).
    pub fn prepared_lut(&self) -> Result<&PreparedLut> {
        let i = &*self.inner;
        if let Some(lut) = i.lut.get() {
            return Ok(lut);
        }
        let lut = i.engine.lut(&i.model, &i.view, i.projection)?;
        let prepared = PreparedLut::new(lut, i.model.width(), i.model.height())?;
        Ok(i.lut.get_or_init(|| prepared))
    }

    /// The plan with its cached LUT's tables allowed or not (allowed by default): a
    /// [`PreparedLut`] builds, by the second remap that can use one, a nearest table (4 bytes
    /// per output pixel) and an area table (up to 32 per pixel), which make later remaps
    /// cheaper and the same bytes. Without them the plan holds its LUT and nothing more (the
    /// service's plan cache, which bounds its memory by the LUTs' bytes, turns them off).
    pub fn with_prepared_tables(mut self, allowed: bool) -> Self {
        Arc::make_mut(&mut self.inner).tables = allowed;
        self
    }

    /// How this plan undistorts.
    pub fn strategy(&self) -> Strategy {
        self.inner.strategy
    }

    /// The engine the plan runs on.
    pub fn engine(&self) -> &Engine {
        &self.inner.engine
    }

    /// The camera.
    pub fn model(&self) -> &Camera {
        &self.inner.model
    }

    /// The output view.
    pub fn view(&self) -> &View {
        &self.inner.view
    }

    /// How rays become fisheye pixels.
    pub fn projection(&self) -> Projection {
        self.inner.projection
    }

    /// The sampling options.
    pub fn options(&self) -> &SampleOptions {
        &self.inner.opts
    }
}
