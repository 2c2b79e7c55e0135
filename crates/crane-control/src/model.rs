//! The discrete-time independent joint model of one axis, eqs. (16)–(21).
//!
//! Each actuated axis `J_e·q̈ + B_e·q̇ = K_e·v − f_d` (7)–(9) is discretised with a zero-order hold
//! on the velocity and the paper's rectangular integration of the position (16a):
//!
//! ```text
//! q[k+1] = q[k] + Ts·v[k]
//! v[k+1] = a1·v[k] + b1·u[k] − bd1·f_d[k]
//! a1 = exp(−B_e·Ts/J_e),  b1 = K_e/B_e·(1 − a1),  bd1 = (1 − a1)/B_e          (19)
//! ```
//!
//! so `A = [[1, Ts], [0, a1]]`, `B = [0, b1]ᵀ`, `W_d = [0, −bd1]ᵀ`, `C = [1, 0]` (21). Here `f_d` is
//! in force units \[N\] and `bd1` in [m/s per N]; the product `bd1·f_d` equals the paper's (reading
//! notes §2).

use crane_model::AxisParams;

/// `A`, `B`, `W_d` of (21) for one axis at sampling time `Ts`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisModel {
    /// `Ts`, sampling time \[s\].
    pub ts: f64,
    /// `a1` of (19) [-].
    pub a1: f64,
    /// `b1` of (19) [m/s per V].
    pub b1: f64,
    /// `bd1` of (19), in force units [m/s per N].
    pub bd1: f64,
}

impl AxisModel {
    /// ZOH discretisation (19) of one axis of Table 1.
    pub fn discretize(p: &AxisParams, ts: f64) -> Self {
        let a1 = libm::exp(-p.damping * ts / p.inertia);
        AxisModel {
            ts,
            a1,
            b1: p.voltage_gain / p.damping * (1.0 - a1),
            bd1: (1.0 - a1) / p.effective_damping(),
        }
    }

    /// `A` of (21).
    pub fn a(&self) -> [[f64; 2]; 2] {
        [[1.0, self.ts], [0.0, self.a1]]
    }

    /// `B` of (21).
    pub fn b(&self) -> [f64; 2] {
        [0.0, self.b1]
    }

    /// `W_d` of (21).
    pub fn wd(&self) -> [f64; 2] {
        [0.0, -self.bd1]
    }

    /// One step of (20): `x[k+1] = A·x + B·u + W_d·f_d`.
    #[inline]
    pub fn step(&self, x: [f64; 2], u: f64, fd: f64) -> [f64; 2] {
        [x[0] + self.ts * x[1], self.a1 * x[1] + self.b1 * u - self.bd1 * fd]
    }
}
