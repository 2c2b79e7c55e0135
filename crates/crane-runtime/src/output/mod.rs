//! Files a run leaves behind, all generated from the one signal schema
//! ([`crane_control::signals`]): a [`Table`] is columns described once (name, unit, meaning) and
//! rows of their values, and every table is written the same two ways:
//!
//! - CSV ([`csv::render`]): one header row of column names, one row per sample (or run), SI
//!   units, numbers in the shortest form that reads back to the same `f64`, NaN as `NaN`. A plain
//!   header is what `pandas.read_csv` and `polars.read_csv` read without options; the units and
//!   meanings go beside it, in
//! - a Frictionless-style table schema ([`schema::render`]), one field per column with its
//!   `name`, `type`, `unit` and `description`.
//!
//! A run's log is the table `log.csv` with its schema `log.json` ([`LOG_FORMATS`]; a new format
//! of the log is one file here implementing [`LogFormat`] and one line in that list); a sweep's
//! runs are the table `runs.csv` with `runs.json`. `events.csv` ([`events_csv`]) is `t, kind,
//! detail`.
//!
//! Every file is written to a temporary name in its directory and renamed ([`write_atomic`]), so
//! a failed run leaves no partial file.

pub mod csv;
pub mod schema;

use std::io::Write as _;
use std::path::Path;

use crane_control::signals::{Signal, Value};

use crate::events::Event;
use crate::observe::Log;

/// One field of a table row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Field<'a> {
    /// A real number in the column's unit (NaN where there is none).
    Real(f64),
    /// A count, an index or a bit mask.
    Int(i64),
    /// A text.
    Text(&'a str),
}

impl From<Value> for Field<'static> {
    fn from(v: Value) -> Self {
        match v {
            Value::Real(x) => Field::Real(x),
            Value::Int(n) => Field::Int(n),
            Value::Text(s) => Field::Text(s),
        }
    }
}

/// Columns described by the signal schema, and rows of their values.
pub trait Table {
    /// The columns, in order.
    fn columns(&self) -> &[Signal];
    /// Number of rows.
    fn rows(&self) -> usize;
    /// Calls `f` with each field of row `i`, in column order.
    fn row(&self, i: usize, f: &mut dyn FnMut(Field<'_>));
}

impl Table for Log {
    fn columns(&self) -> &[Signal] {
        Log::columns(self)
    }
    fn rows(&self) -> usize {
        Log::rows(self)
    }
    fn row(&self, i: usize, f: &mut dyn FnMut(Field<'_>)) {
        for v in Log::row(self, i) {
            f(Field::from(*v));
        }
    }
}

/// An owned field, for tables whose texts are made at run time (a sweep's errors).
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// A real number.
    Real(f64),
    /// An integer.
    Int(i64),
    /// A text.
    Text(String),
}

impl From<Value> for Cell {
    fn from(v: Value) -> Self {
        match v {
            Value::Real(x) => Cell::Real(x),
            Value::Int(n) => Cell::Int(n),
            Value::Text(s) => Cell::Text(s.to_string()),
        }
    }
}

/// A table held in memory, row by row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rows {
    columns: Vec<Signal>,
    cells: Vec<Cell>,
}

impl Rows {
    /// An empty table of `columns`.
    pub fn new(columns: Vec<Signal>) -> Self {
        Rows { columns, cells: Vec::new() }
    }
    /// Appends a row; it must have a cell per column.
    pub fn push(&mut self, row: Vec<Cell>) {
        assert_eq!(
            row.len(),
            self.columns.len(),
            "a row of {} cells in a table of {} columns",
            row.len(),
            self.columns.len()
        );
        self.cells.extend(row);
    }
    /// The cell at row `i` of the column `name`.
    pub fn get(&self, i: usize, name: &str) -> Option<&Cell> {
        let j = self.columns.iter().position(|c| c.name == name)?;
        self.cells.get(i * self.columns.len() + j)
    }
}

impl Table for Rows {
    fn columns(&self) -> &[Signal] {
        &self.columns
    }
    fn rows(&self) -> usize {
        self.cells.len().checked_div(self.columns.len()).unwrap_or(0)
    }
    fn row(&self, i: usize, f: &mut dyn FnMut(Field<'_>)) {
        let w = self.columns.len();
        for c in &self.cells[i * w..(i + 1) * w] {
            f(match c {
                Cell::Real(x) => Field::Real(*x),
                Cell::Int(n) => Field::Int(*n),
                Cell::Text(s) => Field::Text(s),
            });
        }
    }
}

/// A way to write the log.
pub trait LogFormat: Sync {
    /// The file name in a run directory.
    fn file_name(&self) -> &'static str;
    /// The file's bytes.
    fn render(&self, log: &Log) -> Result<Vec<u8>, String>;
}

/// `log.csv`.
pub struct LogCsv;

impl LogFormat for LogCsv {
    fn file_name(&self) -> &'static str {
        "log.csv"
    }
    fn render(&self, log: &Log) -> Result<Vec<u8>, String> {
        csv::render(log)
    }
}

/// `log.json`, the schema of `log.csv`.
pub struct LogSchema;

impl LogFormat for LogSchema {
    fn file_name(&self) -> &'static str {
        "log.json"
    }
    fn render(&self, log: &Log) -> Result<Vec<u8>, String> {
        schema::render(log, "log.csv")
    }
}

/// The formats every run writes.
pub const LOG_FORMATS: &[&dyn LogFormat] = &[&LogCsv, &LogSchema];

/// Events as CSV text: `t, kind, detail`.
pub fn events_csv(events: &[Event]) -> Result<Vec<u8>, String> {
    let mut w = ::csv::Writer::from_writer(Vec::new());
    let e = |x: ::csv::Error| x.to_string();
    w.write_record(["t", "kind", "detail"]).map_err(e)?;
    let mut b = ryu::Buffer::new();
    for ev in events {
        w.write_record([b.format(ev.t), ev.kind.name(), &ev.kind.to_string()]).map_err(e)?;
    }
    w.into_inner().map_err(|x| x.to_string())
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename. The
/// temporary file is created exclusively under an unpredictable name (`tempfile`), so a planted
/// symlink is never followed; on failure nothing is left behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(".tmp");
    // What `File::create` would give: 0666 less the umask (tempfile's default is 0600).
    #[cfg(unix)]
    b.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = b.tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}
