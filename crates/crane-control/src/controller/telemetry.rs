//! The controller's signals of a step ([`Telemetry`]), described once for every log.

use crane_model::DriveKind;

use crate::reference::Zone;
use crate::signals::{per_drive, visit_commands, visit_each, Signal, Signals, Value};

/// Signals of one step, for logs. The commands' parts are in the unit of each axis' drive
/// ([`crane_model::DriveKind::unit`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Telemetry {
    /// `x_rm[k]`: reference positions and velocities `[[x, v_x], [y, v_y], [l, v_l]]`.
    pub reference: [[f64; 2]; 3],
    /// `a_ref[k]` from the planner [m/s²].
    pub accel_ref: [f64; 3],
    /// `a_corr[k]` of (39) [m/s²].
    pub accel_corr: [f64; 2],
    /// `u_c[k]` [m/s²].
    pub command: [f64; 3],
    /// `x̂[k]` of the state observer.
    pub estimate: [[f64; 2]; 3],
    /// `[θ̂, θ̇̂]` of the swing observer per angle, `[[θx, θ̇x], [θy, θ̇y]]`.
    pub swing_estimate: [[f64; 2]; 2],
    /// `f̂_d[k]` \[N\].
    pub disturbance: [f64; 3],
    /// `u_fb[k]`, in the drive's unit.
    pub feedback: [f64; 3],
    /// `u_ff[k]`, in the drive's unit.
    pub feedforward: [f64; 3],
    /// The command before the limit, in the drive's unit.
    pub unsaturated: [f64; 3],
    /// Zone.
    pub zone: Zone,
    /// Bit `i` set: measurement channel `i` (`x, y, l, θx, θy`) was rejected this step
    /// (non-finite, implausible or stale); the observers did not use it.
    pub rejected: u8,
    /// Each axis' drive, whose unit the commands' parts are in.
    pub drives: [DriveKind; 3],
}

impl Default for Telemetry {
    fn default() -> Self {
        Telemetry {
            reference: [[0.0; 2]; 3],
            accel_ref: [0.0; 3],
            accel_corr: [0.0; 2],
            command: [0.0; 3],
            estimate: [[0.0; 2]; 3],
            swing_estimate: [[0.0; 2]; 2],
            disturbance: [0.0; 3],
            feedback: [0.0; 3],
            feedforward: [0.0; 3],
            unsaturated: [0.0; 3],
            zone: Zone::Idle,
            rejected: 0,
            drives: [DriveKind::Voltage; 3],
        }
    }
}

const REFERENCE: [[Signal; 3]; 2] = [
    [
        Signal::new("x_ref", "m", "reference position x_rm (24)"),
        Signal::new("y_ref", "m", "reference position y_rm (24)"),
        Signal::new("l_ref", "m", "reference rope length l_rm (24)"),
    ],
    [
        Signal::new("vx_ref", "m/s", "reference velocity (24)"),
        Signal::new("vy_ref", "m/s", "reference velocity (24)"),
        Signal::new("vl_ref", "m/s", "reference hoisting velocity (24)"),
    ],
];
const ACCEL_REF: [Signal; 3] = [
    Signal::new("ax_ref", "m/s^2", "planned acceleration a_ref"),
    Signal::new("ay_ref", "m/s^2", "planned acceleration a_ref"),
    Signal::new("al_ref", "m/s^2", "planned hoisting acceleration a_ref"),
];
const ACCEL_CORR: [Signal; 2] = [
    Signal::new("ax_corr", "m/s^2", "swing-control correction a_corr (39)"),
    Signal::new("ay_corr", "m/s^2", "swing-control correction a_corr (39)"),
];
const COMMAND: [Signal; 3] = [
    Signal::new("ax_cmd", "m/s^2", "reference-model command u_c = a_ref + a_corr (24)"),
    Signal::new("ay_cmd", "m/s^2", "reference-model command u_c = a_ref + a_corr (24)"),
    Signal::new("al_cmd", "m/s^2", "reference-model command u_c (24)"),
];
const SWING_ESTIMATE: [[Signal; 2]; 2] = [
    [
        Signal::new("theta_x_hat", "rad", "swing observer estimate (29)"),
        Signal::new("theta_y_hat", "rad", "swing observer estimate (29)"),
    ],
    [
        Signal::new("omega_x_hat", "rad/s", "swing-rate estimate (29)"),
        Signal::new("omega_y_hat", "rad/s", "swing-rate estimate (29)"),
    ],
];
const ESTIMATE: [[Signal; 3]; 2] = [
    [
        Signal::new("x_hat", "m", "state observer estimate (23)"),
        Signal::new("y_hat", "m", "state observer estimate (23)"),
        Signal::new("l_hat", "m", "state observer estimate (23)"),
    ],
    [
        Signal::new("vx_hat", "m/s", "state observer estimate (23)"),
        Signal::new("vy_hat", "m/s", "state observer estimate (23)"),
        Signal::new("vl_hat", "m/s", "state observer estimate (23)"),
    ],
];
const DISTURBANCE: [Signal; 3] = [
    Signal::new("fd_x", "N", "computed load disturbance f_d (12)-(15), Table 1 units"),
    Signal::new("fd_y", "N", "computed load disturbance f_d (12)-(15), Table 1 units"),
    Signal::new("fd_l", "N", "computed load disturbance f_d (12)-(15), Table 1 units"),
];
const FEEDBACK: [[Signal; 3]; 3] = per_drive([
    Signal::new(
        "u_fb_x",
        "",
        "state feedback K(x_rm - x_hat) (22), plus u_I where the method has integral action",
    ),
    Signal::new(
        "u_fb_y",
        "",
        "state feedback K(x_rm - x_hat) (22), plus u_I where the method has integral action",
    ),
    Signal::new(
        "u_fb_l",
        "",
        "state feedback K(x_rm - x_hat) (22), plus u_I where the method has integral action",
    ),
]);
const FEEDFORWARD: [[Signal; 3]; 3] = per_drive([
    Signal::new("u_ff_x", "", "computed-torque feedforward (27)"),
    Signal::new("u_ff_y", "", "computed-torque feedforward (27)"),
    Signal::new("u_ff_l", "", "computed-torque feedforward (27)"),
]);
const UNSATURATED: [[Signal; 3]; 3] = per_drive([
    Signal::new("u_unsat_x", "", "command before the limit (22), in the drive's unit"),
    Signal::new("u_unsat_y", "", "command before the limit (22), in the drive's unit"),
    Signal::new("u_unsat_l", "", "command before the limit (22), in the drive's unit"),
]);
const REJECTED: Signal =
    Signal::new("rejected", "-", "bit mask of channels x, y, l, theta_x, theta_y the observers did not use");

impl Signals for Telemetry {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        for (j, s) in REFERENCE.iter().enumerate() {
            visit_each(f, s, self.reference.map(|r| r[j]));
        }
        visit_each(f, &ACCEL_REF, self.accel_ref);
        visit_each(f, &ACCEL_CORR, self.accel_corr);
        visit_each(f, &COMMAND, self.command);
        for (j, s) in SWING_ESTIMATE.iter().enumerate() {
            visit_each(f, s, self.swing_estimate.map(|r| r[j]));
        }
        for (j, s) in ESTIMATE.iter().enumerate() {
            visit_each(f, s, self.estimate.map(|r| r[j]));
        }
        visit_each(f, &DISTURBANCE, self.disturbance);
        visit_commands(f, &FEEDBACK, self.drives, self.feedback);
        visit_commands(f, &FEEDFORWARD, self.drives, self.feedforward);
        visit_commands(f, &UNSATURATED, self.drives, self.unsaturated);
        f(&REJECTED, Value::Int(self.rejected as i64));
    }
}
