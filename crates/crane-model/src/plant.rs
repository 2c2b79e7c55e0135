//! The simulated crane: the dynamics of [`crate::dynamics`], Coulomb friction with stiction (15),
//! end stops, wind on the load, and a fixed-step RK4 integrator held over one sample.
//!
//! Friction and end stops make the plant hybrid. Each actuated axis is in one of three modes
//! ([`AxisMode`]); modes change only between substeps, so every RK4 step integrates a smooth
//! system:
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
        let mut f = self.constant;
        if self.random.is_none() && self.gusts.iter().all(Option::is_none) {
            return f;
        }
        for g in self.gusts.iter().flatten() {
            if t >= g.start && t < g.start + g.duration {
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
    /// RK4 substeps per sample (default 10 per `Ts = 0.01 s`).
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
            substeps: 10,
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
        Forces { volts, friction: self.friction_forces(modes), wind: self.config.wind.force(t) }
    }

    /// `ẋ = f(x, u)` at time `t` in the current modes: `(q̇, q̈)`.
    pub fn derivative(&self, ps: &PlantState, volts: [f64; 3]) -> ([f64; 5], [f64; 5]) {
        let forces = self.forces(&ps.modes, volts, ps.t);
        let (a, _) =
            accelerations(&self.coef, &ps.state, &forces, self.config.damping, Self::locks(&ps.modes));
        (ps.state.v, a)
    }

    /// Releases stuck axes whose holding force exceeds break-away, and end stops that would have
    /// to pull. A release changes the others' reactions, so this repeats (at most 4 passes).
    fn update_modes(&self, ps: &mut PlantState, volts: [f64; 3]) {
        for _ in 0..4 {
            let locks = Self::locks(&ps.modes);
            if !locks.iter().any(|l| *l) {
                return;
            }
            let forces = self.forces(&ps.modes, volts, ps.t);
            let (_, reaction) = accelerations(&self.coef, &ps.state, &forces, self.config.damping, locks);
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
                return;
            }
        }
    }

    fn rk4(&self, ps: &PlantState, volts: [f64; 3], h: f64) -> State {
        // Modes, hence friction and locks, are fixed over the substep; only the wind depends on t.
        let base = self.forces(&ps.modes, volts, ps.t);
        let forces_at = |t: f64| Forces { wind: self.config.wind.force(t), ..base };
        let locks = Self::locks(&ps.modes);
        let damping = self.config.damping;
        let eval = |s: &State, t: f64| -> ([f64; 5], [f64; 5]) {
            let (a, _) = accelerations(&self.coef, s, &forces_at(t), damping, locks);
            (s.v, a)
        };
        let add = |s: &State, k: &([f64; 5], [f64; 5]), c: f64| -> State {
            State {
                q: core::array::from_fn(|i| s.q[i] + c * k.0[i]),
                v: core::array::from_fn(|i| s.v[i] + c * k.1[i]),
            }
        };
        let s0 = ps.state;
        let t = ps.t;
        let k1 = eval(&s0, t);
        let k2 = eval(&add(&s0, &k1, 0.5 * h), t + 0.5 * h);
        let k3 = eval(&add(&s0, &k2, 0.5 * h), t + 0.5 * h);
        let k4 = eval(&add(&s0, &k3, h), t + h);
        State {
            q: core::array::from_fn(|i| {
                s0.q[i] + h / 6.0 * (k1.0[i] + 2.0 * k2.0[i] + 2.0 * k3.0[i] + k4.0[i])
            }),
            v: core::array::from_fn(|i| {
                s0.v[i] + h / 6.0 * (k1.1[i] + 2.0 * k2.1[i] + 2.0 * k3.1[i] + k4.1[i])
            }),
        }
    }

    /// Advances the plant by `dt` \[s\] with the voltages held constant (zero-order hold), in
    /// `substeps` RK4 steps. Mode changes and end-stop hits happen between substeps.
    pub fn step(&self, ps: &mut PlantState, volts: [f64; 3], dt: f64) -> StepReport {
        let mut report = StepReport::default();
        let n = self.config.substeps;
        let h = dt / n as f64;
        let t0 = ps.t;
        for k in 0..n {
            self.update_modes(ps, volts);
            let mut next = self.rk4(ps, volts, h);
            for i in 0..3 {
                match ps.modes[i] {
                    AxisMode::Sliding(d) => {
                        if self.config.friction && d != 0.0 && d * next.v[i] <= 0.0 {
                            next.v[i] = 0.0;
                            ps.modes[i] = AxisMode::Stuck;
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
                    ps.modes[i] = AxisMode::AtEndStop(upper);
                }
            }
            ps.state = next;
            ps.t = t0 + dt * (k + 1) as f64 / n as f64;
        }
        report
    }
}
