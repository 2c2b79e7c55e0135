//! Fault detection and the controlled stop: what stands between a control method and a broken
//! encoder, a loose cable or a dead motor.
//!
//! Every sample the supervisor checks the raw measurements before the method sees them:
//!
//! - a non-finite value (NaN, ±∞),
//! - a jump no axis can make in one sample (`|Δy| > v_phys·Ts` plus two counts),
//! - a swing beyond a configurable limit,
//! - a position outside the workspace,
//! - a channel that stays frozen where the physics says it must change: a position while its
//!   reference moves or while its drive's voltage must move it; a swing angle while its own
//!   trolley axis (x for `θx`, y for `θy`) moves with an acceleration that cannot hold the
//!   pendulum still at the angle read (a still pendulum needs `ẍ = −g·tan θ`; an angle that stays
//!   constant because nothing excites it is not frozen),
//! - a channel whose samples are lost for too long,
//! - an axis that does not follow its command (reference minus measurement beyond a bound for a
//!   while),
//! - a reference that would reach the end of the workspace or the rope range before it can stop.
//!
//! The supervisor wraps any [`ControlMethod`] and any [`ReferenceSource`]. On the first fault it
//! latches a [`Fault`] and performs a controlled stop: load-swing control off, each reference
//! decelerates to rest within `a_max` (the hoist within its own limit) and is then held, so the
//! feedback and the gravity feedforward keep the load. The checks go on during the stop: every
//! channel that fails one is distrusted from then on (marked stale, so the observers stop using
//! it), not only the first. An axis whose own encoder is distrusted, or that does not follow,
//! cannot be held in closed loop; it falls back to a safe open-loop action: the trolley motors off
//! (0 V; the drive's back-EMF damping stops the trolley within about `v·J_e/B_e`) and the hoist at
//! the voltage that holds the load's weight. The stop is complete when every reference is at rest
//! and every closed-loop axis is measured at rest; axes in open loop are reported as such. Only
//! [`Supervisor::reset`] clears a fault. A drift slower than the jump bound cannot be told from
//! motion by these measurements alone and is not detected.

use crane_model::params::{require_in, ParamError};
use crane_model::{CraneParams, Workspace};

use crate::disturbance::hoist_load;
use crate::measurement::Measurement;

pub use crate::fault::{Fault, FaultKind, StopState, CHANNELS};

use crate::method::{Control, ControlMethod, StepOutput};
use crate::planner::Limits;
use crate::reference::{brake, stopping_point, Reference, ReferenceModel, ReferenceSource, Zone};
use crate::signals::{visit_absent, Signal, Value};

/// What the supervisor believes of an axis's drive, in force units (reading notes §2), to tell
/// whether the command it was given must have moved it. The frozen check allows a crane other than
/// believed by [`CraneSpread`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AxisDrive {
    /// `K_e/(r_g·R_p)` \[N/V\] (or N per the drive's unit); 0 switches the check off.
    pub force_per_volt: f64,
    /// `B_e/(r_g·R_p)` \[N·s/m\].
    pub damping: f64,
    /// `J_e/(r_g·R_p)`, the axis without the load \[kg\].
    pub mass: f64,
    /// The larger of the Coulomb forces `α1/(r_g·R_p)`, `α2/(r_g·R_p)` \[N\].
    pub coulomb: f64,
    /// The smaller of them \[N\].
    pub coulomb_min: f64,
    /// How much of the load's weight `m·g` acts on the axis in its positive direction: 1 on the
    /// hoist (the weight pulls the rope out), 0 on a trolley \[-\].
    pub weight_share: f64,
    /// How much of `m·g·tan θ` the rope puts on the axis: 1 on a trolley (what holds a gantry's
    /// bridge back when its 5 t load swings), 0 on the hoist \[-\].
    pub swing_share: f64,
}

/// The cranes the frozen check must take for healthy: each axis's Coulomb friction, viscous damping
/// and the load may be other than believed within these factors, all at once. Friction drifts
/// with temperature, wear and dirt on the rails; a load is rarely weighed before it is lifted.
///
/// The drive model behind the check is the *least* motion any crane within the spread could
/// make under the commands given (the heaviest friction, damping and mass, the static load that
/// opposes the motion tested), so that no crane within it is taken for a frozen encoder; the price
/// is that a command within the spread's dead band can move an axis behind a frozen encoder
/// unnoticed, which the stop's hold ([`Supervisor`]) and the methods' integrators, which do not wind
/// on a reading that stays put, keep from moving it far.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CraneSpread {
    /// Least and largest Coulomb friction, times the believed \[-\]; default `[0.5, 2.5]`.
    pub friction: [f64; 2],
    /// Largest viscous damping, times the believed \[-\]; default 1.5.
    pub damping: f64,
    /// Lightest and heaviest load, times the believed mass (or, by a quarter either way, the mass
    /// the method has weighed: [`ControlMethod::load_mass_estimate`]) \[-\]; default `[0.25, 2.5]`.
    pub load: [f64; 2],
}

impl Default for CraneSpread {
    fn default() -> Self {
        CraneSpread { friction: [0.5, 2.5], damping: 1.5, load: [0.25, 2.5] }
    }
}

/// A weighed load is known within this factor either way \[-\] (the hoist's estimate on cranes of
/// the spread: `docs/design-notes.md`).
const WEIGHED_SPREAD: f64 = 1.25;

/// The least motion of one axis under its commands, for one value of the static force on it.
#[derive(Clone, Copy, Debug, PartialEq)]
struct LeastMotion {
    /// Force per unit of command \[N/unit\].
    gain: f64,
    /// The largest damping \[N·s/m\].
    damping: f64,
    /// The lightest and the heaviest moving mass \[kg\]: the heaviest gains speed the slowest,
    /// the lightest loses it the fastest.
    mass: [f64; 2],
    /// The largest Coulomb friction, opposing the motion also while the axis coasts \[N\].
    friction: f64,
}

impl LeastMotion {
    /// The speed after one sample `ts` \[s\] from speed `v` \[m/s\] with `command` held and the
    /// static force `load` \[N\] on the axis: first-order dynamics with the largest friction
    /// against the motion also while it coasts, so that the model never moves farther than a
    /// healthy axis of the spread (an axis that stops sooner than modelled would look frozen).
    /// Stuck while the net force is below the friction. Of the lightest and the heaviest mass,
    /// the one that leaves the smaller speed: the heaviest while the axis gains speed, the
    /// lightest while it loses it (the heaviest alone coasted on: on the gantry with 2.5 times
    /// its friction, braking at the end of a move, it kept the model tens of mm/s faster than a
    /// trolley that crept at 6 mm/s, and its 10 counts passed between two of the trolley's).
    /// The update is increasing in `v` for either mass, so the model's speed stays below every
    /// crane's of the spread from sample to sample.
    fn next_speed(&self, v: f64, command: f64, load: f64, ts: f64) -> f64 {
        if self.damping <= 0.0 || self.mass[0] <= 0.0 {
            return 0.0;
        }
        let f = self.gain * command + load;
        if v == 0.0 && libm::fabs(f) <= self.friction {
            return 0.0;
        }
        // Semi-implicit in the viscous term (stable for any ts), friction against the motion.
        let direction = if v != 0.0 { libm::copysign(1.0, v) } else { libm::copysign(1.0, f) };
        let step =
            |mass: f64| (v + ts / mass * (f - direction * self.friction)) / (1.0 + ts * self.damping / mass);
        let [light, heavy] = [step(self.mass[0]), step(self.mass[1])];
        let next = if (light - heavy) * direction < 0.0 { light } else { heavy };
        // Friction stops the axis; it does not reverse it.
        if next * direction < 0.0 {
            0.0
        } else {
            next
        }
    }
}

/// The hoist command that holds the load of `p` at rest, `u_l = −r_g·R_p·m·g / K_e` (from (9)
/// and (14) at rest).
fn hoist_hold(p: &CraneParams) -> f64 {
    let l = &p.l;
    -l.gear_ratio * l.pulley_radius * p.load_mass * p.gravity / l.voltage_gain
}

/// Thresholds of the checks. Every one has a unit and a default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorConfig {
    /// The workspace the crane must stay in.
    pub workspace: Workspace,
    /// Deceleration limits of the stop (the planner's).
    pub limits: Limits,
    /// Fastest physically possible axis speeds `[x, y, l]` [m/s]; default `[2·v_max, 2·v_max,
    /// 4·v_hoist_max]`, `[0.6, 0.6, 0.4]` on the lab rig (at 24 V its axes reach about 0.35, 0.35
    /// and 0.14 m/s).
    pub max_speed: [f64; 3],
    /// Fastest physically possible swing rate [rad/s]; default 4.
    pub max_swing_rate: f64,
    /// Largest acceptable swing \[rad\]; default 15°.
    pub swing_limit: f64,
    /// Largest acceptable `|reference − measurement|` per axis \[m\]; default 30 mm or 1 % of the
    /// axis' travel, whichever is larger.
    pub follow_error: [f64; 3],
    /// How long the follow error may exceed its bound \[s\]; default 0.2.
    pub follow_time: f64,
    /// How long a channel may stay frozen where it must change \[s\]; default 0.03 for positions
    /// whose drive the supervisor does not know (`drive`'s `force_per_volt` 0: while
    /// `|v_ref| > 0.02 m/s`, when a healthy encoder changes every few milliseconds; with
    /// coarser encoders twice the time one count takes at 0.02 m/s, 0.1 s at 1 mm) and 1.0
    /// for angles (after their trolley axis changed its acceleration), or on a long rope the
    /// time three angle counts take there, `2·√(6·Δθ·l_max/frozen_accel)` (3.4 s on 14 m).
    pub frozen_time: [f64; 2],
    /// How far a moving reference must also have run away from a position's frozen reading before
    /// the reading counts as frozen, on an axis whose drive the supervisor does not know \[m\];
    /// default 2 mm. A healthy axis held by friction stays
    /// put while its reference creeps away from rest (the paper's loop needs 1.3 mm of error on x
    /// to overcome it), or while its reference comes back toward it; at the speed of a move the
    /// reference is farther than this within the `frozen_time` anyway. At least three counts of
    /// the coarsest position encoder.
    pub frozen_distance: f64,
    /// Largest difference between a trolley axis's commanded acceleration and the one that keeps
    /// its swing angle still at its reading (`−g·tan θ`) [m/s²]; default 0.045, three counts of
    /// the angle encoder (`g·tan(3·2π/4096)`).
    pub frozen_accel: f64,
    /// Gravity \[m/s²\]; default 9.81 (set from the crane by [`SupervisorConfig::with_crane`]).
    pub gravity: f64,
    /// How long samples may be lost in a row \[s\]; default 0.1.
    pub lost_time: f64,
    /// Distance kept from the workspace ends \[m\]; default 10 mm.
    pub margin: f64,
    /// Encoder resolution per channel [m or rad per count], for the jump bound.
    pub resolution: [f64; 5],
    /// Commands of the open-loop fallback per drive `[x, y, l]`, in the drives' units: 0 for the trolleys, the
    /// command that holds the load's weight for the hoist (see [`SupervisorConfig::with_crane`]).
    pub hold_command: [f64; 3],
    /// The drives, for the check that a command moved its axis (off unless set, see
    /// [`SupervisorConfig::with_crane`]).
    pub drive: [AxisDrive; 3],
    /// The load's believed mass \[kg\] (set from the crane by [`SupervisorConfig::with_crane`]).
    pub load_mass: f64,
    /// The cranes other than believed that the frozen check takes for healthy.
    pub spread: CraneSpread,
    /// Encoder counts an axis must have moved, by its drive's command, on the least-moving crane
    /// of the spread, for a reading that did not change to be frozen; default 10.
    pub frozen_counts: f64,
    /// Largest measured speed at which an axis counts as at rest \[m/s\]; default 5 mm/s.
    pub rest_speed: f64,
    /// How long the axes must be at rest before the stop is complete \[s\]; default 0.3.
    pub rest_time: f64,
}

impl SupervisorConfig {
    /// Default distance kept from the workspace ends \[m\].
    pub const DEFAULT_MARGIN: f64 = 0.01;

    /// Defaults for a workspace, limits and encoder resolutions.
    ///
    /// The thresholds that depend on the crane's size follow from it, so that a 20 m gantry gets
    /// no false fault from the lab rig's millimetres, and the lab rig keeps its values: the
    /// fastest plausible speed is twice the planner's `v_max` (four times the hoist's, whose
    /// drive is far faster than its limit); the follow bound is 30 mm or 1 % of the axis' travel,
    /// whichever is larger; a frozen position must be 2 mm or three encoder counts away from its
    /// reference, whichever is larger.
    pub fn new(workspace: Workspace, limits: Limits, resolution: [f64; 5]) -> Self {
        let span = |r: crane_model::Range| {
            let d = r.max - r.min;
            if d.is_finite() {
                d
            } else {
                0.0
            }
        };
        let follow = |r| (0.01 * span(r)).max(0.03);
        let counts = 3.0 * resolution[0].max(resolution[1]).max(resolution[2]);
        // A pendulum of rope l whose trolley's acceleration is off by Δa from the one that keeps
        // its angle still moves by Δa·t²/(2l): three angle counts take √(6·Δθ·l/Δa). Twice that
        // on the longest rope, and never less than the lab's 1 s.
        let frozen_accel = 0.045;
        let l_max = if workspace.l.max.is_finite() { workspace.l.max } else { 0.0 };
        let angle_time = (2.0 * libm::sqrt(6.0 * resolution[3] * l_max / frozen_accel)).max(1.0);
        SupervisorConfig {
            workspace,
            limits,
            max_speed: [2.0 * limits.v_max, 2.0 * limits.v_max, 4.0 * limits.v_hoist_max],
            max_swing_rate: 4.0,
            swing_limit: 15f64.to_radians(),
            follow_error: [follow(workspace.x), follow(workspace.y), follow(workspace.l)],
            follow_time: 0.2,
            // A healthy encoder passes a count every `Δq/0.02 m/s` at the slowest reference
            // speed the check watches: twice that, and the lab's 30 ms at least.
            frozen_time: [(2.0 * counts / 3.0 / 0.02).max(0.03), angle_time],
            frozen_distance: counts.max(0.002),
            frozen_accel,
            gravity: 9.81,
            lost_time: 0.1,
            margin: Self::DEFAULT_MARGIN,
            resolution,
            hold_command: [0.0; 3],
            drive: [AxisDrive::default(); 3],
            load_mass: 0.0,
            spread: CraneSpread::default(),
            frozen_counts: 10.0,
            rest_speed: 0.005,
            rest_time: 0.3,
        }
    }

    /// The fallback's commands limited to the drives' `command_limit`: a hoist that needs
    /// more to hold its load gets what the drive can give (the load then sinks, slowly, against
    /// the hoist's damping; the supervisor reports the axis in open loop).
    pub fn with_command_limit(mut self, command_limit: [f64; 3]) -> Self {
        for (v, lim) in self.hold_command.iter_mut().zip(command_limit) {
            *v = v.clamp(-lim, lim);
        }
        self
    }

    /// The fallback and the drives of a crane: the hoist holds the load's weight,
    /// `u_l = −r_g·R_p·m·g / K_e` (from (9) and (14) at rest), the trolleys are off; and the
    /// drives as believed, which the frozen check widens by [`SupervisorConfig::spread`].
    pub fn with_crane(mut self, p: &CraneParams) -> Self {
        self.hold_command = [0.0, 0.0, hoist_hold(p)];
        self.gravity = p.gravity;
        self.load_mass = p.load_mass;
        for (i, a) in [&p.x, &p.y, &p.l].into_iter().enumerate() {
            let (pos, neg) = (a.coulomb_pos_force(), a.coulomb_neg_force());
            self.drive[i] = AxisDrive {
                force_per_volt: a.force_per_volt(),
                damping: a.effective_damping(),
                mass: a.effective_mass(),
                coulomb: pos.max(neg),
                coulomb_min: pos.min(neg),
                weight_share: if i == 2 { 1.0 } else { 0.0 },
                swing_share: if i < 2 { 1.0 } else { 0.0 },
            };
        }
        self
    }

    /// The same thresholds for the load of `p` (a load cell's reading) instead of the believed
    /// one: the hoist's fallback holds its weight, within `command_limit`; every other
    /// threshold, the file's included, is kept, and the spread stays about the new load.
    pub fn with_load(mut self, p: &CraneParams, command_limit: [f64; 3]) -> Self {
        self.hold_command[2] = hoist_hold(p);
        self.load_mass = p.load_mass;
        self.with_command_limit(command_limit)
    }

    /// Checks every threshold against its one set of bounds; errors name the
    /// `supervisor.<key>` of the experiment file.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.workspace.validate()?;
        for v in self.max_speed {
            require_in("supervisor.max_speed", v, 1e-6, 100.0, "in [1e-6, 100] m/s")?;
        }
        require_in("supervisor.max_swing_rate", self.max_swing_rate, 1e-6, 100.0, "in [1e-6, 100] rad/s")?;
        require_in("supervisor.swing_limit", self.swing_limit, 1e-6, 1.5, "in [1e-6, 1.5] rad")?;
        for v in self.follow_error {
            require_in("supervisor.follow_error", v, 1e-6, 10.0, "in [1e-6, 10] m")?;
        }
        require_in("supervisor.follow_time", self.follow_time, 1e-6, 100.0, "in [1e-6, 100] s")?;
        require_in("supervisor.frozen_distance", self.frozen_distance, 0.0, 1.0, "in [0, 1] m")?;
        for v in self.frozen_time {
            require_in("supervisor.frozen_time", v, 1e-6, 100.0, "in [1e-6, 100] s")?;
        }
        require_in("supervisor.frozen_accel", self.frozen_accel, 0.0, 100.0, "in [0, 100] m/s^2")?;
        require_in("crane.gravity", self.gravity, 0.1, 100.0, "in [0.1, 100] m/s^2")?;
        require_in("supervisor.lost_time", self.lost_time, 1e-6, 100.0, "in [1e-6, 100] s")?;
        require_in("supervisor.margin", self.margin, 1e-6, 1.0, "in [1e-6, 1] m")?;
        for v in self.hold_command {
            require_in("supervisor.hold_command", v, -1e9, 1e9, "in [-1e9, 1e9] (the drive's unit)")?;
        }
        require_in("supervisor.frozen_counts", self.frozen_counts, 1.0, 1e6, "in [1, 1e6] counts")?;
        require_in("crane.load_mass", self.load_mass, 0.0, 1e9, "in [0, 1e9] kg")?;
        let sp = self.spread;
        require_in("supervisor.friction_spread[0]", sp.friction[0], 0.0, 1.0, "in [0, 1]")?;
        require_in("supervisor.friction_spread[1]", sp.friction[1], 1.0, 100.0, "in [1, 100]")?;
        require_in("supervisor.damping_spread", sp.damping, 1.0, 100.0, "in [1, 100]")?;
        require_in("supervisor.load_spread[0]", sp.load[0], 0.0, 1.0, "in [0, 1]")?;
        require_in("supervisor.load_spread[1]", sp.load[1], 1.0, 100.0, "in [1, 100]")?;
        require_in("supervisor.rest_speed", self.rest_speed, 1e-6, 100.0, "in [1e-6, 100] m/s")?;
        require_in("supervisor.rest_time", self.rest_time, 0.0, 100.0, "in [0, 100] s")?;
        for v in self.resolution {
            require_in("sensors.counts_per_rev", v, 0.0, 1.0, "a resolution in [0, 1] m or rad per count")?;
        }
        Ok(())
    }
}

/// The supervisor's state.
#[derive(Clone, Copy, Debug, PartialEq)]
struct State {
    k: u64,
    fault: Option<Fault>,
    /// Channels (bits `x, y, l, θx, θy`) that failed a check: not used from then on.
    distrusted: u8,
    /// Axes (bits `x, y, l`) held by the open-loop fallback.
    open_loop: u8,
    stopped: bool,
    previous: [f64; 5],
    have_previous: bool,
    unchanged: [u32; 5],
    lost: [u32; 5],
    off_track: [u32; 3],
    /// Per angle: its trolley axis's reading changed since the angle's last change.
    axis_moved: [bool; 2],
    /// Per angle: samples the angle has had to change (excited) without changing.
    excited: [u32; 2],
    accel: [f64; 2],
    /// Filtered measured speed per axis [m/s], for the stop's end.
    speed: [f64; 3],
    /// Voltages held over the last sample [V].
    last_command: [f64; 3],
    /// Per axis, with the least and the largest static force: the least-motion model's speed
    /// [m/s] and the travel it predicts since the reading last changed [m].
    model_speed: [[f64; 2]; 3],
    expected_travel: [[f64; 2]; 3],
    /// Per angle: the reading the tangents below are of (NaN before one), and
    /// `[tan θm, tan(θm + count)]`: a count changes far less often than a sample.
    tan_of: [f64; 2],
    tangents: [[f64; 2]; 2],
    /// Samples all closed-loop axes and all references have been at rest.
    at_rest: u32,
    /// Per axis: the command about which the stop holds it once complete ([`Supervisor::hold`]).
    held: [f64; 3],
    /// Per position: its last step between readings \[m\], for [`FaultKind::Overspeed`].
    last_step: [f64; 3],
    /// The hoist's weighing ([`Supervisor::weigh`]): the last reading and raw speed [m, m/s]
    /// (NaN before there are any), the weighed load [kg] and how many samples weighed it.
    weigh_last: [f64; 2],
    weighed: f64,
    weighed_samples: u32,
    /// The reference source ran this sample (its signals are current).
    source_ran: bool,
    /// A stop was asked for ([`Supervisor::request_stop`]), to latch at the next step.
    stop_requested: bool,
}

/// A control method and a reference source with fault handling: one `step` per sample, no heap.
#[derive(Clone, Copy, Debug)]
pub struct Supervisor<M, R> {
    // parameters
    config: SupervisorConfig,
    ts: f64,
    // state
    source: R,
    method: M,
    state: State,
}

const POSITION_FAULTS: [FaultKind; 6] = [
    FaultKind::NonFinite,
    FaultKind::Jump,
    FaultKind::OutsideWorkspace,
    FaultKind::Frozen,
    FaultKind::Lost,
    FaultKind::NotFollowing,
];

impl<M: ControlMethod, R: ReferenceSource> Supervisor<M, R> {
    /// A supervisor around a reference source and a control method sampled every `ts` \[s\].
    pub fn new(config: SupervisorConfig, ts: f64, source: R, method: M) -> Result<Self, ParamError> {
        config.validate()?;
        require_in("simulation.ts", ts, crate::TS_MIN, crate::TS_MAX, crate::TS_ALLOWED)?;
        Ok(Supervisor {
            config,
            ts,
            source,
            method,
            state: State {
                k: 0,
                fault: None,
                distrusted: 0,
                open_loop: 0,
                stopped: false,
                previous: [0.0; 5],
                have_previous: false,
                unchanged: [0; 5],
                lost: [0; 5],
                off_track: [0; 3],
                axis_moved: [false; 2],
                excited: [0; 2],
                accel: [0.0; 2],
                speed: [0.0; 3],
                last_command: [0.0; 3],
                model_speed: [[0.0; 2]; 3],
                expected_travel: [[0.0; 2]; 3],
                tan_of: [f64::NAN; 2],
                tangents: [[0.0; 2]; 2],
                at_rest: 0,
                held: [0.0; 3],
                last_step: [0.0; 3],
                weigh_last: [f64::NAN; 2],
                weighed: config.load_mass,
                weighed_samples: 0,
                source_ran: false,
                stop_requested: false,
            },
        })
    }

    /// The latched fault (the first one).
    pub fn fault(&self) -> Option<Fault> {
        self.state.fault
    }

    /// Which channels are distrusted and which axes are in open loop.
    pub fn stop_state(&self) -> StopState {
        StopState { distrusted: self.state.distrusted, open_loop: self.state.open_loop, newly_distrusted: 0 }
    }

    /// True when the source is done (or abandoned after a fault and the stop is complete).
    pub fn finished(&self) -> bool {
        self.source.finished() || self.state.stopped
    }

    /// The control method.
    pub fn method(&self) -> &M {
        &self.method
    }

    /// The reference source.
    pub fn source(&self) -> &R {
        &self.source
    }

    /// Asks for the controlled stop, as a fault would start it but distrusting nothing
    /// ([`FaultKind::StopRequested`], latched at the next step): the references brake within
    /// their limits and the crane is held at rest. Where a fault is latched already, the stop is
    /// under way and nothing changes.
    pub fn request_stop(&mut self) {
        self.state.stop_requested = true;
    }

    /// Clears a latched fault and the distrust. The plan stays abandoned; the crane holds where it
    /// stopped.
    pub fn reset(&mut self) {
        self.state.fault = None;
        self.state.distrusted = 0;
        self.state.open_loop = 0;
        self.state.off_track = [0; 3];
        self.state.unchanged = [0; 5];
        self.state.excited = [0; 2];
        self.state.lost = [0; 5];
    }

    fn latch(&mut self, kind: FaultKind, channel: usize, value: f64) {
        if self.state.fault.is_none() {
            self.state.fault = Some(Fault { kind, channel, sample: self.state.k, value });
        }
        // A swing beyond its limit, a reference near the end or an axis too fast is no sensor
        // fault.
        if matches!(
            kind,
            FaultKind::SwingLimit
                | FaultKind::WorkspaceLimit
                | FaultKind::Overspeed
                | FaultKind::StopRequested
        ) {
            return;
        }
        self.state.distrusted |= 1 << channel;
        if channel < 3 && POSITION_FAULTS.contains(&kind) {
            self.state.open_loop |= 1 << channel;
        }
    }

    fn trusted(&self, channel: usize) -> bool {
        self.state.distrusted & (1 << channel) == 0
    }

    fn check_measurement(&mut self, m: &Measurement, ts: f64) {
        let c = self.config;
        let y = m.to_array();
        let ws = [c.workspace.x, c.workspace.y, c.workspace.l];
        for i in 0..5 {
            let v = y[i];
            if !self.trusted(i) {
                continue;
            }
            let stale = m.stale & (1 << i) != 0;
            if stale {
                self.state.lost[i] += 1;
                if self.state.lost[i] as f64 * ts > c.lost_time + 1e-9 {
                    self.latch(FaultKind::Lost, i, self.state.lost[i] as f64 * ts);
                }
                continue;
            }
            self.state.lost[i] = 0;
            if !v.is_finite() {
                self.latch(FaultKind::NonFinite, i, v);
                continue;
            }
            if self.state.have_previous && self.state.previous[i].is_finite() {
                let step = v - self.state.previous[i];
                let d = libm::fabs(step);
                let bound =
                    if i < 3 { c.max_speed[i] } else { c.max_swing_rate } * ts + 2.0 * c.resolution[i];
                if d > bound {
                    // A position's step that differs from the one before by less than half the
                    // bound is a motion, continuous in speed (a sensor's jump is a step out of
                    // nowhere, and back): the axis itself too fast.
                    let continuous = i < 3 && libm::fabs(step - self.state.last_step[i]) <= 0.5 * bound;
                    self.latch(if continuous { FaultKind::Overspeed } else { FaultKind::Jump }, i, d);
                }
                if i < 3 {
                    self.state.last_step[i] = step;
                }
                if d == 0.0 {
                    self.state.unchanged[i] = self.state.unchanged[i].saturating_add(1);
                } else {
                    self.state.unchanged[i] = 0;
                    if i >= 3 {
                        self.state.axis_moved[i - 3] = false;
                        self.state.excited[i - 3] = 0;
                    } else if i < 2 {
                        self.state.axis_moved[i] = true;
                    }
                }
                if i < 3 {
                    // First-order filter of the measured speed, time constant 0.1 s.
                    let a = (ts / 0.1).min(1.0);
                    let s = &mut self.state.speed[i];
                    *s += a * ((v - self.state.previous[i]) / ts - *s);
                }
            }
            if i < 3 {
                let r = ws[i];
                if v < r.min - c.margin || v > r.max + c.margin {
                    self.latch(FaultKind::OutsideWorkspace, i, v);
                }
            } else if libm::fabs(v) > c.swing_limit {
                self.latch(FaultKind::SwingLimit, i, v);
            }
        }
        for i in 0..5 {
            if m.stale & (1 << i) == 0 && y[i].is_finite() {
                self.state.previous[i] = y[i];
            }
        }
        self.state.have_previous = true;
    }

    /// The least motion of axis `i` on the cranes of the spread, and the least and the largest
    /// static force on it \[N\]: the load's weight on the hoist, its pull `m·g·tan θ` through the
    /// rope on a trolley at the angle read.
    fn least_motion(&self, i: usize, weighed: Option<f64>) -> (LeastMotion, [f64; 2]) {
        let c = &self.config;
        let d = c.drive[i];
        let sp = c.spread;
        let load = match weighed {
            Some(m) => [m / WEIGHED_SPREAD, m * WEIGHED_SPREAD],
            None => [sp.load[0] * c.load_mass, sp.load[1] * c.load_mass],
        };
        // The swing angle is somewhere within the count its encoder reads, `[θm, θm + count)`:
        // the static force's bounds are over both ends and both loads (one count of angle under 5 t
        // is 75 N, against the gantry trolley's 1 kN of friction at 2.5 times its own).
        let tan = if i < 2 && self.trusted(3 + i) { self.state.tangents[i] } else { [0.0; 2] };
        let per_kg = tan.map(|t| c.gravity * (d.weight_share + d.swing_share * t));
        let forces = [load[0] * per_kg[0], load[0] * per_kg[1], load[1] * per_kg[0], load[1] * per_kg[1]];
        let a = forces.iter().fold(f64::INFINITY, |m, f| m.min(*f));
        let b = forces.iter().fold(f64::NEG_INFINITY, |m, f| m.max(*f));
        let model = LeastMotion {
            gain: d.force_per_volt,
            damping: d.damping * sp.damping,
            // The lightest: on a trolley the trolley alone, whose load acts through the rope's
            // pull, counted above from the angle (a trolley braking at the end of a move under
            // 7.5 t lost its speed as a 12 t bridge, not as the 18 t of bridge and load); on the
            // hoist the drum and the lightest load, which move with the rope.
            mass: [d.mass + d.weight_share * load[0], d.mass + load[1]],
            friction: d.coulomb * sp.friction[1],
        };
        (model, [a, b])
    }

    fn check_frozen(&mut self, m: &Measurement, reference: &Reference, ts: f64) {
        let c = self.config;
        // The load the method has weighed, once it has.
        let weighed = self.method.load_mass_estimate().filter(|m| m.is_finite() && *m > 0.0);
        // The command held over the last sample must have moved a healthy axis: integrate the
        // least motion of the cranes of the spread under it over the samples in which the reading
        // did not change, once with the least static force (does it certainly move forward?) and
        // once with the largest (backward?), and compare with the encoder's resolution. The motion
        // grows with the static force, so a crane of the spread between the two could have held
        // still only if neither bound has moved on.
        for j in 0..2 {
            let a = self.state.previous[3 + j];
            if a.to_bits() != self.state.tan_of[j].to_bits() {
                self.state.tan_of[j] = a;
                self.state.tangents[j] = [libm::tan(a), libm::tan(a + c.resolution[3 + j])];
            }
        }
        for i in 0..3 {
            if c.drive[i].force_per_volt <= 0.0 || !self.trusted(i) || m.stale & (1 << i) != 0 {
                continue;
            }
            let (model, load) = self.least_motion(i, weighed);
            let travel = c.frozen_counts * c.resolution[i];
            for (side, f) in load.into_iter().enumerate() {
                let v = &mut self.state.model_speed[i][side];
                *v = model.next_speed(*v, self.state.last_command[i], f, ts);
                let x = &mut self.state.expected_travel[i][side];
                if self.state.unchanged[i] == 0 {
                    *x = 0.0;
                    continue;
                }
                // One excursion in the direction tested: the model with the least static force
                // testing forward motion, the one with the largest backward. A model moving the
                // other way shows nothing (it is no bound on a crane moving that way: the frozen
                // hoist behind which the paper's loop lowered the load for 4 s in a dwell had its
                // backward model running forward all that time, and the lift that followed was
                // found only after it had unwound that), and a command that changes sign (a law
                // acting on a swing or on friction at rest) starts a new excursion, as it moves a
                // healthy axis back and forth within a count.
                let sign = if side == 0 { 1.0 } else { -1.0 };
                *x = if *v * sign > 0.0 { *x + *v * ts } else { 0.0 };
            }
            let [forward, backward] = self.state.expected_travel[i];
            if forward >= travel || backward <= -travel {
                let x = if forward >= travel { forward } else { backward };
                self.latch(FaultKind::Frozen, i, x);
            }
        }
        for i in 0..5 {
            if !self.trusted(i) {
                continue;
            }
            let must_change = if i < 3 {
                // The drive model above decides where it runs (a reference that runs away from a
                // reading is no evidence on a crane whose friction holds it longer than believed).
                c.drive[i].force_per_volt <= 0.0 && libm::fabs(reference[i][1]) > 0.02
            } else {
                // A still pendulum (θ̇ = θ̈ = 0 in (10)–(11)) needs its trolley to accelerate at
                // `−g·tan θ`. With the angle read constant at θm (true angle in [θm, θm + count)),
                // a trolley axis that moves and is commanded an acceleration more than
                // `frozen_accel` away from that cannot have left the angle put.
                let j = i - 3;
                let still = -c.gravity * libm::tan(self.state.previous[i] + 0.5 * c.resolution[i]);
                self.state.axis_moved[j] && libm::fabs(self.state.accel[j] - still) >= c.frozen_accel
            };
            // Samples the channel has had to change and has not: a position since its reference
            // moves, an angle since its equilibrium moved.
            let waiting = if i < 3 { &mut self.state.unchanged[i] } else { &mut self.state.excited[i - 3] };
            if !must_change {
                *waiting = 0;
                continue;
            }
            if i >= 3 {
                *waiting = waiting.saturating_add(1);
            }
            let waited = *waiting as f64 * ts;
            let limit = if i < 3 { c.frozen_time[0] } else { c.frozen_time[1] };
            // A position must change when its reference runs away from the reading, not when the
            // reference comes back toward a trolley that friction holds short of it.
            let far = i >= 3 || {
                let gap = reference[i][0] - self.state.previous[i];
                gap * reference[i][1] > 0.0 && libm::fabs(gap) > c.frozen_distance
            };
            if waited >= limit && far {
                self.latch(FaultKind::Frozen, i, waited);
            }
        }
    }

    /// Weighs the load from the hoist's motion, sample by sample, where the drive model says it can:
    /// the hoist's equation (9) with (14) at small angles leaves the load as what the drive holds
    /// beyond the model, `m = −(F_u·u − B·l̇ − M·l̈)/(g − l̈)` (`hoist_load`, the formula of
    /// [`crate::controller::MassEstimate`] without the friction) with the command held over the last
    /// sample and the raw speed and acceleration of the reading. A sample counts only while what the
    /// model does not know (the spread's largest friction, and half the damping at this speed) is
    /// less than a tenth of the believed weight: always on the gantry (1 kN of friction under 49 kN),
    /// never on the lab rig (its hoist's friction is nearly the load's weight, and its damping
    /// twenty times it at speed; friction holds its load in the open-loop hold anyway). The mean of
    /// the samples (over the last second once there are more) keeps the encoder's steps out. The
    /// open-loop hoist holds this load once weighed: the believed one hauled a 1.25 t load believed
    /// 5 t into the gantry's upper end stop at 12 m/s, after a fault 6 samples into the run.
    fn weigh(&mut self, m: &Measurement, ts: f64) {
        let c = &self.config;
        let d = c.drive[2];
        let l = m.to_array()[2];
        let fresh = m.stale & 0b100 == 0 && l.is_finite();
        if d.force_per_volt <= 0.0 || c.load_mass <= 0.0 || !self.trusted(2) || !fresh {
            self.state.weigh_last = [f64::NAN; 2];
            return;
        }
        let [last, last_speed] = self.state.weigh_last;
        let v = (l - last) / ts;
        self.state.weigh_last = [l, v];
        let a = (v - last_speed) / ts;
        let unknown = c.spread.friction[1] * d.coulomb + 0.5 * d.damping * libm::fabs(v);
        if !(a.is_finite() && unknown < 0.1 * c.load_mass * c.gravity && self.state.open_loop & 0b100 == 0) {
            return;
        }
        // Not while the load falls at near `g` (the sample divides by `g − l̈`), nor a sample no
        // load of the spread could give.
        if c.gravity - a < 0.5 * c.gravity {
            return;
        }
        // Friction left out: it is the `unknown` above, under a tenth of the weight here.
        let drive = [d.force_per_volt, d.damping, d.mass];
        let sample = hoist_load(drive, c.gravity, self.state.last_command[2], v, a, 0.0);
        let plausible = 0.5 * c.spread.load[0] * c.load_mass..=2.0 * c.spread.load[1] * c.load_mass;
        if plausible.contains(&sample) {
            // The mean of the samples so far, forgetting over a second once there are more.
            self.state.weighed_samples = self.state.weighed_samples.saturating_add(1);
            let alpha = (1.0 / self.state.weighed_samples as f64).max(ts / 1.0).min(1.0);
            self.state.weighed += alpha * (sample - self.state.weighed);
        }
    }

    /// The open-loop command of axis `i`: [`SupervisorConfig::hold_command`], on the hoist scaled
    /// to the load [`Supervisor::weigh`] has weighed once it has 4 samples of it.
    fn fallback(&self, i: usize) -> f64 {
        let c = &self.config;
        if i == 2 && self.state.weighed_samples >= 4 && c.load_mass > 0.0 && self.state.weighed > 0.0 {
            c.hold_command[2] * self.state.weighed / c.load_mass
        } else {
            c.hold_command[i]
        }
    }

    /// The commands about which a complete stop holds the axes, given the commands `u` of the
    /// sample it completed: 0 on a trolley (nothing but a swing pushes it at rest); on the hoist
    /// `u` itself, what held it while it read at rest for [`SupervisorConfig::rest_time`]. (Not the
    /// weight of the load the method has weighed: `zvd` weighed 2.8 kg for 0.8 behind a hoist
    /// motor limited to 10.6 V, and a hold about that lifted a healthy hoist at 8.5 mm/s.)
    fn held_commands(&self, u: [f64; 3]) -> [f64; 3] {
        [0.0, 0.0, u[2]]
    }

    /// The command of axis `i` once the stop is complete: the method's `u` within the least
    /// break-away of the cranes of the spread about [`State::held`], `spread.friction[0]` times the
    /// smaller Coulomb force. No crane of the spread moves from rest on it, and an axis that was
    /// still moving (behind an encoder that froze unnoticed: it read at rest) comes to rest on
    /// its friction. This is what holds the crane whatever was or was not noticed: a method's
    /// feedback, observer and integrators act on readings, and behind a frozen one they can settle
    /// on a command that creeps the axis on within the frozen check's dead band (the paper's
    /// observer did, at 5–9 mm/s). Without a known drive the axis is held at `held` itself.
    fn hold(&self, i: usize, u: f64) -> f64 {
        let d = self.config.drive[i];
        let band = if d.force_per_volt > 0.0 {
            self.config.spread.friction[0] * d.coulomb_min / d.force_per_volt
        } else {
            0.0
        };
        let center = self.state.held[i];
        u.clamp(center - band, center + band)
    }

    fn stop_limits(&self) -> [f64; 3] {
        let lim = self.config.limits;
        [lim.a_max, lim.a_max, lim.a_hoist_max]
    }

    /// Would the reference, braking now at the limit, stop beyond the workspace (less margin)?
    fn check_braking(&mut self, reference: &Reference, ts: f64) {
        let c = self.config;
        let a = self.stop_limits();
        let ws = [c.workspace.x, c.workspace.y, c.workspace.l];
        for i in 0..3 {
            let [p, v] = reference[i];
            let stop = stopping_point(p, v, a[i], ts);
            if (v > 0.0 && stop > ws[i].max - c.margin) || (v < 0.0 && stop < ws[i].min + c.margin) {
                self.latch(FaultKind::WorkspaceLimit, i, stop);
            }
        }
    }

    /// One sample: measurement in, voltages out.
    pub fn step(&mut self, measurement: &Measurement) -> StepOutput {
        let ts = self.ts;
        let had_fault = self.state.fault.is_some();
        let distrusted_before = self.state.distrusted;
        if core::mem::take(&mut self.state.stop_requested) {
            self.latch(FaultKind::StopRequested, 0, f64::NAN);
        }
        self.check_measurement(measurement, ts);
        let reference = self.method.reference();
        self.check_frozen(measurement, &reference, ts);
        self.weigh(measurement, ts);
        let mut m = *measurement;
        let mut progress = Default::default();
        let mut source_ran = false;
        let (stop, references_at_rest) = brake(&reference, self.stop_limits(), ts);
        let mut command = stop;
        if self.state.fault.is_none() && !self.state.stopped {
            let seen = Measurement { stale: m.stale | self.state.distrusted, ..m };
            let p = self.source.next(&reference, &seen);
            source_ran = true;
            self.check_braking(&ReferenceModel::predict(&reference, &p.command, ts), ts);
            if self.state.fault.is_none() {
                command = p.command;
                progress = p.progress;
            }
        }
        // Distrusted channels bring the method no information from now on.
        m.stale |= self.state.distrusted;
        let mut u = self.method.step(&m, &command);
        // Follow check after the step (it uses x_rm[k] and y[k]).
        let y = measurement.to_array();
        for i in 0..3 {
            if !self.trusted(i) {
                continue;
            }
            let e = reference[i][0] - y[i];
            if y[i].is_finite() && libm::fabs(e) > self.config.follow_error[i] {
                self.state.off_track[i] += 1;
                if self.state.off_track[i] as f64 * ts >= self.config.follow_time {
                    self.latch(FaultKind::NotFollowing, i, e);
                }
            } else {
                self.state.off_track[i] = 0;
            }
        }
        // Axes that cannot be held in closed loop: the safe open-loop action, never driven.
        for i in 0..3 {
            if self.state.open_loop & (1 << i) != 0 {
                u[i] = self.fallback(i);
            }
        }
        let stopping = command.zone == Zone::Stopping;
        let closed_at_rest = (0..3)
            .filter(|i| self.state.open_loop & (1 << i) == 0)
            .all(|i| libm::fabs(self.state.speed[i]) <= self.config.rest_speed);
        if had_fault && stopping && references_at_rest && closed_at_rest {
            self.state.at_rest = self.state.at_rest.saturating_add(1);
        } else {
            self.state.at_rest = 0;
        }
        let stop_complete_now =
            !self.state.stopped && self.state.at_rest as f64 * ts >= self.config.rest_time.max(ts) - 1e-12;
        if stop_complete_now {
            self.state.stopped = true;
            self.state.held = self.held_commands(u);
        }
        if self.state.stopped {
            for (i, u) in u.iter_mut().enumerate() {
                if self.state.open_loop & (1 << i) == 0 {
                    *u = self.hold(i, *u);
                }
            }
        }
        self.state.last_command = u;
        self.state.accel = [command.accel[0], command.accel[1]];
        self.state.source_ran = source_ran && !stopping;
        self.state.k += 1;
        StepOutput {
            command: u,
            zone: command.zone,
            reference: Some(ReferenceModel::with_reset(&reference, command.reset)),
            move_index: progress.move_index,
            arrived: progress.arrived,
            replan: progress.replan,
            fault: self.state.fault,
            fault_detected_now: !had_fault && self.state.fault.is_some(),
            stop_complete_now,
            stop: StopState {
                distrusted: self.state.distrusted,
                open_loop: self.state.open_loop,
                newly_distrusted: self.state.distrusted & !distrusted_before,
            },
        }
    }
}

const DISTRUSTED: Signal = Signal::new(
    "distrusted",
    "-",
    "bit mask of channels x, y, l, theta_x, theta_y the supervisor no longer trusts",
);
const OPEN_LOOP: Signal = Signal::new(
    "open_loop",
    "-",
    "bit mask of axes x, y, l held by the open-loop fallback (motor off, hoist holding)",
);

impl<M: ControlMethod, R: ReferenceSource> Control for Supervisor<M, R> {
    fn step(&mut self, measurement: &Measurement) -> StepOutput {
        Supervisor::step(self, measurement)
    }
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        f(&DISTRUSTED, Value::Int(self.state.distrusted as i64));
        f(&OPEN_LOOP, Value::Int(self.state.open_loop as i64));
        if self.state.source_ran {
            self.source.visit(f);
        } else {
            visit_absent(&self.source, f);
        }
        self.method.visit(f);
    }
    fn finished(&self) -> bool {
        Supervisor::finished(self)
    }
    fn request_stop(&mut self) {
        Supervisor::request_stop(self)
    }
    fn set_stick(&mut self, stick: [f64; 3], suppression: bool) {
        self.source.set_stick(stick, suppression)
    }
}
