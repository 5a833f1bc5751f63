//! The engine: where per-pixel work runs, as one owning handle.
//!
//! [`Engine`] is the library's single entry point for every per-pixel operation: remap LUTs,
//! sampling, fused undistortion, ray maps, point batches and rig maps. It owns what it needs
//! (the GPU context behind an [`Arc`], so clones are cheap and can cross threads), checks the
//! inputs once (`contract`), and dispatches in one place ([`Engine`]'s one `match`) to one of
//! three implementations of the crate's internal `Kernels` trait:
//!
//! - [`Engine::Gpu`]: the WGSL kernels on a wgpu device;
//! - [`Engine::Native`]: the native CPU fast path (f32, SIMD, every core), within the GPU
//!   kernels' accuracy contract;
//! - [`Engine::Reference`]: the f64 twin of every kernel, the test oracle (slow, exact).
//!
//! ```
//! use omniwarp::{Engine, Projection, View};
//! let model = omniwarp::assets::sample_camera().scaled(0.05, 80, 80)?;
//! let view = View::perspective_sf(4.0, 32, 24)?;
//! let lut = Engine::Native.lut(&model, &view, Projection::Exact)?;
//! assert_eq!((lut.width, lut.height), (32, 24));
//! # Ok::<(), omniwarp::Error>(())
//! ```

pub mod batch;
pub(crate) mod contract;
mod plan;
mod prepared;
mod rig;
pub mod workloads;

pub use plan::{Strategy, Undistorter};
pub use prepared::PreparedLut;

#[cfg(feature = "gpu")]
use std::sync::Arc;

use glam::{DVec2, DVec3, Vec3};

use crate::camera::{Axes, Camera};
use crate::error::Result;
#[cfg(feature = "gpu")]
use crate::gpu::{GpuContext, GpuOptions};
use crate::image::{ImageBuf, ImageRef, Interp, RemapLut, SampleOptions};
use crate::kernels::Kernels;
use crate::lie::SO3;
use crate::rig::{BlendOptions, CameraMap, OutputSurface, RigCamera};
use crate::view::{Projection, View};

/// Where per-pixel work runs (see the [module docs](self)).
#[derive(Debug, Clone)]
pub enum Engine {
    /// The WGSL kernels on a wgpu device (with the `gpu` feature).
    #[cfg(feature = "gpu")]
    Gpu(Arc<GpuContext>),
    /// The native CPU fast path: f32 on every core, within the GPU kernels' accuracy
    /// contract; the choice when the only GPU is a software one.
    Native,
    /// The f64 twin of every kernel ([`crate::reference`]): the test oracle, exact but slow.
    Reference,
}

/// Which engine to open: the spellings of the CLI's `--backend` (`auto`, `gpu`, `native`,
/// and `cpu` for the f64 reference).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EngineChoice {
    /// A hardware GPU when there is one, else the native CPU path ([`Engine::auto`]).
    #[default]
    Auto,
    /// A GPU, software adapters (Mesa's lavapipe) included; an error when there is none.
    Gpu,
    /// The native CPU fast path.
    Native,
    /// The f64 reference (`cpu` on the command line).
    Reference,
}

crate::names::spelled_enum!(EngineChoice, own_from_str, {
    Auto => "auto",
    Gpu => "gpu",
    Reference => "cpu" | "reference",
    Native => "native",
});

impl std::str::FromStr for EngineChoice {
    type Err = crate::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Self::Auto),
            "gpu" => Ok(Self::Gpu),
            "native" => Ok(Self::Native),
            "cpu" | "reference" => Ok(Self::Reference),
            _ => Err(crate::Error::param(
                "engine",
                format!(
                    "unknown engine '{}' (auto, gpu, native, cpu)",
                    crate::error::clip(s)
                ),
            )),
        }
    }
}

/// What [`Engine::auto_with_reason`] chose, and why it did not take a GPU.
#[derive(Debug)]
pub struct AutoChoice {
    /// The engine chosen.
    pub engine: Engine,
    /// Why no GPU was taken when none could be opened at all (no adapter, driver error);
    /// `None` when a hardware GPU was taken or when the only adapter was a software one
    /// (skipped on purpose: the native path is faster than lavapipe).
    pub no_gpu: Option<crate::Error>,
}

impl Engine {
    /// Today's automatic policy: a hardware GPU when there is one, else [`Engine::Native`]
    /// (a software adapter such as Mesa's lavapipe is skipped: the native path is faster).
    pub fn auto() -> Engine {
        Self::auto_with_reason().engine
    }

    /// [`Engine::auto`], with the reason when no adapter could be opened at all (the CLI
    /// prints it as one warning line).
    #[cfg(feature = "gpu")]
    pub fn auto_with_reason() -> AutoChoice {
        match GpuContext::new(&GpuOptions::default()) {
            Ok(ctx) if ctx.adapter().is_software() => AutoChoice {
                engine: Engine::Native,
                no_gpu: None,
            },
            Ok(ctx) => AutoChoice {
                engine: Engine::Gpu(Arc::new(ctx)),
                no_gpu: None,
            },
            Err(e) => AutoChoice {
                engine: Engine::Native,
                no_gpu: Some(e),
            },
        }
    }

    /// [`Engine::auto`], with the reason when no adapter could be opened at all: without the
    /// `gpu` feature, always [`Engine::Native`] and the reason that there is no GPU support.
    #[cfg(not(feature = "gpu"))]
    pub fn auto_with_reason() -> AutoChoice {
        AutoChoice {
            engine: Engine::Native,
            no_gpu: Some(no_gpu_support()),
        }
    }

    /// A GPU engine on the default adapter (software adapters included); without the `gpu`
    /// feature an [`Error::Gpu`](crate::Error::Gpu) of kind
    /// [`NoAdapter`](crate::error::GpuErrorKind::NoAdapter).
    pub fn gpu() -> Result<Engine> {
        #[cfg(feature = "gpu")]
        return Self::gpu_with(&GpuOptions::default());
        #[cfg(not(feature = "gpu"))]
        Err(no_gpu_support())
    }

    /// A GPU engine with explicit options (adapter choice, limits).
    #[cfg(feature = "gpu")]
    pub fn gpu_with(opts: &GpuOptions) -> Result<Engine> {
        Ok(Engine::Gpu(Arc::new(GpuContext::new(opts)?)))
    }

    /// Opens the engine `choice` names.
    pub fn open(choice: EngineChoice) -> Result<Engine> {
        Self::open_with_reason(choice).map(|c| c.engine)
    }

    /// Opens the engine `choice` names, saying (for [`EngineChoice::Auto`]) why no GPU was
    /// taken when none could be opened at all, as [`Engine::auto_with_reason`]; the other
    /// choices give the engine or the error, with `no_gpu` `None`.
    ///
    /// ```
    /// use omniwarp::engine::{Engine, EngineChoice};
    /// let opened = Engine::open_with_reason(EngineChoice::Native)?;
    /// assert!(matches!(opened.engine, Engine::Native) && opened.no_gpu.is_none());
    /// # Ok::<(), omniwarp::Error>(())
    /// ```
    pub fn open_with_reason(choice: EngineChoice) -> Result<AutoChoice> {
        let engine = match choice {
            EngineChoice::Auto => return Ok(Self::auto_with_reason()),
            EngineChoice::Gpu => Self::gpu()?,
            EngineChoice::Native => Engine::Native,
            EngineChoice::Reference => Engine::Reference,
        };
        Ok(AutoChoice {
            engine,
            no_gpu: None,
        })
    }

    /// A short name for messages: the adapter, or which CPU path.
    pub fn name(&self) -> String {
        self.kernels().name()
    }

    /// Whether this is a GPU engine (false in a build without the `gpu` feature).
    pub fn is_gpu(&self) -> bool {
        match self {
            #[cfg(feature = "gpu")]
            Engine::Gpu(_) => true,
            _ => false,
        }
    }

    /// The GPU context, for a GPU engine.
    #[cfg(feature = "gpu")]
    pub fn gpu_context(&self) -> Option<&GpuContext> {
        match self {
            Engine::Gpu(ctx) => Some(ctx),
            _ => None,
        }
    }

    /// The implementation behind this engine: the one dispatch site of every op.
    fn kernels(&self) -> &dyn Kernels {
        match self {
            #[cfg(feature = "gpu")]
            Engine::Gpu(ctx) => &**ctx,
            Engine::Native => &crate::native::Native,
            Engine::Reference => &crate::reference::Reference,
        }
    }

    /// The remap LUT of `view`: for every output pixel, the fisheye (col, row) it shows.
    pub fn lut(&self, model: &Camera, view: &View, projection: Projection) -> Result<RemapLut> {
        contract::lut(view)?;
        self.kernels().lut(model, view, projection)
    }

    /// Samples `src` through `lut` (`dst` is the starting destination for transparent borders).
    ///
    /// ```
    /// use omniwarp::image::{ImageBuf, PixelFormat, RemapLut, SampleOptions};
    /// let src = ImageBuf::from_bytes(2, 1, PixelFormat::Gray8, vec![10, 20])?;
    /// let lut = RemapLut::new(1, 1, vec![[0.25, 0.0]])?;
    /// let out = omniwarp::Engine::Reference.remap(&src, &lut, &SampleOptions::default(), None)?;
    /// assert_eq!(out.data, vec![13]); // 10 + 0.25 * 10 = 12.5, rounded half up
    /// # Ok::<(), omniwarp::Error>(())
    /// ```
    pub fn remap<'a>(
        &self,
        src: impl Into<ImageRef<'a>>,
        lut: &RemapLut,
        opts: &SampleOptions,
        dst: Option<&ImageBuf>,
    ) -> Result<ImageBuf> {
        let src = src.into();
        contract::remap(src, lut, opts, dst)?;
        self.kernels().remap(src, lut, opts, dst)
    }

    /// [`Engine::remap`] through a [`PreparedLut`]: the same output, byte for byte; on the
    /// native engine nearest sampling copies the texels of the LUT's nearest table (4 bytes
    /// per output pixel read instead of the LUT's 8; built by the second such call, see
    /// [`PreparedLut`]). `src` must have the size the LUT was prepared for.
    ///
    /// ```
    /// use omniwarp::{Engine, ImageBuf, Interp, PixelFormat, PreparedLut, RemapLut, SampleOptions};
    /// let lut = RemapLut::new(2, 1, vec![[0.0, 0.0], [1.0, 0.0]])?;
    /// let prepared = PreparedLut::new(lut, 2, 1)?;
    /// let src = ImageBuf::from_bytes(2, 1, PixelFormat::Gray8, vec![10, 20])?;
    /// let opts = SampleOptions { interp: Interp::Nearest, ..Default::default() };
    /// assert_eq!(Engine::Native.remap_prepared(&src, &prepared, &opts, None)?.data, vec![10, 20]);
    /// // A source of another size is refused.
    /// let other = ImageBuf::new(3, 1, PixelFormat::Gray8)?;
    /// assert!(Engine::Native.remap_prepared(&other, &prepared, &opts, None).is_err());
    /// # Ok::<(), omniwarp::Error>(())
    /// ```
    pub fn remap_prepared<'a>(
        &self,
        src: impl Into<ImageRef<'a>>,
        lut: &PreparedLut,
        opts: &SampleOptions,
        dst: Option<&ImageBuf>,
    ) -> Result<ImageBuf> {
        let src = src.into();
        lut.check_source(src)?;
        contract::remap(src, lut.lut(), opts, dst)?;
        // The native engine reads the tables that apply; the others remap through the LUT.
        let tables = match (self, opts.interp) {
            (Engine::Native, Interp::Nearest) => Some((lut.nearest(false), None)),
            // Without the area table's memory (an error once), through the LUT.
            (Engine::Native, Interp::Area) => {
                Some((None, lut.area(opts.max_footprint, false).ok().flatten()))
            }
            _ => None,
        };
        match tables {
            Some((nearest, area)) if nearest.is_some() || area.is_some() => {
                crate::native::remap_with_tables(src, lut.lut(), nearest, area, opts, dst)
            }
            _ => self.kernels().remap(src, lut.lut(), opts, dst),
        }
    }

    /// Undistorts `src` into `view`: on the GPU the fused kernel (mapping computed per pixel,
    /// no LUT in memory), natively the mapping per band of rows then its sampling (in cache),
    /// on the f64 reference the LUT then the remap.
    pub fn undistort<'a>(
        &self,
        model: &Camera,
        view: &View,
        projection: Projection,
        src: impl Into<ImageRef<'a>>,
        opts: &SampleOptions,
    ) -> Result<ImageBuf> {
        let src = src.into();
        contract::undistort(view, src, opts)?;
        self.kernels().undistort(model, view, projection, src, opts)
    }

    /// The unit ray of every fisheye pixel, rotated by `rotation` (row-major, width x height).
    pub fn unproject(&self, model: &Camera, rotation: &SO3) -> Result<Vec<Vec3>> {
        // No input check: a `Camera` is valid by construction.
        self.kernels().unproject(model, rotation)
    }

    /// cam2world for a batch of pixels (row, col): unit rays, `None` where the model has no
    /// ray (OCamCalib has one for every pixel). The GPU computes in f32; the CPU engines in
    /// f64 (OCamCalib bit for bit the toolbox).
    pub fn cam2world(&self, model: &Camera, pixels: &[DVec2]) -> Result<Vec<Option<DVec3>>> {
        // No input check: a `Camera` is valid by construction.
        self.kernels().cam2world(model, pixels)
    }

    /// world2cam for a batch of rays (any scale): pixels (row, col), `None` where the exact
    /// projection finds that the lens cannot see the ray. The GPU computes in f32; the CPU
    /// engines in f64 (the invpol projection bit for bit the toolbox).
    pub fn world2cam(
        &self,
        model: &Camera,
        rays: &[DVec3],
        projection: Projection,
    ) -> Result<Vec<Option<DVec2>>> {
        // No input check: a `Camera` is valid by construction.
        self.kernels().world2cam(model, rays, projection)
    }

    /// [`Engine::cam2world`] with the pixels and rays in `axes`: with [`Axes::Opencv`] the
    /// pixels are (u, v) = (col, row) and the unit rays are in OpenCV camera axes (x right, y
    /// down, z forward), as [`Camera::unproject_cv`] (on the CPU engines equal to it bit for
    /// bit: the axes are changed by swaps and a sign, exactly).
    ///
    /// ```
    /// use glam::DVec2;
    /// use omniwarp::camera::Axes;
    /// let model = omniwarp::Camera::from(omniwarp::assets::sample_model());
    /// let uv = DVec2::new(900.0, 700.0);
    /// let rays = omniwarp::Engine::Reference.cam2world_in(&model, &[uv], Axes::Opencv)?;
    /// assert_eq!(rays[0], model.unproject_cv(uv));
    /// # Ok::<(), omniwarp::Error>(())
    /// ```
    pub fn cam2world_in(
        &self,
        model: &Camera,
        pixels: &[DVec2],
        axes: Axes,
    ) -> Result<Vec<Option<DVec3>>> {
        let rc: Vec<DVec2> = pixels.iter().map(|&p| axes.pixel_to_rc(p)).collect();
        let rays = self.cam2world(model, &rc)?;
        Ok(rays
            .into_iter()
            .map(|r| r.map(|r| axes.from_library(r)))
            .collect())
    }

    /// [`Engine::world2cam`] with the points and pixels in `axes`: with [`Axes::Opencv`] the
    /// points are in OpenCV camera axes (any scale) and the pixels (u, v) = (col, row); with
    /// [`Projection::Exact`] as [`Camera::project_cv`] (bit for bit on the CPU engines).
    pub fn world2cam_in(
        &self,
        model: &Camera,
        points: &[DVec3],
        projection: Projection,
        axes: Axes,
    ) -> Result<Vec<Option<DVec2>>> {
        let rays: Vec<DVec3> = points.iter().map(|&p| axes.to_library(p)).collect();
        let px = self.world2cam(model, &rays, projection)?;
        Ok(px
            .into_iter()
            .map(|p| p.map(|p| axes.rc_to_pixel(p)))
            .collect())
    }

    /// The map of a rig `camera` onto `surface`: per output pixel the camera's (col, row) and
    /// its blend weight.
    pub fn rig_map(
        &self,
        camera: &RigCamera,
        surface: &OutputSurface,
        blend: &BlendOptions,
        projection: Projection,
    ) -> Result<CameraMap> {
        contract::rig_map(surface, blend)?;
        self.kernels().rig_map(camera, surface, blend, projection)
    }

    /// The number of output tiles (row bands) [`Engine::remap`] runs these inputs in on a
    /// GPU engine (it tiles to fit the storage binding limit), for diagnostics and tests;
    /// `None` on the CPU engines.
    pub fn remap_tile_count<'a>(
        &self,
        src: impl Into<ImageRef<'a>>,
        lut: &RemapLut,
        opts: &SampleOptions,
    ) -> Result<Option<usize>> {
        let src = src.into();
        contract::remap(src, lut, opts, None)?;
        match self {
            #[cfg(feature = "gpu")]
            Engine::Gpu(ctx) => crate::gpu::remap_tile_count(ctx, src, lut, opts).map(Some),
            Engine::Native | Engine::Reference => Ok(None),
        }
    }
}

/// The error of asking for a GPU in a build without the `gpu` feature.
#[cfg(not(feature = "gpu"))]
fn no_gpu_support() -> crate::Error {
    crate::Error::gpu(
        crate::error::GpuErrorKind::NoAdapter,
        "adapter",
        "this build of omniwarp has no GPU support (the `gpu` feature is off)",
    )
}

#[cfg(feature = "gpu")]
impl From<GpuContext> for Engine {
    fn from(ctx: GpuContext) -> Self {
        Engine::Gpu(Arc::new(ctx))
    }
}

#[cfg(feature = "gpu")]
impl From<Arc<GpuContext>> for Engine {
    fn from(ctx: Arc<GpuContext>) -> Self {
        Engine::Gpu(ctx)
    }
}
