//! An I/O that replays the measurements of a recorded log (`log.csv` of a run, or a rig's log
//! with the same columns) sample by sample, and keeps the commands written to it: a controller
//! can be run again on what a crane measured, without the crane.
//!
//! The measurements are the columns `x_meas, y_meas, l_meas, theta_x_meas, theta_y_meas` (SI
//! units), or `x, y, l, theta_x, theta_y` where a log has no `*_meas`; `t` gives the sample
//! times. A sample's lost-and-stale flag is not in a log: a replayed measurement is never
//! stale.

use std::path::Path;

use crane_control::Measurement;

use crate::events::Event;
use crate::files::{read_bytes, FileError};
use crate::io::{CraneIo, RunError};

/// Largest log replayed \[bytes\] (1 GiB).
pub const MAX_BYTES: u64 = 1 << 30;

/// The measurement columns, in [`Measurement::to_array`] order.
const CHANNELS: [&str; 5] = ["x", "y", "l", "theta_x", "theta_y"];

/// The measurements of a log, and what was written back.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    file: String,
    t: Vec<f64>,
    y: Vec<[f64; 5]>,
    next: usize,
    written: Vec<[f64; 3]>,
}

impl Replay {
    /// Reads a log file.
    pub fn read(path: &Path) -> Result<Self, FileError> {
        let bytes = read_bytes(path, MAX_BYTES, "a log")?;
        Self::parse(&bytes, &path.display().to_string())
    }

    /// Parses log text; `file` names it in errors.
    pub fn parse(bytes: &[u8], file: &str) -> Result<Self, FileError> {
        let at = |line: usize, column: Option<&str>, message: String| FileError {
            line: Some(line),
            column: column.map(str::to_string),
            ..FileError::new(file, message)
        };
        let mut rd = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(bytes);
        let header = rd.headers().map_err(|e| at(1, None, format!("cannot read the header: {e}")))?.clone();
        let find = |name: &str| header.iter().position(|h| h == name);
        let t_col =
            find("t").ok_or_else(|| at(1, Some("t"), "no such column: a log needs `t` [s]".into()))?;
        let mut cols = [0usize; 5];
        for (c, name) in cols.iter_mut().zip(CHANNELS) {
            *c = find(&format!("{name}_meas")).or_else(|| find(name)).ok_or_else(|| {
                at(1, Some(name), format!("no such column: a log needs `{name}_meas` (or `{name}`)"))
            })?;
        }
        let (mut t, mut y) = (Vec::new(), Vec::new());
        for (i, rec) in rd.records().enumerate() {
            let line = i + 2;
            let rec = rec.map_err(|e| at(line, None, e.to_string()))?;
            let num = |j: usize| -> Result<f64, FileError> {
                let s = rec.get(j).unwrap_or("");
                s.parse::<f64>().map_err(|_| at(line, Some(&header[j]), format!("`{s}` is not a number")))
            };
            let time = num(t_col)?;
            if !time.is_finite() || t.last().is_some_and(|&last| time <= last) {
                return Err(at(line, Some("t"), format!("t = {time} s: times must be finite and increase")));
            }
            t.push(time);
            let mut row = [0.0; 5];
            for (v, &j) in row.iter_mut().zip(&cols) {
                *v = num(j)?;
            }
            y.push(row);
        }
        if t.is_empty() {
            return Err(FileError::new(file, "no samples: a log needs at least one row"));
        }
        Ok(Replay { file: file.to_string(), t, y, next: 0, written: Vec::new() })
    }

    /// Samples in the log.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when the log has no samples (never, once parsed).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The sample times of the log \[s\].
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// The commands written so far, one per sample.
    pub fn written(&self) -> &[[f64; 3]] {
        &self.written
    }
}

impl CraneIo for Replay {
    fn read(&mut self, t: f64) -> Result<Measurement, RunError> {
        let k = self.next;
        let Some(&logged) = self.t.get(k) else {
            return Err(RunError(format!("{}: the log ends after {} samples", self.file, self.t.len())));
        };
        // The loop's k·Ts and the log's t must be the same sample (a tenth of the smallest Ts).
        if (logged - t).abs() > 1e-5 {
            return Err(RunError(format!(
                "{}: sample {k} is at t = {logged} s in the log, the loop asks for t = {t} s (another Ts?)",
                self.file
            )));
        }
        self.next += 1;
        Ok(Measurement::from_array(self.y[k]))
    }

    fn write(&mut self, _t: f64, command: [f64; 3], _ts: f64) -> Result<(), RunError> {
        self.written.push(command);
        Ok(())
    }

    fn drain_events(&mut self, _out: &mut Vec<Event>) {}
}
