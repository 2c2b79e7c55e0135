//! Integral action on the measured position error (beyond the paper): [`IntegralAction`].

use super::ControllerConfig;

/// Integral action on the measured error `e = x_rm − y` of each axis, added to the feedback of
/// (22):
///
/// ```text
/// u_I[k+1] = clamp(u_I[k] + Ts·k1·ω_I·e[k], ±share·u_max),   ω_I = ratio·√(k1·F_u/(M + m))
/// ```
///
/// `√(k1·F_u/(M + m))` is the position loop's natural frequency, so the integrator stays below the
/// loop on any crane; `ratio` is scaled down by the loop's damping ratio with the load,
/// `ζ = (k2·F_u + B)/(2·ω_n·(M + m))`, where that is below 1 (a hoist whose load outweighs what
/// its gains were designed for hunts otherwise).
///
/// It removes what the model does not know at rest: Coulomb friction other than (15)'s, viscous
/// damping other than Table 1's (which leaves the trolley lagging when friction catches it), a
/// constant wind. It acts on the measurement, not on the estimate `x̂`, because the observer (23)
/// is biased by the same unknown force. It runs while the axis' reference is nearly at rest
/// (`|v_rm| < speed`: the end of the decelerating zone and the dwells) and starts from zero with
/// every move, whose friction has the other sign; a load other than believed is
/// [`super::MassEstimate`]'s (a hoist integrator that kept what static friction left it at rest
/// held a heavy load up when it had to lower). It holds still while the command saturates in the
/// direction it would grow (anti-windup), in a stop, and while its encoder is rejected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegralAction {
    /// `ω_I` over the position loop's natural frequency \[-\]; default 0.5.
    pub ratio: f64,
    /// Largest `|u_I|` as a share of the command limit \[-\]; default 0.25 (6 V on the rig: four
    /// times its largest Coulomb friction).
    pub share: f64,
    /// Reference speed below which an axis' integrator runs \[m/s\]; default 0.1.
    pub speed: f64,
}

impl Default for IntegralAction {
    fn default() -> Self {
        IntegralAction { ratio: 0.5, share: 0.25, speed: 0.1 }
    }
}

/// What one update of [`IntegralAction`] sees of an axis.
pub(crate) struct IntegralInput {
    /// `x_rm` of the axis, `[position, velocity]` [m, m/s].
    pub reference: [f64; 2],
    /// The measured position \[m\].
    pub measured: f64,
    /// The command applied this step, in the drive's unit.
    pub command: f64,
    /// The drive's command limit.
    pub limit: f64,
    /// The integrator holds (a stop, a rejected encoder).
    pub hold: bool,
}

impl IntegralAction {
    /// `k1·ω_I·Ts` per axis of `config` [command per m of error and sample], 0 where `k1 ≤ 0`.
    pub(crate) fn gains(&self, config: &ControllerConfig) -> [f64; 3] {
        let p = &config.params;
        core::array::from_fn(|i| {
            let a = [&p.x, &p.y, &p.l][i];
            let k1 = config.gains[i].feedback[0];
            let moving = a.effective_mass() + p.load_mass;
            let w2 = k1 * a.force_per_volt() / moving;
            // The loop's damping ratio with the load: a lightly damped loop (a hoist whose load
            // outweighs its drum, designed for the drum) gets a slower integrator, or it hunts.
            let zeta = (config.gains[i].feedback[1] * a.force_per_volt() + a.effective_damping())
                / (2.0 * libm::sqrt(w2) * moving);
            if w2 > 0.0 && w2.is_finite() && zeta > 0.0 {
                k1 * self.ratio * zeta.min(1.0) * libm::sqrt(w2) * config.ts
            } else {
                0.0
            }
        })
    }

    /// `u_I[k+1]` of one axis from `u_I[k] = state` with the gain `gain` of [`IntegralAction::gains`].
    #[inline(always)]
    pub(crate) fn next(&self, state: f64, gain: f64, input: &IntegralInput) -> f64 {
        let lim = self.share * input.limit;
        let running = libm::fabs(input.reference[1]) < self.speed;
        let e = input.reference[0] - input.measured;
        let grow = gain * e;
        let saturated =
            (input.command >= input.limit && grow > 0.0) || (input.command <= -input.limit && grow < 0.0);
        let next = if !running {
            0.0
        } else if saturated || input.hold {
            state
        } else {
            (state + grow).clamp(-lim, lim)
        };
        if next.is_finite() {
            next
        } else {
            0.0
        }
    }
}
