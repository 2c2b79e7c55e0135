//! Sweeps from Python: the runs of `crane sweep` on every core, on a thread of their own so the
//! interpreter stays free (the GIL is not held while they run). The Python layer polls the job
//! for its progress (a bar in Jupyter or on a terminal) and cancels it on Ctrl-C; the runs
//! finished by then are kept, as the command keeps them.

use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crane_runtime::output::Rows;
use crane_sim::experiment::SweepConfig;
use crane_sim::shard::{Partial, Shard};
use crane_sim::sweep::{run_one, runs_table, summarize, Summary, SweepRow};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use crate::source::{file_error, PyExperiment};
use crate::tables;

/// Largest sweep, as for `crane sweep`.
const MAX_RUNS: u64 = 1_000_000;

#[derive(Default)]
struct Progress {
    done: AtomicU64,
    failed: AtomicU64,
    incomplete: AtomicU64,
    cancel: AtomicBool,
}

/// A sweep running in the background.
#[pyclass(module = "cranestack._native", name = "SweepJob", frozen)]
pub struct PySweepJob {
    exp: crane_sim::Experiment,
    cfg: SweepConfig,
    shard: Option<Shard>,
    runs: u64,
    seed: u64,
    indices: Range<u64>,
    progress: Arc<Progress>,
    started: Instant,
    handle: Mutex<Option<JoinHandle<Vec<SweepRow>>>>,
    rows: Mutex<Option<(Vec<SweepRow>, f64)>>,
}

/// Starts a sweep of `runs` runs with `seed` (run `i` draws its crane from `(seed, i)` alone),
/// only the slice of shard `(K, N)` when given.
#[pyfunction]
#[pyo3(signature = (experiment, runs, seed, shard=None))]
pub fn start_sweep(
    experiment: PyExperiment,
    runs: u64,
    seed: u64,
    shard: Option<(u64, u64)>,
) -> PyResult<PySweepJob> {
    if runs == 0 || runs > MAX_RUNS {
        return Err(PyValueError::new_err(format!("runs = {runs}: must be in [1, {MAX_RUNS}]")));
    }
    let cfg: SweepConfig = experiment.sweep.clone().unwrap_or_default();
    cfg.validate(&experiment.exp.drive).map_err(|(k, m)| {
        let mut e = crane_runtime::FileError::new(&experiment.file, m);
        e.key = Some(k);
        file_error(&e, None)
    })?;
    let shard = match shard {
        Some((k, n)) => Some(Shard::parse(&format!("{k}/{n}")).map_err(PyValueError::new_err)?),
        None => None,
    };
    let indices = shard.unwrap_or(Shard::WHOLE).indices(runs);
    let progress = Arc::new(Progress::default());
    let (exp, p, range) = (experiment.exp.clone(), progress.clone(), indices.clone());
    let handle = std::thread::Builder::new()
        .name("cranestack-sweep".into())
        .spawn(move || {
            range
                .into_par_iter()
                .filter_map(|i| {
                    if p.cancel.load(Ordering::Relaxed) {
                        return None;
                    }
                    let r = run_one(&exp, &cfg, seed, i);
                    if r.result.is_err() {
                        p.failed.fetch_add(1, Ordering::Relaxed);
                    } else if r.result.as_ref().is_ok_and(|m| !m.completed()) {
                        p.incomplete.fetch_add(1, Ordering::Relaxed);
                    }
                    p.done.fetch_add(1, Ordering::Relaxed);
                    Some(r)
                })
                .collect()
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the sweep's thread: {e}")))?;
    Ok(PySweepJob {
        exp: experiment.exp,
        cfg: experiment.sweep.unwrap_or_default(),
        shard,
        runs,
        seed,
        indices,
        progress,
        started: Instant::now(),
        handle: Mutex::new(Some(handle)),
        rows: Mutex::new(None),
    })
}

impl PySweepJob {
    fn join(&self) -> PyResult<()> {
        let h =
            self.handle.lock().map_err(|_| PyRuntimeError::new_err("the sweep's lock is poisoned"))?.take();
        if let Some(h) = h {
            let rows = h.join().map_err(|_| PyRuntimeError::new_err("a sweep thread panicked"))?;
            let elapsed = self.started.elapsed().as_secs_f64();
            *self.rows.lock().map_err(|_| PyRuntimeError::new_err("the sweep's lock is poisoned"))? =
                Some((rows, elapsed));
        }
        Ok(())
    }
}

#[pymethods]
impl PySweepJob {
    /// `(done, failed, incomplete, total)` runs so far.
    fn progress(&self) -> (u64, u64, u64, u64) {
        let p = &self.progress;
        (
            p.done.load(Ordering::Relaxed),
            p.failed.load(Ordering::Relaxed),
            p.incomplete.load(Ordering::Relaxed),
            self.indices.end - self.indices.start,
        )
    }

    /// Waits up to `timeout` [s] for the sweep to end, without the GIL; whether it has.
    fn wait(&self, py: Python<'_>, timeout: f64) -> PyResult<bool> {
        let until = Instant::now() + Duration::from_secs_f64(timeout.clamp(0.0, 3600.0));
        let finished = py.detach(|| loop {
            let done = self.handle.lock().map(|h| h.as_ref().is_none_or(|h| h.is_finished())).unwrap_or(true);
            if done || Instant::now() >= until {
                return done;
            }
            std::thread::sleep(Duration::from_millis(5));
        });
        Ok(finished)
    }

    /// Asks the runs not yet begun not to begin; those under way finish.
    fn cancel(&self) {
        self.progress.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether it was cancelled.
    #[getter]
    fn cancelled(&self) -> bool {
        self.progress.cancel.load(Ordering::Relaxed)
    }

    /// Waits for the end (without the GIL) and gives the result: `summary_json` (the text of
    /// `summary.json`), `columns` (the table `runs.csv`, [`tables::columns`]), `indices` (the
    /// run indices done, sorted), `interrupted`, `elapsed_s`.
    fn result<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        py.detach(|| self.join())?;
        let guard = self.rows.lock().map_err(|_| PyRuntimeError::new_err("the sweep's lock is poisoned"))?;
        let (rows, elapsed) =
            guard.as_ref().ok_or_else(|| PyRuntimeError::new_err("the sweep has no result"))?;
        let wanted = self.indices.end - self.indices.start;
        let interrupted = (rows.len() as u64) < wanted;
        let summary = summarize(rows, self.runs, self.seed, self.exp.method.name);
        let partial = self.shard.map(|sh| {
            let mut p = Partial::new(&self.exp, &self.cfg, self.seed, self.runs, sh, rows.clone());
            p.elapsed_s = *elapsed;
            p.to_json()
        });
        outcome(py, &summary, &runs_table(&self.exp, rows), rows, interrupted, *elapsed, partial)
    }
}

/// The dict the Python layer makes a `SweepResult` of.
fn outcome<'py>(
    py: Python<'py>,
    summary: &Summary,
    table: &Rows,
    rows: &[SweepRow],
    interrupted: bool,
    elapsed: f64,
    partial: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut v = serde_json::to_value(summary).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    v["elapsed_s"] = serde_json::json!(elapsed);
    v["interrupted"] = serde_json::json!(interrupted);
    let d = PyDict::new(py);
    d.set_item(
        "summary_json",
        serde_json::to_string(&v).map_err(|e| PyRuntimeError::new_err(e.to_string()))?,
    )?;
    d.set_item("columns", tables::columns(py, table)?)?;
    d.set_item("indices", rows.iter().map(|r| r.draw.index).collect::<Vec<_>>())?;
    d.set_item("interrupted", interrupted)?;
    d.set_item("elapsed_s", elapsed)?;
    d.set_item("partial_json", partial)?;
    Ok(d)
}

/// Merges the shards of one sweep (each a shard's `partial_json`) into exactly the sweep run
/// whole ([`crane_sim::shard::merge`]): the same rows, summary and runs table; refuses shards
/// that do not belong together, naming which and why.
#[pyfunction]
pub fn merge_sweeps<'py>(py: Python<'py>, partials: Vec<String>) -> PyResult<Bound<'py, PyDict>> {
    let parts = partials
        .iter()
        .enumerate()
        .map(|(i, text)| Partial::from_json(text, &format!("part {} of the list", i + 1)))
        .collect::<Result<Vec<_>, _>>()
        .map_err(PyValueError::new_err)?;
    let merged = py.detach(|| crane_sim::shard::merge(parts)).map_err(PyValueError::new_err)?;
    outcome(
        py,
        &merged.summary(),
        &merged.runs_table(),
        &merged.rows,
        merged.interrupted,
        merged.elapsed_s,
        None,
    )
}
