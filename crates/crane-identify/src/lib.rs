//! Identification of the paper's axis model from a measured log: per axis `x`, `y`, `l`, the
//! independent joint model (7)–(9) with Coulomb friction (15),
//!
//! ```text
//! J_e·q̈ + B_e·q̇ + f(q̇) = K_e·u − r_g·R_p·(the load's pull on the axis)
//! f(q̇) = α1 for q̇ > 0, −α2 for q̇ < 0
//! ```
//!
//! in Table 1's units. Unknown: `J_e` (`inertia`) \[kg·m\], `B_e` (`damping`) \[N·s\], `α1`
//! (`coulomb_pos`), `α2` (`coulomb_neg`) \[N·m\] of each axis, and the load mass `m` \[kg\];
//! given: `K_e`, `r_g`, `R_p` and `g` ([`Prior`]). The fit works in force units (divided by
//! `r_g·R_p`, reading notes §2, as `crane_model::plant` does) and converts back.
//!
//! **Method.** Linear least squares on window integrals (the module `regress`): each window of
//! 0.5 s multiplies the axis equation by a modulating function and integrates by parts, so the
//! positions enter only through integrals and the quantised encoders are never differentiated.
//! The one thing the data do not give directly, when in a sample interval an axis reverses (and
//! its Coulomb force flips), comes first from a smoothed velocity and then, twice, from the fitted
//! model itself (a local fit of the model's trajectory to the positions around each reversal);
//! the smoothed guess alone costs 1–3 % of inertia. The intervals are 95 % ones from a
//! heteroscedasticity-and-autocorrelation-consistent covariance (overlapping windows share
//! noise); they cover the noise, not a crane that does not follow the model. The fitted axes are
//! then run with the measured voltage as a check (R², RMS of the velocity).
//!
//! **The load.** With both swing angles in the log, the load's pull on a trolley axis is the
//! horizontal rope force `m·p̈` of eqs. (1)–(5) (the module `signals`), and `m` is found from the
//! trolley axes: the swing makes the load's acceleration differ from the trolley's. On the hoist
//! the load's weight `m·g` is a constant force, as indistinguishable from the Coulomb terms as
//! they are from each other's sum: the hoist alone identifies only `α1 − m·g` and `α2 + m·g`, so
//! the hoist's friction is only as good as `m` (its interval includes `m`'s). Without angles the
//! load is taken as moving rigidly with the trolley and `m` as given; a swinging load then biases
//! the trolley axes' inertia (by 1–6 % on the shipped excitation).
//!
//! **Failures.** An axis the data cannot identify (no voltage change, no motion, motion in one
//! direction only, the voltage pinned at its limit, an end stop most of the time, an
//! ill-conditioned or imprecise regression) is reported with the reason; the other axes are still
//! fitted. [`Identification::ok`] is true only when all three are, and only then does
//! [`Identification::toml`] give the fragment (unless asked for a partial one).

mod linalg;
mod regress;
mod signals;
mod simulate;

pub mod data;

use std::fmt::Write as _;

use crane_model::params::Num;
use crane_model::{Axis, CraneParams};
use serde::Serialize;

pub use crane_runtime::FileError;
pub use data::{parse_log, read_log, LogData};

/// What `identify` is told rather than finds: `K_e`, `r_g`, `R_p` of each axis and `g` (in
/// `params`), the command limit, and the values a fit falls back to (the load mass when the
/// swing is not measured). A plain value: an experiment file's `[crane]` section is one way to
/// give it (`crane_sim::prior`), Table 1 another ([`Prior::table1`]).
#[derive(Clone, Debug, PartialEq)]
pub struct Prior {
    /// The crane as known (Table 1 where nothing else is known).
    pub params: CraneParams,
    /// The drives' command limits \[V\] (24 V by default).
    pub voltage_limit: [f64; 3],
    /// Where it came from, for the report.
    pub source: String,
}

impl Prior {
    /// Table 1 with `m = 0.8 kg`, 24 V.
    pub fn table1() -> Self {
        Prior {
            params: CraneParams::default(),
            voltage_limit: [24.0; 3],
            source: "Table 1 (no --crane file)".into(),
        }
    }
}

use linalg::{least_squares, Solution};
use regress::{Motion, Rows};
use signals::Signals;
use simulate::AxisModel;

/// How the fit is made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Use the swing angles, when the log has them, for the load's coupling (default true).
    pub coupling: bool,
    /// Width of the integration windows \[s\] (default 0.5; below 1 ms the default).
    pub window: f64,
    /// Spacing of the windows \[s\] (default 0.125; at most `window`, below 0.1 ms a quarter
    /// of it).
    pub hop: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options { coupling: true, window: 0.5, hop: 0.125 }
    }
}

/// An estimate and the half-width of its 95 % confidence interval, in the same unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Half-width of the 95 % confidence interval.
    pub ci95: f64,
}

/// The fitted parameters of one axis, Table 1 units.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AxisFit {
    /// `J_e` \[kg·m\].
    pub inertia: Estimate,
    /// `B_e` \[N·s\].
    pub damping: Estimate,
    /// `α1` \[N·m\].
    pub coulomb_pos: Estimate,
    /// `α2` \[N·m\].
    pub coulomb_neg: Estimate,
    /// Windows the regression used.
    pub windows: usize,
    /// Condition number of the regression (unit-norm columns).
    pub condition: f64,
    /// R² of the measured velocity by the fitted axis simulated with the measured voltage.
    pub r2: f64,
    /// RMS of that velocity's error \[m/s\].
    pub rms: f64,
}

/// One axis: the fit, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AxisOutcome {
    /// `x`, `y` or `l`.
    pub axis: &'static str,
    /// The fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<AxisFit>,
    /// Why the data do not identify the axis.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The load mass and where it came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LoadMass {
    /// `m` \[kg\].
    pub value: f64,
    /// Half-width of its 95 % confidence interval \[kg\], when identified.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ci95: Option<f64>,
    /// True when the data gave it, false when it is the given value.
    pub identified: bool,
    /// How it was found, or why not.
    pub note: String,
}

/// Measured and simulated velocity of one axis, for a figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Validation {
    /// Sample times \[s\].
    pub t: Vec<f64>,
    /// Velocity from the encoder (local quadratic fit) \[m/s\].
    pub measured: Vec<f64>,
    /// The fitted axis simulated with the measured voltage, its velocity estimated from its
    /// positions by the same local fit \[m/s\].
    pub simulated: Vec<f64>,
    /// The voltage \[V\].
    pub volts: Vec<f64>,
}

/// The result of [`identify`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Identification {
    /// The log.
    pub file: String,
    /// Samples in it.
    pub samples: usize,
    /// Its duration \[s\].
    pub duration_s: f64,
    /// The columns read for the positions and angles.
    pub columns: Vec<String>,
    /// True when the load's coupling from the swing angles is part of the fit.
    pub coupling: bool,
    /// What that means here.
    pub coupling_note: String,
    /// Where `K_e`, `r_g`, `R_p`, `g` (and a fallback load mass) came from.
    pub given: String,
    /// The load mass.
    pub load_mass: LoadMass,
    /// `x`, `y`, `l`.
    pub axes: Vec<AxisOutcome>,
    /// What the user should know although the fit went through.
    pub warnings: Vec<String>,
    /// Window width used \[s\].
    pub window_s: f64,
    /// The crane: the fit where there is one, the given values elsewhere.
    #[serde(skip)]
    pub params: CraneParams,
    /// Velocity check per axis (none for an axis without a fit).
    #[serde(skip)]
    pub validation: Vec<Option<Validation>>,
}

/// Largest condition number accepted.
const MAX_CONDITION: f64 = 2e3;
/// Largest relative 95 % interval of `J_e` and `B_e` accepted.
const MAX_RELATIVE_CI: f64 = 0.25;
/// Largest relative 95 % interval of `m` for it to count as identified.
const MAX_MASS_CI: f64 = 0.05;
/// Least usable motion per axis and per direction \[s\].
const MIN_MOVING: f64 = 1.0;
/// Least motion in each direction \[s\].
const MIN_DIRECTION: f64 = 0.5;
/// Fewest windows per axis.
const MIN_WINDOWS: usize = 12;
/// Fraction of samples at the voltage limit that makes an axis saturated.
const SATURATED: f64 = 0.5;
/// Fraction of the log at an end stop that makes an axis unusable.
const AT_END_STOP: f64 = 0.25;
/// 97.5 % quantile of the normal distribution.
const Z95: f64 = 1.959_964;

const PARAM_NAMES: [&str; 5] =
    ["inertia (J_e)", "damping (B_e)", "coulomb_pos (α1)", "coulomb_neg (α2)", "load_mass (m)"];

/// Refinements of the reversal times by the fitted model (see `regress::Motion::refine`).
const REFINEMENTS: usize = 2;

/// A fit in force units: `θ = [I, B, α1, α2]` (`I = M + m`), the covariance of `[θ, m]`, the
/// condition number.
type ForceFit = (Vec<f64>, Vec<Vec<f64>>, f64);

/// One pass of the regressions over given reversal times.
struct Pass {
    errors: [Option<String>; 3],
    rows: [Rows; 3],
    fits: [Option<ForceFit>; 3],
    mass: LoadMass,
    warnings: Vec<String>,
}

/// Identifies the crane's axes from a log; `prior` gives what is not identified.
pub fn identify(data: &LogData, prior: &Prior, options: &Options) -> Identification {
    // Windows of at least a millisecond, at least one window width apart at most.
    let d = Options::default();
    let window = if options.window.is_finite() && options.window >= 1e-3 { options.window } else { d.window };
    let hop =
        if options.hop.is_finite() && options.hop >= 1e-4 { options.hop.min(window) } else { window / 4.0 };
    let options = &Options { coupling: options.coupling, window, hop };
    let p = &prior.params;
    let s = Signals::new(data, options.coupling, p, prior.voltage_limit);
    let n = s.len();
    let duration = s.t[n - 1] - s.t[0];
    let mut warnings = Vec::new();
    let coupling_note = match (&data.theta, options.coupling) {
        (Some(_), true) => "the load's swing (from the angle columns) is part of the fit".to_string(),
        (Some(_), false) => "switched off: the load is taken as rigid, its mass as given".to_string(),
        (None, _) => {
            "the log has no swing angle columns: the load is taken as rigid (no coupling), its mass as \
                      given; a swinging load biases the fit"
                .to_string()
        }
    };
    let mut screened: [Option<String>; 3] = Default::default();
    for (i, e) in screened.iter_mut().enumerate() {
        if let Err(m) = screen(&s, i, prior, duration, &mut warnings) {
            *e = Some(m);
        }
    }
    let fv: [f64; 3] = Axis::ALL.map(|a| p.axis(a).force_per_volt());
    let mut motion: [Motion; 3] = core::array::from_fn(|i| Motion::from_velocity(&s.t, &s.v[i]));
    let mut pass = fit_pass(&s, &motion, &screened, prior, options, &fv);
    for _ in 0..REFINEMENTS {
        for i in 0..3 {
            if let (None, Some((theta, _, _))) = (&pass.errors[i], &pass.fits[i]) {
                let (model, ext) = simulated(&s, i, theta, pass.mass.value, fv[i]);
                if model.inertia > 0.0 && model.damping > 0.0 {
                    motion[i] = motion[i].refine(&s, i, &model, &ext);
                }
            }
        }
        pass = fit_pass(&s, &motion, &screened, prior, options, &fv);
    }
    warnings.extend(pass.warnings.iter().cloned());
    let Pass { errors, rows, fits, mass, .. } = pass;

    // Physical units, checks, and the simulated velocity.
    let mut params = *p;
    params.load_mass = mass.value;
    let mut axes = Vec::new();
    let mut validation = Vec::new();
    for i in 0..3 {
        let axis = Axis::ALL[i];
        let name = axis.name();
        let mut outcome = AxisOutcome { axis: name, fit: None, error: errors[i].clone() };
        let mut val = None;
        if let (None, Some((theta, cov, cond))) = (&errors[i], &fits[i]) {
            match physical(i, theta, cov, *cond, p, mass.value, fv[i], prior.voltage_limit[i], &mut warnings)
            {
                Err(e) => outcome.error = Some(e),
                Ok(mut fit) => {
                    let (model, ext) = simulated(&s, i, theta, mass.value, fv[i]);
                    // Seen through the same local fit as the measured velocity.
                    let (_, x) = simulate::run(&s.t, &s.u[i], &ext, &model, s.v[i][0]);
                    let (sim, _) = signals::local_quadratic(&s.t, &x, signals::HALF);
                    let keep: Vec<bool> = s.end_stop[i].iter().map(|e| !e).collect();
                    let (r2, e_rms) = goodness(&s.v[i], &sim, &keep);
                    fit.r2 = r2;
                    fit.rms = e_rms;
                    fit.windows = rows[i].len();
                    let ax = params.axis_mut(axis);
                    ax.inertia = fit.inertia.value;
                    ax.damping = fit.damping.value;
                    ax.coulomb_pos = fit.coulomb_pos.value;
                    ax.coulomb_neg = fit.coulomb_neg.value;
                    outcome.fit = Some(fit);
                    val = Some(Validation {
                        t: s.t.clone(),
                        measured: s.v[i].clone(),
                        simulated: sim,
                        volts: s.u[i].clone(),
                    });
                }
            }
        }
        axes.push(outcome);
        validation.push(val);
    }
    Identification {
        file: data.file.clone(),
        samples: n,
        duration_s: duration,
        columns: data.sources.clone(),
        coupling: s.coupled,
        coupling_note,
        given: prior.source.clone(),
        load_mass: mass,
        axes,
        warnings,
        window_s: options.window,
        params,
        validation,
    }
}

/// The regressions over given reversal times: the trolley axes alone (conditioning, residual
/// scale), then together with the shared load mass, then the hoist with that mass.
fn fit_pass(
    s: &Signals,
    motion: &[Motion; 3],
    screened: &[Option<String>; 3],
    prior: &Prior,
    options: &Options,
    fv: &[f64; 3],
) -> Pass {
    let p = &prior.params;
    let mut warnings = Vec::new();
    let mut errors = screened.clone();
    let mut rows: [Rows; 3] = Default::default();
    for i in 0..3 {
        if errors[i].is_none() {
            rows[i] = regress::rows(s, i, &motion[i], options.window, options.hop);
            if let Err(e) = check_rows(&rows[i], options) {
                errors[i] = Some(e);
            }
        }
    }
    let lags = (options.window / options.hop).ceil() as usize;
    let mut sigma = [1.0; 3];
    for i in 0..2 {
        if errors[i].is_some() {
            continue;
        }
        match solve_axis(&rows[i], fv[i], None, 0.0) {
            Err(e) => errors[i] = Some(e),
            Ok(sol) => sigma[i] = rms(&sol.residuals).max(1e-300),
        }
    }
    let trolley: Vec<usize> = (0..2).filter(|&i| errors[i].is_none()).collect();
    let mut mass = LoadMass { value: p.load_mass, ci95: None, identified: false, note: String::new() };
    let mut mass_var = 0.0;
    let mut fits: [Option<ForceFit>; 3] = [None, None, None];
    if s.coupled && !trolley.is_empty() {
        match solve_trolley_with_mass(&rows, &trolley, fv, &sigma, lags) {
            Some((theta, cov, cond)) => {
                let k = theta.len() - 1;
                let m = theta[k];
                let ci = Z95 * cov[k][k].max(0.0).sqrt();
                if m > 0.0 && ci <= MAX_MASS_CI * m && cond < MAX_CONDITION {
                    mass = LoadMass {
                        value: m,
                        ci95: Some(ci),
                        identified: true,
                        note: format!(
                            "from the swing's pull on {}",
                            trolley.iter().map(|&i| Axis::ALL[i].name()).collect::<Vec<_>>().join(" and ")
                        ),
                    };
                    mass_var = cov[k][k];
                    for (j, &i) in trolley.iter().enumerate() {
                        let idx: Vec<usize> = (4 * j..4 * j + 4).chain([k]).collect();
                        let th: Vec<f64> = idx[..4].iter().map(|&a| theta[a]).collect();
                        let c: Vec<Vec<f64>> =
                            idx.iter().map(|&a| idx.iter().map(|&b| cov[a][b]).collect()).collect();
                        fits[i] = Some((th, c, cond));
                    }
                } else {
                    mass.note = format!(
                        "not identified: the swing does not pin it down (fit {} kg ± {}); the given {} kg is used",
                        Num(round(m, 4)),
                        Num(round(ci, 2)),
                        p.load_mass
                    );
                    warnings.push(format!("load_mass {}", mass.note));
                }
            }
            None => {
                mass.note =
                    format!("not identified (singular regression); the given {} kg is used", p.load_mass);
                warnings.push(format!("load_mass {}", mass.note));
            }
        }
    } else if !s.coupled {
        mass.note = format!("given ({}), not identified: no swing angles in the fit", prior.source);
    } else {
        mass.note = format!("given ({}): no trolley axis could be fitted", prior.source);
    }
    for &i in &trolley {
        if fits[i].is_some() {
            continue;
        }
        match solve_axis(&rows[i], fv[i], Some(&rows[i].load), -mass.value) {
            Err(e) => errors[i] = Some(e),
            Ok(sol) => {
                let mut c = hac(&rows[i], &sol, lags);
                // The (zero) m row and column: every fit has the same shape.
                for r in c.iter_mut() {
                    r.push(0.0);
                }
                c.push(vec![0.0; 5]);
                fits[i] = Some((sol.theta.clone(), c, sol.condition));
            }
        }
    }
    // The hoist, with m known: its right-hand side carries m·∫φ·h.
    if errors[2].is_none() {
        match fit_hoist(&rows[2], fv[2], mass.value, mass_var, lags) {
            Err(e) => errors[2] = Some(e),
            Ok(fit) => fits[2] = Some(fit),
        }
    }
    Pass { errors, rows, fits, mass, warnings }
}

/// The hoist's fit with the load's mass `m` (variance `mass_var`) known: `[θ, m]` and their
/// covariance, `m` independent of the hoist's rows.
fn fit_hoist(rows: &Rows, fv: f64, m: f64, mass_var: f64, lags: usize) -> Result<ForceFit, String> {
    let sol = solve_axis(rows, fv, Some(&rows.load), m)?;
    let cov = hac(rows, &sol, lags);
    // Sensitivity of θ to m: (AᵀA)⁻¹·Aᵀ·load.
    let a = design(rows);
    let mut atl = [0.0; 4];
    for (row, l) in a.iter().zip(&rows.load) {
        for j in 0..4 {
            atl[j] += row[j] * l;
        }
    }
    let sens: Vec<f64> = (0..4).map(|i| (0..4).map(|j| sol.inv[i][j] * atl[j]).sum()).collect();
    let mut c = vec![vec![0.0; 5]; 5];
    for i in 0..4 {
        for j in 0..4 {
            c[i][j] = cov[i][j] + sens[i] * sens[j] * mass_var;
        }
        c[i][4] = sens[i] * mass_var;
        c[4][i] = c[i][4];
    }
    c[4][4] = mass_var;
    Ok((sol.theta.clone(), c, sol.condition))
}

/// Checks of an axis before any regression: excitation, motion, saturation, end stops.
fn screen(
    s: &Signals,
    i: usize,
    prior: &Prior,
    duration: f64,
    warnings: &mut Vec<String>,
) -> Result<(), String> {
    let u = &s.u[i];
    let (lo, hi) = u.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let (qlo, qhi) =
        s.q[i].iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let range_mm = (qhi - qlo) * 1e3;
    if hi - lo <= 1e-9 * hi.abs().max(1.0) {
        return Err(format!(
            "no excitation: the voltage is constant at {} V{}; nothing can be identified",
            Num(lo),
            if range_mm < 1.0 { " and the axis did not move" } else { "" }
        ));
    }
    let limit = prior.voltage_limit[i];
    let at_limit = u.iter().filter(|x| x.abs() >= 0.995 * limit).count() as f64 / u.len() as f64;
    if at_limit > SATURATED {
        return Err(format!(
            "saturated: the voltage sits at its limit (±{} V) in {:.0} % of the samples, where the drive may \
             clip and the axis runs at one speed; keep the excitation inside the limit",
            Num(limit),
            100.0 * at_limit
        ));
    }
    let stop = s.time_of(&s.end_stop[i]);
    if stop > AT_END_STOP * duration {
        return Err(format!(
            "at an end stop for {:.1} s ({:.0} % of the log) with the voltage pushing into it: the model (7)–(9) \
             does not hold there; keep the excitation inside the workspace",
            stop,
            100.0 * stop / duration
        ));
    }
    if stop > 0.0 {
        warnings.push(format!(
            "{}: held at an end stop for {:.2} s (left out of the fit)",
            Axis::ALL[i].name(),
            stop
        ));
    }
    let moving = s.time_of(&s.usable[i]);
    if moving < MIN_MOVING {
        return Err(if range_mm < 1.0 {
            format!("no excitation: the axis did not move (range {range_mm:.2} mm)")
        } else {
            format!(
                "no excitation: the axis slid for only {moving:.2} s (range {range_mm:.1} mm); standstills are \
                 left out, since static friction rather than (15) holds the axis there"
            )
        });
    }
    Ok(())
}

/// Checks of an axis' windows: enough of them, and motion both ways.
fn check_rows(r: &Rows, options: &Options) -> Result<(), String> {
    if r.len() < MIN_WINDOWS {
        return Err(format!(
            "only {} windows of {} s of continuous motion (at least {MIN_WINDOWS}): the axis must keep moving \
             for the fit; standstills and end stops are left out",
            r.len(),
            Num(options.window)
        ));
    }
    let total = r.moving[0] + r.moving[1];
    let floor = MIN_DIRECTION.max(0.02 * total);
    for (d, (dir, key)) in
        [("positive", "coulomb_pos (α1)"), ("negative", "coulomb_neg (α2)")].iter().enumerate()
    {
        if r.moving[d] < floor {
            return Err(format!(
                "no reversal: {:.2} s of motion in the {dir} direction in the usable data (at least {:.2} s \
                 needed), so {key} cannot be identified; the excitation must drive the axis both ways",
                r.moving[d], floor
            ));
        }
    }
    Ok(())
}

/// The regressor rows `[∫φ''q, −∫φ'q, ∫φ[v>0], −∫φ[v<0]]` of an axis.
fn design(r: &Rows) -> Vec<Vec<f64>> {
    (0..r.len()).map(|k| vec![r.inertia[k], r.damping[k], r.pos[k], r.neg[k]]).collect()
}

/// One axis alone, `[I, B, α1, α2]`, with `F_v·∫φu + k·load` on the right.
fn solve_axis(r: &Rows, fv: f64, load: Option<&Vec<f64>>, k: f64) -> Result<Solution, String> {
    let a = design(r);
    let b: Vec<f64> = (0..r.len()).map(|j| fv * r.drive[j] + load.map_or(0.0, |l| k * l[j])).collect();
    let sol = least_squares(&a, &b)
        .ok_or_else(|| "singular regression: the data do not excite the model".to_string())?;
    if sol.condition > MAX_CONDITION {
        return Err(ill_conditioned(&sol, 4));
    }
    Ok(sol)
}

fn ill_conditioned(sol: &Solution, n: usize) -> String {
    let names: Vec<&str> = (0..n)
        .filter(|&j| sol.weakest[j].abs() >= 0.25)
        .map(|j| PARAM_NAMES[if j >= 4 { 4 } else { j }])
        .collect();
    format!(
        "ill-conditioned regression (condition number {:.3e}): the data cannot tell {} apart; drive the axis at \
         several speeds both ways, with voltage steps",
        sol.condition,
        match names.split_last() {
            Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
            _ => names.join(""),
        }
    )
}

/// The trolley axes together with the shared load mass: `[I_x, B_x, α1x, α2x, (I_y, …), m]`, rows
/// weighted by each axis' residual scale. Returns `θ`, its covariance and the condition number.
fn solve_trolley_with_mass(
    rows: &[Rows; 3],
    axes: &[usize],
    fv: &[f64; 3],
    sigma: &[f64; 3],
    lags: usize,
) -> Option<(Vec<f64>, Vec<Vec<f64>>, f64)> {
    let width = 4 * axes.len() + 1;
    let mut a = Vec::new();
    let mut b = Vec::new();
    for (j, &i) in axes.iter().enumerate() {
        let r = &rows[i];
        for k in 0..r.len() {
            let mut row = vec![0.0; width];
            row[4 * j] = r.inertia[k] / sigma[i];
            row[4 * j + 1] = r.damping[k] / sigma[i];
            row[4 * j + 2] = r.pos[k] / sigma[i];
            row[4 * j + 3] = r.neg[k] / sigma[i];
            row[width - 1] = r.load[k] / sigma[i];
            a.push(row);
            b.push(fv[i] * r.drive[k] / sigma[i]);
        }
    }
    let sol = least_squares(&a, &b)?;
    let blocks: Vec<&Rows> = axes.iter().map(|&i| &rows[i]).collect();
    let cov = hac_rows(&a, &blocks, &sol, lags);
    Some((sol.theta, cov, sol.condition))
}

/// Heteroscedasticity-and-autocorrelation-consistent covariance of a one-axis fit.
fn hac(r: &Rows, sol: &Solution, lags: usize) -> Vec<Vec<f64>> {
    hac_rows(&design(r), &[r], sol, lags)
}

/// `(AᵀA)⁻¹·S·(AᵀA)⁻¹` with `S` the Bartlett-weighted sum over rows of one axis whose windows
/// overlap (`lags` grid steps apart at most): overlapping windows share noise.
fn hac_rows(a: &[Vec<f64>], blocks: &[&Rows], sol: &Solution, lags: usize) -> Vec<Vec<f64>> {
    let p = sol.theta.len();
    let mut s = vec![vec![0.0; p]; p];
    let mut start = 0;
    for r in blocks {
        let len = r.len();
        for x in start..start + len {
            for y in start..start + len {
                let d = r.grid[x - start].abs_diff(r.grid[y - start]);
                if d > lags {
                    continue;
                }
                let w = 1.0 - d as f64 / (lags as f64 + 1.0);
                let e = w * sol.residuals[x] * sol.residuals[y];
                for i in 0..p {
                    for j in 0..p {
                        s[i][j] += e * a[x][i] * a[y][j];
                    }
                }
            }
        }
        start += len;
    }
    let n = a.len() as f64;
    let dof = if n > p as f64 { n / (n - p as f64) } else { 1.0 };
    let inv = &sol.inv;
    let mut tmp = vec![vec![0.0; p]; p];
    for i in 0..p {
        for j in 0..p {
            tmp[i][j] = (0..p).map(|k| inv[i][k] * s[k][j]).sum();
        }
    }
    (0..p)
        .map(|i| (0..p).map(|j| dof * (0..p).map(|k| tmp[i][k] * inv[k][j]).sum::<f64>()).collect())
        .collect()
}

/// Table 1 units, physical checks and the confidence intervals. `theta = [I, B, α1, α2]` in force
/// units, `cov` of `[I, B, α1, α2, m]`.
#[allow(clippy::too_many_arguments)]
fn physical(
    i: usize,
    theta: &[f64],
    cov: &[Vec<f64>],
    condition: f64,
    p: &CraneParams,
    m: f64,
    fv: f64,
    limit: f64,
    warnings: &mut Vec<String>,
) -> Result<AxisFit, String> {
    let ax = p.axis(Axis::ALL[i]);
    let k = ax.transmission();
    let sd = |j: usize| cov[j][j].max(0.0).sqrt();
    // J_e/(r_g·R_p) = I − m: var = var I + var m − 2 cov(I, m).
    let mass_sd = (cov[0][0] + cov[4][4] - 2.0 * cov[0][4]).max(0.0).sqrt();
    let inertia = Estimate { value: (theta[0] - m) * k, ci95: Z95 * mass_sd * k };
    let damping = Estimate { value: theta[1] * k, ci95: Z95 * sd(1) * k };
    let mut coulomb = [
        Estimate { value: theta[2] * k, ci95: Z95 * sd(2) * k },
        Estimate { value: theta[3] * k, ci95: Z95 * sd(3) * k },
    ];
    if inertia.value.is_nan() || inertia.value <= 0.0 {
        return Err(format!(
            "the fitted inertia J_e = {} is not positive: the data do not follow the model (7)–(9)",
            Num(round(inertia.value, 4))
        ));
    }
    if damping.value.is_nan() || damping.value <= 0.0 {
        return Err(format!(
            "the fitted damping B_e = {} is not positive: the data do not follow the model (7)–(9)",
            Num(round(damping.value, 4))
        ));
    }
    for (est, key) in [(&inertia, "inertia (J_e)"), (&damping, "damping (B_e)")] {
        if est.ci95 > MAX_RELATIVE_CI * est.value {
            return Err(format!(
                "{key} poorly identified: ± {:.0} % at 95 %; a longer excitation with more voltage steps is needed",
                100.0 * est.ci95 / est.value
            ));
        }
    }
    let drive_scale = 0.01 * fv * limit * k;
    for (c, key) in coulomb.iter_mut().zip(["coulomb_pos (α1)", "coulomb_neg (α2)"]) {
        if c.ci95 > (0.5 * c.value.abs()).max(drive_scale) {
            return Err(format!(
                "{key} poorly identified: {} ± {} N·m at 95 %; more motion in that direction is needed",
                Num(round(c.value, 3)),
                Num(round(c.ci95, 2))
            ));
        }
        if c.value < 0.0 {
            if c.value + c.ci95 < -drive_scale {
                return Err(format!(
                    "{key} fitted negative ({} ± {} N·m): the data do not follow the friction model (15)",
                    Num(round(c.value, 3)),
                    Num(round(c.ci95, 2))
                ));
            }
            warnings.push(format!(
                "{}: {key} fitted slightly negative ({} N·m, under 1 % of the drive's force); set to 0",
                Axis::ALL[i].name(),
                Num(round(c.value, 3))
            ));
            c.value = 0.0;
        }
    }
    Ok(AxisFit {
        inertia,
        damping,
        coulomb_pos: coulomb[0],
        coulomb_neg: coulomb[1],
        windows: 0,
        condition,
        r2: f64::NAN,
        rms: f64::NAN,
    })
}

/// The axis as simulated: the trolley axes `M·q̈ + B·q̇ + f = F_v·u − m·p̈` (the load's smooth
/// pull, where the coupling is known), the hoist `(M + m)·l̈ + … = F_v·u + m·h`; `theta` is
/// `[M + m, B, α1, α2]` \[kg, N·s/m, N, N\]. Returns the model and its external force at each
/// sample \[N\].
fn simulated(s: &Signals, i: usize, theta: &[f64], m: f64, fv: f64) -> (AxisModel, Vec<f64>) {
    let (inertia, ext) = match (i, &s.load_acc) {
        (0 | 1, Some(a)) => (theta[0] - m, a[i].iter().map(|x| -m * x).collect()),
        (0 | 1, None) => (theta[0], vec![0.0; s.len()]),
        _ => (theta[0], s.hoist_per_kg.iter().map(|h| m * h).collect()),
    };
    let model = AxisModel {
        inertia,
        damping: theta[1],
        coulomb: [theta[2].max(0.0), theta[3].max(0.0)],
        force_per_volt: fv,
    };
    (model, ext)
}

/// R² and RMS error of `sim` against `meas` over the samples `keep`.
fn goodness(meas: &[f64], sim: &[f64], keep: &[bool]) -> (f64, f64) {
    let idx: Vec<usize> = (0..meas.len()).filter(|&k| keep[k]).collect();
    if idx.is_empty() {
        return (0.0, 0.0);
    }
    let n = idx.len() as f64;
    let mean = idx.iter().map(|&k| meas[k]).sum::<f64>() / n;
    let ss_tot: f64 = idx.iter().map(|&k| (meas[k] - mean).powi(2)).sum();
    let ss_res: f64 = idx.iter().map(|&k| (meas[k] - sim[k]).powi(2)).sum();
    let r2 = if ss_tot > 0.0 { 1.0 - ss_res / ss_tot } else { 0.0 };
    (r2, (ss_res / n).sqrt())
}

fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return 0.0;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// `x` rounded to `digits` significant digits.
fn round(x: f64, digits: usize) -> f64 {
    if !x.is_finite() || x == 0.0 {
        return x;
    }
    format!("{:.*e}", digits.saturating_sub(1), x).parse().unwrap_or(x)
}

/// A number for a TOML file: 6 significant digits, always a float.
fn toml_number(x: f64) -> String {
    format!("{:?}", round(x, 6))
}

impl Identification {
    /// True when every axis was identified.
    pub fn ok(&self) -> bool {
        self.axes.iter().all(|a| a.fit.is_some())
    }

    /// Why the fit is incomplete, one line per failed axis.
    pub fn failures(&self) -> Vec<String> {
        self.axes.iter().filter_map(|a| a.error.as_ref().map(|e| format!("axis {}: {e}", a.axis))).collect()
    }

    /// The `[crane]` fragment for an experiment file (`load_mass`, `[crane.x]` … with the keys of
    /// Table 1). `None` when an axis failed, unless `partial` (then that axis keeps the given
    /// values, with a comment saying so).
    pub fn toml(&self, partial: bool) -> Option<String> {
        if !self.ok() && !partial {
            return None;
        }
        let mut s = String::new();
        let _ = writeln!(s, "# The crane as `crane identify` found it in {}", self.file);
        let _ = writeln!(
            s,
            "# ({} samples over {:.2} s; positions and angles from {}).",
            self.samples,
            self.duration_s,
            self.columns.join(", ")
        );
        let _ =
            writeln!(s, "# Model (7)-(9) with Coulomb friction (15), Table 1 units; ± is the 95 % interval.");
        let _ = writeln!(
            s,
            "# gear_ratio, pulley_radius, voltage_gain are given ({}), not identified.",
            self.given
        );
        let _ = writeln!(s, "# Coupling: {}.", self.coupling_note);
        let _ = writeln!(s, "[crane]");
        let m = &self.load_mass;
        let how = match m.ci95 {
            Some(c) => format!("identified ± {}", toml_number(c)),
            None => "given, not identified".to_string(),
        };
        let _ = writeln!(s, "load_mass = {}  # kg, {how}", toml_number(m.value));
        if self.params.gravity != CraneParams::default().gravity {
            let _ = writeln!(s, "gravity = {}  # m/s², given", toml_number(self.params.gravity));
        }
        for (a, axis) in self.axes.iter().zip(Axis::ALL) {
            let p = self.params.axis(axis);
            let _ = writeln!(s, "\n[crane.{}]", a.axis);
            let note = |e: &Estimate| format!("± {}", toml_number(e.ci95));
            match &a.fit {
                Some(f) => {
                    let _ = writeln!(
                        s,
                        "inertia = {}  # J_e [kg·m] {}",
                        toml_number(p.inertia),
                        note(&f.inertia)
                    );
                    let _ =
                        writeln!(s, "damping = {}  # B_e [N·s] {}", toml_number(p.damping), note(&f.damping));
                }
                None => {
                    let _ = writeln!(
                        s,
                        "# NOT IDENTIFIED: {}; the given values are kept",
                        a.error.as_deref().unwrap_or("no fit")
                    );
                    let _ = writeln!(s, "inertia = {}  # J_e [kg·m], given", toml_number(p.inertia));
                    let _ = writeln!(s, "damping = {}  # B_e [N·s], given", toml_number(p.damping));
                }
            }
            let _ = writeln!(s, "gear_ratio = {}  # r_g, given", toml_number(p.gear_ratio));
            let _ = writeln!(s, "pulley_radius = {}  # R_p [m], given", toml_number(p.pulley_radius));
            let _ = writeln!(s, "voltage_gain = {}  # K_e [N·m/V], given", toml_number(p.voltage_gain));
            match &a.fit {
                Some(f) => {
                    let _ = writeln!(
                        s,
                        "coulomb_pos = {}  # α1 [N·m] {}",
                        toml_number(p.coulomb_pos),
                        note(&f.coulomb_pos)
                    );
                    let _ = writeln!(
                        s,
                        "coulomb_neg = {}  # α2 [N·m] {}",
                        toml_number(p.coulomb_neg),
                        note(&f.coulomb_neg)
                    );
                }
                None => {
                    let _ = writeln!(s, "coulomb_pos = {}  # α1 [N·m], given", toml_number(p.coulomb_pos));
                    let _ = writeln!(s, "coulomb_neg = {}  # α2 [N·m], given", toml_number(p.coulomb_neg));
                }
            }
        }
        Some(s)
    }

    /// A report for the terminal.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "identify {}: {} samples over {:.2} s (positions and angles from {})",
            self.file,
            self.samples,
            self.duration_s,
            self.columns.join(", ")
        );
        let _ = writeln!(s, "coupling: {}", self.coupling_note);
        let _ = writeln!(s, "given:    K_e, r_g, R_p, g from {}", self.given);
        // A relative interval, two decimals below 1 %.
        let pct = |e: f64, v: f64| {
            let p = if v != 0.0 { 100.0 * e / v.abs() } else { f64::INFINITY };
            if p < 1.0 {
                format!("{p:.2} %")
            } else {
                format!("{p:.1} %")
            }
        };
        let m = &self.load_mass;
        match m.ci95 {
            Some(c) => {
                let _ = writeln!(
                    s,
                    "\nload_mass   m   = {:>10} kg  ± {}   {}",
                    Num(round(m.value, 4)).to_string(),
                    pct(c, m.value),
                    m.note
                );
            }
            None => {
                let _ = writeln!(s, "\nload_mass   m   = {:>10} kg  {}", Num(round(m.value, 4)), m.note);
            }
        }
        for (a, axis) in self.axes.iter().zip(Axis::ALL) {
            match &a.fit {
                Some(f) => {
                    let k = self.params.axis(axis).transmission();
                    let _ = writeln!(
                        s,
                        "\naxis {}: {} windows, condition {:.0}; fitted model vs measured velocity: R² {:.5}, RMS {:.2} mm/s",
                        a.axis,
                        f.windows,
                        f.condition,
                        f.r2,
                        f.rms * 1e3
                    );
                    let rows = [
                        ("inertia    ", "J_e", &f.inertia, "kg·m", "kg"),
                        ("damping    ", "B_e", &f.damping, "N·s", "N·s/m"),
                        ("coulomb_pos", "α1 ", &f.coulomb_pos, "N·m", "N"),
                        ("coulomb_neg", "α2 ", &f.coulomb_neg, "N·m", "N"),
                    ];
                    for (key, sym, e, unit, force_unit) in rows {
                        let _ = writeln!(
                            s,
                            "  {key} {sym} = {:>10} {unit:<4} ± {:>7}   ({} {force_unit} in force units)",
                            Num(round(e.value, 4)).to_string(),
                            pct(e.ci95, e.value),
                            Num(round(e.value / k, 4)),
                        );
                    }
                }
                None => {
                    let _ = writeln!(
                        s,
                        "\naxis {}: NOT IDENTIFIED: {}",
                        a.axis,
                        a.error.as_deref().unwrap_or("no fit")
                    );
                }
            }
        }
        if !self.warnings.is_empty() {
            let _ = writeln!(s, "\nwarnings:");
            for w in &self.warnings {
                let _ = writeln!(s, "  {w}");
            }
        }
        s
    }
}
