//! The rotation group SO(3), stored as a unit quaternion.

use std::ops::Mul;

use glam::{DMat3, DQuat, DVec3};

use super::LieError;

/// Below this angle (rad) `exp` uses the Taylor series of sin(θ/2)/θ: the series
/// through θ⁴ has remainder θ⁶/322560 < 4e-24 there, far below f64 epsilon, and the
/// closed form would divide 0 by 0 at θ = 0.
const EXP_SERIES_THRESHOLD: f64 = 1e-3;

/// Below this norm of the quaternion's vector part, `log` uses the series
/// atan(x)/x = 1 − x²/3 + x⁴/5 (x = |v|/w); the remainder x⁶/7 < 1.5e-19 there.
const LOG_SERIES_THRESHOLD: f64 = 1e-3;

/// Below this angle (rad) the Jacobian coefficients (1 − cos θ)/θ², (θ − sin θ)/θ³
/// and (1 − (θ/2)cot(θ/2))/θ² use their Taylor series (through θ¹⁰). The closed
/// forms cancel catastrophically near 0 (relative error ≈ 12·ε/θ² ≈ 3e-14 at 0.3),
/// while the truncated series stays below 1e-16 up to 0.3: the two errors balance
/// near this value.
const JACOBIAN_SERIES_THRESHOLD: f64 = 0.3;

/// Largest accepted Frobenius norm of RᵀR − I in [`SO3::from_matrix`]. Matrices
/// printed with six decimals (entry error ≤ 5e-7, so ‖RᵀR − I‖_F ≲ 3e-6) and f32
/// round trips (≈ 3e-7) pass; anything visibly non-orthogonal does not.
pub(crate) const ORTHOGONALITY_TOLERANCE: f64 = 1e-5;

/// Iteration cap of the polar projection in [`SO3::from_matrix`]. The Newton
/// iteration converges quadratically: from an error of 1e-5 three steps reach
/// machine precision, so 16 is a generous safety cap.
const POLAR_MAX_ITERATIONS: usize = 16;

/// The polar projection stops once an update changes no entry by more than this:
/// a few ulps of an entry of magnitude ≤ 1 (ε ≈ 2.2e-16).
const POLAR_CONVERGENCE: f64 = 4.0 * f64::EPSILON;

/// Smallest squared quaternion norm [`SO3::from_quat`] accepts: the smallest
/// normal f64. Below it the squared norm has underflowed into subnormals (or to
/// zero) and 1/‖q‖ is no longer accurate.
const MIN_QUATERNION_NORM_SQUARED: f64 = f64::MIN_POSITIVE;

/// Below this cos(pitch) `to_euler_zyx` treats the rotation as gimbal-locked. The
/// regular branch recovers yaw and roll with error ≈ ε/cos(pitch), the locked
/// branch (roll = 0) reconstructs R with error ≈ cos(pitch); they balance at
/// √ε ≈ 1.5e-8.
const GIMBAL_LOCK_COS_PITCH: f64 = 1.5e-8;

/// A 3D rotation, stored as a unit quaternion (kept normalised by every operation).
#[derive(Debug, Clone, Copy)]
pub struct SO3 {
    q: DQuat,
}

impl Default for SO3 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// Two rotations are equal when their quaternions are equal up to sign (q and −q
/// are the same rotation).
impl PartialEq for SO3 {
    fn eq(&self, other: &Self) -> bool {
        self.q == other.q || self.q == -other.q
    }
}

impl SO3 {
    /// The identity rotation.
    pub const IDENTITY: SO3 = SO3 { q: DQuat::IDENTITY };

    /// Wraps a quaternion that the caller guarantees to be of unit norm.
    pub(crate) const fn from_unit_quat_unchecked(q: DQuat) -> SO3 {
        SO3 { q }
    }

    /// Returns the identity rotation.
    pub fn identity() -> SO3 {
        Self::IDENTITY
    }

    /// Exponential map: the rotation by angle |ω| about the axis ω/|ω|.
    ///
    /// # Example
    /// ```
    /// use glam::DVec3;
    /// use omniwarp::lie::SO3;
    ///
    /// let r = SO3::exp(DVec3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2));
    /// let p = r.act(DVec3::X);
    /// assert!((p - DVec3::Y).length() < 1e-15);
    /// assert!((r.log().z - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    /// ```
    pub fn exp(omega: DVec3) -> SO3 {
        let theta2 = omega.length_squared();
        let theta = theta2.sqrt();
        let (k, w) = if theta < EXP_SERIES_THRESHOLD {
            let theta4 = theta2 * theta2;
            (
                0.5 - theta2 / 48.0 + theta4 / 3840.0,
                1.0 - theta2 / 8.0 + theta4 / 384.0,
            )
        } else {
            let half = 0.5 * theta;
            (half.sin() / theta, half.cos())
        };
        let v = omega * k;
        SO3 {
            q: DQuat::from_xyzw(v.x, v.y, v.z, w).normalize(),
        }
    }

    /// Logarithm map: the rotation vector ω with |ω| ∈ [0, π] and exp(ω) = self.
    ///
    /// At |ω| = π either of the two opposite axes may be returned.
    pub fn log(&self) -> DVec3 {
        // q and −q are the same rotation; w ≥ 0 selects the angle in [0, π].
        let q = if self.q.w < 0.0 { -self.q } else { self.q };
        let v = q.xyz();
        let n = v.length();
        let scale = if n < LOG_SERIES_THRESHOLD {
            // θ/n = 2 atan(n/w)/n with w ≈ 1.
            let x2 = (n / q.w) * (n / q.w);
            2.0 / q.w * (1.0 - x2 / 3.0 + x2 * x2 / 5.0)
        } else {
            // atan2 is well-conditioned at w → 0 (θ → π): no blow-up there.
            2.0 * n.atan2(q.w) / n
        };
        v * scale
    }

    /// The skew-symmetric matrix ω^ with ω^ p = ω × p.
    pub fn hat(omega: DVec3) -> DMat3 {
        DMat3::from_cols(
            DVec3::new(0.0, omega.z, -omega.y),
            DVec3::new(-omega.z, 0.0, omega.x),
            DVec3::new(omega.y, -omega.x, 0.0),
        )
    }

    /// Inverse of [`SO3::hat`]; reads the skew-symmetric part (M − Mᵀ)/2 of `m`.
    pub fn vee(m: DMat3) -> DVec3 {
        0.5 * DVec3::new(
            m.y_axis.z - m.z_axis.y,
            m.z_axis.x - m.x_axis.z,
            m.x_axis.y - m.y_axis.x,
        )
    }

    /// Rotation by `angle` (rad) about `axis` (normalised here; a zero axis gives the identity).
    pub fn from_axis_angle(axis: DVec3, angle: f64) -> SO3 {
        Self::exp(axis.normalize_or_zero() * angle)
    }

    /// Unit axis and angle in [0, π]; the identity returns (X, 0).
    pub fn to_axis_angle(&self) -> (DVec3, f64) {
        let omega = self.log();
        let angle = omega.length();
        if angle > 0.0 {
            (omega / angle, angle)
        } else {
            (DVec3::X, 0.0)
        }
    }

    /// Same as [`SO3::exp`]: rotation vector (axis times angle in rad) to rotation.
    pub fn from_rotation_vector(omega: DVec3) -> SO3 {
        Self::exp(omega)
    }

    /// R = Rz(yaw) · Ry(pitch) · Rx(roll), angles in radians.
    pub fn from_euler_zyx(yaw: f64, pitch: f64, roll: f64) -> SO3 {
        let q = DQuat::from_rotation_z(yaw)
            * DQuat::from_rotation_y(pitch)
            * DQuat::from_rotation_x(roll);
        SO3 { q: q.normalize() }
    }

    /// Inverse of [`SO3::from_euler_zyx`]: (yaw, pitch, roll) with pitch in [−π/2, π/2]
    /// and yaw, roll in (−π, π]; at gimbal lock (pitch = ±π/2) roll is set to 0.
    pub fn to_euler_zyx(&self) -> (f64, f64, f64) {
        // R = [[cy cp, ·, ·], [sy cp, ·, ·], [−sp, cp sr, cp cr]].
        let m = self.matrix();
        let (r00, r10, r20) = (m.x_axis.x, m.x_axis.y, m.x_axis.z);
        let (r21, r22) = (m.y_axis.z, m.z_axis.z);
        let cos_pitch = r00.hypot(r10);
        let pitch = (-r20).atan2(cos_pitch);
        if cos_pitch < GIMBAL_LOCK_COS_PITCH {
            // With cp = 0 and roll = 0, both sp = ±1 give R01 = −sin(yaw), R11 = cos(yaw).
            let (r01, r11) = (m.y_axis.x, m.y_axis.y);
            ((-r01).atan2(r11), pitch, 0.0)
        } else {
            (r10.atan2(r00), pitch, r21.atan2(r22))
        }
    }

    /// Rotation from a quaternion, normalised; fails on a zero, tiny or non-finite one.
    pub fn from_quat(q: DQuat) -> Result<SO3, LieError> {
        let n2 = q.length_squared();
        // Written so that a NaN norm fails the test too.
        if !(n2.is_finite() && n2 >= MIN_QUATERNION_NORM_SQUARED) {
            return Err(LieError::InvalidQuaternion { norm: n2.sqrt() });
        }
        Ok(SO3 { q: q / n2.sqrt() })
    }

    /// The unit quaternion of this rotation (its sign is not canonicalised).
    pub fn to_quat(&self) -> DQuat {
        self.q
    }

    /// Projects a nearly orthonormal matrix onto the closest rotation (polar factor);
    /// fails if det ≤ 0, if ‖RᵀR − I‖_F exceeds 1e-5, or on NaN/infinity.
    pub fn from_matrix(m: DMat3) -> Result<SO3, LieError> {
        if !m.is_finite() {
            return Err(LieError::NonFinite {
                what: "rotation matrix",
            });
        }
        let determinant = m.determinant();
        let orthogonality_error = frobenius(m.transpose() * m - DMat3::IDENTITY);
        if determinant <= 0.0 || orthogonality_error > ORTHOGONALITY_TOLERANCE {
            return Err(LieError::NotARotation {
                orthogonality_error,
                determinant,
                tolerance: ORTHOGONALITY_TOLERANCE,
            });
        }
        // Newton iteration for the orthogonal polar factor, the nearest orthogonal
        // matrix in the Frobenius norm: R ← (R + R⁻ᵀ)/2.
        let mut r = m;
        for _ in 0..POLAR_MAX_ITERATIONS {
            let next = 0.5 * (r + r.inverse().transpose());
            let change = max_abs(next - r);
            r = next;
            if change <= POLAR_CONVERGENCE {
                break;
            }
        }
        Ok(SO3 {
            q: DQuat::from_mat3(&r).normalize(),
        })
    }

    /// The 3x3 rotation matrix.
    pub fn matrix(&self) -> DMat3 {
        DMat3::from_quat(self.q)
    }

    /// The inverse rotation (transpose of the matrix).
    pub fn inverse(&self) -> SO3 {
        SO3 {
            q: self.q.conjugate(),
        }
    }

    /// Rotates a point or vector: R p.
    pub fn act(&self, p: DVec3) -> DVec3 {
        self.q.mul_vec3(p)
    }

    /// Adjoint matrix, equal to R: R ω^ Rᵀ = (R ω)^.
    pub fn adjoint(&self) -> DMat3 {
        self.matrix()
    }

    /// Left Jacobian J_l(ω) = I + (1 − cos θ)/θ² ω^ + (θ − sin θ)/θ³ ω^²; exp(ω + δ) ≈ exp(J_l δ) exp(ω).
    pub fn left_jacobian(omega: DVec3) -> DMat3 {
        let (a, b) = jacobian_coefficients(omega.length());
        let h = Self::hat(omega);
        DMat3::IDENTITY + a * h + b * (h * h)
    }

    /// Right Jacobian J_r(ω) = J_l(−ω); exp(ω + δ) ≈ exp(ω) exp(J_r δ).
    pub fn right_jacobian(omega: DVec3) -> DMat3 {
        Self::left_jacobian(-omega)
    }

    /// Inverse of the left Jacobian: I − ω^/2 + (1 − (θ/2)cot(θ/2))/θ² ω^² (valid for |ω| < 2π).
    pub fn left_jacobian_inverse(omega: DVec3) -> DMat3 {
        let c = jacobian_inverse_coefficient(omega.length());
        let h = Self::hat(omega);
        DMat3::IDENTITY - 0.5 * h + c * (h * h)
    }

    /// Inverse of the right Jacobian, J_l⁻¹(−ω).
    pub fn right_jacobian_inverse(omega: DVec3) -> DMat3 {
        Self::left_jacobian_inverse(-omega)
    }

    /// Geodesic interpolation self · exp(t · log(self⁻¹ · other)); t = 0 gives self, t = 1 other.
    pub fn interpolate(&self, other: &SO3, t: f64) -> SO3 {
        *self * SO3::exp(t * (self.inverse() * *other).log())
    }

    /// Angle (rad, in [0, π]) of the relative rotation self⁻¹ · other.
    pub fn angle_to(&self, other: &SO3) -> f64 {
        let rel = self.q.conjugate() * other.q;
        2.0 * rel.xyz().length().atan2(rel.w.abs())
    }
}

impl Mul<SO3> for SO3 {
    type Output = SO3;

    /// Composition: (a * b).act(p) = a.act(b.act(p)).
    fn mul(self, rhs: SO3) -> SO3 {
        SO3 {
            q: (self.q * rhs.q).normalize(),
        }
    }
}

impl Mul<DVec3> for SO3 {
    type Output = DVec3;

    /// Rotates a vector, same as [`SO3::act`].
    fn mul(self, rhs: DVec3) -> DVec3 {
        self.act(rhs)
    }
}

/// (a, b) = ((1 − cos θ)/θ², (θ − sin θ)/θ³), with series below the threshold.
pub(crate) fn jacobian_coefficients(theta: f64) -> (f64, f64) {
    let t2 = theta * theta;
    if theta < JACOBIAN_SERIES_THRESHOLD {
        // Σ (−1)^k θ^{2k}/(2k+2)! and Σ (−1)^k θ^{2k}/(2k+3)!, through θ¹⁰.
        let a = 1.0 / 2.0
            - t2 * (1.0 / 24.0
                - t2 * (1.0 / 720.0
                    - t2 * (1.0 / 40320.0 - t2 * (1.0 / 3628800.0 - t2 / 479001600.0))));
        let b = 1.0 / 6.0
            - t2 * (1.0 / 120.0
                - t2 * (1.0 / 5040.0
                    - t2 * (1.0 / 362880.0 - t2 * (1.0 / 39916800.0 - t2 / 6227020800.0))));
        (a, b)
    } else {
        // 1 − cos θ = 2 sin²(θ/2) avoids one cancellation for free.
        let s = (0.5 * theta).sin();
        (2.0 * s * s / t2, (theta - theta.sin()) / (t2 * theta))
    }
}

/// c = (1 − (θ/2)cot(θ/2))/θ², the ω^² coefficient of J_l⁻¹, with a series below the threshold.
pub(crate) fn jacobian_inverse_coefficient(theta: f64) -> f64 {
    let t2 = theta * theta;
    if theta < JACOBIAN_SERIES_THRESHOLD {
        // (θ/2)cot(θ/2) = 1 − Σ_{n≥1} |B_2n| θ^{2n}/(2n)!, so c = Σ |B_2n| θ^{2n−2}/(2n)!.
        1.0 / 12.0
            + t2 * (1.0 / 720.0
                + t2 * (1.0 / 30240.0
                    + t2 * (1.0 / 1209600.0
                        + t2 * (1.0 / 47900160.0 + t2 * (691.0 / 1307674368000.0)))))
    } else {
        let half = 0.5 * theta;
        // cos/sin of θ/2 stays finite at θ = π, unlike (1 + cos θ)/sin θ.
        (1.0 - half * half.cos() / half.sin()) / t2
    }
}

fn frobenius(m: DMat3) -> f64 {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

fn max_abs(m: DMat3) -> f64 {
    m.x_axis
        .abs()
        .max_element()
        .max(m.y_axis.abs().max_element())
        .max(m.z_axis.abs().max_element())
}
