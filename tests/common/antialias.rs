//! The anti-aliasing quality measurement shared by `tests/antialias.rs` (small sizes, stated
//! floors) and `examples/antialias_table.rs` (the README's table at full size).
//!
//! The ground truth: a procedural zone plate T on the fisheye's image plane (a chirp from 0 to
//! [`F_MAX`] cycles per source pixel at the image circle's radius, beyond it higher still).
//! The source image is T box-filtered over each source pixel (4 x 4 samples: rendered at 4x
//! and box-downsampled); the view's exact answer is T averaged over each output pixel (4 x 4 =
//! 16 samples through the exact mapping of the model and view, `View::source` in f64). PSNR
//! (peak 255) of each interpolation's output against it, over the pixels whose 16 samples all
//! land at least 2 pixels inside the source.

#![allow(dead_code)]

use omniwarp::view::View;
use omniwarp::{Camera, Engine, ImageBuf, Interp, PixelFormat, Projection, SampleOptions};

/// The zone plate's frequency at the image circle's radius (cycles per source pixel).
pub const F_MAX: f64 = 0.45;

/// Samples per axis of the source render and of the truth.
pub const SUPER: u32 = 4;

/// One measured view.
pub struct Case {
    /// What it is.
    pub name: String,
    /// The view.
    pub view: View,
    /// Whether the issue counts it as minifying (area must beat bilinear by 3 dB) or not
    /// (within 0.1 dB).
    pub minifies: bool,
}

/// The fisheye: the bundled 185° lens scaled to a `side` x `side` frame.
pub fn camera(side: u32) -> Camera {
    Camera::from(omniwarp::workloads::model(side, side).expect("valid lens"))
}

/// The views for a `side` x `side` fisheye (1600 at full size; sizes scale with it).
pub fn cases(side: u32) -> Vec<Case> {
    let s = |v: u32| (v * side / 1600).max(8);
    let deg = |d: f64| d.to_radians();
    let pinhole = omniwarp::Pinhole::from_hfov(s(800), s(800), deg(60.0)).expect("valid");
    let case = |name: String, view: omniwarp::Result<View>, minifies| Case {
        name,
        view: view.expect("valid view"),
        minifies,
    };
    vec![
        case(
            format!("perspective sf=4, {side}x{side} (calibration size)"),
            View::perspective_sf(4.0, side, side),
            true,
        ),
        case(
            format!("perspective sf=4, {}x{} preview", s(640), s(480)),
            View::perspective_sf(4.0, s(640), s(480)),
            true,
        ),
        case(
            format!("equirect full sphere, {}x{}", side, side / 2),
            View::full_sphere(side, side / 2),
            true,
        ),
        case(
            format!("cylindrical 200x100 deg, {}x{}", side, side / 2),
            View::cylindrical(deg(200.0), Some(deg(100.0)), side, side / 2),
            true,
        ),
        case(
            format!("perspective sf=4, {}x{} thumbnail", s(320), s(240)),
            View::perspective_sf(4.0, s(320), s(240)),
            true,
        ),
        case(
            format!("pinhole 60 deg, {}x{} (magnifies)", s(800), s(800)),
            View::pinhole(pinhole, s(800), s(800)),
            false,
        ),
    ]
}

/// The zone plate at source point (col, row) of a `side` x `side` fisheye, 0..1.
pub fn texture(side: u32, col: f64, row: f64) -> f64 {
    let c = (f64::from(side) - 1.0) / 2.0;
    let r2 = (col - c).powi(2) + (row - c).powi(2);
    let rmax = f64::from(side) / 2.0;
    // Phase pi k r^2 has frequency k r cycles per pixel: F_MAX at rmax.
    0.5 + 0.5 * (std::f64::consts::PI * F_MAX / rmax * r2).cos()
}

/// The source image: the zone plate box-filtered over each pixel, Gray8.
pub fn source(side: u32) -> ImageBuf {
    let mut img = ImageBuf::new(side, side, PixelFormat::Gray8).expect("valid size");
    let n = f64::from(SUPER);
    for y in 0..side {
        for x in 0..side {
            let mut sum = 0.0;
            for j in 0..SUPER {
                for i in 0..SUPER {
                    let col = f64::from(x) - 0.5 + (f64::from(i) + 0.5) / n;
                    let row = f64::from(y) - 0.5 + (f64::from(j) + 0.5) / n;
                    sum += texture(side, col, row);
                }
            }
            let v = omniwarp::image::quantize(img.format, 255.0 * sum / (n * n));
            img.set(x, y, 0, v);
        }
    }
    img
}

/// The view's exact answer (0..255) per output pixel, `None` where a sample has no source or
/// lands within 2 pixels of the source's edge.
pub fn truth(model: &Camera, view: &View) -> Vec<Option<f64>> {
    let proj = model.projector();
    let side = model.width();
    let lim = f64::from(side) - 3.0;
    let n = f64::from(SUPER);
    let mut out = Vec::with_capacity((view.width * view.height) as usize);
    for y in 0..view.height {
        for x in 0..view.width {
            let mut sum = 0.0;
            let mut ok = true;
            'samples: for j in 0..SUPER {
                for i in 0..SUPER {
                    let col = f64::from(x) - 0.5 + (f64::from(i) + 0.5) / n;
                    let row = f64::from(y) - 0.5 + (f64::from(j) + 0.5) / n;
                    match view.source(&proj, Projection::Exact, row, col) {
                        Some(p) if p.x >= 2.0 && p.y >= 2.0 && p.x <= lim && p.y <= lim => {
                            sum += texture(side, p.x, p.y);
                        }
                        _ => {
                            ok = false;
                            break 'samples;
                        }
                    }
                }
            }
            out.push(ok.then(|| 255.0 * sum / (n * n)));
        }
    }
    out
}

/// One case's measurement.
pub struct Row {
    /// The case's name.
    pub name: String,
    /// Whether it counts as minifying.
    pub minifies: bool,
    /// PSNR (dB) of nearest, bilinear, bicubic, area.
    pub psnr: [f64; 4],
    /// The median major footprint axis (source px per output px) over the compared pixels.
    pub median_s1: f64,
    /// The share of compared pixels whose footprint minifies (s1 > 1).
    pub minified: f64,
    /// Compared pixels.
    pub pixels: usize,
}

/// The interpolations measured, in [`Row::psnr`]'s order.
pub const INTERPS: [Interp; 4] = [
    Interp::Nearest,
    Interp::Bilinear,
    Interp::Bicubic,
    Interp::Area,
];

/// Measures `case` on `engine` for a `side` x `side` fisheye with source image `src`.
pub fn measure(engine: &Engine, model: &Camera, src: &ImageBuf, case: &Case) -> Row {
    let truth = truth(model, &case.view);
    let lut = engine
        .lut(model, &case.view, Projection::Exact)
        .expect("lut");
    let sv = omniwarp::footprint::singular_values(&lut);
    let mut s1: Vec<f64> = truth
        .iter()
        .zip(&sv)
        .filter(|(t, _)| t.is_some())
        .map(|(_, s)| f64::from(s[0]))
        .collect();
    s1.sort_by(f64::total_cmp);
    let pixels = s1.len();
    let psnr = INTERPS.map(|interp| {
        let opts = SampleOptions {
            interp,
            ..Default::default()
        };
        let out = engine.remap(src, &lut, &opts, None).expect("remap");
        let mut se = 0.0;
        for (k, t) in truth.iter().enumerate() {
            if let Some(t) = t {
                se += (f64::from(out.data[k]) - t).powi(2);
            }
        }
        let mse = se / pixels.max(1) as f64;
        10.0 * (255.0f64 * 255.0 / mse.max(1e-12)).log10()
    });
    Row {
        name: case.name.clone(),
        minifies: case.minifies,
        psnr,
        median_s1: s1.get(pixels / 2).copied().unwrap_or(f64::NAN),
        minified: s1.iter().filter(|&&s| s > 1.0).count() as f64 / pixels.max(1) as f64,
        pixels,
    }
}

/// The table's header and one line per row (Markdown).
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| view | median s1 | minified | nearest | bilinear | bicubic | area | area - bilinear |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {:.2} | {:.0}% | {:.2} | {:.2} | {:.2} | {:.2} | {:+.2} dB |\n",
            r.name,
            r.median_s1,
            100.0 * r.minified,
            r.psnr[0],
            r.psnr[1],
            r.psnr[2],
            r.psnr[3],
            r.psnr[3] - r.psnr[1]
        );
    }
    s
}
