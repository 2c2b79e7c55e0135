//! Crane experiments: experiment files, the sampled closed loop of section 6, logs and metrics.
//!
//! - [`experiment`]: the TOML experiment format and its validation.
//! - [`faults`]: injected sensor and motor faults.
//! - [`run`]: the closed loop (sensors → controller and planner → zero-order hold → plant).
//! - [`metrics`]: swing, final and tracking errors, voltages, move times, re-plans.
//! - [`sweep`]: robustness sweeps over randomly drawn cranes.
//! - [`output`]: `log.csv`, `events.csv`, atomic writes.
#![deny(missing_docs)]

pub mod experiment;
pub mod faults;
pub mod metrics;
pub mod output;
pub mod run;
pub mod sweep;

pub use experiment::{load, parse, Drive, Experiment, ExperimentError};
pub use metrics::{compute, Metrics};
pub use run::{run, RunResult};

/// The paper's fast experiment (`experiments/fast.toml`), built in.
pub const FAST_TOML: &str = include_str!("../../../experiments/fast.toml");
/// The paper's slow experiment (`experiments/slow.toml`), built in.
pub const SLOW_TOML: &str = include_str!("../../../experiments/slow.toml");
