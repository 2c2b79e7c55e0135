//! `mpc`: linear model-predictive control of each trolley axis with its swing, with the voltage
//! limit, the travel limits and a swing bound as constraints, solved every sample by Clarabel.
//!
//! The prediction model is the LQR's ([`crane_control::lqr::trolley_model_with_reference`]): the
//! tracking error, the swing angle and rate and the integral of the error, linearised about the
//! hanging load at the measured rope length, here discretised at `N_BLOCK·Ts` (0.05 s at 100 Hz)
//! so that `HORIZON` steps cover a second, longer than a swing period. Over the horizon the
//! reference keeps its present acceleration; the voltage moves by `δu_j` around the feedforward,
//! held for a block each. The quadratic program per axis, on `w = [δu_0 … δu_{N−1}, ε]`:
//!
//! ```text
//! min  Σ_{j<N} z_jᵀ·Q·z_j + z_Nᵀ·P·z_N + Σ_j r·δu_j² + ρ·ε²
//! s.t. |u_ff + δu_j| ≤ U                                   (hard: the drive's limit)
//!      |θ_j| ≤ θ_max + ε,  x_min ≤ x_r,j + e_j ≤ x_max + …ε    (soft, one slack ε ≥ 0)
//! ```
//!
//! with `Q`, `r` the LQR's weights and `P` the Riccati solution at the prediction step (the
//! unconstrained problem is the LQR). The first `δu_0` is applied and the problem solved again at
//! the next sample. Clarabel (an interior-point solver for convex cone programs, pure Rust, the
//! maintained successor of ECOS; OSQP's Rust crate builds C code) solves it. A solve that does not
//! converge within its iteration budget (30) keeps to the last solved program: the move it planned
//! for the present block (the usual shifted-plan fallback of MPC), and once the unconverged solves
//! outlast that program's horizon, the LQR's own gain; `mpc_fallback` says so. (Falling back to
//! the LQR at once made the command jump between two laws, by up to 40 % of the limit within a
//! sample, where the budget ran out every other sample on the gantry.)
//!
//! The method needs `std` and a heap (the solver's): it is for the simulator and a runtime on a
//! computer, not for the `no_std` controller of a microcontroller.

use std::time::Instant;

use crane_control::build;
use crane_control::linalg::Mat;
use crane_control::lqr::{dare, trolley_model_with_reference, Lqr, LqrWeights, GRID};
use crane_control::planner::Plan;
use crane_control::signals::{Signal, Signals, Value};
use crane_control::{ControlMethod, ControllerError, Description, Measurement, Reference, ReferenceCommand};

use crate::qp::solve_qp;

/// Steps of the prediction.
pub(crate) const HORIZON: usize = 20;
/// Samples per prediction step.
pub(crate) const N_BLOCK: usize = 5;
/// Interior-point iterations a solve may take before the LQR's gain is used instead for the
/// sample. The budget is an iteration count, not a clock, so that a simulated run reproduces
/// exactly whatever the machine's load (`mpc_solve_us` logs the measured time of every step).
pub(crate) const MAX_ITERATIONS: u32 = 30;
/// Default swing bound \[deg\], or [`HANGING_MARGIN`] times the angle at which the load hangs
/// while the plan accelerates, whichever is larger (0.6° on the paper's fast experiment; 1.46°
/// for moves at `a_max = 0.2 m/s²`).
pub(crate) const SWING_LIMIT_DEG: f64 = 0.6;
/// The default bound's margin over the hanging angle `atan(a/g)`.
pub(crate) const HANGING_MARGIN: f64 = 1.25;
/// Weight of the slack squared (the soft constraints give way when they cannot be met: the swing
/// already beyond the bound, a gust).
const SLACK_WEIGHT: f64 = 1e8;
/// The first prediction step with state constraints: the trolley cannot change the swing within
/// the first steps, and a bound there only asks for violent action (a classic MPC remedy).
const FIRST_CONSTRAINED: usize = 1;
/// Largest tracking error the program plans \[m\], inside the supervisor's 30 mm follow bound:
/// damping a swing (an initial one, a gust's) must not take the trolley off its path.
const TRACKING_BAND: f64 = 0.015;
/// Weight of the position slack squared.
const POSITION_SLACK_WEIGHT: f64 = 1e12;
/// Weight of the voltage's changes from one prediction step to the next, relative to `r`.
const MOVE_SUPPRESSION: f64 = 4.0;

/// The reference over the horizon, per prediction step and trolley axis.
#[derive(Debug)]
struct Horizon {
    /// Reference acceleration over step `j` \[m/s²\].
    accel: [[f64; 2]; HORIZON],
    /// Feedforward over step `j` \[V\].
    feedforward: [[f64; 2]; HORIZON],
    /// Reference position at the end of step `j` (index `j + 1`; index 0 now) \[m\].
    position: [[f64; 2]; HORIZON + 1],
    /// Rope length over step `j` \[m\].
    rope: [f64; HORIZON],
}

/// One axis' predicted states over the horizon, `z_j = c_j + Σ_k g[j][k]·δu_k`, `j = 0..N`: what
/// they are with no correction (`c`) and how each correction `δu_k` moves them (`g`).
struct Prediction {
    c: Vec<[f64; 5]>,
    g: Vec<Vec<[f64; 5]>>,
}

/// The prediction model `(A, B, E)` at one rope length, and the Riccati solution `P` there.
type Model = (Mat<5>, [f64; 5], [f64; 5], Mat<5>);

/// The constraints of the MPC.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MpcLimits {
    /// `θ_max` \[rad\].
    pub swing: f64,
    /// Travel `[min, max]` of x and of y \[m\].
    pub travel: [[f64; 2]; 2],
}

/// The MPC method.
#[derive(Debug)]
pub struct Mpc {
    lqr: Lqr,
    weights: LqrWeights,
    limits: MpcLimits,
    plan: Plan,
    /// Per trolley axis, the prediction models on the LQR's rope grid.
    models: Vec<[Model; GRID]>,
    // state
    k: u64,
    last_du: [f64; 2],
    /// The voltages `u_ff,j + δu_j` of the last solved program over its horizon \[V\].
    last_plan: [f64; HORIZON],
    /// Per trolley axis, the moves `δu_j` of its last solved program and the samples since it
    /// was solved (`None` before the first).
    solved_plan: [Option<([f64; HORIZON], usize)>; 2],
    // signals of the last step
    solve_us: f64,
    iterations: u32,
    fallbacks: u32,
    slack: [f64; 2],
}

impl Mpc {
    /// The MPC for `lqr`'s crane with `limits`.
    pub fn new(
        lqr: Lqr,
        weights: LqrWeights,
        limits: MpcLimits,
        plan: Plan,
    ) -> Result<Self, ControllerError> {
        let tp = lqr.config().ts * N_BLOCK as f64;
        let mut models = Vec::with_capacity(2);
        for i in 0..2 {
            let mut axis = [([[0.0; 5]; 5], [0.0; 5], [0.0; 5], [[0.0; 5]; 5]); GRID];
            for (j, l) in lqr.grid().iter().enumerate() {
                let (a, b, e) = trolley_model_with_reference(lqr.coefficients(), i, *l, tp);
                let p = dare(&a, &b, &weights.trolley, weights.r[0])
                    .ok_or(ControllerError::Design { what: if i == 0 { "mpc x" } else { "mpc y" } })?;
                axis[j] = (a, b, e, p);
            }
            models.push(axis);
        }
        Ok(Mpc {
            lqr,
            models,
            weights,
            limits,
            plan,
            k: 0,
            last_du: [0.0; 2],
            last_plan: [0.0; HORIZON],
            solved_plan: [None; 2],
            solve_us: 0.0,
            iterations: 0,
            fallbacks: 0,
            slack: [0.0; 2],
        })
    }

    /// The program of axis `i` (0 = x, 1 = y) for a crane at rest on its reference at `position`
    /// \[m\] and rope length `rope` \[m\], from the state `z0 = [e, ė, θ, θ̇, ∫e]`: the first
    /// voltage move `δu_0` \[V\] and the slack of the soft constraints, or `None` when the solver
    /// did not converge. For tests and tools: the controller's own steps go through
    /// [`ControlMethod::step`].
    pub fn solve_at_rest(&mut self, i: usize, z0: [f64; 5], position: f64, rope: f64) -> Option<(f64, f64)> {
        let mut h = Horizon {
            accel: [[0.0; 2]; HORIZON],
            feedforward: [[0.0; 2]; HORIZON],
            position: [[position; 2]; HORIZON + 1],
            rope: [rope; HORIZON],
        };
        h.position[0][i] = position;
        self.solve(i, z0, &h)
    }

    /// The voltages the last solved program planned over its horizon \[V\].
    pub fn last_plan(&self) -> &[f64; HORIZON] {
        &self.last_plan
    }

    /// The LQR this MPC falls back to.
    pub fn lqr(&self) -> &Lqr {
        &self.lqr
    }

    /// Axis `i`'s prediction model `(A, B, E)` at rope length `l`, interpolated on the grid.
    fn model(&self, i: usize, l: f64) -> (Mat<5>, [f64; 5], [f64; 5]) {
        let (j, f) = self.lqr.grid_position(l);
        let (m0, m1) = (&self.models[i][j], &self.models[i][j + 1]);
        let mix = |a: f64, b: f64| a + f * (b - a);
        (
            std::array::from_fn(|r| std::array::from_fn(|c| mix(m0.0[r][c], m1.0[r][c]))),
            std::array::from_fn(|r| mix(m0.1[r], m1.1[r])),
            std::array::from_fn(|r| mix(m0.2[r], m1.2[r])),
        )
    }

    /// Axis `i`'s terminal weight `P` at rope length `l`, interpolated on the grid.
    fn terminal(&self, i: usize, l: f64) -> Mat<5> {
        let (j, f) = self.lqr.grid_position(l);
        let (p0, p1) = (&self.models[i][j].3, &self.models[i][j + 1].3);
        std::array::from_fn(|r| std::array::from_fn(|c| p0[r][c] + f * (p1[r][c] - p0[r][c])))
    }

    /// The reference over the horizon: the plan's own while the reference is on it (the
    /// paper's planner without swing correction follows it, re-plans included), else the
    /// present acceleration held (a stop, a reference off its path).
    fn horizon(&self, input: &crane_control::lqr::StepInput, zone: crane_control::Zone) -> Horizon {
        let ts = self.lqr.config().ts;
        let tp = ts * N_BLOCK as f64;
        let t = self.k as f64 * ts;
        let now = self.plan.nominal_at(t);
        let on_plan = zone != crane_control::Zone::Stopping
            && (0..2).all(|i| {
                (now[i][0] - input.reference[i][0]).abs() < 1e-3
                    && (now[i][1] - input.reference[i][1]).abs() < 1e-3
            });
        let mut h = Horizon {
            accel: [[0.0; 2]; HORIZON],
            feedforward: [[0.0; 2]; HORIZON],
            position: [[0.0; 2]; HORIZON + 1],
            rope: [input.y[2]; HORIZON],
        };
        h.position[0] = [input.reference[0][0], input.reference[1][0]];
        for j in 0..HORIZON {
            let (tm, te) = ((j as f64 + 0.5) * tp, (j + 1) as f64 * tp);
            // Per trolley axis: acceleration and velocity over the step, position at its end.
            let mut step = [[0.0; 3]; 2];
            if on_plan {
                let (mid, end) = (self.plan.nominal_at(t + tm), self.plan.nominal_at(t + te));
                h.rope[j] = mid[2][0];
                step = [0, 1].map(|i| [mid[i][2], mid[i][1], end[i][0]]);
            } else {
                for (i, s) in step.iter_mut().enumerate() {
                    let ([p, v], a) = (input.reference[i], input.accel[i]);
                    *s = [a, v + a * tm, p + v * te + 0.5 * a * te * te];
                }
            }
            // The first step's voltage is the one applied now: its feedforward is this sample's,
            // so that the hard limit holds for what the drive gets.
            let ff = if j == 0 {
                input.feedforward
            } else {
                self.lqr.feedforward([step[0][0], step[1][0], 0.0], [step[0][1], step[1][1], 0.0], h.rope[j])
            };
            for i in 0..2 {
                h.accel[j][i] = step[i][0];
                h.feedforward[j][i] = ff[i];
                h.position[j + 1][i] = step[i][2];
            }
        }
        h
    }

    /// Solves axis `i`'s program: `δu_0` and the slack, or `None` (fall back).
    fn solve(&mut self, i: usize, z0: [f64; 5], horizon: &Horizon) -> Option<(f64, f64)> {
        let n = HORIZON;
        let prediction = self.predictions(i, z0, horizon);
        let (h, f) = self.cost(i, horizon, &prediction);
        let (rows, rhs) = self.constraints(i, horizon, &prediction);
        let (iterations, x) = solve_qp(&h, &f, &rows, &rhs, MAX_ITERATIONS)?;
        self.iterations = self.iterations.max(iterations);
        let x = x?;
        for (j, v) in self.last_plan.iter_mut().enumerate() {
            *v = horizon.feedforward[j][i] + x[j];
        }
        if x[..n].iter().all(|v| v.is_finite()) {
            self.solved_plan[i] = Some((std::array::from_fn(|j| x[j]), 0));
        }
        (x[0].is_finite() && x[n].is_finite()).then(|| (x[0], x[n].max(0.0)))
    }

    /// The predicted states `z_j = c_j + Σ_k g[j][k]·δu_k`, `j = 0..N`, of axis `i` from `z0`.
    fn predictions(&self, i: usize, z0: [f64; 5], horizon: &Horizon) -> Prediction {
        let n = HORIZON;
        let mut c = vec![[0.0; 5]; n + 1];
        let mut g = vec![vec![[0.0; 5]; n]; n + 1];
        c[0] = z0;
        for j in 0..n {
            let prev = c[j];
            let accel = horizon.accel[j][i];
            let (a, b, e) = self.model(i, horizon.rope[j]);
            c[j + 1] = std::array::from_fn(|s| (0..5).map(|t| a[s][t] * prev[t]).sum::<f64>() + e[s] * accel);
            for k in 0..n {
                let gk = g[j][k];
                let mut next: [f64; 5] =
                    std::array::from_fn(|s| (0..5).map(|t| a[s][t] * gk[t]).sum::<f64>());
                if k == j {
                    for s in 0..5 {
                        next[s] += b[s];
                    }
                }
                g[j + 1][k] = next;
            }
        }
        Prediction { c, g }
    }

    /// The cost `½·wᵀH·w + fᵀw` (Clarabel's form) on `w = [δu_0 … δu_{N−1}, ε_θ, ε_x]`.
    fn cost(&self, i: usize, horizon: &Horizon, prediction: &Prediction) -> (Vec<Vec<f64>>, Vec<f64>) {
        let Prediction { c, g } = prediction;
        let q = self.weights.trolley;
        let r = self.weights.r[0];
        let p = self.terminal(i, horizon.rope[HORIZON - 1]);
        let n = HORIZON;
        let nv = n + 2;
        let mut h = vec![vec![0.0; nv]; nv];
        let mut f = vec![0.0; nv];
        for j in 1..=n {
            let weight = |s: usize, t: usize| {
                if j == n {
                    p[s][t]
                } else if s == t {
                    q[s]
                } else {
                    0.0
                }
            };
            for k1 in 0..n {
                let g1 = g[j][k1];
                for s in 0..5 {
                    for t in 0..5 {
                        let wst = weight(s, t);
                        if wst == 0.0 {
                            continue;
                        }
                        f[k1] += 2.0 * g1[s] * wst * c[j][t];
                        for k2 in k1..n {
                            h[k1][k2] += 2.0 * g1[s] * wst * g[j][k2][t];
                        }
                    }
                }
            }
        }
        for k in 0..n {
            h[k][k] += 2.0 * r;
        }
        // Move suppression: r_Δ·Σ (δu_j − δu_{j−1})², δu_{−1} the last sample's.
        let rd = MOVE_SUPPRESSION * r;
        for k in 0..n {
            h[k][k] += 2.0 * rd * if k + 1 < n { 2.0 } else { 1.0 };
            if k + 1 < n {
                h[k][k + 1] -= 2.0 * rd;
            }
        }
        f[0] -= 2.0 * rd * self.last_du[i];
        h[n][n] = 2.0 * SLACK_WEIGHT;
        h[n + 1][n + 1] = 2.0 * POSITION_SLACK_WEIGHT;
        (h, f)
    }

    /// The constraints `A·w + s = b`, `s ≥ 0`, by rows: the command limit, the soft swing bound,
    /// the soft travel and tracking band, slacks non-negative.
    fn constraints(&self, i: usize, horizon: &Horizon, prediction: &Prediction) -> (Vec<Vec<f64>>, Vec<f64>) {
        let Prediction { c, g } = prediction;
        let n = HORIZON;
        let nv = n + 2;
        let lim = self.lqr.config().command_limit[i];
        let mut rows: Vec<Vec<f64>> = Vec::with_capacity(6 * n + 1);
        let mut rhs: Vec<f64> = Vec::with_capacity(6 * n + 1);
        for k in 0..n {
            let u_ff = horizon.feedforward[k][i];
            let mut row = vec![0.0; nv];
            row[k] = 1.0;
            rows.push(row.clone());
            rhs.push(lim - u_ff);
            row[k] = -1.0;
            rows.push(row);
            rhs.push(lim + u_ff);
        }
        let [lo, hi] = self.limits.travel[i];
        for j in FIRST_CONSTRAINED..=n {
            let xr = horizon.position[j][i];
            // The swing bound (slack ε_θ); the travel and the tracking band (slack ε_x, far
            // dearer: the swing bound gives way first, the trolley does not run from its path).
            let position_hi = (hi - xr).min(TRACKING_BAND);
            let position_lo = (lo - xr).max(-TRACKING_BAND);
            for (state, bound_hi, bound_lo, slack) in
                [(2, self.limits.swing, -self.limits.swing, n), (0, position_hi, position_lo, n + 1)]
            {
                let mut row: Vec<f64> = (0..n).map(|k| g[j][k][state]).collect();
                row.extend([0.0, 0.0]);
                row[slack] = -1.0;
                rows.push(row.clone());
                rhs.push(bound_hi - c[j][state]);
                for v in row.iter_mut().take(n) {
                    *v = -*v;
                }
                rows.push(row);
                rhs.push(c[j][state] - bound_lo);
            }
        }
        for slack in [n, n + 1] {
            let mut row = vec![0.0; nv];
            row[slack] = -1.0;
            rows.push(row);
            rhs.push(0.0);
        }
        (rows, rhs)
    }
}

impl ControlMethod for Mpc {
    fn step(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> [f64; 3] {
        let start = Instant::now();
        let input = self.lqr.begin(measurement, command);
        let mut u: [f64; 3] = std::array::from_fn(|i| input.feedforward[i] + input.lqr[i]);
        self.iterations = 0;
        self.fallbacks = 0;
        let horizon = self.horizon(&input, command.zone);
        for i in 0..2 {
            let solved = self.solve(i, input.state[i], &horizon);
            match solved {
                Some((du, slack)) => {
                    u[i] = input.feedforward[i] + du;
                    self.slack[i] = slack;
                }
                _ => {
                    self.fallbacks += 1;
                    self.slack[i] = f64::NAN;
                    // The last program's move for the present block, while it lasts.
                    if let Some((plan, since)) = &mut self.solved_plan[i] {
                        *since += 1;
                        if let Some(du) = plan.get(*since / N_BLOCK) {
                            u[i] = input.feedforward[i] + du;
                        }
                    }
                }
            }
            self.last_du[i] = u[i] - input.feedforward[i];
        }
        let volts = self.lqr.finish(&input, command, u);
        self.k += 1;
        self.solve_us = start.elapsed().as_secs_f64() * 1e6;
        volts
    }
    fn reference(&self) -> Reference {
        self.lqr.reference()
    }
    fn reset(&mut self, at: [f64; 3]) {
        self.lqr.reset(at);
        self.last_du = [0.0; 2];
        self.solved_plan = [None; 2];
    }
}

const SOLVE: Signal =
    Signal::new("mpc_solve_us", "us", "wall-clock time of the step's two solves and the step");
const ITERATIONS: Signal =
    Signal::new("mpc_iterations", "-", "most interior-point iterations of the step's solves");
const FALLBACK: Signal = Signal::new(
    "mpc_fallback",
    "-",
    "axes whose solve did not converge this step (the last program's move applied, or the LQR gain once it ran out)",
);
const SLACK: [Signal; 2] = [
    Signal::new("mpc_slack_x", "rad", "slack of the soft swing and travel constraints (0: met)"),
    Signal::new("mpc_slack_y", "rad", "slack of the soft swing and travel constraints (0: met)"),
];

impl Signals for Mpc {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        self.lqr.visit(f);
        f(&SOLVE, Value::Real(self.solve_us));
        f(&ITERATIONS, Value::Int(self.iterations as i64));
        f(&FALLBACK, Value::Int(self.fallbacks as i64));
        for j in 0..2 {
            f(&SLACK[j], Value::Real(self.slack[j]));
        }
    }
}

/// `mpc` for the crane of `desc` following `plan`: the LQR's model and weights, the plan's
/// workspace as the travel, and the swing bound of [`crane_control::MethodOptions::mpc_swing_limit`]
/// or its default.
pub fn build(desc: &Description, plan: &Plan) -> Result<Mpc, ControllerError> {
    let ws = plan.workspace();
    let weights = build::lqr_weights(desc);
    let lqr = build::lqr(desc, plan)?;
    // A swing bound below the angle at which the load hangs while the plan accelerates,
    // `atan(a/g)`, cannot be met on the plan's path: the trolley would have to leave it.
    let g = desc.crane.gravity;
    let accel = plan
        .moves()
        .iter()
        .flat_map(|m| [m.trolley(0).accel_peak().abs(), m.trolley(1).accel_peak().abs()])
        .fold(0.0, f64::max);
    let hanging = (accel / g).atan().to_degrees();
    let swing = match desc.options.mpc_swing_limit {
        Some(v) => {
            crane_model::params::require_in(
                "controller.mpc_swing_limit",
                v.to_degrees(),
                hanging,
                30.0,
                "at least the angle atan(a/g) at which the load hangs while the plan accelerates, at most 30 deg",
            )?;
            v
        }
        None => SWING_LIMIT_DEG.max(HANGING_MARGIN * hanging).to_radians(),
    };
    // The plan's workspace already keeps the supervisor's margin from the ends.
    let limits = MpcLimits { swing, travel: [[ws.x.min, ws.x.max], [ws.y.min, ws.y.max]] };
    Mpc::new(lqr, weights, limits, *plan)
}
