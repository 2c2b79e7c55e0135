//! The README's doctest (issue 27): every command the README shows is run, and the figures it
//! states beside them are compared with what the command gives, so that the README cannot drift.
//!
//! What counts as a shown command: each line of a fenced `sh`, `bash`, `console` or `shell`
//! block, and each inline code span that starts with `crane SUBCOMMAND ARG`, `cargo SUBCOMMAND
//! ARG`, `cd DIR` or `python3 tools/` (a span with `...` is not a command). A command with placeholders (`FILE`, `NAME`, `DIR`, `N`, `...`) is a
//! synopsis: its subcommand and each `--flag` it shows must be in the command's `--help` (a
//! tool's source). Every other command is run, in the README's order, in one scratch directory
//! holding a copy of `experiments/` and `tools/` and `target/release/crane` (`crane` is on the
//! `PATH`; `cargo run --release --` is `crane`, `python3` a Python with NumPy, pandas and SciPy:
//! `CRANE_DOCTEST_PYTHON`, else `python3` if it has them, else those commands are reported skipped),
//! and must exit 0, unless an annotation says otherwise.
//!
//! Annotations are HTML comments, invisible on the rendered page, one line per directive:
//!
//! ```text
//! <!-- doctest
//! run: crane run experiments/fastest.toml --out out/fastest
//! file: out/fastest/metrics.json
//! "**3.45 s per move**": max(move_time_s.*.actual)
//! "final error 0.05 / 0.03 mm": final_error_mm.x, final_error_mm.y
//! -->
//! ```
//!
//! - `# ...` is a comment for the reader.
//! - `run: CMD` runs CMD (several allowed, in order); `exit: N` the exit code the `run:` above it
//!   must give (else 0).
//!   A shown command is covered by a `run:` that starts with it (the same command with more
//!   options, e.g. an `--out`); `covers "TEXT"` names one a `run:` stands for otherwise.
//! - `skip "TEXT": REASON` leaves the shown command TEXT unrun, saying why.
//! - `file: PATH` the JSON file (in the scratch directory) that the paths of the checks below read.
//! - `"FRAGMENT": SOURCE, SOURCE, ...` checks a figure: FRAGMENT must be in the README's text
//!   between this comment and the next doctest comment, and its numbers, in order, must equal the
//!   sources rounded to the digits the README gives (`0.14` is checked to two decimals). A source
//!   is a JSON path (`a.b`, `*` for every element, `max(...)`, `min(...)`), `count(FILE.csv: COL
//!   <= V & COL <= V)` (the rows meeting every bound), `line(LABEL, N)` (the N-th number after
//!   LABEL on the first line of the last command's standard output that starts with it), `_` (a
//!   number not checked); a trailing `?` makes a source optional (used when the text has a number
//!   for it). A null value matches a text with no number there (`never`, `-`).
//! - `table:` makes the checks below apply to the rows of the first Markdown table after the
//!   comment: `"ROW LABEL": SOURCES` checks every cell of that row, with `{col}` in the `file:`,
//!   the sources and the `run:` lines standing for the column's header (`run:` lines with `{col}`
//!   run once per column; `run[NAME]:` replaces it for column NAME). `"ROW LABEL": skip REASON`
//!   leaves a row unchecked.
//!
//! `readme_annotations_cover_every_command` (every `cargo test`) checks the annotations, that
//! every shown command is covered, and the synopses against `--help`; it runs nothing long.
//! `readme_commands_give_the_figures_it_states` runs everything (minutes; `.ci/run` runs it as
//! `CRANE_README_DOCTEST=1 cargo test --release -p crane-cli --test readme`), and otherwise says it
//! was skipped. It fails listing every command that failed and every figure that differs, with the
//! README's line. `CRANE_BLESS_README=1` with it rewrites every figure that differs, in the text
//! and in its annotation, to what the commands gave (review the diff).

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

const README: &str = "README.md";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// Byte offset to 1-based line number.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset].matches('\n').count() + 1
}

// ---------------------------------------------------------------------------------------------
// The README's shown commands

#[derive(Debug, Clone)]
struct Shown {
    /// Byte offset in the README.
    at: usize,
    cmd: String,
}

/// Every shown command, in the README's order.
fn shown_commands(text: &str) -> Vec<Shown> {
    let mut out = Vec::new();
    let mut in_block: Option<bool> = None; // Some(true): a shell block
    let mut offset = 0;
    let mut pending = String::new();
    let mut pending_at = 0;
    // The text outside fenced blocks, the blocks blanked, for the inline spans.
    let mut prose = String::with_capacity(text.len());
    for raw in text.split_inclusive('\n') {
        let line = raw.trim_end_matches(['\n', '\r']);
        let at = offset;
        offset += raw.len();
        let fence = line.trim_start().strip_prefix("```");
        if in_block.is_some() || fence.is_some() {
            // Blanked byte for byte, so that offsets stay the README's.
            prose.push_str(&raw.bytes().map(|b| if b == b'\n' { '\n' } else { ' ' }).collect::<String>());
        } else {
            prose.push_str(raw);
        }
        if let Some(info) = fence {
            in_block = match in_block {
                Some(_) => None,
                None => Some(matches!(info.trim(), "sh" | "bash" | "console" | "shell")),
            };
            continue;
        }
        if in_block == Some(true) {
            let mut l = line.trim();
            l = l.strip_prefix("$ ").unwrap_or(l);
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let l = strip_comment(l);
            if pending.is_empty() {
                pending_at = at;
            }
            if let Some(head) = l.strip_suffix('\\') {
                pending += head.trim_end();
                pending.push(' ');
                continue;
            }
            pending += l;
            out.push(Shown { at: pending_at, cmd: std::mem::take(&mut pending) });
        }
    }
    for (at, span) in code_spans(&prose) {
        let span = span.split_whitespace().collect::<Vec<_>>().join(" ");
        if is_command_span(&span) {
            out.push(Shown { at, cmd: span });
        }
    }
    out.sort_by_key(|s| s.at);
    out
}

/// A shell line without its trailing `# comment`.
fn strip_comment(l: &str) -> &str {
    let b = l.as_bytes();
    for i in 1..b.len() {
        if b[i] == b'#' && b[i - 1].is_ascii_whitespace() {
            return l[..i].trim_end();
        }
    }
    l.trim_end()
}

/// The inline code spans of `text` (byte offset, text); a span does not cross a blank line.
fn code_spans(text: &str) -> Vec<(usize, &str)> {
    let mut spans = Vec::new();
    let mut rest = 0;
    while let Some(a) = text[rest..].find('`') {
        let a = rest + a;
        let Some(b) = text[a + 1..].find('`') else { break };
        let b = a + 1 + b;
        if text[a + 1..b].contains("\n\n") {
            rest = a + 1;
            continue;
        }
        spans.push((a + 1, &text[a + 1..b]));
        rest = b + 1;
    }
    spans
}

const SUBCOMMANDS: [&str; 6] = ["run", "compare", "check", "design", "identify", "sweep"];

fn is_command_span(s: &str) -> bool {
    if s.contains("...") || s.contains('…') {
        return false;
    }
    let w: Vec<&str> = s.split_whitespace().collect();
    match w.as_slice() {
        ["crane", sub, _, ..] => SUBCOMMANDS.contains(sub),
        ["cargo", "run", "--release", ..] | ["cargo", _, _, ..] | ["cd", _, ..] => true,
        ["python3", tool, ..] => tool.starts_with("tools/"),
        _ => false,
    }
}

/// True when `cmd` shows placeholders rather than values (`FILE`, `NAME`, `P1,P2`, `...`).
fn is_synopsis(cmd: &str) -> bool {
    let methods: Vec<&str> = crane_methods::names().collect();
    cmd.split([' ', '[', ']', '|', '=']).filter(|t| !t.is_empty() && !t.starts_with('-')).any(|t| {
        t.split(',').any(|p| {
            let stem = p.split('.').next().unwrap_or("");
            p == "..."
                || (!stem.is_empty()
                    && stem.chars().next().is_some_and(|c| c.is_ascii_uppercase())
                    && stem.chars().all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
                    && !methods.contains(&p))
        })
    })
}

/// The command a shown command runs as: `cargo run --release [-- ARGS]` is `crane [ARGS]`.
fn as_run(cmd: &str) -> String {
    if let Some(rest) = cmd.strip_prefix("cargo run --release") {
        let rest = rest.trim_start();
        let rest = rest.strip_prefix("--").unwrap_or(rest).trim_start();
        return format!("crane {rest}").trim_end().to_string();
    }
    cmd.to_string()
}

// ---------------------------------------------------------------------------------------------
// Annotations

#[derive(Debug, Clone, PartialEq)]
enum Source {
    Skip,
    Path(String),
    Max(String),
    Min(String),
    Count {
        file: String,
        bounds: Vec<(String, String, f64)>,
    },
    /// Numbers `n` to `m` (1-based) after the label.
    Line {
        label: String,
        n: usize,
        m: usize,
    },
}

#[derive(Debug, Clone)]
struct Check {
    /// Line of the check in the README.
    line: usize,
    /// The fragment (a table row's label), and its byte offset in the README (in the comment).
    fragment: String,
    fragment_at: usize,
    file: Option<String>,
    sources: Vec<(Source, bool)>,
    skip: Option<String>,
}

#[derive(Debug, Default)]
struct Case {
    /// Byte offsets: the comment, its end, and the end of its scope (the next annotation).
    at: usize,
    end: usize,
    scope_end: usize,
    runs: Vec<String>,
    col_runs: BTreeMap<String, String>,
    /// The exit code each of `runs` must give.
    exits: Vec<i32>,
    covers: Vec<String>,
    skips: Vec<(String, String)>,
    table: bool,
    /// A row's checks read its cells together, in order (`table: rows`), not column by column.
    table_rows: bool,
    /// The table's columns checked (empty: all).
    columns: Vec<String>,
    checks: Vec<Check>,
}

/// Every `<!-- doctest ... -->` comment, or the errors in them.
fn annotations(text: &str) -> Result<Vec<Case>, Vec<String>> {
    let mut cases = Vec::new();
    let mut errors = Vec::new();
    let mut from = 0;
    while let Some(a) = text[from..].find("<!-- doctest") {
        let at = from + a;
        let Some(e) = text[at..].find("-->") else {
            errors.push(format!("README.md:{}: a doctest comment without its -->", line_of(text, at)));
            break;
        };
        let end = at + e + 3;
        let body_at = at + "<!-- doctest".len();
        let mut case = Case { at, end, ..Default::default() };
        let mut file = None;
        let mut offset = body_at;
        for raw in text[body_at..at + e].split_inclusive('\n') {
            let line_at = offset;
            offset += raw.len();
            let l = raw.trim();
            let l = l.strip_prefix(':').unwrap_or(l).trim();
            if l.is_empty() || l.starts_with('#') {
                continue;
            }
            let lineno = line_of(text, line_at);
            let bad = |m: &str| format!("README.md:{lineno}: {m}: {l}");
            if let Some(c) = l.strip_prefix("run:") {
                case.runs.push(c.trim().to_string());
                case.exits.push(0);
            } else if let Some(r) = l.strip_prefix("run[") {
                match r.split_once("]:") {
                    Some((col, c)) => {
                        case.col_runs.insert(col.to_string(), c.trim().to_string());
                    }
                    None => errors.push(bad("run[COLUMN]: CMD")),
                }
            } else if let Some(n) = l.strip_prefix("exit:") {
                match (n.trim().parse(), case.exits.last_mut()) {
                    (Ok(n), Some(e)) => *e = n,
                    (Ok(_), None) => errors.push(bad("exit: N after the run: it is for")),
                    (Err(_), _) => errors.push(bad("exit: N")),
                }
            } else if let Some(f) = l.strip_prefix("file:") {
                file = Some(f.trim().to_string());
            } else if l == "table:" {
                case.table = true;
            } else if l == "table: rows" {
                case.table = true;
                case.table_rows = true;
            } else if let Some(c) = l.strip_prefix("columns:") {
                case.columns = c.split(',').map(|c| c.trim().to_string()).collect();
            } else if let Some(c) = l.strip_prefix("covers") {
                match quoted(c.trim()) {
                    Some((t, _)) => case.covers.push(t.to_string()),
                    None => errors.push(bad("covers \"TEXT\"")),
                }
            } else if let Some(s) = l.strip_prefix("skip") {
                match quoted(s.trim()).and_then(|(t, r)| Some((t, r.trim().strip_prefix(':')?.trim()))) {
                    Some((t, r)) if !r.is_empty() => case.skips.push((t.to_string(), r.to_string())),
                    _ => errors.push(bad("skip \"TEXT\": REASON")),
                }
            } else if l.starts_with('"') {
                let Some((frag, rest)) = quoted(l) else {
                    errors.push(bad("\"FRAGMENT\": SOURCES"));
                    continue;
                };
                let Some(rest) = rest.trim().strip_prefix(':') else {
                    errors.push(bad("\"FRAGMENT\": SOURCES"));
                    continue;
                };
                let fragment_at = line_at + raw.find('"').unwrap() + 1;
                let mut check = Check {
                    line: lineno,
                    fragment: frag.to_string(),
                    fragment_at,
                    file: file.clone(),
                    sources: Vec::new(),
                    skip: None,
                };
                let rest = rest.trim();
                if let Some(reason) = rest.strip_prefix("skip") {
                    check.skip = Some(reason.trim().to_string());
                } else {
                    for s in split_top(rest) {
                        match parse_source(s) {
                            Some(src) => check.sources.push(src),
                            None => errors.push(bad(&format!("cannot read the source `{s}`"))),
                        }
                    }
                }
                case.checks.push(check);
            } else {
                errors.push(bad("not a doctest directive"));
            }
        }
        cases.push(case);
        from = end;
    }
    let n = cases.len();
    for i in 0..n {
        cases[i].scope_end = if i + 1 < n { cases[i + 1].at } else { text.len() };
    }
    if errors.is_empty() {
        Ok(cases)
    } else {
        Err(errors)
    }
}

/// Where `frag` is in `text`, any run of whitespace in either matching any other: (start, end).
fn find_ws(text: &str, frag: &str) -> Option<(usize, usize)> {
    let words: Vec<&str> = frag.split_whitespace().collect();
    let first = *words.first()?;
    let mut from = 0;
    while let Some(p) = text[from..].find(first) {
        let start = from + p;
        let mut end = start + first.len();
        let mut ok = true;
        for w in &words[1..] {
            let rest = &text[end..];
            let trimmed = rest.trim_start();
            if trimmed.len() == rest.len() || !trimmed.starts_with(w) {
                ok = false;
                break;
            }
            end += rest.len() - trimmed.len() + w.len();
        }
        if ok {
            return Some((start, end));
        }
        from = start + 1;
    }
    None
}

/// `"TEXT" rest` -> (TEXT, rest).
fn quoted(s: &str) -> Option<(&str, &str)> {
    let s = s.strip_prefix('"')?;
    let e = s.find('"')?;
    Some((&s[..e], &s[e + 1..]))
}

/// Splits at the commas outside parentheses.
fn split_top(s: &str) -> Vec<&str> {
    let (mut depth, mut start, mut parts) = (0i32, 0, Vec::new());
    for (i, c) in s.char_indices() {
        match c {
            '(' => depth += 1,
            ')' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(s[start..i].trim());
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(s[start..].trim());
    parts.into_iter().filter(|p| !p.is_empty()).collect()
}

fn parse_source(s: &str) -> Option<(Source, bool)> {
    let (s, optional) = match s.strip_suffix('?') {
        Some(s) => (s.trim(), true),
        None => (s, false),
    };
    let inner = |name: &str| s.strip_prefix(name)?.strip_prefix('(')?.strip_suffix(')').map(str::trim);
    let src = if s == "_" {
        Source::Skip
    } else if let Some(p) = inner("max") {
        Source::Max(p.to_string())
    } else if let Some(p) = inner("min") {
        Source::Min(p.to_string())
    } else if let Some(c) = inner("count") {
        let (file, conds) = c.split_once(':')?;
        let mut bounds = Vec::new();
        for cond in conds.split('&') {
            let cond = cond.trim();
            let op = ["<=", ">=", "<", ">"].into_iter().find(|op| cond.contains(op))?;
            let (col, v) = cond.split_once(op)?;
            bounds.push((col.trim().to_string(), op.to_string(), v.trim().parse().ok()?));
        }
        Source::Count { file: file.trim().to_string(), bounds }
    } else if let Some(c) = inner("line") {
        let (label, n) = c.rsplit_once(',')?;
        let label = label.trim();
        let label = label.strip_prefix('"').and_then(|l| l.strip_suffix('"')).unwrap_or(label);
        let (n, m) = match n.split_once('-') {
            Some((a, b)) => (a.trim().parse().ok()?, b.trim().parse().ok()?),
            None => (n.trim().parse().ok()?, n.trim().parse().ok()?),
        };
        if n == 0 || m < n {
            return None;
        }
        Source::Line { label: label.to_string(), n, m }
    } else if s.chars().all(|c| c.is_alphanumeric() || "_.*{}-".contains(c)) {
        Source::Path(s.to_string())
    } else {
        return None;
    };
    Some((src, optional))
}

// ---------------------------------------------------------------------------------------------
// Numbers in the README's text

/// A number the README states: its byte range (in the text searched) and its text.
#[derive(Debug, Clone)]
struct Num {
    start: usize,
    end: usize,
    text: String,
}

impl Num {
    fn decimals(&self) -> usize {
        self.text.split_once('.').map_or(0, |(_, d)| d.len())
    }
}

/// The numbers of `s`: digits with an optional fraction, not part of a word (`p99`, `x2`), and the
/// words `none`, `one`, `two`, `three` (in any case).
fn numbers(s: &str) -> Vec<Num> {
    let b = s.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let word = |c: u8| c.is_ascii_alphanumeric() || c == b'_';
    while i < b.len() {
        if b[i].is_ascii_alphabetic() && (i == 0 || !word(b[i - 1])) {
            let start = i;
            while i < b.len() && word(b[i]) {
                i += 1;
            }
            let w = s[start..i].to_ascii_lowercase();
            if let Some(n) = ["none", "one", "two", "three"].iter().position(|x| *x == w) {
                out.push(Num { start, end: i, text: n.to_string() });
            }
            continue;
        }
        if b[i].is_ascii_digit() && (i == 0 || !(word(b[i - 1]) || b[i - 1] == b'.')) {
            let start = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
                i += 1;
                while i < b.len() && b[i].is_ascii_digit() {
                    i += 1;
                }
            }
            let glued = i < b.len() && (b[i].is_ascii_alphabetic() || b[i] == b'_');
            let start = if start > 0 && b[start - 1] == b'-' && (start == 1 || b[start - 2] == b' ') {
                start - 1
            } else {
                start
            };
            if !glued {
                out.push(Num { start, end: i, text: s[start..i].to_string() });
            }
        } else {
            i += 1;
        }
    }
    out
}

/// `v` written with `decimals` decimals, as the README would.
fn fmt(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

// ---------------------------------------------------------------------------------------------
// Tables

/// The first Markdown table at or after `from`: its header cells and rows (label, cells with
/// their byte offsets).
type Row = (String, Vec<(usize, String)>);

fn table_after(text: &str, from: usize) -> Option<(Vec<String>, Vec<Row>)> {
    let mut offset = from;
    let mut header: Option<Vec<String>> = None;
    let mut rows = Vec::new();
    for raw in text[from..].split_inclusive('\n') {
        let at = offset;
        offset += raw.len();
        let line = raw.trim_end();
        if !line.starts_with('|') {
            if header.is_some() {
                break;
            }
            continue;
        }
        let cells = cells(line, at);
        if header.is_none() {
            header = Some(cells.iter().map(|(_, c)| clean(c)).collect());
        } else if cells.iter().all(|(_, c)| c.trim().chars().all(|ch| "-: ".contains(ch))) {
            continue;
        } else {
            let label = clean(&cells[0].1);
            rows.push((label, cells[1..].to_vec()));
        }
    }
    Some((header?, rows))
}

fn cells(line: &str, at: usize) -> Vec<(usize, String)> {
    let inner = &line[1..line.len() - usize::from(line.ends_with('|'))];
    let mut out = Vec::new();
    let mut start = 1;
    for part in inner.split('|') {
        out.push((at + start, part.to_string()));
        start += part.len() + 1;
    }
    out
}

fn clean(s: &str) -> String {
    s.replace("**", "").replace('`', "").trim().to_string()
}

// ---------------------------------------------------------------------------------------------
// Running

struct Doctest {
    text: String,
    dir: PathBuf,
    path_var: String,
    python: Option<String>,
    /// Commands already run: their exit code and standard output.
    done: HashMap<String, (Option<i32>, String)>,
    failures: Vec<String>,
    /// Figures that differ, which a bless rewrites.
    mismatches: Vec<String>,
    skipped: Vec<String>,
    edits: Vec<(usize, usize, String)>,
    log: Vec<String>,
}

impl Doctest {
    fn new(text: String) -> Self {
        let dir = std::env::temp_dir().join(format!("crane-readme-doctest-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("target/release")).unwrap();
        let root = root();
        for d in ["experiments", "tools"] {
            copy_dir(&root.join(d), &dir.join(d));
        }
        let bin = PathBuf::from(env!("CARGO_BIN_EXE_crane"));
        std::os::unix::fs::symlink(&bin, dir.join("target/release/crane")).unwrap();
        let path_var =
            format!("{}:{}", bin.parent().unwrap().display(), std::env::var("PATH").unwrap_or_default());
        Doctest {
            text,
            dir,
            path_var,
            python: python(),
            done: HashMap::new(),
            failures: Vec::new(),
            mismatches: Vec::new(),
            skipped: Vec::new(),
            edits: Vec::new(),
            log: Vec::new(),
        }
    }

    /// Runs `cmd` (once per distinct command), expecting `exit`; its standard output.
    fn run(&mut self, line: usize, cmd: &str, exit: i32) -> Option<String> {
        let mut cmd = as_run(cmd);
        if let Some(rest) = cmd.strip_prefix("python3 ") {
            match &self.python {
                Some(py) => cmd = format!("{py} {rest}"),
                None => {
                    self.skipped.push(format!(
                        "README.md:{line}: `{cmd}`: no Python with NumPy, pandas and SciPy (set CRANE_DOCTEST_PYTHON)"
                    ));
                    return None;
                }
            }
        }
        if !self.done.contains_key(&cmd) {
            let started = std::time::Instant::now();
            let out = Command::new("sh")
                .args(["-c", &cmd])
                .current_dir(&self.dir)
                .env("PATH", &self.path_var)
                .output()
                .unwrap();
            let msg = format!(
                "README.md:{line}: {:.1} s, exit {:?}: {cmd}",
                started.elapsed().as_secs_f64(),
                out.status.code()
            );
            println!("{msg}");
            self.log.push(msg);
            if out.status.code() != Some(exit) {
                let err = String::from_utf8_lossy(&out.stderr);
                let tail: Vec<&str> = err.lines().rev().take(6).collect();
                self.failures.push(format!(
                    "README.md:{line}: `{cmd}` exited {:?}, the README expects {exit}:\n    {}",
                    out.status.code(),
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n    ")
                ));
            }
            self.done
                .insert(cmd.clone(), (out.status.code(), String::from_utf8_lossy(&out.stdout).into_owned()));
        }
        let (code, stdout) = &self.done[&cmd];
        (*code == Some(exit)).then(|| stdout.clone())
    }

    /// The value of `src` (None: null or absent), `col` substituted.
    fn value(
        &self,
        src: &Source,
        file: Option<&str>,
        col: &str,
        stdout: &str,
    ) -> Result<Vec<Option<f64>>, String> {
        let sub = |s: &str| s.replace("{col}", col);
        let json = || -> Result<serde_json::Value, String> {
            let f = sub(file.ok_or("no `file:` for a JSON path")?);
            let text = std::fs::read_to_string(self.dir.join(&f)).map_err(|e| format!("{f}: {e}"))?;
            serde_json::from_str(&text).map_err(|e| format!("{f}: {e}"))
        };
        Ok(match src {
            Source::Skip => vec![None],
            Source::Path(p) => lookup(&json()?, &sub(p)),
            Source::Max(p) | Source::Min(p) => {
                let v: Vec<f64> = lookup(&json()?, &sub(p)).into_iter().flatten().collect();
                let m = if matches!(src, Source::Max(_)) {
                    v.iter().copied().reduce(f64::max)
                } else {
                    v.iter().copied().reduce(f64::min)
                };
                vec![m]
            }
            Source::Count { file, bounds } => {
                let f = sub(file);
                let text = std::fs::read_to_string(self.dir.join(&f)).map_err(|e| format!("{f}: {e}"))?;
                let mut lines = text.lines();
                let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
                let idx: Vec<(usize, &str, f64)> = bounds
                    .iter()
                    .map(|(c, op, v)| {
                        header
                            .iter()
                            .position(|h| h == c)
                            .map(|i| (i, op.as_str(), *v))
                            .ok_or(format!("{f}: no column {c}"))
                    })
                    .collect::<Result<_, _>>()?;
                let n = lines
                    .filter(|l| {
                        let cells: Vec<&str> = l.split(',').collect();
                        idx.iter().all(|&(i, op, b)| {
                            cells.get(i).and_then(|c| c.parse::<f64>().ok()).is_some_and(|x| match op {
                                "<=" => x <= b,
                                ">=" => x >= b,
                                "<" => x < b,
                                _ => x > b,
                            })
                        })
                    })
                    .count();
                vec![Some(n as f64)]
            }
            Source::Line { label, n, m } => {
                let line = stdout
                    .lines()
                    .map(str::trim)
                    .find(|l| l.starts_with(label.as_str()))
                    .ok_or(format!("no line of the output starts with `{label}`"))?;
                let nums = numbers(&line[label.len()..]);
                (*n..=*m)
                    .map(|i| {
                        nums.get(i - 1)
                            .map(|v| v.text.parse().ok())
                            .ok_or(format!("`{line}` has no number {i}"))
                    })
                    .collect::<Result<_, _>>()?
            }
        })
    }

    /// Compares the numbers of `text` (at byte `at` of the README; `also`: the same text in the
    /// annotation) with the check's sources for column `col`.
    fn compare(
        &mut self,
        check: &Check,
        col: &str,
        text: &str,
        at: usize,
        also: Option<usize>,
        stdout: &str,
    ) {
        let nums = numbers(text);
        let mut values = Vec::new();
        for (src, optional) in &check.sources {
            if *optional && values.len() >= nums.len() {
                continue;
            }
            match self.value(src, check.file.as_deref(), col, stdout) {
                Ok(v) => {
                    let printed = printed_decimals(src, stdout);
                    values.extend(
                        v.into_iter()
                            .enumerate()
                            .map(|(i, v)| (src.clone(), v, printed.get(i).copied().flatten())),
                    )
                }
                Err(e) => {
                    self.failures
                        .push(format!("README.md:{}: \"{}\" {col}: {e}", check.line, check.fragment));
                    return;
                }
            }
        }
        let place = if col.is_empty() { String::new() } else { format!(" [{col}]") };
        if nums.is_empty() && values.iter().all(|(_, v, _)| v.is_none()) {
            return;
        }
        if nums.len() != values.len() {
            self.failures.push(format!(
                "README.md:{}: \"{}\"{place}: `{}` has {} numbers, the check {} values ({:?})",
                line_of(&self.text, at),
                check.fragment,
                text.trim(),
                nums.len(),
                values.len(),
                values.iter().map(|(_, v, _)| *v).collect::<Vec<_>>()
            ));
            return;
        }
        for (k, (num, (src, v, printed))) in nums.iter().zip(values).enumerate() {
            if src == Source::Skip {
                continue;
            }
            let got = v.map(|v| fmt(v, num.decimals()));
            let stated = num.text.parse::<f64>().unwrap_or(f64::NAN);
            let want = fmt(stated, num.decimals());
            // A value read from printed text was rounded once already: the README's rounding of
            // the exact value may differ from that of the printed one by the printed half-digit.
            let close = match (v, printed) {
                (Some(v), Some(p)) if p > num.decimals() => {
                    let half = |d: usize| 0.5 * 10f64.powi(-(d as i32));
                    (v - stated).abs() <= half(num.decimals()) + half(p) + 1e-12
                }
                _ => false,
            };
            if got.as_deref() != Some(want.as_str()) && !close {
                let list = if got.is_some() { &mut self.mismatches } else { &mut self.failures };
                list.push(format!(
                    "README.md:{}: \"{}\"{place}: the README says {}, the output gives {} ({src:?})",
                    line_of(&self.text, at),
                    check.fragment,
                    num.text,
                    got.as_deref().unwrap_or("null")
                ));
                if let Some(g) = got {
                    self.edits.push((at + num.start, at + num.end, g.clone()));
                    if let Some(a) = also {
                        if let Some(n) = numbers(&check.fragment).get(k) {
                            self.edits.push((a + n.start, a + n.end, g));
                        }
                    }
                }
            }
        }
    }

    fn case(&mut self, case: &Case) {
        let line = line_of(&self.text, case.at);
        let table = if case.table { table_after(&self.text, case.end) } else { None };
        if case.table && table.is_none() {
            self.failures.push(format!("README.md:{line}: `table:` but no table follows"));
            return;
        }
        let columns: Vec<String> = match &table {
            Some((h, _)) => h[1..].to_vec(),
            None => vec![String::new()],
        };
        let mut stdout = String::new();
        let mut ok = true;
        for (i, r) in case.runs.iter().enumerate() {
            let exit = case.exits[i];
            if r.contains("{col}") {
                for col in columns.iter().filter(|c| case.columns.is_empty() || case.columns.contains(c)) {
                    let cmd = case.col_runs.get(col).cloned().unwrap_or_else(|| r.replace("{col}", col));
                    ok &= self.run(line, &cmd, exit).is_some();
                }
            } else {
                match self.run(line, r, exit) {
                    Some(o) => stdout = o,
                    None => ok = false,
                }
            }
        }
        if !ok {
            return;
        }
        let scope = self.text[case.end..case.scope_end].to_string();
        for check in &case.checks {
            if let Some(reason) = &check.skip {
                self.skipped.push(format!("README.md:{}: \"{}\": {reason}", check.line, check.fragment));
                continue;
            }
            match &table {
                Some((_, rows)) => {
                    let Some((_, cells)) = rows.iter().find(|(l, _)| *l == check.fragment) else {
                        self.failures
                            .push(format!("README.md:{}: no table row \"{}\"", check.line, check.fragment));
                        continue;
                    };
                    if case.table_rows {
                        let (at, _) = cells[0];
                        let end = at + self.text[at..].find('\n').unwrap_or(self.text.len() - at);
                        let rest = self.text[at..end].to_string();
                        self.compare(check, "", &rest, at, None, &stdout);
                        continue;
                    }
                    for (col, (at, cell)) in columns.iter().zip(cells.clone()) {
                        if case.columns.is_empty() || case.columns.contains(col) {
                            self.compare(check, col, &cell, at, None, &stdout);
                        }
                    }
                }
                None => match find_ws(&scope, &check.fragment) {
                    Some((a, b)) => {
                        let found = scope[a..b].to_string();
                        self.compare(check, "", &found, case.end + a, Some(check.fragment_at), &stdout)
                    }
                    None => self.failures.push(format!(
                        "README.md:{}: \"{}\" is not in the text after the annotation",
                        check.line, check.fragment
                    )),
                },
            }
        }
    }
}

/// The decimals of the numbers a `line(...)` source read from printed text (none for the others).
fn printed_decimals(src: &Source, stdout: &str) -> Vec<Option<usize>> {
    let Source::Line { label, n, m } = src else { return Vec::new() };
    let Some(line) = stdout.lines().map(str::trim).find(|l| l.starts_with(label.as_str())) else {
        return Vec::new();
    };
    let nums = numbers(&line[label.len()..]);
    (*n..=*m).map(|i| nums.get(i - 1).map(Num::decimals)).collect()
}

fn lookup(v: &serde_json::Value, path: &str) -> Vec<Option<f64>> {
    let mut cur = vec![v];
    for seg in path.split('.') {
        cur = cur
            .into_iter()
            .flat_map(|v| match (seg, v) {
                ("*", serde_json::Value::Array(a)) => a.iter().collect::<Vec<_>>(),
                ("*", serde_json::Value::Object(o)) => o.values().collect(),
                (s, serde_json::Value::Array(a)) => {
                    s.parse::<usize>().ok().and_then(|i| a.get(i)).into_iter().collect()
                }
                (s, serde_json::Value::Object(o)) => o.get(s).into_iter().collect(),
                _ => Vec::new(),
            })
            .collect();
    }
    if cur.is_empty() {
        return vec![None];
    }
    cur.into_iter().map(serde_json::Value::as_f64).collect()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        if p.is_dir() {
            if e.file_name() != "__pycache__" {
                copy_dir(&p, &to.join(e.file_name()));
            }
        } else {
            std::fs::copy(&p, to.join(e.file_name())).unwrap();
        }
    }
}

/// A Python with NumPy, pandas and SciPy: `CRANE_DOCTEST_PYTHON`, else `python3` if it has them.
fn python() -> Option<String> {
    if let Ok(p) = std::env::var("CRANE_DOCTEST_PYTHON") {
        return Some(p);
    }
    let ok = Command::new("python3")
        .args(["-c", "import numpy, pandas, scipy"])
        .output()
        .is_ok_and(|o| o.status.success());
    ok.then(|| "python3".to_string())
}

// ---------------------------------------------------------------------------------------------
// Coverage: every shown command is run, a synopsis or skipped

/// What the doctest does with a shown command.
#[derive(Debug)]
enum Plan {
    Synopsis,
    Covered,
    Skipped(String),
    Run,
}

fn plan(shown: &[Shown], cases: &[Case]) -> Vec<Plan> {
    shown
        .iter()
        .map(|s| {
            let cmd = as_run(&s.cmd);
            if let Some((_, r)) = cases.iter().flat_map(|c| &c.skips).find(|(t, _)| *t == s.cmd) {
                return Plan::Skipped(r.clone());
            }
            if is_synopsis(&s.cmd) {
                return Plan::Synopsis;
            }
            let covered = cases.iter().any(|c| {
                c.covers.contains(&s.cmd)
                    || c.runs.iter().chain(c.col_runs.values()).any(|r| {
                        let r = as_run(r);
                        r == cmd || r.starts_with(&format!("{cmd} --"))
                    })
            });
            if covered {
                Plan::Covered
            } else {
                Plan::Run
            }
        })
        .collect()
}

/// The errors of a synopsis: a subcommand or a flag that `--help` does not list.
fn synopsis_errors(line: usize, cmd: &str) -> Vec<String> {
    let w: Vec<&str> = cmd.split_whitespace().collect();
    let help = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_crane")).args(args).output().unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let text = match w.as_slice() {
        ["crane", sub, ..] if !sub.starts_with('-') => {
            if !help(&["--help"]).lines().any(|l| l.trim_start().starts_with(&format!("{sub} "))) {
                return vec![format!("README.md:{line}: `{cmd}`: `crane --help` lists no command {sub}")];
            }
            help(&[sub, "--help"])
        }
        ["crane", ..] => help(&["--help"]),
        ["python3", tool, ..] => std::fs::read_to_string(root().join(tool)).unwrap_or_default(),
        _ => return vec![format!("README.md:{line}: `{cmd}`: a synopsis of what?")],
    };
    cmd.split([' ', '[', ']', '|', '='])
        .filter(|t| t.starts_with("--") && t.len() > 2)
        .filter(|f| {
            !text.contains(&format!("{f} "))
                && !text.contains(&format!("{f}\n"))
                && !text.contains(&format!("{f}="))
                && !text.contains(&format!("\"{f}\""))
        })
        .map(|f| format!("README.md:{line}: `{cmd}`: {f} is not in its --help"))
        .collect()
}

fn readme() -> String {
    std::fs::read_to_string(root().join(README)).unwrap()
}

#[test]
fn readme_annotations_cover_every_command() {
    let text = readme();
    let cases = annotations(&text).unwrap_or_else(|e| panic!("{}", e.join("\n")));
    let shown = shown_commands(&text);
    assert!(shown.len() > 10, "{shown:?}");
    let mut errors = Vec::new();
    for (s, p) in shown.iter().zip(plan(&shown, &cases)) {
        let line = line_of(&text, s.at);
        println!("README.md:{line}: {p:?}: {}", s.cmd);
        if let Plan::Synopsis = p {
            errors.extend(synopsis_errors(line, &s.cmd));
        }
    }
    // Every check's fragment is in the text it checks, every table row it names exists.
    for c in &cases {
        let scope = &text[c.end..c.scope_end];
        let table = if c.table { table_after(&text, c.end) } else { None };
        if c.table && table.is_none() {
            errors.push(format!("README.md:{}: `table:` but no table follows", line_of(&text, c.at)));
        }
        for k in &c.checks {
            let found = match &table {
                Some((_, rows)) => rows.iter().any(|(l, _)| *l == k.fragment),
                None => find_ws(scope, &k.fragment).is_some(),
            };
            if !found {
                errors.push(format!("README.md:{}: \"{}\" is not in the text it checks", k.line, k.fragment));
            }
        }
        if c.runs.is_empty() && (!c.checks.is_empty() || !c.col_runs.is_empty()) {
            errors.push(format!("README.md:{}: checks without a `run:`", line_of(&text, c.at)));
        }
        for (t, _) in &c.skips {
            if !shown.iter().any(|s| s.cmd == *t) {
                errors.push(format!(
                    "README.md:{}: skip \"{t}\": the README shows no such command",
                    line_of(&text, c.at)
                ));
            }
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}

#[test]
fn readme_commands_give_the_figures_it_states() {
    if std::env::var_os("CRANE_README_DOCTEST").is_none() {
        println!(
            "skipped: set CRANE_README_DOCTEST=1 to run the README's commands (minutes; .ci/run does: \
             CRANE_README_DOCTEST=1 cargo test --release -p crane-cli --test readme)"
        );
        return;
    }
    let text = readme();
    let cases = annotations(&text).unwrap_or_else(|e| panic!("{}", e.join("\n")));
    let shown = shown_commands(&text);
    let plans = plan(&shown, &cases);
    let mut d = Doctest::new(text.clone());
    // In the README's order: each annotation at its comment, each command not covered by one at
    // its line.
    enum Job<'a> {
        Case(&'a Case),
        Run(&'a Shown),
    }
    let mut jobs: Vec<(usize, Job)> = cases.iter().map(|c| (c.at, Job::Case(c))).collect();
    for (s, p) in shown.iter().zip(&plans) {
        match p {
            Plan::Run => jobs.push((s.at, Job::Run(s))),
            Plan::Skipped(r) => {
                d.skipped.push(format!("README.md:{}: `{}`: {r}", line_of(&text, s.at), s.cmd))
            }
            Plan::Synopsis | Plan::Covered => {}
        }
    }
    jobs.sort_by_key(|(at, _)| *at);
    for (at, job) in jobs {
        match job {
            Job::Case(c) => d.case(c),
            Job::Run(s) => {
                let _ = d.run(line_of(&text, at), &s.cmd, 0);
            }
        }
    }
    for s in &d.skipped {
        println!("skipped {s}");
    }
    if std::env::var_os("CRANE_BLESS_README").is_some() && !d.edits.is_empty() {
        let mut t = text.clone();
        let mut edits = d.edits.clone();
        edits.sort_by_key(|e| std::cmp::Reverse(e.0));
        edits.dedup_by_key(|e| e.0);
        for (a, b, new) in edits {
            t.replace_range(a..b, &new);
        }
        std::fs::write(root().join(README), t).unwrap();
        println!(
            "blessed: {} figures rewritten in README.md; review `git diff README.md`",
            d.mismatches.len()
        );
        for m in d.mismatches.drain(..) {
            println!("blessed {m}");
        }
    }
    let _ = std::fs::remove_dir_all(&d.dir);
    let all: Vec<String> = d.failures.iter().chain(&d.mismatches).cloned().collect();
    assert!(
        all.is_empty(),
        "{} of the README's commands or figures disagree:\n{}",
        all.len(),
        all.join("\n")
    );
}

#[test]
fn the_doctest_reads_figures_placeholders_and_wrapped_fragments_as_the_readme_writes_them() {
    let n = |s: &str| numbers(s).into_iter().map(|n| n.text).collect::<Vec<_>>();
    assert_eq!(n("**0.65/0.62**"), ["0.65", "0.62"]);
    assert_eq!(n("final error p99 0.20 mm (none above 0.3 mm"), ["0.20", "0", "0.3"]);
    assert_eq!(n("0 of 200; x2, 3.9°, -1.5 V"), ["0", "200", "3.9", "-1.5"]);
    assert_eq!(fmt(0.0649, 2), "0.06");
    assert_eq!(fmt(-0.001, 2), "0.00");
    assert!(is_synopsis("crane sweep FILE --runs N [--seed S]"));
    assert!(is_synopsis("crane identify LOG.csv --crane FILE.toml"));
    assert!(!is_synopsis("crane compare experiments/fast.toml --methods III,zvd"));
    assert!(!is_synopsis("crane run experiments/fastest.toml --method III"));
    assert_eq!(as_run("cargo run --release -- run experiments/slow.toml"), "crane run experiments/slow.toml");
    assert_eq!(as_run("cargo run --release"), "crane");
    let text = "final error\n0.49 / 0.58 mm";
    assert_eq!(find_ws(text, "final error 0.49 / 0.58 mm"), Some((0, text.len())));
    assert_eq!(find_ws("final error0.49", "final error 0.49"), None);
    assert_eq!(strip_comment("crane identify a.csv   # -> out/x"), "crane identify a.csv");
    assert_eq!(
        parse_source("line(\"lab frozen x encoder, accelerating\", 3)"),
        Some((Source::Line { label: "lab frozen x encoder, accelerating".into(), n: 3, m: 3 }, false))
    );
    assert_eq!(split_top("a.b, max(c.*.d), count(f.csv: x <= 0.3 & y <= 0.3), e?").len(), 4);
}
