//! Load-swing control (31)–(40) and the high-gain swing observer (29)–(30).
//!
//! The swing dynamics (31) are driven by the trolley accelerations through
//! `H_θ = [[cθx·cθy, 0], [−sθx·sθy, cθy]]` (32). Correcting the reference accelerations by
//! `a_corr = K_θ·H_θ⁻¹·θ̇` (39) makes them output strictly passive when `k_θ ≥ 1.5·|l̇|max` (43):
//! the correction acts as a virtual friction on the swing. (39) prints `θ`; the text, (41) and
//! the passivity argument use `θ̇` (reading notes §4).

/// `H_θ` of (32).
pub fn h_theta(theta: [f64; 2]) -> [[f64; 2]; 2] {
    let (sx, cx) = libm::sincos(theta[0]);
    let (sy, cy) = libm::sincos(theta[1]);
    [[cx * cy, 0.0], [-sx * sy, cy]]
}

/// The sines and cosines of a sample's swing angles, computed once for every law of the sample
/// that needs them ((12)–(14), (39), (40)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingTrig {
    /// `sin θx`, `cos θx`.
    pub x: (f64, f64),
    /// `sin θy`, `cos θy`.
    pub y: (f64, f64),
}

impl SwingTrig {
    /// Of the angles `[θx, θy]` \[rad\].
    #[inline]
    pub fn of(theta: [f64; 2]) -> Self {
        SwingTrig { x: libm::sincos(theta[0]), y: libm::sincos(theta[1]) }
    }
}

/// [`SwingTrig`] of the last sample's angles, kept so that an angle the same (bit for bit) as
/// the last sample's, as a quantised encoder gives it at rest or an axis that does not swing,
/// does not have its sine and cosine worked out again.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TrigCache {
    /// The angles `trig` is of (NaN before the first sample).
    angles: [f64; 2],
    trig: SwingTrig,
}

impl TrigCache {
    /// Nothing worked out yet.
    pub(crate) const UNSET: TrigCache = TrigCache {
        angles: [f64::NAN; 2],
        trig: SwingTrig { x: (f64::NAN, f64::NAN), y: (f64::NAN, f64::NAN) },
    };

    /// [`SwingTrig::of`] `theta`, each angle's from the last sample's where it is the same.
    #[inline(always)]
    pub(crate) fn of(&mut self, theta: [f64; 2]) -> SwingTrig {
        if theta[0].to_bits() != self.angles[0].to_bits() {
            self.trig.x = libm::sincos(theta[0]);
            self.angles[0] = theta[0];
        }
        if theta[1].to_bits() != self.angles[1].to_bits() {
            self.trig.y = libm::sincos(theta[1]);
            self.angles[1] = theta[1];
        }
        self.trig
    }
}

/// `H_θ⁻¹` of (40); defined for `|θx|, |θy| < π/2`.
pub fn h_theta_inv(theta: [f64; 2]) -> [[f64; 2]; 2] {
    h_theta_inv_of(&SwingTrig::of(theta))
}

/// [`h_theta_inv`] of angles whose sines and cosines are `t`.
#[inline]
pub fn h_theta_inv_of(t: &SwingTrig) -> [[f64; 2]; 2] {
    let ((sx, cx), (sy, cy)) = (t.x, t.y);
    let k = 1.0 / (cx * cy * cy);
    [[k * cy, 0.0], [k * sx * sy, k * cx * cy]]
}

/// `a_xy_corr = K_θ·H_θ⁻¹·θ̇` (39) [m/s²], with `swing_gain = [k_θx, k_θy]` [m/s per rad/s].
pub fn correction(swing_gain: [f64; 2], theta: [f64; 2], omega: [f64; 2]) -> [f64; 2] {
    correction_of(swing_gain, &SwingTrig::of(theta), omega)
}

/// [`correction`] at angles whose sines and cosines are `t`.
#[inline]
pub fn correction_of(swing_gain: [f64; 2], t: &SwingTrig, omega: [f64; 2]) -> [f64; 2] {
    let h = h_theta_inv_of(t);
    [
        swing_gain[0] * (h[0][0] * omega[0] + h[0][1] * omega[1]),
        swing_gain[1] * (h[1][0] * omega[0] + h[1][1] * omega[1]),
    ]
}

/// Gains `L_Oθ = [l1θ, l2θ]ᵀ` of the high-gain observer (30) from `ε`, `δ1`, `δ2`:
/// `l1θ = (δ1 + 2)/ε`, `l2θ = (ε² + δ1·ε + δ2)/(ε·Ts)`. Table 3's `[1, 25]ᵀ` at `Ts = 0.01` is
/// `ε = 1, δ1 = −1, δ2 = 0.25` (a double eigenvalue at 0.5).
pub fn high_gain(epsilon: f64, delta1: f64, delta2: f64, ts: f64) -> [f64; 2] {
    [(delta1 + 2.0) / epsilon, (epsilon * epsilon + delta1 * epsilon + delta2) / (epsilon * ts)]
}

/// One axis of the swing observer (29): `x̂θ[k+1] = A·x̂θ[k] + L·(θ[k] − C·x̂θ[k])` with
/// `A = [[1, Ts], [0, 1]]`, `C = [1, 0]`. State `[θ̂, θ̇̂]` [rad, rad/s].
#[inline]
pub fn observer_step(x: [f64; 2], measured: f64, gain: [f64; 2], ts: f64) -> [f64; 2] {
    let innovation = measured - x[0];
    [x[0] + ts * x[1] + gain[0] * innovation, x[1] + gain[1] * innovation]
}
