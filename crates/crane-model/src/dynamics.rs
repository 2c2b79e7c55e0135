//! The nonlinear 3D crane: eqs. (1)–(5) with the actuators (7)–(9), in force units.
//!
//! Derived from the Lagrangian of reading notes §1 (not copied from the printed equations, which
//! carry misprints). The load, a point mass `m`, hangs at
//!
//! ```text
//! p = ( x + l·sinθx·cosθy ,  y + l·sinθy ,  −l·cosθx·cosθy )
//! ```
//!
//! With `J = ∂p/∂q` (3×5) the Lagrange equations of
//! `T = ½·Σ M_i·q̇_i² + ½·m·|ṗ|²`, `V = −m·g·l·cosθx·cosθy` are
//!
//! ```text
//! (diag(Mx, My, Ml, 0, 0) + m·JᵀJ)·q̈ = Q − m·Jᵀ·(J̇·q̇) + Jᵀ·(0, 0, −m·g) + Jᵀ·F_wind
//! ```
//!
//! where `M_i = J_ei/(r_gi·R_pi)` and the actuated generalised forces are
//! `Q_i = K_ei/(r_gi·R_pi)·v_i − B_ei/(r_gi·R_pi)·q̇_i − f_cf,i/(r_gi·R_pi)` (reading notes §2).
//! The mass matrix is symmetric positive definite for `l > 0`, `|θy| < π/2`; it is solved anew at
//! every evaluation.

use crate::params::{Axis, CraneParams};

/// Index of `x` in the generalised coordinates.
pub const X: usize = 0;
/// Index of `y`.
pub const Y: usize = 1;
/// Index of the rope length `l`.
pub const L: usize = 2;
/// Index of the swing angle `θx`.
pub const TX: usize = 3;
/// Index of the swing angle `θy`.
pub const TY: usize = 4;

/// Generalised coordinates and their rates: `q = [x, y, l, θx, θy]` [m, m, m, rad, rad] and
/// `v = q̇` [m/s, m/s, m/s, rad/s, rad/s].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State {
    /// `[x, y, l, θx, θy]` [m, m, m, rad, rad].
    pub q: [f64; 5],
    /// `[ẋ, ẏ, l̇, θ̇x, θ̇y]` [m/s, m/s, m/s, rad/s, rad/s].
    pub v: [f64; 5],
}

impl State {
    /// At rest at trolley position `(x, y)` with rope length `l`, hanging straight down.
    pub fn at_rest(x: f64, y: f64, l: f64) -> Self {
        State { q: [x, y, l, 0.0, 0.0], v: [0.0; 5] }
    }
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.q.iter().chain(self.v.iter()).all(|v| v.is_finite())
    }
    /// Position of the load in the frame of the rails \[m\].
    pub fn load_position(&self) -> [f64; 3] {
        let [x, y, l, tx, ty] = self.q;
        let (sx, cx) = libm::sincos(tx);
        let (sy, cy) = libm::sincos(ty);
        [x + l * sx * cy, y + l * sy, -l * cx * cy]
    }
}

/// The plant's coefficients in force units, derived once from [`CraneParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefficients {
    /// `J_e/(r_g·R_p)` per axis \[kg\].
    pub mass: [f64; 3],
    /// `B_e/(r_g·R_p)` per axis [N·s/m].
    pub damping: [f64; 3],
    /// `K_e/(r_g·R_p)` per axis [N/V].
    pub force_per_volt: [f64; 3],
    /// `α1/(r_g·R_p)` per axis: friction for positive motion \[N\].
    pub coulomb_pos: [f64; 3],
    /// `α2/(r_g·R_p)` per axis: friction for negative motion \[N\].
    pub coulomb_neg: [f64; 3],
    /// `m` \[kg\].
    pub load_mass: f64,
    /// `g` [m/s²].
    pub gravity: f64,
}

impl Coefficients {
    /// Force-unit coefficients of Table 1 (reading notes §2).
    pub fn from_params(p: &CraneParams) -> Self {
        let f = |g: fn(&crate::params::AxisParams) -> f64| Axis::ALL.map(|a| g(p.axis(a)));
        Coefficients {
            mass: f(|a| a.effective_mass()),
            damping: f(|a| a.effective_damping()),
            force_per_volt: f(|a| a.force_per_volt()),
            coulomb_pos: f(|a| a.coulomb_pos_force()),
            coulomb_neg: f(|a| a.coulomb_neg_force()),
            load_mass: p.load_mass,
            gravity: p.gravity,
        }
    }
}

/// Sines and cosines of the swing angles, computed once per evaluation.
#[derive(Clone, Copy, Debug)]
struct Trig {
    sx: f64,
    cx: f64,
    sy: f64,
    cy: f64,
}

impl Trig {
    fn of(q: &[f64; 5]) -> Self {
        let (sx, cx) = libm::sincos(q[TX]);
        let (sy, cy) = libm::sincos(q[TY]);
        Trig { sx, cx, sy, cy }
    }
}

/// `J = ∂p/∂q`, the load's Jacobian (3×5), rows x, y, z of the load position.
fn jacobian(l: f64, t: &Trig) -> [[f64; 5]; 3] {
    let Trig { sx, cx, sy, cy } = *t;
    [
        [1.0, 0.0, sx * cy, l * cx * cy, -l * sx * sy],
        [0.0, 1.0, sy, 0.0, l * cy],
        [0.0, 0.0, -cx * cy, l * sx * cy, l * cx * sy],
    ]
}

/// `J̇·q̇`: the load's acceleration with `q̈ = 0` (centripetal and Coriolis parts) [m/s²].
fn velocity_acceleration(l: f64, v: &[f64; 5], t: &Trig) -> [f64; 3] {
    let Trig { sx, cx, sy, cy } = *t;
    let (dl, wx, wy) = (v[L], v[TX], v[TY]);
    [
        2.0 * dl * cx * cy * wx
            - 2.0 * dl * sx * sy * wy
            - l * sx * cy * wx * wx
            - 2.0 * l * cx * sy * wx * wy
            - l * sx * cy * wy * wy,
        2.0 * dl * cy * wy - l * sy * wy * wy,
        2.0 * dl * sx * cy * wx + 2.0 * dl * cx * sy * wy + l * cx * cy * wx * wx
            - 2.0 * l * sx * sy * wx * wy
            + l * cx * cy * wy * wy,
    ]
}

/// The mass matrix `diag(Mx, My, Ml, 0, 0) + m·JᵀJ` of eqs. (1)–(5).
pub(crate) fn mass_matrix(c: &Coefficients, q: &[f64; 5]) -> [[f64; 5]; 5] {
    let t = Trig::of(q);
    mass_matrix_with(c, q[L], &t)
}

fn mass_matrix_with(c: &Coefficients, l: f64, t: &Trig) -> [[f64; 5]; 5] {
    let j = jacobian(l, t);
    let mut m = [[0.0; 5]; 5];
    for (r, row) in m.iter_mut().enumerate() {
        for (k, e) in row.iter_mut().enumerate() {
            *e = c.load_mass * (j[0][r] * j[0][k] + j[1][r] * j[1][k] + j[2][r] * j[2][k]);
        }
    }
    for i in 0..3 {
        m[i][i] += c.mass[i];
    }
    m
}

/// The generalised forces other than inertia and actuation: `−m·Jᵀ·(J̇q̇) + Jᵀ·(F_wind − m·g·ẑ)`.
/// `wind` is a force on the load in the rails' frame \[N\].
fn load_forces(
    c: &Coefficients,
    q: &[f64; 5],
    v: &[f64; 5],
    t: &Trig,
    j: &[[f64; 5]; 3],
    wind: &[f64; 3],
) -> [f64; 5] {
    let l = q[L];
    let h = velocity_acceleration(l, v, t);
    let m = c.load_mass;
    let f = [wind[0] - m * h[0], wind[1] - m * h[1], wind[2] - m * h[2] - m * c.gravity];
    let mut out = [0.0; 5];
    for (k, o) in out.iter_mut().enumerate() {
        *o = j[0][k] * f[0] + j[1][k] * f[1] + j[2][k] * f[2];
    }
    out
}

/// Everything that acts on the coordinates at one instant, apart from the mass matrix.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Forces {
    /// Motor voltages `[v_x, v_y, v_l]` \[V\].
    pub volts: [f64; 3],
    /// Coulomb friction on the actuated axes, signed as a force on the axis \[N\].
    pub friction: [f64; 3],
    /// Force of the wind on the load, rails' frame \[N\].
    pub wind: [f64; 3],
}

fn generalized_forces_with(
    c: &Coefficients,
    s: &State,
    u: &Forces,
    damping: bool,
    t: &Trig,
    j: &[[f64; 5]; 3],
) -> [f64; 5] {
    let mut f = load_forces(c, &s.q, &s.v, t, j, &u.wind);
    for i in 0..3 {
        let d = if damping { c.damping[i] * s.v[i] } else { 0.0 };
        f[i] += c.force_per_volt[i] * u.volts[i] - d + u.friction[i];
    }
    f
}

/// Solves `M·a = f` for a symmetric positive definite 5×5 `M` with the coordinates in `locked`
/// held still (`a_j = 0`); returns `a` and, for each locked coordinate, the extra force the lock
/// supplies (`M_j·a − f_j`) \[N\]. Cholesky factorisation; `None` when `M` is not positive definite.
pub(crate) fn solve_locked(
    m: &[[f64; 5]; 5],
    f: &[f64; 5],
    locked: [bool; 5],
) -> Option<([f64; 5], [f64; 5])> {
    let mut a = *m;
    let mut b = *f;
    for j in 0..5 {
        if locked[j] {
            for k in 0..5 {
                a[j][k] = 0.0;
                a[k][j] = 0.0;
            }
            a[j][j] = 1.0;
            b[j] = 0.0;
        }
    }
    // In-place Cholesky: a = G·Gᵀ, lower triangle.
    for i in 0..5 {
        for k in 0..=i {
            let mut sum = a[i][k];
            for p in 0..k {
                sum -= a[i][p] * a[k][p];
            }
            if i == k {
                if sum.is_nan() || sum <= 0.0 {
                    return None;
                }
                a[i][i] = libm::sqrt(sum);
            } else {
                a[i][k] = sum / a[k][k];
            }
        }
    }
    let mut z = [0.0; 5];
    for i in 0..5 {
        let mut sum = b[i];
        for p in 0..i {
            sum -= a[i][p] * z[p];
        }
        z[i] = sum / a[i][i];
    }
    let mut x = [0.0; 5];
    for i in (0..5).rev() {
        let mut sum = z[i];
        for p in i + 1..5 {
            sum -= a[p][i] * x[p];
        }
        x[i] = sum / a[i][i];
    }
    let mut reaction = [0.0; 5];
    for j in 0..5 {
        if locked[j] {
            let mut s = -f[j];
            for k in 0..5 {
                s += m[j][k] * x[k];
            }
            reaction[j] = s;
        }
    }
    Some((x, reaction))
}

/// Accelerations `q̈` and lock reactions at one instant. Non-finite when the configuration is
/// singular (`l ≤ 0` or `|θy| = π/2`).
///
/// Uses the structure of the mass matrix: with `q = (q_a, θ)` it is `[[A, B], [Bᵀ, D]]` with a
/// diagonal swing block `D = diag(m·l²·cos²θy, m·l²)`, so the Schur complement
/// `S = A − B·D⁻¹·Bᵀ` (3×3) gives `S·q̈_a = f_a − B·D⁻¹·f_θ` and `θ̈ = D⁻¹·(f_θ − Bᵀ·q̈_a)`; and
/// `S` itself is diagonal plus rank one. A locked actuated coordinate drops out.
///
/// The load's force `F = F_wind − m·(J̇q̇) − m·g·ẑ` enters through its components in the swing
/// frame: `P = cosθx·F_x + sinθx·F_z`, `Q = sinθx·F_x − cosθx·F_z` and `F_y`, with the rope's
/// component `R = cosθy·Q + sinθy·F_y`. Then `f_θx = l·cosθy·P`, `f_θy = l·(cosθy·F_y − sinθy·Q)`
/// and the right-hand side of the Schur system is the actuation plus `R·w`, `w` the rope
/// direction. [`accelerations_full`] solves the full 5×5 system from `J` and is the reference this
/// is tested against.
pub fn accelerations(
    c: &Coefficients,
    s: &State,
    u: &Forces,
    damping: bool,
    locked: [bool; 5],
) -> ([f64; 5], [f64; 5]) {
    let Trig { sx, cx, sy, cy } = Trig::of(&s.q);
    let l = s.q[L];
    let m = c.load_mass;
    let (dl, wx, wy) = (s.v[L], s.v[TX], s.v[TY]);
    // J̇q̇ in the swing frame (its x and z components rotated by θx).
    let h_p = 2.0 * wx * (dl * cy - l * sy * wy);
    let h_q = -2.0 * dl * sy * wy - l * cy * (wx * wx + wy * wy);
    let h_y = wy * (2.0 * dl * cy - l * sy * wy);
    let fz = u.wind[2] - m * c.gravity;
    let p = cx * u.wind[0] + sx * fz - m * h_p;
    let q = sx * u.wind[0] - cx * fz - m * h_q;
    let fy = u.wind[1] - m * h_y;
    let r = cy * q + sy * fy;
    // Actuation: drive, viscous damping and Coulomb friction on x, y, l.
    let act: [f64; 3] = core::array::from_fn(|i| {
        let d = if damping { c.damping[i] * s.v[i] } else { 0.0 };
        c.force_per_volt[i] * u.volts[i] - d + u.friction[i]
    });
    // The Schur complement is diagonal plus rank one: S = diag(Mx, My, Ml) + m·w·wᵀ with
    // w = (sinθx·cosθy, sinθy, 1), the rope direction seen by the actuated axes. Sherman–Morrison
    // solves it; a locked coordinate has its w and g entries removed.
    let mut w = [sx * cy, sy, 1.0];
    let mut dg = [0.0; 3];
    let mut dw = [0.0; 3];
    for i in 0..3 {
        if locked[i] {
            w[i] = 0.0;
        } else {
            let inv = 1.0 / c.mass[i];
            dg[i] = (act[i] + r * w[i]) * inv;
            dw[i] = w[i] * inv;
        }
    }
    let k = m * (w[0] * dg[0] + w[1] * dg[1] + w[2] * dg[2])
        / (1.0 + m * (w[0] * dw[0] + w[1] * dw[1] + w[2] * dw[2]));
    let qa = [dg[0] - k * dw[0], dg[1] - k * dw[1], dg[2] - k * dw[2]];
    let iml = 1.0 / (m * l);
    let th = [(p - m * cx * qa[0]) * iml / cy, (cy * fy - sy * q + m * (sx * sy * qa[0] - cy * qa[1])) * iml];
    let acc = [qa[0], qa[1], qa[2], th[0], th[1]];
    let mut reaction = [0.0; 5];
    if locked[0] || locked[1] || locked[2] {
        // Rows of the full mass matrix (1)–(3) times q̈, minus f.
        let f = [cx * p + sx * q + act[0], fy + act[1], r + act[2]];
        let mx = m * l * cx * cy;
        let rows = [
            (c.mass[0] + m) * qa[0] + m * sx * cy * qa[2] + mx * th[0] - m * l * sx * sy * th[1] - f[0],
            (c.mass[1] + m) * qa[1] + m * sy * qa[2] + m * l * cy * th[1] - f[1],
            m * sx * cy * qa[0] + m * sy * qa[1] + (c.mass[2] + m) * qa[2] - f[2],
        ];
        for i in 0..3 {
            if locked[i] {
                reaction[i] = rows[i];
            }
        }
    }
    (acc, reaction)
}

/// The reference solution of `M(q)·q̈ = f` by a full 5×5 Cholesky factorisation, for tests.
pub fn accelerations_full(
    c: &Coefficients,
    s: &State,
    u: &Forces,
    damping: bool,
    locked: [bool; 5],
) -> ([f64; 5], [f64; 5]) {
    let t = Trig::of(&s.q);
    let m = mass_matrix_with(c, s.q[L], &t);
    let f = generalized_forces_with(c, s, u, damping, &t, &jacobian(s.q[L], &t));
    solve_locked(&m, &f, locked).unwrap_or(([f64::NAN; 5], [f64::NAN; 5]))
}

/// Mechanical energy `T + V` \[J\], with `V = −m·g·l·cosθx·cosθy` (zero at the trolley's height).
pub fn energy(c: &Coefficients, s: &State) -> f64 {
    let m = mass_matrix(c, &s.q);
    let mut kinetic = 0.0;
    for i in 0..5 {
        for k in 0..5 {
            kinetic += 0.5 * s.v[i] * m[i][k] * s.v[k];
        }
    }
    let (cx, cy) = (libm::cos(s.q[TX]), libm::cos(s.q[TY]));
    kinetic - c.load_mass * c.gravity * s.q[L] * cx * cy
}
