//! Plausibility of an experiment: can the drives do what the crane and the plan ask of them?
//!
//! Each axis obeys (7)–(9) in force units, `M·q̈ + B·q̇ + f_c·sgn(q̇) = F_u·u + f_load` with
//! `F_u = K_e/(r_g·R_p)` per unit of command. Along the planned path (no swing) the load adds its
//! mass to every axis, and on the hoist its weight: `f_load = m·g` (a longer rope is `l`
//! increasing, the way gravity pulls). The command a sample of the plan needs is
//!
//! ```text
//! u = ((M + m)·q̈ + B·q̇ + f_c·sgn(q̇) − [hoist] m·g) / F_u
//! ```
//!
//! and it must be within the drive's limit (the feedback needs a little more: the paper's own fast
//! experiment plans 19.8 of the hoist's 24 V, `experiments/fastest.toml` 23.3 V of the trolley's
//! at the corner of its bang-coast-bang, which its shaper rounds off). What the controller
//! believes (`[crane]`) must be feasible, or the experiment is refused; the simulated crane
//! (`[plant]`, a mismatch study) may be infeasible on purpose, so it only gets a warning.

use crane_control::planner::Plan;
use crane_model::params::Num;
use crane_model::{Axis, CraneParams};

/// What the drives cannot do.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// The key of the experiment file to change (`crane.load_mass`, `controller.voltage_limit`, ...).
    pub key: String,
    /// What is wrong, with the figures.
    pub message: String,
}

/// The largest command `[u_x, u_y, u_l]` the plan needs on `params` along its path, and the time
/// it needs it [unit of command, s].
pub(crate) fn peak_command(params: &CraneParams, plan: &Plan) -> [(f64, f64); 3] {
    let ts = plan.ts();
    let n = (plan.nominal_duration() / ts).ceil() as usize;
    let mut peak = [(0.0f64, 0.0f64); 3];
    for k in 0..=n {
        let t = k as f64 * ts;
        let s = plan.nominal_at(t);
        for axis in Axis::ALL {
            let i = axis as usize;
            let u = command(params, axis, s[i][1], s[i][2]);
            if u.abs() > peak[i].0.abs() {
                peak[i] = (u, t);
            }
        }
    }
    peak
}

/// The command axis `axis` of `params` needs at speed `v` and acceleration `a` along the path
/// (the load hanging straight, moving with the trolley) [unit of command].
pub fn command(params: &CraneParams, axis: Axis, v: f64, a: f64) -> f64 {
    let p = params.axis(axis);
    let m = params.load_mass;
    let friction = if v > 1e-9 {
        p.coulomb_pos_force()
    } else if v < -1e-9 {
        -p.coulomb_neg_force()
    } else {
        0.0
    };
    let weight = if axis == Axis::L { m * params.gravity } else { 0.0 };
    ((p.effective_mass() + m) * a + p.effective_damping() * v + friction - weight) / p.force_per_volt()
}

/// What the drives of `params` cannot do under the plan (`plan = None`: an open-loop run, only
/// the hoist's lift), with a command limit per axis `limit` in the drives' units (`V`, `N`, `m/s`):
/// a load the hoist cannot lift, a plan beyond a limit. `section` is the file's section for the
/// crane's keys (`crane` or `plant`), `limit_key` the limit's key as the file spells it
/// (`controller.voltage_limit` or its alias `controller.command_limit`).
pub fn check(
    params: &CraneParams,
    plan: Option<&Plan>,
    limit: [f64; 3],
    section: &str,
    limit_key: &str,
) -> Vec<Finding> {
    let units = params.command_units();
    let mut errors = Vec::new();
    let l = &params.l;
    let weight = params.load_mass * params.gravity;
    let hold = weight / l.force_per_volt();
    // Friction holds a load at rest, but the hoist must lift it: weight plus friction.
    let lift = (weight + l.coulomb_neg_force()) / l.force_per_volt();
    let unit = units[2];
    if lift > limit[2] {
        errors.push(Finding {
            key: format!("{section}.load_mass"),
            message: format!(
                "{} kg is more than the hoist can lift: its weight m·g = {} N and the hoist's friction \
                 {} N need {} {unit}, the drive gives at most {} {unit} (`{limit_key}`); \
                 holding alone needs {} {unit}",
                Num(params.load_mass),
                sig(weight),
                sig(l.coulomb_neg_force()),
                sig(lift),
                sig(limit[2]),
                sig(hold)
            ),
        });
        return errors;
    }
    let Some(plan) = plan else { return errors };
    let peak = peak_command(params, plan);
    for axis in Axis::ALL {
        let i = axis as usize;
        let (u, t) = peak[i];
        let what = if axis == Axis::L { "hoist" } else { "trolley" };
        let unit = units[i];
        let text = |share: &str| {
            format!(
                "the plan needs {} {unit} on the {what} axis {} at t = {:.2} s ({share} of its limit {} {unit}) \
                 for the planned speed and acceleration with the {} kg load",
                sig(u.abs()),
                axis.name(),
                t,
                sig(limit[i]),
                Num(params.load_mass)
            )
        };
        if u.abs() > limit[i] {
            errors.push(Finding {
                key: limit_key.into(),
                message: format!(
                    "{}: lower `limits` (v_max, a_max, v_hoist_max, a_hoist_max) or lengthen the moves",
                    text("more than all")
                ),
            });
        }
    }
    errors
}

/// Three significant figures.
fn sig(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !a.is_finite() {
        return format!("{v}");
    }
    let digits = (2 - a.log10().floor() as i32).max(0) as usize;
    format!("{v:.digits$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lab_crane_holds_its_load_with_a_volt() {
        // Table 1: the hoist gives K_e/(r_g·R_p) = 7.98 N/V; 0.8 kg weighs 7.85 N.
        let p = CraneParams::default();
        let u = command(&p, Axis::L, 0.0, 0.0);
        assert!((u + 0.8 * 9.81 / 7.977).abs() < 1e-3, "{u}");
        let e = check(&p, None, [24.0; 3], "crane", "controller.voltage_limit");
        assert!(e.is_empty(), "{e:?}");
    }

    #[test]
    fn grams_typed_as_kilograms_name_the_load() {
        let p = CraneParams { load_mass: 2000.0, ..Default::default() };
        let e = check(&p, None, [24.0; 3], "crane", "controller.voltage_limit");
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].key, "crane.load_mass");
        assert!(e[0].message.contains("2000 kg"), "{}", e[0].message);
    }
}
