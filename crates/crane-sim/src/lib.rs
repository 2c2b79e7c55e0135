//! Crane experiments: experiment files, the sampled loop over an I/O seam, logs and metrics.
//!
//! The seams:
//!
//! - [`methods`]: the registry of control methods; a new method is one file and one line there.
//! - [`io`]: the [`io::CraneIo`] trait and the clock; [`sim_crane::SimulatedCrane`] (plant,
//!   encoders, injected faults) is one I/O, a link to a real rig another.
//! - [`stepper`]: the one loop, one [`record::Record`] per sample.
//! - [`observe`]: observers of the records (log, moves, events); [`metrics`] is one too.
//! - [`output`]: the file formats; a new format is one file there.
//!
//! And:
//!
//! - [`experiment`]: the TOML experiment format and its validation.
//! - [`faults`]: injected sensor and motor faults.
//! - [`events`]: typed events.
//! - [`run`](mod@run): a whole run of an experiment on the simulated crane.
//! - [`sweep`]: robustness sweeps over randomly drawn cranes (depends on experiments, not the
//!   reverse).
#![deny(missing_docs)]

pub mod design;
pub mod events;
pub(crate) mod exact;
pub mod experiment;
pub mod faults;
pub mod identify;
pub mod io;
pub mod methods;
pub mod metrics;
pub mod observe;
pub mod output;
pub mod plausible;
pub mod record;
pub mod run;
pub mod sim_crane;
pub mod stepper;
pub mod sweep;

pub use experiment::{Drive, Experiment, ExperimentError};
pub use metrics::Metrics;
pub use run::{run, run_metrics, RunResult};

/// Reads and validates an experiment file, its `[sweep]` section included.
pub fn load(path: &std::path::Path) -> Result<Experiment, ExperimentError> {
    Ok(sweep::load(path)?.0)
}

/// Parses and validates experiment text, its `[sweep]` section included; `file` names it in errors.
pub fn parse(src: &str, file: &str, name: &str) -> Result<Experiment, ExperimentError> {
    Ok(sweep::parse_document(src, file, name)?.0)
}

/// The paper's fast experiment (`experiments/fast.toml`), built in.
pub const FAST_TOML: &str = include_str!("../../../experiments/fast.toml");
/// The paper's slow experiment (`experiments/slow.toml`), built in.
pub const SLOW_TOML: &str = include_str!("../../../experiments/slow.toml");
