//! The sampled loop of a crane controller, without a simulator: the I/O and clock seams, the one
//! loop, its records and observers, the metrics, and the files a run writes. A rig's driver, a
//! replay of a recorded log and the simulator all run a control stack through this crate; it
//! links no simulator, no TOML parser and no solver.
//!
//! - [`io`]: [`io::CraneIo`] (measurements in, commands out) and [`io::Clock`] (each sample's
//!   lateness): [`io::VirtualClock`] for a simulation or a replay, [`io::WallClock`] for real time.
//!   [`realtime::RtClock`] for a real-time loop on Linux (absolute deadlines, `SCHED_FIFO`, CPU
//!   pinning, `mlockall`), each sample then timed ([`timing`]).
//! - [`stepper`]: the one loop, one [`record::Record`] per sample.
//! - [`session`]: a whole run, its observers and its [`session::RunResult`].
//! - [`observe`]: observers of the records (the log, the moves, the events); [`metrics`] is one
//!   too.
//! - [`output`]: every file from the one signal schema (a [`output::Table`] as CSV and its
//!   schema), events, atomic writes.
//! - [`stream`]: a run of any length ([`session::Session::stream`]): the log and events written
//!   as it goes, in rotated segments, the metrics in fixed memory, a stop on request.
//! - [`replay`]: an I/O that replays a recorded log's measurements.
//! - [`events`], [`files`]: typed events; input files and their errors.
//! - [`nullable`]: reading back the floats JSON wrote as `null` (NaN).
#![deny(missing_docs)]

pub mod events;
pub mod files;
pub mod io;
pub mod manual;
pub mod metrics;
pub mod nullable;
pub mod observe;
pub mod output;
pub mod realtime;
pub mod record;
pub mod replay;
pub mod session;
pub mod stepper;
pub mod stream;
pub mod timing;

pub use files::FileError;

/// The README's Rust examples, compiled and run as this crate's doc tests.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
pub use io::{Clock, CraneIo, RunError, Tick, VirtualClock, WallClock};
pub use metrics::Metrics;
pub use realtime::{RtClock, RtOptions, RtReport};
pub use session::{RunResult, Session};
pub use stream::{StreamConfig, StreamEnd, StreamSummary};
