//! `lqr`: full-state discrete LQR per trolley axis on position, velocity, swing angle, swing rate
//! and the integral of the position error, gain-scheduled on the rope length
//! ([`crane_control::lqr`]), following the paper's planner without load-swing correction.

use crane_control::lqr::{Lqr, LqrWeights};
use crane_control::planner::Plan;
use crane_control::ControllerError;

use super::{BoxedMethod, MethodSpec};
use crate::experiment::Experiment;

fn build(exp: &Experiment, plan: &Plan) -> Result<BoxedMethod, ControllerError> {
    let cfg = exp.controller.with_switches(true, false);
    Ok(Box::new(Lqr::new(
        cfg,
        LqrWeights::for_crane(exp.controller.voltage_limit, exp.position_resolution()),
        rope_range(plan),
        plan.start(),
    )?))
}

/// The rope lengths the gains are scheduled over: the plan's, 20 mm wider each way, inside the
/// plan's workspace. Outside the schedule the nearest gains hold.
pub fn rope_range(plan: &Plan) -> [f64; 2] {
    let ropes = plan.moves().iter().flat_map(|m| [m.rope_start, m.rope_lift, m.rope_end]);
    let (lo, hi) = ropes.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), l| (a.min(l), b.max(l)));
    let ws = plan.workspace().l;
    [(lo - 0.02).max(ws.min), (hi + 0.02).min(ws.max)]
}

/// The registration.
pub const LQR: MethodSpec = MethodSpec {
    name: "lqr",
    summary:
        "per-axis discrete LQR on trolley and swing with integral action, gain-scheduled on the rope length",
    compared: true,
    build,
    source: super::planner,
};
