//! The toolbox's invpol polynomial re-expressed, once and in f64, for the f32 kernels.
//!
//! invpol is a polynomial in theta = atan(z / n), which is -pi/2 on the optical axis. Real
//! calibrations have 8 to 30 coefficients of magnitudes up to ~1e3, alternating in sign, so
//! Horner in theta (or theta / (pi/2)) sums terms of 1e4-1e5 that cancel to a radius near 0 on
//! rays near the axis: f32 keeps ~7 digits of them, and the mapping was off by up to 5e-3 px on
//! real lenses. Here the same polynomial is written in Chebyshev polynomials of the off-axis
//! angle phi = theta + pi/2 (computed directly as atan2(n, -z), accurate near the axis) over
//! the lens' own angle range `[0, phi_max]`. The Chebyshev basis is well conditioned on its
//! interval: the f32 Clenshaw sum is accurate to a few ulp of the largest radius whatever the
//! monomial coefficients were, so the f32 error no longer depends on how the toolbox happened
//! to fit the polynomial. The change of basis is exact (a degree-n polynomial is interpolated
//! at n + 1 Chebyshev nodes, in f64), so the kernels still compute the toolbox's world2cam.

use super::ocam::{poly_toolbox, OcamModel};

/// Beyond the lens' largest off-axis angle the interval reaches this much further (radians),
/// so that rays just past the image's corners are still inside it; further rays are evaluated
/// by the same series (the same polynomial, less accurately in f32), and map outside the image.
pub const DOMAIN_MARGIN_RAD: f64 = 0.2;

/// invpol as `rho(phi) = sum_k c_k T_k(x)`, `x = phi * scale - 1`, `phi` the off-axis angle.
#[derive(Debug, Clone, PartialEq)]
pub struct InvpolChebyshev {
    /// The end of the interval `[0, phi_max]` (radians, at most pi).
    pub phi_max: f64,
    /// `2 / phi_max`: `x = phi * scale - 1` maps the interval onto [-1, 1].
    pub scale: f64,
    /// Chebyshev coefficients c_0 .. c_n (as many as invpol has), c_0 not halved.
    pub coeffs: Vec<f64>,
}

impl InvpolChebyshev {
    /// The series of `model.invpol` over `[0, min(pi, largest off-axis angle + margin)]`.
    pub fn new(model: &OcamModel) -> Self {
        Self::for_lens(
            &model.invpol,
            model.field_of_view().max_off_axis_deg.to_radians(),
        )
    }

    /// As [`new`](Self::new) for a lens whose largest off-axis angle (radians) is known.
    pub fn for_lens(invpol: &[f64], lens: f64) -> Self {
        let phi_max = if lens.is_finite() && lens > 0.0 {
            (lens + DOMAIN_MARGIN_RAD).min(std::f64::consts::PI)
        } else {
            std::f64::consts::PI
        };
        Self::over(invpol, phi_max)
    }

    /// The series of the polynomial `invpol` (ascending powers of theta) over `[0, phi_max]`.
    pub fn over(invpol: &[f64], phi_max: f64) -> Self {
        let n = invpol.len().max(1);
        let half = phi_max / 2.0;
        // Interpolation at the n Chebyshev nodes x_j = cos(pi (j + 1/2) / n) is exact for a
        // polynomial of degree n - 1: c_k = (2 / n) sum_j P(x_j) T_k(x_j), c_0 halved.
        let values: Vec<f64> = (0..n)
            .map(|j| {
                let x = (std::f64::consts::PI * (j as f64 + 0.5) / n as f64).cos();
                let phi = half * (x + 1.0);
                poly_toolbox(invpol, phi - std::f64::consts::FRAC_PI_2)
            })
            .collect();
        let coeffs = (0..n)
            .map(|k| {
                let s: f64 = values
                    .iter()
                    .enumerate()
                    .map(|(j, v)| {
                        v * (std::f64::consts::PI * k as f64 * (j as f64 + 0.5) / n as f64).cos()
                    })
                    .sum();
                s * if k == 0 { 1.0 } else { 2.0 } / n as f64
            })
            .collect();
        InvpolChebyshev {
            phi_max,
            scale: 2.0 / phi_max,
            coeffs,
        }
    }

    /// rho at off-axis angle `phi`, by Clenshaw's recurrence in f64 (the kernels' f32 sum).
    pub fn eval(&self, phi: f64) -> f64 {
        let x = phi * self.scale - 1.0;
        let (mut b1, mut b2) = (0.0, 0.0);
        for &c in self.coeffs[1..].iter().rev() {
            let b = 2.0 * x * b1 - b2 + c;
            b2 = b1;
            b1 = b;
        }
        x * b1 - b2 + self.coeffs[0]
    }
}

impl OcamModel {
    /// invpol in the Chebyshev form the f32 kernels evaluate (see [`InvpolChebyshev`]).
    pub fn invpol_chebyshev(&self) -> InvpolChebyshev {
        InvpolChebyshev::new(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_series_is_the_polynomial() {
        let invpol = [
            772.405470, 504.754051, 7.034666, 45.327180, 54.651570, 0.458049, -7.873745, 15.588713,
            13.743404, 2.968883,
        ];
        let s = InvpolChebyshev::over(&invpol, 2.4);
        for k in 0..=100 {
            let phi = 3.0 * k as f64 / 100.0;
            let want = poly_toolbox(&invpol, phi - std::f64::consts::FRAC_PI_2);
            let got = s.eval(phi);
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{phi}: {got} vs {want}"
            );
        }
    }
}
