//! The paper's controller under its three scenarios (section 6.2): I feedback only, II with the
//! computed-torque feedforward (27), III with feedforward and load-swing control (39); and
//! `damped`, III with swing damping in the dwells and at rest.

use crane_control::controller::{IntegralAction, MassEstimate, RestDamping};
use crane_control::planner::Plan;
use crane_control::{check_swing_gain, Controller, ControllerConfig, ControllerError};

use super::{BoxedMethod, MethodSpec};
use crate::experiment::Experiment;

fn build(
    exp: &Experiment,
    plan: &Plan,
    feedforward: bool,
    swing: bool,
    rest_damping: bool,
) -> Result<BoxedMethod, ControllerError> {
    let rest_damping =
        rest_damping.then(|| RestDamping { decelerating: true, ..super::rest_damping(exp, plan) });
    // The methods beyond the paper (here `damped`) add integral action; I, II, III stay the paper's.
    let integral = rest_damping.map(|_| IntegralAction::default());
    let mass_estimate = rest_damping.map(|_| MassEstimate::default());
    let cfg = ControllerConfig {
        rest_damping,
        integral,
        mass_estimate,
        ..exp.controller.with_switches(feedforward, swing)
    };
    check_swing_gain(&cfg, plan.max_hoist_speed())?;
    Ok(Box::new(Controller::new(cfg, plan.start())?))
}

/// Scenario I.
pub const I: MethodSpec = MethodSpec {
    name: "I",
    summary: "the paper's Scenario I: state feedback and observer, no feedforward, no swing control",
    compared: true,
    build: |e, p| build(e, p, false, false, false),
    source: super::planner,
};
/// Scenario II.
pub const II: MethodSpec = MethodSpec {
    name: "II",
    summary: "the paper's Scenario II: with the computed-torque feedforward (27)",
    compared: true,
    build: |e, p| build(e, p, true, false, false),
    source: super::planner,
};
/// Scenario III.
pub const III: MethodSpec = MethodSpec {
    name: "III",
    summary: "the paper's Scenario III: feedforward and load-swing control (39)",
    compared: true,
    build: |e, p| build(e, p, true, true, false),
    source: super::planner,
};

/// Scenario III with swing damping in the dwells and at rest.
pub const DAMPED: MethodSpec = MethodSpec {
    name: "damped",
    summary: "Scenario III plus swing damping in the dwells and at rest (ζ = 0.5, the reference pulled back to the target)",
    compared: true,
    build: |e, p| build(e, p, true, true, true),
    source: super::planner,
};
