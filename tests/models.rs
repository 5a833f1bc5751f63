//! The f64 camera models other than OCamCalib ([`Lens`] impls): round trips over every pixel
//! of synthetic lens images and over rays up to each model's limit, the validity limits (just
//! inside has a pixel or ray, just outside none), `check` naming each bad parameter, `scaled`
//! and `params`. (Library API only; the comparison with OpenCV and basalt is in
//! tests/models_opencv.rs.)

use glam::{DVec2, DVec3};
use omniwarp::camera::{
    Camera, DoubleSphere, Eucm, Fov, Kb4, Lens, LensParams, Limits, Mei, Projection, Radtan, Ucm,
};

/// A lens struct `$ty` from its `(width, height, fx, fy, cx, cy)` and its other fields.
macro_rules! lens {
    ($ty:ident, $intrinsics:expr, { $($field:ident $(: $value:expr)?),* $(,)? }) => {{
        let (width, height, fx, fy, cx, cy) = $intrinsics;
        $ty { width, height, fx, fy, cx, cy, $($field $(: $value)?),* }
    }};
}

/// project(unproject(pixel)) == pixel to this.
const PX_TOL: f64 = 1e-9;
/// unproject(project(ray)) == ray to this (radians).
const RAY_TOL: f64 = 1e-12;
/// The image sizes every lens is built for: even and odd.
const SIZES: [(u32, u32); 2] = [(640, 480), (641, 479)];

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// The unit ray at off-axis angle `theta` and azimuth `phi` (OpenCV axes).
fn dir(theta: f64, phi: f64) -> DVec3 {
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = phi.sin_cos();
    DVec3::new(st * cp, st * sp, ct)
}

/// Which pixels must have a ray: `Some(true)` must, `Some(false)` must not, `None` either.
type Expect<'a> = &'a dyn Fn(DVec2) -> Option<bool>;

/// Every pixel: those with a ray come back to within [`PX_TOL`]; returns (worst error,
/// pixels with a ray, pixels without).
fn pixel_round_trip<L: Lens>(lens: &L, lim: &Limits, expect: Expect) -> (f64, usize, usize) {
    let (w, h) = lens.size();
    let (mut worst, mut with, mut without) = (0.0f64, 0, 0);
    for v in 0..h {
        for u in 0..w {
            let px = DVec2::new(f64::from(u), f64::from(v));
            match lens.unproject(lim, px) {
                Some(ray) => {
                    assert_ne!(
                        expect(px),
                        Some(false),
                        "{}: {px} should have no ray",
                        L::NAME
                    );
                    assert!(
                        (ray.length() - 1.0).abs() < 1e-14,
                        "{}: {ray} not unit",
                        L::NAME
                    );
                    let back = lens
                        .project(lim, ray)
                        .unwrap_or_else(|| panic!("{}: {px} -> {ray} has no pixel", L::NAME));
                    let err = back.distance(px);
                    assert!(
                        err <= PX_TOL,
                        "{}: {px} -> {ray} -> {back} ({err:e} px)",
                        L::NAME
                    );
                    worst = worst.max(err);
                    with += 1;
                }
                None => {
                    assert_ne!(
                        expect(px),
                        Some(true),
                        "{px} should have a ray: {lens:?} {lim:?}"
                    );
                    without += 1;
                }
            }
        }
    }
    (worst, with, without)
}

/// Rays from the axis to `theta_to` (401 angles x 64 azimuths, at several distances): each
/// has a pixel whose ray is the same to [`RAY_TOL`]; returns the worst angle.
fn ray_round_trip<L: Lens>(lens: &L, lim: &Limits, theta_to: f64) -> f64 {
    let mut worst = 0.0f64;
    for i in 0..=400 {
        let theta = theta_to * f64::from(i) / 400.0;
        for j in 0..64 {
            let phi = std::f64::consts::TAU * (f64::from(j) + 0.25) / 64.0;
            let ray = dir(theta, phi) * (0.3 + f64::from(j % 5) * 4.0);
            let px = lens
                .project(lim, ray)
                .unwrap_or_else(|| panic!("{}: {ray} (theta {theta}) has no pixel", L::NAME));
            let back = lens
                .unproject(lim, px)
                .unwrap_or_else(|| panic!("{}: {ray} -> {px} has no ray", L::NAME));
            let a = angle(back, ray);
            assert!(
                a <= RAY_TOL,
                "{}: theta {theta}: {ray} -> {px} -> {back} ({a:e})",
                L::NAME
            );
            worst = worst.max(a);
        }
    }
    worst
}

/// Rays at the largest off-axis angle -/+ 1e-9 rad have / have no pixel (where the angle is
/// below pi; 1e-6 inside near pi), in 16 azimuths.
fn off_axis_edge<L: Lens>(lens: &L, lim: &Limits) {
    let t = lim.max_off_axis;
    // Within 1e-8 of the backward axis cos(theta) rounds to -1: step back further there.
    let inside = if t > std::f64::consts::PI - 1e-3 {
        1e-6
    } else {
        1e-9
    };
    for j in 0..16 {
        let phi = std::f64::consts::TAU * f64::from(j) / 16.0 + 0.1;
        assert!(
            lens.project(lim, dir(t - inside, phi)).is_some(),
            "{}: just inside the largest off-axis angle {t}",
            L::NAME
        );
        if t < std::f64::consts::PI {
            assert!(
                lens.project(lim, dir(t + 1e-9, phi)).is_none(),
                "{}: just beyond the largest off-axis angle {t}",
                L::NAME
            );
        }
    }
    assert!(
        lens.project(lim, DVec3::ZERO).is_none(),
        "{}: the zero point",
        L::NAME
    );
    assert!(
        lens.project(lim, DVec3::splat(f64::NAN)).is_none(),
        "{}: NaN",
        L::NAME
    );
    assert!(
        lens.unproject(lim, DVec2::splat(f64::NAN)).is_none(),
        "{}: NaN pixel",
        L::NAME
    );
}

/// Where the inverse has a radius bound: pixels at |m| = max_m_radius (1 -/+ 1e-9) have / have
/// no ray, and the rays just inside come back and reach the largest off-axis angle.
fn m_radius_edge<L: Lens>(lens: &L, lim: &Limits, fx: f64, fy: f64) {
    let r = lim.max_m_radius;
    if !r.is_finite() {
        return;
    }
    let c = lens.principal_point();
    for j in 0..16 {
        let phi = std::f64::consts::TAU * f64::from(j) / 16.0 + 0.05;
        let px = |s: f64| c + DVec2::new(fx * phi.cos(), fy * phi.sin()) * (r * s);
        let inside = px(1.0 - 1e-9);
        let ray = lens
            .unproject(lim, inside)
            .unwrap_or_else(|| panic!("{}: just inside max_m_radius {r}", L::NAME));
        let theta = ray.x.hypot(ray.y).atan2(ray.z);
        assert!(
            (theta - lim.max_off_axis).abs() < 1e-3,
            "{}: the ray at max_m_radius is at {theta}, not near {}",
            L::NAME,
            lim.max_off_axis
        );
        let back = lens.project(lim, ray).expect("the edge ray has a pixel");
        assert!(
            back.distance(inside) <= PX_TOL,
            "{}: edge {inside} -> {back}",
            L::NAME
        );
        assert!(
            lens.unproject(lim, px(1.0 + 1e-9)).is_none(),
            "{}: just beyond max_m_radius {r}",
            L::NAME
        );
    }
}

/// `check` refuses the lens, naming `name`.
fn refused<L: Lens>(lens: L, name: &str) {
    let err = lens
        .check()
        .expect_err(&format!("{}: {name} should be refused: {lens:?}", L::NAME));
    let msg = err.to_string();
    assert!(
        msg.contains(name),
        "{}: the error for {name} says {msg:?}",
        L::NAME
    );
}

/// The checks every lens shares: size, focal lengths, principal point.
fn refuses_intrinsics<L: Lens>(base: &L, with: impl Fn(&mut L, &str, f64)) {
    for (name, bad) in [
        ("width", 0.0),
        ("height", 0.0),
        ("fx", 0.0),
        ("fx", -1.0),
        ("fy", f64::NAN),
        ("fy", f64::INFINITY),
        ("cx", f64::NAN),
        ("cy", f64::INFINITY),
    ] {
        let mut l = base.clone();
        with(&mut l, name, bad);
        refused(l, name);
    }
}

macro_rules! set_intrinsics {
    () => {
        |l: &mut _, name: &str, v: f64| match name {
            "width" => l.width = v as u32,
            "height" => l.height = v as u32,
            "fx" => l.fx = v,
            "fy" => l.fy = v,
            "cx" => l.cx = v,
            "cy" => l.cy = v,
            _ => unreachable!(),
        }
    };
}

/// The lens at the sizes of [`SIZES`]: `make(width, height, cx, cy)` with the principal point
/// slightly off the image centre.
fn at_sizes<L>(make: impl Fn(u32, u32, f64, f64) -> L) -> Vec<L> {
    SIZES
        .iter()
        .map(|&(w, h)| {
            make(
                w,
                h,
                (f64::from(w) - 1.0) / 2.0 + 0.37,
                (f64::from(h) - 1.0) / 2.0 - 0.21,
            )
        })
        .collect()
}

/// The pixel's normalised radius (no skew).
fn m_of(px: DVec2, fx: f64, fy: f64, c: DVec2) -> f64 {
    DVec2::new((px.x - c.x) / fx, (px.y - c.y) / fy).length()
}

/// Pixels have a ray exactly when |m| < bound (either within 1e-12 relative of it).
fn by_m_radius(bound: f64, fx: f64, fy: f64, c: DVec2) -> impl Fn(DVec2) -> Option<bool> {
    move |px| {
        let m = m_of(px, fx, fy, c);
        if (m - bound).abs() <= 1e-12 * bound {
            None
        } else {
            Some(m < bound)
        }
    }
}

fn report(name: &str, lens_desc: &str, lim: &Limits, px: (f64, usize, usize), ray: f64) {
    eprintln!(
        "{name} {lens_desc}: max_off_axis {:.4}°, max_m_radius {:.6}; pixels: worst round trip \
         {:.3e} px over {} with a ray ({} without); rays: worst {:.3e} rad",
        lim.max_off_axis.to_degrees(),
        lim.max_m_radius,
        px.0,
        px.1,
        px.2,
        ray
    );
}

// ------------------------------------------------------------------------------- kb4

#[test]
fn kb4_220_degrees_round_trips() {
    for lens in at_sizes(|width, height, cx, cy| {
        lens!(Kb4, (width, height, 115.0, 115.4, cx, cy), {
            k: [0.02, -0.003, 0.0004, -0.00002],
        })
    }) {
        let lim = lens.check().expect("valid");
        assert!(
            lim.max_off_axis >= 110f64.to_radians(),
            "a 220° lens: {lim:?}"
        );
        let c = lens.principal_point();
        let expect = by_m_radius(lim.max_m_radius, lens.fx, lens.fy, c);
        let px = pixel_round_trip(&lens, &lim, &expect);
        assert!(
            px.1 > 0 && px.2 > 0,
            "the image circle ends inside the image: {px:?}"
        );
        let ray = ray_round_trip(
            &lens,
            &lim,
            lim.max_off_axis.min(std::f64::consts::PI) - 1e-3,
        );
        off_axis_edge(&lens, &lim);
        m_radius_edge(&lens, &lim, lens.fx, lens.fy);
        report(
            "kb4",
            &format!("{:?} {}x{}", lens.k, lens.width, lens.height),
            &lim,
            px,
            ray,
        );
    }
}

#[test]
fn kb4_theta_max_is_the_first_root_of_d_prime() {
    let lens = lens!(Kb4, (640, 480, 160.0, 160.0, 319.5, 239.5), {
        k: [-0.1, 0.002, 0.0, 0.0],
    });
    let lim = lens.check().expect("valid");
    let [k1, k2, k3, k4] = lens.k;
    let d_prime = |t: f64| {
        let t2 = t * t;
        1.0 + t2 * (3.0 * k1 + t2 * (5.0 * k2 + t2 * (7.0 * k3 + t2 * 9.0 * k4)))
    };
    let t = lim.max_off_axis;
    assert!(t < std::f64::consts::PI, "{lim:?}");
    assert!(d_prime(t).abs() < 1e-12, "d'({t}) = {}", d_prime(t));
    for i in 0..1000 {
        assert!(d_prime(t * f64::from(i) / 1000.0) > 0.0);
    }
    let d = t * (1.0 + t * t * (k1 + t * t * k2));
    assert!((lim.max_m_radius - d).abs() < 1e-15, "{lim:?} vs d = {d}");
    let c = lens.principal_point();
    let px = pixel_round_trip(&lens, &lim, &by_m_radius(lim.max_m_radius, 160.0, 160.0, c));
    let ray = ray_round_trip(&lens, &lim, t - 1e-3);
    off_axis_edge(&lens, &lim);
    m_radius_edge(&lens, &lim, lens.fx, lens.fy);
    report("kb4", "k1 -0.1 k2 0.002 (d' has a root)", &lim, px, ray);
}

#[test]
fn kb4_refuses_bad_parameters() {
    let base = lens!(Kb4, (64, 48, 20.0, 20.0, 31.5, 23.5), {
        k: [0.0; 4],
    });
    base.check().expect("the base lens is valid");
    refuses_intrinsics(&base, set_intrinsics!());
    for (i, name) in ["k1", "k2", "k3", "k4"].into_iter().enumerate() {
        let mut l = base.clone();
        l.k[i] = f64::NAN;
        refused(l, name);
    }
}

// ---------------------------------------------------------------------------- radtan

fn radtan_lenses(dist: &[f64], fx: f64, skew: f64) -> Vec<Radtan> {
    at_sizes(|width, height, cx, cy| {
        lens!(Radtan, (width, height, fx, fx * 1.003, cx, cy), {
            skew,
            dist: dist.to_vec(),
        })
    })
}

fn radtan_case(desc: &str, dist: &[f64], fx: f64, skew: f64) {
    for lens in radtan_lenses(dist, fx, skew) {
        let lim = lens.check().expect("valid");
        let px = pixel_round_trip(&lens, &lim, &|_| Some(true));
        let to = (lim.max_off_axis - 1e-3).min(80f64.to_radians());
        let ray = ray_round_trip(&lens, &lim, to);
        off_axis_edge(&lens, &lim);
        report(
            "radtan",
            &format!("{desc} {}x{}", lens.width, lens.height),
            &lim,
            px,
            ray,
        );
    }
}

#[test]
fn radtan_round_trips() {
    radtan_case(
        "4 coefficients",
        &[-0.29, 0.08, 0.0009, -0.0004],
        420.0,
        0.0,
    );
    radtan_case(
        "5 coefficients, skew",
        &[-0.28, 0.07, 0.0012, -0.0007, -0.008],
        460.0,
        0.8,
    );
    radtan_case(
        "12 coefficients",
        &[
            -0.2, 0.04, 0.001, 0.0005, -0.002, 0.01, 0.002, 0.0003, 0.0015, -0.0004, 0.0011, 0.0002,
        ],
        300.0,
        0.0,
    );
}

#[test]
fn radtan_14_coefficients_with_tilt_round_trips() {
    radtan_case(
        "14 coefficients (tilt)",
        &[
            -0.2, 0.04, 0.001, 0.0005, -0.002, 0.01, 0.002, 0.0003, 0.0015, -0.0004, 0.0011,
            0.0002, 0.012, -0.02,
        ],
        300.0,
        0.0,
    );
}

#[test]
fn radtan_strong_rational_round_trips() {
    // A strongly distorted wide-angle rational model: the radial factor at the corners is
    // about 0.6.
    let dist = [2.1, 0.9, 0.0011, -0.0006, 0.03, 2.5, 1.4, 0.12];
    radtan_case("8 coefficients (strong)", &dist, 150.0, 0.0);
}

#[test]
fn radtan_limit_is_where_the_radial_map_stops_increasing() {
    let base = lens!(Radtan, (640, 480, 100.0, 100.0, 319.5, 239.5), {
        skew: 0.0,
        dist: vec![],
    });
    for dist in [vec![-0.3, 0.02, 0.0, 0.0, 0.0], vec![-0.45, 0.02, 0.0, 0.0]] {
        let lens = Radtan {
            dist,
            ..base.clone()
        };
        let lim = lens.check().expect("valid");
        let r_max = lim.max_off_axis.tan();
        let [k1, k2] = [lens.dist[0], lens.dist[1]];
        // d(r (1 + k1 r^2 + k2 r^4))/dr: zero at r_max, positive below.
        let slope = |r: f64| 1.0 + 3.0 * k1 * r * r + 5.0 * k2 * r.powi(4);
        assert!(
            slope(r_max).abs() < 1e-12,
            "{lim:?}: slope {}",
            slope(r_max)
        );
        assert!((0..1000).all(|i| slope(r_max * f64::from(i) / 1000.0) > 0.0));
        let gm = r_max * (1.0 + k1 * r_max * r_max + k2 * r_max.powi(4));
        assert!((lim.max_m_radius - gm).abs() < 1e-12, "{lim:?} vs {gm}");
        off_axis_edge(&lens, &lim);
        // Pixels inside the image of the limit have a ray, those beyond none (the image
        // corners).
        let c = lens.principal_point();
        let px = pixel_round_trip(&lens, &lim, &|p| {
            let m = m_of(p, lens.fx, lens.fy, c);
            if m < gm * (1.0 - 1e-9) {
                Some(true)
            } else if m > gm * (1.0 + 1e-9) {
                Some(false)
            } else {
                None
            }
        });
        assert!(
            px.1 > 0 && px.2 > 0,
            "some pixels are beyond the limit: {px:?}"
        );
        let ray = ray_round_trip(&lens, &lim, lim.max_off_axis - 1e-3);
        report(
            "radtan",
            &format!("{:?} (limited)", lens.dist),
            &lim,
            px,
            ray,
        );
    }
}

#[test]
fn radtan_tangential_terms_bound_the_valid_region() {
    // Without radial terms the map is x + p (r^2 + 2 x^2) ...: its Jacobian vanishes at a
    // finite radius, which becomes the limit (below 90°).
    let lens = lens!(Radtan, (64, 64, 10.0, 10.0, 31.5, 31.5), {
        skew: 0.0,
        dist: vec![0.0, 0.0, 0.01, 0.02],
    });
    let lim = lens.check().expect("valid");
    assert!(lim.max_off_axis < 90f64.to_radians(), "{lim:?}");
    off_axis_edge(&lens, &lim);
    let ray = ray_round_trip(&lens, &lim, lim.max_off_axis - 1e-3);
    eprintln!(
        "radtan p1 0.01 p2 0.02 only: max_off_axis {:.4}°; rays: worst {ray:.3e} rad",
        lim.max_off_axis.to_degrees()
    );
}

#[test]
fn radtan_refuses_bad_parameters() {
    let base = radtan_lenses(&[0.1, 0.01, 0.0, 0.0, 0.0], 300.0, 0.0).remove(0);
    base.check().expect("the base lens is valid");
    refuses_intrinsics(&base, set_intrinsics!());
    for n in [0, 3, 6, 9, 13, 15] {
        refused(
            Radtan {
                dist: vec![0.0; n],
                ..base.clone()
            },
            "dist",
        );
    }
    let names = [
        "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "taux", "tauy",
    ];
    for (i, name) in names.into_iter().enumerate() {
        let mut dist = vec![0.0; 14];
        dist[i] = f64::INFINITY;
        refused(
            Radtan {
                dist,
                ..base.clone()
            },
            name,
        );
    }
    let mut dist = vec![0.0; 14];
    dist[13] = 2.0;
    refused(
        Radtan {
            dist,
            ..base.clone()
        },
        "tauy",
    );
    refused(
        Radtan {
            skew: f64::NAN,
            ..base.clone()
        },
        "skew",
    );
}

// ------------------------------------------------------------------------------- mei

fn mei_case(desc: &str, xi: f64, dist: [f64; 4], fx: f64, skew: f64, past_180: bool) {
    for lens in at_sizes(|width, height, cx, cy| {
        lens!(Mei, (width, height, fx, fx * 0.998, cx, cy), {
            skew,
            xi,
            dist,
        })
    }) {
        let lim = lens.check().expect("valid");
        if past_180 {
            assert!(lim.max_off_axis > 90f64.to_radians(), "{lim:?}");
        }
        let px = pixel_round_trip(&lens, &lim, &|_| Some(true));
        let ray = ray_round_trip(&lens, &lim, lim.max_off_axis - 1e-3);
        off_axis_edge(&lens, &lim);
        report(
            "mei",
            &format!("{desc} {}x{}", lens.width, lens.height),
            &lim,
            px,
            ray,
        );
    }
}

#[test]
fn mei_round_trips() {
    mei_case(
        "xi 1.35 (Kalibr's bound)",
        1.35,
        [-0.21, 0.05, 0.0008, -0.0004],
        480.0,
        0.4,
        true,
    );
    mei_case(
        "xi 0.85 k1 < 0",
        0.85,
        [-0.05, 0.004, 0.0003, 0.0002],
        120.0,
        0.0,
        true,
    );
    mei_case(
        "xi 0.6 k > 0",
        0.6,
        [0.02, 0.001, -0.0005, 0.0003],
        100.0,
        0.2,
        true,
    );
    mei_case(
        "xi 0 (pinhole + radtan)",
        0.0,
        [-0.1, 0.01, 0.0, 0.0],
        250.0,
        0.0,
        false,
    );
}

#[test]
fn mei_limits() {
    // No distortion: Kalibr's bound exactly, arccos(-xi) up to xi = 1, arccos(-1/xi) past it.
    for xi in [0.0, 0.5, 0.8, 1.0, 1.5, 3.0] {
        let lens = lens!(Mei, (64, 64, 10.0, 10.0, 31.5, 31.5), {
            skew: 0.0,
            xi,
            dist: [0.0; 4],
        });
        let lim = lens.check().expect("valid");
        let fovp = if xi <= 1.0 { xi } else { 1.0 / xi };
        assert!(
            (lim.max_off_axis - (-fovp).acos()).abs() < 1e-12,
            "xi {xi}: {lim:?}"
        );
        off_axis_edge(&lens, &lim);
        if xi > 1.0 {
            // The lift's bound r^2 <= 1 / (xi^2 - 1) in m.
            assert!(
                (lim.max_m_radius - 1.0 / (xi * xi - 1.0).sqrt()).abs() < 1e-12,
                "{lim:?}"
            );
            m_radius_edge(&lens, &lim, 10.0, 10.0);
        } else {
            assert_eq!(lim.max_m_radius, f64::INFINITY);
        }
    }
}

#[test]
fn mei_refuses_bad_parameters() {
    let base = lens!(Mei, (64, 48, 20.0, 20.0, 31.5, 23.5), {
        skew: 0.0,
        xi: 0.9,
        dist: [0.0; 4],
    });
    base.check().expect("the base lens is valid");
    refuses_intrinsics(&base, set_intrinsics!());
    refused(
        Mei {
            xi: -0.1,
            ..base.clone()
        },
        "xi",
    );
    refused(
        Mei {
            xi: f64::NAN,
            ..base.clone()
        },
        "xi",
    );
    refused(
        Mei {
            skew: f64::INFINITY,
            ..base.clone()
        },
        "skew",
    );
    for (i, name) in ["k1", "k2", "p1", "p2"].into_iter().enumerate() {
        let mut l = base.clone();
        l.dist[i] = f64::NAN;
        refused(l, name);
    }
}

// -------------------------------------------------------------- ucm, eucm, ds, fov

/// A closed-form sphere model: every pixel (None exactly past max_m_radius), rays up to the
/// limit, both edges.
fn sphere_case<L: Lens>(desc: &str, lenses: Vec<L>, fxy: (f64, f64), past_180: bool) {
    for lens in lenses {
        let lim = lens.check().expect("valid");
        if past_180 {
            assert!(lim.max_off_axis > 90f64.to_radians(), "{desc}: {lim:?}");
        }
        let c = lens.principal_point();
        let px = pixel_round_trip(&lens, &lim, &by_m_radius(lim.max_m_radius, fxy.0, fxy.1, c));
        let to = lim.max_off_axis - 1e-3;
        let ray = ray_round_trip(&lens, &lim, to);
        off_axis_edge(&lens, &lim);
        m_radius_edge(&lens, &lim, fxy.0, fxy.1);
        let (w, h) = lens.size();
        report(L::NAME, &format!("{desc} {w}x{h}"), &lim, px, ray);
    }
}

#[test]
fn ucm_round_trips() {
    for (alpha, f) in [
        (0.6, 120.0),
        (0.5, 90.0),
        (0.4, 150.0),
        (0.0, 300.0),
        (1.0, 200.0),
    ] {
        let lenses = at_sizes(|width, height, cx, cy| {
            lens!(Ucm, (width, height, f, f + 0.5, cx, cy), {
                alpha,
            })
        });
        sphere_case(
            &format!("alpha {alpha}"),
            lenses,
            (f, f + 0.5),
            alpha > 0.0 && alpha < 1.0,
        );
    }
    // The correct bound: r^2 (2 alpha - 1) < 1, i.e. (1 - alpha)^2 / (2 alpha - 1) on
    // basalt's scaled m, not its code's 1 / (2 alpha - 1).
    let lim = lens!(Ucm, (8, 8, 1.0, 1.0, 0.0, 0.0), {
        alpha: 0.7,
    })
    .check()
    .expect("valid");
    assert!((lim.max_m_radius - 1.0 / 0.4f64.sqrt()).abs() < 1e-15);
    assert!((lim.max_off_axis - (-3.0f64 / 7.0).acos()).abs() < 1e-15);
}

#[test]
fn eucm_round_trips() {
    for (alpha, beta, f) in [
        (0.59, 1.127, 110.0),
        (0.35, 0.8, 140.0),
        (0.7, 2.0, 100.0),
        (0.5, 1.0, 90.0),
    ] {
        let lenses = at_sizes(|width, height, cx, cy| {
            lens!(Eucm, (width, height, f, f - 0.3, cx, cy), {
                alpha,
                beta,
            })
        });
        sphere_case(
            &format!("alpha {alpha} beta {beta}"),
            lenses,
            (f, f - 0.3),
            true,
        );
    }
    // basalt's test values give 271°.
    let lim = lens!(Eucm, (8, 8, 1.0, 1.0, 0.0, 0.0), {
        alpha: 0.59,
        beta: 1.127,
    })
    .check()
    .expect("valid");
    assert!(
        (2.0 * lim.max_off_axis.to_degrees() - 271.4).abs() < 0.1,
        "{lim:?}"
    );
}

#[test]
fn ds_round_trips() {
    for (xi, alpha, f) in [
        (-0.241, 0.567, 110.0),
        (0.35, 0.45, 130.0),
        (0.9, 0.7, 160.0),
        (-0.8, 0.3, 200.0),
    ] {
        let lenses = at_sizes(|width, height, cx, cy| {
            lens!(DoubleSphere, (width, height, f, f + 0.2, cx, cy), {
                xi,
                alpha,
            })
        });
        sphere_case(
            &format!("xi {xi} alpha {alpha}"),
            lenses,
            (f, f + 0.2),
            xi > -0.5,
        );
    }
    // basalt's euroc_ds_calib cam0: 261.68° (basalt's own bound says 258°, see src/camera/ds.rs).
    let lim = lens!(DoubleSphere, (8, 8, 1.0, 1.0, 0.0, 0.0), {
        xi: -0.241,
        alpha: 0.567,
    })
    .check()
    .expect("valid");
    assert!(
        (2.0 * lim.max_off_axis.to_degrees() - 261.68).abs() < 0.01,
        "{lim:?}"
    );
}

#[test]
fn fov_round_trips() {
    for (w, f) in [(0.93, 120.0), (2.2, 200.0), (0.3, 60.0)] {
        let lenses = at_sizes(|width, height, cx, cy| {
            lens!(Fov, (width, height, f, f * 1.01, cx, cy), {
                w,
            })
        });
        for lens in lenses {
            let lim = lens.check().expect("valid");
            let c = lens.principal_point();
            let px = pixel_round_trip(&lens, &lim, &by_m_radius(lim.max_m_radius, f, f * 1.01, c));
            let ray = ray_round_trip(&lens, &lim, 179f64.to_radians());
            off_axis_edge(&lens, &lim);
            assert!(lens.project(&lim, -DVec3::Z).is_none(), "the backward axis");
            report(
                "fov",
                &format!("w {w} {}x{}", lens.width, lens.height),
                &lim,
                px,
                ray,
            );
        }
    }
}

#[test]
fn sphere_models_refuse_bad_parameters() {
    let ucm = lens!(Ucm, (64, 48, 20.0, 20.0, 31.5, 23.5), {
        alpha: 0.5,
    });
    ucm.check().expect("valid");
    refuses_intrinsics(&ucm, set_intrinsics!());
    for a in [-0.01, 1.01, f64::NAN] {
        refused(
            Ucm {
                alpha: a,
                ..ucm.clone()
            },
            "alpha",
        );
    }
    let eucm = lens!(Eucm, (64, 48, 20.0, 20.0, 31.5, 23.5), {
        alpha: 0.5,
        beta: 1.0,
    });
    eucm.check().expect("valid");
    refuses_intrinsics(&eucm, set_intrinsics!());
    for a in [-0.01, 1.01, f64::INFINITY] {
        refused(
            Eucm {
                alpha: a,
                ..eucm.clone()
            },
            "alpha",
        );
    }
    for b in [0.0, -1.0, f64::NAN] {
        refused(
            Eucm {
                beta: b,
                ..eucm.clone()
            },
            "beta",
        );
    }
    let ds = lens!(DoubleSphere, (64, 48, 20.0, 20.0, 31.5, 23.5), {
        xi: 0.0,
        alpha: 0.5,
    });
    ds.check().expect("valid");
    refuses_intrinsics(&ds, set_intrinsics!());
    for x in [-1.0, -1.5, 1.01, f64::NAN] {
        refused(
            DoubleSphere {
                xi: x,
                ..ds.clone()
            },
            "xi",
        );
    }
    for a in [-0.01, 1.01, f64::NAN] {
        refused(
            DoubleSphere {
                alpha: a,
                ..ds.clone()
            },
            "alpha",
        );
    }
    let fov = lens!(Fov, (64, 48, 20.0, 20.0, 31.5, 23.5), {
        w: 1.0,
    });
    fov.check().expect("valid");
    refuses_intrinsics(&fov, set_intrinsics!());
    for w in [0.0, -0.5, std::f64::consts::PI, 4.0, f64::NAN] {
        refused(Fov { w, ..fov.clone() }, "w");
    }
}

// ------------------------------------------------------------------- scaled, params

/// `scaled(s)` maps pixel centres by x' = s (x + 0.5) - 0.5: the same rays.
fn scaled_same_rays<L: Lens>(lens: &L) {
    let lim = lens.check().expect("valid");
    let (w, h) = lens.size();
    let s = 0.5;
    let small = lens.scaled(s, w / 2, h / 2);
    assert_eq!(small.size(), (w / 2, h / 2));
    let slim = small.check().expect("valid");
    for (u, v) in [
        (0.0, 0.0),
        (100.0, 50.0),
        (f64::from(w) - 1.0, f64::from(h) - 1.0),
        (300.0, 200.0),
    ] {
        let px = DVec2::new(u, v);
        let (Some(a), Some(b)) = (
            lens.unproject(&lim, px),
            small.unproject(&slim, px * s + DVec2::splat(s * 0.5 - 0.5)),
        ) else {
            panic!("{}: {px} has no ray", L::NAME);
        };
        assert!(angle(a, b) < 1e-12, "{}: {px}: {a} vs {b}", L::NAME);
    }
}

#[test]
fn scaled_keeps_the_rays() {
    scaled_same_rays(&lens!(Kb4, (640, 480, 200.0, 201.0, 320.1, 239.2), {
        k: [0.01, -0.002, 0.0, 0.0],
    }));
    scaled_same_rays(&radtan_lenses(&[-0.28, 0.07, 0.0012, -0.0007, -0.008], 460.0, 0.8).remove(0));
    scaled_same_rays(&lens!(Mei, (640, 480, 200.0, 200.0, 320.0, 240.0), {
        skew: 0.3,
        xi: 0.9,
        dist: [-0.05, 0.004, 0.0003, 0.0002],
    }));
    scaled_same_rays(&lens!(Ucm, (640, 480, 200.0, 200.0, 320.0, 240.0), {
        alpha: 0.6,
    }));
    scaled_same_rays(&lens!(Eucm, (640, 480, 200.0, 200.0, 320.0, 240.0), {
        alpha: 0.6,
        beta: 1.1,
    }));
    scaled_same_rays(
        &lens!(DoubleSphere, (640, 480, 200.0, 200.0, 320.0, 240.0), {
            xi: -0.2,
            alpha: 0.57,
        }),
    );
    scaled_same_rays(&lens!(Fov, (640, 480, 200.0, 200.0, 320.0, 240.0), {
        w: 0.9,
    }));
}

fn names<L: Lens>(lens: &L) -> Vec<&'static str> {
    lens.params().into_iter().map(|(n, _)| n).collect()
}

#[test]
fn params_are_named_as_basalt_and_kalibr_name_them() {
    let head = ["fx", "fy", "cx", "cy"];
    let with = |rest: &[&'static str]| head.iter().chain(rest).copied().collect::<Vec<_>>();
    let kb4 = lens!(Kb4, (8, 8, 1.0, 2.0, 3.0, 4.0), {
        k: [5.0, 6.0, 7.0, 8.0],
    });
    assert_eq!(names(&kb4), with(&["k1", "k2", "k3", "k4"]));
    let values: Vec<f64> = kb4.params().into_iter().map(|(_, v)| v).collect();
    assert_eq!(values, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]);
    let rt = |n: usize, skew: f64| {
        lens!(Radtan, (8, 8, 1.0, 1.0, 0.0, 0.0), {
            skew,
            dist: vec![0.5; n],
        })
    };
    assert_eq!(names(&rt(4, 0.0)), with(&["k1", "k2", "p1", "p2"]));
    assert_eq!(names(&rt(5, 0.0)), with(&["k1", "k2", "p1", "p2", "k3"]));
    assert_eq!(
        names(&rt(8, 0.0)),
        with(&["k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"])
    );
    assert_eq!(
        names(&rt(14, 0.25)),
        with(&[
            "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4", "taux", "tauy",
            "skew"
        ])
    );
    let mei = lens!(Mei, (8, 8, 1.0, 1.0, 0.0, 0.0), {
        skew: 0.0,
        xi: 1.0,
        dist: [0.0; 4],
    });
    assert_eq!(names(&mei), with(&["xi", "k1", "k2", "p1", "p2"]));
    assert_eq!(
        names(&Mei { skew: 1.0, ..mei }),
        with(&["xi", "k1", "k2", "p1", "p2", "skew"])
    );
    assert_eq!(
        names(&lens!(Ucm, (8, 8, 1.0, 1.0, 0.0, 0.0), {
            alpha: 0.5
        })),
        with(&["alpha"])
    );
    assert_eq!(
        names(&lens!(Eucm, (8, 8, 1.0, 1.0, 0.0, 0.0), {
            alpha: 0.5,
            beta: 1.0
        })),
        with(&["alpha", "beta"])
    );
    assert_eq!(
        names(&lens!(DoubleSphere, (8, 8, 1.0, 1.0, 0.0, 0.0), {
            xi: 0.0,
            alpha: 0.5
        })),
        with(&["xi", "alpha"])
    );
    assert_eq!(
        names(&lens!(Fov, (8, 8, 1.0, 1.0, 0.0, 0.0), {
            w: 1.0
        })),
        with(&["w"])
    );
}

// --------------------------------------------------------------------- via Camera

#[test]
fn camera_takes_every_model() {
    let cams = [
        LensParams::Kb4(lens!(Kb4, (320, 240, 60.0, 60.0, 160.0, 120.0), {
            k: [0.02, -0.003, 0.0004, -0.00002],
        })),
        LensParams::Radtan(
            radtan_lenses(&[-0.28, 0.07, 0.0012, -0.0007, -0.008], 460.0, 0.8).remove(0),
        ),
        LensParams::Mei(lens!(Mei, (320, 240, 60.0, 60.0, 160.0, 120.0), {
            skew: 0.0,
            xi: 0.9,
            dist: [-0.05, 0.004, 0.0003, 0.0002],
        })),
        LensParams::Ucm(lens!(Ucm, (320, 240, 60.0, 60.0, 160.0, 120.0), {
            alpha: 0.6,
        })),
        LensParams::Eucm(lens!(Eucm, (320, 240, 60.0, 60.0, 160.0, 120.0), {
            alpha: 0.6,
            beta: 1.1,
        })),
        LensParams::Ds(lens!(DoubleSphere, (320, 240, 60.0, 60.0, 160.0, 120.0), {
            xi: -0.2,
            alpha: 0.57,
        })),
        LensParams::Fov(lens!(Fov, (320, 240, 60.0, 60.0, 160.0, 120.0), {
            w: 0.9,
        })),
    ];
    for p in cams {
        let cam = Camera::new(p.clone()).unwrap_or_else(|e| panic!("{p:?}: {e}"));
        let rt = cam.round_trip_error(1, Projection::Exact);
        assert!(rt.max_px <= PX_TOL, "{:?}: {rt:?}", cam.kind());
        // Pixels without a ray are those past the model's radius bound (the image corners of
        // the wide lenses); every other pixel came back.
        eprintln!("Camera {:?}: {rt:?}", cam.kind());
        assert!(
            rt.count - rt.failures > rt.count / 2,
            "{:?}: {rt:?}",
            cam.kind()
        );
        let fov = cam.field_of_view();
        assert!(
            fov.max_off_axis_deg > 0.0 && fov.max_off_axis_deg <= 180.0,
            "{fov:?}"
        );
    }
}
