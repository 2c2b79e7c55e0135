//! The real-time control system of Khatamianfar & Savkin, *Real-Time Robust and Optimized Control
//! of a 3D Overhead Crane System*, Sensors 2019, 19, 3429, sections 2.4–5.
//!
//! - [`model`]: the discrete independent joint model (16)–(21).
//! - [`controller`]: state feedback (22), observer (23), reference model (24)–(25), feedforward
//!   (26)–(28), swing observer (29)–(30) and load-swing control (39)–(40).
//! - [`planner`]: LSPB references and the real-time re-planning of the decelerating zone
//!   (section 5, Steps 1–3, Fig. 6).
//! - [`design`]: the stability checks of section 4 and pole-placement / LQR gain design.
//! - [`supervisor`]: fault detection and the controlled stop around planner and controller.
//!
//! `no_std`, no heap; every step runs in bounded time.
#![no_std]
#![deny(missing_docs)]

#[cfg(test)]
extern crate std;

pub mod controller;
pub mod design;
pub mod disturbance;
pub mod linalg;
pub mod model;
pub mod planner;
pub mod supervisor;
pub mod swing;

pub use controller::{
    check, check_swing_gain, AxisGains, Controller, ControllerConfig, ControllerError, ControllerState,
    DesignReport, Output, ReferenceCommand, Scenario, Telemetry, Zone,
};
pub use crane_model::Measurement;
