//! Lens conversion by fitting: one camera model fitted to another over the source's field of
//! view, with an error report that an independent evaluation reproduces ([`fit`],
//! [`evaluate`]).
//!
//! # Samples
//! The report samples every `stride`-th row and column of the source image (pixel centres,
//! 0-based; `stride` is 1 up to [`EVAL_MAX_PIXELS`] pixels and grows with the image beyond,
//! and [`FitReport::samples`] and [`FitReport::stride`] say what was used) whose source ray
//! exists and lies within the covered angle of the optical axis:
//! - `max_angle_deg` when given;
//! - else, with [`FitOptions::full_frame`], the whole frame (wherever the source has a ray);
//! - else the *image circle*: the smallest off-axis angle on the frame's border, i.e. the
//!   largest disc about the optical axis that lies in the image. This is the default because
//!   the bundled circular fisheyes (and OCamCalib exports generally) have nothing past their
//!   circle, and a polynomial extrapolated into the black corners is no lens to fit.
//!
//! Each sample's residual is the distance (target pixels) between the source pixel and the
//! target's projection of the source ray; `rms_deg` is the angle between the source ray and
//! the target's unprojection of the pixel. A covered ray the target cannot project (or a
//! pixel it cannot unproject) makes [`evaluate`] an error: the target cannot represent the
//! field of view.
//!
//! # Pixel convention
//! Every [`Camera`] is in the library's convention (0-based, integer = pixel centre). The fit
//! is done, and the target returned, in that convention; COLMAP's +0.5 belongs to its file
//! writer (which adds it) and reader (which removes it). [`FitOptions::colmap_offset`]
//! therefore changes no pixel: it only makes [`FitReport::params`] show the principal point
//! as the COLMAP file states it (cx + 0.5, cy + 0.5), so the report's params are the file's.
//!
//! # The fit
//! Levenberg-Marquardt in f64 over every parameter of the target (radtan and Mei keep a zero
//! skew, which most formats cannot hold; OCamCalib keeps a1 = 0, as the toolbox does), from
//! the initial values of models.md §3, with the models' bounds (alpha in [0, 1], beta > 0,
//! xi in (-1, 1] for ds, ...) and steps that would leave a sample without a projection
//! rejected. It runs on a subset of the report's samples (every k-th of its rows and columns,
//! at most about [`FIT_MAX_SAMPLES`]) plus *every* report sample in the outermost 2% of the
//! covered angles, so the edge of the image circle, where the errors peak, is in the fit;
//! weights make the subset stand for the pixels it represents (each pixel counts once).
//! The edge is then not neglected by a few reweighting rounds in the manner of Lawson's
//! minimax algorithm: the samples are binned into [`RINGS`] rings of equal off-axis angle,
//! and each round multiplies a ring's weight by its RMS error over the overall RMS (clamped
//! to [1/2, 2]) and fits again; the round with the smallest largest error whose RMS is within
//! 25% of the plain fit's is kept.
//!
//! Targets that end inside the covered field are refused with an error that names the angle
//! the target reaches and the angle the source covers (radtan, a pinhole model, past 85°; a
//! fit whose validity region ends before the last sample).
//!
//! # OCamCalib's affine roll
//! OCamCalib's stretch matrix A = [c d; e 1] maps the sensor point to pixel offsets; no other
//! model has its off-diagonal terms. A = M R(phi) splits it into a rotation R(phi) of the
//! sensor plane, that is a rotation of the camera frame about the optical axis, and a
//! remainder M; phi is chosen to make M as diagonal as possible (the least squares of M's
//! off-diagonal terms, a 2x2 eigenproblem), since a diagonal is what a target's fx, fy hold.
//! With [`FitOptions::absorb_roll`] the fit is done on the source rays rotated by R(phi)
//! (target ray = roll * source ray, in library axes), and [`Fit::roll`] returns it (apply it
//! to poses: the new camera's vehicle -> camera rotation is roll * the old one). Without it
//! the fit is plain (phi = 0) and the residual shows in the errors. Either way
//! [`FitReport::affine_residual_px`] is the largest pixel displacement, at the largest
//! covered sensor radius, of the off-diagonal remainder no target can hold.

// Validity tests are written `!(a > b)`: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod files;
mod lm;
mod target;

pub use files::{
    calib_path_for, check_max_rms, fit_rig, pose_from_flu, write_camchain, write_fit,
    write_rig_file, RigFit,
};

use glam::{DVec2, DVec3};
use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

use crate::camera::{Camera, ModelKind, Projection};
use crate::error::{Error, Result};
use crate::lie::SO3;

use target::{Built, Seed, Target};

/// The report samples at most about this many pixels (a larger image gets a stride).
pub const EVAL_MAX_PIXELS: u64 = 1 << 22;

/// The fit runs on about this many samples of the report's (plus the edge band).
pub const FIT_MAX_SAMPLES: usize = 6000;

/// Rings of equal off-axis angle for the edge reweighting.
pub const RINGS: usize = 24;

/// Largest off-axis angle (degrees) a radtan (pinhole) target is fitted to.
pub const RADTAN_MAX_ANGLE_DEG: f64 = 85.0;

/// Reweighting rounds after the plain fit.
const ROUNDS: usize = 4;

/// Jacobians per Levenberg-Marquardt run: the plain fit, and each reweighting round (which
/// starts next to its optimum).
const MAX_ITER: usize = 100;
const MAX_ITER_ROUND: usize = 20;

/// Initial values the plain fit of a double sphere starts from (xi = 0 with UCM's alpha, and
/// xi on either side; the best result is kept). Other models start from their first initial
/// value that sees every sample (the rest are fallbacks).
const MAX_STARTS: usize = 3;

/// Options of [`fit`] and [`evaluate`] (the same options must be given to both).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FitOptions {
    /// Cover only rays within this angle (degrees) of the optical axis.
    pub max_angle_deg: Option<f64>,
    /// Without `max_angle_deg`: cover the whole frame instead of the image circle (see the
    /// [module docs](self)).
    pub full_frame: bool,
    /// OCamCalib source: return its affine roll as a rotation ([`Fit::roll`]); other sources
    /// have no affine, and no roll is returned.
    pub absorb_roll: bool,
    /// Target pixel convention COLMAP's (+0.5): only the report's `params` change (see the
    /// [module docs](self#pixel-convention)).
    pub colmap_offset: bool,
    /// Target width in pixels (default: the source's): the source image resampled to it.
    pub width: Option<u32>,
    /// Target height in pixels (default: the source's); the aspect ratio must be kept.
    pub height: Option<u32>,
    /// OCamCalib target: the degree of ss (default 4, as the toolbox).
    pub degree: Option<usize>,
    /// Radtan target: distortion coefficients, 4 (k1 k2 p1 p2, the default: every format
    /// holds them), 5 (+ k3) or 8 (+ k4 k5 k6, rational).
    pub radtan_coeffs: Option<usize>,
}

/// The worst sample: its pixel and its ray's off-axis angle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Where {
    /// Row (0-based, source pixels).
    pub row: f64,
    /// Column.
    pub col: f64,
    /// The ray's angle from the optical axis, degrees.
    pub angle_deg: f64,
}

/// How well a target camera matches the source (see the [module docs](self)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitReport {
    /// The target's model (serialized as its name).
    pub model: ModelKind,
    /// RMS pixel residual.
    pub rms_px: f64,
    /// Largest pixel residual.
    pub max_px: f64,
    /// Where the largest residual is.
    pub max_at: Where,
    /// 99th percentile of the pixel residual.
    pub p99_px: f64,
    /// RMS angle (degrees) between the source ray and the target's ray of the pixel.
    pub rms_deg: f64,
    /// RMS pixel residual over the samples within 90° of the optical axis (the front
    /// hemisphere, where models limited to it are compared; 0 with no such sample).
    pub front_rms_px: f64,
    /// Largest pixel residual within 90° of the optical axis.
    pub front_max_px: f64,
    /// The largest off-axis angle (degrees) among the samples: the field covered.
    pub max_angle_deg: f64,
    /// What bounded the covered field: `"max_angle_deg"`, `"full frame"` or `"image circle"`.
    pub coverage: &'static str,
    /// Number of samples.
    pub samples: usize,
    /// The sampling stride (rows and columns).
    pub stride: u32,
    /// The target's parameters, name -> value (a JSON object in this order).
    #[serde(serialize_with = "ordered_map")]
    pub params: Vec<(String, f64)>,
    /// The roll about the optical axis absorbed (degrees, about the library +z axis, i.e.
    /// the backward optical axis), when one was.
    pub roll_deg: Option<f64>,
    /// OCamCalib source: the pixel displacement of its affine's part no target holds.
    pub affine_residual_px: Option<f64>,
}

fn ordered_map<S: Serializer>(v: &[(String, f64)], s: S) -> std::result::Result<S::Ok, S::Error> {
    let mut m = s.serialize_map(Some(v.len()))?;
    for (k, x) in v {
        m.serialize_entry(k, x)?;
    }
    m.end()
}

/// The result of [`fit`].
#[derive(Debug, Clone)]
pub struct Fit {
    /// The fitted camera (library pixel convention).
    pub camera: Camera,
    /// Its report: exactly what [`evaluate`] gives for it.
    pub report: FitReport,
    /// The rotation absorbed (target ray = roll * source ray, library axes), with
    /// [`FitOptions::absorb_roll`] and an OCamCalib source.
    pub roll: Option<SO3>,
}

/// One sample: a source pixel, its ray in the target's frame, the ray's off-axis angle and
/// its weight in the fit.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sample {
    pub px: DVec2,
    pub ray: DVec3,
    pub theta: f64,
    pub w: f64,
}

/// The source as the target's resolution sees it.
fn resized(source: &Camera, opts: &FitOptions) -> Result<Camera> {
    let (w0, h0) = (source.width(), source.height());
    let w = opts.width.unwrap_or(w0);
    let h = opts.height.unwrap_or(h0);
    if w == 0 || h == 0 {
        return Err(Error::param("width", format!("{w}x{h} (must be > 0)")));
    }
    if (w, h) == (w0, h0) {
        return Ok(source.clone());
    }
    let sx = f64::from(w) / f64::from(w0);
    let sy = f64::from(h) / f64::from(h0);
    if (sx - sy).abs() > 1e-9 * sx {
        return Err(Error::param(
            "height",
            format!("{w}x{h} does not keep the source's aspect ratio ({w0}x{h0})"),
        ));
    }
    source.scaled(sx, w, h)
}

/// The off-axis angle of a library-axes ray (radians from -z).
#[inline]
fn off_axis(r: DVec3) -> f64 {
    r.x.hypot(r.y).atan2(-r.z)
}

/// The covered angle (radians) and what bounded it.
fn coverage(source: &Camera, opts: &FitOptions) -> Result<(f64, &'static str)> {
    if let Some(a) = opts.max_angle_deg {
        if !(a > 0.0 && a <= 180.0) {
            return Err(Error::param(
                "max_angle_deg",
                format!("{a} (must be in (0, 180])"),
            ));
        }
        return Ok((a.to_radians(), "max_angle_deg"));
    }
    if opts.full_frame {
        return Ok((std::f64::consts::PI, "full frame"));
    }
    let lim = source.limits().max_off_axis;
    let (h, w) = (source.height() as f64 - 0.5, source.width() as f64 - 0.5);
    let n = 1024;
    let lerp = |a: f64, b: f64, k: u32| a + (b - a) * f64::from(k) / f64::from(n);
    let mut min = f64::INFINITY;
    for k in 0..=n {
        for (r, c) in [
            (-0.5, lerp(-0.5, w, k)),
            (h, lerp(-0.5, w, k)),
            (lerp(-0.5, h, k), -0.5),
            (lerp(-0.5, h, k), w),
        ] {
            let a = source.cam2world(r, c).map_or(lim, off_axis);
            min = min.min(a);
        }
    }
    Ok((min, "image circle"))
}

/// The stride of the report's samples for a `w` x `h` image.
fn eval_stride(w: u32, h: u32) -> u32 {
    let px = u64::from(w) * u64::from(h);
    let mut s = 1u32;
    while px / (u64::from(s) * u64::from(s)) > EVAL_MAX_PIXELS {
        s += 1;
    }
    s
}

/// The report's samples: (grid row index, grid column index, sample).
fn samples(source: &Camera, cap: f64, roll: Option<&SO3>, stride: u32) -> Vec<(u32, u32, Sample)> {
    let mut out = Vec::new();
    for (i, row) in (0..source.height()).step_by(stride as usize).enumerate() {
        for (j, col) in (0..source.width()).step_by(stride as usize).enumerate() {
            let (r, c) = (f64::from(row), f64::from(col));
            let Some(ray) = source.cam2world(r, c) else {
                continue;
            };
            let theta = off_axis(ray);
            if !(theta <= cap) {
                continue;
            }
            let ray = roll.map_or(ray, |q| q.act(ray));
            out.push((
                i as u32,
                j as u32,
                Sample {
                    px: DVec2::new(r, c),
                    ray,
                    theta,
                    w: 1.0,
                },
            ));
        }
    }
    out
}

/// The roll angle (radians, about library +z) that leaves OCamCalib's affine A = [c d; e 1]
/// the most diagonal remainder M = A R(-phi) (see the [module docs](self)).
fn affine_roll(c: f64, d: f64, e: f64) -> f64 {
    // |offdiag(M)|^2 = [cos sin] Q [cos sin]^T.
    let (a, b, dd) = (d * d + e * e, c * d - e, c * c + 1.0);
    let lmin = 0.5 * (a + dd) - (0.25 * (a - dd) * (a - dd) + b * b).sqrt();
    let v1 = DVec2::new(b, lmin - a);
    let v2 = DVec2::new(lmin - dd, b);
    let mut v = if v1.length() > v2.length() { v1 } else { v2 };
    if v.x < 0.0 {
        v = -v;
    }
    v.y.atan2(v.x)
}

/// The off-diagonal remainder of A R(-phi): (M01, M10).
fn affine_remainder(c: f64, d: f64, e: f64, phi: f64) -> (f64, f64) {
    let (s, co) = phi.sin_cos();
    (c * s + d * co, e * co - s)
}

/// The signed angle (radians) of a rotation about library +z.
fn roll_angle(q: &SO3) -> f64 {
    let w = q.log();
    w.length().copysign(if w.z < 0.0 { -1.0 } else { 1.0 })
}

/// The report's samples of `source` for `opts` (see the [module docs](self)): (pixel
/// (row, col), unit ray in library axes turned by `roll`), in row-major order.
pub fn report_samples(
    source: &Camera,
    roll: Option<&SO3>,
    opts: &FitOptions,
) -> Result<Vec<(DVec2, DVec3)>> {
    let source = resized(source, opts)?;
    let (cap, _) = coverage(&source, opts)?;
    let stride = eval_stride(source.width(), source.height());
    Ok(samples(&source, cap, roll, stride)
        .into_iter()
        .map(|(_, _, s)| (s.px, s.ray))
        .collect())
}

/// Evaluates `target` against `source` over the source's covered field (see the
/// [module docs](self)), the source rays turned by `roll` first. Independent of any fit: it
/// is what the report of [`fit`] is, and what a re-read written file gives.
pub fn evaluate(
    source: &Camera,
    target: &Camera,
    roll: Option<&SO3>,
    opts: &FitOptions,
) -> Result<FitReport> {
    let source = resized(source, opts)?;
    if (target.width(), target.height()) != (source.width(), source.height()) {
        return Err(Error::param(
            "target",
            format!(
                "{}x{} differs from the source's {}x{} (set the options' width and height)",
                target.width(),
                target.height(),
                source.width(),
                source.height()
            ),
        ));
    }
    let (cap, coverage) = coverage(&source, opts)?;
    let stride = eval_stride(source.width(), source.height());
    let set = samples(&source, cap, roll, stride);
    if set.is_empty() {
        return Err(Error::param(
            "max_angle_deg",
            "no source pixel has a ray within the covered angle",
        ));
    }
    let proj = target.projector();
    let mut errs = Vec::with_capacity(set.len());
    let (mut sum_sq, mut sum_sq_deg, mut covered) = (0.0, 0.0, 0.0f64);
    let mut front = (0.0, 0.0f64, 0usize);
    let mut worst = (
        0.0,
        Where {
            row: 0.0,
            col: 0.0,
            angle_deg: 0.0,
        },
    );
    for (_, _, s) in &set {
        covered = covered.max(s.theta);
        let refuse = || {
            Error::param(
                "target",
                format!(
                    "the {} model cannot represent the covered field: it reaches {:.2}° off \
                     axis, the source covers {:.2}° (its ray at row {}, col {} is {:.2}° off \
                     axis); pass a smaller max_angle_deg",
                    target.kind(),
                    target.limits().max_off_axis.to_degrees(),
                    set.iter()
                        .map(|t| t.2.theta)
                        .fold(0.0, f64::max)
                        .to_degrees(),
                    s.px.x,
                    s.px.y,
                    s.theta.to_degrees()
                ),
            )
        };
        let q = proj
            .world2cam(s.ray, Projection::Exact)
            .filter(|q| q.is_finite())
            .ok_or_else(refuse)?;
        let back = target.cam2world(s.px.x, s.px.y).ok_or_else(|| {
            Error::param(
                "target",
                format!(
                    "the {} model has no ray at the source pixel row {}, col {} ({:.2}° off \
                     axis): its image of the field it reaches ({:.2}°) ends before it; pass a \
                     smaller max_angle_deg",
                    target.kind(),
                    s.px.x,
                    s.px.y,
                    s.theta.to_degrees(),
                    target.limits().max_off_axis.to_degrees(),
                ),
            )
        })?;
        let e = q.distance(s.px);
        sum_sq += e * e;
        if s.theta <= std::f64::consts::FRAC_PI_2 {
            front.0 += e * e;
            front.1 = front.1.max(e);
            front.2 += 1;
        }
        let ang = back.cross(s.ray).length().atan2(back.dot(s.ray));
        sum_sq_deg += ang.to_degrees().powi(2);
        if e > worst.0 || errs.is_empty() {
            worst = (
                e,
                Where {
                    row: s.px.x,
                    col: s.px.y,
                    angle_deg: s.theta.to_degrees(),
                },
            );
        }
        errs.push(e);
    }
    let n = errs.len();
    errs.sort_by(f64::total_cmp);
    let p99 = errs[(0.99 * n as f64).ceil() as usize - 1];
    let mut params = target.named_params();
    if opts.colmap_offset {
        for (name, v) in params.iter_mut() {
            if name == "cx" || name == "cy" {
                *v += 0.5;
            }
        }
    }
    let affine_residual_px = source.ocam().map(|m| {
        let phi = roll.map_or(0.0, roll_angle);
        let (m01, m10) = affine_remainder(m.c, m.d, m.e, phi);
        let rho = set
            .iter()
            .map(|t| m.inverse_affine(t.2.px.x, t.2.px.y).length())
            .fold(0.0, f64::max);
        rho * m01.abs().max(m10.abs())
    });
    Ok(FitReport {
        model: target.kind(),
        rms_px: (sum_sq / n as f64).sqrt(),
        max_px: worst.0,
        max_at: worst.1,
        p99_px: p99,
        front_rms_px: (front.0 / front.2.max(1) as f64).sqrt(),
        front_max_px: front.1,
        rms_deg: (sum_sq_deg / n as f64).sqrt(),
        max_angle_deg: covered.to_degrees(),
        coverage,
        samples: n,
        stride,
        params,
        roll_deg: roll.map(|q| roll_angle(q).to_degrees()),
        affine_residual_px,
    })
}

/// Fits a camera of model `target` to `source` (see the [module docs](self)); the report is
/// [`evaluate`]'s of the result.
pub fn fit(source: &Camera, target: ModelKind, opts: &FitOptions) -> Result<Fit> {
    let src = resized(source, opts)?;
    let roll = match (opts.absorb_roll, src.ocam()) {
        (true, Some(m)) => Some(SO3::from_axis_angle(DVec3::Z, affine_roll(m.c, m.d, m.e))),
        _ => None,
    };
    let (cap, _) = coverage(&src, opts)?;
    let stride = eval_stride(src.width(), src.height());
    let all = samples(&src, cap, roll.as_ref(), stride);
    let covered = all.iter().map(|s| s.2.theta).fold(0.0, f64::max);
    if all.is_empty() {
        return Err(Error::param(
            "max_angle_deg",
            "no source pixel has a ray within the covered angle",
        ));
    }
    if target == ModelKind::Radtan && covered.to_degrees() > RADTAN_MAX_ANGLE_DEG {
        return Err(Error::param(
            "target",
            format!(
                "radtan (a pinhole model) reaches at most {RADTAN_MAX_ANGLE_DEG}° off axis \
                 (a {}° field of view); the source covers {:.2}° off axis: pass \
                 max_angle_deg (the CLI's --max-angle) <= {RADTAN_MAX_ANGLE_DEG}",
                2.0 * RADTAN_MAX_ANGLE_DEG,
                covered.to_degrees()
            ),
        ));
    }
    let radtan_coeffs = opts.radtan_coeffs.unwrap_or(4);
    if ![4, 5, 8].contains(&radtan_coeffs) {
        return Err(Error::param(
            "radtan_coeffs",
            format!("{radtan_coeffs} (must be 4, 5 or 8)"),
        ));
    }
    let degree = opts.degree.unwrap_or(4);
    if !(2..crate::camera::ocam::MAX_COEFFS).contains(&degree) {
        return Err(Error::param(
            "degree",
            format!(
                "{degree} (must be in 2..{})",
                crate::camera::ocam::MAX_COEFFS
            ),
        ));
    }
    let fit_set = fit_samples(&all);
    let seed = Seed::of(&src)?;
    let rho_max = fit_set
        .iter()
        .map(|s| (s.px - seed.centre).length())
        .fold(1.0, f64::max);
    let t = Target {
        kind: target,
        width: src.width(),
        height: src.height(),
        radtan_coeffs,
        degree,
        radius: rho_max,
    };
    let p = solve(&t, &seed, &fit_set, covered)?;
    let camera = t.camera(&p)?;
    let report = evaluate(source, &camera, roll.as_ref(), opts)?;
    Ok(Fit {
        camera,
        report,
        roll,
    })
}

/// The fit's subset of the report's samples, with weights (see the [module docs](self)).
fn fit_samples(all: &[(u32, u32, Sample)]) -> Vec<Sample> {
    let k = ((all.len() as f64 / FIT_MAX_SAMPLES as f64).sqrt().ceil() as u32).max(1);
    let mut thetas: Vec<f64> = all.iter().map(|s| s.2.theta).collect();
    thetas.sort_by(f64::total_cmp);
    let band = thetas[((0.98 * thetas.len() as f64) as usize).min(thetas.len() - 1)];
    let dense = 1.0 / f64::from(k * k);
    all.iter()
        .filter_map(|&(i, j, s)| {
            if s.theta >= band && k > 1 {
                Some(Sample { w: dense, ..s })
            } else if i % k == 0 && j % k == 0 {
                Some(s)
            } else {
                None
            }
        })
        .collect()
}

/// The residuals of `p` over `set` with per-sample weights `w` (2 per sample), or `false`
/// where a sample has no projection.
fn residuals(t: &Target, set: &[Sample], w: &[f64], p: &[f64], out: &mut [f64]) -> bool {
    let Some(built) = t.build(p) else {
        return false;
    };
    for ((s, o), w) in set.iter().zip(out.chunks_exact_mut(2)).zip(w) {
        match built.project(s) {
            Some(q) if q.is_finite() => {
                let d = (q - s.px) * w.sqrt();
                o[0] = d.x;
                o[1] = d.y;
            }
            _ => return false,
        }
    }
    true
}

/// Plain and reweighted fits; the vector kept (see the [module docs](self)).
fn solve(t: &Target, seed: &Seed, set: &[Sample], covered: f64) -> Result<Vec<f64>> {
    let (lo, hi, typical) = t.bounds();
    let theta_max = covered.max(1e-12);
    let ring = |s: &Sample| ((s.theta / theta_max * RINGS as f64) as usize).min(RINGS - 1);
    let rings: Vec<usize> = set.iter().map(ring).collect();
    let mut scratch = vec![0.0; 2 * set.len()];
    let base: Vec<f64> = set.iter().map(|s| s.w).collect();
    let starts: Vec<Vec<f64>> = target::initial(t, seed, set)
        .into_iter()
        .filter(|p| residuals(t, set, &base, p, &mut scratch))
        .take(if t.kind == ModelKind::Ds {
            MAX_STARTS
        } else {
            1
        })
        .collect();
    if starts.is_empty() {
        return Err(Error::param(
            "target",
            format!(
                "no initial {} camera sees the covered field ({:.2}° off axis); pass a \
                 smaller max_angle_deg",
                t.kind,
                covered.to_degrees()
            ),
        ));
    }
    // Per-sample (unweighted) squared pixel errors of a vector.
    let errors = |p: &[f64]| -> Option<Vec<f64>> {
        let built: Built = t.build(p)?;
        set.iter()
            .map(|s| built.project(s).map(|q| q.distance_squared(s.px)))
            .collect()
    };
    let mut ring_w = [1.0; RINGS];
    let mut p = starts[0].clone();
    let mut kept: Option<(f64, Vec<f64>)> = None;
    let mut rms0 = f64::INFINITY;
    for round in 0..=ROUNDS {
        let w: Vec<f64> = base
            .iter()
            .zip(&rings)
            .map(|(b, &r)| b * ring_w[r])
            .collect();
        let f = |q: &[f64], out: &mut [f64]| residuals(t, set, &w, q, out);
        let prob = lm::Problem {
            len: 2 * set.len(),
            residuals: &f,
            lo: lo.clone(),
            hi: hi.clone(),
            typical: typical.clone(),
        };
        let sol = if round == 0 {
            // The plain fit from every start; the lowest cost is kept.
            starts
                .iter()
                .filter_map(|p0| lm::minimize(&prob, p0, MAX_ITER))
                .min_by(|a, b| a.cost.total_cmp(&b.cost))
        } else {
            lm::minimize(&prob, &p, MAX_ITER_ROUND)
        };
        let Some(sol) = sol else {
            break;
        };
        p = sol.p;
        let Some(e2) = errors(&p) else { break };
        let wsum: f64 = base.iter().sum();
        let rms = (e2.iter().zip(&base).map(|(e, b)| e * b).sum::<f64>() / wsum).sqrt();
        let max = e2.iter().fold(0.0f64, |m, &e| m.max(e)).sqrt();
        if round == 0 {
            rms0 = rms;
        }
        if rms <= 1.25 * rms0 && kept.as_ref().is_none_or(|(m, _)| max < *m) {
            kept = Some((max, p.clone()));
        }
        if rms == 0.0 {
            break;
        }
        // Lawson-style ring update.
        let mut ring_sq = [0.0; RINGS];
        let mut ring_n = [0.0; RINGS];
        for ((e, b), &r) in e2.iter().zip(&base).zip(&rings) {
            ring_sq[r] += e * b;
            ring_n[r] += b;
        }
        for r in 0..RINGS {
            if ring_n[r] > 0.0 {
                let f = (ring_sq[r] / ring_n[r]).sqrt() / rms;
                ring_w[r] *= f.clamp(0.5, 2.0);
            }
        }
        let mean = ring_w.iter().sum::<f64>() / RINGS as f64;
        ring_w.iter_mut().for_each(|w| *w /= mean);
    }
    kept.map(|k| k.1).ok_or_else(|| {
        Error::param(
            "target",
            format!("the {} fit found no valid camera", t.kind),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_roll_of_an_affine_is_its_rotation() {
        assert_eq!(affine_roll(1.0, 0.0, 0.0), 0.0);
        for phi in [-0.3f64, -0.01, 0.02, 0.5] {
            for a in [0.9, 1.0, 1.2] {
                // A = diag(a, 1 / cos) R(phi) = [a cos, -a sin; tan, 1].
                let (s, c) = phi.sin_cos();
                let (ac, ad, ae) = (a * c, -a * s, s / c);
                let got = affine_roll(ac, ad, ae);
                assert!((got - phi).abs() < 1e-12, "{phi} {a}: {got}");
                let (m01, m10) = affine_remainder(ac, ad, ae, got);
                assert!(m01.abs() < 1e-12 && m10.abs() < 1e-12, "{m01} {m10}");
            }
        }
    }

    #[test]
    fn strides_keep_the_report_small() {
        assert_eq!(eval_stride(512, 512), 1);
        assert_eq!(eval_stride(1600, 1600), 1);
        assert_eq!(eval_stride(1280, 960), 1);
        assert_eq!(eval_stride(4000, 3000), 2);
        assert_eq!(eval_stride(8192, 8192), 4);
        assert!((8192u64 / 4 + 1).pow(2) <= 2 * EVAL_MAX_PIXELS);
    }
}
