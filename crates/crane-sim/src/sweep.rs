//! Robustness sweeps: the same experiment on many simulated cranes drawn at random from ranges,
//! while the controller keeps the nominal model.
//!
//! Run `i` of a sweep with seed `s` draws its crane from `Rng::for_stream(s, i)` alone, so it can
//! be reproduced by itself whatever the number of threads or runs.

use crane_control::planner::{Move, Plan};
use crane_model::rng::Rng;
use crane_model::Gust;
use serde::{Deserialize, Serialize};

use crate::experiment::{locate_key, Drive, Experiment, ExperimentError};
use crate::metrics::Metrics;
use crate::run::run_metrics;

/// A closed interval `[lo, hi]` to draw from uniformly.
pub type Span = [f64; 2];

/// The `[sweep]` section: what varies, and over which ranges. Missing keys keep the nominal
/// value; without a `[sweep]` section the defaults below apply.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepConfig {
    /// Load mass \[kg\]; default `[0.6, 1.0]` (0.8 ± 25 %).
    #[serde(deserialize_with = "crate::exact::opt")]
    pub load_mass: Option<Span>,
    /// Offset added to every rope length of the moves \[m\]; default `[0, 0.2]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub rope_offset: Option<Span>,
    /// Scale of the Coulomb friction per axis `[x, y, l]`; default `[0.5, 1.5]` each.
    #[serde(deserialize_with = "crate::exact::opt_spans3")]
    pub friction_scale: Option<[Span; 3]>,
    /// Scale of the viscous damping of all axes; default `[0.8, 1.2]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub damping_scale: Option<Span>,
    /// Peak force of one horizontal wind gust in a random direction \[N\]; default `[0, 0.5]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub gust_force: Option<Span>,
    /// Start of the gust \[s\]; default `[0, 5]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub gust_start: Option<Span>,
    /// Duration of the gust \[s\]; default `[0.1, 0.5]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub gust_duration: Option<Span>,
    /// Encoder noise on positions \[m\]; default `[0, 5e-5]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub position_noise: Option<Span>,
    /// Encoder noise on angles \[rad\]; default `[0, 1e-3]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub angle_noise: Option<Span>,
    /// Initial swing amplitude in a random direction \[rad\]; default `[0, 0.035]` (2°).
    #[serde(deserialize_with = "crate::exact::opt")]
    pub initial_swing: Option<Span>,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            load_mass: Some([0.6, 1.0]),
            rope_offset: Some([0.0, 0.2]),
            friction_scale: Some([[0.5, 1.5]; 3]),
            damping_scale: Some([0.8, 1.2]),
            gust_force: Some([0.0, 0.5]),
            gust_start: Some([0.0, 5.0]),
            gust_duration: Some([0.1, 0.5]),
            position_noise: Some([0.0, 5e-5]),
            angle_noise: Some([0.0, 1e-3]),
            initial_swing: Some([0.0, 0.035]),
        }
    }
}

/// One drawn crane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Draw {
    /// Run index.
    pub index: u64,
    /// Load mass \[kg\].
    pub load_mass: f64,
    /// Rope offset \[m\].
    pub rope_offset: f64,
    /// Friction scales `[x, y, l]`.
    pub friction_scale: [f64; 3],
    /// Damping scale.
    pub damping_scale: f64,
    /// Gust force `[F_x, F_y]` \[N\].
    pub gust_force: [f64; 2],
    /// Gust start \[s\].
    pub gust_start: f64,
    /// Gust duration \[s\].
    pub gust_duration: f64,
    /// Position noise \[m\].
    pub position_noise: f64,
    /// Angle noise \[rad\].
    pub angle_noise: f64,
    /// Initial swing `[θx, θy]` \[rad\].
    pub initial_swing: [f64; 2],
}

/// One run of a sweep: what was drawn and what came out.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    /// The crane.
    pub draw: Draw,
    /// Its metrics, or why the run failed.
    pub result: Result<Metrics, String>,
}

fn check_span(key: &str, s: Option<Span>, lo: f64, hi: f64) -> Result<(), (String, String)> {
    if let Some([a, b]) = s {
        if !(a.is_finite() && b.is_finite() && a <= b && a >= lo && b <= hi) {
            return Err((
                format!("sweep.{key}"),
                format!("[{a}, {b}] is invalid: must be an ordered range inside [{lo}, {hi}]"),
            ));
        }
    }
    Ok(())
}

impl SweepConfig {
    /// Validates the ranges against the experiment (the rope offsets must keep the plan valid).
    pub fn validate(&self, exp: &Experiment) -> Result<(), (String, String)> {
        check_span("load_mass", self.load_mass, 1e-3, 1e3)?;
        check_span("rope_offset", self.rope_offset, -1.0, 1.0)?;
        if let Some(f) = self.friction_scale {
            for s in f {
                check_span("friction_scale", Some(s), 0.0, 100.0)?;
            }
        }
        check_span("damping_scale", self.damping_scale, 1e-3, 100.0)?;
        check_span("gust_force", self.gust_force, 0.0, 1e3)?;
        check_span("gust_start", self.gust_start, 0.0, 1e5)?;
        check_span("gust_duration", self.gust_duration, 0.0, 1e5)?;
        check_span("position_noise", self.position_noise, 0.0, 0.1)?;
        check_span("angle_noise", self.angle_noise, 0.0, 0.1)?;
        check_span("initial_swing", self.initial_swing, 0.0, 1.0)?;
        if let (Some([a, b]), Drive::ClosedLoop(plan)) = (self.rope_offset, &exp.drive) {
            for off in [a, b] {
                shifted(plan, off)
                    .map_err(|e| ("sweep.rope_offset".into(), format!("offset {off} m: {e}")))?;
            }
        }
        if let Drive::OpenLoop(_) = exp.drive {
            return Err(("sweep".into(), "a sweep needs a [trajectory]: it tests the controller".into()));
        }
        Ok(())
    }

    /// The crane of run `index`.
    pub fn draw(&self, seed: u64, index: u64) -> Draw {
        let mut rng = Rng::for_stream(seed, index);
        let mut u = |s: Option<Span>, nominal: f64| match s {
            Some([a, b]) => rng.uniform(a, b),
            None => nominal,
        };
        let load_mass = u(self.load_mass, f64::NAN);
        let rope_offset = u(self.rope_offset, 0.0);
        let fs = self.friction_scale.map(|f| f.map(Some));
        let friction_scale = [
            u(fs.map(|f| f[0]).unwrap_or(None), 1.0),
            u(fs.map(|f| f[1]).unwrap_or(None), 1.0),
            u(fs.map(|f| f[2]).unwrap_or(None), 1.0),
        ];
        let damping_scale = u(self.damping_scale, 1.0);
        let force = u(self.gust_force, 0.0);
        let direction = u(Some([0.0, core::f64::consts::TAU]), 0.0);
        let gust_start = u(self.gust_start, 0.0);
        let gust_duration = u(self.gust_duration, 0.0);
        let position_noise = u(self.position_noise, f64::NAN);
        let angle_noise = u(self.angle_noise, f64::NAN);
        let swing = u(self.initial_swing, 0.0);
        let swing_direction = u(Some([0.0, core::f64::consts::TAU]), 0.0);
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
            let shifted = shifted(plan, d.rope_offset)?;
            e.initial.q[2] = shifted.start()[2];
            e.drive = Drive::ClosedLoop(Box::new(shifted));
        }
        e.initial.q[3] += d.initial_swing[0];
        e.initial.q[4] += d.initial_swing[1];
        Ok(e)
    }
}

/// The plan with every rope length shifted by `offset` \[m\].
fn shifted(plan: &Plan, offset: f64) -> Result<Plan, String> {
    let moves: Vec<Move> = plan
        .moves()
        .iter()
        .map(|m| Move {
            rope_start: m.rope_start + offset,
            rope_lift: m.rope_lift + offset,
            rope_end: m.rope_end + offset,
            ..*m
        })
        .collect();
    // In the workspace the plan was validated in (less the supervisor's margin), as the file's was.
    Plan::new(&moves, *plan.limits(), plan.workspace(), plan.ts()).map_err(|e| e.to_string())
}

/// Runs sweep run `index` (metrics only, no log).
pub fn run_one(exp: &Experiment, cfg: &SweepConfig, seed: u64, index: u64) -> SweepRow {
    let draw = cfg.draw(seed, index);
    let result = cfg.apply(exp, &draw, seed).and_then(|e| run_metrics(&e).map_err(|x| x.to_string()));
    SweepRow { draw, result }
}

#[derive(Deserialize)]
struct SweepDocument {
    sweep: Option<SweepConfig>,
}

/// Reads an experiment file and its `[sweep]` section (`None` when it has none).
pub fn load(path: &std::path::Path) -> Result<(Experiment, Option<SweepConfig>), ExperimentError> {
    let (src, file, name) = crate::experiment::read(path)?;
    parse_document(&src, &file, &name)
}

/// Parses an experiment and its `[sweep]` section.
pub fn parse_document(
    src: &str,
    file: &str,
    name: &str,
) -> Result<(Experiment, Option<SweepConfig>), ExperimentError> {
    let exp = crate::experiment::parse(src, file, name)?;
    let spec = parse_spec(src, file, &exp)?;
    Ok((exp, spec))
}

/// The `[sweep]` section of an experiment file, if it has one; errors name the file, the line and
/// the key. The experiment itself is read by [`crate::experiment::parse`].
pub fn parse_spec(src: &str, file: &str, exp: &Experiment) -> Result<Option<SweepConfig>, ExperimentError> {
    let doc: SweepDocument = toml::from_str(src).map_err(|e| crate::experiment::toml_error(src, file, &e))?;
    if let Some(cfg) = &doc.sweep {
        cfg.validate(exp).map_err(|(key, message)| ExperimentError {
            file: file.to_string(),
            line: locate_key(src, &key).or_else(|| locate_key(src, "sweep")),
            key: Some(key),
            message,
        })?;
    }
    Ok(doc.sweep)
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
    /// Largest swing over both angles \[deg\].
    pub max_swing_deg: Option<Stats>,
    /// Residual swing over both angles \[deg\].
    pub residual_swing_deg: Option<Stats>,
    /// Final error, larger of x and y \[mm\].
    pub final_error_mm: Option<Stats>,
    /// Largest voltage over the axes \[V\].
    pub max_voltage_v: Option<Stats>,
    /// Arrival swing (worst move, from its arrival to the end of its dwell) \[deg\].
    pub arrival_swing_deg: Option<Stats>,
    /// Settled error, larger of x and y at the end of the dwells \[mm\].
    pub settled_error_mm: Option<Stats>,
    /// Longest move of the run, from its start to its arrival \[s\] (a move that waits to
    /// arrive in position takes longer than its path).
    pub longest_move_s: Option<Stats>,
    /// Runs whose final error exceeds 1 mm on x or y.
    pub violations_final_error: u64,
    /// Runs that hit a voltage limit.
    pub violations_saturation: u64,
    /// Runs in which a fault was detected.
    pub violations_fault: u64,
    /// Runs that did not complete every move (a fault stop, an end stop, or cut short).
    pub runs_incomplete: u64,
}

/// Per-run numbers the summary and histograms use: `(max swing, residual swing, final error,
/// max voltage, arrival swing, settled error, longest move)`; NaN where a run has none.
pub fn key_figures(m: &Metrics) -> [f64; 7] {
    // NaN unless every move arrived.
    let longest =
        m.move_time_s.iter().try_fold(f64::NAN, |a: f64, t| t.actual.map(|v| a.max(v))).unwrap_or(f64::NAN);
    [
        m.max_swing_deg.x.max(m.max_swing_deg.y),
        m.residual_swing_deg.x.max(m.residual_swing_deg.y),
        m.final_error_mm.x.max(m.final_error_mm.y),
        m.max_voltage_v.x.max(m.max_voltage_v.y).max(m.max_voltage_v.l),
        m.arrival_swing_deg.unwrap_or(f64::NAN),
        m.settled_error_mm.x.max(m.settled_error_mm.y),
        longest,
    ]
}

/// Summarises the rows.
pub fn summarize(rows: &[SweepRow], requested: u64, seed: u64, method: &str) -> Summary {
    let mut cols: [Vec<f64>; 7] = Default::default();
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
                for (c, v) in cols.iter_mut().zip(key_figures(m)) {
                    c.push(v);
                }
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
                if m.outcome != "completed" {
                    s.runs_incomplete += 1;
                }
            }
            Err(_) => s.runs_failed += 1,
        }
    }
    let [a, b, c, d, e, f, g] = &mut cols;
    s.max_swing_deg = Stats::of(a);
    s.residual_swing_deg = Stats::of(b);
    s.final_error_mm = Stats::of(c);
    s.max_voltage_v = Stats::of(d);
    s.arrival_swing_deg = Stats::of(e);
    s.settled_error_mm = Stats::of(f);
    s.longest_move_s = Stats::of(g);
    s
}

/// Header of `runs.csv`.
pub const CSV_HEADER: &str = "index,load_mass,rope_offset,friction_x,friction_y,friction_l,damping_scale,gust_fx,gust_fy,\
gust_start,gust_duration,position_noise,angle_noise,swing0_x,swing0_y,max_swing_deg,residual_swing_deg,final_error_mm,\
max_voltage_v,arrival_swing_deg,settled_error_mm,longest_move_s,saturated,fault,error";

/// One row of `runs.csv`.
pub fn csv_row(r: &SweepRow, nominal_mass: f64) -> String {
    let d = &r.draw;
    let mass = if d.load_mass.is_finite() { d.load_mass } else { nominal_mass };
    let mut s = format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        d.index,
        mass,
        d.rope_offset,
        d.friction_scale[0],
        d.friction_scale[1],
        d.friction_scale[2],
        d.damping_scale,
        d.gust_force[0],
        d.gust_force[1],
        d.gust_start,
        d.gust_duration,
        if d.position_noise.is_finite() { d.position_noise } else { 0.0 },
        if d.angle_noise.is_finite() { d.angle_noise } else { 0.0 },
        d.initial_swing[0],
        d.initial_swing[1]
    );
    match &r.result {
        Ok(m) => {
            let k = key_figures(m);
            let sat =
                m.saturated_fraction.x > 0.0 || m.saturated_fraction.y > 0.0 || m.saturated_fraction.l > 0.0;
            let fault = m.fault.as_ref().map(|f| format!("{}:{}", f.kind, f.channel)).unwrap_or_default();
            let num = |v: f64| if v.is_finite() { v.to_string() } else { String::new() };
            s.push_str(&format!(
                ",{},{},{},{},{},{},{},{},{},",
                num(k[0]),
                num(k[1]),
                num(k[2]),
                num(k[3]),
                num(k[4]),
                num(k[5]),
                num(k[6]),
                sat,
                fault
            ));
        }
        Err(e) => s.push_str(&format!(",,,,,,,,,,\"{}\"", e.replace('"', "'"))),
    }
    s
}
