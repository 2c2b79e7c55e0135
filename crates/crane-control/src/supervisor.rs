//! Fault detection and the controlled stop: what stands between the paper's controller and a
//! broken encoder, a loose cable or a dead motor.
//!
//! Every sample the supervisor checks the raw measurements before the controller sees them:
//!
//! - a non-finite value (NaN, ±∞),
//! - a jump no axis can make in one sample (`|Δy| > v_phys·Ts` plus two counts),
//! - a swing beyond a configurable limit,
//! - a position outside the workspace,
//! - a channel that stays frozen where the physics says it must change (a position while its
//!   reference moves; a swing angle while the trolley accelerates hard enough to move the
//!   pendulum's equilibrium by several counts),
//! - a channel whose samples are lost for too long,
//! - an axis that does not follow its command (reference minus measurement beyond a bound for a
//!   while),
//! - a reference that would reach the end of the workspace or the rope range before it can stop.
//!
//! The supervisor wraps any [`ControlMethod`] and any [`ReferenceSource`]. On the first fault it
//! latches a [`Fault`] and performs a controlled stop: load-swing control off, each reference
//! decelerates to rest within `a_max` (the hoist within its own limit) and is then held, so the
//! feedback and the gravity feedforward keep the load. The faulty channel is
//! marked stale from then on, so the observers stop using it. Only [`Supervisor::reset`] clears a
//! fault. A drift slower than the jump bound cannot be told from motion by these measurements
//! alone and is not detected.

use core::fmt;

use crane_model::params::{require_in, ParamError};
use crane_model::Workspace;

use crate::measurement::Measurement;

use crate::method::{Control, ControlMethod, StepOutput};
use crate::planner::Limits;
use crate::reference::{brake, Reference, ReferenceModel, ReferenceSource, Zone};
use crate::signals::{visit_absent, Signal, Value};

/// What went wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    /// A reading was NaN or infinite.
    NonFinite,
    /// A reading jumped further than the axis can move in one sample.
    Jump,
    /// A swing angle beyond the swing limit.
    SwingLimit,
    /// A position reading outside the workspace.
    OutsideWorkspace,
    /// A reading frozen where it must change.
    Frozen,
    /// Samples lost for too long.
    Lost,
    /// An axis did not follow its reference.
    NotFollowing,
    /// The reference would reach an end of the workspace before it could stop.
    WorkspaceLimit,
}

impl FaultKind {
    /// Name for logs.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::NonFinite => "non_finite",
            FaultKind::Jump => "jump",
            FaultKind::SwingLimit => "swing_limit",
            FaultKind::OutsideWorkspace => "outside_workspace",
            FaultKind::Frozen => "frozen",
            FaultKind::Lost => "lost",
            FaultKind::NotFollowing => "not_following",
            FaultKind::WorkspaceLimit => "workspace_limit",
        }
    }
}

/// Channel names in measurement order.
pub const CHANNELS: [&str; 5] = ["x", "y", "l", "theta_x", "theta_y"];

/// A latched fault.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// What.
    pub kind: FaultKind,
    /// Which channel (0..5: `x, y, l, θx, θy`).
    pub channel: usize,
    /// Sample at which it was detected.
    pub sample: u64,
    /// The offending value (reading, jump, error) in SI units.
    pub value: f64,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} on {} (value {:.6}) at sample {}",
            self.kind.name(),
            CHANNELS[self.channel],
            self.value,
            self.sample
        )
    }
}

/// Thresholds of the checks. Every one has a unit and a default.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorConfig {
    /// The workspace the crane must stay in.
    pub workspace: Workspace,
    /// Deceleration limits of the stop (the planner's).
    pub limits: Limits,
    /// Fastest physically possible axis speeds `[x, y, l]` [m/s]; default `[0.6, 0.6, 0.4]`
    /// (at 24 V the axes reach about 0.35, 0.35 and 0.14 m/s).
    pub max_speed: [f64; 3],
    /// Fastest physically possible swing rate [rad/s]; default 4.
    pub max_swing_rate: f64,
    /// Largest acceptable swing \[rad\]; default 15°.
    pub swing_limit: f64,
    /// Largest acceptable `|reference − measurement|` per axis \[m\]; default 30 mm.
    pub follow_error: [f64; 3],
    /// How long the follow error may exceed its bound \[s\]; default 0.2.
    pub follow_time: f64,
    /// How long a channel may stay frozen where it must change \[s\]; default 0.5 for positions
    /// (while `|v_ref| > 0.02 m/s`) and 1.0 for angles (while the trolley accelerates).
    pub frozen_time: [f64; 2],
    /// Smallest trolley acceleration under which a swing angle must change [m/s²]; default
    /// 0.045, which moves the pendulum's equilibrium by three counts (`g·tan(3·2π/4096)`).
    pub frozen_accel: f64,
    /// How long samples may be lost in a row \[s\]; default 0.1.
    pub lost_time: f64,
    /// Distance kept from the workspace ends \[m\]; default 10 mm.
    pub margin: f64,
    /// Encoder resolution per channel [m or rad per count], for the jump bound.
    pub resolution: [f64; 5],
}

impl SupervisorConfig {
    /// Defaults for a workspace, limits and encoder resolutions.
    pub fn new(workspace: Workspace, limits: Limits, resolution: [f64; 5]) -> Self {
        SupervisorConfig {
            workspace,
            limits,
            max_speed: [0.6, 0.6, 0.4],
            max_swing_rate: 4.0,
            swing_limit: 15f64.to_radians(),
            follow_error: [0.03; 3],
            follow_time: 0.2,
            frozen_time: [0.5, 1.0],
            frozen_accel: 0.045,
            lost_time: 0.1,
            margin: 0.01,
            resolution,
        }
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
        for v in self.frozen_time {
            require_in("supervisor.frozen_time", v, 1e-6, 100.0, "in [1e-6, 100] s")?;
        }
        require_in("supervisor.frozen_accel", self.frozen_accel, 0.0, 100.0, "in [0, 100] m/s^2")?;
        require_in("supervisor.lost_time", self.lost_time, 1e-6, 100.0, "in [1e-6, 100] s")?;
        require_in("supervisor.margin", self.margin, 1e-6, 1.0, "in [1e-6, 1] m")?;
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
    stopped: bool,
    previous: [f64; 5],
    have_previous: bool,
    unchanged: [u32; 5],
    lost: [u32; 5],
    off_track: [u32; 3],
    zone: Zone,
    accel: [f64; 2],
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
                stopped: false,
                previous: [0.0; 5],
                have_previous: false,
                unchanged: [0; 5],
                lost: [0; 5],
                off_track: [0; 3],
                zone: Zone::Idle,
                accel: [0.0; 2],
                source_ran: false,
            },
        })
    }

    /// The latched fault.
    pub fn fault(&self) -> Option<Fault> {
        self.state.fault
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

    /// Clears a latched fault. The plan stays abandoned; the crane holds where it stopped.
    pub fn reset(&mut self) {
        self.state.fault = None;
        self.state.off_track = [0; 3];
        self.state.unchanged = [0; 5];
        self.state.lost = [0; 5];
    }

    fn latch(&mut self, kind: FaultKind, channel: usize, value: f64) {
        if self.state.fault.is_none() {
            self.state.fault = Some(Fault { kind, channel, sample: self.state.k, value });
        }
    }

    fn check_measurement(&mut self, m: &Measurement, ts: f64) {
        let c = self.config;
        let y = m.to_array();
        let ws = [c.workspace.x, c.workspace.y, c.workspace.l];
        for i in 0..5 {
            let v = y[i];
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

    fn check_frozen(&mut self, reference: &[[f64; 2]; 3], ts: f64) {
        let c = self.config;
        let accelerating =
            libm::fabs(self.state.accel[0]).max(libm::fabs(self.state.accel[1])) >= c.frozen_accel;
        let moving_zone = accelerating && matches!(self.state.zone, Zone::Accelerating | Zone::Decelerating);
        for i in 0..5 {
            let must_change = if i < 3 { libm::fabs(reference[i][1]) > 0.02 } else { moving_zone };
            if !must_change {
                if i < 3 {
                    self.state.unchanged[i] = 0;
                }
                continue;
            }
            let limit = if i < 3 { c.frozen_time[0] } else { c.frozen_time[1] };
            if self.state.unchanged[i] as f64 * ts >= limit {
                self.latch(FaultKind::Frozen, i, self.state.unchanged[i] as f64 * ts);
            }
        }
        if !moving_zone {
            self.state.unchanged[3] = 0;
            self.state.unchanged[4] = 0;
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
            let stop = p + v * libm::fabs(v) / (2.0 * a[i]) + v * ts;
            if (v > 0.0 && stop > ws[i].max - c.margin) || (v < 0.0 && stop < ws[i].min + c.margin) {
                self.latch(FaultKind::WorkspaceLimit, i, stop);
            }
        }
    }

    /// One sample: measurement in, voltages out.
    pub fn step(&mut self, measurement: &Measurement) -> StepOutput {
        let ts = self.ts;
        let had_fault = self.state.fault.is_some();
        self.check_measurement(measurement, ts);
        let reference = self.method.reference();
        self.check_frozen(&reference, ts);
        let mut m = *measurement;
        let mut progress = Default::default();
        let mut source_ran = false;
        let (stop, at_rest) = brake(&reference, self.stop_limits(), ts);
        let mut command = stop;
        if self.state.fault.is_none() && !self.state.stopped {
            let p = self.source.next(&reference);
            source_ran = true;
            self.check_braking(&ReferenceModel::predict(&reference, &p.command, ts), ts);
            if self.state.fault.is_none() {
                command = p.command;
                progress = p.progress;
            }
        }
        if let Some(f) = self.state.fault {
            // The faulty channel is not trusted from now on.
            m.stale |= 1 << f.channel;
        }
        let volts = self.method.step(&m, &command);
        // Follow check after the step (it uses x_rm[k] and y[k]).
        let y = measurement.to_array();
        for i in 0..3 {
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
        let stopping = command.zone == Zone::Stopping;
        let stop_complete_now = had_fault && !self.state.stopped && stopping && at_rest;
        if stop_complete_now {
            self.state.stopped = true;
        }
        self.state.zone = command.zone;
        self.state.accel = [command.accel[0], command.accel[1]];
        self.state.source_ran = source_ran && !stopping;
        self.state.k += 1;
        StepOutput {
            volts,
            zone: command.zone,
            reference: Some(ReferenceModel::with_reset(&reference, command.reset)),
            move_index: progress.move_index,
            arrived: progress.arrived,
            replan: progress.replan,
            fault: self.state.fault,
            fault_detected_now: !had_fault && self.state.fault.is_some(),
            stop_complete_now,
        }
    }
}

impl<M: ControlMethod, R: ReferenceSource> Control for Supervisor<M, R> {
    fn step(&mut self, measurement: &Measurement) -> StepOutput {
        Supervisor::step(self, measurement)
    }
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        if self.state.source_ran {
            self.source.visit(f);
        } else {
            visit_absent(&SourceSignals(&self.source), f);
        }
        self.method.visit(f);
    }
    fn finished(&self) -> bool {
        Supervisor::finished(self)
    }
}

/// A reference source seen through [`crate::signals::Signals`].
struct SourceSignals<'a, R>(&'a R);

impl<R: ReferenceSource> crate::signals::Signals for SourceSignals<'_, R> {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        self.0.visit(f)
    }
}
