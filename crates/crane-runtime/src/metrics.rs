//! Figures of merit of a run, in the units people read: degrees, millimetres, seconds, and the
//! drives' own units (volts on the paper's rig, newtons on a force drive, m/s on a speed drive)
//! for the commands; `command_unit` names them.
//!
//! Aliases kept for one release (files written before they were renamed): `max_voltage_v` is
//! `max_command` and `effort_v2s` is `command_effort` (in the drives' units, whatever their
//! names say); `moves_completed` is `moves_arrived`; `scenario` is `method`.

use crane_control::fault::FaultKind;
use crane_control::Zone;
use serde::{Deserialize, Deserializer, Serialize};

use crate::nullable::real;
use crate::observe::{FaultRecord, MoveFigures, Observer};
pub use crate::observe::{MoveTime, Replans};
use crate::record::Record;
use crate::timing::Histogram;
pub use crate::timing::{Quantiles, TimingMetrics};

/// A value per trolley axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Xy {
    /// Travelling (x).
    #[serde(deserialize_with = "real")]
    pub x: f64,
    /// Traversing (y).
    #[serde(deserialize_with = "real")]
    pub y: f64,
}

/// A value per actuated axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Xyl<T = f64> {
    /// Travelling (x).
    pub x: T,
    /// Traversing (y).
    pub y: T,
    /// Hoisting (l).
    pub l: T,
}

/// `Xyl<f64>` as JSON has it, `null` read as NaN.
#[derive(Deserialize)]
struct XylReals {
    #[serde(deserialize_with = "real")]
    x: f64,
    #[serde(deserialize_with = "real")]
    y: f64,
    #[serde(deserialize_with = "real")]
    l: f64,
}

impl<'de> Deserialize<'de> for Xyl {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let r = XylReals::deserialize(d)?;
        Ok(Xyl { x: r.x, y: r.y, l: r.l })
    }
}

/// The command units, each one of the drives' (`V`, `N`, `m/s`).
fn command_units<'de, D: Deserializer<'de>>(d: D) -> Result<Xyl<&'static str>, D::Error> {
    #[derive(Deserialize)]
    struct Names {
        x: String,
        y: String,
        l: String,
    }
    let n = Names::deserialize(d)?;
    let unit = |s: &str| {
        crate::nullable::command_unit(s)
            .ok_or_else(|| serde::de::Error::custom(format!("command unit `{s}`: must be V, N or m/s")))
    };
    Ok(Xyl { x: unit(&n.x)?, y: unit(&n.y)?, l: unit(&n.l)? })
}

impl Xyl {
    fn from(a: [f64; 3]) -> Self {
        Xyl { x: a[0], y: a[1], l: a[2] }
    }
}

impl<T: Copy> Xyl<T> {
    /// `[x, y, l]`.
    pub fn to_array(&self) -> [T; 3] {
        [self.x, self.y, self.l]
    }
}

/// What the fault handling did, in the metrics.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultMetrics {
    /// Kind of the latched fault (`non_finite`, `jump`, `frozen`, ...).
    pub kind: String,
    /// Channel (`x`, `y`, `l`, `theta_x`, `theta_y`).
    pub channel: String,
    /// When the first injected fault started \[s\] (`null` if none was injected).
    pub injected_at_s: Option<f64>,
    /// When it was detected \[s\].
    #[serde(deserialize_with = "real")]
    pub detected_at_s: f64,
    /// Detection delay after the injection \[s\].
    pub detection_delay_s: Option<f64>,
    /// When the references were at rest \[s\].
    pub stopped_at_s: Option<f64>,
    /// Largest swing after the detection \[deg\].
    #[serde(deserialize_with = "real")]
    pub max_swing_after_deg: f64,
}

/// Wall-clock solve times per control step \[µs\], measured on the machine that ran.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SolveTimes {
    /// Median.
    #[serde(deserialize_with = "real")]
    pub median: f64,
    /// 99th percentile.
    #[serde(deserialize_with = "real")]
    pub p99: f64,
    /// Worst.
    #[serde(deserialize_with = "real")]
    pub max: f64,
    /// Steps over the 10 ms sample of the paper's rig.
    pub over_10ms: usize,
    /// Steps in which the solver did not converge and a fallback law ran.
    pub fallback_steps: usize,
}

/// The metrics of one run. As JSON (`metrics.json`) a figure a run does not have (NaN) is
/// `null`; it reads back as NaN, and an `Option` that held NaN as `None`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Experiment name.
    pub experiment: String,
    /// The method (`I`, `II`, `III`, ..., or `open_loop`).
    pub method: String,
    /// The same as `method` (the name files written before methods had).
    pub scenario: String,
    /// Simulated time \[s\].
    #[serde(deserialize_with = "real")]
    pub duration_s: f64,
    /// Largest `|θ|` over the run \[deg\].
    pub max_swing_deg: Xy,
    /// Largest `|θ|` while dwelling after the moves \[deg\] (NaN inside, `null` in JSON, in a run
    /// that never dwelt after a move: an open-loop run, a run stopped in its first move).
    pub residual_swing_deg: Xy,
    /// Arrival swing: the largest swing amplitude `√(θx² + θy²)` from a move's arrival to the end
    /// of its dwell, worst move \[deg\] (`null` without a dwell).
    pub arrival_swing_deg: Option<f64>,
    /// Time from a move's arrival until its swing amplitude stays under 0.3°, worst move \[s\];
    /// `null` when some dwell ends above 0.3°.
    pub settle_time_s: Option<f64>,
    /// Largest `|true − target|` when the reference reached each target, over all moves \[mm\].
    pub final_error_mm: Xyl,
    /// Largest `|true − target|` at the end of each dwell \[mm\].
    pub settled_error_mm: Xyl,
    /// Largest `|load − target|` horizontally when the reference reached each target \[mm\].
    pub final_load_error_mm: Xy,
    /// Largest `|load − target|` horizontally at the end of each dwell \[mm\].
    pub settled_load_error_mm: Xy,
    /// Control effort `∫u² dt` of the trolley drives \[unit²·s\], in the square of the
    /// drive's unit (`command_unit`): V²·s on the paper's rig.
    pub command_effort: Xy,
    /// Alias of `command_effort` kept for one release (in the drive's unit, whatever its name
    /// says).
    pub effort_v2s: Xy,
    /// Per-step solve times of a method that solves an optimisation online (`mpc`), `null` for
    /// the others.
    pub solve_time_us: Option<SolveTimes>,
    /// Largest `|x_ref − x|` \[mm\] (`null` in an open-loop run).
    pub max_tracking_error_mm: Xyl,
    /// RMS of `x_ref − x` \[mm\].
    pub rms_tracking_error_mm: Xyl,
    /// The unit of each drive's command: `V` (voltage drive, the paper's rig), `N` (force) or
    /// `m/s` (speed).
    #[serde(deserialize_with = "command_units")]
    pub command_unit: Xyl<&'static str>,
    /// Largest `|u|` \[`command_unit`\].
    pub max_command: Xyl,
    /// Alias of `max_command` kept for one release (in the drive's unit, whatever its name says).
    pub max_voltage_v: Xyl,
    /// Share of samples at the command limit [-].
    pub saturated_fraction: Xyl,
    /// Per move.
    pub move_time_s: Vec<MoveTime>,
    /// Re-planning.
    pub replans: Replans,
    /// How the run ended: `completed` (every planned move arrived, no fault, no end stop),
    /// `fault_stop` (the supervisor stopped the crane on a fault), `stopped` (a controlled stop
    /// asked for from outside: Ctrl-C, a stop signal, a lost link), `end_stop` (an axis hit an end stop) or
    /// `incomplete` (the run ended before every planned move arrived).
    pub outcome: String,
    /// Moves of the plan (0 in an open-loop run).
    pub moves_planned: usize,
    /// Moves that started (their reference left its start).
    pub moves_started: usize,
    /// Moves that arrived (their reference reached the target).
    pub moves_arrived: usize,
    /// Alias of `moves_arrived` kept for one release.
    pub moves_completed: usize,
    /// Arrived moves whose final error is within 1 mm on x and y.
    pub moves_within_1mm: usize,
    /// The same as `moves_planned` (the count the summaries read as "of N moves").
    pub moves: usize,
    /// End-stop hits.
    pub end_stops: usize,
    /// Fault handling (`null` when no fault was detected).
    pub fault: Option<FaultMetrics>,
    /// Load position at the end \[m\], rails' frame (z up, 0 at the trolley).
    #[serde(deserialize_with = "crate::nullable::reals")]
    pub load_final_m: [f64; 3],
    /// Per-sample timing of a real-time run (absent from `metrics.json` for a simulated run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<TimingMetrics>,
    /// An operator's run ([`crate::manual`]): releases of the stick and the time from each to
    /// the load still (absent from `metrics.json` for a run of planned moves).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub manual: Option<crate::manual::ManualMetrics>,
}

/// Per-sample figures of a run, accumulated as the records stream by.
#[derive(Clone, Debug)]
pub(crate) struct SampleStats {
    command_limit: [f64; 3],
    samples: usize,
    last_t: f64,
    sq: [f64; 3],
    max_err: [f64; 3],
    tracked: bool,
    max_u: [f64; 3],
    sat: [usize; 3],
    swing: [f64; 2],
    residual: [f64; 2],
    moved: bool,
    /// Largest swing over both angles after a fault was detected \[deg\].
    swing_after_fault: f64,
    /// The dwell under way: its start \[s\] and the last time its swing was above 0.3° \[s\].
    dwell: Option<(f64, Option<f64>)>,
    /// Arrival swing so far \[deg\].
    arrival: Option<f64>,
    /// Worst settling time so far \[s\], `None` inside once a dwell ended above the bound.
    settle: Option<Option<f64>>,
    /// The last sample's swing amplitude \[deg\].
    amplitude: f64,
    /// `Σ u²` of x and y.
    effort: [f64; 2],
    /// Per-step solve times and fallbacks, once the method is seen to log them.
    solve: Option<(SolveAcc, usize)>,
    /// Whether the solve times are binned ([`SampleStats::bounded`]).
    bounded: bool,
    /// Whether the first sample was looked at for solve times.
    looked: bool,
}

/// Solve times \[µs\]: every one (a run of a bounded length), or binned (a run of any length).
#[derive(Clone, Debug)]
enum SolveAcc {
    Exact(Vec<f64>),
    Binned { hist: Histogram, over_10ms: usize },
}

impl SolveAcc {
    fn add(&mut self, t: f64) {
        match self {
            SolveAcc::Exact(times) => times.push(t),
            SolveAcc::Binned { hist, over_10ms } => {
                hist.add(t);
                *over_10ms += usize::from(t > 10_000.0);
            }
        }
    }

    fn times(&self, fallback_steps: usize) -> Option<SolveTimes> {
        match self {
            SolveAcc::Exact(t) if t.is_empty() => None,
            SolveAcc::Exact(t) => {
                let mut sorted = t.clone();
                sorted.sort_by(f64::total_cmp);
                let q = |f: f64| sorted[((sorted.len() - 1) as f64 * f).round() as usize];
                Some(SolveTimes {
                    median: q(0.5),
                    p99: q(0.99),
                    max: sorted[sorted.len() - 1],
                    over_10ms: sorted.iter().filter(|&&v| v > 10_000.0).count(),
                    fallback_steps,
                })
            }
            SolveAcc::Binned { hist, .. } if hist.is_empty() => None,
            SolveAcc::Binned { hist, over_10ms } => Some(SolveTimes {
                median: hist.quantile(0.5),
                p99: hist.quantile(0.99),
                max: hist.max(),
                over_10ms: *over_10ms,
                fallback_steps,
            }),
        }
    }
}

/// The swing amplitude a move must settle under after its arrival \[deg\].
pub(crate) const SETTLED_SWING_DEG: f64 = 0.3;

impl SampleStats {
    /// Statistics that count `|u| ≥ command_limit` as saturated.
    pub fn new(command_limit: [f64; 3]) -> Self {
        SampleStats {
            command_limit,
            samples: 0,
            last_t: 0.0,
            sq: [0.0; 3],
            max_err: [0.0; 3],
            tracked: false,
            max_u: [0.0; 3],
            sat: [0; 3],
            swing: [0.0; 2],
            // NaN until a sample after a move (`f64::max` takes the other operand over a NaN).
            residual: [f64::NAN; 2],
            moved: false,
            swing_after_fault: 0.0,
            dwell: None,
            arrival: None,
            settle: None,
            amplitude: 0.0,
            effort: [0.0; 2],
            solve: None,
            bounded: false,
            looked: false,
        }
    }

    /// The same in fixed memory, for a run of any length: solve times binned
    /// ([`crate::timing::Histogram`]'s resolution) rather than kept.
    pub fn bounded(command_limit: [f64; 3]) -> Self {
        SampleStats { bounded: true, ..Self::new(command_limit) }
    }

    /// A dwell ended at the last sample: its settling time joins the worst.
    fn end_dwell(&mut self) {
        if let Some((start, above)) = self.dwell.take() {
            let this = if self.amplitude >= SETTLED_SWING_DEG {
                None
            } else {
                Some(above.map_or(0.0, |t| t - start))
            };
            self.settle = Some(match (self.settle, this) {
                (None, t) => t,
                (Some(Some(a)), Some(b)) => Some(a.max(b)),
                _ => None,
            });
        }
    }
}

impl Observer for SampleStats {
    fn record(&mut self, r: &Record) {
        self.samples += 1;
        self.last_t = r.t;
        let q = r.truth.map_or([f64::NAN; 5], |s| s.q);
        for i in 0..3 {
            if let Some(reference) = r.out.reference {
                let e = reference[i][0] - q[i];
                self.tracked = true;
                self.sq[i] += e * e;
                self.max_err[i] = self.max_err[i].max(e.abs());
            }
            let u = r.out.command[i].abs();
            self.max_u[i] = self.max_u[i].max(u);
            if u >= self.command_limit[i] * (1.0 - 1e-9) {
                self.sat[i] += 1;
            }
        }
        for i in 0..2 {
            let u = r.out.command[i];
            if u.is_finite() {
                self.effort[i] += u * u;
            }
        }
        if !self.looked || self.solve.is_some() {
            let (mut time, mut fallback) = (None, None);
            r.control.visit(&mut |s, v| match (s.name, v) {
                ("mpc_solve_us", crane_control::Value::Real(t)) => time = Some(t),
                ("mpc_fallback", crane_control::Value::Int(n)) => fallback = Some(n),
                _ => {}
            });
            if let Some(t) = time {
                let bounded = self.bounded;
                let (times, fallbacks) = self.solve.get_or_insert_with(|| {
                    let acc = if bounded {
                        SolveAcc::Binned { hist: Histogram::new(), over_10ms: 0 }
                    } else {
                        SolveAcc::Exact(Vec::new())
                    };
                    (acc, 0)
                });
                times.add(t);
                *fallbacks += usize::from(fallback.is_some_and(|n| n > 0));
            }
            self.looked = true;
        }
        if r.out.zone != Zone::Idle {
            self.moved = true;
        }
        let after_move = r.out.zone == Zone::Dwell || (self.moved && r.out.zone == Zone::Idle);
        for j in 0..2 {
            let a = q[3 + j].abs().to_degrees();
            self.swing[j] = self.swing[j].max(a);
            if after_move {
                self.residual[j] = self.residual[j].max(a);
            }
        }
        if r.out.fault.is_some() {
            self.swing_after_fault = self.swing_after_fault.max(q[3].abs().max(q[4].abs()).to_degrees());
        }
        let amplitude = q[3].hypot(q[4]).to_degrees();
        if r.out.zone == Zone::Dwell {
            let (_, above) = self.dwell.get_or_insert((r.t, None));
            if amplitude >= SETTLED_SWING_DEG {
                *above = Some(r.t);
            }
            self.arrival = Some(self.arrival.unwrap_or(0.0).max(amplitude));
        } else {
            self.end_dwell();
        }
        self.amplitude = amplitude;
    }

    fn finish(&mut self, _end: &crate::observe::End) {
        self.end_dwell();
    }
}

/// What the metrics of a run are made from.
pub(crate) struct Parts<'a> {
    /// Experiment name.
    pub experiment: &'a str,
    /// Method name.
    pub method: &'a str,
    /// Sampling time \[s\].
    pub ts: f64,
    /// The per-sample statistics.
    pub stats: &'a SampleStats,
    /// The moves that started.
    pub moves: &'a MoveFigures,
    /// How many moves the plan has.
    pub planned: usize,
    /// Each drive's kind, for the commands' unit.
    pub drives: [crane_model::DriveKind; 3],
    /// End-stop hits.
    pub end_stops: usize,
    /// The fault handling.
    pub fault: Option<&'a FaultRecord>,
    /// Load position at the end \[m\].
    pub load_final: [f64; 3],
    /// The timing of a real-time run.
    pub timing: Option<TimingMetrics>,
    /// An operator's run's figures.
    pub manual: Option<crate::manual::ManualMetrics>,
}

impl Metrics {
    /// Whether the run completed its plan (`outcome` is `completed`).
    pub fn completed(&self) -> bool {
        self.outcome == "completed"
    }

    /// The metrics of a run from its observers.
    pub(crate) fn from_parts(p: &Parts) -> Metrics {
        let s = p.stats;
        let mut m = Metrics {
            experiment: p.experiment.into(),
            method: p.method.into(),
            scenario: p.method.into(),
            ..Default::default()
        };
        let n = s.samples.max(1) as f64;
        m.duration_s = s.last_t;
        m.max_swing_deg = Xy { x: s.swing[0], y: s.swing[1] };
        m.residual_swing_deg = Xy { x: s.residual[0], y: s.residual[1] };
        m.arrival_swing_deg = s.arrival;
        m.settle_time_s = s.settle.flatten();
        if s.tracked {
            m.max_tracking_error_mm = Xyl::from(s.max_err.map(|v| v * 1e3));
            m.rms_tracking_error_mm = Xyl::from(s.sq.map(|v| (v / n).sqrt() * 1e3));
        } else {
            // No reference to track (`null` in JSON).
            m.max_tracking_error_mm = Xyl::from([f64::NAN; 3]);
            m.rms_tracking_error_mm = Xyl::from([f64::NAN; 3]);
        }
        let [ux, uy, ul] = p.drives.map(crane_model::DriveKind::unit);
        m.command_unit = Xyl { x: ux, y: uy, l: ul };
        m.max_command = Xyl::from(s.max_u);
        m.max_voltage_v = m.max_command;
        m.saturated_fraction = Xyl::from(s.sat.map(|c| c as f64 / n));
        m.command_effort = Xy { x: s.effort[0] * p.ts, y: s.effort[1] * p.ts };
        m.effort_v2s = m.command_effort;
        m.solve_time_us = s.solve.as_ref().and_then(|(t, fallbacks)| t.times(*fallbacks));
        let f = p.moves;
        let (fin, set, fin_load, set_load) = (f.fin, f.set, f.fin_load, f.set_load);
        m.move_time_s = f.times.clone();
        m.moves_within_1mm = f.within_1mm;
        m.replans = f.replans;
        m.moves_planned = p.planned;
        m.moves = p.planned;
        m.moves_started = f.started;
        m.moves_arrived = f.arrived;
        m.moves_completed = m.moves_arrived;
        // A move that did not arrive, or never started, has no final error: the run's worst is
        // `null`, never the best of the moves that did arrive.
        let all_arrived = m.moves_planned > 0 && m.moves_arrived == m.moves_planned;
        m.final_error_mm = Xyl::from(if all_arrived { fin } else { [f64::NAN; 3] });
        let all_settled = all_arrived && f.settled == f.started;
        m.settled_error_mm = Xyl::from(if all_settled { set } else { [f64::NAN; 3] });
        let [fx, fy] = if all_arrived { [fin_load[0], fin_load[1]] } else { [f64::NAN; 2] };
        m.final_load_error_mm = Xy { x: fx, y: fy };
        let [sx, sy] = if all_settled { [set_load[0], set_load[1]] } else { [f64::NAN; 2] };
        m.settled_load_error_mm = Xy { x: sx, y: sy };
        m.end_stops = p.end_stops;
        m.outcome = if p.fault.is_some_and(|f| f.fault.kind == FaultKind::StopRequested) {
            "stopped"
        } else if p.fault.is_some() {
            "fault_stop"
        } else if m.end_stops > 0 {
            "end_stop"
        } else if !all_arrived && m.method != "open_loop" && m.moves_planned > 0 {
            "incomplete"
        } else {
            "completed"
        }
        .into();
        m.load_final_m = p.load_final;
        m.timing = p.timing;
        m.manual = p.manual.clone();
        m.fault = p.fault.map(|f| FaultMetrics {
            kind: f.fault.kind.name().into(),
            channel: match f.fault.kind {
                FaultKind::StopRequested => "-".into(),
                _ => crane_control::supervisor::CHANNELS[f.fault.channel].into(),
            },
            injected_at_s: f.injected_at,
            detected_at_s: f.detected_at,
            detection_delay_s: f.injected_at.map(|i| f.detected_at - i),
            stopped_at_s: f.stopped_at,
            max_swing_after_deg: s.swing_after_fault,
        });
        m
    }
}
