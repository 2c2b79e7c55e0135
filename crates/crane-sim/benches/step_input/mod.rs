//! The inputs of one controller step as the benchmark `realtime` and the example `step_count`
//! feed it, shared so that the time and the instruction count are of the same step: at rest at
//! the fast experiment's start, the references accelerating, the load swinging slowly.

use crane_control::{Measurement, ReferenceCommand, Zone};

/// The reference command of every step.
pub const COMMAND: ReferenceCommand = ReferenceCommand {
    accel: [0.075, 0.075, -0.1],
    zone: Zone::Accelerating,
    swing_control: [true; 2],
    reset: None,
    arrival_in: None,
    unsuppressed: false,
};

/// The measurement of step `k` (1 ms apart: the trolley creeping, θx oscillating).
pub fn measurement(k: u32) -> Measurement {
    let t = k as f64 * 1e-3;
    Measurement { x: 0.05 + 1e-3 * t, y: 0.05, l: 0.2, theta_x: 0.01 * t.sin(), theta_y: -0.01, stale: 0 }
}
