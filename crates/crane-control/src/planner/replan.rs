//! The real-time re-planning of the decelerating zone (section 5, Steps 1–3, Fig. 6).

use super::lspb::Lspb;
use super::plan::{within, Limits, MAX_MOVE_TIME};

/// The decelerating zone as re-planned.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Replan {
    /// Deviated reference positions `[x_rd, y_rd]` at `t_f − t_b` \[m\].
    pub deviated: [f64; 2],
    /// Correction velocities `[v_xrc, v_yrc]` [m/s].
    pub velocity: [f64; 2],
    /// Correction accelerations `[a_xrc, a_yrc]` [m/s²].
    pub accel: [f64; 2],
    /// Samples in the zone as planned (`t_b/Ts`).
    pub nominal_samples: u32,
    /// Samples in the zone as re-planned.
    pub samples: u32,
    /// Extended because a correction velocity exceeded `v_max`.
    pub velocity_limited: bool,
    /// Extended because a correction acceleration exceeded `a_max`.
    pub accel_limited: bool,
    /// Flowchart blocks executed (≤ [`super::MAX_REPLAN_CYCLES`]).
    pub cycles: u32,
    /// The hoisting LSPB of the zone.
    pub hoist: Lspb,
}

impl Replan {
    /// True when the zone was lengthened.
    pub fn extended(&self) -> bool {
        self.samples > self.nominal_samples
    }
}

/// Smallest `n ≥ 1` with `2|Δ|/((n+1)·Ts) ≤ v_max`.
fn samples_for_velocity(delta: f64, v_max: f64, ts: f64) -> f64 {
    let n = libm::ceil(2.0 * libm::fabs(delta) / (v_max * ts) - 1.0 - 1e-9).max(1.0);
    // Guard against rounding at the boundary.
    if !within(2.0 * delta / ((n + 1.0) * ts), v_max) {
        n + 1.0
    } else {
        n
    }
}

/// Smallest `n ≥ 1` with `2|Δ|/((n+1)·n·Ts²) ≤ a_max`.
fn samples_for_accel(delta: f64, a_max: f64, ts: f64) -> f64 {
    let c = 2.0 * libm::fabs(delta) / (a_max * ts * ts);
    let n = libm::ceil((-1.0 + libm::sqrt(1.0 + 4.0 * c)) / 2.0 - 1e-9).max(1.0);
    if !within(2.0 * delta / ((n + 1.0) * n * ts * ts), a_max) {
        n + 1.0
    } else {
        n
    }
}

/// Re-plans the decelerating zone (Steps 1–3, Fig. 6) from the deviated reference `x_rd`.
///
/// `rope = [l_ref at t_f − t_b, set-down length]`, `hoist_blend` the blend of the lowering LSPB.
pub fn replan(
    deviated: [f64; 2],
    target: [f64; 2],
    nominal_samples: u32,
    rope: [f64; 2],
    hoist_blend: f64,
    limits: &Limits,
    ts: f64,
) -> Replan {
    let max_samples = MAX_MOVE_TIME / ts;
    let delta = [target[0] - deviated[0], target[1] - deviated[1]];
    let velocity_of = |n: f64| [2.0 * delta[0] / ((n + 1.0) * ts), 2.0 * delta[1] / ((n + 1.0) * ts)];
    // Step 1: correction velocities over the nominal zone.
    let mut cycles = 1;
    let mut n = nominal_samples.max(1) as f64;
    let mut v = velocity_of(n);
    let mut hoist_flag = false;
    let mut velocity_limited = false;
    let mut accel_limited = false;
    // Fig. 6a: either above v_max → new zone from v_max, the longer axis wins.
    cycles += 1;
    if !within(v[0], limits.v_max) || !within(v[1], limits.v_max) {
        let nv = samples_for_velocity(delta[0], limits.v_max, ts).max(samples_for_velocity(
            delta[1],
            limits.v_max,
            ts,
        ));
        n = n.max(nv).min(max_samples);
        v = velocity_of(n);
        hoist_flag = true;
        velocity_limited = true;
        cycles += 1;
    }
    // Step 2 (Fig. 6b): correction accelerations; either above a_max → the smallest zone that
    // keeps both limits (velocity stays within v_max as the zone only grows).
    let accel_of = |n: f64, v: [f64; 2]| [-v[0] / (n * ts), -v[1] / (n * ts)];
    let mut a = accel_of(n, v);
    cycles += 1;
    if !within(a[0], limits.a_max) || !within(a[1], limits.a_max) {
        let na =
            samples_for_accel(delta[0], limits.a_max, ts).max(samples_for_accel(delta[1], limits.a_max, ts));
        n = n.max(na).min(max_samples);
        v = velocity_of(n);
        a = accel_of(n, v);
        hoist_flag = true;
        accel_limited = true;
        cycles += 1;
    }
    // Second check of the accelerations, then the hoisting flag.
    cycles += 2;
    let zone = n * ts;
    if hoist_flag {
        // The hoisting trajectory follows the new zone: same blend, lower speed.
        cycles += 1;
    }
    let hoist = Lspb { start: rope[0], end: rope[1], blend: hoist_blend.min(zone / 2.0), duration: zone };
    // Step 3: the caller resets the reference model to [x_rd, v_rc].
    cycles += 1;
    Replan {
        deviated,
        velocity: v,
        accel: a,
        nominal_samples,
        samples: n as u32,
        velocity_limited,
        accel_limited,
        cycles,
        hoist,
    }
}
