//! The WGSL camera models (shaders/models/*.wgsl) run on the GPU through the point kernels and
//! checked against an independent f64 transcription of /work/shared/models.md §1 written here
//! (the library's own f64 models are compared in tests/gpu_models.rs once they exist). Runs
//! wherever there is an adapter (lavapipe in CI); `OMNIWARP_REQUIRE_GPU=1` makes a missing one
//! a failure.

use std::f64::consts::PI;

use glam::{DVec2, DVec3};

use crate::camera::lens::lens_struct;
use crate::camera::{DoubleSphere, Eucm, Fov, Kb4, LensParams, Limits, Mei, Radtan, Ucm};
use crate::gpu::kernels::points;
use crate::gpu::shaders;
use crate::gpu::uniforms::CameraParams;
use crate::gpu::{GpuContext, GpuOptions};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// cam2world: the GPU's f32 ray within this angle of the f64 ray (rad) ...
const RAY_TOL_RAD: f64 = 2e-6;

/// ... plus what moving the pixel by this much (px) does to the f64 ray, where the model is
/// ill-conditioned (kb4 next to a root of d').
const RAY_TOL_PX: f64 = 1e-4;

fn gpu() -> Option<GpuContext> {
    match GpuContext::new(&GpuOptions::default()) {
        Ok(c) => Some(c),
        Err(e) => {
            if std::env::var("OMNIWARP_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("OMNIWARP_REQUIRE_GPU=1 but no GPU: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// An f64 lens in OpenCV conventions: projection, unprojection, limits.
struct Oracle {
    name: &'static str,
    params: LensParams,
    lim: Limits,
    size: (u32, u32),
    project: Box<dyn Fn(DVec3) -> Option<DVec2>>,
    unproject: Box<dyn Fn(DVec2) -> Option<DVec3>>,
}

fn off_axis(p: DVec3) -> f64 {
    p.x.hypot(p.y).atan2(p.z)
}

/// The first zero of `f` on (0, hi] scanning 2e5 steps then bisecting, or `hi`.
fn first_root(f: impl Fn(f64) -> f64, hi: f64) -> f64 {
    let n = 200_000;
    let mut prev = 0.0;
    for i in 1..=n {
        let t = hi * f64::from(i) / f64::from(n);
        if f(t) <= 0.0 {
            let (mut lo, mut up) = (prev, t);
            for _ in 0..100 {
                let mid = 0.5 * (lo + up);
                if f(mid) <= 0.0 {
                    up = mid;
                } else {
                    lo = mid;
                }
            }
            return lo;
        }
        prev = t;
    }
    hi
}

fn kb4(name: &'static str, fx: f64, k: [f64; 4]) -> Oracle {
    let (w, h) = (641, 481);
    let (fy, cx, cy) = (fx * 0.985, 320.3, 240.7);
    let d = move |t: f64| {
        let t2 = t * t;
        t * (1.0 + t2 * (k[0] + t2 * (k[1] + t2 * (k[2] + t2 * k[3]))))
    };
    let dd = move |t: f64| {
        let t2 = t * t;
        1.0 + t2 * (3.0 * k[0] + t2 * (5.0 * k[1] + t2 * (7.0 * k[2] + t2 * 9.0 * k[3])))
    };
    let tmax = first_root(dd, PI);
    let lim = Limits {
        max_off_axis: tmax,
        max_m_radius: d(tmax),
    };
    Oracle {
        name,
        params: LensParams::Kb4(lens_struct!(Kb4, (w, h, fx, fy, cx, cy), {
            k,
        })),
        lim,
        size: (w, h),
        project: Box::new(move |p| {
            let t = off_axis(p);
            let r = p.x.hypot(p.y);
            if t > tmax {
                return None;
            }
            let m = if r == 0.0 {
                DVec2::ZERO
            } else {
                p.truncate() * (d(t) / r)
            };
            Some(DVec2::new(fx * m.x + cx, fy * m.y + cy))
        }),
        unproject: Box::new(move |uv| {
            let m = DVec2::new((uv.x - cx) / fx, (uv.y - cy) / fy);
            let td = m.length();
            if td > d(tmax) {
                return None;
            }
            let (mut lo, mut hi) = (0.0, tmax);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if d(mid) < td {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let t = 0.5 * (lo + hi);
            let dir = if td > 0.0 { m / td } else { DVec2::ZERO };
            Some((dir * t.sin()).extend(t.cos()))
        }),
    }
}

/// OpenCV's radtan distortion of the pinhole point p (before the tilt), coefficients padded
/// to 14.
fn radtan_distort(k: &[f64; 14], p: DVec2) -> DVec2 {
    let r2 = p.length_squared();
    let rad = (1.0 + r2 * (k[0] + r2 * (k[1] + r2 * k[4])))
        / (1.0 + r2 * (k[5] + r2 * (k[6] + r2 * k[7])));
    DVec2::new(
        p.x * rad
            + 2.0 * k[2] * p.x * p.y
            + k[3] * (r2 + 2.0 * p.x * p.x)
            + k[8] * r2
            + k[9] * r2 * r2,
        p.y * rad
            + k[2] * (r2 + 2.0 * p.y * p.y)
            + 2.0 * k[3] * p.x * p.y
            + k[10] * r2
            + k[11] * r2 * r2,
    )
}

/// Solves distort(p) = m by damped Newton with a numeric Jacobian in f64 from p = m; `None`
/// when it does not converge to 1e-12 or leaves r2_max.
fn undistort(k: &[f64; 14], m: DVec2, r2_max: f64) -> Option<DVec2> {
    let mut p = m;
    for _ in 0..100 {
        let e = radtan_distort(k, p) - m;
        if e.length() < 1e-15 {
            break;
        }
        let hstep = 1e-7 * p.length().max(1e-3);
        let jx = (radtan_distort(k, p + DVec2::X * hstep)
            - radtan_distort(k, p - DVec2::X * hstep))
            / (2.0 * hstep);
        let jy = (radtan_distort(k, p + DVec2::Y * hstep)
            - radtan_distort(k, p - DVec2::Y * hstep))
            / (2.0 * hstep);
        let det = jx.x * jy.y - jy.x * jx.y;
        let step = DVec2::new(jy.y * e.x - jy.x * e.y, -jx.y * e.x + jx.x * e.y) / det;
        p -= step;
        if p.length_squared() > r2_max {
            p *= (r2_max / p.length_squared()).sqrt();
        }
    }
    ((radtan_distort(k, p) - m).length() < 1e-10 && p.length_squared() <= r2_max).then_some(p)
}

fn tilt(tx: f64, ty: f64) -> glam::DMat3 {
    super::uniforms::tilt_matrix(tx, ty)
}

fn radtan(name: &'static str, dist: Vec<f64>) -> Oracle {
    let (w, h) = (643, 479);
    let (fx, fy, cx, cy, skew) = (300.0, 297.0, 321.6, 238.9, 0.7);
    let mut k = [0.0; 14];
    k[..dist.len()].copy_from_slice(&dist);
    let radial = move |r: f64| radtan_distort(&k, DVec2::new(r, 0.0)).x;
    let slope = move |r: f64| (radial(r + 1e-7) - radial(r - 1e-7)) / 2e-7;
    let rmax = first_root(slope, 20.0);
    let tmax = rmax.atan();
    let r2_max = rmax * rmax;
    let t = tilt(k[12], k[13]);
    let tinv = t.inverse();
    let hom = |m: glam::DMat3, p: DVec2| {
        let v = m * p.extend(1.0);
        v.truncate() / v.z
    };
    Oracle {
        name,
        params: LensParams::Radtan(lens_struct!(Radtan, (w, h, fx, fy, cx, cy), {
            skew,
            dist,
        })),
        lim: Limits {
            max_off_axis: tmax,
            max_m_radius: f64::INFINITY,
        },
        size: (w, h),
        project: Box::new(move |p| {
            if p.z <= 0.0 || off_axis(p) > tmax {
                return None;
            }
            let m = hom(t, radtan_distort(&k, p.truncate() / p.z));
            Some(DVec2::new(fx * m.x + skew * m.y + cx, fy * m.y + cy))
        }),
        unproject: Box::new(move |uv| {
            let my = (uv.y - cy) / fy;
            let m = hom(tinv, DVec2::new((uv.x - cx - skew * my) / fx, my));
            undistort(&k, m, r2_max).map(|p| p.extend(1.0).normalize())
        }),
    }
}

fn mei(name: &'static str, xi: f64, fx: f64, dist: [f64; 4]) -> Oracle {
    let (w, h) = (651, 487);
    let (fy, cx, cy, skew) = (fx * 1.01, 324.2, 242.1, 0.4);
    let fovp = if xi <= 1.0 { xi } else { 1.0 / xi };
    let tmax = (-fovp).acos();
    let mut k = [0.0; 14];
    k[..4].copy_from_slice(&dist);
    let lift = if xi > 1.0 {
        1.0 / (xi * xi - 1.0)
    } else {
        f64::INFINITY
    };
    Oracle {
        name,
        params: LensParams::Mei(lens_struct!(Mei, (w, h, fx, fy, cx, cy), {
            skew,
            xi,
            dist,
        })),
        lim: Limits {
            max_off_axis: tmax,
            max_m_radius: f64::INFINITY,
        },
        size: (w, h),
        project: Box::new(move |p| {
            let s = p.normalize();
            if s.z <= -fovp {
                return None;
            }
            let m = radtan_distort(&k, s.truncate() / (s.z + xi));
            Some(DVec2::new(fx * m.x + skew * m.y + cx, fy * m.y + cy))
        }),
        unproject: Box::new(move |uv| {
            let my = (uv.y - cy) / fy;
            let m = DVec2::new((uv.x - cx - skew * my) / fx, my);
            let pu = undistort(&k, m, f64::INFINITY)?;
            let r2 = pu.length_squared();
            if r2 > lift {
                return None;
            }
            let z = 1.0 - xi * (r2 + 1.0) / (xi + (1.0 + (1.0 - xi * xi) * r2).max(0.0).sqrt());
            let ray = pu.extend(z).normalize();
            (ray.z > -fovp).then_some(ray)
        }),
    }
}

fn ucm_w(a: f64) -> f64 {
    if a <= 0.5 {
        a / (1.0 - a)
    } else {
        (1.0 - a) / a
    }
}

/// UCM (beta = None) or EUCM.
fn eucm(name: &'static str, alpha: f64, beta: Option<f64>) -> Oracle {
    let (w, h) = (639, 483);
    let (fx, fy, cx, cy) = (190.0, 188.5, 318.4, 243.3);
    let b = beta.unwrap_or(1.0);
    let wv = ucm_w(alpha);
    let tmax = PI - ((1.0 - wv * wv).sqrt() / (wv * b.sqrt())).atan();
    let r2_max = if alpha > 0.5 {
        1.0 / (b * (2.0 * alpha - 1.0))
    } else {
        f64::INFINITY
    };
    let params = match beta {
        None => LensParams::Ucm(lens_struct!(Ucm, (w, h, fx, fy, cx, cy), {
            alpha,
        })),
        Some(beta) => LensParams::Eucm(lens_struct!(Eucm, (w, h, fx, fy, cx, cy), {
            alpha,
            beta,
        })),
    };
    Oracle {
        name,
        params,
        lim: Limits {
            max_off_axis: tmax,
            max_m_radius: r2_max.sqrt(),
        },
        size: (w, h),
        project: Box::new(move |p| {
            let rho = (b * (p.x * p.x + p.y * p.y) + p.z * p.z).sqrt();
            if p.z <= -wv * rho {
                return None;
            }
            let m = p.truncate() / (alpha * rho + (1.0 - alpha) * p.z);
            Some(DVec2::new(fx * m.x + cx, fy * m.y + cy))
        }),
        unproject: Box::new(move |uv| {
            let m = DVec2::new((uv.x - cx) / fx, (uv.y - cy) / fy);
            let r2 = m.length_squared();
            if r2 >= r2_max {
                return None;
            }
            let mz = (1.0 - b * alpha * alpha * r2)
                / (alpha * (1.0 - (2.0 * alpha - 1.0) * b * r2).sqrt() + (1.0 - alpha));
            Some(m.extend(mz).normalize())
        }),
    }
}

fn ds(name: &'static str, xi: f64, alpha: f64) -> Oracle {
    let (w, h) = (645, 481);
    let (fx, fy, cx, cy) = (170.0, 171.0, 322.9, 239.6);
    let w1 = ucm_w(alpha);
    let w2 = (w1 + xi) / (2.0 * w1 * xi + xi * xi + 1.0).sqrt();
    let r2_max = if alpha > 0.5 {
        1.0 / (2.0 * alpha - 1.0)
    } else {
        f64::INFINITY
    };
    Oracle {
        name,
        params: LensParams::Ds(lens_struct!(DoubleSphere, (w, h, fx, fy, cx, cy), {
            xi,
            alpha,
        })),
        lim: Limits {
            max_off_axis: (-w2).acos(),
            max_m_radius: r2_max.sqrt(),
        },
        size: (w, h),
        project: Box::new(move |p| {
            let d1 = p.length();
            if p.z <= -w2 * d1 {
                return None;
            }
            let k = xi * d1 + p.z;
            let d2 = (p.x * p.x + p.y * p.y + k * k).sqrt();
            let m = p.truncate() / (alpha * d2 + (1.0 - alpha) * k);
            Some(DVec2::new(fx * m.x + cx, fy * m.y + cy))
        }),
        unproject: Box::new(move |uv| {
            let m = DVec2::new((uv.x - cx) / fx, (uv.y - cy) / fy);
            let r2 = m.length_squared();
            if r2 >= r2_max {
                return None;
            }
            let mz = (1.0 - alpha * alpha * r2)
                / (alpha * (1.0 - (2.0 * alpha - 1.0) * r2).sqrt() + 1.0 - alpha);
            let k = (mz * xi + (mz * mz + (1.0 - xi * xi) * r2).sqrt()) / (mz * mz + r2);
            Some((k * m).extend(k * mz - xi).normalize())
        }),
    }
}

fn fov(name: &'static str, wv: f64) -> Oracle {
    let (w, h) = (637, 489);
    let (fx, fy, cx, cy) = (80.0, 79.0, 318.2, 244.5);
    let t2 = 2.0 * (wv / 2.0).tan();
    Oracle {
        name,
        params: LensParams::Fov(lens_struct!(Fov, (w, h, fx, fy, cx, cy), {
            w: wv,
        })),
        lim: Limits {
            max_off_axis: PI,
            max_m_radius: PI / wv,
        },
        size: (w, h),
        project: Box::new(move |p| {
            let r = p.x.hypot(p.y);
            if r == 0.0 && p.z <= 0.0 {
                return None;
            }
            let m = if r == 0.0 {
                DVec2::ZERO
            } else {
                p.truncate() * ((t2 * r).atan2(p.z) / (r * wv))
            };
            Some(DVec2::new(fx * m.x + cx, fy * m.y + cy))
        }),
        unproject: Box::new(move |uv| {
            let m = DVec2::new((uv.x - cx) / fx, (uv.y - cy) / fy);
            let rd = m.length();
            if rd >= PI / wv {
                return None;
            }
            if rd == 0.0 {
                return Some(DVec3::Z);
            }
            Some(
                (m * ((rd * wv).sin() / (t2 * rd)))
                    .extend((rd * wv).cos())
                    .normalize(),
            )
        }),
    }
}

fn lenses() -> Vec<Oracle> {
    vec![
        kb4("kb4 220°+", 130.0, [-0.04, 0.012, -0.002, 0.0001]),
        kb4("kb4 with d' = 0 at 81°", 170.0, [0.0, -0.05, 0.0, 0.0]),
        radtan("radtan 5", vec![-0.3, 0.09, 0.001, -0.0015, -0.01]),
        radtan(
            "radtan 8",
            vec![0.5, -0.1, 0.002, 0.001, 0.01, 0.8, -0.05, 0.02],
        ),
        radtan(
            "radtan 14",
            vec![
                -0.28, 0.07, 0.001, -0.001, -0.008, 0.05, -0.01, 0.002, 0.002, -0.001, 0.0015,
                0.0005, 0.02, -0.015,
            ],
        ),
        mei("mei xi 1.6", 1.6, 250.0, [-0.1, 0.02, 0.0005, -0.0003]),
        mei("mei xi 0.8", 0.8, 120.0, [-0.05, 0.004, 0.0003, 0.0002]),
        eucm("ucm alpha 0.65", 0.65, None),
        eucm("ucm alpha 0.4", 0.4, None),
        eucm("eucm 0.6 1.3", 0.6, Some(1.3)),
        ds("ds -0.2 0.6", -0.2, 0.6),
        ds("ds 0.5 0.45", 0.5, 0.45),
        fov("fov 1.0", 1.0),
    ]
}

/// Library axes <-> OpenCV axes.
fn swap(p: DVec3) -> DVec3 {
    DVec3::new(p.y, p.x, -p.z)
}

/// Rays on a Fibonacci sphere, in library axes.
fn sphere(n: u32) -> Vec<DVec3> {
    let golden = PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (f64::from(i) + 0.5) / f64::from(n);
            let r = (1.0 - z * z).sqrt();
            let a = golden * f64::from(i);
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

#[test]
fn every_model_projects_like_its_f64_transcription() -> TestResult {
    let Some(ctx) = gpu() else {
        return Ok(());
    };
    let rays = sphere(200_003);
    let input: Vec<[f32; 4]> = rays
        .iter()
        .map(|r| [r.x as f32, r.y as f32, r.z as f32, 0.0])
        .collect();
    for lens in lenses() {
        let cam = CameraParams::of_lens(&lens.params, &lens.lim);
        let out = points::run(&ctx, &cam, &shaders::WORLD2CAM_POINTS, 0, &input)?;
        let (mut worst, mut compared, mut near_edge, mut none) = (0.0f64, 0, 0, 0);
        let (w, h) = (f64::from(lens.size.0), f64::from(lens.size.1));
        for (i, g) in out.iter().enumerate() {
            // The f32 ray the GPU saw.
            let r = DVec3::new(input[i][0].into(), input[i][1].into(), input[i][2].into());
            let cv = swap(r);
            let want = (lens.project)(cv);
            match (want, g[2] != 0.0) {
                (Some(uv), true) => {
                    if uv.x < -1.0 || uv.y < -1.0 || uv.x > w || uv.y > h {
                        continue;
                    }
                    compared += 1;
                    let err = DVec2::new(g[1].into(), g[0].into()).distance(uv);
                    assert!(
                        err <= 1e-3,
                        "{}: ray {cv:?}: GPU (u {}, v {}) vs f64 {uv:?}: {err:e} px",
                        lens.name,
                        g[1],
                        g[0]
                    );
                    worst = worst.max(err);
                }
                (None, false) => none += 1,
                _ => {
                    // Only next to the boundary of the validity region (a function of the
                    // off-axis angle for every model here).
                    let t = off_axis(cv);
                    let moved = |dt: f64| {
                        let s = (t + dt).sin() / t.sin().max(1e-300);
                        DVec3::new(cv.x * s, cv.y * s, (t + dt).cos())
                    };
                    let a = (lens.project)(moved(-1e-5)).is_some();
                    let b = (lens.project)(moved(1e-5)).is_some();
                    assert!(
                        a != b,
                        "{}: ray {cv:?} ({:.5}° off axis) visible on one side only: GPU {g:?}, f64 {want:?}",
                        lens.name,
                        t.to_degrees()
                    );
                    near_edge += 1;
                }
            }
        }
        println!(
            "{}: world2cam worst |GPU - f64| {worst:.3e} px over {compared} rays in the image, {none} unseen, \
             {near_edge} validity mismatches within 1e-5 rad of the edge (limit {:.4}°)",
            lens.name,
            lens.lim.max_off_axis.to_degrees()
        );
        assert!(compared > 10_000, "{}: only {compared} compared", lens.name);
        // Where the model has an edge short of the -z axis, the sphere crosses it.
        assert!(
            none > 0 || lens.lim.max_off_axis >= PI,
            "{}: the test should reach the model's edge",
            lens.name
        );
    }
    Ok(())
}

#[test]
fn every_model_unprojects_like_its_f64_transcription() -> TestResult {
    let Some(ctx) = gpu() else {
        return Ok(());
    };
    for lens in lenses() {
        let (w, h) = lens.size;
        // Every pixel and a quarter-pixel offset grid.
        let mut px = vec![];
        for row in 0..h {
            for col in 0..w {
                px.push(DVec2::new(f64::from(row), f64::from(col)));
                px.push(DVec2::new(f64::from(row) + 0.25, f64::from(col) + 0.75));
            }
        }
        let input: Vec<[f32; 2]> = px.iter().map(|p| [p.x as f32, p.y as f32]).collect();
        let cam = CameraParams::of_lens(&lens.params, &lens.lim);
        let out = points::run(&ctx, &cam, &shaders::CAM2WORLD_POINTS, 0, &input)?;
        let (mut worst, mut compared, mut near_edge, mut none) = (0.0f64, 0, 0, 0);
        let mut worst_at = DVec2::ZERO;
        let mut worst_excess = f64::NEG_INFINITY;
        for (p, g) in px.iter().zip(&out) {
            let uv = DVec2::new(p.y, p.x);
            let want = (lens.unproject)(uv);
            match (want, g[3] != 0.0) {
                (Some(ray), true) => {
                    compared += 1;
                    let got = swap(DVec3::new(g[0].into(), g[1].into(), g[2].into()));
                    // The f64 model's sensitivity (rad per px) around this pixel: where it is
                    // ill-conditioned (kb4 next to d' = 0) the f32 pixel alone moves the ray.
                    let sens = [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y]
                        .iter()
                        .filter_map(|o| (lens.unproject)(uv + *o * 1e-3))
                        .map(|r| r.angle_between(ray) / 1e-3)
                        .fold(0.0f64, f64::max);
                    let err = got.angle_between(ray);
                    let allowed = RAY_TOL_RAD + sens * RAY_TOL_PX;
                    assert!(
                        err <= allowed,
                        "{}: pixel {uv:?}: GPU ray {got:?} vs f64 {ray:?}: {err:e} rad > {allowed:e}",
                        lens.name
                    );
                    if err > worst {
                        worst = err;
                        worst_at = uv;
                    }
                    worst_excess = worst_excess.max(err - RAY_TOL_RAD);
                }
                (None, false) => none += 1,
                _ => {
                    let d = 1e-3;
                    let around = [DVec2::X, DVec2::Y, -DVec2::X, -DVec2::Y, DVec2::ONE]
                        .map(|o| (lens.unproject)(uv + o * d).is_some());
                    assert!(
                        around.iter().any(|&v| v) && around.iter().any(|&v| !v),
                        "{}: pixel {uv:?} has a ray on one side only: GPU {g:?}, f64 {want:?}",
                        lens.name
                    );
                    near_edge += 1;
                }
            }
        }
        println!(
            "{}: cam2world worst angle GPU vs f64 {worst:.3e} rad at (u, v) {worst_at:?} over {compared} pixels, \
             {none} without ray, {near_edge} validity mismatches within 1e-3 px of the edge",
            lens.name
        );
        assert!(compared > 10_000, "{}: only {compared} compared", lens.name);
        if worst_excess > 0.0 {
            println!(
                "  (beyond {RAY_TOL_RAD:e} rad only where the f64 model moves the ray that much \
                 in {RAY_TOL_PX:e} px)"
            );
        }
    }
    Ok(())
}

/// The dispatch still reaches OCamCalib (model 0): the bundled calibration's cam2world and
/// exact world2cam on the GPU against its f64 model, over a pixel grid and the rays it gives.
#[test]
fn ocamcalib_is_still_the_model_0_arm() -> TestResult {
    let Some(ctx) = gpu() else {
        return Ok(());
    };
    let camera = crate::assets::sample_camera();
    let cam = CameraParams::new(&camera);
    let mut px = vec![];
    for row in (0..camera.height()).step_by(7) {
        for col in (0..camera.width()).step_by(7) {
            px.push([row as f32, col as f32]);
        }
    }
    let rays = points::run(&ctx, &cam, &shaders::CAM2WORLD_POINTS, 0, &px)?;
    let (mut worst_ray, mut worst_px, mut compared) = (0.0f64, 0.0f64, 0);
    let proj = camera.projector();
    let mut input = vec![];
    for (p, r) in px.iter().zip(&rays) {
        assert_eq!(r[3], 1.0, "OCamCalib has a ray for every pixel");
        let want = camera
            .cam2world(p[0].into(), p[1].into())
            .ok_or("OCamCalib has a ray for every pixel")?;
        let got = DVec3::new(r[0].into(), r[1].into(), r[2].into());
        worst_ray = worst_ray.max(got.angle_between(want));
        input.push([r[0], r[1], r[2], 0.0]);
    }
    let back = points::run(&ctx, &cam, &shaders::WORLD2CAM_POINTS, 1, &input)?;
    for (r, g) in input.iter().zip(&back) {
        let ray = DVec3::new(r[0].into(), r[1].into(), r[2].into());
        if let Some(want) = proj.world2cam(ray, crate::Projection::Exact) {
            if g[2] != 0.0 {
                compared += 1;
                worst_px = worst_px.max(DVec2::new(g[0].into(), g[1].into()).distance(want));
            }
        }
    }
    println!(
        "ocamcalib: cam2world worst {worst_ray:.3e} rad over {} pixels; exact world2cam worst \
         {worst_px:.3e} px over {compared} rays",
        px.len()
    );
    assert!(worst_ray < 1e-5, "{worst_ray:e} rad");
    assert!(compared > px.len() / 2, "{compared} of {}", px.len());
    assert!(worst_px < 1e-3, "{worst_px:e} px");
    Ok(())
}
