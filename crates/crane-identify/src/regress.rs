//! The regression: the axis equation (7)–(9) with Coulomb friction (15), in force units,
//!
//! ```text
//! (M + m)·q̈ + B·q̇ + f(q̇) = F_v·u − m·r̈        (x, y; on the hoist + m·h instead of − m·r̈)
//! f(q̇) = α1 for q̇ > 0, −α2 for q̇ < 0
//! ```
//!
//! (`M = J_e/(r_g·R_p)`, `B = B_e/(r_g·R_p)`, `F_v = K_e/(r_g·R_p)`, `α = α/(r_g·R_p)`: reading
//! notes §2; `r`, `h` from [`super::signals`]), made linear in the unknowns without
//! differentiating the data: multiplied by a modulating function `φ` that vanishes with its
//! first derivative at both ends of a window `[a, b]` and integrated by parts,
//!
//! ```text
//! (M + m)·∫φ''·q − B·∫φ'·q + α1·∫φ·[q̇>0] − α2·∫φ·[q̇<0] + m·∫φ''·r = F_v·∫φ·u
//! ```
//!
//! one row per window. The positions enter only through integrals (the trapezoid rule on the
//! positions less a line whose part is exact; `φ''·q` is smooth and vanishes at the ends), so
//! encoder quantisation averages out; `∫φ·u` is exact for a voltage held over each sample
//! (Gauss–Legendre on each interval). The direction of motion switches at the reversals of a
//! [`Motion`]: first where the smoothed velocity crosses zero, then where the fitted model puts
//! them ([`Motion::refine`]). Windows that touch a standstill are left out: there static
//! friction, not (15), holds the axis.
//!
//! `φ(s) = (4·s·(1 − s))^4`, `s = (t − a)/(b − a)`.

use super::signals::Signals;
use super::simulate::AxisModel;

/// Exponent of the modulating function.
const POWER: i32 = 4;

/// 5-point Gauss–Legendre on `[-1, 1]`: exact for `φ` (degree 8).
const GL_X: [f64; 5] =
    [-0.906_179_845_938_664, -0.538_469_310_105_683, 0.0, 0.538_469_310_105_683, 0.906_179_845_938_664];
const GL_W: [f64; 5] = [
    0.236_926_885_056_189,
    0.478_628_670_499_366,
    0.568_888_888_888_889,
    0.478_628_670_499_366,
    0.236_926_885_056_189,
];

/// One window on the samples `first..=last`.
#[derive(Clone, Copy, Debug)]
struct Window {
    first: usize,
    last: usize,
    a: f64,
    w: f64,
}

impl Window {
    /// `(φ, dφ/dt, d²φ/dt²)` at `t`.
    fn phi(&self, t: f64) -> (f64, f64, f64) {
        let s = ((t - self.a) / self.w).clamp(0.0, 1.0);
        let g = 4.0 * s * (1.0 - s);
        let g1 = 4.0 * (1.0 - 2.0 * s);
        let g2 = -8.0;
        let n = POWER as f64;
        let p = g.powi(POWER);
        let p1 = n * g.powi(POWER - 1) * g1;
        let p2 = n * (n - 1.0) * g.powi(POWER - 2) * g1 * g1 + n * g.powi(POWER - 1) * g2;
        (p, p1 / self.w, p2 / (self.w * self.w))
    }
    /// `∫φ dt` over `[t0, t1]`.
    fn integral(&self, t0: f64, t1: f64) -> f64 {
        let (c, h) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
        GL_X.iter().zip(GL_W).map(|(x, w)| w * self.phi(c + h * x).0).sum::<f64>() * h
    }
}

/// The window integrals of one axis.
#[derive(Clone, Debug, Default)]
pub struct Rows {
    /// `∫φ''·q` \[m/s\] (the inertia's column).
    pub inertia: Vec<f64>,
    /// `−∫φ'·q` \[m\] (the damping's).
    pub damping: Vec<f64>,
    /// `∫φ·[q̇>0]` \[s\].
    pub pos: Vec<f64>,
    /// `−∫φ·[q̇<0]` \[s\].
    pub neg: Vec<f64>,
    /// `∫φ''·r` (x, y) \[m/s\] or `∫φ·h` (hoist) \[m/s\]: the load's column, zero without angles.
    pub load: Vec<f64>,
    /// `∫φ·u` \[V·s\].
    pub drive: Vec<f64>,
    /// Index of each window on the grid of window starts (for the residuals' correlation).
    pub grid: Vec<usize>,
    /// Time in the positive and negative direction inside the windows \[s\].
    pub moving: [f64; 2],
}

impl Rows {
    /// Number of windows.
    pub fn len(&self) -> usize {
        self.drive.len()
    }
}

/// The direction of motion of one axis between samples: its sign at the start of each sample
/// interval `[t_k, t_{k+1}]` and, where the axis reverses inside one, the time of the reversal.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// `+1`, `−1` (or `0` at rest) at the start of each interval.
    pub sign: Vec<f64>,
    /// The reversal inside an interval \[s\].
    pub switch: Vec<Option<f64>>,
}

fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl Motion {
    /// From the smoothed velocity: reversals where it changes sign, linearly interpolated. A
    /// smoothed velocity crosses zero late or early after a voltage step (the smoothing spans the
    /// step), so this is only the first guess; see [`Motion::refine`].
    pub fn from_velocity(t: &[f64], v: &[f64]) -> Self {
        let n = t.len().saturating_sub(1);
        let mut sign = vec![0.0; n];
        let mut switch = vec![None; n];
        for k in 0..n {
            let (v0, v1) = (v[k], v[k + 1]);
            if v0 * v1 < 0.0 {
                sign[k] = sgn(v0);
                switch[k] = Some(t[k] + (t[k + 1] - t[k]) * v0.abs() / (v0.abs() + v1.abs()));
            } else {
                sign[k] = if v0 != 0.0 { sgn(v0) } else { sgn(v1) };
            }
        }
        Motion { sign, switch }
    }

    /// The reversals placed by the fitted model itself: around each reversal, the model's
    /// trajectory with the held voltages (friction switching at the reversal) is fitted to the
    /// measured positions, the velocity at the start of the stretch being the one unknown; the
    /// reversal is where that trajectory's velocity reaches zero. Unbiased where the first guess
    /// is not, and it averages the encoders' noise over the stretch.
    pub fn refine(&self, s: &Signals, i: usize, m: &AxisModel, ext: &[f64]) -> Self {
        let q = &s.q[i];
        let n = self.sign.len();
        let mut out = self.clone();
        for k0 in 0..n {
            if self.switch[k0].is_none() || k0 < REACH + 1 || k0 + REACH + 2 > n {
                continue;
            }
            let (a, b) = (k0 - REACH, k0 + REACH + 1);
            // One reversal in the stretch (and its margins) only.
            if (a - 1..=b.min(n - 1)).any(|k| k != k0 && self.switch[k].is_some()) {
                continue;
            }
            let before = self.sign[k0];
            let guess = s.v[i][a];
            let span = (0.5 * guess.abs()).max(0.02);
            let sse = |va: f64| -> f64 {
                let (x, _) = trajectory(s, i, m, ext, a, b, va, before);
                let c = (a..=b).map(|k| q[k] - x[k - a]).sum::<f64>() / (b - a + 1) as f64;
                (a..=b).map(|k| (q[k] - x[k - a] - c).powi(2)).sum()
            };
            let best = golden(sse, guess - span, guess + span);
            let (_, crossings) = trajectory(s, i, m, ext, a, b, best, before);
            if let [(kc, tc)] = crossings[..] {
                for k in a..b {
                    out.switch[k] = None;
                    out.sign[k] = if k <= kc { before } else { -before };
                }
                out.switch[kc] = Some(tc);
            }
        }
        out
    }
}

/// Samples each side of a reversal in the stretch [`Motion::refine`] fits.
const REACH: usize = 4;

/// The model's positions at samples `a..=b` relative to `q[a]`, from velocity `va` at `t[a]`
/// moving in direction `dir`, and the reversals on the way `(interval, time)`.
#[allow(clippy::too_many_arguments)]
fn trajectory(
    s: &Signals,
    i: usize,
    m: &AxisModel,
    ext: &[f64],
    a: usize,
    b: usize,
    va: f64,
    dir: f64,
) -> (Vec<f64>, Vec<(usize, f64)>) {
    let t = &s.t;
    let u = &s.u[i];
    let tau = m.inertia / m.damping;
    let mut x = vec![0.0; b - a + 1];
    let mut crossings = Vec::new();
    let mut v = va;
    let mut d = if va != 0.0 { sgn(va) } else { dir };
    let mut pos = 0.0;
    for k in a..b {
        let force = m.force_per_volt * u[k] + 0.5 * (ext[k] + ext[k + 1]);
        let mut left = t[k + 1] - t[k];
        let mut now = t[k];
        for _ in 0..3 {
            if d == 0.0 {
                // At rest: it slides once the force exceeds break-away.
                d = if force > m.coulomb[0] {
                    1.0
                } else if force < -m.coulomb[1] {
                    -1.0
                } else {
                    break;
                };
            }
            let friction = if d > 0.0 { m.coulomb[0] } else { -m.coulomb[1] };
            let vi = (force - friction) / m.damping;
            let to_zero =
                if d * vi < 0.0 && d * v > 0.0 { tau * ((v - vi) / (-vi)).ln() } else { f64::INFINITY };
            if to_zero < left {
                pos += vi * to_zero + (v - vi) * tau * (1.0 - (-to_zero / tau).exp());
                now += to_zero;
                left -= to_zero;
                crossings.push((k, now));
                v = 0.0;
                d = 0.0;
                continue;
            }
            let e = (-left / tau).exp();
            pos += vi * left + (v - vi) * tau * (1.0 - e);
            v = vi + (v - vi) * e;
            break;
        }
        x[k + 1 - a] = pos;
    }
    (x, crossings)
}

/// The minimum of `f` on `[lo, hi]` by golden-section search.
fn golden(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    const R: f64 = 0.618_033_988_749_895;
    let mut c = hi - R * (hi - lo);
    let mut d = lo + R * (hi - lo);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..60 {
        if fc < fd {
            hi = d;
            d = c;
            fd = fc;
            c = hi - R * (hi - lo);
            fc = f(c);
        } else {
            lo = c;
            c = d;
            fc = fd;
            d = lo + R * (hi - lo);
            fd = f(d);
        }
    }
    0.5 * (lo + hi)
}

/// The windows of `width` \[s\] every `hop` \[s\] in which axis `i` slides throughout, and their
/// integrals.
pub fn rows(s: &Signals, i: usize, motion: &Motion, width: f64, hop: f64) -> Rows {
    let t = &s.t;
    let n = t.len();
    let mut out = Rows::default();
    if n < 3 {
        return out;
    }
    let mut counted = vec![false; n];
    let mut first = 0usize;
    let mut k = 0usize;
    loop {
        let a = t[0] + k as f64 * hop;
        while first < n && t[first] < a - 1e-12 {
            first += 1;
        }
        if first >= n {
            break;
        }
        let mut last = first;
        while last < n && t[last] < t[first] + width - 1e-12 {
            last += 1;
        }
        if last >= n {
            break;
        }
        let g = k;
        k += 1;
        if last - first < 8 || !(first..=last).all(|j| s.usable[i][j]) {
            continue;
        }
        let win = Window { first, last, a: t[first], w: t[last] - t[first] };
        let row = integrate(s, i, motion, &win);
        out.inertia.push(row[0]);
        out.damping.push(row[1]);
        out.pos.push(row[2]);
        out.neg.push(row[3]);
        out.load.push(row[4]);
        out.drive.push(row[5]);
        out.grid.push(g);
        for j in win.first..win.last {
            if !counted[j] {
                counted[j] = true;
                let (t0, t1) = (t[j], t[j + 1]);
                let tc = motion.switch[j].unwrap_or(t1);
                let d = motion.sign[j];
                for (d, dt) in [(d, tc - t0), (-d, t1 - tc)] {
                    if d > 0.0 {
                        out.moving[0] += dt;
                    } else if d < 0.0 {
                        out.moving[1] += dt;
                    }
                }
            }
        }
    }
    out
}

/// `[∫φ''q, −∫φ'q, ∫φ[v>0], −∫φ[v<0], load, ∫φu]` of one window.
///
/// The positions enter less the line through the window's end values: the line's part of each
/// integral is known exactly (`∫φ''·(c0 + c1·t) = 0`, `−∫φ'·(c0 + c1·t) = c1·∫φ`), and what is
/// left to the trapezoid rule is small, so uneven sampling costs no accuracy.
fn integrate(s: &Signals, i: usize, motion: &Motion, win: &Window) -> [f64; 6] {
    let t = &s.t;
    let u = &s.u[i];
    let (f, l) = (win.first, win.last);
    let detrend = |y: &[f64]| -> (Vec<f64>, f64) {
        let slope = (y[l] - y[f]) / win.w;
        ((f..=l).map(|j| y[j] - y[f] - slope * (t[j] - t[f])).collect(), slope)
    };
    let (q, slope) = detrend(&s.q[i]);
    let r = match (i, &s.r) {
        (0 | 1, Some(r)) => Some(detrend(&r[i]).0),
        _ => None,
    };
    let mut acc = [0.0; 6];
    let phis: Vec<(f64, f64, f64)> = (f..=l).map(|j| win.phi(t[j])).collect();
    let load_at = |j: usize| -> f64 {
        let p = &phis[j - f];
        match &r {
            Some(r) => p.2 * r[j - f],
            None if i == 2 => p.0 * s.hoist_per_kg[j],
            None => 0.0,
        }
    };
    let mut total = 0.0;
    for j in f..l {
        let (pa, pb) = (&phis[j - f], &phis[j + 1 - f]);
        let dt = t[j + 1] - t[j];
        acc[0] += 0.5 * dt * (pa.2 * q[j - f] + pb.2 * q[j + 1 - f]);
        acc[1] -= 0.5 * dt * (pa.1 * q[j - f] + pb.1 * q[j + 1 - f]);
        acc[4] += 0.5 * dt * (load_at(j) + load_at(j + 1));
        let whole = win.integral(t[j], t[j + 1]);
        total += whole;
        acc[5] += u[j] * whole;
        let d = motion.sign[j];
        let mut friction = |d: f64, value: f64| {
            if d > 0.0 {
                acc[2] += value;
            } else if d < 0.0 {
                acc[3] -= value;
            }
        };
        match motion.switch[j] {
            Some(tc) => {
                friction(d, win.integral(t[j], tc));
                friction(-d, win.integral(tc, t[j + 1]));
            }
            None => friction(d, whole),
        }
    }
    acc[1] += slope * total;
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_modulating_function_vanishes_at_the_ends_and_integrates_by_parts() {
        let w = Window { first: 0, last: 0, a: 1.0, w: 0.5 };
        for t in [1.0, 1.5] {
            let (p, p1, _) = w.phi(t);
            assert!(p.abs() < 1e-15 && p1.abs() < 1e-12);
        }
        // ∫φ·q̈ = ∫φ''·q for q = t³ (q̈ = 6t): both by fine quadrature.
        let n = 20_000;
        let h = 0.5 / n as f64;
        let (mut lhs, mut rhs) = (0.0, 0.0);
        for k in 0..n {
            let t = 1.0 + (k as f64 + 0.5) * h;
            let (p, _, p2) = w.phi(t);
            lhs += p * 6.0 * t * h;
            rhs += p2 * t * t * t * h;
        }
        assert!((lhs - rhs).abs() < 1e-6 * lhs.abs(), "{lhs} {rhs}");
        // The Gauss–Legendre integral over the window equals the fine sum.
        let fine: f64 = (0..n).map(|k| w.phi(1.0 + (k as f64 + 0.5) * h).0 * h).sum();
        assert!((w.integral(1.0, 1.5) - fine).abs() < 1e-8);
    }
}
