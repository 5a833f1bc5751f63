//! The f32 mapping (native CPU engine and GPU kernels) against the f64 twin over every pixel
//! with a source, on hard lenses made with the library's own invpol refit: the bundled 185°
//! calibration and a synthetic 224° lens refitted at degrees 8 to 19, a 1920x1208 lens whose
//! invpol has large alternating coefficients (the real case that was 5.3e-3 px off), a strong
//! affine term, and odd sizes; sf = 4 and sf = 2 perspective views (the worst pixels sit on the
//! rays near the optical axis), a rotated pinhole, and both projections. The README's bound:
//! 1e-3 px. `cargo test --release --test fidelity -- --nocapture` prints the worst of each.

mod common;

use glam::DVec2;
use omniwarp::camera::InvpolFitOptions;
use omniwarp::image::NO_SOURCE;
use omniwarp::Camera;
use omniwarp::{OcamCoeffs, OcamModel, Pinhole, Projection, View, SO3};

/// The README's bound for f32 vs f64 LUTs over every pixel with a source inside the image.
const LUT_TOL_PX: f64 = 1e-3;

/// Pixels within this angle (rad) of the lens's field-of-view edge may be judged visible by
/// one side only (f32 vs f64 of the same boundary; exact projection).
const FOV_EDGE_TOL_RAD: f64 = 1e-5;

/// `model` with invpol refitted at `degree` (the library's least squares over the image).
fn refit(model: &OcamModel, degree: usize) -> OcamModel {
    let fit = model
        .fit_inverse_polynomial(&InvpolFitOptions {
            max_error_px: 1e-12,
            max_degree: degree,
        })
        .expect("refit");
    OcamModel::new(OcamCoeffs {
        invpol: fit.invpol,
        ..model.coeffs().clone()
    })
    .expect("refitted model")
}

/// 1920x1208 lenses whose invpol was fitted the toolbox's way (`findinvpoly`: polyfit of
/// degree 12 in theta over theta = -pi/2 : 0.01 : 1.2 where the exact inverse has a root
/// inside the image radius, emulated in NumPy, printed with 6 decimals): 13 coefficients up to
/// ~1e3-1e4, signs alternating, fitted over a narrow theta range. These are the real-lens
/// cases Horner in theta cannot sum in f32 near the optical axis.
fn toolbox_fitted_lenses() -> Vec<(&'static str, OcamModel)> {
    let lens = |ss: Vec<f64>, invpol: Vec<f64>| {
        OcamModel::new(OcamCoeffs {
            ss,
            invpol,
            xc: 601.3,
            yc: 963.8,
            c: 1.0002,
            d: 0.0003,
            e: -0.0004,
            height: 1208,
            width: 1920,
        })
        .expect("toolbox-fitted lens")
    };
    vec![
        (
            "1920x1208 160° toolbox fit",
            lens(
                vec![-700.0, 0.0, 5e-4, -2e-7, 1e-10],
                vec![
                    1307.530164,
                    1112.409817,
                    170.967148,
                    -72.149825,
                    140.756619,
                    350.956798,
                    103.325121,
                    -337.430062,
                    -501.988972,
                    -347.343133,
                    -137.705019,
                    -30.307167,
                    -2.895113,
                ],
            ),
        ),
        (
            "1920x1208 125° toolbox fit",
            lens(
                vec![-900.0, 0.0, 3e-4, -5e-8],
                vec![
                    2157.537771,
                    3459.683044,
                    5028.910008,
                    8277.482300,
                    11910.865667,
                    14080.749509,
                    13113.967987,
                    9379.809602,
                    5020.873042,
                    1940.493777,
                    510.596007,
                    81.769889,
                    6.008919,
                ],
            ),
        ),
    ]
}

/// The bundled lens with a strong affine term and an odd size.
fn affine_lens() -> OcamModel {
    let m = OcamModel::new(OcamCoeffs {
        c: 1.06,
        d: 0.05,
        e: -0.04,
        height: 1201,
        width: 1599,
        ..omniwarp::assets::sample_model().into_coeffs()
    })
    .expect("affine lens");
    refit(&m, 14)
}

/// Worst |f32 - f64| over the pixels whose f64 source lies inside the image.
struct Worst {
    err: f64,
    at: (u32, u32),
    compared: u64,
}

fn worst(model: &OcamModel, view: &View, f32_map: &[[f32; 2]], f64_map: &[Option<DVec2>]) -> Worst {
    let max_off_axis = model.field_of_view().max_off_axis_deg.to_radians();
    let inside = |p: DVec2| {
        p.x >= -1.0 && p.y >= -1.0 && p.x <= model.width as f64 && p.y <= model.height as f64
    };
    let mut w = Worst {
        err: 0.0,
        at: (0, 0),
        compared: 0,
    };
    for y in 0..view.height {
        for x in 0..view.width {
            let i = (y * view.width + x) as usize;
            let g = f32_map[i];
            match f64_map[i] {
                Some(c) if g[0] != NO_SOURCE => {
                    if !inside(c) {
                        continue;
                    }
                    w.compared += 1;
                    let err = DVec2::new(g[0] as f64, g[1] as f64).distance(c);
                    if err > w.err || err.is_nan() {
                        w.err = if err.is_nan() { f64::INFINITY } else { err };
                        w.at = (x, y);
                    }
                }
                None if g[0] == NO_SOURCE => {}
                c => {
                    let ray = view
                        .ray(y as f64, x as f64)
                        .expect("a ray view")
                        .normalize();
                    let off = ray.x.hypot(ray.y).atan2(-ray.z);
                    assert!(
                        (off - max_off_axis).abs() < FOV_EDGE_TOL_RAD,
                        "pixel (x {x}, y {y}) visible on one side only: f32 {g:?}, f64 {c:?}"
                    );
                }
            }
        }
    }
    w
}

/// Compares the native engine and (where there is an adapter) the GPU with the f64 twin;
/// returns the worst error of the two.
fn check(name: &str, model: &OcamModel, view: &View, projection: Projection) -> f64 {
    let camera = Camera::from(model.clone());
    let twin = omniwarp::reference::lut_f64(&camera, view, projection).expect("twin");
    let mut engines = vec![(
        "native",
        omniwarp::Engine::Native
            .lut(&camera, view, projection)
            .expect("native"),
    )];
    if let Some(ctx) = common::gpu_engine() {
        engines.push(("gpu", ctx.lut(&camera, view, projection).expect("gpu")));
    }
    let mut all = 0.0f64;
    for (engine, lut) in &engines {
        let w = worst(model, view, &lut.map, &twin);
        println!(
            "{name:34} {projection:?} {engine:6} {}x{}: worst {:.3e} px at (x {}, y {}), {} pixels",
            view.width, view.height, w.err, w.at.0, w.at.1, w.compared
        );
        assert!(
            w.compared > 10_000,
            "{name}: only {} pixels compared",
            w.compared
        );
        assert!(
            w.err <= LUT_TOL_PX,
            "{name} {projection:?} {engine}: {:e} px at (x {}, y {}) > {LUT_TOL_PX:e}",
            w.err,
            w.at.0,
            w.at.1
        );
        all = all.max(w.err);
    }
    all
}

/// The sf = 4 and sf = 2 views at the calibration's size, invpol; `exact` adds the exact
/// projection of the sf = 2 view.
fn sf_views(name: &str, m: &OcamModel, exact: bool) -> f64 {
    let mut w = 0.0f64;
    for sf in [4.0, 2.0] {
        let view = View::perspective_sf(sf, m.width, m.height).expect("view");
        w = w.max(check(
            &format!("{name} sf={sf}"),
            m,
            &view,
            Projection::Invpol,
        ));
        if exact && sf == 2.0 {
            w = w.max(check(
                &format!("{name} sf={sf}"),
                m,
                &view,
                Projection::Exact,
            ));
        }
    }
    w
}

#[test]
fn the_bundled_lens_refitted_at_degrees_8_to_19() {
    let base = omniwarp::assets::sample_model();
    let mut w = sf_views("matsuren (as shipped)", &base, true);
    for degree in 8..=19 {
        let m = refit(&base, degree);
        w = w.max(sf_views(
            &format!("matsuren degree {}", m.invpol.len() - 1),
            &m,
            degree % 4 == 3,
        ));
    }
    println!("bundled lens: worst {w:.3e} px");
}

#[test]
fn a_224_degree_lens_refitted_at_degrees_8_to_19() {
    let base = common::wide_lens();
    let mut w = 0.0f64;
    for degree in 8..=19 {
        let m = refit(&base, degree);
        w = w.max(sf_views(
            &format!("wide 224° degree {}", m.invpol.len() - 1),
            &m,
            degree % 4 == 3,
        ));
    }
    // Looking 95° off the fisheye's axis: beyond the image plane.
    let m = refit(&base, 19);
    let k = Pinhole::from_hfov(640, 480, 90f64.to_radians()).expect("pinhole");
    let view = View::pinhole(k, 640, 480)
        .expect("view")
        .rotated(SO3::from_euler_zyx(0.0, 95f64.to_radians(), 0.0));
    w = w.max(check(
        "wide 224° degree 19 sideways",
        &m,
        &view,
        Projection::Invpol,
    ));
    w = w.max(check(
        "wide 224° degree 19 sideways",
        &m,
        &view,
        Projection::Exact,
    ));
    println!("224° lens: worst {w:.3e} px");
}

#[test]
fn toolbox_fitted_long_invpols_and_a_strong_affine_term() {
    let mut w = 0.0f64;
    for (name, m) in toolbox_fitted_lenses() {
        w = w.max(sf_views(name, &m, true));
    }
    let a = affine_lens();
    w = w.max(sf_views("affine c 1.06 d 0.05 e -0.04", &a, true));
    let k = Pinhole::from_hfov(1001, 751, 120f64.to_radians()).expect("pinhole");
    let view = View::pinhole(k, 1001, 751)
        .expect("view")
        .rotated(SO3::from_euler_zyx(0.4, -0.5, 0.1));
    w = w.max(check(
        "affine rotated pinhole",
        &a,
        &view,
        Projection::Invpol,
    ));
    w = w.max(check(
        "affine rotated pinhole",
        &a,
        &view,
        Projection::Exact,
    ));
    println!("toolbox fits and affine: worst {w:.3e} px");
}

/// What the old evaluation (Horner in theta / (pi/2), f32) gives on the hard lens, beside the
/// Chebyshev sum, both emulated here on the CPU: shows that the hard case is hard, so the
/// tests above can fail.
#[test]
fn the_hard_cases_defeat_plain_horner_in_f32() {
    let half_pi = std::f64::consts::FRAC_PI_2;
    for (name, m) in toolbox_fitted_lenses() {
        let cheb = m.invpol_chebyshev();
        let horner: Vec<f32> = m
            .invpol
            .iter()
            .enumerate()
            .rev()
            .map(|(k, &c)| (c * half_pi.powi(k as i32)) as f32)
            .collect();
        let cheb32: Vec<f32> = cheb.coeffs.iter().map(|&c| c as f32).collect();
        let (mut worst_horner, mut worst_cheb) = (0.0f64, 0.0f64);
        for k in 0..=20_000 {
            let phi = 0.5 * k as f64 / 20_000.0; // near the axis, where the sum cancels
            let want = omniwarp::camera::ocam::poly_toolbox(&m.invpol, phi - half_pi);
            let t = ((phi - half_pi) as f32) / (half_pi as f32);
            let h = horner.iter().fold(0f32, |r, &c| r * t + c);
            let x = phi as f32 * cheb.scale as f32 - 1.0;
            let (mut b1, mut b2) = (0f32, 0f32);
            for &c in cheb32[1..].iter().rev() {
                let b = (x + x) * b1 - b2 + c;
                b2 = b1;
                b1 = b;
            }
            let c = x * b1 - b2 + cheb32[0];
            worst_horner = worst_horner.max((h as f64 - want).abs());
            worst_cheb = worst_cheb.max((c as f64 - want).abs());
        }
        println!(
            "{name}: radius error near the axis: Horner {worst_horner:.3e} px, Chebyshev {worst_cheb:.3e} px"
        );
        assert!(worst_cheb < 2e-4, "{name}: Chebyshev {worst_cheb:e}");
        assert!(
            worst_horner > 1e-3,
            "{name}: not a hard case: Horner {worst_horner:e}"
        );
    }
}
