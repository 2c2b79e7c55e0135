//! The embeddable methods built from a [`Description`] and a [`Plan`], `no_std` and without a
//! heap: the paper's scenarios and `damped` ([`paper`], [`damped`]), the shapers' tracking loop
//! ([`shaped`]) and their sources ([`shaped_source`]), `zvd-damped` ([`zvd_damped`],
//! [`zvd_feedforward`]) and `lqr` ([`lqr`]). The registry of the `crane-methods` crate names
//! each of them and adds those that need a heap.
//!
//! Each method is a [`crate::ControlMethod`] that follows a [`crate::ReferenceSource`]; a
//! [`crate::supervisor::Supervisor`] joins the two with fault handling:
//!
//! ```
//! use crane_control::description::Description;
//! use crane_control::planner::{Plan, Preset};
//! use crane_control::supervisor::Supervisor;
//! use crane_control::{build, Control, Measurement};
//!
//! let desc = Description::default();
//! let plan = Plan::round_trip(Preset::Fast, 1, 4.0, desc.limits, &desc.usable_workspace(), desc.ts).unwrap();
//! let method = build::zvd_damped(&desc, &plan).unwrap();
//! let source = build::zvd_feedforward(&desc, &plan);
//! let mut stack = Supervisor::new(desc.supervisor(), desc.ts, source, method).unwrap();
//! let [x, y, l] = plan.start();
//! let out = stack.step(&Measurement { x, y, l, ..Default::default() });
//! assert!(out.command.iter().all(|u| u.is_finite() && u.abs() <= 24.0));
//! ```

use crate::controller::{IntegralAction, MassEstimate, RestDamping, SwingRegulator};
use crate::description::Description;
use crate::friction::FrictionEstimate;
use crate::lqr::{Lqr, LqrWeights};
use crate::planner::{Plan, Planner};
use crate::shaper::{InPosition, ShapedPlanner, Shaper, ShaperKind};
use crate::{check_swing_gain, Controller, ControllerError};

/// Where damping at rest and the swing regulator may take the trolleys' reference,
/// `[[x_min, x_max], [y_min, y_max]]`: the plan's workspace (the crane's less the margin) less
/// the margin once more, the room the trolley needs to follow its reference and stay out of the
/// supervisor's band.
pub fn bounds(desc: &Description, plan: &Plan) -> [[f64; 2]; 2] {
    let w = plan.workspace();
    let m = desc.margin;
    [[w.x.min + m, w.x.max - m], [w.y.min + m, w.y.max - m]]
}

/// Swing damping at rest for the crane and plan: the defaults of [`RestDamping`], the planner's
/// `a_max`, and a pull back to the target at most 0.3 times the pendulum's frequency on the
/// plan's longest rope (on a long rope the default pull would bring the trolley back before the
/// swing drains).
pub(crate) fn rest_damping(desc: &Description, plan: &Plan) -> RestDamping {
    let longest =
        plan.moves().iter().flat_map(|m| [m.rope_start, m.rope_lift, m.rope_end]).fold(0.0, f64::max);
    let pendulum = libm::sqrt(desc.crane.gravity / longest.max(1e-3));
    let d = RestDamping::default();
    RestDamping {
        accel_limit: desc.limits.a_max,
        restore: d.restore.min(0.3 * pendulum),
        bounds: bounds(desc, plan),
        ..d
    }
}

/// The paper's controller (section 6.2) with the feedforward (27) and the swing correction (39)
/// switched: Scenario I `(false, false)`, II `(true, false)`, III `(true, true)`. The swing gain
/// must meet (43) for the plan's hoisting speed.
pub fn paper(
    desc: &Description,
    plan: &Plan,
    feedforward: bool,
    swing_control: bool,
) -> Result<Controller, ControllerError> {
    let cfg = desc.controller().with_switches(feedforward, swing_control);
    check_swing_gain(&cfg, plan.max_hoist_speed())?;
    if !feedforward {
        check_held_without_feedforward(desc)?;
    }
    Controller::new(cfg, plan.start())
}

/// Scenario I holds the load's weight by the hoist's position feedback alone, `k1` per metre of
/// error: the load hangs `|u_hold|/k1` below its reference at rest. Refused where that is beyond
/// the supervisor's follow bound, which would stop the crane on `not_following` as it starts
/// (0.18 m against 0.13 m on `experiments/gantry.toml`; 0.3 mm on the lab rig).
fn check_held_without_feedforward(desc: &Description) -> Result<(), ControllerError> {
    let sup = desc.supervisor();
    let k1 = desc.gains.axes[2].feedback[0];
    let deflection = libm::fabs(sup.hold_command[2]) / k1;
    if k1 > 0.0 && deflection > sup.follow_error[2] {
        return Err(ControllerError::Unheld {
            load: desc.crane.load_mass,
            deflection,
            bound: sup.follow_error[2],
        });
    }
    Ok(())
}

/// `damped`: Scenario III with swing damping in the dwells, at rest and in the decelerating zone
/// ([`RestDamping`]), integral action and the load's mass from the hoist.
pub fn damped(desc: &Description, plan: &Plan) -> Result<Controller, ControllerError> {
    let cfg = crate::ControllerConfig {
        rest_damping: Some(RestDamping { decelerating: true, ..rest_damping(desc, plan) }),
        integral: Some(IntegralAction::default()),
        mass_estimate: Some(MassEstimate::default()),
        ..desc.controller()
    };
    check_swing_gain(&cfg, plan.max_hoist_speed())?;
    Controller::new(cfg, plan.start())
}

/// The tracking loop of `zv`, `zvd` and `ei`: the paper's feedback, observer and feedforward
/// (27) without load-swing control, damping at rest, integral action and the load's mass.
pub fn shaped(desc: &Description, plan: &Plan) -> Result<Controller, ControllerError> {
    // The default pull even on a slow pendulum: the shapers leave almost no swing, and a weaker
    // pull lets the damping of a coarse angle encoder's noise walk the trolley off its target.
    let rest = RestDamping { restore: RestDamping::default().restore, ..rest_damping(desc, plan) };
    let cfg = crate::ControllerConfig {
        rest_damping: Some(rest),
        integral: Some(IntegralAction::default()),
        mass_estimate: Some(MassEstimate::default()),
        ..desc.controller().with_switches(true, false)
    };
    Controller::new(cfg, plan.start())
}

/// The references of `zv`, `zvd` or `ei`: the plan shaped with a period that follows the rope.
pub fn shaped_source(desc: &Description, plan: &Plan, kind: ShaperKind) -> ShapedPlanner {
    ShapedPlanner::new(*plan, Shaper::of(kind), desc.crane.gravity)
}

/// The controller of `zvd-damped`: the swing regulator about the shaped path within twice the
/// planner's `a_max`, integral action in motion too (the shaped path is swing-free only if the
/// trolley follows it), the load's mass and, where [`crate::description::MethodOptions`] asks,
/// the trolleys' Coulomb friction learnt while they slide.
pub fn zvd_damped(desc: &Description, plan: &Plan) -> Result<Controller, ControllerError> {
    let regulator = Some(SwingRegulator {
        accel_limit: 2.0 * desc.limits.a_max,
        bounds: bounds(desc, plan),
        ..SwingRegulator::default()
    });
    let cfg = crate::ControllerConfig {
        regulator,
        integral: Some(IntegralAction { speed: f64::INFINITY, ..IntegralAction::default() }),
        mass_estimate: Some(MassEstimate::default()),
        friction_estimate: desc.options.friction_estimate.then(FrictionEstimate::default),
        ..desc.controller().with_switches(true, false)
    };
    Controller::new(cfg, plan.start())
}

/// The source of `zvd-damped` and `zvd-mpc`: the ZVD-shaped planner that keeps its own path
/// ([`ShapedPlanner::feedforward`]), its moves arriving in position ([`InPosition`], at most
/// [`crate::description::MethodOptions::arrival_wait`] past the path's end).
pub fn zvd_feedforward(desc: &Description, plan: &Plan) -> ShapedPlanner {
    let planner = ShapedPlanner::feedforward(*plan, Shaper::of(ShaperKind::Zvd), desc.crane.gravity);
    planner.with_arrival_wait(InPosition { max: desc.options.arrival_wait, ..Default::default() })
}

/// The paper's planner (section 5): LSPB references with the decelerating-zone re-plan.
pub fn planner(plan: &Plan) -> Planner {
    Planner::new(*plan)
}

/// The rope lengths `lqr` and `mpc` schedule their gains over: the plan's, 20 mm wider each way,
/// inside the plan's workspace. Outside the schedule the nearest gains hold.
pub(crate) fn rope_range(plan: &Plan) -> [f64; 2] {
    let ropes = plan.moves().iter().flat_map(|m| [m.rope_start, m.rope_lift, m.rope_end]);
    let (lo, hi) = ropes.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), l| (a.min(l), b.max(l)));
    let ws = plan.workspace().l;
    [(lo - 0.02).max(ws.min), (hi + 0.02).min(ws.max)]
}

/// The weights of `lqr` and `mpc` for this crane ([`LqrWeights::for_crane`]).
pub fn lqr_weights(desc: &Description) -> LqrWeights {
    LqrWeights::for_crane(desc.command_limit, desc.position_resolution())
}

/// `lqr`: the per-axis LQR gain-scheduled over the plan's ropes 20 mm wider each way, following
/// the paper's planner.
pub fn lqr(desc: &Description, plan: &Plan) -> Result<Lqr, ControllerError> {
    Lqr::new(desc.controller().with_switches(true, false), lqr_weights(desc), rope_range(plan), plan.start())
}
