//! Sim(3): the closed form of W against quadrature, and group axioms.

mod common;

use std::f64::consts::PI;

use glam::{DMat3, DMat4, DVec3};
use omniwarp::lie::{LieError, Sim3, SimTwist, Twist, SE3, SO3};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use common::lie::{
    check, mat_vec, max_abs, max_abs4, rotation, rotation_vector, unit_axis, vec3, TestResult,
};

/// Simpson steps for the reference integral W = ∫₀¹ e^{στ} exp(τ w^) dτ.
const SIMPSON_STEPS: usize = 2000;
/// Simpson's error bound h⁴ max|f⁗|/180 with h = 1/2000, |σ| ≤ 3, |w| ≤ π is
/// ≈ 6e-14 · (3 + π)⁴ e³ / 180 ≈ 1e-11, relative to ‖W‖ ≥ 0.3.
const QUADRATURE_TOL: f64 = 1e-10;
/// W at σ = 0 against the SO(3) left Jacobian: both are a few roundings of O(1) entries.
const V_MATRIX_TOL: f64 = 1e-14;
/// Branch continuity of the W coefficients: both branches are accurate to ≈ 1e-15
/// (relative) at the series radius.
const BRANCH_TOL: f64 = 1e-13;
/// Round trips: a few hundred ulps of translations up to e³ · 30 ≈ 600.
const ROUND_TRIP_TOL: f64 = 1e-10;
/// Group identities on entries up to ≈ 600 (scale e³, translations ≤ 10 · e³).
const GROUP_TOL: f64 = 1e-11;

fn gap(a: &Sim3, b: &Sim3) -> f64 {
    a.rotation.angle_to(&b.rotation)
        + (a.translation - b.translation).length()
        + (a.scale / b.scale).ln().abs()
}

fn twist_gap(a: &SimTwist, b: &SimTwist) -> f64 {
    (a.v - b.v).length() + (a.w - b.w).length() + (a.sigma - b.sigma).abs()
}

/// Composite Simpson rule for ∫₀¹ e^{στ} exp(τ w^) dτ.
fn w_by_quadrature(sigma: f64, omega: DVec3) -> DMat3 {
    let f = |tau: f64| (sigma * tau).exp() * SO3::exp(tau * omega).matrix();
    let h = 1.0 / SIMPSON_STEPS as f64;
    let mut sum = f(0.0) + f(1.0);
    for k in 1..SIMPSON_STEPS {
        let weight = if k % 2 == 1 { 4.0 } else { 2.0 };
        sum += weight * f(k as f64 * h);
    }
    sum * (h / 3.0)
}

fn check_w_against_quadrature(sigma: f64, omega: DVec3) -> Result<(), String> {
    let w = Sim3::w_matrix(sigma, omega);
    let q = w_by_quadrature(sigma, omega);
    let err = max_abs(w - q);
    if err <= QUADRATURE_TOL * max_abs(q).max(1.0) {
        Ok(())
    } else {
        Err(format!(
            "W(σ = {sigma}, w = {omega}): quadrature gives {q}, closed form {w} (error {err:e})"
        ))
    }
}

fn sim3() -> impl Strategy<Value = Sim3> {
    (rotation(), vec3(10.0), -3.0..3.0f64).prop_map(|(r, t, sigma)| Sim3 {
        rotation: r,
        translation: t,
        scale: sigma.exp(),
    })
}

fn sim_twist(max_angle: f64) -> impl Strategy<Value = SimTwist> {
    (vec3(10.0), unit_axis(), 0.0..max_angle, -3.0..3.0f64)
        .prop_map(|(v, a, t, sigma)| SimTwist::new(v, a * t, sigma))
}

const EDGE_SIGMAS: [f64; 13] = [
    0.0, 1e-12, -1e-12, 1e-6, -1e-6, 0.5, -0.5, 0.999, -0.999, 1.001, 3.0, -3.0, -1.001,
];
const EDGE_THETAS: [f64; 11] = [
    0.0,
    1e-9,
    1e-4,
    0.5,
    0.999,
    1.0,
    1.001,
    2.0,
    PI - 1e-6,
    PI - 1e-9,
    PI,
];

// ---------------------------------------------------------------- W matrix

#[test]
fn w_matches_quadrature_on_edge_grid() -> TestResult {
    let axis = DVec3::new(0.48, -0.6, 0.64);
    for sigma in EDGE_SIGMAS {
        for theta in EDGE_THETAS {
            check_w_against_quadrature(sigma, axis * theta)?;
        }
    }
    Ok(())
}

#[test]
fn w_limits() -> TestResult {
    let (a, b, c) = Sim3::w_coefficients(0.0, 0.0);
    check(
        a == 1.0 && b == 0.5 && (c - 1.0 / 6.0).abs() < 1e-17,
        || format!("W coefficients at σ = θ = 0: expected (1, 1/2, 1/6), got ({a}, {b}, {c})"),
    )?;
    // θ = 0: B = ∫ τ e^{στ} = (σe^σ − e^σ + 1)/σ², C = ½∫ τ² e^{στ}.
    for sigma in [-2.0f64, 1.5, 4.0] {
        let e = sigma.exp();
        let b_exp = (sigma * e - e + 1.0) / (sigma * sigma);
        let c_exp = 0.5 * (e * (sigma * sigma - 2.0 * sigma + 2.0) - 2.0) / sigma.powi(3);
        let (a, b, c) = Sim3::w_coefficients(sigma, 0.0);
        check(
            (a - sigma.exp_m1() / sigma).abs() < 1e-14
                && (b - b_exp).abs() < 1e-13
                && (c - c_exp).abs() < 1e-13,
            || format!("θ = 0, σ = {sigma}: expected (A, {b_exp}, {c_exp}), got ({a}, {b}, {c})"),
        )?;
    }
    Ok(())
}

#[test]
fn w_is_continuous_across_series_radius() -> TestResult {
    // The coefficients switch from series to closed form at ρ = √(σ² + θ²) = 1.
    for k in 0..=32 {
        let phi = k as f64 * PI / 32.0;
        let (s, c) = (phi.cos(), phi.sin());
        let (si, ci) = (s * (1.0 - 4e-15), c * (1.0 - 4e-15));
        let (so, co) = (s * (1.0 + 4e-15), c * (1.0 + 4e-15));
        check(si * si + ci * ci < 1.0 && so * so + co * co >= 1.0, || {
            format!("test points at φ = {phi} do not straddle ρ = 1")
        })?;
        let inner = Sim3::w_coefficients(si, ci);
        let outer = Sim3::w_coefficients(so, co);
        let gaps = [inner.0 - outer.0, inner.1 - outer.1, inner.2 - outer.2];
        check(gaps.iter().all(|g| g.abs() < BRANCH_TOL), || {
            format!("W coefficients jump at ρ = 1, φ = {phi}: inside {inner:?}, outside {outer:?}")
        })?;
    }
    Ok(())
}

#[test]
fn w_at_zero_sigma_is_se3_v_matrix() -> TestResult {
    let axis = DVec3::new(-0.36, 0.48, 0.8);
    for theta in EDGE_THETAS {
        let w = axis * theta;
        let sim = Sim3::w_matrix(0.0, w);
        let v = SO3::left_jacobian(w);
        check(max_abs(sim - v) < V_MATRIX_TOL, || {
            format!("W(0, w) at θ = {theta}: expected V = {v}, got {sim}")
        })?;
    }
    Ok(())
}

// ---------------------------------------------------------------- edge cases

#[test]
fn identity_and_constructors() -> TestResult {
    let id = Sim3::identity();
    check(id == Sim3::IDENTITY && id == Sim3::default(), || {
        format!("identity(), IDENTITY and default() differ: {id:?}")
    })?;
    check(Sim3::exp(SimTwist::ZERO) == id, || {
        format!(
            "exp(0): expected identity, got {:?}",
            Sim3::exp(SimTwist::ZERO)
        )
    })?;
    check(id.log() == SimTwist::ZERO, || {
        format!("log(identity): expected 0, got {:?}", id.log())
    })?;
    check(id.matrix() == DMat4::IDENTITY, || {
        format!("matrix(identity): expected I, got {}", id.matrix())
    })?;
    let se3 = SE3::exp(Twist::new(
        DVec3::new(1.0, 2.0, 3.0),
        DVec3::new(0.1, 0.2, 0.3),
    ));
    let sim = Sim3::from_se3(se3);
    check(
        sim.scale == 1.0 && sim.rotation == se3.rotation && sim.translation == se3.translation,
        || format!("from_se3: expected {se3:?} with scale 1, got {sim:?}"),
    )?;
    let ok = Sim3::new(SO3::IDENTITY, DVec3::ONE, 2.0)?;
    check(ok.scale == 2.0 && ok.translation == DVec3::ONE, || {
        format!("new(identity, 1, 2) gave {ok:?}")
    })
}

#[test]
fn invalid_scale_is_rejected() -> TestResult {
    for scale in [0.0, -1.0, -0.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let result = Sim3::new(SO3::IDENTITY, DVec3::ZERO, scale);
        check(matches!(result, Err(LieError::InvalidScale { .. })), || {
            format!("new with scale {scale}: expected InvalidScale, got {result:?}")
        })?;
    }
    let result = Sim3::new(SO3::IDENTITY, DVec3::new(f64::NAN, 0.0, 0.0), 1.0);
    check(matches!(result, Err(LieError::NonFinite { .. })), || {
        format!("new with NaN translation: expected NonFinite, got {result:?}")
    })
}

#[test]
fn from_matrix_round_trip_and_rejection() -> TestResult {
    let t = Sim3::new(
        SO3::exp(DVec3::new(0.2, -0.5, 1.0)),
        DVec3::new(3.0, 2.0, 1.0),
        2.5,
    )?;
    let back = Sim3::from_matrix(t.matrix())?;
    check(gap(&back, &t) < GROUP_TOL, || {
        format!("from_matrix(matrix()): expected {t:?}, got {back:?}")
    })?;
    let mirrored = DMat4::from_mat3(DMat3::from_diagonal(DVec3::new(2.0, 2.0, -2.0)));
    let result = Sim3::from_matrix(mirrored);
    check(matches!(result, Err(LieError::InvalidScale { .. })), || {
        format!("negative determinant: expected InvalidScale, got {result:?}")
    })?;
    let anisotropic = DMat4::from_mat3(DMat3::from_diagonal(DVec3::new(1.0, 2.0, 4.0)));
    let result = Sim3::from_matrix(anisotropic);
    check(matches!(result, Err(LieError::NotARotation { .. })), || {
        format!("anisotropic scale: expected NotARotation, got {result:?}")
    })
}

#[test]
fn edge_round_trips() -> TestResult {
    let v = DVec3::new(1.0, -2.0, 0.5);
    let axis = DVec3::new(0.6, 0.8, 0.0);
    for sigma in EDGE_SIGMAS {
        for theta in EDGE_THETAS {
            let xi = SimTwist::new(v, axis * theta, sigma);
            let t = Sim3::exp(xi);
            let back = t.log();
            if theta < PI {
                check(twist_gap(&back, &xi) < ROUND_TRIP_TOL, || {
                    format!("log(exp(ξ)): expected {xi:?}, got {back:?}")
                })?;
            } else {
                check((back.w.length() - PI).abs() < ROUND_TRIP_TOL, || {
                    format!("|w| of log at angle π: expected π, got {}", back.w.length())
                })?;
            }
            let again = Sim3::exp(back);
            check(gap(&again, &t) < ROUND_TRIP_TOL, || {
                format!("exp(log(T)): expected {t:?}, got {again:?}")
            })?;
        }
    }
    Ok(())
}

#[test]
fn twist_array_and_hat() -> TestResult {
    let xi = SimTwist::new(DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0), 7.0);
    check(xi.to_array() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0], || {
        format!("to_array: expected [v, w, σ], got {:?}", xi.to_array())
    })?;
    check(SimTwist::from_array(xi.to_array()) == xi, || {
        "from_array(to_array(ξ)) should be ξ".to_string()
    })?;
    let h = xi.hat();
    let expected = DMat4::from_cols_array_2d(&[
        [7.0, 6.0, -5.0, 0.0],
        [-6.0, 7.0, 4.0, 0.0],
        [5.0, -4.0, 7.0, 0.0],
        [1.0, 2.0, 3.0, 0.0],
    ]);
    check(h == expected, || {
        format!("hat: expected {expected}, got {h}")
    })
}

// ---------------------------------------------------------------- random samples

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn w_matches_quadrature(sigma in -3.0..3.0f64, omega in rotation_vector(PI)) {
        check_w_against_quadrature(sigma, omega).map_err(TestCaseError::fail)?;
    }

    #[test]
    fn zero_sigma_reduces_to_se3(v in vec3(10.0), axis in unit_axis(), theta in 0.0..PI) {
        let sim = Sim3::exp(SimTwist::new(v, axis * theta, 0.0));
        let se3 = SE3::exp(Twist::new(v, axis * theta));
        prop_assert!(sim.scale == 1.0, "scale of exp with σ = 0: expected 1, got {}", sim.scale);
        prop_assert!(sim.rotation == se3.rotation, "rotation differs from SE3::exp");
        prop_assert!((sim.translation - se3.translation).length() < GROUP_TOL,
            "translation: expected SE3's {}, got {}", se3.translation, sim.translation);
        let via = Sim3::from_se3(se3).log();
        let twist = se3.log();
        prop_assert!((via.v - twist.v).length() < ROUND_TRIP_TOL && via.w == twist.w
            && via.sigma == 0.0, "Sim3 log of an SE3: expected {:?}, got {:?}", twist, via);
    }

    #[test]
    fn exp_of_log(t in sim3()) {
        let back = Sim3::exp(t.log());
        prop_assert!(gap(&back, &t) < ROUND_TRIP_TOL, "exp(log(T)): expected {:?}, got {:?}", t, back);
    }

    #[test]
    fn log_of_exp(xi in sim_twist(PI - 1e-9)) {
        let back = Sim3::exp(xi).log();
        prop_assert!(twist_gap(&back, &xi) < ROUND_TRIP_TOL,
            "log(exp(ξ)): expected {:?}, got {:?}", xi, back);
    }

    #[test]
    fn inverse_and_associativity(a in sim3(), b in sim3(), c in sim3()) {
        let i = a * a.inverse();
        prop_assert!(gap(&i, &Sim3::IDENTITY) < GROUP_TOL, "T·T⁻¹: expected identity, got {:?}", i);
        let inv = a.inverse();
        let expected_t = -(1.0 / a.scale) * (a.rotation.matrix().transpose() * a.translation);
        prop_assert!((inv.translation - expected_t).length() < GROUP_TOL
            && inv.scale == 1.0 / a.scale && inv.rotation.matrix() == a.rotation.matrix().transpose(),
            "inverse: expected (1/s, Rᵀ, {}), got {:?}", expected_t, inv);
        let (l, r) = ((a * b) * c, a * (b * c));
        prop_assert!(gap(&l, &r) < GROUP_TOL, "(ab)c = {:?} but a(bc) = {:?}", l, r);
    }

    #[test]
    fn matrices_and_action(a in sim3(), b in sim3(), p in vec3(10.0)) {
        let prod = (a * b).matrix();
        let expected = a.matrix() * b.matrix();
        prop_assert!(max_abs4(prod - expected) < GROUP_TOL * 10.0,
            "matrix(ab): expected {}, got {}", expected, prod);
        let mp = (a.matrix() * p.extend(1.0)).truncate();
        let direct = a.scale * (a.rotation.matrix() * p) + a.translation;
        prop_assert!((a.transform_point(p) - mp).length() < GROUP_TOL
            && (a.transform_point(p) - direct).length() < GROUP_TOL,
            "transform_point: expected s R p + t = {}, got {}", direct, a.transform_point(p));
        prop_assert!(a * p == a.transform_point(p), "Mul<DVec3> differs from transform_point");
        let inv_m = a.inverse().matrix();
        let expected_inv = a.matrix().inverse();
        prop_assert!(max_abs4(inv_m - expected_inv) < GROUP_TOL,
            "matrix(T⁻¹): expected {}, got {}", expected_inv, inv_m);
    }

    #[test]
    fn adjoint_conjugates_hat(a in sim3(), xi in sim_twist(PI)) {
        let lhs = SimTwist::from_array(mat_vec(&a.adjoint(), &xi.to_array())).hat();
        let rhs = a.matrix() * xi.hat() * a.inverse().matrix();
        prop_assert!(max_abs4(lhs - rhs) < GROUP_TOL * 10.0,
            "(Ad ξ)^: expected T ξ^ T⁻¹ = {}, got {}", rhs, lhs);
    }

    #[test]
    fn interpolation(a in sim3(), b in sim3()) {
        let start = a.interpolate(&b, 0.0);
        prop_assert!(gap(&start, &a) < ROUND_TRIP_TOL, "t = 0: expected {:?}, got {:?}", a, start);
        let end = a.interpolate(&b, 1.0);
        prop_assert!(gap(&end, &b) < ROUND_TRIP_TOL, "t = 1: expected {:?}, got {:?}", b, end);
        let mid = a.interpolate(&b, 0.5);
        let first = (a.inverse() * mid).log();
        let second = (mid.inverse() * b).log();
        prop_assert!(twist_gap(&first, &second) < ROUND_TRIP_TOL,
            "midpoint half steps differ: {:?} vs {:?}", first, second);
    }
}
