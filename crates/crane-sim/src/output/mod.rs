//! Files a run leaves behind. A format of the log is a [`LogFormat`]; [`LOG_FORMATS`] lists
//! those every run writes. A new output format is one file here implementing [`LogFormat`] and
//! one line in that list.
//!
//! - `log.csv` ([`csv::Csv`]): one header row of column names, one row per sample, SI units. A
//!   plain header is what `pandas.read_csv` and `polars.read_csv` read without options; the
//!   units and meanings go beside it, in
//! - `log.json` ([`schema::Schema`]): a Frictionless-style table schema, one field per column
//!   with its `name`, `type`, `unit` and `description`.
//! - `events.csv` ([`events_csv`]): `t, kind, detail`.
//!
//! Every file is written to a temporary name in its directory and renamed, so a failed run leaves
//! no partial file.

pub mod csv;
pub mod schema;

use std::io::Write as _;
use std::path::Path;

use crate::events::Event;
use crate::observe::Log;

/// A way to write the log.
pub trait LogFormat: Sync {
    /// The file name in a run directory.
    fn file_name(&self) -> &'static str;
    /// The file's bytes.
    fn render(&self, log: &Log) -> Result<Vec<u8>, String>;
}

/// The formats every run writes.
pub const LOG_FORMATS: &[&dyn LogFormat] = &[&csv::Csv, &schema::Schema];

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
