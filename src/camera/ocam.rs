//! The Scaramuzza / OCamCalib omnidirectional camera model, f64, exactly as its toolbox computes it.
//!
//! Conventions (see `shared/ocamcalib.md`): pixels are (row, col), 0-based, integer values at pixel
//! centres; the camera frame has x along rows (down), y along columns (right) and, because
//! `ss[0] < 0`, the optical axis along **-z**.

use glam::{DVec2, DVec3};

use crate::error::{Error, Result};

/// Largest number of coefficients accepted in `ss` or `invpol` (real files have at most ~35).
pub const MAX_COEFFS: usize = 64;

/// The largest sum of |coefficient| x |variable|^k a polynomial may reach over its domain (ss
/// up to the image's largest radius, invpol up to |theta| = pi/2); real lenses reach 1e3-1e5.
pub const MAX_POLY_TERMS: f64 = 1e30;

/// Largest image side accepted, in pixels (far beyond any sensor; guards against absurd files).
pub const MAX_IMAGE_SIDE: u32 = 1 << 17;

/// Number of uniform intervals over the lens radius used to bracket the first root in
/// [`OcamModel::world2cam_exact`]. The elevation curve of a real lens is monotone, so one
/// interval would do; 1024 also brackets the first crossing of curves that turn back within
/// the image (a polynomial extrapolated past its calibrated range), and the table costs ~20 µs.
const EXACT_BRACKETS: usize = 1024;

/// Safeguarded Newton stops when a step is below this fraction of the root (a few ulps).
const NEWTON_REL_STEP: f64 = 4.0 * f64::EPSILON;

/// Upper bound on Newton/bisection iterations (bisection alone halves the bracket 100 times).
const NEWTON_MAX_ITER: usize = 100;

/// Samples over the lens radius for the field of view and the invpol fit.
const RADIAL_SAMPLES: usize = 4096;

/// The plain coefficients of an OCamCalib camera model, as stored in `calib_results.txt`.
///
/// Free to edit; [`OcamModel::new`] checks them ([`OcamCoeffs::validate`]) and gives the
/// validated model every operation takes.
#[derive(Debug, Clone, PartialEq)]
pub struct OcamCoeffs {
    /// Direct polynomial (pixel -> ray) coefficients a0, a1, ... in ascending powers of rho.
    pub ss: Vec<f64>,
    /// Inverse polynomial (ray -> pixel) coefficients in ascending powers of theta.
    pub invpol: Vec<f64>,
    /// Distortion centre, row (0-based).
    pub xc: f64,
    /// Distortion centre, column (0-based).
    pub yc: f64,
    /// Affine parameter c (stretch matrix `[c d; e 1]`).
    pub c: f64,
    /// Affine parameter d.
    pub d: f64,
    /// Affine parameter e.
    pub e: f64,
    /// Image height in pixels (rows).
    pub height: u32,
    /// Image width in pixels (columns).
    pub width: u32,
}

/// A validated OCamCalib camera model: coefficients that passed [`OcamCoeffs::validate`].
///
/// Built only by [`OcamModel::new`] (or the parsers and methods that call it), so every holder
/// can rely on its invariants without checking again. Reads go through `Deref` to
/// [`OcamCoeffs`] (`model.xc`, `model.ss`); to change a value, edit a copy
/// ([`coeffs`](Self::coeffs) or [`into_coeffs`](Self::into_coeffs)) and validate it again.
#[derive(Debug, Clone, PartialEq)]
pub struct OcamModel {
    coeffs: OcamCoeffs,
}

impl OcamModel {
    /// Validates `coeffs` ([`OcamCoeffs::validate`]), naming the first invariant broken.
    pub fn new(coeffs: OcamCoeffs) -> Result<Self> {
        coeffs.validate()?;
        Ok(OcamModel { coeffs })
    }

    /// The model's coefficients.
    pub fn coeffs(&self) -> &OcamCoeffs {
        &self.coeffs
    }

    /// The coefficients, to edit and pass to [`OcamModel::new`] again.
    pub fn into_coeffs(self) -> OcamCoeffs {
        self.coeffs
    }
}

impl std::ops::Deref for OcamModel {
    type Target = OcamCoeffs;

    fn deref(&self) -> &OcamCoeffs {
        &self.coeffs
    }
}

impl TryFrom<OcamCoeffs> for OcamModel {
    type Error = Error;

    fn try_from(coeffs: OcamCoeffs) -> Result<Self> {
        OcamModel::new(coeffs)
    }
}

impl From<OcamModel> for OcamCoeffs {
    fn from(model: OcamModel) -> Self {
        model.coeffs
    }
}

/// The field of view of a calibration, in degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldOfView {
    /// The largest off-axis angle (from the optical axis) reached inside the image.
    pub max_off_axis_deg: f64,
    /// Full angle along the row through the centre, left edge to right edge.
    pub horizontal_deg: f64,
    /// Full angle along the column through the centre, top edge to bottom edge.
    pub vertical_deg: f64,
    /// Full angle corner to opposite corner (the larger of the two diagonals).
    pub diagonal_deg: f64,
}

/// How well a world -> pixel map round-trips pixels of the image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoundTripError {
    /// Largest pixel distance between a pixel and its round trip.
    pub max_px: f64,
    /// Root mean square of that distance over the pixels checked.
    pub rms_px: f64,
    /// The pixel (row, col) with the largest error.
    pub worst: (u32, u32),
    /// Number of pixels checked.
    pub count: u64,
    /// Pixels whose ray could not be mapped back at all.
    pub failures: u64,
}

/// Options of [`OcamModel::fit_inverse_polynomial`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InvpolFitOptions {
    /// Requested largest pixel error over the image; the lowest degree reaching it is chosen.
    pub max_error_px: f64,
    /// Highest degree tried (the polynomial then has `max_degree + 1` coefficients).
    pub max_degree: usize,
}

impl Default for InvpolFitOptions {
    fn default() -> Self {
        InvpolFitOptions {
            // A tenth of the toolbox's typical 1e-3..3e-3 px RMS over its fitted range.
            max_error_px: 1e-3,
            max_degree: 30,
        }
    }
}

/// The result of [`OcamModel::fit_inverse_polynomial`].
#[derive(Debug, Clone, PartialEq)]
pub struct InvpolFit {
    /// The fitted coefficients, ascending powers of theta (a drop-in `invpol`).
    pub invpol: Vec<f64>,
    /// The polynomial's degree (`invpol.len() - 1`).
    pub degree: usize,
    /// Largest pixel error of the round trip over every pixel of the image.
    pub max_error_px: f64,
    /// RMS pixel error of the round trip over every pixel of the image.
    pub rms_error_px: f64,
    /// Whether `max_error_px` met the requested bound (else the best degree tried is returned).
    pub target_met: bool,
}

/// Evaluates a polynomial the way the toolbox's C code does: running powers, ascending terms.
///
/// `p[0] + p[1] x + p[2] x^2 + ...` with `x^i` accumulated by repeated multiplication (not
/// Horner), so that results are bit-for-bit those of `cam2world` / `world2cam` in C.
#[inline]
pub fn poly_toolbox(p: &[f64], x: f64) -> f64 {
    let mut acc = p[0];
    let mut x_i = 1.0;
    for &a in &p[1..] {
        x_i *= x;
        acc += x_i * a;
    }
    acc
}

/// Horner evaluation of a polynomial and its derivative (for Newton steps).
#[inline]
fn poly_and_derivative(p: &[f64], x: f64) -> (f64, f64) {
    let mut v = 0.0;
    let mut dv = 0.0;
    for &a in p.iter().rev() {
        dv = dv * x + v;
        v = v * x + a;
    }
    (v, dv)
}

impl OcamCoeffs {
    /// Checks every invariant the model's formulas rely on, naming the first one broken.
    ///
    /// [`OcamModel::new`] runs it; a built [`OcamModel`] has passed it.
    pub fn validate(&self) -> Result<()> {
        let finite = |name: &'static str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Error::param(name, format!("{v} is not a finite number")))
            }
        };
        for (name, p) in [("ss", &self.ss), ("invpol", &self.invpol)] {
            if p.is_empty() || p.len() > MAX_COEFFS {
                return Err(Error::param(
                    name,
                    format!("{} coefficients (expected 1 to {MAX_COEFFS})", p.len()),
                ));
            }
            if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                return Err(Error::param(name, format!("coefficient {v} is not finite")));
            }
        }
        if self.ss[0] >= 0.0 {
            return Err(Error::param(
                "ss",
                format!(
                    "a0 = {} must be negative (OCamCalib's optical axis is -z; MATLAB's \
                     fisheyeIntrinsics stores a positive a0 for z forward)",
                    self.ss[0]
                ),
            ));
        }
        finite("xc", self.xc)?;
        finite("yc", self.yc)?;
        finite("c", self.c)?;
        finite("d", self.d)?;
        finite("e", self.e)?;
        let det = self.c - self.d * self.e;
        if det == 0.0 || !(1.0 / det).is_finite() {
            return Err(Error::param(
                "affine",
                format!("c - d*e = {det}: the stretch matrix [c d; e 1] is singular"),
            ));
        }
        for (name, v) in [("height", self.height), ("width", self.width)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return Err(Error::param(
                    name,
                    format!("{v} pixels (expected 1 to {MAX_IMAGE_SIDE})"),
                ));
            }
        }
        // The centre lies within the image or at most one image size beyond its edges.
        let (h, w) = (self.height as f64, self.width as f64);
        if !((-h..=2.0 * h).contains(&self.xc) && (-w..=2.0 * w).contains(&self.yc)) {
            return Err(Error::param(
                "centre",
                format!(
                    "row {}, col {} is more than one image size ({}x{}) outside the image",
                    self.xc, self.yc, self.width, self.height
                ),
            ));
        }
        // Each polynomial's terms stay far inside f64 and f32 range over its domain (real
        // lenses: ~1e3-1e5), so no field of view or kernel value becomes inf or NaN.
        let r = self.max_radius();
        let half_pi = std::f64::consts::FRAC_PI_2;
        for (name, p, x) in [("ss", &self.ss, r), ("invpol", &self.invpol, half_pi)] {
            let size: f64 = p.iter().zip(0..).map(|(a, k)| a.abs() * x.powi(k)).sum();
            if size.is_nan() || size > MAX_POLY_TERMS {
                return Err(Error::param(
                    name,
                    format!(
                        "its terms reach {size:e} over the lens (radius up to {r:.1} px): \
                         coefficients far too large for a camera (limit {MAX_POLY_TERMS:e})"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The inverse affine map, pixel (row, col) -> sensor-plane (u, v), as in `cam2world`.
    #[inline]
    pub fn inverse_affine(&self, row: f64, col: f64) -> DVec2 {
        let invdet = 1.0 / (self.c - self.d * self.e);
        DVec2::new(
            invdet * ((row - self.xc) - self.d * (col - self.yc)),
            invdet * (-self.e * (row - self.xc) + self.c * (col - self.yc)),
        )
    }

    /// The largest sensor radius rho reached inside the image (at a corner of its pixel area,
    /// which spans -0.5 .. H-0.5 by -0.5 .. W-0.5): the domain of the lens polynomial.
    pub fn max_radius(&self) -> f64 {
        let (h, w) = (self.height as f64 - 0.5, self.width as f64 - 0.5);
        [(-0.5, -0.5), (-0.5, w), (h, -0.5), (h, w)]
            .iter()
            .map(|&(r, c)| self.inverse_affine(r, c).length())
            .fold(0.0, f64::max)
    }
}

impl OcamModel {
    /// The same lens for images resampled by `scale` (e.g. 0.5 for half resolution) to
    /// `width` x `height`: pixel centres map by x' = scale (x + 0.5) - 0.5, radii by `scale`.
    pub fn scaled(&self, scale: f64, width: u32, height: u32) -> Result<OcamModel> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(Error::param("scale", format!("{scale} (must be > 0)")));
        }
        OcamModel::new(OcamCoeffs {
            // ss'(rho') = scale ss(rho' / scale): a_k' = a_k scale^(1 - k).
            ss: self
                .ss
                .iter()
                .zip(0..)
                .map(|(a, k)| a * scale.powi(1 - k))
                .collect(),
            invpol: self.invpol.iter().map(|a| a * scale).collect(),
            xc: scale * (self.xc + 0.5) - 0.5,
            yc: scale * (self.yc + 0.5) - 0.5,
            width,
            height,
            ..self.coeffs.clone()
        })
    }

    /// Pixel (row, col) -> unit ray, bit-for-bit the toolbox's `cam2world` in double.
    pub fn cam2world(&self, row: f64, col: f64) -> DVec3 {
        let invdet = 1.0 / (self.c - self.d * self.e);
        let xp = invdet * ((row - self.xc) - self.d * (col - self.yc));
        let yp = invdet * (-self.e * (row - self.xc) + self.c * (col - self.yc));
        let r = (xp * xp + yp * yp).sqrt();
        let zp = poly_toolbox(&self.ss, r);
        let invnorm = 1.0 / (xp * xp + yp * yp + zp * zp).sqrt();
        DVec3::new(invnorm * xp, invnorm * yp, invnorm * zp)
    }

    /// Ray (any scale) -> pixel (row, col), bit-for-bit the toolbox's `world2cam` (invpol).
    ///
    /// A point on the z axis (`X = Y = 0`) gives exactly `(xc, yc)`, whatever `Z` is.
    pub fn world2cam(&self, p: DVec3) -> DVec2 {
        let norm = (p.x * p.x + p.y * p.y).sqrt();
        if norm == 0.0 {
            return DVec2::new(self.xc, self.yc);
        }
        let theta = (p.z / norm).atan();
        let invnorm = 1.0 / norm;
        let rho = poly_toolbox(&self.invpol, theta);
        let x = p.x * invnorm * rho;
        let y = p.y * invnorm * rho;
        DVec2::new(x * self.c + y * self.d + self.xc, x * self.e + y + self.yc)
    }

    /// The affine map from sensor-plane (u, v) to pixel (row, col).
    #[inline]
    pub fn affine(&self, u: f64, v: f64) -> DVec2 {
        DVec2::new(u * self.c + v * self.d + self.xc, u * self.e + v + self.yc)
    }

    /// The smallest sensor radius reached inside the image (0 when the centre is inside it).
    fn min_radius(&self) -> f64 {
        let (h, w) = (self.height as f64 - 0.5, self.width as f64 - 0.5);
        let r = self.xc.clamp(-0.5, h);
        let c = self.yc.clamp(-0.5, w);
        self.inverse_affine(r, c).length()
    }

    /// Off-axis angle (radians from the -z optical axis) of the ray at sensor radius `rho`.
    #[inline]
    pub fn off_axis_angle(&self, rho: f64) -> f64 {
        rho.atan2(-poly_toolbox(&self.ss, rho))
    }

    /// The exact inverse of [`cam2world`](Self::cam2world): ray (any scale) -> pixel (row, col).
    ///
    /// Solves `ss(rho) - tan(theta) rho = 0` (as `n ss(rho) - Z rho = 0`, which stays finite at
    /// any elevation, lenses wider than 180° included) for its smallest positive root within the
    /// lens domain `[0, max_radius()]`, by bracketing and safeguarded Newton, then applies the
    /// affine map. Returns `None` for a ray the lens cannot see (no root inside the image's
    /// radius range, a zero or non-finite vector, or the backward axis). A visible ray may still
    /// land outside the image rectangle (within the radius of its corners), like `world2cam`.
    ///
    /// ```
    /// use omniwarp::OcamModel;
    /// let m = omniwarp::io::ocamcalib::parse_str(omniwarp::assets::SAMPLE_CALIB, "sample")?;
    /// let ray = m.cam2world(100.0, 200.0);
    /// let px = m.world2cam_exact(ray).unwrap();
    /// assert!((px.x - 100.0).abs() < 1e-9 && (px.y - 200.0).abs() < 1e-9);
    /// # Ok::<(), omniwarp::Error>(())
    /// ```
    pub fn world2cam_exact(&self, p: DVec3) -> Option<DVec2> {
        self.exact_inverse().world2cam(p)
    }

    /// The exact inverse with its bracketing table built once, for mapping many rays.
    pub fn exact_inverse(&self) -> ExactInverse<'_> {
        ExactInverse::new(self)
    }

    /// The field of view of the calibration, from the exact model over the image.
    pub fn field_of_view(&self) -> FieldOfView {
        let (r0, r1) = (self.min_radius(), self.max_radius());
        // Every radius between the smallest and the largest is reached inside the (connected)
        // image, so the largest off-axis angle is the maximum of the curve over [r0, r1].
        let max_off_axis = (0..=RADIAL_SAMPLES)
            .map(|k| self.off_axis_angle(r0 + (r1 - r0) * k as f64 / RADIAL_SAMPLES as f64))
            .fold(0.0, f64::max);
        let off = |row: f64, col: f64| {
            let ray = self.cam2world(row, col);
            (ray.x.hypot(ray.y)).atan2(-ray.z)
        };
        let (h, w) = (self.height as f64 - 0.5, self.width as f64 - 0.5);
        let across = |a: (f64, f64), b: (f64, f64)| (off(a.0, a.1) + off(b.0, b.1)).to_degrees();
        FieldOfView {
            max_off_axis_deg: max_off_axis.to_degrees(),
            horizontal_deg: across((self.xc, -0.5), (self.xc, w)),
            vertical_deg: across((-0.5, self.yc), (h, self.yc)),
            diagonal_deg: across((-0.5, -0.5), (h, w)).max(across((-0.5, w), (h, -0.5))),
        }
    }

    /// Round-trip error pixel -> [`cam2world`](Self::cam2world) -> `inverse` over every pixel
    /// of the image (`stride` 1) or every `stride`-th row and column.
    pub fn round_trip_error(
        &self,
        stride: u32,
        inverse: impl Fn(DVec3) -> Option<DVec2>,
    ) -> RoundTripError {
        let stride = stride.max(1);
        let mut out = RoundTripError {
            max_px: 0.0,
            rms_px: 0.0,
            worst: (0, 0),
            count: 0,
            failures: 0,
        };
        let mut sum_sq = 0.0;
        for row in (0..self.height).step_by(stride as usize) {
            for col in (0..self.width).step_by(stride as usize) {
                let p = DVec2::new(row as f64, col as f64);
                out.count += 1;
                match inverse(self.cam2world(p.x, p.y)) {
                    Some(q) if q.is_finite() => {
                        let err = q.distance(p);
                        sum_sq += err * err;
                        if err > out.max_px {
                            out.max_px = err;
                            out.worst = (row, col);
                        }
                    }
                    _ => out.failures += 1,
                }
            }
        }
        let ok = (out.count - out.failures).max(1);
        out.rms_px = (sum_sq / ok as f64).sqrt();
        out
    }

    /// Round-trip error of the toolbox's invpol [`world2cam`](Self::world2cam) over every pixel.
    pub fn invpol_error(&self) -> RoundTripError {
        self.round_trip_error(1, |ray| Some(self.world2cam(ray)))
    }

    /// Refits `invpol` by least squares in f64 over the full radius range of the image.
    ///
    /// Samples the exact curve rho -> theta = atan(ss(rho) / rho) uniformly in rho over
    /// `[0, max_radius()]` (up to where the curve stops rising, if it turns back inside the
    /// image), fits rho(theta) for degrees 1, 2, ... and keeps the lowest degree whose round-trip
    /// error over every pixel of the image is at most `opts.max_error_px`.
    pub fn fit_inverse_polynomial(&self, opts: &InvpolFitOptions) -> Result<InvpolFit> {
        // No `validate()` here any more: an `OcamModel` has passed it when it was built.
        if opts.max_error_px.is_nan()
            || opts.max_error_px <= 0.0
            || opts.max_degree == 0
            || opts.max_degree >= MAX_COEFFS
        {
            return Err(Error::param(
                "invpol fit",
                format!(
                    "max_error_px {} must be > 0 and max_degree {} in 1..{MAX_COEFFS}",
                    opts.max_error_px, opts.max_degree
                ),
            ));
        }
        let r1 = self.max_radius();
        let mut thetas = Vec::with_capacity(RADIAL_SAMPLES + 1);
        let mut rhos = Vec::with_capacity(RADIAL_SAMPLES + 1);
        for k in 0..=RADIAL_SAMPLES {
            let rho = r1 * k as f64 / RADIAL_SAMPLES as f64;
            let theta = poly_toolbox(&self.ss, rho).atan2(rho);
            if thetas.last().is_some_and(|&t| theta <= t) {
                break; // the curve turns back: rho(theta) is no longer a function
            }
            thetas.push(theta);
            rhos.push(rho);
        }
        if thetas.len() < 2 {
            return Err(Error::param(
                "ss",
                "the lens curve does not rise from the optical axis; nothing to fit",
            ));
        }
        // Degree selection on the radial samples: a radial error drho moves the pixel by at most
        // sigma_max([c d; e 1]) * drho, so this bound is conservative for every direction.
        let stretch = self.stretch_norm();
        let mut best: Option<(f64, Vec<f64>)> = None;
        for degree in 1..=opts.max_degree.min(thetas.len() - 1) {
            let Some(coeffs) = crate::camera::lsq::polyfit(&thetas, &rhos, degree) else {
                continue;
            };
            let radial_max = thetas
                .iter()
                .zip(&rhos)
                .map(|(&t, &r)| (poly_toolbox(&coeffs, t) - r).abs())
                .fold(0.0, f64::max)
                * stretch;
            let better = best.as_ref().is_none_or(|(e, _)| radial_max < *e);
            if better {
                best = Some((radial_max, coeffs));
            }
            if radial_max <= opts.max_error_px {
                break;
            }
        }
        let (_, invpol) = best
            .ok_or_else(|| Error::param("invpol fit", "no degree gave a solvable least squares"))?;
        // Built without `new` on purpose, as before: the fit is reported whatever its
        // coefficients (a caller puts them in a model through `OcamModel::new`, which checks
        // them); `invpol_error` only evaluates the non-empty polynomials, which cannot fail.
        let trial = OcamModel {
            coeffs: OcamCoeffs {
                invpol,
                ..self.coeffs.clone()
            },
        };
        let err = trial.invpol_error();
        Ok(InvpolFit {
            degree: trial.invpol.len() - 1,
            max_error_px: err.max_px,
            rms_error_px: err.rms_px,
            target_met: err.max_px <= opts.max_error_px,
            invpol: trial.into_coeffs().invpol,
        })
    }

    /// The largest singular value of the stretch matrix `[c d; e 1]`.
    fn stretch_norm(&self) -> f64 {
        let t = self.c * self.c + self.d * self.d + self.e * self.e + 1.0;
        let det = self.c - self.d * self.e;
        ((t + (t * t - 4.0 * det * det).max(0.0).sqrt()) / 2.0).sqrt()
    }
}

/// The exact inverse of [`OcamModel::cam2world`] with a bracketing table.
///
/// The table holds the running maximum of the ray elevation atan2(ss(rho), rho) on a uniform
/// grid over `[0, max_radius()]`, so the first grid interval where a ray's elevation is reached
/// is found by binary search; a safeguarded Newton iteration then polishes the root to a few
/// ulps. See [`OcamModel::world2cam_exact`].
#[derive(Debug, Clone)]
pub struct ExactInverse<'a> {
    model: &'a OcamModel,
    rho_max: f64,
    running_max: Vec<f64>,
}

impl<'a> ExactInverse<'a> {
    /// Builds the table for `model`.
    pub fn new(model: &'a OcamModel) -> Self {
        let rho_max = model.max_radius();
        let mut best = f64::NEG_INFINITY;
        let running_max = (0..=EXACT_BRACKETS)
            .map(|k| {
                let r = Self::grid(rho_max, k);
                best = best.max(poly_toolbox(&model.ss, r).atan2(r));
                best
            })
            .collect();
        ExactInverse {
            model,
            rho_max,
            running_max,
        }
    }

    #[inline]
    fn grid(rho_max: f64, k: usize) -> f64 {
        rho_max * k as f64 / EXACT_BRACKETS as f64
    }

    /// The largest sensor radius of the lens domain.
    pub fn rho_max(&self) -> f64 {
        self.rho_max
    }

    /// Ray (any scale) -> pixel (row, col), or `None` where the lens cannot see the ray.
    pub fn world2cam(&self, p: DVec3) -> Option<DVec2> {
        let m = self.model;
        if !p.is_finite() {
            return None;
        }
        let n = (p.x * p.x + p.y * p.y).sqrt();
        if n == 0.0 {
            return (p.z < 0.0).then_some(DVec2::new(m.xc, m.yc));
        }
        let rho = self.solve_radius(n, p.z)?;
        let s = rho / n;
        Some(m.affine(p.x * s, p.y * s))
    }

    /// Smallest root in `(0, rho_max]` of `g(rho) = n ss(rho) - z rho`, or `None`.
    pub(crate) fn solve_radius(&self, n: f64, z: f64) -> Option<f64> {
        let ss = &self.model.ss;
        let g = |r: f64| n * poly_toolbox(ss, r) - z * r;
        let theta = z.atan2(n);
        // First grid index whose running maximum reaches theta, then fix rounding of atan2 at
        // the boundary with the sign of g itself: g(lo) < 0 <= g(hi).
        let mut k = self.running_max.partition_point(|&v| v < theta).max(1);
        while k > 1 && g(Self::grid(self.rho_max, k - 1)) >= 0.0 {
            k -= 1;
        }
        while k <= EXACT_BRACKETS && g(Self::grid(self.rho_max, k)) < 0.0 {
            k += 1;
        }
        if k > EXACT_BRACKETS {
            return None;
        }
        let (mut lo, mut hi) = (Self::grid(self.rho_max, k - 1), Self::grid(self.rho_max, k));
        let (g_lo, g_hi) = (g(lo), g(hi));
        if g_hi == 0.0 {
            return Some(hi);
        }
        // Start from the secant (regula falsi) point, then Newton, bisecting when a step leaves
        // the bracket; the bracket shrinks every iteration so this always terminates.
        let mut x = lo + (hi - lo) * (-g_lo / (g_hi - g_lo));
        for _ in 0..NEWTON_MAX_ITER {
            let (s, ds) = poly_and_derivative(ss, x);
            let gx = n * s - z * x;
            if gx == 0.0 {
                return Some(x);
            }
            if gx < 0.0 {
                lo = x;
            } else {
                hi = x;
            }
            let mut next = x - gx / (n * ds - z);
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let step = (next - x).abs();
            x = next;
            if step <= NEWTON_REL_STEP * x || hi - lo <= NEWTON_REL_STEP * hi {
                break;
            }
        }
        Some(x)
    }
}
