//! A whole run: a control stack driven over an I/O by a clock, sample by sample, until its work is
//! done, with the observers every run has (the log, the moves, the events, the metrics). The
//! simulator runs its experiments through it; a runtime on a rig, a replay of a log or a test
//! runs the same.

use crane_control::method::Control;

use crate::events::{Event, EventKind};
use crate::io::{Clock, CraneIo, RunError};
use crate::manual::ReleaseTracker;
use crate::metrics::{Metrics, Parts, SampleStats};
use crate::observe::{
    End, EventLog, FaultRecord, Log, LogRecorder, MoveFigures, MoveRecord, MoveTracker, Observer, PlannedMove,
};
use crate::record::Record;
use crate::stepper::Stepper;
use crate::timing::TimingStats;

/// How long a run goes on after a controlled stop, to show the load held \[s\].
pub const HOLD_AFTER_STOP: f64 = 3.0;

/// What a run is and how long it lasts.
#[derive(Clone, Debug, PartialEq)]
pub struct Session {
    /// The experiment's name, for the metrics.
    pub experiment: String,
    /// The method's name (`open_loop` when no controller runs), for the metrics.
    pub method: String,
    /// `Ts` \[s\].
    pub ts: f64,
    /// The drives' command limits, to count saturation.
    pub command_limit: [f64; 3],
    /// Each axis' drive, the unit of its command (`V`, `N`, `m/s`).
    pub drives: [crane_model::DriveKind; 3],
    /// The planned moves, for the per-move figures.
    pub moves: Vec<PlannedMove>,
    /// When the first injected fault starts, if any \[s\].
    pub injected_at: Option<f64>,
    /// Samples at most.
    pub samples: usize,
    /// Samples the run is expected to take (its plan's length), to size the log; 0 when not
    /// known.
    pub expected_samples: usize,
    /// Whether the run ends once the control stack is finished (its plan done, or a stop
    /// complete and held for 3 s, to show the load held) rather than after all its samples.
    pub until_finished: bool,
    /// Whether the log is kept (a sweep needs only the metrics).
    pub keep_log: bool,
}

/// Everything a run produced.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// The log: every signal of every sample (empty when not kept).
    pub log: Log,
    /// One record per move.
    pub moves: Vec<MoveRecord>,
    /// Events in time order.
    pub events: Vec<Event>,
    /// The fault handling, if a fault was detected.
    pub fault: Option<FaultRecord>,
    /// The metrics.
    pub metrics: Metrics,
    /// Load position at the end of the run, rails' frame \[m\] (NaN where the I/O does not know
    /// it).
    pub load_final: [f64; 3],
}

impl Session {
    /// Drives `control` over `io` by `clock` sample by sample, showing every record to
    /// `observers`; returns the end of the run.
    pub fn drive(
        &self,
        control: &mut dyn Control,
        io: &mut dyn CraneIo,
        clock: &mut dyn Clock,
        observers: &mut [&mut dyn Observer],
    ) -> Result<End, RunError> {
        let mut stepper = Stepper::new(control, io, clock, self.ts, self.drives);
        let mut finish = Finish::default();
        for k in 0..self.samples as u64 {
            if (self.until_finished && finish.done(k, stepper.control())) || stepper.io().ended().is_some() {
                break;
            }
            let r = stepper.step()?;
            finish.record(&r, self.ts);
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

    /// Runs `control` over `io` by `clock` with the log (where kept), the moves, the events and
    /// the metrics.
    pub fn run(
        &self,
        control: &mut dyn Control,
        io: &mut dyn CraneIo,
        clock: &mut dyn Clock,
    ) -> Result<RunResult, RunError> {
        let mut recorders = Recorders::new(self);
        let end = self.drive(control, io, clock, &mut [&mut recorders])?;
        Ok(recorders.into_result(&end))
    }
}

/// When a run that ends with its work is done ([`Session::until_finished`]): once the control
/// stack is finished, or [`HOLD_AFTER_STOP`] after a controlled stop completed, to show the load
/// held.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Finish {
    hold_until: Option<u64>,
}

impl Finish {
    /// Whether the run is done before sample `k`.
    pub fn done(&self, k: u64, control: &dyn Control) -> bool {
        match self.hold_until {
            Some(h) => k >= h,
            None => control.finished(),
        }
    }

    /// Notes sample `r` of a loop sampled every `ts` \[s\].
    pub fn record(&mut self, r: &Record, ts: f64) {
        if r.out.stop_complete_now {
            self.hold_until = Some(r.k + (HOLD_AFTER_STOP / ts).round() as u64);
        }
    }
}

/// The observers of [`Session::run`] as one: the log (where kept), the moves, the events, the
/// sample statistics and the timing, and from them the [`RunResult`]. A loop that is not
/// [`Session::drive`] (one stepped sample by sample from another language, say) records the same
/// result by showing each record to it and calling [`Recorders::finish_into_result`] at the end.
#[derive(Clone)]
pub struct Recorders {
    session: Session,
    log: Option<LogRecorder>,
    moves: MoveTracker,
    events: EventLog,
    stats: SampleStats,
    timing: TimingStats,
    releases: ReleaseTracker,
}

impl Recorders {
    /// The observers of a run of `session`.
    pub fn new(session: &Session) -> Self {
        Recorders {
            session: session.clone(),
            log: session
                .keep_log
                .then(|| LogRecorder::expecting(session.expected_samples.min(session.samples))),
            moves: MoveTracker::new(session.moves.clone(), session.ts),
            events: EventLog::new(session.injected_at),
            stats: SampleStats::new(session.command_limit),
            timing: TimingStats::new(),
            releases: ReleaseTracker::new(session.ts),
        }
    }

    /// Ends the run at `end` ([`Observer::finish`]) and gives everything it produced: what a loop
    /// of its own calls after its last sample.
    pub fn finish_into_result(mut self, end: &End) -> RunResult {
        self.finish(end);
        self.into_result(end)
    }

    /// Everything the run produced, after [`Observer::finish`] has been called with `end` (as
    /// [`Session::drive`] does).
    pub fn into_result(self, end: &End) -> RunResult {
        let s = &self.session;
        let load_final = end.truth.map_or([f64::NAN; 3], |s| s.load_position());
        let moves = self.moves.into_moves();
        let (events, fault) = self.events.into_parts();
        let metrics = Metrics::from_parts(&Parts {
            experiment: &s.experiment,
            method: &s.method,
            ts: s.ts,
            stats: &self.stats,
            moves: &MoveFigures::of(&moves, s.ts),
            planned: s.moves.len(),
            drives: s.drives,
            end_stops: events.iter().filter(|e| matches!(e.kind, EventKind::EndStop { .. })).count(),
            fault: fault.as_ref(),
            load_final,
            timing: self.timing.metrics(),
            manual: self.releases.metrics(),
        });
        let log = self.log.map(LogRecorder::into_log).unwrap_or_default();
        RunResult { log, moves, events, fault, metrics, load_final }
    }
}

impl Observer for Recorders {
    fn record(&mut self, r: &Record) {
        if let Some(log) = &mut self.log {
            log.record(r);
        }
        self.moves.record(r);
        self.events.record(r);
        self.stats.record(r);
        self.timing.record(r);
        self.releases.record(r);
    }

    fn finish(&mut self, end: &End) {
        if let Some(log) = &mut self.log {
            log.finish(end);
        }
        self.moves.finish(end);
        self.events.finish(end);
        self.stats.finish(end);
        self.timing.finish(end);
        self.releases.finish(end);
    }
}
