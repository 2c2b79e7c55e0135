//! The registry of control methods: a name, what it is, and how to build it for an experiment.
//!
//! A new method is one file here (or in `crane-control`, for the `no_std` law) that implements
//! [`crane_control::ControlMethod`], plus one line in [`METHODS`]. It then runs through
//! `crane run --method NAME`, `[controller] method = "NAME"`, sweeps and comparisons, under the
//! same supervisor, sensors, plant and metrics as every other method.

pub mod lqr;
pub mod mpc;
mod open_loop;
mod paper;
mod shaped;
mod zero;
pub mod zvd_mpc;

pub use open_loop::Schedule;

use crane_control::controller::RestDamping;
use crane_control::method::Control;
use crane_control::planner::{Plan, Planner};
use crane_control::supervisor::Supervisor;
use crane_control::{ControlMethod, ControllerError, ReferenceSource};

use crate::experiment::Experiment;

/// A control stack the loop can hold.
pub type BoxedControl = Box<dyn Control + Send>;
/// A control method the registry builds.
pub type BoxedMethod = Box<dyn ControlMethodSend>;
/// How a registered method is built for an experiment's crane and controller configuration, at
/// the plan's start.
pub type Build = fn(&Experiment, &Plan) -> Result<BoxedMethod, ControllerError>;
/// A reference source the registry builds.
pub type BoxedSource = Box<dyn ReferenceSourceSend>;
/// How a registered method's reference source is built for an experiment's plan.
pub type SourceBuild = fn(&Experiment, &Plan) -> BoxedSource;

/// Swing damping at rest for the crane and plan of `exp`: the defaults of [`RestDamping`], the
/// planner's `a_max`, and a pull back to the target at most 0.3 times the pendulum's frequency on
/// the plan's longest rope (1.5 rad/s on the lab rig, whose pendulum is 4 to 10 times faster;
/// 0.3 rad/s on a 10 m rope, where 1.5 would pull the trolley back before the swing drains).
pub fn rest_damping(exp: &Experiment, plan: &Plan) -> RestDamping {
    let longest =
        plan.moves().iter().flat_map(|m| [m.rope_start, m.rope_lift, m.rope_end]).fold(0.0, f64::max);
    let pendulum = (exp.controller.params.gravity / longest.max(1e-3)).sqrt();
    let d = RestDamping::default();
    RestDamping {
        accel_limit: exp.limits.a_max,
        restore: d.restore.min(0.3 * pendulum),
        bounds: bounds(exp, plan),
        ..d
    }
}

/// Where damping at rest may take the trolleys' reference, `[[x_min, x_max], [y_min, y_max]]`:
/// the plan's workspace (the crane's less the supervisor's margin) less the margin once more, the
/// room the trolley needs to follow its reference and stay out of the supervisor's band.
pub fn bounds(exp: &Experiment, plan: &Plan) -> [[f64; 2]; 2] {
    let w = plan.workspace();
    let m = exp.supervisor.margin;
    [[w.x.min + m, w.x.max - m], [w.y.min + m, w.y.max - m]]
}

/// The paper's planner (section 5): LSPB references with the decelerating-zone re-plan.
pub fn planner(_exp: &Experiment, plan: &Plan) -> BoxedSource {
    Box::new(Planner::new(*plan))
}

/// A registered method.
#[derive(Clone, Copy)]
pub struct MethodSpec {
    /// The name in files, on the command line and in JSON.
    pub name: &'static str,
    /// One line on what it is.
    pub summary: &'static str,
    /// Whether `crane compare` runs it when no `--methods` are given.
    pub compared: bool,
    /// Builds it.
    pub build: Build,
    /// Builds the reference source it follows ([`planner`] for most).
    pub source: SourceBuild,
}

impl PartialEq for MethodSpec {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl std::fmt::Debug for MethodSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name)
    }
}

/// A control method that can move to another thread (sweeps run in parallel).
pub trait ControlMethodSend: ControlMethod + Send {}
impl<T: ControlMethod + Send> ControlMethodSend for T {}

/// A reference source that can move to another thread.
pub trait ReferenceSourceSend: ReferenceSource + Send {}
impl<T: ReferenceSource + Send> ReferenceSourceSend for T {}

impl ControlMethod for BoxedMethod {
    fn step(&mut self, m: &crane_control::Measurement, c: &crane_control::ReferenceCommand) -> [f64; 3] {
        (**self).step(m, c)
    }
    fn reference(&self) -> crane_control::Reference {
        (**self).reference()
    }
    fn reset(&mut self, at: [f64; 3]) {
        (**self).reset(at)
    }
    fn load_mass_estimate(&self) -> Option<f64> {
        (**self).load_mass_estimate()
    }
}

impl crane_control::Signals for BoxedMethod {
    fn visit(&self, f: &mut dyn FnMut(&crane_control::Signal, crane_control::Value)) {
        (**self).visit(f)
    }
}

impl ReferenceSource for BoxedSource {
    fn next(
        &mut self,
        reference: &crane_control::Reference,
        measurement: &crane_control::Measurement,
    ) -> crane_control::reference::ReferenceOutput {
        (**self).next(reference, measurement)
    }
    fn finished(&self) -> bool {
        (**self).finished()
    }
}

impl crane_control::Signals for BoxedSource {
    fn visit(&self, f: &mut dyn FnMut(&crane_control::Signal, crane_control::Value)) {
        (**self).visit(f)
    }
}

/// Every method, in the order comparisons list them.
pub const METHODS: &[MethodSpec] = &[
    paper::I,
    paper::II,
    paper::III,
    paper::DAMPED,
    shaped::ZV,
    shaped::ZVD,
    shaped::EI,
    shaped::ZVD_DAMPED,
    zvd_mpc::ZVD_MPC,
    lqr::LQR,
    mpc::MPC,
    zero::ZERO,
];

/// The method the README recommends and bare `crane` runs beside the paper's three:
/// `zvd-damped`. On the paper's fast experiment it arrives as still as `zvd` (ZVD-shaped
/// references, robust to the pendulum's period) within the same final error and voltage; on
/// cranes and loads it was not told about (`crane sweep experiments/sweep.toml`) it also takes out
/// what the path did not plan (a start swing, a gust on the way), where `zvd` arrives with it.
pub const RECOMMENDED: &str = "zvd-damped";

/// The method called `name`.
pub fn find(name: &str) -> Option<&'static MethodSpec> {
    METHODS.iter().find(|m| m.name == name)
}

/// The names, for messages: `"I", "II", "III", "zero"`.
pub fn names() -> String {
    METHODS.iter().map(|m| format!("\"{}\"", m.name)).collect::<Vec<_>>().join(", ")
}

/// The supervised stack of `method` following `plan`: planner, method, fault handling.
pub fn supervised(
    exp: &Experiment,
    plan: &Plan,
    method: &MethodSpec,
) -> Result<BoxedControl, ControllerError> {
    let m = (method.build)(exp, plan)?;
    let sup = Supervisor::new(exp.supervisor, exp.ts, (method.source)(exp, plan), m)?;
    Ok(Box::new(sup))
}
