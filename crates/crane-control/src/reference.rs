//! The reference side of the loop: the reference model (24)–(25), the command a reference source
//! hands a control method each sample, and the [`ReferenceSource`] seam.
//!
//! The reference model integrates the commanded accelerations (section 3.2):
//!
//! ```text
//! x_rm[k+1] = A_m·x_rm[k] + B_m·u_c[k],   A_mi = [[1, Ts], [0, 1]],   B_mi = [0, Ts]ᵀ     (24)–(25)
//! ```
//!
//! The law exists here once: the paper's controller steps it, and the supervisor predicts it to
//! check whether a reference could still stop inside the workspace.

use crate::planner::replan::Replan;

/// Positions and velocities of the three axes, `[[x, v_x], [y, v_y], [l, v_l]]` \[m, m/s\].
pub type Reference = [[f64; 2]; 3];

/// The phase of the motion, the same vocabulary for every method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Zone {
    /// No move under way and none done yet.
    #[default]
    Idle,
    /// Accelerating zone: the trolley speeds up, the load is lifted (section 5).
    Accelerating,
    /// Constant-velocity zone: no hoisting.
    ConstantVelocity,
    /// Decelerating zone: the load is lowered, the reference re-planned.
    Decelerating,
    /// A move's path has ended and the move waits to arrive in position
    /// ([`crate::shaper::InPosition`]): the reference holds on the target but for the method's
    /// offset.
    Settling,
    /// From a move's arrival to the next move's start, and after the last move.
    Dwell,
    /// After a fault: the references brake to rest and are held there.
    Stopping,
}

impl Zone {
    /// Every zone, in declaration order.
    pub const ALL: [Zone; 7] = [
        Zone::Idle,
        Zone::Accelerating,
        Zone::ConstantVelocity,
        Zone::Decelerating,
        Zone::Settling,
        Zone::Dwell,
        Zone::Stopping,
    ];

    /// Lower-case name for logs.
    pub fn name(self) -> &'static str {
        match self {
            Zone::Idle => "idle",
            Zone::Accelerating => "accelerating",
            Zone::ConstantVelocity => "constant_velocity",
            Zone::Decelerating => "decelerating",
            Zone::Settling => "settling",
            Zone::Dwell => "dwell",
            Zone::Stopping => "stopping",
        }
    }
}

/// What a reference source hands the control method each sample.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ReferenceCommand {
    /// `a_ref = [a_xref, a_yref, a_lref]` \[m/s²\].
    pub accel: [f64; 3],
    /// The zone of the trajectory.
    pub zone: Zone,
    /// Whether load-swing control may correct the acceleration of x and of y now (accelerating
    /// and constant-velocity zones).
    pub swing_control: [bool; 2],
    /// Step 3 of section 5: reset the reference model to this state before this sample.
    pub reset: Option<Reference>,
    /// The operator has turned sway suppression off ([`crate::jog`]): the method adds no swing
    /// correction of its own (load-swing control (39), damping at rest, the swing regulator) and
    /// tracks the source's path alone, as a crane without anti-sway would. `false` from every
    /// planner.
    pub unsuppressed: bool,
    /// Time until the current move's path arrives on its target \[s\], where the source knows
    /// it in advance (the shaped planner); 0 while the move waits past its path's end to arrive
    /// in position ([`crate::shaper::InPosition`]); `None` otherwise and once arrived.
    pub arrival_in: Option<f64>,
}

/// Where a reference source is in its work, besides the command.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Progress {
    /// Index of the current move (the last one once finished); `None` for a source without moves.
    pub move_index: Option<usize>,
    /// True on the sample a move's reference reaches its target.
    pub arrived: bool,
    /// The decelerating-zone re-plan made at this sample, if any.
    pub replan: Option<Replan>,
}

/// One sample of a reference source.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ReferenceOutput {
    /// The command for the control method.
    pub command: ReferenceCommand,
    /// Moves and re-plans.
    pub progress: Progress,
}

/// A source of reference commands: the motion planner, later a shaper or an operator's stick.
/// Its own signals of the last sample come through [`crate::signals::Signals`].
pub trait ReferenceSource: crate::signals::Signals {
    /// One sample. `reference` is the reference `x_rm[k]` the control method tracks before this
    /// sample (a source may re-plan from it, as section 5 does); `measurement` is the sample
    /// `y[k]` as the method gets it (channels the supervisor distrusts marked stale), for a
    /// source that waits for the crane (an arrival in position).
    fn next(&mut self, reference: &Reference, measurement: &crate::Measurement) -> ReferenceOutput;
    /// True once the source has nothing more to do.
    fn finished(&self) -> bool;
    /// An operator's stick (`[x, y, l]`, fractions of the speed limits) and whether sway
    /// suppression acts on it, for a source that takes one ([`crate::jog::Jog`]); the others
    /// ignore it.
    fn set_stick(&mut self, _stick: [f64; 3], _suppression: bool) {}
}

/// The reference model (24)–(25): a plain state and its law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceModel {
    // parameters
    ts: f64,
    // state
    state: Reference,
}

impl ReferenceModel {
    /// At rest at `start = [x, y, l]` \[m\], sampling time `ts` \[s\].
    pub fn at_rest(start: [f64; 3], ts: f64) -> Self {
        ReferenceModel { ts, state: start.map(|p| [p, 0.0]) }
    }

    /// `x_rm[k]`.
    #[inline]
    pub fn state(&self) -> Reference {
        self.state
    }

    /// Replaces the state (Step 3 of section 5); a non-finite reset is ignored.
    pub fn reset(&mut self, to: Reference) {
        self.state = Self::with_reset(&self.state, Some(to));
    }

    /// `reference` after a command's reset: the reset where it is finite, else `reference`.
    pub(crate) fn with_reset(reference: &Reference, reset: Option<Reference>) -> Reference {
        match reset {
            Some(r) if r.iter().flatten().all(|v| v.is_finite()) => r,
            _ => *reference,
        }
    }

    /// `x_rm[k+1] = A_m·x_rm[k] + B_m·u_c[k]` (24)–(25) for one axis.
    #[inline]
    pub fn law(r: [f64; 2], uc: f64, ts: f64) -> [f64; 2] {
        [r[0] + ts * r[1], r[1] + ts * uc]
    }

    /// One sample with command `u_c` \[m/s²\]; an axis whose next state is not finite holds.
    #[inline]
    pub fn step(&mut self, uc: [f64; 3]) {
        for i in 0..3 {
            let next = Self::law(self.state[i], uc[i], self.ts);
            if crate::all_finite(next) {
                self.state[i] = next;
            }
        }
    }

    /// The state after one sample of `command` from `reference`, with its reset applied first and
    /// no swing correction (what the reference source alone asks for).
    pub(crate) fn predict(reference: &Reference, command: &ReferenceCommand, ts: f64) -> Reference {
        let start = Self::with_reset(reference, command.reset);
        core::array::from_fn(|i| Self::law(start[i], command.accel[i], ts))
    }
}

/// Where an axis at position `p` \[m\] and velocity `v` \[m/s\] comes to rest when it brakes
/// at `accel` \[m/s²\] after one more sample `ts` \[s\]: `p + v·ts + v·|v|/(2·accel)`.
pub(crate) fn stopping_point(p: f64, v: f64, accel: f64, ts: f64) -> f64 {
    p + v * libm::fabs(v) / (2.0 * accel) + v * ts
}

/// The command that brakes each reference to rest within `accel_limit = [x, y, l]` \[m/s²\] and then
/// holds it; the second value is true once every axis is at rest.
pub fn brake(reference: &Reference, accel_limit: [f64; 3], ts: f64) -> (ReferenceCommand, bool) {
    let mut accel = [0.0; 3];
    let mut moving = false;
    for i in 0..3 {
        let v = reference[i][1];
        if libm::fabs(v) <= accel_limit[i] * ts {
            accel[i] = -v / ts;
        } else {
            accel[i] = -libm::copysign(accel_limit[i], v);
            moving = true;
        }
    }
    (
        ReferenceCommand {
            accel,
            zone: Zone::Stopping,
            swing_control: [false; 2],
            reset: None,
            arrival_in: None,
            unsuppressed: false,
        },
        !moving,
    )
}
