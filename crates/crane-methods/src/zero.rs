//! No control at all: a zero command on every drive, under the same supervisor. A baseline for
//! what the crane does by itself, and the smallest example of a method: a type, its
//! [`ControlMethod`] and [`Signals`], and one line in the registry ([`crate::METHODS`]).

use crane_control::signals::{Signal, Signals, Value};
use crane_control::{ControlMethod, Measurement, Reference, ReferenceCommand};

/// Holds every drive at a zero command; its reference stays where it started, at rest.
#[derive(Clone, Copy, Debug)]
pub struct Zero {
    at: [f64; 3],
}

impl Zero {
    /// At rest at `at = [x, y, l]` \[m\].
    pub fn at(at: [f64; 3]) -> Self {
        Zero { at }
    }
}

impl ControlMethod for Zero {
    fn step(&mut self, _measurement: &Measurement, _command: &ReferenceCommand) -> [f64; 3] {
        [0.0; 3]
    }
    fn reference(&self) -> Reference {
        self.at.map(|p| [p, 0.0])
    }
    fn reset(&mut self, at: [f64; 3]) {
        self.at = at;
    }
}

impl Signals for Zero {
    fn visit(&self, _f: &mut dyn FnMut(&Signal, Value)) {}
}
