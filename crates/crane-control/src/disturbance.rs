//! The computed load disturbance `f̂_d` of (12)–(15), in force units \[N\].
//!
//! (12)–(14) are the load terms of (1)–(3) with the swing accelerations eliminated by (10)–(11),
//! divided here by `r_g·R_p` (reading notes §2); (15) is the Coulomb friction, `α1` when moving
//! forward and `−α2` backward. Only swing angles and rates enter, never swing accelerations,
//! which is why the controller can compute it from the encoders and the swing observer.

use crane_model::dynamics::Coefficients;

use crate::swing::SwingTrig;

/// Inputs of (12)–(15) at one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DisturbanceInput {
    /// Axis accelerations `[ẍ, ÿ, l̈]` [m/s²] (the controller uses the commanded `u_c`).
    pub accel: [f64; 3],
    /// Axis velocities used for the sign of friction (15) [m/s].
    pub velocity: [f64; 3],
    /// Rope length `l` \[m\].
    pub rope: f64,
    /// Swing angles `[θx, θy]` \[rad\].
    pub theta: [f64; 2],
    /// Swing rates `[θ̇x, θ̇y]` [rad/s].
    pub omega: [f64; 2],
}

/// Coulomb friction (15) in force units for velocity `v` on axis `i` \[N\].
#[inline]
pub fn coulomb(c: &Coefficients, i: usize, v: f64) -> f64 {
    if v > 0.0 {
        c.coulomb_pos[i]
    } else if v < 0.0 {
        -c.coulomb_neg[i]
    } else {
        0.0
    }
}

/// The load's mass that the hoist's drive holds beyond its model \[kg\]: the hoist's equation (9)
/// with (14) at small angles leaves `F_u·u − B·l̇ − f_c − M·l̈ = −m·(g − l̈)`, so
/// `m = −(F_u·u − B·l̇ − f_c − M·l̈)/(g − l̈)`, with `drive = [F_u, B, M]` the hoist's force per
/// volt, damping and mass, `u` the command held over the sample, `v` and `a` the hoisting speed
/// and acceleration, and `friction` the Coulomb force `f_c` counted (0 where it is unknown). The
/// one formula behind [`crate::controller::MassEstimate`] and the supervisor's weighing of the
/// load for the open-loop hoist.
#[inline(always)]
pub(crate) fn hoist_load(drive: [f64; 3], gravity: f64, u: f64, v: f64, a: f64, friction: f64) -> f64 {
    let [force_per_volt, damping, mass] = drive;
    -(force_per_volt * u - damping * v - friction - mass * a) / (gravity - a)
}

/// The load terms of (12)–(14) without friction \[N\].
pub fn load_terms(c: &Coefficients, d: &DisturbanceInput) -> [f64; 3] {
    load_terms_of(c, d, &SwingTrig::of(d.theta))
}

/// [`load_terms`] with the sines and cosines of `d.theta` given.
#[inline]
pub fn load_terms_of(c: &Coefficients, d: &DisturbanceInput, t: &SwingTrig) -> [f64; 3] {
    let m = c.load_mass;
    let g = c.gravity;
    let l = d.rope;
    let ((sx, cx), (sy, cy)) = (t.x, t.y);
    let [ax, ay, al] = d.accel;
    let (wx2, wy2) = (d.omega[0] * d.omega[0], d.omega[1] * d.omega[1]);
    [
        // (12)
        m * sx * sx * cy * cy * ax + m * sx * sy * cy * ay + m * sx * cy * al
            - m * l * sx * cy * cy * cy * wx2
            - m * l * sx * cy * wy2
            - m * g * sx * cx * cy * cy,
        // (13)
        m * sy * sy * ay + m * cy * sx * sy * ax + m * sy * al
            - m * l * sy * cy * cy * wx2
            - m * l * sy * wy2
            - m * g * cy * cx * sy,
        // (14)
        m * al + m * sx * cy * ax + m * sy * ay - m * l * cy * cy * wx2 - m * l * wy2 - m * g * cx * cy,
    ]
}

/// `f̂_d` of (12)–(15): load terms plus Coulomb friction \[N\].
pub fn disturbance(c: &Coefficients, d: &DisturbanceInput) -> [f64; 3] {
    with_friction(c, load_terms(c, d), d.velocity)
}

/// `f̂_d` of (12)–(15) from its load terms `load` (12)–(14) \[N\] and the velocities that sign
/// the friction (15) [m/s], for a caller that needs the load terms too.
#[inline]
pub(crate) fn with_friction(c: &Coefficients, load: [f64; 3], velocity: [f64; 3]) -> [f64; 3] {
    let mut f = load;
    for (i, fi) in f.iter_mut().enumerate() {
        *fi += coulomb(c, i, velocity[i]);
    }
    f
}
