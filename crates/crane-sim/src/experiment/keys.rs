//! Where in a TOML source a key is written, and errors that name the file, the line and the key.

use crane_control::planner::PlanError;
use crane_model::params::Num;
use crane_model::ParamError;
use crane_runtime::FileError;

const MAX_MESSAGE: usize = 240;

/// `message`, cut to [`MAX_MESSAGE`] characters.
pub(crate) fn shorten(message: &str) -> String {
    let m = message.trim();
    if m.chars().count() <= MAX_MESSAGE {
        m.to_string()
    } else {
        let cut: String = m.chars().take(MAX_MESSAGE).collect();
        format!("{cut}… ({} characters in all)", m.chars().count())
    }
}

/// A TOML or type error: the file, its line, the key written on that line, the message cut short.
pub(crate) fn toml_error(src: &str, file: &str, e: &toml::de::Error) -> FileError {
    let line = e.span().map(|s| line_of(src, s.start));
    FileError {
        line,
        key: line.and_then(|l| key_at_line(src, l)),
        ..FileError::new(file, shorten(e.message()))
    }
}

/// The dotted key written on line `line` (1-based) of a TOML source: `section.key`, with
/// `[[array]]` tables indexed, or the section of a header line.
pub fn key_at_line(src: &str, line: usize) -> Option<String> {
    entries(src).into_iter().find(|e| e.line == line).map(|e| e.path.join("."))
}

/// A header or a `key = value` line of a TOML source, with its full dotted path.
struct Entry {
    /// 1-based line.
    line: usize,
    /// `[crane.x]` → `crane, x`; `inertia = …` under it → `crane, x, inertia`; the second
    /// `[[trajectory.moves]]` → `trajectory, moves[1]`.
    path: Vec<String>,
    header: bool,
}

/// The headers and keys of a TOML source, line by line (comments and other lines skipped).
fn entries(src: &str) -> Vec<Entry> {
    let split = |s: &str| s.split('.').map(|s| s.trim().trim_matches('"').to_string()).collect::<Vec<_>>();
    let mut out = Vec::new();
    let mut section: Vec<String> = Vec::new();
    let mut tables: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for (i, raw) in src.lines().enumerate() {
        let text = raw.split('#').next().unwrap_or("").trim();
        if text.starts_with('[') {
            let name = text.trim_matches(|c| c == '[' || c == ']').trim();
            section = split(name);
            if text.starts_with("[[") {
                let n = tables.entry(name.to_string()).or_insert(0);
                if let Some(last) = section.last_mut() {
                    *last = format!("{last}[{n}]");
                }
                *n += 1;
            }
            out.push(Entry { line: i + 1, path: section.clone(), header: true });
        } else if let Some((k, _)) = text.split_once('=') {
            let mut path = section.clone();
            path.extend(split(k));
            out.push(Entry { line: i + 1, path, header: false });
        }
    }
    out
}

/// 1-based line of byte `offset` in `src`.
fn line_of(src: &str, offset: usize) -> usize {
    src[..offset.min(src.len())].bytes().filter(|b| *b == b'\n').count() + 1
}

/// Finds the line of a dotted key (`crane.x.inertia`, `trajectory.moves[1].to`,
/// `faults.sensor[0].start`) in a TOML source: the line `inertia = …` under the header
/// `[crane.x]`, or `x.inertia = …` under `[crane]`, the second `[[trajectory.moves]]` table, and so
/// on. A key that names an element inside a value (`to.x`) finds the value's line. Best effort.
pub fn locate_key(src: &str, dotted: &str) -> Option<usize> {
    let parts: Vec<String> = dotted.split('.').map(str::to_string).collect();
    let entries = entries(src);
    if let Some(h) = entries.iter().find(|e| e.header && e.path == parts) {
        return Some(h.line);
    }
    // The longest `key = value` line whose key is the dotted key or holds it in its value.
    entries
        .iter()
        .filter(|e| {
            !e.header && e.path.len() <= parts.len() && e.path.iter().zip(&parts).all(|(a, b)| a == b)
        })
        .fold(None::<&Entry>, |best, e| match best {
            Some(b) if b.path.len() >= e.path.len() => Some(b),
            _ => Some(e),
        })
        .map(|e| e.line)
}

/// A source being parsed: its name in messages and its text, for the lines of its keys.
pub(crate) struct Ctx<'a> {
    pub(crate) file: &'a str,
    pub(crate) src: &'a str,
}

impl Ctx<'_> {
    /// An error at `key`, on the line that writes it.
    pub(crate) fn error(&self, key: &str, message: String) -> FileError {
        FileError {
            line: locate_key(self.src, key),
            key: Some(key.to_string()),
            ..FileError::new(self.file, shorten(&message))
        }
    }
    /// An error of the file as a whole.
    pub(crate) fn whole(&self, message: &str) -> FileError {
        FileError::new(self.file, message)
    }
    /// A parameter out of range, named with `prefix` (`plant.`) in place of `crane.`.
    pub(crate) fn param(&self, prefix: &str, e: ParamError) -> FileError {
        let key = if prefix.is_empty() || e.key.starts_with(prefix) {
            e.key.to_string()
        } else {
            // The plant's keys are the crane's under [plant].
            e.key.replacen("crane.", prefix, 1)
        };
        self.error(&key, format!("{} is invalid: must be {}", Num(e.value), e.allowed))
    }
    /// A plan that is not valid, at the key of its move.
    pub(crate) fn plan(&self, e: PlanError, from_preset: bool) -> FileError {
        let key = match (e.move_index, from_preset) {
            (Some(i), false) => format!("trajectory.moves[{}].{}", i, e.key),
            _ if e.key.starts_with("limits.") => e.key.to_string(),
            _ => format!("trajectory.{}", e.key),
        };
        let mut err = self.error(&key, e.to_string());
        if err.line.is_none() {
            err.line = locate_key(self.src, "trajectory");
        }
        err
    }
}

/// `v` if it is finite, else an error at `key`.
pub(crate) fn finite(ctx: &Ctx, key: &str, v: f64) -> Result<f64, FileError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ctx.error(key, format!("{v} is invalid: must be finite")))
    }
}
