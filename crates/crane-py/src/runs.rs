//! Whole runs from Python: `crane run` and `crane compare` without their files. The simulation
//! runs with the GIL released; a comparison runs its methods on threads side by side, as the
//! command does.

use crane_runtime::RunResult;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::source::PyExperiment;
use crate::tables;

pyo3::create_exception!(
    cranestack,
    SimulationError,
    PyRuntimeError,
    "A run that could not go on: the simulated crane diverged, or the control stack could not be built."
);

/// A run's result as a dict: `experiment`, `method`, `metrics_json` (the text of
/// `metrics.json`), `columns` (the log, [`tables::columns`]), `events`, `load_final`.
pub fn result_dict<'py>(
    py: Python<'py>,
    exp: &crane_sim::Experiment,
    r: &RunResult,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("experiment", &exp.name)?;
    d.set_item("method", exp.method_name())?;
    let metrics = serde_json::to_string(&r.metrics).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    d.set_item("metrics_json", metrics)?;
    d.set_item("columns", tables::columns(py, &r.log)?)?;
    d.set_item("events", tables::events(&r.events))?;
    d.set_item("load_final", r.load_final.to_vec())?;
    d.set_item("command_units", exp.description.crane.command_units().map(str::to_string).to_vec())?;
    Ok(d)
}

fn simulate(exp: &crane_sim::Experiment) -> Result<RunResult, String> {
    crane_sim::run(exp).map_err(|e| format!("{}: {e}", exp.name))
}

/// Runs an experiment on the simulated crane, the log kept.
#[pyfunction]
pub fn run<'py>(py: Python<'py>, experiment: PyExperiment) -> PyResult<Bound<'py, PyDict>> {
    let exp = experiment.exp;
    let r = py.detach(|| simulate(&exp)).map_err(SimulationError::new_err)?;
    result_dict(py, &exp, &r)
}

/// Runs each experiment (one per method) on its own thread; the results in the same order.
#[pyfunction]
pub fn compare<'py>(py: Python<'py>, experiments: Vec<PyExperiment>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let exps: Vec<crane_sim::Experiment> = experiments.into_iter().map(|e| e.exp).collect();
    let results: Vec<Result<RunResult, String>> = py.detach(|| {
        std::thread::scope(|scope| {
            let handles: Vec<_> = exps.iter().map(|e| scope.spawn(move || simulate(e))).collect();
            handles
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|_| Err("a simulation thread panicked".to_string())))
                .collect()
        })
    });
    exps.iter().zip(results).map(|(e, r)| result_dict(py, e, &r.map_err(SimulationError::new_err)?)).collect()
}

/// The methods `crane compare` runs when given none (the paper's three scenarios and the
/// compared methods of the registry).
#[pyfunction]
pub fn compared_methods() -> Vec<&'static str> {
    crane_methods::METHODS.iter().filter(|m| m.compared).map(|m| m.name).collect()
}

/// Every registered method: `(name, summary)`.
#[pyfunction]
pub fn methods() -> Vec<(&'static str, &'static str)> {
    crane_methods::METHODS.iter().map(|m| (m.name, m.summary)).collect()
}

/// The method an experiment without `[controller] method` runs.
#[pyfunction]
pub fn default_method() -> &'static str {
    crane_methods::DEFAULT
}
