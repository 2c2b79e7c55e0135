//! The simulator: experiment files, the simulated crane behind the runtime's I/O seam, injected
//! faults, whole runs, robustness sweeps, and gain design for a crane. The loop, its records,
//! metrics and log formats are the runtime's (`crane-runtime`), the methods the registry's
//! (`crane-methods`), identification its own crate's (`crane-identify`); this crate joins them
//! into experiments.
//!
//! - [`experiment`]: the TOML experiment format, one loader ([`experiment::load`]), a section
//!   per function, and the [`crane_control::Description`] the methods are built from.
//! - [`sim_crane`]: [`sim_crane::SimulatedCrane`], the nonlinear plant, its encoders and the
//!   injected faults ([`faults`]), as a [`crane_runtime::CraneIo`].
//! - [`run`](mod@run): a whole run of an experiment on the simulated crane.
//! - [`sweep`]: robustness sweeps over randomly drawn cranes (depends on experiments, not the
//!   reverse); [`shard`]: a sweep cut into shards run anywhere, and merged back exactly.
//! - [`design`]: gains for the crane of a file; [`plausible`]: what its drives can do.
//! - [`fuzz`]: the fuzz targets' bodies, callable from stable tests.
#![deny(missing_docs)]

pub mod design;
pub(crate) mod exact;
pub mod experiment;
pub mod faults;
pub mod fuzz;
pub mod paired;
pub mod plausible;
pub mod run;
pub mod sampling;
pub mod shard;
pub mod sim_crane;
pub mod stats;
pub mod sweep;

pub use experiment::{Drive, Experiment, Loaded, Purpose};
pub use run::{run, run_metrics};
pub use sim_crane::SimulatedCrane;

/// Reads and validates an experiment file to run it ([`experiment::load`], which gives its
/// `[sweep]` ranges too).
pub fn load(path: &std::path::Path) -> Result<Experiment, crane_runtime::FileError> {
    Ok(experiment::load(path, Purpose::Run)?.experiment)
}

/// Parses and validates experiment text to run it ([`experiment::parse`], which gives its
/// `[sweep]` ranges too); `file` names it in errors, `name` is the experiment's.
pub fn parse(src: &str, file: &str, name: &str) -> Result<Experiment, crane_runtime::FileError> {
    Ok(experiment::parse(src, file, name, Purpose::Run)?.experiment)
}

/// The paper's fast experiment (`experiments/fast.toml`), built in.
pub const FAST_TOML: &str = include_str!("../../../experiments/fast.toml");
/// The paper's slow experiment (`experiments/slow.toml`), built in.
pub const SLOW_TOML: &str = include_str!("../../../experiments/slow.toml");
