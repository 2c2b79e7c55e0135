//! `crane sweep`: many runs in parallel on all cores, their progress on stderr
//! ([`crate::progress`]), Ctrl-C keeps what is done.

use std::path::{Path, PathBuf};

use crane_runtime::output::{csv, schema, write_atomic, Cell, Rows, Table as _};
use crane_sim::experiment::{Experiment, SweepConfig};
use crane_sim::sweep::{run_one, runs_table, summarize, Summary, SweepRow};
use rayon::prelude::*;

use crate::progress::{self, Progress};
use crate::{outln, plots, Failure};

/// Largest sweep: its results are kept in memory until written.
pub(crate) const MAX_RUNS: u64 = 1_000_000;

pub fn sweep(
    exp: &Experiment,
    cfg: &SweepConfig,
    runs: u64,
    seed: u64,
    out: Option<PathBuf>,
    json: bool,
    progress: progress::Mode,
) -> Result<(), Failure> {
    if runs == 0 || runs > MAX_RUNS {
        return Err(Failure::BadInput(format!("--runs {runs}: must be in [1, {MAX_RUNS}]")));
    }
    cfg.validate(&exp.drive).map_err(|(k, m)| Failure::BadInput(format!("{}: `{k}`: {m}", exp.name)))?;
    let scenario = exp.method.name;
    let target = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{}-sweep-{}", exp.name, scenario)));
    // Locked before the runs: a second sweep into the same directory is refused at once.
    let set = crate::outdir::OutputSet::begin(&target)?;
    let started = std::time::Instant::now();
    let rows = run_all(exp, cfg, runs, seed, progress);
    let elapsed = started.elapsed().as_secs_f64();
    let interrupted = crate::interrupted() && (rows.len() as u64) < runs;
    let summary = summarize(&rows, runs, seed, scenario);
    let mut value = serde_json::to_value(&summary).map_err(|e| Failure::Other(e.to_string()))?;
    value["elapsed_s"] = serde_json::json!(elapsed);
    value["interrupted"] = serde_json::json!(interrupted);
    let text = serde_json::to_string_pretty(&value).map_err(|e| Failure::Other(e.to_string()))?;
    write_outputs(set.path(), exp, &rows, &text)?;
    set.commit()?;
    let dir = target;
    if json {
        outln!("{text}");
    } else {
        outln!(
            "{}: {} of {} runs in {:.1} s ({} runs/s), seed {seed}, method {scenario}",
            exp.name,
            summary.runs_done,
            runs,
            elapsed,
            progress::rate(summary.runs_done as f64 / elapsed.max(1e-9))
        );
        print_summary(exp, &summary)?;
        outln!("outputs in {}: runs.csv, runs.json, summary.json, hist_max_swing.png, hist_residual_swing.png, hist_final_error.png", dir.display());
    }
    if summary.runs_done > 0 && summary.runs_failed == summary.runs_done {
        return Err(Failure::Other(format!(
            "every one of the {} runs failed to simulate; see {}",
            summary.runs_done,
            dir.join("runs.csv").display()
        )));
    }
    if interrupted {
        return Err(Failure::Other(format!(
            "interrupted: {} of {runs} runs done; their results are in {}",
            rows.len(),
            dir.display()
        )));
    }
    if summary.runs_incomplete > 0 || summary.runs_failed > 0 {
        return Err(Failure::Incomplete(format!(
            "{}: {} of {} runs did not complete the plan and {} failed to simulate; runs.csv's `outcome`, `fault` and `error` columns say which, in {}",
            exp.name,
            summary.runs_incomplete,
            summary.runs_done,
            summary.runs_failed,
            dir.display()
        )));
    }
    Ok(())
}

/// Runs `0..runs` on all cores with their progress on stderr, until done or interrupted.
fn run_all(exp: &Experiment, cfg: &SweepConfig, runs: u64, seed: u64, mode: progress::Mode) -> Vec<SweepRow> {
    let bar = Progress::start("sweep", "runs", mode, runs);
    let rows: Vec<SweepRow> = (0..runs)
        .into_par_iter()
        .filter_map(|i| {
            if crate::interrupted() {
                return None;
            }
            let r = run_one(exp, cfg, seed, i);
            let incomplete = r.result.as_ref().is_ok_and(|m| !m.completed());
            bar.finished(r.result.is_err(), incomplete);
            Some(r)
        })
        .collect();
    bar.finish((rows.len() as u64) < runs);
    rows
}

/// `runs.csv`, its schema `runs.json`, `summary.json` (the text `summary`) and the histograms,
/// into `dir`.
fn write_outputs(dir: &Path, exp: &Experiment, rows: &[SweepRow], summary: &str) -> Result<(), Failure> {
    let table = runs_table(exp, rows);
    let io = |p: &Path, e: std::io::Error| Failure::Other(format!("{}: {e}", p.display()));
    for (name, bytes) in [
        ("runs.csv", csv::render(&table)),
        ("runs.json", schema::render(&table, "runs.csv")),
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
        let (label, v) = histogram_values(&table, rows, name);
        let t = format!("{}: {title}, {} runs, method {}", exp.name, v.len(), exp.method.name);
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
fn print_summary(exp: &Experiment, summary: &Summary) -> Result<(), Failure> {
    outln!("{:<28}{:>10}{:>10}{:>10}{:>10}", "", "median", "p95", "p99", "worst");
    let unit = crane_sim::sweep::command_unit(exp);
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
