//! The lens profile of an OCamCalib model: the off-axis angle along the sensor radius (the lens
//! curve) and, per radius, the worst gap between the toolbox's invpol `world2cam` and the exact
//! inverse over the image's pixels: what `omniwarp info --plot` draws.

use std::f64::consts::TAU;

use glam::DVec2;

use crate::camera::OcamModel;

/// How densely [`LensProfile::new`] samples the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ProfileOptions {
    /// Points along the lens curve, from the centre to the farthest corner.
    pub curve_samples: usize,
    /// Radii at which the invpol error is measured.
    pub error_radii: usize,
    /// Azimuths per radius (evenly spaced), to which the four corners' own azimuths are added.
    pub error_azimuths: usize,
}

impl Default for ProfileOptions {
    /// The plot's: 1200 curve points (smooth at a 1200 px wide picture), 400 radii (one per
    /// ~3 px of the plot's radius axis), 180 azimuths (every 2°).
    fn default() -> Self {
        ProfileOptions {
            curve_samples: 1200,
            error_radii: 400,
            error_azimuths: 180,
        }
    }
}

/// The lens curve and the invpol error of a model, sampled.
#[derive(Debug, Clone, PartialEq)]
pub struct LensProfile {
    /// (rho px, off-axis angle in degrees) over `[0, corner]`.
    pub curve: Vec<(f64, f64)>,
    /// (rho px, largest |invpol world2cam - exact inverse| px over the azimuths whose pixel lies
    /// in the image), for the radii where at least one does.
    pub error: Vec<(f64, f64)>,
    /// Radius of the largest circle about the centre inside the image (0 if the centre is out).
    pub inscribed: f64,
    /// Radius of the farthest corner ([`max_radius`](crate::camera::OcamCoeffs::max_radius)),
    /// the end of the lens domain.
    pub corner: f64,
}

/// The pixel area of the image: rows -0.5 .. H-0.5, columns -0.5 .. W-0.5.
fn inside(m: &OcamModel, p: DVec2) -> bool {
    let (h, w) = (m.height as f64 - 0.5, m.width as f64 - 0.5);
    (-0.5..=h).contains(&p.x) && (-0.5..=w).contains(&p.y)
}

/// The sensor radius of the nearest point of the image border (exact: rho is the norm of an
/// affine function along each edge, so its minimum there is a clamped projection).
fn inscribed_radius(m: &OcamModel) -> f64 {
    if !inside(m, DVec2::new(m.xc, m.yc)) {
        return 0.0;
    }
    let (h, w) = (m.height as f64 - 0.5, m.width as f64 - 0.5);
    let c = [(-0.5, -0.5), (-0.5, w), (h, w), (h, -0.5)].map(|(r, c)| m.inverse_affine(r, c));
    (0..4)
        .map(|i| {
            let (q0, q1) = (c[i], c[(i + 1) % 4] - c[i]);
            let t = (-q0.dot(q1) / q1.length_squared()).clamp(0.0, 1.0);
            (q0 + t * q1).length()
        })
        .fold(f64::INFINITY, f64::min)
}

impl LensProfile {
    /// Samples the lens curve and the invpol error of `m` (with [`ProfileOptions::default`]).
    ///
    /// ```
    /// let m = omniwarp::assets::sample_model();
    /// let p = omniwarp::camera::LensProfile::new(&m);
    /// assert_eq!(p.curve.first().map(|c| c.0), Some(0.0));
    /// assert!(p.inscribed < p.corner);
    /// ```
    pub fn new(m: &OcamModel) -> Self {
        Self::with_options(m, &ProfileOptions::default())
    }

    /// Samples with the given densities (each at least 1).
    pub fn with_options(m: &OcamModel, o: &ProfileOptions) -> Self {
        let (curve_samples, error_radii) = (o.curve_samples.max(1), o.error_radii.max(1));
        let corner = m.max_radius();
        let curve = (0..=curve_samples)
            .map(|k| {
                let rho = corner * k as f64 / curve_samples as f64;
                (rho, m.off_axis_angle(rho).to_degrees())
            })
            .collect();
        let exact = m.exact_inverse();
        let (h, w) = (m.height as f64 - 0.5, m.width as f64 - 0.5);
        let corner_azimuths = [(-0.5, -0.5), (-0.5, w), (h, w), (h, -0.5)].map(|(r, c)| {
            let q = m.inverse_affine(r, c);
            q.y.atan2(q.x)
        });
        let azimuths: Vec<f64> = (0..o.error_azimuths)
            .map(|k| TAU * k as f64 / o.error_azimuths as f64)
            .chain(corner_azimuths)
            .collect();
        let error = (1..=error_radii)
            .filter_map(|i| {
                let rho = corner * i as f64 / error_radii as f64;
                azimuths
                    .iter()
                    .map(|phi| m.affine(rho * phi.cos(), rho * phi.sin()))
                    .filter(|&p| inside(m, p))
                    .filter_map(|p| {
                        let ray = m.cam2world(p.x, p.y);
                        let e = exact.world2cam(ray)?.distance(m.world2cam(ray));
                        e.is_finite().then_some(e)
                    })
                    .reduce(f64::max)
                    .map(|e| (rho, e))
            })
            .collect();
        LensProfile {
            curve,
            error,
            inscribed: inscribed_radius(m),
            corner,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inscribed_and_corner_radii_of_the_sample() {
        let m = crate::assets::sample_model();
        let d = LensProfile::new(&m);
        // The sample's centre is near the middle of a 1600 x 1600 image with a near-identity
        // affine: the nearest edge is ~800 px away, the farthest corner ~1130 px.
        assert!((750.0..850.0).contains(&d.inscribed), "{}", d.inscribed);
        assert!((1080.0..1180.0).contains(&d.corner), "{}", d.corner);
        let radii = ProfileOptions::default().error_radii;
        assert!(d.error.len() == radii, "{} radii", d.error.len());
        let worst = d.error.iter().map(|p| p.1).fold(0.0, f64::max);
        // The same error as the round trip over every pixel centre, up to the sampling; the
        // profile also reaches the pixel area's corners, half a pixel beyond the outermost
        // centres, where the invpol error still grows (by ~5% on the sample).
        let reported = m.invpol_error().max_px;
        assert!(
            worst <= reported * 1.1 && worst >= reported * 0.5,
            "sampled worst {worst:e} px, every-pixel worst {reported:e} px"
        );
    }
}
