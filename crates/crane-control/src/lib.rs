//! The real-time control system of Khatamianfar & Savkin, *Real-Time Robust and Optimized Control
//! of a 3D Overhead Crane System*, Sensors 2019, 19, 3429, sections 2.4–5.
//!
//! The seams (what an embedder or a new method needs):
//!
//! - [`description`]: what a method needs to be built ([`Description`]: the crane as believed,
//!   the gains, the limits, the options), and [`build`]: the embeddable methods built from it.
//! - [`method`]: the [`ControlMethod`] trait a control method implements, and [`Control`], the
//!   object-safe stack a loop drives.
//! - [`reference`](mod@reference): the reference model (24)–(25), the [`ReferenceCommand`] and the
//!   [`ReferenceSource`] seam.
//! - [`signals`]: one schema for every block's internal signals.
//! - [`supervisor`]: fault detection and the controlled stop around any method and source.
//!
//! The paper's system:
//!
//! - [`model`]: the discrete independent joint model (16)–(21).
//! - [`controller`]: state feedback (22), observer (23), feedforward (26)–(28), swing observer
//!   (29)–(30) and load-swing control (39)–(40).
//! - [`planner`]: LSPB references and the real-time re-planning of the decelerating zone
//!   (section 5, Steps 1–3, Fig. 6).
//! - [`design`]: the stability checks of section 4 and pole-placement / LQR gain design.
//!
//! `no_std`, no heap; every step runs in bounded time.
#![no_std]
#![deny(missing_docs)]

#[cfg(test)]
extern crate std;

pub mod build;
pub mod controller;
pub mod description;
pub mod design;
pub mod disturbance;
pub mod fault;
pub mod friction;
pub mod jog;
pub mod linalg;
pub mod lqr;
pub mod measurement;
pub mod method;
pub mod model;
pub mod planner;
pub mod reference;
pub mod shaper;
pub mod signals;
pub mod supervisor;
pub mod swing;

pub use controller::{
    check, check_swing_gain, AxisGains, Controller, ControllerConfig, ControllerError, ControllerState,
    CorrectionPlanner, DesignReport, IntegralAction, MassEstimate, Output, RestDamping, SwingRegulator,
    Telemetry,
};
pub use description::{Description, Gains, MethodOptions};
pub use measurement::Measurement;
pub use method::{Control, ControlMethod, StepOutput};
pub use reference::{Reference, ReferenceCommand, ReferenceModel, ReferenceSource, Zone};
pub use signals::{Signal, Signals, Value};

/// Shortest sampling time any block accepts \[s\].
pub const TS_MIN: f64 = 1e-4;
/// Longest sampling time any block accepts \[s\].
pub const TS_MAX: f64 = 0.1;
/// The bounds on the sampling time, in words.
pub const TS_ALLOWED: &str = "in [0.0001, 0.1] s";

/// Whether every value is finite: `v − v` is 0 for a finite `v` and NaN for an infinite or NaN
/// one, so the sum of the differences is 0 exactly when all are finite. The same answer as
/// `is_finite` on each, in fewer instructions and without a branch per value.
#[inline(always)]
#[allow(clippy::eq_op)] // `x - x` is the point: NaN for a value that is not finite.
pub(crate) fn all_finite<const N: usize>(v: [f64; N]) -> bool {
    let Some((first, rest)) = v.split_first() else { return true };
    let mut sum = first - first;
    for x in rest {
        sum += x - x;
    }
    sum == 0.0
}
