//! The paper's tracking loop per axis: state feedback (22), the computed-torque feedforward
//! (27)–(28), the limit, and the state observer (23); and the measurement's validation before
//! any of it.

use crate::measurement::Measurement;
use crate::model::AxisModel;
use crate::reference::Reference;

use super::{AxisGains, MIN_ROPE};

/// Plausibility bounds for measurements: beyond these a value is rejected as a sensor fault.
const MAX_POSITION: f64 = 100.0;
const MAX_ANGLE: f64 = 1.2;

/// Valid measurement channels update `last_valid`; the others (non-finite, absurd, or flagged
/// stale) keep the last valid value and are reported in the returned mask.
#[inline(always)]
pub(crate) fn sanitize(m: &Measurement, last_valid: &mut [f64; 5]) -> ([f64; 5], u8) {
    let raw = m.to_array();
    let mut rejected = 0u8;
    for (i, v) in raw.iter().enumerate() {
        let ok = m.stale & (1 << i) == 0
            && v.is_finite()
            && match i {
                0 | 1 => libm::fabs(*v) <= MAX_POSITION,
                2 => *v >= MIN_ROPE && *v <= MAX_POSITION,
                _ => libm::fabs(*v) <= MAX_ANGLE,
            };
        if ok {
            last_valid[i] = *v;
        } else {
            rejected |= 1 << i;
        }
    }
    (*last_valid, rejected)
}

/// The loop's command and its parts, per axis, in the drive's unit.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Command {
    /// `u[k]` within the limit.
    pub command: [f64; 3],
    /// `u_fb[k] = K·(x_rm − x̂)`, plus `u_I` where given.
    pub feedback: [f64; 3],
    /// `u_ff[k]` (27).
    pub feedforward: [f64; 3],
    /// `u_fb + u_ff` before the limit.
    pub unsaturated: [f64; 3],
}

/// `[Φ_ff, Γ_ff, Λ_ff]` of (28) per axis, `[(1 − a1)/b1, Ts/b1, bd1/b1]`: constant for a
/// controller, so worked out once when it is built rather than at every sample.
pub(crate) fn feedforward_gains(models: &[AxisModel; 3]) -> [[f64; 3]; 3] {
    models.map(|m| [(1.0 - m.a1) / m.b1, m.ts / m.b1, m.bd1 / m.b1])
}

/// What the loop's command is made from at one sample.
pub(crate) struct LoopInput<'a> {
    /// `[Φ_ff, Γ_ff, Λ_ff]` of (28) per axis ([`feedforward_gains`]).
    pub feedforward_gains: &'a [[f64; 3]; 3],
    /// Their gains (Table 3).
    pub gains: &'a [AxisGains; 3],
    /// The command limit per drive.
    pub limit: &'a [f64; 3],
    /// The feedforward (27) is on.
    pub feedforward: bool,
    /// `x_rm[k]`.
    pub reference: &'a Reference,
    /// `x̂[k]`.
    pub estimate: &'a [[f64; 2]; 3],
    /// `u_I[k]` per axis (0 without integral action).
    pub integral: &'a [f64; 3],
    /// `u_c[k]` \[m/s²\].
    pub uc: &'a [f64; 3],
    /// `f̂_d[k]` \[N\].
    pub fd: &'a [f64; 3],
}

/// `u[k] = sat(K·(x_rm[k] − x̂[k]) + u_I[k] + u_ff[k])` (22) with
/// `u_ff = Φ_ff·x_rm + Γ_ff·u_c + Λ_ff·f̂_d` (27)–(28); a non-finite command is 0.
#[inline(always)]
pub(crate) fn command(s: &LoopInput) -> Command {
    let mut out = Command::default();
    for i in 0..3 {
        let k = s.gains[i].feedback;
        let (xrm, xh) = (s.reference[i], s.estimate[i]);
        out.feedback[i] = k[0] * (xrm[0] - xh[0]) + k[1] * (xrm[1] - xh[1]) + s.integral[i];
        if s.feedforward {
            // (27)–(28): Φ_ff·x_rm + Γ_ff·u_c + Λ_ff·f̂_d.
            let [phi, gamma, lambda] = s.feedforward_gains[i];
            out.feedforward[i] = phi * xrm[1] + gamma * s.uc[i] + lambda * s.fd[i];
        }
        out.unsaturated[i] = out.feedback[i] + out.feedforward[i];
        let lim = s.limit[i];
        out.command[i] =
            if out.unsaturated[i].is_finite() { out.unsaturated[i].clamp(-lim, lim) } else { 0.0 };
    }
    out
}

/// The observer (23), `x̂[k+1] = A·x̂[k] + B·u[k] + W_d·f̂_d[k] + L·(y[k] − C·x̂[k])`, driven by
/// the applied command `u`; a rejected channel (bit `i` of `rejected`) brings no innovation, and
/// a state that is not finite restarts at the measurement.
#[inline(always)]
pub(crate) fn observe(
    models: &[AxisModel; 3],
    gains: &[AxisGains; 3],
    estimate: &mut [[f64; 2]; 3],
    y: &[f64; 5],
    rejected: u8,
    u: &[f64; 3],
    fd: &[f64; 3],
) {
    for i in 0..3 {
        let m = &models[i];
        let l = gains[i].observer;
        let xh = estimate[i];
        let innovation = if rejected & (1 << i) == 0 { y[i] - xh[0] } else { 0.0 };
        let next = m.step(xh, u[i], fd[i]);
        let next = [next[0] + l[0] * innovation, next[1] + l[1] * innovation];
        estimate[i] = if crate::all_finite(next) { next } else { [y[i], 0.0] };
    }
}
