//! Figures of merit of a run, in the units people read: degrees, millimetres, volts, seconds.

use crane_control::Zone;
use serde::Serialize;

use crate::run::RunResult;

/// A value per trolley axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Xy {
    /// Travelling (x).
    pub x: f64,
    /// Traversing (y).
    pub y: f64,
}

/// A value per actuated axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Xyl {
    /// Travelling (x).
    pub x: f64,
    /// Traversing (y).
    pub y: f64,
    /// Hoisting (l).
    pub l: f64,
}

impl Xyl {
    fn from(a: [f64; 3]) -> Self {
        Xyl { x: a[0], y: a[1], l: a[2] }
    }
}

/// Planned and actual duration of a move.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MoveTime {
    /// `t_f` as planned [s].
    pub planned: f64,
    /// As re-planned (`null` if the run ended first) [s].
    pub actual: Option<f64>,
}

/// Re-planning summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Replans {
    /// Re-plans made (one per move that reached its decelerating zone).
    pub count: usize,
    /// Of those, how many lengthened the zone.
    pub extended: usize,
    /// Largest lengthening [s].
    pub largest_extension_s: f64,
    /// Most flowchart cycles one re-plan took.
    pub max_cycles: u32,
}

/// What the fault handling did, in the metrics.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FaultMetrics {
    /// Kind of the latched fault (`non_finite`, `jump`, `frozen`, ...).
    pub kind: String,
    /// Channel (`x`, `y`, `l`, `theta_x`, `theta_y`).
    pub channel: String,
    /// When the first injected fault started [s] (`null` if none was injected).
    pub injected_at_s: Option<f64>,
    /// When it was detected [s].
    pub detected_at_s: f64,
    /// Detection delay after the injection [s].
    pub detection_delay_s: Option<f64>,
    /// When the references were at rest [s].
    pub stopped_at_s: Option<f64>,
    /// Largest swing after the detection [deg].
    pub max_swing_after_deg: f64,
}

/// The metrics of one run.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Metrics {
    /// Experiment name.
    pub experiment: String,
    /// Scenario (`I`, `II`, `III`, or `open_loop`).
    pub scenario: String,
    /// Simulated time [s].
    pub duration_s: f64,
    /// Largest `|θ|` over the run [deg].
    pub max_swing_deg: Xy,
    /// Largest `|θ|` while dwelling after the moves [deg].
    pub residual_swing_deg: Xy,
    /// Largest `|true − target|` when the reference reached each target, over all moves [mm].
    pub final_error_mm: Xyl,
    /// Largest `|true − target|` at the end of each dwell [mm].
    pub settled_error_mm: Xyl,
    /// Largest `|x_ref − x|` [mm] (`null` in an open-loop run).
    pub max_tracking_error_mm: Xyl,
    /// RMS of `x_ref − x` [mm].
    pub rms_tracking_error_mm: Xyl,
    /// Largest `|u|` [V].
    pub max_voltage_v: Xyl,
    /// Share of samples at the voltage limit [-].
    pub saturated_fraction: Xyl,
    /// Per move.
    pub move_time_s: Vec<MoveTime>,
    /// Re-planning.
    pub replans: Replans,
    /// Moves whose final error is within 1 mm on x and y.
    pub moves_within_1mm: usize,
    /// Moves.
    pub moves: usize,
    /// End-stop hits.
    pub end_stops: usize,
    /// Fault handling (`null` when no fault was detected).
    pub fault: Option<FaultMetrics>,
    /// Load position at the end [m], rails' frame (z up, 0 at the trolley).
    pub load_final_m: [f64; 3],
}

/// Computes the metrics of a run. `voltage_limit` decides what counts as saturated.
pub fn compute(r: &RunResult, experiment: &str, scenario: &str, voltage_limit: [f64; 3]) -> Metrics {
    let mut m = Metrics { experiment: experiment.into(), scenario: scenario.into(), ..Default::default() };
    let n = r.samples.len().max(1) as f64;
    let mut sq = [0.0; 3];
    let mut max_err = [0.0f64; 3];
    let mut max_u = [0.0f64; 3];
    let mut sat = [0usize; 3];
    let (mut sw, mut res) = ([0.0f64; 2], [0.0f64; 2]);
    let mut moved = false;
    for s in &r.samples {
        for i in 0..3 {
            let e = s.reference[i][0] - s.state.q[i];
            sq[i] += e * e;
            max_err[i] = max_err[i].max(e.abs());
            max_u[i] = max_u[i].max(s.volts[i].abs());
            if s.volts[i].abs() >= voltage_limit[i] * (1.0 - 1e-9) {
                sat[i] += 1;
            }
        }
        if s.zone != Zone::Idle {
            moved = true;
        }
        let after_move = s.zone == Zone::Dwell || (moved && s.zone == Zone::Idle);
        for j in 0..2 {
            let a = s.state.q[3 + j].abs().to_degrees();
            sw[j] = sw[j].max(a);
            if after_move {
                res[j] = res[j].max(a);
            }
        }
    }
    m.duration_s = r.samples.last().map(|s| s.t).unwrap_or(0.0);
    m.max_swing_deg = Xy { x: sw[0], y: sw[1] };
    m.residual_swing_deg = Xy { x: res[0], y: res[1] };
    if r.samples.iter().any(|s| s.reference[0][0].is_finite()) {
        m.max_tracking_error_mm = Xyl::from(max_err.map(|v| v * 1e3));
        m.rms_tracking_error_mm = Xyl::from(sq.map(|v| (v / n).sqrt() * 1e3));
    } else {
        // Open loop: there is no reference to track (`null` in JSON).
        m.max_tracking_error_mm = Xyl::from([f64::NAN; 3]);
        m.rms_tracking_error_mm = Xyl::from([f64::NAN; 3]);
    }
    m.max_voltage_v = Xyl::from(max_u);
    m.saturated_fraction = Xyl::from(sat.map(|c| c as f64 / n));
    let mut fin = [0.0f64; 3];
    let mut set = [0.0f64; 3];
    for mv in &r.moves {
        m.move_time_s.push(MoveTime { planned: mv.planned, actual: mv.actual });
        if let Some(e) = mv.final_error {
            for i in 0..3 {
                fin[i] = fin[i].max(e[i].abs() * 1e3);
            }
            if e[0].abs() < 1e-3 && e[1].abs() < 1e-3 {
                m.moves_within_1mm += 1;
            }
        }
        if let Some(e) = mv.settled_error {
            for i in 0..3 {
                set[i] = set[i].max(e[i].abs() * 1e3);
            }
        }
        if let Some(rp) = mv.replan {
            m.replans.count += 1;
            m.replans.max_cycles = m.replans.max_cycles.max(rp.cycles);
            if rp.extended() {
                m.replans.extended += 1;
                let ext = (rp.samples - rp.nominal_samples) as f64 * 0.01;
                m.replans.largest_extension_s = m.replans.largest_extension_s.max(ext);
            }
        }
    }
    m.moves = r.moves.len();
    m.final_error_mm = Xyl::from(fin);
    m.settled_error_mm = Xyl::from(set);
    m.end_stops = r.events.iter().filter(|e| e.kind == "end_stop").count();
    m.load_final_m = r.load_final;
    m.fault = r.fault.map(|f| FaultMetrics {
        kind: f.fault.kind.name().into(),
        channel: crane_control::supervisor::CHANNELS[f.fault.channel].into(),
        injected_at_s: f.injected_at,
        detected_at_s: f.detected_at,
        detection_delay_s: f.injected_at.map(|i| f.detected_at - i),
        stopped_at_s: f.stopped_at,
        max_swing_after_deg: r
            .samples
            .iter()
            .filter(|s| s.t >= f.detected_at)
            .map(|s| s.state.q[3].abs().max(s.state.q[4].abs()).to_degrees())
            .fold(0.0, f64::max),
    });
    m
}
