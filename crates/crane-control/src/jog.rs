//! Manual operation: an operator's stick as a reference source, with sway suppression acting on
//! what the operator asks.
//!
//! The stick gives a velocity set-point per axis as a fraction of its limit, `s ∈ [−1, 1]³`. The
//! jog turns it into the operator's *unshaped* reference, rate limited by the planner's limits
//! ([`Limits`]: `v_max`, `a_max` for the trolleys, `v_hoist_max`, `a_hoist_max` for the hoist):
//!
//! ```text
//! v_u[k+1] = v_u[k] + clamp(v*[k] − v_u[k], ±a·Ts),   p_u[k+1] = p_u[k] + Ts·v_u[k]
//! ```
//!
//! with `v* = s·v_max`, lowered near the workspace's edges to `√(2·a·d)` (`d` the distance left)
//! so that `p_u` stops inside the usable workspace whatever the stick does.
//!
//! With sway suppression on, the trolleys' reference is the unshaped one convolved with a shaper
//! ([`crate::shaper`]) in the position domain,
//!
//! ```text
//! p_s(t) = Σ A_n·p_u(t − c_n·T),   T = 2π·√(l/g)
//! ```
//!
//! on the current rope length `l` (the delays read from a history of `p_u`, interpolated between
//! samples). `p_s` is a convex combination of positions `p_u` took, so it stays where `p_u` went,
//! inside the workspace, and its second difference stays within `a_max` (exactly while the rope
//! keeps its length). After a release at speed `v` the unshaped reference brakes at `a_max` and
//! the shaped one ends at rest `c_last·T` later, with no residual swing of the nominal pendulum;
//! its braking distance is `v²/(2·a_max) + v·T·Σ A_n·c_n` (ZVD: `v·T/2` more than the unshaped
//! `v²/(2·a_max)`). Load-swing control (39) may correct the accelerations
//! ([`ReferenceCommand::swing_control`]) whenever suppression is on.
//!
//! With suppression off, the reference is the unshaped one and swing control is off: what a
//! crane without anti-sway does with the same stick.
//!
//! The jog keeps its own copy of the reference model (24)–(25) on that path (as the shaped
//! planner's feedforward does, [`crate::shaper::ShapedPlanner::feedforward`]): a method that
//! regulates an offset from the path keeps it. The hoist is not shaped.
//!
//! A scripted operator ([`StickScript`]: times and stick positions) drives the jog by itself, so
//! that a manual run is reproducible in a simulation or a sweep; live, [`Jog::set_stick`] sets it.

use crate::planner::Limits;
use crate::reference::{
    Progress, Reference, ReferenceCommand, ReferenceModel, ReferenceOutput, ReferenceSource, Zone,
};
use crate::shaper::{pendulum_period, Shaper};
use crate::signals::{Signal, Signals, Value};
use crane_model::params::{ParamError, Workspace};

/// Samples of the unshaped trolley reference kept for the shaper's delays: 20.48 s at 100 Hz,
/// the period of a 104 m pendulum.
pub const HISTORY: usize = 2048;

/// Most entries of a [`StickScript`].
pub const MAX_SCRIPT: usize = 32;

/// One entry of a scripted operator: from time `t` \[s\] on, the stick at `stick` (each in
/// `[−1, 1]`) and sway suppression on or off.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StickEntry {
    /// From when \[s\].
    pub t: f64,
    /// The stick `[x, y, l]`, fractions of the axes' speed limits (`l` positive lowers).
    pub stick: [f64; 3],
    /// Whether sway suppression is on.
    pub suppression: bool,
}

/// A scripted operator: entries in increasing time, each held until the next; before the first,
/// the stick is centred with suppression on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StickScript {
    entries: [StickEntry; MAX_SCRIPT],
    len: usize,
}

impl StickScript {
    /// A script of `entries`: at most [`MAX_SCRIPT`], times finite, non-negative and increasing,
    /// sticks finite and within `[−1, 1]`.
    pub fn new(entries: &[StickEntry]) -> Result<Self, ParamError> {
        let err = |key, value, allowed| Err(ParamError { key, value, allowed });
        if entries.len() > MAX_SCRIPT {
            return err("operator", entries.len() as f64, "at most 32 entries");
        }
        let mut last = -1.0;
        for e in entries {
            if !(e.t.is_finite() && e.t >= 0.0 && e.t > last) {
                return err("operator.t", e.t, "finite, >= 0 and increasing from entry to entry [s]");
            }
            last = e.t;
            if let Some(s) = e.stick.iter().find(|s| !(s.is_finite() && s.abs() <= 1.0)) {
                return err("operator.stick", *s, "in [-1, 1], a fraction of the axis' speed limit");
            }
        }
        let mut s = StickScript { entries: [StickEntry::default(); MAX_SCRIPT], len: entries.len() };
        s.entries[..entries.len()].copy_from_slice(entries);
        Ok(s)
    }

    /// The entries.
    pub fn entries(&self) -> &[StickEntry] {
        &self.entries[..self.len]
    }

    /// The stick and suppression at time `t`.
    pub fn at(&self, t: f64) -> ([f64; 3], bool) {
        self.entries()
            .iter()
            .rev()
            .find(|e| e.t <= t + 1e-9)
            .map_or(([0.0; 3], true), |e| (e.stick, e.suppression))
    }

    /// When the script's last entry starts \[s\] (0 for an empty script).
    pub fn last_change(&self) -> f64 {
        self.entries().last().map_or(0.0, |e| e.t)
    }
}

/// The operator's stick as a reference source, see the module documentation.
#[derive(Clone, Debug)]
pub struct Jog {
    // parameters
    limits: Limits,
    workspace: Workspace,
    ts: f64,
    gravity: f64,
    /// The shaper of sway suppression; `None` for a method whose anti-sway is feedback alone
    /// (swing control (39), a regulator): its path is the unshaped one either way.
    shaper: Option<Shaper>,
    script: Option<StickScript>,
    // state
    k: u64,
    stick: [f64; 3],
    /// Sway suppression as asked for.
    wanted: bool,
    /// Sway suppression in force: it follows `wanted` once the trolleys are at rest.
    suppression: bool,
    /// The unshaped reference `[[x, v], [y, v], [l, v]]`.
    unshaped: Reference,
    /// The jog's own reference model on the path.
    own: Reference,
    /// `p_u` of the trolleys, newest at `head`.
    history: [[f64; 2]; HISTORY],
    head: usize,
    filled: usize,
    moved: bool,
    // signals of the last sample
    path: [f64; 2],
    period: f64,
}

impl Jog {
    /// A jog at rest at `start = [x, y, l]` \[m\] inside `workspace` (the usable one: the
    /// reference never leaves it), with the planner's `limits`, sampling time `ts` \[s\],
    /// gravity \[m/s²\] and the `shaper` sway suppression applies (`None`: the method's own
    /// feedback is its anti-sway, and suppression switches only load-swing control (39)).
    /// Refuses a workspace whose longest rope has a pendulum longer than [`HISTORY`] samples.
    pub fn new(
        start: [f64; 3],
        workspace: Workspace,
        limits: Limits,
        ts: f64,
        gravity: f64,
        shaper: Option<Shaper>,
    ) -> Result<Self, ParamError> {
        let longest = shaper.map_or(0.0, |s| s.fractions[..s.len].iter().fold(0.0, |a: f64, c| a.max(*c)));
        let period = pendulum_period(workspace.l.max, gravity);
        if !(ts > 0.0 && longest * period <= (HISTORY - 2) as f64 * ts) {
            return Err(ParamError {
                key: "workspace.l.max",
                value: workspace.l.max,
                allowed: "a rope whose pendulum's period fits the jog's history (2046 samples)",
            });
        }
        let clamp = |p: f64, r: crane_model::params::Range| p.clamp(r.min, r.max);
        let start =
            [clamp(start[0], workspace.x), clamp(start[1], workspace.y), clamp(start[2], workspace.l)];
        let at_rest = start.map(|p| [p, 0.0]);
        Ok(Jog {
            limits,
            workspace,
            ts,
            gravity,
            shaper,
            script: None,
            k: 0,
            stick: [0.0; 3],
            wanted: true,
            suppression: true,
            unshaped: at_rest,
            own: at_rest,
            history: [[start[0], start[1]]; HISTORY],
            head: 0,
            filled: 1,
            moved: false,
            path: [start[0], start[1]],
            period: pendulum_period(start[2], gravity),
        })
    }

    /// The same jog driven by `script` (a scripted operator) instead of [`Jog::set_stick`].
    pub fn scripted(self, script: StickScript) -> Self {
        Jog { script: Some(script), ..self }
    }

    /// Sets the stick, each axis clamped to `[−1, 1]` (a non-finite value reads as centred), and
    /// sway suppression. The suppression switch takes effect once the trolleys' reference is at
    /// rest on its path (the shaped and the unshaped paths then agree; switching in motion would
    /// jump from one to the other). A scripted jog ignores it.
    pub fn set_stick(&mut self, stick: [f64; 3], suppression: bool) {
        self.stick = stick.map(|s| if s.is_finite() { s.clamp(-1.0, 1.0) } else { 0.0 });
        self.wanted = suppression;
    }

    /// The stick, and sway suppression as asked for.
    pub fn stick(&self) -> ([f64; 3], bool) {
        (self.stick, self.wanted)
    }

    /// Whether sway suppression acts now.
    pub fn suppression(&self) -> bool {
        self.suppression
    }

    /// The braking distance of the reference after a release at speed `v` \[m/s\] on a trolley
    /// axis with rope `l` \[m\], shaped while suppression is on (module documentation).
    pub fn braking_distance(&self, v: f64, rope: f64) -> f64 {
        let v = v.abs();
        let lag: f64 = match (&self.shaper, self.suppression) {
            (Some(s), true) => (0..s.len).map(|n| s.amplitudes[n] * s.fractions[n]).sum(),
            _ => 0.0,
        };
        v * v / (2.0 * self.limits.a_max) + v * lag * pendulum_period(rope, self.gravity)
    }

    /// The trolleys' unshaped position `n` samples ago, `n` fractional (linear interpolation),
    /// the oldest kept before the history began.
    fn delayed(&self, n: f64) -> [f64; 2] {
        let n = n.clamp(0.0, (self.filled - 1) as f64);
        let i = libm::floor(n) as usize;
        let w = n - i as f64;
        let at = |j: usize| self.history[(self.head + HISTORY - j.min(self.filled - 1)) % HISTORY];
        let (a, b) = (at(i), at(i + 1));
        [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
    }

    /// Whether the trolleys' path is at rest: the unshaped reference still, and every delayed
    /// copy of it within the shaper's length where it is.
    fn path_at_rest(&self) -> bool {
        self.still_over(self.period)
    }

    /// Whether the unshaped trolley reference has been still over the last `period` \[s\] (and a
    /// sample), on the path.
    fn still_over(&self, period: f64) -> bool {
        let here = [self.unshaped[0][0], self.unshaped[1][0]];
        let oldest = self.delayed(period / self.ts + 1.0);
        self.unshaped[0][1] == 0.0
            && self.unshaped[1][1] == 0.0
            && (0..2).all(|i| {
                libm::fabs(oldest[i] - here[i]) < 1e-12 && libm::fabs(self.path[i] - here[i]) < 1e-12
            })
    }

    /// One step of the unshaped reference of axis `i` toward the stick, braked to stay inside
    /// `[min, max]`.
    fn advance(&mut self, i: usize, v_max: f64, a_max: f64, range: crane_model::params::Range) {
        let [p, v] = self.unshaped[i];
        let ts = self.ts;
        let mut target = self.stick[i] * v_max;
        // The fastest speed from which the sampled brake (a_max·Ts less each sample, the
        // position a sample behind the speed) still stops on the edge `d` ahead, from the next
        // position on: v²/(2·a) + v·Ts ≤ d − Ts·v_now.
        let reach = |d: f64| {
            let d = (d - ts * v.abs()).max(0.0);
            a_max * (libm::sqrt(ts * ts + 2.0 * d / a_max) - ts)
        };
        target = target.min(reach(range.max - p)).max(-reach(p - range.min));
        let dv = (target - v).clamp(-a_max * ts, a_max * ts);
        let mut v_next = v + dv;
        let mut p_next = p + ts * v;
        // On an edge: held there, free to leave it.
        if p_next > range.max {
            p_next = range.max;
            v_next = v_next.min(0.0);
        } else if p_next < range.min {
            p_next = range.min;
            v_next = v_next.max(0.0);
        }
        self.unshaped[i] = [p_next, v_next];
    }
}

const SIGNALS: [Signal; 6] = [
    Signal::new("stick_x", "-", "operator's stick on x, a fraction of v_max"),
    Signal::new("stick_y", "-", "operator's stick on y, a fraction of v_max"),
    Signal::new("stick_l", "-", "operator's stick on the hoist, a fraction of v_hoist_max (positive lowers)"),
    Signal::new("suppression", "-", "1 while sway suppression acts on the operator's commands, else 0"),
    Signal::new(
        "jog_path_x",
        "m",
        "trolley path the jog's reference follows (shaped when suppression is on)",
    ),
    Signal::new(
        "jog_path_y",
        "m",
        "trolley path the jog's reference follows (shaped when suppression is on)",
    ),
];

impl Signals for Jog {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        let values = [
            Value::Real(self.stick[0]),
            Value::Real(self.stick[1]),
            Value::Real(self.stick[2]),
            Value::Int(self.suppression as i64),
            Value::Real(self.path[0]),
            Value::Real(self.path[1]),
        ];
        for (s, v) in SIGNALS.iter().zip(values) {
            f(s, v);
        }
    }
}

impl ReferenceSource for Jog {
    fn next(&mut self, _reference: &Reference, _measurement: &crate::Measurement) -> ReferenceOutput {
        let ts = self.ts;
        if let Some(s) = &self.script {
            let (stick, suppression) = s.at(self.k as f64 * ts);
            self.set_stick(stick, suppression);
        }
        self.k += 1;
        let lim = self.limits;
        let ws = self.workspace;
        self.advance(0, lim.v_max, lim.a_max, ws.x);
        self.advance(1, lim.v_max, lim.a_max, ws.y);
        self.advance(2, lim.v_hoist_max, lim.a_hoist_max, ws.l);
        let mut reset = None;
        if self.wanted != self.suppression && self.path_at_rest() {
            self.suppression = self.wanted;
            if !self.suppression {
                // Off: the method's corrections stop, so its reference is put on the path once
                // (its offset there, a few mm of damping at most), and then follows it exactly,
                // with no rate of its own left to drift at.
                reset = Some(self.own);
            }
        }
        self.head = (self.head + 1) % HISTORY;
        self.history[self.head] = [self.unshaped[0][0], self.unshaped[1][0]];
        self.filled = (self.filled + 1).min(HISTORY);
        // The shaper's period follows the rope while the trolleys' path is at rest and holds
        // while it moves: with constant delays the shaped path is a convex combination of the
        // unshaped one's past samples, so its speed and acceleration stay within the limits and
        // a brake at a_max from it (the supervisor's check) never reaches past where it stops.
        // Hoisting during a move detunes the shaper by the period's change (ZVD and EI tolerate
        // ±20 % with little residual swing).
        let period = pendulum_period(self.own[2][0], self.gravity);
        // The new delays must read a history as still as the old ones did: a longer period
        // reaches further back, where the reference may still have been moving.
        if self.path_at_rest() && self.still_over(period) {
            self.period = period;
        }
        self.path = match (self.shaper, self.suppression) {
            (Some(shaper), true) => {
                let mut p = [0.0; 2];
                for n in 0..shaper.len {
                    let d = self.delayed(shaper.fractions[n] * self.period / ts);
                    for i in 0..2 {
                        p[i] += shaper.amplitudes[n] * d[i];
                    }
                }
                p
            }
            _ => [self.unshaped[0][0], self.unshaped[1][0]],
        };
        // Accelerations that put the own model's position on the path one sample after the
        // next: x[k+2] = x[k+1] + Ts·v[k+1] with x[k+1] = x[k] + Ts·v[k].
        let mut accel = [0.0; 3];
        let targets = [self.path[0], self.path[1], self.unshaped[2][0]];
        for i in 0..3 {
            let [x, v] = self.own[i];
            let v_next = (targets[i] - (x + ts * v)) / ts;
            accel[i] = (v_next - v) / ts;
        }
        let command = ReferenceCommand {
            accel,
            zone: Zone::Idle,
            swing_control: [self.suppression; 2],
            reset,
            arrival_in: None,
            unsuppressed: !self.suppression,
        };
        self.own = ReferenceModel::predict(&self.own, &command, ts);
        let moving =
            self.own.iter().any(|a| libm::fabs(a[1]) > 1e-9) || accel.iter().any(|a| libm::fabs(*a) > 1e-9);
        self.moved |= moving;
        let speeding_up = (0..3).any(|i| accel[i] * self.own[i][1] > 1e-12);
        let slowing = (0..3).any(|i| accel[i] * self.own[i][1] < -1e-12);
        let zone = if !moving {
            if self.moved {
                Zone::Dwell
            } else {
                Zone::Idle
            }
        } else if speeding_up {
            Zone::Accelerating
        } else if slowing {
            Zone::Decelerating
        } else {
            Zone::ConstantVelocity
        };
        ReferenceOutput { command: ReferenceCommand { zone, ..command }, progress: Progress::default() }
    }

    fn finished(&self) -> bool {
        // An operator's crane is never done by itself: a run of it ends when its time is up.
        false
    }

    fn set_stick(&mut self, stick: [f64; 3], suppression: bool) {
        Jog::set_stick(self, stick, suppression)
    }
}
