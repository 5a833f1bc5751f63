//! Shared support of the Lie group tests (tests/lie_so3.rs, lie_se3.rs, lie_sim3.rs,
//! lie_frames.rs): the check helper, matrix comparisons and the proptest strategies for
//! rotations, rotation vectors and points. Tolerances stay in each test file.
#![allow(dead_code)]

use std::error::Error;

use glam::{DMat3, DMat4, DQuat, DVec3};
use omniwarp::lie::SO3;
use proptest::prelude::*;

pub type TestResult = Result<(), Box<dyn Error>>;

/// `Ok(())` when `ok`, else the error message `what()`.
pub fn check(ok: bool, what: impl FnOnce() -> String) -> TestResult {
    if ok {
        Ok(())
    } else {
        Err(what().into())
    }
}

/// Largest |entry| of a 3 × 3 matrix.
pub fn max_abs(m: DMat3) -> f64 {
    m.to_cols_array()
        .iter()
        .fold(0.0, |acc, x| acc.max(x.abs()))
}

/// Largest |entry| of a 4 × 4 matrix.
pub fn max_abs4(m: DMat4) -> f64 {
    m.to_cols_array()
        .iter()
        .fold(0.0, |acc, x| acc.max(x.abs()))
}

/// `m · x` for an N × N matrix given as rows (the 6 × 6 and 7 × 7 adjoints).
pub fn mat_vec<const N: usize>(m: &[[f64; N]; N], x: &[f64; N]) -> [f64; N] {
    let mut out = [0.0; N];
    for (o, row) in out.iter_mut().zip(m.iter()) {
        *o = row.iter().zip(x.iter()).map(|(a, b)| a * b).sum();
    }
    out
}

/// Unit vectors (the x axis for the rare draw too short to normalise).
pub fn unit_axis() -> impl Strategy<Value = DVec3> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_map(|(x, y, z)| {
        let v = DVec3::new(x, y, z);
        if v.length() > 1e-3 {
            v.normalize()
        } else {
            DVec3::X
        }
    })
}

/// Rotation vectors with angle uniform in [0, max_angle).
pub fn rotation_vector(max_angle: f64) -> impl Strategy<Value = DVec3> {
    (unit_axis(), 0.0..max_angle).prop_map(|(a, t)| a * t)
}

/// Points with coordinates uniform in [−r, r).
pub fn vec3(r: f64) -> impl Strategy<Value = DVec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

/// Rotations from normalised random quaternions (those shorter than 0.1 are rejected).
pub fn rotation() -> impl Strategy<Value = SO3> {
    (-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64).prop_filter_map(
        "quaternion too short",
        |(x, y, z, w)| {
            let q = DQuat::from_xyzw(x, y, z, w);
            (q.length() > 0.1).then(|| SO3::from_quat(q).ok()).flatten()
        },
    )
}
