//! The rigid-motion group SE(3).

use std::ops::Mul;

use glam::{DMat3, DMat4, DVec3, DVec4};

use super::{LieError, SO3};

/// Largest accepted deviation of the bottom row of a homogeneous matrix from
/// [0, 0, 0, 1]. Those entries are exact in every float format, so any deviation
/// comes from arithmetic (≈ 1e-16 per operation); 1e-9 leaves ample room for long
/// products of matrices while still rejecting projective matrices.
pub(crate) const HOMOGENEOUS_ROW_TOLERANCE: f64 = 1e-9;

/// Tangent vector of SE(3), ordered as in Sophus: translation part `v`, then rotation `w`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Translational part (the V-matrix preimage of the translation).
    pub v: DVec3,
    /// Rotational part (rotation vector, rad).
    pub w: DVec3,
}

impl Twist {
    /// The zero twist.
    pub const ZERO: Twist = Twist {
        v: DVec3::ZERO,
        w: DVec3::ZERO,
    };

    /// Twist from its translational and rotational parts.
    pub const fn new(v: DVec3, w: DVec3) -> Twist {
        Twist { v, w }
    }

    /// Components as [v.x, v.y, v.z, w.x, w.y, w.z].
    pub fn to_array(&self) -> [f64; 6] {
        [self.v.x, self.v.y, self.v.z, self.w.x, self.w.y, self.w.z]
    }

    /// Inverse of [`Twist::to_array`].
    pub fn from_array(a: [f64; 6]) -> Twist {
        Twist {
            v: DVec3::new(a[0], a[1], a[2]),
            w: DVec3::new(a[3], a[4], a[5]),
        }
    }

    /// The 4x4 Lie-algebra matrix [[w^, v], [0, 0]].
    pub fn hat(&self) -> DMat4 {
        let mut m = DMat4::from_mat3(SO3::hat(self.w));
        m.w_axis = self.v.extend(0.0);
        m
    }

    /// Inverse of [`Twist::hat`] (reads the skew part of the top-left block and the last column).
    pub fn vee(m: DMat4) -> Twist {
        Twist {
            v: m.w_axis.truncate(),
            w: SO3::vee(DMat3::from_mat4(m)),
        }
    }
}

impl Mul<f64> for Twist {
    type Output = Twist;

    /// Scales both parts.
    fn mul(self, rhs: f64) -> Twist {
        Twist {
            v: self.v * rhs,
            w: self.w * rhs,
        }
    }
}

/// A rigid motion p ↦ R p + t.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SE3 {
    /// Rotation R.
    pub rotation: SO3,
    /// Translation t.
    pub translation: DVec3,
}

impl SE3 {
    /// The identity motion.
    pub const IDENTITY: SE3 = SE3 {
        rotation: SO3::IDENTITY,
        translation: DVec3::ZERO,
    };

    /// Motion from a rotation and a translation.
    pub const fn new(rotation: SO3, translation: DVec3) -> SE3 {
        SE3 {
            rotation,
            translation,
        }
    }

    /// Returns the identity motion.
    pub fn identity() -> SE3 {
        Self::IDENTITY
    }

    /// Exponential map: R = exp(w), t = V(w) v with V the left Jacobian of SO(3).
    ///
    /// # Example
    /// ```
    /// use glam::DVec3;
    /// use omniwarp::lie::{Twist, SE3};
    ///
    /// // Without rotation the exponential is a pure translation by v.
    /// let t = SE3::exp(Twist::new(DVec3::new(1.0, 2.0, 3.0), DVec3::ZERO));
    /// assert_eq!(t.transform_point(DVec3::ZERO), DVec3::new(1.0, 2.0, 3.0));
    ///
    /// // log inverts exp.
    /// let xi = Twist::new(DVec3::new(0.5, -1.0, 2.0), DVec3::new(0.1, 0.2, -0.3));
    /// let back = SE3::exp(xi).log();
    /// assert!((back.v - xi.v).length() < 1e-14 && (back.w - xi.w).length() < 1e-14);
    /// ```
    pub fn exp(xi: Twist) -> SE3 {
        SE3 {
            rotation: SO3::exp(xi.w),
            translation: SO3::left_jacobian(xi.w) * xi.v,
        }
    }

    /// Logarithm map: w = log(R) with |w| ∈ [0, π], v = V(w)⁻¹ t.
    pub fn log(&self) -> Twist {
        let w = self.rotation.log();
        Twist {
            v: SO3::left_jacobian_inverse(w) * self.translation,
            w,
        }
    }

    /// The inverse motion (Rᵀ, −Rᵀ t).
    pub fn inverse(&self) -> SE3 {
        let r_inv = self.rotation.inverse();
        SE3 {
            rotation: r_inv,
            translation: -r_inv.act(self.translation),
        }
    }

    /// Applies the motion to a point: R p + t.
    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation.act(p) + self.translation
    }

    /// Applies the rotation only (for directions): R d.
    pub fn transform_vector(&self, d: DVec3) -> DVec3 {
        self.rotation.act(d)
    }

    /// The homogeneous 4x4 matrix [[R, t], [0, 1]].
    pub fn matrix(&self) -> DMat4 {
        DMat4::from_mat3_translation(self.rotation.matrix(), self.translation)
    }

    /// Motion from a homogeneous matrix; the bottom row must be [0, 0, 0, 1] within
    /// 1e-9 and the top-left block a rotation (see [`SO3::from_matrix`]).
    pub fn from_matrix(m: DMat4) -> Result<SE3, LieError> {
        check_bottom_row(&m)?;
        let translation = m.w_axis.truncate();
        if !translation.is_finite() {
            return Err(LieError::NonFinite {
                what: "translation",
            });
        }
        Ok(SE3 {
            rotation: SO3::from_matrix(DMat3::from_mat4(m))?,
            translation,
        })
    }

    /// Adjoint (row-major) for the twist order (v, w): [[R, t^ R], [0, R]].
    pub fn adjoint(&self) -> [[f64; 6]; 6] {
        let r = self.rotation.matrix();
        let tr = SO3::hat(self.translation) * r;
        let mut adj = [[0.0; 6]; 6];
        for i in 0..3 {
            for j in 0..3 {
                adj[i][j] = r.col(j)[i];
                adj[i][j + 3] = tr.col(j)[i];
                adj[i + 3][j + 3] = r.col(j)[i];
            }
        }
        adj
    }

    /// Geodesic interpolation self · exp(t · log(self⁻¹ · other)); t = 0 gives self, t = 1 other.
    pub fn interpolate(&self, other: &SE3, t: f64) -> SE3 {
        *self * SE3::exp((self.inverse() * *other).log() * t)
    }
}

impl Mul<SE3> for SE3 {
    type Output = SE3;

    /// Composition: (a * b).transform_point(p) = a.transform_point(b.transform_point(p)).
    fn mul(self, rhs: SE3) -> SE3 {
        SE3 {
            rotation: self.rotation * rhs.rotation,
            translation: self.rotation.act(rhs.translation) + self.translation,
        }
    }
}

impl Mul<DVec3> for SE3 {
    type Output = DVec3;

    /// Transforms a point, same as [`SE3::transform_point`].
    fn mul(self, rhs: DVec3) -> DVec3 {
        self.transform_point(rhs)
    }
}

/// Checks that the bottom row of `m` is [0, 0, 0, 1] within the tolerance.
pub(crate) fn check_bottom_row(m: &DMat4) -> Result<(), LieError> {
    let row = m.row(3);
    if !row.is_finite() || (row - DVec4::W).abs().max_element() > HOMOGENEOUS_ROW_TOLERANCE {
        return Err(LieError::NotHomogeneous {
            bottom_row: row.to_array(),
        });
    }
    Ok(())
}
