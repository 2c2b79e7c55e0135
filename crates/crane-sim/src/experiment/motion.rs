//! What drives the crane: `[trajectory]` (a preset round trip or explicit moves, the planner's
//! plan), or `[open_loop]` (commands from a schedule, no controller); and `[initial]`, where the
//! simulated crane starts.

use crane_control::planner::{design_move, Limits, Move, Plan, PlanError, Preset};
use crane_model::params::Num;
use crane_model::{State, Workspace};
use crane_runtime::FileError;
use serde::Deserialize;

use super::keys::{finite, Ctx};
use super::MAX_DURATION;
use crate::exact;

/// `[[trajectory.moves]]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MoveSection {
    #[serde(deserialize_with = "exact::arr")]
    to: [f64; 2],
    rope_lift: Option<f64>,
    rope_end: Option<f64>,
    t_b: Option<f64>,
    t_f: Option<f64>,
    hoist_blend: Option<f64>,
    dwell: Option<f64>,
}

/// `[trajectory]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TrajectorySection {
    preset: Option<String>,
    repetitions: Option<i64>,
    dwell: Option<f64>,
    /// Start `[x, y, l]` of explicit moves \[m\].
    #[serde(default, deserialize_with = "exact::opt")]
    start: Option<[f64; 3]>,
    moves: Option<Vec<MoveSection>>,
}

/// `[open_loop]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct OpenLoopSection {
    #[serde(deserialize_with = "exact::rows")]
    schedule: Vec<[f64; 4]>,
}

/// `[initial]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct InitialSection {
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

/// The initial state: at rest at `start` unless `[initial]` says otherwise.
pub(crate) fn initial(ctx: &Ctx, i: Option<InitialSection>, start: [f64; 3]) -> Result<State, FileError> {
    let i = i.unwrap_or_default();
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
    Ok(initial)
}

/// The plan of `[trajectory]` within `limits`, its targets inside `ws`, sampled every `ts`.
pub(crate) fn plan(
    ctx: &Ctx,
    t: &TrajectorySection,
    limits: &Limits,
    ws: &Workspace,
    ts: f64,
) -> Result<Plan, FileError> {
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

/// The schedule of `[open_loop]`: times increasing from 0, commands within `limit`.
pub(crate) fn schedule(ctx: &Ctx, o: &OpenLoopSection, limit: &[f64; 3]) -> Result<Vec<[f64; 4]>, FileError> {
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
                        "row {}: command {v} is invalid: must be within ±{} (controller.command_limit, the drive's unit)",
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

/// `[[operator]]`: from `t` on, the stick at `stick` (`[x, y, l]`, each in `[−1, 1]` of its
/// axis' speed limit, `l` positive lowering), sway suppression on unless `suppression = false`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct OperatorEntry {
    t: f64,
    #[serde(deserialize_with = "exact::arr")]
    stick: [f64; 3],
    suppression: Option<bool>,
}

/// The plan of a scripted operator's run: the envelope from `[trajectory] start` (the only key
/// it takes then; default `[0.05, 0.05, 0.2]`).
pub(crate) fn envelope(
    ctx: &Ctx,
    t: Option<&TrajectorySection>,
    limits: &Limits,
    room: &Workspace,
    ts: f64,
) -> Result<Plan, FileError> {
    if let Some(t) = t {
        let other = [
            ("trajectory.preset", t.preset.is_some()),
            ("trajectory.moves", t.moves.is_some()),
            ("trajectory.repetitions", t.repetitions.is_some()),
            ("trajectory.dwell", t.dwell.is_some()),
        ];
        if let Some((key, _)) = other.iter().find(|(_, given)| *given) {
            return Err(
                ctx.error(key, "an [[operator]] drives the crane: [trajectory] takes only `start`".into())
            );
        }
    }
    let start = t.and_then(|t| t.start).unwrap_or([0.05, 0.05, 0.2]);
    for (k, (v, r)) in start.iter().zip([room.x, room.y, room.l]).enumerate() {
        finite(ctx, "trajectory.start", *v)?;
        if !r.contains(*v) {
            return Err(ctx.error(
                "trajectory.start",
                format!(
                    "{} on {} is outside the operator's room [{}, {}] (the workspace less twice supervisor.margin)",
                    Num(*v),
                    ["x", "y", "l"][k],
                    Num(r.min),
                    Num(r.max)
                ),
            ));
        }
    }
    Plan::envelope(start, *limits, room, ts).map_err(|e| ctx.plan(e, false))
}

/// The scripted operator of `[[operator]]`; a run of it needs `[simulation] duration`, and a
/// method with a manual mode.
pub(crate) fn script(
    ctx: &Ctx,
    entries: &[OperatorEntry],
    duration: Option<f64>,
    method: &crane_methods::MethodSpec,
) -> Result<crane_control::jog::StickScript, FileError> {
    if duration.is_none() {
        return Err(ctx.error(
            "simulation.duration",
            "missing: an [[operator]]'s run has no end of its own; give its length [s]".into(),
        ));
    }
    crane_methods::manual_shaping(method).map_err(|m| ctx.error("controller.method", m))?;
    let e: Vec<crane_control::jog::StickEntry> = entries
        .iter()
        .map(|e| crane_control::jog::StickEntry {
            t: e.t,
            stick: e.stick,
            suppression: e.suppression.unwrap_or(true),
        })
        .collect();
    crane_control::jog::StickScript::new(&e)
        .map_err(|p| ctx.error(p.key, format!("{} is invalid: {}", Num(p.value), p.allowed)))
}
