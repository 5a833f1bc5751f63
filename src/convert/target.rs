//! The fitted models as parameter vectors: layout, bounds, the camera a vector gives, the
//! projection the fit uses, and the initial values (models.md §3).

// Validity tests are written `!(a > b)`: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::{DVec2, DVec3};

use super::lm::linear_lsq;
use super::Sample;
use crate::camera::radtan::{distort, radial_limit_sq};
use crate::camera::{
    Camera, DoubleSphere, Eucm, Fov, Kb4, LensParams, Mei, ModelKind, OcamCoeffs, OcamModel,
    Projection, Radtan, Ucm,
};
use crate::error::{Error, Result};

/// A target model with its fixed choices (image size, coefficient counts).
#[derive(Debug, Clone)]
pub(crate) struct Target {
    pub kind: ModelKind,
    pub width: u32,
    pub height: u32,
    /// Radtan: distortion coefficients (4, 5 or 8).
    pub radtan_coeffs: usize,
    /// OCamCalib: the degree of ss (a1 is fixed at 0, as the toolbox does).
    pub degree: usize,
    /// OCamCalib: the radius (sensor units) the ss coefficients are scaled by in the vector
    /// (p_k = a_k R^k, so every entry is in pixels and the fit is well conditioned).
    pub radius: f64,
}

/// What the fit projects with: a validated camera, or OCamCalib's raw coefficients (solved
/// from the sample's own pixel, see [`Target::project`]).
pub(crate) enum Built {
    Lens(Camera),
    Ocam(OcamCoeffs),
    /// Radtan by its distortion formula with the radial validity bound only (the full check,
    /// tangential terms' Jacobian included, costs a scan per call; the fitted camera gets it
    /// from `Camera::new`, and the evaluation then refuses a ray outside it).
    Radtan {
        k: [f64; 12],
        f: DVec2,
        c: DVec2,
        r2_max: f64,
    },
    /// Mei likewise: Kalibr's bound z > -fovp |P| and the radial bound of its radtan part.
    Mei {
        k: [f64; 12],
        f: DVec2,
        c: DVec2,
        xi: f64,
        fovp: f64,
        r2_max: f64,
    },
}

const INF: f64 = f64::INFINITY;

impl Target {
    /// Number of parameters.
    pub fn len(&self) -> usize {
        match self.kind {
            ModelKind::Kb4 => 8,
            ModelKind::Radtan => 4 + self.radtan_coeffs,
            ModelKind::Mei => 9,
            ModelKind::Ucm | ModelKind::Fov => 5,
            ModelKind::Eucm | ModelKind::Ds => 6,
            ModelKind::Ocamcalib => self.degree + 5,
        }
    }

    /// (lower bounds, upper bounds, typical magnitudes).
    pub fn bounds(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = self.len();
        let mut lo = vec![-INF; n];
        let mut hi = vec![INF; n];
        let mut typ = vec![1e-2; n];
        if self.kind == ModelKind::Ocamcalib {
            // a0 < 0 (optical axis -z), a2.. free (pixels), xc yc, c > 0, d e.
            hi[0] = -1e-9;
            typ[..self.degree].iter_mut().for_each(|t| *t = 1.0);
            typ[self.degree] = 1.0;
            typ[self.degree + 1] = 1.0;
            lo[self.degree + 2] = 1e-6;
            return (lo, hi, typ);
        }
        // fx fy > 0, cx cy.
        lo[0] = 1e-9;
        lo[1] = 1e-9;
        typ[..4].iter_mut().for_each(|t| *t = 1.0);
        match self.kind {
            ModelKind::Mei => lo[4] = 0.0,
            ModelKind::Ucm => (lo[4], hi[4]) = (0.0, 1.0),
            ModelKind::Eucm => {
                (lo[4], hi[4]) = (0.0, 1.0);
                lo[5] = 1e-9;
            }
            ModelKind::Ds => {
                (lo[4], hi[4]) = (-1.0 + 1e-9, 1.0);
                (lo[5], hi[5]) = (0.0, 1.0);
            }
            ModelKind::Fov => (lo[4], hi[4]) = (1e-6, std::f64::consts::PI - 1e-6),
            _ => {}
        }
        (lo, hi, typ)
    }

    /// The OCamCalib coefficients of a vector (invpol a placeholder).
    fn ocam_coeffs(&self, p: &[f64]) -> OcamCoeffs {
        let d = self.degree;
        let mut ss = vec![0.0; d + 1];
        ss[0] = p[0];
        for k in 2..=d {
            ss[k] = p[k - 1] / self.radius.powi(k as i32);
        }
        OcamCoeffs {
            ss,
            invpol: vec![0.0],
            xc: p[d],
            yc: p[d + 1],
            c: p[d + 2],
            d: p[d + 3],
            e: p[d + 4],
            height: self.height,
            width: self.width,
        }
    }

    /// A non-OCamCalib camera of a vector (validated).
    fn lens_params(&self, p: &[f64]) -> Result<Camera> {
        let (width, height) = (self.width, self.height);
        let (fx, fy, cx, cy) = (p[0], p[1], p[2], p[3]);
        let params = match self.kind {
            ModelKind::Kb4 => LensParams::Kb4(Kb4 {
                width,
                height,
                fx,
                fy,
                cx,
                cy,
                k: [p[4], p[5], p[6], p[7]],
            }),
            ModelKind::Radtan => LensParams::Radtan(Radtan {
                width,
                height,
                fx,
                fy,
                cx,
                cy,
                skew: 0.0,
                dist: p[4..].to_vec(),
            }),
            ModelKind::Mei => LensParams::Mei(Mei {
                width,
                height,
                fx,
                fy,
                cx,
                cy,
                skew: 0.0,
                xi: p[4],
                dist: [p[5], p[6], p[7], p[8]],
            }),
            ModelKind::Ucm => LensParams::Ucm(Ucm {
                width,
                height,
                fx,
                fy,
                cx,
                cy,
                alpha: p[4],
            }),
            ModelKind::Eucm => LensParams::Eucm(Eucm {
                width,
                height,
                fx,
                fy,
                cx,
                cy,
                alpha: p[4],
                beta: p[5],
            }),
            ModelKind::Ds => LensParams::Ds(DoubleSphere {
                width,
                height,
                fx,
                fy,
                cx,
                cy,
                xi: p[4],
                alpha: p[5],
            }),
            ModelKind::Fov => LensParams::Fov(Fov {
                width,
                height,
                fx,
                fy,
                cx,
                cy,
                w: p[4],
            }),
            ModelKind::Ocamcalib => unreachable!("OCamCalib is built by ocam_coeffs"),
        };
        Camera::new(params)
    }

    /// What the fit projects with, or `None` for invalid parameters.
    pub fn build(&self, p: &[f64]) -> Option<Built> {
        if p.iter().any(|v| !v.is_finite()) {
            return None;
        }
        match self.kind {
            ModelKind::Ocamcalib => {
                let c = self.ocam_coeffs(p);
                (c.c - c.d * c.e > 1e-9).then_some(Built::Ocam(c))
            }
            ModelKind::Radtan => {
                if !(p[0] > 0.0 && p[1] > 0.0) {
                    return None;
                }
                let mut k = [0.0; 12];
                k[..self.radtan_coeffs].copy_from_slice(&p[4..]);
                let r2_max = radial_limit_sq(&k);
                Some(Built::Radtan {
                    k,
                    f: DVec2::new(p[0], p[1]),
                    c: DVec2::new(p[2], p[3]),
                    r2_max,
                })
            }
            ModelKind::Mei => {
                let xi = p[4];
                if !(p[0] > 0.0 && p[1] > 0.0 && xi >= 0.0) {
                    return None;
                }
                let mut k = [0.0; 12];
                k[..4].copy_from_slice(&p[5..9]);
                let lift = if xi > 1.0 { 1.0 / (xi * xi - 1.0) } else { INF };
                Some(Built::Mei {
                    k,
                    f: DVec2::new(p[0], p[1]),
                    c: DVec2::new(p[2], p[3]),
                    xi,
                    fovp: if xi <= 1.0 { xi } else { 1.0 / xi },
                    r2_max: radial_limit_sq(&k).min(lift),
                })
            }
            _ => self.lens_params(p).ok().map(Built::Lens),
        }
    }

    /// The final camera of a vector: the lens, or for OCamCalib the model with its inverse
    /// polynomial refitted ([`OcamModel::fit_inverse_polynomial`], default options).
    pub fn camera(&self, p: &[f64]) -> Result<Camera> {
        match self.kind {
            ModelKind::Ocamcalib => {
                let coeffs = self.ocam_coeffs(p);
                let trial = OcamModel::new(OcamCoeffs {
                    invpol: vec![1.0],
                    ..coeffs.clone()
                })?;
                let fit = trial.fit_inverse_polynomial(&Default::default())?;
                Ok(Camera::from(OcamModel::new(OcamCoeffs {
                    invpol: fit.invpol,
                    ..coeffs
                })?))
            }
            _ => self.lens_params(p),
        }
    }
}

impl Built {
    /// The target pixel (row, col) of sample `s`'s ray, or `None` where the target cannot
    /// see it. OCamCalib: Newton on n ss(rho) - z rho = 0 from the radius of the sample's own
    /// pixel (the fit's residuals are small, so the root sought is the one next to it; the
    /// report's independent evaluation uses the library's exact inverse, which takes the
    /// smallest root, and so would show a fit that settled on another).
    #[inline]
    pub fn project(&self, s: &Sample) -> Option<DVec2> {
        match self {
            Built::Lens(cam) => {
                // Non-OCamCalib models have one projection; no table is built.
                cam.projector().world2cam(s.ray, Projection::Exact)
            }
            Built::Radtan { k, f, c, r2_max } => {
                let cv = crate::camera::ocam_to_cv(s.ray);
                if !(cv.z > 0.0) {
                    return None;
                }
                let m = DVec2::new(cv.x / cv.z, cv.y / cv.z);
                if !(m.length_squared() < *r2_max) {
                    return None;
                }
                let uv = distort(k, m).0 * *f + *c;
                Some(DVec2::new(uv.y, uv.x))
            }
            Built::Mei {
                k,
                f,
                c,
                xi,
                fovp,
                r2_max,
            } => {
                let cv = crate::camera::ocam_to_cv(s.ray);
                let d = cv.length();
                let den = cv.z + xi * d;
                if !(cv.z > -fovp * d && den > 0.0) {
                    return None;
                }
                let q = DVec2::new(cv.x / den, cv.y / den);
                if !(q.length_squared() < *r2_max) {
                    return None;
                }
                let uv = distort(k, q).0 * *f + *c;
                Some(DVec2::new(uv.y, uv.x))
            }
            Built::Ocam(c) => {
                let ray = s.ray;
                let n = ray.x.hypot(ray.y);
                if n == 0.0 {
                    return (ray.z < 0.0).then_some(DVec2::new(c.xc, c.yc));
                }
                let mut rho = c.inverse_affine(s.px.x, s.px.y).length();
                for _ in 0..30 {
                    let (f, df) = poly_d(&c.ss, rho);
                    let g = n * f - ray.z * rho;
                    let dg = n * df - ray.z;
                    if dg == 0.0 {
                        return None;
                    }
                    let step = g / dg;
                    rho -= step;
                    if !(rho >= 0.0 && rho.is_finite()) {
                        return None;
                    }
                    if step.abs() <= 1e-13 * rho.max(1.0) {
                        break;
                    }
                }
                let (u, v) = (ray.x / n * rho, ray.y / n * rho);
                Some(DVec2::new(u * c.c + v * c.d + c.xc, u * c.e + v + c.yc))
            }
        }
    }
}

/// A polynomial (ascending) and its derivative at `x` (Horner).
#[inline]
fn poly_d(p: &[f64], x: f64) -> (f64, f64) {
    let (mut v, mut dv) = (0.0, 0.0);
    for &a in p.iter().rev() {
        dv = dv * x + v;
        v = v * x + a;
    }
    (v, dv)
}

/// The source's geometry the initial values start from.
pub(crate) struct Seed {
    /// The optical axis' pixel (row, col).
    pub centre: DVec2,
    /// The pixels per radian at the axis along columns (u) and rows (v).
    pub fu: f64,
    /// See `fu`.
    pub fv: f64,
}

impl Seed {
    /// From the source camera: its centre and the slope of its projection at the axis.
    pub fn of(source: &Camera) -> Result<Seed> {
        let centre = source.centre();
        let proj = source.projector();
        let delta: f64 = 1e-4;
        let (s, c) = delta.sin_cos();
        let px = |cv: DVec3| {
            proj.world2cam(crate::camera::cv_to_ocam(cv), Projection::Exact)
                .filter(|p| p.is_finite())
        };
        let (Some(pu), Some(pv)) = (px(DVec3::new(s, 0.0, c)), px(DVec3::new(0.0, s, c))) else {
            return Err(Error::param(
                "source",
                "the source camera does not see the rays next to its optical axis",
            ));
        };
        let fu = (pu - centre).length() / delta;
        let fv = (pv - centre).length() / delta;
        if !(fu > 0.0 && fv > 0.0 && fu.is_finite() && fv.is_finite()) {
            return Err(Error::param(
                "source",
                "no focal length at the optical axis",
            ));
        }
        Ok(Seed { centre, fu, fv })
    }
}

/// A sample's normalised radius (the pixel offset over the axis focal lengths) and its
/// ray's off-axis angle.
fn radial(seed: &Seed, s: &Sample) -> (f64, f64) {
    let d = s.px - seed.centre;
    let m = DVec2::new(d.y / seed.fu, d.x / seed.fv);
    (m.length(), s.theta)
}

/// UCM's alpha in closed form from the samples: with unit rays (sin t, cos t) and radius
/// rho (focal units), rho (alpha (1 - cos t) + cos t) = sin t, least squares in alpha.
fn ucm_alpha(seed: &Seed, samples: &[Sample]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for s in samples {
        let (rho, t) = radial(seed, s);
        let a = rho * (1.0 - t.cos());
        let b = t.sin() - rho * t.cos();
        num += a * b;
        den += a * a;
    }
    if den > 0.0 {
        (num / den).clamp(0.01, 0.99)
    } else {
        0.5
    }
}

/// The initial vectors to try, best first (models.md §3): the fit starts from the first
/// whose every sample projects.
pub(crate) fn initial(t: &Target, seed: &Seed, samples: &[Sample]) -> Vec<Vec<f64>> {
    let (fu, fv) = (seed.fu, seed.fv);
    let (cx, cy) = (seed.centre.y, seed.centre.x);
    let theta_max = samples.iter().map(|s| s.theta).fold(0.0, f64::max);
    let mut out = Vec::new();
    match t.kind {
        ModelKind::Kb4 => {
            // d(theta) = rho: linear in k1..k4 with the axis focal length.
            let rows: Vec<Vec<f64>> = samples
                .iter()
                .map(|s| {
                    let t = s.theta;
                    vec![t.powi(3), t.powi(5), t.powi(7), t.powi(9)]
                })
                .collect();
            let b: Vec<f64> = samples
                .iter()
                .map(|s| {
                    let (rho, t) = radial(seed, s);
                    rho - t
                })
                .collect();
            if let Some(k) = linear_lsq(&rows, &b, 4) {
                out.push(vec![fu, fv, cx, cy, k[0], k[1], k[2], k[3]]);
            }
            out.push(vec![fu, fv, cx, cy, 0.0, 0.0, 0.0, 0.0]);
        }
        ModelKind::Radtan => {
            // The central pinhole: rho = r (1 + k1 r^2 + k2 r^4 [+ k3 r^6]), r = tan(theta).
            let n = t.radtan_coeffs;
            let radial_terms: usize = if n >= 5 { 3 } else { 2 };
            let front: Vec<&Sample> = samples.iter().filter(|s| s.theta < 1.5).collect();
            let rows: Vec<Vec<f64>> = front
                .iter()
                .map(|s| {
                    let r = s.theta.tan();
                    (1..=radial_terms)
                        .map(|k| r.powi(2 * k as i32 + 1))
                        .collect()
                })
                .collect();
            let b: Vec<f64> = front
                .iter()
                .map(|s| radial(seed, s).0 - s.theta.tan())
                .collect();
            let mut base = vec![fu, fv, cx, cy];
            base.extend(std::iter::repeat_n(0.0, n));
            if let Some(k) = linear_lsq(&rows, &b, radial_terms) {
                let mut v = base.clone();
                v[4] = k[0];
                v[5] = k[1];
                if radial_terms == 3 {
                    v[8] = k[2];
                }
                out.push(v);
            }
            out.push(base);
        }
        ModelKind::Ucm | ModelKind::Eucm | ModelKind::Ds | ModelKind::Mei => {
            let alpha = ucm_alpha(seed, samples);
            if t.kind == ModelKind::Ds {
                // Also from the other side of xi (the axis slope is f / (1 + xi)).
                for xi in [0.5, -0.3] {
                    let k = 1.0 + xi;
                    out.push(vec![fu * k, fv * k, cx, cy, xi, alpha]);
                }
            }
            // Towards alpha = 0.5 (the widest field), should the closed form not see it all.
            for a in [alpha, 0.75 * alpha + 0.125, 0.5 * alpha + 0.25, 0.5] {
                out.push(match t.kind {
                    ModelKind::Ucm => vec![fu, fv, cx, cy, a],
                    ModelKind::Eucm => vec![fu, fv, cx, cy, a, 1.0],
                    ModelKind::Ds => vec![fu, fv, cx, cy, 0.0, a],
                    _ => {
                        let k = 1.0 / (1.0 - a);
                        vec![fu * k, fv * k, cx, cy, a * k, 0.0, 0.0, 0.0, 0.0]
                    }
                });
            }
        }
        ModelKind::Fov => {
            // w so that the edge sample's radius matches: rho_e = atan2(2 t sin, cos) / (2 t),
            // t = tan(w / 2), decreasing in w; then f = slope w / (2 t).
            let edge = samples
                .iter()
                .max_by(|a, b| a.theta.total_cmp(&b.theta))
                .map(|s| radial(seed, s));
            let g = |w: f64, (rho, th): (f64, f64)| {
                let tt = (0.5 * w).tan();
                (2.0 * tt * th.sin()).atan2(th.cos()) / (2.0 * tt) - rho
            };
            let mut w = 1.0;
            if let Some(e) = edge {
                let (mut a, mut b) = (1e-3, std::f64::consts::PI - 1e-3);
                if g(a, e) > 0.0 && g(b, e) < 0.0 {
                    for _ in 0..100 {
                        let m = 0.5 * (a + b);
                        if g(m, e) > 0.0 {
                            a = m;
                        } else {
                            b = m;
                        }
                    }
                    w = 0.5 * (a + b);
                }
            }
            let k = w / (2.0 * (0.5 * w).tan());
            out.push(vec![fu * k, fv * k, cx, cy, w]);
            out.push(vec![
                fu * 0.5 / (0.25f64).tan(),
                fv * 0.5 / (0.25f64).tan(),
                cx,
                cy,
                1.0,
            ]);
        }
        ModelKind::Ocamcalib => {
            // Centre and affine from the seed (c = fv / fu: ss in units of the column
            // focal length), then ss linear: ss(rho) = rho z / |(x, y)|.
            let d = t.degree;
            let c = fv / fu;
            let coeffs = OcamCoeffs {
                ss: vec![-1.0],
                invpol: vec![0.0],
                xc: seed.centre.x,
                yc: seed.centre.y,
                c,
                d: 0.0,
                e: 0.0,
                height: t.height,
                width: t.width,
            };
            let mut rows = Vec::new();
            let mut b = Vec::new();
            for s in samples {
                let n = s.ray.x.hypot(s.ray.y);
                if n == 0.0 {
                    continue;
                }
                let rho = coeffs.inverse_affine(s.px.x, s.px.y).length();
                let x = rho / t.radius;
                let mut row = vec![1.0];
                row.extend((2..=d).map(|k| x.powi(k as i32)));
                rows.push(row);
                b.push(rho * s.ray.z / n);
            }
            if let Some(a) = linear_lsq(&rows, &b, d) {
                let mut v = a;
                v.extend([seed.centre.x, seed.centre.y, c, 0.0, 0.0]);
                out.push(v);
            }
            // The equidistant lens through the edge, should the linear fit fail.
            let f = fu;
            let _ = theta_max;
            let mut v = vec![-f];
            v.extend((2..=d).map(|_| 0.0));
            v.extend([seed.centre.x, seed.centre.y, c, 0.0, 0.0]);
            out.push(v);
        }
    }
    out
}
