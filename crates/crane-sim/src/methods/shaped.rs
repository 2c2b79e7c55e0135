//! Input-shaped references (`zv`, `zvd`, `ei`): the plan's trolley references convolved with a
//! shaper whose period follows the rope length ([`crane_control::shaper`]), tracked by the
//! paper's loop (feedback, observer and the feedforward (27), no load-swing control (39)), with
//! swing damping in the dwells and at rest.

use crane_control::controller::{IntegralAction, MassEstimate, RestDamping, SwingRegulator};
use crane_control::friction::FrictionEstimate;
use crane_control::planner::Plan;
use crane_control::shaper::{ShapedPlanner, Shaper, ShaperKind};
use crane_control::{Controller, ControllerConfig, ControllerError};

use super::{BoxedMethod, BoxedSource, MethodSpec};
use crate::experiment::Experiment;

fn build(exp: &Experiment, plan: &Plan) -> Result<BoxedMethod, ControllerError> {
    // The default pull (1.5 rad/s) even on a slow pendulum: the shapers leave almost no swing,
    // and a weaker pull lets the damping of a coarse angle encoder's noise walk the trolley off
    // its target (39 mm in a dwell on experiments/gantry.toml at 0.3 rad/s).
    let rest_damping =
        Some(RestDamping { restore: RestDamping::default().restore, ..super::rest_damping(exp, plan) });
    let integral = Some(IntegralAction::default());
    let mass_estimate = Some(MassEstimate::default());
    let cfg = ControllerConfig {
        rest_damping,
        integral,
        mass_estimate,
        ..exp.controller.with_switches(true, false)
    };
    Ok(Box::new(Controller::new(cfg, plan.start())?))
}

fn source(exp: &Experiment, plan: &Plan, kind: ShaperKind) -> BoxedSource {
    Box::new(ShapedPlanner::new(*plan, Shaper::of(kind), exp.controller.params.gravity))
}

/// ZV-shaped references.
pub const ZV: MethodSpec = MethodSpec {
    name: "zv",
    summary: "ZV-shaped references (Singer-Seering; period 2*pi*sqrt(l/g) following the rope) on the paper's tracking loop, damping at rest",
    compared: true,
    build,
    source: |e, p| source(e, p, ShaperKind::Zv),
};
/// ZVD-shaped references.
pub const ZVD: MethodSpec = MethodSpec {
    name: "zvd",
    summary: "ZVD-shaped references (robust to the period, a whole period long) on the paper's tracking loop, damping at rest",
    compared: true,
    build,
    source: |e, p| source(e, p, ShaperKind::Zvd),
};
/// EI-shaped references.
pub const EI: MethodSpec = MethodSpec {
    name: "ei",
    summary: "EI-shaped references (Singhose, 5 % tolerance, the widest insensitivity) on the paper's tracking loop, damping at rest",
    compared: true,
    build,
    source: |e, p| source(e, p, ShaperKind::Ei),
};

/// The controller of `zvd-damped` for the crane and plan of `exp`.
pub fn zvd_damped_controller(exp: &Experiment, plan: &Plan) -> Result<Controller, ControllerError> {
    let regulator = Some(SwingRegulator {
        accel_limit: 2.0 * exp.limits.a_max,
        bounds: super::bounds(exp, plan),
        ..SwingRegulator::default()
    });
    // The integrator runs in motion too: the shaped path is swing-free only if the trolley
    // follows it, and damping other than Table 1's leaves it mm behind at speed.
    // The trolleys' Coulomb friction is learnt while they slide (`[controller]
    // friction_estimate`): with Table 1's, a trolley of more friction follows the regulator's
    // sub-millimetre corrections at rest in stick-slip and the swing it should drain stays.
    let integral = Some(IntegralAction { speed: f64::INFINITY, ..IntegralAction::default() });
    let cfg = ControllerConfig {
        regulator,
        integral,
        mass_estimate: Some(MassEstimate::default()),
        friction_estimate: exp.friction_estimate.then(FrictionEstimate::default),
        ..exp.controller.with_switches(true, false)
    };
    Controller::new(cfg, plan.start())
}

/// The ZVD-shaped planner that keeps its own path ([`ShapedPlanner::feedforward`]), its moves
/// arriving in position ([`crane_control::shaper::InPosition`], `[controller] arrival_wait`).
pub fn zvd_feedforward(exp: &Experiment, plan: &Plan) -> BoxedSource {
    let planner =
        ShapedPlanner::feedforward(*plan, Shaper::of(ShaperKind::Zvd), exp.controller.params.gravity);
    let wait = crane_control::shaper::InPosition { max: exp.arrival_wait, ..Default::default() };
    Box::new(planner.with_arrival_wait(wait))
}

fn build_damped(exp: &Experiment, plan: &Plan) -> Result<BoxedMethod, ControllerError> {
    Ok(Box::new(zvd_damped_controller(exp, plan)?))
}

/// ZVD-shaped references with the swing regulated about them in every zone.
pub const ZVD_DAMPED: MethodSpec = MethodSpec {
    name: "zvd-damped",
    summary: "ZVD-shaped path as feedforward, swing and offset from it regulated by state feedback in every zone (poles at the pendulum's frequency), integral action in motion, the trolleys' Coulomb friction learnt while they slide; each move arrives in position (at most [controller] arrival_wait, 2 s, past its path's end)",
    compared: true,
    build: build_damped,
    source: zvd_feedforward,
};
