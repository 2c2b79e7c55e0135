//! Least squares for the small regressions of `identify`: column scaling, the normal equations
//! and their eigen-decomposition (cyclic Jacobi), which gives the solution, the condition number
//! and, when it is bad, the direction in parameter space the data do not see.

/// A solved least-squares problem `A·θ ≈ b`.
#[derive(Clone, Debug)]
pub struct Solution {
    /// `θ`.
    pub theta: Vec<f64>,
    /// `(AᵀA)⁻¹` (unscaled).
    pub inv: Vec<Vec<f64>>,
    /// Residuals `b − A·θ`, one per row.
    pub residuals: Vec<f64>,
    /// Condition number of `A` with unit-norm columns.
    pub condition: f64,
    /// The unit-norm-column direction of the smallest singular value.
    pub weakest: Vec<f64>,
}

/// Eigenvalues and eigenvectors (columns of the second) of a symmetric matrix, by cyclic Jacobi.
pub fn symmetric_eigen(a: &[Vec<f64>]) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = a.len();
    let mut m: Vec<Vec<f64>> = a.to_vec();
    let mut v = vec![vec![0.0; n]; n];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i][j] * m[i][j])
            .sum();
        let diag: f64 = (0..n).map(|i| m[i][i] * m[i][i]).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if m[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (m[q][q] - m[p][p]) / (2.0 * m[p][q]);
                let t = theta.signum().max(0.0) * 2.0 - 1.0;
                let t = t / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..n {
                    let (mkp, mkq) = (m[k][p], m[k][q]);
                    m[k][p] = c * mkp - s * mkq;
                    m[k][q] = s * mkp + c * mkq;
                }
                for k in 0..n {
                    let (mpk, mqk) = (m[p][k], m[q][k]);
                    m[p][k] = c * mpk - s * mqk;
                    m[q][k] = s * mpk + c * mqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| m[i][i]).collect(), v)
}

/// Solves `min |A·θ − b|` for rows `a` (each of the same length `n`); `None` when a column is all
/// zero or a value is not finite.
pub fn least_squares(a: &[Vec<f64>], b: &[f64]) -> Option<Solution> {
    let n = a.first()?.len();
    if n == 0 || a.len() < n || a.len() != b.len() {
        return None;
    }
    let mut norm = vec![0.0; n];
    for row in a {
        for (j, x) in row.iter().enumerate() {
            norm[j] += x * x;
        }
    }
    let norm: Vec<f64> = norm.iter().map(|s| s.sqrt()).collect();
    if norm.iter().any(|s| !(s.is_finite() && *s > 0.0)) || b.iter().any(|x| !x.is_finite()) {
        return None;
    }
    // Normal equations of the column-scaled matrix.
    let mut g = vec![vec![0.0; n]; n];
    let mut h = vec![0.0; n];
    for (row, bi) in a.iter().zip(b) {
        for i in 0..n {
            let ri = row[i] / norm[i];
            h[i] += ri * bi;
            for j in i..n {
                g[i][j] += ri * row[j] / norm[j];
            }
        }
    }
    for i in 0..n {
        for j in 0..i {
            g[i][j] = g[j][i];
        }
    }
    let (lambda, vecs) = symmetric_eigen(&g);
    let max = lambda.iter().copied().fold(0.0, f64::max);
    let (kmin, min) =
        lambda
            .iter()
            .copied()
            .enumerate()
            .fold((0, f64::INFINITY), |b, (k, l)| if l < b.1 { (k, l) } else { b });
    if max.is_nan() || max <= 0.0 {
        return None;
    }
    let condition = if min > 0.0 { (max / min).sqrt() } else { f64::INFINITY };
    let weakest: Vec<f64> = (0..n).map(|i| vecs[i][kmin]).collect();
    // (GᵀG)⁻¹ in the scaled coordinates, from the eigen-decomposition; tiny eigenvalues are
    // dropped (the condition number reports them).
    let floor = max * 1e-14;
    let mut ginv = vec![vec![0.0; n]; n];
    for k in 0..n {
        if lambda[k] <= floor {
            continue;
        }
        for i in 0..n {
            for j in 0..n {
                ginv[i][j] += vecs[i][k] * vecs[j][k] / lambda[k];
            }
        }
    }
    let theta_s: Vec<f64> = (0..n).map(|i| (0..n).map(|j| ginv[i][j] * h[j]).sum()).collect();
    let theta: Vec<f64> = theta_s.iter().zip(&norm).map(|(t, s)| t / s).collect();
    let inv: Vec<Vec<f64>> =
        (0..n).map(|i| (0..n).map(|j| ginv[i][j] / (norm[i] * norm[j])).collect()).collect();
    let residuals: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(row, bi)| bi - row.iter().zip(&theta).map(|(x, t)| x * t).sum::<f64>())
        .collect();
    if theta.iter().any(|t| !t.is_finite()) {
        return None;
    }
    Some(Solution { theta, inv, residuals, condition, weakest })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_of_a_known_matrix() {
        let a = vec![vec![2.0, 1.0, 0.0], vec![1.0, 2.0, 0.0], vec![0.0, 0.0, 5.0]];
        let (mut l, _) = symmetric_eigen(&a);
        l.sort_by(|a, b| a.total_cmp(b));
        for (x, y) in l.iter().zip([1.0, 3.0, 5.0]) {
            assert!((x - y).abs() < 1e-12, "{l:?}");
        }
    }

    #[test]
    fn recovers_an_exact_fit_and_flags_collinear_columns() {
        let rows: Vec<Vec<f64>> = (0..20).map(|i| vec![1.0, i as f64, (i * i) as f64 * 1e3]).collect();
        let b: Vec<f64> = rows.iter().map(|r| 2.0 * r[0] - 3.0 * r[1] + 0.5e-3 * r[2]).collect();
        let s = least_squares(&rows, &b).unwrap();
        for (x, y) in s.theta.iter().zip([2.0, -3.0, 0.5e-3]) {
            assert!((x - y).abs() < 1e-8 * y.abs().max(1.0), "{:?}", s.theta);
        }
        assert!(s.condition < 1e3);
        let rows: Vec<Vec<f64>> = (0..20).map(|i| vec![i as f64, 2.0 * i as f64 + 1e-9, 1.0]).collect();
        let s = least_squares(&rows, &b).unwrap();
        assert!(s.condition > 1e6, "{}", s.condition);
        assert!(s.weakest[0].abs() > 0.3 && s.weakest[1].abs() > 0.3);
    }
}
