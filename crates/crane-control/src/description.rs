//! What a control method needs to be built, and nothing of a simulation: the crane as believed,
//! the sampling time, the gains, the command limits, the planner's limits, the workspace, the
//! encoders' resolution and the methods' own options.
//!
//! An experiment file is one way to make a [`Description`]; a rig's runtime, a test or a binding
//! make one in a few lines. The methods are then built from it and a [`crate::planner::Plan`]
//! (the moves), by [`crate::build`] here for the embeddable ones and by the registry of the
//! `crane-methods` crate for every one.
//!
//! ```
//! use crane_control::description::Description;
//! use crane_control::planner::{Plan, Preset};
//!
//! // The paper's lab rig (Table 1, Table 3, Ts = 10 ms) and its fast round trip, three times.
//! let desc = Description::default();
//! let plan = Plan::round_trip(Preset::Fast, 3, 4.0, desc.limits, &desc.usable_workspace(), desc.ts).unwrap();
//! let zvd_damped = crane_control::build::zvd_damped(&desc, &plan).unwrap();
//! assert_eq!(zvd_damped.config().command_limit, [24.0; 3]);
//! ```

use crane_model::{CraneParams, Range, SensorConfig, Sensors, Workspace};

use crate::controller::{AxisGains, ControllerConfig, TABLE_3};
use crate::planner::Limits;
use crate::shaper::InPosition;
use crate::supervisor::SupervisorConfig;

/// The methods' own options; each applies to the methods its doc names and is ignored by the
/// others.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodOptions {
    /// How long a move of `zvd-damped` or `zvd-mpc` may wait past its path's end to arrive in
    /// position ([`InPosition::max`]) \[s\]; 0: it arrives when its path ends. Default 2.
    pub arrival_wait: f64,
    /// Whether `zvd-damped` and `zvd-mpc` learn the trolleys' Coulomb friction online and use it
    /// in `f̂_d` ([`crate::friction`]); false: the believed crane's friction throughout. Default
    /// true.
    pub friction_estimate: bool,
    /// The `mpc` method's swing bound \[rad\]; `None`: its default (the larger of 0.6° and 1.25
    /// times the angle at which the load hangs while the plan accelerates).
    pub mpc_swing_limit: Option<f64>,
}

impl Default for MethodOptions {
    fn default() -> Self {
        MethodOptions {
            arrival_wait: InPosition::default().max,
            friction_estimate: true,
            mpc_swing_limit: None,
        }
    }
}

/// The paper's gains (Table 3 by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// State feedback (22) and observer (23) gains per axis `[x, y, l]`.
    pub axes: [AxisGains; 3],
    /// `L_Oθ` of the swing observer (30), the same for both angles.
    pub swing_observer: [f64; 2],
    /// `K_θ` of the swing control (39) [m/s per rad/s].
    pub swing_gain: [f64; 2],
}

/// Everything a method needs of the crane and the controller; see the module doc.
///
/// The defaults are the paper's lab rig: Table 1 with a 0.8 kg load, Table 3's gains, `Ts =
/// 10 ms`, ±24 V, `v_max = 0.3 m/s`, `a_max = 0.2 m/s²`, the rig's workspace and 4096-count
/// encoders.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Description {
    /// The crane as the controller believes it to be, its drives included
    /// ([`crane_model::DriveKind`]: the unit of every command).
    pub crane: CraneParams,
    /// `Ts`, the sampling time \[s\].
    pub ts: f64,
    /// The paper's gains: feedback, observers, swing control.
    pub gains: Gains,
    /// Command limit per drive, in the drive's unit (V, N or m/s).
    pub command_limit: [f64; 3],
    /// The planner's velocity and acceleration limits.
    pub limits: Limits,
    /// The crane's workspace (its end stops and rope range).
    pub workspace: Workspace,
    /// The distance kept from the workspace's ends \[m\]: targets keep it, and the supervisor
    /// stops a crane that goes beyond it.
    pub margin: f64,
    /// The encoders' resolution `[x, y, l, θx, θy]` [m or rad per count].
    pub resolution: [f64; 5],
    /// The methods' own options.
    pub options: MethodOptions,
}

impl Default for Description {
    fn default() -> Self {
        let crane = CraneParams::default();
        let c = ControllerConfig::default();
        Description {
            crane,
            ts: c.ts,
            gains: Gains { axes: TABLE_3, swing_observer: c.swing_observer, swing_gain: c.swing_gain },
            command_limit: c.command_limit,
            limits: Limits::default(),
            workspace: Workspace::default(),
            margin: SupervisorConfig::DEFAULT_MARGIN,
            resolution: Sensors::new(SensorConfig::default(), &crane).map_or([0.0; 5], |s| s.resolution()),
            options: MethodOptions::default(),
        }
    }
}

impl Description {
    /// The paper's controller on this crane: Scenario III's switches, none of the blocks beyond
    /// the paper.
    pub fn controller(&self) -> ControllerConfig {
        ControllerConfig {
            ts: self.ts,
            params: self.crane,
            gains: self.gains.axes,
            swing_observer: self.gains.swing_observer,
            swing_gain: self.gains.swing_gain,
            command_limit: self.command_limit,
            ..ControllerConfig::default()
        }
    }

    /// The workspace less [`Description::margin`] at every end: where targets may lie.
    pub fn usable_workspace(&self) -> Workspace {
        let m = self.margin;
        let shrink = |r: Range| Range::new(r.min + m, r.max - m);
        let w = self.workspace;
        Workspace { x: shrink(w.x), y: shrink(w.y), l: shrink(w.l) }
    }

    /// The coarsest resolution of the trolleys' position encoders \[m\].
    pub fn position_resolution(&self) -> f64 {
        self.resolution[0].max(self.resolution[1])
    }

    /// The supervisor's default thresholds for this crane ([`SupervisorConfig::new`]), with its
    /// drives, the open-loop fallback within the command limits and [`Description::margin`].
    pub fn supervisor(&self) -> SupervisorConfig {
        let mut s = SupervisorConfig::new(self.workspace, self.limits, self.resolution)
            .with_crane(&self.crane)
            .with_command_limit(self.command_limit);
        s.margin = self.margin;
        s
    }
}
