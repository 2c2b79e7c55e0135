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

/// `aᵀ`.
pub fn transpose(a: &M2) -> M2 {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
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
