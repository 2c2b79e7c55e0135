//! A run of an experiment: the control stack the file asks for, the simulated crane behind the
//! I/O seam, the one loop ([`crate::stepper`]) and its observers. Deterministic: the same
//! experiment and seed give a bit-identical log.

use crane_control::planner::Plan;

use crate::events::Event;
use crate::experiment::{Drive, Experiment};
use crate::io::{IoError, SimClock};
use crate::methods::{self, BoxedControl, Schedule};
use crate::metrics::{Metrics, Parts, SampleStats};
use crate::observe::{
    End, EventLog, FaultRecord, Log, LogRecorder, MoveRecord, MoveTracker, Observer, PlannedMove,
};
use crate::sim_crane::SimulatedCrane;
use crate::stepper::Stepper;

/// Everything a run produced.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The log: every signal of every sample.
    pub log: Log,
    /// One record per move.
    pub moves: Vec<MoveRecord>,
    /// Events in time order.
    pub events: Vec<Event>,
    /// The fault handling, if a fault was detected.
    pub fault: Option<FaultRecord>,
    /// The metrics.
    pub metrics: Metrics,
    /// Load position at the end of the run, rails' frame \[m\].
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

impl From<IoError> for RunError {
    fn from(e: IoError) -> Self {
        RunError(e.0)
    }
}

/// Cap on a run whose length follows its plan, past the plan's nominal end \[s\].
const OVERRUN: f64 = 600.0;
/// How long a run goes on after a controlled stop, to show the load held \[s\].
const HOLD_AFTER_STOP: f64 = 3.0;

/// The control stack of an experiment and the number of samples at most.
fn control_of(exp: &Experiment) -> Result<(BoxedControl, usize), RunError> {
    let (control, n) = stack_of(exp)?;
    // A plan that runs long (re-plans, a stop and its hold) ends at the log's bound: incomplete.
    Ok((control, n.min(crate::experiment::MAX_SAMPLES as usize)))
}

fn stack_of(exp: &Experiment) -> Result<(BoxedControl, usize), RunError> {
    let ts = exp.ts;
    match &exp.drive {
        Drive::OpenLoop(schedule) => {
            let end = exp.duration.unwrap_or(schedule[schedule.len() - 1][0] + 1.0);
            Ok((Box::new(Schedule::new(schedule.clone(), ts)), (end / ts).round() as usize))
        }
        Drive::ClosedLoop(plan) => {
            let control = methods::supervised(exp, plan, exp.method).map_err(|e| RunError(e.to_string()))?;
            let n = match exp.duration {
                Some(d) => (d / ts).round() as usize,
                None => ((plan.nominal_duration() + OVERRUN) / ts).round() as usize,
            };
            Ok((control, n))
        }
    }
}

fn planned_moves(exp: &Experiment) -> Vec<PlannedMove> {
    match &exp.drive {
        Drive::ClosedLoop(plan) => moves_of(plan),
        Drive::OpenLoop(_) => Vec::new(),
    }
}

fn moves_of(plan: &Plan) -> Vec<PlannedMove> {
    plan.moves()
        .iter()
        .map(|m| PlannedMove { target: [m.to[0], m.to[1], m.rope_end], planned: m.t_f })
        .collect()
}

/// Runs `exp`, showing every record to `observers`; returns the end of the run.
pub fn simulate(exp: &Experiment, observers: &mut [&mut dyn Observer]) -> Result<End, RunError> {
    let (mut control, n_max) = control_of(exp)?;
    let mut crane = SimulatedCrane::new(exp)?;
    let mut clock = SimClock;
    let mut stepper = Stepper::new(control.as_mut(), &mut crane, &mut clock, exp.ts);
    let mut hold_until: Option<usize> = None;
    for k in 0..n_max {
        let done = match hold_until {
            Some(h) => k >= h,
            None => stepper.control().finished(),
        };
        if exp.duration.is_none() && done {
            break;
        }
        let r = stepper.step()?;
        if r.out.stop_complete_now {
            hold_until = Some(k + (HOLD_AFTER_STOP / exp.ts).round() as usize);
        }
        for o in observers.iter_mut() {
            o.record(&r);
        }
    }
    let end = End { t: stepper.t(), truth: stepper.io().truth() };
    for o in observers.iter_mut() {
        o.finish(&end);
    }
    Ok(end)
}

/// Runs an experiment with the log, moves, events and metrics.
pub fn run(exp: &Experiment) -> Result<RunResult, RunError> {
    run_with(exp, true)
}

/// Runs an experiment for its metrics alone (no log kept): what a sweep needs.
pub fn run_metrics(exp: &Experiment) -> Result<Metrics, RunError> {
    Ok(run_with(exp, false)?.metrics)
}

fn run_with(exp: &Experiment, keep_log: bool) -> Result<RunResult, RunError> {
    let mut log = LogRecorder::default();
    let mut moves = MoveTracker::new(planned_moves(exp), exp.ts);
    let mut events = EventLog::new(exp.faults.first_start());
    let mut stats = SampleStats::new(exp.controller.voltage_limit);
    let end = if keep_log {
        simulate(exp, &mut [&mut log, &mut moves, &mut events, &mut stats])?
    } else {
        simulate(exp, &mut [&mut moves, &mut events, &mut stats])?
    };
    let load_final = end.truth.map_or([f64::NAN; 3], |s| s.load_position());
    let moves = moves.into_moves();
    let (events, fault) = events.into_parts();
    let metrics = Metrics::from_parts(&Parts {
        experiment: &exp.name,
        method: exp.method_name(),
        ts: exp.ts,
        stats: &stats,
        moves: &moves,
        events: &events,
        fault: fault.as_ref(),
        load_final,
    });
    let mut log = log.into_log();
    log.set_command_units(exp.drives.map(crate::experiment::DriveKind::unit));
    Ok(RunResult { log, moves, events, fault, metrics, load_final })
}
