//! The standard benchmark workloads, defined once: `omniwarp bench`, the criterion benches
//! (`benches/kernels.rs`) and the frame-loop example (`examples/frame_loop_bench.rs`) time
//! the very same work.
//!
//! Each size uses the bundled 185° lens scaled so that its image circle fills the frame's
//! height ([`model`]), a deterministic noise image ([`image()`]: incompressible, so nothing is
//! faster than it should be) and the toolbox's sf = 4 perspective view of the same size.
//!
//! ```
//! use omniwarp::workloads::Workloads;
//! use omniwarp::Engine;
//! let engine = Engine::Native;
//! let data = Workloads::new(&engine, 64, 48)?;
//! for w in data.list(&engine) {
//!     (w.run)()?; // time this
//!     assert!(!w.name.is_empty());
//! }
//! # Ok::<(), omniwarp::Error>(())
//! ```

use crate::camera::{Camera, OcamCoeffs, OcamModel, Pinhole};
use crate::error::Result;
use crate::image::{Border, ImageBuf, Interp, PixelFormat, RemapLut, SampleOptions};
use crate::lie::SO3;
use crate::view::{Projection, View};

use super::Engine;

/// The bundled 185° lens scaled so that its image circle fills a `w` x `h` frame's height,
/// centred: the calibration of each standard workload.
pub fn model(w: u32, h: u32) -> Result<OcamModel> {
    let sample = crate::assets::sample_model();
    let m = sample.scaled(f64::from(h) / f64::from(sample.height), w, h)?;
    let yc = m.yc + (f64::from(w) - f64::from(h)) / 2.0;
    OcamModel::new(OcamCoeffs {
        yc,
        ..m.into_coeffs()
    })
}

/// A deterministic noise image (xorshift bytes; incompressible, so nothing is faster than it
/// should be).
pub fn image(w: u32, h: u32, format: PixelFormat) -> Result<ImageBuf> {
    let mut img = ImageBuf::new(w, h, format)?;
    let mut x = 0x9e37_79b9_7f4a_7c15u64;
    for b in img.data.iter_mut() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *b = (x >> 24) as u8;
    }
    Ok(img)
}

/// The view of the standard workloads: the toolbox's sf = 4 perspective view, `w` x `h`.
pub fn view(w: u32, h: u32) -> Result<View> {
    View::perspective_sf(4.0, w, h)
}

/// The frame-loop workload's view: a 90° pinhole of `w` x `h` (the example turns it every
/// frame).
pub fn frame_loop_view(w: u32, h: u32) -> Result<View> {
    View::pinhole(Pinhole::from_hfov(w, h, 90f64.to_radians())?, w, h)
}

/// The bicubic sampling of the standard workloads (constant zero border).
pub fn bicubic() -> SampleOptions {
    SampleOptions {
        interp: Interp::Bicubic,
        border: Border::Constant,
        ..Default::default()
    }
}

/// The data of one size's workloads on one engine.
#[derive(Debug, Clone)]
pub struct Workloads {
    /// The calibration ([`model`]).
    pub model: Camera,
    /// The output view ([`view`]).
    pub view: View,
    /// An RGBA8 noise source image.
    pub rgba: ImageBuf,
    /// A Gray8 noise source image.
    pub gray: ImageBuf,
    /// The view's invpol LUT, computed on the engine the data was made for.
    pub lut: RemapLut,
}

/// One workload: its name and variant (as `omniwarp bench` prints them) and the call to time.
pub struct Workload<'a> {
    /// The operation: `unproject`, `lut`, `remap` or `undistort`.
    pub name: &'static str,
    /// What varies: projection, pixel format, interpolation.
    pub variant: &'static str,
    /// One call of the operation (its result dropped).
    pub run: Box<dyn Fn() -> Result<()> + 'a>,
}

impl std::fmt::Debug for Workload<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Workload({} {})", self.name, self.variant)
    }
}

impl Workloads {
    /// The `w` x `h` workloads' data, with the LUT computed on `engine`.
    pub fn new(engine: &Engine, w: u32, h: u32) -> Result<Self> {
        let model = Camera::from(model(w, h)?);
        let view = view(w, h)?;
        let lut = engine.lut(&model, &view, Projection::Invpol)?;
        Ok(Workloads {
            rgba: image(w, h, PixelFormat::Rgba8)?,
            gray: image(w, h, PixelFormat::Gray8)?,
            model,
            view,
            lut,
        })
    }

    /// The standard workloads on `engine`, in `omniwarp bench`'s order: unproject; lut invpol,
    /// exact; remap rgba8 / gray8, bilinear / bicubic; fused undistortion rgba8 bilinear.
    pub fn list<'a>(&'a self, engine: &'a Engine) -> Vec<Workload<'a>> {
        let (model, view, lut) = (&self.model, &self.view, &self.lut);
        let remap = |variant, src: &'a ImageBuf, opts: SampleOptions| Workload {
            name: "remap",
            variant,
            run: Box::new(move || engine.remap(src, lut, &opts, None).map(drop)),
        };
        let lut_of = |variant, projection| Workload {
            name: "lut",
            variant,
            run: Box::new(move || engine.lut(model, view, projection).map(drop)),
        };
        let bilinear = SampleOptions::default();
        vec![
            Workload {
                name: "unproject",
                variant: "rays",
                run: Box::new(move || engine.unproject(model, &SO3::identity()).map(drop)),
            },
            lut_of("invpol", Projection::Invpol),
            lut_of("exact", Projection::Exact),
            remap("rgba8 bilinear", &self.rgba, bilinear),
            remap("gray8 bilinear", &self.gray, bilinear),
            remap("rgba8 bicubic", &self.rgba, bicubic()),
            remap("gray8 bicubic", &self.gray, bicubic()),
            Workload {
                name: "undistort",
                variant: "fused rgba8 bilinear",
                run: Box::new(move || {
                    let rgba = &self.rgba;
                    engine
                        .undistort(model, view, Projection::Invpol, rgba, &bilinear)
                        .map(drop)
                }),
            },
        ]
    }
}
