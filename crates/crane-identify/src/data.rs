//! The measured log `identify` reads: a CSV file with a header row, SI units.
//!
//! Required columns: `t` \[s\], `u_x`, `u_y`, `u_l` \[V\], and the positions `x`, `y`, `l` \[m\].
//! A log of this project has both the true positions (`x`) and the encoder readings
//! (`x_meas`); a rig gives only readings, so `*_meas` is used when present. The swing angles
//! `theta_x`, `theta_y` \[rad\] (again `*_meas` first) are optional: with both, the load's coupling
//! into the axes is part of the fit. Other columns are ignored; the sampling may be non-uniform.
//!
//! `u` at row `k` is taken as the voltage held from `t_k` to `t_{k+1}` (a zero-order hold, what
//! this project's logs record and what a sampled drive does).

use std::path::Path;

use crane_runtime::files::{read_bytes, FileError};

/// Fewest data rows accepted: a fit needs several windows of motion per axis.
pub const MIN_ROWS: usize = 50;
/// Largest log read \[bytes\] (1 GiB).
pub const MAX_BYTES: u64 = 1 << 30;

/// The signals of a log, validated: at least [`MIN_ROWS`] samples, finite numbers, `t` strictly
/// increasing, every signal as long as `t`.
#[derive(Clone, Debug, PartialEq)]
pub struct LogData {
    /// The file as given (for messages and the report).
    pub(crate) file: String,
    /// Sample times \[s\], strictly increasing.
    pub(crate) t: Vec<f64>,
    /// Voltages `[u_x, u_y, u_l]` \[V\], each held until the next sample.
    pub(crate) u: [Vec<f64>; 3],
    /// Positions `[x, y, l]` \[m\].
    pub(crate) q: [Vec<f64>; 3],
    /// Swing angles `[θx, θy]` \[rad\], when the log has both.
    pub(crate) theta: Option<[Vec<f64>; 2]>,
    /// The column each position and angle was read from (`x_meas` or `x`, …).
    pub(crate) sources: Vec<String>,
}

impl LogData {
    /// A log from signals already in memory (`t` \[s\], `u` \[V\], `q` \[m\], `theta` \[rad\]),
    /// checked as a file is; `file` names it in errors.
    pub fn new(
        file: &str,
        t: Vec<f64>,
        u: [Vec<f64>; 3],
        q: [Vec<f64>; 3],
        theta: Option<[Vec<f64>; 2]>,
    ) -> Result<Self, FileError> {
        let err = |column: Option<&str>, message: String| FileError {
            column: column.map(str::to_string),
            ..FileError::new(file, message)
        };
        let n = t.len();
        if n < MIN_ROWS {
            return Err(err(None, format!("{n} samples: identification needs at least {MIN_ROWS}")));
        }
        let mut named: Vec<(&str, &Vec<f64>)> =
            vec![("t", &t), ("u_x", &u[0]), ("u_y", &u[1]), ("u_l", &u[2])];
        named.extend([("x", &q[0]), ("y", &q[1]), ("l", &q[2])]);
        if let Some([a, b]) = &theta {
            named.extend([("theta_x", a), ("theta_y", b)]);
        }
        for (name, v) in named {
            if v.len() != n {
                return Err(err(Some(name), format!("{} values for {n} times", v.len())));
            }
            if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                return Err(err(Some(name), format!("sample {k}: {} is not a finite number", v[k])));
            }
        }
        if let Some(k) = t.windows(2).position(|w| w[1] <= w[0]) {
            return Err(err(Some("t"), format!("sample {}: t = {} s does not increase", k + 1, t[k + 1])));
        }
        let mut sources: Vec<String> = ["x", "y", "l"].map(String::from).to_vec();
        if theta.is_some() {
            sources.extend(["theta_x", "theta_y"].map(String::from));
        }
        Ok(LogData { file: file.to_string(), t, u, q, theta, sources })
    }
    /// The same signals, named as read from the columns `sources` (`x_meas` or `x`, …, then the
    /// angles' when the log has them), for the report; names beyond the signals are ignored.
    pub fn read_from(mut self, sources: &[&str]) -> Self {
        for (s, n) in self.sources.iter_mut().zip(sources) {
            *s = n.to_string();
        }
        self
    }
    /// The file as given.
    pub fn file(&self) -> &str {
        &self.file
    }
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// True when there are no samples (never, once validated).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// True when the log has both swing angles.
    pub fn has_angles(&self) -> bool {
        self.theta.is_some()
    }
    /// The column each position and angle was read from (`x_meas` or `x`, …).
    pub fn sources(&self) -> &[String] {
        &self.sources
    }
}

/// Reads and validates a log file.
pub fn read_log(path: &Path) -> Result<LogData, FileError> {
    let bytes = read_bytes(path, MAX_BYTES, "a log")?;
    parse_log(&bytes, &path.display().to_string())
}

/// Parses and validates log text; `file` names it in errors, with lines numbered as an editor
/// shows them (the header is line 1; `\n`, `\r\n` and a lone `\r` each end one line, blank lines
/// count).
pub fn parse_log(bytes: &[u8], file: &str) -> Result<LogData, FileError> {
    // Without the byte order mark, a record's byte offset is its offset in the text lines count.
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let line_at = |p: Option<&csv::Position>| p.map(|p| editor_line(bytes, p.byte()));
    let err = |line: Option<u64>, column: Option<&str>, message: String| FileError {
        line: line.map(|l| l as usize),
        column: column.map(str::to_string),
        ..FileError::new(file, message)
    };
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_reader(bytes);
    let header =
        reader.headers().map_err(|e| err(Some(1), None, format!("cannot read the header: {e}")))?.clone();
    if header.is_empty() || header.iter().all(str::is_empty) {
        return Err(err(Some(1), None, "empty: needs a header row with t, u_x, u_y, u_l, x, y, l".into()));
    }
    // A spreadsheet's export in a locale whose decimal point is a comma separates by `;` or a tab:
    // the header reads as one field, and every column would be reported missing.
    if let (1, Some(sep)) =
        (header.len(), header.get(0).and_then(|h| h.chars().find(|c| matches!(c, ';' | '\t'))))
    {
        return Err(err(
            Some(1),
            None,
            format!(
                "fields separated by {}: a log is comma-separated, with `.` as the decimal point",
                if sep == ';' { "`;`" } else { "tabs" }
            ),
        ));
    }
    let (t_col, u_cols, q_cols, th_cols) = columns(&header, &err)?;
    let mut columns: Vec<(usize, String)> = vec![(t_col, "t".into())];
    for (j, n) in u_cols.iter().zip(["u_x", "u_y", "u_l"]) {
        columns.push((*j, n.to_string()));
    }
    columns.extend(q_cols.iter().cloned());
    if let Some(th) = &th_cols {
        columns.extend(th.iter().cloned());
    }
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); columns.len()];
    let mut record = csv::StringRecord::new();
    let mut last_t = f64::NEG_INFINITY;
    loop {
        let more = reader
            .read_record(&mut record)
            .map_err(|e| err(line_at(e.position()), None, format!("not a CSV row: {}", csv_message(&e))))?;
        if !more {
            break;
        }
        let line = || line_at(record.position());
        if record.iter().all(str::is_empty) {
            continue;
        }
        for ((j, name), out) in columns.iter().zip(values.iter_mut()) {
            let field = record.get(*j).unwrap_or("");
            let v: f64 = field.parse().map_err(|_| {
                let shown: String = field.chars().take(40).collect();
                err(line(), Some(name), format!("`{shown}` is not a number"))
            })?;
            if !v.is_finite() {
                return Err(err(line(), Some(name), format!("{field} is not a finite number")));
            }
            out.push(v);
        }
        let t = values[0][values[0].len() - 1];
        if t <= last_t {
            return Err(err(
                line(),
                Some("t"),
                format!("t = {t} s does not increase (the row before has t = {last_t} s)"),
            ));
        }
        last_t = t;
    }
    let n = values[0].len();
    if n < MIN_ROWS {
        return Err(err(None, None, format!("{n} data rows: identification needs at least {MIN_ROWS}")));
    }
    let mut it = values.into_iter();
    let mut next = || it.next().unwrap_or_default();
    let t = next();
    let u = [next(), next(), next()];
    let q = [next(), next(), next()];
    let theta = th_cols.as_ref().map(|_| [next(), next()]);
    let mut sources: Vec<String> = q_cols.iter().map(|(_, n)| n.clone()).collect();
    if let Some(th) = &th_cols {
        sources.extend(th.iter().map(|(_, n)| n.clone()));
    }
    Ok(LogData { file: file.to_string(), t, u, q, theta, sources })
}

/// The columns of a log's header: `t`, the commands, the positions (`*_meas` where there) and,
/// where the log has both, the angles; an error (from `err`) names what is missing or doubled.
#[allow(clippy::type_complexity)]
fn columns(
    header: &csv::StringRecord,
    err: &dyn Fn(Option<u64>, Option<&str>, String) -> FileError,
) -> Result<(usize, [usize; 3], [(usize, String); 3], Option<[(usize, String); 2]>), FileError> {
    let find = |name: &str| header.iter().position(|h| h == name);
    for (i, h) in header.iter().enumerate() {
        if !h.is_empty() && header.iter().skip(i + 1).any(|o| o == h) {
            return Err(err(Some(1), Some(h), "appears twice in the header".into()));
        }
    }
    let need =
        |name: &str| find(name).ok_or_else(|| err(Some(1), Some(name), "is missing from the header".into()));
    // A position: the encoder reading when the log has one, else the plain column.
    let position = |name: &str| -> Result<(usize, String), FileError> {
        let meas = format!("{name}_meas");
        match (find(&meas), find(name)) {
            (Some(j), _) => Ok((j, meas)),
            (None, Some(j)) => Ok((j, name.to_string())),
            (None, None) => {
                Err(err(Some(1), Some(name), format!("is missing from the header (nor is `{meas}` there)")))
            }
        }
    };
    let angle = |name: &str| -> Option<(usize, String)> {
        let meas = format!("{name}_meas");
        find(&meas).map(|j| (j, meas)).or_else(|| find(name).map(|j| (j, name.to_string())))
    };
    let t_col = need("t")?;
    let u_cols = [need("u_x")?, need("u_y")?, need("u_l")?];
    let q_cols = [position("x")?, position("y")?, position("l")?];
    let th_cols = match (angle("theta_x"), angle("theta_y")) {
        (Some(a), Some(b)) => Some([a, b]),
        (None, None) => None,
        (Some(_), None) => {
            return Err(err(
                Some(1),
                Some("theta_y"),
                "is missing: the swing needs both angles, or neither".into(),
            ))
        }
        (None, Some(_)) => {
            return Err(err(
                Some(1),
                Some("theta_x"),
                "is missing: the swing needs both angles, or neither".into(),
            ))
        }
    };
    Ok((t_col, u_cols, q_cols, th_cols))
}

/// The 1-based line, as an editor counts them (`\n`, `\r\n` and a lone `\r` each end one line),
/// of the record that starts at byte `at` of `text`: the line of its first byte that is not a
/// line end (the reader may start a record at the blank lines before it). The `csv` reader's own
/// line count takes `\r\n` for two line ends in some places and none in others. Counted only
/// when an error names the line.
fn editor_line(text: &[u8], at: u64) -> u64 {
    let at = usize::try_from(at).unwrap_or(usize::MAX).min(text.len());
    let first = text[at..].iter().position(|b| !matches!(b, b'\r' | b'\n')).map_or(at, |k| at + k);
    let before = &text[..first];
    // Each `\n` ends a line, and each `\r` that no `\n` follows.
    let ends = before
        .iter()
        .enumerate()
        .filter(|&(i, &b)| b == b'\n' || (b == b'\r' && before.get(i + 1) != Some(&b'\n')))
        .count();
    ends as u64 + 1
}

fn csv_message(e: &csv::Error) -> String {
    match e.kind() {
        csv::ErrorKind::UnequalLengths { expected_len, len, .. } => {
            format!("{len} fields where the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "not UTF-8 text".into(),
        _ => e.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(n: usize) -> String {
        let mut s = String::from("t,u_x,u_y,u_l,x,y,l\n");
        for k in 0..n {
            s.push_str(&format!("{},1,2,3,0.1,0.2,0.3\n", k as f64 * 0.01));
        }
        s
    }

    #[test]
    fn signals_in_memory_are_checked_as_a_file_is() {
        let t: Vec<f64> = (0..60).map(|k| k as f64 * 0.01).collect();
        let z = vec![0.0; 60];
        let ok = LogData::new(
            "mem",
            t.clone(),
            [z.clone(), z.clone(), z.clone()],
            [z.clone(), z.clone(), z.clone()],
            None,
        );
        assert_eq!(ok.unwrap().len(), 60);
        let short = LogData::new(
            "mem",
            t.clone(),
            [z.clone(), z[..59].to_vec(), z.clone()],
            [z.clone(), z.clone(), z.clone()],
            None,
        );
        assert_eq!(short.unwrap_err().column.as_deref(), Some("u_y"));
        let mut nan = z.clone();
        nan[7] = f64::NAN;
        let e = LogData::new(
            "mem",
            t.clone(),
            [z.clone(), z.clone(), z.clone()],
            [z.clone(), z.clone(), nan],
            None,
        )
        .unwrap_err();
        assert_eq!(e.column.as_deref(), Some("l"), "{e}");
        let mut back = t.clone();
        back[9] = back[8];
        let e = LogData::new("mem", back, [z.clone(), z.clone(), z.clone()], [z.clone(), z.clone(), z], None)
            .unwrap_err();
        assert_eq!(e.column.as_deref(), Some("t"), "{e}");
    }

    #[test]
    fn reads_the_plain_columns() {
        let d = parse_log(rows(60).as_bytes(), "a.csv").unwrap();
        assert_eq!(d.len(), 60);
        assert_eq!(d.u[2][5], 3.0);
        assert!(d.theta.is_none());
        assert_eq!(d.sources, ["x", "y", "l"]);
    }

    #[test]
    fn prefers_the_encoder_readings() {
        let mut s = String::from("t,u_x,u_y,u_l,x,y,l,x_meas,y_meas,l_meas,theta_x,theta_y,zone\n");
        for k in 0..60 {
            s.push_str(&format!("{k},0,0,0,1,1,1,2,2,2,0.1,0.2,idle\n"));
        }
        let d = parse_log(s.as_bytes(), "a.csv").unwrap();
        assert_eq!(d.q[0][0], 2.0);
        assert_eq!(d.theta.as_ref().unwrap()[1][0], 0.2);
        assert_eq!(d.sources, ["x_meas", "y_meas", "l_meas", "theta_x", "theta_y"]);
    }

    #[test]
    fn a_missing_column_is_named() {
        let s = rows(60).replace("u_y", "v_y");
        let e = parse_log(s.as_bytes(), "a.csv").unwrap_err();
        assert_eq!(e.column.as_deref(), Some("u_y"));
        assert!(e.to_string().starts_with("a.csv:1: column `u_y`"), "{e}");
    }

    #[test]
    fn a_bad_value_names_line_and_column() {
        let s = rows(60).replacen("0.02,1,2,3,0.1", "0.02,1,2,3,abc", 1);
        let e = parse_log(s.as_bytes(), "a.csv").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (Some(4), Some("x")), "{e}");
        let s = rows(60).replacen("0.02,1,2,3,0.1", "0.02,1,2,NaN,0.1", 1);
        let e = parse_log(s.as_bytes(), "a.csv").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (Some(4), Some("u_l")), "{e}");
    }

    #[test]
    fn lines_are_counted_as_an_editor_shows_them_whatever_the_line_ends() {
        // The bad value is on editor line 5 (the header is line 1).
        let lf = rows(60).replacen("0.03,1,2,3,0.1", "0.03,1,2,3,abc", 1);
        for (what, text, line) in [
            ("LF", lf.clone(), 5),
            ("CRLF", lf.replace('\n', "\r\n"), 5),
            ("CR", lf.replace('\n', "\r"), 5),
            ("BOM and CRLF", format!("\u{feff}{}", lf.replace('\n', "\r\n")), 5),
            ("a blank line", lf.replacen("0.01,", "\n0.01,", 1), 6),
            ("a blank CRLF line", lf.replace('\n', "\r\n").replacen("0.01,", "\r\n0.01,", 1), 6),
        ] {
            let e = parse_log(text.as_bytes(), "a.csv").unwrap_err();
            assert_eq!((e.line, e.column.as_deref()), (Some(line), Some("x")), "{what}: {e}");
        }
        // A ragged row and a time that goes back, in a CRLF file.
        let crlf = rows(60).replace('\n', "\r\n");
        let e = parse_log(crlf.replacen("0.02,1,2,3,0.1,0.2,0.3", "0.02,1,2", 1).as_bytes(), "a.csv")
            .unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        let e = parse_log(crlf.replacen("0.03,", "0.01,", 1).as_bytes(), "a.csv").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (Some(5), Some("t")), "{e}");
    }

    #[test]
    fn time_must_increase() {
        let s = rows(60).replacen("0.03,", "0.01,", 1);
        let e = parse_log(s.as_bytes(), "a.csv").unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (Some(5), Some("t")), "{e}");
    }

    #[test]
    fn too_few_rows_and_ragged_rows_are_refused() {
        let e = parse_log(rows(10).as_bytes(), "a.csv").unwrap_err();
        assert!(e.message.contains("at least"), "{e}");
        let s = rows(60).replacen("0.02,1,2,3,0.1,0.2,0.3", "0.02,1,2", 1);
        let e = parse_log(s.as_bytes(), "a.csv").unwrap_err();
        assert_eq!(e.line, Some(4), "{e}");
        let e = parse_log(b"", "a.csv").unwrap_err();
        assert!(e.message.contains("header"), "{e}");
    }

    #[test]
    fn a_semicolon_or_tab_separated_file_is_named_as_such() {
        for (sep, named) in [(";", "`;`"), ("\t", "tabs")] {
            let e = parse_log(rows(60).replace(',', sep).as_bytes(), "a.csv").unwrap_err();
            assert_eq!((e.line, e.column.as_deref()), (Some(1), None), "{e}");
            assert!(e.message.contains("comma-separated") && e.message.contains(named), "{e}");
        }
    }

    #[test]
    fn one_angle_alone_is_refused() {
        let s = rows(60)
            .replace("t,u_x,u_y,u_l,x,y,l\n", "t,u_x,u_y,u_l,x,y,l,theta_x\n")
            .replace(",0.3\n", ",0.3,0.01\n");
        let e = parse_log(s.as_bytes(), "a.csv").unwrap_err();
        assert_eq!(e.column.as_deref(), Some("theta_y"), "{e}");
    }
}
