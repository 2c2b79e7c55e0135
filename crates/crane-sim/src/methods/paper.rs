//! The paper's controller under its three scenarios (section 6.2): I feedback only, II with the
//! computed-torque feedforward (27), III with feedforward and load-swing control (39).

use crane_control::controller::RestDamping;
use crane_control::planner::Plan;
use crane_control::{check_swing_gain, Controller, ControllerConfig, ControllerError};

use super::{BoxedMethod, MethodSpec};
use crate::experiment::Experiment;

fn build(
    exp: &Experiment,
    plan: &Plan,
    feedforward: bool,
    swing: bool,
) -> Result<BoxedMethod, ControllerError> {
    let cfg = exp.controller.with_switches(feedforward, swing);
    check_swing_gain(&cfg, plan.max_hoist_speed())?;
    Ok(Box::new(Controller::new(cfg, plan.start())?))
}

/// Scenario I.
pub const I: MethodSpec = MethodSpec {
    name: "I",
    summary: "the paper's Scenario I: state feedback and observer, no feedforward, no swing control",
    compared: true,
    build: |e, p| build(e, p, false, false),
};
/// Scenario II.
pub const II: MethodSpec = MethodSpec {
    name: "II",
    summary: "the paper's Scenario II: with the computed-torque feedforward (27)",
    compared: true,
    build: |e, p| build(e, p, true, false),
};
/// Scenario III.
pub const III: MethodSpec = MethodSpec {
    name: "III",
    summary: "the paper's Scenario III: feedforward and load-swing control (39)",
    compared: true,
    build: |e, p| build(e, p, true, true),
};

/// Scenario III with swing damping in the dwells and at rest.
pub const DAMPED: MethodSpec = MethodSpec {
    name: "damped",
    summary: "Scenario III plus swing damping in the dwells and at rest (ζ = 0.5, the reference pulled back to the target)",
    compared: false,
    build: |e, p| {
        let cfg = ControllerConfig {
            rest_damping: Some(RestDamping { accel_limit: e.limits.a_max, ..RestDamping::default() }),
            ..e.controller.with_switches(true, true)
        };
        check_swing_gain(&cfg, p.max_hoist_speed())?;
        Ok(Box::new(Controller::new(cfg, p.start())?))
    },
};
