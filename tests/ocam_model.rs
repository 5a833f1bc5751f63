//! The OCamCalib model against the toolbox (bit for bit), and the exact inverse, field of view
//! and invpol refit on the bundled real calibration and on a synthetic lens wider than 200°.

mod common;

use common::wide_lens;
use glam::DVec3;
use omniwarp::camera::{InvpolFitOptions, OcamCoeffs, OcamModel};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The exact inverse must return every pixel within this (the bound; measured ~2e-12).
const EXACT_ROUND_TRIP_TOL_PX: f64 = 1e-9;

fn sample() -> OcamModel {
    omniwarp::assets::sample_model()
}

fn bits(hex: &str) -> Result<f64, std::num::ParseIntError> {
    u64::from_str_radix(hex, 16).map(f64::from_bits)
}

#[test]
fn cam2world_and_world2cam_are_bit_for_bit_the_toolbox() -> TestResult {
    let m = sample();
    let golden = include_str!("fixtures/toolbox_golden.txt");
    let mut checked = 0;
    for (i, line) in golden
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.starts_with('#'))
    {
        let mut it = line.split_whitespace();
        let kind = it.next().ok_or("empty line")?;
        let v = it.map(bits).collect::<Result<Vec<f64>, _>>()?;
        let (got, want): (Vec<f64>, &[f64]) = match kind {
            "c2w" => (m.cam2world(v[0], v[1]).to_array().to_vec(), &v[2..5]),
            "w2c" => (
                m.world2cam(DVec3::new(v[0], v[1], v[2]))
                    .to_array()
                    .to_vec(),
                &v[3..5],
            ),
            other => return Err(format!("unknown kind {other}").into()),
        };
        for (g, w) in got.iter().zip(want) {
            assert_eq!(
                g.to_bits(),
                w.to_bits(),
                "golden line {}: {kind} of {:?} gave {got:?}, the toolbox gives {want:?}",
                i + 1,
                &v[..v.len() - want.len()]
            );
        }
        checked += 1;
    }
    assert!(checked > 2000, "only {checked} golden values");
    Ok(())
}

#[test]
fn world2cam_on_the_axis_is_the_centre_whatever_z() {
    let m = sample();
    for z in [-1.0, -1e-300, 0.0, 3.0, f64::MAX] {
        let p = m.world2cam(DVec3::new(0.0, 0.0, z));
        assert_eq!((p.x, p.y), (m.xc, m.yc), "z = {z}");
    }
    // The exact inverse: the forward axis is the centre, the backward axis and zero are unseen.
    let p = m.world2cam_exact(DVec3::new(0.0, 0.0, -2.0)).expect("axis");
    assert_eq!((p.x, p.y), (m.xc, m.yc));
    assert!(m.world2cam_exact(DVec3::new(0.0, 0.0, 1.0)).is_none());
    assert!(m.world2cam_exact(DVec3::ZERO).is_none());
    assert!(m.world2cam_exact(DVec3::new(f64::NAN, 0.0, -1.0)).is_none());
}

fn check_exact_round_trip(name: &str, m: &OcamModel) -> TestResult {
    let inv = m.exact_inverse();
    let rt = m.round_trip_error(1, |r| inv.world2cam(r));
    println!(
        "{name}: exact round trip over all {} pixels: worst {:.3e} px at (row {}, col {}), RMS {:.3e} px",
        rt.count, rt.max_px, rt.worst.0, rt.worst.1, rt.rms_px
    );
    assert_eq!(
        rt.failures, 0,
        "{name}: {} pixels did not map back",
        rt.failures
    );
    assert_eq!(rt.count, u64::from(m.width) * u64::from(m.height));
    assert!(
        rt.max_px < EXACT_ROUND_TRIP_TOL_PX,
        "{name}: worst pixel (row {}, col {}) off by {:e} px, expected < {EXACT_ROUND_TRIP_TOL_PX:e}",
        rt.worst.0,
        rt.worst.1,
        rt.max_px
    );
    Ok(())
}

#[test]
fn exact_inverse_round_trips_every_pixel_of_the_real_calibration() -> TestResult {
    let m = sample();
    check_exact_round_trip("matsuren_0 (185°)", &m)?;
    // Compare with the toolbox's invpol over the same pixels (its least-squares fit error).
    let inv = m.invpol_error();
    println!(
        "matsuren_0: invpol round trip worst {:.3e} px at (row {}, col {}), RMS {:.3e} px",
        inv.max_px, inv.worst.0, inv.worst.1, inv.rms_px
    );
    assert!(
        inv.rms_px > 1e-4 && inv.max_px < 0.1,
        "invpol error {inv:?}"
    );
    Ok(())
}

#[test]
fn exact_inverse_round_trips_a_lens_wider_than_200_degrees() -> TestResult {
    let m = wide_lens();
    let fov = m.field_of_view();
    assert!(fov.horizontal_deg > 200.0, "{fov:?}");
    // Rays behind the image plane (z > 0) are part of the image.
    assert!(m.cam2world(m.xc, 5.0).z > 0.0);
    check_exact_round_trip("synthetic 224°", &m)
}

#[test]
fn rays_the_lens_cannot_see_are_none() {
    for m in [sample(), wide_lens()] {
        let fov = m.field_of_view();
        let beyond = (fov.max_off_axis_deg + 5.0).min(179.0).to_radians();
        for az in [0.0f64, 1.0, 2.5, 4.0] {
            let ray = DVec3::new(
                beyond.sin() * az.cos(),
                beyond.sin() * az.sin(),
                -beyond.cos(),
            );
            assert!(
                m.world2cam_exact(ray).is_none(),
                "a ray {:.1}° off axis (lens max {:.1}°) gave a pixel",
                beyond.to_degrees(),
                fov.max_off_axis_deg
            );
            let inside = (fov.max_off_axis_deg - 5.0).to_radians();
            let ray = DVec3::new(
                inside.sin() * az.cos(),
                inside.sin() * az.sin(),
                -inside.cos(),
            );
            let px = m.world2cam_exact(ray).expect("visible ray");
            let back = m.cam2world(px.x, px.y);
            let err = (back - ray.normalize()).length();
            assert!(err < 1e-12, "{ray} -> {px} -> {back}: off by {err:e}");
        }
    }
}

#[test]
fn exact_inverse_accepts_any_scale() -> TestResult {
    let m = sample();
    let ray = m.cam2world(300.0, 1200.0);
    let a = m.world2cam_exact(ray).ok_or("visible")?;
    for s in [1e-6, 3.0, 1e8] {
        let b = m.world2cam_exact(ray * s).ok_or("visible")?;
        assert!(a.distance(b) < 1e-9, "scale {s}: {a} vs {b}");
    }
    Ok(())
}

#[test]
fn field_of_view_of_the_real_calibration() {
    let fov = sample().field_of_view();
    // The sample is sold as a 185° lens whose image circle touches the frame's sides.
    assert!((185.0..188.0).contains(&fov.horizontal_deg), "{fov:?}");
    assert!((185.0..188.0).contains(&fov.vertical_deg), "{fov:?}");
    assert!(fov.diagonal_deg > fov.horizontal_deg, "{fov:?}");
    assert!(
        fov.max_off_axis_deg * 2.0 >= fov.diagonal_deg - 1e-9,
        "{fov:?}"
    );
}

#[test]
fn refit_invpol_meets_the_requested_error_over_the_whole_image() -> TestResult {
    let m = sample();
    let original = m.invpol_error();
    for target in [1e-2, 1e-3] {
        let fit = m.fit_inverse_polynomial(&InvpolFitOptions {
            max_error_px: target,
            ..Default::default()
        })?;
        println!(
            "refit for {target:e} px: degree {}, max {:.3e} px, RMS {:.3e} px (file's invpol: max {:.3e}, RMS {:.3e})",
            fit.degree, fit.max_error_px, fit.rms_error_px, original.max_px, original.rms_px
        );
        assert!(fit.target_met, "{fit:?}");
        assert!(fit.max_error_px <= target, "{fit:?}");
        assert_eq!(fit.invpol.len(), fit.degree + 1);
        // The reported figures are those of the returned polynomial.
        let check = OcamModel::new(OcamCoeffs {
            invpol: fit.invpol.clone(),
            ..m.coeffs().clone()
        })?
        .invpol_error();
        assert_eq!(check.max_px, fit.max_error_px);
    }
    // A bound no degree can reach is reported, not hidden.
    let fit = m.fit_inverse_polynomial(&InvpolFitOptions {
        max_error_px: 1e-14,
        max_degree: 4,
    })?;
    assert!(!fit.target_met && fit.max_error_px > 1e-14);
    assert!(m
        .fit_inverse_polynomial(&InvpolFitOptions {
            max_error_px: -1.0,
            ..Default::default()
        })
        .is_err());
    Ok(())
}

#[test]
fn validation_names_the_broken_invariant() {
    // An invalid model cannot be built: `OcamModel::new` names what is broken.
    let mut m = sample().into_coeffs();
    m.c = 0.5;
    m.d = 1.0;
    m.e = 0.5;
    let err = OcamModel::new(m).unwrap_err().to_string();
    assert!(err.contains("singular"), "{err}");
    let mut m = sample().into_coeffs();
    m.ss[0] = 10.0;
    assert!(m.validate().unwrap_err().to_string().contains("negative"));
    assert!(OcamModel::new(m)
        .unwrap_err()
        .to_string()
        .contains("negative"));
    let mut m = sample().into_coeffs();
    m.width = 0;
    assert!(OcamModel::new(m).unwrap_err().to_string().contains("width"));
    // The valid coefficients round-trip through the wrapper unchanged.
    let m = sample();
    assert_eq!(OcamModel::new(m.coeffs().clone()).expect("valid"), m);
}

#[test]
fn a_scaled_model_sees_the_same_rays() -> TestResult {
    let m = sample();
    let half = m.scaled(0.5, 800, 800)?;
    for (r, c) in [(10.0, 20.0), (400.0, 1200.0), (m.xc, m.yc), (1599.0, 3.0)] {
        let a = m.cam2world(r, c);
        let b = half.cam2world(0.5 * (r + 0.5) - 0.5, 0.5 * (c + 0.5) - 0.5);
        assert!((a - b).length() < 1e-12, "({r}, {c}): {a} vs {b}");
        let p = half.world2cam(a);
        let q = m.world2cam(a);
        assert!(
            (p * 2.0 + glam::DVec2::splat(0.5) - q).length() < 1e-9,
            "{p} vs {q}"
        );
    }
    assert!(m.scaled(0.0, 1, 1).is_err());
    Ok(())
}
