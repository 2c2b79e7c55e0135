//! The world around the controller: `[workspace]`, `[limits]`, `[wind]`, `[simulation]` and
//! `[supervisor]`.

use crane_control::planner::Limits;
use crane_control::supervisor::SupervisorConfig;
use crane_model::params::Num;
use crane_model::plant::MAX_GUSTS;
use crane_model::{CraneParams, Gust, RandomWind, Wind, Workspace};
use crane_runtime::FileError;
use serde::Deserialize;

use super::keys::Ctx;
use super::{MAX_DURATION, MAX_SAMPLES, TS};
use crate::exact;

/// `[limits]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LimitsSection {
    v_max: Option<f64>,
    a_max: Option<f64>,
    v_hoist_max: Option<f64>,
    a_hoist_max: Option<f64>,
}

/// `[simulation]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SimulationSection {
    duration: Option<f64>,
    ts: Option<f64>,
    substeps: Option<i64>,
}

/// `[wind]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct WindSection {
    #[serde(default, deserialize_with = "exact::opt")]
    constant: Option<[f64; 3]>,
    gusts: Option<Vec<Gust>>,
    random: Option<RandomWind>,
}

/// Thresholds of the fault detection (see `crane_control::supervisor`), SI units.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SupervisorSection {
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
    /// The cranes the frozen check takes for healthy (`crane_control::supervisor::CraneSpread`):
    /// least and largest Coulomb friction, largest damping, lightest and heaviest load, each
    /// times the believed.
    #[serde(default, deserialize_with = "exact::opt")]
    friction_spread: Option<[f64; 2]>,
    damping_spread: Option<f64>,
    #[serde(default, deserialize_with = "exact::opt")]
    load_spread: Option<[f64; 2]>,
    lost_time: Option<f64>,
    pub(crate) margin: Option<f64>,
}

/// The workspace of `[workspace]` (the rig's unless given), validated: ordered, and within
/// ±10 km, which keeps every distance meaningful (and finite).
pub(crate) fn workspace(ctx: &Ctx, w: Option<Workspace>) -> Result<Workspace, FileError> {
    let w = w.unwrap_or_default();
    w.validate().map_err(|e| ctx.param("", e))?;
    for (axis, r) in [("x", w.x), ("y", w.y), ("l", w.l)] {
        for (end, v) in [("min", r.min), ("max", r.max)] {
            if !(v.is_finite() && v.abs() <= 1e4) {
                let key = format!("workspace.{axis}.{end}");
                return Err(ctx.error(&key, format!("{} is invalid: must be in [-10000, 10000] m", Num(v))));
            }
        }
    }
    Ok(w)
}

/// The wind of `[wind]` on the simulated crane `plant` (none without the section): at most
/// [`MAX_GUSTS`] gusts, no force beyond twice the load's weight (a wind that holds the load beyond
/// 63° is outside the model).
pub(crate) fn wind(ctx: &Ctx, w: Option<&WindSection>, plant: &CraneParams) -> Result<Wind, FileError> {
    let Some(w) = w else { return Ok(Wind::default()) };
    let mut wind = Wind { constant: w.constant.unwrap_or([0.0; 3]), random: w.random, ..Default::default() };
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
    let weight = plant.load_mass * plant.gravity;
    let strong = |key: &str, f: f64| -> Result<(), FileError> {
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
    Ok(wind)
}

/// The simulation's sampling time, duration and substeps of `[simulation]`.
pub(crate) struct Simulation {
    /// `Ts` \[s\].
    pub ts: f64,
    /// How long to simulate \[s\]; `None`: until the plan is done.
    pub duration: Option<f64>,
    /// RK4 substeps per sample, where given.
    pub substeps: Option<u32>,
}

/// `[simulation]`, validated: `ts` within the controller's range, a duration and a sample count
/// a run can hold.
pub(crate) fn simulation(ctx: &Ctx, s: Option<SimulationSection>) -> Result<Simulation, FileError> {
    let sim = s.unwrap_or_default();
    let mut substeps = None;
    if let Some(n) = sim.substeps {
        if !(1..=crane_model::plant::MAX_SUBSTEPS as i64).contains(&n) {
            return Err(
                ctx.error("simulation.substeps", format!("{n} is invalid: must be an integer in [1, 10000]"))
            );
        }
        substeps = Some(n as u32);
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
    Ok(Simulation { ts, duration, substeps })
}

/// The planner's limits of `[limits]` (the paper's unless given; the plan validates them).
pub(crate) fn limits(l: Option<&LimitsSection>) -> Limits {
    let mut limits = Limits::default();
    if let Some(l) = l {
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
    limits
}

/// `base` with the thresholds `[supervisor]` gives, validated.
pub(crate) fn supervisor(
    ctx: &Ctx,
    s: Option<&SupervisorSection>,
    mut supervisor: SupervisorConfig,
) -> Result<SupervisorConfig, FileError> {
    if let Some(s) = s {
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
        if let Some(v) = s.friction_spread {
            supervisor.spread.friction = v;
        }
        set(&mut supervisor.spread.damping, s.damping_spread);
        if let Some(v) = s.load_spread {
            supervisor.spread.load = v;
        }
        set(&mut supervisor.lost_time, s.lost_time);
        set(&mut supervisor.margin, s.margin);
    }
    supervisor.validate().map_err(|e| ctx.param("", e))?;
    Ok(supervisor)
}
