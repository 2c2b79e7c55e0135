//! 2×2 matrix helpers for per-axis design and checks.

/// A 2×2 matrix, row major.
pub type M2 = [[f64; 2]; 2];

/// `a·b`.
pub fn mul(a: &M2, b: &M2) -> M2 {
    [
        [a[0][0] * b[0][0] + a[0][1] * b[1][0], a[0][0] * b[0][1] + a[0][1] * b[1][1]],
        [a[1][0] * b[0][0] + a[1][1] * b[1][0], a[1][0] * b[0][1] + a[1][1] * b[1][1]],
    ]
}

/// Eigenvalues of a real 2×2 matrix as `(re, im)` pairs.
pub fn eigenvalues(a: &M2) -> [(f64, f64); 2] {
    let tr = a[0][0] + a[1][1];
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    let disc = tr * tr / 4.0 - det;
    if disc >= 0.0 {
        let s = libm::sqrt(disc);
        [(tr / 2.0 + s, 0.0), (tr / 2.0 - s, 0.0)]
    } else {
        let s = libm::sqrt(-disc);
        [(tr / 2.0, s), (tr / 2.0, -s)]
    }
}

/// Spectral radius: the largest eigenvalue modulus.
pub fn spectral_radius(a: &M2) -> f64 {
    let e = eigenvalues(a);
    libm::hypot(e[0].0, e[0].1).max(libm::hypot(e[1].0, e[1].1))
}

/// An `N×N` matrix, row major.
pub type Mat<const N: usize> = [[f64; N]; N];

/// `a·b` for `N×N` matrices.
pub(crate) fn mat_mul<const N: usize>(a: &Mat<N>, b: &Mat<N>) -> Mat<N> {
    let mut c = [[0.0; N]; N];
    for i in 0..N {
        for k in 0..N {
            let aik = a[i][k];
            for j in 0..N {
                c[i][j] += aik * b[k][j];
            }
        }
    }
    c
}

/// `aᵀ`.
pub(crate) fn mat_transpose<const N: usize>(a: &Mat<N>) -> Mat<N> {
    let mut t = [[0.0; N]; N];
    for (i, row) in a.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            t[j][i] = *v;
        }
    }
    t
}

/// `a + b`.
pub(crate) fn mat_add<const N: usize>(a: &Mat<N>, b: &Mat<N>) -> Mat<N> {
    core::array::from_fn(|i| core::array::from_fn(|j| a[i][j] + b[i][j]))
}

/// The identity.
pub(crate) fn identity<const N: usize>() -> Mat<N> {
    core::array::from_fn(|i| core::array::from_fn(|j| if i == j { 1.0 } else { 0.0 }))
}

/// `a⁻¹` by Gauss–Jordan elimination with partial pivoting; `None` when `a` is singular to
/// working precision.
pub(crate) fn mat_inverse<const N: usize>(a: &Mat<N>) -> Option<Mat<N>> {
    let mut m = *a;
    let mut inv = identity::<N>();
    let scale = a.iter().flatten().fold(0.0f64, |s, v| s.max(libm::fabs(*v)));
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    for col in 0..N {
        let mut pivot = col;
        for r in col + 1..N {
            if libm::fabs(m[r][col]) > libm::fabs(m[pivot][col]) {
                pivot = r;
            }
        }
        if libm::fabs(m[pivot][col]) <= 1e-14 * scale {
            return None;
        }
        m.swap(col, pivot);
        inv.swap(col, pivot);
        let p = m[col][col];
        for j in 0..N {
            m[col][j] /= p;
            inv[col][j] /= p;
        }
        for r in 0..N {
            if r != col {
                let f = m[r][col];
                if f != 0.0 {
                    for j in 0..N {
                        m[r][j] -= f * m[col][j];
                        inv[r][j] -= f * inv[col][j];
                    }
                }
            }
        }
    }
    Some(inv)
}

/// The matrix exponential `exp(a)` by scaling and squaring with a Taylor series of 18 terms
/// (the norm is first scaled below 0.5, where the series is exact to rounding).
pub fn expm<const N: usize>(a: &Mat<N>) -> Mat<N> {
    let norm = a.iter().map(|r| r.iter().map(|v| libm::fabs(*v)).sum::<f64>()).fold(0.0, f64::max);
    let mut squarings = 0;
    let mut s = 1.0;
    while norm * s > 0.5 && squarings < 60 {
        s *= 0.5;
        squarings += 1;
    }
    let scaled: Mat<N> = core::array::from_fn(|i| core::array::from_fn(|j| a[i][j] * s));
    let mut sum = identity::<N>();
    let mut term = identity::<N>();
    for k in 1..=18 {
        term = mat_mul(&term, &scaled);
        let inv = 1.0 / k as f64;
        for row in term.iter_mut() {
            for v in row.iter_mut() {
                *v *= inv;
            }
        }
        sum = mat_add(&sum, &term);
    }
    for _ in 0..squarings {
        sum = mat_mul(&sum, &sum);
    }
    sum
}

/// Spectral radius of `m` by `‖mⁿ‖^(1/n)` for `n = 2¹⁴` (an upper bound that tends to it; the
/// excess is `C^(1/n)` for a constant `C` of the matrix, a fraction of a percent here).
pub fn spectral_radius_bound<const N: usize>(m: &Mat<N>) -> f64 {
    const SQUARINGS: u32 = 14;
    let mut m = *m;
    let mut log_scale = 0.0;
    for _ in 0..SQUARINGS {
        m = mat_mul(&m, &m);
        let norm = m.iter().flatten().fold(0.0f64, |s, v| s.max(libm::fabs(*v)));
        if !(norm > 0.0 && norm.is_finite()) {
            return if norm == 0.0 { 0.0 } else { f64::INFINITY };
        }
        for row in m.iter_mut() {
            for v in row.iter_mut() {
                *v /= norm;
            }
        }
        log_scale = 2.0 * log_scale + libm::log(norm);
    }
    libm::exp(log_scale / (1u64 << SQUARINGS) as f64)
}
