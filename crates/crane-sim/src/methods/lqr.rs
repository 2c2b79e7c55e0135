//! `lqr`: full-state discrete LQR per trolley axis on position, velocity, swing angle, swing rate
//! and the integral of the position error, gain-scheduled on the rope length
//! ([`crane_control::lqr`]), following the paper's planner without load-swing correction.

use crane_control::lqr::{Lqr, LqrWeights};
use crane_control::planner::Plan;
use crane_control::ControllerError;

use super::{BoxedMethod, MethodSpec};
use crate::experiment::Experiment;

fn build(exp: &Experiment, plan: &Plan) -> Result<BoxedMethod, ControllerError> {
    let l = plan.workspace().l;
    let cfg = exp.controller.with_switches(true, false);
    Ok(Box::new(Lqr::new(cfg, LqrWeights::default(), [l.min, l.max], plan.start())?))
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
