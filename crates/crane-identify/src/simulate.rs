//! The fitted axis simulated with the measured voltage: the check of a fit in the user's units.
//!
//! `I·v̇ = F_v·u − B·v − f(v) + F_ext(t)` with Coulomb friction (15) and stiction (an axis at
//! rest stays there while `|F_v·u + F_ext|` is within break-away, as in `crane_model::plant`),
//! solved exactly over substeps of at most 1 ms with `u` held and `F_ext` at the substep's
//! middle (linear between samples). The velocity has no integrator, so errors do not pile up.

/// One axis in force units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisModel {
    /// `M + m` \[kg\].
    pub inertia: f64,
    /// `B` \[N·s/m\], `> 0`.
    pub damping: f64,
    /// `α1`, `α2` \[N\].
    pub coulomb: [f64; 2],
    /// `F_v` \[N/V\].
    pub force_per_volt: f64,
}

/// The velocity \[m/s\] and the position from zero \[m\] at each sample time, from `v0` at `t[0]`;
/// `ext` \[N\] at the samples.
pub fn run(t: &[f64], u: &[f64], ext: &[f64], m: &AxisModel, v0: f64) -> (Vec<f64>, Vec<f64>) {
    let n = t.len();
    let mut out = Vec::with_capacity(n);
    let mut pos = Vec::with_capacity(n);
    let mut x = 0.0;
    let mut v = v0;
    // +1 / −1 sliding, 0 stuck.
    let mut dir = if v0 > 0.0 {
        1.0
    } else if v0 < 0.0 {
        -1.0
    } else {
        0.0
    };
    if n == 0 {
        return (out, pos);
    }
    out.push(v);
    pos.push(x);
    for k in 0..n - 1 {
        let dt = t[k + 1] - t[k];
        let steps = (dt / 1e-3).ceil().max(1.0) as usize;
        let h = dt / steps as f64;
        let decay = (-m.damping * h / m.inertia).exp();
        for j in 0..steps {
            let frac = (j as f64 + 0.5) / steps as f64;
            let f = m.force_per_volt * u[k] + ext[k] + frac * (ext[k + 1] - ext[k]);
            if dir == 0.0 {
                if f > m.coulomb[0] {
                    dir = 1.0;
                } else if f < -m.coulomb[1] {
                    dir = -1.0;
                } else {
                    continue;
                }
            }
            let drive = if dir > 0.0 { f - m.coulomb[0] } else { f + m.coulomb[1] };
            let v_inf = drive / m.damping;
            let next = v_inf + (v - v_inf) * decay;
            if dir * next <= 0.0 {
                // Stops inside the substep: the distance to the stop.
                let tau = m.inertia / m.damping;
                let to_zero = tau * ((v - v_inf) / (-v_inf)).ln();
                if to_zero.is_finite() && to_zero > 0.0 {
                    x += v_inf * to_zero + (v - v_inf) * tau * (1.0 - (-to_zero / tau).exp());
                }
                v = 0.0;
                dir = 0.0;
            } else {
                x += v_inf * h + (v - v_inf) * m.inertia / m.damping * (1.0 - decay);
                v = next;
            }
        }
        out.push(if v.is_finite() { v } else { 0.0 });
        pos.push(if x.is_finite() { x } else { 0.0 });
    }
    (out, pos)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_reaches_the_steady_speed_and_friction_holds_a_small_voltage() {
        let m = AxisModel { inertia: 15.0, damping: 200.0, coulomb: [4.0, 4.0], force_per_volt: 3.0 };
        let t: Vec<f64> = (0..300).map(|k| k as f64 * 0.01).collect();
        let u: Vec<f64> = t.iter().map(|t| if *t < 2.0 { 10.0 } else { 1.0 }).collect();
        let (v, x) = run(&t, &u, &vec![0.0; t.len()], &m, 0.0);
        // (30 − 4)/200 after many time constants (0.075 s).
        assert!((v[190] - 0.13).abs() < 1e-9, "{}", v[190]);
        // 3 N < 4 N of friction: it stops and stays.
        assert_eq!(v[299], 0.0);
        // The position is the integral of the velocity.
        let trapezoid: f64 = (0..150).map(|k| 0.005 * (v[k] + v[k + 1])).sum();
        assert!((x[150] - trapezoid).abs() < 1e-4, "{} {trapezoid}", x[150]);
    }
}
