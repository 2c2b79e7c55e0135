//! `crane sweep`: many runs in parallel on all cores, their progress on stderr
//! ([`crate::progress`]), Ctrl-C keeps what is done. `--shard K/N` runs only a slice of the runs
//! into a `shard.json` ([`crane_sim::shard::Partial`]); `crane sweep merge` merges the shards into
//! the outputs of the unsharded sweep, to the last bit (`summary.json`'s `elapsed_s` aside: the
//! sum of the shards' wall times).

use std::path::{Path, PathBuf};

use crane_runtime::output::{csv, schema, write_atomic, Cell, Rows, Table as _};
use crane_sim::experiment::{Experiment, SweepConfig};
use crane_sim::paired::Targets;
use crane_sim::sampling::{Design, DesignKind};
use crane_sim::shard::{Partial, Shard};
use crane_sim::sweep::{run_one_in, runs_table, summarize, Summary, SweepRow};
use rayon::prelude::*;

use crate::progress::{self, Progress};
use crate::{outln, plots, Failure};

/// Largest sweep: its results are kept in memory until written.
pub(crate) const MAX_RUNS: u64 = 1_000_000;

/// Which runs of a sweep to run: `0..total` with `seed`, or only the slice of `shard`.
pub struct Runs {
    /// Runs of the whole sweep.
    pub total: u64,
    /// Its seed.
    pub seed: u64,
    /// The slice to run (`None`: all of them).
    pub shard: Option<Shard>,
    /// How the runs spread over the ranges.
    pub design: DesignKind,
}

impl Runs {
    /// The design of these runs.
    fn design(&self) -> Design {
        Design { kind: self.design, seed: self.seed, runs: self.total }
    }
}

pub fn sweep(
    exp: &Experiment,
    cfg: &SweepConfig,
    runs: Runs,
    out: Option<PathBuf>,
    json: bool,
    progress: progress::Mode,
) -> Result<(), Failure> {
    let design = runs.design();
    let Runs { total, seed, shard, design: kind } = runs;
    if total == 0 || total > MAX_RUNS {
        return Err(Failure::BadInput(format!("--runs {total}: must be in [1, {MAX_RUNS}]")));
    }
    cfg.validate(&exp.drive).map_err(|(k, m)| Failure::BadInput(format!("{}: `{k}`: {m}", exp.name)))?;
    let scenario = exp.method.name;
    let target = out.unwrap_or_else(|| {
        let shard = shard.map_or(String::new(), |s| format!("-shard-{}-of-{}", s.k, s.n));
        PathBuf::from("out").join(format!("{}-sweep-{}{shard}", exp.name, scenario))
    });
    // Locked before the runs: a second sweep into the same directory is refused at once.
    let set = crate::outdir::OutputSet::begin(&target)?;
    let slice = shard.unwrap_or(Shard::WHOLE).indices(total);
    let started = std::time::Instant::now();
    let rows = run_all(exp, cfg, slice.clone(), &design, progress);
    let elapsed = started.elapsed().as_secs_f64();
    let interrupted = crate::interrupted() && (rows.len() as u64) < slice.end - slice.start;
    match shard {
        Some(shard) => {
            let mut partial = Partial::new(exp, cfg, seed, total, shard, rows).with_design(kind);
            partial.elapsed_s = elapsed;
            write_shard(set, &target, &partial, json)
        }
        None => {
            let whole = Whole {
                experiment: &exp.name,
                method: scenario,
                runs: total,
                seed,
                design: kind,
                unit: crane_sim::sweep::command_unit(exp),
                table: runs_table(exp, &rows),
                rows: &rows,
                elapsed,
                interrupted,
                shards: None,
            };
            write_whole(set, &target, &whole, json)
        }
    }
}

/// `crane sweep merge DIR... --out DIR`: the shards' `shard.json`, merged, written as the
/// unsharded sweep writes its outputs (`summary.json`'s `elapsed_s` the sum of the shards').
pub fn merge(dirs: &[PathBuf], out: &Path, json: bool) -> Result<(), Failure> {
    let mut parts = Vec::with_capacity(dirs.len());
    for d in dirs {
        let file = d.join("shard.json");
        let name = file.display().to_string();
        let text = match std::fs::read_to_string(&file) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(Failure::BadInput(format!(
                    "{name}: no such file; is {} the output of `crane sweep FILE --shard K/N`?",
                    d.display()
                )))
            }
            Err(e) => return Err(Failure::BadInput(format!("{name}: {e}"))),
        };
        parts.push(Partial::from_json(&text, &name).map_err(Failure::BadInput)?);
    }
    let n = parts.len();
    let merged = crane_sim::shard::merge(parts).map_err(Failure::BadInput)?;
    let set = crate::outdir::OutputSet::begin(out)?;
    let whole = Whole {
        experiment: &merged.experiment,
        method: &merged.method,
        runs: merged.runs,
        seed: merged.seed,
        design: merged.design,
        unit: crane_runtime::nullable::command_unit(&merged.command_unit).unwrap_or("-"),
        table: merged.runs_table(),
        rows: &merged.rows,
        elapsed: merged.elapsed_s,
        interrupted: false,
        shards: Some(n),
    };
    write_whole(set, out, &whole, json)
}

/// A whole sweep's rows, run here or merged from shards, and what its outputs name.
struct Whole<'a> {
    experiment: &'a str,
    method: &'a str,
    runs: u64,
    seed: u64,
    design: DesignKind,
    unit: &'static str,
    table: Rows,
    rows: &'a [SweepRow],
    /// Wall time \[s\] (merged: the sum of the shards').
    elapsed: f64,
    interrupted: bool,
    /// Merged from this many shards.
    shards: Option<usize>,
}

/// Writes a whole sweep's outputs into `set` (to become `dir`), reports it, and says how it
/// ended.
fn write_whole(set: crate::outdir::OutputSet, dir: &Path, w: &Whole, json: bool) -> Result<(), Failure> {
    let (summary, text) = summary_json(w)?;
    write_outputs(set.path(), w, &text)?;
    set.commit()?;
    if json {
        outln!("{text}");
    } else {
        let (seed, method) = (w.seed, w.method);
        match w.shards {
            None => outln!(
                "{}: {} of {} runs in {:.1} s ({} runs/s), seed {seed}, method {method}",
                w.experiment,
                summary.runs_done,
                w.runs,
                w.elapsed,
                progress::rate(summary.runs_done as f64 / w.elapsed.max(1e-9))
            ),
            Some(n) => outln!(
                "{}: {} of {} runs merged from {n} shards ({:.1} s of their wall time), seed {seed}, method {method}",
                w.experiment,
                summary.runs_done,
                w.runs,
                w.elapsed
            ),
        }
        print_summary(w.unit, &summary)?;
        outln!("outputs in {}: runs.csv, runs.json, summary.json, hist_max_swing.png, hist_residual_swing.png, hist_final_error.png", dir.display());
    }
    if summary.runs_done > 0 && summary.runs_failed == summary.runs_done {
        return Err(Failure::Other(format!(
            "every one of the {} runs failed to simulate; see {}",
            summary.runs_done,
            dir.join("runs.csv").display()
        )));
    }
    if w.interrupted {
        return Err(Failure::Other(format!(
            "interrupted: {} of {} runs done; their results are in {}",
            w.rows.len(),
            w.runs,
            dir.display()
        )));
    }
    incomplete(w.experiment, &summary, dir)
}

/// The summary of a whole sweep and its `summary.json` text (`design` only where it is not
/// uniform, so that uniform sweeps write what they wrote before designs).
fn summary_json(w: &Whole) -> Result<(Summary, String), Failure> {
    let summary = summarize(w.rows, w.runs, w.seed, w.method);
    let mut value = serde_json::to_value(&summary).map_err(|e| Failure::Other(e.to_string()))?;
    value["elapsed_s"] = serde_json::json!(w.elapsed);
    value["interrupted"] = serde_json::json!(w.interrupted);
    if !w.design.is_uniform() {
        value["design"] = serde_json::json!(w.design.name());
    }
    let text = serde_json::to_string_pretty(&value).map_err(|e| Failure::Other(e.to_string()))?;
    Ok((summary, text))
}

/// Exit 3 when some run did not complete the plan or failed to simulate.
fn incomplete(experiment: &str, summary: &Summary, dir: &Path) -> Result<(), Failure> {
    if summary.runs_incomplete > 0 || summary.runs_failed > 0 {
        return Err(Failure::Incomplete(format!(
            "{experiment}: {} of {} runs did not complete the plan and {} failed to simulate; runs.csv's `outcome`, `fault` and `error` columns say which, in {}",
            summary.runs_incomplete,
            summary.runs_done,
            summary.runs_failed,
            dir.display()
        )));
    }
    Ok(())
}

/// Writes a shard's outputs (`shard.json`, and its slice's `runs.csv` and `runs.json`; no
/// summary or histograms, which are the merged sweep's) into `set`, to become `dir`.
fn write_shard(set: crate::outdir::OutputSet, dir: &Path, p: &Partial, json: bool) -> Result<(), Failure> {
    let table = p.runs_table();
    let io = |p: &Path, e: std::io::Error| Failure::Other(format!("{}: {e}", p.display()));
    for (name, bytes) in [
        ("shard.json", Ok(p.to_json().into_bytes())),
        ("runs.csv", csv::render(&table)),
        ("runs.json", schema::render(&table, "runs.csv")),
    ] {
        let f = set.path().join(name);
        write_atomic(&f, &bytes.map_err(Failure::Other)?).map_err(|e| io(&f, e))?;
    }
    set.commit()?;
    let slice = p.shard.indices(p.runs);
    let summary = p.summary();
    if json {
        let v = serde_json::json!({
            "experiment": p.experiment,
            "method": p.method,
            "seed": p.seed,
            "runs": p.runs,
            "shard": p.shard.to_string(),
            "first": slice.start,
            "end": slice.end,
            "runs_done": summary.runs_done,
            "runs_failed": summary.runs_failed,
            "runs_incomplete": summary.runs_incomplete,
            "interrupted": p.interrupted,
            "elapsed_s": p.elapsed_s,
            "fingerprint": p.fingerprint,
        });
        outln!("{}", serde_json::to_string_pretty(&v).map_err(|e| Failure::Other(e.to_string()))?);
    } else {
        outln!(
            "{}: shard {} (runs {}..{} of {}): {} of {} runs in {:.1} s ({} runs/s), seed {}, method {}",
            p.experiment,
            p.shard,
            slice.start,
            slice.end,
            p.runs,
            summary.runs_done,
            slice.end - slice.start,
            p.elapsed_s,
            progress::rate(summary.runs_done as f64 / p.elapsed_s.max(1e-9)),
            p.seed,
            p.method
        );
        outln!(
            "outputs in {}: shard.json, runs.csv, runs.json (`crane sweep merge` the shards' directories for the summary)",
            dir.display()
        );
    }
    if summary.runs_done > 0 && summary.runs_failed == summary.runs_done {
        return Err(Failure::Other(format!(
            "every one of the {} runs failed to simulate; see {}",
            summary.runs_done,
            dir.join("runs.csv").display()
        )));
    }
    if p.interrupted {
        return Err(Failure::Other(format!(
            "interrupted: {} of the shard's {} runs done; their results are in {} (a merge refuses it: run \
             the shard again)",
            p.rows.len(),
            slice.end - slice.start,
            dir.display()
        )));
    }
    incomplete(&p.experiment, &summary, dir)
}

/// Runs `indices` on all cores with their progress on stderr, until done or interrupted.
fn run_all(
    exp: &Experiment,
    cfg: &SweepConfig,
    indices: std::ops::Range<u64>,
    design: &Design,
    mode: progress::Mode,
) -> Vec<SweepRow> {
    let want = indices.end - indices.start;
    let bar = Progress::start("sweep", "runs", mode, want);
    let rows: Vec<SweepRow> = indices
        .into_par_iter()
        .filter_map(|i| {
            if crate::interrupted() {
                return None;
            }
            let r = run_one_in(exp, cfg, design, i);
            let incomplete = r.result.as_ref().is_ok_and(|m| !m.completed());
            bar.finished(r.result.is_err(), incomplete);
            Some(r)
        })
        .collect();
    bar.finish((rows.len() as u64) < want);
    rows
}

/// `runs.csv`, its schema `runs.json`, `summary.json` (the text `summary`) and the histograms,
/// into `dir`.
fn write_outputs(dir: &Path, w: &Whole, summary: &str) -> Result<(), Failure> {
    let table = &w.table;
    let rows = w.rows;
    let io = |p: &Path, e: std::io::Error| Failure::Other(format!("{}: {e}", p.display()));
    for (name, bytes) in [
        ("runs.csv", csv::render(table)),
        ("runs.json", schema::render(table, "runs.csv")),
        ("summary.json", Ok(summary.as_bytes().to_vec())),
    ] {
        let p = dir.join(name);
        write_atomic(&p, &bytes.map_err(Failure::Other)?).map_err(|e| io(&p, e))?;
    }
    for (file, name, title) in [
        ("hist_max_swing.png", "max_swing_deg", "largest swing per run"),
        ("hist_residual_swing.png", "residual_swing_deg", "residual swing per run (dwells)"),
        ("hist_final_error.png", "final_error_mm", "final positioning error per run (x, y)"),
    ] {
        let (label, v) = histogram_values(table, rows, name);
        let t = format!("{}: {title}, {} runs, method {}", w.experiment, v.len(), w.method);
        plots::histogram(&dir.join(file), &t, &label, &v, 40).map_err(Failure::Other)?;
    }
    Ok(())
}

/// The axis label (the figure's words and unit) and the values of the runs that ran, of the
/// runs table's column `name`.
fn histogram_values(table: &Rows, rows: &[SweepRow], name: &str) -> (String, Vec<f64>) {
    let unit = table.columns().iter().find(|c| c.name == name).map_or("", |c| c.unit);
    let v: Vec<f64> = (0..rows.len())
        .filter(|&i| rows[i].result.is_ok())
        .filter_map(|i| match table.get(i, name) {
            Some(Cell::Real(v)) => Some(*v),
            _ => None,
        })
        .collect();
    let label = format!("{} [{unit}]", name.rsplit_once('_').map_or(name, |(n, _)| n).replace('_', " "));
    (label, v)
}

/// The summary's table on standard output.
fn print_summary(unit: &str, summary: &Summary) -> Result<(), Failure> {
    outln!("{:<28}{:>10}{:>10}{:>10}{:>10}", "", "median", "p95", "p99", "worst");
    for (label, name) in [
        ("max swing [deg]".to_string(), "max_swing_deg"),
        ("residual swing [deg]".to_string(), "residual_swing_deg"),
        ("final error x/y [mm]".to_string(), "final_error_mm"),
        (format!("max command [{unit}]"), "max_command"),
        ("arrival swing [deg]".to_string(), "arrival_swing_deg"),
        ("settled error x/y [mm]".to_string(), "settled_error_mm"),
        ("longest move [s]".to_string(), "longest_move_s"),
    ] {
        match summary.figure(name) {
            Some(s) => outln!("{label:<28}{:>10.3}{:>10.3}{:>10.3}{:>10.3}", s.median, s.p95, s.p99, s.worst),
            None => outln!("{label:<28}{:>10}{:>10}{:>10}{:>10}", "-", "-", "-", "-"),
        }
    }
    outln!(
        "limits violated: final error > 1 mm (or a move not arrived) in {}, command saturation in {}, a fault in {}, incomplete {}, failed runs {}",
        summary.violations_final_error, summary.violations_saturation, summary.violations_fault, summary.runs_incomplete, summary.runs_failed
    );
    Ok(())
}

/// `crane sweep FILE --methods A,B,...`: every method of `exps` (the experiment under each,
/// the baseline first) on the same cranes of one design; each method's outputs in `DIR/METHOD/`,
/// exactly what a one-method sweep writes, and the comparison in `DIR/paired.json`,
/// `DIR/paired.csv` and `DIR/paired_differences.png`.
pub fn paired(
    exps: &[Experiment],
    cfg: &SweepConfig,
    runs: Runs,
    targets: Targets,
    out: Option<PathBuf>,
    json: bool,
    progress: progress::Mode,
) -> Result<(), Failure> {
    let design = runs.design();
    let Runs { total, seed, shard, design: kind } = runs;
    if shard.is_some() {
        return Err(Failure::BadInput(
            "--shard with --methods: a paired sweep is not sharded; shard each method's sweep \
             (`--method NAME --shard K/N`, the same --seed, --runs and --design: the same cranes) \
             and merge each"
                .into(),
        ));
    }
    if total == 0 || total > MAX_RUNS {
        return Err(Failure::BadInput(format!("--runs {total}: must be in [1, {MAX_RUNS}]")));
    }
    let Some(first) = exps.first() else {
        return Err(Failure::BadInput("--methods: name at least one method".into()));
    };
    let names: Vec<&str> = exps.iter().map(|e| e.method.name).collect();
    if let Some(n) = names.iter().enumerate().find_map(|(i, n)| names[..i].contains(n).then_some(n)) {
        return Err(Failure::BadInput(format!("--methods: `{n}` given twice")));
    }
    cfg.validate(&first.drive).map_err(|(k, m)| Failure::BadInput(format!("{}: `{k}`: {m}", first.name)))?;
    let target = out
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-paired-{}", first.name, names.join("-"))));
    let set = crate::outdir::OutputSet::begin(&target)?;
    let mut done: Vec<(Vec<SweepRow>, f64)> = Vec::new();
    for e in exps {
        if crate::interrupted() {
            break;
        }
        let started = std::time::Instant::now();
        let rows = run_all(e, cfg, 0..total, &design, progress);
        done.push((rows, started.elapsed().as_secs_f64()));
    }
    let interrupted = crate::interrupted()
        && done.iter().map(|(r, _)| r.len() as u64).sum::<u64>() < total * exps.len() as u64;
    let unit = crane_sim::sweep::command_unit(first);
    let mut summaries = Vec::new();
    for (e, (rows, elapsed)) in exps.iter().zip(&done) {
        let whole = Whole {
            experiment: &e.name,
            method: e.method.name,
            runs: total,
            seed,
            design: kind,
            unit,
            table: runs_table(e, rows),
            rows,
            elapsed: *elapsed,
            interrupted,
            shards: None,
        };
        let (summary, text) = summary_json(&whole)?;
        let dir = set.path().join(e.method.name);
        std::fs::create_dir(&dir).map_err(|x| Failure::Other(format!("{}: {x}", dir.display())))?;
        write_outputs(&dir, &whole, &text)?;
        summaries.push(summary);
    }
    let sweep = crane_sim::paired::Sweep {
        experiment: &first.name,
        design: kind,
        seed,
        runs: total,
        command_unit: unit,
        targets,
    };
    let methods: Vec<(&str, &[SweepRow])> =
        exps.iter().zip(&done).map(|(e, (rows, _))| (e.method.name, rows.as_slice())).collect();
    let p = crane_sim::paired::compare(&sweep, &methods);
    let text = serde_json::to_string_pretty(&p).map_err(|e| Failure::Other(e.to_string()))?;
    let io = |p: &Path, e: std::io::Error| Failure::Other(format!("{}: {e}", p.display()));
    for (name, bytes) in [
        ("paired.json", Ok(text.as_bytes().to_vec())),
        ("paired.csv", csv::render(&crane_sim::paired::table(&p))),
    ] {
        let f = set.path().join(name);
        write_atomic(&f, &bytes.map_err(Failure::Other)?).map_err(|e| io(&f, e))?;
    }
    let panels: Vec<plots::DiffPanel> = crane_sim::paired::FIGURES
        .iter()
        .enumerate()
        .map(|(f, (name, _, _))| plots::DiffPanel {
            label: p.pairs.first().map_or(name.to_string(), |q| {
                let d = &q.differences[f];
                format!("{} difference [{}]", figure_words(name), d.unit)
            }),
            methods: p
                .pairs
                .iter()
                .map(|q| {
                    let d = &q.differences[f];
                    (format!("{} − {}", q.method, q.baseline), d.values.clone(), d.mean, d.ci95)
                })
                .collect(),
        })
        .collect();
    let title = format!(
        "{}: paired differences against {}, {} runs, design {kind}, seed {seed} (red: mean, bootstrap 95 % CI)",
        first.name, names[0], total
    );
    plots::paired_differences(&set.path().join("paired_differences.png"), &title, &panels)
        .map_err(Failure::Other)?;
    set.commit()?;
    if json {
        outln!("{text}");
    } else {
        print_paired(&p, &names, &target, kind)?;
    }
    for (e, s) in exps.iter().zip(&summaries) {
        if s.runs_done > 0 && s.runs_failed == s.runs_done {
            return Err(Failure::Other(format!(
                "every one of the {} runs of {} failed to simulate; see {}",
                s.runs_done,
                e.method.name,
                target.join(e.method.name).join("runs.csv").display()
            )));
        }
    }
    if interrupted {
        return Err(Failure::Other(format!(
            "interrupted: the runs done so far are in {} (paired on the runs both methods have)",
            target.display()
        )));
    }
    let (incomplete_runs, failed): (u64, u64) =
        summaries.iter().fold((0, 0), |(a, b), s| (a + s.runs_incomplete, b + s.runs_failed));
    if incomplete_runs > 0 || failed > 0 {
        return Err(Failure::Incomplete(format!(
            "{}: {incomplete_runs} runs did not complete the plan and {failed} failed to simulate, over the methods; \
             each method's runs.csv says which (`outcome`, `fault`, `error`), in {}",
            first.name,
            target.display()
        )));
    }
    Ok(())
}

/// A figure's name in words: `arrival_swing_deg` → `arrival swing`.
fn figure_words(name: &str) -> String {
    let stem = match name.rsplit_once('_') {
        Some((s, "deg" | "mm")) => s,
        _ => name,
    };
    stem.replace('_', " ")
}

/// The paired comparison's table on standard output.
fn print_paired(
    p: &crane_sim::paired::Paired,
    names: &[&str],
    dir: &Path,
    kind: DesignKind,
) -> Result<(), Failure> {
    outln!(
        "{}: {} on the same {} cranes (design {kind}, seed {}), against {}",
        p.experiment,
        names.join(", "),
        p.runs,
        p.seed,
        names[0]
    );
    let num = |x: f64| if x.is_finite() { format!("{x:.4}") } else { "-".into() };
    outln!(
        "{:<24}{:<14}{:>7}{:>12}{:>12}{:>24}{:>12}",
        "difference (B − A)",
        "method B",
        "runs",
        "mean",
        "median",
        "bootstrap 95 % CI",
        "Wilcoxon p"
    );
    for q in &p.pairs {
        for d in &q.differences {
            let label = format!("{} [{}]", figure_words(d.figure), d.unit);
            let ci = format!("[{}, {}]", num(d.ci95[0]), num(d.ci95[1]));
            let pv = if d.wilcoxon.p.is_finite() { format!("{:.3e}", d.wilcoxon.p) } else { "-".into() };
            outln!(
                "{label:<24}{:<14}{:>7}{:>12}{:>12}{ci:>24}{pv:>12}",
                q.method,
                d.runs,
                num(d.mean),
                num(d.median)
            );
        }
    }
    outln!(
        "runs meeting arrival swing <= {}° and final error <= {} mm (Wilson 95 % interval):",
        p.targets.swing_deg,
        p.targets.error_mm
    );
    for m in &p.meeting {
        outln!(
            "  {:<14}{:>7} of {:<7} {:>6.1} % [{:.1}, {:.1}] %",
            m.method,
            m.met,
            m.runs,
            100.0 * m.fraction,
            100.0 * m.wilson95[0],
            100.0 * m.wilson95[1]
        );
    }
    outln!(
        "outputs in {}: {}/ (each a sweep's outputs), paired.json, paired.csv, paired_differences.png",
        dir.display(),
        names.join("/, ")
    );
    Ok(())
}
