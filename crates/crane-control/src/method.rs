//! The control seams: what a control method implements, and what a loop drives.
//!
//! - [`ControlMethod`]: per sample, a measurement and a reference command in, motor voltages out;
//!   the paper's controller ([`crate::Controller`]) is one. A method tracks a reference
//!   ([`ControlMethod::reference`]) that the supervisor can brake.
//! - [`crate::reference::ReferenceSource`]: where the commands come from (the planner is one).
//! - [`Control`]: a whole stack for one loop, measurement in, voltages out, object safe so that a
//!   runner can hold any method. [`crate::supervisor::Supervisor`] wraps any method and any source
//!   into one.
//!
//! A new method is one type implementing [`ControlMethod`] and [`Signals`]; nothing else in this
//! crate changes.

use crate::fault::{Fault, StopState};
use crate::measurement::Measurement;
use crate::planner::replan::Replan;
use crate::reference::{Reference, ReferenceCommand, Zone};
use crate::signals::{Signal, Signals, Value};

/// A control method: the law from measurement and reference command to motor voltages.
pub trait ControlMethod: Signals {
    /// One sample: `y[k]` and the command → `u[k]` \[V\], finite and within the method's limits.
    /// The method's signals of this step are then available through [`Signals::visit`].
    fn step(&mut self, measurement: &Measurement, command: &ReferenceCommand) -> [f64; 3];
    /// The reference `x_rm[k]` the method tracks before its next step.
    fn reference(&self) -> Reference;
    /// Restarts at rest at `at = [x, y, l]` \[m\]: estimates and reference there, swing zero.
    fn reset(&mut self, at: [f64; 3]);
    /// The load's mass as the method has estimated it online \[kg\], `None` when it has not (the
    /// supervisor's model of the hoist then keeps the believed one).
    fn load_mass_estimate(&self) -> Option<f64> {
        None
    }
}

/// What one step of a control stack produced.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StepOutput {
    /// Commands `[u_x, u_y, u_l]` to hold over the next sample, in the drives' units (V, N or m/s).
    pub command: [f64; 3],
    /// The phase of the motion.
    pub zone: Zone,
    /// The reference tracked at this sample, `x_rm[k]` (`None` without a reference).
    pub reference: Option<Reference>,
    /// Index of the current move, when the reference has moves.
    pub move_index: Option<usize>,
    /// True on the sample the current move's reference reaches its target.
    pub arrived: bool,
    /// The decelerating-zone re-plan made at this sample, if any.
    pub replan: Option<Replan>,
    /// The latched fault, if any.
    pub fault: Option<Fault>,
    /// True on the sample the fault was detected.
    pub fault_detected_now: bool,
    /// True on the first sample the stop is complete.
    pub stop_complete_now: bool,
    /// Distrusted channels and axes in open loop.
    pub stop: StopState,
}

/// A control stack a loop drives: one step per sample. Object safe.
pub trait Control {
    /// One sample: measurement in, voltages out.
    fn step(&mut self, measurement: &Measurement) -> StepOutput;
    /// The signals of the last step, beyond those in [`StepOutput`].
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value));
    /// True when there is nothing more to do (plan done, or a stop complete).
    fn finished(&self) -> bool;
    /// Asks for a controlled stop from outside the loop (an operator, a stop signal, a lost
    /// link): the stack brakes its references and holds the crane at rest. A stack without a
    /// supervisor (an open-loop schedule) has nothing to brake; its default ignores the request.
    fn request_stop(&mut self) {}
    /// An operator's stick (`[x, y, l]`, each in `[−1, 1]` of its axis' speed limit, `l`
    /// positive lowering) and whether sway suppression acts on it; a stack whose reference source
    /// takes no stick ([`crate::reference::ReferenceSource::set_stick`]) ignores it.
    fn set_stick(&mut self, _stick: [f64; 3], _suppression: bool) {}
}
