//! Observers of the record stream: the log, the moves, the events and the fault handling. Each
//! sees every [`Record`] and the end of the run; none of them steps anything.

use crane_control::planner::Replan;
use crane_control::signals::{Signal, Value};
use crane_control::supervisor::Fault;
use crane_model::State;

use serde::{Deserialize, Serialize};

use crate::events::{Event, EventKind};
use crate::record::Record;

/// The end of a run.
#[derive(Clone, Copy, Debug)]
pub struct End {
    /// Time after the last sample's hold \[s\].
    pub t: f64,
    /// True state then, where known.
    pub truth: Option<State>,
}

/// Sees the stream.
pub trait Observer {
    /// One sample.
    fn record(&mut self, r: &Record);
    /// After the last sample.
    fn finish(&mut self, _end: &End) {}
}

/// The log in memory: the schema (common columns, then the control stack's signals) and one row
/// of values per sample.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Log {
    columns: Vec<Signal>,
    values: Vec<Value>,
}

impl Log {
    /// The columns, in order.
    pub fn columns(&self) -> &[Signal] {
        &self.columns
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.values.len().checked_div(self.columns.len()).unwrap_or(0)
    }
    /// Row `i`.
    pub fn row(&self, i: usize) -> &[Value] {
        let w = self.columns.len();
        &self.values[i * w..(i + 1) * w]
    }
    /// Index of the column `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name == name)
    }
    /// The numbers of column `name` (counts as numbers; `None` for a text column or no such column).
    pub fn real(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.index(name)?;
        (0..self.rows())
            .map(|i| match self.row(i)[j] {
                Value::Real(v) => Some(v),
                Value::Int(v) => Some(v as f64),
                Value::Text(_) => None,
            })
            .collect()
    }
    /// The value at row `i` of column `name`.
    pub fn get(&self, i: usize, name: &str) -> Option<Value> {
        Some(self.row(i)[self.index(name)?])
    }
    /// The number at row `i` of column `name` (NaN if absent or text).
    pub fn at(&self, i: usize, name: &str) -> f64 {
        match self.get(i, name) {
            Some(Value::Real(v)) => v,
            Some(Value::Int(v)) => v as f64,
            _ => f64::NAN,
        }
    }
    /// The text at row `i` of column `name`.
    pub fn text(&self, i: usize, name: &str) -> Option<&'static str> {
        match self.get(i, name) {
            Some(Value::Text(s)) => Some(s),
            _ => None,
        }
    }
}

/// Records every signal of every sample.
#[derive(Clone, Debug, Default)]
pub struct LogRecorder {
    log: Log,
    /// Samples to make room for at the first one.
    expected: usize,
}

impl LogRecorder {
    /// A recorder with room for `rows` samples before it grows.
    pub fn expecting(rows: usize) -> Self {
        LogRecorder { log: Log { columns: Vec::new(), values: Vec::new() }, expected: rows }
    }

    /// The log so far.
    pub fn into_log(self) -> Log {
        self.log
    }
}

impl Observer for LogRecorder {
    fn record(&mut self, r: &Record) {
        let log = &mut self.log;
        if log.columns.is_empty() {
            r.visit(&mut |s, _| log.columns.push(*s));
            log.values.reserve(self.expected * log.columns.len());
        }
        // The row is written in place; a block visits the same signals every sample, so a visit
        // of another length (or, in debug builds, another name) is a bug.
        let width = log.columns.len();
        let start = log.values.len();
        log.values.reserve(width);
        let (columns, values) = (&log.columns, &mut log.values);
        let mut j = 0;
        r.visit(&mut |s, v| {
            debug_assert_eq!(Some(s.name), columns.get(j).map(|c| c.name), "signal {j} changed name");
            values.push(v);
            j += 1;
        });
        assert_eq!(values.len() - start, width, "a sample changed its number of signals");
    }
}

/// What happened to one move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoveRecord {
    /// Target `[x, y, l]` \[m\].
    pub target: [f64; 3],
    /// Start time \[s\].
    pub start: f64,
    /// Planned duration `t_f` \[s\].
    pub planned: f64,
    /// Duration as re-planned \[s\] (`None` if the run ended first).
    pub actual: Option<f64>,
    /// The decelerating-zone re-plan.
    pub replan: Option<Replan>,
    /// `true − target` when the reference reached the target \[m\] (where the I/O knows no true
    /// state, a rig, the encoders' reading − target: see [`MoveTracker`]).
    pub final_error: Option<[f64; 3]>,
    /// `true − target` at the end of the dwell after the move \[m\].
    pub settled_error: Option<[f64; 3]>,
    /// The load's horizontal position less the target `[x, y]` on the arrival \[m\].
    pub final_load_error: Option<[f64; 2]>,
    /// The same at the end of the dwell \[m\].
    pub settled_load_error: Option<[f64; 2]>,
}

/// A planned move as the tracker needs it: target and planned duration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedMove {
    /// Target `[x, y, l]` \[m\].
    pub target: [f64; 3],
    /// Planned duration \[s\].
    pub planned: f64,
}

/// Follows the moves: start, arrival, final error one sample after the arrival, settled error at
/// the end of the dwell. It keeps a record per move, or ([`MoveTracker::bounded`]) folds each
/// move into the metrics' figures once the next one starts and keeps only the current one.
///
/// The errors are the true state's where the I/O knows it (a simulator). Where it does not (a
/// rig over a link), they are the encoders' readings' (a sample with every channel fresh and
/// finite; the load's position from the measured rope and angles): what a rig can know of its
/// own accuracy.
#[derive(Clone, Debug)]
pub struct MoveTracker {
    plan: Vec<PlannedMove>,
    ts: f64,
    moves: Vec<MoveRecord>,
    current: Option<usize>,
    pending_final: Option<usize>,
    /// The moves folded so far, when bounded.
    folded: Option<MoveFigures>,
    /// The last measured state, for the end of a run whose I/O knows no truth.
    last_measured: Option<State>,
}

/// The state the errors are taken from: the truth, else a measurement with every channel fresh
/// and finite (positions and angles; velocities unknown, 0).
fn seen(r: &Record) -> Option<State> {
    r.truth.or_else(|| {
        let q = r.measurement.to_array();
        (r.measurement.stale == 0 && q.iter().all(|x| x.is_finite())).then_some(State { q, v: [0.0; 5] })
    })
}

fn error_to(target: [f64; 3], s: &State) -> [f64; 3] {
    [s.q[0] - target[0], s.q[1] - target[1], s.q[2] - target[2]]
}

fn load_error_to(target: [f64; 3], s: &State) -> [f64; 2] {
    let p = s.load_position();
    [p[0] - target[0], p[1] - target[1]]
}

impl MoveTracker {
    /// A tracker for the moves of a plan, sampled every `ts` \[s\].
    pub fn new(plan: Vec<PlannedMove>, ts: f64) -> Self {
        MoveTracker {
            plan,
            ts,
            moves: Vec::new(),
            current: None,
            pending_final: None,
            folded: None,
            last_measured: None,
        }
    }
    /// A tracker in fixed memory for a run of any length: each move is folded into the figures
    /// once the next one starts, and the metrics list the times of the first `times_kept`
    /// moves only.
    pub fn bounded(plan: Vec<PlannedMove>, ts: f64, times_kept: usize) -> Self {
        MoveTracker { folded: Some(MoveFigures::bounded(times_kept)), ..Self::new(plan, ts) }
    }
    /// The figures of every move so far.
    pub(crate) fn figures(&self) -> MoveFigures {
        let mut f = self.folded.clone().unwrap_or_else(MoveFigures::new);
        for mv in &self.moves {
            f.add(mv, self.ts);
        }
        f
    }
    /// The moves (when bounded, the current one only).
    pub fn moves(&self) -> &[MoveRecord] {
        &self.moves
    }
    /// The moves, consumed.
    pub fn into_moves(self) -> Vec<MoveRecord> {
        self.moves
    }
    fn take_final(&mut self, truth: Option<State>) {
        if let (Some(i), Some(s)) = (self.pending_final.take(), truth) {
            self.moves[i].final_error = Some(error_to(self.moves[i].target, &s));
            self.moves[i].final_load_error = Some(load_error_to(self.moves[i].target, &s));
        }
    }
}

impl Observer for MoveTracker {
    fn record(&mut self, r: &Record) {
        let state = seen(r);
        if r.truth.is_none() && state.is_some() {
            self.last_measured = state;
        }
        self.take_final(state);
        let Some(index) = r.out.move_index else { return };
        if Some(index) != self.current && r.out.zone != crane_control::Zone::Idle {
            // The current move is the last record (moves start in order).
            if let (Some(c), Some(s)) = (self.current.and(self.moves.len().checked_sub(1)), state) {
                self.moves[c].settled_error = Some(error_to(self.moves[c].target, &s));
                self.moves[c].settled_load_error = Some(load_error_to(self.moves[c].target, &s));
            }
            if let Some(f) = &mut self.folded {
                // Every earlier move is closed now: its final error was taken on the sample after
                // its arrival, before this one (`take_final` above).
                for mv in self.moves.drain(..) {
                    f.add(&mv, self.ts);
                }
            }
            self.current = Some(index);
            let p = self
                .plan
                .get(index)
                .copied()
                .unwrap_or(PlannedMove { target: [f64::NAN; 3], planned: f64::NAN });
            self.moves.push(MoveRecord {
                target: p.target,
                start: r.t,
                planned: p.planned,
                actual: None,
                replan: None,
                final_error: None,
                settled_error: None,
                final_load_error: None,
                settled_load_error: None,
            });
        }
        // A move record exists once the first move has started.
        let Some(last) = self.moves.len().checked_sub(1) else { return };
        if let Some(rp) = r.out.replan {
            self.moves[last].replan = Some(rp);
        }
        if r.out.arrived {
            let start_k = (self.moves[last].start / self.ts).round() as u64;
            self.moves[last].actual = Some((r.k + 1 - start_k) as f64 * self.ts);
            self.pending_final = Some(last);
        }
    }

    fn finish(&mut self, end: &End) {
        let state = end.truth.or(self.last_measured);
        self.take_final(state);
        if let (Some(m), Some(s)) = (self.moves.last_mut(), state) {
            if m.settled_error.is_none() && m.actual.is_some() {
                m.settled_error = Some(error_to(m.target, &s));
                m.settled_load_error = Some(load_error_to(m.target, &s));
            }
        }
    }
}

/// What the fault handling did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FaultRecord {
    /// The fault as latched.
    pub fault: Fault,
    /// When it was detected \[s\].
    pub detected_at: f64,
    /// When the first injected fault started, if any \[s\].
    pub injected_at: Option<f64>,
    /// When the stop was complete \[s\].
    pub stopped_at: Option<f64>,
}

/// Collects the events, and from them the fault handling; adds the `end` event. Or, counting
/// ([`EventLog::counting`]), keeps none of them, only the fault handling and the end stops.
#[derive(Clone, Debug, Default)]
pub struct EventLog {
    events: Vec<Event>,
    fault: Option<FaultRecord>,
    injected_at: Option<f64>,
    counting: bool,
    end_stops: usize,
}

/// The `end` event of a run, where the true state is known.
pub(crate) fn end_event(end: &End) -> Option<Event> {
    let s = end.truth?;
    Some(Event { t: end.t, kind: EventKind::End { load: s.load_position(), trolley: [s.q[0], s.q[1]] } })
}

impl EventLog {
    /// A log that knows when the first injected fault starts.
    pub fn new(injected_at: Option<f64>) -> Self {
        EventLog { injected_at, ..Default::default() }
    }
    /// A log in fixed memory for a run of any length (its events written as they come, by
    /// another observer): the fault handling and the end stops only.
    pub fn counting(injected_at: Option<f64>) -> Self {
        EventLog { injected_at, counting: true, ..Default::default() }
    }
    /// The fault handling so far.
    pub fn fault(&self) -> Option<&FaultRecord> {
        self.fault.as_ref()
    }
    /// End-stop hits so far.
    pub fn end_stops(&self) -> usize {
        self.end_stops
    }
    /// The events and the fault handling.
    pub fn into_parts(self) -> (Vec<Event>, Option<FaultRecord>) {
        (self.events, self.fault)
    }
}

impl Observer for EventLog {
    fn record(&mut self, r: &Record) {
        for e in r.events {
            match e.kind {
                EventKind::FaultDetected(f) => {
                    self.fault = Some(FaultRecord {
                        fault: f,
                        detected_at: e.t,
                        injected_at: self.injected_at,
                        stopped_at: None,
                    })
                }
                EventKind::StopComplete { .. } => {
                    if let Some(f) = &mut self.fault {
                        f.stopped_at = Some(e.t);
                    }
                }
                EventKind::EndStop { .. } => self.end_stops += 1,
                _ => {}
            }
            if !self.counting {
                self.events.push(e.clone());
            }
        }
    }

    fn finish(&mut self, end: &End) {
        if let Some(e) = end_event(end).filter(|_| !self.counting) {
            self.events.push(e);
        }
    }
}

/// Planned and actual duration of a move.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoveTime {
    /// `t_f` as planned \[s\].
    #[serde(deserialize_with = "crate::nullable::real")]
    pub planned: f64,
    /// As re-planned (`null` if the run ended first) \[s\].
    pub actual: Option<f64>,
}

/// Re-planning summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Replans {
    /// Re-plans made (one per move that reached its decelerating zone).
    pub count: usize,
    /// Of those, how many lengthened the zone.
    pub extended: usize,
    /// Largest lengthening \[s\].
    #[serde(deserialize_with = "crate::nullable::real")]
    pub largest_extension_s: f64,
    /// Most flowchart cycles one re-plan took.
    pub max_cycles: u32,
}

/// The per-move figures, folded move by move so that a run of any length keeps a fixed amount:
/// the counts, the worst final and settled errors of the trolley `[x, y, l]` and of the load
/// `[x, y]` \[mm\] over the moves that have them, the re-plans, and the moves' times (all of
/// them, or the first [`MoveFigures::bounded`] many).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct MoveFigures {
    pub(crate) times: Vec<MoveTime>,
    /// Most move times kept (`usize::MAX`: all).
    pub(crate) times_kept: usize,
    pub(crate) started: usize,
    pub(crate) arrived: usize,
    pub(crate) settled: usize,
    pub(crate) within_1mm: usize,
    pub(crate) fin: [f64; 3],
    pub(crate) set: [f64; 3],
    pub(crate) fin_load: [f64; 2],
    pub(crate) set_load: [f64; 2],
    pub(crate) replans: Replans,
}

impl MoveFigures {
    /// Figures that keep every move's time.
    pub fn new() -> Self {
        Self::bounded(usize::MAX)
    }

    /// Figures that keep the times of the first `times_kept` moves.
    pub fn bounded(times_kept: usize) -> Self {
        MoveFigures {
            times: Vec::new(),
            times_kept,
            started: 0,
            arrived: 0,
            settled: 0,
            within_1mm: 0,
            fin: [0.0; 3],
            set: [0.0; 3],
            fin_load: [0.0; 2],
            set_load: [0.0; 2],
            replans: Replans::default(),
        }
    }

    /// The figures of `moves`, every time kept.
    pub fn of(moves: &[MoveRecord], ts: f64) -> Self {
        let mut f = Self::new();
        for mv in moves {
            f.add(mv, ts);
        }
        f
    }

    /// Folds in one move, sampled every `ts` \[s\].
    pub fn add(&mut self, mv: &MoveRecord, ts: f64) {
        self.started += 1;
        if self.times.len() < self.times_kept {
            self.times.push(MoveTime { planned: mv.planned, actual: mv.actual });
        }
        if let Some(e) = mv.final_error {
            self.arrived += 1;
            for i in 0..3 {
                self.fin[i] = self.fin[i].max(e[i].abs() * 1e3);
            }
            if e[0].abs() < 1e-3 && e[1].abs() < 1e-3 {
                self.within_1mm += 1;
            }
        }
        if let Some(e) = mv.settled_error {
            self.settled += 1;
            for i in 0..3 {
                self.set[i] = self.set[i].max(e[i].abs() * 1e3);
            }
        }
        if let Some(e) = mv.final_load_error {
            for i in 0..2 {
                self.fin_load[i] = self.fin_load[i].max(e[i].abs() * 1e3);
            }
        }
        if let Some(e) = mv.settled_load_error {
            for i in 0..2 {
                self.set_load[i] = self.set_load[i].max(e[i].abs() * 1e3);
            }
        }
        if let Some(rp) = mv.replan {
            self.replans.count += 1;
            self.replans.max_cycles = self.replans.max_cycles.max(rp.cycles);
            if rp.extended() {
                self.replans.extended += 1;
                let ext = (rp.samples - rp.nominal_samples) as f64 * ts;
                self.replans.largest_extension_s = self.replans.largest_extension_s.max(ext);
            }
        }
    }
}
