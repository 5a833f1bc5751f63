//! The fast native mapping of perspective and pinhole views for the kb4 and double-sphere
//! models: like [`InvpolRows`](super::invpol::InvpolRows), per output row the rays are linear
//! in the column (f64 at the row's start, stepped in f32), and the projection runs in f32 as
//! branch-free array passes that the compiler vectorises. The arithmetic is the GPU kernels'
//! (`shaders/models/kb4.wgsl`, `ds.wgsl`: the portable atan2, validity from the f64 limits), so
//! the contract is the GPU's: within 1e-3 px of the f64 projection, the same validity except
//! next to the model's edge (tested below).

use crate::camera::{Camera, LensParams};
use crate::image::NO_SOURCE;
use crate::view::View;

use super::invpol::{atan2_nonneg_y, linear_rays, row_rays};

/// The model in the units of the f32 passes.
enum Model {
    /// k1..k4 and theta_max.
    Kb4 { k: [f32; 4], theta_max: f32 },
    /// xi, alpha and cos(max_off_axis) (the rays seen: z > cos |P|).
    Ds { xi: f32, alpha: f32, cos_max: f32 },
}

/// The f32 row passes of one view of a kb4 or double-sphere camera.
pub(crate) struct LensRows {
    model: Model,
    /// fx, fy, cx, cy.
    k: [f32; 4],
    /// Ray of output pixel (row, col), any scale: `a + row * b + col * s` (fisheye frame).
    rays: (glam::DVec3, glam::DVec3, glam::DVec3),
}

impl LensRows {
    /// The fast mapping of `view` (perspective or pinhole) for a kb4 or double-sphere camera,
    /// or `None` for other models and view kinds.
    pub(crate) fn new(camera: &Camera, view: &View) -> Option<Self> {
        let lim = camera.limits();
        let (model, k) = match camera.params() {
            LensParams::Kb4(l) => (
                Model::Kb4 {
                    k: l.k.map(|c| c as f32),
                    theta_max: lim.max_off_axis as f32,
                },
                [l.fx, l.fy, l.cx, l.cy],
            ),
            LensParams::Ds(l) => (
                Model::Ds {
                    xi: l.xi as f32,
                    alpha: l.alpha as f32,
                    cos_max: lim.max_off_axis.cos() as f32,
                },
                [l.fx, l.fy, l.cx, l.cy],
            ),
            _ => return None,
        };
        Some(LensRows {
            model,
            k: k.map(|v| v as f32),
            rays: linear_rays(view)?,
        })
    }

    super::invpol::avx2_rows!();

    #[inline(always)]
    fn rows_portable(&self, row0: usize, width: usize, out: &mut [[f32; 2]]) {
        let mut x = vec![0f32; width];
        let mut y = vec![0f32; width];
        let mut z = vec![0f32; width];
        let [fx, fy, cx, cy] = self.k;
        for (k, row) in out.chunks_exact_mut(width).enumerate() {
            row_rays(self.rays, row0 + k, &mut x, &mut y, &mut z);
            // Library axes -> OpenCV: cv = (y, x, -z).
            match self.model {
                Model::Kb4 { k, theta_max } => {
                    for (((o, x), y), z) in row.iter_mut().zip(&x).zip(&y).zip(&z) {
                        let r = (x * x + y * y).sqrt();
                        let theta = atan2_nonneg_y(r, -z);
                        let t2 = theta * theta;
                        let d = theta * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))));
                        let s = if r > 0.0 { d / r } else { 0.0 };
                        // Nothing past theta_max, nor behind on the axis.
                        let seen = theta <= theta_max && (r > 0.0 || -z > 0.0);
                        *o = if seen {
                            [fx * (y * s) + cx, fy * (x * s) + cy]
                        } else {
                            [NO_SOURCE; 2]
                        };
                    }
                }
                Model::Ds { xi, alpha, cos_max } => {
                    for (((o, x), y), z) in row.iter_mut().zip(&x).zip(&y).zip(&z) {
                        let inv = 1.0 / (x * x + y * y + z * z).sqrt();
                        let (px, py, pz) = (y * inv, x * inv, -z * inv);
                        let kk = xi + pz;
                        let d2 = (px * px + py * py + kk * kk).sqrt();
                        let den = alpha * d2 + (1.0 - alpha) * kk;
                        *o = if pz > cos_max {
                            [fx * (px / den) + cx, fy * (py / den) + cy]
                        } else {
                            [NO_SOURCE; 2]
                        };
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::time::Instant;

    use glam::DVec2;

    use super::*;
    use crate::camera::{DoubleSphere, Kb4};
    use crate::lie::SO3;
    use crate::view::Projection;
    use crate::{Engine, Pinhole};

    fn cameras() -> Vec<(&'static str, Camera)> {
        let kb4 = Camera::new(LensParams::Kb4(Kb4 {
            width: 1281,
            height: 961,
            fx: 260.0,
            fy: 256.1,
            cx: 640.6,
            cy: 481.4,
            k: [-0.04, 0.012, -0.002, 0.0001],
        }));
        let ds = Camera::new(LensParams::Ds(DoubleSphere {
            width: 1291,
            height: 961,
            fx: 340.0,
            fy: 342.0,
            cx: 645.8,
            cy: 479.2,
            xi: -0.2,
            alpha: 0.6,
        }));
        vec![
            ("kb4", kb4.expect("valid kb4")),
            ("ds", ds.expect("valid ds")),
        ]
    }

    /// The f32 rows against the f64 projection on pinhole views looking forward and 100°
    /// sideways (rays beyond 90°, the models' edges inside the view), and the time of both.
    #[test]
    fn kb4_and_ds_rows_match_the_f64_projection() -> crate::Result<()> {
        let k = Pinhole {
            fx: 500.0,
            fy: 497.0,
            cx: 959.5,
            cy: 540.5,
            skew: 0.2,
        };
        for (name, cam) in cameras() {
            let proj = cam.projector();
            let (w, h) = (f64::from(cam.width()), f64::from(cam.height()));
            for (vname, rot) in [
                ("forward", SO3::from_euler_zyx(0.1, 0.05, -0.2)),
                (
                    "sideways 100°",
                    SO3::from_euler_zyx(0.0, 100f64.to_radians(), 0.3),
                ),
            ] {
                let view = View::pinhole(k, 1920, 1080)?.rotated(rot);
                let rows = LensRows::new(&cam, &view).expect("a fast path");
                let vw = view.width as usize;
                let mut fast = vec![[0f32; 2]; vw * view.height as usize];
                let t0 = Instant::now();
                for (b, band) in fast.chunks_mut(vw * 16).enumerate() {
                    rows.rows(b * 16, vw, band);
                }
                let t_fast = t0.elapsed();
                let t0 = Instant::now();
                let slow: Vec<Option<DVec2>> = (0..view.height)
                    .flat_map(|i| (0..view.width).map(move |j| (i, j)))
                    .map(|(i, j)| view.source(&proj, Projection::Exact, i.into(), j.into()))
                    .collect();
                let t_slow = t0.elapsed();
                let (mut worst, mut compared, mut edge) = (0.0f64, 0u64, 0u64);
                for (i, (f, s)) in fast.iter().zip(&slow).enumerate() {
                    match (s, f[0] != NO_SOURCE) {
                        (Some(c), true) => {
                            if c.x < -1.0 || c.y < -1.0 || c.x > w || c.y > h {
                                continue;
                            }
                            compared += 1;
                            let err = DVec2::new(f[0].into(), f[1].into()).distance(*c);
                            assert!(err <= 1e-3, "{name} {vname}: pixel {i}: {f:?} vs {c:?}");
                            worst = worst.max(err);
                        }
                        (None, false) => {}
                        _ => {
                            // Only next to the model's edge.
                            let ray = view
                                .ray((i / vw) as f64, (i % vw) as f64)
                                .expect("a ray view")
                                .normalize();
                            let off = ray.x.hypot(ray.y).atan2(-ray.z);
                            assert!(
                                (off - cam.limits().max_off_axis).abs() < 1e-5,
                                "{name} {vname}: pixel {i}: {f:?} vs {s:?} at {off} rad"
                            );
                            edge += 1;
                        }
                    }
                }
                println!(
                    "{name} {vname}: f32 rows worst {worst:.3e} px over {compared} pixels, {edge} \
                     validity mismatches at the edge; one thread: f32 rows {t_fast:?}, f64 \
                     {t_slow:?} ({:.1}x)",
                    t_slow.as_secs_f64() / t_fast.as_secs_f64()
                );
                assert!(compared > 100_000, "{name} {vname}: {compared}");
                // The engine takes the fast path and gives the same entries.
                let lut = Engine::Native.lut(&cam, &view, Projection::Exact)?;
                assert!(lut.map == fast, "{name} {vname}: Engine::Native differs");
            }
        }
        Ok(())
    }
}
