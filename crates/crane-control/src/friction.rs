//! An online estimate of the trolleys' Coulomb friction (15), beyond the paper.
//!
//! The feedforward (27) cancels the friction `α1`, `α2` of Table 1. A trolley whose friction is
//! larger is then pushed by the feedback alone across the difference: it lags its reference, and
//! at rest, where the reference turns over by fractions of a millimetre to drain a swing, static
//! friction holds it until the error has grown enough, so it follows in stick-slip and the swing
//! stays undamped (what the sweeps measured of it: `docs/design-notes.md`).
//!
//! While an axis slides, the discrete model (19)–(20) with the rectangular position (16a) gives
//! the friction of every sample from three positions, the applied voltage and the load terms
//! (12)–(13) of `f̂_d`:
//!
//! ```text
//! v[k] = (x[k+1] − x[k])/Ts
//! F[k] = (a1·v[k] + b1·u[k] − v[k+1])/bd1 − f_load[k]  =  s·F_c(v_rm[k]) + β·v_rm[k]
//! ```
//!
//! `F_c(v)` is (15) as believed (`α1` forward, `−α2` backward), `s` the scale of the true friction
//! and `β` the viscous damping other than Table 1's, which at 0.1 m/s on the rig is as large as the
//! friction and must be told apart from it; the speed-up and slow-down of the moves tell them
//! apart. The regressor is the reference's speed `v_rm`, not the measured `v[k]`: the quantised
//! `v[k]` is in `F[k]` too, and with it as regressor its noise correlates with the sample's and
//! biases the fit.
//! The samples are those in which the axis slid the reference's way faster than
//! [`FrictionEstimate::min_speed`] throughout; the encoders' quantisation enters them as second
//! differences, so within a slide it telescopes instead of accumulating. [`AxisFriction::fit`]
//! weighs them against a prior (`s = 1`, `β = 0`) by their scatter, so that a coarse encoder's
//! noise leaves the believed friction in place.
//!
//! `no_std`, no heap: seven sums per axis and the last two samples.

use crate::disturbance::coulomb;
use crate::model::AxisModel;
use crane_model::dynamics::Coefficients;

/// Configuration of the friction estimate of the two trolley axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionEstimate {
    /// Smallest reference speed `|v_rm|` of the samples `k` and `k + 1` for sample `k` to count,
    /// the observer's `v̂` (23) the same way at half of it at least \[m/s\]; default 0.02 (3.5
    /// encoder counts a sample on the rig: static friction has let go for certain).
    pub min_speed: f64,
    /// Standard deviation of the prior `s = 1` \[-\]; default 1.
    pub scale_sd: f64,
    /// Standard deviation of the prior `β = 0`, as a share of Table 1's damping \[-\]; default 0.5.
    pub damping_sd: f64,
    /// Samples the sums remember (exponential forgetting, `1 − 1/memory` a sample) \[-\]; default
    /// 3000 (30 s of sliding: friction drifts with temperature and wear, not within a move).
    pub memory: f64,
    /// `ŝ` is kept within `[range[0], range[1]]` \[-\]; default `[0.25, 4]`.
    pub range: [f64; 2],
}

impl Default for FrictionEstimate {
    fn default() -> Self {
        FrictionEstimate {
            min_speed: 0.02,
            scale_sd: 1.0,
            damping_sd: 0.5,
            memory: 3000.0,
            range: [0.25, 4.0],
        }
    }
}

impl FrictionEstimate {
    /// Checks the configuration: every field finite and positive, `range[0] ≤ 1 ≤ range[1]`.
    pub fn validate(&self) -> Result<(), crane_model::params::ParamError> {
        use crane_model::params::require_in;
        require_in("friction_estimate.min_speed", self.min_speed, 1e-6, 10.0, "in [1e-6, 10] m/s")?;
        require_in("friction_estimate.scale_sd", self.scale_sd, 1e-6, 1e6, "in [1e-6, 1e6]")?;
        require_in("friction_estimate.damping_sd", self.damping_sd, 1e-6, 1e6, "in [1e-6, 1e6]")?;
        require_in("friction_estimate.memory", self.memory, 1.0, 1e12, "in [1, 1e12] samples")?;
        require_in("friction_estimate.range[0]", self.range[0], 1e-3, 1.0, "in [0.001, 1]")?;
        require_in("friction_estimate.range[1]", self.range[1], 1.0, 1e3, "in [1, 1000]")?;
        Ok(())
    }
}

/// One sample of one trolley axis, kept until its next two positions are known.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Measured position \[m\].
    pub x: f64,
    /// Applied command \[V\] (the drive's unit).
    pub u: f64,
    /// The load terms (12)–(13) of `f̂_d` \[N\].
    pub load: f64,
    /// The reference speed `v_rm` \[m/s\].
    pub v_ref: f64,
    /// The observer's speed `v̂` (23) \[m/s\].
    pub v_est: f64,
    /// The position is trusted and the axis not in a stop.
    pub valid: bool,
}

impl Sample {
    /// Trusted, finite, and sliding the reference's way: `|v_rm| ≥ min_speed` and `v̂` the same
    /// way at half of it at least.
    #[inline(always)]
    fn sliding(&self, min_speed: f64) -> bool {
        self.valid
            && crate::all_finite([self.x, self.u, self.load, self.v_ref, self.v_est])
            && libm::fabs(self.v_ref) >= min_speed
            && self.v_est * self.v_ref > 0.0
            && libm::fabs(self.v_est) >= 0.5 * min_speed
    }
}

/// The least-squares sums and the last two samples of one trolley axis.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxisFriction {
    /// `Σ F_c²`, `Σ F_c·v`, `Σ v²` [N², N·m/s, m²/s²].
    gram: [f64; 3],
    /// `Σ F_c·F`, `Σ v·F` [N², N·m/s].
    moment: [f64; 2],
    /// `Σ F²` \[N²\].
    square: f64,
    /// `Σ 1`, forgotten as the sums are.
    weight: f64,
    /// Samples counted (before forgetting; it stops at `u32::MAX`, the sums do not).
    count: u32,
    /// The samples `k − 2` and `k − 1`, `last[older]` the older (not sliding until seen): a
    /// ring, so that a new sample takes the older's place instead of both moving.
    last: [Kept; 2],
    /// Which of `last` is the sample `k − 2` (`true`: `last[1]`).
    older: bool,
}

/// What the two steps after a [`Sample`] need of it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Kept {
    x: f64,
    u: f64,
    load: f64,
    v_ref: f64,
    /// [`Sample::sliding`], decided once as the sample is taken rather than at both steps.
    slid: bool,
}

impl AxisFriction {
    /// The samples counted so far.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// `[ŝ, β̂]` \[-, N·s/m\]: the samples' least squares weighed against the prior by their
    /// scatter, `ŝ` within `range`, on an axis of believed damping `damping` \[N·s/m\].
    ///
    /// With `σ²` the samples' variance about the fit, `(Σφφᵀ/σ² + Λ)·θ = Σφ·F/σ² + Λ·[1, 0]`,
    /// `φ = [F_c, v]`, `Λ = diag(1/scale_sd², 1/(damping_sd·B)²)`: the variance is first taken
    /// about the prior, then about the fit that gives. A fine encoder's samples soon outweigh the
    /// prior; on a coarse one, whose scatter dwarfs the friction, the estimate stays near the
    /// believed friction unless many samples insist.
    pub fn fit(&self, cfg: &FrictionEstimate, damping: f64) -> [f64; 2] {
        self.fit_with(cfg, prior(cfg, damping))
    }

    /// [`AxisFriction::fit`] with the prior's precisions `[p_s, p_b]` given ([`prior`]).
    #[inline(always)]
    fn fit_with(&self, cfg: &FrictionEstimate, [p_s, p_b]: [f64; 2]) -> [f64; 2] {
        if self.weight < 3.0 {
            return [1.0, 0.0];
        }
        let [g11, g12, g22] = self.gram;
        let [m1, m2] = self.moment;
        // Σ(F − φᵀθ)²/n, at least 1e-12 of the mean F_c² (exact data).
        let variance = |[s, b]: [f64; 2]| {
            let rss = self.square - 2.0 * (s * m1 + b * m2) + s * s * g11 + 2.0 * s * b * g12 + b * b * g22;
            (rss / self.weight).max(1e-12 * g11 / self.weight)
        };
        let solve = |var: f64| {
            let (a11, a12, a22) = (g11 / var + p_s, g12 / var, g22 / var + p_b);
            let (b1, b2) = (m1 / var + p_s, m2 / var);
            let det = a11 * a22 - a12 * a12;
            [(b1 * a22 - a12 * b2) / det, (a11 * b2 - a12 * b1) / det]
        };
        let [s, beta] = solve(variance(solve(variance([1.0, 0.0]))));
        if crate::all_finite([s, beta]) {
            [s.clamp(cfg.range[0], cfg.range[1]), beta]
        } else {
            [1.0, 0.0]
        }
    }

    /// Takes sample `k`; counts sample `k − 2` if the axis slid one way throughout (then true),
    /// the sums forgotten by `keep`. `cfg` is the same at every call (whether a sample slides is
    /// decided as it is taken).
    #[inline(always)]
    fn push(
        &mut self,
        cfg: &FrictionEstimate,
        keep: f64,
        m: &AxisModel,
        c: &Coefficients,
        axis: usize,
        now: Sample,
    ) -> bool {
        let mut counted = false;
        let (older, newer) = (usize::from(self.older), usize::from(!self.older));
        let (s0, s1) = (self.last[older], self.last[newer]);
        // Chosen by smooth speeds, the reference's and the observer's, not by the measured
        // differences: a threshold on those would keep the samples whose quantisation happens
        // to add speed (2.5 % low on the rig's encoder), and on a coarse encoder (1 mm on
        // experiments/gantry.toml, a count every other sample at 5 cm/s) it would cut the slides
        // into pieces whose ends no longer telescope.
        if s0.slid && s1.slid && now.valid {
            let (v0, v1) = ((s1.x - s0.x) / m.ts, (now.x - s1.x) / m.ts);
            if s0.v_ref * s1.v_ref > 0.0 {
                let f = (m.a1 * v0 + m.b1 * s0.u - v1) / m.bd1 - s0.load;
                let v = s0.v_ref;
                let fc = coulomb(c, axis, v);
                if crate::all_finite([f, fc]) {
                    let g = [fc * fc, fc * v, v * v];
                    for (a, b) in self.gram.iter_mut().zip(g) {
                        *a = *a * keep + b;
                    }
                    self.moment = [self.moment[0] * keep + fc * f, self.moment[1] * keep + v * f];
                    self.square = self.square * keep + f * f;
                    self.weight = self.weight * keep + 1.0;
                    self.count = self.count.saturating_add(1);
                    counted = true;
                }
            }
        }
        let slid = now.sliding(cfg.min_speed);
        self.last[older] = Kept { x: now.x, u: now.u, load: now.load, v_ref: now.v_ref, slid };
        self.older = !self.older;
        counted
    }
}

/// The prior's precisions `[1/scale_sd², 1/(damping_sd·B)²]` of [`AxisFriction::fit`] on an
/// axis of believed damping `damping` \[N·s/m\]; no prior on β for an axis believed undamped (a
/// force drive may be given 0).
fn prior(cfg: &FrictionEstimate, damping: f64) -> [f64; 2] {
    let sd_b = cfg.damping_sd * damping;
    let p_b = if sd_b > 0.0 { 1.0 / (sd_b * sd_b) } else { 0.0 };
    let p_s = 1.0 / (cfg.scale_sd * cfg.scale_sd);
    [p_s, p_b]
}

/// What [`FrictionState::step`] takes of its configuration and the believed coefficients at
/// every sample: constant for a controller, which works it out once when it is built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FrictionConstants {
    /// `1 − 1/memory`, the sums' forgetting a sample.
    keep: f64,
    /// [`prior`] of x and y.
    prior: [[f64; 2]; 2],
}

impl FrictionConstants {
    /// Of the configuration `cfg` on the believed coefficients `c`.
    pub(crate) fn of(cfg: &FrictionEstimate, c: &Coefficients) -> Self {
        FrictionConstants { keep: 1.0 - 1.0 / cfg.memory, prior: [0, 1].map(|i| prior(cfg, c.damping[i])) }
    }
}

/// The friction estimate's state of both trolley axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionState {
    /// x and y.
    pub axes: [AxisFriction; 2],
    /// `ŝ` of x and y, fitted anew whenever a sample counts (1 until then).
    scale: [f64; 2],
}

impl Default for FrictionState {
    fn default() -> Self {
        FrictionState { axes: [AxisFriction::default(); 2], scale: [1.0; 2] }
    }
}

impl FrictionState {
    /// One sample of both trolley axes; `c` the believed coefficients (the fit's regressor is
    /// their friction). `cfg` is the same at every call: whether a sample slides is decided
    /// once, as it is taken.
    pub fn step(
        &mut self,
        cfg: &FrictionEstimate,
        models: &[AxisModel; 3],
        c: &Coefficients,
        now: [Sample; 2],
    ) {
        self.step_with(cfg, &FrictionConstants::of(cfg, c), models, c, now);
    }

    /// [`FrictionState::step`] with the constants of `cfg` and `c` given. Kept out of line: in
    /// the controller's step, which is one function, it would crowd the registers the rest needs.
    #[inline(never)]
    pub(crate) fn step_with(
        &mut self,
        cfg: &FrictionEstimate,
        k: &FrictionConstants,
        models: &[AxisModel; 3],
        c: &Coefficients,
        now: [Sample; 2],
    ) {
        for i in 0..2 {
            if self.axes[i].push(cfg, k.keep, &models[i], c, i, now[i]) {
                self.scale[i] = self.axes[i].fit_with(cfg, k.prior[i])[0];
            }
        }
    }

    /// `ŝ` of x and y, the scale of the believed friction in use \[-\].
    pub fn scales(&self) -> [f64; 2] {
        self.scale
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crane_model::CraneParams;

    /// A trusted sample of an axis at `x` under `u` whose reference and observer both run at `v`.
    fn at(x: f64, u: f64, v: f64) -> Sample {
        Sample { x, u, load: 0.0, v_ref: v, v_est: v, valid: true }
    }

    /// The x axis of Table 1 driven through the discrete model (20) by `volts`, with friction
    /// `scale`·(15) that holds it at rest while the drive is weaker, and `beta` of extra viscous
    /// damping; the samples go through [`FrictionState::step`] with the reference speed equal to
    /// the axis' own and `quantum` the encoder's step \[m\] (0: exact).
    fn slide(scale: f64, beta: f64, quantum: f64, volts: impl Fn(usize) -> f64, n: usize) -> FrictionState {
        let p = CraneParams::default();
        let c = Coefficients::from_params(&p);
        let models = [p.x, p.y, p.l].map(|a| AxisModel::discretize(&a, 0.01));
        let m = models[0];
        let cfg = FrictionEstimate::default();
        let mut st = FrictionState::default();
        let (mut x, mut v) = (0.0f64, 0.0f64);
        for k in 0..n {
            let u = volts(k);
            let measured = if quantum > 0.0 { libm::floor(x / quantum) * quantum } else { x };
            st.step(&cfg, &models, &c, [at(measured, u, v), at(0.0, 0.0, 0.0)]);
            let drive = c.force_per_volt[0] * u;
            let dir = if v != 0.0 { v } else { drive };
            let f = scale * coulomb(&c, 0, dir) + beta * v;
            let next = m.a1 * v + m.b1 * u - m.bd1 * f;
            x += m.ts * v;
            // Static friction holds what it can; kinetic friction stops, never reverses, the axis.
            v = if (v == 0.0 && libm::fabs(drive) <= libm::fabs(f)) || next * dir < 0.0 { 0.0 } else { next };
        }
        st
    }

    /// A move from rest and back to rest: 0 to 12 V and down over 4 s, the speed 0 to 0.14 m/s.
    fn ramp(k: usize) -> f64 {
        12.0 * libm::sin(core::f64::consts::PI * k as f64 * 0.01 / 4.0)
    }

    #[test]
    fn the_fit_recovers_friction_and_damping_of_an_exact_slide() {
        let c = Coefficients::from_params(&CraneParams::default());
        let cfg = FrictionEstimate { scale_sd: 1e6, damping_sd: 1e6, ..FrictionEstimate::default() };
        for (scale, beta) in [(1.0, 0.0), (1.4, -30.0), (0.6, 25.0)] {
            let st = slide(scale, beta, 0.0, ramp, 400);
            let [s, b] = st.axes[0].fit(&cfg, c.damping[0]);
            assert!(st.axes[0].count() > 250, "samples {}", st.axes[0].count());
            assert!((s - scale).abs() < 1e-6 * scale, "scale {s} for {scale}");
            assert!((b - beta).abs() < 1e-4, "beta {b} for {beta}");
        }
    }

    /// A slide at three speeds (4, 12 and 7 V held 1.5 s each: 0.03–0.17 m/s), which tell
    /// friction from damping, on the rig's x encoder (`2π·R_p/4096`).
    #[test]
    fn on_the_rig_encoder_a_slide_at_three_speeds_gives_the_scale_within_three_percent() {
        let q = 2.0 * core::f64::consts::PI * 0.0375 / 4096.0;
        let steps = |k: usize| [4.0, 12.0, 7.0][(k / 150).min(2)];
        for (scale, beta) in [(1.0, 0.0), (1.4, -30.0), (0.6, 25.0)] {
            let st = slide(scale, beta, q, steps, 450);
            let s = st.scales()[0];
            assert!((s - scale).abs() < 0.03 * scale, "scale {s} for {scale}");
        }
    }

    /// One slide up and down (the ramp), most of it near its top speed, where friction and
    /// damping look alike: the quantisation's error runs along that line (0.65 and 23 N·s/m for
    /// 0.6 and 25), and the estimate stays within 10 %.
    #[test]
    fn on_the_rig_encoder_one_slide_gives_the_scale_within_ten_percent() {
        let q = 2.0 * core::f64::consts::PI * 0.0375 / 4096.0;
        for (scale, beta) in [(1.0, 0.0), (1.4, -30.0), (0.6, 25.0)] {
            let s = slide(scale, beta, q, ramp, 400).scales()[0];
            assert!((s - scale).abs() < 0.1 * scale, "scale {s} for {scale}");
        }
    }

    #[test]
    fn without_sliding_nothing_is_learnt_and_bad_samples_are_skipped() {
        let cfg = FrictionEstimate::default();
        let c = Coefficients::from_params(&CraneParams::default());
        let p = CraneParams::default();
        let models = [p.x, p.y, p.l].map(|a| AxisModel::discretize(&a, 0.01));
        // x held by static friction under 1 V while its reference runs away at 5 cm/s (the
        // observer sees it stand); y creeping with its reference slower than the least speed.
        let mut st = FrictionState::default();
        for k in 0..300 {
            let creep = 0.01 * k as f64 * 0.01;
            let held = Sample { v_est: 0.0, ..at(0.0, 1.0, 0.05) };
            st.step(&cfg, &models, &c, [held, at(creep, 1.0, 0.01)]);
        }
        assert_eq!(st.axes.map(|a| a.count()), [0, 0]);
        assert_eq!(st.scales(), [1.0, 1.0]);
        // Non-finite and untrusted samples: not counted, and the fit stays finite.
        let mut st = FrictionState::default();
        for k in 0..50 {
            let x = 0.05 * k as f64 * 0.01;
            let bad = if k % 7 == 3 { f64::NAN } else { 5.0 };
            let y = Sample { valid: k % 5 != 0, ..at(x, 5.0, 0.05) };
            st.step(&cfg, &models, &c, [at(x, bad, 0.05), y]);
        }
        assert!(st.axes[0].count() < 50 && st.axes[1].count() < 50, "{:?}", st.axes.map(|a| a.count()));
        for s in st.scales() {
            assert!(s.is_finite() && (cfg.range[0]..=cfg.range[1]).contains(&s), "{s}");
        }
    }

    #[test]
    fn the_scale_is_kept_within_its_range() {
        let c = Coefficients::from_params(&CraneParams::default());
        let cfg = FrictionEstimate {
            scale_sd: 1e6,
            damping_sd: 1e6,
            range: [0.5, 2.0],
            ..FrictionEstimate::default()
        };
        let st = slide(3.0, 0.0, 0.0, |k| 10.0 + ramp(k), 400);
        assert_eq!(st.axes[0].fit(&cfg, c.damping[0])[0], 2.0);
    }
}
