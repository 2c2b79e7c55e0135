//! Input shaping beyond the paper: the planned references convolved with a shaper whose period
//! follows the rope length.
//!
//! A shaper is a few impulses `A_n` at times `t_n`; convolving a reference with it leaves no
//! residual vibration of a mode of period `T` (`K = exp(−ζπ/√(1−ζ²))`, `K = 1` for ζ = 0):
//!
//! | shaper | amplitudes | times |
//! |---|---|---|
//! | ZV (Singer & Seering 1990) | `1/(1+K)`, `K/(1+K)` | `0, T/2` |
//! | ZVD | `1, 2K, K²` over `(1+K)²` | `0, T/2, T` |
//! | EI (Singhose et al.), tolerance `V` | `(1+V)/4, (1−V)/2, (1+V)/4` | `0, T/2, T` |
//!
//! The mode here is the load's pendulum with the trolley held on its reference by the tracking
//! loop, `T = 2π·√(l/g)`. While hoisting, `l` changes and so does `T`: the shaped reference is
//! formed in the position domain with the delays of the current rope length,
//!
//! ```text
//! p_s(t) = Σ A_n·p(t − c_n·T(l(t))),   Σ A_n = 1
//! ```
//!
//! so that whatever the delays do in between, `p_s` ends exactly on the target once every delayed
//! copy has (the time-varying delays would otherwise shift where an acceleration-domain
//! convolution ends). `l(t)` is the plan's own hoisting reference. [`ShapedPlanner`] feeds the
//! reference model (24)–(25) the accelerations that make `x_rm[k] = p_s(k·Ts)`; there is no
//! decelerating-zone re-plan (section 5), because without load-swing control (39) the reference
//! never leaves its path.

use crate::planner::{Plan, MAX_MOVES, NOMINAL};
use crate::reference::{Progress, Reference, ReferenceCommand, ReferenceOutput, ReferenceSource, Zone};
use crate::signals::{visit_each, Signal, Signals, Value};

/// Largest number of impulses of a shaper.
pub(crate) const MAX_IMPULSES: usize = 3;

/// The shapers of this module.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShaperKind {
    /// Zero vibration: two impulses, half a period long.
    Zv,
    /// Zero vibration and derivative: three impulses, a period long.
    Zvd,
    /// Extra insensitive with a 5 % tolerance: three impulses, a period long.
    Ei,
}

/// A shaper: impulses with amplitudes `A_n` at times `c_n·T` for a mode of period `T`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shaper {
    /// Amplitudes `A_n`, summing to 1; unused entries are 0.
    pub amplitudes: [f64; MAX_IMPULSES],
    /// Times as fractions `c_n` of the damped period.
    pub fractions: [f64; MAX_IMPULSES],
    /// Number of impulses.
    pub len: usize,
}

/// EI's residual-vibration tolerance at the design frequency (Singhose's usual 5 %).
pub const EI_TOLERANCE: f64 = 0.05;

impl Shaper {
    /// ZV for a mode of damping ratio `zeta` in `[0, 1)`.
    pub fn zv(zeta: f64) -> Self {
        let k = decay(zeta);
        Shaper { amplitudes: [1.0 / (1.0 + k), k / (1.0 + k), 0.0], fractions: [0.0, 0.5, 0.0], len: 2 }
    }
    /// ZVD for a mode of damping ratio `zeta` in `[0, 1)`.
    pub fn zvd(zeta: f64) -> Self {
        let k = decay(zeta);
        let s = (1.0 + k) * (1.0 + k);
        Shaper { amplitudes: [1.0 / s, 2.0 * k / s, k * k / s], fractions: [0.0, 0.5, 1.0], len: 3 }
    }
    /// EI for an undamped mode with residual tolerance `v` in `[0, 1)` at the design frequency.
    pub fn ei(v: f64) -> Self {
        Shaper {
            amplitudes: [(1.0 + v) / 4.0, (1.0 - v) / 2.0, (1.0 + v) / 4.0],
            fractions: [0.0, 0.5, 1.0],
            len: 3,
        }
    }
    /// The shaper of `kind` for an undamped mode (the pendulum's).
    pub fn of(kind: ShaperKind) -> Self {
        match kind {
            ShaperKind::Zv => Shaper::zv(0.0),
            ShaperKind::Zvd => Shaper::zvd(0.0),
            ShaperKind::Ei => Shaper::ei(EI_TOLERANCE),
        }
    }
    /// Duration as a fraction of the period.
    pub(crate) fn duration_fraction(&self) -> f64 {
        self.fractions[self.len - 1]
    }
    /// The residual-vibration ratio of an undamped mode of frequency `ratio·ω_design` (the
    /// sensitivity curve): `|Σ A_n·exp(i·2π·ratio·c_n)|`, 1 for no shaping.
    pub fn residual(&self, ratio: f64) -> f64 {
        let (mut re, mut im) = (0.0, 0.0);
        for n in 0..self.len {
            let (s, c) = libm::sincos(2.0 * core::f64::consts::PI * ratio * self.fractions[n]);
            re += self.amplitudes[n] * c;
            im += self.amplitudes[n] * s;
        }
        libm::sqrt(re * re + im * im)
    }
}

fn decay(zeta: f64) -> f64 {
    let z = zeta.clamp(0.0, 0.99);
    libm::exp(-z * core::f64::consts::PI / libm::sqrt(1.0 - z * z))
}

/// The pendulum's period `2π·√(l/g)` \[s\] at rope length `l` \[m\].
pub fn pendulum_period(rope: f64, gravity: f64) -> f64 {
    2.0 * core::f64::consts::PI * libm::sqrt(rope.max(1e-3) / gravity)
}

/// Natural frequency \[rad/s\] of the pull that brings the reference onto the shaped path when a
/// move starts off it (the rest damping of the dwell leaves it a little off the target).
const JOIN_OMEGA: f64 = 2.0;
/// Offset from the shaped path beyond which the reference is pulled onto it rather than put on
/// it in one step \[m\].
const JOIN_DEADBAND: f64 = 1e-4;

/// Two smooth bumps in the position reference near a move's arrival that cancel the residual
/// swing the shaper leaves while hoisting. A shaper cancels the swing of a pendulum of one period;
/// while the rope changes length, the delays that follow the phase ([`ShapedPlanner`]) leave a
/// small residual (0.1° on the paper's fast move) because the pendulum's amplitude changes with
/// its length too. The plan is known in advance, so the nominal pendulum's response to the shaped
/// move is computed once per move, and so are two bumps of displacement `b(t) = sin²(π·(t −
/// t₀)/W)` over one period `W` before the arrival, a quarter period apart, whose amplitudes
/// leave the pendulum at rest there. The bumps start and end at rest: the move still ends exactly
/// on its target. Per unit displacement of the move.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Correction {
    /// The arrival on the plan's clock \[s\].
    pub end: f64,
    /// `W`, the pendulum's period at the arrival \[s\].
    pub width: f64,
    /// Amplitudes of the bumps ending at the arrival and a quarter period before it \[m per m\].
    pub coef: [f64; 2],
}

impl Correction {
    /// Bump `n` (0: ending at the arrival, 1: a quarter period earlier) and its rate at `t`.
    fn basis(&self, n: usize, t: f64) -> [f64; 2] {
        let t1 = self.end - n as f64 * self.width / 4.0;
        let t0 = t1 - self.width;
        if t <= t0 || t >= t1 || self.width <= 0.0 {
            return [0.0; 2];
        }
        let w = core::f64::consts::PI / self.width;
        let (s, c) = libm::sincos(w * (t - t0));
        [s * s, 2.0 * w * s * c]
    }

    /// The correction and its rate at `t`, per unit displacement.
    fn at(&self, t: f64) -> [f64; 2] {
        let (a, b) = (self.basis(0, t), self.basis(1, t));
        [self.coef[0] * a[0] + self.coef[1] * b[0], self.coef[0] * a[1] + self.coef[1] * b[1]]
    }
}

/// When a move of a [`ShapedPlanner::feedforward`] planner counts as arrived: in position, the
/// way a servo drive's in-position signal works. Its path has ended, and for the last `settle`
/// seconds both
///
/// - the method's reference `x_rm` (the path plus the method's offset from it) has been within
///   `reference[0]` of the target, and
/// - the measured trolley (x and y, neither stale) has been within `measured` of the target,
///
/// and the reference is now slower than `reference[1]` (a reference swinging through the target
/// faster than `reference[0]/settle` leaves the window within `settle`, a slower one is caught by
/// its speed);
/// or `max` seconds have passed since the path ended, or the next move is due. A load-swing
/// regulator moves its offset while it drains a swing, so a reference at rest on its target is
/// a swing the method has done with; the measured window catches a trolley that friction holds
/// off the reference. The time counts from before the path's end, so a crane that follows its
/// path arrives when the path ends. While it waits the zone is [`Zone::Settling`] and
/// [`ReferenceCommand::arrival_in`] is 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InPosition {
    /// `[|x_rm − target|, |v_rm|]` bounds on x and y \[m, m/s\] (the speed's at the arrival
    /// only).
    pub reference: [f64; 2],
    /// `|x − target|` bound on the measured trolley, x and y \[m\].
    pub measured: f64,
    /// How long the crane must stay in position \[s\].
    pub settle: f64,
    /// The longest wait after the path's end \[s\]; 0: a move arrives when its path ends.
    pub max: f64,
}

impl Default for InPosition {
    /// `[0.15 mm, 1 mm/s]` on the reference, 0.25 mm on the measured trolley (four counts of the
    /// rig's 0.058 mm encoder; the issue's final-error target is 0.3 mm), for 0.05 s, at most
    /// 3 s: a gust in a move's last second leaves a swing whose damping carries the trolley off
    /// its target for longer than 2 s (with 2 s, the final error's p99 of the harsher crane of
    /// `experiments/robust.toml` was 0.34 mm; with 3 s, 0.28 mm). A longer settle delays
    /// arrivals that need no wait.
    fn default() -> Self {
        InPosition { reference: [1.5e-4, 1e-3], measured: 2.5e-4, settle: 0.05, max: 3.0 }
    }
}

/// Runs a [`Plan`] with every trolley reference shaped.
#[derive(Clone, Copy, Debug)]
pub struct ShapedPlanner {
    // parameters
    plan: Plan,
    shaper: Shaper,
    gravity: f64,
    /// Per move, the correction that cancels the shaped move's residual swing on the nominal
    /// pendulum while hoisting.
    corrections: [Correction; MAX_MOVES],
    // state
    k: u64,
    index: usize,
    /// Where the current move's reference started off its plan's start `[x, y]` \[m\].
    offset: [f64; 2],
    arrived: bool,
    finished: bool,
    snap: Option<Reference>,
    /// The path's own reference model where the planner leaves the reference's offset from it
    /// to the method ([`ShapedPlanner::feedforward`]); `None`: it pulls the reference onto it.
    own: Option<Reference>,
    /// The arrival's in-position wait (`None`: a move arrives when its path ends); set only on a
    /// feedforward planner and with a positive `max`.
    hold: Option<InPosition>,
    /// Consecutive samples the crane has been in position ([`InPosition`]).
    inside: u32,
    /// Samples since the current move's path ended (`None`: it has not).
    waited: Option<u32>,
    // signals of the last sample
    nominal: [[f64; 3]; 3],
    period: f64,
}

impl ShapedPlanner {
    /// A shaped planner at the start of `plan`, for a pendulum under gravity `gravity` \[m/s²\],
    /// each move's residual swing on the nominal pendulum cancelled ([`Correction`]).
    pub fn new(plan: Plan, shaper: Shaper, gravity: f64) -> Self {
        let mut p = Self::uncorrected(plan, shaper, gravity);
        for j in 0..plan.moves().len() {
            p.corrections[j] = p.correction(j);
        }
        p
    }

    /// The shaper alone, without the residual corrections (they are zero without hoisting, up to
    /// the sampling).
    pub fn uncorrected(plan: Plan, shaper: Shaper, gravity: f64) -> Self {
        ShapedPlanner {
            plan,
            shaper,
            gravity,
            corrections: [Correction::default(); MAX_MOVES],
            k: 0,
            index: 0,
            offset: [0.0; 2],
            arrived: false,
            finished: false,
            snap: None,
            own: None,
            hold: None,
            inside: 0,
            waited: None,
            nominal: [[0.0; 3]; 3],
            period: 0.0,
        }
    }

    /// [`ShapedPlanner::new`] whose commands put its own copy of the reference model (24)–(25)
    /// on the shaped path whatever the method's reference does: a method that regulates an
    /// offset from the path (the controller's [`crate::controller::SwingRegulator`]) keeps it,
    /// and each move starts where the last one's path ended, on its target.
    pub fn feedforward(plan: Plan, shaper: Shaper, gravity: f64) -> Self {
        let start = plan.start();
        ShapedPlanner { own: Some(start.map(|p| [p, 0.0])), ..Self::new(plan, shaper, gravity) }
    }

    /// The same planner whose moves arrive in position ([`InPosition`]). Only a
    /// [`ShapedPlanner::feedforward`] planner waits: the others pull the reference onto the path,
    /// so there is no offset to wait for.
    pub fn with_arrival_wait(self, wait: InPosition) -> Self {
        ShapedPlanner { hold: (self.own.is_some() && wait.max > 0.0).then_some(wait), ..self }
    }

    /// Whether the crane is on `target` within [`InPosition`]'s position windows, and whether
    /// the reference is slower than its speed window.
    fn in_position(
        h: &InPosition,
        target: &[f64; 2],
        reference: &Reference,
        y: &crate::Measurement,
    ) -> [bool; 2] {
        let measured = [y.x, y.y];
        let on = (0..2).all(|i| {
            libm::fabs(reference[i][0] - target[i]) <= h.reference[0]
                && y.stale & (1 << i) == 0
                && libm::fabs(measured[i] - target[i]) <= h.measured
        });
        [on, (0..2).all(|i| libm::fabs(reference[i][1]) <= h.reference[1])]
    }

    /// The residual correction of move `j`.
    pub fn correction_of(&self, j: usize) -> Correction {
        self.corrections[j]
    }

    /// The shaper.
    pub fn shaper(&self) -> &Shaper {
        &self.shaper
    }

    /// The plan's unshaped `[position, velocity, acceleration]` of x, y, l at time `t` on the
    /// plan's clock ([`Plan::nominal_at`]).
    pub fn nominal(&self, t: f64) -> [[f64; 3]; 3] {
        self.plan.nominal_at(t)
    }

    /// The pendulum's angular frequency `√(g/l(t))` on the plan's rope length \[rad/s\].
    fn omega(&self, t: f64) -> f64 {
        2.0 * core::f64::consts::PI / pendulum_period(self.plan.rope_at(t), self.gravity)
    }

    /// The time `s ≤ t` at which the pendulum's phase was `phase` \[rad\] behind its phase at
    /// `t`: `∫ₛᵗ ω(τ) dτ = phase`, by a fixed point on the mean frequency over `[s, t]` (Simpson's
    /// rule, the rope length being smooth). Constant rope: `s = t − phase/ω`.
    /// `w_t` is `ω(t)`, computed once by the caller.
    fn phase_delay(&self, t: f64, w_t: f64, phase: f64) -> f64 {
        if phase <= 0.0 {
            return t;
        }
        let mut s = t - phase / w_t;
        for _ in 0..4 {
            const N: usize = 8;
            let h = (t - s) / N as f64;
            let mut sum = self.omega(s) + w_t;
            for i in 1..N {
                sum += if i % 2 == 1 { 4.0 } else { 2.0 } * self.omega(s + i as f64 * h);
            }
            let mean = sum * h / 3.0 / (t - s);
            s = t - phase / mean;
        }
        s
    }

    /// The shaped positions and velocities `[[x, v_x], [y, v_y], [l, v_l]]` at time `t` and the
    /// period at `t` \[m, m/s, s\]. Impulse `n` is delayed by the phase `2π·c_n` of the pendulum
    /// on the plan's rope length, so that a copy and the original are half a swing apart however
    /// the rope changes in between; its time `s_n(t)` then runs at `ṡ_n = ω(t)/ω(s_n)`.
    pub fn shaped(&self, t: f64) -> (Reference, f64) {
        let here = self.nominal(t);
        let period = pendulum_period(here[2][0], self.gravity);
        let w = self.omega(t);
        let mut p = [[0.0; 2], [0.0; 2], [here[2][0], here[2][1]]];
        for n in 0..self.shaper.len {
            let s = self.phase_delay(t, w, 2.0 * core::f64::consts::PI * self.shaper.fractions[n]);
            let rate = if s < t { w / self.omega(s) } else { 1.0 };
            let delayed = self.nominal(s);
            for i in 0..2 {
                p[i][0] += self.shaper.amplitudes[n] * delayed[i][0];
                p[i][1] += self.shaper.amplitudes[n] * delayed[i][1] * rate;
            }
        }
        for (j, m) in self.plan.moves().iter().enumerate() {
            let c = &self.corrections[j];
            if c.coef == [0.0; 2] || t <= c.end - 2.0 * c.width || t >= c.end {
                continue;
            }
            let [b, db] = c.at(t);
            for i in 0..2 {
                let d = m.to[i] - m.from[i];
                p[i][0] += d * b;
                p[i][1] += d * db;
            }
        }
        (p, period)
    }

    /// [`ShapedPlanner::shaped`] with the start offset of move `j` fading out over its shaped
    /// progress.
    fn shaped_from(&self, j: usize, t: f64) -> (Reference, f64) {
        let (mut p, period) = self.shaped(t);
        if self.offset != [0.0; 2] {
            let remaining = 1.0 - self.unit_shaped(j, t);
            for i in 0..2 {
                p[i][0] += self.offset[i] * remaining;
            }
        }
        (p, period)
    }

    /// The shaped motion of move `j` alone for a unit displacement, without correction: `Σ A_n·σ(s_n(t))`
    /// with `σ` the move's LSPB from 0 to 1.
    fn unit_shaped(&self, j: usize, t: f64) -> f64 {
        let m = &self.plan.moves()[j];
        let unit = crate::planner::Lspb { start: 0.0, end: 1.0, blend: m.t_b, duration: m.t_f };
        let mut p = 0.0;
        let w = self.omega(t);
        for n in 0..self.shaper.len {
            let s = self.phase_delay(t, w, 2.0 * core::f64::consts::PI * self.shaper.fractions[n]);
            let tm = s - self.plan.move_start(j);
            p += self.shaper.amplitudes[n]
                * if tm <= 0.0 {
                    0.0
                } else if tm >= m.t_f {
                    1.0
                } else {
                    unit.position(tm)
                };
        }
        p
    }

    /// The correction of move `j`: the nominal pendulum `l·θ̈ + 2·l̇·θ̇ + g·θ = −ẍ` on the plan's
    /// rope length, driven by the sampled accelerations the reference model will get, is
    /// integrated over the shaped move and the two bumps' responses; the bumps' amplitudes are
    /// those that leave it at rest on the arrival.
    fn correction(&self, j: usize) -> Correction {
        let ts = self.plan.ts();
        let m = &self.plan.moves()[j];
        let end_of_plan = self.plan.move_start(j) + m.t_f;
        // The arrival: the first sample at which the last delayed copy has passed the end.
        let phase = 2.0 * core::f64::consts::PI * self.shaper.duration_fraction();
        let mut k_end = libm::ceil(end_of_plan / ts - 1e-9) as u64;
        while self.phase_delay(k_end as f64 * ts, self.omega(k_end as f64 * ts), phase) < end_of_plan - 1e-9 {
            k_end += 1;
        }
        let end = k_end as f64 * ts;
        let width = pendulum_period(self.nominal(end)[2][0], self.gravity);
        let mut c = Correction { end, width, coef: [0.0; 2] };
        // From two samples before the move, where everything is at rest, so that the second
        // differences carry every change of velocity.
        let k0 = libm::floor(self.plan.move_start(j) / ts) as i64 - 2;
        let k_end = k_end as i64;
        // Pendulum states: the shaped move and each bump alone.
        let mut states = [[0.0f64; 2]; 3];
        let sample = |k: i64, which: usize, c: &Correction| -> f64 {
            let t = k as f64 * ts;
            match which {
                0 => self.unit_shaped(j, t),
                n => c.basis(n - 1, t)[0],
            }
        };
        let mut window = [[0.0f64; 3]; 3];
        for (w, row) in window.iter_mut().enumerate() {
            for (i, v) in row.iter_mut().enumerate() {
                *v = sample(k0 + i as i64, w, &c);
            }
        }
        let g = self.gravity;
        for k in k0..k_end {
            let t = k as f64 * ts;
            for w in 0..3 {
                let a = (window[w][2] - 2.0 * window[w][1] + window[w][0]) / (ts * ts);
                // RK4 over the sample with the acceleration held, the rope from the plan.
                let f = |tt: f64, x: [f64; 2]| {
                    let r = self.nominal(tt)[2];
                    let l = r[0].max(1e-3);
                    [x[1], (-a - 2.0 * r[1] * x[1] - g * x[0]) / l]
                };
                let x = states[w];
                let k1 = f(t, x);
                let k2 = f(t + ts / 2.0, [x[0] + ts / 2.0 * k1[0], x[1] + ts / 2.0 * k1[1]]);
                let k3 = f(t + ts / 2.0, [x[0] + ts / 2.0 * k2[0], x[1] + ts / 2.0 * k2[1]]);
                let k4 = f(t + ts, [x[0] + ts * k3[0], x[1] + ts * k3[1]]);
                states[w] = [
                    x[0] + ts / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
                    x[1] + ts / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
                ];
                window[w] = [window[w][1], window[w][2], sample(k + 3, w, &c)];
            }
        }
        // Solve [r1 r2]·c = −r0 on (θ, θ̇/ω).
        let w_end = 2.0 * core::f64::consts::PI / width;
        let r = states.map(|x| [x[0], x[1] / w_end]);
        let det = r[1][0] * r[2][1] - r[2][0] * r[1][1];
        let scale =
            libm::fabs(r[1][0]).max(libm::fabs(r[1][1])).max(libm::fabs(r[2][0])).max(libm::fabs(r[2][1]));
        if !(det.is_finite() && libm::fabs(det) > 1e-6 * scale * scale) {
            return Correction { coef: [0.0; 2], ..c };
        }
        c.coef =
            [(-r[0][0] * r[2][1] + r[2][0] * r[0][1]) / det, (-r[1][0] * r[0][1] + r[0][0] * r[1][1]) / det];
        if !(c.coef[0].is_finite() && c.coef[1].is_finite()) {
            return Correction { coef: [0.0; 2], ..c };
        }
        c
    }

    /// True when every delayed copy of move `j` has reached its end at time `t`.
    fn arrived_at(&self, j: usize, t: f64) -> bool {
        let m = &self.plan.moves()[j];
        let last =
            self.phase_delay(t, self.omega(t), 2.0 * core::f64::consts::PI * self.shaper.duration_fraction());
        last >= self.plan.move_start(j) + m.t_f - 1e-9
    }
}

impl ShapedPlanner {
    /// The command `a_ref` \[m/s²\] of move `j` at `t` for the reference `r`, whose shaped path
    /// is at `p0` now: onto the path two samples on, or pulled onto it from off it; the hoist
    /// unshaped.
    fn path_accel(&self, j: usize, t: f64, r: &Reference, p0: &Reference) -> [f64; 3] {
        let ts = self.plan.ts();
        let mut accel = [0.0; 3];
        let (p1, _) = self.shaped_from(j, t + ts);
        let (p2, _) = self.shaped_from(j, t + 2.0 * ts);
        let limits = self.plan.limits();
        let bound = [limits.a_max, limits.a_max, limits.a_hoist_max];
        let w = JOIN_OMEGA;
        for i in 0..3 {
            let off = r[i][0] - p0[i][0];
            let a = if i == 2 {
                // The hoist is not shaped: the planner's sample-averaged LSPB acceleration.
                (p1[2][1] - p0[2][1]) / ts
            } else if libm::fabs(off) <= JOIN_DEADBAND {
                // On the path: the acceleration that puts x_rm[k+2] on p_s(t_{k+2}) under (24)–(25),
                // x_rm[k+2] = x_rm[k] + 2·Ts·v_rm[k] + Ts²·a[k] (exact after the first sample).
                (p2[i][0] - r[i][0] - 2.0 * ts * r[i][1]) / (ts * ts)
            } else {
                // Off it (the damping at rest left the reference there): pulled onto it.
                (p1[i][1] - p0[i][1]) / ts - w * w * off - 2.0 * w * (r[i][1] - p0[i][1])
            };
            accel[i] = a.clamp(-bound[i], bound[i]);
        }
        accel
    }

    /// Whether move `j` arrives at `t`: when its path has ended, at once, or where it waits to
    /// arrive in position ([`InPosition`]), once the crane is; a move the next one overtakes
    /// (`forced`) arrives there. Sets `out`'s zone while it waits.
    fn arrival(
        &mut self,
        out: &mut ReferenceOutput,
        j: usize,
        t: f64,
        forced: bool,
        reference: &Reference,
        measurement: &crate::Measurement,
    ) {
        let ts = self.plan.ts();
        let m = self.plan.moves()[j];
        let wait = self.hold;
        let mut slow = false;
        if let Some(h) = &wait {
            let [on, still] = Self::in_position(h, &m.to, reference, measurement);
            self.inside = if on { self.inside.saturating_add(1) } else { 0 };
            slow = still;
        }
        let path_done = self.waited.is_some() || self.arrived_at(j, t + ts);
        if path_done && self.waited.is_none() && !forced {
            self.snap = Some([[m.to[0], 0.0], [m.to[1], 0.0], [m.rope_end, 0.0]]);
        }
        let ready = match (&wait, self.waited) {
            _ if forced => true,
            _ if !path_done => false,
            (None, _) => true,
            (Some(h), waited) => {
                let waited = waited.unwrap_or(0) as f64 * ts;
                slow && self.inside > 0 && self.inside as f64 * ts >= h.settle - 1e-9
                    || waited >= h.max - 1e-9
            }
        };
        if ready {
            out.progress.arrived = true;
            self.arrived = true;
            self.inside = 0;
            self.waited = None;
        } else if path_done {
            if self.waited.is_some() {
                out.command.zone = Zone::Settling;
            }
            self.waited = Some(self.waited.map_or(1, |w| w + 1));
        }
    }
}

impl ReferenceSource for ShapedPlanner {
    fn next(&mut self, reference: &Reference, measurement: &crate::Measurement) -> ReferenceOutput {
        let ts = self.plan.ts();
        let t = self.k as f64 * ts;
        self.k += 1;
        let reset = self.snap.take();
        if let Some(own) = self.own.as_mut() {
            *own = crate::reference::ReferenceModel::with_reset(own, reset);
        }
        let r = crate::reference::ReferenceModel::with_reset(&self.own.unwrap_or(*reference), reset);
        let moves = self.plan.moves();
        let next_due = self.index + 1 < moves.len() && t >= self.plan.move_start(self.index + 1) - 1e-9;
        // A move still shaping when the next one is due counts as arrived there.
        let forced = next_due && !self.arrived;
        let mut start_reset = None;
        if next_due && self.arrived {
            self.index += 1;
            self.arrived = false;
            // The damping at rest may have left the reference off the target and still moving:
            // the move starts at rest from where the reference is, the offset fading out with the
            // shaped progress.
            if self.own.is_none() {
                let m = &moves[self.index];
                self.offset = [r[0][0] - m.from[0], r[1][0] - m.from[1]];
                start_reset = Some([[r[0][0], 0.0], [r[1][0], 0.0], r[2]]);
            }
        }
        let reset = start_reset.or(reset);
        let r = crate::reference::ReferenceModel::with_reset(&r, start_reset);
        let j = self.index;
        let m = moves[j];
        let (p0, period) = self.shaped_from(j, t);
        self.nominal = self.nominal(t);
        self.period = period;
        let mut out = ReferenceOutput {
            command: ReferenceCommand { reset, ..Default::default() },
            progress: Progress { move_index: Some(j), arrived: false, replan: None },
        };
        if self.arrived {
            // Dwell: the reference holds (the method may damp the swing).
            out.command.zone = Zone::Dwell;
            self.finished = j + 1 == moves.len() && t + ts >= self.plan.nominal_duration() - 1e-9;
            return out;
        }
        out.command.accel = self.path_accel(j, t, &r, &p0);
        if let Some(own) = self.own.as_mut() {
            *own = crate::reference::ReferenceModel::predict(own, &out.command, ts);
        }
        let end = self.corrections[j].end;
        if end > 0.0 {
            out.command.arrival_in = Some((end - t).max(0.0));
        }
        let tm = t - self.plan.move_start(j);
        out.command.zone = if tm < m.t_b {
            Zone::Accelerating
        } else if tm < m.t_f - m.t_b {
            Zone::ConstantVelocity
        } else {
            Zone::Decelerating
        };
        self.arrival(&mut out, j, t, forced, reference, measurement);
        out
    }

    fn finished(&self) -> bool {
        self.finished
    }
}

const PERIOD: [Signal; 1] = [Signal::new("shaper_period", "s", "pendulum period 2π·√(l/g) the shaper uses")];
const WAITED: Signal = Signal::new(
    "arrival_wait",
    "s",
    "time the move has waited past its path's end for the crane to be in position",
);

impl Signals for ShapedPlanner {
    fn visit(&self, f: &mut dyn FnMut(&Signal, Value)) {
        for (j, s) in NOMINAL.iter().enumerate() {
            visit_each(f, s, self.nominal.map(|r| r[j]));
        }
        visit_each(f, &PERIOD, [self.period]);
        if self.hold.is_some() {
            f(&WAITED, Value::Real(self.waited.unwrap_or(0) as f64 * self.plan.ts()));
        }
    }
}
