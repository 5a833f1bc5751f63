//! The anti-aliasing quality measurement shared by `tests/antialias.rs` (small sizes, stated
//! floors) and `examples/antialias_table.rs` (the README's table at full size).
//!
//! The ground truth: a procedural zone plate T on the fisheye's image plane (a chirp from 0 to
//! [`F_MAX`] cycles per source pixel at the image circle's radius, beyond it higher still).
//! The source image is T box-filtered over each source pixel (4 x 4 samples: rendered at 4x
//! and box-downsampled); the view's exact answer is T averaged over each output pixel (4 x 4 =
//! 16 samples through the exact mapping of the model and view, `View::source` in f64). PSNR
//! (peak 255) and SSIM ([`ssim`], masked) of each interpolation's output against it, over the
//! pixels whose 16 samples all land at least 2 pixels inside the source.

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
    /// Whether the view minifies (the median footprint's major axis s1 > 1: area is to beat
    /// bilinear, by the goal's 3 dB) or not (within 0.1 dB of bilinear).
    pub minifies: bool,
    /// The test's floor on area - bilinear (dB) per [`Texture::ALL`] at the test's size
    /// (400 x 400) where the view minifies: what the filter measured there, rounded down.
    pub floor: [f64; 2],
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
    let case = |name: String, view: omniwarp::Result<View>, minifies, floor| Case {
        name,
        view: view.expect("valid view"),
        minifies,
        floor,
    };
    vec![
        case(
            format!("perspective sf=4, {side}x{side} (calibration size)"),
            View::perspective_sf(4.0, side, side),
            false,
            [0.0, 0.0],
        ),
        case(
            format!("perspective sf=4, {}x{} preview", s(640), s(480)),
            View::perspective_sf(4.0, s(640), s(480)),
            true,
            [11.0, 2.5],
        ),
        case(
            format!("equirect full sphere, {}x{}", side, side / 2),
            View::full_sphere(side, side / 2),
            true,
            [3.5, 3.5],
        ),
        case(
            format!("cylindrical 200x100 deg, {}x{}", side, side / 2),
            View::cylindrical(deg(200.0), Some(deg(100.0)), side, side / 2),
            true,
            [3.5, 1.0],
        ),
        case(
            format!("perspective sf=4, {}x{} thumbnail", s(320), s(240)),
            View::perspective_sf(4.0, s(320), s(240)),
            true,
            [17.0, 14.0],
        ),
        case(
            format!("bird's-eye 120 deg down, {}x{}", s(800), s(800)),
            View::pinhole(
                omniwarp::Pinhole::from_hfov(s(800), s(800), deg(120.0)).expect("valid"),
                s(800),
                s(800),
            )
            .map(|v| v.rotated(omniwarp::view::rotation_from_ypr(0.0, deg(90.0), 0.0))),
            true,
            [6.0, 1.5],
        ),
        case(
            format!("pinhole 60 deg, {}x{} (magnifies)", s(800), s(800)),
            View::pinhole(pinhole, s(800), s(800)),
            false,
            [0.0, 0.0],
        ),
    ]
}

/// The procedural scene on the fisheye's image plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Texture {
    /// A zone plate centred on the image: a chirp from 0 to [`F_MAX`] cycles per source pixel
    /// at the image circle's radius (higher still beyond it).
    ZonePlate,
    /// A checkerboard of [`CHECK`]-pixel squares (hard edges: harmonics past the source's
    /// Nyquist limit, box-filtered by the source's render).
    Checker,
}

/// The checkerboard's square side, in source pixels.
pub const CHECK: f64 = 3.0;

impl Texture {
    /// Both, in the table's order.
    pub const ALL: [Texture; 2] = [Texture::ZonePlate, Texture::Checker];

    /// The name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Texture::ZonePlate => "zone plate",
            Texture::Checker => "checkerboard",
        }
    }

    /// The scene at source point (col, row) of a `side` x `side` fisheye, 0..1.
    pub fn at(self, side: u32, col: f64, row: f64) -> f64 {
        match self {
            Texture::ZonePlate => {
                let c = (f64::from(side) - 1.0) / 2.0;
                let r2 = (col - c).powi(2) + (row - c).powi(2);
                let rmax = f64::from(side) / 2.0;
                // Phase pi k r^2 has frequency k r cycles per pixel: F_MAX at rmax.
                0.5 + 0.5 * (std::f64::consts::PI * F_MAX / rmax * r2).cos()
            }
            Texture::Checker => {
                let k = (col / CHECK).floor() + (row / CHECK).floor();
                if k.rem_euclid(2.0) == 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// The source image: the scene box-filtered over each pixel, Gray8.
pub fn source(tex: Texture, side: u32) -> ImageBuf {
    let mut img = ImageBuf::new(side, side, PixelFormat::Gray8).expect("valid size");
    let n = f64::from(SUPER);
    for y in 0..side {
        for x in 0..side {
            let mut sum = 0.0;
            for j in 0..SUPER {
                for i in 0..SUPER {
                    let col = f64::from(x) - 0.5 + (f64::from(i) + 0.5) / n;
                    let row = f64::from(y) - 0.5 + (f64::from(j) + 0.5) / n;
                    sum += tex.at(side, col, row);
                }
            }
            let v = omniwarp::image::quantize(img.format, 255.0 * sum / (n * n));
            img.set(x, y, 0, v);
        }
    }
    img
}

/// The view's exact answer (0..255) per output pixel, `None` where a sample has no source or
/// lands within 2 pixels of the source's edge. The box over each output pixel is sampled on an
/// n x m grid with at least [`SUPER`] samples per output pixel and per source pixel along each
/// side of the footprint (n = SUPER * ceil(|dm/dx|), at most [`MAX_TRUTH`]), so the truth
/// itself does not alias where the view minifies.
pub fn truth(tex: Texture, model: &Camera, view: &View) -> Vec<Option<f64>> {
    let proj = model.projector();
    let side = model.width();
    let lim = f64::from(side) - 3.0;
    let src = |row: f64, col: f64| view.source(&proj, Projection::Exact, row, col);
    let mut out = Vec::with_capacity((view.width * view.height) as usize);
    for y in 0..view.height {
        for x in 0..view.width {
            let (xf, yf) = (f64::from(x), f64::from(y));
            // The footprint's sides from the exact mapping half a pixel either way.
            let len = |a: Option<glam::DVec2>, b: Option<glam::DVec2>| match (a, b) {
                (Some(a), Some(b)) => (a - b).length(),
                _ => 1.0,
            };
            let lx = len(src(yf, xf + 0.5), src(yf, xf - 0.5));
            let ly = len(src(yf + 0.5, xf), src(yf - 0.5, xf));
            let count = |l: f64| (SUPER * (l.ceil() as u32).max(1)).min(MAX_TRUTH);
            let (nx, ny) = (count(lx), count(ly));
            let mut sum = 0.0;
            let mut ok = true;
            'samples: for j in 0..ny {
                for i in 0..nx {
                    let col = xf - 0.5 + (f64::from(i) + 0.5) / f64::from(nx);
                    let row = yf - 0.5 + (f64::from(j) + 0.5) / f64::from(ny);
                    match src(row, col) {
                        Some(p) if p.x >= 2.0 && p.y >= 2.0 && p.x <= lim && p.y <= lim => {
                            sum += tex.at(side, p.x, p.y);
                        }
                        _ => {
                            ok = false;
                            break 'samples;
                        }
                    }
                }
            }
            out.push(ok.then(|| 255.0 * sum / f64::from(nx * ny)));
        }
    }
    out
}

/// The most samples per axis of an output pixel in [`truth`].
pub const MAX_TRUTH: u32 = 96;

/// One case's measurement.
#[derive(Debug, Clone)]
pub struct Row {
    /// The case's name.
    pub name: String,
    /// The scene.
    pub texture: Texture,
    /// Whether it counts as minifying.
    pub minifies: bool,
    /// PSNR (dB) of nearest, bilinear, bicubic, area.
    pub psnr: [f64; 4],
    /// SSIM ([`ssim`]) of nearest, bilinear, bicubic, area.
    pub ssim: [f64; 4],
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
pub fn measure(engine: &Engine, model: &Camera, tex: Texture, src: &ImageBuf, case: &Case) -> Row {
    let truth = truth(tex, model, &case.view);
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
    let outs = INTERPS.map(|interp| {
        let opts = SampleOptions {
            interp,
            ..Default::default()
        };
        engine.remap(src, &lut, &opts, None).expect("remap")
    });
    let psnr = std::array::from_fn(|i| {
        let mut se = 0.0;
        for (k, t) in truth.iter().enumerate() {
            if let Some(t) = t {
                se += (f64::from(outs[i].data[k]) - t).powi(2);
            }
        }
        let mse = se / pixels.max(1) as f64;
        10.0 * (255.0f64 * 255.0 / mse.max(1e-12)).log10()
    });
    let (w, h) = (case.view.width as usize, case.view.height as usize);
    let ssim = std::array::from_fn(|i| ssim(&outs[i].data, &truth, w, h));
    Row {
        name: case.name.clone(),
        texture: tex,
        minifies: case.minifies,
        psnr,
        ssim,
        median_s1: s1.get(pixels / 2).copied().unwrap_or(f64::NAN),
        minified: s1.iter().filter(|&&s| s > 1.0).count() as f64 / pixels.max(1) as f64,
        pixels,
    }
}

/// The mean SSIM (Wang et al. 2004: 11 x 11 Gaussian window, sigma 1.5, C1 = (0.01 * 255)^2,
/// C2 = (0.03 * 255)^2) of the 8-bit `image` against `truth` (`w` x `h`, `None` where the truth
/// is not compared), masked: each window's statistics weigh only compared pixels (the
/// Gaussian's weights renormalised over them), and the mean is over compared centres.
pub fn ssim(image: &[u8], truth: &[Option<f64>], w: usize, h: usize) -> f64 {
    const R: usize = 5;
    let g: Vec<f64> = (0..=2 * R)
        .map(|i| (-((i as f64 - R as f64).powi(2)) / (2.0 * 1.5 * 1.5)).exp())
        .collect();
    // The masked moments m, m x, m y, m x^2, m y^2, m x y, each blurred by the separable window.
    let mut f = vec![[0.0f64; 6]; w * h];
    for (k, t) in truth.iter().enumerate() {
        if let Some(y) = *t {
            let x = f64::from(image[k]);
            f[k] = [1.0, x, y, x * x, y * y, x * y];
        }
    }
    let blur = |f: &[[f64; 6]], step: usize, len: usize| -> Vec<[f64; 6]> {
        let mut out = vec![[0.0f64; 6]; w * h];
        for (k, o) in out.iter_mut().enumerate() {
            let at = if step == 1 { k % w } else { k / w };
            for (i, gi) in g.iter().enumerate() {
                let Some(p) = (at + i).checked_sub(R).filter(|&p| p < len) else {
                    continue;
                };
                let src = &f[k - at * step + p * step];
                for (o, s) in o.iter_mut().zip(src) {
                    *o += gi * s;
                }
            }
        }
        out
    };
    let s = blur(&blur(&f, 1, w), w, h);
    let (c1, c2) = ((0.01f64 * 255.0).powi(2), (0.03f64 * 255.0).powi(2));
    let (mut sum, mut n) = (0.0, 0usize);
    for (k, t) in truth.iter().enumerate() {
        if t.is_none() {
            continue;
        }
        let [m, sx, sy, sxx, syy, sxy] = s[k];
        let (mx, my) = (sx / m, sy / m);
        let (vx, vy, cxy) = (sxx / m - mx * mx, syy / m - my * my, sxy / m - mx * my);
        sum +=
            (2.0 * mx * my + c1) * (2.0 * cxy + c2) / ((mx * mx + my * my + c1) * (vx + vy + c2));
        n += 1;
    }
    sum / n.max(1) as f64
}

/// The table's header and one line per row (Markdown).
pub fn table(rows: &[Row]) -> String {
    let mut s = String::from(
        "| view | scene | median s1 | minified | nearest | bilinear | bicubic | area | area - bilinear \
         | SSIM nearest | bilinear | bicubic | area |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.2} | {:.0}% | {:.2} | {:.2} | {:.2} | {:.2} | {:+.2} dB \
             | {:.3} | {:.3} | {:.3} | {:.3} |\n",
            r.name,
            r.texture.name(),
            r.median_s1,
            100.0 * r.minified,
            r.psnr[0],
            r.psnr[1],
            r.psnr[2],
            r.psnr[3],
            r.psnr[3] - r.psnr[1],
            r.ssim[0],
            r.ssim[1],
            r.ssim[2],
            r.ssim[3],
        );
    }
    s
}
