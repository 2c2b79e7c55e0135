//! The sampled closed loop (section 6.1): read the encoders at `k·Ts`, compute `u(k)`, hold it
//! over `[k·Ts, (k+1)·Ts)` while the plant integrates its substeps. The controller sees only the
//! sensor values; the log records the true state next to them.
//!
//! Deterministic: the same experiment and seed give a bit-identical log.

use crane_control::planner::{Planner, Replan};
use crane_control::supervisor::{Fault, Supervisor};
use crane_control::{Controller, Zone};
use crane_model::{Plant, Sensors, State};

use crate::experiment::{Drive, Experiment};
use crate::faults::FaultInjector;

/// One sample of the log: the true state at `k·Ts` before `u(k)` acts, and what the controller
/// saw and did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// `k·Ts` [s].
    pub t: f64,
    /// True plant state.
    pub state: State,
    /// Encoder readings `[x, y, l, θx, θy]` [m, rad].
    pub measured: [f64; 5],
    /// Reference model `x_rm`: `[[x, v_x], [y, v_y], [l, v_l]]`.
    pub reference: [[f64; 2]; 3],
    /// Planner's `a_ref` [m/s²].
    pub accel_ref: [f64; 3],
    /// Swing-control correction `a_corr` [m/s²].
    pub accel_corr: [f64; 2],
    /// Command `u_c` of the reference model [m/s²].
    pub command: [f64; 3],
    /// Original (un-corrected, un-re-planned) reference `[pos, vel, acc]` of x, y, l.
    pub nominal: [[f64; 3]; 3],
    /// Swing observer `[[θ̂x, θ̇̂x], [θ̂y, θ̇̂y]]`.
    pub swing_estimate: [[f64; 2]; 2],
    /// State observer `x̂`.
    pub estimate: [[f64; 2]; 3],
    /// `f̂_d` [N].
    pub disturbance: [f64; 3],
    /// `u_fb` [V].
    pub feedback: [f64; 3],
    /// `u_ff` [V].
    pub feedforward: [f64; 3],
    /// Applied voltages [V].
    pub volts: [f64; 3],
    /// Zone.
    pub zone: Zone,
    /// Index of the current move.
    pub move_index: usize,
    /// The latched fault, if any.
    pub fault: Option<Fault>,
    /// Channels the controller rejected this sample (bit `i`: `x, y, l, θx, θy`).
    pub rejected: u8,
}

/// What happened to one move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoveRecord {
    /// Target `[x, y, l]` [m].
    pub target: [f64; 3],
    /// Start time [s].
    pub start: f64,
    /// Planned duration `t_f` [s].
    pub planned: f64,
    /// Duration as re-planned [s] (`None` if the run ended first).
    pub actual: Option<f64>,
    /// The decelerating-zone re-plan.
    pub replan: Option<Replan>,
    /// `true − target` when the reference reached the target [m].
    pub final_error: Option<[f64; 3]>,
    /// `true − target` at the end of the dwell after the move [m].
    pub settled_error: Option<[f64; 3]>,
}

/// Something worth reporting.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// When [s].
    pub t: f64,
    /// What, e.g. `end_stop`, `replan_extended`.
    pub kind: &'static str,
    /// Details in words.
    pub detail: String,
}

/// What the fault handling did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultRecord {
    /// The fault as latched.
    pub fault: Fault,
    /// When it was detected [s].
    pub detected_at: f64,
    /// When the first injected fault started, if any [s].
    pub injected_at: Option<f64>,
    /// When the references came to rest [s].
    pub stopped_at: Option<f64>,
}

/// Everything a run produced.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// One row per sample.
    pub samples: Vec<Sample>,
    /// One record per move.
    pub moves: Vec<MoveRecord>,
    /// Events in time order.
    pub events: Vec<Event>,
    /// The fault handling, if a fault was detected.
    pub fault: Option<FaultRecord>,
    /// Load position at the end of the run, rails' frame [m].
    pub load_final: [f64; 3],
}

/// Failures of a run that validation could not foresee.
#[derive(Clone, Debug, PartialEq)]
pub struct RunError(pub String);

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for RunError {}

/// Cap on a run whose length follows its plan, past the plan's nominal end [s].
const OVERRUN: f64 = 600.0;
/// How long a run goes on after a controlled stop, to show the load held [s].
const HOLD_AFTER_STOP: f64 = 3.0;

/// Runs an experiment.
pub fn run(exp: &Experiment) -> Result<RunResult, RunError> {
    let e = |m: &dyn std::fmt::Display| RunError(m.to_string());
    let plant = Plant::new(exp.plant).map_err(|x| e(&x))?;
    let mut ps = plant.initial_state(exp.initial).map_err(|x| e(&x))?;
    let mut sensors = Sensors::new(exp.sensors, &exp.plant.params).map_err(|x| e(&x))?;
    let ts = exp.ts;
    let mut samples = Vec::new();
    let mut moves: Vec<MoveRecord> = Vec::new();
    let mut events = Vec::new();
    let mut injector = FaultInjector::new(exp.faults.clone());
    let injected_at = exp
        .faults
        .sensor
        .iter()
        .map(|f| f.start)
        .chain(exp.faults.motor.iter().map(|f| f.start))
        .reduce(f64::min);
    let mut fault_record: Option<FaultRecord> = None;
    let record_end_stops = |report: &crane_model::StepReport, t: f64, events: &mut Vec<Event>| {
        for (i, hit) in report.end_stop.iter().enumerate() {
            if let Some((upper, speed)) = hit {
                events.push(Event {
                    t,
                    kind: "end_stop",
                    detail: format!(
                        "axis {} hit its {} end stop at {:.3} m/s",
                        ["x", "y", "l"][i],
                        if *upper { "upper" } else { "lower" },
                        speed.abs()
                    ),
                });
            }
        }
    };
    match &exp.drive {
        Drive::OpenLoop(schedule) => {
            let end = exp.duration.unwrap_or(schedule[schedule.len() - 1][0] + 1.0);
            let n = (end / ts).round() as usize;
            samples.reserve(n);
            let mut row = 0;
            for k in 0..n {
                let t = k as f64 * ts;
                while row + 1 < schedule.len() && schedule[row + 1][0] <= t + 1e-12 {
                    row += 1;
                }
                let volts = if schedule[row][0] <= t + 1e-12 {
                    [schedule[row][1], schedule[row][2], schedule[row][3]]
                } else {
                    [0.0; 3]
                };
                let m = sensors.read(&ps.state);
                samples.push(Sample {
                    t,
                    state: ps.state,
                    measured: m.to_array(),
                    // No controller, no reference.
                    reference: [[f64::NAN; 2]; 3],
                    accel_ref: [0.0; 3],
                    accel_corr: [0.0; 2],
                    command: [0.0; 3],
                    nominal: [[0.0; 3]; 3],
                    swing_estimate: [[0.0; 2]; 2],
                    estimate: [[0.0; 2]; 3],
                    disturbance: [0.0; 3],
                    feedback: [0.0; 3],
                    feedforward: [0.0; 3],
                    volts,
                    zone: Zone::Idle,
                    move_index: 0,
                    fault: None,
                    rejected: 0,
                });
                let report = plant.step(&mut ps, injector.volts(t, volts), ts);
                record_end_stops(&report, t + ts, &mut events);
            }
        }
        Drive::ClosedLoop(plan) => {
            let controller = Controller::new(exp.controller, plan.start()).map_err(|x| e(&x))?;
            let mut sup = Supervisor::new(exp.supervisor, Planner::new(**plan), controller);
            let n_max = match exp.duration {
                Some(d) => (d / ts).round() as usize,
                None => ((plan.nominal_duration() + OVERRUN) / ts).round() as usize,
            };
            samples.reserve(n_max.min(1 << 22));
            let mut pending_final: Option<usize> = None;
            let mut current = usize::MAX;
            let mut hold_until: Option<usize> = None;
            let error_to =
                |target: [f64; 3], s: &State| [s.q[0] - target[0], s.q[1] - target[1], s.q[2] - target[2]];
            for k in 0..n_max {
                let t = k as f64 * ts;
                if let Some(i) = pending_final.take() {
                    moves[i].final_error = Some(error_to(moves[i].target, &ps.state));
                }
                let done = hold_until.is_some_and(|h| k >= h) || (hold_until.is_none() && sup.finished());
                if exp.duration.is_none() && done {
                    break;
                }
                for what in injector.starting(t, ts) {
                    events.push(Event { t, kind: "fault_injected", detail: what });
                }
                let m = injector.measurement(t, sensors.read(&ps.state));
                let so = sup.step(&m);
                if let Some(p) = so.planner {
                    if p.move_index != current && p.command.zone != Zone::Idle {
                        if current != usize::MAX {
                            moves[current].settled_error = Some(error_to(moves[current].target, &ps.state));
                        }
                        current = p.move_index;
                        let mv = plan.moves()[current];
                        moves.push(MoveRecord {
                            target: [mv.to[0], mv.to[1], mv.rope_end],
                            start: t,
                            planned: mv.t_f,
                            actual: None,
                            replan: None,
                            final_error: None,
                            settled_error: None,
                        });
                    }
                    if let Some(r) = p.replan {
                        moves[current].replan = Some(r);
                        if r.extended() {
                            events.push(Event {
                                t,
                                kind: "replan_extended",
                                detail: format!(
                                    "move {}: decelerating zone {:.2} s -> {:.2} s ({}{}), {} cycles",
                                    current + 1,
                                    r.nominal_samples as f64 * ts,
                                    r.samples as f64 * ts,
                                    if r.velocity_limited { "v_max" } else { "" },
                                    if r.accel_limited { " a_max" } else { "" },
                                    r.cycles
                                ),
                            });
                        }
                    }
                    if p.move_done {
                        let start_k = (moves[current].start / ts).round() as usize;
                        moves[current].actual = Some((k + 1 - start_k) as f64 * ts);
                        pending_final = Some(current);
                    }
                }
                if so.fault_detected_now {
                    let f = so.fault.expect("a detected fault is latched");
                    events.push(Event { t, kind: "fault_detected", detail: f.to_string() });
                    fault_record =
                        Some(FaultRecord { fault: f, detected_at: t, injected_at, stopped_at: None });
                }
                if so.stop_complete_now {
                    if let Some(r) = &mut fault_record {
                        r.stopped_at = Some(t);
                    }
                    events.push(Event {
                        t,
                        kind: "stop_complete",
                        detail: "references at rest, load held".into(),
                    });
                    hold_until = Some(k + (HOLD_AFTER_STOP / ts).round() as usize);
                }
                let out = so.output;
                let tel = out.telemetry;
                let nominal = so.planner.map(|p| p.nominal).unwrap_or([[0.0; 3]; 3]);
                samples.push(Sample {
                    t,
                    state: ps.state,
                    measured: m.to_array(),
                    reference: tel.reference,
                    accel_ref: tel.accel_ref,
                    accel_corr: tel.accel_corr,
                    command: tel.command,
                    nominal,
                    swing_estimate: tel.swing_estimate,
                    estimate: tel.estimate,
                    disturbance: tel.disturbance,
                    feedback: tel.feedback,
                    feedforward: tel.feedforward,
                    volts: out.volts,
                    zone: tel.zone,
                    move_index: if current == usize::MAX { 0 } else { current },
                    fault: so.fault,
                    rejected: tel.rejected,
                });
                let report = plant.step(&mut ps, injector.volts(t, out.volts), ts);
                record_end_stops(&report, t + ts, &mut events);
                if !ps.state.is_finite() {
                    return Err(RunError(format!("the simulated crane diverged at t = {:.2} s", t + ts)));
                }
            }
            if current != usize::MAX
                && moves[current].settled_error.is_none()
                && moves[current].actual.is_some()
            {
                moves[current].settled_error = Some(error_to(moves[current].target, &ps.state));
            }
        }
    }
    let load_final = ps.state.load_position();
    events.push(Event {
        t: ps.t,
        kind: "end",
        detail: format!(
            "load at ({:.4}, {:.4}, {:.4}) m, trolley at ({:.4}, {:.4}) m",
            load_final[0], load_final[1], load_final[2], ps.state.q[0], ps.state.q[1]
        ),
    });
    Ok(RunResult { samples, moves, events, fault: fault_record, load_final })
}
