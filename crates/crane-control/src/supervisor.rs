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

use crate::measurement::Measurement;

pub use crate::fault::{Fault, FaultKind, StopState, CHANNELS};

use crate::method::{Control, ControlMethod, StepOutput};
use crate::planner::Limits;
use crate::reference::{brake, stopping_point, Reference, ReferenceModel, ReferenceSource, Zone};
use crate::signals::{visit_absent, Signal, Value};

/// What the supervisor knows of an axis's drive, in force units (reading notes §2), to tell
/// whether the voltage it was given must have moved it.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AxisDrive {
    /// `K_e/(r_g·R_p)` \[N/V\]; 0 switches the check off.
    pub force_per_volt: f64,
    /// `B_e/(r_g·R_p)` \[N·s/m\].
    pub damping: f64,
    /// `J_e/(r_g·R_p)` \[kg\].
    pub mass: f64,
    /// Static force on the axis in its positive direction (the load's weight on the hoist) \[N\].
    /// Believed exactly, with no allowance for a load heavier or lighter: one hid a frozen hoist
    /// encoder behind which the controller crept the load on at 6–8 mm/s (the reliability test's
    /// frozen `l` during a stop). The check's travel of at least `frozen_distance` covers the late
    /// start of a heavier lift instead, and once the method has weighed the load
    /// ([`ControlMethod::load_mass_estimate`]) the model carries that.
    pub load: f64,
    /// Force the axis can resist at rest: the larger Coulomb force times a safety factor \[N\].
    pub breakaway: f64,
    /// The load's weight `m·g` on a trolley axis, whose horizontal part `m·g·tan θ` the rope puts
    /// on the trolley \[N\] (0 on the hoist). Negligible on the lab rig (0.8 kg on 16 kg of
    /// trolley), it is what holds a gantry's bridge back when its 5 t load swings.
    pub swing_weight: f64,
}

/// How much more Coulomb friction than believed a trolley may have before the frozen check could
/// mistake it, held by that friction, for a frozen encoder \[-\]: the drive model's break-away
/// force is the believed friction times this. A wider allowance hides a frozen encoder behind
/// which the controller creeps a trolley on; a narrower one takes a trolley of more friction for
/// a frozen encoder (what the reliability tests found: `docs/design-notes.md`).
pub const FRICTION_SPREAD: f64 = 1.5;

impl AxisDrive {
    /// The speed after one sample `ts` \[s\] from speed `v` \[m/s\] with `volts` held: the
    /// axis's first-order dynamics with the break-away force as its friction, also while it
    /// coasts, so that the model never moves farther than a healthy axis (an axis that stops
    /// sooner than modelled would look frozen). Stuck while the drive force is below break-away.
    fn next_speed(&self, v: f64, volts: f64, angle: f64, ts: f64) -> f64 {
        if self.damping <= 0.0 || self.mass <= 0.0 {
            return 0.0;
        }
        let f = self.force_per_volt * volts + self.load + self.swing_weight * libm::tan(angle);
        if v == 0.0 && libm::fabs(f) <= self.breakaway {
            return 0.0;
        }
        // Semi-implicit in the viscous term (stable for any ts), friction against the motion.
        let direction = if v != 0.0 { libm::copysign(1.0, v) } else { libm::copysign(1.0, f) };
        let next =
            (v + ts / self.mass * (f - direction * self.breakaway)) / (1.0 + ts * self.damping / self.mass);
        // Friction stops the axis; it does not reverse it.
        if next * direction < 0.0 {
            0.0
        } else {
            next
        }
    }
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
    /// (while `|v_ref| > 0.02 m/s`, when a healthy encoder changes every few milliseconds; with
    /// coarser encoders twice the time one count takes at 0.02 m/s, 0.1 s at 1 mm) and 1.0
    /// for angles (after their trolley axis changed its acceleration), or on a long rope the
    /// time three angle counts take there, `2·√(6·Δθ·l_max/frozen_accel)` (3.4 s on 14 m).
    pub frozen_time: [f64; 2],
    /// How far a moving reference must also have run away from a position's frozen reading before
    /// the reading counts as frozen \[m\]; default 2 mm. A healthy axis held by friction stays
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
    /// The drives, for the check that a voltage moved its axis (off unless set, see
    /// [`SupervisorConfig::with_crane`]).
    pub drive: [AxisDrive; 3],
    /// Encoder counts an axis must have moved, by its drive's voltage, for a reading that did not
    /// change to be frozen; default 10.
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
    /// `u_l = −r_g·R_p·m·g / K_e` (from (9) and (14) at rest), the trolleys are off; an axis must
    /// move when its drive force exceeds [`FRICTION_SPREAD`] times its Coulomb friction (a margin
    /// for friction the controller does not know exactly).
    pub fn with_crane(mut self, p: &CraneParams) -> Self {
        let l = &p.l;
        self.hold_command =
            [0.0, 0.0, -l.gear_ratio * l.pulley_radius * p.load_mass * p.gravity / l.voltage_gain];
        let weight = p.load_mass * p.gravity;
        self.gravity = p.gravity;
        for (i, a) in [&p.x, &p.y, &p.l].into_iter().enumerate() {
            self.drive[i] = AxisDrive {
                force_per_volt: a.force_per_volt(),
                damping: a.effective_damping(),
                mass: a.effective_mass() + p.load_mass,
                load: if i == 2 { weight } else { 0.0 },
                swing_weight: if i < 2 { weight } else { 0.0 },
                breakaway: FRICTION_SPREAD * a.coulomb_pos_force().max(a.coulomb_neg_force()),
            };
        }
        self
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
    /// Per axis: the drive model's speed [m/s] and the travel it predicts since the reading last
    /// changed [m].
    model_speed: [f64; 3],
    expected_travel: [f64; 3],
    /// Samples all closed-loop axes and all references have been at rest.
    at_rest: u32,
    /// The reference source ran this sample (its signals are current).
    source_ran: bool,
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
                model_speed: [0.0; 3],
                expected_travel: [0.0; 3],
                at_rest: 0,
                source_ran: false,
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
        // A swing beyond its limit or a reference near the end is no sensor fault.
        if matches!(kind, FaultKind::SwingLimit | FaultKind::WorkspaceLimit) {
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
                let d = libm::fabs(v - self.state.previous[i]);
                let bound =
                    if i < 3 { c.max_speed[i] } else { c.max_swing_rate } * ts + 2.0 * c.resolution[i];
                if d > bound {
                    self.latch(FaultKind::Jump, i, d);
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

    fn check_frozen(&mut self, m: &Measurement, reference: &Reference, ts: f64) {
        let c = self.config;
        // The hoist carries the load the method has weighed, once it has.
        let weighed = self.method.load_mass_estimate().filter(|m| m.is_finite() && *m > 0.0);
        // The voltage held over the last sample must have moved a healthy axis: integrate the
        // drive's first-order response to it over the samples in which the reading did not
        // change, and compare with the encoder's resolution.
        for i in 0..3 {
            let mut d = c.drive[i];
            if d.force_per_volt <= 0.0 || !self.trusted(i) || m.stale & (1 << i) != 0 {
                continue;
            }
            if let (2, Some(m)) = (i, weighed) {
                d.load = m * c.gravity;
            }
            let angle = if i < 2 && self.trusted(3 + i) { self.state.previous[3 + i] } else { 0.0 };
            let v = &mut self.state.model_speed[i];
            *v = d.next_speed(*v, self.state.last_command[i], angle, ts);
            if self.state.unchanged[i] == 0 {
                self.state.expected_travel[i] = 0.0;
                continue;
            }
            // Net travel: a voltage that changes sign from sample to sample (a law acting on a
            // swing or on friction at rest) moves a healthy axis back and forth within a count.
            self.state.expected_travel[i] += *v * ts;
            // At least the frozen distance: more friction than believed holds a trolley at a
            // move's start longer than modelled, and a load heavier than believed starts a lift
            // and holds at its end later (a 2 kg load under a controller told 0.8 kg: 0.4 to
            // 1 mm of modelled travel, 20 to 50 of the hoist's counts).
            let travel = (c.frozen_counts * c.resolution[i]).max(c.frozen_distance);
            if libm::fabs(self.state.expected_travel[i]) >= travel {
                self.latch(FaultKind::Frozen, i, self.state.expected_travel[i]);
            }
        }
        for i in 0..5 {
            if !self.trusted(i) {
                continue;
            }
            let must_change = if i < 3 {
                libm::fabs(reference[i][1]) > 0.02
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
        self.check_measurement(measurement, ts);
        let reference = self.method.reference();
        self.check_frozen(measurement, &reference, ts);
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
                u[i] = self.config.hold_command[i];
            }
        }
        self.state.last_command = u;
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
        }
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
}
