//! The similarity group Sim(3): rotation, translation and positive scale.
//!
//! # Closed form of the exponential
//!
//! A tangent vector (v, w, σ) has the 4x4 generator ξ^ = [[w^ + σI, v], [0, 0]].
//! Since σI commutes with w^, exp(ξ^) = [[e^σ exp(w^), W v], [0, 1]] with
//!
//! ```text
//! W = Σ_{n≥0} (σI + w^)ⁿ/(n+1)! = ∫₀¹ exp(τ(σI + w^)) dτ = ∫₀¹ e^{στ} exp(τ w^) dτ.
//! ```
//!
//! With θ = |w| and Rodrigues, exp(τ w^) = I + sin(θτ)/θ · w^ + (1 − cos θτ)/θ² · w^², so
//! W = A I + B w^ + C w^² where
//!
//! ```text
//! A = ∫₀¹ e^{στ} dτ                         = (e^σ − 1)/σ,
//! B = (1/θ)  ∫₀¹ e^{στ} sin(θτ) dτ,
//! C = (1/θ²) ∫₀¹ e^{στ} (1 − cos θτ) dτ     = (A − ∫₀¹ e^{στ} cos(θτ) dτ)/θ².
//! ```
//!
//! The two trigonometric integrals are the imaginary and real parts of
//! ∫₀¹ e^{(σ+iθ)τ} dτ = (e^{σ+iθ} − 1)/(σ + iθ); multiplying by (σ − iθ)/(σ − iθ):
//!
//! ```text
//! ∫ e^{στ} cos θτ = [σ(e^σ cos θ − 1) + θ e^σ sin θ]/(σ² + θ²),
//! ∫ e^{στ} sin θτ = [σ e^σ sin θ − θ(e^σ cos θ − 1)]/(σ² + θ²).
//! ```
//!
//! Writing ρ² = σ² + θ², sinc θ = sin θ/θ and h(θ) = (1 − cos θ)/θ², so that
//! 1 − e^σ cos θ = θ² h(θ) − (e^σ − 1) cos θ, this gives, for σ ≠ 0 and θ ≠ 0,
//!
//! ```text
//! A = (e^σ − 1)/σ
//! B = [σ e^σ sinc θ + θ² h(θ) − (e^σ − 1) cos θ] / ρ²
//! C = [σ e^σ h(θ) + A − e^σ sinc θ] / ρ²
//! ```
//!
//! (C: put (A − ∫cos)/θ² over the common denominator σθ²ρ²; the numerator is
//! σ²e^σ(1 − cos θ) + θ²(e^σ − 1) − σθ e^σ sin θ, and dividing it by σθ² gives the
//! bracket.) These expressions no longer divide by σ or θ (A, sinc and h are
//! evaluated stably), so they also hold in the limits:
//!
//! * σ → 0: A = 1, B = h(θ) = (1 − cos θ)/θ², C = (1 − sinc θ)/θ² = (θ − sin θ)/θ³, i.e.
//!   W is the SE(3) V matrix (left Jacobian of SO(3));
//! * θ → 0: B = [σ e^σ + 1 − e^σ]/σ² = ∫ τ e^{στ}, C = [σ e^σ/2 + A − e^σ]/σ² = ½∫ τ² e^{στ};
//! * both → 0: A = 1, B = 1/2, C = 1/6.
//!
//! The only remaining cancellation is the division by ρ² of numerators that are
//! O(ρ²) (relative error ≈ ε/ρ²). For ρ < 1 we therefore sum the power series instead:
//! with z = σ + iθ, f(z) = (e^z − 1)/z = Σ zⁿ/(n+1)! and w^ having eigenvalues 0, ±iθ,
//! f(z) = A + iθ B − θ² C. Writing zⁿ = pₙ + iθ qₙ and rₙ = (σⁿ − pₙ)/θ² gives the
//! division-free recurrences p₀ = 1, q₀ = r₀ = 0,
//! pₙ₊₁ = σ pₙ − θ² qₙ, qₙ₊₁ = pₙ + σ qₙ, rₙ₊₁ = σ rₙ + qₙ and
//! A = Σ σⁿ/(n+1)!, B = Σ qₙ/(n+1)!, C = Σ rₙ/(n+1)!.
//!
//! Textbook versions of these formulas are easy to get wrong by a sign; the tests
//! check W against Simpson quadrature of the integral and against the SE(3) V matrix.

use std::ops::Mul;

use glam::{DMat3, DMat4, DVec3};

use super::se3::check_bottom_row;
use super::{so3, LieError, SE3, SO3};

/// Below this ρ = √(σ² + θ²) the W coefficients come from the power series: the
/// closed form loses ≈ ε/ρ² relative accuracy (≤ 1e-15 for ρ ≥ 1), while the
/// series through n = 20 has remainder < 21²/21! ≈ 1e-17 for ρ < 1.
const W_SERIES_RADIUS: f64 = 1.0;

/// Number of power-series terms for the W coefficients (see [`W_SERIES_RADIUS`]).
const W_SERIES_TERMS: usize = 21;

/// Below this |σ|, A = (e^σ − 1)/σ uses its series through σ³: the remainder
/// σ⁴/120 < 1e-22 there, and the closed form is 0/0 at σ = 0.
const SIGMA_SERIES_THRESHOLD: f64 = 1e-5;

/// Below this θ, sinc θ uses its series through θ⁶: the remainder θ⁸/9! < 3e-30.
const SINC_SERIES_THRESHOLD: f64 = 1e-3;

/// Tangent vector of Sim(3): translation part `v`, rotation `w`, log-scale `sigma` (s = e^σ).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimTwist {
    /// Translational part (the W-matrix preimage of the translation).
    pub v: DVec3,
    /// Rotational part (rotation vector, rad).
    pub w: DVec3,
    /// Logarithm of the scale.
    pub sigma: f64,
}

impl SimTwist {
    /// The zero tangent vector.
    pub const ZERO: SimTwist = SimTwist {
        v: DVec3::ZERO,
        w: DVec3::ZERO,
        sigma: 0.0,
    };

    /// Tangent vector from its parts.
    pub const fn new(v: DVec3, w: DVec3, sigma: f64) -> SimTwist {
        SimTwist { v, w, sigma }
    }

    /// Components as [v.x, v.y, v.z, w.x, w.y, w.z, sigma].
    pub fn to_array(&self) -> [f64; 7] {
        [
            self.v.x, self.v.y, self.v.z, self.w.x, self.w.y, self.w.z, self.sigma,
        ]
    }

    /// Inverse of [`SimTwist::to_array`].
    pub fn from_array(a: [f64; 7]) -> SimTwist {
        SimTwist {
            v: DVec3::new(a[0], a[1], a[2]),
            w: DVec3::new(a[3], a[4], a[5]),
            sigma: a[6],
        }
    }

    /// The 4x4 Lie-algebra matrix [[w^ + σI, v], [0, 0]].
    pub fn hat(&self) -> DMat4 {
        let mut m = DMat4::from_mat3(SO3::hat(self.w) + self.sigma * DMat3::IDENTITY);
        m.w_axis = self.v.extend(0.0);
        m
    }
}

impl Mul<f64> for SimTwist {
    type Output = SimTwist;

    /// Scales all parts.
    fn mul(self, rhs: f64) -> SimTwist {
        SimTwist {
            v: self.v * rhs,
            w: self.w * rhs,
            sigma: self.sigma * rhs,
        }
    }
}

/// A similarity p ↦ s R p + t with s > 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sim3 {
    /// Rotation R.
    pub rotation: SO3,
    /// Translation t.
    pub translation: DVec3,
    /// Scale s (positive).
    pub scale: f64,
}

impl Default for Sim3 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Sim3 {
    /// The identity similarity.
    pub const IDENTITY: Sim3 = Sim3 {
        rotation: SO3::IDENTITY,
        translation: DVec3::ZERO,
        scale: 1.0,
    };

    /// Similarity from its parts; fails unless `scale` is finite and positive and `translation` finite.
    pub fn new(rotation: SO3, translation: DVec3, scale: f64) -> Result<Sim3, LieError> {
        if !(scale.is_finite() && scale > 0.0) {
            return Err(LieError::InvalidScale { scale });
        }
        if !translation.is_finite() {
            return Err(LieError::NonFinite {
                what: "translation",
            });
        }
        Ok(Sim3 {
            rotation,
            translation,
            scale,
        })
    }

    /// Returns the identity similarity.
    pub fn identity() -> Sim3 {
        Self::IDENTITY
    }

    /// The rigid motion `se3` with scale 1.
    pub fn from_se3(se3: SE3) -> Sim3 {
        Sim3 {
            rotation: se3.rotation,
            translation: se3.translation,
            scale: 1.0,
        }
    }

    /// Coefficients (A, B, C) of W = A I + B w^ + C w^² for log-scale σ and angle θ = |w|.
    pub fn w_coefficients(sigma: f64, theta: f64) -> (f64, f64, f64) {
        let rho2 = sigma * sigma + theta * theta;
        if rho2 < W_SERIES_RADIUS * W_SERIES_RADIUS {
            // See the module docs: zⁿ = pₙ + iθqₙ, rₙ = (σⁿ − pₙ)/θ².
            let t2 = theta * theta;
            let (mut p, mut q, mut r, mut sn) = (1.0, 0.0, 0.0, 1.0);
            let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
            let mut inv_fact = 1.0; // 1/(n+1)!
            for n in 0..W_SERIES_TERMS {
                a += sn * inv_fact;
                b += q * inv_fact;
                c += r * inv_fact;
                let (p_next, q_next, r_next) = (sigma * p - t2 * q, p + sigma * q, sigma * r + q);
                (p, q, r) = (p_next, q_next, r_next);
                sn *= sigma;
                inv_fact /= (n + 2) as f64;
            }
            (a, b, c)
        } else {
            let a = exp_m1_over_x(sigma);
            let e = sigma.exp();
            let (h, _) = so3::jacobian_coefficients(theta);
            let sinc = sinc(theta);
            let b = (sigma * e * sinc + theta * theta * h - sigma.exp_m1() * theta.cos()) / rho2;
            let c = (sigma * e * h + a - e * sinc) / rho2;
            (a, b, c)
        }
    }

    /// W(σ, w) = ∫₀¹ e^{στ} exp(τ w^) dτ, the translation Jacobian of [`Sim3::exp`].
    pub fn w_matrix(sigma: f64, omega: DVec3) -> DMat3 {
        let (a, b, c) = Self::w_coefficients(sigma, omega.length());
        let h = SO3::hat(omega);
        a * DMat3::IDENTITY + b * h + c * (h * h)
    }

    /// Exponential map: R = exp(w), s = e^σ, t = W(σ, w) v.
    pub fn exp(xi: SimTwist) -> Sim3 {
        Sim3 {
            rotation: SO3::exp(xi.w),
            translation: Self::w_matrix(xi.sigma, xi.w) * xi.v,
            scale: xi.sigma.exp(),
        }
    }

    /// Logarithm map: σ = ln s, w = log(R) with |w| ∈ [0, π], v = W(σ, w)⁻¹ t.
    ///
    /// W is invertible for |w| ≤ π: its eigenvalues (e^z − 1)/z, z ∈ {σ, σ ± i|w|}, vanish only at z = 2πik, k ≠ 0.
    pub fn log(&self) -> SimTwist {
        let sigma = self.scale.ln();
        let w = self.rotation.log();
        SimTwist {
            v: Self::w_matrix(sigma, w).inverse() * self.translation,
            w,
            sigma,
        }
    }

    /// The inverse similarity (1/s, Rᵀ, −(1/s) Rᵀ t).
    pub fn inverse(&self) -> Sim3 {
        let r_inv = self.rotation.inverse();
        let s_inv = 1.0 / self.scale;
        Sim3 {
            rotation: r_inv,
            translation: -s_inv * r_inv.act(self.translation),
            scale: s_inv,
        }
    }

    /// Applies the similarity to a point: s R p + t.
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.scale * self.rotation.act(p) + self.translation
    }

    /// The homogeneous 4x4 matrix [[s R, t], [0, 1]].
    pub fn matrix(&self) -> DMat4 {
        DMat4::from_mat3_translation(self.scale * self.rotation.matrix(), self.translation)
    }

    /// Similarity from a homogeneous matrix [[s R, t], [0, 1]]; s = cbrt(det) must be positive.
    pub fn from_matrix(m: DMat4) -> Result<Sim3, LieError> {
        check_bottom_row(&m)?;
        let sr = DMat3::from_mat4(m);
        if !sr.is_finite() {
            return Err(LieError::NonFinite {
                what: "similarity matrix",
            });
        }
        let scale = sr.determinant().cbrt();
        if !(scale.is_finite() && scale > 0.0) {
            return Err(LieError::InvalidScale { scale });
        }
        let rotation = SO3::from_matrix(sr * (1.0 / scale))?;
        Self::new(rotation, m.w_axis.truncate(), scale)
    }

    /// Adjoint (row-major) for the order (v, w, σ): [[s R, t^ R, −t], [0, R, 0], [0, 0, 1]].
    pub fn adjoint(&self) -> [[f64; 7]; 7] {
        let r = self.rotation.matrix();
        let tr = SO3::hat(self.translation) * r;
        let mut adj = [[0.0; 7]; 7];
        for i in 0..3 {
            for j in 0..3 {
                adj[i][j] = self.scale * r.col(j)[i];
                adj[i][j + 3] = tr.col(j)[i];
                adj[i + 3][j + 3] = r.col(j)[i];
            }
            adj[i][6] = -self.translation[i];
        }
        adj[6][6] = 1.0;
        adj
    }

    /// Geodesic interpolation self · exp(t · log(self⁻¹ · other)); t = 0 gives self, t = 1 other.
    pub fn interpolate(&self, other: &Sim3, t: f64) -> Sim3 {
        *self * Sim3::exp((self.inverse() * *other).log() * t)
    }
}

impl Mul<Sim3> for Sim3 {
    type Output = Sim3;

    /// Composition: (a * b).transform_point(p) = a.transform_point(b.transform_point(p)).
    fn mul(self, rhs: Sim3) -> Sim3 {
        Sim3 {
            rotation: self.rotation * rhs.rotation,
            translation: self.scale * self.rotation.act(rhs.translation) + self.translation,
            scale: self.scale * rhs.scale,
        }
    }
}

impl Mul<DVec3> for Sim3 {
    type Output = DVec3;

    /// Transforms a point, same as [`Sim3::transform_point`].
    fn mul(self, rhs: DVec3) -> DVec3 {
        self.transform_point(rhs)
    }
}

/// (e^x − 1)/x, with its series near 0.
fn exp_m1_over_x(x: f64) -> f64 {
    if x.abs() < SIGMA_SERIES_THRESHOLD {
        1.0 + x * (0.5 + x * (1.0 / 6.0 + x / 24.0))
    } else {
        x.exp_m1() / x
    }
}

/// sin θ / θ, with its series near 0.
fn sinc(theta: f64) -> f64 {
    if theta.abs() < SINC_SERIES_THRESHOLD {
        let t2 = theta * theta;
        1.0 - t2 * (1.0 / 6.0 - t2 * (1.0 / 120.0 - t2 / 5040.0))
    } else {
        theta.sin() / theta
    }
}
