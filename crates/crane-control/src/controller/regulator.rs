//! Swing regulation about a shaped path in every zone but a stop (the `zvd-damped` method;
//! beyond the paper): [`SwingRegulator`], its state [`RegulatorState`], and the seam through
//! which a layer that plans replaces its law ([`CorrectionPlanner`], `zvd-mpc`).

use crane_model::dynamics::Coefficients;

use crate::disturbance::coulomb;
use crate::measurement::Measurement;
use crate::reference::{Reference, ReferenceCommand, ReferenceModel};
use crate::signals::{Signal, Signals, Value};

use super::{bounded_correction, swing_amplitude, MIN_ROPE};

/// State feedback on what departs from a shaped path: the reference's offset `d = x_rm − x_path`
/// from the source's path and the swing's offset `φ = θ − θ_nom` from the swing the path itself
/// gives the nominal pendulum, in every zone but a stop (beyond the paper).
///
/// The source's path is swing-free on the nominal pendulum (a shaper, [`crate::shaper`]), so
/// what swings beyond `θ_nom` is a start swing, a gust, or the trolley not following: the
/// regulator drives that to rest while it pulls the reference back onto the path. Per trolley
/// axis, with the correction `a` added to the reference-model command (24):
///
/// ```text
/// d̈ = a,   l·φ̈ = −a − g·φ                                   (10), small angles, l̇ = 0
/// a = −(k1·d + k2·ḋ + k3·φ + k4·φ̇),   |a| ≤ accel_limit
/// ```
///
/// The gains place the closed loop's poles at `s² + 2ζ_s·ω_s·s + ω_s²` (the swing) and
/// `s² + 2ζ_t·ω_t·s + ω_t²` (the offset), `ω₀ = √(g/l)`, `ω_s = swing_ratio·ω₀`,
/// `ω_t = trolley_ratio·ω₀`, rescheduled
/// every sample on the measured rope: with `c3 s³ + c2 s² + c1 s + c0` their product,
/// `k1 = c0·l/g`, `k2 = c1·l/g`, `k3 = g + l·(k1 − c2)`, `k4 = l·(k2 − c3)` (the characteristic
/// polynomial of the loop above is `s⁴ + (k2 − k4/l)s³ + (k1 + (g − k3)/l)s² + (g·k2/l)s +
/// g·k1/l`). The nominal swing integrates `l·θ̈_nom + 2·l̇·θ̇_nom + g·θ_nom = −a_ref` on the
/// measured rope and the reference's hoisting speed.
///
/// The offset survives the source's resets (a shaped path ends exactly on the target, where the
/// source snaps it), so the trolley arrives where the swing lets it and the regulator then
/// brings both to rest on the target. Why each default is what it is, with the runs that chose
/// it: `docs/design-notes.md`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingRegulator {
    /// ω_s/ω₀ of the swing's closed-loop poles \[-\]; default 1 (the pendulum's own frequency).
    pub swing_ratio: f64,
    /// ζ_s of the swing's closed-loop poles \[-\]; default 0.5.
    pub swing_zeta: f64,
    /// ω_t/ω₀ of the offset's closed-loop poles \[-\]; default 1.
    pub trolley_ratio: f64,
    /// ζ_t of the offset's closed-loop poles \[-\]; default 1.
    pub trolley_zeta: f64,
    /// Largest `|a|` \[m/s²\]; default 0.4. `zvd-damped` takes twice the planner's `a_max`: the
    /// path keeps within `a_max` by itself, the correction only takes out what it did not plan.
    pub accel_limit: f64,
    /// Swing offset amplitude `A = √(φ² + (φ̇/ω₀)²)` below which the swing terms are left out
    /// where the path stands or is about to \[rad\]; default 0.15°, under two counts of the rig's
    /// angle encoders (as [`super::RestDamping::deadband`]: below it the estimate is mostly
    /// quantisation, and the offset `d = −k3·φ/k1` it would hold walks the trolley off its
    /// target). Above it the swing terms act on the excess, `(φ, φ̇)·(1 − deadband/A)`, so the
    /// correction rises from zero at the deadband instead of kicking the reference off a target
    /// the trolley has reached.
    pub deadband: f64,
    /// The deadband of the swing offset in the accelerating and constant-velocity zones \[rad\];
    /// default 0: on the way there is no target for the offset it would hold to walk the trolley
    /// off, and a residual swing below [`SwingRegulator::deadband`] would ride on the path's own.
    pub travel_deadband: f64,
    /// Time constant of the angle encoders' offset, learnt at rest as the mean measured angle \[s\];
    /// default 2 (over a pendulum period: the swing averages out). At rest the load hangs
    /// straight down on average, and the offset an encoder shows there (half a count on the rig)
    /// would otherwise hold the trolley `−k3·φ/k1` off its target; a steady wind's angle is
    /// learnt the same way, so the trolley stays on the target.
    pub bias_time: f64,
    /// Bandwidth of the regulator's own swing observer over `ω₀` \[-\]; default 2. It runs the
    /// pendulum `l·θ̈ + 2·l̇·θ̇ + g·θ = −u_c` on the reference model's command and corrects it by
    /// the angle encoder with error poles at `s² + 2·0.7·ω_o·s + ω_o²`: a rate far less noisy than
    /// the high-gain observer's (30), whose `θ̇̂` carries the encoder's quantisation and would
    /// keep the deadband open at rest.
    pub observer_ratio: f64,
    /// The band of reference speed in which the trolleys' Coulomb friction (15) in `f̂_d` does not
    /// follow the sign of `v_rm` \[m/s\]; default 0.005. (15) switches with that sign, and the
    /// regulator's small corrections turn `v_rm` over by micrometres per second: each turn would
    /// kick the trolley with twice its friction and swing the load. While the path moves, the
    /// friction takes the path's sign unless the reference runs against it faster than the band.
    /// Once the path stands it takes the sign of `v_rm/band + e/friction_error`, `e = x_rm − x̂`
    /// the position error, in proportion to it below 1: see [`SwingRegulator::friction_error`].
    pub friction_speed: f64,
    /// The position error `e = x_rm − x̂` at which the Coulomb friction in `f̂_d` reaches its
    /// full value in the error's direction once the path stands \[m\]; default 0.01 mm, under a
    /// count of the rig's encoder (in effect the error's sign). A trolley that static friction
    /// holds off a reference at rest is then pushed by the model's friction plus the loop's
    /// feedback, not by the feedback and the integrator alone, which would wind up to break it
    /// away and let it overshoot.
    pub friction_error: f64,
    /// Where the regulated reference may go, `[[x_min, x_max], [y_min, y_max]]` \[m\]: near an
    /// end the correction brakes at `accel_limit` so that the reference stops inside, as
    /// [`super::RestDamping::bounds`]; default unbounded.
    pub bounds: [[f64; 2]; 2],
}

impl Default for SwingRegulator {
    fn default() -> Self {
        SwingRegulator {
            swing_ratio: 1.0,
            swing_zeta: 0.5,
            trolley_ratio: 1.0,
            trolley_zeta: 1.0,
            accel_limit: 0.4,
            deadband: 0.15f64.to_radians(),
            travel_deadband: 0.0,
            bias_time: 2.0,
            observer_ratio: 2.0,
            friction_speed: 0.005,
            friction_error: 1e-5,
            bounds: [[f64::NEG_INFINITY, f64::INFINITY]; 2],
        }
    }
}

/// The state of [`SwingRegulator`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RegulatorState {
    /// `[θ_nom, θ̇_nom]` of x and y, the nominal pendulum's swing on the source's path
    /// [rad, rad/s].
    pub nominal_swing: [[f64; 2]; 2],
    /// The angle encoders' offset as [`SwingRegulator::bias_time`] learns it \[rad\].
    pub angle_bias: [f64; 2],
    /// `[θ̃, θ̇̃]` of x and y, the regulator's swing observer ([`SwingRegulator::observer_ratio`])
    /// [rad, rad/s].
    pub swing_model: [[f64; 2]; 2],
}

impl RegulatorState {
    /// What the regulator feeds back on each trolley axis before its deadband, `[d, ḋ, φ, φ̇]`
    /// [m, m/s, rad, rad/s], for a reference `r` and the source's path `p`.
    #[inline(always)]
    pub fn offsets(&self, r: &Reference, p: &Reference) -> [[f64; 4]; 2] {
        core::array::from_fn(|i| {
            let (o, n) = (self.swing_model[i], self.nominal_swing[i]);
            [r[i][0] - p[i][0], r[i][1] - p[i][1], o[0] - n[0], o[1] - n[1]]
        })
    }
}

/// A layer above [`SwingRegulator`] that plans its correction instead of its pole-placement law
/// (`zvd-mpc`), composed into the controller ([`super::Controller::with_planner`]).
///
/// Each step, before anything else, the controller hands the planner the regulator's state as it
/// stands (the offsets `[d, ḋ, φ, φ̇]` of x and y, [`RegulatorState::offsets`]), the measurement
/// and the source's command; a planned correction `Some([a_x, a_y])` \[m/s²\] replaces the law's
/// for this step, still within the regulator's `accel_limit` and bounds, and ignored in a stop.
/// The planner's own signals follow the controller's in the log.
pub trait CorrectionPlanner: Signals {
    /// Whether it plans at all; `false` (the regulator's own law alone) leaves the call out.
    const PLANS: bool = true;
    /// The correction of this step, or `None` for the regulator's own law.
    fn plan(&mut self, step: &PlanStep) -> Option<[f64; 2]>;
    /// Forgets what it planned (the controller restarts).
    fn reset(&mut self) {}
}

/// What a [`CorrectionPlanner`] sees at the start of a step.
pub struct PlanStep<'a> {
    /// The regulator's offsets `[d, ḋ, φ, φ̇]` of x and y, computed on demand (a planner that
    /// does not plan this step need not pay for them).
    pub offsets: &'a dyn Fn() -> [[f64; 4]; 2],
    /// The step's measurement.
    pub measurement: &'a Measurement,
    /// The source's command of the step.
    pub command: &'a ReferenceCommand,
}

/// The regulator's own law alone: no planner.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OwnLaw;

impl CorrectionPlanner for OwnLaw {
    const PLANS: bool = false;
    #[inline(always)]
    fn plan(&mut self, _step: &PlanStep) -> Option<[f64; 2]> {
        None
    }
}

impl Signals for OwnLaw {
    fn visit(&self, _f: &mut dyn FnMut(&Signal, Value)) {}
}

/// What one step of [`SwingRegulator`] sees.
pub(crate) struct RegulatorInput<'a> {
    /// The step is part of a stop (zone `stopping`).
    pub stopping: bool,
    /// The path accelerates or coasts (accelerating, constant-velocity zones).
    pub travelling: bool,
    /// At rest on the path (a dwell, idle, a move settling).
    pub resting: bool,
    /// The measured rope length \[m\].
    pub rope: f64,
    /// The measured swing angles \[rad\].
    pub theta: [f64; 2],
    /// Bits 3 and 4: the angle encoders rejected this step.
    pub rejected: u8,
    /// The source's accelerations `a_ref` \[m/s²\].
    pub accel_ref: &'a [f64; 3],
    /// A planned correction in place of the law's \[m/s²\].
    pub planned: Option<[f64; 2]>,
    /// `g` [m/s²].
    pub gravity: f64,
    /// `Ts` \[s\].
    pub ts: f64,
    /// What follows from the rope and `g` alone, for this step's rope ([`RopeTerms::update`]).
    pub terms: &'a RopeTerms,
}

/// The terms of [`SwingRegulator`]'s law that depend on the rope length and `g` alone: `ω₀`,
/// the gains, the swing observer's gain. The rope changes only while the hoist moves (and the
/// encoder's count with it), so they are worked out again only when the rope or `g` differs
/// from the last step's; the values are those of the same formulas at every step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RopeTerms {
    /// The rope \[m\] and `g` [m/s²] they are for (NaN before the first step).
    key: [f64; 2],
    /// `ω₀ = √(g/l)` [rad/s].
    w0: f64,
    /// `[k1, k2, k3, k4]` ([`SwingRegulator::gains`]).
    gains: [f64; 4],
    /// The regulator's swing observer's gain ([`SwingRegulator::observer_ratio`]).
    observer: [f64; 2],
}

impl RopeTerms {
    /// None worked out yet.
    pub(crate) const UNSET: RopeTerms =
        RopeTerms { key: [f64::NAN; 2], w0: f64::NAN, gains: [f64::NAN; 4], observer: [f64::NAN; 2] };

    /// The terms of `reg` for the rope `rope` (at least [`MIN_ROPE`]) under gravity `g`, worked
    /// out again where either differs (bit for bit) from the last.
    #[inline(always)]
    pub(crate) fn update(&mut self, reg: &SwingRegulator, rope: f64, g: f64) {
        let rope = rope.max(MIN_ROPE);
        if rope.to_bits() == self.key[0].to_bits() && g.to_bits() == self.key[1].to_bits() {
            return;
        }
        let w0 = libm::sqrt(g / rope);
        let wo = reg.observer_ratio * w0;
        *self = RopeTerms {
            key: [rope, g],
            w0,
            gains: reg.gains_at(rope, g, w0),
            observer: [2.0 * 0.7 * wo, wo * wo - g / rope],
        };
    }
}

impl SwingRegulator {
    /// `[k1, k2, k3, k4]` on a rope of `rope` \[m\] under gravity `g` [m/s²]: [m/s² per m, per
    /// m/s, per rad, per rad/s].
    #[inline(always)]
    pub fn gains(&self, rope: f64, g: f64) -> [f64; 4] {
        self.gains_at(rope, g, libm::sqrt(g / rope))
    }

    /// [`SwingRegulator::gains`] with the pendulum's `ω₀ = √(g/l)` given.
    #[inline(always)]
    fn gains_at(&self, rope: f64, g: f64, w0: f64) -> [f64; 4] {
        let wt = self.trolley_ratio * w0;
        let ws = self.swing_ratio * w0;
        let (a1, a0) = (2.0 * self.swing_zeta * ws, ws * ws);
        let (b1, b0) = (2.0 * self.trolley_zeta * wt, wt * wt);
        // (s² + a1·s + a0)(s² + b1·s + b0)
        let c3 = a1 + b1;
        let c2 = a0 + b0 + a1 * b1;
        let c1 = a1 * b0 + a0 * b1;
        let c0 = a0 * b0;
        let k1 = c0 * rope / g;
        let k2 = c1 * rope / g;
        [k1, k2, g + rope * (k1 - c2), rope * (k2 - c3)]
    }

    /// The reference a source's reset `reset` (Step 3 of section 5, a shaper's snap) leaves when
    /// the trolleys' offset `r − p` from the path `p` survives it.
    pub(crate) fn carry_offset(reset: Reference, r: &Reference, p: &Reference) -> Reference {
        let mut to = reset;
        for i in 0..2 {
            to[i] = [reset[i][0] + r[i][0] - p[i][0], reset[i][1] + r[i][1] - p[i][1]];
        }
        to
    }

    /// One step: the correction `a_corr` of x and y \[m/s²\] for the reference `reference`, then
    /// the regulator's swing observer and nominal swing one sample on. In a stop the correction
    /// is 0 and the path follows the braked reference: a path still moving would carry the
    /// friction feedforward's sign on at rest and, behind an encoder that froze unnoticed, creep
    /// the trolley off.
    #[inline(always)]
    pub(crate) fn step(
        &self,
        st: &mut RegulatorState,
        reference: &Reference,
        path: &mut ReferenceModel,
        s: &RegulatorInput<'_>,
    ) -> [f64; 2] {
        let rope = s.rope.max(MIN_ROPE);
        let g = s.gravity;
        let hoisting = reference[2][1];
        let w0 = s.terms.w0;
        let mut accel_corr = [0.0; 2];
        if s.stopping {
            path.reset(*reference);
        } else {
            let k = s.terms.gains;
            let db = if s.travelling { self.travel_deadband } else { self.deadband };
            for (i, mut z) in st.offsets(reference, &path.state()).into_iter().enumerate() {
                if db == 0.0 {
                    // No deadband (on the way): the swing terms are left out only where the
                    // amplitude is 0 or NaN, and the excess is exactly 1; so the same values
                    // without the root and the division, from the amplitude's square.
                    let rate = z[3] / w0;
                    let square = z[2] * z[2] + rate * rate;
                    if square.is_nan() || square <= 0.0 {
                        (z[2], z[3]) = (0.0, 0.0);
                    }
                } else {
                    let amplitude = swing_amplitude(z[2], z[3], w0);
                    if amplitude.is_nan() || amplitude <= db {
                        (z[2], z[3]) = (0.0, 0.0);
                    } else {
                        // The excess over the deadband.
                        let excess = 1.0 - db / amplitude;
                        (z[2], z[3]) = (z[2] * excess, z[3] * excess);
                    }
                }
                let a = match s.planned {
                    Some(e) => e[i],
                    None => -(k[0] * z[0] + k[1] * z[1] + k[2] * z[2] + k[3] * z[3]),
                };
                accel_corr[i] = bounded_correction(a, reference[i], self.accel_limit, self.bounds[i], s.ts);
            }
        }
        let pendulum = Pendulum { rope, hoisting, gravity: g, ts: s.ts };
        // The regulator's swing observer on the command u_c = a_ref + a (semi-implicit Euler).
        let gain = s.terms.observer;
        for i in 0..2 {
            let x = st.swing_model[i];
            let nu =
                if s.rejected & (1 << (3 + i)) == 0 { s.theta[i] - st.angle_bias[i] - x[0] } else { 0.0 };
            let next = pendulum.step(x, s.accel_ref[i] + accel_corr[i], [gain[0] * nu, gain[1] * nu]);
            st.swing_model[i] = if crate::all_finite(next) { next } else { [s.theta[i], 0.0] };
        }
        // The nominal pendulum on the path: l·θ̈ + 2·l̇·θ̇ + g·θ = −a_ref (semi-implicit Euler);
        // at rest on the path, where the shaper has left it still, none.
        for i in 0..2 {
            if s.resting {
                st.nominal_swing[i] = [0.0; 2];
                let b = &mut st.angle_bias[i];
                let next = *b + (s.theta[i] - *b) * (s.ts / self.bias_time.max(s.ts));
                if next.is_finite() {
                    *b = next;
                }
                continue;
            }
            let next = pendulum.step(st.nominal_swing[i], s.accel_ref[i], [0.0; 2]);
            st.nominal_swing[i] = if crate::all_finite(next) { next } else { [0.0; 2] };
        }
        accel_corr
    }

    /// Replaces the trolleys' Coulomb friction (15) in `f̂_d` (`fd`, signed by `v_rm`) by the
    /// regulator's ([`SwingRegulator::friction_speed`], [`SwingRegulator::friction_error`]),
    /// for the reference `xrm`, the path `path` and the observer's estimate `estimate`; in a stop
    /// the position error does not count (behind an encoder that froze unnoticed, it would push
    /// the trolley off at a creep).
    #[inline(always)]
    pub(crate) fn friction(
        &self,
        c: &Coefficients,
        fd: &mut [f64; 3],
        xrm: &Reference,
        path: &Reference,
        estimate: &[[f64; 2]; 3],
        stopping: bool,
    ) {
        for (i, f) in fd.iter_mut().enumerate().take(2) {
            let e = xrm[i][0] - estimate[i][0];
            let window = if stopping { 0.0 } else { self.friction_error };
            let at_rest = RestFriction { band: self.friction_speed, error: e, window };
            *f += regulated_friction(c, i, xrm[i][1], path[i][1], &at_rest) - coulomb(c, i, xrm[i][1]);
        }
    }
}

/// The small-angle pendulum `l·θ̈ + 2·l̇·θ̇ + g·θ = −a` of [`SwingRegulator`]'s nominal swing and
/// observer, one sample by semi-implicit Euler.
struct Pendulum {
    rope: f64,
    hoisting: f64,
    gravity: f64,
    ts: f64,
}

impl Pendulum {
    /// `[θ, θ̇]` one sample on under the trolley acceleration `accel` \[m/s²\], plus the
    /// observer's correction `[Δθ, Δθ̇]` per second (zero for the nominal swing).
    #[inline(always)]
    fn step(&self, x: [f64; 2], accel: f64, correction: [f64; 2]) -> [f64; 2] {
        let [th, w] = x;
        let acc = (-accel - 2.0 * self.hoisting * w - self.gravity * th) / self.rope;
        let w1 = w + self.ts * (acc + correction[1]);
        [th + self.ts * (w1 + correction[0]), w1]
    }
}

/// What [`regulated_friction`] needs beyond the speeds: the speed band \[m/s\], the position
/// error `x_rm − x̂` and its window \[m\] ([`SwingRegulator::friction_speed`],
/// [`SwingRegulator::friction_error`]).
struct RestFriction {
    band: f64,
    error: f64,
    window: f64,
}

/// The Coulomb friction (15) in `f̂_d` under a [`SwingRegulator`], for a reference at `v` and
/// its path at `v_path` [m/s]: the path's sign while the path moves and the reference moves with
/// it or nearly stands (`|v| < band`), so that the regulator's small corrections do not turn the
/// friction over as the path slows to its target; once the path stands and `|v| < band`, the sign
/// of `s = v/band + e/window` in proportion to `|s|` below 1, so that a trolley held off its
/// reference by static friction is pushed towards it.
#[inline(always)]
fn regulated_friction(c: &Coefficients, i: usize, v: f64, v_path: f64, rest: &RestFriction) -> f64 {
    let band = rest.band;
    if v_path != 0.0 && (v * v_path > 0.0 || libm::fabs(v) < band) {
        coulomb(c, i, v_path)
    } else if v_path == 0.0 && libm::fabs(v) < band {
        let s = v / band + if rest.window > 0.0 { rest.error / rest.window } else { 0.0 };
        let s = if s.is_finite() { s } else { 0.0 };
        coulomb(c, i, s) * libm::fabs(s).min(1.0)
    } else {
        coulomb(c, i, v)
    }
}
