//! `cranestack._native`: the Rust half of the Python package `cranestack` (its Python half,
//! `crates/crane-py/python/cranestack`, gives the friendly API: results as NumPy arrays,
//! `to_pandas()`, progress, Dask).
//!
//! - [`source`]: an experiment from a path, TOML text or keywords, with overrides, validated by
//!   the `crane` command's own parser; its errors as `ExperimentError` (a `ValueError`).
//! - [`runs`]: `run` and `compare`, the simulation with the GIL released.
//! - [`stepped`]: a `Controller` for every method and the simulated `Plant`, stepped one sample
//!   at a time through the runtime's loop.
//! - [`sweeps`]: a sweep on every core in the background, with progress and cancellation.
//! - [`tools`]: `design` and `identify`.
//! - [`values`], [`tables`]: what crosses to Python.

mod runs;
mod source;
mod stepped;
mod sweeps;
mod tables;
mod tools;
mod values;

use pyo3::prelude::*;

/// The Rust half of `cranestack`; import `cranestack`, not this.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("FAST_TOML", crane_sim::FAST_TOML)?;
    m.add("SLOW_TOML", crane_sim::SLOW_TOML)?;
    m.add("ExperimentError", py.get_type::<source::ExperimentError>())?;
    m.add("SimulationError", py.get_type::<runs::SimulationError>())?;
    m.add_class::<source::PyExperiment>()?;
    m.add_class::<values::PyMeasurement>()?;
    m.add_class::<values::PyCommand>()?;
    m.add_class::<values::PyState>()?;
    m.add_class::<stepped::PyController>()?;
    m.add_class::<stepped::PyPlant>()?;
    m.add_class::<sweeps::PySweepJob>()?;
    m.add_function(wrap_pyfunction!(source::read_experiment, m)?)?;
    m.add_function(wrap_pyfunction!(source::_experiment_from_text, m)?)?;
    m.add_function(wrap_pyfunction!(runs::run, m)?)?;
    m.add_function(wrap_pyfunction!(runs::compare, m)?)?;
    m.add_function(wrap_pyfunction!(runs::methods, m)?)?;
    m.add_function(wrap_pyfunction!(runs::compared_methods, m)?)?;
    m.add_function(wrap_pyfunction!(runs::default_method, m)?)?;
    m.add_function(wrap_pyfunction!(sweeps::start_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweeps::merge_sweeps, m)?)?;
    m.add_function(wrap_pyfunction!(tools::design, m)?)?;
    m.add_function(wrap_pyfunction!(tools::identify, m)?)?;
    Ok(())
}
