//! SE(3) axioms and edge cases (after the Sophus / manif test suites).

mod common;

use std::f64::consts::PI;

use glam::{DMat3, DMat4, DVec3, DVec4};
use omniwarp::lie::{LieError, Twist, SE3, SO3};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use common::lie::{check, mat_vec, max_abs4, rotation, unit_axis, vec3, TestResult};

/// Round trips: a few hundred ulps of quantities up to ≈ 30 (|v| ≤ 17, |t| ≤ 17 · ‖V‖).
const ROUND_TRIP_TOL: f64 = 1e-11;
/// Group identities (a handful of roundings of entries up to ≈ 30).
const GROUP_TOL: f64 = 1e-12;
/// Interpolation endpoints: t = 0 is exact up to rounding, t = 1 one exp/log round trip.
const INTERP_TOL: f64 = 1e-11;

/// Distance used in the checks: rotation angle plus translation gap.
fn gap(a: &SE3, b: &SE3) -> f64 {
    a.rotation.angle_to(&b.rotation) + (a.translation - b.translation).length()
}

fn twist_gap(a: &Twist, b: &Twist) -> f64 {
    (a.v - b.v).length() + (a.w - b.w).length()
}

fn se3() -> impl Strategy<Value = SE3> {
    (rotation(), vec3(10.0)).prop_map(|(r, t)| SE3::new(r, t))
}

/// Twists with rotation angle uniform in [0, max_angle).
fn twist(max_angle: f64) -> impl Strategy<Value = Twist> {
    (vec3(10.0), unit_axis(), 0.0..max_angle).prop_map(|(v, a, t)| Twist::new(v, a * t))
}

fn edge_twists() -> Vec<Twist> {
    let v = DVec3::new(1.5, -0.7, 2.0);
    let axis = DVec3::new(-0.3, 0.5, 0.8).normalize();
    [0.0, 1e-12, 1e-8, 1e-3, 1.0, PI - 1e-6, PI - 1e-9]
        .iter()
        .map(|&angle| Twist::new(v, axis * angle))
        .chain([Twist::new(DVec3::ZERO, axis * 0.5), Twist::ZERO])
        .collect()
}

#[test]
fn identity_is_exact() -> TestResult {
    let id = SE3::identity();
    check(id == SE3::IDENTITY && id == SE3::default(), || {
        format!("identity(), IDENTITY and default() differ: {id:?}")
    })?;
    check(SE3::exp(Twist::ZERO) == id, || {
        format!("exp(0): expected identity, got {:?}", SE3::exp(Twist::ZERO))
    })?;
    check(id.log() == Twist::ZERO, || {
        format!("log(identity): expected 0, got {:?}", id.log())
    })?;
    check(id.matrix() == DMat4::IDENTITY, || {
        format!("matrix(identity): expected I, got {}", id.matrix())
    })
}

#[test]
fn pure_translation_exp() -> TestResult {
    let v = DVec3::new(1.0, -2.0, 3.0);
    let t = SE3::exp(Twist::new(v, DVec3::ZERO));
    check(t.translation == v && t.rotation == SO3::IDENTITY, || {
        format!("exp((v, 0)): expected translation {v}, got {t:?}")
    })
}

#[test]
fn edge_twists_round_trip() -> TestResult {
    for xi in edge_twists() {
        let t = SE3::exp(xi);
        let back = t.log();
        check(twist_gap(&back, &xi) < ROUND_TRIP_TOL, || {
            format!("log(exp(ξ)): expected {xi:?}, got {back:?}")
        })?;
        let t2 = SE3::exp(back);
        check(gap(&t2, &t) < ROUND_TRIP_TOL, || {
            format!("exp(log(T)): expected {t:?}, got {t2:?}")
        })?;
        let i = t * t.inverse();
        check(gap(&i, &SE3::IDENTITY) < GROUP_TOL, || {
            format!("T·T⁻¹: expected identity, got {i:?}")
        })?;
    }
    Ok(())
}

#[test]
fn tiny_rotation_keeps_relative_accuracy() -> TestResult {
    let v = DVec3::new(0.2, 0.1, -0.3);
    for angle in [1e-300, 1e-12, 1e-8] {
        let xi = Twist::new(v, DVec3::Y * angle);
        let back = SE3::exp(xi).log();
        check((back.w - xi.w).length() <= 1e-14 * angle, || {
            format!(
                "rotation part at angle {angle:e}: expected {:?}, got {:?}",
                xi.w, back.w
            )
        })?;
        check((back.v - v).length() < 1e-15, || {
            format!("translation part: expected {v}, got {}", back.v)
        })?;
    }
    Ok(())
}

#[test]
fn log_at_exactly_pi() -> TestResult {
    let axis = DVec3::new(0.6, 0.0, -0.8);
    let t = SE3::exp(Twist::new(DVec3::new(1.0, 2.0, 3.0), axis * PI));
    let xi = t.log();
    check((xi.w.length() - PI).abs() < ROUND_TRIP_TOL, || {
        format!("|w| of log at angle π: expected π, got {}", xi.w.length())
    })?;
    check(
        (xi.w.normalize().dot(axis).abs() - 1.0).abs() < ROUND_TRIP_TOL,
        || {
            format!(
                "axis of log at angle π: expected ±{axis}, got {}",
                xi.w.normalize()
            )
        },
    )?;
    let back = SE3::exp(xi);
    check(gap(&back, &t) < ROUND_TRIP_TOL, || {
        format!("exp(log(T)) at angle π: expected {t:?}, got {back:?}")
    })
}

#[test]
fn inverse_is_transpose_and_minus_rt_t() -> TestResult {
    let r = SO3::exp(DVec3::new(0.4, -1.1, 0.9));
    let t = DVec3::new(3.0, -1.0, 0.5);
    let inv = SE3::new(r, t).inverse();
    let expected_t = -(r.matrix().transpose() * t);
    check(inv.rotation.matrix() == r.matrix().transpose(), || {
        format!(
            "rotation of the inverse: expected Rᵀ, got {}",
            inv.rotation.matrix()
        )
    })?;
    check((inv.translation - expected_t).length() < GROUP_TOL, || {
        format!(
            "translation of the inverse: expected −Rᵀt = {expected_t}, got {}",
            inv.translation
        )
    })?;
    check((inv.translation + t).length() > 0.1, || {
        "translation of the inverse must not be −t for a non-trivial rotation".to_string()
    })
}

#[test]
fn from_matrix_validates() -> TestResult {
    let t = SE3::exp(Twist::new(
        DVec3::new(1.0, 2.0, 3.0),
        DVec3::new(0.3, -0.2, 0.1),
    ));
    let back = SE3::from_matrix(t.matrix())?;
    check(gap(&back, &t) < GROUP_TOL, || {
        format!("from_matrix(matrix()): expected {t:?}, got {back:?}")
    })?;
    let mut projective = t.matrix();
    projective.x_axis.w = 1e-3;
    let result = SE3::from_matrix(projective);
    check(
        matches!(result, Err(LieError::NotHomogeneous { .. })),
        || format!("bottom row [1e-3, 0, 0, 1]: expected NotHomogeneous, got {result:?}"),
    )?;
    let mut scaled = t.matrix();
    scaled.w_axis.w = 2.0;
    let result = SE3::from_matrix(scaled);
    check(
        matches!(result, Err(LieError::NotHomogeneous { .. })),
        || format!("bottom row [0, 0, 0, 2]: expected NotHomogeneous, got {result:?}"),
    )?;
    let mut nearly = t.matrix();
    nearly.w_axis.w = 1.0 + 1e-12;
    SE3::from_matrix(nearly)?;
    let reflection =
        DMat4::from_mat3_translation(DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0)), DVec3::ONE);
    let result = SE3::from_matrix(reflection);
    check(matches!(result, Err(LieError::NotARotation { .. })), || {
        format!("reflection block: expected NotARotation, got {result:?}")
    })?;
    let mut nan = t.matrix();
    nan.w_axis = DVec4::new(f64::NAN, 0.0, 0.0, 1.0);
    let result = SE3::from_matrix(nan);
    check(matches!(result, Err(LieError::NonFinite { .. })), || {
        format!("NaN translation: expected NonFinite, got {result:?}")
    })
}

#[test]
fn twist_array_and_hat_round_trip() -> TestResult {
    let xi = Twist::new(DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0));
    check(xi.to_array() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0], || {
        format!("to_array: expected [v, w], got {:?}", xi.to_array())
    })?;
    check(Twist::from_array(xi.to_array()) == xi, || {
        "from_array(to_array(ξ)) should be ξ".to_string()
    })?;
    check(Twist::vee(xi.hat()) == xi, || {
        format!(
            "vee(hat(ξ)): expected {xi:?}, got {:?}",
            Twist::vee(xi.hat())
        )
    })?;
    let h = xi.hat();
    check(
        h.row(3) == DVec4::ZERO && h.w_axis.truncate() == xi.v,
        || format!("hat(ξ) should be [[w^, v], [0, 0]], got {h}"),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn exp_of_log(t in se3()) {
        let back = SE3::exp(t.log());
        prop_assert!(gap(&back, &t) < ROUND_TRIP_TOL,
            "exp(log(T)): expected {:?}, got {:?}", t, back);
    }

    #[test]
    fn log_of_exp(xi in twist(PI - 1e-9)) {
        let back = SE3::exp(xi).log();
        prop_assert!(twist_gap(&back, &xi) < ROUND_TRIP_TOL,
            "log(exp(ξ)): expected {:?}, got {:?}", xi, back);
    }

    #[test]
    fn inverse_and_associativity(a in se3(), b in se3(), c in se3()) {
        let i = a * a.inverse();
        prop_assert!(gap(&i, &SE3::IDENTITY) < GROUP_TOL, "T·T⁻¹: expected identity, got {:?}", i);
        let j = a.inverse() * a;
        prop_assert!(gap(&j, &SE3::IDENTITY) < GROUP_TOL, "T⁻¹·T: expected identity, got {:?}", j);
        let (l, r) = ((a * b) * c, a * (b * c));
        prop_assert!(gap(&l, &r) < GROUP_TOL, "(ab)c = {:?} but a(bc) = {:?}", l, r);
        let inv_m = a.inverse().matrix();
        let expected = a.matrix().inverse();
        prop_assert!(max_abs4(inv_m - expected) < GROUP_TOL,
            "matrix(T⁻¹): expected matrix(T)⁻¹ = {}, got {}", expected, inv_m);
    }

    #[test]
    fn matrices_and_action(a in se3(), b in se3(), p in vec3(10.0)) {
        let prod = (a * b).matrix();
        let expected = a.matrix() * b.matrix();
        prop_assert!(max_abs4(prod - expected) < GROUP_TOL,
            "matrix(ab): expected {}, got {}", expected, prod);
        let mp = (a.matrix() * p.extend(1.0)).truncate();
        prop_assert!((a.transform_point(p) - mp).length() < GROUP_TOL,
            "transform_point: expected matrix·p = {}, got {}", mp, a.transform_point(p));
        prop_assert!(a * p == a.transform_point(p), "Mul<DVec3> differs from transform_point");
        let mv = (a.matrix() * p.extend(0.0)).truncate();
        prop_assert!((a.transform_vector(p) - mv).length() < GROUP_TOL,
            "transform_vector: expected {}, got {}", mv, a.transform_vector(p));
        let from = SE3::from_matrix(a.matrix()).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(gap(&from, &a) < GROUP_TOL, "from_matrix(matrix()) differs: {:?}", from);
    }

    #[test]
    fn inverse_formula(a in se3()) {
        let inv = a.inverse();
        let rt = a.rotation.matrix().transpose();
        prop_assert!((inv.translation + rt * a.translation).length() < GROUP_TOL,
            "inverse translation: expected −Rᵀt = {}, got {}", -(rt * a.translation), inv.translation);
        prop_assert!(inv.rotation.matrix() == rt,
            "inverse rotation: expected exactly Rᵀ = {}, got {}", rt, inv.rotation.matrix());
    }

    #[test]
    fn adjoint_conjugates_hat(a in se3(), xi in twist(PI)) {
        let lhs = Twist::from_array(mat_vec(&a.adjoint(), &xi.to_array())).hat();
        let rhs = a.matrix() * xi.hat() * a.inverse().matrix();
        prop_assert!(max_abs4(lhs - rhs) < 10.0 * GROUP_TOL,
            "(Ad ξ)^: expected T ξ^ T⁻¹ = {}, got {}", rhs, lhs);
    }

    #[test]
    fn interpolation(a in se3(), b in se3()) {
        let start = a.interpolate(&b, 0.0);
        prop_assert!(gap(&start, &a) < INTERP_TOL, "t = 0: expected {:?}, got {:?}", a, start);
        let end = a.interpolate(&b, 1.0);
        prop_assert!(gap(&end, &b) < INTERP_TOL, "t = 1: expected {:?}, got {:?}", b, end);
        // Geodesic midpoint: a⁻¹·mid and mid⁻¹·b are the same half step exp(ξ/2).
        let mid = a.interpolate(&b, 0.5);
        let first = (a.inverse() * mid).log();
        let second = (mid.inverse() * b).log();
        prop_assert!(twist_gap(&first, &second) < INTERP_TOL,
            "midpoint half steps differ: {:?} vs {:?}", first, second);
        let half = (a.inverse() * b).log() * 0.5;
        prop_assert!(twist_gap(&first, &half) < INTERP_TOL,
            "half step: expected {:?}, got {:?}", half, first);
    }
}
