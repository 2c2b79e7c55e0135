//! The discrete-time controller of sections 3 and 4: per-axis state feedback with a state
//! observer, the reference model, computed-torque feedforward and load-swing control, and the
//! blocks the methods beyond the paper add to it.
//!
//! Every sample `k`, with measurement `y[k]` and command `a_ref[k]` from the planner:
//!
//! ```text
//! a_corr[k] = K_θ·H_θ⁻¹(θ[k])·θ̇̂[k]                       (39), where the planner allows it
//! u_c[k]    = a_ref[k] + a_corr[k]                         (24)
//! f̂_d[k]    = f_d(u_c[k], θ[k], θ̇̂[k], l[k], v_ref[k])      (12)–(15)
//! u_ff[k]   = Φ_ff·x_rm[k] + Γ_ff·u_c[k] + Λ_ff·f̂_d[k]     (27)–(28)
//! u[k]      = sat(K·(x_rm[k] − x̂[k]) + u_ff[k])            (22), ±24 V
//! x̂[k+1]    = A·x̂[k] + B·u[k] + W_d·f̂_d[k] + L·(y[k] − C·x̂[k])   (23)
//! x_rm[k+1] = A_m·x_rm[k] + B_m·u_c[k]                     (24)–(25)
//! x̂θ[k+1]   = A_Oθ·x̂θ[k] + L_Oθ·(θ[k] − C_Oθ·x̂θ[k])        (29)
//! ```
//!
//! A step is a short sequence of blocks, each with its configuration and its state:
//!
//! 1. the measurement's validation and, where configured, the load's mass from the hoist
//!    ([`MassEstimate`]);
//! 2. the swing correction `a_corr`: the paper's (39), or [`RestDamping`] in the dwells, or the
//!    [`SwingRegulator`] about a shaped path (whose law a [`CorrectionPlanner`] may replace);
//! 3. `f̂_d` (12)–(15), with the estimated mass and friction ([`crate::friction`]);
//! 4. the tracking loop (22), (27): feedback, feedforward, the limit ([`IntegralAction`] adds to
//!    the feedback);
//! 5. the estimators learn from the step, the observers (23), (29) and the reference model (24)
//!    move on.
//!
//! The observer is driven by the applied (saturated) command. A measurement that is not finite,
//! is physically absurd or is flagged stale is not used: the observers predict without it, the
//! last valid value stands in where a value is needed, and the step is flagged.
//! No step allocates, panics or returns a non-finite command.
//!
//! The scenarios of section 6.2 switch the feedforward (27) and the swing correction (39)
//! ([`ControllerConfig::with_switches`]); the observer (23) uses `f̂_d` in every scenario, since it
//! is part of the state estimate, not of the compensation. `f̂_d` takes the commanded accelerations
//! `u_c` for `ẍ, ÿ, l̈` (computed torque from the reference, section 3.3), the measured angles and
//! rope length, the swing observer's rates, and the sign of the reference velocity for the
//! friction (15), so friction is not compensated while the reference is at rest.
//!
//! The command is in the unit of each axis' drive ([`crane_model::DriveKind`]): volts on the
//! paper's DC motors, newtons on a force drive, metres per second on a speed drive.

mod integral;
mod mass;
mod regulator;
mod rest_damping;
mod telemetry;
mod tracking;

use core::fmt;

use crane_model::dynamics::Coefficients;
use crane_model::{CraneParams, ParamError};

use crate::design::{swing_observer_radius, AxisCheck};
use crate::disturbance::{load_terms_of, with_friction, DisturbanceInput};
use crate::friction::{FrictionConstants, FrictionEstimate, FrictionState};
use crate::measurement::Measurement;
use crate::method::ControlMethod;
use crate::model::AxisModel;
use crate::reference::{Reference, ReferenceCommand, ReferenceModel, Zone};
use crate::signals::{visit_each, Signal, Signals, Value};
use crate::swing;

pub use integral::IntegralAction;
pub use mass::{MassEstimate, MassState};
pub use regulator::{CorrectionPlanner, OwnLaw, PlanStep, RegulatorState, SwingRegulator};
pub use rest_damping::RestDamping;
pub use telemetry::Telemetry;
pub(crate) use tracking::sanitize;

use integral::IntegralInput;
use regulator::{RegulatorInput, RopeTerms};
use rest_damping::RestInput;
use tracking::LoopInput;

/// Gains of one axis, Table 3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisGains {
    /// `K_i = [k1, k2]` of (22) [command per m, per m/s] (Table 3: V/m, V/(m/s)).
    pub feedback: [f64; 2],
    /// `L_i = [l1, l2]ᵀ` of (23) [-, 1/s].
    pub observer: [f64; 2],
}

/// Controller configuration. Defaults: Table 1 as the model, Table 3 as the gains, feedforward and
/// swing control on (Scenario III), none of the blocks beyond the paper.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// `Ts`, sampling time \[s\]; default 0.01.
    pub ts: f64,
    /// The crane as the controller believes it to be (Table 1), its drives included.
    pub params: CraneParams,
    /// Per-axis gains `[x, y, l]` (Table 3).
    pub gains: [AxisGains; 3],
    /// `L_Oθ` of the swing observer (30), the same for both angles (Table 3: `[1, 25]ᵀ`).
    pub swing_observer: [f64; 2],
    /// `K_θ = diag(k_θx, k_θy)` of (39) [m/s per rad/s] (Table 3: 0.17).
    pub swing_gain: [f64; 2],
    /// Command limit per drive, in the drive's unit (V, N or m/s); default 24 V.
    pub command_limit: [f64; 3],
    /// Computed-torque feedforward (27) on.
    pub feedforward: bool,
    /// Load-swing control (39) on (where the planner allows it).
    pub swing_control: bool,
    /// Swing damping in the dwells and at rest (the `damped` method; beyond the paper). `None`:
    /// the paper's controller, whose swing control is off there.
    pub rest_damping: Option<RestDamping>,
    /// Integral action on the measured position error (beyond the paper). `None`: the paper's
    /// loop, which friction holds within about a millimetre of its reference.
    pub integral: Option<IntegralAction>,
    /// Online estimate of the load's mass from the hoist, used in `f̂_d` (12)–(14) once known
    /// (beyond the paper). `None`: the paper's `m` of Table 1 throughout.
    pub mass_estimate: Option<MassEstimate>,
    /// Online estimate of the trolleys' Coulomb friction, used in `f̂_d` (15) (beyond the paper,
    /// [`crate::friction`]). `None`: Table 1's `α1`, `α2` throughout.
    pub friction_estimate: Option<FrictionEstimate>,
    /// Swing regulation about a shaped path in every zone but a stop (the `zvd-damped` method;
    /// beyond the paper). `None`: none, or the paper's (39) and [`RestDamping`] where configured.
    pub regulator: Option<SwingRegulator>,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            ts: 0.01,
            params: CraneParams::default(),
            gains: TABLE_3,
            swing_observer: [1.0, 25.0],
            swing_gain: [0.17, 0.17],
            command_limit: [24.0; 3],
            feedforward: true,
            swing_control: true,
            rest_damping: None,
            integral: None,
            mass_estimate: None,
            friction_estimate: None,
            regulator: None,
        }
    }
}

/// The gains of Table 3, `[x, y, l]`.
pub const TABLE_3: [AxisGains; 3] = [
    AxisGains { feedback: [12.9e2, 1.1e2], observer: [42.9e-2, 26.5e-2] },
    AxisGains { feedback: [25.9e2, 1.2e2], observer: [41.5e-2, 27.7e-2] },
    AxisGains { feedback: [38.4e2, 1.2e2], observer: [43.5e-2, 29.7e-2] },
];

impl ControllerConfig {
    /// This configuration with the feedforward (27) and the swing correction (39) switched.
    pub fn with_switches(mut self, feedforward: bool, swing_control: bool) -> Self {
        (self.feedforward, self.swing_control) = (feedforward, swing_control);
        self
    }
}

/// Why a controller configuration was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControllerError {
    /// A parameter out of range.
    Param(ParamError),
    /// An error dynamics matrix with an eigenvalue on or outside the unit circle.
    Unstable {
        /// `"x"`, `"y"`, `"l"`, `"theta_x"` or `"theta_y"`.
        axis: &'static str,
        /// Which matrix: `"A-BK"`, `"A-LC"`, `"A-BK-LC"` or `"A_O-L_O*C_O"`.
        matrix: &'static str,
        /// Its spectral radius (must be < 1).
        radius: f64,
    },
    /// The swing gain violates (43) for the planned hoisting speed.
    SwingGain {
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// `k_θ` [m/s per rad/s].
        gain: f64,
        /// `1.5·|l̇|max` [m/s].
        required: f64,
    },
    /// A gain design found no stabilising solution (the Riccati equation did not converge).
    Design {
        /// What was designed: `"lqr x"`, `"lqr y"`, `"lqr l"`, …
        what: &'static str,
    },
    /// Without the feedforward (27), the hoist's feedback alone holds the load's weight only
    /// `deflection` below its reference, beyond the supervisor's follow bound: the method
    /// cannot hold this load on this crane (Scenario I on a gantry of tonnes).
    Unheld {
        /// The load \[kg\].
        load: f64,
        /// `|u_hold| / k1` of the hoist: how far below its reference the load hangs \[m\].
        deflection: f64,
        /// The supervisor's follow bound on the hoist \[m\].
        bound: f64,
    },
}

impl From<ParamError> for ControllerError {
    fn from(e: ParamError) -> Self {
        ControllerError::Param(e)
    }
}

impl fmt::Display for ControllerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControllerError::Param(e) => e.fmt(f),
            ControllerError::Unstable { axis, matrix, radius } => write!(
                f,
                "axis {axis}: spectral radius of {matrix} is {radius:.4}, must be below 1 (by {:.4})",
                radius - 1.0
            ),
            ControllerError::SwingGain { axis, gain, required } => write!(
                f,
                "axis {axis}: swing gain k_theta = {gain} violates (43): needs >= 1.5*|l'|max = {required:.4} \
                 (short by {:.4})",
                required - gain
            ),
            ControllerError::Unheld { load, deflection, bound } => write!(
                f,
                "axis l: without the feedforward (27) the hoist's feedback alone holds the {load} kg load \
                 {deflection:.3} m below its reference, beyond the supervisor's follow bound {bound:.3} m: \
                 use a method with the feedforward (II, III or any beyond the paper)"
            ),
            ControllerError::Design { what } => {
                write!(f, "{what}: the Riccati equation has no stabilising solution for this crane and these weights")
            }
        }
    }
}

impl core::error::Error for ControllerError {}

/// The result of [`check`]: per-axis spectral radii and the swing observer's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DesignReport {
    /// `[x, y, l]`.
    pub axes: [AxisCheck; 3],
    /// `ρ(A_Oθ − L_Oθ·C_Oθ)` of the swing observer.
    pub swing_observer: f64,
}

const AXIS_NAMES: [&str; 3] = ["x", "y", "l"];

/// Design checks of section 4 for a configuration: every error dynamics strictly stable.
pub fn check(config: &ControllerConfig) -> Result<DesignReport, ControllerError> {
    let models = axis_models(config);
    let axes: [AxisCheck; 3] = core::array::from_fn(|i| {
        AxisCheck::of(&models[i], config.gains[i].feedback, config.gains[i].observer)
    });
    for (i, a) in axes.iter().enumerate() {
        for (matrix, radius) in
            [("A-BK", a.tracking), ("A-LC", a.estimation), ("A-BK-LC", a.controller_error)]
        {
            if radius.is_nan() || radius >= 1.0 {
                return Err(ControllerError::Unstable { axis: AXIS_NAMES[i], matrix, radius });
            }
        }
    }
    let swing_observer = swing_observer_radius(config.ts, config.swing_observer);
    if swing_observer.is_nan() || swing_observer >= 1.0 {
        return Err(ControllerError::Unstable {
            axis: "theta_x",
            matrix: "A_O-L_O*C_O",
            radius: swing_observer,
        });
    }
    Ok(DesignReport { axes, swing_observer })
}

/// The swing-gain condition (43), `k_θ ≥ 1.5·|l̇|max`, for a planned hoisting speed [m/s].
pub fn check_swing_gain(config: &ControllerConfig, max_hoist_speed: f64) -> Result<(), ControllerError> {
    if !config.swing_control {
        return Ok(());
    }
    let required = 1.5 * libm::fabs(max_hoist_speed);
    for (i, axis) in ["x", "y"].iter().enumerate() {
        if config.swing_gain[i] < required {
            return Err(ControllerError::SwingGain { axis, gain: config.swing_gain[i], required });
        }
    }
    Ok(())
}

/// The discrete model (19) of each axis `[x, y, l]` of the controller's crane.
pub fn axis_models(config: &ControllerConfig) -> [AxisModel; 3] {
    let p = &config.params;
    [
        AxisModel::discretize(&p.x, config.ts),
        AxisModel::discretize(&p.y, config.ts),
        AxisModel::discretize(&p.l, config.ts),
    ]
}

/// Output of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output {
    /// Applied commands `[u_x, u_y, u_l]`, within the limits, in the drives' units.
    pub command: [f64; 3],
    /// Internal signals.
    pub telemetry: Telemetry,
}

/// The shortest rope any block divides by \[m\].
pub(crate) const MIN_ROPE: f64 = 1e-3;

/// The controller's state: a plain value, one part per block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerState {
    /// `x̂` of (23).
    pub estimate: [[f64; 2]; 3],
    /// `x_rm` of (24).
    pub reference: ReferenceModel,
    /// `x̂θ` of (29).
    pub swing: [[f64; 2]; 2],
    /// Last valid measurement `[x, y, l, θx, θy]`.
    pub last_valid: [f64; 5],
    /// Where the reference stood when the current dwell began `[x, y]` ([`RestDamping`]).
    pub anchor: Option<[f64; 2]>,
    /// The reference model driven by the source's commands alone, without any correction: the
    /// path [`RestDamping`] in the decelerating zone and [`SwingRegulator`] pull the reference
    /// back to (kept only where one of them needs it).
    pub path: ReferenceModel,
    /// `u_I` of [`IntegralAction`] per axis, in the drive's unit (0 without it).
    pub integral: [f64; 3],
    /// [`MassEstimate`]'s sums and estimate.
    pub mass: MassState,
    /// [`FrictionEstimate`]'s sums (empty without it).
    pub friction: FrictionState,
    /// [`SwingRegulator`]'s nominal swing, encoder offsets and swing observer (zero without it).
    pub regulator: RegulatorState,
}

impl ControllerState {
    /// At rest at `at = [x, y, l]` \[m\] with nothing learnt.
    fn at_rest(at: [f64; 3], ts: f64) -> Self {
        ControllerState {
            estimate: at.map(|p| [p, 0.0]),
            reference: ReferenceModel::at_rest(at, ts),
            swing: [[0.0; 2]; 2],
            last_valid: [at[0], at[1], at[2], 0.0, 0.0],
            anchor: None,
            path: ReferenceModel::at_rest(at, ts),
            integral: [0.0; 3],
            mass: MassState::default(),
            friction: FrictionState::default(),
            regulator: RegulatorState::default(),
        }
    }
}

/// The controller: configuration and models (immutable), then state. `P` plans the
/// [`SwingRegulator`]'s correction where a method does ([`CorrectionPlanner`]); by default the
/// regulator's own law acts.
#[derive(Clone, Copy, Debug)]
pub struct Controller<P = OwnLaw> {
    // parameters
    config: ControllerConfig,
    models: [AxisModel; 3],
    /// `[Φ_ff, Γ_ff, Λ_ff]` of the feedforward (28) per axis.
    feedforward_gains: [[f64; 3]; 3],
    /// What the friction estimate works out of its configuration (the default's without it).
    friction_constants: FrictionConstants,
    /// `k1·ω_I·Ts` of [`IntegralAction`] per axis (0 without it).
    integral_gain: [f64; 3],
    coef: Coefficients,
    // state
    state: ControllerState,
    last: Telemetry,
    planner: P,
    /// [`SwingRegulator`]'s terms for the last step's rope (a cache: the same values as worked
    /// out afresh).
    rope_terms: RopeTerms,
    /// The sines and cosines of the last step's angles (a cache, as `rope_terms`).
    trig: swing::TrigCache,
}

/// The crane's parameters and the sampling time of `config`, as every law built on it needs them.
pub(crate) fn validate_crane_and_ts(config: &ControllerConfig) -> Result<(), ControllerError> {
    config.params.validate()?;
    crane_model::params::require_in(
        "simulation.ts",
        config.ts,
        crate::TS_MIN,
        crate::TS_MAX,
        crate::TS_ALLOWED,
    )?;
    Ok(())
}

/// Checks the gains, the limits and the start of a configuration.
fn validate(config: &ControllerConfig, start: [f64; 3]) -> Result<(), ControllerError> {
    validate_crane_and_ts(config)?;
    for (i, g) in config.gains.iter().enumerate() {
        const K: [&str; 3] = ["controller.x.feedback", "controller.y.feedback", "controller.l.feedback"];
        const L: [&str; 3] = ["controller.x.observer", "controller.y.observer", "controller.l.observer"];
        for v in g.feedback {
            crane_model::params::require_finite(K[i], v)?;
        }
        for v in g.observer {
            crane_model::params::require_finite(L[i], v)?;
        }
    }
    for v in config.swing_observer {
        crane_model::params::require_finite("controller.swing_observer", v)?;
    }
    for v in config.swing_gain {
        crane_model::params::require_in("controller.swing_gain", v, 0.0, 100.0, "in [0, 100] m/s per rad/s")?;
    }
    for v in config.command_limit {
        crane_model::params::require_in(
            "controller.command_limit",
            v,
            1e-3,
            1e9,
            "in [0.001, 1e9] (the drive's unit: V, N or m/s)",
        )?;
    }
    for (i, v) in start.iter().enumerate() {
        const S: [&str; 3] = ["initial.x", "initial.y", "initial.l"];
        crane_model::params::require_finite(S[i], *v)?;
    }
    if let Some(fe) = config.friction_estimate {
        fe.validate()?;
    }
    check(config)?;
    Ok(())
}

impl Controller {
    /// Builds a controller from a validated configuration, at rest at `start = [x, y, l]` \[m\].
    pub fn new(config: ControllerConfig, start: [f64; 3]) -> Result<Self, ControllerError> {
        validate(&config, start)?;
        let models = axis_models(&config);
        let coef = Coefficients::from_params(&config.params);
        Ok(Controller {
            coef,
            integral_gain: config.integral.map_or([0.0; 3], |ia| ia.gains(&config)),
            feedforward_gains: tracking::feedforward_gains(&models),
            friction_constants: FrictionConstants::of(&config.friction_estimate.unwrap_or_default(), &coef),
            models,
            state: ControllerState::at_rest(start, config.ts),
            last: Telemetry { drives: config.params.drives(), ..Telemetry::default() },
            config,
            planner: OwnLaw,
            rope_terms: RopeTerms::UNSET,
            trig: swing::TrigCache::UNSET,
        })
    }

    /// This controller with `planner` planning its [`SwingRegulator`]'s correction (`zvd-mpc`).
    pub fn with_planner<P: CorrectionPlanner>(self, planner: P) -> Controller<P> {
        let Controller {
            config,
            models,
            feedforward_gains,
            friction_constants,
            integral_gain,
            coef,
            state,
            last,
            rope_terms,
            trig,
            ..
        } = self;
        Controller {
            config,
            models,
            feedforward_gains,
            friction_constants,
            integral_gain,
            coef,
            state,
            last,
            planner,
            rope_terms,
            trig,
        }
    }
}

impl<P: CorrectionPlanner> Controller<P> {
    /// The configuration.
    pub fn config(&self) -> &ControllerConfig {
        &self.config
    }

    /// The discrete axis models (19)–(21).
    pub fn models(&self) -> &[AxisModel; 3] {
        &self.models
    }

    /// The current state.
    pub fn state(&self) -> &ControllerState {
        &self.state
    }

    /// The planner of the regulator's correction.
    pub fn planner(&self) -> &P {
        &self.planner
    }

    /// The reference model's state `x_rm[k]`, `[[x, v_x], [y, v_y], [l, v_l]]`.
    pub fn reference(&self) -> Reference {
        self.state.reference.state()
    }

    /// Replaces the whole state (for tests and a controlled restart).
    pub fn set_state(&mut self, state: ControllerState) {
        self.state = state;
    }

    /// One sample: measurement `y[k]` and the planner's command → commands `u[k]`.
    pub fn step(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> Output {
        let command = self.advance(measurement, command);
        Output { command, telemetry: self.last }
    }

    /// The load mass in use for `f̂_d` \[kg\]: [`MassEstimate`]'s once known, else the believed.
    pub fn load_mass(&self) -> f64 {
        self.state.mass.estimate.unwrap_or(self.coef.load_mass)
    }

    /// The signals of the last step.
    pub fn telemetry(&self) -> &Telemetry {
        &self.last
    }

    /// Whether the source's uncorrected path is kept: only for the blocks that read it.
    fn tracks_path(&self) -> bool {
        self.config.rest_damping.is_some_and(|d| d.decelerating) || self.config.regulator.is_some()
    }

    /// One sample, the signals kept in [`Controller::telemetry`] only.
    fn advance(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> [f64; 3] {
        let planned = if !P::PLANS {
            None
        } else {
            let (st, r, p) = (&self.state.regulator, &self.state.reference, &self.state.path);
            let offsets = || st.offsets(&r.state(), &p.state());
            self.planner.plan(&PlanStep { offsets: &offsets, measurement, command })
        };
        let (y, rejected) = sanitize(measurement, &mut self.state.last_valid);
        if let Some(me) = self.config.mass_estimate {
            me.observe(&self.coef, &mut self.state.mass, rejected);
        }
        self.apply_reset(command);
        let accel_ref = command.accel.map(|a| if a.is_finite() { a } else { 0.0 });
        let trig = self.trig.of([y[3], y[4]]);
        let accel_corr = self.swing_correction(&y, &trig, rejected, command, accel_ref, planned);
        let uc = [accel_ref[0] + accel_corr[0], accel_ref[1] + accel_corr[1], accel_ref[2]];
        let xrm = self.state.reference.state();
        let (load, fd) = self.disturbance(&y, &trig, uc, xrm, command.zone);
        let u = tracking::command(&LoopInput {
            feedforward_gains: &self.feedforward_gains,
            gains: &self.config.gains,
            limit: &self.config.command_limit,
            feedforward: self.config.feedforward,
            reference: &xrm,
            estimate: &self.state.estimate,
            integral: &self.state.integral,
            uc: &uc,
            fd: &fd,
        });
        self.learn(&y, rejected, command.zone, &xrm, uc, &load, &u.command);
        // Observer (23), reference model (24)–(25), swing observer (29).
        let estimate = self.state.estimate;
        tracking::observe(
            &self.models,
            &self.config.gains,
            &mut self.state.estimate,
            &y,
            rejected,
            &u.command,
            &fd,
        );
        self.state.reference.step(uc);
        if self.tracks_path() {
            self.state.path.step(accel_ref);
        }
        let swing_estimate = self.state.swing;
        self.observe_swing(&y, rejected);
        let drives = self.last.drives;
        self.last = Telemetry {
            reference: xrm,
            accel_ref,
            accel_corr,
            command: uc,
            estimate,
            swing_estimate,
            disturbance: fd,
            feedback: u.feedback,
            feedforward: u.feedforward,
            unsaturated: u.unsaturated,
            zone: command.zone,
            rejected,
            drives,
        };
        u.command
    }

    /// Step 3 of section 5 (a source's reset of the reference model); under a
    /// [`SwingRegulator`] the trolleys' offset from the path survives it, but not in a stop.
    #[inline(always)]
    fn apply_reset(&mut self, command: &ReferenceCommand) {
        let Some(reset) = command.reset else { return };
        if self.config.regulator.is_some() && command.zone != Zone::Stopping {
            let (r, p) = (self.state.reference.state(), self.state.path.state());
            self.state.reference.reset(SwingRegulator::carry_offset(reset, &r, &p));
        } else {
            self.state.reference.reset(reset);
        }
        if self.tracks_path() {
            self.state.path.reset(reset);
        }
    }

    /// `a_corr` of x and y \[m/s²\]: the paper's (39) where the source allows it, replaced at rest
    /// (and, where configured, decelerating) by [`RestDamping`], and everywhere by a
    /// [`SwingRegulator`] (its law's, or `planned`).
    #[inline(always)]
    fn swing_correction(
        &mut self,
        y: &[f64; 5],
        trig: &swing::SwingTrig,
        rejected: u8,
        command: &ReferenceCommand,
        accel_ref: [f64; 3],
        planned: Option<[f64; 2]>,
    ) -> [f64; 2] {
        let cfg = &self.config;
        let theta = [y[3], y[4]];
        let omega = [self.state.swing[0][1], self.state.swing[1][1]];
        // A move waiting to arrive in position is at rest on its path's end.
        let resting = matches!(command.zone, Zone::Dwell | Zone::Idle | Zone::Settling);
        let mut accel_corr = if cfg.swing_control && command.swing_control.contains(&true) {
            let c = swing::correction_of(cfg.swing_gain, trig, omega);
            [0, 1].map(|i| if command.swing_control[i] { c[i] } else { 0.0 })
        } else {
            [0.0; 2]
        };
        match cfg.rest_damping {
            Some(d) if d.acts(resting, command.zone == Zone::Decelerating) => {
                let input = RestInput {
                    resting,
                    reference: self.state.reference.state(),
                    path: self.state.path.state(),
                    rope: y[2],
                    theta,
                    omega,
                    trig: *trig,
                    gravity: self.coef.gravity,
                    ts: cfg.ts,
                };
                accel_corr = d.correction(&mut self.state.anchor, &input);
            }
            _ => self.state.anchor = None,
        }
        if let Some(reg) = cfg.regulator {
            self.rope_terms.update(&reg, y[2], self.coef.gravity);
            let input = RegulatorInput {
                stopping: command.zone == Zone::Stopping,
                travelling: matches!(command.zone, Zone::Accelerating | Zone::ConstantVelocity),
                resting,
                rope: y[2],
                theta,
                rejected,
                accel_ref: &accel_ref,
                planned,
                gravity: self.coef.gravity,
                ts: cfg.ts,
                terms: &self.rope_terms,
            };
            let r = self.state.reference.state();
            accel_corr = reg.step(&mut self.state.regulator, &r, &mut self.state.path, &input);
        }
        if command.unsuppressed {
            // The operator turned sway suppression off: the blocks above keep their estimates
            // up to date, and nothing of theirs reaches the reference.
            return [0.0; 2];
        }
        accel_corr
    }

    /// `f̂_d` (12)–(15) for the command `uc` and the reference `xrm`, with the mass and the
    /// friction as estimated where the blocks run, and the regulator's friction; also the load
    /// terms (12)–(14) alone, which the friction estimate takes.
    #[inline(always)]
    fn disturbance(
        &self,
        y: &[f64; 5],
        trig: &swing::SwingTrig,
        uc: [f64; 3],
        xrm: Reference,
        zone: Zone,
    ) -> ([f64; 3], [f64; 3]) {
        let coef = &self.estimated_coefficients();
        let input = DisturbanceInput {
            accel: uc,
            velocity: [xrm[0][1], xrm[1][1], xrm[2][1]],
            rope: y[2],
            theta: [y[3], y[4]],
            omega: [self.state.swing[0][1], self.state.swing[1][1]],
        };
        let load = load_terms_of(coef, &input, trig);
        let mut fd = with_friction(coef, load, input.velocity);
        if let Some(reg) = self.config.regulator {
            let path = self.state.path.state();
            reg.friction(coef, &mut fd, &xrm, &path, &self.state.estimate, zone == Zone::Stopping);
        }
        (load, fd)
    }

    /// The believed coefficients with the load's mass and the trolleys' friction as estimated
    /// (the believed where the blocks do not run).
    #[inline(always)]
    fn estimated_coefficients(&self) -> Coefficients {
        let mut coef = match self.state.mass.estimate {
            Some(m) => Coefficients { load_mass: m, ..self.coef },
            None => self.coef,
        };
        if self.config.friction_estimate.is_some() {
            for (i, s) in self.state.friction.scales().into_iter().enumerate() {
                coef.coulomb_pos[i] *= s;
                coef.coulomb_neg[i] *= s;
            }
        }
        coef
    }

    /// The estimators and the integrator learn from the step: friction from the trolleys' slide,
    /// the hoist's sample for the mass, `u_I` one step on.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn learn(
        &mut self,
        y: &[f64; 5],
        rejected: u8,
        zone: Zone,
        xrm: &Reference,
        uc: [f64; 3],
        load: &[f64; 3],
        u: &[f64; 3],
    ) {
        let cfg = &self.config;
        if let Some(fe) = cfg.friction_estimate {
            let sample = |i: usize| crate::friction::Sample {
                x: y[i],
                u: u[i],
                load: load[i],
                v_ref: xrm[i][1],
                v_est: self.state.estimate[i][1],
                valid: rejected & (1 << i) == 0 && zone != Zone::Stopping,
            };
            let now = [sample(0), sample(1)];
            self.state.friction.step_with(&fe, &self.friction_constants, &self.models, &self.coef, now);
        }
        self.state.mass.record(u[2], uc[2], xrm[2][1]);
        if let Some(ia) = cfg.integral {
            for i in 0..3 {
                // A stop holds the integrator: an encoder that froze unnoticed (its reference at
                // rest, nothing to show it) would have it wind the trolley off at a creep.
                let input = IntegralInput {
                    reference: xrm[i],
                    measured: y[i],
                    command: u[i],
                    limit: cfg.command_limit[i],
                    hold: zone == Zone::Stopping || rejected & (1 << i) != 0,
                };
                self.state.integral[i] = ia.next(self.state.integral[i], self.integral_gain[i], &input);
            }
        }
    }

    /// The high-gain swing observer (29) one sample on; an angle rejected this step holds its
    /// estimate rather than integrate a stale rate.
    #[inline(always)]
    fn observe_swing(&mut self, y: &[f64; 5], rejected: u8) {
        for j in 0..2 {
            if rejected & (1 << (3 + j)) != 0 {
                continue;
            }
            let next = swing::observer_step(
                self.state.swing[j],
                y[3 + j],
                self.config.swing_observer,
                self.config.ts,
            );
            self.state.swing[j] = if crate::all_finite(next) { next } else { [y[3 + j], 0.0] };
        }
    }
}

/// `√(θ² + (θ̇/ω₀)²)`, the amplitude of a swing at angle `angle` and rate `rate` on a pendulum of
/// angular frequency `w0` \[rad\].
#[inline(always)]
pub(crate) fn swing_amplitude(angle: f64, rate: f64, w0: f64) -> f64 {
    libm::sqrt(angle * angle + (rate / w0) * (rate / w0))
}

/// A correction `a` of the trolley reference `r = [x, v]` within `±limit` \[m/s²\], braking at the
/// limit where braking from here would no longer stop the reference inside `bounds = [lo, hi]`
/// \[m\] ([`crate::reference::stopping_point`]); 0 if not finite.
#[inline(always)]
pub(crate) fn bounded_correction(a: f64, r: [f64; 2], limit: f64, bounds: [f64; 2], ts: f64) -> f64 {
    let mut a = a.clamp(-limit, limit);
    let (x, v) = (r[0], r[1]);
    let stop = crate::reference::stopping_point(x, v, limit, ts);
    let [lo, hi] = bounds;
    if (stop >= hi && v > 0.0) || x >= hi {
        a = a.min(-limit);
    } else if (stop <= lo && v < 0.0) || x <= lo {
        a = a.max(limit);
    }
    if a.is_finite() {
        a
    } else {
        0.0
    }
}

impl<P: CorrectionPlanner> ControlMethod for Controller<P> {
    fn step(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> [f64; 3] {
        self.advance(measurement, command)
    }
    fn load_mass_estimate(&self) -> Option<f64> {
        self.state.mass.estimate
    }
    fn reference(&self) -> Reference {
        Controller::reference(self)
    }
    fn reset(&mut self, at: [f64; 3]) {
        // What was learnt of the crane stays: the load's mass, the friction, the encoders' offset.
        let learnt = (self.state.mass, self.state.friction, self.state.regulator.angle_bias);
        self.state = ControllerState::at_rest(at, self.config.ts);
        (self.state.mass, self.state.friction, self.state.regulator.angle_bias) = learnt;
        self.last = Telemetry { drives: self.last.drives, ..Telemetry::default() };
        self.planner.reset();
    }
}

impl<P: CorrectionPlanner> Signals for Controller<P> {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        self.last.visit(f);
        if self.config.mass_estimate.is_some() {
            f(&LOAD_MASS, Value::Real(self.load_mass()));
        }
        if self.config.friction_estimate.is_some() {
            visit_each(f, &FRICTION_SCALE, self.state.friction.scales());
        }
        if self.config.regulator.is_some() {
            let (r, p) = (self.state.reference.state(), self.state.path.state());
            let reg = &self.state.regulator;
            visit_each(f, &REGULATOR[0], [r[0][0] - p[0][0], r[1][0] - p[1][0]]);
            visit_each(f, &REGULATOR[1], reg.nominal_swing.map(|n| n[0]));
            visit_each(f, &REGULATOR[2], reg.swing_model.map(|n| n[0]));
        }
        self.planner.visit(f);
    }
}

const REGULATOR: [[Signal; 2]; 3] = [
    [
        Signal::new(
            "x_offset",
            "m",
            "regulator: the reference's offset d = x_rm - x_path from the source's path",
        ),
        Signal::new(
            "y_offset",
            "m",
            "regulator: the reference's offset d = y_rm - y_path from the source's path",
        ),
    ],
    [
        Signal::new("theta_x_nom", "rad", "regulator: the nominal pendulum's swing on the path"),
        Signal::new("theta_y_nom", "rad", "regulator: the nominal pendulum's swing on the path"),
    ],
    [
        Signal::new(
            "theta_x_reg",
            "rad",
            "regulator: its swing observer's angle, the encoder's offset removed",
        ),
        Signal::new(
            "theta_y_reg",
            "rad",
            "regulator: its swing observer's angle, the encoder's offset removed",
        ),
    ],
];

const FRICTION_SCALE: [Signal; 2] = [
    Signal::new(
        "friction_scale_x",
        "-",
        "x's Coulomb friction in use for f_d over Table 1's: the online estimate",
    ),
    Signal::new(
        "friction_scale_y",
        "-",
        "y's Coulomb friction in use for f_d over Table 1's: the online estimate",
    ),
];

const LOAD_MASS: Signal =
    Signal::new("load_mass_est", "kg", "load mass in use for f_d: the hoist's online estimate once known");
