//! A run of an experiment: the control stack the file asks for (from its description, by the
//! registry), the simulated crane behind the I/O seam and the virtual clock, through the
//! runtime's one loop ([`crane_runtime::Session`]). Deterministic: the same experiment and seed
//! give a bit-identical log.

use crane_methods::{BoxedControl, Schedule};
use crane_runtime::observe::PlannedMove;
use crane_runtime::{RunError, RunResult, Session, VirtualClock};

use crate::experiment::{Drive, Experiment, MAX_SAMPLES};
use crate::sim_crane::SimulatedCrane;

/// Cap on a run whose length follows its plan, past the plan's nominal end \[s\].
const OVERRUN: f64 = 600.0;

/// The control stack of an experiment and the number of samples at most: what `crane run` runs,
/// and what `crane control` runs against a crane over a link (a run that streams,
/// [`Session::stream`], may set its own budget instead).
pub fn control_of(exp: &Experiment) -> Result<(BoxedControl, usize), RunError> {
    // A crane with a load cell weighs its load before it starts.
    let exp = &*exp.weighed();
    let ts = exp.ts();
    let (control, n): (BoxedControl, usize) = match &exp.drive {
        Drive::OpenLoop(schedule) => {
            let end = exp.duration.unwrap_or(schedule[schedule.len() - 1][0] + 1.0);
            (Box::new(Schedule::new(schedule.clone(), ts)), (end / ts).round() as usize)
        }
        Drive::ClosedLoop(plan) => {
            let control = match exp.operator {
                None => crane_methods::supervised(exp.method, &exp.description, plan, exp.supervisor)
                    .map_err(|e| RunError(e.to_string()))?,
                // A scripted operator: the jog from the envelope plan's start.
                Some(script) => crane_methods::manual(
                    exp.method,
                    &exp.description,
                    plan.start(),
                    Some(script),
                    exp.supervisor,
                )
                .map_err(RunError)?,
            };
            let n = match exp.duration {
                Some(d) => (d / ts).round() as usize,
                None => ((plan.nominal_duration() + OVERRUN) / ts).round() as usize,
            };
            (control, n)
        }
    };
    // A plan that runs long (re-plans, a stop and its hold) ends at the log's bound: incomplete.
    Ok((control, n.min(MAX_SAMPLES as usize)))
}

/// The session of an experiment: its names, timing, drives, moves and length (`samples` at
/// most; the log kept when `keep_log`).
pub fn session_of(exp: &Experiment, samples: usize, keep_log: bool) -> Session {
    let moves = match &exp.drive {
        // An operator's envelope plan is built from, never run: no planned moves.
        Drive::ClosedLoop(_) if exp.operator.is_some() => Vec::new(),
        Drive::ClosedLoop(plan) => plan
            .moves()
            .iter()
            .map(|m| PlannedMove { target: [m.to[0], m.to[1], m.rope_end], planned: m.t_f })
            .collect(),
        Drive::OpenLoop(_) => Vec::new(),
    };
    Session {
        experiment: exp.name.clone(),
        method: exp.method_name().to_string(),
        ts: exp.ts(),
        command_limit: exp.description.command_limit,
        drives: exp.description.crane.drives(),
        moves,
        injected_at: exp.faults.first_start(),
        samples,
        expected_samples: match (&exp.drive, exp.duration) {
            (_, Some(d)) => (d / exp.ts()).round() as usize,
            (Drive::ClosedLoop(plan), None) => (plan.nominal_duration() / exp.ts()).ceil() as usize + 1,
            (Drive::OpenLoop(_), None) => samples,
        },
        until_finished: exp.duration.is_none(),
        keep_log,
    }
}

/// Runs an experiment with the log, moves, events and metrics.
pub fn run(exp: &Experiment) -> Result<RunResult, RunError> {
    run_with(exp, true)
}

/// Runs an experiment for its metrics alone (no log kept): what a sweep needs.
pub fn run_metrics(exp: &Experiment) -> Result<crane_runtime::Metrics, RunError> {
    Ok(run_with(exp, false)?.metrics)
}

fn run_with(exp: &Experiment, keep_log: bool) -> Result<RunResult, RunError> {
    let (mut control, samples) = control_of(exp)?;
    let mut crane = SimulatedCrane::of(exp)?;
    session_of(exp, samples, keep_log).run(control.as_mut(), &mut crane, &mut VirtualClock)
}
