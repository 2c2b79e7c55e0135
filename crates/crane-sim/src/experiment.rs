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
//! [open_loop]    # schedule = [[t, u_x, u_y, u_l], ...] voltages held from each t; no controller
//! [faults]       # [[faults.sensor]] channel/kind/start/duration/amount, [[faults.motor]] motor/kind/start/limit
//! [supervisor]   # fault-detection thresholds: swing_limit \[rad\], follow_error \[m\], ...
//! [sweep]        # ranges for `crane sweep`: load_mass, rope_offset, friction_scale, ...
//! ```
//!
//! Unknown keys, wrong types and out-of-range values are errors that name the file, the line and
//! the key.

use std::fmt;
use std::path::Path;

use crane_control::planner::{design_move, Limits, Move, Plan, PlanError, Preset};
use crane_control::supervisor::SupervisorConfig;
use crane_control::{ControllerConfig, ControllerError};
use crane_model::params::Num;
use crane_model::plant::MAX_GUSTS;
use crane_model::{
    Axis, AxisParams, CraneParams, Gust, ParamError, PlantConfig, RandomWind, Range, SensorConfig, State,
    Wind, Workspace,
};
use serde::Deserialize;

use crate::exact;
use crate::faults::{Faults, FaultsSection};
use crate::methods::{self, MethodSpec};
use crate::plausible;

/// An experiment file that could not be used: where and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentError {
    /// The file (or `<builtin>`).
    pub file: String,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// Dotted key, when known.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ExperimentError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            write!(f, "`{k}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ExperimentError {}

/// The default sampling time, `Ts` \[s\] (section 6.1).
pub const TS: f64 = 0.01;
/// Longest simulated duration \[s\].
pub const MAX_DURATION: f64 = 36_000.0;
/// Largest experiment file read \[bytes\] (1 MiB).
pub const MAX_FILE_BYTES: u64 = 1 << 20;
/// Most samples a run may ask for: its log is kept in memory (about 1.7 kB a sample).
pub const MAX_SAMPLES: f64 = 1e6;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct AxisSection {
    /// `"voltage"` (default, the paper's DC motor), `"force"` or `"speed"`: what the drive takes.
    drive: Option<String>,
    inertia: Option<f64>,
    /// Force and speed drives: the axis' moving mass without the load \[kg\].
    mass: Option<f64>,
    damping: Option<f64>,
    gear_ratio: Option<f64>,
    pulley_radius: Option<f64>,
    voltage_gain: Option<f64>,
    coulomb_pos: Option<f64>,
    coulomb_neg: Option<f64>,
    /// Speed drives: the time constant of the drive's speed loop \[s\].
    time_constant: Option<f64>,
}

/// What an axis' drive takes as its command, and so the unit of `u`, of the limit and of the
/// feedback gains.
///
/// The paper's axis is a DC motor on a voltage, (7)–(9): `J_e·q̈ + B_e·q̇ + f = K_e·v` in the
/// units of its shaft, `r_g·R_p` between them and force units. The other two are the same
/// equation with `r_g = R_p = 1 m`, so the controller, the observers and the plant run unchanged:
///
/// - **force** (a torque-controlled industrial drive): `M·q̈ + B·q̇ + f = F`, `K_e = 1` N per N;
///   the file gives `mass` \[kg\], `damping` \[N·s/m\] and the friction \[N\];
/// - **speed** (a drive with its own speed loop, a first-order lag `τ`): the loop's force
///   `(M/τ)·(v_ref − q̇)`, so `K_e = M/τ` \[N per m/s\] and `B_e = B + M/τ`; the file gives `mass`,
///   `time_constant` \[s\], the mechanical `damping` (default 0) and the friction \[N\], and the
///   command is the speed reference \[m/s\].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum DriveKind {
    /// A DC motor on a voltage \[V\] (Table 1).
    #[default]
    Voltage,
    /// A force (torque) reference \[N\].
    Force,
    /// A speed reference \[m/s\].
    Speed,
}

impl DriveKind {
    /// The name in files.
    pub const fn name(self) -> &'static str {
        match self {
            DriveKind::Voltage => "voltage",
            DriveKind::Force => "force",
            DriveKind::Speed => "speed",
        }
    }
    /// The unit of the command.
    pub const fn unit(self) -> &'static str {
        match self {
            DriveKind::Voltage => "V",
            DriveKind::Force => "N",
            DriveKind::Speed => "m/s",
        }
    }
    fn parse(s: &str) -> Option<Self> {
        [DriveKind::Voltage, DriveKind::Force, DriveKind::Speed].into_iter().find(|k| k.name() == s)
    }
}

impl AxisSection {
    /// Writes the section into `a`, a `kind` axis; `key` is its section (`crane.x`, `plant.y`).
    fn apply(
        &self,
        ctx: &Ctx,
        key: &str,
        kind: DriveKind,
        a: &mut AxisParams,
    ) -> Result<(), ExperimentError> {
        let set = |d: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *d = v;
            }
        };
        let refuse = |name: &str, v: Option<f64>, why: &str| match v {
            Some(_) => Err(ctx.error(&format!("{key}.{name}"), why.to_string())),
            None => Ok(()),
        };
        if kind == DriveKind::Voltage {
            let why =
                "is for a drive = \"force\" or \"speed\" axis; a voltage drive takes inertia (Table 1 units)";
            refuse("mass", self.mass, why)?;
            refuse("time_constant", self.time_constant, why)?;
            set(&mut a.inertia, self.inertia);
            set(&mut a.damping, self.damping);
            set(&mut a.gear_ratio, self.gear_ratio);
            set(&mut a.pulley_radius, self.pulley_radius);
            set(&mut a.voltage_gain, self.voltage_gain);
            set(&mut a.coulomb_pos, self.coulomb_pos);
            set(&mut a.coulomb_neg, self.coulomb_neg);
            return Ok(());
        }
        let why = format!(
            "is for a voltage drive; this axis has drive = \"{}\", which takes mass [kg], damping [N·s/m] and \
             coulomb_pos, coulomb_neg [N]{}",
            kind.name(),
            if kind == DriveKind::Speed { " and time_constant [s]" } else { "" }
        );
        refuse("inertia", self.inertia, &why)?;
        refuse("gear_ratio", self.gear_ratio, &why)?;
        refuse("pulley_radius", self.pulley_radius, &why)?;
        refuse("voltage_gain", self.voltage_gain, &why)?;
        if kind == DriveKind::Force {
            refuse("time_constant", self.time_constant, "is for a drive = \"speed\" axis")?;
        }
        let gain_before = a.voltage_gain;
        set(&mut a.inertia, self.mass);
        set(&mut a.coulomb_pos, self.coulomb_pos);
        set(&mut a.coulomb_neg, self.coulomb_neg);
        match kind {
            DriveKind::Force => set(&mut a.damping, self.damping),
            _ => {
                // B_e = B + M/τ: keep the mechanical part apart from the loop's.
                let mut mechanical = a.damping - gain_before;
                set(&mut mechanical, self.damping);
                if let Some(tau) = self.time_constant {
                    if !(tau.is_finite() && tau > 0.0 && tau <= 100.0) {
                        return Err(ctx.error(
                            &format!("{key}.time_constant"),
                            format!("{} is invalid: must be in (0, 100] s", Num(tau)),
                        ));
                    }
                    a.voltage_gain = a.inertia / tau;
                }
                a.damping = mechanical.max(0.0) + a.voltage_gain;
            }
        }
        Ok(())
    }

    /// A `kind` axis before its section is applied: `r_g = R_p = K_e = 1` and the keys the file
    /// must give unset (NaN), so that a missing one is named.
    fn fresh(kind: DriveKind) -> AxisParams {
        AxisParams {
            inertia: f64::NAN,
            damping: f64::NAN,
            gear_ratio: 1.0,
            pulley_radius: 1.0,
            voltage_gain: if kind == DriveKind::Speed { f64::NAN } else { 1.0 },
            coulomb_pos: 0.0,
            coulomb_neg: 0.0,
        }
    }
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CraneSection {
    load_mass: Option<f64>,
    gravity: Option<f64>,
    x: Option<AxisSection>,
    y: Option<AxisSection>,
    l: Option<AxisSection>,
}

impl CraneSection {
    /// The drive of each axis (`[crane.x] drive`), checked.
    fn drives(&self, ctx: &Ctx) -> Result<[DriveKind; 3], ExperimentError> {
        let mut out = [DriveKind::Voltage; 3];
        for (i, (s, name)) in [(&self.x, "x"), (&self.y, "y"), (&self.l, "l")].into_iter().enumerate() {
            if let Some(d) = s.as_ref().and_then(|s| s.drive.as_deref()) {
                out[i] = DriveKind::parse(d).ok_or_else(|| {
                    ctx.error(
                        &format!("crane.{name}.drive"),
                        format!("\"{d}\" is invalid: must be \"voltage\", \"force\" or \"speed\""),
                    )
                })?;
            }
        }
        Ok(out)
    }

    fn apply(&self, ctx: &Ctx, drives: [DriveKind; 3], p: &mut CraneParams) -> Result<(), ExperimentError> {
        if let Some(m) = self.load_mass {
            p.load_mass = m;
        }
        if let Some(g) = self.gravity {
            p.gravity = g;
        }
        for (i, (s, a)) in
            [(&self.x, &mut p.x), (&self.y, &mut p.y), (&self.l, &mut p.l)].into_iter().enumerate()
        {
            let key = format!("crane.{}", Axis::ALL[i].name());
            if drives[i] != DriveKind::Voltage {
                *a = AxisSection::fresh(drives[i]);
            }
            if let Some(s) = s {
                s.apply(ctx, &key, drives[i], a)?;
            }
            if drives[i] != DriveKind::Voltage {
                let required: &[(&str, f64)] = match drives[i] {
                    DriveKind::Speed => &[("mass", a.inertia), ("time_constant", a.voltage_gain)],
                    _ => &[("mass", a.inertia), ("damping", a.damping)],
                };
                if let Some((k, _)) = required.iter().find(|(_, v)| v.is_nan()) {
                    return Err(
                        ctx.error(&key, format!("drive = \"{}\" needs `{key}.{k}`", drives[i].name()))
                    );
                }
            }
        }
        Ok(())
    }
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantSection {
    load_mass: Option<f64>,
    gravity: Option<f64>,
    x: Option<AxisSection>,
    y: Option<AxisSection>,
    l: Option<AxisSection>,
    /// Coulomb friction with stiction (default true).
    friction: Option<bool>,
    /// Viscous damping (default true).
    damping: Option<bool>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct GainSection {
    #[serde(default, deserialize_with = "exact::opt")]
    feedback: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "exact::opt")]
    observer: Option<[f64; 2]>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerSection {
    /// A registered method (see `crate::methods`).
    method: Option<String>,
    /// The paper's scenario, an alias of `method` for `I`, `II`, `III`.
    scenario: Option<String>,
    x: Option<GainSection>,
    y: Option<GainSection>,
    l: Option<GainSection>,
    #[serde(default, deserialize_with = "exact::opt")]
    swing_observer: Option<[f64; 2]>,
    /// `[ε, δ1, δ2]` of (30), instead of `swing_observer`.
    #[serde(default, deserialize_with = "exact::opt")]
    high_gain: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact::opt")]
    swing_gain: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "exact::opt")]
    voltage_limit: Option<[f64; 3]>,
    /// `voltage_limit` under the name that fits a force or speed drive (N, m/s).
    #[serde(default, deserialize_with = "exact::opt")]
    command_limit: Option<[f64; 3]>,
    /// The `mpc` method's swing bound \[deg\].
    mpc_swing_limit: Option<f64>,
    /// The longest in-position wait of `zvd-damped` and `zvd-mpc` \[s\].
    arrival_wait: Option<f64>,
    /// Whether `zvd-damped` and `zvd-mpc` learn the trolleys' friction online.
    friction_estimate: Option<bool>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MoveSection {
    #[serde(deserialize_with = "exact::arr")]
    to: [f64; 2],
    rope_lift: Option<f64>,
    rope_end: Option<f64>,
    t_b: Option<f64>,
    t_f: Option<f64>,
    hoist_blend: Option<f64>,
    dwell: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajectorySection {
    preset: Option<String>,
    repetitions: Option<i64>,
    dwell: Option<f64>,
    /// Start `[x, y, l]` of explicit moves \[m\].
    #[serde(default, deserialize_with = "exact::opt")]
    start: Option<[f64; 3]>,
    moves: Option<Vec<MoveSection>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct LimitsSection {
    v_max: Option<f64>,
    a_max: Option<f64>,
    v_hoist_max: Option<f64>,
    a_hoist_max: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SimulationSection {
    duration: Option<f64>,
    ts: Option<f64>,
    substeps: Option<i64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct InitialSection {
    x: Option<f64>,
    y: Option<f64>,
    l: Option<f64>,
    theta_x: Option<f64>,
    theta_y: Option<f64>,
    vx: Option<f64>,
    vy: Option<f64>,
    vl: Option<f64>,
    omega_x: Option<f64>,
    omega_y: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct OpenLoopSection {
    #[serde(deserialize_with = "exact::rows")]
    schedule: Vec<[f64; 4]>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct WindSection {
    #[serde(default, deserialize_with = "exact::opt")]
    constant: Option<[f64; 3]>,
    gusts: Option<Vec<Gust>>,
    random: Option<RandomWind>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ExperimentFile {
    crane: Option<CraneSection>,
    plant: Option<PlantSection>,
    controller: Option<ControllerSection>,
    trajectory: Option<TrajectorySection>,
    limits: Option<LimitsSection>,
    workspace: Option<Workspace>,
    sensors: Option<SensorConfig>,
    wind: Option<WindSection>,
    simulation: Option<SimulationSection>,
    initial: Option<InitialSection>,
    open_loop: Option<OpenLoopSection>,
    faults: Option<FaultsSection>,
    supervisor: Option<SupervisorSection>,
    /// Read by `crate::sweep`, which depends on experiments (not the reverse).
    #[serde(rename = "sweep")]
    _sweep: Option<serde::de::IgnoredAny>,
}

/// Thresholds of the fault detection (see `crane_control::supervisor`), SI units.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SupervisorSection {
    #[serde(default, deserialize_with = "exact::opt")]
    max_speed: Option<[f64; 3]>,
    max_swing_rate: Option<f64>,
    swing_limit: Option<f64>,
    #[serde(default, deserialize_with = "exact::opt")]
    follow_error: Option<[f64; 3]>,
    follow_time: Option<f64>,
    #[serde(default, deserialize_with = "exact::opt")]
    frozen_time: Option<[f64; 2]>,
    frozen_distance: Option<f64>,
    lost_time: Option<f64>,
    margin: Option<f64>,
}

/// What drives the crane.
#[derive(Clone, Debug, PartialEq)]
pub enum Drive {
    /// A control method following a plan.
    ClosedLoop(Box<Plan>),
    /// Voltages `[t, u_x, u_y, u_l]` held from each `t` [s, V, V, V]; no controller.
    OpenLoop(Vec<[f64; 4]>),
}

/// A validated experiment: everything a run needs.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// Name (file stem).
    pub name: String,
    /// The controller (its `params` are what it believes of the crane); the method sets its
    /// feedforward and swing-control switches.
    pub controller: ControllerConfig,
    /// The control method (`[controller] method`, default `III`).
    pub method: &'static MethodSpec,
    /// The simulated crane.
    pub plant: PlantConfig,
    /// Encoders.
    pub sensors: SensorConfig,
    /// Trajectory or open-loop schedule.
    pub drive: Drive,
    /// Actuator limits of the planner.
    pub limits: Limits,
    /// Initial plant state.
    pub initial: State,
    /// Simulated time \[s\]; `None`: until the plan (and its last dwell) is done.
    pub duration: Option<f64>,
    /// Sampling time \[s\].
    pub ts: f64,
    /// Injected sensor and motor faults.
    pub faults: Faults,
    /// Fault detection thresholds.
    pub supervisor: SupervisorConfig,
    /// The `mpc` method's swing bound (`[controller] mpc_swing_limit`) \[deg\]; `None`: its default.
    pub mpc_swing_limit_deg: Option<f64>,
    /// How long a move of `zvd-damped` or `zvd-mpc` may wait past its path's end to arrive in
    /// position (`[controller] arrival_wait`, [`crane_control::shaper::InPosition::max`]) \[s\];
    /// 0: it arrives when its path ends.
    pub arrival_wait: f64,
    /// Whether `zvd-damped` and `zvd-mpc` learn the trolleys' Coulomb friction online and use it
    /// in `f̂_d` (`[controller] friction_estimate`, [`crane_control::friction`]); default true.
    /// false: Table 1's (the `[crane]` section's) friction throughout.
    pub friction_estimate: bool,
    /// What the file asks that works but is doubtful (a plan near the drives' limits, a simulated
    /// crane its hoist cannot lift), each naming its key: the command prints them on stderr.
    pub warnings: Vec<String>,
    /// What each axis' drive takes (`[crane.x] drive`): the unit of `u` and of the limit.
    pub drives: [DriveKind; 3],
}

impl Experiment {
    /// The same experiment under another method, validated as a file naming it would be.
    pub fn with_method(&self, name: &str) -> Result<Self, String> {
        let method = methods::find(name)
            .ok_or_else(|| format!("method \"{name}\" is unknown: must be one of {}", methods::names()))?;
        let mut e = self.clone();
        e.method = method;
        if let Drive::ClosedLoop(plan) = &e.drive {
            methods::supervised(&e, plan, method).map_err(|x| format!("method {name}: {x}"))?;
        }
        Ok(e)
    }

    /// The coarsest resolution of the trolleys' position encoders \[m\].
    pub fn position_resolution(&self) -> f64 {
        let r = self.supervisor.resolution;
        r[0].max(r[1])
    }

    /// The method's name, or `open_loop` when no controller runs.
    pub fn method_name(&self) -> &'static str {
        match self.drive {
            Drive::ClosedLoop(_) => self.method.name,
            Drive::OpenLoop(_) => "open_loop",
        }
    }
}

/// Longest message an error carries: a 50 MB value is not echoed back.
const MAX_MESSAGE: usize = 240;

/// `message`, cut to [`MAX_MESSAGE`] characters.
pub(crate) fn shorten(message: &str) -> String {
    let m = message.trim();
    if m.chars().count() <= MAX_MESSAGE {
        m.to_string()
    } else {
        let cut: String = m.chars().take(MAX_MESSAGE).collect();
        format!("{cut}… ({} characters in all)", m.chars().count())
    }
}

/// A TOML or type error: the file, its line, the key written on that line, the message cut short.
pub(crate) fn toml_error(src: &str, file: &str, e: &toml::de::Error) -> ExperimentError {
    let line = e.span().map(|s| line_of(src, s.start));
    ExperimentError {
        file: file.to_string(),
        line,
        key: line.and_then(|l| key_at_line(src, l)),
        message: shorten(e.message()),
    }
}

/// The dotted key written on line `line` (1-based) of a TOML source: `section.key`, with
/// `[[array]]` tables indexed, or the section of a header line.
pub fn key_at_line(src: &str, line: usize) -> Option<String> {
    entries(src).into_iter().find(|e| e.line == line).map(|e| e.path.join("."))
}

/// A header or a `key = value` line of a TOML source, with its full dotted path.
struct Entry {
    /// 1-based line.
    line: usize,
    /// `[crane.x]` → `crane, x`; `inertia = …` under it → `crane, x, inertia`; the second
    /// `[[trajectory.moves]]` → `trajectory, moves[1]`.
    path: Vec<String>,
    header: bool,
}

/// The headers and keys of a TOML source, line by line (comments and other lines skipped).
fn entries(src: &str) -> Vec<Entry> {
    let split = |s: &str| s.split('.').map(|s| s.trim().trim_matches('"').to_string()).collect::<Vec<_>>();
    let mut out = Vec::new();
    let mut section: Vec<String> = Vec::new();
    let mut tables: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for (i, raw) in src.lines().enumerate() {
        let text = raw.split('#').next().unwrap_or("").trim();
        if text.starts_with('[') {
            let name = text.trim_matches(|c| c == '[' || c == ']').trim();
            section = split(name);
            if text.starts_with("[[") {
                let n = tables.entry(name.to_string()).or_insert(0);
                if let Some(last) = section.last_mut() {
                    *last = format!("{last}[{n}]");
                }
                *n += 1;
            }
            out.push(Entry { line: i + 1, path: section.clone(), header: true });
        } else if let Some((k, _)) = text.split_once('=') {
            let mut path = section.clone();
            path.extend(split(k));
            out.push(Entry { line: i + 1, path, header: false });
        }
    }
    out
}

/// 1-based line of byte `offset` in `src`.
fn line_of(src: &str, offset: usize) -> usize {
    src[..offset.min(src.len())].bytes().filter(|b| *b == b'\n').count() + 1
}

/// Finds the line of a dotted key (`crane.x.inertia`, `trajectory.moves[1].to`,
/// `faults.sensor[0].start`) in a TOML source: the line `inertia = …` under the header
/// `[crane.x]`, or `x.inertia = …` under `[crane]`, the second `[[trajectory.moves]]` table, and so
/// on. A key that names an element inside a value (`to.x`) finds the value's line. Best effort.
pub fn locate_key(src: &str, dotted: &str) -> Option<usize> {
    let parts: Vec<String> = dotted.split('.').map(str::to_string).collect();
    let entries = entries(src);
    if let Some(h) = entries.iter().find(|e| e.header && e.path == parts) {
        return Some(h.line);
    }
    // The longest `key = value` line whose key is the dotted key or holds it in its value.
    entries
        .iter()
        .filter(|e| {
            !e.header && e.path.len() <= parts.len() && e.path.iter().zip(&parts).all(|(a, b)| a == b)
        })
        .fold(None::<&Entry>, |best, e| match best {
            Some(b) if b.path.len() >= e.path.len() => Some(b),
            _ => Some(e),
        })
        .map(|e| e.line)
}

pub(crate) struct Ctx<'a> {
    file: &'a str,
    src: &'a str,
}

impl Ctx<'_> {
    pub(crate) fn error(&self, key: &str, message: String) -> ExperimentError {
        ExperimentError {
            file: self.file.to_string(),
            line: locate_key(self.src, key),
            key: Some(key.to_string()),
            message: shorten(&message),
        }
    }
    fn param(&self, prefix: &str, e: ParamError) -> ExperimentError {
        let key = if prefix.is_empty() || e.key.starts_with(prefix) {
            e.key.to_string()
        } else {
            // The plant's keys are the crane's under [plant].
            e.key.replacen("crane.", prefix, 1)
        };
        self.error(&key, format!("{} is invalid: must be {}", Num(e.value), e.allowed))
    }
    fn plan(&self, e: PlanError, from_preset: bool) -> ExperimentError {
        let key = match (e.move_index, from_preset) {
            (Some(i), false) => format!("trajectory.moves[{}].{}", i, e.key),
            _ if e.key.starts_with("limits.") => e.key.to_string(),
            _ => format!("trajectory.{}", e.key),
        };
        let mut err = self.error(&key, e.to_string());
        if err.line.is_none() {
            err.line = locate_key(self.src, "trajectory");
        }
        err
    }
}

/// Reads an experiment file: its text, its name in messages, and the experiment's name (the file
/// stem).
pub fn read(path: &Path) -> Result<(String, String, String), ExperimentError> {
    use std::io::Read as _;
    let file = path.display().to_string();
    let fail = |message: String| ExperimentError { file: file.clone(), line: None, key: None, message };
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_FILE_BYTES + 1).read_to_end(&mut bytes))
        .map_err(|e| fail(format!("cannot read: {e}")))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(fail(format!("larger than {} bytes: not an experiment file", MAX_FILE_BYTES)));
    }
    let src = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|b| **b == b'\n').count() + 1;
        ExperimentError { line: Some(line), ..fail(format!("not UTF-8 text: {e}")) }
    })?;
    let name =
        path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "experiment".into());
    Ok((src, file, name))
}

/// Reads and validates an experiment file (its `[sweep]` section is read by `crate::sweep`).
pub fn load(path: &Path) -> Result<Experiment, ExperimentError> {
    let (src, file, name) = read(path)?;
    parse(&src, &file, &name)
}

/// Parses and validates experiment text; `file` names it in errors.
pub fn parse(src: &str, file: &str, name: &str) -> Result<Experiment, ExperimentError> {
    let ctx = Ctx { file, src };
    let f: ExperimentFile = toml::from_str(src).map_err(|e| toml_error(src, file, &e))?;
    build(&ctx, f, name, true)
}

/// Reads an experiment file for `crane design`: validated like [`load`], but its gains (Table 3
/// unless given) are not checked, since they are what the design replaces.
pub fn load_for_design(path: &Path) -> Result<Experiment, ExperimentError> {
    let (src, file, name) = read(path)?;
    let ctx = Ctx { file: &file, src: &src };
    let f: ExperimentFile = toml::from_str(&src).map_err(|e| toml_error(&src, &file, &e))?;
    build(&ctx, f, &name, false)
}

fn finite(ctx: &Ctx, key: &str, v: f64) -> Result<f64, ExperimentError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ctx.error(key, format!("{v} is invalid: must be finite")))
    }
}

fn build(ctx: &Ctx, f: ExperimentFile, name: &str, check_gains: bool) -> Result<Experiment, ExperimentError> {
    // The crane as the controller knows it, and the simulated one.
    let mut params = CraneParams::default();
    let mut drives = [DriveKind::Voltage; 3];
    if let Some(c) = &f.crane {
        drives = c.drives(ctx)?;
        c.apply(ctx, drives, &mut params)?;
    }
    params.validate().map_err(|e| ctx.param("", e))?;
    let mut plant_params = params;
    let mut plant = PlantConfig::default();
    if let Some(p) = &f.plant {
        CraneSection { load_mass: p.load_mass, gravity: p.gravity, x: None, y: None, l: None }.apply(
            ctx,
            [DriveKind::Voltage; 3],
            &mut plant_params,
        )?;
        for (i, (s, a)) in
            [(&p.x, &mut plant_params.x), (&p.y, &mut plant_params.y), (&p.l, &mut plant_params.l)]
                .into_iter()
                .enumerate()
        {
            if let Some(s) = s {
                let key = format!("plant.{}", Axis::ALL[i].name());
                if s.drive.is_some() {
                    return Err(ctx.error(
                        &format!("{key}.drive"),
                        "the drive is the crane's: set it in [crane.{axis}]"
                            .replace("{axis}", Axis::ALL[i].name()),
                    ));
                }
                s.apply(ctx, &key, drives[i], a)?;
            }
        }
        plant.friction = p.friction.unwrap_or(true);
        plant.damping = p.damping.unwrap_or(true);
    }
    plant_params.validate().map_err(|e| ctx.param("plant.", e))?;
    plant.params = plant_params;
    plant.workspace = f.workspace.unwrap_or_default();
    plant.workspace.validate().map_err(|e| ctx.param("", e))?;
    // A crane's travel is at most kilometres: ±10 km keeps every distance meaningful (and finite).
    let w = plant.workspace;
    for (axis, r) in [("x", w.x), ("y", w.y), ("l", w.l)] {
        for (end, v) in [("min", r.min), ("max", r.max)] {
            if !(v.is_finite() && v.abs() <= 1e4) {
                let key = format!("workspace.{axis}.{end}");
                return Err(ctx.error(&key, format!("{} is invalid: must be in [-10000, 10000] m", Num(v))));
            }
        }
    }

    // Wind.
    if let Some(w) = &f.wind {
        let mut wind =
            Wind { constant: w.constant.unwrap_or([0.0; 3]), random: w.random, ..Default::default() };
        if let Some(g) = &w.gusts {
            if g.len() > MAX_GUSTS {
                return Err(ctx.error("wind.gusts", format!("{} gusts: at most {MAX_GUSTS}", g.len())));
            }
            for (i, gust) in g.iter().enumerate() {
                wind.gusts[i] = Some(*gust);
            }
        }
        wind.validate().map_err(|e| ctx.param("", e))?;
        // A wind that holds the load beyond 63° (twice its weight) is outside the model.
        let weight = plant_params.load_mass * plant_params.gravity;
        let strong = |key: &str, f: f64| -> Result<(), ExperimentError> {
            if f.abs() > 2.0 * weight {
                return Err(ctx.error(
                    key,
                    format!(
                        "{} N is invalid: must be within ±{:.4} N, twice the load's weight (m·g = {:.4} N)",
                        Num(f),
                        2.0 * weight,
                        weight
                    ),
                ));
            }
            Ok(())
        };
        for f in wind.constant {
            strong("wind.constant", f)?;
        }
        for (i, g) in wind.gusts.iter().flatten().enumerate() {
            for f in g.force {
                strong(&format!("wind.gusts[{i}].force"), f)?;
            }
        }
        if let Some(r) = wind.random {
            for f in r.std {
                strong("wind.random.std", f)?;
            }
        }
        plant.wind = wind;
    }

    // Simulation.
    let sim = f.simulation.unwrap_or_default();
    if let Some(n) = sim.substeps {
        if !(1..=crane_model::plant::MAX_SUBSTEPS as i64).contains(&n) {
            return Err(
                ctx.error("simulation.substeps", format!("{n} is invalid: must be an integer in [1, 10000]"))
            );
        }
        plant.substeps = n as u32;
    }
    let ts = match sim.ts {
        None => TS,
        Some(t) if t.is_finite() && (crane_control::TS_MIN..=crane_control::TS_MAX).contains(&t) => t,
        Some(t) => {
            return Err(ctx.error(
                "simulation.ts",
                format!("{} is invalid: must be {}", Num(t), crane_control::TS_ALLOWED),
            ))
        }
    };
    let duration = match sim.duration {
        Some(d) if d.is_finite() && d > 0.0 && d <= MAX_DURATION && d / ts <= MAX_SAMPLES => Some(d),
        Some(d) if d.is_finite() && d > 0.0 && d <= MAX_DURATION => {
            return Err(ctx.error(
                "simulation.duration",
                format!(
                    "{} s at ts = {} s is {:.0} samples: a run holds at most {MAX_SAMPLES:.0} (its log is kept \
                     in memory); shorten it or sample slower",
                    Num(d),
                    Num(ts),
                    d / ts
                ),
            ));
        }
        Some(d) => {
            return Err(
                ctx.error("simulation.duration", format!("{} is invalid: must be in (0, 36000] s", Num(d)))
            );
        }
        None => None,
    };

    // Sensors.
    let sensors = f.sensors.unwrap_or_default();
    sensors.validate().map_err(|e| ctx.param("", e))?;

    // Limits.
    let mut limits = Limits::default();
    if let Some(l) = &f.limits {
        for (d, v) in [
            (&mut limits.v_max, l.v_max),
            (&mut limits.a_max, l.a_max),
            (&mut limits.v_hoist_max, l.v_hoist_max),
            (&mut limits.a_hoist_max, l.a_hoist_max),
        ] {
            if let Some(v) = v {
                *d = v;
            }
        }
    }

    // Controller.
    let mut controller = ControllerConfig { params, ts, ..Default::default() };
    let mut method = &methods::METHODS[2];
    let mut mpc_swing_limit_deg = None;
    let mut arrival_wait = crane_control::shaper::InPosition::default().max;
    let friction_estimate = f.controller.as_ref().and_then(|c| c.friction_estimate).unwrap_or(true);
    if let Some(c) = &f.controller {
        if let Some(v) = c.arrival_wait {
            if !(v.is_finite() && (0.0..=60.0).contains(&v)) {
                return Err(ctx.error(
                    "controller.arrival_wait",
                    format!("{} is invalid: must be in [0, 60] s (0: arrive when the path ends)", Num(v)),
                ));
            }
            arrival_wait = v;
        }
        if let Some(v) = c.mpc_swing_limit {
            if !(v.is_finite() && v > 0.0 && v <= 30.0) {
                return Err(ctx.error(
                    "controller.mpc_swing_limit",
                    format!("{} is invalid: must be in (0, 30] deg", Num(v)),
                ));
            }
            mpc_swing_limit_deg = Some(v);
        }
        if c.method.is_some() && c.scenario.is_some() {
            return Err(
                ctx.error("controller.scenario", "give method or scenario (its alias), not both".into())
            );
        }
        if let Some(s) = &c.scenario {
            method = parse_scenario(s).ok_or_else(|| {
                ctx.error(
                    "controller.scenario",
                    format!("\"{s}\" is invalid: must be \"I\", \"II\" or \"III\""),
                )
            })?;
        }
        if let Some(s) = &c.method {
            method = methods::find(s).ok_or_else(|| {
                ctx.error(
                    "controller.method",
                    format!("\"{s}\" is invalid: must be one of {}", methods::names()),
                )
            })?;
        }
        for (i, g) in [&c.x, &c.y, &c.l].iter().enumerate() {
            if let Some(g) = g {
                if let Some(k) = g.feedback {
                    controller.gains[i].feedback = k;
                }
                if let Some(l) = g.observer {
                    controller.gains[i].observer = l;
                }
            }
        }
        if c.swing_observer.is_some() && c.high_gain.is_some() {
            return Err(
                ctx.error("controller.high_gain", "give swing_observer or high_gain, not both".into())
            );
        }
        if let Some(l) = c.swing_observer {
            controller.swing_observer = l;
        }
        if let Some([eps, d1, d2]) = c.high_gain {
            if !(eps.is_finite() && eps > 0.0) {
                return Err(
                    ctx.error("controller.high_gain", format!("epsilon = {eps} is invalid: must be > 0"))
                );
            }
            controller.swing_observer = crane_control::swing::high_gain(eps, d1, d2, ts);
        }
        if let Some(k) = c.swing_gain {
            controller.swing_gain = k;
        }
        if c.voltage_limit.is_some() && c.command_limit.is_some() {
            return Err(ctx.error(
                "controller.command_limit",
                "give voltage_limit or command_limit (its alias), not both".into(),
            ));
        }
        if let Some(v) = c.voltage_limit.or(c.command_limit) {
            controller.voltage_limit = v;
        }
    }
    if check_gains {
        crane_control::check(&controller).map_err(|e| controller_error(ctx, e))?;
    }

    // Trajectory or open loop.
    let drive = match (&f.trajectory, &f.open_loop) {
        (Some(_), Some(_)) => {
            return Err(ctx.error("open_loop", "give [trajectory] or [open_loop], not both".into()));
        }
        (None, None) => {
            return Err(ExperimentError {
                file: ctx.file.to_string(),
                line: None,
                key: None,
                message: "needs a [trajectory] or an [open_loop] section".into(),
            });
        }
        (Some(t), None) => {
            // Targets keep the supervisor's margin from the ends, where it would stop the crane.
            let margin =
                f.supervisor.as_ref().and_then(|s| s.margin).unwrap_or(SupervisorConfig::DEFAULT_MARGIN);
            let shrink = |r: Range| Range::new(r.min + margin, r.max - margin);
            let w = plant.workspace;
            let usable = Workspace { x: shrink(w.x), y: shrink(w.y), l: shrink(w.l) };
            Drive::ClosedLoop(Box::new(build_plan(ctx, t, &limits, &usable, ts)?))
        }
        (None, Some(o)) => Drive::OpenLoop(build_schedule(ctx, o, &controller.voltage_limit)?),
    };

    // Initial state: at rest at the trajectory's start unless given.
    let start = match &drive {
        Drive::ClosedLoop(p) => p.start(),
        Drive::OpenLoop(_) => [0.05, 0.05, 0.2],
    };
    let i = f.initial.unwrap_or_default();
    let mut initial = State::at_rest(start[0], start[1], start[2]);
    let given = [i.x, i.y, i.l, i.theta_x, i.theta_y, i.vx, i.vy, i.vl, i.omega_x, i.omega_y];
    const KEYS: [&str; 10] = crane_model::plant::INITIAL_KEYS;
    for (k, v) in given.iter().enumerate() {
        if let Some(v) = v {
            let v = finite(ctx, KEYS[k], *v)?;
            if k < 5 {
                initial.q[k] = v;
            } else {
                initial.v[k - 5] = v;
            }
        }
    }
    let p = crane_model::Plant::new(plant).map_err(|e| ctx.param("", e))?;
    p.initial_state(initial).map_err(|e| ctx.param("", e))?;

    let faults = match &f.faults {
        Some(fs) => Faults::from_section(fs, ts).map_err(|(k, m)| ctx.error(&k, m))?,
        None => Faults::default(),
    };
    let sensors_model = crane_model::Sensors::new(sensors, &plant.params).map_err(|e| ctx.param("", e))?;
    let mut supervisor = SupervisorConfig::new(plant.workspace, limits, sensors_model.resolution())
        .with_crane(&controller.params)
        .with_voltage_limit(controller.voltage_limit);
    if let Some(s) = &f.supervisor {
        let set = |d: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *d = v;
            }
        };
        if let Some(v) = s.max_speed {
            supervisor.max_speed = v;
        }
        set(&mut supervisor.max_swing_rate, s.max_swing_rate);
        set(&mut supervisor.swing_limit, s.swing_limit);
        if let Some(v) = s.follow_error {
            supervisor.follow_error = v;
        }
        set(&mut supervisor.follow_time, s.follow_time);
        if let Some(v) = s.frozen_time {
            supervisor.frozen_time = v;
        }
        set(&mut supervisor.frozen_distance, s.frozen_distance);
        set(&mut supervisor.lost_time, s.lost_time);
        set(&mut supervisor.margin, s.margin);
    }
    supervisor.validate().map_err(|e| ctx.param("", e))?;

    let exp = Experiment {
        name: name.to_string(),
        controller,
        method,
        plant,
        sensors,
        drive,
        limits,
        initial,
        duration,
        ts,
        faults,
        supervisor,
        mpc_swing_limit_deg,
        arrival_wait,
        friction_estimate,
        warnings: Vec::new(),
        drives,
    };
    let mut exp = exp;
    exp.warnings = plausibility(ctx, &exp)?;
    let gains_given = f.controller.as_ref().is_some_and(|c| {
        [&c.x, &c.y, &c.l]
            .iter()
            .any(|g| g.as_ref().is_some_and(|g| g.feedback.is_some() || g.observer.is_some()))
    });
    let lab = CraneParams::default();
    let axes = |p: &CraneParams| [p.x, p.y, p.l];
    if !gains_given && axes(&exp.controller.params) != axes(&lab) {
        exp.warnings.push(format!(
            "{}: `controller`: the gains are Table 3's, designed for the paper's lab rig, and [crane] describes \
             another crane: `crane design {}` gives gains for this one",
            ctx.file, ctx.file
        ));
    }
    if let (Drive::ClosedLoop(plan), true) = (&exp.drive, check_gains) {
        methods::supervised(&exp, plan, method).map_err(|e| controller_error(ctx, e))?;
    }
    if exp.duration.is_none() {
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
    }
    Ok(exp)
}

/// [`plausible::check`] on the crane the controller knows (its errors refuse the file) and on the
/// simulated one (a mismatch study may make it infeasible on purpose: warnings only).
fn plausibility(ctx: &Ctx, exp: &Experiment) -> Result<Vec<String>, ExperimentError> {
    let plan = match &exp.drive {
        Drive::ClosedLoop(p) => Some(p.as_ref()),
        Drive::OpenLoop(_) => None,
    };
    let limit = exp.controller.voltage_limit;
    let units = exp.drives.map(DriveKind::unit);
    let mut warnings = Vec::new();
    let say = |f: &plausible::Finding| format!("{}: `{}`: {}", ctx.file, f.key, f.message);
    if plan.is_some() {
        if let Some(e) = plausible::check(&exp.controller.params, plan, limit, units, "crane").first() {
            return Err(ctx.error(&e.key, e.message.clone()));
        }
    }
    if plan.is_none() || exp.plant.params != exp.controller.params {
        for f in plausible::check(&exp.plant.params, plan, limit, units, "plant") {
            warnings.push(format!("{} (the simulated crane)", say(&f)));
        }
    }
    Ok(warnings)
}

/// The paper's scenario `"I"`, `"II"`, `"III"` (also `1`, `2`, `3`) as its method.
pub fn parse_scenario(s: &str) -> Option<&'static MethodSpec> {
    match s {
        "I" | "1" => methods::find("I"),
        "II" | "2" => methods::find("II"),
        "III" | "3" => methods::find("III"),
        _ => None,
    }
}

fn controller_error(ctx: &Ctx, e: ControllerError) -> ExperimentError {
    match e {
        ControllerError::Param(p) => ctx.param("", p),
        ControllerError::Unstable { axis, .. } => {
            // The gains, the crane and the sampling time together make the error dynamics: blame
            // the first of them the file wrote, and say which are defaults.
            let candidates: Vec<String> = match axis {
                "theta_x" | "theta_y" => {
                    ["controller.swing_observer", "controller.high_gain", "simulation.ts"]
                        .map(String::from)
                        .to_vec()
                }
                a => vec![
                    format!("controller.{a}"),
                    format!("crane.{a}"),
                    "crane.load_mass".into(),
                    "simulation.ts".into(),
                ],
            };
            let written = candidates.iter().find(|k| locate_key(ctx.src, k).is_some());
            let key = written.cloned().unwrap_or_else(|| candidates[0].clone());
            let note = if written.is_some() {
                "; the gains (Table 3 unless given), the crane and ts together set it"
            } else {
                " with the default gains (Table 3), crane and ts"
            };
            let mut err = ctx.error(&key, format!("{e}{note}"));
            if err.line.is_none() {
                err.line = locate_key(ctx.src, "controller");
            }
            err
        }
        ControllerError::Design { .. } => {
            let key = if locate_key(ctx.src, "crane").is_some() { "crane" } else { "controller.method" };
            ctx.error(key, e.to_string())
        }
        ControllerError::SwingGain { .. } => {
            let mut err = ctx.error("controller.swing_gain", e.to_string());
            if err.line.is_none() {
                err.line = locate_key(ctx.src, "controller");
            }
            err
        }
    }
}

fn build_plan(
    ctx: &Ctx,
    t: &TrajectorySection,
    limits: &Limits,
    ws: &Workspace,
    ts: f64,
) -> Result<Plan, ExperimentError> {
    let dwell = match t.dwell {
        Some(d) if d.is_finite() && (0.0..=crane_control::planner::MAX_DWELL).contains(&d) => d,
        Some(d) => {
            return Err(
                ctx.error("trajectory.dwell", format!("{} is invalid: must be in [0, 3600] s", Num(d)))
            )
        }
        None => 2.0,
    };
    match (&t.preset, &t.moves) {
        (Some(_), Some(_)) => Err(ctx.error("trajectory.moves", "give a preset or moves, not both".into())),
        (None, None) => Err(ctx.error("trajectory", "needs `preset` or `moves`".into())),
        (Some(p), None) => {
            let preset = Preset::from_name(p).ok_or_else(|| {
                ctx.error("trajectory.preset", format!("\"{p}\" is invalid: must be \"fast\" or \"slow\""))
            })?;
            if t.start.is_some() {
                return Err(ctx.error("trajectory.start", "a preset starts where Table 2 says".into()));
            }
            let reps = t.repetitions.unwrap_or(1);
            if !(1..=32).contains(&reps) {
                return Err(
                    ctx.error("trajectory.repetitions", format!("{reps} is invalid: must be in [1, 32]"))
                );
            }
            Plan::round_trip(preset, reps as usize, dwell, *limits, ws, ts).map_err(|e| ctx.plan(e, true))
        }
        (None, Some(ms)) => {
            if t.repetitions.is_some() {
                return Err(ctx.error("trajectory.repetitions", "repetitions go with a preset".into()));
            }
            let start = t.start.unwrap_or([0.05, 0.05, 0.2]);
            for (k, v) in start.iter().enumerate() {
                finite(ctx, ["trajectory.start", "trajectory.start", "trajectory.start"][k], *v)?;
            }
            if ms.is_empty() || ms.len() > crane_control::planner::MAX_MOVES {
                return Err(ctx.error("trajectory.moves", format!("{} moves: must be 1 to 64", ms.len())));
            }
            let mut moves: Vec<Move> = Vec::with_capacity(ms.len());
            let (mut from, mut rope) = ([start[0], start[1]], start[2]);
            for (i, m) in ms.iter().enumerate() {
                let lift = m.rope_lift.unwrap_or(rope);
                let end = m.rope_end.unwrap_or(rope);
                let d = m.dwell.unwrap_or(dwell);
                let mv = match (m.t_b, m.t_f) {
                    (Some(tb), Some(tf)) => {
                        let blend = m.hoist_blend.unwrap_or(tb / 2.0);
                        Move {
                            from,
                            to: m.to,
                            rope_start: rope,
                            rope_lift: lift,
                            rope_end: end,
                            t_b: tb,
                            t_f: tf,
                            hoist_blend: blend,
                            dwell: d,
                        }
                    }
                    (None, None) => {
                        let mut mv = design_move(from, m.to, [rope, lift, end], limits, ts, d)
                            .map_err(|e| ctx.plan(PlanError { move_index: Some(i), ..e }, false))?;
                        if let Some(b) = m.hoist_blend {
                            mv.hoist_blend = b;
                        }
                        mv
                    }
                    _ => {
                        return Err(ctx.error(
                            &format!("trajectory.moves[{i}].t_b"),
                            "give both t_b and t_f, or neither (the shortest move is designed)".into(),
                        ))
                    }
                };
                from = m.to;
                rope = end;
                moves.push(mv);
            }
            Plan::new(&moves, *limits, ws, ts).map_err(|e| ctx.plan(e, false))
        }
    }
}

fn build_schedule(
    ctx: &Ctx,
    o: &OpenLoopSection,
    limit: &[f64; 3],
) -> Result<Vec<[f64; 4]>, ExperimentError> {
    if o.schedule.is_empty() {
        return Err(ctx.error("open_loop.schedule", "needs at least one [t, u_x, u_y, u_l] row".into()));
    }
    let mut last = -1.0;
    for (i, row) in o.schedule.iter().enumerate() {
        if !(row[0].is_finite() && row[0] >= 0.0 && row[0] > last && row[0] <= MAX_DURATION) {
            return Err(ctx.error(
                "open_loop.schedule",
                format!(
                    "row {}: t = {} is invalid: times must increase from 0 and stay below 36000 s",
                    i + 1,
                    row[0]
                ),
            ));
        }
        for (j, v) in row[1..].iter().enumerate() {
            if !(v.is_finite() && v.abs() <= limit[j]) {
                return Err(ctx.error(
                    "open_loop.schedule",
                    format!(
                        "row {}: voltage {v} is invalid: must be within ±{} V (controller.voltage_limit)",
                        i + 1,
                        limit[j]
                    ),
                ));
            }
        }
        last = row[0];
    }
    Ok(o.schedule.clone())
}
