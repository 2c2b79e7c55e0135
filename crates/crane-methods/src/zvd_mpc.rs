//! `zvd-mpc`: `zvd-damped` with a predictive layer that plans the regulator's correction to each
//! arrival.
//!
//! `zvd-damped`'s regulator ([`crane_control::controller::SwingRegulator`]) is linear: a gust in
//! the last second and a half before the arrival leaves it swinging, or off its target while it
//! drains the swing. Within [`WINDOW`] of the arrival (the shaped planner hands the time,
//! [`crane_control::ReferenceCommand::arrival_in`]) and while something departs from the path,
//! this layer instead plans the correction `a` on the regulator's own model and state
//! (`d̈ = a`, `l·φ̈ = −a − g·φ` on the measured rope, exact zero-order hold at [`BLOCK`]·Ts, a
//! correction held per block):
//!
//! ```text
//! min  Σ_j w_j·(d_j²/D² + ḋ_j²/V² + (φ_j² + φ̇_j²/ω₀²)/Θ²) + Σ_k a_k²/(R·A)²
//! s.t. |a_k| ≤ A                              (the regulator's accel_limit)
//! ```
//!
//! over the blocks up to 1 s past the arrival, `w_j = 1` from the arrival on and
//! `[0.001, 0.3]` before it (the offset's and the swing's), `D = 0.3 mm` and `Θ = 0.3°` (the
//! issue's targets), `V = 0.375 mm/s`, `R = 1`,
//! solved by Clarabel every block; the first block's correction replaces the regulator's law
//! (the layer is the controller's [`crane_control::CorrectionPlanner`]). Elsewhere the regulator acts alone,
//! also while a move waits past its path's end to arrive in position
//! ([`crane_control::shaper::InPosition`], `[controller] arrival_wait`).
//!
//! The method needs `std` and a heap (the solver's); `zvd-damped` is the embeddable one.

use std::time::Instant;

use crane_control::build;
use crane_control::controller::PlanStep;
use crane_control::planner::Plan;
use crane_control::signals::{Signal, Signals, Value};
use crane_control::{Controller, ControllerError, CorrectionPlanner, Description};

use crate::qp::solve_qp;

/// How long before an arrival the layer may plan \[s\].
pub const WINDOW: f64 = 2.5;
/// How long past the arrival the plan looks \[s\].
pub(crate) const AFTER: f64 = 1.0;
/// Samples per planned block.
pub const BLOCK: usize = 5;
/// Weights of the blocks before the arrival, relative to those from it on, of the offset
/// `(d, ḋ)` and of the swing `(φ, φ̇)`: on the way the trolley may leave the path to drain a
/// swing, at the arrival it may not (the sweeps that chose them: `docs/design-notes.md`).
pub(crate) const BEFORE_WEIGHT: [f64; 2] = [0.001, 0.3];
/// `D` of the cost: the issue's 0.3 mm \[m\].
const OFFSET_SCALE: f64 = 3e-4;
/// `V` of the cost \[m/s\]: a trolley that arrives creeping does not stay on its target; a
/// tighter `V` makes the swing pay (`docs/design-notes.md`).
const RATE_SCALE: f64 = 3.75e-4;
/// The correction's cost scale `R` (a correction of `R·A` costs as much as one target's miss).
const EFFORT: f64 = 1.0;
/// Interior-point iterations a solve may take (the regulator's own law otherwise).
const MAX_ITERATIONS: u32 = 40;
/// Below these the layer leaves the regulator alone: swing amplitude \[rad\], offset \[m\],
/// offset rate \[m/s\].
const ENGAGE: [f64; 3] = [0.002, 3e-4, 3e-3];

/// The layer above a `zvd-damped` controller's regulator.
#[derive(Clone, Copy, Debug)]
pub struct Planner {
    limit: f64,
    gravity: f64,
    ts: f64,
    /// The planned corrections of the current block on (x, y) and where in it the step is.
    plan: Option<[f64; 2]>,
    in_block: usize,
    solve_us: f64,
    fallbacks: i64,
}

/// `[A, B]` of `d̈ = a`, `l·φ̈ = −a − g·φ` held over `dt` (exact zero-order hold) for the state
/// `[d, ḋ, φ, φ̇]`.
pub fn exact_zoh(rope: f64, gravity: f64, dt: f64) -> ([[f64; 4]; 4], [f64; 4]) {
    let w = (gravity / rope).sqrt();
    let (s, c) = (w * dt).sin_cos();
    let a = [[1.0, dt, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, c, s / w], [0.0, 0.0, -w * s, c]];
    let b = [dt * dt / 2.0, dt, -(1.0 - c) / (w * w) / rope, -s / w / rope];
    (a, b)
}

/// The planned corrections `a_k` \[m/s²\], one per block of `BLOCK·ts`, from the regulator's
/// state `z0 = [d, ḋ, φ, φ̇]` on a rope of `rope` \[m\] with the arrival `arrival_in` \[s\] away,
/// within `|a_k| ≤ limit`; `None` if the solver did not converge within its budget.
pub fn plan(z0: [f64; 4], rope: f64, arrival_in: f64, limit: f64, gravity: f64, ts: f64) -> Option<Vec<f64>> {
    let dt = BLOCK as f64 * ts;
    let n = (((arrival_in + AFTER) / dt).ceil() as usize).max(2);
    let (a, b) = exact_zoh(rope, gravity, dt);
    let w0 = (gravity / rope).sqrt();
    let theta = 0.3f64.to_radians();
    let q = [
        1.0 / OFFSET_SCALE.powi(2),
        1.0 / RATE_SCALE.powi(2),
        1.0 / theta.powi(2),
        1.0 / (theta * w0).powi(2),
    ];
    let r = 1.0 / (EFFORT * limit).powi(2);
    let mul = |m: &[[f64; 4]; 4], v: &[f64; 4]| -> [f64; 4] {
        std::array::from_fn(|s| (0..4).map(|t| m[s][t] * v[t]).sum::<f64>())
    };
    // z_j = c_j + Σ_k g[j][k]·a_k.
    let mut c = vec![[0.0; 4]; n + 1];
    let mut g = vec![vec![[0.0; 4]; n]; n + 1];
    c[0] = z0;
    for j in 0..n {
        c[j + 1] = mul(&a, &c[j]);
        for k in 0..=j {
            let mut next = mul(&a, &g[j][k]);
            if k == j {
                for (s, v) in next.iter_mut().enumerate() {
                    *v += b[s];
                }
            }
            g[j + 1][k] = next;
        }
    }
    // Cost ½·aᵀH·a + fᵀa (Clarabel's form).
    let mut h = vec![vec![0.0; n]; n];
    let mut f = vec![0.0; n];
    for j in 1..=n {
        let arrived = j as f64 * dt >= arrival_in - 1e-9;
        for s in 0..4 {
            let weight = if arrived {
                1.0
            } else if s < 2 {
                BEFORE_WEIGHT[0]
            } else {
                BEFORE_WEIGHT[1]
            };
            let ws = weight * q[s];
            for k1 in 0..j {
                let g1 = g[j][k1][s];
                if g1 == 0.0 {
                    continue;
                }
                f[k1] += 2.0 * ws * g1 * c[j][s];
                for k2 in k1..j {
                    h[k1][k2] += 2.0 * ws * g1 * g[j][k2][s];
                }
            }
        }
    }
    for (k, row) in h.iter_mut().enumerate() {
        row[k] += 2.0 * r;
    }
    let mut rows = Vec::with_capacity(2 * n);
    let mut rhs = Vec::with_capacity(2 * n);
    for k in 0..n {
        for sign in [1.0, -1.0] {
            let mut row = vec![0.0; n];
            row[k] = sign;
            rows.push(row);
            rhs.push(limit);
        }
    }
    let (_, x) = solve_qp(&h, &f, &rows, &rhs, MAX_ITERATIONS)?;
    x.filter(|x| x.iter().all(|v| v.is_finite()))
}

impl CorrectionPlanner for Planner {
    fn plan(&mut self, step: &PlanStep) -> Option<[f64; 2]> {
        let (command, measurement) = (step.command, step.measurement);
        let start = Instant::now();
        self.solve_us = 0.0;
        let moving = !matches!(
            command.zone,
            crane_control::Zone::Stopping
                | crane_control::Zone::Settling
                | crane_control::Zone::Dwell
                | crane_control::Zone::Idle
        );
        // While a move waits to arrive in position (its path ended: `arrival_in` 0) the
        // regulator acts alone: a plan whose arrival is now weighs the offset as much as the
        // swing and, friction holding the trolley, left the swing to ring.
        let window = command.arrival_in.filter(|&t| moving && t > 0.0 && t <= WINDOW);
        match window {
            Some(t) => {
                if self.plan.is_none() || self.in_block >= BLOCK {
                    let z = (step.offsets)();
                    let rope = measurement.l.max(1e-3);
                    let w0 = (self.gravity / rope).sqrt();
                    let engaged = z.iter().any(|z| {
                        z[2].hypot(z[3] / w0) > ENGAGE[0] || z[0].abs() > ENGAGE[1] || z[1].abs() > ENGAGE[2]
                    });
                    self.plan = if engaged {
                        let planned = [0, 1]
                            .map(|i| plan(z[i], rope, t, self.limit, self.gravity, self.ts).map(|p| p[0]));
                        self.fallbacks = planned.iter().filter(|p| p.is_none()).count() as i64;
                        match planned {
                            [Some(x), Some(y)] => Some([x, y]),
                            _ => None,
                        }
                    } else {
                        None
                    };
                    self.in_block = 0;
                    if engaged {
                        self.solve_us = start.elapsed().as_secs_f64() * 1e6;
                    }
                }
                self.in_block += 1;
            }
            None => self.plan = None,
        }
        self.plan
    }
    fn reset(&mut self) {
        self.plan = None;
    }
}

const ACTIVE: Signal =
    Signal::new("zvd_mpc_active", "-", "1 while the planned correction replaces the regulator's");
const SOLVE: Signal =
    Signal::new("zvd_mpc_solve_us", "us", "wall-clock time of the step's two solves (0: none this step)");
const FALLBACK: Signal = Signal::new("zvd_mpc_fallback", "-", "axes whose solve did not converge this step");

impl Signals for Planner {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        f(&ACTIVE, Value::Int(self.plan.is_some() as i64));
        f(&SOLVE, Value::Real(self.solve_us));
        f(&FALLBACK, Value::Int(self.fallbacks));
    }
}

/// `zvd-mpc`: `zvd-damped`'s controller ([`build::zvd_damped`]) with this layer planning its
/// regulator's correction.
pub fn build(desc: &Description, plan: &Plan) -> Result<Controller<Planner>, ControllerError> {
    let ctrl = build::zvd_damped(desc, plan)?;
    let limit = ctrl.config().regulator.map_or(desc.limits.a_max, |r| r.accel_limit);
    let planner = Planner {
        limit,
        gravity: desc.crane.gravity,
        ts: desc.ts,
        plan: None,
        in_block: 0,
        solve_us: 0.0,
        fallbacks: 0,
    };
    Ok(ctrl.with_planner(planner))
}
