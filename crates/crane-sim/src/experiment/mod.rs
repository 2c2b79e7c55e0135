//! Experiment files: TOML, every section optional but `[trajectory]` or `[open_loop]`.
//!
//! ```toml
//! [crane]        # the crane as the controller knows it (Table 1); [crane.x], [crane.y], [crane.l],
//!                # each with drive = "voltage" (Table 1's keys) | "force" | "speed" (mass, ...)
//! [plant]        # overrides for the simulated crane only (mismatch studies), plus friction, damping
//! [controller]   # method = "I" | "II" | "III" | ... (scenario: alias), gains (Table 3), swing_gain,
//!                # voltage_limit (command_limit: its alias, in the drive's unit),
//!                # arrival_wait \[s\], friction_estimate (zvd-damped, zvd-mpc), mpc_swing_limit \[deg\] (mpc)
//! [trajectory]   # preset = "fast" | "slow", repetitions, dwell; or [[trajectory.moves]]
//! [limits]       # v_max, a_max, v_hoist_max, a_hoist_max
//! [workspace]    # x, y, l = { min, max } \[m\]
//! [sensors]      # ideal, counts_per_rev, position_noise \[m\], angle_noise \[rad\], seed
//! [wind]         # constant \[N\], [[wind.gusts]] start/duration/force, [wind.random]
//! [simulation]   # duration \[s\], substeps, ts \[s\] (default 0.01)
//! [initial]      # x, y, l, theta_x, theta_y, vx, vy, vl, omega_x, omega_y (SI)
//! [open_loop]    # schedule = [[t, u_x, u_y, u_l], ...] commands held from each t; no controller
//! [faults]       # [[faults.sensor]] channel/kind/start/duration/amount, [[faults.motor]] motor/kind/start/limit
//! [supervisor]   # fault-detection thresholds: swing_limit \[rad\], follow_error \[m\], ...
//! [sweep]        # ranges for `crane sweep`: load_mass, rope_offset, friction_scale, ...
//! ```
//!
//! One loader ([`load`], or [`parse`] for text): the file is read once, parsed once into its
//! typed sections, and each section is validated by its own function (`crane`, `controller`,
//! `motion`, `world`; `[faults]` by [`crate::faults`], `[sweep]` by `sweep_section`). The result is
//! an [`Experiment`], whose [`Experiment::description`] is what the methods are built from, and the
//! `[sweep]` ranges if the file has them. Unknown keys, wrong types and out-of-range values are
//! errors that name the file, the line and the key.

mod checks;
mod controller;
mod crane;
mod keys;
mod motion;
mod prior;
mod sweep_section;
mod world;

use std::borrow::Cow;
use std::path::Path;

use crane_control::jog::StickScript;
use crane_control::planner::Plan;
use crane_control::supervisor::SupervisorConfig;
use crane_control::{ControllerConfig, Description};
use crane_methods::MethodSpec;
use crane_model::params::Num;
use crane_model::{CraneParams, PlantConfig, SensorConfig, State, Workspace};
use crane_runtime::FileError;
use serde::Deserialize;

use crate::faults::{Faults, FaultsSection};

pub use controller::parse_scenario;
pub use keys::{key_at_line, locate_key};
pub use prior::{load_prior, parse_prior};
pub use sweep_section::{Span, SweepConfig};

pub(crate) use keys::toml_error;

/// The default sampling time, `Ts` \[s\] (section 6.1).
pub const TS: f64 = 0.01;
/// Longest simulated duration \[s\].
pub(crate) const MAX_DURATION: f64 = 36_000.0;
/// Largest experiment file read \[bytes\] (1 MiB).
pub const MAX_FILE_BYTES: u64 = 1 << 20;
/// Most samples a run may ask for: its log is kept in memory (about 1.7 kB a sample).
pub(crate) const MAX_SAMPLES: f64 = 1e6;

/// An experiment file, section by section.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentFile {
    crane: Option<crane::CraneSection>,
    plant: Option<crane::PlantSection>,
    controller: Option<controller::ControllerSection>,
    trajectory: Option<motion::TrajectorySection>,
    limits: Option<world::LimitsSection>,
    workspace: Option<Workspace>,
    sensors: Option<SensorConfig>,
    wind: Option<world::WindSection>,
    simulation: Option<world::SimulationSection>,
    initial: Option<motion::InitialSection>,
    open_loop: Option<motion::OpenLoopSection>,
    faults: Option<FaultsSection>,
    supervisor: Option<world::SupervisorSection>,
    sweep: Option<SweepConfig>,
    operator: Option<Vec<motion::OperatorEntry>>,
}

/// What drives the crane.
#[derive(Clone, Debug, PartialEq)]
pub enum Drive {
    /// A control method following a plan.
    ClosedLoop(Box<Plan>),
    /// Commands `[t, u_x, u_y, u_l]` held from each `t` [s, then the drives' units]; no
    /// controller.
    OpenLoop(Vec<[f64; 4]>),
}

/// A validated experiment: everything a run needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// Name (file stem).
    pub name: String,
    /// What the methods are built from: the crane as the controller believes it, the gains,
    /// the limits, the sampling time, the options.
    pub description: Description,
    /// The control method (`[controller] method`, default [`crane_methods::DEFAULT`]).
    pub method: &'static MethodSpec,
    /// The simulated crane.
    pub plant: PlantConfig,
    /// Encoders.
    pub sensors: SensorConfig,
    /// Trajectory or open-loop schedule.
    pub drive: Drive,
    /// Initial plant state.
    pub initial: State,
    /// Simulated time \[s\]; `None`: until the plan (and its last dwell) is done.
    pub duration: Option<f64>,
    /// Injected sensor and motor faults.
    pub faults: Faults,
    /// Fault detection thresholds.
    pub supervisor: SupervisorConfig,
    /// A scripted operator (`[[operator]]`): the crane in manual operation, its stick from the
    /// script ([`crane_control::jog`]); the plan is then the envelope the operator may use
    /// ([`crane_control::planner::Plan::envelope`]), built from, never run.
    pub operator: Option<StickScript>,
    /// What the file asks that works but is doubtful (a plan near the drives' limits, a simulated
    /// crane its hoist cannot lift), each naming its key: the command prints them on stderr.
    pub warnings: Vec<String>,
}

impl Experiment {
    /// The same experiment under another method, validated as a file naming it would be.
    pub fn with_method(&self, name: &str) -> Result<Self, String> {
        let method = crane_methods::find(name).ok_or_else(|| {
            format!("method \"{name}\" is unknown: must be one of {}", crane_methods::quoted_names())
        })?;
        let mut e = self.clone();
        e.method = method;
        if let Drive::ClosedLoop(plan) = &e.drive {
            crane_methods::supervised(method, &e.description, plan, e.supervisor)
                .map_err(|x| format!("method {name}: {x}"))?;
        }
        Ok(e)
    }

    /// The experiment as its controller is built: with a load cell (`[sensors] load_cell`), the
    /// believed load replaced by what the cell reads of the simulated crane's load hanging at
    /// rest before the run starts, in the description every method is built from and in the
    /// supervisor's thresholds; without one, the experiment itself. Every run of a simulated
    /// crane builds its stack from this (`crane run`, `sweep`, `serve`, the Python package).
    pub fn weighed(&self) -> Cow<'_, Experiment> {
        let Some(m) = self.sensors.weigh(self.plant.params.load_mass) else {
            return Cow::Borrowed(self);
        };
        let mut e = self.clone();
        e.description.crane.load_mass = m;
        e.supervisor = e.supervisor.with_load(&e.description.crane, e.description.command_limit);
        Cow::Owned(e)
    }

    /// The sampling time `Ts` \[s\].
    pub fn ts(&self) -> f64 {
        self.description.ts
    }

    /// The paper's controller on the believed crane ([`Description::controller`]).
    pub fn controller(&self) -> ControllerConfig {
        self.description.controller()
    }

    /// The method's name, or `open_loop` when no controller runs.
    pub fn method_name(&self) -> &'static str {
        match self.drive {
            Drive::ClosedLoop(_) => self.method.name,
            Drive::OpenLoop(_) => "open_loop",
        }
    }
}

/// What is checked of the controller when a file is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    /// To run it: the gains are checked and the method is built.
    Run,
    /// To design its gains (`crane design`): the gains it has (Table 3 unless given) are not
    /// checked, since they are what the design replaces.
    Design,
}

/// An experiment file, read: the experiment and its `[sweep]` ranges, if any.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    /// The experiment.
    pub experiment: Experiment,
    /// The `[sweep]` section, validated against the experiment.
    pub sweep: Option<SweepConfig>,
}

/// Reads and validates an experiment file (at most [`MAX_FILE_BYTES`], UTF-8 text), its name the
/// file's stem.
pub fn load(path: &Path, purpose: Purpose) -> Result<Loaded, FileError> {
    let file = path.display().to_string();
    let bytes = crane_runtime::files::read_bytes(path, MAX_FILE_BYTES, "an experiment file")?;
    let src = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|b| **b == b'\n').count() + 1;
        FileError { line: Some(line), ..FileError::new(&file, format!("not UTF-8 text: {e}")) }
    })?;
    let name =
        path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "experiment".into());
    parse(&src, &file, &name, purpose)
}

/// Parses and validates experiment text; `file` names it in errors, `name` is the experiment's.
pub fn parse(src: &str, file: &str, name: &str, purpose: Purpose) -> Result<Loaded, FileError> {
    let ctx = keys::Ctx { file, src };
    let mut f: ExperimentFile = toml::from_str(src).map_err(|e| toml_error(src, file, &e))?;
    let sweep = f.sweep.take();
    let experiment = build(&ctx, f, name, purpose == Purpose::Run)?;
    if let Some(cfg) = &sweep {
        cfg.validate(&experiment.drive).map_err(|(key, message)| FileError {
            line: locate_key(src, &key).or_else(|| locate_key(src, "sweep")),
            key: Some(key),
            ..FileError::new(file, message)
        })?;
    }
    Ok(Loaded { experiment, sweep })
}

/// The crane's side of the file: the believed and the simulated crane, the workspace, the
/// simulation's timing, the encoders and the planner's limits.
struct World {
    description: Description,
    plant: PlantConfig,
    sensors: SensorConfig,
    duration: Option<f64>,
}

fn world(ctx: &keys::Ctx, f: &mut ExperimentFile) -> Result<World, FileError> {
    let crane = crane::believed(ctx, f.crane.as_ref())?;
    let (plant_params, friction, damping) = crane::simulated(ctx, f.plant.as_ref(), &crane)?;
    let workspace = world::workspace(ctx, f.workspace)?;
    let wind = world::wind(ctx, f.wind.as_ref(), &plant_params)?;
    let sim = world::simulation(ctx, f.simulation.take())?;
    let mut plant =
        PlantConfig { params: plant_params, friction, damping, workspace, wind, ..Default::default() };
    if let Some(n) = sim.substeps {
        plant.substeps = n;
    }
    let sensors = f.sensors.unwrap_or_default();
    sensors.validate().map_err(|e| ctx.param("", e))?;
    let description = Description {
        crane,
        ts: sim.ts,
        limits: world::limits(f.limits.as_ref()),
        workspace,
        ..Description::default()
    };
    Ok(World { description, plant, sensors, duration: sim.duration })
}

fn build(
    ctx: &keys::Ctx,
    mut f: ExperimentFile,
    name: &str,
    check_gains: bool,
) -> Result<Experiment, FileError> {
    let World { mut description, plant, sensors, duration } = world(ctx, &mut f)?;
    let ts = description.ts;
    if let Some(c) = &f.controller {
        controller::options(ctx, c, &mut description)?;
    }
    let method = controller::method(ctx, f.controller.as_ref())?;
    if let Some(c) = &f.controller {
        controller::gains(ctx, c, &mut description)?;
    }
    if check_gains {
        crane_control::check(&description.controller()).map_err(|e| checks::controller_error(ctx, e))?;
    }
    // Targets keep the supervisor's margin from the ends, where it would stop the crane.
    description.margin =
        f.supervisor.as_ref().and_then(|s| s.margin).unwrap_or(SupervisorConfig::DEFAULT_MARGIN);
    let operator = f.operator.take();
    let drive = match (f.trajectory.take(), f.open_loop.take()) {
        (t, None) if operator.is_some() => Drive::ClosedLoop(Box::new(motion::envelope(
            ctx,
            t.as_ref(),
            &description.limits,
            &crane_methods::manual_room(&description),
            ts,
        )?)),
        (Some(_), Some(_)) => {
            return Err(ctx.error("open_loop", "give [trajectory] or [open_loop], not both".into()))
        }
        (None, None) => return Err(ctx.whole("needs a [trajectory] or an [open_loop] section")),
        (Some(t), None) => Drive::ClosedLoop(Box::new(motion::plan(
            ctx,
            &t,
            &description.limits,
            &description.usable_workspace(),
            ts,
        )?)),
        (None, Some(o)) => Drive::OpenLoop(motion::schedule(ctx, &o, &description.command_limit)?),
    };
    // Initial state: at rest at the trajectory's start unless given.
    let start = match &drive {
        Drive::ClosedLoop(p) => p.start(),
        Drive::OpenLoop(_) => [0.05, 0.05, 0.2],
    };
    let initial = motion::initial(ctx, f.initial.take(), start)?;
    let p = crane_model::Plant::new(plant).map_err(|e| ctx.param("", e))?;
    p.initial_state(initial).map_err(|e| ctx.param("", e))?;
    let faults = match &f.faults {
        Some(fs) => Faults::from_section(fs, ts).map_err(|(k, m)| ctx.error(&k, m))?,
        None => Faults::default(),
    };
    // The controller is told the encoders the simulated crane has.
    description.resolution =
        crane_model::Sensors::new(sensors, &plant.params).map_err(|e| ctx.param("", e))?.resolution();
    let supervisor = world::supervisor(ctx, f.supervisor.as_ref(), description.supervisor())?;
    let mut exp = Experiment {
        name: name.to_string(),
        description,
        method,
        plant,
        sensors,
        drive,
        initial,
        duration,
        faults,
        supervisor,
        operator: None,
        warnings: Vec::new(),
    };
    if let Some(entries) = operator {
        exp.operator = Some(motion::script(ctx, &entries, exp.duration, exp.method)?);
    }
    exp.warnings = checks::plausibility(ctx, &exp)?;
    let gains_given = f.controller.as_ref().is_some_and(|c| c.gains_given());
    let lab = CraneParams::default();
    let axes = |p: &CraneParams| [p.x, p.y, p.l];
    if !gains_given && axes(&exp.description.crane) != axes(&lab) {
        exp.warnings.push(format!(
            "{}: `controller`: the gains are Table 3's, designed for the paper's lab rig, and [crane] describes \
             another crane: `crane design {}` gives gains for this one",
            ctx.file, ctx.file
        ));
    }
    match (&exp.drive, check_gains, &exp.operator) {
        (Drive::ClosedLoop(plan), true, None) => {
            crane_methods::supervised(method, &exp.description, plan, exp.supervisor)
                .map_err(|e| checks::controller_error(ctx, e))?;
        }
        (Drive::ClosedLoop(plan), true, Some(script)) => {
            crane_methods::manual(method, &exp.description, plan.start(), Some(*script), exp.supervisor)
                .map_err(|e| ctx.error("operator", e))?;
        }
        _ => {}
    }
    samples_fit(ctx, &exp)?;
    Ok(exp)
}

/// A run whose length follows its plan or schedule must fit [`MAX_SAMPLES`].
fn samples_fit(ctx: &keys::Ctx, exp: &Experiment) -> Result<(), FileError> {
    if exp.duration.is_some() {
        return Ok(());
    }
    let ts = exp.ts();
    let (key, t) = match &exp.drive {
        Drive::ClosedLoop(plan) => ("trajectory", plan.nominal_duration()),
        Drive::OpenLoop(rows) => ("open_loop.schedule", rows[rows.len() - 1][0] + 1.0),
    };
    if t / ts > MAX_SAMPLES {
        return Err(ctx.error(
            key,
            format!(
                "lasts {} s, {:.0} samples at ts = {} s: a run holds at most {MAX_SAMPLES:.0}",
                Num(t),
                t / ts,
                Num(ts)
            ),
        ));
    }
    Ok(())
}
