//! The I/O seam: what the loop reads measurements from and writes voltages to, and its clock.
//!
//! The simulated crane ([`crate::sim_crane::SimulatedCrane`]: plant, encoders, injected faults)
//! is one [`CraneIo`]; a link to a real rig is another. The loop is the same for both
//! ([`crate::stepper::Stepper`]). The clock is passed in, so a simulated run is deterministic and
//! a real-time one waits for the wall clock.

use crane_control::Measurement;
use crane_model::State;

use crate::events::Event;

/// A failure of the I/O that ends the run.
#[derive(Clone, Debug, PartialEq)]
pub struct IoError(pub String);

impl std::fmt::Display for IoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for IoError {}

/// Sensors in, motor voltages out.
pub trait CraneIo {
    /// Samples the sensors at `t` \[s\].
    fn read(&mut self, t: f64) -> Result<Measurement, IoError>;
    /// Holds `volts` \[V\] on the motors over `[t, t + ts)`.
    fn write(&mut self, t: f64, volts: [f64; 3], ts: f64) -> Result<(), IoError>;
    /// Moves the events since the last call (injected faults, end stops) into `out`.
    fn drain_events(&mut self, out: &mut Vec<Event>);
    /// The true state where the I/O knows it: a simulator does, a rig does not.
    fn truth(&self) -> Option<State> {
        None
    }
}

/// When samples are due.
pub trait Clock {
    /// Waits until time `t` \[s\] since the start of the run.
    fn wait_until(&mut self, t: f64) -> Result<(), IoError>;
}

/// The clock of a simulation: time is whatever the loop says, nothing waits.
#[derive(Clone, Copy, Debug, Default)]
pub struct SimClock;

impl Clock for SimClock {
    fn wait_until(&mut self, _t: f64) -> Result<(), IoError> {
        Ok(())
    }
}
