//! Progress of a long command on standard error: a redrawn bar on a terminal, a plain line every
//! few seconds otherwise, one JSON object a line for a wrapper, or nothing.
//!
//! The rate is the runs done over the wall time elapsed since the start, and the time left the
//! runs left over that rate; before the first run has finished there is neither (the line says
//! `starting`), never a rate of 0 or an infinite time left.

use std::io::{IsTerminal as _, Write as _};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressState, ProgressStyle};

/// How a long command shows its progress on standard error (`--progress`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// A redrawn bar when standard error is a terminal, plain lines otherwise.
    Auto,
    /// A redrawn bar (drawn only on a terminal).
    Bar,
    /// A line at the start, at the first finished run, every few seconds and at the end.
    Plain,
    /// As `plain`, each line a JSON object: done, total, elapsed_s, rate_per_s, eta_s, failed,
    /// incomplete, state.
    Json,
    /// Nothing.
    None,
}

/// `--progress MODE` and `--quiet`, the progress flags of a long command.
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct Choice {
    /// Progress on standard error: auto (a bar on a terminal, else plain lines), bar, plain (a
    /// line every CRANE_PROGRESS_INTERVAL_S seconds, default 5, and at the first and the last
    /// run), json (the same lines as JSON objects) or none.
    #[arg(long, value_enum, default_value_t = Mode::Auto, value_name = "MODE")]
    progress: Mode,
    /// No progress on standard error (as --progress none).
    #[arg(long, conflicts_with = "progress")]
    quiet: bool,
}

impl Choice {
    /// The mode asked for, `auto` resolved.
    pub fn mode(&self) -> Mode {
        if self.quiet {
            Mode::None
        } else {
            self.progress.resolved()
        }
    }
}

impl Mode {
    /// `auto` as `bar` when standard error is a terminal, else `plain`; any other mode as it is.
    pub fn resolved(self) -> Mode {
        match self {
            Mode::Auto if std::io::stderr().is_terminal() => Mode::Bar,
            Mode::Auto => Mode::Plain,
            m => m,
        }
    }
}

/// The environment variable that sets the seconds between two periodic lines of `plain` and
/// `json` (default [`DEFAULT_INTERVAL`]; 0 prints a line for every run).
pub const INTERVAL_VAR: &str = "CRANE_PROGRESS_INTERVAL_S";
/// Seconds between two periodic lines.
pub const DEFAULT_INTERVAL: f64 = 5.0;

/// Where a long command is: what the lines say.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Snapshot {
    /// Runs finished.
    pub done: u64,
    /// Runs asked for.
    pub total: u64,
    /// Runs that failed to simulate, of `done`.
    pub failed: u64,
    /// Runs that simulated but did not complete the plan, of `done`.
    pub incomplete: u64,
    /// Wall time since the start \[s\].
    pub elapsed_s: f64,
}

impl Snapshot {
    /// Runs per second of wall time since the start, once a run has finished.
    pub fn rate_per_s(&self) -> Option<f64> {
        (self.done > 0 && self.elapsed_s > 0.0).then(|| self.done as f64 / self.elapsed_s)
    }

    /// Seconds left at the rate so far, once a run has finished.
    pub fn eta_s(&self) -> Option<f64> {
        self.rate_per_s().map(|r| self.total.saturating_sub(self.done) as f64 / r)
    }

    /// `37/200 runs, 0.42 runs/s, elapsed 1 min 28 s, ETA 6 min 28 s` (the part after the
    /// command's name; `noun` for `runs`), `done` or `interrupted` in place of the ETA at the end.
    fn text(&self, noun: &str, state: State) -> String {
        let mut s = format!("{}/{} {noun}", self.done, self.total);
        match self.rate_per_s() {
            Some(r) => s += &format!(", {} {noun}/s", rate(r)),
            None => s += ", starting",
        }
        s += &format!(", elapsed {}", duration(self.elapsed_s));
        match (state, self.eta_s()) {
            (State::Running, Some(eta)) => s += &format!(", ETA {}", duration(eta)),
            (State::Done | State::Interrupted, _) => s += &format!(", {}", state.name()),
            _ => {}
        }
        for (n, what) in [(self.failed, "failed"), (self.incomplete, "incomplete")] {
            if n > 0 {
                s += &format!(", {n} {what}");
            }
        }
        s
    }

    fn json(&self, command: &str, state: State) -> String {
        serde_json::json!({
            "command": command,
            "state": state.name(),
            "done": self.done,
            "total": self.total,
            "elapsed_s": self.elapsed_s,
            "rate_per_s": self.rate_per_s(),
            "eta_s": self.eta_s(),
            "failed": self.failed,
            "incomplete": self.incomplete,
        })
        .to_string()
    }
}

/// What a line reports: nothing finished yet, some finished, or the end.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum State {
    Starting,
    Running,
    Done,
    Interrupted,
}

impl State {
    fn name(self) -> &'static str {
        match self {
            State::Starting => "starting",
            State::Running => "running",
            State::Done => "done",
            State::Interrupted => "interrupted",
        }
    }
}

/// A rate with two significant digits: `0.42`, `4.2`, `42`, `420`.
pub fn rate(r: f64) -> String {
    let decimals = if r > 0.0 && r.is_finite() { (1 - r.log10().floor() as i32).max(0) } else { 0 };
    format!("{r:.*}", decimals as usize)
}

/// A wall time as a person reads it: `8 s`, `6 min 28 s`, `2 h 5 min`.
pub fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..=59 => format!("{s} s"),
        60..=3599 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, s % 3600 / 60),
    }
}

/// The progress of `total` runs of one command, shared by the threads that run them. `plain` and
/// `json` print a line at the start, at the first finished run, then whenever a run finishes or a
/// second ticks at least an interval after the last line (a sign of life while runs take longer
/// than that), and at the end.
pub struct Progress {
    shared: Arc<Shared>,
    bar: Option<ProgressBar>,
    ticker: Option<std::thread::JoinHandle<()>>,
}

struct Shared {
    command: &'static str,
    noun: &'static str,
    mode: Mode,
    started: Instant,
    interval: Duration,
    // state, under one lock so that the lines come out in the order of their counts
    counts: Mutex<Counts>,
    wake: Condvar,
}

struct Counts {
    snap: Snapshot,
    /// When the last line was printed.
    last: Instant,
    stopped: bool,
}

impl Progress {
    /// Starts the progress of `total` runs (`noun`: what a run is, `runs`, `methods`) of `command`
    /// in `mode` (`auto` resolved: see [`Choice::mode`]) and prints its first line.
    pub fn start(command: &'static str, noun: &'static str, mode: Mode, total: u64) -> Self {
        let interval = std::env::var(INTERVAL_VAR)
            .ok()
            .and_then(|v| v.trim().parse::<f64>().ok())
            .filter(|v| v.is_finite() && *v >= 0.0)
            .unwrap_or(DEFAULT_INTERVAL);
        let bar = (mode == Mode::Bar).then(|| {
            let bar = ProgressBar::new(total);
            let style = ProgressStyle::with_template("{bar:40} {status}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .with_key("status", move |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let snap = Snapshot {
                        done: s.pos(),
                        total: s.len().unwrap_or(0),
                        failed: 0,
                        incomplete: 0,
                        elapsed_s: s.elapsed().as_secs_f64(),
                    };
                    let _ = w.write_str(&snap.text(noun, State::Running));
                });
            bar.set_style(style);
            bar.enable_steady_tick(Duration::from_secs(1));
            bar
        });
        let now = Instant::now();
        let snap = Snapshot { done: 0, total, failed: 0, incomplete: 0, elapsed_s: 0.0 };
        let shared = Arc::new(Shared {
            command,
            noun,
            mode,
            started: now,
            interval: Duration::from_secs_f64(interval),
            counts: Mutex::new(Counts { snap, last: now, stopped: false }),
            wake: Condvar::new(),
        });
        shared.line(&snap, State::Starting);
        let lines = matches!(mode, Mode::Plain | Mode::Json);
        let ticker = (lines && interval > 0.0).then(|| {
            let s = Arc::clone(&shared);
            std::thread::spawn(move || s.tick())
        });
        Progress { shared, bar, ticker }
    }

    /// One run finished (`failed`: it did not simulate; `incomplete`: it did, but the crane did not
    /// complete the plan). Prints a line for the first run and then at most every interval, never
    /// for the last (the end's line reports it).
    pub fn finished(&self, failed: bool, incomplete: bool) {
        if let Some(bar) = &self.bar {
            bar.inc(1);
        }
        let mut c = self.shared.lock();
        c.snap.done += 1;
        c.snap.failed += u64::from(failed);
        c.snap.incomplete += u64::from(incomplete);
        let now = Instant::now();
        c.snap.elapsed_s = now.duration_since(self.shared.started).as_secs_f64();
        let due = c.snap.done == 1 || now.duration_since(c.last) >= self.shared.interval;
        if due && c.snap.done < c.snap.total {
            c.last = now;
            self.shared.line(&c.snap, State::Running);
        }
    }

    /// The last line: every run done, or `interrupted`.
    pub fn finish(mut self, interrupted: bool) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
        self.shared.lock().stopped = true;
        self.shared.wake.notify_all();
        if let Some(t) = self.ticker.take() {
            let _ = t.join();
        }
        let mut c = self.shared.lock();
        c.snap.elapsed_s = self.shared.started.elapsed().as_secs_f64();
        self.shared.line(&c.snap, if interrupted { State::Interrupted } else { State::Done });
    }
}

impl Shared {
    fn lock(&self) -> std::sync::MutexGuard<'_, Counts> {
        self.counts.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The ticker's loop: a line whenever an interval has passed since the last, until stopped.
    fn tick(&self) {
        let mut c = self.lock();
        while !c.stopped {
            let wait = self.interval.saturating_sub(c.last.elapsed()).max(Duration::from_millis(10));
            c = self.wake.wait_timeout(c, wait).unwrap_or_else(|e| e.into_inner()).0;
            if !c.stopped && c.last.elapsed() >= self.interval {
                c.last = Instant::now();
                c.snap.elapsed_s = self.started.elapsed().as_secs_f64();
                let state = if c.snap.done == 0 { State::Starting } else { State::Running };
                self.line(&c.snap, state);
            }
        }
    }

    fn line(&self, snap: &Snapshot, state: State) {
        let text = match self.mode {
            Mode::Plain => format!("{}: {}", self.command, snap.text(self.noun, state)),
            Mode::Json => snap.json(self.command, state),
            Mode::Auto | Mode::Bar | Mode::None => return,
        };
        let _ = writeln!(std::io::stderr(), "{text}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(done: u64, elapsed_s: f64) -> Snapshot {
        Snapshot { done, total: 200, failed: 0, incomplete: 0, elapsed_s }
    }

    #[test]
    fn before_the_first_run_there_is_no_rate_and_no_eta() {
        for s in [at(0, 0.0), at(0, 30.0)] {
            assert_eq!((s.rate_per_s(), s.eta_s()), (None, None));
            let t = s.text("runs", State::Running);
            assert!(t.contains("starting") && !t.contains("runs/s") && !t.contains("ETA"), "{t}");
        }
    }

    #[test]
    fn rate_is_runs_over_wall_time_and_eta_the_runs_left_over_it() {
        let s = at(37, 88.0);
        assert!((s.rate_per_s().unwrap() - 37.0 / 88.0).abs() < 1e-12);
        assert!((s.eta_s().unwrap() - 163.0 * 88.0 / 37.0).abs() < 1e-9);
        assert_eq!(
            s.text("runs", State::Running),
            "37/200 runs, 0.42 runs/s, elapsed 1 min 28 s, ETA 6 min 28 s"
        );
    }

    #[test]
    fn a_slow_rate_keeps_two_significant_digits() {
        assert_eq!(rate(0.0042), "0.0042");
        assert_eq!(rate(0.42), "0.42");
        assert_eq!(rate(4.2), "4.2");
        assert_eq!(rate(237.4), "237");
    }

    #[test]
    fn durations_read_as_a_person_says_them() {
        assert_eq!(duration(0.4), "0 s");
        assert_eq!(duration(388.0), "6 min 28 s");
        assert_eq!(duration(7500.0), "2 h 5 min");
    }

    #[test]
    fn the_end_says_done_and_counts_what_did_not_complete() {
        let s = Snapshot { done: 200, total: 200, failed: 1, incomplete: 3, elapsed_s: 480.0 };
        assert_eq!(
            s.text("runs", State::Done),
            "200/200 runs, 0.42 runs/s, elapsed 8 min 0 s, done, 1 failed, 3 incomplete"
        );
        let v: serde_json::Value = serde_json::from_str(&s.json("sweep", State::Done)).unwrap();
        assert_eq!(
            (v["done"].as_u64(), v["total"].as_u64(), v["eta_s"].as_f64()),
            (Some(200), Some(200), Some(0.0))
        );
        assert_eq!(v["state"], "done");
        let v: serde_json::Value = serde_json::from_str(&at(0, 1.0).json("sweep", State::Starting)).unwrap();
        assert!(v["rate_per_s"].is_null() && v["eta_s"].is_null());
    }
}
