//! The simulated crane: the dynamics of [`crate::dynamics`], Coulomb friction with stiction (15),
//! end stops, wind on the load, and a fixed-step RK4 integrator held over one sample.
//!
//! Friction and end stops make the plant hybrid. Each actuated axis is in one of three modes
//! ([`AxisMode`]). A mode change inside a substep is located (to 1e-6 of the substep) and the
//! substep split there, so every RK4 step integrates a smooth system and the substep length sets
//! only the smooth integration's error:
//!
//! - `Sliding(dir)`: the axis moves; Coulomb friction `α1` (dir > 0) or `−α2` (dir < 0) of (15)
//!   opposes it. When its velocity reaches zero it sticks.
//! - `Stuck`: held still (`q̈ = 0`) while the force needed to hold it lies within the break-away
//!   range `[−α1, α2]`; past that it slides in the direction of the net force. This is what keeps
//!   an axis from chattering around zero velocity.
//! - `AtEndStop`: at a limit of the workspace; held there while the stop has to push. Reaching a
//!   stop sets the axis velocity to zero (an inelastic hit) and is reported in [`StepReport`].

use crate::dynamics::{accelerations, Coefficients, Forces, State};
use crate::params::{require_in, require_non_negative, Axis, CraneParams, ParamError, Range, Workspace};

/// Mode of one actuated axis, see the module documentation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxisMode {
    /// Moving in direction `dir` (`+1.0` or `−1.0`; `0.0` when friction is off and the axis has
    /// no preferred direction).
    Sliding(f64),
    /// Held by static friction.
    Stuck,
    /// Held at the lower (`false`) or upper (`true`) end of its range.
    AtEndStop(bool),
}

/// A wind gust: a constant force on the load from `start` for `duration`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Gust {
    /// Start time \[s\].
    pub start: f64,
    /// Duration \[s\].
    pub duration: f64,
    /// Force on the load `[F_x, F_y, F_z]`, rails' frame \[N\].
    #[cfg_attr(feature = "serde", serde(deserialize_with = "crate::exact::arr"))]
    pub force: [f64; 3],
}

/// Seeded random wind: each component is Gaussian with standard deviation `std`, drawn anew every
/// `period` seconds and linearly interpolated in between (a band-limited random force).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RandomWind {
    /// Standard deviation per component \[N\].
    #[cfg_attr(feature = "serde", serde(deserialize_with = "crate::exact::arr"))]
    pub std: [f64; 3],
    /// Time between independent draws \[s\].
    pub period: f64,
    /// Seed of the draws.
    pub seed: u64,
}

/// Most gusts a wind schedule holds.
pub const MAX_GUSTS: usize = 8;

/// Wind on the load: a constant part, up to [`MAX_GUSTS`] gusts and an optional random part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wind {
    /// Constant force \[N\].
    pub constant: [f64; 3],
    /// Scheduled gusts.
    pub gusts: [Option<Gust>; MAX_GUSTS],
    /// Random wind, if any.
    pub random: Option<RandomWind>,
}

impl Wind {
    /// Force of the wind on the load at time `t` \[N\].
    pub fn force(&self, t: f64) -> [f64; 3] {
        self.force_on(t, t)
    }

    /// The force at time `t` with the gusts that blow at time `gusts` \[N\]: within an interval
    /// without a gust's start or end, any time inside it gives the gusts of the whole interval,
    /// its ends included.
    fn force_on(&self, t: f64, gusts: f64) -> [f64; 3] {
        let mut f = self.constant;
        if self.random.is_none() && self.gusts.iter().all(Option::is_none) {
            return f;
        }
        for g in self.gusts.iter().flatten() {
            if gusts >= g.start && gusts < g.start + g.duration {
                for (fi, gi) in f.iter_mut().zip(g.force) {
                    *fi += gi;
                }
            }
        }
        if let Some(r) = &self.random {
            let s = t / r.period;
            let k = libm::floor(s);
            let w = s - k;
            let k = k as i64 as u64;
            for (i, fi) in f.iter_mut().enumerate() {
                let draw = |n: u64| {
                    let base = crate::rng::splitmix64(r.seed ^ crate::rng::splitmix64(n * 3 + i as u64));
                    crate::rng::normal_from(
                        crate::rng::splitmix64(base),
                        crate::rng::splitmix64(base ^ 0xA5A5),
                    )
                };
                *fi += r.std[i] * ((1.0 - w) * draw(k) + w * draw(k.wrapping_add(1)));
            }
        }
        f
    }

    /// The first start or end of a gust in `(t0, t1)` \[s\]: where the force jumps.
    fn next_change(&self, t0: f64, t1: f64) -> Option<f64> {
        let mut first: Option<f64> = None;
        for g in self.gusts.iter().flatten() {
            for c in [g.start, g.start + g.duration] {
                if c > t0 && c < t1 && first.is_none_or(|f| c < f) {
                    first = Some(c);
                }
            }
        }
        first
    }

    /// Validates every gust and the random part.
    pub fn validate(&self) -> Result<(), ParamError> {
        for f in self.constant {
            crate::params::require_finite("wind.constant", f)?;
        }
        for g in self.gusts.iter().flatten() {
            require_non_negative("wind.gusts.start", g.start)?;
            require_in("wind.gusts.duration", g.duration, 0.0, 1e6, "in [0, 1e6] s")?;
            for f in g.force {
                require_in("wind.gusts.force", f, -1e3, 1e3, "in [-1000, 1000] N")?;
            }
        }
        if let Some(r) = &self.random {
            for s in r.std {
                require_in("wind.random.std", s, 0.0, 1e3, "in [0, 1000] N")?;
            }
            require_in("wind.random.period", r.period, 1e-3, 1e3, "in [0.001, 1000] s")?;
        }
        Ok(())
    }
}

/// Everything the plant needs besides its state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantConfig {
    /// Physical parameters (Table 1 by default).
    pub params: CraneParams,
    /// Workspace limits and end stops (notes §6 by default).
    pub workspace: Workspace,
    /// Coulomb friction (15) with stiction; off for energy tests.
    pub friction: bool,
    /// Viscous damping `B_e`; off for energy tests. (Back EMF is part of `B_e`.)
    pub damping: bool,
    /// Wind on the load.
    pub wind: Wind,
    /// RK4 substeps per sample (default 2 per `Ts = 0.01 s`; mode changes and gusts are located
    /// within a substep, so this sets only the smooth integration's error).
    pub substeps: u32,
}

impl Default for PlantConfig {
    fn default() -> Self {
        PlantConfig {
            params: CraneParams::default(),
            workspace: Workspace::default(),
            friction: true,
            damping: true,
            wind: Wind::default(),
            substeps: 2,
        }
    }
}

/// The plant's state: coordinates, rates, axis modes and time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Coordinates and rates.
    pub state: State,
    /// Mode of each actuated axis.
    pub modes: [AxisMode; 3],
    /// Simulated time \[s\].
    pub t: f64,
}

/// What happened during one [`Plant::step`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepReport {
    /// Per axis: `Some((upper, speed))` when the axis hit its lower/upper end stop at `speed` [m/s].
    pub end_stop: [Option<(bool, f64)>; 3],
}

/// The simulated nonlinear crane. Immutable once built; its state is a [`PlantState`].
#[derive(Clone, Copy, Debug)]
pub struct Plant {
    config: PlantConfig,
    coef: Coefficients,
}

/// Keys of the initial state in experiment files, in the order `q` then `v` of [`State`].
pub const INITIAL_KEYS: [&str; 10] = [
    "initial.x",
    "initial.y",
    "initial.l",
    "initial.theta_x",
    "initial.theta_y",
    "initial.vx",
    "initial.vy",
    "initial.vl",
    "initial.omega_x",
    "initial.omega_y",
];

/// Accelerations and lock reactions at one state, as [`accelerations`] returns them.
type Eval = ([f64; 5], [f64; 5]);

/// Most mode changes located within one substep; past it, the substep's end settles the rest.
const MAX_EVENTS: usize = 8;

/// Largest number of RK4 substeps per sample.
pub const MAX_SUBSTEPS: u32 = 10_000;

impl Plant {
    /// Builds a plant from a validated configuration.
    pub fn new(config: PlantConfig) -> Result<Self, ParamError> {
        config.params.validate()?;
        config.workspace.validate()?;
        config.wind.validate()?;
        if config.substeps == 0 || config.substeps > MAX_SUBSTEPS {
            return Err(ParamError {
                key: "simulation.substeps",
                value: config.substeps as f64,
                allowed: "an integer in [1, 10000]",
            });
        }
        Ok(Plant { coef: Coefficients::from_params(&config.params), config })
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// Force-unit coefficients.
    pub fn coefficients(&self) -> &Coefficients {
        &self.coef
    }

    /// A plant state at `state`, time zero, with modes chosen from the velocities. Errors when the
    /// state is not finite, lies outside the workspace, or swings to `|θ| ≥ 80°`.
    pub fn initial_state(&self, state: State) -> Result<PlantState, ParamError> {
        const KEYS: [&str; 10] = INITIAL_KEYS;
        for (i, v) in state.q.iter().chain(state.v.iter()).enumerate() {
            crate::params::require_finite(KEYS[i], *v)?;
        }
        let ws = &self.config.workspace;
        let ranges: [(&str, &Range, &'static str); 3] = [
            ("initial.x", &ws.x, "inside workspace.x"),
            ("initial.y", &ws.y, "inside workspace.y"),
            ("initial.l", &ws.l, "inside the rope range workspace.l"),
        ];
        for (i, (key, r, allowed)) in ranges.iter().enumerate() {
            if !r.contains(state.q[i]) {
                return Err(ParamError { key, value: state.q[i], allowed });
            }
        }
        let lim = 80f64.to_radians();
        require_in(KEYS[3], state.q[3], -lim, lim, "in [-1.396, 1.396] rad (±80°)")?;
        require_in(KEYS[4], state.q[4], -lim, lim, "in [-1.396, 1.396] rad (±80°)")?;
        for i in 0..3 {
            require_in(KEYS[5 + i], state.v[i], -20.0, 20.0, "in [-20, 20] m/s")?;
        }
        for i in 3..5 {
            require_in(KEYS[5 + i], state.v[i], -20.0, 20.0, "in [-20, 20] rad/s")?;
        }
        let modes = core::array::from_fn(|i| self.mode_for_velocity(state.v[i]));
        Ok(PlantState { state, modes, t: 0.0 })
    }

    fn mode_for_velocity(&self, v: f64) -> AxisMode {
        if v > 0.0 {
            AxisMode::Sliding(1.0)
        } else if v < 0.0 {
            AxisMode::Sliding(-1.0)
        } else if self.config.friction {
            AxisMode::Stuck
        } else {
            AxisMode::Sliding(0.0)
        }
    }

    fn friction_forces(&self, modes: &[AxisMode; 3]) -> [f64; 3] {
        core::array::from_fn(|i| match modes[i] {
            AxisMode::Sliding(d) if self.config.friction && d > 0.0 => -self.coef.coulomb_pos[i],
            AxisMode::Sliding(d) if self.config.friction && d < 0.0 => self.coef.coulomb_neg[i],
            _ => 0.0,
        })
    }

    fn locks(modes: &[AxisMode; 3]) -> [bool; 5] {
        let l = |m: AxisMode| !matches!(m, AxisMode::Sliding(_));
        [l(modes[0]), l(modes[1]), l(modes[2]), false, false]
    }

    /// Voltages, the friction of the modes and the wind at time `t`.
    fn forces(&self, modes: &[AxisMode; 3], volts: [f64; 3], t: f64) -> Forces {
        self.forces_on(modes, volts, t, t)
    }

    /// The same, with the gusts that blow at time `gusts`.
    fn forces_on(&self, modes: &[AxisMode; 3], volts: [f64; 3], t: f64, gusts: f64) -> Forces {
        Forces { volts, friction: self.friction_forces(modes), wind: self.config.wind.force_on(t, gusts) }
    }

    /// `ẋ = f(x, u)` at time `t` in the current modes: `(q̇, q̈)`.
    pub fn derivative(&self, ps: &PlantState, volts: [f64; 3]) -> ([f64; 5], [f64; 5]) {
        let forces = self.forces(&ps.modes, volts, ps.t);
        let (a, _) =
            accelerations(&self.coef, &ps.state, &forces, self.config.damping, Self::locks(&ps.modes));
        (ps.state.v, a)
    }

    /// Accelerations and lock reactions of `s` at time `t` in `modes`, with the gusts of time
    /// `gusts`.
    fn eval(&self, s: &State, modes: &[AxisMode; 3], volts: [f64; 3], t: f64, gusts: f64) -> Eval {
        let forces = self.forces_on(modes, volts, t, gusts);
        accelerations(&self.coef, s, &forces, self.config.damping, Self::locks(modes))
    }

    /// Releases stuck axes whose holding force exceeds break-away, and end stops that would have
    /// to pull. A release changes the others' reactions, so this repeats (at most 4 passes).
    /// `known` is the evaluation of the current state and modes, when already computed; returns
    /// the evaluation in the final modes.
    fn update_modes(&self, ps: &mut PlantState, volts: [f64; 3], mut known: Option<Eval>) -> Eval {
        for _ in 0..4 {
            let e = known.take().unwrap_or_else(|| self.eval(&ps.state, &ps.modes, volts, ps.t, ps.t));
            let locks = Self::locks(&ps.modes);
            if !locks.iter().any(|l| *l) {
                return e;
            }
            let reaction = e.1;
            let mut changed = false;
            for i in 0..3 {
                let r = reaction[i];
                match ps.modes[i] {
                    AxisMode::Stuck => {
                        // The lock holds with force r; friction can supply [−α1, α2].
                        if r < -self.coef.coulomb_pos[i] {
                            ps.modes[i] = AxisMode::Sliding(1.0);
                            changed = true;
                        } else if r > self.coef.coulomb_neg[i] {
                            ps.modes[i] = AxisMode::Sliding(-1.0);
                            changed = true;
                        }
                    }
                    AxisMode::AtEndStop(upper) => {
                        // A lower stop can only push up (r ≥ 0), an upper one only down.
                        let pulls = if upper { r > 0.0 } else { r < 0.0 };
                        if pulls {
                            ps.modes[i] = if self.config.friction {
                                AxisMode::Stuck
                            } else {
                                AxisMode::Sliding(if upper { -1.0 } else { 1.0 })
                            };
                            changed = true;
                        }
                    }
                    AxisMode::Sliding(_) => {}
                }
            }
            if !changed {
                return e;
            }
        }
        self.eval(&ps.state, &ps.modes, volts, ps.t, ps.t)
    }

    /// How far each axis is from leaving its mode, positive while it stays: a sliding axis's
    /// speed in its direction (friction on) and its distance to the nearer end stop; a stuck
    /// axis's holding force inside the break-away range `[−α1, α2]`; an end stop's push.
    /// `reaction` are the lock reactions of `s` (used for locked axes only).
    fn margins(&self, s: &State, modes: &[AxisMode; 3], reaction: &[f64; 5]) -> [f64; 3] {
        core::array::from_fn(|i| match modes[i] {
            AxisMode::Sliding(d) => {
                let r = self.config.workspace.axis(Axis::ALL[i]);
                let stop = (r.max - s.q[i]).min(s.q[i] - r.min);
                if self.config.friction && d != 0.0 {
                    stop.min(d * s.v[i])
                } else {
                    stop
                }
            }
            AxisMode::Stuck => {
                (reaction[i] + self.coef.coulomb_pos[i]).min(self.coef.coulomb_neg[i] - reaction[i])
            }
            AxisMode::AtEndStop(upper) => {
                if upper {
                    -reaction[i]
                } else {
                    reaction[i]
                }
            }
        })
    }

    /// One RK4 step of length `h` from `ps` in its modes, with the gusts of time `gusts`; `k1` is
    /// the acceleration at its start.
    fn rk4(&self, ps: &PlantState, volts: [f64; 3], h: f64, gusts: f64, k1: &[f64; 5]) -> State {
        // Modes, hence friction and locks, are fixed over the step; only the wind depends on t.
        let locks = Self::locks(&ps.modes);
        let damping = self.config.damping;
        let mid = self.forces_on(&ps.modes, volts, ps.t + 0.5 * h, gusts);
        let end = Forces { wind: self.config.wind.force_on(ps.t + h, gusts), ..mid };
        let acc = |s: &State, f: &Forces| accelerations(&self.coef, s, f, damping, locks).0;
        let add = |v: &[f64; 5], a: &[f64; 5], c: f64| -> State {
            State {
                q: core::array::from_fn(|i| ps.state.q[i] + c * v[i]),
                v: core::array::from_fn(|i| ps.state.v[i] + c * a[i]),
            }
        };
        let s0 = ps.state;
        let s2 = add(&s0.v, k1, 0.5 * h);
        let k2 = acc(&s2, &mid);
        let s3 = add(&s2.v, &k2, 0.5 * h);
        let k3 = acc(&s3, &mid);
        let s4 = add(&s3.v, &k3, h);
        let k4 = acc(&s4, &end);
        State {
            q: core::array::from_fn(|i| {
                s0.q[i] + h / 6.0 * (s0.v[i] + 2.0 * s2.v[i] + 2.0 * s3.v[i] + s4.v[i])
            }),
            v: core::array::from_fn(|i| s0.v[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])),
        }
    }

    /// The mode changes at the end of a step to `next`: a sliding axis whose speed reached zero
    /// sticks, a locked axis keeps zero speed, an axis past an end stop is put on it (an
    /// inelastic hit, reported). True when a mode changed.
    fn settle(&self, modes: &mut [AxisMode; 3], next: &mut State, report: &mut StepReport) -> bool {
        let mut changed = false;
        for i in 0..3 {
            match modes[i] {
                AxisMode::Sliding(d) => {
                    if self.config.friction && d != 0.0 && d * next.v[i] <= 0.0 {
                        next.v[i] = 0.0;
                        modes[i] = AxisMode::Stuck;
                        changed = true;
                    }
                }
                AxisMode::Stuck | AxisMode::AtEndStop(_) => {
                    next.v[i] = 0.0;
                }
            }
            let r = self.config.workspace.axis(Axis::ALL[i]);
            let hit = if next.q[i] > r.max {
                Some((true, r.max))
            } else if next.q[i] < r.min {
                Some((false, r.min))
            } else {
                None
            };
            if let Some((upper, bound)) = hit {
                report.end_stop[i] = Some((upper, next.v[i]));
                next.q[i] = bound;
                next.v[i] = 0.0;
                modes[i] = AxisMode::AtEndStop(upper);
                changed = true;
            }
        }
        changed
    }

    /// Advances the plant by `dt` \[s\] with the voltages held constant (zero-order hold), in
    /// `substeps` RK4 steps. A mode change inside a substep (an axis sticking, breaking away,
    /// reaching or leaving an end stop) is located to within `1e-6` of the substep by regula falsi
    /// (Illinois) on the axes' margins, each trial a fresh RK4 step from the substep's start; the
    /// substep goes on from there in the new modes. A gust's start or end splits the substep too.
    /// So the substep length sets only the smooth integration's error, not when friction or a
    /// gust switches.
    pub fn step(&self, ps: &mut PlantState, volts: [f64; 3], dt: f64) -> StepReport {
        let mut report = StepReport::default();
        let n = self.config.substeps;
        let t0 = ps.t;
        let tol = 1e-6 * dt / n as f64;
        let mut known = None;
        for k in 0..n {
            let t_end = t0 + dt * (k + 1) as f64 / n as f64;
            let last = k + 1 == n;
            let mut events = 0;
            loop {
                let start = self.update_modes(ps, volts, known.take());
                // A gust's start or end splits the substep: the wind is smooth within each part.
                let gust = self.config.wind.next_change(ps.t, t_end);
                let t_seg = gust.unwrap_or(t_end);
                let h = t_seg - ps.t;
                let gusts = ps.t + 0.5 * h;
                let mut next = self.rk4(ps, volts, h, gusts, &start.0);
                let any_locked = Self::locks(&ps.modes).iter().any(|l| *l);
                // The end's evaluation: the reactions for the margins, and the next substep's k1.
                let reuse = !last && gust.is_none();
                let end = (any_locked || reuse).then(|| self.eval(&next, &ps.modes, volts, t_seg, gusts));
                let g0 = self.margins(&ps.state, &ps.modes, &start.1);
                let g1 = self.margins(&next, &ps.modes, &end.map_or([0.0; 5], |e| e.1));
                let candidate: [bool; 3] = core::array::from_fn(|i| g0[i] > 0.0 && g1[i] <= 0.0);
                if events < MAX_EVENTS && candidate.iter().any(|c| *c) {
                    events += 1;
                    let (tau, mut s, e) =
                        self.locate(ps, volts, &start.0, h, gusts, candidate, &g0, &g1, next, end, tol);
                    let changed = self.settle(&mut ps.modes, &mut s, &mut report);
                    ps.state = s;
                    known = if changed || (tau >= h && !reuse) { None } else { e };
                    if tau < h {
                        ps.t += tau;
                        continue;
                    }
                } else {
                    let changed = self.settle(&mut ps.modes, &mut next, &mut report);
                    ps.state = next;
                    known = if changed || !reuse { None } else { end };
                }
                if gust.is_some() {
                    ps.t = t_seg;
                    continue;
                }
                ps.t = t_end;
                break;
            }
        }
        report
    }

    /// The earliest time in `(0, h]` where a candidate axis's margin reaches zero, to within `tol`,
    /// and the state there (on the far side: its mode change is due) with its evaluation when
    /// computed.
    #[allow(clippy::too_many_arguments)]
    fn locate(
        &self,
        ps: &PlantState,
        volts: [f64; 3],
        k1: &[f64; 5],
        h: f64,
        gusts: f64,
        candidate: [bool; 3],
        g0: &[f64; 3],
        g1: &[f64; 3],
        next: State,
        end: Option<Eval>,
        tol: f64,
    ) -> (f64, State, Option<Eval>) {
        let worst =
            |g: &[f64; 3]| (0..3).filter(|i| candidate[*i]).map(|i| g[i]).fold(f64::INFINITY, f64::min);
        let needs_reaction = (0..3).any(|i| candidate[i] && !matches!(ps.modes[i], AxisMode::Sliding(_)));
        let (mut a, mut ga) = (0.0, worst(g0));
        let (mut b, mut gb, mut sb, mut eb) = (h, worst(g1), next, end);
        let mut side = 0;
        for _ in 0..60 {
            if b - a <= tol {
                break;
            }
            let mut c = (a * gb - b * ga) / (gb - ga);
            if !(c > a && c < b) {
                c = 0.5 * (a + b);
            }
            let s = self.rk4(ps, volts, c, gusts, k1);
            let e = needs_reaction.then(|| self.eval(&s, &ps.modes, volts, ps.t + c, gusts));
            let gc = worst(&self.margins(&s, &ps.modes, &e.map_or([0.0; 5], |e| e.1)));
            if gc <= 0.0 {
                (b, gb, sb, eb) = (c, gc, s, e);
                if side == -1 {
                    ga *= 0.5;
                }
                side = -1;
            } else {
                (a, ga) = (c, gc);
                if side == 1 {
                    gb *= 0.5;
                }
                side = 1;
            }
        }
        (b, sb, eb)
    }
}
