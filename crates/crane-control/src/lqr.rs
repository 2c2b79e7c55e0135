//! Full-state discrete LQR per axis, beyond the paper: trolley and swing together, with the
//! integral of the position error, gain-scheduled on the rope length.
//!
//! Each trolley axis with its swing angle, linearised about the hanging load (reading notes §1,
//! eqs. (1)–(5) with (7)–(9) in force units: `M = J_e/(r_g·R_p)`, `b = B_e/(r_g·R_p)`,
//! `k = K_e/(r_g·R_p)`, Coulomb friction left to the feedforward):
//!
//! ```text
//! M·ẍ = k·u − b·ẋ + m·g·θ          l·θ̈ = −ẍ − g·θ
//! ```
//!
//! on the tracking error `z = [x − x_r, ẋ − ẋ_r, θ, θ̇, ∫(x − x_r) dt]`, discretised with a zero-order
//! hold at `Ts` (the integral by the rectangle rule), gives `z[k+1] = A(l)·z[k] + B(l)·u[k]`. The
//! gain `K(l)` minimises `Σ zᵀQz + r·u²` (the discrete algebraic Riccati equation, solved by the
//! structure-preserving doubling algorithm) on a grid of rope lengths and is interpolated
//! linearly in `l`. The hoist is the same without the swing: `(M_l + m)·l̈ = k·u − b·l̇ + m·g`.
//!
//! The voltage is `u = u_ff − K(l)·z`, with the feedforward `u_ff = (M·a_r + b·v_r + f̂_d)/k` of
//! the reference accelerations and the computed disturbance (12)–(15) at zero swing (the swing's
//! own coupling is in the model). The states come from the paper's observers: position and velocity
//! from (23), swing angle and rate from the high-gain observer (29).

use crane_model::dynamics::Coefficients;

use crate::controller::{sanitize, ControllerConfig, ControllerError, Telemetry};
use crate::disturbance::{disturbance, DisturbanceInput};
use crate::linalg::{expm, spectral_radius_bound, Mat};
use crate::measurement::Measurement;
use crate::method::ControlMethod;
use crate::model::AxisModel;
use crate::reference::{Reference, ReferenceCommand, ReferenceModel};
use crate::signals::{Signal, Signals, Value};
use crate::swing;

const AXES: [&str; 2] = ["x", "y"];

/// Rope lengths of the gain schedule.
pub const GRID: usize = 12;

/// The weights of the quadratic cost.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LqrWeights {
    /// Diagonal of `Q` for a trolley axis, `[position, velocity, angle, angular rate, integral]`
    /// in SI units (1/m², s²/m², 1/rad², s²/rad², 1/(m·s)²).
    pub trolley: [f64; 5],
    /// Diagonal of `Q` for the hoist, `[position, velocity, integral]`.
    pub hoist: [f64; 3],
    /// `r` on the voltage \[1/V²\], trolley and hoist.
    pub r: [f64; 2],
}

impl Default for LqrWeights {
    /// Bryson's rule: 2 mm of position, 20 mm/s of velocity, 0.5° of swing, 0.1 rad/s of swing
    /// rate, 2 mm·s of integral, 12 V of voltage. Tighter swing weights make gains that the
    /// paper's observers cannot keep stable on a long rope ([`loop_radius`]): Bryson's 0.2° and
    /// 0.02 rad/s do it on the lab crane's y axis from 0.4 m of rope.
    fn default() -> Self {
        let inv2 = |v: f64| 1.0 / (v * v);
        LqrWeights {
            trolley: [inv2(2e-3), inv2(0.02), inv2(0.5f64.to_radians()), inv2(0.1), inv2(2e-3)],
            hoist: [inv2(1e-3), inv2(0.02), inv2(5e-4)],
            r: [inv2(12.0), inv2(12.0)],
        }
    }
}

impl LqrWeights {
    /// The defaults for another crane: the command weighted at half of each drive's limit
    /// (12 V of the rig's 24), and the position, velocity and integral scales stretched by the
    /// coarsest position encoder's resolution over the rig's (`2π·37.5 mm/4096`), so that one
    /// count weighs the same; the swing's scales are angles and stay. The lab rig gets
    /// [`LqrWeights::default`].
    pub fn for_crane(command_limit: [f64; 3], position_resolution: f64) -> Self {
        let lab = core::f64::consts::TAU * 37.5e-3 / 4096.0;
        let ratio = position_resolution / lab;
        let stretch = if ratio > 1.0 + 1e-9 { ratio } else { 1.0 };
        let d = LqrWeights::default();
        let s2 = 1.0 / (stretch * stretch);
        let half = |v: f64| 1.0 / (0.5 * v * 0.5 * v);
        LqrWeights {
            trolley: [d.trolley[0] * s2, d.trolley[1] * s2, d.trolley[2], d.trolley[3], d.trolley[4] * s2],
            hoist: [d.hoist[0] * s2, d.hoist[1] * s2, d.hoist[2] * s2],
            r: [half(command_limit[0].max(command_limit[1])), half(command_limit[2])],
        }
    }
}

/// The linear trolley-and-swing model of axis `i` of `coef` at rope length `rope` \[m\],
/// discretised at `ts` \[s\]: `(A, B)` on `z = [e, ė, θ, θ̇, ∫e]`.
pub fn trolley_model(coef: &Coefficients, i: usize, rope: f64, ts: f64) -> (Mat<5>, [f64; 5]) {
    let (a, b, _) = trolley_model_with_reference(coef, i, rope, ts);
    (a, b)
}

/// [`trolley_model`] with the column `E` of the reference acceleration `a_r`, which swings the
/// load (`l·θ̈ = −a_r − ë − g·θ`) while the feedforward moves the trolley:
/// `z[k+1] = A·z[k] + B·u[k] + E·a_r[k]`.
pub fn trolley_model_with_reference(
    coef: &Coefficients,
    i: usize,
    rope: f64,
    ts: f64,
) -> (Mat<5>, [f64; 5], [f64; 5]) {
    let (m_t, b, k) = (coef.mass[i], coef.damping[i], coef.force_per_volt[i]);
    let (m, g, l) = (coef.load_mass, coef.gravity, rope);
    // Continuous [A_c B_c E_c; 0 0 0] on [e, ė, θ, θ̇, u, a_r], exponentiated for the zero-order hold.
    let mut c = [[0.0; 6]; 6];
    c[0][1] = 1.0;
    c[1][1] = -b / m_t;
    c[1][2] = m * g / m_t;
    c[1][4] = k / m_t;
    c[2][3] = 1.0;
    c[3][1] = b / (m_t * l);
    c[3][2] = -(m * g / m_t + g) / l;
    c[3][4] = -k / (m_t * l);
    c[3][5] = -1.0 / l;
    let scaled: Mat<6> = core::array::from_fn(|r| core::array::from_fn(|s| c[r][s] * ts));
    let e = expm(&scaled);
    let mut a = [[0.0; 5]; 5];
    let mut bd = [0.0; 5];
    let mut ed = [0.0; 5];
    for r in 0..4 {
        a[r][..4].copy_from_slice(&e[r][..4]);
        bd[r] = e[r][4];
        ed[r] = e[r][5];
    }
    a[4][0] = ts;
    a[4][4] = 1.0;
    (a, bd, ed)
}

/// The linear hoist model of `coef` discretised at `ts`: `(A, B)` on `[e, ė, ∫e]`.
pub(crate) fn hoist_model(coef: &Coefficients, ts: f64) -> (Mat<3>, [f64; 3]) {
    let m_h = coef.mass[2] + coef.load_mass;
    let (b, k) = (coef.damping[2], coef.force_per_volt[2]);
    let mut c = [[0.0; 3]; 3];
    c[0][1] = 1.0;
    c[1][1] = -b / m_h;
    c[1][2] = k / m_h;
    let scaled: Mat<3> = core::array::from_fn(|r| core::array::from_fn(|s| c[r][s] * ts));
    let e = expm(&scaled);
    let a = [[e[0][0], e[0][1], 0.0], [e[1][0], e[1][1], 0.0], [ts, 0.0, 1.0]];
    (a, [e[0][2], e[1][2], 0.0])
}

/// The discrete LQR gain of a single-input system for `Q = diag(q)` ([`crate::design::dare`],
/// [`crate::design::lqr_gain`]). `None` when the Riccati equation has no stabilising solution.
pub fn dlqr<const N: usize>(a: &Mat<N>, b: &[f64; N], q: &[f64; N], r: f64) -> Option<[f64; N]> {
    let p = dare(a, b, q, r)?;
    crate::design::lqr_gain(a, b, &p, r)
}

/// The stabilising solution `P` of the discrete algebraic Riccati equation for `Q = diag(q)`
/// ([`crate::design::dare`]).
pub fn dare<const N: usize>(a: &Mat<N>, b: &[f64; N], q: &[f64; N], r: f64) -> Option<Mat<N>> {
    let q: Mat<N> = core::array::from_fn(|i| core::array::from_fn(|j| if i == j { q[i] } else { 0.0 }));
    crate::design::dare(a, b, &q, r)
}

/// Spectral radius of `A − B·K` (for checks), by [`crate::linalg::spectral_radius_bound`].
pub fn closed_loop_radius<const N: usize>(a: &Mat<N>, b: &[f64; N], k: &[f64; N]) -> f64 {
    let cl: Mat<N> = core::array::from_fn(|i| core::array::from_fn(|j| a[i][j] - b[i] * k[j]));
    spectral_radius_bound(&cl)
}

/// Spectral radius of the whole linear loop of trolley axis `i` at rope length `rope`: the plant
/// (`trolley_model` without the integral), the integral of the measured error, the paper's state
/// observer (23) with `observer = [l1, l2]` (which sees the swing's coupling `−m·g·θ` through the
/// computed disturbance) and swing observer (29) with `swing = [l1θ, l2θ]`, under the gain `k`.
/// Each part can be stable and the loop not: with the observers' lag, a swing-rate gain that a
/// light trolley on a long rope needs can destabilise it. Below 1: stable.
pub fn loop_radius(
    coef: &Coefficients,
    i: usize,
    rope: f64,
    ts: f64,
    k: &[f64; 5],
    observer: [f64; 2],
    swing: [f64; 2],
) -> f64 {
    let (a, b) = trolley_model(coef, i, rope, ts);
    let (m_t, bv) = (coef.mass[i], coef.damping[i]);
    let a1 = libm::exp(-bv * ts / m_t);
    let b1 = coef.force_per_volt[i] / bv * (1.0 - a1);
    let bd1 = (1.0 - a1) / bv;
    // State [x, v, θ, θ̇, ∫e, x̂, v̂, θ̂, θ̇̂]; u = −K·[x̂, v̂, θ̂, θ̇̂, ∫e].
    let mut ku = [0.0; 9];
    ku[5] = -k[0];
    ku[6] = -k[1];
    ku[7] = -k[2];
    ku[8] = -k[3];
    ku[4] = -k[4];
    let mut c = [[0.0; 9]; 9];
    for r in 0..4 {
        c[r][..4].copy_from_slice(&a[r][..4]);
        for (col, kv) in ku.iter().enumerate() {
            c[r][col] += b[r] * kv;
        }
    }
    c[4][0] = ts;
    c[4][4] = 1.0;
    let [l1, l2] = observer;
    c[5][5] = 1.0 - l1;
    c[5][6] = ts;
    c[5][0] += l1;
    c[6][6] = a1;
    for (col, kv) in ku.iter().enumerate() {
        c[6][col] += b1 * kv;
    }
    c[6][0] += l2;
    c[6][5] -= l2;
    // f_d ≈ −m·g·θ for the trolley (12)–(13) at small angles: −bd1·f_d = +bd1·m·g·θ.
    c[6][2] += bd1 * coef.load_mass * coef.gravity;
    let [s1, s2] = swing;
    c[7][7] = 1.0 - s1;
    c[7][8] = ts;
    c[7][2] += s1;
    c[8][8] = 1.0;
    c[8][2] += s2;
    c[8][7] -= s2;
    spectral_radius_bound(&c)
}

/// The LQR method: observers of the paper, the gain schedule, the integral states.
#[derive(Clone, Copy, Debug)]
pub struct Lqr {
    // parameters
    config: ControllerConfig,
    coef: Coefficients,
    models: [AxisModel; 3],
    grid: [f64; GRID],
    trolley_gains: [[[f64; 5]; GRID]; 2],
    hoist_gain: [f64; 3],
    // state
    reference: ReferenceModel,
    estimate: [[f64; 2]; 3],
    swing: [[f64; 2]; 2],
    integral: [f64; 3],
    last_valid: [f64; 5],
    last: Telemetry,
}

impl Lqr {
    /// Designs the gains for `config`'s crane over the rope lengths `rope_range = [min, max]`
    /// \[m\] with `weights`, at rest at `start = [x, y, l]`.
    pub fn new(
        config: ControllerConfig,
        weights: LqrWeights,
        rope_range: [f64; 2],
        start: [f64; 3],
    ) -> Result<Self, ControllerError> {
        crate::controller::validate_crane_and_ts(&config)?;
        let coef = Coefficients::from_params(&config.params);
        let (lo, hi) = (rope_range[0].max(1e-3), rope_range[1].max(rope_range[0].max(1e-3)));
        let grid: [f64; GRID] = core::array::from_fn(|j| lo + (hi - lo) * j as f64 / (GRID - 1) as f64);
        let mut trolley_gains = [[[0.0; 5]; GRID]; 2];
        for (i, gains) in trolley_gains.iter_mut().enumerate() {
            for (j, l) in grid.iter().enumerate() {
                let (a, b) = trolley_model(&coef, i, *l, config.ts);
                let what = if i == 0 { "lqr x" } else { "lqr y" };
                gains[j] =
                    dlqr(&a, &b, &weights.trolley, weights.r[0]).ok_or(ControllerError::Design { what })?;
                let rho = loop_radius(
                    &coef,
                    i,
                    *l,
                    config.ts,
                    &gains[j],
                    config.gains[i].observer,
                    config.swing_observer,
                );
                if rho.is_nan() || rho >= 1.0 {
                    return Err(ControllerError::Unstable {
                        axis: AXES[i],
                        matrix: "the LQR loop with the observers",
                        radius: rho,
                    });
                }
            }
        }
        let (a, b) = hoist_model(&coef, config.ts);
        let hoist_gain =
            dlqr(&a, &b, &weights.hoist, weights.r[1]).ok_or(ControllerError::Design { what: "lqr l" })?;
        let models = crate::controller::axis_models(&config);
        Ok(Lqr {
            config,
            coef,
            models,
            grid,
            trolley_gains,
            hoist_gain,
            reference: ReferenceModel::at_rest(start, config.ts),
            estimate: start.map(|p| [p, 0.0]),
            swing: [[0.0; 2]; 2],
            integral: [0.0; 3],
            last_valid: [start[0], start[1], start[2], 0.0, 0.0],
            last: Telemetry { drives: config.params.drives(), ..Telemetry::default() },
        })
    }

    /// Where rope length `l` falls on the schedule: the cell `j` (between lengths `j` and
    /// `j + 1`) and the fraction `f` in `[0, 1]` across it; clamped to the schedule's ends.
    pub fn grid_position(&self, l: f64) -> (usize, f64) {
        let g = &self.grid;
        let pos =
            if g[GRID - 1] > g[0] { (l - g[0]) / (g[GRID - 1] - g[0]) * (GRID - 1) as f64 } else { 0.0 };
        let pos = if pos.is_finite() { pos.clamp(0.0, (GRID - 1) as f64) } else { 0.0 };
        let j = (pos as usize).min(GRID - 2);
        (j, pos - j as f64)
    }

    /// The gain `K(l)` of trolley axis `i` (0 = x, 1 = y) at rope length `l`, interpolated.
    pub fn gain(&self, i: usize, l: f64) -> [f64; 5] {
        let (j, f) = self.grid_position(l);
        let (a, b) = (&self.trolley_gains[i][j], &self.trolley_gains[i][j + 1]);
        core::array::from_fn(|n| a[n] + f * (b[n] - a[n]))
    }

    /// The feedforward `u_ff = (M·a + b·v + f̂_d)/k` per axis \[V\] of reference accelerations
    /// `accel` and velocities `velocity`, with the computed disturbance (12)–(15) at zero swing
    /// (the swing's own coupling is in the model) on rope length `rope`.
    pub fn feedforward(&self, accel: [f64; 3], velocity: [f64; 3], rope: f64) -> [f64; 3] {
        let c = &self.coef;
        let fd =
            disturbance(c, &DisturbanceInput { accel, velocity, rope, theta: [0.0; 2], omega: [0.0; 2] });
        core::array::from_fn(|i| {
            (c.mass[i] * accel[i] + c.damping[i] * velocity[i] + fd[i]) / c.force_per_volt[i]
        })
    }

    /// The hoist's gain `[position, velocity, integral]`.
    pub fn hoist_gain(&self) -> [f64; 3] {
        self.hoist_gain
    }

    /// The rope lengths of the schedule.
    pub fn grid(&self) -> &[f64; GRID] {
        &self.grid
    }
}

/// What [`Lqr::begin`] prepared for one sample: the inputs of a law on the LQR's states.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInput {
    /// The sanitised measurement `[x, y, l, θx, θy]` and the mask of rejected channels.
    pub y: [f64; 5],
    rejected: u8,
    /// The reference command's accelerations \[m/s²\].
    pub accel: [f64; 3],
    /// The reference `x_rm[k]` tracked at this sample.
    pub reference: Reference,
    /// The feedforward `u_ff` per axis \[V\].
    pub feedforward: [f64; 3],
    /// The LQR's feedback `−K·z` per axis \[V\] (the hoist's on `[e, ė, ∫e]`).
    pub lqr: [f64; 3],
    /// The trolley axes' states `z = [e, ė, θ, θ̇, ∫e]`.
    pub state: [[f64; 5]; 2],
}

impl Lqr {
    /// The first half of a sample: measurement and command in, the states, the feedforward and
    /// the LQR's feedback out. A law then chooses the voltages and hands them to [`Lqr::finish`].
    pub fn begin(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> StepInput {
        let (y, rejected) = sanitize(measurement, &mut self.last_valid);
        if let Some(r) = command.reset {
            self.reference.reset(r);
        }
        let accel = command.accel.map(|a| if a.is_finite() { a } else { 0.0 });
        let xr = self.reference.state();
        let theta = [self.swing[0][0], self.swing[1][0]];
        let omega = [self.swing[0][1], self.swing[1][1]];
        let rope = y[2];
        let feedforward = self.feedforward(accel, [xr[0][1], xr[1][1], xr[2][1]], rope);
        let mut lqr = [0.0; 3];
        let mut state = [[0.0; 5]; 2];
        for i in 0..3 {
            let e = [self.estimate[i][0] - xr[i][0], self.estimate[i][1] - xr[i][1]];
            lqr[i] = if i < 2 {
                let z = [e[0], e[1], theta[i], omega[i], self.integral[i]];
                state[i] = z;
                let k = self.gain(i, rope);
                -(0..5).map(|n| k[n] * z[n]).sum::<f64>()
            } else {
                let k = self.hoist_gain;
                -(k[0] * e[0] + k[1] * e[1] + k[2] * self.integral[2])
            };
        }
        StepInput { y, rejected, accel, reference: xr, feedforward, lqr, state }
    }

    /// The second half of a sample: the law's voltages `unsaturated` \[V\] limited, the integral
    /// states and the observers (23), (29) advanced with what was applied.
    pub fn finish(
        &mut self,
        input: &StepInput,
        command: &ReferenceCommand,
        unsaturated: [f64; 3],
    ) -> [f64; 3] {
        let cfg = &self.config;
        let ts = cfg.ts;
        let StepInput { y, rejected, accel, reference: xr, feedforward, .. } = *input;
        let mut volts = [0.0; 3];
        for i in 0..3 {
            let lim = cfg.command_limit[i];
            volts[i] = if unsaturated[i].is_finite() { unsaturated[i].clamp(-lim, lim) } else { 0.0 };
            // Integral of the position error: only while the reference rests, and from zero at
            // each rest. It is there for the friction that holds the axis short of its target,
            // which changes side with the direction of the last move; during a move the swing
            // makes tracking errors that would wind it up. Held while the drive saturates.
            let err = y[i] - xr[i][0];
            if xr[i][1] != 0.0 {
                self.integral[i] = 0.0;
            } else if volts[i] == unsaturated[i] && err.is_finite() {
                self.integral[i] += ts * err;
            }
        }
        let omega = [self.swing[0][1], self.swing[1][1]];
        let fd = disturbance(
            &self.coef,
            &DisturbanceInput {
                accel,
                velocity: [xr[0][1], xr[1][1], xr[2][1]],
                rope: y[2],
                theta: [y[3], y[4]],
                omega,
            },
        );
        let estimate = self.estimate;
        for i in 0..3 {
            let m = &self.models[i];
            let l = cfg.gains[i].observer;
            let innovation = if rejected & (1 << i) == 0 { y[i] - estimate[i][0] } else { 0.0 };
            let next = m.step(estimate[i], volts[i], fd[i]);
            let next = [next[0] + l[0] * innovation, next[1] + l[1] * innovation];
            self.estimate[i] = if next[0].is_finite() && next[1].is_finite() { next } else { [y[i], 0.0] };
        }
        let swing_estimate = self.swing;
        for j in 0..2 {
            if rejected & (1 << (3 + j)) == 0 {
                let next = swing::observer_step(self.swing[j], y[3 + j], cfg.swing_observer, ts);
                self.swing[j] =
                    if next[0].is_finite() && next[1].is_finite() { next } else { [y[3 + j], 0.0] };
            }
        }
        self.reference.step(accel);
        self.last = Telemetry {
            reference: xr,
            accel_ref: accel,
            accel_corr: [0.0; 2],
            command: accel,
            estimate,
            swing_estimate,
            disturbance: fd,
            feedback: core::array::from_fn(|i| unsaturated[i] - feedforward[i]),
            feedforward,
            unsaturated,
            zone: command.zone,
            rejected,
            drives: self.last.drives,
        };
        volts
    }

    /// The crane's coefficients in force units.
    pub fn coefficients(&self) -> &Coefficients {
        &self.coef
    }

    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }
}

impl ControlMethod for Lqr {
    fn step(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> [f64; 3] {
        let input = self.begin(measurement, command);
        let u = core::array::from_fn(|i| input.feedforward[i] + input.lqr[i]);
        self.finish(&input, command, u)
    }

    fn reference(&self) -> Reference {
        self.reference.state()
    }

    fn reset(&mut self, at: [f64; 3]) {
        self.reference = ReferenceModel::at_rest(at, self.config.ts);
        self.estimate = at.map(|p| [p, 0.0]);
        self.swing = [[0.0; 2]; 2];
        self.integral = [0.0; 3];
        self.last_valid = [at[0], at[1], at[2], 0.0, 0.0];
        self.last = Telemetry { drives: self.last.drives, ..Telemetry::default() };
    }
}

const INTEGRAL: [Signal; 3] = [
    Signal::new("int_x", "m*s", "LQR integral of the position error"),
    Signal::new("int_y", "m*s", "LQR integral of the position error"),
    Signal::new("int_l", "m*s", "LQR integral of the rope-length error"),
];

impl Signals for Lqr {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        self.last.visit(f);
        crate::signals::visit_each(f, &INTEGRAL, self.integral);
    }
}
