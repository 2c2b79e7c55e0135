//! Reference trajectories and the real-time motion planner of section 5.
//!
//! A move follows the typical anti-swing trajectory: x and y move together on LSPB profiles
//! ("linear segments with parabolic blends", Fig. 4) with blend time `t_b` and end time `t_f`;
//! the load is lifted by an LSPB on `l` during the accelerating zone `[0, t_b)`, carried without
//! hoisting in the constant-velocity zone, and lowered in the decelerating zone.
//!
//! The planner feeds the reference model (24) with the sample-averaged LSPB accelerations
//! `a[k] = (v(t_{k+1}) − v(t_k))/Ts`, so the reference velocity equals the LSPB velocity at every
//! sample. At `t = t_f − t_b` it re-plans the decelerating zone (Steps 1–3, Fig. 6) from the
//! reference model's deviated position `x_rd`, which load-swing control has moved off the
//! original path:
//!
//! - Step 1: correction velocities `v_rc = 2·(x_rf − x_rd)/(t_b + Ts)`. The paper's
//!   `2·(x_rf − x_rd)/t_b` is the continuous-time formula; with the rectangular integration of
//!   (25) only the `t_b + Ts` form ends exactly on the target (and it gives `v_rc = v_r` when
//!   nothing deviated).
//! - If either `|v_rc| > v_max`, `t_b` is extended (the longer axis wins) and the hoisting is
//!   flagged for re-timing.
//! - Step 2: correction accelerations `u_c = −v_rc/t_b` (reading notes §4: the sign). If either
//!   exceeds `a_max`, `t_b` is extended again. The paper falls back to the nominal velocities
//!   here, which is not always the shortest zone and can still violate `a_max` for a small
//!   deviation; this planner takes the smallest `t_b` (a multiple of `Ts`) that satisfies both
//!   limits on both axes, found in closed form (both limits are monotone in `t_b`).
//! - Step 3: the reference model is reset to `[x_rd, v_rc]` and the hoisting LSPB that lowers
//!   the load follows the (possibly extended) zone, still ending at the set-down length.
//!
//! The re-plan is a fixed sequence of at most [`MAX_REPLAN_CYCLES`] blocks of the flowchart.

use core::fmt;

use crane_model::Workspace;

use crate::controller::{ReferenceCommand, Zone};

/// Most moves a plan holds.
pub const MAX_MOVES: usize = 64;
/// Longest dwell between moves [s].
pub const MAX_DWELL: f64 = 3600.0;
/// Longest move or decelerating zone [s].
pub const MAX_MOVE_TIME: f64 = 3600.0;
/// Bound on the flowchart blocks one re-plan executes (the paper: at most 15 cycles).
pub const MAX_REPLAN_CYCLES: u32 = 15;

/// Velocity and acceleration limits of the actuators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// `v_max` of x and y [m/s] (section 6.2: 0.3).
    pub v_max: f64,
    /// `a_max` of x and y [m/s²] (section 6.2: 0.2).
    pub a_max: f64,
    /// Largest hoisting speed [m/s]. The paper gives none; default 0.1, the largest of Table 2,
    /// which also keeps (43) satisfied for `k_θ = 0.17` (0.17 ≥ 1.5·0.1).
    pub v_hoist_max: f64,
    /// Largest hoisting acceleration [m/s²]; default 0.1, the largest of Table 2.
    pub a_hoist_max: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { v_max: 0.3, a_max: 0.2, v_hoist_max: 0.1, a_hoist_max: 0.1 }
    }
}

/// Relative tolerance on limit checks (rounding of products of exact inputs).
const TOL: f64 = 1e-9;

fn within(value: f64, limit: f64) -> bool {
    libm::fabs(value) <= limit * (1.0 + TOL)
}

/// An LSPB from `start` to `end` in `duration` with parabolic blends of length `blend`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lspb {
    /// Start position [m].
    pub start: f64,
    /// End position [m].
    pub end: f64,
    /// Blend time [s], `0 < blend ≤ duration/2`.
    pub blend: f64,
    /// Duration [s].
    pub duration: f64,
}

impl Lspb {
    /// Cruise velocity `(end − start)/(duration − blend)` [m/s].
    pub fn velocity_peak(&self) -> f64 {
        (self.end - self.start) / (self.duration - self.blend)
    }
    /// Blend acceleration [m/s²] (signed).
    pub fn accel_peak(&self) -> f64 {
        self.velocity_peak() / self.blend
    }
    /// Position at `t` (clamped to `[0, duration]`) [m].
    pub fn position(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration);
        let (v, a, tb, tf) = (self.velocity_peak(), self.accel_peak(), self.blend, self.duration);
        if t < tb {
            self.start + 0.5 * a * t * t
        } else if t <= tf - tb {
            self.start + 0.5 * a * tb * tb + v * (t - tb)
        } else {
            let r = tf - t;
            self.end - 0.5 * a * r * r
        }
    }
    /// Velocity at `t` [m/s] (zero outside `[0, duration]`).
    pub fn velocity(&self, t: f64) -> f64 {
        if t <= 0.0 || t >= self.duration {
            return 0.0;
        }
        let (v, a, tb, tf) = (self.velocity_peak(), self.accel_peak(), self.blend, self.duration);
        if t < tb {
            a * t
        } else if t <= tf - tb {
            v
        } else {
            a * (tf - t)
        }
    }
    /// Acceleration at `t` [m/s²].
    pub fn acceleration(&self, t: f64) -> f64 {
        let a = self.accel_peak();
        if t < 0.0 || t >= self.duration {
            0.0
        } else if t < self.blend {
            a
        } else if t <= self.duration - self.blend {
            0.0
        } else {
            -a
        }
    }
    /// Mean acceleration over the sample `[t, t + ts]` [m/s²].
    pub fn sample_accel(&self, t: f64, ts: f64) -> f64 {
        (self.velocity(t + ts) - self.velocity(t)) / ts
    }
}

/// One point-to-point move and the dwell after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Move {
    /// Trolley start `[x_r0, y_r0]` [m].
    pub from: [f64; 2],
    /// Trolley target `[x_rf, y_rf]` [m].
    pub to: [f64; 2],
    /// Rope length at pick-up `l_r0` [m].
    pub rope_start: f64,
    /// Rope length while carried (`l_rf` of Table 2, reading notes §5) [m].
    pub rope_lift: f64,
    /// Rope length at set-down [m].
    pub rope_end: f64,
    /// `t_b`, blend time of x and y = length of the accelerating and decelerating zones [s].
    pub t_b: f64,
    /// `t_f`, duration of the move [s].
    pub t_f: f64,
    /// Blend time of the hoisting LSPBs, `v_lr/a_lr` [s].
    pub hoist_blend: f64,
    /// Wait after the move [s].
    pub dwell: f64,
}

impl Move {
    /// The LSPB of trolley axis `i` (0 = x, 1 = y).
    pub fn trolley(&self, i: usize) -> Lspb {
        Lspb { start: self.from[i], end: self.to[i], blend: self.t_b, duration: self.t_f }
    }
    /// The hoisting LSPB of the accelerating zone.
    pub fn lift(&self) -> Lspb {
        Lspb { start: self.rope_start, end: self.rope_lift, blend: self.hoist_blend, duration: self.t_b }
    }
    /// The hoisting LSPB of the nominal decelerating zone (starts at `t_f − t_b`).
    pub fn lower(&self) -> Lspb {
        Lspb { start: self.rope_lift, end: self.rope_end, blend: self.hoist_blend, duration: self.t_b }
    }
    /// Nominal rope length at time `t` into the move [m].
    pub fn rope(&self, t: f64) -> Lspb {
        if t < self.t_f - self.t_b {
            self.lift()
        } else {
            self.lower()
        }
    }
    /// Largest hoisting speed of the move [m/s].
    pub fn max_hoist_speed(&self) -> f64 {
        libm::fabs(self.lift().velocity_peak()).max(libm::fabs(self.lower().velocity_peak()))
    }
    /// Nominal `[position, velocity, acceleration]` of x, y, l at time `t` into the move.
    pub fn nominal(&self, t: f64) -> [[f64; 3]; 3] {
        let x = self.trolley(0);
        let y = self.trolley(1);
        let tl = if t < self.t_f - self.t_b { t } else { t - (self.t_f - self.t_b) };
        let l = self.rope(t);
        [
            [x.position(t), x.velocity(t), x.acceleration(t)],
            [y.position(t), y.velocity(t), y.acceleration(t)],
            [l.position(tl), l.velocity(tl), l.acceleration(tl)],
        ]
    }
}

/// Why a plan was rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanError {
    /// Index of the move (from 0), if the error is about one.
    pub move_index: Option<usize>,
    /// What is wrong: a key such as `t_b`, `to.x`, `dwell`.
    pub key: &'static str,
    /// The offending value.
    pub value: f64,
    /// What was allowed, in words.
    pub allowed: &'static str,
}

impl fmt::Display for PlanError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(i) = self.move_index {
            write!(f, "move {}: ", i + 1)?;
        }
        write!(f, "`{}` = {} is invalid: {}", self.key, crane_model::params::Num(self.value), self.allowed)
    }
}

fn err(move_index: Option<usize>, key: &'static str, value: f64, allowed: &'static str) -> PlanError {
    PlanError { move_index, key, value, allowed }
}

/// Rounds a time to a whole number of samples, or errors when it is not one.
fn samples_exact(t: f64, ts: f64, i: usize, key: &'static str) -> Result<u32, PlanError> {
    let n = libm::round(t / ts);
    if !t.is_finite() || n < 1.0 || libm::fabs(t / ts - n) > 1e-6 || n > MAX_MOVE_TIME / ts {
        return Err(err(Some(i), key, t, "must be a positive whole number of samples Ts, at most 3600 s"));
    }
    Ok(n as u32)
}

/// The rows of Table 2 for one trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Table2 {
    /// `(a_xr, a_yr)` [m/s²].
    pub a_r: f64,
    /// `(v_xr, v_yr)` [m/s].
    pub v_r: f64,
    /// `(x_r0, y_r0)` [m].
    pub r0: f64,
    /// `(x_rf, y_rf)` [m].
    pub rf: f64,
    /// `t_b` [s].
    pub t_b: f64,
    /// `t_f` [s].
    pub t_f: f64,
    /// `a_lr` [m/s²].
    pub a_lr: f64,
    /// `v_lr` [m/s].
    pub v_lr: f64,
    /// `l_r0`, rope at pick-up and set-down [m].
    pub l_r0: f64,
    /// `l_rf`, rope while carried [m].
    pub l_rf: f64,
}

/// The trajectories of Table 2 by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// "Slow motion": `t_b = 4 s`, `t_f = 9 s`, rope 0.25 → 0.05 m.
    Slow,
    /// "Fast motion": `t_b = 2 s`, `t_f = 5 s`, rope 0.20 → 0.10 m (reading notes §5: the printed
    /// `l_r0 = 0.02` contradicts its own row; 0.20 is the consistent reading).
    Fast,
}

impl Preset {
    /// From `"slow"` or `"fast"`.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "slow" => Some(Preset::Slow),
            "fast" => Some(Preset::Fast),
            _ => None,
        }
    }
    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Slow => "slow",
            Preset::Fast => "fast",
        }
    }
    /// Table 2's row.
    pub fn table2(self) -> Table2 {
        match self {
            Preset::Slow => Table2 {
                a_r: 22.5e-3,
                v_r: 9e-2,
                r0: 5e-2,
                rf: 50e-2,
                t_b: 4.0,
                t_f: 9.0,
                a_lr: 50e-3,
                v_lr: 10e-2,
                l_r0: 25e-2,
                l_rf: 5e-2,
            },
            Preset::Fast => Table2 {
                a_r: 75e-3,
                v_r: 15e-2,
                r0: 5e-2,
                rf: 50e-2,
                t_b: 2.0,
                t_f: 5.0,
                a_lr: 100e-3,
                v_lr: 10e-2,
                l_r0: 20e-2,
                l_rf: 10e-2,
            },
        }
    }
    /// The first move of the round trip: `(r0, r0) → (rf, rf)`.
    pub fn forward(self, dwell: f64) -> Move {
        let t = self.table2();
        Move {
            from: [t.r0, t.r0],
            to: [t.rf, t.rf],
            rope_start: t.l_r0,
            rope_lift: t.l_rf,
            rope_end: t.l_r0,
            t_b: t.t_b,
            t_f: t.t_f,
            hoist_blend: t.v_lr / t.a_lr,
            dwell,
        }
    }
    /// The move back: `(rf, rf) → (r0, r0)`.
    pub fn back(self, dwell: f64) -> Move {
        let f = self.forward(dwell);
        Move { from: f.to, to: f.from, ..f }
    }
}

/// Shortest time to travel `d ≥ 0` from rest to rest with speed ≤ `v` and acceleration ≤ `a`.
fn min_time(d: f64, v: f64, a: f64) -> f64 {
    if d <= 0.0 {
        0.0
    } else if d >= v * v / a {
        d / v + v / a
    } else {
        2.0 * libm::sqrt(d / a)
    }
}

fn ceil_to(t: f64, ts: f64) -> f64 {
    libm::ceil(t / ts - 1e-9) * ts
}

/// The shortest move from `from` to `to` that respects `limits` on x, y and the hoist, with both
/// trolley axes finishing together and the lift fitting in the accelerating zone. Times are
/// rounded up to whole samples.
pub fn design_move(
    from: [f64; 2],
    to: [f64; 2],
    rope: [f64; 3],
    limits: &Limits,
    ts: f64,
    dwell: f64,
) -> Result<Move, PlanError> {
    validate_limits(limits)?;
    for (key, v) in
        [("from.x", from[0]), ("from.y", from[1]), ("to.x", to[0]), ("to.y", to[1]), ("rope", rope[0])]
    {
        if !v.is_finite() {
            return Err(err(None, key, v, "must be finite"));
        }
    }
    for v in rope {
        if !v.is_finite() {
            return Err(err(None, "rope", v, "must be finite"));
        }
    }
    let d = libm::fabs(to[0] - from[0]).max(libm::fabs(to[1] - from[1]));
    let lift = libm::fabs(rope[1] - rope[0]).max(libm::fabs(rope[2] - rope[1]));
    let hoist_time = min_time(lift, limits.v_hoist_max, limits.a_hoist_max);
    let trolley_blend = if d >= limits.v_max * limits.v_max / limits.a_max {
        limits.v_max / limits.a_max
    } else {
        libm::sqrt(d / limits.a_max)
    };
    let t_b = ceil_to(trolley_blend.max(hoist_time).max(ts), ts);
    let v = limits.v_max.min(limits.a_max * t_b);
    let t_f = ceil_to((t_b + d / v).max(2.0 * t_b), ts);
    // Hoisting LSPB of duration t_b for the longer of lift and lowering at the hoist's
    // acceleration limit: v = (a·T − √(a²T² − 4·a·Δ))/2, blend = v/a.
    let a = limits.a_hoist_max;
    let hoist_blend = if lift > 0.0 {
        let disc = (a * t_b * t_b - 4.0 * lift).max(0.0) * a;
        let vl = (a * t_b - libm::sqrt(disc)) / 2.0;
        (vl / a).clamp(ts.min(t_b / 2.0), t_b / 2.0)
    } else {
        t_b / 2.0
    };
    Ok(Move {
        from,
        to,
        rope_start: rope[0],
        rope_lift: rope[1],
        rope_end: rope[2],
        t_b,
        t_f,
        hoist_blend,
        dwell,
    })
}

fn validate_limits(l: &Limits) -> Result<(), PlanError> {
    for (key, v) in [
        ("limits.v_max", l.v_max),
        ("limits.a_max", l.a_max),
        ("limits.v_hoist_max", l.v_hoist_max),
        ("limits.a_hoist_max", l.a_hoist_max),
    ] {
        if !(v.is_finite() && v > 0.0 && v <= 100.0) {
            return Err(err(None, key, v, "must be in (0, 100]"));
        }
    }
    Ok(())
}

/// A validated sequence of moves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    moves: [Move; MAX_MOVES],
    len: usize,
    ts: f64,
    limits: Limits,
}

impl Plan {
    /// Validates `moves` against the limits and the workspace: whole-sample times,
    /// `0 < t_b ≤ t_f/2`, speeds and accelerations within limits, targets and rope lengths
    /// inside the workspace, each move starting where the previous one ended.
    pub fn new(moves: &[Move], limits: Limits, workspace: &Workspace, ts: f64) -> Result<Self, PlanError> {
        validate_limits(&limits)?;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(err(None, "ts", ts, "must be > 0"));
        }
        if moves.is_empty() || moves.len() > MAX_MOVES {
            return Err(err(None, "moves", moves.len() as f64, "between 1 and 64 moves"));
        }
        for (i, m) in moves.iter().enumerate() {
            let s = Some(i);
            for (key, v, r) in [
                ("from.x", m.from[0], &workspace.x),
                ("from.y", m.from[1], &workspace.y),
                ("to.x", m.to[0], &workspace.x),
                ("to.y", m.to[1], &workspace.y),
                ("rope_start", m.rope_start, &workspace.l),
                ("rope_lift", m.rope_lift, &workspace.l),
                ("rope_end", m.rope_end, &workspace.l),
            ] {
                if !(v.is_finite() && r.contains(v)) {
                    return Err(err(s, key, v, "must lie inside the workspace (x, y) or the rope range (l)"));
                }
            }
            let nb = samples_exact(m.t_b, ts, i, "t_b")?;
            let nf = samples_exact(m.t_f, ts, i, "t_f")?;
            if 2 * nb > nf {
                return Err(err(s, "t_b", m.t_b, "must be at most half the move time t_f"));
            }
            for ax in 0..2 {
                let l = m.trolley(ax);
                if !within(l.velocity_peak(), limits.v_max) {
                    return Err(err(s, "velocity", l.velocity_peak(), "exceeds v_max: lengthen t_f"));
                }
                if !within(l.accel_peak(), limits.a_max) {
                    return Err(err(s, "acceleration", l.accel_peak(), "exceeds a_max: lengthen t_b"));
                }
            }
            if !(m.hoist_blend.is_finite()
                && m.hoist_blend > 0.0
                && m.hoist_blend <= m.t_b / 2.0 * (1.0 + TOL))
            {
                return Err(err(s, "hoist_blend", m.hoist_blend, "must be in (0, t_b/2]"));
            }
            for l in [m.lift(), m.lower()] {
                if !within(l.velocity_peak(), limits.v_hoist_max) {
                    return Err(err(
                        s,
                        "hoist_velocity",
                        l.velocity_peak(),
                        "exceeds the hoist's speed limit",
                    ));
                }
                if !within(l.accel_peak(), limits.a_hoist_max) {
                    return Err(err(
                        s,
                        "hoist_acceleration",
                        l.accel_peak(),
                        "exceeds the hoist's acceleration limit",
                    ));
                }
            }
            if !(m.dwell.is_finite() && (0.0..=MAX_DWELL).contains(&m.dwell)) {
                return Err(err(s, "dwell", m.dwell, "must be in [0, 3600] s"));
            }
            if i > 0 {
                let p = &moves[i - 1];
                if p.to != m.from || p.rope_end != m.rope_start {
                    return Err(err(s, "from", m.from[0], "must start where the previous move ended"));
                }
            }
        }
        let mut all = [moves[0]; MAX_MOVES];
        all[..moves.len()].copy_from_slice(moves);
        Ok(Plan { moves: all, len: moves.len(), ts, limits })
    }

    /// The paper's round trip (move, dwell, move back, dwell), `repetitions` times.
    pub fn round_trip(
        preset: Preset,
        repetitions: usize,
        dwell: f64,
        limits: Limits,
        workspace: &Workspace,
        ts: f64,
    ) -> Result<Self, PlanError> {
        if repetitions == 0 || 2 * repetitions > MAX_MOVES {
            return Err(err(None, "repetitions", repetitions as f64, "must be in [1, 32]"));
        }
        let mut moves = [preset.forward(dwell); MAX_MOVES];
        for r in 0..repetitions {
            moves[2 * r] = preset.forward(dwell);
            moves[2 * r + 1] = preset.back(dwell);
        }
        Plan::new(&moves[..2 * repetitions], limits, workspace, ts)
    }

    /// The moves.
    pub fn moves(&self) -> &[Move] {
        &self.moves[..self.len]
    }
    /// Sampling time [s].
    pub fn ts(&self) -> f64 {
        self.ts
    }
    /// Limits the plan respects.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
    /// Start of the first move `[x, y, l]` [m].
    pub fn start(&self) -> [f64; 3] {
        let m = &self.moves[0];
        [m.from[0], m.from[1], m.rope_start]
    }
    /// Largest planned hoisting speed [m/s], for condition (43).
    pub fn max_hoist_speed(&self) -> f64 {
        self.moves().iter().map(Move::max_hoist_speed).fold(0.0, f64::max)
    }
    /// Nominal duration, moves and dwells [s].
    pub fn nominal_duration(&self) -> f64 {
        self.moves().iter().map(|m| m.t_f + m.dwell).sum()
    }
}

/// The decelerating zone as re-planned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Replan {
    /// Deviated reference positions `[x_rd, y_rd]` at `t_f − t_b` [m].
    pub deviated: [f64; 2],
    /// Correction velocities `[v_xrc, v_yrc]` [m/s].
    pub velocity: [f64; 2],
    /// Correction accelerations `[a_xrc, a_yrc]` [m/s²].
    pub accel: [f64; 2],
    /// Samples in the zone as planned (`t_b/Ts`).
    pub nominal_samples: u32,
    /// Samples in the zone as re-planned.
    pub samples: u32,
    /// Extended because a correction velocity exceeded `v_max`.
    pub velocity_limited: bool,
    /// Extended because a correction acceleration exceeded `a_max`.
    pub accel_limited: bool,
    /// Flowchart blocks executed (≤ [`MAX_REPLAN_CYCLES`]).
    pub cycles: u32,
    /// The hoisting LSPB of the zone.
    pub hoist: Lspb,
}

impl Replan {
    /// True when the zone was lengthened.
    pub fn extended(&self) -> bool {
        self.samples > self.nominal_samples
    }
}

/// Smallest `n ≥ 1` with `2|Δ|/((n+1)·Ts) ≤ v_max`.
fn samples_for_velocity(delta: f64, v_max: f64, ts: f64) -> f64 {
    let n = libm::ceil(2.0 * libm::fabs(delta) / (v_max * ts) - 1.0 - 1e-9).max(1.0);
    // Guard against rounding at the boundary.
    if !within(2.0 * delta / ((n + 1.0) * ts), v_max) {
        n + 1.0
    } else {
        n
    }
}

/// Smallest `n ≥ 1` with `2|Δ|/((n+1)·n·Ts²) ≤ a_max`.
fn samples_for_accel(delta: f64, a_max: f64, ts: f64) -> f64 {
    let c = 2.0 * libm::fabs(delta) / (a_max * ts * ts);
    let n = libm::ceil((-1.0 + libm::sqrt(1.0 + 4.0 * c)) / 2.0 - 1e-9).max(1.0);
    if !within(2.0 * delta / ((n + 1.0) * n * ts * ts), a_max) {
        n + 1.0
    } else {
        n
    }
}

/// Re-plans the decelerating zone (Steps 1–3, Fig. 6) from the deviated reference `x_rd`.
///
/// `rope = [l_ref at t_f − t_b, set-down length]`, `hoist_blend` the blend of the lowering LSPB.
pub fn replan(
    deviated: [f64; 2],
    target: [f64; 2],
    nominal_samples: u32,
    rope: [f64; 2],
    hoist_blend: f64,
    limits: &Limits,
    ts: f64,
) -> Replan {
    let max_samples = MAX_MOVE_TIME / ts;
    let delta = [target[0] - deviated[0], target[1] - deviated[1]];
    let velocity_of = |n: f64| [2.0 * delta[0] / ((n + 1.0) * ts), 2.0 * delta[1] / ((n + 1.0) * ts)];
    // Step 1: correction velocities over the nominal zone.
    let mut cycles = 1;
    let mut n = nominal_samples.max(1) as f64;
    let mut v = velocity_of(n);
    let mut hoist_flag = false;
    let mut velocity_limited = false;
    let mut accel_limited = false;
    // Fig. 6a: either above v_max → new zone from v_max, the longer axis wins.
    cycles += 1;
    if !within(v[0], limits.v_max) || !within(v[1], limits.v_max) {
        let nv = samples_for_velocity(delta[0], limits.v_max, ts).max(samples_for_velocity(
            delta[1],
            limits.v_max,
            ts,
        ));
        n = n.max(nv).min(max_samples);
        v = velocity_of(n);
        hoist_flag = true;
        velocity_limited = true;
        cycles += 1;
    }
    // Step 2 (Fig. 6b): correction accelerations; either above a_max → the smallest zone that
    // keeps both limits (velocity stays within v_max as the zone only grows).
    let accel_of = |n: f64, v: [f64; 2]| [-v[0] / (n * ts), -v[1] / (n * ts)];
    let mut a = accel_of(n, v);
    cycles += 1;
    if !within(a[0], limits.a_max) || !within(a[1], limits.a_max) {
        let na =
            samples_for_accel(delta[0], limits.a_max, ts).max(samples_for_accel(delta[1], limits.a_max, ts));
        n = n.max(na).min(max_samples);
        v = velocity_of(n);
        a = accel_of(n, v);
        hoist_flag = true;
        accel_limited = true;
        cycles += 1;
    }
    // Second check of the accelerations, then the hoisting flag.
    cycles += 2;
    let zone = n * ts;
    if hoist_flag {
        // The hoisting trajectory follows the new zone: same blend, lower speed.
        cycles += 1;
    }
    let hoist = Lspb { start: rope[0], end: rope[1], blend: hoist_blend.min(zone / 2.0), duration: zone };
    // Step 3: the caller resets the reference model to [x_rd, v_rc].
    cycles += 1;
    Replan {
        deviated,
        velocity: v,
        accel: a,
        nominal_samples,
        samples: n as u32,
        velocity_limited,
        accel_limited,
        cycles,
        hoist,
    }
}

/// Where the planner is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    /// In move `index`, sample `k` from its start; `decel` once re-planned.
    Moving { k: u32, decel: Option<Replan> },
    /// Dwelling after move `index`, sample `k` of the dwell.
    Dwelling { k: u32 },
    /// All moves done.
    Finished,
}

/// What the planner did this sample, besides the command.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannerOutput {
    /// The command for the controller.
    pub command: ReferenceCommand,
    /// Index of the current move (the last one once finished).
    pub move_index: usize,
    /// The original (not re-planned, not corrected) reference `[pos, vel, acc]` of x, y, l.
    pub nominal: [[f64; 3]; 3],
    /// The re-plan made at this sample, if any.
    pub replan: Option<Replan>,
    /// True on the sample a move's decelerating zone has ended (the reference is at its target).
    pub move_done: bool,
}

/// The real-time reference generator: runs a [`Plan`] sample by sample.
#[derive(Clone, Copy, Debug)]
pub struct Planner {
    // parameters
    plan: Plan,
    // state
    index: usize,
    phase: Phase,
    /// Reference to snap to at the next sample (end of a decelerating zone).
    snap: Option<[[f64; 2]; 3]>,
}

impl Planner {
    /// A planner at the start of `plan`.
    pub fn new(plan: Plan) -> Self {
        Planner { plan, index: 0, phase: Phase::Moving { k: 0, decel: None }, snap: None }
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// True once every move and dwell is done.
    pub fn finished(&self) -> bool {
        matches!(self.phase, Phase::Finished)
    }

    /// One sample. `reference` is the reference model's state `x_rm[k]` before this sample.
    pub fn step(&mut self, reference: &[[f64; 2]; 3]) -> PlannerOutput {
        let ts = self.plan.ts;
        let m = self.plan.moves[self.index];
        // After a decelerating zone the reference sits on the target at rest up to the rounding
        // of the integration, which the snap removes.
        let reset = self.snap.take();
        let nb = libm::round(m.t_b / ts) as u32;
        let nf = libm::round(m.t_f / ts) as u32;
        let mut out = PlannerOutput {
            command: ReferenceCommand { reset, ..Default::default() },
            move_index: self.index,
            nominal: [[0.0; 3]; 3],
            replan: None,
            move_done: false,
        };
        match self.phase {
            Phase::Moving { k, decel } => {
                let t = k as f64 * ts;
                out.nominal = m.nominal(t);
                if k < nf - nb {
                    let lift = m.lift();
                    out.command.accel = [
                        m.trolley(0).sample_accel(t, ts),
                        m.trolley(1).sample_accel(t, ts),
                        if k < nb { lift.sample_accel(t, ts) } else { 0.0 },
                    ];
                    out.command.zone = if k < nb { Zone::Accelerating } else { Zone::ConstantVelocity };
                    out.command.swing_control = true;
                    self.phase = Phase::Moving { k: k + 1, decel: None };
                } else {
                    let r = match decel {
                        Some(r) => r,
                        None => {
                            let r = replan(
                                [reference[0][0], reference[1][0]],
                                m.to,
                                nb,
                                [reference[2][0], m.rope_end],
                                m.hoist_blend,
                                &self.plan.limits,
                                ts,
                            );
                            out.replan = Some(r);
                            out.command.reset = Some([
                                [r.deviated[0], r.velocity[0]],
                                [r.deviated[1], r.velocity[1]],
                                reference[2],
                            ]);
                            r
                        }
                    };
                    let j = k - (nf - nb);
                    let tj = j as f64 * ts;
                    out.command.accel = [r.accel[0], r.accel[1], r.hoist.sample_accel(tj, ts)];
                    out.command.zone = Zone::Decelerating;
                    if j + 1 >= r.samples {
                        out.move_done = true;
                        self.snap = Some([[m.to[0], 0.0], [m.to[1], 0.0], [m.rope_end, 0.0]]);
                        self.phase = if m.dwell > 0.0 { Phase::Dwelling { k: 0 } } else { self.next_move() };
                    } else {
                        self.phase = Phase::Moving { k: k + 1, decel: Some(r) };
                    }
                }
            }
            Phase::Dwelling { k } => {
                out.nominal = m.nominal(m.t_f);
                out.command.zone = Zone::Dwell;
                let n = libm::round(m.dwell / ts) as u32;
                self.phase = if k + 1 >= n { self.next_move() } else { Phase::Dwelling { k: k + 1 } };
            }
            Phase::Finished => {
                out.nominal = m.nominal(m.t_f);
                out.command.zone = Zone::Idle;
            }
        }
        out
    }

    fn next_move(&mut self) -> Phase {
        if self.index + 1 < self.plan.len {
            self.index += 1;
            Phase::Moving { k: 0, decel: None }
        } else {
            Phase::Finished
        }
    }
}
