//! A small dense Levenberg-Marquardt in f64: forward-difference Jacobian, normal equations
//! with Marquardt's diagonal scaling, Cholesky, and box bounds by projection (a step that
//! leaves the box is clipped to it; a step whose residuals cannot be computed, such as one
//! that moves a sample outside the model's validity region, is rejected like a step that
//! raises the cost).

// Validity tests are written `!(a > b)`: a NaN fails them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

/// A least-squares problem: `residuals(p, out)` fills `out` (length `len`) and returns
/// `false` where the parameters are invalid (no residuals).
pub(crate) struct Problem<'a> {
    /// Number of residuals.
    pub len: usize,
    /// The residual function.
    pub residuals: &'a dyn Fn(&[f64], &mut [f64]) -> bool,
    /// Lower bounds (may be -inf).
    pub lo: Vec<f64>,
    /// Upper bounds (may be +inf).
    pub hi: Vec<f64>,
    /// A typical magnitude per parameter, for the finite-difference step.
    pub typical: Vec<f64>,
}

/// The result of [`minimize`].
#[derive(Debug, Clone)]
pub(crate) struct Solution {
    /// The parameters.
    pub p: Vec<f64>,
    /// Half the sum of squared residuals there.
    pub cost: f64,
}

/// A step that lowers the cost by less than this fraction ends the run (the RMS then moves
/// by less than half of it).
const REL_TOL: f64 = 1e-10;

/// Relative step of the forward differences (about the square root of f64's epsilon).
const FD_STEP: f64 = 1.5e-8;

fn half_sq(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// Minimises half the sum of squared residuals from `p0` (which must be valid), at most
/// `max_iter` Jacobians. Returns `None` when `p0` itself has no residuals.
pub(crate) fn minimize(prob: &Problem<'_>, p0: &[f64], max_iter: usize) -> Option<Solution> {
    let n = p0.len();
    let m = prob.len;
    let mut p: Vec<f64> = p0
        .iter()
        .enumerate()
        .map(|(j, &v)| v.clamp(prob.lo[j], prob.hi[j]))
        .collect();
    let mut r = vec![0.0; m];
    if !(prob.residuals)(&p, &mut r) {
        return None;
    }
    let mut cost = half_sq(&r);
    let mut jac = vec![0.0; n * m];
    let mut trial = vec![0.0; m];
    let mut lambda = 1e-3;
    let mut iterations = 0;
    while iterations < max_iter && cost > 0.0 {
        iterations += 1;
        // Forward differences (backward where the forward point is invalid or out of bounds).
        for j in 0..n {
            let h0 = FD_STEP * p[j].abs().max(prob.typical[j]);
            let mut pj = p.clone();
            let col = &mut jac[j * m..(j + 1) * m];
            let mut done = false;
            for h in [h0, -h0] {
                let v = p[j] + h;
                if v < prob.lo[j] || v > prob.hi[j] {
                    continue;
                }
                pj[j] = v;
                let h = v - p[j];
                if (prob.residuals)(&pj, col) {
                    col.iter_mut()
                        .zip(&r)
                        .for_each(|(c, ri)| *c = (*c - ri) / h);
                    done = true;
                    break;
                }
            }
            if !done {
                col.iter_mut().for_each(|c| *c = 0.0);
            }
        }
        // Normal equations.
        let mut a = vec![0.0; n * n];
        let mut g = vec![0.0; n];
        for i in 0..n {
            let ci = &jac[i * m..(i + 1) * m];
            g[i] = ci.iter().zip(&r).map(|(a, b)| a * b).sum();
            for k in 0..=i {
                let ck = &jac[k * m..(k + 1) * m];
                let v: f64 = ci.iter().zip(ck).map(|(a, b)| a * b).sum();
                a[i * n + k] = v;
                a[k * n + i] = v;
            }
        }
        let gmax = g
            .iter()
            .enumerate()
            .map(|(j, v)| (v * prob.typical[j]).abs())
            .fold(0.0, f64::max);
        if gmax == 0.0 {
            break;
        }
        // Damped steps until one lowers the cost (or the damping gives up).
        let mut improved = false;
        let mut converged = false;
        while lambda < 1e16 {
            let mut damped = a.clone();
            for j in 0..n {
                let d = a[j * n + j];
                damped[j * n + j] = d + lambda * if d > 0.0 { d } else { 1.0 };
            }
            let Some(step) = cholesky_solve(&damped, &g, n) else {
                lambda *= 10.0;
                continue;
            };
            let pn: Vec<f64> = p
                .iter()
                .zip(&step)
                .enumerate()
                .map(|(j, (v, s))| (v - s).clamp(prob.lo[j], prob.hi[j]))
                .collect();
            let small = pn
                .iter()
                .zip(&p)
                .enumerate()
                .all(|(j, (a, b))| (a - b).abs() <= 1e-15 * (b.abs() + prob.typical[j]));
            if small {
                converged = true;
                break;
            }
            if (prob.residuals)(&pn, &mut trial) {
                let c = half_sq(&trial);
                if c < cost {
                    let rel = (cost - c) / cost;
                    p = pn;
                    std::mem::swap(&mut r, &mut trial);
                    cost = c;
                    lambda = (lambda / 3.0).max(1e-12);
                    improved = true;
                    converged = rel < REL_TOL;
                    break;
                }
            }
            lambda *= 10.0;
        }
        if !improved || converged {
            break;
        }
    }
    Some(Solution { p, cost })
}

/// Solves `a x = b` for a symmetric positive definite `a` (n x n, row-major) by Cholesky;
/// `None` when `a` is not positive definite.
pub(crate) fn cholesky_solve(a: &[f64], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum();
            if i == j {
                let d = a[i * n + i] - s;
                if !(d > 0.0 && d.is_finite()) {
                    return None;
                }
                l[i * n + i] = d.sqrt();
            } else {
                l[i * n + j] = (a[i * n + j] - s) / l[j * n + j];
            }
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let s: f64 = (0..i).map(|k| l[i * n + k] * y[k]).sum();
        y[i] = (b[i] - s) / l[i * n + i];
    }
    let mut x = vec![0.0; n];
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|k| l[k * n + i] * x[k]).sum();
        x[i] = (y[i] - s) / l[i * n + i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Linear least squares `min |A x - b|` by the normal equations, `rows` holding the rows of
/// `A` (each of length `n`), columns scaled to unit norm first. `None` if rank-deficient.
pub(crate) fn linear_lsq(rows: &[Vec<f64>], b: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut scale = vec![0.0; n];
    for row in rows {
        for (s, v) in scale.iter_mut().zip(row) {
            *s += v * v;
        }
    }
    if scale.iter().any(|s| !(*s > 0.0)) {
        return None;
    }
    scale.iter_mut().for_each(|s| *s = s.sqrt());
    let mut a = vec![0.0; n * n];
    let mut g = vec![0.0; n];
    for (row, bi) in rows.iter().zip(b) {
        for i in 0..n {
            let ri = row[i] / scale[i];
            g[i] += ri * bi;
            for k in 0..n {
                a[i * n + k] += ri * row[k] / scale[k];
            }
        }
    }
    let x = cholesky_solve(&a, &g, n)?;
    Some(x.iter().zip(&scale).map(|(x, s)| x / s).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_an_exponential_to_the_last_digits() {
        let t: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = t.iter().map(|t| 2.5 * (-0.7 * t).exp() + 0.3).collect();
        let f = |p: &[f64], out: &mut [f64]| {
            for ((o, t), y) in out.iter_mut().zip(&t).zip(&y) {
                *o = p[0] * (p[1] * t).exp() + p[2] - y;
            }
            true
        };
        let prob = Problem {
            len: t.len(),
            residuals: &f,
            lo: vec![f64::NEG_INFINITY; 3],
            hi: vec![f64::INFINITY; 3],
            typical: vec![1.0; 3],
        };
        let s = minimize(&prob, &[1.0, -0.1, 0.0], 200).expect("valid start");
        for (a, b) in s.p.iter().zip([2.5, -0.7, 0.3]) {
            assert!((a - b).abs() < 1e-10, "{:?}", s.p);
        }
    }

    #[test]
    fn bounds_hold_and_invalid_steps_are_rejected() {
        // min (p - 3)^2 with p <= 2, and no residuals past 2.5: the bound wins.
        let f = |p: &[f64], out: &mut [f64]| {
            out[0] = p[0] - 3.0;
            p[0] <= 2.5
        };
        let prob = Problem {
            len: 1,
            residuals: &f,
            lo: vec![0.0],
            hi: vec![2.0],
            typical: vec![1.0],
        };
        let s = minimize(&prob, &[0.5], 50).expect("valid start");
        assert_eq!(s.p[0], 2.0);
    }

    #[test]
    fn linear_least_squares_solves_a_line() {
        let rows: Vec<Vec<f64>> = (0..10).map(|i| vec![1.0, i as f64]).collect();
        let b: Vec<f64> = (0..10).map(|i| 3.0 - 2.0 * i as f64).collect();
        let x = linear_lsq(&rows, &b, 2).expect("full rank");
        assert!((x[0] - 3.0).abs() < 1e-12 && (x[1] + 2.0).abs() < 1e-12);
        assert!(linear_lsq(&[vec![1.0, 0.0]], &[1.0], 2).is_none());
    }
}
