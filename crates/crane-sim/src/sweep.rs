//! Robustness sweeps: the same experiment on many simulated cranes drawn at random from the
//! `[sweep]` ranges ([`SweepConfig`]), while the controller keeps the nominal model.
//!
//! Run `i` of a sweep with seed `s` draws its crane from `Rng::for_stream(s, i)` alone, so it can
//! be reproduced by itself whatever the number of threads or runs; with a space-filling design
//! ([`crate::sampling`]) it takes it from point `i` of the design, a function of `(s, N, i)`. What a run drew and what came
//! out of it is one row of the runs table (`runs.csv`, its schema `runs.json`), described by the
//! signal schema as a log is ([`visit_run`]); the summary's statistics are those of the table's
//! figures, by the same names ([`visit_figures`]).

use std::collections::BTreeMap;

use crane_control::signals::{Signal, Value};
use crane_model::rng::Rng;
use crane_model::Gust;
use crane_runtime::output::{Cell, Rows};
use crane_runtime::Metrics;
use serde::{Deserialize, Serialize};

use crate::experiment::{Drive, Experiment, Span, SweepConfig};
use crate::run::run_metrics;
use crate::sampling::Design;

/// One drawn crane. As JSON, a quantity not drawn (NaN) is `null` and reads back as NaN.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Draw {
    /// Run index.
    pub index: u64,
    /// Load mass \[kg\].
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub load_mass: f64,
    /// Rope offset \[m\].
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub rope_offset: f64,
    /// Friction scales `[x, y, l]`.
    #[serde(deserialize_with = "crane_runtime::nullable::reals")]
    pub friction_scale: [f64; 3],
    /// Damping scale.
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub damping_scale: f64,
    /// Gust force `[F_x, F_y]` \[N\].
    #[serde(deserialize_with = "crane_runtime::nullable::reals")]
    pub gust_force: [f64; 2],
    /// Gust start \[s\].
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub gust_start: f64,
    /// Gust duration \[s\].
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub gust_duration: f64,
    /// Position noise \[m\].
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub position_noise: f64,
    /// Angle noise \[rad\].
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub angle_noise: f64,
    /// Initial swing `[θx, θy]` \[rad\].
    #[serde(deserialize_with = "crane_runtime::nullable::reals")]
    pub initial_swing: [f64; 2],
}

/// One run of a sweep: what was drawn and what came out (as JSON `{"draw": …, "result": {"Ok":
/// METRICS}}` or `{"Err": "why"}`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// The crane.
    pub draw: Draw,
    /// Its metrics, or why the run failed.
    pub result: Result<Metrics, String>,
}

impl SweepConfig {
    /// The crane of run `index` of the uniform design: its quantities drawn in turn from
    /// `Rng::for_stream(seed, index)`.
    pub fn draw(&self, seed: u64, index: u64) -> Draw {
        let mut rng = Rng::for_stream(seed, index);
        self.draw_by(index, &mut |_, [a, b]| rng.uniform(a, b))
    }

    /// The crane of run `index` of `design`: [`SweepConfig::draw`] for the uniform design, else
    /// each quantity `a + (b − a)·u` from dimension `d` of the design's point (the same map).
    pub fn draw_in(&self, design: &Design, index: u64) -> Draw {
        match design.point(index) {
            None => self.draw(design.seed, index),
            Some(p) => self.draw_by(index, &mut |d, [a, b]| a + (b - a) * p[d]),
        }
    }

    /// The crane of run `index`, `value(d, span)` giving the quantity of dimension `d` (of
    /// [`crate::sampling::DIMS`]) drawn in `span`, called only for the quantities drawn, in
    /// dimension order.
    fn draw_by(&self, index: u64, value: &mut dyn FnMut(usize, Span) -> f64) -> Draw {
        let mut u = |d: usize, s: Option<Span>, nominal: f64| match s {
            Some(span) => value(d, span),
            None => nominal,
        };
        let load_mass = u(0, self.load_mass, f64::NAN);
        let rope_offset = u(1, self.rope_offset, 0.0);
        let fs = self.friction_scale.map(|f| f.map(Some));
        let friction_scale = [
            u(2, fs.map(|f| f[0]).unwrap_or(None), 1.0),
            u(3, fs.map(|f| f[1]).unwrap_or(None), 1.0),
            u(4, fs.map(|f| f[2]).unwrap_or(None), 1.0),
        ];
        let damping_scale = u(5, self.damping_scale, 1.0);
        let force = u(6, self.gust_force, 0.0);
        let direction = u(7, Some([0.0, core::f64::consts::TAU]), 0.0);
        let gust_start = u(8, self.gust_start, 0.0);
        let gust_duration = u(9, self.gust_duration, 0.0);
        let position_noise = u(10, self.position_noise, f64::NAN);
        let angle_noise = u(11, self.angle_noise, f64::NAN);
        let swing = u(12, self.initial_swing, 0.0);
        let swing_direction = u(13, Some([0.0, core::f64::consts::TAU]), 0.0);
        Draw {
            index,
            load_mass,
            rope_offset,
            friction_scale,
            damping_scale,
            gust_force: [force * direction.cos(), force * direction.sin()],
            gust_start,
            gust_duration,
            position_noise,
            angle_noise,
            initial_swing: [swing * swing_direction.cos(), swing * swing_direction.sin()],
        }
    }

    /// The experiment of a draw: the simulated crane changed, the controller nominal.
    pub fn apply(&self, exp: &Experiment, d: &Draw, seed: u64) -> Result<Experiment, String> {
        let mut e = exp.clone();
        let p = &mut e.plant.params;
        if d.load_mass.is_finite() {
            p.load_mass = d.load_mass;
        }
        for (i, a) in [&mut p.x, &mut p.y, &mut p.l].into_iter().enumerate() {
            a.coulomb_pos *= d.friction_scale[i];
            a.coulomb_neg *= d.friction_scale[i];
            a.damping *= d.damping_scale;
        }
        if d.gust_duration > 0.0 && (d.gust_force[0] != 0.0 || d.gust_force[1] != 0.0) {
            let mut wind = e.plant.wind;
            if let Some(slot) = wind.gusts.iter_mut().find(|g| g.is_none()) {
                *slot = Some(Gust {
                    start: d.gust_start,
                    duration: d.gust_duration,
                    force: [d.gust_force[0], d.gust_force[1], 0.0],
                });
            }
            e.plant.wind = wind;
        }
        if d.position_noise.is_finite() {
            e.sensors.position_noise = d.position_noise;
        }
        if d.angle_noise.is_finite() {
            e.sensors.angle_noise = d.angle_noise;
        }
        e.sensors.seed = crane_model::rng::splitmix64(seed ^ d.index.wrapping_mul(0x9E37_79B9_7F4A_7C15));
        if let Drive::ClosedLoop(plan) = &exp.drive {
            let shifted = plan.with_rope_offset(d.rope_offset).map_err(|e| e.to_string())?;
            e.initial.q[2] = shifted.start()[2];
            e.drive = Drive::ClosedLoop(Box::new(shifted));
        }
        e.initial.q[3] += d.initial_swing[0];
        e.initial.q[4] += d.initial_swing[1];
        Ok(e)
    }
}

/// Runs sweep run `index` of the uniform design (metrics only, no log).
pub fn run_one(exp: &Experiment, cfg: &SweepConfig, seed: u64, index: u64) -> SweepRow {
    run_one_in(exp, cfg, &Design::uniform(seed), index)
}

/// Runs sweep run `index` of `design` (metrics only, no log): the same crane whatever the
/// method, so that runs of two methods with the same design and index are paired.
pub fn run_one_in(exp: &Experiment, cfg: &SweepConfig, design: &Design, index: u64) -> SweepRow {
    let draw = cfg.draw_in(design, index);
    let result = cfg.apply(exp, &draw, design.seed).and_then(|e| run_metrics(&e).map_err(|x| x.to_string()));
    SweepRow { draw, result }
}

/// The figures of a run that a sweep tabulates and summarises, each with its name, unit and
/// meaning: `f` is called once per figure, in a fixed order, with NaN where the run has none.
/// `command_unit` is the unit of the drives' commands.
pub fn visit_figures(m: &Metrics, command_unit: &'static str, f: &mut dyn FnMut(&Signal, f64)) {
    // NaN unless every planned move arrived (a move that never started has no time either).
    let longest = if m.moves_arrived < m.moves_planned {
        f64::NAN
    } else {
        m.move_time_s.iter().try_fold(f64::NAN, |a: f64, t| t.actual.map(|v| a.max(v))).unwrap_or(f64::NAN)
    };
    f(
        &Signal::new("max_swing_deg", "deg", "largest swing, the larger of theta_x and theta_y"),
        m.max_swing_deg.x.max(m.max_swing_deg.y),
    );
    f(
        &Signal::new(
            "residual_swing_deg",
            "deg",
            "largest swing in the dwells after the moves, either angle",
        ),
        m.residual_swing_deg.x.max(m.residual_swing_deg.y),
    );
    f(
        &Signal::new("final_error_mm", "mm", "largest error of the trolley at the arrivals, the larger of x and y (empty or NaN: a move did not arrive)"),
        m.final_error_mm.x.max(m.final_error_mm.y),
    );
    let max_command = m.max_command.x.max(m.max_command.y).max(m.max_command.l);
    f(
        &Signal::new("max_command", command_unit, "largest command of any drive, in the drives' unit"),
        max_command,
    );
    f(
        &Signal::new("arrival_swing_deg", "deg", "arrival swing: the largest swing amplitude from a move's arrival to the end of its dwell, worst move"),
        m.arrival_swing_deg.unwrap_or(f64::NAN),
    );
    f(
        &Signal::new(
            "settled_error_mm",
            "mm",
            "largest error of the trolley at the end of the dwells, the larger of x and y",
        ),
        m.settled_error_mm.x.max(m.settled_error_mm.y),
    );
    f(&Signal::new("longest_move_s", "s", "longest move of the run, from its start to its arrival"), longest);
    f(
        &Signal::new(
            "max_voltage_v",
            command_unit,
            "alias of max_command kept for one release (in the drives' unit, whatever its name says)",
        ),
        max_command,
    );
}

/// The unit of the drives' commands, `-` where they differ.
pub fn command_unit(exp: &Experiment) -> &'static str {
    match exp.description.crane.command_units() {
        [a, b, c] if a == b && b == c => a,
        _ => "-",
    }
}

/// What run `d` drew, by the runs table's names, units and meanings (the nominal value where a
/// quantity was not drawn): `f` is called once per drawn quantity, in the table's order.
pub fn visit_draw(d: &Draw, nominal_mass: f64, f: &mut dyn FnMut(&Signal, f64)) {
    let drawn = [
        ("load_mass", "kg", "load mass", if d.load_mass.is_finite() { d.load_mass } else { nominal_mass }),
        ("rope_offset", "m", "offset added to every rope length of the moves", d.rope_offset),
        ("friction_x", "-", "scale of the x axis' Coulomb friction", d.friction_scale[0]),
        ("friction_y", "-", "scale of the y axis' Coulomb friction", d.friction_scale[1]),
        ("friction_l", "-", "scale of the hoist's Coulomb friction", d.friction_scale[2]),
        ("damping_scale", "-", "scale of every axis' viscous damping", d.damping_scale),
        ("gust_fx", "N", "the gust's peak force along x", d.gust_force[0]),
        ("gust_fy", "N", "the gust's peak force along y", d.gust_force[1]),
        ("gust_start", "s", "when the gust starts", d.gust_start),
        ("gust_duration", "s", "how long the gust lasts", d.gust_duration),
        (
            "position_noise",
            "m",
            "encoder noise on positions (standard deviation)",
            if d.position_noise.is_finite() { d.position_noise } else { 0.0 },
        ),
        (
            "angle_noise",
            "rad",
            "encoder noise on angles (standard deviation)",
            if d.angle_noise.is_finite() { d.angle_noise } else { 0.0 },
        ),
        ("swing0_x", "rad", "initial swing theta_x", d.initial_swing[0]),
        ("swing0_y", "rad", "initial swing theta_y", d.initial_swing[1]),
    ];
    for (name, unit, doc, v) in drawn {
        f(&Signal::new(name, unit, doc), v);
    }
}

/// One row of the runs table: what was drawn (the nominal value where a quantity was not), the
/// run's figures, whether a drive saturated, the fault, and the error of a run that failed; `f`
/// is called once per column, in a fixed order.
pub fn visit_run(
    r: &SweepRow,
    nominal_mass: f64,
    command_unit: &'static str,
    f: &mut dyn FnMut(&Signal, Cell),
) {
    let d = &r.draw;
    f(
        &Signal::new("index", "-", "run index: the run is reproduced alone from (seed, index)"),
        Cell::from(Value::Int(d.index as i64)),
    );
    visit_draw(d, nominal_mass, &mut |s, v| f(s, Cell::Real(v)));
    const SATURATED: Signal =
        Signal::new("saturated", "", "true when a drive's command reached its limit in the run");
    const FAULT: Signal =
        Signal::new("fault", "", "the fault the supervisor latched, kind:channel (empty: none)");
    const ERROR: Signal = Signal::new("error", "", "why the run failed to simulate (empty: it ran)");
    const OUTCOME: Signal = Signal::new(
        "outcome",
        "",
        "how the run ended: completed, fault_stop, end_stop or incomplete (empty: it failed to simulate)",
    );
    const ARRIVED: Signal = Signal::new("moves_arrived", "-", "moves that arrived, of the plan's");
    match &r.result {
        Ok(m) => {
            visit_figures(m, command_unit, &mut |s, v| f(s, Cell::Real(v)));
            let sat =
                m.saturated_fraction.x > 0.0 || m.saturated_fraction.y > 0.0 || m.saturated_fraction.l > 0.0;
            f(&SATURATED, Cell::Text(sat.to_string()));
            f(
                &FAULT,
                Cell::Text(m.fault.as_ref().map(|x| format!("{}:{}", x.kind, x.channel)).unwrap_or_default()),
            );
            f(&ERROR, Cell::Text(String::new()));
            f(&OUTCOME, Cell::Text(m.outcome.clone()));
            f(&ARRIVED, Cell::from(Value::Int(m.moves_arrived as i64)));
        }
        Err(e) => {
            visit_figures(&Metrics::default(), command_unit, &mut |s, _| f(s, Cell::Real(f64::NAN)));
            f(&SATURATED, Cell::Text(String::new()));
            f(&FAULT, Cell::Text(String::new()));
            f(&ERROR, Cell::Text(e.clone()));
            f(&OUTCOME, Cell::Text(String::new()));
            f(&ARRIVED, Cell::Real(f64::NAN));
        }
    }
}

/// The runs table of a sweep of `exp`.
pub fn runs_table(exp: &Experiment, rows: &[SweepRow]) -> Rows {
    runs_table_of(exp.plant.params.load_mass, command_unit(exp), rows)
}

/// The runs table of a sweep whose simulated crane's nominal load is `mass` \[kg\] (the value
/// of a run that drew none) and whose drives command in `unit` ([`command_unit`]).
pub fn runs_table_of(mass: f64, unit: &'static str, rows: &[SweepRow]) -> Rows {
    let mut columns = Vec::new();
    let template = SweepRow { draw: Draw::default(), result: Err(String::new()) };
    visit_run(rows.first().unwrap_or(&template), mass, unit, &mut |s, _| columns.push(*s));
    let mut table = Rows::new(columns);
    for r in rows {
        let mut cells = Vec::with_capacity(28);
        visit_run(r, mass, unit, &mut |_, c| cells.push(c));
        table.push(cells);
    }
    table
}

/// Median, 95th and 99th percentiles and the worst of a sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Stats {
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub worst: f64,
}

impl Stats {
    /// Of the finite `values` (nearest-rank percentiles); `None` when there are none, so that no
    /// statistic of nothing reads as a perfect 0.
    pub fn of(values: &mut Vec<f64>) -> Option<Self> {
        values.retain(|v| v.is_finite());
        if values.is_empty() {
            return None;
        }
        values.sort_by(|a, b| a.total_cmp(b));
        let rank = |p: f64| values[((p * values.len() as f64).ceil() as usize).clamp(1, values.len()) - 1];
        Some(Stats { median: rank(0.5), p95: rank(0.95), p99: rank(0.99), worst: values[values.len() - 1] })
    }
}

/// The summary of a sweep.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// Runs asked for.
    pub runs_requested: u64,
    /// Runs done.
    pub runs_done: u64,
    /// Runs that failed to simulate.
    pub runs_failed: u64,
    /// Seed.
    pub seed: u64,
    /// The method.
    pub method: String,
    /// The same as `method` (the name older summaries used).
    pub scenario: String,
    /// Median, p95, p99 and worst of each figure of [`visit_figures`], by its name (`null` where
    /// no run has the figure).
    #[serde(flatten)]
    pub figures: BTreeMap<&'static str, Option<Stats>>,
    /// Runs in which some move did not end within 1 mm on x and y: its final error exceeds 1 mm,
    /// or it did not arrive.
    pub violations_final_error: u64,
    /// Runs that hit a command limit.
    pub violations_saturation: u64,
    /// Runs in which a fault was detected.
    pub violations_fault: u64,
    /// Runs that did not complete every move (a fault stop, an end stop, or cut short).
    pub runs_incomplete: u64,
}

impl Summary {
    /// The statistics of the figure `name`.
    pub fn figure(&self, name: &str) -> Option<Stats> {
        self.figures.get(name).copied().flatten()
    }
}

/// Summarises the rows.
pub fn summarize(rows: &[SweepRow], requested: u64, seed: u64, method: &str) -> Summary {
    let mut cols: Vec<(&'static str, Vec<f64>)> = Vec::new();
    visit_figures(&Metrics::default(), "", &mut |s, _| cols.push((s.name, Vec::with_capacity(rows.len()))));
    let mut s = Summary {
        runs_requested: requested,
        seed,
        method: method.into(),
        scenario: method.into(),
        ..Default::default()
    };
    for r in rows {
        s.runs_done += 1;
        match &r.result {
            Ok(m) => {
                let mut j = 0;
                visit_figures(m, "", &mut |_, v| {
                    cols[j].1.push(v);
                    j += 1;
                });
                if m.final_error_mm.x > 1.0 || m.final_error_mm.y > 1.0 || m.moves_within_1mm < m.moves {
                    s.violations_final_error += 1;
                }
                if m.saturated_fraction.x > 0.0
                    || m.saturated_fraction.y > 0.0
                    || m.saturated_fraction.l > 0.0
                {
                    s.violations_saturation += 1;
                }
                if m.fault.is_some() {
                    s.violations_fault += 1;
                }
                if !m.completed() {
                    s.runs_incomplete += 1;
                }
            }
            Err(_) => s.runs_failed += 1,
        }
    }
    s.figures = cols.into_iter().map(|(name, mut v)| (name, Stats::of(&mut v))).collect();
    s
}
