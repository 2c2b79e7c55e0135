//! A run of any length, written as it goes: the log and the events stream into a directory in
//! segments, the metrics are computed in fixed memory, and the run ends on its sample budget,
//! its plan's end, or a stop request. What `crane control` runs against a rig for hours or days.
//!
//! The directory holds, in the formats a run directory has ([`crate::output`]):
//!
//! - `log.csv`, `log.000001.csv`, `log.000002.csv`, …: the log's segments, in order. Each begins
//!   with the same header row, so a segment reads alone (`pd.read_csv`); their rows in order are
//!   the log. To join them: `cat log.csv > all.csv; for f in log.[0-9]*.csv; do tail -n +2 "$f"
//!   >> all.csv; done` (the shell sorts the six-digit numbers in order), or
//!   `pd.concat(map(pd.read_csv, [log.csv, *sorted(glob("log.[0-9]*.csv"))]))`.
//! - `log.json`: the schema (written at the first sample, rewritten at each rotation and at the
//!   end), `path` the live segments in order (one name, or a list), `rows` the samples so far.
//! - `events.csv`, `events.000001.csv`, …: the events (`t, kind, detail`), segmented the same way.
//! - `metrics.json`: at the end.
//!
//! A segment is closed and the next opened (rotation) when a row would take it past
//! [`StreamConfig::rotate_bytes`], or at the first sample [`StreamConfig::rotate_seconds`] after
//! the segment's first; never inside a row. Rows are handed to the operating system at least every
//! [`StreamConfig::flush_seconds`] of run time (and at each rotation and the end), so a crash of
//! the process loses at most that much; with [`StreamConfig::sync`] they are also forced to the
//! disk, so that a power loss loses no more either.
//!
//! Memory stays bounded whatever the duration: a row is formatted into one reused buffer, the
//! metrics' accumulators are fixed ([`crate::timing::Histogram`] for durations), moves are folded
//! as they close ([`MoveTracker::bounded`]), events are written rather than kept
//! ([`EventLog::counting`]).

use std::cell::RefCell;
use std::fs::File;
use std::io::{BufWriter, Write as _};
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};

use crane_control::method::Control;
use crane_control::signals::{Signal, Value};

use crate::events::Event;
use crate::io::{Clock, CraneIo, RunError};
use crate::metrics::{Metrics, Parts, SampleStats};
use crate::observe::{end_event, End, EventLog, FaultRecord, MoveTracker, Observer};
use crate::output::schema;
use crate::record::Record;
use crate::session::{Session, HOLD_AFTER_STOP};
use crate::stepper::Stepper;
use crate::timing::TimingStats;

/// Where and how a streaming run writes.
#[derive(Clone, Debug, PartialEq)]
pub struct StreamConfig {
    /// The directory (created if missing; it must not hold a `log.csv` already).
    pub dir: PathBuf,
    /// Largest segment \[bytes\] (a segment holds at least one row); 0: no rotation by size.
    /// Default 64 MiB.
    pub rotate_bytes: u64,
    /// Longest segment \[s\] of run time; 0: no rotation by time. Default 0.
    pub rotate_seconds: f64,
    /// Longest time rows wait in memory before they are handed to the operating system \[s\] of
    /// run time. Default 1 s.
    pub flush_seconds: f64,
    /// Force each flush to the disk (`fdatasync`): survives a power loss, costs a disk write
    /// per flush in the loop's thread. Default off.
    pub sync: bool,
    /// Segments of each file kept: an older one is deleted when a new one opens (`None`: all).
    pub keep_segments: Option<usize>,
    /// Longest wait \[s\] for a requested stop to complete before the run ends anyway (a control
    /// stack that cannot stop on request). Default 60 s.
    pub stop_timeout_seconds: f64,
    /// Moves whose planned and actual times `metrics.json` lists (`move_time_s`), the first
    /// ones; every move counts in the other figures. Default 1000.
    pub move_times_kept: usize,
}

impl StreamConfig {
    /// The defaults, into `dir`.
    pub fn new(dir: impl Into<PathBuf>) -> Self {
        StreamConfig {
            dir: dir.into(),
            rotate_bytes: 64 << 20,
            rotate_seconds: 0.0,
            flush_seconds: 1.0,
            sync: false,
            keep_segments: None,
            stop_timeout_seconds: 60.0,
            move_times_kept: 1000,
        }
    }

    fn check(&self) -> Result<(), RunError> {
        let bad = |what: &str, v: f64| RunError(format!("stream: {what} = {v} s must be finite and ≥ 0"));
        for (what, v) in [
            ("rotate_seconds", self.rotate_seconds),
            ("flush_seconds", self.flush_seconds),
            ("stop_timeout_seconds", self.stop_timeout_seconds),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(what, v));
            }
        }
        if self.keep_segments == Some(0) {
            return Err(RunError("stream: keep_segments must be at least 1".into()));
        }
        Ok(())
    }
}

/// Why a streaming run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StreamEnd {
    /// The control stack finished (its plan done, or a fault's stop complete and held), in a
    /// session that ends then ([`Session::until_finished`]).
    Finished,
    /// The sample budget ([`Session::samples`]) ran out.
    Budget,
    /// A stop was requested, and it completed and was held for 3 s.
    Stopped,
    /// A stop was requested and had not completed after [`StreamConfig::stop_timeout_seconds`].
    StopTimeout,
    /// The I/O could not go on ([`CraneIo::ended`]: a link to the crane lost).
    IoEnded,
}

/// What a streaming run produced (beside its files).
#[derive(Clone, Debug, PartialEq)]
pub struct StreamSummary {
    /// The metrics (also in `metrics.json`).
    pub metrics: Metrics,
    /// Samples run (rows of the log).
    pub samples: u64,
    /// Why it ended.
    pub ended: StreamEnd,
    /// The fault handling, if a fault was detected.
    pub fault: Option<FaultRecord>,
    /// The log's segments still present, in order.
    pub log_segments: Vec<PathBuf>,
    /// The events' segments still present, in order.
    pub event_segments: Vec<PathBuf>,
}

/// The name of segment `i` of `stem`: `log.csv`, then `log.000001.csv`, ….
pub fn segment_name(stem: &str, i: u64) -> String {
    if i == 0 {
        format!("{stem}.csv")
    } else {
        format!("{stem}.{i:06}.csv")
    }
}

/// The segments of `stem` (`log`, `events`) in `dir`, in order.
pub fn segments(dir: &Path, stem: &str) -> std::io::Result<Vec<PathBuf>> {
    let mut found: Vec<(u64, PathBuf)> = Vec::new();
    for e in std::fs::read_dir(dir)? {
        let name = e?.file_name().to_string_lossy().into_owned();
        let index = if name == format!("{stem}.csv") {
            Some(0)
        } else {
            name.strip_prefix(&format!("{stem}."))
                .and_then(|r| r.strip_suffix(".csv"))
                .filter(|n| n.len() >= 6 && n.bytes().all(|b| b.is_ascii_digit()))
                .and_then(|n| n.parse().ok())
        };
        if let Some(i) = index {
            found.push((i, dir.join(name)));
        }
    }
    found.sort();
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// One segmented CSV file: its header, the open segment, the rotation and flush rules.
struct Segmented {
    dir: PathBuf,
    stem: &'static str,
    header: Vec<u8>,
    file: Option<BufWriter<File>>,
    /// Index of the open segment, and of the oldest kept.
    index: u64,
    oldest: u64,
    bytes: u64,
    rows_in_segment: u64,
    segment_t: f64,
    /// Whether the first segment was opened.
    opened: bool,
}

impl Segmented {
    fn new(dir: &Path, stem: &'static str) -> Self {
        Segmented {
            dir: dir.to_path_buf(),
            stem,
            header: Vec::new(),
            file: None,
            index: 0,
            oldest: 0,
            bytes: 0,
            rows_in_segment: 0,
            segment_t: 0.0,
            opened: false,
        }
    }

    fn io(&self, what: &str, e: std::io::Error) -> RunError {
        RunError(format!("{}: {what}: {e}", self.dir.join(segment_name(self.stem, self.index)).display()))
    }

    fn open(&mut self, t: f64, cfg: &StreamConfig) -> Result<(), RunError> {
        let path = self.dir.join(segment_name(self.stem, self.index));
        let f = File::options()
            .write(true)
            .create_new(true)
            .open(&path)
            .map_err(|e| self.io("cannot create", e))?;
        let mut w = BufWriter::with_capacity(64 << 10, f);
        w.write_all(&self.header).map_err(|e| self.io("cannot write", e))?;
        self.file = Some(w);
        self.opened = true;
        self.bytes = self.header.len() as u64;
        self.rows_in_segment = 0;
        self.segment_t = t;
        if let Some(keep) = cfg.keep_segments {
            while self.index - self.oldest >= keep as u64 {
                let old = self.dir.join(segment_name(self.stem, self.oldest));
                std::fs::remove_file(&old)
                    .map_err(|e| RunError(format!("{}: cannot remove: {e}", old.display())))?;
                self.oldest += 1;
            }
        }
        Ok(())
    }

    /// Closes the open segment, its rows handed to the operating system (and the disk).
    fn close(&mut self, cfg: &StreamConfig) -> Result<(), RunError> {
        self.flush(cfg)?;
        self.file = None;
        Ok(())
    }

    fn flush(&mut self, cfg: &StreamConfig) -> Result<(), RunError> {
        if let Some(w) = &mut self.file {
            w.flush().map_err(|e| RunError(format!("{}: cannot write: {e}", self.stem)))?;
            if cfg.sync {
                w.get_ref().sync_data().map_err(|e| RunError(format!("{}: cannot sync: {e}", self.stem)))?;
            }
        }
        Ok(())
    }

    /// Writes one row at run time `t`, rotating first where the rules say; true when it rotated.
    fn row(&mut self, row: &[u8], t: f64, cfg: &StreamConfig) -> Result<bool, RunError> {
        let mut rotated = false;
        if self.file.is_none() {
            self.open(t, cfg)?;
        } else if self.rows_in_segment > 0
            && ((cfg.rotate_bytes > 0 && self.bytes + row.len() as u64 > cfg.rotate_bytes)
                || (cfg.rotate_seconds > 0.0 && t - self.segment_t >= cfg.rotate_seconds))
        {
            self.close(cfg)?;
            self.index += 1;
            self.open(t, cfg)?;
            rotated = true;
        }
        let w = self.file.as_mut().expect("opened above");
        w.write_all(row).map_err(|e| RunError(format!("{}: cannot write: {e}", self.stem)))?;
        self.bytes += row.len() as u64;
        self.rows_in_segment += 1;
        Ok(rotated)
    }

    fn live(&self) -> Vec<String> {
        if !self.opened {
            return Vec::new();
        }
        (self.oldest..=self.index).map(|i| segment_name(self.stem, i)).collect()
    }
}

/// A byte buffer the CSV writer writes into and the stream reads from and clears.
#[derive(Clone, Default)]
struct Shared(Rc<RefCell<Vec<u8>>>);

impl std::io::Write for Shared {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Formats CSV rows as [`crate::output::csv::render`] does, into one reused buffer.
struct RowFormat {
    w: ::csv::Writer<Shared>,
    buf: Shared,
    ryu: ryu::Buffer,
    int: itoa::Buffer,
}

impl RowFormat {
    fn new() -> Self {
        let buf = Shared(Rc::new(RefCell::new(Vec::with_capacity(4096))));
        RowFormat {
            w: ::csv::Writer::from_writer(buf.clone()),
            buf,
            ryu: ryu::Buffer::new(),
            int: itoa::Buffer::new(),
        }
    }

    fn field(&mut self, v: Value) -> Result<(), ::csv::Error> {
        match v {
            Value::Real(x) => self.w.write_field(crate::output::csv::real_in(&mut self.ryu, x)),
            Value::Int(n) => self.w.write_field(self.int.format(n)),
            Value::Text(s) => self.w.write_field(s),
        }
    }

    /// Ends the row; its bytes are in [`RowFormat::bytes`] until [`RowFormat::clear`].
    fn end(&mut self) -> Result<(), RunError> {
        self.w.write_record(None::<&[u8]>).map_err(|x| RunError(format!("csv: {x}")))?;
        self.flush()
    }

    fn flush(&mut self) -> Result<(), RunError> {
        self.w.flush().map_err(|x| RunError(format!("csv: {x}")))
    }

    fn bytes(&self) -> std::cell::Ref<'_, Vec<u8>> {
        self.buf.0.borrow()
    }

    fn clear(&mut self) {
        self.buf.0.borrow_mut().clear();
    }
}

/// The observer that writes the log and the events as they come. Its first error is kept and
/// ends the run at the end of the sample.
struct Writer<'c> {
    cfg: &'c StreamConfig,
    log: Segmented,
    events: Segmented,
    log_fmt: RowFormat,
    event_fmt: RowFormat,
    columns: Vec<Signal>,
    types: Vec<&'static str>,
    rows: u64,
    last_flush: f64,
    error: Option<RunError>,
}

impl<'c> Writer<'c> {
    fn new(cfg: &'c StreamConfig) -> Result<Self, RunError> {
        std::fs::create_dir_all(&cfg.dir)
            .map_err(|e| RunError(format!("{}: cannot create: {e}", cfg.dir.display())))?;
        let mut w = Writer {
            cfg,
            log: Segmented::new(&cfg.dir, "log"),
            events: Segmented::new(&cfg.dir, "events"),
            log_fmt: RowFormat::new(),
            event_fmt: RowFormat::new(),
            columns: Vec::new(),
            types: Vec::new(),
            rows: 0,
            last_flush: 0.0,
            error: None,
        };
        w.event_fmt.w.write_record(["t", "kind", "detail"]).map_err(|e| RunError(format!("csv: {e}")))?;
        w.event_fmt.flush()?;
        w.events.header = w.event_fmt.bytes().clone();
        w.event_fmt.clear();
        Ok(w)
    }

    fn schema(&self) -> Result<(), RunError> {
        let live = self.log.live();
        let path = match live.as_slice() {
            [one] => serde_json::json!(one),
            many => serde_json::json!(many),
        };
        let bytes = schema::render_parts(&self.columns, &self.types, self.rows, path).map_err(RunError)?;
        let file = self.cfg.dir.join("log.json");
        crate::output::write_atomic(&file, &bytes).map_err(|e| RunError(format!("{}: {e}", file.display())))
    }

    fn event(&mut self, e: &Event) -> Result<(), RunError> {
        let csv_err = |x: ::csv::Error| RunError(format!("csv: {x}"));
        let t = ryu::Buffer::new().format(e.t).to_string();
        self.event_fmt.w.write_record([t.as_str(), e.kind.name(), &e.kind.to_string()]).map_err(csv_err)?;
        self.event_fmt.flush()?;
        let r = self.events.row(&self.event_fmt.bytes(), e.t, self.cfg);
        self.event_fmt.clear();
        r.map(|_| ())
    }

    fn record_inner(&mut self, r: &Record) -> Result<(), RunError> {
        if self.columns.is_empty() {
            let (columns, types) = (&mut self.columns, &mut self.types);
            r.visit(&mut |s, v| {
                columns.push(*s);
                types.push(schema::type_of(v.into()));
            });
            self.log_fmt
                .w
                .write_record(self.columns.iter().map(|c| c.name))
                .map_err(|e| RunError(format!("csv: {e}")))?;
            self.log_fmt.flush()?;
            self.log.header = self.log_fmt.bytes().clone();
            self.log_fmt.clear();
            self.last_flush = r.t;
            self.events.open(r.t, self.cfg)?;
        }
        let mut failed = None;
        let mut n = 0;
        let fmt = &mut self.log_fmt;
        r.visit(&mut |_, v| {
            n += 1;
            if failed.is_none() {
                failed = fmt.field(v).err();
            }
        });
        if let Some(e) = failed {
            return Err(RunError(format!("csv: {e}")));
        }
        if n != self.columns.len() {
            return Err(RunError(format!(
                "a sample has {n} signals, the log {} columns",
                self.columns.len()
            )));
        }
        self.log_fmt.end()?;
        let rotated = self.log.row(&self.log_fmt.bytes(), r.t, self.cfg);
        self.log_fmt.clear();
        let rotated = rotated?;
        self.rows += 1;
        for e in r.events {
            self.event(e)?;
        }
        if self.rows == 1 || rotated {
            self.schema()?;
        }
        if r.t - self.last_flush >= self.cfg.flush_seconds {
            self.log.flush(self.cfg)?;
            self.events.flush(self.cfg)?;
            self.last_flush = r.t;
        }
        Ok(())
    }

    fn finish_inner(&mut self, end: &End) -> Result<(), RunError> {
        if !self.events.opened {
            // No event yet: the header alone, so that the file is there.
            self.events.open(end.t, self.cfg)?;
        }
        if let Some(e) = end_event(end) {
            self.event(&e)?;
        }
        self.log.close(self.cfg)?;
        self.events.close(self.cfg)?;
        if !self.columns.is_empty() {
            self.schema()?;
        }
        Ok(())
    }
}

impl Observer for Writer<'_> {
    fn record(&mut self, r: &Record) {
        if self.error.is_none() {
            self.error = self.record_inner(r).err();
        }
    }
    fn finish(&mut self, end: &End) {
        if self.error.is_none() {
            self.error = self.finish_inner(end).err();
        }
    }
}

impl Session {
    /// Runs `control` over `io` by `clock` for as long as it takes, writing the log, the events
    /// and at the end the metrics into `cfg.dir` as it goes (the layout and the rotation are the
    /// [module's](crate::stream)), in memory that does not grow with the run's length.
    ///
    /// The run ends, at a sample boundary, on the first of:
    /// - `self.samples` samples (`Ts` = `self.ts` \[s\] each: a `--duration` of `D` s is
    ///   `D / Ts` samples) → [`StreamEnd::Budget`];
    /// - with `self.until_finished`, the control stack finished (plan done, or a fault's
    ///   controlled stop complete and held 3 s) → [`StreamEnd::Finished`];
    /// - `stop` seen set (an `AtomicBool` the caller sets, from a Ctrl-C or SIGTERM handler):
    ///   `on_stop` is called once, before the next sample, to ask the control stack for a
    ///   controlled stop (`|c| c.request_stop()` with `crane_control::method::Control`'s
    ///   `request_stop`); the run goes on until the stop is complete and held 3 s
    ///   ([`StreamEnd::Stopped`]), or until the stack is finished, or for
    ///   `cfg.stop_timeout_seconds` at most ([`StreamEnd::StopTimeout`]);
    /// - the I/O cannot go on ([`CraneIo::ended`]: a link lost) → [`StreamEnd::IoEnded`].
    ///
    /// `observers` see every record too (the caller's own: a bounded log for figures, say).
    ///
    /// A clock that keeps real time ([`crate::realtime::RtClock`]) adds the timing columns to
    /// the log and `timing` to the metrics. `self.keep_log` and `self.expected_samples` are not
    /// used: the log is always written, never kept.
    ///
    /// Errors: the I/O's, the clock's, and any file the run cannot write (what was written
    /// until then stays).
    // Each argument is one seam of the run (the stack, its I/O, its clock, the files, the stop,
    // its hook, the caller's observers); a struct of them would only rename them.
    #[allow(clippy::too_many_arguments)]
    pub fn stream(
        &self,
        control: &mut dyn Control,
        io: &mut dyn CraneIo,
        clock: &mut dyn Clock,
        cfg: &StreamConfig,
        stop: &AtomicBool,
        on_stop: &mut dyn FnMut(&mut dyn Control),
        observers: &mut [&mut dyn Observer],
    ) -> Result<StreamSummary, RunError> {
        cfg.check()?;
        let mut writer = Writer::new(cfg)?;
        let mut moves = MoveTracker::bounded(self.moves.clone(), self.ts, cfg.move_times_kept);
        let mut events = EventLog::counting(self.injected_at);
        let mut stats = SampleStats::bounded(self.command_limit);
        let mut timing = TimingStats::new();
        let mut stepper = Stepper::new(control, io, clock, self.ts, self.drives);
        let hold = (HOLD_AFTER_STOP / self.ts).round() as u64;
        let timeout = (cfg.stop_timeout_seconds / self.ts).round() as u64;
        let (mut hold_until, mut requested): (Option<u64>, Option<u64>) = (None, None);
        let mut k: u64 = 0;
        let ended = loop {
            let ending = self.until_finished || requested.is_some();
            let by = if requested.is_some() { StreamEnd::Stopped } else { StreamEnd::Finished };
            match hold_until {
                Some(h) if ending && k >= h => break by,
                None if ending && stepper.control().finished() => break by,
                _ => {}
            }
            if k >= self.samples as u64 {
                break StreamEnd::Budget;
            }
            if stepper.io().ended().is_some() {
                break StreamEnd::IoEnded;
            }
            if let (Some(r0), None) = (requested, hold_until) {
                if k >= r0 + timeout {
                    break StreamEnd::StopTimeout;
                }
            }
            if requested.is_none() && stop.load(Ordering::Relaxed) {
                on_stop(stepper.control_mut());
                requested = Some(k);
            }
            let r = stepper.step()?;
            if r.out.stop_complete_now {
                hold_until = Some(k + hold);
            }
            for o in [&mut writer as &mut dyn Observer, &mut moves, &mut events, &mut stats, &mut timing] {
                o.record(&r);
            }
            for o in observers.iter_mut() {
                o.record(&r);
            }
            if let Some(e) = writer.error.take() {
                return Err(e);
            }
            k += 1;
        };
        let end = End { t: stepper.t(), truth: stepper.io().truth() };
        for o in [&mut writer as &mut dyn Observer, &mut moves, &mut events, &mut stats, &mut timing] {
            o.finish(&end);
        }
        for o in observers.iter_mut() {
            o.finish(&end);
        }
        if let Some(e) = writer.error.take() {
            return Err(e);
        }
        let load_final = end.truth.map_or([f64::NAN; 3], |s| s.load_position());
        let fault = events.fault().copied();
        let metrics = Metrics::from_parts(&Parts {
            experiment: &self.experiment,
            method: &self.method,
            ts: self.ts,
            stats: &stats,
            moves: &moves.figures(),
            planned: self.moves.len(),
            drives: self.drives,
            end_stops: events.end_stops(),
            fault: fault.as_ref(),
            load_final,
            timing: timing.metrics(),
            // A streamed run of an operator is not scored by its releases yet.
            manual: None,
        });
        let file = cfg.dir.join("metrics.json");
        let bytes = serde_json::to_vec_pretty(&metrics).map_err(|e| RunError(e.to_string()))?;
        crate::output::write_atomic(&file, &bytes)
            .map_err(|e| RunError(format!("{}: {e}", file.display())))?;
        let paths = |s: &Segmented| s.live().into_iter().map(|n| cfg.dir.join(n)).collect();
        Ok(StreamSummary {
            metrics,
            samples: k,
            ended,
            fault,
            log_segments: paths(&writer.log),
            event_segments: paths(&writer.events),
        })
    }
}
