//! No control at all: 0 V on every motor, under the same supervisor. A baseline for what the
//! crane does by itself, and the smallest example of a method: a type, its [`ControlMethod`] and
//! [`Signals`], and one line in the registry.

use crane_control::planner::Plan;
use crane_control::signals::{Signal, Signals, Value};
use crane_control::{ControlMethod, ControllerError, Measurement, Reference, ReferenceCommand};

use super::{BoxedMethod, MethodSpec};
use crate::experiment::Experiment;

/// Holds the motors at 0 V; its reference stays at the start, at rest.
#[derive(Clone, Copy, Debug)]
pub struct Zero {
    at: [f64; 3],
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

fn build(_exp: &Experiment, plan: &Plan) -> Result<BoxedMethod, ControllerError> {
    Ok(Box::new(Zero { at: plan.start() }))
}

/// The registration.
pub const ZERO: MethodSpec = MethodSpec {
    name: "zero",
    summary: "no control: 0 V on every motor (a baseline, and the template of a new method)",
    compared: false,
    build,
    source: super::planner,
};
