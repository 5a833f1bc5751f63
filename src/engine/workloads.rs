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
//!
//! [`time`] is `omniwarp bench`'s measurement: one warm-up call, then the median, minimum and
//! maximum of `runs` calls, end to end, and on a GPU the compute passes alone.

use std::path::Path;
use std::time::Instant;

use crate::camera::{
    Camera, DoubleSphere, Eucm, Fov, Kb4, Lens, LensParams, Mei, ModelKind, OcamCoeffs, OcamModel,
    Pinhole, Radtan, Ucm,
};
use crate::error::Result;
use crate::image::{Border, ImageBuf, Interp, PixelFormat, RemapLut, SampleOptions};
use crate::lie::SO3;
use crate::view::{Projection, View};

use super::{Engine, PreparedLut};
use crate::camera::lens::lens_struct;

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

/// The half field of view (radians) the synthetic lenses of [`camera`] reach at the image
/// circle: 92.5° (a 185° lens, as the bundled one), 60° for the pinhole radtan model.
fn half_fov(kind: ModelKind) -> f64 {
    match kind {
        ModelKind::Radtan => 60f64.to_radians(),
        _ => 92.5f64.to_radians(),
    }
}

/// A lens of `kind` for a `w` x `h` frame, centred, whose image circle (the ray
/// 92.5° off axis, 60° for radtan) fills the frame's height: [`model`] for OCamCalib, and for the other
/// models typical parameters of each (kb4 near-equidistant, ds and eucm basalt-like values,
/// radtan barrel 8-coefficient) with the focal length set so. The calibrations of
/// `omniwarp bench --model`.
pub fn camera(kind: ModelKind, w: u32, h: u32) -> Result<Camera> {
    let (cx, cy) = ((f64::from(w) - 1.0) / 2.0, (f64::from(h) - 1.0) / 2.0);
    // The lens at unit focal length, then scaled so that the edge ray lands at h / 2.
    fn edge_radius<L: Lens>(l: &L, theta: f64) -> Result<f64> {
        let lim = l.check()?;
        let p = l
            .project(&lim, glam::DVec3::new(theta.sin(), 0.0, theta.cos()))
            .ok_or_else(|| {
                crate::Error::param("model", "the workload lens does not see its edge")
            })?;
        Ok(p.x - l.principal_point().x)
    }
    // A lens of type `$ty` at unit focal length, centred, with the given other fields; then
    // its focal length set so that the edge ray lands at h / 2.
    macro_rules! lens {
        ($ty:ident { $($rest:tt)* }) => {{
            let mut l = lens_struct!($ty, (w, h, 1.0, 1.0, cx, cy), { $($rest)* });
            let f = (f64::from(h) / 2.0) / edge_radius(&l, half_fov(kind))?;
            l.fx = f;
            l.fy = f;
            l
        }};
    }
    let params = match kind {
        ModelKind::Ocamcalib => return Ok(Camera::from(model(w, h)?)),
        ModelKind::Kb4 => LensParams::Kb4(lens!(Kb4 {
            k: [0.02, -0.004, 0.0008, -0.0001]
        })),
        ModelKind::Radtan => LensParams::Radtan(lens!(Radtan {
            skew: 0.0,
            dist: vec![-0.28, 0.07, 0.0002, -0.0003, -0.008, 0.0, 0.0, 0.0],
        })),
        ModelKind::Mei => LensParams::Mei(lens!(Mei {
            skew: 0.0,
            xi: 1.2,
            dist: [-0.05, 0.01, 0.0, 0.0],
        })),
        ModelKind::Ucm => LensParams::Ucm(lens!(Ucm { alpha: 0.6 })),
        ModelKind::Eucm => LensParams::Eucm(lens!(Eucm {
            alpha: 0.6,
            beta: 1.1
        })),
        ModelKind::Ds => LensParams::Ds(lens!(DoubleSphere {
            xi: -0.2,
            alpha: 0.6
        })),
        ModelKind::Fov => LensParams::Fov(lens!(Fov { w: 0.9 })),
    };
    Camera::new(params)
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

/// The nearest-neighbour sampling of the standard workloads (constant zero border).
pub fn nearest() -> SampleOptions {
    SampleOptions {
        interp: Interp::Nearest,
        border: Border::Constant,
        ..Default::default()
    }
}

/// One view of `omniwarp demo`: the file name (without `.png`), what the demo prints, the view
/// and the projection it is computed with.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoView {
    /// The output's file name, without the extension.
    pub file: &'static str,
    /// What the demo prints for it.
    pub label: &'static str,
    /// The view.
    pub view: View,
    /// How its rays become fisheye pixels.
    pub projection: Projection,
}

/// The views of `omniwarp demo` for a `w` x `h` calibration: the toolbox's own undistortion
/// (sf = 4 perspective, invpol), a rotated virtual pinhole, a cylinder and the full sphere.
pub fn demo_views(w: u32, h: u32) -> Result<Vec<DemoView>> {
    let pinhole = Pinhole::from_hfov(w, h * 3 / 4, 100f64.to_radians())?;
    let rotation = crate::view::rotation_from_ypr(45f64.to_radians(), 20f64.to_radians(), 0.0);
    let (deg200, deg100) = (200f64.to_radians(), 100f64.to_radians());
    let view = |file, label, view, projection| DemoView {
        file,
        label,
        view,
        projection,
    };
    Ok(vec![
        view(
            "perspective_sf4",
            "perspective, sf = 4 (OCamCalib)",
            View::perspective_sf(4.0, w, h)?,
            Projection::Invpol,
        ),
        view(
            "perspective_rotated",
            "perspective 100°, yaw 45°, pitch 20° down",
            View::pinhole(pinhole, w, h * 3 / 4)?.rotated(rotation),
            Projection::Exact,
        ),
        view(
            "cylindrical",
            "cylindrical 200° x 100°",
            View::cylindrical(deg200, Some(deg100), w, w / 2)?,
            Projection::Exact,
        ),
        view(
            "equirect",
            "equirectangular, full sphere",
            View::full_sphere(w, w / 2)?,
            Projection::Exact,
        ),
    ])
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
    /// An Rgb8 noise source image.
    pub rgb: ImageBuf,
    /// The view's invpol LUT, computed on the engine the data was made for.
    pub lut: RemapLut,
    /// The exact LUT of the full sphere (equirect) at the same size: a view that minifies
    /// the periphery (the area workloads), prepared (its area table built by the first
    /// prepared area workload's warm-up call).
    pub equirect_lut: PreparedLut,
    /// The exact LUT of a 60° pinhole at the same size: a view that magnifies (the area
    /// workloads: bilinear's cost plus the footprint), prepared as `equirect_lut`.
    pub pinhole_lut: PreparedLut,
    /// The view's LUT prepared for the source's size, its nearest table built (the
    /// `nearest prepared` workloads: the remap through it, the table's build not timed, as
    /// OpenCV's `convertMaps` is not in its 16SC2 remaps).
    pub prepared: PreparedLut,
}

/// The area-filtered sampling of the area workloads (constant zero border).
pub fn area() -> SampleOptions {
    SampleOptions {
        interp: Interp::Area,
        ..Default::default()
    }
}

/// One workload: its name and variant (as `omniwarp bench` prints them) and the call to time.
pub struct Workload<'a> {
    /// The operation: `unproject`, `lut`, `remap` or `undistort`.
    pub name: &'static str,
    /// What varies: projection, pixel format, interpolation.
    pub variant: &'static str,
    /// The bytes one call must move to and from memory at the least: the source image read
    /// once (a gather reads each source byte it needs at least once; cache lines shared by
    /// neighbouring output pixels are not counted again), the LUT read (8 bytes per output
    /// pixel), the output written once (STREAM's count: no write-allocate read). Divided by a
    /// call's time it is the workload's effective bandwidth ([`Bandwidth`]).
    pub bytes: u64,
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
        Self::with_model(engine, ModelKind::Ocamcalib, w, h)
    }

    /// The same workloads with a lens of `kind` ([`camera`]).
    pub fn with_model(engine: &Engine, kind: ModelKind, w: u32, h: u32) -> Result<Self> {
        let model = camera(kind, w, h)?;
        let view = view(w, h)?;
        let lut = engine.lut(&model, &view, Projection::Invpol)?;
        let equirect = View::full_sphere(w, h)?;
        let equirect_lut = engine.lut(&model, &equirect, Projection::Exact)?;
        let pinhole = View::pinhole(Pinhole::from_hfov(w, h, 60f64.to_radians())?, w, h)?;
        let pinhole_lut = engine.lut(&model, &pinhole, Projection::Exact)?;
        let (sw, sh) = (model.width(), model.height());
        let prepared = PreparedLut::new(lut.clone(), sw, sh)?;
        prepared.prepare(&nearest())?;
        let equirect_lut = PreparedLut::new(equirect_lut, sw, sh)?;
        let pinhole_lut = PreparedLut::new(pinhole_lut, sw, sh)?;
        Ok(Workloads {
            prepared,
            equirect_lut,
            pinhole_lut,
            rgba: image(w, h, PixelFormat::Rgba8)?,
            gray: image(w, h, PixelFormat::Gray8)?,
            rgb: image(w, h, PixelFormat::Rgb8)?,
            model,
            view,
            lut,
        })
    }

    /// Writes the workload's data into `dir` (which must exist), so that other tools
    /// (bench/compare_opencv.py, bench/compare_kb4.py) can time the very same work
    /// (`omniwarp bench --write-workload`): `calib_results.txt` (OCamCalib lenses),
    /// `camera.json` (every model: `model`, `width`, `height` and its parameters by name),
    /// `source_rgba.png`, `source_gray.png`, `source_rgb.png` and `lut.npy`.
    pub fn write_files(&self, dir: &Path) -> Result<()> {
        if let Some(m) = self.model.ocam() {
            crate::io::ocamcalib::write(m, dir.join("calib_results.txt"))?;
        }
        let params: serde_json::Map<String, serde_json::Value> = self
            .model
            .named_params()
            .into_iter()
            .map(|(k, v)| (k, serde_json::json!(v)))
            .collect();
        let camera = serde_json::json!({
            "model": self.model.kind().name(),
            "width": self.model.width(),
            "height": self.model.height(),
            "params": params,
        });
        let path = dir.join("camera.json");
        let text = serde_json::to_string_pretty(&camera).unwrap_or_default();
        std::fs::write(&path, text).map_err(|error| crate::Error::Io { path, error })?;
        crate::io::image::write(&self.rgba, dir.join("source_rgba.png"))?;
        crate::io::image::write(&self.gray, dir.join("source_gray.png"))?;
        crate::io::image::write(&self.rgb, dir.join("source_rgb.png"))?;
        crate::io::npy::write_lut(&self.lut, dir.join("lut.npy"))
    }

    /// The standard workloads on `engine`, in `omniwarp bench`'s order: unproject; lut invpol,
    /// exact; remap rgba8 / gray8 / rgb8 bilinear, rgba8 / gray8 bicubic, rgba8 / gray8
    /// nearest, and rgba8 / gray8 nearest through the prepared LUT ([`PreparedLut`]); the
    /// prepared LUT's nearest table built; remap gray8 area (sf = 4), then
    /// bilinear and area on the full sphere and on a 60° pinhole (the area filter's cost where
    /// the view minifies and where it does not); fused undistortion rgba8 bilinear, and area.
    /// A model without an inverse polynomial (not OCamCalib) has one LUT, named `exact`.
    pub fn list<'a>(&'a self, engine: &'a Engine) -> Vec<Workload<'a>> {
        let (model, view, lut) = (&self.model, &self.view, &self.lut);
        let out_pixels = u64::from(view.width) * u64::from(view.height);
        let lut_bytes = out_pixels * 8;
        let image_bytes = |img: &ImageBuf| img.data.len() as u64;
        let out_bytes = |img: &ImageBuf| out_pixels * u64::from(img.format.pixel_bytes());
        let remap = |variant, src: &'a ImageBuf, opts: SampleOptions| Workload {
            name: "remap",
            variant,
            bytes: image_bytes(src) + lut_bytes + out_bytes(src),
            run: Box::new(move || engine.remap(src, lut, &opts, None).map(drop)),
        };
        let prepared = &self.prepared;
        // The nearest table's 4 bytes per output pixel instead of the LUT's 8 (the LUT's point
        // is read only outside the source, which this view has none of).
        let remap_prepared = |variant, src: &'a ImageBuf, opts: SampleOptions| Workload {
            name: "remap",
            variant,
            bytes: image_bytes(src) + out_pixels * 4 + out_bytes(src),
            run: Box::new(move || engine.remap_prepared(src, prepared, &opts, None).map(drop)),
        };
        let gray = &self.gray;
        let remap_on = |variant, lut: &'a PreparedLut, opts: SampleOptions| Workload {
            name: "remap",
            variant,
            bytes: image_bytes(gray) + lut.lut().map.len() as u64 * 9,
            run: Box::new(move || engine.remap(gray, lut.lut(), &opts, None).map(drop)),
        };
        // Through the prepared LUT: `prepare` builds its area table in the untimed warm-up
        // call and is a no-op afterwards.
        let prepared_on = |variant, lut: &'a PreparedLut, opts: SampleOptions| Workload {
            name: "remap",
            variant,
            bytes: image_bytes(gray) + lut.lut().map.len() as u64 * 9,
            run: Box::new(move || {
                lut.prepare(&opts)?;
                engine.remap_prepared(gray, lut, &opts, None).map(drop)
            }),
        };
        let lut_of = |variant, projection| Workload {
            name: "lut",
            variant,
            bytes: lut_bytes,
            run: Box::new(move || engine.lut(model, view, projection).map(drop)),
        };
        let bilinear = SampleOptions::default();
        let has_invpol = model.ocam().is_some();
        let mut list = vec![
            Workload {
                name: "unproject",
                variant: "rays",
                // One f32 unit ray (12 bytes) per fisheye pixel.
                bytes: u64::from(model.width()) * u64::from(model.height()) * 12,
                run: Box::new(move || engine.unproject(model, &SO3::identity()).map(drop)),
            },
            lut_of("invpol", Projection::Invpol),
            lut_of("exact", Projection::Exact),
            remap("rgba8 bilinear", &self.rgba, bilinear),
            remap("gray8 bilinear", &self.gray, bilinear),
            remap("rgb8 bilinear", &self.rgb, bilinear),
            remap("rgba8 bicubic", &self.rgba, bicubic()),
            remap("gray8 bicubic", &self.gray, bicubic()),
            remap("rgba8 nearest", &self.rgba, nearest()),
            remap("gray8 nearest", &self.gray, nearest()),
            remap_prepared("rgba8 nearest prepared", &self.rgba, nearest()),
            remap_prepared("gray8 nearest prepared", &self.gray, nearest()),
            Workload {
                name: "prepare",
                variant: "nearest table",
                // The LUT read, the table written (what `PreparedLut::prepare` does; on the CPU
                // whatever the engine).
                bytes: out_pixels * (8 + 4),
                run: Box::new(move || {
                    let table =
                        crate::native::nearest_table(&lut.map, model.width(), model.height());
                    drop(std::hint::black_box(table));
                    Ok(())
                }),
            },
            remap("gray8 area", &self.gray, area()),
            remap_on("gray8 bilinear equirect", &self.equirect_lut, bilinear),
            remap_on("gray8 area equirect", &self.equirect_lut, area()),
            remap_on("gray8 bilinear pinhole60", &self.pinhole_lut, bilinear),
            remap_on("gray8 area pinhole60", &self.pinhole_lut, area()),
            prepared_on("gray8 area equirect prepared", &self.equirect_lut, area()),
            prepared_on("gray8 area pinhole60 prepared", &self.pinhole_lut, area()),
            Workload {
                name: "undistort",
                variant: "fused rgba8 bilinear",
                // No LUT in memory: the source read, the output written.
                bytes: image_bytes(&self.rgba) + out_bytes(&self.rgba),
                run: Box::new(move || {
                    let rgba = &self.rgba;
                    engine
                        .undistort(model, view, Projection::Invpol, rgba, &bilinear)
                        .map(drop)
                }),
            },
            Workload {
                name: "undistort",
                variant: "rgba8 area",
                bytes: image_bytes(&self.rgba) + out_bytes(&self.rgba),
                run: Box::new(move || {
                    let rgba = &self.rgba;
                    engine
                        .undistort(model, view, Projection::Invpol, rgba, &area())
                        .map(drop)
                }),
            },
        ];
        if !has_invpol {
            list.retain(|w| !(w.name == "lut" && w.variant == "invpol"));
        }
        list
    }
}

/// The timing of one workload ([`time`]): milliseconds per call, end to end (upload, compute,
/// readback).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// The median of the timed calls.
    pub median_ms: f64,
    /// The fastest timed call.
    pub min_ms: f64,
    /// The slowest timed call.
    pub max_ms: f64,
    /// On a GPU engine, the median GPU time of the compute passes alone (see
    /// [`gpu_timing_source`]); `None` on the CPU engines.
    pub gpu_median_ms: Option<f64>,
}

fn median(t: &mut [f64]) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// Times `f`: one warm-up call (pipeline compilation, buffer pool), then `runs` timed calls
/// (at least one), end to end, and on a GPU engine also the compute passes alone (timestamp
/// queries where the adapter has them, else submit-to-done; none where `f` runs no pass).
/// The first error of `f` is returned.
pub fn time(engine: &Engine, runs: usize, f: impl Fn() -> Result<()>) -> Result<Timing> {
    #[cfg(feature = "gpu")]
    let gpu = engine.gpu_context();
    #[cfg(not(feature = "gpu"))]
    let _ = engine;
    f()?;
    let runs = runs.max(1);
    let mut t = Vec::with_capacity(runs);
    let mut g: Vec<f64> = Vec::with_capacity(runs);
    for _ in 0..runs {
        #[cfg(feature = "gpu")]
        if let Some(ctx) = gpu {
            ctx.start_gpu_timing();
        }
        let s = Instant::now();
        f()?;
        t.push(s.elapsed().as_secs_f64() * 1e3);
        #[cfg(feature = "gpu")]
        if let Some(time) = gpu.map(|ctx| ctx.take_gpu_time()).transpose()?.flatten() {
            // A workload that runs no compute pass (a table built on the CPU) has no GPU time.
            if time.passes > 0 {
                g.push(time.total.as_secs_f64() * 1e3);
            }
        }
    }
    let gpu_median_ms = (!g.is_empty()).then(|| median(&mut g));
    let median_ms = median(&mut t);
    Ok(Timing {
        median_ms,
        min_ms: t[0],
        max_ms: t[t.len() - 1],
        gpu_median_ms,
    })
}

/// A memory bandwidth, in GB/s (1e9 bytes per second). On the CPU ([`cpu_bandwidth`]) as
/// STREAM (McCalpin) measures it: `copy` (`a[i] = b[i]`) and `triad` (`a[i] = b[i] + s *
/// c[i]`) over f32 arrays far larger than any cache, split over every core of the native
/// engine's thread pool, counting the bytes STREAM counts (8 per element for copy, 12 for
/// triad: reads and writes once each, no write-allocate read). On a GPU ([`gpu_bandwidth`])
/// buffer-to-buffer copies in device memory, counted the same way (no triad). The best of the
/// runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bandwidth {
    /// The copy's best rate, GB/s.
    pub copy_gbs: f64,
    /// The triad kernel's best rate, GB/s (`None` on a GPU).
    pub triad_gbs: Option<f64>,
    /// The f32 elements of each array (buffer).
    pub elements: usize,
    /// How it was measured, in words.
    pub method: &'static str,
}

impl Bandwidth {
    /// The best of copy and triad: the machine's attainable bandwidth, the figure workloads
    /// are reported against.
    pub fn best_gbs(&self) -> f64 {
        self.triad_gbs
            .map_or(self.copy_gbs, |t| self.copy_gbs.max(t))
    }

    /// `bytes` moved in `ms` milliseconds as a percentage of [`best_gbs`](Self::best_gbs).
    pub fn percent(&self, bytes: u64, ms: f64) -> f64 {
        bytes as f64 / (ms * 1e-3) / 1e9 / self.best_gbs() * 100.0
    }
}

/// The elements of each array of [`cpu_bandwidth`]: 32 Mi f32 (128 MiB), three arrays (384
/// MiB in all), several times the last-level cache of any current CPU, as STREAM asks.
pub const STREAM_ELEMENTS: usize = 1 << 25;

/// Measures [`Bandwidth`] with three arrays of `elements` f32 each (allocated here and freed
/// on return: `3 * 4 * elements` bytes; [`STREAM_ELEMENTS`] for a true figure, fewer in
/// tests), `runs` timed passes of each kernel (at least one) after one untimed pass that
/// touches every page. An allocation the system refuses is an error, not an abort.
///
/// ```
/// let bw = omniwarp::workloads::cpu_bandwidth(1 << 16, 2)?;
/// assert!(bw.copy_gbs > 0.0 && bw.triad_gbs.is_some_and(|t| t > 0.0));
/// # Ok::<(), omniwarp::Error>(())
/// ```
pub fn cpu_bandwidth(elements: usize, runs: usize) -> Result<Bandwidth> {
    use rayon::prelude::*;
    let elements = elements.max(1);
    let alloc = |v: f32| -> Result<Vec<f32>> {
        let mut a = Vec::new();
        a.try_reserve_exact(elements).map_err(|e| {
            crate::Error::param(
                "bandwidth arrays",
                format!("{elements} f32 elements could not be allocated: {e}"),
            )
        })?;
        a.resize(elements, v);
        Ok(a)
    };
    let (mut a, b, c) = (alloc(0.0)?, alloc(1.0)?, alloc(2.0)?);
    // One chunk per thread and then some, so that a slow core does not hold the others.
    let chunk = elements
        .div_ceil(rayon::current_num_threads() * 4)
        .max(1024);
    let copy = |a: &mut [f32]| {
        a.par_chunks_mut(chunk)
            .zip(b.par_chunks(chunk))
            .for_each(|(a, b)| a.copy_from_slice(b));
    };
    let triad = |a: &mut [f32]| {
        a.par_chunks_mut(chunk)
            .zip(b.par_chunks(chunk).zip(c.par_chunks(chunk)))
            .for_each(|(a, (b, c))| {
                for ((a, b), c) in a.iter_mut().zip(b).zip(c) {
                    *a = b + 3.0 * c;
                }
            });
    };
    let best = |f: &dyn Fn(&mut [f32]), a: &mut Vec<f32>, bytes_per_element: f64| {
        f(a);
        let mut best = f64::INFINITY;
        for _ in 0..runs.max(1) {
            let s = Instant::now();
            f(a);
            best = best.min(s.elapsed().as_secs_f64());
            std::hint::black_box(&a);
        }
        bytes_per_element * elements as f64 / best.max(1e-9) / 1e9
    };
    let copy_gbs = best(&copy, &mut a, 8.0);
    let triad_gbs = best(&triad, &mut a, 12.0);
    Ok(Bandwidth {
        copy_gbs,
        triad_gbs: Some(triad_gbs),
        elements,
        method: "STREAM copy and triad over three f32 arrays, every core, best run",
    })
}

/// The device memory's bandwidth of `engine`'s GPU ([`crate::gpu::GpuContext::copy_bandwidth`]:
/// copies between two buffers of `bytes`, at most the device's buffer limit), the best of
/// `runs`; `None` on the CPU engines (see [`cpu_bandwidth`]).
pub fn gpu_bandwidth(engine: &Engine, bytes: u64, runs: usize) -> Result<Option<Bandwidth>> {
    #[cfg(feature = "gpu")]
    if let Some(ctx) = engine.gpu_context() {
        let (gbs, size) = ctx.copy_bandwidth(bytes, runs)?;
        return Ok(Some(Bandwidth {
            copy_gbs: gbs,
            triad_gbs: None,
            elements: (size / 4) as usize,
            method: "buffer-to-buffer copies in device memory, submit to done, best run",
        }));
    }
    #[cfg(not(feature = "gpu"))]
    let _ = (engine, bytes, runs);
    Ok(None)
}

/// How [`Timing::gpu_median_ms`] is measured on `engine`; `None` on the CPU engines.
pub fn gpu_timing_source(engine: &Engine) -> Option<&'static str> {
    #[cfg(feature = "gpu")]
    if let Some(ctx) = engine.gpu_context() {
        return Some(if ctx.has_timestamp_queries() {
            "timestamp queries around each compute pass"
        } else {
            "submit-to-done of each compute submission (no timestamp queries)"
        });
    }
    #[cfg(not(feature = "gpu"))]
    let _ = engine;
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    #[test]
    fn time_warms_up_once_then_times_each_run() -> Result<()> {
        for (runs, calls) in [(0, 2), (1, 2), (5, 6)] {
            let n = Cell::new(0);
            let t = time(&Engine::Native, runs, || {
                n.set(n.get() + 1);
                std::thread::sleep(std::time::Duration::from_micros(200 * n.get()));
                Ok(())
            })?;
            assert_eq!(n.get(), calls, "runs {runs}");
            assert!(t.min_ms <= t.median_ms && t.median_ms <= t.max_ms, "{t:?}");
            assert!(t.min_ms >= 0.2, "{t:?}");
            assert_eq!(t.gpu_median_ms, None);
        }
        assert_eq!(gpu_timing_source(&Engine::Native), None);
        Ok(())
    }

    #[test]
    fn demo_views_are_the_four_documented_ones() -> Result<()> {
        let v = demo_views(1600, 1600)?;
        let files: Vec<_> = v.iter().map(|d| d.file).collect();
        assert_eq!(
            files,
            [
                "perspective_sf4",
                "perspective_rotated",
                "cylindrical",
                "equirect"
            ]
        );
        assert_eq!(v[0].view, View::perspective_sf(4.0, 1600, 1600)?);
        assert_eq!(v[0].projection, Projection::Invpol);
        let sizes: Vec<_> = v.iter().map(|d| (d.view.width, d.view.height)).collect();
        assert_eq!(
            sizes,
            [(1600, 1600), (1600, 1200), (1600, 800), (1600, 800)]
        );
        assert!(v[1..].iter().all(|d| d.projection == Projection::Exact));
        assert_ne!(v[1].view.rotation, SO3::identity());
        Ok(())
    }

    #[test]
    fn bandwidth_is_measured_and_workloads_count_their_bytes() -> Result<()> {
        let bw = cpu_bandwidth(1 << 18, 3)?;
        assert_eq!(bw.elements, 1 << 18);
        assert!(bw.copy_gbs.is_finite() && bw.copy_gbs > 0.0, "{bw:?}");
        let triad = bw.triad_gbs.unwrap_or(f64::NAN);
        assert!(triad.is_finite() && triad > 0.0, "{bw:?}");
        assert_eq!(bw.best_gbs(), bw.copy_gbs.max(triad));
        // 1e9 bytes in one second at the best rate is 100 / best %.
        assert!((bw.percent(1_000_000_000, 1e3) - 100.0 / bw.best_gbs()).abs() < 1e-9);
        let (w, h) = (40, 30);
        let data = Workloads::new(&Engine::Native, w, h)?;
        let px = u64::from(w * h);
        let bytes = |name: &str, variant: &str| {
            data.list(&Engine::Native)
                .iter()
                .find(|l| l.name == name && l.variant == variant)
                .map(|l| l.bytes)
        };
        // RGBA: the source (the view is the source's size) and the output, 4 bytes a pixel
        // each, and the 8-byte LUT entries.
        assert_eq!(bytes("remap", "rgba8 bilinear"), Some(px * (4 + 8 + 4)));
        assert_eq!(bytes("remap", "gray8 bicubic"), Some(px * (1 + 8 + 1)));
        assert_eq!(bytes("undistort", "fused rgba8 bilinear"), Some(px * 8));
        assert_eq!(bytes("lut", "exact"), Some(px * 8));
        assert_eq!(bytes("unproject", "rays"), Some(px * 12));
        Ok(())
    }

    #[test]
    fn time_returns_the_first_error() {
        let n = Cell::new(0);
        let e = time(&Engine::Native, 3, || {
            n.set(n.get() + 1);
            if n.get() == 2 {
                Err(crate::Error::param("x", "second call"))
            } else {
                Ok(())
            }
        });
        assert!(e.is_err_and(|e| e.to_string().contains("second call")));
        assert_eq!(n.get(), 2);
    }

    /// Every model's workload lens sees its edge ray at the top of the frame, and its
    /// workloads run (the LUT maps the view's centre to the principal point).
    #[test]
    fn every_model_has_a_workload_lens() -> Result<()> {
        let (w, h) = (97, 61);
        for kind in ModelKind::ALL {
            let cam = camera(kind, w, h)?;
            assert_eq!(cam.kind(), kind);
            let theta = half_fov(kind);
            // OCamCalib axes: the edge ray straight up (rows decrease) from the optical axis.
            let up = glam::DVec3::new(-theta.sin(), 0.0, -theta.cos());
            let px = cam
                .world2cam(up, Projection::Exact)
                .expect("the edge ray is seen");
            let centre = cam.centre();
            let r = centre.x - px.x;
            // The bundled lens' image circle is not exactly the frame's height; radtan's
            // tangential terms make it slightly taller than wide (the focal length is set
            // along the width).
            let tol = match kind {
                ModelKind::Ocamcalib => 0.05,
                ModelKind::Radtan => 2e-3,
                _ => 1e-9,
            };
            assert!(
                (r / (f64::from(h) / 2.0) - 1.0).abs() < tol,
                "{kind}: edge radius {r}"
            );
            let data = Workloads::with_model(&Engine::Native, kind, w, h)?;
            let list = data.list(&Engine::Native);
            assert_eq!(
                list.iter().any(|l| l.variant == "invpol"),
                kind == ModelKind::Ocamcalib
            );
            for l in &list {
                (l.run)()?;
            }
        }
        Ok(())
    }
}
