//! Gains for the crane of an experiment file (`crane design`): the paper's state feedback and
//! observer per axis (22)–(23), the swing observer (29)–(30) and the swing gain (39), with the
//! stability checks of section 4 and the gain margins of each loop.
//!
//! Table 3's gains belong to the paper's lab rig: on a crane a thousand times heavier they are
//! barely stable. The design here places the poles of `A − BK` and `A − LC` (21) per axis, or
//! solves a discrete LQR for `K` ([`crane_control::design`]), from the crane's own model (19).
//!
//! **Default bandwidth.** A double real pole at `ω` for `A − BK`, the observer's at `2.5·ω`:
//!
//! ```text
//! ω = min(20 rad/s, √(0.05·F_u·u_max / ((M + m)·Δq)))
//! ```
//!
//! 20 rad/s is the paper's lab bandwidth (Table 3 puts its poles at 12–47 rad/s); the second bound
//! keeps the position gain `k1 ≈ (M + m)·ω²/F_u` from turning one encoder count `Δq` into more than
//! 5 % of the drive's limit `u_max` (a 17 t gantry with a 1 mm encoder gets about 5 rad/s). The
//! observer poles stay within `|z| ≥ 0.3` of the sample rate.
//!
//! **Swing gain.** `k_θ = max(2·ζ_θ·√(g·l), 1.65·|l̇|max)`: the correction (39) adds `k_θ·θ̇` to the
//! trolley's acceleration, which damps the pendulum `l·θ̈ + g·θ = −ẍ` with ratio
//! `ζ_θ = k_θ/(2·√(g·l))`, on the plan's mean rope length `l`; Table 3's 0.17 on the lab's 0.15 m
//! is `ζ_θ = 0.07`, the default. The second bound is condition (43) with a 10 % margin.
//!
//! **Swing observer.** A double pole at seven times the pendulum's frequency on the plan's shortest
//! rope, at most Table 3's ([`swing_observer`]).
//!
//! **Margins.** With the gains fixed, the true drive gain `b1` scaled by `γ`: the range of `γ`
//! over which the loop with its observer (the 4×4 matrix of plant and estimate) stays stable, in
//! dB. It covers a mass, a voltage gain or a gear ratio the design did not know.

use crane_control::controller::{AxisGains, DesignReport};
use crane_control::design::{dlqr, place_feedback, place_observer, Poles};
use crane_control::linalg::{spectral_radius_bound, Mat};
use crane_control::model::AxisModel;
use crane_control::ControllerConfig;
use crane_model::Axis;

use crate::experiment::{Drive, Experiment};

/// How to choose the state feedback `K` of (22).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Feedback {
    /// The default bandwidth of the module doc.
    Default,
    /// Two real continuous poles per axis, the same for every axis [rad/s, negative].
    Poles([f64; 2]),
    /// Discrete LQR on the axis model: weights on position error² [1/m²], velocity error²
    /// [1/(m/s)²] and command² [1/unit²].
    Lqr([f64; 3]),
}

/// What to design.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spec {
    /// `K` per axis.
    pub feedback: Feedback,
    /// The observer's poles [rad/s, negative], both axes' the same; `None`: 2.5 times the
    /// feedback's.
    pub observer: Option<[f64; 2]>,
    /// `ζ_θ` of the swing gain \[-\].
    pub swing_damping: f64,
}

impl Default for Spec {
    fn default() -> Self {
        Spec { feedback: Feedback::Default, observer: None, swing_damping: 0.07 }
    }
}

impl Spec {
    /// The options of a design as a user gave them, checked: `poles` two negative poles \[rad/s\]
    /// (they win over `lqr`), `lqr` three weights (finite, >= 0, the command's > 0), `observer`
    /// two negative poles, `swing_damping` in (0, 2]. `name` spells an option as the caller's
    /// users write it (`--poles` on the command line, `poles=` in Python) in the message.
    pub fn checked(
        poles: Option<&[f64]>,
        lqr: Option<&[f64]>,
        observer: Option<&[f64]>,
        swing_damping: f64,
        name: &dyn Fn(&str) -> String,
    ) -> Result<Spec, String> {
        for (what, v, n) in [("poles", poles, 2), ("observer_poles", observer, 2), ("lqr", lqr, 3)] {
            if let Some(v) = v.filter(|v| v.len() != n) {
                return Err(format!("{} {v:?}: give {n} comma-separated numbers", name(what)));
            }
        }
        let negative = |p: &[f64]| p.iter().all(|v| v.is_finite() && *v < 0.0);
        for (what, v) in [("poles", poles), ("observer_poles", observer)] {
            if let Some(p) = v.filter(|p| !negative(p)) {
                return Err(format!("{} {p:?}: every value must be finite and negative [rad/s]", name(what)));
            }
        }
        if let Some(w) = lqr.filter(|w| w.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || w[2] <= 0.0) {
            return Err(format!(
                "{} {w:?}: the weights must be finite and >= 0, the command's > 0",
                name("lqr")
            ));
        }
        if !(swing_damping.is_finite() && swing_damping > 0.0 && swing_damping <= 2.0) {
            return Err(format!("{} {swing_damping}: must be in (0, 2]", name("swing_damping")));
        }
        let feedback = match (poles, lqr) {
            (Some(p), _) => Feedback::Poles([p[0], p[1]]),
            (None, Some(w)) => Feedback::Lqr([w[0], w[1], w[2]]),
            (None, None) => Feedback::Default,
        };
        Ok(Spec { feedback, observer: observer.map(|p| [p[0], p[1]]), swing_damping })
    }
}

/// A design and its checks.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// The gains, in the experiment's controller.
    pub controller: ControllerConfig,
    /// Feedback and observer poles per axis [rad/s] (continuous equivalents, `ln z / Ts`).
    pub poles: [([f64; 2], [f64; 2]); 3],
    /// The spectral radii of section 4.
    pub report: DesignReport,
    /// Gain margin per axis: the factors `[γ_lo, γ_hi]` on the drive gain within which the loop
    /// stays stable \[-\].
    pub margins: [[f64; 2]; 3],
    /// The rope length the swing gain was designed for \[m\].
    pub rope: f64,
}

/// Designs the gains for the crane the experiment's controller believes in ([`Experiment::description`]).
pub fn design(exp: &Experiment, spec: &Spec) -> Result<Design, String> {
    let mut cfg = exp.controller();
    let ts = cfg.ts;
    let p = cfg.params;
    // The encoders the experiment was validated with (the supervisor keeps their resolution).
    let resolution = exp.supervisor.resolution;
    let mut poles = [([0.0; 2], [0.0; 2]); 3];
    // The fastest a pole of the observer may be: |z| ≥ 0.3.
    let fastest = -(0.3f64).ln() / ts;
    for axis in Axis::ALL {
        let i = axis as usize;
        let a = p.axis(axis);
        let m = AxisModel::discretize(a, ts);
        let moving = a.effective_mass() + p.load_mass;
        let quant = (0.05 * a.force_per_volt() * cfg.command_limit[i] / (moving * resolution[i])).sqrt();
        let omega = quant.min(20.0);
        let (k, fb) = match spec.feedback {
            Feedback::Default => (place(&m, [-omega, -omega])?, [-omega, -omega]),
            Feedback::Poles(s) => (place(&m, s)?, s),
            Feedback::Lqr([qp, qv, r]) => {
                let k = dlqr(&m, [[qp, 0.0], [0.0, qv]], r).ok_or_else(|| {
                    format!(
                        "axis {}: the LQR weights {qp}, {qv}, {r} have no stabilising solution",
                        axis.name()
                    )
                })?;
                (k, continuous(&m, k, ts))
            }
        };
        let obs = spec.observer.unwrap_or_else(|| fb.map(|s| (2.5 * s).max(-fastest)));
        for s in obs.iter().chain(fb.iter()) {
            if !(s.is_finite() && *s < 0.0) {
                return Err(format!("axis {}: pole {s} rad/s is invalid: must be negative", axis.name()));
            }
        }
        let l = place_observer(&m, Poles::real((obs[0] * ts).exp(), (obs[1] * ts).exp()));
        cfg.gains[i] = AxisGains { feedback: k, observer: l };
        poles[i] = (fb, obs);
    }
    // The swing gain on the plan's mean rope.
    // The swing observer on the plan's shortest rope (its start and every move's lift and end).
    let (rope, shortest, hoist) = match &exp.drive {
        Drive::ClosedLoop(plan) => {
            let ropes: Vec<f64> = plan.moves().iter().flat_map(|m| [m.rope_lift, m.rope_end]).collect();
            let mean = (ropes.iter().sum::<f64>() + plan.start()[2]) / (ropes.len() as f64 + 1.0);
            let shortest = ropes.iter().copied().fold(plan.start()[2], f64::min);
            (mean, shortest, plan.max_hoist_speed())
        }
        Drive::OpenLoop(_) => (exp.initial.q[2], exp.initial.q[2], 0.0),
    };
    let k_theta = (2.0 * spec.swing_damping * (p.gravity * rope).sqrt()).max(1.65 * hoist.abs());
    cfg.swing_gain = [k_theta; 2];
    cfg.swing_observer = swing_observer(ts, p.gravity, shortest);
    let report =
        crane_control::check(&cfg).map_err(|e| format!("the designed gains fail the checks: {e}"))?;
    let margins = core::array::from_fn(|i| {
        let m = crane_control::controller::axis_models(&cfg)[i];
        gain_margin(&m, cfg.gains[i])
    });
    Ok(Design { controller: cfg, poles, report, margins, rope })
}

/// The swing observer (29)–(30) for a crane: a double pole of `A_Oθ − L_Oθ·C_Oθ` at
/// `z = max(0.5, e^{−7·ω_p·Ts})`, seven times the pendulum's frequency `ω_p = √(g/l)` on the
/// shortest rope `l` of the plan, or Table 3's `z = 0.5` (69 rad/s at 10 ms) where that is
/// slower: `L_Oθ = [2·(1 − z), (1 − z)²/Ts]`, Table 3's `[1, 25]` on the lab rig (whose 0.1 m
/// rope gives 69.3 rad/s). Seven times keeps the estimate's lag at the pendulum's frequency near
/// 16°; a faster observer only passes more of the angle encoder's counts on, each a kick of the
/// swing-rate estimate that grows with the pole squared: on the 10 m gantry Table 3's turned each
/// 0.088° count into 0.038 rad/s of swing rate, which `lqr`'s rate gain made 39 kN of a 20 kN
/// limit, and ten times the pendulum's frequency still left `lqr` 6 % of the limit of chatter in
/// cruise (issue 22 asks at most 5 %; seven times, under 4 %).
pub fn swing_observer(ts: f64, gravity: f64, rope: f64) -> [f64; 2] {
    let z = (-7.0 * (gravity / rope).sqrt() * ts).exp().max(0.5);
    [2.0 * (1.0 - z), (1.0 - z) * (1.0 - z) / ts]
}

fn place(m: &AxisModel, s: [f64; 2]) -> Result<[f64; 2], String> {
    let ts = m.ts;
    let k = place_feedback(m, Poles::real((s[0] * ts).exp(), (s[1] * ts).exp()));
    if k.iter().all(|v| v.is_finite()) {
        Ok(k)
    } else {
        Err(format!("poles {s:?} rad/s cannot be placed"))
    }
}

/// The continuous equivalents `ln z / Ts` of the poles of `A − BK` (real parts when complex).
fn continuous(m: &AxisModel, k: [f64; 2], ts: f64) -> [f64; 2] {
    let z = crane_control::linalg::eigenvalues(&crane_control::design::tracking_matrix(m, k));
    z.map(|(re, im)| (re * re + im * im).sqrt().ln() / ts)
}

/// The spectral radius of the loop with its observer when the true drive gain is `γ·b1`:
/// state `[x, x̂]`, `x⁺ = A·x − γ·B·K·x̂`, `x̂⁺ = L·C·x + (A − B·K − L·C)·x̂`.
fn loop_radius(m: &AxisModel, g: AxisGains, gamma: f64) -> f64 {
    let (k, l) = (g.feedback, g.observer);
    let (ts, a1, b1) = (m.ts, m.a1, m.b1);
    let big: Mat<4> = [
        [1.0, ts, 0.0, 0.0],
        [0.0, a1, -gamma * b1 * k[0], -gamma * b1 * k[1]],
        [l[0], 0.0, 1.0 - l[0], ts],
        [l[1], 0.0, -b1 * k[0] - l[1], a1 - b1 * k[1]],
    ];
    spectral_radius_bound(&big)
}

/// `[γ_lo, γ_hi]`: the factors on the drive gain at which the loop loses stability (bisection on
/// the loop's spectral radius between 1e-3 and 1e3; the ends when it holds there).
pub(crate) fn gain_margin(m: &AxisModel, g: AxisGains) -> [f64; 2] {
    let stable = |gamma: f64| loop_radius(m, g, gamma) < 1.0;
    let edge = |mut inside: f64, mut outside: f64| {
        if stable(outside) {
            return outside;
        }
        for _ in 0..40 {
            let mid = (inside * outside).sqrt();
            if stable(mid) {
                inside = mid;
            } else {
                outside = mid;
            }
        }
        (inside * outside).sqrt()
    };
    if !stable(1.0) {
        return [1.0, 1.0];
    }
    [edge(1.0, 1e-3), edge(1.0, 1e3)]
}

/// The design as the `[controller]` section of an experiment file.
pub fn to_toml(d: &Design, source: &str) -> String {
    use std::fmt::Write as _;
    let c = &d.controller;
    let mut s = String::new();
    let _ = writeln!(s, "# Gains from `crane design {source}` for the crane of that file (Ts = {} s).", c.ts);
    let _ = writeln!(s, "# Paste into the experiment file, replacing its [controller] gains.");
    let _ = writeln!(s, "[controller]");
    let _ = writeln!(s, "swing_observer = [{:e}, {:e}]", c.swing_observer[0], c.swing_observer[1]);
    let _ = writeln!(s, "swing_gain = [{:e}, {:e}]", c.swing_gain[0], c.swing_gain[1]);
    for axis in Axis::ALL {
        let g = c.gains[axis as usize];
        let _ = writeln!(s, "\n[controller.{}]", axis.name());
        let _ = writeln!(s, "feedback = [{:e}, {:e}]", g.feedback[0], g.feedback[1]);
        let _ = writeln!(s, "observer = [{:e}, {:e}]", g.observer[0], g.observer[1]);
    }
    s
}

/// The design and its checks in words.
pub fn describe(d: &Design) -> String {
    use std::fmt::Write as _;
    let c = &d.controller;
    let units = c.params.command_units();
    let mut s = String::new();
    let _ = writeln!(s, "design (Ts = {} s), section 4 checks and gain margins:", c.ts);
    let _ = writeln!(
        s,
        "  axis  poles A-BK [rad/s]    poles A-LC [rad/s]    rho(A-BK) rho(A-LC) rho(A-BK-LC)  gain margin"
    );
    for axis in Axis::ALL {
        let i = axis as usize;
        let (fb, ob) = d.poles[i];
        let a = &d.report.axes[i];
        let [lo, hi] = d.margins[i];
        let db = |g: f64| 20.0 * g.log10();
        let _ = writeln!(
            s,
            "  {:<4}  {:>8.2} {:>8.2}     {:>8.2} {:>8.2}     {:>9.4} {:>9.4} {:>12.4}  {}..x{:.1} ({}/{:+.1} dB)",
            axis.name(),
            fb[0],
            fb[1],
            ob[0],
            ob[1],
            a.tracking,
            a.estimation,
            a.controller_error,
            if lo <= 1.001e-3 { "<x0.001".to_string() } else { format!("x{lo:.3}") },
            hi,
            if lo <= 1.001e-3 { "<-60".to_string() } else { format!("{:+.1}", db(lo)) },
            db(hi)
        );
        let g = c.gains[i];
        let _ = writeln!(
            s,
            "        K = [{:.4e} {u}/m, {:.4e} {u}/(m/s)], L = [{:.4e}, {:.4e} 1/s]",
            g.feedback[0],
            g.feedback[1],
            g.observer[0],
            g.observer[1],
            u = units[i]
        );
    }
    let _ = writeln!(
        s,
        "  swing observer rho = {:.4} (L = [{}, {}]); swing gain k_theta = {:.4} m/s per rad/s on a {:.3} m rope \
         (zeta = {:.3})",
        d.report.swing_observer,
        c.swing_observer[0],
        c.swing_observer[1],
        c.swing_gain[0],
        d.rope,
        c.swing_gain[0] / (2.0 * (c.params.gravity * d.rope).sqrt())
    );
    s
}
