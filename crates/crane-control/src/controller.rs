//! The discrete-time controller of sections 3 and 4: per-axis state feedback with a state
//! observer, the reference model, computed-torque feedforward and load-swing control.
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
//! The observer is driven by the applied (saturated) voltage. A measurement that is not finite, is
//! physically absurd or is flagged stale is not used: the observers predict without it, the last
//! valid value stands in where a value is needed, and the step is flagged.
//! No step allocates, panics or returns a non-finite voltage.
//!
//! The scenarios of section 6.2 switch the feedforward (27) and the swing correction (39)
//! ([`ControllerConfig::with_switches`]); the observer (23) uses `f̂_d` in every scenario, since it
//! is part of the state estimate, not of the compensation. `f̂_d` takes the commanded accelerations `u_c` for `ẍ, ÿ, l̈` (computed torque
//! from the reference, section 3.3), the measured angles and rope length, the swing observer's
//! rates, and the sign of the reference velocity for the friction (15), so friction is not
//! compensated while the reference is at rest.

use core::fmt;

use crane_model::dynamics::Coefficients;
use crane_model::{CraneParams, ParamError};

use crate::design::{swing_observer_radius, AxisCheck};
use crate::disturbance::{coulomb, load_terms, with_friction, DisturbanceInput};
use crate::friction::{FrictionEstimate, FrictionState};
use crate::measurement::Measurement;
use crate::method::ControlMethod;
use crate::model::AxisModel;
use crate::reference::{Reference, ReferenceCommand, ReferenceModel, Zone};
use crate::signals::{visit_each, Signal, Signals, Value};
use crate::swing;

/// Gains of one axis, Table 3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisGains {
    /// `K_i = [k1, k2]` of (22) [V/m, V/(m/s)].
    pub feedback: [f64; 2],
    /// `L_i = [l1, l2]ᵀ` of (23) [-, 1/s].
    pub observer: [f64; 2],
}

/// Controller configuration. Defaults: Table 1 as the model, Table 3 as the gains, feedforward and
/// swing control on (Scenario III).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControllerConfig {
    /// `Ts`, sampling time \[s\]; default 0.01.
    pub ts: f64,
    /// The crane as the controller believes it to be (Table 1).
    pub params: CraneParams,
    /// Per-axis gains `[x, y, l]` (Table 3).
    pub gains: [AxisGains; 3],
    /// `L_Oθ` of the swing observer (30), the same for both angles (Table 3: `[1, 25]ᵀ`).
    pub swing_observer: [f64; 2],
    /// `K_θ = diag(k_θx, k_θy)` of (39) [m/s per rad/s] (Table 3: 0.17).
    pub swing_gain: [f64; 2],
    /// Voltage limit per motor \[V\]; default 24.
    pub voltage_limit: [f64; 3],
    /// Computed-torque feedforward (27) on.
    pub feedforward: bool,
    /// Load-swing control (39) on (where the planner allows it).
    pub swing_control: bool,
    /// Swing damping in the dwells and at rest (the `damped` method; beyond the paper). `None`:
    /// the paper's controller, whose swing control is off there.
    pub rest_damping: Option<RestDamping>,
    /// Integral action on the measured position error (beyond the paper). `None`: the paper's
    /// loop, which friction holds within about 1.3 mm of its reference.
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

/// State feedback on what departs from a shaped path: the reference's offset `d = x_rm − x_path`
/// from the source's path and the swing's offset `φ = θ − θ_nom` from the swing the path itself
/// gives the nominal pendulum, in every zone but a stop (beyond the paper).
///
/// The source's path is swing-free on the nominal pendulum (a shaper, [`crate::shaper`]), so
/// what swings beyond `θ_nom` is a start swing, a gust, or the trolley not following: the
/// regulator drives that to rest while it pulls the reference back onto the path. Per trolley
/// axis, with the correction `a` added to the reference-model command (24):
///
/// ```text
/// d̈ = a,   l·φ̈ = −a − g·φ                                   (10), small angles, l̇ = 0
/// a = −(k1·d + k2·ḋ + k3·φ + k4·φ̇),   |a| ≤ accel_limit
/// ```
///
/// The gains place the closed loop's poles at `s² + 2ζ_s·ω_s·s + ω_s²` (the swing) and
/// `s² + 2ζ_t·ω_t·s + ω_t²` (the offset), `ω₀ = √(g/l)`, `ω_s = swing_ratio·ω₀`,
/// `ω_t = trolley_ratio·ω₀`, rescheduled
/// every sample on the measured rope: with `c3 s³ + c2 s² + c1 s + c0` their product,
/// `k1 = c0·l/g`, `k2 = c1·l/g`, `k3 = g + l·(k1 − c2)`, `k4 = l·(k2 − c3)` (the characteristic
/// polynomial of the loop above is `s⁴ + (k2 − k4/l)s³ + (k1 + (g − k3)/l)s² + (g·k2/l)s +
/// g·k1/l`). The nominal swing integrates `l·θ̈_nom + 2·l̇·θ̇_nom + g·θ_nom = −a_ref` on the
/// measured rope and the reference's hoisting speed.
///
/// The offset survives the source's resets (a shaped path ends exactly on the target, where the
/// source snaps it), so the trolley arrives where the swing lets it and the regulator then
/// brings both to rest on the target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingRegulator {
    /// ω_s/ω₀ of the swing's closed-loop poles \[-\]; default 1 (the pendulum's own frequency).
    pub swing_ratio: f64,
    /// ζ_s of the swing's closed-loop poles \[-\]; default 0.5 (0.7 and 1 left the trolley further
    /// off its target at the arrival after a late gust, `crane sweep experiments/sweep.toml`).
    pub swing_zeta: f64,
    /// ω_t/ω₀ of the offset's closed-loop poles \[-\]; default 1.
    pub trolley_ratio: f64,
    /// ζ_t of the offset's closed-loop poles \[-\]; default 1.
    pub trolley_zeta: f64,
    /// Largest `|a|` \[m/s²\]; default 0.4. `zvd-damped` takes twice the planner's `a_max`: the
    /// path keeps within `a_max` by itself, the correction only takes out what it did not plan, and
    /// the rig's drives give it well within 24 V (400 runs of `crane sweep experiments/sweep.toml`:
    /// with `a_max` alone 18 arrive swinging more than 0.3° and 55 more than 0.3 mm off, the
    /// swing's p99 0.79°; with twice it 14, 53 and 0.49°).
    pub accel_limit: f64,
    /// Swing offset amplitude `A = √(φ² + (φ̇/ω₀)²)` below which the swing terms are left out
    /// \[rad\]; default 0.15°, under two counts of the rig's angle encoders (as
    /// [`RestDamping::deadband`]: below it the estimate is mostly quantisation, and the offset
    /// `d = −k3·φ/k1` it would hold walks the trolley off its target). Above it the swing terms
    /// act on the excess, `(φ, φ̇)·(1 − deadband/A)`, so the correction rises from zero at the
    /// deadband: switched on at full gain, a swing crossing it kicked the reference 0.6 mm off a
    /// target the trolley had reached, and friction held the trolley there (`crane sweep
    /// experiments/sweep.toml --method zvd-mpc`, 1000 runs, arrival waits as now: 25 runs ended
    /// more than 0.3 mm off with the switch, 15 with the excess).
    pub deadband: f64,
    /// The deadband of the swing offset in the accelerating and constant-velocity zones \[rad\];
    /// default 0. [`SwingRegulator::deadband`] is for a trolley that stands or is about to: on the
    /// way there is no target for the offset it would hold to walk the trolley off, and with
    /// 0.15° there too a dwell's residual swing below it (0.05° on the fast experiment) and the
    /// trolley's lag rode uncorrected on the path's own 0.60° (`crane compare
    /// experiments/fast.toml --methods zvd-damped,zvd-mpc`: max swing 0.73° and 0.72°, `zvd-damped`
    /// arriving with 0.15°; with 0, 0.65° and 0.06° for both; `crane sweep experiments/sweep.toml`
    /// alike either way). The decelerating zone keeps the deadband: without it the fast
    /// experiment's moves ended 0.13 mm off instead of 0.03.
    pub travel_deadband: f64,
    /// Time constant of the angle encoders' offset, learnt at rest as the mean measured angle \[s\];
    /// default 2 (over a pendulum period: the swing averages out). At rest the load hangs
    /// straight down on average, and the offset an encoder shows there (half a count, 0.044°, on
    /// the rig) would otherwise hold the trolley `−k3·φ/k1` (0.8 mm on a 0.3 m rope) off its
    /// target; a steady wind's angle is learnt the same way, so the trolley stays on the target.
    pub bias_time: f64,
    /// Bandwidth of the regulator's own swing observer over `ω₀` \[-\]; default 2. It runs the
    /// pendulum `l·θ̈ + 2·l̇·θ̇ + g·θ = −u_c` on the reference model's command and corrects it by
    /// the angle encoder with error poles at `s² + 2·0.7·ω_o·s + ω_o²`: a rate far less noisy than
    /// the high-gain observer's (30), whose `θ̇̂` carries 0.3° of quantisation (in `θ̇/ω₀`) on the
    /// rig and would keep the deadband open at rest.
    pub observer_ratio: f64,
    /// The band of reference speed in which the trolleys' Coulomb friction (15) in `f̂_d` does not
    /// follow the sign of `v_rm` \[m/s\]; default 0.005. (15) switches with that sign, and the
    /// regulator's small corrections turn `v_rm` over by micrometres per second: each turn kicked
    /// the trolley with twice the rig's 4.5 N of friction and swung the load by 0.3°. While the
    /// path moves, the friction takes the path's sign unless the reference runs against it faster
    /// than the band. Once the path stands it takes the sign of `v_rm/band + e/friction_error`,
    /// `e = x_rm − x̂` the position error, in proportion to it below 1: see
    /// [`SwingRegulator::friction_error`].
    pub friction_speed: f64,
    /// The position error `e = x_rm − x̂` at which the Coulomb friction in `f̂_d` reaches its
    /// full value in the error's direction once the path stands \[m\]; default 0.01 mm, under a
    /// count of the rig's encoder (in effect the error's sign). A trolley that static friction
    /// holds off a reference at rest is then pushed by the model's friction plus the loop's
    /// feedback, not by the feedback and the integrator alone, which wound up to break it away and
    /// let it overshoot (`crane sweep experiments/sweep.toml --method zvd-mpc`, 1000 runs: 21
    /// runs ended more than 0.3 mm off with `|v_rm|/band` alone, 12 with the error; over-
    /// compensating by 15 % made it 23, the trolleys of little friction then hunting).
    pub friction_error: f64,
    /// Where the regulated reference may go, `[[x_min, x_max], [y_min, y_max]]` \[m\]: near an
    /// end the correction brakes at `accel_limit` so that the reference stops inside, as
    /// [`RestDamping::bounds`]; default unbounded.
    pub bounds: [[f64; 2]; 2],
}

impl Default for SwingRegulator {
    fn default() -> Self {
        SwingRegulator {
            swing_ratio: 1.0,
            swing_zeta: 0.5,
            trolley_ratio: 1.0,
            trolley_zeta: 1.0,
            accel_limit: 0.4,
            deadband: 0.15f64.to_radians(),
            travel_deadband: 0.0,
            bias_time: 2.0,
            observer_ratio: 2.0,
            friction_speed: 0.005,
            friction_error: 1e-5,
            bounds: [[f64::NEG_INFINITY, f64::INFINITY]; 2],
        }
    }
}

impl SwingRegulator {
    /// `[k1, k2, k3, k4]` on a rope of `rope` \[m\] under gravity `g` [m/s²]: [m/s² per m, per
    /// m/s, per rad, per rad/s].
    pub fn gains(&self, rope: f64, g: f64) -> [f64; 4] {
        let w0 = libm::sqrt(g / rope);
        let wt = self.trolley_ratio * w0;
        let ws = self.swing_ratio * w0;
        let (a1, a0) = (2.0 * self.swing_zeta * ws, ws * ws);
        let (b1, b0) = (2.0 * self.trolley_zeta * wt, wt * wt);
        // (s² + a1·s + a0)(s² + b1·s + b0)
        let c3 = a1 + b1;
        let c2 = a0 + b0 + a1 * b1;
        let c1 = a1 * b0 + a0 * b1;
        let c0 = a0 * b0;
        let k1 = c0 * rope / g;
        let k2 = c1 * rope / g;
        [k1, k2, g + rope * (k1 - c2), rope * (k2 - c3)]
    }
}

/// The load's mass from the hoist while it hoists, in place of the believed
/// `m` in the disturbance (12)–(14) once the hoist has both lifted and lowered.
///
/// While the hoist moves, its equation (9) with (14) leaves the load as what the drive holds
/// beyond the model: `r = F_u·u − B·l̇ − f_c(l̇) − M·l̈ = −m·(g − l̈)` (small angles), so each
/// sample gives `m = −r/(g − l̈)`, with `l̇` and `l̈` the reference's (the hoist follows it within
/// a tenth of a millimetre; the observer's `l̇` is no use here: (23) absorbs the very force that is
/// sought into a bias of its velocity through the hoist's large `B`), counted once
/// the reference acceleration has held for `settle` samples (the hoist follows a change of it
/// within the loop's time constant). Coulomb friction and a damping other than
/// Table 1's bias the lifting samples one way and the lowering ones the other; their mean,
/// `m̂ = (m̄_up + m̄_down)/2`, cancels both to first order. A load lighter or heavier than
/// believed then no longer pulls the trolleys by `(m − m̂)·g·θ` through the swing terms of (12)–(13),
/// nor needs the hoist's integrator to hold it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassEstimate {
    /// Smallest hoisting speed of a sample that counts \[m/s\]; default 0.03.
    pub min_speed: f64,
    /// Samples the reference hoisting acceleration must have held before a sample counts \[-\];
    /// default 10 (0.1 s).
    pub settle: u32,
    /// Samples each way before the estimate is used \[-\]; default 20.
    pub samples: u32,
    /// The estimate is kept within `[range[0]·m, range[1]·m]` of the believed mass \[-\];
    /// default `[0.25, 4]`.
    pub range: [f64; 2],
}

impl Default for MassEstimate {
    fn default() -> Self {
        MassEstimate { min_speed: 0.03, settle: 10, samples: 20, range: [0.25, 4.0] }
    }
}

/// The running sums of [`MassEstimate`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MassState {
    /// `Σ m` of the lifting and the lowering samples \[kg\].
    pub sum: [f64; 2],
    /// Their counts.
    pub count: [u32; 2],
    /// The hoist's applied voltage, reference acceleration and reference speed of the last
    /// sample [V, m/s², m/s].
    pub last: [f64; 3],
    /// Samples the reference hoisting acceleration has held.
    pub held: u32,
    /// `m̂` once both ways have their samples \[kg\].
    pub estimate: Option<f64>,
}

/// Integral action on the measured error `e = x_rm − y` of each axis, added to the feedback of
/// (22):
///
/// ```text
/// u_I[k+1] = clamp(u_I[k] + Ts·k1·ω_I·e[k], ±share·u_max),   ω_I = ratio·√(k1·F_u/(M + m))
/// ```
///
/// `√(k1·F_u/(M + m))` is the position loop's natural frequency (15 rad/s on the rig's x axis with
/// Table 3, 6 rad/s on `experiments/gantry.toml`), so the integrator stays below the loop on any
/// crane; `ratio` is scaled down by the loop's damping ratio with the load,
/// `ζ = (k2·F_u + B)/(2·ω_n·(M + m))`, where that is below 1 (0.37 on the gantry's hoist, whose
/// 5 t load outweighs the 800 kg its gains were designed for; the integrator hunts otherwise).
///
/// It removes what the model does not know at rest: Coulomb friction other than (15)'s, viscous
/// damping other than Table 1's (which leaves the trolley lagging when friction catches it), a
/// constant wind. It acts on the measurement, not on the estimate `x̂`, because the observer (23)
/// is biased by the same unknown force. It runs while the axis' reference is nearly at rest
/// (`|v_rm| < speed`: the end of the decelerating zone and the dwells) and starts from zero with
/// every move, whose friction has the other sign; a load other than believed is
/// [`MassEstimate`]'s (a hoist integrator that kept what static friction left it at rest held a
/// 5 t load up for 0.1 s when it had to lower). It holds still while the voltage saturates in the
/// direction it would grow (anti-windup).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegralAction {
    /// `ω_I` over the position loop's natural frequency \[-\]; default 0.5 (`crane sweep
    /// experiments/robust.toml`: 0.2 leaves a p99 final error of 0.6 mm).
    pub ratio: f64,
    /// Largest `|u_I|` as a share of the voltage limit \[-\]; default 0.25 (6 V on the rig: four
    /// times its largest Coulomb friction).
    pub share: f64,
    /// Reference speed below which an axis' integrator runs \[m/s\]; default 0.1.
    pub speed: f64,
}

impl Default for IntegralAction {
    fn default() -> Self {
        IntegralAction { ratio: 0.5, share: 0.25, speed: 0.1 }
    }
}

/// Swing damping where the paper has none: in a dwell and after the last move the reference
/// trolley acceleration gets the correction (39) with a gain scheduled on the rope length,
/// `k = 2ζ·√(g·l)`, which turns the swing equation (10) into `l·θ̈ + k·θ̇ + g·θ = 0` (damping
/// ratio ζ), plus a critically damped pull of the reference back to where the move ended:
///
/// ```text
/// u_c = k·H_θ⁻¹·θ̇ − ω_r²·(x_rm − x_end) − 2·ω_r·v_rm,   |u_c| ≤ a_max
/// ```
///
/// The pull is slower than the pendulum, so the trolley can move to drain the swing and still
/// comes back to the target; the next move starts from the reference wherever it is and section
/// 5's re-plan brings it to that move's target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RestDamping {
    /// ζ, the damping ratio the correction gives the pendulum \[-\]; default 0.5.
    pub zeta: f64,
    /// ω_r of the pull back to the move's end [rad/s]; default 1.5.
    pub restore: f64,
    /// Largest correction acceleration \[m/s²\] (the planner's `a_max`).
    pub accel_limit: f64,
    /// Damp in the decelerating zone too, the reference pulled back to the source's path at
    /// `restore` and never more than [`DECEL_DEVIATION`] off it (section 5's re-plan still brings
    /// that path exactly to the target); default off.
    pub decelerating: bool,
    /// Swing amplitude `√(θ̂² + (θ̇̂/ω)²)` below which an angle is left alone \[rad\]; default
    /// 0.1°, about one count of the rig's angle encoders: below it the estimate is mostly
    /// quantisation, and damping it only walks the trolley off its target.
    pub deadband: f64,
    /// Where the damping may take the trolleys' reference, `[[x_min, x_max], [y_min, y_max]]`
    /// \[m\]: near an end the correction brakes at `accel_limit` so that the reference stops
    /// inside (a large swing damped next to an end stop would otherwise run the trolley into the
    /// supervisor's margin); default unbounded.
    pub bounds: [[f64; 2]; 2],
}

/// How far damping in the decelerating zone may take the reference off the source's path \[m\].
pub const DECEL_DEVIATION: f64 = 0.005;

impl Default for RestDamping {
    fn default() -> Self {
        RestDamping {
            zeta: 0.5,
            restore: 1.5,
            accel_limit: 0.2,
            decelerating: false,
            deadband: 0.1f64.to_radians(),
            bounds: [[f64::NEG_INFINITY, f64::INFINITY]; 2],
        }
    }
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            ts: 0.01,
            params: CraneParams::default(),
            gains: [
                AxisGains { feedback: [12.9e2, 1.1e2], observer: [42.9e-2, 26.5e-2] },
                AxisGains { feedback: [25.9e2, 1.2e2], observer: [41.5e-2, 27.7e-2] },
                AxisGains { feedback: [38.4e2, 1.2e2], observer: [43.5e-2, 29.7e-2] },
            ],
            swing_observer: [1.0, 25.0],
            swing_gain: [0.17, 0.17],
            voltage_limit: [24.0; 3],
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
            ControllerError::Design { what } => {
                write!(f, "{what}: the Riccati equation has no stabilising solution for this crane and these weights")
            }
        }
    }
}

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

/// Signals of one step, for logs.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Telemetry {
    /// `x_rm[k]`: reference positions and velocities `[[x, v_x], [y, v_y], [l, v_l]]`.
    pub reference: [[f64; 2]; 3],
    /// `a_ref[k]` from the planner [m/s²].
    pub accel_ref: [f64; 3],
    /// `a_corr[k]` of (39) [m/s²].
    pub accel_corr: [f64; 2],
    /// `u_c[k]` [m/s²].
    pub command: [f64; 3],
    /// `x̂[k]` of the state observer.
    pub estimate: [[f64; 2]; 3],
    /// `[θ̂, θ̇̂]` of the swing observer per angle, `[[θx, θ̇x], [θy, θ̇y]]`.
    pub swing_estimate: [[f64; 2]; 2],
    /// `f̂_d[k]` \[N\].
    pub disturbance: [f64; 3],
    /// `u_fb[k]` \[V\].
    pub feedback: [f64; 3],
    /// `u_ff[k]` \[V\].
    pub feedforward: [f64; 3],
    /// Voltage before saturation \[V\].
    pub unsaturated: [f64; 3],
    /// Zone.
    pub zone: Zone,
    /// Bit `i` set: measurement channel `i` (`x, y, l, θx, θy`) was rejected this step
    /// (non-finite, implausible or stale); the observers did not use it.
    pub rejected: u8,
}

/// Output of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Output {
    /// Applied motor voltages `[v_x, v_y, v_l]`, within the limits \[V\].
    pub volts: [f64; 3],
    /// Internal signals.
    pub telemetry: Telemetry,
}

/// Plausibility bounds for measurements: beyond these a value is rejected as a sensor fault.
const MAX_POSITION: f64 = 100.0;
const MAX_ANGLE: f64 = 1.2;
const MIN_ROPE: f64 = 1e-3;

/// The controller's state: a plain value.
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
    /// Where the reference stood when the current dwell began `[x, y]` (rest damping only).
    pub anchor: Option<[f64; 2]>,
    /// The reference model driven by the source's commands alone, without any correction: the
    /// path a damping in the decelerating zone pulls the reference back to (kept only where that
    /// damping is on, [`RestDamping::decelerating`]).
    pub path: ReferenceModel,
    /// `u_I` of [`IntegralAction`] per axis \[V\] (0 without it).
    pub integral: [f64; 3],
    /// [`MassEstimate`]'s sums and estimate.
    pub mass: MassState,
    /// [`FrictionEstimate`]'s sums (empty without it).
    pub friction: FrictionState,
    /// `[θ_nom, θ̇_nom]` of x and y, the nominal pendulum's swing on the source's path
    /// ([`SwingRegulator`]; zero without it) [rad, rad/s].
    pub nominal_swing: [[f64; 2]; 2],
    /// The angle encoders' offset as [`SwingRegulator::bias_time`] learns it \[rad\].
    pub angle_bias: [f64; 2],
    /// `[θ̃, θ̇̃]` of x and y, the regulator's swing observer ([`SwingRegulator::observer_ratio`])
    /// [rad, rad/s].
    pub swing_model: [[f64; 2]; 2],
}

/// The controller: gains and models (immutable), then state.
#[derive(Clone, Copy, Debug)]
pub struct Controller {
    // parameters
    config: ControllerConfig,
    models: [AxisModel; 3],
    /// `k1·ω_I·Ts` of [`IntegralAction`] per axis [V per m of error and sample] (0 without it).
    integral_gain: [f64; 3],
    coef: Coefficients,
    // state
    state: ControllerState,
    last: Telemetry,
    /// A correction handed in for the next step in place of the regulator's
    /// ([`Controller::override_correction`]).
    external: Option<[f64; 2]>,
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

impl Controller {
    /// Builds a controller from a validated configuration, at rest at `start = [x, y, l]` \[m\].
    pub fn new(config: ControllerConfig, start: [f64; 3]) -> Result<Self, ControllerError> {
        validate_crane_and_ts(&config)?;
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
            crane_model::params::require_in(
                "controller.swing_gain",
                v,
                0.0,
                100.0,
                "in [0, 100] m/s per rad/s",
            )?;
        }
        for v in config.voltage_limit {
            crane_model::params::require_in(
                "controller.voltage_limit",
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
        check(&config)?;
        let models = axis_models(&config);
        let state = ControllerState {
            estimate: start.map(|p| [p, 0.0]),
            reference: ReferenceModel::at_rest(start, config.ts),
            swing: [[0.0; 2]; 2],
            last_valid: [start[0], start[1], start[2], 0.0, 0.0],
            anchor: None,
            path: ReferenceModel::at_rest(start, config.ts),
            integral: [0.0; 3],
            mass: MassState::default(),
            friction: FrictionState::default(),
            nominal_swing: [[0.0; 2]; 2],
            angle_bias: [0.0; 2],
            swing_model: [[0.0; 2]; 2],
        };
        Ok(Controller {
            coef: Coefficients::from_params(&config.params),
            integral_gain: integral_gains(&config),
            config,
            models,
            state,
            last: Telemetry::default(),
            external: None,
        })
    }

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

    /// What [`SwingRegulator`] feeds back on each trolley axis before its deadband,
    /// `[d, ḋ, φ, φ̇]` [m, m/s, rad, rad/s], for the next step; zero without a regulator.
    pub fn regulator_state(&self) -> [[f64; 4]; 2] {
        if self.config.regulator.is_none() {
            return [[0.0; 4]; 2];
        }
        let (r, p) = (self.state.reference.state(), self.state.path.state());
        core::array::from_fn(|i| {
            let (o, n) = (self.state.swing_model[i], self.state.nominal_swing[i]);
            [r[i][0] - p[i][0], r[i][1] - p[i][1], o[0] - n[0], o[1] - n[1]]
        })
    }

    /// Replaces [`SwingRegulator`]'s correction of the next step by `a` \[m/s²\] (a layer above it
    /// that plans, `zvd-mpc`); still limited to its `accel_limit` and its bounds, ignored in a
    /// stop and without a regulator. `None`: the regulator's own.
    pub fn override_correction(&mut self, a: Option<[f64; 2]>) {
        self.external = a;
    }

    /// The reference model's state `x_rm[k]`, `[[x, v_x], [y, v_y], [l, v_l]]`.
    pub fn reference(&self) -> Reference {
        self.state.reference.state()
    }

    /// Replaces the whole state (for tests and a controlled restart).
    pub fn set_state(&mut self, state: ControllerState) {
        self.state = state;
    }

    /// One sample: measurement `y[k]` and the planner's command → voltages `u[k]`.
    pub fn step(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> Output {
        let volts = self.advance(measurement, command);
        Output { volts, telemetry: self.last }
    }

    /// One sample, the signals kept in [`Controller::telemetry`] only.
    fn advance(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> [f64; 3] {
        let (y, rejected) = sanitize(measurement, &mut self.state.last_valid);
        if let Some(me) = self.config.mass_estimate {
            self.estimate_mass(&me, rejected);
        }
        if let Some(reset) = command.reset {
            if self.config.regulator.is_some() && command.zone != Zone::Stopping {
                // The regulator's offset from the path survives the source's snap.
                let (r, p) = (self.state.reference.state(), self.state.path.state());
                let mut to = reset;
                for i in 0..2 {
                    to[i] = [reset[i][0] + r[i][0] - p[i][0], reset[i][1] + r[i][1] - p[i][1]];
                }
                self.state.reference.reset(to);
            } else {
                self.state.reference.reset(reset);
            }
            if self.tracks_path() {
                self.state.path.reset(reset);
            }
        }
        let cfg = &self.config;
        let theta = [y[3], y[4]];
        let omega = [self.state.swing[0][1], self.state.swing[1][1]];

        // A move waiting to arrive in position is at rest on its path's end.
        let resting = matches!(command.zone, Zone::Dwell | Zone::Idle | Zone::Settling);
        let mut accel_corr = if cfg.swing_control && command.swing_control.contains(&true) {
            let c = swing::correction(cfg.swing_gain, theta, omega);
            [0, 1].map(|i| if command.swing_control[i] { c[i] } else { 0.0 })
        } else {
            [0.0; 2]
        };
        let decelerating = command.zone == Zone::Decelerating;
        match cfg.rest_damping {
            Some(d) if resting || (decelerating && d.decelerating) => {
                let r = self.state.reference.state();
                // At rest: back to where the dwell began. Decelerating: back to the source's path.
                let target = if resting {
                    let anchor = *self.state.anchor.get_or_insert([r[0][0], r[1][0]]);
                    [[anchor[0], 0.0], [anchor[1], 0.0]]
                } else {
                    self.state.anchor = None;
                    let p = self.state.path.state();
                    [p[0], p[1]]
                };
                let rope = y[2].max(MIN_ROPE);
                let k = 2.0 * d.zeta * libm::sqrt(self.coef.gravity * rope);
                let mut c = swing::correction([k; 2], theta, omega);
                let w0 = libm::sqrt(self.coef.gravity / rope);
                for j in 0..2 {
                    let amplitude = swing_amplitude(theta[j], omega[j], w0);
                    if amplitude.is_nan() || amplitude <= d.deadband {
                        c[j] = 0.0;
                    }
                }
                let w = d.restore;
                for i in 0..2 {
                    let dev = r[i][0] - target[i][0];
                    if !resting {
                        // Off the path, the damping fades out by DECEL_DEVIATION: the reference
                        // must be back near the path when section 5 snaps it to the target.
                        c[i] *= (1.0 - libm::fabs(dev) / DECEL_DEVIATION).max(0.0);
                    }
                    let pull = -w * w * dev - 2.0 * w * (r[i][1] - target[i][1]);
                    accel_corr[i] = bounded_correction(c[i] + pull, r[i], d.accel_limit, d.bounds[i], cfg.ts);
                }
            }
            _ => self.state.anchor = None,
        }
        let accel_ref = command.accel.map(|a| if a.is_finite() { a } else { 0.0 });
        if let Some(reg) = cfg.regulator {
            let rope = y[2].max(MIN_ROPE);
            let g = self.coef.gravity;
            let hoisting = self.state.reference.state()[2][1];
            if command.zone == Zone::Stopping {
                accel_corr = [0.0; 2];
                // A stop brakes the reference, not the path: the path follows it, or a path still
                // moving would carry the friction feedforward's sign on at rest and, behind an
                // encoder that froze unnoticed, creep the trolley off (found by the random faults
                // on zvd-mpc: 7 mm/s on y after a stop for a frozen hoist).
                self.state.path.reset(self.state.reference.state());
            } else {
                let k = reg.gains(rope, g);
                let r = self.state.reference.state();
                let w0 = libm::sqrt(g / rope);
                let states = self.regulator_state();
                let travelling = matches!(command.zone, Zone::Accelerating | Zone::ConstantVelocity);
                let db = if travelling { reg.travel_deadband } else { reg.deadband };
                for (i, mut s) in states.into_iter().enumerate() {
                    let amplitude = swing_amplitude(s[2], s[3], w0);
                    if amplitude.is_nan() || amplitude <= db {
                        (s[2], s[3]) = (0.0, 0.0);
                    } else {
                        // The excess over the deadband.
                        let excess = 1.0 - db / amplitude;
                        (s[2], s[3]) = (s[2] * excess, s[3] * excess);
                    }
                    let a = match self.external {
                        Some(e) => e[i],
                        None => -(k[0] * s[0] + k[1] * s[1] + k[2] * s[2] + k[3] * s[3]),
                    };
                    accel_corr[i] = bounded_correction(a, r[i], reg.accel_limit, reg.bounds[i], cfg.ts);
                }
            }
            self.external = None;
            // The regulator's swing observer on the command u_c = a_ref + a (semi-implicit Euler).
            let wo = reg.observer_ratio * libm::sqrt(g / rope);
            let gain = [2.0 * 0.7 * wo, wo * wo - g / rope];
            for i in 0..2 {
                let x = self.state.swing_model[i];
                let nu = if rejected & (1 << (3 + i)) == 0 {
                    y[3 + i] - self.state.angle_bias[i] - x[0]
                } else {
                    0.0
                };
                let pendulum = Pendulum { rope, hoisting, gravity: g, ts: cfg.ts };
                let next = pendulum.step(x, accel_ref[i] + accel_corr[i], [gain[0] * nu, gain[1] * nu]);
                self.state.swing_model[i] =
                    if next[0].is_finite() && next[1].is_finite() { next } else { [y[3 + i], 0.0] };
            }
            // The nominal pendulum on the path: l·θ̈ + 2·l̇·θ̇ + g·θ = −a_ref (semi-implicit Euler);
            // at rest on the path, where the shaper has left it still, none.
            for i in 0..2 {
                if resting {
                    self.state.nominal_swing[i] = [0.0; 2];
                    let b = &mut self.state.angle_bias[i];
                    let next = *b + (theta[i] - *b) * (cfg.ts / reg.bias_time.max(cfg.ts));
                    if next.is_finite() {
                        *b = next;
                    }
                    continue;
                }
                let pendulum = Pendulum { rope, hoisting, gravity: g, ts: cfg.ts };
                let next = pendulum.step(self.state.nominal_swing[i], accel_ref[i], [0.0; 2]);
                self.state.nominal_swing[i] =
                    if next[0].is_finite() && next[1].is_finite() { next } else { [0.0; 2] };
            }
        }
        let uc = [accel_ref[0] + accel_corr[0], accel_ref[1] + accel_corr[1], accel_ref[2]];

        let xrm = self.state.reference.state();
        let mut coef = match self.state.mass.estimate {
            Some(m) => Coefficients { load_mass: m, ..self.coef },
            None => self.coef,
        };
        if cfg.friction_estimate.is_some() {
            for (i, s) in self.state.friction.scales().into_iter().enumerate() {
                coef.coulomb_pos[i] *= s;
                coef.coulomb_neg[i] *= s;
            }
        }
        let input = DisturbanceInput {
            accel: uc,
            velocity: [xrm[0][1], xrm[1][1], xrm[2][1]],
            rope: y[2],
            theta,
            omega,
        };
        // The load terms apart: the friction estimate takes them.
        let load = load_terms(&coef, &input);
        let mut fd = with_friction(&coef, load, input.velocity);
        if let Some(reg) = cfg.regulator {
            let path = self.state.path.state();
            for (i, f) in fd.iter_mut().enumerate().take(2) {
                // Not in a stop: behind an encoder that froze unnoticed, the error's friction
                // would push the trolley off at a creep (as the integrator would).
                let e = xrm[i][0] - self.state.estimate[i][0];
                let window = if command.zone == Zone::Stopping { 0.0 } else { reg.friction_error };
                let at_rest = RestFriction { band: reg.friction_speed, error: e, window };
                *f += regulated_friction(&coef, i, xrm[i][1], path[i][1], &at_rest)
                    - coulomb(&coef, i, xrm[i][1]);
            }
        }
        let mut volts = [0.0; 3];
        let mut feedback = [0.0; 3];
        let mut feedforward = [0.0; 3];
        let mut unsaturated = [0.0; 3];
        for i in 0..3 {
            let m = &self.models[i];
            let k = cfg.gains[i].feedback;
            let xh = self.state.estimate[i];
            feedback[i] = k[0] * (xrm[i][0] - xh[0]) + k[1] * (xrm[i][1] - xh[1]) + self.state.integral[i];
            if cfg.feedforward {
                // (27)–(28): Φ_ff·x_rm + Γ_ff·u_c + Λ_ff·f̂_d.
                feedforward[i] = (1.0 - m.a1) / m.b1 * xrm[i][1] + m.ts / m.b1 * uc[i] + m.bd1 / m.b1 * fd[i];
            }
            unsaturated[i] = feedback[i] + feedforward[i];
            let lim = cfg.voltage_limit[i];
            volts[i] = if unsaturated[i].is_finite() { unsaturated[i].clamp(-lim, lim) } else { 0.0 };
        }

        if let Some(fe) = cfg.friction_estimate {
            let now = [0, 1].map(|i| crate::friction::Sample {
                x: y[i],
                u: volts[i],
                load: load[i],
                v_ref: xrm[i][1],
                v_est: self.state.estimate[i][1],
                valid: rejected & (1 << i) == 0 && command.zone != Zone::Stopping,
            });
            self.state.friction.step(&fe, &self.models, &self.coef, now);
        }
        let held = &mut self.state.mass.held;
        *held = if libm::fabs(uc[2] - self.state.mass.last[1]) < 1e-9 { held.saturating_add(1) } else { 0 };
        self.state.mass.last = [volts[2], uc[2], xrm[2][1]];
        if let Some(ia) = cfg.integral {
            for i in 0..3 {
                let lim = ia.share * cfg.voltage_limit[i];
                let running = libm::fabs(xrm[i][1]) < ia.speed;
                let e = xrm[i][0] - y[i];
                let grow = self.integral_gain[i] * e;
                let saturated = (volts[i] >= cfg.voltage_limit[i] && grow > 0.0)
                    || (volts[i] <= -cfg.voltage_limit[i] && grow < 0.0);
                // A stop holds the integrator: an encoder that froze unnoticed (its reference at
                // rest, nothing to show it) would have it wind the trolley off at a creep.
                let stopping = command.zone == Zone::Stopping;
                let next = if !running {
                    0.0
                } else if saturated || stopping || rejected & (1 << i) != 0 {
                    self.state.integral[i]
                } else {
                    (self.state.integral[i] + grow).clamp(-lim, lim)
                };
                self.state.integral[i] = if next.is_finite() { next } else { 0.0 };
            }
        }

        // Observer (23), reference model (24)–(25), swing observer (29).
        let estimate = self.state.estimate;
        for i in 0..3 {
            let m = &self.models[i];
            let l = cfg.gains[i].observer;
            let xh = estimate[i];
            // A rejected channel brings no information: the observer predicts only.
            let innovation = if rejected & (1 << i) == 0 { y[i] - xh[0] } else { 0.0 };
            let next = m.step(xh, volts[i], fd[i]);
            let next = [next[0] + l[0] * innovation, next[1] + l[1] * innovation];
            self.state.estimate[i] =
                if next[0].is_finite() && next[1].is_finite() { next } else { [y[i], 0.0] };
        }
        self.state.reference.step(uc);
        if self.tracks_path() {
            self.state.path.step(accel_ref);
        }
        let swing_estimate = self.state.swing;
        for j in 0..2 {
            if rejected & (1 << (3 + j)) != 0 {
                // No new angle: hold the estimate rather than integrate a stale rate.
                continue;
            }
            let next = swing::observer_step(self.state.swing[j], y[3 + j], cfg.swing_observer, cfg.ts);
            self.state.swing[j] =
                if next[0].is_finite() && next[1].is_finite() { next } else { [y[3 + j], 0.0] };
        }

        self.last = Telemetry {
            reference: xrm,
            accel_ref,
            accel_corr,
            command: uc,
            estimate,
            swing_estimate,
            disturbance: fd,
            feedback,
            feedforward,
            unsaturated,
            zone: command.zone,
            rejected,
        };
        volts
    }

    /// One sample of [`MassEstimate`]: the hoist's last voltage against its model at the
    /// reference's speed and acceleration, counted when that acceleration has held and the hoist
    /// encoder is trusted.
    fn estimate_mass(&mut self, me: &MassEstimate, rejected: u8) {
        let c = &self.coef;
        let [u, a, v] = self.state.mass.last;
        if rejected & (1 << 2) != 0 || libm::fabs(v) < me.min_speed || self.state.mass.held < me.settle {
            return;
        }
        let r = c.force_per_volt[2] * u - c.damping[2] * v - coulomb(c, 2, v) - c.mass[2] * a;
        let m = -r / (c.gravity - a);
        if !m.is_finite() {
            return;
        }
        let way = if v < 0.0 { 0 } else { 1 };
        let st = &mut self.state.mass;
        st.sum[way] += m;
        st.count[way] = st.count[way].saturating_add(1);
        if st.count.iter().all(|&n| n >= me.samples) {
            let mean = 0.5 * (st.sum[0] / st.count[0] as f64 + st.sum[1] / st.count[1] as f64);
            let believed = c.load_mass;
            st.estimate = Some(mean.clamp(me.range[0] * believed, me.range[1] * believed));
        }
    }

    /// The load mass in use for `f̂_d` \[kg\]: [`MassEstimate`]'s once known, else the believed.
    pub fn load_mass(&self) -> f64 {
        self.state.mass.estimate.unwrap_or(self.coef.load_mass)
    }

    /// Whether the source's uncorrected path is kept: only for damping in the decelerating zone,
    /// the one thing that reads it.
    fn tracks_path(&self) -> bool {
        self.config.rest_damping.is_some_and(|d| d.decelerating) || self.config.regulator.is_some()
    }

    /// The signals of the last step.
    pub fn telemetry(&self) -> &Telemetry {
        &self.last
    }
}

/// `√(θ² + (θ̇/ω₀)²)`, the amplitude of a swing at angle `angle` and rate `rate` on a pendulum of
/// angular frequency `w0` \[rad\].
fn swing_amplitude(angle: f64, rate: f64, w0: f64) -> f64 {
    libm::sqrt(angle * angle + (rate / w0) * (rate / w0))
}

/// A correction `a` of the trolley reference `r = [x, v]` within `±limit` \[m/s²\], braking at the
/// limit where braking from here would no longer stop the reference inside `bounds = [lo, hi]`
/// \[m\] ([`crate::reference::stopping_point`]); 0 if not finite.
fn bounded_correction(a: f64, r: [f64; 2], limit: f64, bounds: [f64; 2], ts: f64) -> f64 {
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

/// The small-angle pendulum `l·θ̈ + 2·l̇·θ̇ + g·θ = −a` of [`SwingRegulator`]'s nominal swing and
/// observer, one sample by semi-implicit Euler.
struct Pendulum {
    rope: f64,
    hoisting: f64,
    gravity: f64,
    ts: f64,
}

impl Pendulum {
    /// `[θ, θ̇]` one sample on under the trolley acceleration `accel` \[m/s²\], plus the
    /// observer's correction `[Δθ, Δθ̇]` per second (zero for the nominal swing).
    fn step(&self, x: [f64; 2], accel: f64, correction: [f64; 2]) -> [f64; 2] {
        let [th, w] = x;
        let acc = (-accel - 2.0 * self.hoisting * w - self.gravity * th) / self.rope;
        let w1 = w + self.ts * (acc + correction[1]);
        [th + self.ts * (w1 + correction[0]), w1]
    }
}

/// What [`regulated_friction`] needs beyond the speeds: the speed band \[m/s\], the position
/// error `x_rm − x̂` and its window \[m\] ([`SwingRegulator::friction_speed`],
/// [`SwingRegulator::friction_error`]).
struct RestFriction {
    band: f64,
    error: f64,
    window: f64,
}

/// The Coulomb friction (15) in `f̂_d` under a [`SwingRegulator`], for a reference at `v` and
/// its path at `v_path` [m/s]: the path's sign while the path moves and the reference moves with
/// it or nearly stands (`|v| < band`), so that the regulator's small corrections do not turn the
/// friction over as the path slows to its target; once the path stands and `|v| < band`, the sign
/// of `s = v/band + e/window` in proportion to `|s|` below 1, so that a trolley held off its
/// reference by static friction is pushed towards it.
fn regulated_friction(c: &Coefficients, i: usize, v: f64, v_path: f64, rest: &RestFriction) -> f64 {
    let band = rest.band;
    if v_path != 0.0 && (v * v_path > 0.0 || libm::fabs(v) < band) {
        coulomb(c, i, v_path)
    } else if v_path == 0.0 && libm::fabs(v) < band {
        let s = v / band + if rest.window > 0.0 { rest.error / rest.window } else { 0.0 };
        let s = if s.is_finite() { s } else { 0.0 };
        coulomb(c, i, s) * libm::fabs(s).min(1.0)
    } else {
        coulomb(c, i, v)
    }
}

/// `k1·ω_I·Ts` per axis for [`IntegralAction`], 0 without it or where `k1 ≤ 0`.
fn integral_gains(config: &ControllerConfig) -> [f64; 3] {
    let Some(ia) = config.integral else { return [0.0; 3] };
    let p = &config.params;
    core::array::from_fn(|i| {
        let a = [&p.x, &p.y, &p.l][i];
        let k1 = config.gains[i].feedback[0];
        let moving = a.effective_mass() + p.load_mass;
        let w2 = k1 * a.force_per_volt() / moving;
        // The loop's damping ratio with the load: a lightly damped loop (a hoist whose load
        // outweighs its drum, designed for the drum) gets a slower integrator, or it hunts.
        let zeta = (config.gains[i].feedback[1] * a.force_per_volt() + a.effective_damping())
            / (2.0 * libm::sqrt(w2) * moving);
        if w2 > 0.0 && w2.is_finite() && zeta > 0.0 {
            k1 * ia.ratio * zeta.min(1.0) * libm::sqrt(w2) * config.ts
        } else {
            0.0
        }
    })
}

/// Valid measurement channels update `last_valid`; the others (non-finite, absurd, or flagged
/// stale) keep the last valid value and are reported in the returned mask.
pub(crate) fn sanitize(m: &Measurement, last_valid: &mut [f64; 5]) -> ([f64; 5], u8) {
    let raw = m.to_array();
    let mut rejected = 0u8;
    for (i, v) in raw.iter().enumerate() {
        let ok = m.stale & (1 << i) == 0
            && v.is_finite()
            && match i {
                0 | 1 => libm::fabs(*v) <= MAX_POSITION,
                2 => *v >= MIN_ROPE && *v <= MAX_POSITION,
                _ => libm::fabs(*v) <= MAX_ANGLE,
            };
        if ok {
            last_valid[i] = *v;
        } else {
            rejected |= 1 << i;
        }
    }
    (*last_valid, rejected)
}

impl ControlMethod for Controller {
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
        self.state = ControllerState {
            estimate: at.map(|p| [p, 0.0]),
            reference: ReferenceModel::at_rest(at, self.config.ts),
            swing: [[0.0; 2]; 2],
            last_valid: [at[0], at[1], at[2], 0.0, 0.0],
            anchor: None,
            path: ReferenceModel::at_rest(at, self.config.ts),
            integral: [0.0; 3],
            mass: self.state.mass,
            friction: self.state.friction,
            nominal_swing: [[0.0; 2]; 2],
            angle_bias: self.state.angle_bias,
            swing_model: [[0.0; 2]; 2],
        };
        self.last = Telemetry::default();
    }
}

impl Signals for Controller {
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
            visit_each(f, &REGULATOR[0], [r[0][0] - p[0][0], r[1][0] - p[1][0]]);
            visit_each(f, &REGULATOR[1], self.state.nominal_swing.map(|n| n[0]));
            visit_each(f, &REGULATOR[2], self.state.swing_model.map(|n| n[0]));
        }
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

const REFERENCE: [[Signal; 3]; 2] = [
    [
        Signal::new("x_ref", "m", "reference position x_rm (24)"),
        Signal::new("y_ref", "m", "reference position y_rm (24)"),
        Signal::new("l_ref", "m", "reference rope length l_rm (24)"),
    ],
    [
        Signal::new("vx_ref", "m/s", "reference velocity (24)"),
        Signal::new("vy_ref", "m/s", "reference velocity (24)"),
        Signal::new("vl_ref", "m/s", "reference hoisting velocity (24)"),
    ],
];
const ACCEL_REF: [Signal; 3] = [
    Signal::new("ax_ref", "m/s^2", "planned acceleration a_ref"),
    Signal::new("ay_ref", "m/s^2", "planned acceleration a_ref"),
    Signal::new("al_ref", "m/s^2", "planned hoisting acceleration a_ref"),
];
const ACCEL_CORR: [Signal; 2] = [
    Signal::new("ax_corr", "m/s^2", "swing-control correction a_corr (39)"),
    Signal::new("ay_corr", "m/s^2", "swing-control correction a_corr (39)"),
];
const COMMAND: [Signal; 3] = [
    Signal::new("ax_cmd", "m/s^2", "reference-model command u_c = a_ref + a_corr (24)"),
    Signal::new("ay_cmd", "m/s^2", "reference-model command u_c = a_ref + a_corr (24)"),
    Signal::new("al_cmd", "m/s^2", "reference-model command u_c (24)"),
];
const SWING_ESTIMATE: [[Signal; 2]; 2] = [
    [
        Signal::new("theta_x_hat", "rad", "swing observer estimate (29)"),
        Signal::new("theta_y_hat", "rad", "swing observer estimate (29)"),
    ],
    [
        Signal::new("omega_x_hat", "rad/s", "swing-rate estimate (29)"),
        Signal::new("omega_y_hat", "rad/s", "swing-rate estimate (29)"),
    ],
];
const ESTIMATE: [[Signal; 3]; 2] = [
    [
        Signal::new("x_hat", "m", "state observer estimate (23)"),
        Signal::new("y_hat", "m", "state observer estimate (23)"),
        Signal::new("l_hat", "m", "state observer estimate (23)"),
    ],
    [
        Signal::new("vx_hat", "m/s", "state observer estimate (23)"),
        Signal::new("vy_hat", "m/s", "state observer estimate (23)"),
        Signal::new("vl_hat", "m/s", "state observer estimate (23)"),
    ],
];
const DISTURBANCE: [Signal; 3] = [
    Signal::new("fd_x", "N", "computed load disturbance f_d (12)-(15), Table 1 units"),
    Signal::new("fd_y", "N", "computed load disturbance f_d (12)-(15), Table 1 units"),
    Signal::new("fd_l", "N", "computed load disturbance f_d (12)-(15), Table 1 units"),
];
const FEEDBACK: [Signal; 3] = [
    Signal::new(
        "u_fb_x",
        "V",
        "state feedback K(x_rm - x_hat) (22), plus u_I where the method has integral action",
    ),
    Signal::new(
        "u_fb_y",
        "V",
        "state feedback K(x_rm - x_hat) (22), plus u_I where the method has integral action",
    ),
    Signal::new(
        "u_fb_l",
        "V",
        "state feedback K(x_rm - x_hat) (22), plus u_I where the method has integral action",
    ),
];
const FEEDFORWARD: [Signal; 3] = [
    Signal::new("u_ff_x", "V", "computed-torque feedforward (27)"),
    Signal::new("u_ff_y", "V", "computed-torque feedforward (27)"),
    Signal::new("u_ff_l", "V", "computed-torque feedforward (27)"),
];
const UNSATURATED: [Signal; 3] = [
    Signal::new("u_unsat_x", "V", "voltage before the limit (22)"),
    Signal::new("u_unsat_y", "V", "voltage before the limit (22)"),
    Signal::new("u_unsat_l", "V", "voltage before the limit (22)"),
];
const REJECTED: Signal =
    Signal::new("rejected", "-", "bit mask of channels x, y, l, theta_x, theta_y the observers did not use");

impl Signals for Telemetry {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        for (j, s) in REFERENCE.iter().enumerate() {
            visit_each(f, s, self.reference.map(|r| r[j]));
        }
        visit_each(f, &ACCEL_REF, self.accel_ref);
        visit_each(f, &ACCEL_CORR, self.accel_corr);
        visit_each(f, &COMMAND, self.command);
        for (j, s) in SWING_ESTIMATE.iter().enumerate() {
            visit_each(f, s, self.swing_estimate.map(|r| r[j]));
        }
        for (j, s) in ESTIMATE.iter().enumerate() {
            visit_each(f, s, self.estimate.map(|r| r[j]));
        }
        visit_each(f, &DISTURBANCE, self.disturbance);
        visit_each(f, &FEEDBACK, self.feedback);
        visit_each(f, &FEEDFORWARD, self.feedforward);
        visit_each(f, &UNSATURATED, self.unsaturated);
        f(&REJECTED, Value::Int(self.rejected as i64));
    }
}
