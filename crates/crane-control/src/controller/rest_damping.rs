//! Swing damping where the paper has none, in the dwells and at rest (the `damped` method and
//! the shapers; beyond the paper): [`RestDamping`].

use crate::reference::Reference;
use crate::swing;

use super::{bounded_correction, swing_amplitude, MIN_ROPE};

/// Swing damping where the paper has none: in a dwell and after the last move the reference
/// trolley acceleration gets the correction (39) with a gain scheduled on the rope length,
/// `k = 2ζ·√(g·l)`, which turns the swing equation (10) into `l·θ̈ + k·θ̇ + g·θ = 0` (damping
/// ratio ζ), plus a critically damped pull of the reference back to where the move ended:
///
/// ```text
/// u_c = k·H_θ⁻¹·θ̇ − ω_r²·(x_rm − x_end) − 2·ω_r·v_rm,   |u_c| ≤ a_max
/// ```
///
/// The pull is slower than the pendulum, so the trolley can move to drain the swing and still
/// comes back to the target; the next move starts from the reference wherever it is and section
/// 5's re-plan brings it to that move's target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RestDamping {
    /// ζ, the damping ratio the correction gives the pendulum \[-\]; default 0.5.
    pub zeta: f64,
    /// ω_r of the pull back to the move's end [rad/s]; default 1.5.
    pub restore: f64,
    /// Largest correction acceleration \[m/s²\] (the planner's `a_max`).
    pub accel_limit: f64,
    /// Damp in the decelerating zone too, the reference pulled back to the source's path at
    /// `restore` and never more than 5 mm off it (section 5's re-plan still brings
    /// that path exactly to the target); default off.
    pub decelerating: bool,
    /// Swing amplitude `√(θ̂² + (θ̇̂/ω)²)` below which an angle is left alone \[rad\]; default
    /// 0.1°, about one count of the rig's angle encoders: below it the estimate is mostly
    /// quantisation, and damping it only walks the trolley off its target.
    pub deadband: f64,
    /// Where the damping may take the trolleys' reference, `[[x_min, x_max], [y_min, y_max]]`
    /// \[m\]: near an end the correction brakes at `accel_limit` so that the reference stops
    /// inside (a large swing damped next to an end stop would otherwise run the trolley into the
    /// supervisor's margin); default unbounded.
    pub bounds: [[f64; 2]; 2],
}

/// How far damping in the decelerating zone may take the reference off the source's path \[m\].
pub(crate) const DECEL_DEVIATION: f64 = 0.005;

impl Default for RestDamping {
    fn default() -> Self {
        RestDamping {
            zeta: 0.5,
            restore: 1.5,
            accel_limit: 0.2,
            decelerating: false,
            deadband: 0.1f64.to_radians(),
            bounds: [[f64::NEG_INFINITY, f64::INFINITY]; 2],
        }
    }
}

/// What one step of [`RestDamping`] sees.
pub(crate) struct RestInput {
    /// At rest (a dwell, idle, a move settling) rather than decelerating.
    pub resting: bool,
    /// `x_rm[k]`.
    pub reference: Reference,
    /// The source's path (what the decelerating zone pulls back to).
    pub path: Reference,
    /// The measured rope length \[m\].
    pub rope: f64,
    /// The measured swing angles \[rad\].
    pub theta: [f64; 2],
    /// The swing observer's rates \[rad/s\].
    pub omega: [f64; 2],
    /// The sines and cosines of `theta`.
    pub trig: swing::SwingTrig,
    /// `g` [m/s²].
    pub gravity: f64,
    /// `Ts` \[s\].
    pub ts: f64,
}

impl RestDamping {
    /// Whether it acts in this step: at rest, or decelerating where [`RestDamping::decelerating`].
    pub(crate) fn acts(&self, resting: bool, decelerating: bool) -> bool {
        resting || (decelerating && self.decelerating)
    }

    /// The correction `a_corr` of x and y \[m/s²\]; `anchor` is where the reference stood when the
    /// present dwell began (set here at its first sample, cleared while decelerating).
    #[inline(always)]
    pub(crate) fn correction(&self, anchor: &mut Option<[f64; 2]>, s: &RestInput) -> [f64; 2] {
        let r = s.reference;
        // At rest: back to where the dwell began. Decelerating: back to the source's path.
        let target = if s.resting {
            let anchor = *anchor.get_or_insert([r[0][0], r[1][0]]);
            [[anchor[0], 0.0], [anchor[1], 0.0]]
        } else {
            *anchor = None;
            [s.path[0], s.path[1]]
        };
        let rope = s.rope.max(MIN_ROPE);
        let k = 2.0 * self.zeta * libm::sqrt(s.gravity * rope);
        let mut c = swing::correction_of([k; 2], &s.trig, s.omega);
        let w0 = libm::sqrt(s.gravity / rope);
        for j in 0..2 {
            let amplitude = swing_amplitude(s.theta[j], s.omega[j], w0);
            if amplitude.is_nan() || amplitude <= self.deadband {
                c[j] = 0.0;
            }
        }
        let w = self.restore;
        let mut out = [0.0; 2];
        for i in 0..2 {
            let dev = r[i][0] - target[i][0];
            if !s.resting {
                // Off the path, the damping fades out by DECEL_DEVIATION: the reference must be
                // back near the path when section 5 snaps it to the target.
                c[i] *= (1.0 - libm::fabs(dev) / DECEL_DEVIATION).max(0.0);
            }
            let pull = -w * w * dev - 2.0 * w * (r[i][1] - target[i][1]);
            out[i] = bounded_correction(c[i] + pull, r[i], self.accel_limit, self.bounds[i], s.ts);
        }
        out
    }
}
