//! SO(3) axioms and edge cases (after the Sophus / manif test suites).

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use glam::{DMat3, DQuat, DVec3};
use omniwarp::lie::{LieError, SO3};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use common::lie::{check, max_abs, rotation, rotation_vector, vec3, TestResult};

/// Round trips of rotation vectors (|ω| ≤ π): a few hundred ulps of π (ε·π ≈ 7e-16).
const ROUND_TRIP_TOL: f64 = 1e-12;
/// Group identities on matrices with entries ≤ 1 (a handful of roundings each).
const GROUP_TOL: f64 = 1e-13;
/// Step of the central finite differences; truncation error ≈ h² ≈ 1e-10 and
/// rounding error ≈ ε/h ≈ 2e-11.
const FD_STEP: f64 = 1e-5;
/// Accepted gap between analytic and finite-difference Jacobians (well above the
/// ≈ 1e-10 error budget of [`FD_STEP`]).
const FD_TOL: f64 = 1e-7;
/// Jacobians against their power series Σ ω^ⁿ/(n+1)!: terms ≤ π³/4! ≈ 1.3, so
/// rounding of the reference is ≈ 1e-15.
const SERIES_TOL: f64 = 1e-13;
/// Interpolation endpoints: t = 0 is exact, t = 1 one exp/log round trip.
const INTERP_TOL: f64 = 1e-12;
/// Euler round trips away from gimbal lock (|pitch| ≤ π/2 − 0.01, so ε/cos(pitch) ≤ 3e-14).
const EULER_TOL: f64 = 1e-11;
/// Rotation reconstructed from Euler angles near gimbal lock: the worst case of the
/// two branches is ≈ √ε ≈ 1.5e-8.
const GIMBAL_TOL: f64 = 5e-8;

fn axes() -> Vec<DVec3> {
    vec![
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        DVec3::new(1.0, 1.0, 0.0).normalize(),
        DVec3::new(-0.3, 0.5, 0.8).normalize(),
        DVec3::new(0.2, -0.9, -0.4).normalize(),
    ]
}

/// Edge-case rotation angles: identity, tiny, ordinary and near π.
const EDGE_ANGLES: [f64; 9] = [0.0, 1e-12, 1e-8, 1e-3, 0.3, 1.0, PI - 1e-6, PI - 1e-9, PI];

/// Reference J_l(ω) = Σ ω^ⁿ/(n+1)! summed directly (converges fast for |ω| ≤ π).
fn left_jacobian_series(omega: DVec3) -> DMat3 {
    let h = SO3::hat(omega);
    let mut term = DMat3::IDENTITY;
    let mut sum = DMat3::IDENTITY;
    for n in 1..60 {
        // h^n/(n+1)! from h^{n-1}/n!.
        term = term * h * (1.0 / (n as f64 + 1.0));
        sum += term;
    }
    sum
}

fn rx(a: f64) -> DMat3 {
    let (s, c) = a.sin_cos();
    DMat3::from_cols(
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, c, s),
        DVec3::new(0.0, -s, c),
    )
}

fn ry(a: f64) -> DMat3 {
    let (s, c) = a.sin_cos();
    DMat3::from_cols(
        DVec3::new(c, 0.0, -s),
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(s, 0.0, c),
    )
}

fn rz(a: f64) -> DMat3 {
    let (s, c) = a.sin_cos();
    DMat3::from_cols(
        DVec3::new(c, s, 0.0),
        DVec3::new(-s, c, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
    )
}

/// Difference of two angles modulo 2π, in [0, π].
fn angle_gap(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(2.0 * PI);
    d.min(2.0 * PI - d)
}

fn fd_right_jacobian(omega: DVec3) -> DMat3 {
    let base_inv = SO3::exp(omega).inverse();
    let col = |e: DVec3| {
        let plus = (base_inv * SO3::exp(omega + FD_STEP * e)).log();
        let minus = (base_inv * SO3::exp(omega - FD_STEP * e)).log();
        (plus - minus) / (2.0 * FD_STEP)
    };
    DMat3::from_cols(col(DVec3::X), col(DVec3::Y), col(DVec3::Z))
}

fn fd_left_jacobian(omega: DVec3) -> DMat3 {
    let base_inv = SO3::exp(omega).inverse();
    let col = |e: DVec3| {
        let plus = (SO3::exp(omega + FD_STEP * e) * base_inv).log();
        let minus = (SO3::exp(omega - FD_STEP * e) * base_inv).log();
        (plus - minus) / (2.0 * FD_STEP)
    };
    DMat3::from_cols(col(DVec3::X), col(DVec3::Y), col(DVec3::Z))
}

// ---------------------------------------------------------------- identity and tiny angles

#[test]
fn identity_is_exact() -> TestResult {
    let id = SO3::identity();
    check(id == SO3::IDENTITY && id == SO3::default(), || {
        format!("identity(), IDENTITY and default() differ: {id:?}")
    })?;
    check(id.log() == DVec3::ZERO, || {
        format!("log(identity): expected exactly 0, got {}", id.log())
    })?;
    check(SO3::exp(DVec3::ZERO) == id, || {
        format!("exp(0): expected identity, got {:?}", SO3::exp(DVec3::ZERO))
    })?;
    check(id.matrix() == DMat3::IDENTITY, || {
        format!("matrix(identity): expected I, got {}", id.matrix())
    })?;
    for j in [
        SO3::left_jacobian(DVec3::ZERO),
        SO3::right_jacobian(DVec3::ZERO),
        SO3::left_jacobian_inverse(DVec3::ZERO),
        SO3::right_jacobian_inverse(DVec3::ZERO),
    ] {
        check(j == DMat3::IDENTITY, || {
            format!("Jacobian at 0: expected exactly I, got {j}")
        })?;
    }
    let (axis, angle) = id.to_axis_angle();
    check(angle == 0.0 && axis.is_normalized(), || {
        format!("to_axis_angle(identity): expected (unit axis, 0), got ({axis}, {angle})")
    })
}

#[test]
fn tiny_angles_round_trip_with_relative_accuracy() -> TestResult {
    for axis in axes() {
        for angle in [1e-300, 1e-16, 1e-12, 1e-8, 1e-5, 9.99e-4, 1.001e-3] {
            let w = axis * angle;
            let back = SO3::exp(w).log();
            check((back - w).length() <= 1e-14 * angle, || {
                format!("log(exp({w:?})): expected {w:?}, got {back:?}")
            })?;
        }
    }
    Ok(())
}

// ---------------------------------------------------------------- near π

#[test]
fn log_exp_near_pi() -> TestResult {
    for axis in axes() {
        for angle in [PI - 1e-3, PI - 1e-6, PI - 1e-9] {
            let w = axis * angle;
            let back = SO3::exp(w).log();
            check((back - w).length() < ROUND_TRIP_TOL, || {
                format!(
                    "log(exp(w)) at |w| = π − {:e}: expected {w}, got {back}",
                    PI - angle
                )
            })?;
        }
    }
    Ok(())
}

#[test]
fn log_at_exactly_pi_has_norm_pi_and_right_axis() -> TestResult {
    for axis in axes() {
        let r = SO3::exp(axis * PI);
        let w = r.log();
        check((w.length() - PI).abs() < ROUND_TRIP_TOL, || {
            format!("|log(exp(π a))|: expected π, got {}", w.length())
        })?;
        let alignment = w.normalize().dot(axis).abs();
        check((alignment - 1.0).abs() < ROUND_TRIP_TOL, || {
            format!(
                "axis of log(exp(π a)): expected ±{axis}, got {}",
                w.normalize()
            )
        })?;
        check(SO3::exp(w).angle_to(&r) < ROUND_TRIP_TOL, || {
            "exp(log(R)) at angle π does not reproduce R".to_string()
        })?;
        // Both signs of the axis give the same rotation.
        check(SO3::exp(-axis * PI).angle_to(&r) < ROUND_TRIP_TOL, || {
            "exp(π a) and exp(−π a) differ".to_string()
        })?;
    }
    Ok(())
}

#[test]
fn log_is_continuous_beyond_pi() -> TestResult {
    // An angle just above π is the same rotation as the opposite axis just below π.
    let axis = DVec3::new(0.3, -0.4, 0.5).normalize();
    let w = SO3::exp(axis * (PI + 1e-7)).log();
    let expected = -axis * (PI - 1e-7);
    check((w - expected).length() < ROUND_TRIP_TOL, || {
        format!("log(exp((π + 1e-7) a)): expected {expected}, got {w}")
    })
}

#[test]
fn edge_angles_satisfy_group_axioms() -> TestResult {
    let p = DVec3::new(0.3, -2.0, 1.5);
    for axis in axes() {
        for angle in EDGE_ANGLES {
            let r = SO3::exp(axis * angle);
            let m = r.matrix();
            check(
                max_abs(m.transpose() * m - DMat3::IDENTITY) < GROUP_TOL,
                || format!("matrix not orthonormal at angle {angle}"),
            )?;
            check((r.act(p) - m * p).length() < GROUP_TOL * 10.0, || {
                format!("act(p) = {} but matrix·p = {}", r.act(p), m * p)
            })?;
            let i = r * r.inverse();
            check(i.angle_to(&SO3::IDENTITY) < GROUP_TOL, || {
                format!(
                    "R·R⁻¹: expected identity, got angle {}",
                    i.angle_to(&SO3::IDENTITY)
                )
            })?;
            let back = SO3::exp(r.log());
            check(back.angle_to(&r) < ROUND_TRIP_TOL, || {
                format!("exp(log(R)) at angle {angle}: off by {}", back.angle_to(&r))
            })?;
            let jl = SO3::left_jacobian(axis * angle);
            let prod = SO3::left_jacobian_inverse(axis * angle) * jl;
            check(max_abs(prod - DMat3::IDENTITY) < GROUP_TOL * 10.0, || {
                format!("J_l⁻¹ J_l at angle {angle}: expected I, got {prod}")
            })?;
            let series = left_jacobian_series(axis * angle);
            check(max_abs(jl - series) < SERIES_TOL, || {
                format!("J_l at angle {angle}: closed form {jl} vs series {series}")
            })?;
        }
    }
    Ok(())
}

#[test]
fn jacobians_match_series_across_branch_thresholds() -> TestResult {
    // The closed forms switch to series below some angle; scan densely for jumps.
    let axis = DVec3::new(0.6, -0.48, 0.64);
    for k in 0..=400 {
        let angle = 1e-4 + k as f64 * 0.002;
        let w = axis * angle;
        let jl = SO3::left_jacobian(w);
        let series = left_jacobian_series(w);
        check(max_abs(jl - series) < SERIES_TOL, || {
            format!("J_l at angle {angle}: closed form {jl} vs series {series}")
        })?;
        let prod = SO3::left_jacobian_inverse(w) * series;
        check(max_abs(prod - DMat3::IDENTITY) < SERIES_TOL, || {
            format!("J_l⁻¹ · series J_l at angle {angle}: expected I, got {prod}")
        })?;
    }
    Ok(())
}

// ---------------------------------------------------------------- conversions

#[test]
fn hat_vee_round_trip_and_cross_product() -> TestResult {
    let w = DVec3::new(0.1, -2.0, 3.5);
    let p = DVec3::new(-1.0, 0.25, 4.0);
    check(SO3::vee(SO3::hat(w)) == w, || {
        format!("vee(hat(w)): expected {w}, got {}", SO3::vee(SO3::hat(w)))
    })?;
    check((SO3::hat(w) * p - w.cross(p)).length() < 1e-14, || {
        format!("hat(w)·p: expected {}, got {}", w.cross(p), SO3::hat(w) * p)
    })
}

#[test]
fn euler_zyx_matches_explicit_matrices() -> TestResult {
    for (yaw, pitch, roll) in [
        (0.3, -0.2, 1.1),
        (-2.5, 1.2, -0.7),
        (3.0, -1.5, 2.9),
        (0.0, 0.0, 0.0),
    ] {
        let expected = rz(yaw) * ry(pitch) * rx(roll);
        let got = SO3::from_euler_zyx(yaw, pitch, roll).matrix();
        check(max_abs(got - expected) < GROUP_TOL, || {
            format!("from_euler_zyx({yaw}, {pitch}, {roll}): expected {expected}, got {got}")
        })?;
    }
    // Single axes: yaw about z, pitch about y, roll about x.
    check(
        (SO3::from_euler_zyx(FRAC_PI_2, 0.0, 0.0).act(DVec3::X) - DVec3::Y).length() < GROUP_TOL,
        || "yaw = π/2 should take x to y".to_string(),
    )?;
    check(
        (SO3::from_euler_zyx(0.0, FRAC_PI_2, 0.0).act(DVec3::Z) - DVec3::X).length() < GROUP_TOL,
        || "pitch = π/2 should take z to x".to_string(),
    )?;
    check(
        (SO3::from_euler_zyx(0.0, 0.0, FRAC_PI_2).act(DVec3::Y) - DVec3::Z).length() < GROUP_TOL,
        || "roll = π/2 should take y to z".to_string(),
    )
}

#[test]
fn euler_gimbal_lock_branch() -> TestResult {
    for sign in [1.0, -1.0] {
        for offset in [0.0, 1e-12, 1e-10, 1e-8, 1e-6, 1e-4] {
            let pitch = sign * (FRAC_PI_2 - offset);
            for (yaw, roll) in [(0.4, -1.3), (-2.9, 2.2), (1.0, 0.0)] {
                let r = SO3::from_euler_zyx(yaw, pitch, roll);
                let (y2, p2, r2) = r.to_euler_zyx();
                check((p2 - pitch).abs() < GIMBAL_TOL, || {
                    format!("pitch near lock: expected {pitch}, got {p2}")
                })?;
                if offset == 0.0 {
                    check(r2 == 0.0, || {
                        format!("at exact gimbal lock roll should be 0, got {r2}")
                    })?;
                }
                let back = SO3::from_euler_zyx(y2, p2, r2);
                check(back.angle_to(&r) < GIMBAL_TOL, || {
                    format!(
                        "Euler ({yaw}, {pitch}, {roll}) -> ({y2}, {p2}, {r2}) reconstructs \
                         with error {}",
                        back.angle_to(&r)
                    )
                })?;
            }
        }
    }
    Ok(())
}

#[test]
fn quaternion_interop() -> TestResult {
    let q = DQuat::from_xyzw(0.1, -0.7, 0.3, 2.0);
    let r = SO3::from_quat(q)?;
    let expected = q.normalize();
    let got = r.to_quat();
    check(
        (got - expected).length() < 1e-15 || (got + expected).length() < 1e-15,
        || format!("to_quat(from_quat(q)): expected ±{expected}, got {got}"),
    )?;
    let p = DVec3::new(1.0, 2.0, -3.0);
    check((r.act(p) - expected * p).length() < GROUP_TOL, || {
        format!(
            "act(p) = {} but DQuat rotates to {}",
            r.act(p),
            expected * p
        )
    })?;
    let glam_axis_angle = DQuat::from_axis_angle(DVec3::Y, 0.7);
    let ours = SO3::from_axis_angle(DVec3::new(0.0, 5.0, 0.0), 0.7);
    check(
        ours.angle_to(&SO3::from_quat(glam_axis_angle)?) < GROUP_TOL,
        || "from_axis_angle disagrees with DQuat::from_axis_angle".to_string(),
    )?;
    let (axis, angle) = ours.to_axis_angle();
    check(
        (axis - DVec3::Y).length() < GROUP_TOL && (angle - 0.7).abs() < GROUP_TOL,
        || format!("to_axis_angle: expected (Y, 0.7), got ({axis}, {angle})"),
    )?;
    check(
        SO3::from_rotation_vector(DVec3::Y * 0.7) == SO3::exp(DVec3::Y * 0.7),
        || "from_rotation_vector differs from exp".to_string(),
    )
}

#[test]
fn from_quat_rejects_degenerate_input() -> TestResult {
    for q in [
        DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0),
        DQuat::from_xyzw(1e-200, 0.0, 0.0, 0.0),
        DQuat::from_xyzw(f64::NAN, 0.0, 0.0, 1.0),
        DQuat::from_xyzw(f64::INFINITY, 0.0, 0.0, 1.0),
    ] {
        let result = SO3::from_quat(q);
        check(
            matches!(result, Err(LieError::InvalidQuaternion { .. })),
            || format!("from_quat({q}): expected InvalidQuaternion, got {result:?}"),
        )?;
    }
    Ok(())
}

#[test]
fn from_matrix_rejects_reflection_and_non_orthogonal() -> TestResult {
    let reflection = DMat3::from_diagonal(DVec3::new(1.0, 1.0, -1.0));
    match SO3::from_matrix(reflection) {
        Err(e @ LieError::NotARotation { determinant, .. }) => {
            check(determinant == -1.0, || {
                format!("reflection: expected determinant −1, got {determinant}")
            })?;
            let msg = e.to_string();
            check(msg.contains("determinant") && msg.contains("-1"), || {
                format!("error message should name the determinant: {msg}")
            })?;
        }
        other => return Err(format!("reflection: expected NotARotation, got {other:?}").into()),
    }
    let rotation = SO3::exp(DVec3::new(0.3, 0.2, -0.1)).matrix();
    let sheared = rotation * DMat3::from_cols(DVec3::X, DVec3::new(0.01, 1.0, 0.0), DVec3::Z);
    for bad in [sheared, 1.01 * rotation, DMat3::ZERO] {
        let result = SO3::from_matrix(bad);
        check(matches!(result, Err(LieError::NotARotation { .. })), || {
            format!("non-orthogonal {bad}: expected NotARotation, got {result:?}")
        })?;
    }
    if let Err(e) = SO3::from_matrix(sheared) {
        let msg = e.to_string();
        check(msg.contains("orthogonality error"), || {
            format!("error message should name the orthogonality error: {msg}")
        })?;
    }
    let nan = DMat3::from_cols(DVec3::X, DVec3::Y, DVec3::new(0.0, 0.0, f64::NAN));
    let result = SO3::from_matrix(nan);
    check(matches!(result, Err(LieError::NonFinite { .. })), || {
        format!("NaN matrix: expected NonFinite, got {result:?}")
    })
}

#[test]
fn from_matrix_projects_to_nearest_rotation() -> TestResult {
    let r = SO3::exp(DVec3::new(-0.8, 1.9, 0.4));
    // R (I + εS) with S symmetric has orthogonal polar factor exactly R.
    let s = DMat3::from_cols(
        DVec3::new(0.5, 0.2, -0.1),
        DVec3::new(0.2, -0.3, 0.7),
        DVec3::new(-0.1, 0.7, 0.9),
    );
    let noisy = r.matrix() * (DMat3::IDENTITY + 1e-6 * s);
    let projected = SO3::from_matrix(noisy)?;
    check(projected.angle_to(&r) < 1e-14, || {
        format!(
            "projection: expected R, off by {} rad",
            projected.angle_to(&r)
        )
    })?;
    let m = projected.matrix();
    check(max_abs(m.transpose() * m - DMat3::IDENTITY) < 1e-15, || {
        "projected matrix is not orthonormal".to_string()
    })?;
    let exact = SO3::from_matrix(r.matrix())?;
    check(exact.angle_to(&r) < 1e-15, || {
        format!("from_matrix(matrix()): off by {}", exact.angle_to(&r))
    })
}

// ---------------------------------------------------------------- random samples

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn exp_of_log_is_identity_map(r in rotation()) {
        let back = SO3::exp(r.log());
        prop_assert!(back.angle_to(&r) < ROUND_TRIP_TOL,
            "exp(log(R)): expected R, off by {} rad", back.angle_to(&r));
        let m = r.matrix();
        prop_assert!(max_abs(SO3::from_matrix(m).map_err(|e| TestCaseError::fail(e.to_string()))?
            .matrix() - m) < GROUP_TOL, "from_matrix(matrix()) differs");
    }

    #[test]
    fn log_of_exp_is_identity_map(w in rotation_vector(PI - 1e-9)) {
        let back = SO3::exp(w).log();
        prop_assert!((back - w).length() < ROUND_TRIP_TOL,
            "log(exp(w)): expected {}, got {}", w, back);
    }

    #[test]
    fn inverse_and_associativity(a in rotation(), b in rotation(), c in rotation()) {
        let i = a * a.inverse();
        prop_assert!(i.angle_to(&SO3::IDENTITY) < GROUP_TOL,
            "R·R⁻¹: expected identity, off by {}", i.angle_to(&SO3::IDENTITY));
        let left = (a * b) * c;
        let right = a * (b * c);
        prop_assert!(left.angle_to(&right) < GROUP_TOL,
            "(ab)c vs a(bc): off by {}", left.angle_to(&right));
        prop_assert!(max_abs(a.inverse().matrix() - a.matrix().transpose()) < GROUP_TOL,
            "matrix of R⁻¹ should be Rᵀ");
    }

    #[test]
    fn composition_and_action_match_matrices(a in rotation(), b in rotation(), p in vec3(10.0)) {
        let prod = (a * b).matrix();
        let expected = a.matrix() * b.matrix();
        prop_assert!(max_abs(prod - expected) < GROUP_TOL,
            "matrix(ab): expected {}, got {}", expected, prod);
        let m = a.matrix() * p;
        prop_assert!((a.act(p) - m).length() < 10.0 * GROUP_TOL,
            "act(p): expected matrix·p = {}, got {}", m, a.act(p));
        prop_assert!(a * p == a.act(p), "Mul<DVec3> differs from act");
    }

    #[test]
    fn adjoint_conjugates_hat(r in rotation(), w in vec3(10.0)) {
        let lhs = SO3::hat(r.adjoint() * w);
        let rhs = r.matrix() * SO3::hat(w) * r.matrix().transpose();
        prop_assert!(max_abs(lhs - rhs) < 10.0 * GROUP_TOL,
            "(Ad w)^: expected R w^ Rᵀ = {}, got {}", rhs, lhs);
    }

    #[test]
    fn jacobians_match_finite_differences(w in rotation_vector(PI - 1e-3)) {
        let jr = SO3::right_jacobian(w);
        let fd = fd_right_jacobian(w);
        prop_assert!(max_abs(jr - fd) < FD_TOL, "J_r({}): analytic {} vs FD {}", w, jr, fd);
        let jl = SO3::left_jacobian(w);
        let fd = fd_left_jacobian(w);
        prop_assert!(max_abs(jl - fd) < FD_TOL, "J_l({}): analytic {} vs FD {}", w, jl, fd);
    }

    #[test]
    fn jacobian_inverses(w in rotation_vector(PI)) {
        let l = SO3::left_jacobian_inverse(w) * SO3::left_jacobian(w);
        prop_assert!(max_abs(l - DMat3::IDENTITY) < 10.0 * GROUP_TOL,
            "J_l⁻¹ J_l: expected I, got {}", l);
        let r = SO3::right_jacobian_inverse(w) * SO3::right_jacobian(w);
        prop_assert!(max_abs(r - DMat3::IDENTITY) < 10.0 * GROUP_TOL,
            "J_r⁻¹ J_r: expected I, got {}", r);
        let series = left_jacobian_series(w);
        prop_assert!(max_abs(SO3::left_jacobian(w) - series) < SERIES_TOL,
            "J_l: closed form differs from series {}", series);
    }

    #[test]
    fn interpolation_endpoints_and_midpoint(a in rotation(), b in rotation()) {
        prop_assert!(a.interpolate(&b, 0.0).angle_to(&a) < INTERP_TOL,
            "interpolate(t = 0) should be the start");
        prop_assert!(a.interpolate(&b, 1.0).angle_to(&b) < INTERP_TOL,
            "interpolate(t = 1) should be the end, off by {}",
            a.interpolate(&b, 1.0).angle_to(&b));
        let mid = a.interpolate(&b, 0.5);
        let (d0, d1, total) = (a.angle_to(&mid), mid.angle_to(&b), a.angle_to(&b));
        prop_assert!((d0 - d1).abs() < INTERP_TOL && (d0 - total / 2.0).abs() < INTERP_TOL,
            "midpoint distances {} and {}, expected both {}", d0, d1, total / 2.0);
    }

    #[test]
    fn euler_round_trip(yaw in -PI..PI, pitch in (-FRAC_PI_2 + 0.01)..(FRAC_PI_2 - 0.01),
                        roll in -PI..PI) {
        let r = SO3::from_euler_zyx(yaw, pitch, roll);
        let (y2, p2, r2) = r.to_euler_zyx();
        prop_assert!(angle_gap(yaw, y2) < EULER_TOL && (pitch - p2).abs() < EULER_TOL
            && angle_gap(roll, r2) < EULER_TOL,
            "Euler round trip: expected ({}, {}, {}), got ({}, {}, {})",
            yaw, pitch, roll, y2, p2, r2);
        let explicit = rz(yaw) * ry(pitch) * rx(roll);
        prop_assert!(max_abs(r.matrix() - explicit) < GROUP_TOL,
            "from_euler_zyx differs from Rz·Ry·Rx");
    }

    #[test]
    fn quaternion_round_trip(r in rotation(), p in vec3(10.0)) {
        let q = r.to_quat();
        prop_assert!((q.length() - 1.0).abs() < 1e-15, "to_quat not unit: {}", q.length());
        let back = SO3::from_quat(q).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(back.angle_to(&r) < 1e-15, "from_quat(to_quat(R)) should be R");
        prop_assert!((q * p - r.act(p)).length() < 10.0 * GROUP_TOL, "DQuat action differs");
    }
}
