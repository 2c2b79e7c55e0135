//! The registry of control methods: a name, what it is, and how to build it from a plain
//! [`Description`] of the crane and the controller and a [`Plan`] of the moves. Nothing of a
//! simulation: a rig's runtime, a test or a binding builds any method here the same way.
//!
//! ```
//! use crane_control::planner::{Plan, Preset};
//! use crane_control::{Control, Description, Measurement};
//!
//! let desc = Description::default(); // the paper's lab rig
//! let plan = Plan::round_trip(Preset::Fast, 1, 4.0, desc.limits, &desc.usable_workspace(), desc.ts).unwrap();
//! let spec = crane_methods::find(crane_methods::RECOMMENDED).unwrap();
//! let mut stack = crane_methods::supervised(spec, &desc, &plan, desc.supervisor()).unwrap();
//! let [x, y, l] = plan.start();
//! let out = stack.step(&Measurement { x, y, l, ..Default::default() });
//! assert!(out.command.iter().all(|u| u.is_finite()));
//! ```
//!
//! A new method is one file (or, for a `no_std` law, one in `crane-control`) that implements
//! [`crane_control::ControlMethod`] and [`crane_control::Signals`], plus one line in
//! [`METHODS`]. It then runs through `crane run --method NAME`, `[controller] method = "NAME"`,
//! sweeps and comparisons, under the same supervisor, sensors, plant and metrics as every other
//! method. `zero.rs` is the smallest example.
//!
//! The methods that solve a quadratic program online, `mpc` and `zvd-mpc`, need a heap and the
//! Clarabel solver: they are behind the default feature `solver`; without it the registry holds
//! the embeddable methods only.

#[cfg(feature = "solver")]
pub mod mpc;
mod open_loop;
#[cfg(feature = "solver")]
mod qp;
mod zero;
#[cfg(feature = "solver")]
pub mod zvd_mpc;

pub use open_loop::Schedule;

use crane_control::build;
use crane_control::method::Control;
use crane_control::planner::Plan;
use crane_control::shaper::ShaperKind;
use crane_control::supervisor::{Supervisor, SupervisorConfig};
use crane_control::{ControlMethod, ControllerError, Description, ReferenceSource};

/// A control stack the loop can hold.
pub type BoxedControl = Box<dyn Control + Send>;
/// A control method the registry builds.
pub type BoxedMethod = Box<dyn ControlMethodSend>;
/// How a registered method is built for a crane and its controller, at the plan's start.
pub type Build = fn(&Description, &Plan) -> Result<BoxedMethod, ControllerError>;
/// A reference source the registry builds.
pub type BoxedSource = Box<dyn ReferenceSourceSend>;
/// How a registered method's reference source is built for a plan.
pub type SourceBuild = fn(&Description, &Plan) -> BoxedSource;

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
    /// Builds the reference source it follows (the paper's planner for most).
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
    fn set_stick(&mut self, stick: [f64; 3], suppression: bool) {
        (**self).set_stick(stick, suppression)
    }
}

impl crane_control::Signals for BoxedSource {
    fn visit(&self, f: &mut dyn FnMut(&crane_control::Signal, crane_control::Value)) {
        (**self).visit(f)
    }
}

/// The paper's planner (section 5): LSPB references with the decelerating-zone re-plan.
fn planner(_desc: &Description, plan: &Plan) -> BoxedSource {
    Box::new(build::planner(plan))
}

fn boxed<M: ControlMethodSend + 'static>(
    m: Result<M, ControllerError>,
) -> Result<BoxedMethod, ControllerError> {
    Ok(Box::new(m?))
}

fn shaped_source(desc: &Description, plan: &Plan, kind: ShaperKind) -> BoxedSource {
    Box::new(build::shaped_source(desc, plan, kind))
}

/// A method of shaped references on the paper's tracking loop, compared.
const fn shaped(name: &'static str, summary: &'static str, source: SourceBuild) -> MethodSpec {
    MethodSpec { name, summary, compared: true, build: |d, p| boxed(build::shaped(d, p)), source }
}

fn zvd_feedforward(desc: &Description, plan: &Plan) -> BoxedSource {
    Box::new(build::zvd_feedforward(desc, plan))
}

/// Every method, in the order comparisons list them.
pub const METHODS: &[MethodSpec] = &[
    MethodSpec {
        name: "I",
        summary: "the paper's Scenario I: state feedback and observer, no feedforward, no swing control",
        compared: true,
        build: |d, p| boxed(build::paper(d, p, false, false)),
        source: planner,
    },
    MethodSpec {
        name: "II",
        summary: "the paper's Scenario II: with the computed-torque feedforward (27)",
        compared: true,
        build: |d, p| boxed(build::paper(d, p, true, false)),
        source: planner,
    },
    MethodSpec {
        name: "III",
        summary: "the paper's Scenario III: feedforward and load-swing control (39)",
        compared: true,
        build: |d, p| boxed(build::paper(d, p, true, true)),
        source: planner,
    },
    MethodSpec {
        name: "damped",
        summary: "Scenario III plus swing damping in the dwells and at rest (ζ = 0.5, the reference pulled back to the target)",
        compared: true,
        build: |d, p| boxed(build::damped(d, p)),
        source: planner,
    },
    shaped(
        "zv",
        "ZV-shaped references (Singer-Seering; period 2*pi*sqrt(l/g) following the rope) on the paper's tracking loop, damping at rest",
        |d, p| shaped_source(d, p, ShaperKind::Zv),
    ),
    shaped(
        "zvd",
        "ZVD-shaped references (robust to the period, a whole period long) on the paper's tracking loop, damping at rest",
        |d, p| shaped_source(d, p, ShaperKind::Zvd),
    ),
    shaped(
        "ei",
        "EI-shaped references (Singhose, 5 % tolerance, the widest insensitivity) on the paper's tracking loop, damping at rest",
        |d, p| shaped_source(d, p, ShaperKind::Ei),
    ),
    MethodSpec {
        name: "zvd-damped",
        summary: "ZVD-shaped path as feedforward, swing and offset from it regulated by state feedback in every zone (poles at the pendulum's frequency), integral action in motion, the trolleys' Coulomb friction learnt while they slide; each move arrives in position (at most [controller] arrival_wait, 2 s, past its path's end)",
        compared: true,
        build: |d, p| boxed(build::zvd_damped(d, p)),
        source: zvd_feedforward,
    },
    #[cfg(feature = "solver")]
    MethodSpec {
        name: "zvd-mpc",
        summary: "zvd-damped with its correction planned to each arrival (2.5 s window, Clarabel QP on the regulator's model); not no_std",
        compared: true,
        build: |d, p| boxed(zvd_mpc::build(d, p)),
        source: zvd_feedforward,
    },
    MethodSpec {
        name: "lqr",
        summary: "per-axis discrete LQR on trolley and swing with integral action, gain-scheduled on the rope length",
        compared: true,
        build: |d, p| boxed(build::lqr(d, p)),
        source: planner,
    },
    #[cfg(feature = "solver")]
    MethodSpec {
        name: "mpc",
        summary: "linear MPC per trolley axis (1 s horizon) with the command, travel and a swing bound as constraints, Clarabel QP, LQR fallback",
        compared: true,
        build: |d, p| boxed(mpc::build(d, p)),
        source: planner,
    },
    MethodSpec {
        name: "zero",
        summary: "no control: a zero command on every drive (a baseline, and the template of a new method)",
        compared: false,
        build: |_, p| boxed(Ok(zero::Zero::at(p.start()))),
        source: planner,
    },
];

/// The method an experiment runs when it names none: the paper's Scenario III.
pub const DEFAULT: &str = "III";

/// The method the README recommends and bare `crane` runs beside the paper's three:
/// `zvd-damped` (ZVD-shaped references and a swing regulator about them; `no_std`).
pub const RECOMMENDED: &str = "zvd-damped";

/// The method called `name`.
pub fn find(name: &str) -> Option<&'static MethodSpec> {
    METHODS.iter().find(|m| m.name == name)
}

/// The registered names, in order.
pub fn names() -> impl Iterator<Item = &'static str> {
    METHODS.iter().map(|m| m.name)
}

/// The names for messages: `"I", "II", "III", …, "zero"`.
pub fn quoted_names() -> String {
    names().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(", ")
}

/// The supervised stack of `method` following `plan`: its source, the method, fault handling
/// with `supervisor`'s thresholds ([`Description::supervisor`] gives the defaults). A plan
/// sampled at another `Ts` than the description's is refused (`plan.ts`).
pub fn supervised(
    method: &MethodSpec,
    desc: &Description,
    plan: &Plan,
    supervisor: SupervisorConfig,
) -> Result<BoxedControl, ControllerError> {
    // A plan sampled at another rate would run at the wrong speed: refuse it.
    if (plan.ts() - desc.ts).abs() > 1e-12 * desc.ts {
        return Err(ControllerError::Param(crane_model::params::ParamError {
            key: "plan.ts",
            value: plan.ts(),
            allowed: "the description's sampling time `simulation.ts` (build the plan with `desc.ts`)",
        }));
    }
    let m = (method.build)(desc, plan)?;
    let sup = Supervisor::new(supervisor, desc.ts, (method.source)(desc, plan), m)?;
    Ok(Box::new(sup))
}

/// How a method takes an operator's stick ([`manual`]): the shaper its sway suppression puts on
/// the operator's path (`Some`: a shaped method's own), none (`None`: its anti-sway is feedback —
/// load-swing control (39), a regulator, an LQR — or it has none, and the path is the stick's
/// unshaped one), or a reason it has no manual mode.
pub fn manual_shaping(method: &MethodSpec) -> Result<Option<ShaperKind>, String> {
    match method.name {
        "zv" => Ok(Some(ShaperKind::Zv)),
        "zvd" | "zvd-damped" => Ok(Some(ShaperKind::Zvd)),
        "ei" => Ok(Some(ShaperKind::Ei)),
        "mpc" | "zvd-mpc" => Err(format!(
            "method {}: it predicts over the planned path, which an operator's stick does not give; no manual mode",
            method.name
        )),
        _ => Ok(None),
    }
}

/// `method` driven by an operator's stick from `start = [x, y, l]` \[m\] (manual operation,
/// [`crane_control::jog`]): its supervised stack with the jog as its reference source, built
/// from the plan that spans what the operator may do ([`Plan::envelope`]); the stick from
/// `script` (a scripted operator), else from [`Control::set_stick`].
pub fn manual(
    method: &MethodSpec,
    desc: &Description,
    start: [f64; 3],
    script: Option<crane_control::jog::StickScript>,
    supervisor: SupervisorConfig,
) -> Result<BoxedControl, String> {
    let shaping = manual_shaping(method)?;
    let room = manual_room(desc);
    if ![room.x, room.y, room.l].iter().zip(start).all(|(r, p)| r.contains(p)) {
        return Err(format!("start {start:?} is outside the operator's room {room:?} (manual_room)"));
    }
    // Built in a room one margin wider than the jog's on x and y, so that a method's own bounds
    // (damping at rest) keep inside the supervisor's band and can still move the trolley outward
    // when the jog holds it at the room's edge: built in the jog's room, they could only push
    // inward there, and a load swinging at the edge went undamped.
    let envelope = inset(desc, [1.0, 1.0, 1.0]);
    let plan = Plan::envelope(start, desc.limits, &envelope, desc.ts).map_err(|e| e.to_string())?;
    let m = (method.build)(desc, &plan).map_err(|e| format!("method {}: {e}", method.name))?;
    let shaper = shaping.map(crane_control::shaper::Shaper::of);
    let mut jog = crane_control::jog::Jog::new(start, room, desc.limits, desc.ts, desc.crane.gravity, shaper)
        .map_err(|e| e.to_string())?;
    if let Some(s) = script {
        jog = jog.scripted(s);
    }
    let source: BoxedSource = Box::new(jog);
    let sup = Supervisor::new(supervisor, desc.ts, source, m).map_err(|e| e.to_string())?;
    Ok(Box::new(sup))
}

/// Where an operator's jog keeps the trolleys' reference: the usable workspace (the crane's less
/// the supervisor's margin) less twice the margin more on x and y — the room the trolley needs
/// when load-swing control (39) or damping moves its reference off the jog's path while braking
/// at an edge (11 mm past the path on the lab rig under `damped`, found by
/// `crates/crane-sim/tests/manual.rs`) and still stay out of the supervisor's band — and less the
/// margin once more on the hoist, whose reference the band checks too.
pub fn manual_room(desc: &Description) -> crane_model::Workspace {
    inset(desc, [2.0, 2.0, 1.0])
}

/// The usable workspace less `k` times the supervisor's margin more on each axis `[x, y, l]`.
fn inset(desc: &Description, k: [f64; 3]) -> crane_model::Workspace {
    let w = desc.usable_workspace();
    let m = desc.margin;
    let shrink =
        |r: crane_model::params::Range, k: f64| crane_model::params::Range::new(r.min + k * m, r.max - k * m);
    crane_model::Workspace { x: shrink(w.x, k[0]), y: shrink(w.y, k[1]), l: shrink(w.l, k[2]) }
}
