//! Moves, plans and their validation; the shortest move within the limits.

use core::fmt;

use crane_model::Workspace;

use super::lspb::Lspb;

/// Most moves a plan holds.
pub const MAX_MOVES: usize = 64;
/// Longest dwell between moves \[s\].
pub const MAX_DWELL: f64 = 3600.0;
/// Longest move or decelerating zone \[s\].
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

pub(super) fn within(value: f64, limit: f64) -> bool {
    libm::fabs(value) <= limit * (1.0 + TOL)
}

/// One point-to-point move and the dwell after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Move {
    /// Trolley start `[x_r0, y_r0]` \[m\].
    pub from: [f64; 2],
    /// Trolley target `[x_rf, y_rf]` \[m\].
    pub to: [f64; 2],
    /// Rope length at pick-up `l_r0` \[m\].
    pub rope_start: f64,
    /// Rope length while carried (`l_rf` of Table 2, reading notes §5) \[m\].
    pub rope_lift: f64,
    /// Rope length at set-down \[m\].
    pub rope_end: f64,
    /// `t_b`, blend time of x and y = length of the accelerating and decelerating zones \[s\].
    pub t_b: f64,
    /// `t_f`, duration of the move \[s\].
    pub t_f: f64,
    /// Blend time of the hoisting LSPBs, `v_lr/a_lr` \[s\].
    pub hoist_blend: f64,
    /// Wait after the move \[s\].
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
    /// Nominal rope length at time `t` into the move \[m\].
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
    /// Nominal rope length at time `t` into the move \[m\]: [`Move::nominal`]'s `[2][0]`, the
    /// same operations without the trolleys' (the shaped source asks for it many times a step).
    pub fn rope_length(&self, t: f64) -> f64 {
        let (l, tl) = self.hoisting(t);
        l.position(tl)
    }
    /// The hoisting LSPB under way at time `t` into the move, and the time into it.
    fn hoisting(&self, t: f64) -> (Lspb, f64) {
        let tl = if t < self.t_f - self.t_b { t } else { t - (self.t_f - self.t_b) };
        (self.rope(t), tl)
    }
    /// Nominal `[position, velocity, acceleration]` of x, y, l at time `t` into the move.
    pub fn nominal(&self, t: f64) -> [[f64; 3]; 3] {
        let x = self.trolley(0);
        let y = self.trolley(1);
        let (l, tl) = self.hoisting(t);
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

impl core::error::Error for PlanError {}

pub(super) fn err(
    move_index: Option<usize>,
    key: &'static str,
    value: f64,
    allowed: &'static str,
) -> PlanError {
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
    /// When each move starts from the plan's start, moves and dwells in sequence \[s\].
    starts: [f64; MAX_MOVES],
    len: usize,
    ts: f64,
    limits: Limits,
    workspace: Workspace,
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
                    return Err(err(s, key, v, "must lie inside the workspace (x, y) or the rope range (l), less supervisor.margin (default 10 mm) at each end"));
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
        let mut starts = [0.0; MAX_MOVES];
        for i in 1..moves.len() {
            starts[i] = starts[i - 1] + moves[i - 1].t_f + moves[i - 1].dwell;
        }
        Ok(Plan { moves: all, starts, len: moves.len(), ts, limits, workspace: *workspace })
    }

    /// The plan that spans what an operator may do from `start = [x, y, l]` \[m\] (manual
    /// operation, [`crate::jog`]): one move that stays on `start` with the trolleys and takes
    /// the rope from `start`'s length to the workspace's longest and then its shortest at the
    /// hoist's full speed. A method builds its gains and schedules from a plan (the rope lengths
    /// it may meet, the hoisting speed condition (43) must hold for); under an operator's jog
    /// this plan is never run, only built from.
    pub fn envelope(
        start: [f64; 3],
        limits: Limits,
        workspace: &Workspace,
        ts: f64,
    ) -> Result<Plan, PlanError> {
        validate_limits(&limits)?;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(err(None, "ts", ts, "must be > 0"));
        }
        let (lo, hi) = (workspace.l.min, workspace.l.max);
        let hb = limits.v_hoist_max / limits.a_hoist_max;
        let span = (hi - start[2]).abs().max(hi - lo);
        // The blend time on whole samples, the hoist at (just under) its full speed over the span.
        let t_b = libm::ceil((span / limits.v_hoist_max + hb).max(2.0 * hb) / ts - 1e-9) * ts;
        let m = Move {
            from: [start[0], start[1]],
            to: [start[0], start[1]],
            rope_start: start[2],
            rope_lift: hi,
            rope_end: lo,
            t_b,
            t_f: 2.0 * t_b,
            hoist_blend: hb,
            dwell: 0.0,
        };
        Plan::new(&[m], limits, workspace, ts)
    }

    /// The moves.
    pub fn moves(&self) -> &[Move] {
        &self.moves[..self.len]
    }

    /// The same plan with every rope length shifted by `offset` \[m\], validated in the same
    /// workspace and limits (a sweep's longer or shorter ropes).
    pub fn with_rope_offset(&self, offset: f64) -> Result<Plan, PlanError> {
        let mut moves = [self.moves[0]; MAX_MOVES];
        for (m, o) in moves.iter_mut().zip(self.moves()) {
            *m = Move {
                rope_start: o.rope_start + offset,
                rope_lift: o.rope_lift + offset,
                rope_end: o.rope_end + offset,
                ..*o
            };
        }
        Plan::new(&moves[..self.len], self.limits, &self.workspace, self.ts)
    }
    /// Sampling time \[s\].
    pub fn ts(&self) -> f64 {
        self.ts
    }
    /// Limits the plan respects.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
    /// The workspace the plan was validated in (its references stay inside it).
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }
    /// Start of the first move `[x, y, l]` \[m\].
    pub fn start(&self) -> [f64; 3] {
        let m = &self.moves[0];
        [m.from[0], m.from[1], m.rope_start]
    }
    /// Largest planned hoisting speed [m/s], for condition (43).
    pub fn max_hoist_speed(&self) -> f64 {
        self.moves().iter().map(Move::max_hoist_speed).fold(0.0, f64::max)
    }
    /// The plan's unshaped `[position, velocity, acceleration]` of x, y, l at time `t` \[s\] from
    /// its start, moves and dwells in sequence (before the start: the start; after the end: the
    /// end). A reference that is not re-planned off its path follows it.
    pub fn nominal_at(&self, t: f64) -> [[f64; 3]; 3] {
        let (m, tm) = self.move_at(t);
        if tm < m.t_f {
            m.nominal(tm)
        } else {
            [[m.to[0], 0.0, 0.0], [m.to[1], 0.0, 0.0], [m.rope_end, 0.0, 0.0]]
        }
    }

    /// The nominal rope length at time `t` \[m\]: [`Plan::nominal_at`]'s `[2][0]`, the same
    /// operations without the trolleys'.
    pub fn rope_at(&self, t: f64) -> f64 {
        let (m, tm) = self.move_at(t);
        if tm < m.t_f {
            m.rope_length(tm)
        } else {
            m.rope_end
        }
    }

    /// The move under way (or last ended) at time `t` \[s\] from the plan's start, and the time
    /// into it (0 before it starts).
    fn move_at(&self, t: f64) -> (&Move, f64) {
        let mut j = 0;
        while j + 1 < self.len && t >= self.starts[j + 1] {
            j += 1;
        }
        (&self.moves[j], (t - self.starts[j]).max(0.0))
    }

    /// When move `j` starts, from the plan's start \[s\].
    pub fn move_start(&self, j: usize) -> f64 {
        self.starts[j]
    }

    /// Nominal duration, moves and dwells \[s\].
    pub fn nominal_duration(&self) -> f64 {
        self.moves().iter().map(|m| m.t_f + m.dwell).sum()
    }
}
