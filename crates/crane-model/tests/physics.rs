//! Physics of the plant: energy, pendulum periods, the printed equations of motion, equilibria,
//! steady speeds and stiction.

use crane_model::dynamics::{
    accelerations, accelerations_full, energy, Coefficients, Forces, State, L, TX, TY, X, Y,
};
use crane_model::rng::Rng;
use crane_model::{Axis, AxisMode, CraneParams, Plant, PlantConfig, PlantState, Workspace};
use std::f64::consts::PI;

const TS: f64 = 0.01;

/// A configuration with the given axes held nearly still by the largest effective mass a crane
/// may have, 1000 t against the 0.8 kg load: what the load does moves them by about 1e-6 of it.
fn held(axes: &[Axis]) -> CraneParams {
    let mut p = CraneParams::default();
    for a in axes {
        let ax = p.axis_mut(*a);
        ax.inertia = crane_model::params::ranges::AXIS_MASS.hi * ax.transmission();
    }
    p
}

fn conservative(params: CraneParams) -> Plant {
    Plant::new(PlantConfig {
        params,
        workspace: Workspace::UNBOUNDED,
        friction: false,
        damping: false,
        ..Default::default()
    })
    .unwrap()
}

fn run(plant: &Plant, ps: &mut PlantState, volts: [f64; 3], seconds: f64, mut each: impl FnMut(&PlantState)) {
    let n = (seconds / TS).round() as usize;
    for _ in 0..n {
        plant.step(ps, volts, TS);
        each(ps);
    }
}

#[test]
fn energy_is_conserved_without_damping_friction_or_input() {
    // Hoist held (so the potential energy has a floor), trolley free in x and y, a large swing in
    // both directions.
    let plant = conservative(held(&[Axis::L]));
    let c = *plant.coefficients();
    let s0 = State { q: [0.3, 0.4, 0.3, 0.35, -0.25], v: [0.1, -0.05, 0.0, 0.5, 0.8] };
    let mut ps = plant.initial_state(s0).unwrap();
    // Energy above the hanging rest position: positive and a meaningful scale.
    let floor = -c.load_mass * c.gravity * s0.q[L];
    let e0 = energy(&c, &s0) - floor;
    let mut worst: f64 = 0.0;
    run(&plant, &mut ps, [0.0; 3], 10.0, |ps| {
        worst = worst.max(((energy(&c, &ps.state) - floor) - e0).abs() / e0);
    });
    println!("relative energy drift over 10 s (hoist held): {worst:.3e}");
    assert!(worst < 1e-6, "relative drift {worst:e}");
}

#[test]
fn energy_is_conserved_with_every_axis_free() {
    // The load also falls along the rope (no end stops): a lengthening spherical pendulum on a
    // moving trolley. Drift is measured against the largest kinetic energy reached.
    let plant = conservative(CraneParams::default());
    let c = *plant.coefficients();
    let s0 = State { q: [0.3, 0.4, 0.3, 0.2, -0.3], v: [0.1, 0.2, -0.1, 0.5, -0.4] };
    let mut ps = plant.initial_state(s0).unwrap();
    let e0 = energy(&c, &s0);
    let mut worst: f64 = 0.0;
    let mut kinetic_max: f64 = 0.0;
    run(&plant, &mut ps, [0.0; 3], 10.0, |ps| {
        let e = energy(&c, &ps.state);
        let [_, _, l, tx, ty] = ps.state.q;
        let kinetic = e + c.load_mass * c.gravity * l * tx.cos() * ty.cos();
        kinetic_max = kinetic_max.max(kinetic);
        worst = worst.max((e - e0).abs());
    });
    let rel = worst / kinetic_max;
    println!("relative energy drift over 10 s (all free): {rel:.3e} of {kinetic_max:.2} J");
    assert!(rel < 1e-6, "relative drift {rel:e}");
}

/// Mean period from upward zero crossings of `signal` sampled every `dt`.
fn period(samples: &[f64], dt: f64) -> f64 {
    let mut crossings = Vec::new();
    for k in 1..samples.len() {
        let (a, b) = (samples[k - 1], samples[k]);
        if a < 0.0 && b >= 0.0 {
            crossings.push((k - 1) as f64 * dt + dt * a / (a - b));
        }
    }
    assert!(crossings.len() >= 3, "too few crossings");
    (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
}

fn swing_period(plant: &Plant, l: f64, angle: usize) -> f64 {
    let mut s0 = State::at_rest(0.3, 0.3, l);
    s0.q[angle] = 3f64.to_radians();
    let mut ps = plant.initial_state(s0).unwrap();
    let mut samples = vec![ps.state.q[angle]];
    run(plant, &mut ps, [0.0; 3], 20.0, |ps| samples.push(ps.state.q[angle]));
    period(&samples, TS)
}

#[test]
fn small_swing_with_trolley_and_hoist_held_has_the_pendulum_period() {
    let plant = conservative(held(&[Axis::X, Axis::Y, Axis::L]));
    for (l, angle) in [(0.1, TX), (0.45, TX), (0.3, TY)] {
        let expected = 2.0 * PI * (l / 9.81f64).sqrt();
        let got = swing_period(&plant, l, angle);
        let err = (got - expected).abs() / expected;
        println!(
            "held trolley, l = {l} m: period {got:.5} s, expected {expected:.5} s, error {:.4} %",
            err * 100.0
        );
        assert!(err < 0.005, "period error {err}");
    }
}

#[test]
fn small_swing_with_free_trolley_has_the_coupled_period() {
    let params = held(&[Axis::L]);
    let plant = conservative(params);
    let m = params.load_mass;
    for (axis, angle) in [(Axis::X, TX), (Axis::Y, TY)] {
        let big_m = params.axis(axis).effective_mass();
        let l = 0.25;
        let expected = 2.0 * PI * (l / 9.81 * big_m / (big_m + m)).sqrt();
        let got = swing_period(&plant, l, angle);
        let err = (got - expected).abs() / expected;
        println!("free {axis:?}: period {got:.5} s, expected {expected:.5} s, error {:.4} %", err * 100.0);
        assert!(err < 0.005, "period error {err}");
        // And it differs measurably from the held-trolley period, so the test can tell them apart.
        let held_period = 2.0 * PI * (l / 9.81f64).sqrt();
        assert!((got - held_period).abs() / held_period > 0.01);
    }
}

/// Residuals of eqs. (1)–(5) as printed, with the misprints of reading notes §1 fixed, for given
/// `q, q̇, q̈` and actuator forces `f = K·v + friction` (damping on the left as `D·q̇`).
fn printed_residuals(c: &Coefficients, s: &State, a: &[f64; 5], f: [f64; 3]) -> [f64; 5] {
    let m = c.load_mass;
    let g = c.gravity;
    let [_, _, l, tx, ty] = s.q;
    let [dx, dy, dl, wx, wy] = s.v;
    let [ax, ay, al, atx, aty] = *a;
    let (sx, cx, sy, cy) = (tx.sin(), tx.cos(), ty.sin(), ty.cos());
    let [mx, my, ml] = c.mass;
    let [bx, by, bl] = c.damping;
    [
        (mx + m) * ax + m * l * cx * cy * atx - m * l * sx * sy * aty
            + m * sx * cy * al
            + bx * dx
            + 2.0 * m * cx * cy * dl * wx
            - 2.0 * m * sx * sy * dl * wy
            - 2.0 * m * l * cx * sy * wx * wy
            - m * l * sx * cy * wx * wx
            - m * l * sx * cy * wy * wy
            - f[0],
        (my + m) * ay + m * l * cy * aty + m * sy * al + by * dy + 2.0 * m * cy * dl * wy
            - m * l * sy * wy * wy
            - f[1],
        (ml + m) * al + m * sx * cy * ax + m * sy * ay + bl * dl
            - m * l * cy * cy * wx * wx
            - m * l * wy * wy
            - m * g * cx * cy
            - f[2],
        // (4), with the last term m·g·l·sinθx·cosθy.
        m * l * l * cy * cy * atx + m * l * cx * cy * ax + 2.0 * m * l * cy * cy * dl * wx
            - 2.0 * m * l * l * sy * cy * wx * wy
            + m * g * l * sx * cy,
        // (5), with the term 2·m·l·l̇·θ̇y.
        m * l * l * aty + m * l * cy * ay - m * l * sx * sy * ax
            + 2.0 * m * l * dl * wy
            + m * l * l * cy * sy * wx * wx
            + m * g * l * cx * sy,
    ]
}

#[test]
fn implemented_equations_equal_the_printed_equations_1_to_5() {
    let c = Coefficients::from_params(&CraneParams::default());
    let mut rng = Rng::new(2019);
    for _ in 0..2000 {
        let s = State {
            q: [
                rng.uniform(0.0, 0.7),
                rng.uniform(0.0, 0.8),
                rng.uniform(0.05, 0.6),
                rng.uniform(-1.2, 1.2),
                rng.uniform(-1.2, 1.2),
            ],
            v: [
                rng.uniform(-0.4, 0.4),
                rng.uniform(-0.4, 0.4),
                rng.uniform(-0.2, 0.2),
                rng.uniform(-3.0, 3.0),
                rng.uniform(-3.0, 3.0),
            ],
        };
        let u = Forces {
            volts: [rng.uniform(-24.0, 24.0), rng.uniform(-24.0, 24.0), rng.uniform(-24.0, 24.0)],
            friction: [rng.uniform(-5.0, 5.0), rng.uniform(-3.0, 3.0), rng.uniform(-8.0, 8.0)],
            wind: [0.0; 3],
        };
        let (a, _) = accelerations(&c, &s, &u, true, [false; 5]);
        let f: [f64; 3] = std::array::from_fn(|i| c.force_per_volt[i] * u.volts[i] + u.friction[i]);
        let r = printed_residuals(&c, &s, &a, f);
        // Scale: the largest force term in play (~70 N of drive, ~30 N of inertia).
        for (i, ri) in r.iter().enumerate() {
            assert!(ri.abs() < 1e-9, "equation ({}) residual {ri:e} at {s:?}", i + 1);
        }
        // A wrong acceleration must show in the residuals: the check can fail.
        let mut wrong = a;
        wrong[TX] += 1e-3;
        let r = printed_residuals(&c, &s, &wrong, f);
        let expected = c.load_mass * s.q[L] * s.q[L] * s.q[TY].cos().powi(2) * 1e-3;
        assert!((r[3] - expected).abs() < 1e-3 * expected, "{} vs {expected}", r[3]);
    }
}

#[test]
fn load_hangs_still_under_the_voltage_that_balances_gravity() {
    let p = CraneParams::default();
    let v_hold = -p.load_mass * p.gravity / p.l.force_per_volt();
    for friction in [false, true] {
        let plant = Plant::new(PlantConfig { friction, ..Default::default() }).unwrap();
        let mut ps = plant.initial_state(State::at_rest(0.3, 0.3, 0.3)).unwrap();
        run(&plant, &mut ps, [0.0, 0.0, v_hold], 5.0, |_| {});
        let dl = ps.state.q[L] - 0.3;
        assert!(dl.abs() < 1e-12, "friction {friction}: rope moved {dl:e} m");
        assert!(ps.state.q[TX].abs() < 1e-12 && ps.state.q[TY].abs() < 1e-12);
    }
    // Without the holding voltage the load slips: gravity (7.85 N) exceeds the hoist's
    // break-away (7.41 N) in the lowering direction (reading notes §2).
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let mut ps = plant.initial_state(State::at_rest(0.3, 0.3, 0.3)).unwrap();
    run(&plant, &mut ps, [0.0; 3], 2.0, |_| {});
    assert!(ps.state.q[L] > 0.3 + 1e-4, "rope length {}", ps.state.q[L]);
}

#[test]
fn constant_voltage_gives_the_steady_speed_ke_v_over_be() {
    let p = CraneParams::default();
    for (friction, axis) in [(false, Axis::X), (false, Axis::Y), (true, Axis::X)] {
        let plant =
            Plant::new(PlantConfig { friction, workspace: Workspace::UNBOUNDED, ..Default::default() })
                .unwrap();
        let i = axis as usize;
        let volts = 10.0;
        let ap = p.axis(axis);
        let expected = if friction {
            (ap.voltage_gain * volts - ap.coulomb_pos) / ap.damping
        } else {
            ap.steady_speed(volts)
        };
        let mut u = [0.0; 3];
        u[i] = volts;
        // Hold the hoist with its balancing voltage so the rope does not slip.
        u[2] = -p.load_mass * p.gravity / p.l.force_per_volt();
        let mut ps = plant.initial_state(State::at_rest(0.0, 0.0, 0.3)).unwrap();
        run(&plant, &mut ps, u, 2.0, |_| {});
        let start = ps.state.q[i];
        run(&plant, &mut ps, u, 20.0, |_| {});
        let mean = (ps.state.q[i] - start) / 20.0;
        let err = (mean - expected).abs() / expected;
        println!("{axis:?} friction {friction}: mean speed {mean:.5} m/s, expected {expected:.5} m/s");
        assert!(err < 0.005, "speed error {err}");
    }
}

#[test]
fn stiction_holds_below_break_away_and_releases_above() {
    let p = CraneParams::default();
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let hold_l = -p.load_mass * p.gravity / p.l.force_per_volt();
    for (axis, dir) in [(Axis::X, 1.0), (Axis::X, -1.0), (Axis::Y, 1.0), (Axis::Y, -1.0)] {
        let ap = p.axis(axis);
        let i = axis as usize;
        let breakaway = if dir > 0.0 { ap.coulomb_pos } else { ap.coulomb_neg } / ap.voltage_gain;
        for (scale, moves) in [(0.98, false), (1.02, true)] {
            let mut u = [0.0, 0.0, hold_l];
            u[i] = dir * scale * breakaway;
            let mut ps = plant.initial_state(State::at_rest(0.3, 0.3, 0.3)).unwrap();
            let mut max_speed: f64 = 0.0;
            run(&plant, &mut ps, u, 2.0, |ps| max_speed = max_speed.max(ps.state.v[i].abs()));
            let moved = ps.state.q[i] - 0.3;
            if moves {
                assert!(dir * moved > 1e-5, "{axis:?} {dir}: should slide, moved {moved:e}");
                assert!(matches!(ps.modes[i], AxisMode::Sliding(_)));
            } else {
                assert_eq!(moved, 0.0, "{axis:?} {dir}: should stick");
                assert_eq!(max_speed, 0.0);
                assert_eq!(ps.modes[i], AxisMode::Stuck);
            }
        }
    }
}

#[test]
fn an_axis_that_coasts_to_rest_stays_at_rest_without_chatter() {
    let p = CraneParams::default();
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let hold_l = -p.load_mass * p.gravity / p.l.force_per_volt();
    let mut s0 = State::at_rest(0.3, 0.3, 0.3);
    s0.v[X] = 0.2;
    let mut ps = plant.initial_state(s0).unwrap();
    run(&plant, &mut ps, [0.0, 0.0, hold_l], 1.0, |_| {});
    assert_eq!(ps.modes[0], AxisMode::Stuck);
    // While the load still swings, the trolley force stays within break-away: no sign flips.
    let x_stop = ps.state.q[X];
    let mut flips = 0;
    run(&plant, &mut ps, [0.0, 0.0, hold_l], 3.0, |ps| {
        if ps.state.v[X] != 0.0 {
            flips += 1;
        }
    });
    assert_eq!(flips, 0);
    assert_eq!(ps.state.q[X], x_stop);
}

#[test]
fn an_end_stop_stops_the_axis_and_is_reported() {
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let mut ps = plant.initial_state(State::at_rest(0.6, 0.3, 0.3)).unwrap();
    let hold_l = -0.8 * 9.81 / CraneParams::default().l.force_per_volt();
    let mut hits = 0;
    for _ in 0..300 {
        let r = plant.step(&mut ps, [12.0, 0.0, hold_l], TS);
        if let Some((upper, speed)) = r.end_stop[0] {
            assert!(upper);
            assert!(speed > 0.1);
            hits += 1;
        }
        assert!(ps.state.q[X] <= 0.72);
    }
    assert_eq!(hits, 1, "one hit, then held at the stop");
    assert_eq!(ps.state.q[X], 0.72);
    assert_eq!(ps.modes[0], AxisMode::AtEndStop(true));
    // Reversing the voltage leaves the stop.
    for _ in 0..100 {
        plant.step(&mut ps, [-12.0, 0.0, hold_l], TS);
    }
    assert!(ps.state.q[X] < 0.7);
    let _ = Y;
}

#[test]
fn invalid_parameters_name_the_key_the_value_and_the_range() {
    let mut p = CraneParams::default();
    p.y.pulley_radius = -0.01;
    let e = p.validate().unwrap_err();
    assert_eq!(e.key, "crane.y.pulley_radius");
    assert!(e.to_string().contains("-0.01") && e.to_string().contains("in [0.001, 10] m"), "{e}");
    p = CraneParams::default();
    p.load_mass = f64::NAN;
    assert_eq!(p.validate().unwrap_err().key, "crane.load_mass");
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let e = plant.initial_state(State::at_rest(0.3, 0.3, 0.9)).unwrap_err();
    assert_eq!(e.key, "initial.l");
    let e = Plant::new(PlantConfig { substeps: 0, ..Default::default() }).unwrap_err();
    assert_eq!(e.key, "simulation.substeps");
}

#[test]
fn structured_solve_equals_the_full_5x5_solve_with_any_locks() {
    let c = Coefficients::from_params(&CraneParams::default());
    let mut rng = Rng::new(55);
    for n in 0..4000 {
        let s = State {
            q: [0.3, 0.3, rng.uniform(0.03, 0.65), rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3)],
            v: std::array::from_fn(|_| rng.uniform(-1.0, 1.0)),
        };
        let u = Forces {
            volts: std::array::from_fn(|_| rng.uniform(-24.0, 24.0)),
            friction: std::array::from_fn(|_| rng.uniform(-5.0, 5.0)),
            wind: std::array::from_fn(|_| rng.uniform(-2.0, 2.0)),
        };
        let locked = [n & 1 != 0, n & 2 != 0, n & 4 != 0, false, false];
        let (a, r) = accelerations(&c, &s, &u, true, locked);
        let (af, rf) = accelerations_full(&c, &s, &u, true, locked);
        for i in 0..5 {
            assert!((a[i] - af[i]).abs() < 1e-9 * (1.0 + af[i].abs()), "acc {i}: {} vs {}", a[i], af[i]);
            assert!((r[i] - rf[i]).abs() < 1e-9 * (1.0 + rf[i].abs()), "reaction {i}");
        }
        for i in 0..3 {
            if locked[i] {
                assert_eq!(a[i], 0.0);
            }
        }
    }
}

#[test]
fn a_steady_wind_tilts_the_hanging_load_to_atan_f_over_mg() {
    // Trolley and hoist held, damping on the swing only through the trolley: none, so compare the
    // mean angle of the oscillation about the tilted equilibrium.
    let params = held(&[Axis::X, Axis::Y, Axis::L]);
    let f = 0.5;
    let plant = Plant::new(PlantConfig {
        params,
        workspace: Workspace::UNBOUNDED,
        friction: false,
        damping: false,
        wind: crane_model::Wind { constant: [f, 0.0, 0.0], ..Default::default() },
        ..Default::default()
    })
    .unwrap();
    let mut ps = plant.initial_state(State::at_rest(0.3, 0.3, 0.3)).unwrap();
    let mut samples = Vec::new();
    run(&plant, &mut ps, [0.0; 3], 20.0, |ps| samples.push(ps.state.q[TX]));
    // Starting at rest at 0, the swing oscillates between 0 and twice the equilibrium.
    let max = samples.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let expected = (f / (0.8 * 9.81)).atan();
    assert!((max / 2.0 - expected).abs() < 0.01 * expected, "{} vs {expected}", max / 2.0);
    let min = samples.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(min > -1e-6);
}
