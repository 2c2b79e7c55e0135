//! Design checks (section 4) and gain design for another crane.
//!
//! The closed loop is stable when `A − BK` (tracking error (47)), `A − LC` (estimation error (46))
//! and `A − BK − LC` (controller error (49)) have their eigenvalues inside the unit circle, and the
//! swing dynamics are output strictly passive when `k_θ ≥ 1.5·|l̇|max` (43).
//!
//! Gains for a new crane: discrete pole placement per axis in closed form (the 2×2 Ackermann
//! formula), or discrete LQR from the Riccati equation solved by doubling ([`dare`], which the LQR
//! method of [`crate::lqr`] uses too).

use crate::linalg::{
    eigenvalues, identity, mat_add, mat_inverse, mat_mul, mat_transpose, spectral_radius, Mat, M2,
};
use crate::model::AxisModel;

/// A pair of discrete poles, given as the coefficients of `z² + c1·z + c0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poles {
    /// `c1` [-].
    pub c1: f64,
    /// `c0` [-].
    pub c0: f64,
}

impl Poles {
    /// Two real poles `p1, p2`.
    pub fn real(p1: f64, p2: f64) -> Self {
        Poles { c1: -(p1 + p2), c0: p1 * p2 }
    }
    /// A complex pair `r·e^(±jφ)`.
    pub fn complex(radius: f64, angle: f64) -> Self {
        Poles { c1: -2.0 * radius * libm::cos(angle), c0: radius * radius }
    }
    /// The continuous pair of natural frequency `ω_n` [rad/s] and damping ratio `ζ` mapped by
    /// `z = e^(s·Ts)`.
    pub fn from_bandwidth(omega_n: f64, zeta: f64, ts: f64) -> Self {
        if zeta >= 1.0 {
            let s = omega_n * libm::sqrt(zeta * zeta - 1.0);
            let (s1, s2) = (-zeta * omega_n + s, -zeta * omega_n - s);
            Poles::real(libm::exp(s1 * ts), libm::exp(s2 * ts))
        } else {
            let wd = omega_n * libm::sqrt(1.0 - zeta * zeta);
            Poles::complex(libm::exp(-zeta * omega_n * ts), wd * ts)
        }
    }
    /// The two poles as `(re, im)`.
    pub fn roots(&self) -> [(f64, f64); 2] {
        eigenvalues(&[[0.0, 1.0], [-self.c0, -self.c1]])
    }
}

/// Feedback gain `K = [k1, k2]` placing the eigenvalues of `A − BK` at `poles`.
///
/// `det(zI − A + BK) = z² − (1 + a1 − b1·k2)·z + a1 − b1·k2 + Ts·b1·k1`.
pub fn place_feedback(m: &AxisModel, poles: Poles) -> [f64; 2] {
    let k2 = (1.0 + m.a1 + poles.c1) / m.b1;
    let k1 = (poles.c0 - m.a1 + m.b1 * k2) / (m.ts * m.b1);
    [k1, k2]
}

/// Observer gain `L = [l1, l2]ᵀ` placing the eigenvalues of `A − LC` at `poles`.
///
/// `det(zI − A + LC) = z² − (1 − l1 + a1)·z + a1·(1 − l1) + Ts·l2`.
pub fn place_observer(m: &AxisModel, poles: Poles) -> [f64; 2] {
    let l1 = 1.0 + m.a1 + poles.c1;
    let l2 = (poles.c0 - m.a1 * (1.0 - l1)) / m.ts;
    [l1, l2]
}

/// Discrete LQR gain minimising `Σ xᵀQx + r·u²` for one axis: `K = (r + BᵀPB)⁻¹·BᵀPA` with `P`
/// from [`dare`]. `None` when `Q` is not symmetric positive semi-definite, `r ≤ 0`, or the
/// Riccati equation has no stabilising solution.
pub fn dlqr(m: &AxisModel, q: M2, r: f64) -> Option<[f64; 2]> {
    let psd =
        q[0][0] >= 0.0 && q[1][1] >= 0.0 && q[0][1] == q[1][0] && q[0][0] * q[1][1] >= q[0][1] * q[0][1];
    if !psd || r.is_nan() || r <= 0.0 {
        return None;
    }
    let (a, b) = (m.a(), m.b());
    lqr_gain(&a, &b, &dare(&a, &b, &q, r)?, r)
}

/// The stabilising solution `P` of the discrete algebraic Riccati equation of a single-input
/// system, `P = Q + AᵀPA − AᵀPB·(r + BᵀPB)⁻¹·BᵀPA`, by the structure-preserving doubling
/// algorithm (quadratic convergence, at most 100 doublings). `None` when it does not converge
/// (the pair not stabilisable).
pub fn dare<const N: usize>(a: &Mat<N>, b: &[f64; N], q: &Mat<N>, r: f64) -> Option<Mat<N>> {
    let mut ak = *a;
    let mut g: Mat<N> = core::array::from_fn(|i| core::array::from_fn(|j| b[i] * b[j] / r));
    let mut h = *q;
    let eye: Mat<N> = identity();
    for _ in 0..100 {
        let w = mat_inverse(&mat_add(&eye, &mat_mul(&g, &h)))?;
        let wa = mat_mul(&w, &ak);
        let at = mat_transpose(&ak);
        let a_next = mat_mul(&ak, &wa);
        let g_next = mat_add(&g, &mat_mul(&mat_mul(&ak, &mat_mul(&w, &g)), &at));
        let h_next = mat_add(&h, &mat_mul(&mat_mul(&at, &h), &wa));
        let (mut diff, mut size) = (0.0f64, 0.0f64);
        for i in 0..N {
            for j in 0..N {
                diff = diff.max(libm::fabs(h_next[i][j] - h[i][j]));
                size = size.max(libm::fabs(h_next[i][j]));
            }
        }
        (ak, g, h) = (a_next, g_next, h_next);
        if !size.is_finite() {
            return None;
        }
        if diff <= 1e-13 * size {
            // Symmetrised against rounding.
            return Some(core::array::from_fn(|i| core::array::from_fn(|j| 0.5 * (h[i][j] + h[j][i]))));
        }
    }
    None
}

/// `K = (r + BᵀPB)⁻¹·BᵀPA` of a single-input system for the Riccati solution `p`; `None` if not
/// finite.
pub fn lqr_gain<const N: usize>(a: &Mat<N>, b: &[f64; N], p: &Mat<N>, r: f64) -> Option<[f64; N]> {
    let pb: [f64; N] = core::array::from_fn(|i| (0..N).map(|j| p[i][j] * b[j]).sum());
    let denom = r + (0..N).map(|i| b[i] * pb[i]).sum::<f64>();
    let k: [f64; N] = core::array::from_fn(|j| (0..N).map(|i| pb[i] * a[i][j]).sum::<f64>() / denom);
    k.iter().all(|v| v.is_finite()).then_some(k)
}

/// `A − BK` of one axis.
pub fn tracking_matrix(m: &AxisModel, k: [f64; 2]) -> M2 {
    [[1.0, m.ts], [-m.b1 * k[0], m.a1 - m.b1 * k[1]]]
}

/// `A − LC` of one axis.
pub fn estimation_matrix(m: &AxisModel, l: [f64; 2]) -> M2 {
    [[1.0 - l[0], m.ts], [-l[1], m.a1]]
}

/// `A − BK − LC` of one axis.
pub fn controller_error_matrix(m: &AxisModel, k: [f64; 2], l: [f64; 2]) -> M2 {
    [[1.0 - l[0], m.ts], [-m.b1 * k[0] - l[1], m.a1 - m.b1 * k[1]]]
}

/// Spectral radii of one axis' error dynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisCheck {
    /// `ρ(A − BK)`, tracking error (47).
    pub tracking: f64,
    /// `ρ(A − LC)`, estimation error (46).
    pub estimation: f64,
    /// `ρ(A − BK − LC)`, controller error (49).
    pub controller_error: f64,
    /// Eigenvalues of `A − BK` as `(re, im)`.
    pub tracking_poles: [(f64, f64); 2],
    /// Eigenvalues of `A − LC` as `(re, im)`.
    pub estimation_poles: [(f64, f64); 2],
}

impl AxisCheck {
    /// Checks one axis with gains `K`, `L`.
    pub fn of(m: &AxisModel, k: [f64; 2], l: [f64; 2]) -> Self {
        let t = tracking_matrix(m, k);
        let e = estimation_matrix(m, l);
        AxisCheck {
            tracking: spectral_radius(&t),
            estimation: spectral_radius(&e),
            controller_error: spectral_radius(&controller_error_matrix(m, k, l)),
            tracking_poles: eigenvalues(&t),
            estimation_poles: eigenvalues(&e),
        }
    }

    /// The largest of the three radii.
    pub fn worst(&self) -> f64 {
        self.tracking.max(self.estimation).max(self.controller_error)
    }
}

/// Spectral radius of the swing observer's error dynamics `A_Oθ − L_Oθ·C_Oθ` (29)–(30).
pub fn swing_observer_radius(ts: f64, l: [f64; 2]) -> f64 {
    spectral_radius(&[[1.0 - l[0], ts], [-l[1], 1.0]])
}
