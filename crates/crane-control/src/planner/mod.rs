//! Reference trajectories and the real-time motion planner of section 5.
//!
//! A move follows the typical anti-swing trajectory: x and y move together on LSPB profiles
//! ("linear segments with parabolic blends", Fig. 4) with blend time `t_b` and end time `t_f`;
//! the load is lifted by an LSPB on `l` during the accelerating zone `[0, t_b)`, carried without
//! hoisting in the constant-velocity zone, and lowered in the decelerating zone.
//!
//! The planner feeds the reference model (24) with the sample-averaged LSPB accelerations
//! `a[k] = (v(t_{k+1}) − v(t_k))/Ts`, so the reference velocity equals the LSPB velocity at every
//! sample. At `t = t_f − t_b` it re-plans the decelerating zone (Steps 1–3, Fig. 6) from the
//! reference model's deviated position `x_rd`, which load-swing control has moved off the
//! original path:
//!
//! - Step 1: correction velocities `v_rc = 2·(x_rf − x_rd)/(t_b + Ts)`. The paper's
//!   `2·(x_rf − x_rd)/t_b` is the continuous-time formula; with the rectangular integration of
//!   (25) only the `t_b + Ts` form ends exactly on the target (and it gives `v_rc = v_r` when
//!   nothing deviated).
//! - If either `|v_rc| > v_max`, `t_b` is extended (the longer axis wins) and the hoisting is
//!   flagged for re-timing.
//! - Step 2: correction accelerations `u_c = −v_rc/t_b` (reading notes §4: the sign). If either
//!   exceeds `a_max`, `t_b` is extended again. The paper falls back to the nominal velocities
//!   here, which is not always the shortest zone and can still violate `a_max` for a small
//!   deviation; this planner takes the smallest `t_b` (a multiple of `Ts`) that satisfies both
//!   limits on both axes, found in closed form (both limits are monotone in `t_b`).
//! - Step 3: the reference model is reset to `[x_rd, v_rc]` and the hoisting LSPB that lowers
//!   the load follows the (possibly extended) zone, still ending at the set-down length.
//!
//! The re-plan is a fixed sequence of at most [`MAX_REPLAN_CYCLES`] blocks of the flowchart.

mod lspb;
mod plan;
mod presets;
pub(crate) mod replan;

pub use lspb::Lspb;
pub use plan::{
    design_move, Limits, Move, Plan, PlanError, MAX_DWELL, MAX_MOVES, MAX_MOVE_TIME, MAX_REPLAN_CYCLES,
};
pub use presets::{Preset, Table2};
pub use replan::{replan, Replan};

use crate::reference::{stopping_point, Reference, ReferenceCommand, ReferenceOutput, ReferenceSource, Zone};
use crate::signals::{visit_each, Signal, Signals, Value};

/// Where the planner is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// In move `index`, sample `k` from its start; `decel` once re-planned.
    Moving { k: u32, decel: Option<Replan> },
    /// Dwelling after move `index`, sample `k` of the dwell.
    Dwelling { k: u32 },
    /// All moves done.
    Finished,
}

/// What the planner did this sample, besides the command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannerOutput {
    /// The command for the controller.
    pub command: ReferenceCommand,
    /// Index of the current move (the last one once finished).
    pub move_index: usize,
    /// The original (not re-planned, not corrected) reference `[pos, vel, acc]` of x, y, l.
    pub nominal: [[f64; 3]; 3],
    /// The re-plan made at this sample, if any.
    pub replan: Option<Replan>,
    /// True on the sample a move's decelerating zone has ended (the reference is at its target).
    pub move_done: bool,
}

/// The real-time reference generator: runs a [`Plan`] sample by sample.
#[derive(Clone, Copy, Debug)]
pub struct Planner {
    // parameters
    plan: Plan,
    // state
    index: usize,
    phase: Phase,
    /// Reference to snap to at the next sample (end of a decelerating zone).
    snap: Option<Reference>,
    /// The nominal reference of the last sample, for the signals.
    nominal: [[f64; 3]; 3],
    /// Per trolley axis: the reference is being pulled back to the plan, away from an end.
    guard: [bool; 2],
}

/// Distance from the ends of the plan's workspace at which the edge guard acts \[m\].
pub(crate) const EDGE_GUARD: f64 = 0.005;
/// Natural frequency of the edge guard's pull back to the plan \[rad/s\].
const GUARD_OMEGA: f64 = 2.0;

impl Planner {
    /// A planner at the start of `plan`.
    pub fn new(plan: Plan) -> Self {
        Planner {
            plan,
            index: 0,
            phase: Phase::Moving { k: 0, decel: None },
            snap: None,
            nominal: [[0.0; 3]; 3],
            guard: [false; 2],
        }
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// True once every move and dwell is done.
    pub fn finished(&self) -> bool {
        matches!(self.phase, Phase::Finished)
    }

    /// One sample. `reference` is the reference model's state `x_rm[k]` before this sample.
    pub fn step(&mut self, reference: &Reference) -> PlannerOutput {
        let out = self.advance(reference);
        self.nominal = out.nominal;
        out
    }

    fn advance(&mut self, reference: &Reference) -> PlannerOutput {
        let ts = self.plan.ts();
        let m = self.plan.moves()[self.index];
        // After a decelerating zone the reference sits on the target at rest up to the rounding
        // of the integration, which the snap removes.
        let reset = self.snap.take();
        let nb = libm::round(m.t_b / ts) as u32;
        let nf = libm::round(m.t_f / ts) as u32;
        let mut out = PlannerOutput {
            command: ReferenceCommand { reset, ..Default::default() },
            move_index: self.index,
            nominal: [[0.0; 3]; 3],
            replan: None,
            move_done: false,
        };
        match self.phase {
            Phase::Moving { k, decel } => {
                let t = k as f64 * ts;
                out.nominal = m.nominal(t);
                if k < nf - nb {
                    let lift = m.lift();
                    out.command.accel = [
                        m.trolley(0).sample_accel(t, ts),
                        m.trolley(1).sample_accel(t, ts),
                        if k < nb { lift.sample_accel(t, ts) } else { 0.0 },
                    ];
                    out.command.zone = if k < nb { Zone::Accelerating } else { Zone::ConstantVelocity };
                    out.command.swing_control = [true; 2];
                    self.edge_guard(reference, &out.nominal, &mut out.command);
                    self.phase = Phase::Moving { k: k + 1, decel: None };
                } else {
                    let r = match decel {
                        Some(r) => r,
                        None => {
                            let r = replan(
                                [reference[0][0], reference[1][0]],
                                m.to,
                                nb,
                                [reference[2][0], m.rope_end],
                                m.hoist_blend,
                                self.plan.limits(),
                                ts,
                            );
                            out.replan = Some(r);
                            out.command.reset = Some([
                                [r.deviated[0], r.velocity[0]],
                                [r.deviated[1], r.velocity[1]],
                                reference[2],
                            ]);
                            r
                        }
                    };
                    let j = k - (nf - nb);
                    let tj = j as f64 * ts;
                    out.command.accel = [r.accel[0], r.accel[1], r.hoist.sample_accel(tj, ts)];
                    out.command.zone = Zone::Decelerating;
                    if j + 1 >= r.samples {
                        out.move_done = true;
                        self.snap = Some([[m.to[0], 0.0], [m.to[1], 0.0], [m.rope_end, 0.0]]);
                        self.phase = if m.dwell > 0.0 { Phase::Dwelling { k: 0 } } else { self.next_move() };
                    } else {
                        self.phase = Phase::Moving { k: k + 1, decel: Some(r) };
                    }
                }
            }
            Phase::Dwelling { k } => {
                out.nominal = m.nominal(m.t_f);
                out.command.zone = Zone::Dwell;
                let n = libm::round(m.dwell / ts) as u32;
                self.phase = if k + 1 >= n { self.next_move() } else { Phase::Dwelling { k: k + 1 } };
            }
            Phase::Finished => {
                out.nominal = m.nominal(m.t_f);
                out.command.zone = Zone::Dwell;
            }
        }
        out
    }

    /// The edge guard. Load-swing control moves the reference off the planned path (section 5),
    /// and the decelerating zone brings it back; on a long accelerating zone the drift can take
    /// the reference toward an end of the workspace. When the reference, braking now at `a_max`,
    /// would stop within [`EDGE_GUARD`] of an end, swing control is switched off on that axis and
    /// the reference is pulled back to the plan (critically damped, within `a_max`) until it is on
    /// it again. Away from the ends nothing changes.
    fn edge_guard(&mut self, reference: &Reference, nominal: &[[f64; 3]; 3], command: &mut ReferenceCommand) {
        let ws = self.plan.workspace();
        let a_max = self.plan.limits().a_max;
        let ts = self.plan.ts();
        for (i, range) in [ws.x, ws.y].iter().enumerate() {
            let [p, v] = reference[i];
            let stop = stopping_point(p, v, a_max, ts);
            let near = stop > range.max - EDGE_GUARD || stop < range.min + EDGE_GUARD;
            let (dev, dv) = (p - nominal[i][0], v - nominal[i][1]);
            if near && libm::fabs(dev) > EDGE_GUARD {
                self.guard[i] = true;
            } else if libm::fabs(dev) < 1e-3 && libm::fabs(dv) < 1e-3 {
                self.guard[i] = false;
            }
            if self.guard[i] {
                let w = GUARD_OMEGA;
                let pull = -w * w * dev - 2.0 * w * dv;
                command.accel[i] = (command.accel[i] + pull).clamp(-a_max, a_max);
                command.swing_control[i] = false;
            }
        }
    }

    fn next_move(&mut self) -> Phase {
        if self.index + 1 < self.plan.moves().len() {
            self.index += 1;
            Phase::Moving { k: 0, decel: None }
        } else {
            Phase::Finished
        }
    }
}

impl ReferenceSource for Planner {
    fn next(&mut self, reference: &Reference, _measurement: &crate::Measurement) -> ReferenceOutput {
        let p = self.step(reference);
        ReferenceOutput {
            command: p.command,
            progress: crate::reference::Progress {
                move_index: Some(p.move_index),
                arrived: p.move_done,
                replan: p.replan,
            },
        }
    }
    fn finished(&self) -> bool {
        Planner::finished(self)
    }
}

pub(crate) const NOMINAL: [[Signal; 3]; 3] = [
    [
        Signal::new("x_nom", "m", "original LSPB reference, before correction and re-plan"),
        Signal::new("y_nom", "m", "original LSPB reference, before correction and re-plan"),
        Signal::new("l_nom", "m", "original hoisting LSPB reference"),
    ],
    [
        Signal::new("vx_nom", "m/s", "original LSPB velocity"),
        Signal::new("vy_nom", "m/s", "original LSPB velocity"),
        Signal::new("vl_nom", "m/s", "original hoisting LSPB velocity"),
    ],
    [
        Signal::new("ax_nom", "m/s^2", "original LSPB acceleration"),
        Signal::new("ay_nom", "m/s^2", "original LSPB acceleration"),
        Signal::new("al_nom", "m/s^2", "original hoisting LSPB acceleration"),
    ],
];

impl Signals for Planner {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        for (j, s) in NOMINAL.iter().enumerate() {
            visit_each(f, s, self.nominal.map(|r| r[j]));
        }
    }
}
