//! Physical model of a 3D overhead crane after Khatamianfar & Savkin, *Real-Time Robust and
//! Optimized Control of a 3D Overhead Crane System*, Sensors 2019, 19, 3429, section 2.
//!
//! - [`params`]: Table 1, the load and the workspace, validated once.
//! - [`dynamics`]: the coupled equations of motion (1)–(5) with the actuators (7)–(9).
//! - [`plant`]: friction with stiction (15), end stops, wind and the RK4 integrator.
//! - [`sensors`]: the encoders (4096 counts per revolution) with optional seeded noise.
//!
//! `no_std`, no heap: the controller crate builds on the same parameter types.
#![no_std]
#![deny(missing_docs)]

#[cfg(test)]
extern crate std;

pub mod dynamics;
#[cfg(feature = "serde")]
pub mod exact;
pub mod params;
pub mod plant;
pub mod rng;
pub mod sensors;

pub use dynamics::State;
pub use params::{Axis, AxisParams, CraneParams, DriveKind, ParamError, Range, Workspace};
pub use plant::{AxisMode, Gust, Plant, PlantConfig, PlantState, RandomWind, StepReport, Wind};
pub use sensors::{SensorConfig, Sensors};
