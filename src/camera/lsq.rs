//! Small dense least squares (Householder QR) for polynomial fits.

/// Columns whose Householder pivot falls below this fraction of the column's norm are treated
/// as rank-deficient (f64 QR loses about this much to rounding in a 30-column Vandermonde).
const RANK_TOL: f64 = 1e-13;

/// Least-squares fit of `y ≈ sum_k p_k x^k`, k = 0..=degree; coefficients in ascending order.
///
/// Columns are scaled to unit norm before a Householder QR, which keeps the residual
/// backward-stable even where the monomial basis is badly conditioned. Returns `None` when the
/// system is rank-deficient (fewer distinct samples than coefficients).
pub(crate) fn polyfit(x: &[f64], y: &[f64], degree: usize) -> Option<Vec<f64>> {
    let m = x.len();
    let n = degree + 1;
    if m < n || y.len() != m {
        return None;
    }
    // Column-major Vandermonde matrix.
    let mut a = vec![0.0; m * n];
    for (i, &xi) in x.iter().enumerate() {
        let mut p = 1.0;
        for j in 0..n {
            a[j * m + i] = p;
            p *= xi;
        }
    }
    let mut scale = vec![1.0; n];
    for (j, s) in scale.iter_mut().enumerate() {
        let col = &mut a[j * m..(j + 1) * m];
        let norm = col.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm == 0.0 || !norm.is_finite() {
            return None;
        }
        col.iter_mut().for_each(|v| *v /= norm);
        *s = norm;
    }
    let mut b = y.to_vec();
    for k in 0..n {
        // Householder reflector for column k, rows k..m.
        let norm = (k..m).map(|i| a[k * m + i].powi(2)).sum::<f64>().sqrt();
        if norm <= RANK_TOL {
            return None;
        }
        let alpha = if a[k * m + k] > 0.0 { -norm } else { norm };
        let mut v: Vec<f64> = (k..m).map(|i| a[k * m + i]).collect();
        v[0] -= alpha;
        let vnorm2: f64 = v.iter().map(|x| x * x).sum();
        if vnorm2 == 0.0 {
            continue;
        }
        let reflect = |col: &mut [f64]| {
            let dot: f64 = v.iter().zip(&col[k..]).map(|(a, b)| a * b).sum();
            let f = 2.0 * dot / vnorm2;
            col[k..].iter_mut().zip(&v).for_each(|(c, vi)| *c -= f * vi);
        };
        for j in k..n {
            reflect(&mut a[j * m..(j + 1) * m]);
        }
        reflect(&mut b);
    }
    // Back substitution R p = Qᵀ b.
    let mut p = vec![0.0; n];
    for k in (0..n).rev() {
        let s: f64 = (k + 1..n).map(|j| a[j * m + k] * p[j]).sum();
        p[k] = (b[k] - s) / a[k * m + k];
    }
    p.iter_mut().zip(&scale).for_each(|(pk, s)| *pk /= s);
    p.iter().all(|v| v.is_finite()).then_some(p)
}

#[cfg(test)]
mod tests {
    use super::polyfit;

    #[test]
    fn recovers_an_exact_polynomial() {
        let x: Vec<f64> = (0..200).map(|i| -1.5 + i as f64 * 0.011).collect();
        let truth = [3.0, -2.0, 0.5, 0.25, -0.125];
        let y: Vec<f64> = x
            .iter()
            .map(|&t| truth.iter().rev().fold(0.0, |acc, c| acc * t + c))
            .collect();
        let p = polyfit(&x, &y, 4).expect("full rank");
        for (a, b) in p.iter().zip(truth) {
            assert!((a - b).abs() < 1e-10, "fitted {p:?}, expected {truth:?}");
        }
    }

    #[test]
    fn rank_deficient_is_none() {
        assert!(polyfit(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0], 2).is_none());
        assert!(polyfit(&[1.0], &[1.0], 3).is_none());
    }
}
