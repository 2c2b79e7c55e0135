//! The log turned into what the regression needs: smoothed velocities, the spans where an axis
//! moves (the model (7)–(9) with sliding friction (15) holds only there), and the load's
//! coupling signals from the swing angles.
//!
//! The load hangs at `p = (x + l·sinθx·cosθy, y + l·sinθy, −l·cosθx·cosθy)` (reading notes §1);
//! its pull on the axes, from the Lagrangian of `crane_model::dynamics`, is
//!
//! ```text
//! x: −m·p̈_x = −m·(ẍ + r̈_x),      r_x = l·sinθx·cosθy
//! y: −m·p̈_y = −m·(ÿ + r̈_y),      r_y = l·sinθy
//! l: −m·e·(p̈ + g·ẑ) = −m·l̈ + m·(g·cosθx·cosθy − e·a + l·|ė|²)
//! ```
//!
//! with `e = (p − trolley)/l` the rope's direction, `a = (ẍ, ÿ, 0)` the trolley's acceleration and
//! `|ė|² = cos²θy·θ̇x² + θ̇y²`. So each axis sees the load's mass `m` added to its own, plus a
//! force the swing makes (`−m·r̈`, or `m·h` on the hoist with `h` the last bracket) \[N\]. In a
//! transient the trolley does not carry the load along at once: simulated, a trolley axis is
//! `M·q̈ = … − m·p̈` with the smooth `p̈`, the hoist (a rope does not stretch) `(M + m)·l̈ = … + m·h`.

use crane_model::{Axis, CraneParams};

use super::data::LogData;

/// Shortest standstill taken as one \[s\]: a reversal passes through zero speed in milliseconds.
pub const STUCK_MIN: f64 = 0.05;
/// Margin kept from a standstill or an end stop \[s\].
pub const GUARD: f64 = 0.03;

/// Samples each side of the local polynomial that gives velocities.
pub const HALF: usize = 3;
/// Samples each side for the accelerations of the coupling signals.
const HALF_ACC: usize = 5;

/// The log's signals per axis, prepared.
#[derive(Clone, Debug)]
pub struct Signals {
    /// Sample times \[s\].
    pub t: Vec<f64>,
    /// Voltages \[V\].
    pub u: [Vec<f64>; 3],
    /// Positions \[m\].
    pub q: [Vec<f64>; 3],
    /// Velocities from a local quadratic fit \[m/s\].
    pub v: [Vec<f64>; 3],
    /// Samples held at an end stop (a standstill at the end of the range the axis covered, with
    /// the voltage pushing into it).
    pub end_stop: [Vec<bool>; 3],
    /// Samples the regression may use: sliding, away from standstills and the record's ends.
    pub usable: [Vec<bool>; 3],
    /// `r_x`, `r_y`: the load's offset from the trolley \[m\], when the angles are known.
    pub r: Option<[Vec<f64>; 2]>,
    /// `p̈_x`, `p̈_y`, the load's horizontal acceleration \[m/s²\]: smooth (the rope's pull is), where
    /// the trolley's jumps at every voltage step; what the trolley feels of the load in a
    /// transient, when the load has not yet followed.
    pub load_acc: Option<[Vec<f64>; 2]>,
    /// `h = g·cosθx·cosθy − e·a + l·|ė|²` \[m/s²\]: the hoist's load force per kilogram beyond
    /// `−m·l̈` (just `g` without angles).
    pub hoist_per_kg: Vec<f64>,
    /// True when `r`, `load_acc` and `hoist_per_kg` come from measured angles.
    pub coupled: bool,
}

/// `(y', y'')` at every sample from a least-squares quadratic over `half` samples each side.
pub fn local_quadratic(t: &[f64], y: &[f64], half: usize) -> (Vec<f64>, Vec<f64>) {
    let n = t.len();
    let mut d1 = vec![0.0; n];
    let mut d2 = vec![0.0; n];
    for i in 0..n {
        let lo = i.saturating_sub(half);
        let hi = (i + half).min(n - 1);
        let (lo, hi) = if hi - lo < 2 {
            (lo.min(n.saturating_sub(3)), (lo.min(n.saturating_sub(3)) + 2).min(n - 1))
        } else {
            (lo, hi)
        };
        let scale = ((t[hi] - t[lo]) / 2.0).max(1e-12);
        // Normal equations of y ≈ c0 + c1·s + c2·s², s = (t − t_i)/scale.
        let mut m = [[0.0; 3]; 3];
        let mut b = [0.0; 3];
        for j in lo..=hi {
            let s = (t[j] - t[i]) / scale;
            let p = [1.0, s, s * s];
            for r in 0..3 {
                b[r] += p[r] * y[j];
                for c in 0..3 {
                    m[r][c] += p[r] * p[c];
                }
            }
        }
        if let Some(c) = solve3(m, b) {
            d1[i] = c[1] / scale;
            d2[i] = 2.0 * c[2] / (scale * scale);
        }
    }
    (d1, d2)
}

fn solve3(mut m: [[f64; 3]; 3], mut b: [f64; 3]) -> Option<[f64; 3]> {
    for c in 0..3 {
        let p = (c..3).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[p][c].abs() < 1e-300 {
            return None;
        }
        m.swap(c, p);
        b.swap(c, p);
        for r in c + 1..3 {
            let f = m[r][c] / m[c][c];
            for k in c..3 {
                m[r][k] -= f * m[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = [0.0; 3];
    for r in (0..3).rev() {
        let s: f64 = (r + 1..3).map(|k| m[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / m[r][r];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// Position noise of one axis: from the third differences (robust to the few large ones at
/// voltage steps), and at least the quantisation the smallest position step shows.
fn noise_of(q: &[f64]) -> f64 {
    let d3: Vec<f64> = q.windows(4).map(|w| (w[3] - 3.0 * w[2] + 3.0 * w[1] - w[0]).abs()).collect();
    let mad = 1.4826 * median(d3) / 20f64.sqrt();
    let step = q.windows(2).map(|w| (w[1] - w[0]).abs()).filter(|d| *d > 0.0).fold(f64::INFINITY, f64::min);
    let quant = if step.is_finite() { step / 12f64.sqrt() } else { 0.0 };
    mad.max(quant)
}

/// Marks runs of `flag` lasting at least `min` seconds; shorter runs are cleared.
fn long_runs(t: &[f64], flag: &[bool], min: f64) -> Vec<bool> {
    let n = t.len();
    let mut out = vec![false; n];
    let mut i = 0;
    while i < n {
        if !flag[i] {
            i += 1;
            continue;
        }
        let mut j = i;
        while j + 1 < n && flag[j + 1] {
            j += 1;
        }
        if t[j] - t[i] >= min - 1e-9 {
            out[i..=j].iter_mut().for_each(|o| *o = true);
        }
        i = j + 1;
    }
    out
}

/// `flag` widened by `margin` seconds each side.
fn dilate(t: &[f64], flag: &[bool], margin: f64) -> Vec<bool> {
    let n = t.len();
    let mut out = flag.to_vec();
    let mut last: Option<f64> = None;
    for i in 0..n {
        if flag[i] {
            last = Some(t[i]);
        } else if last.is_some_and(|l| t[i] - l <= margin + 1e-9) {
            out[i] = true;
        }
    }
    let mut next: Option<f64> = None;
    for i in (0..n).rev() {
        if flag[i] {
            next = Some(t[i]);
        } else if next.is_some_and(|l| l - t[i] <= margin + 1e-9) {
            out[i] = true;
        }
    }
    out
}

impl Signals {
    /// Prepares a log; `coupling` uses the angles when the log has them. The given crane `p`
    /// (its `F_v`, friction and load, and `g`) and `voltage_limit` \[V\] tell an end stop from an
    /// axis that friction holds.
    pub fn new(data: &LogData, coupling: bool, p: &CraneParams, voltage_limit: [f64; 3]) -> Self {
        let gravity = p.gravity;
        let t = data.t.clone();
        let n = t.len();
        let mut v: [Vec<f64>; 3] = Default::default();
        let mut acc: [Vec<f64>; 3] = Default::default();
        let mut end_stop: [Vec<bool>; 3] = Default::default();
        let mut usable: [Vec<bool>; 3] = Default::default();
        let mut noise = [0.0; 3];
        for i in 0..3 {
            let q = &data.q[i];
            let (d1, _) = local_quadratic(&t, q, HALF);
            let (_, d2) = local_quadratic(&t, q, HALF_ACC);
            noise[i] = noise_of(q);
            // Speed noise of the local fit: σ_q/√Σ(t−t̄)², Σ over the 2·HALF+1 points.
            let h = if n > 1 { (t[n - 1] - t[0]) / (n - 1) as f64 } else { 1.0 };
            let spread = h * ((HALF * (HALF + 1) * (2 * HALF + 1)) as f64 / 3.0).sqrt();
            let vmax = d1.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            let threshold = (4.0 * noise[i] / spread).max(1e-4 * vmax).max(1e-12);
            let slow: Vec<bool> = d1.iter().map(|x| x.abs() < threshold).collect();
            let s = long_runs(&t, &slow, STUCK_MIN);
            // An end stop: a standstill at the end of the range covered, pushed into.
            let (lo, hi) =
                q.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            let near = (1e-3f64).max(4.0 * noise[i]).min(0.05 * (hi - lo).max(0.0));
            // Pushed outward (the load's weight helps the hoist down) by far more than friction
            // could hold.
            let ax = p.axis(Axis::ALL[i]);
            let fv = ax.force_per_volt();
            let weight = if i == 2 { p.load_mass * gravity } else { 0.0 };
            let push =
                (3.0 * ax.coulomb_pos_force().max(ax.coulomb_neg_force())).max(0.1 * fv * voltage_limit[i]);
            let e: Vec<bool> = (0..n)
                .map(|k| {
                    let f = fv * data.u[i][k] + weight;
                    s[k] && ((q[k] >= hi - near && f > push) || (q[k] <= lo + near && -f > push))
                })
                .collect();
            let mut bad = dilate(&t, &s, GUARD);
            for k in 0..n.min(HALF_ACC + 1) {
                bad[k] = true;
                bad[n - 1 - k] = true;
            }
            usable[i] = bad.iter().map(|b| !b).collect();
            v[i] = d1;
            acc[i] = d2;
            end_stop[i] = e;
        }
        let angles = if coupling { data.theta.as_ref() } else { None };
        let (r, load_acc, hoist_per_kg) = match angles {
            Some([tx, ty]) => {
                let l = &data.q[2];
                let rx: Vec<f64> = (0..n).map(|k| l[k] * tx[k].sin() * ty[k].cos()).collect();
                let ry: Vec<f64> = (0..n).map(|k| l[k] * ty[k].sin()).collect();
                let px: Vec<f64> = (0..n).map(|k| data.q[0][k] + rx[k]).collect();
                let py: Vec<f64> = (0..n).map(|k| data.q[1][k] + ry[k]).collect();
                let (_, pxa) = local_quadratic(&t, &px, HALF_ACC);
                let (_, pya) = local_quadratic(&t, &py, HALF_ACC);
                let (wx, _) = local_quadratic(&t, tx, HALF_ACC);
                let (wy, _) = local_quadratic(&t, ty, HALF_ACC);
                let h: Vec<f64> = (0..n)
                    .map(|k| {
                        let (sx, cx) = tx[k].sin_cos();
                        let (sy, cy) = ty[k].sin_cos();
                        let e_dot_a = sx * cy * acc[0][k] + sy * acc[1][k];
                        let rate2 = cy * cy * wx[k] * wx[k] + wy[k] * wy[k];
                        gravity * cx * cy - e_dot_a + l[k] * rate2
                    })
                    .collect();
                (Some([rx, ry]), Some([pxa, pya]), h)
            }
            None => (None, None, vec![gravity; n]),
        };
        let coupled = r.is_some();
        Signals {
            t,
            u: data.u.clone(),
            q: data.q.clone(),
            v,
            end_stop,
            usable,
            r,
            load_acc,
            hoist_per_kg,
            coupled,
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Total time \[s\] of the samples where `flag` holds (each counts half its two intervals).
    pub fn time_of(&self, flag: &[bool]) -> f64 {
        let n = self.t.len();
        (0..n)
            .filter(|&k| flag[k])
            .map(|k| {
                let a = if k > 0 { self.t[k] - self.t[k - 1] } else { 0.0 };
                let b = if k + 1 < n { self.t[k + 1] - self.t[k] } else { 0.0 };
                0.5 * (a + b)
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_quadratic_is_exact_on_a_parabola_with_uneven_samples() {
        let t: Vec<f64> = (0..40).map(|k| k as f64 * 0.01 + 0.003 * ((k * 7 % 5) as f64)).collect();
        let y: Vec<f64> = t.iter().map(|t| 1.0 + 2.0 * t - 3.0 * t * t).collect();
        let (d1, d2) = local_quadratic(&t, &y, 3);
        for k in 0..t.len() {
            assert!((d1[k] - (2.0 - 6.0 * t[k])).abs() < 1e-8, "{k}: {}", d1[k]);
            assert!((d2[k] + 6.0).abs() < 1e-6, "{k}: {}", d2[k]);
        }
    }

    #[test]
    fn short_runs_are_not_standstills() {
        let t: Vec<f64> = (0..20).map(|k| k as f64 * 0.01).collect();
        let mut f = vec![false; 20];
        f[3] = true;
        f[10..17].iter_mut().for_each(|x| *x = true);
        let r = long_runs(&t, &f, 0.05);
        assert!(!r[3]);
        assert!(r[10..17].iter().all(|x| *x));
        let d = dilate(&t, &r, 0.02);
        assert!(d[8] && d[18] && !d[7] && !d[19]);
    }
}
