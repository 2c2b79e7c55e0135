//! The LQR method's gains against an independent solver, and its closed loop.
//!
//! `tests/data/lqr_scipy.json` holds gains that SciPy computed from each case's physical
//! coefficients with its own discretisation (`scipy.linalg.expm`) and Riccati solver
//! (`scipy.linalg.solve_discrete_are`): `python tools/lqr_scipy.py` wrote it, and
//! `python tools/lqr_scipy.py --check` (run by `.ci/run`) recomputes it with SciPy.

use crane_control::lqr::{closed_loop_radius, dlqr, trolley_model, LqrWeights};
use crane_model::dynamics::Coefficients;

fn coefficients(case: &serde_json::Value) -> Coefficients {
    let f = |k: &str| case[k].as_f64().unwrap();
    Coefficients {
        mass: [f("mass"); 3],
        damping: [f("damping"); 3],
        force_per_volt: [f("force_per_volt"); 3],
        coulomb_pos: [0.0; 3],
        coulomb_neg: [0.0; 3],
        load_mass: f("load_mass"),
        gravity: f("gravity"),
    }
}

#[test]
fn lqr_gains_agree_with_scipy() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/lqr_scipy.json")).unwrap();
    let data: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = data["cases"].as_array().unwrap();
    assert!(cases.len() >= 9);
    let w = LqrWeights::default();
    for case in cases {
        let q: Vec<f64> = case["q"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        // The fixture was made with the method's default weights.
        for (a, b) in q.iter().zip(w.trolley) {
            assert!((a - b).abs() <= 1e-9 * b, "q {a} vs default {b}");
        }
        assert!((case["r"].as_f64().unwrap() - w.r[0]).abs() <= 1e-12);
        let (a, b) = trolley_model(
            &coefficients(case),
            0,
            case["rope"].as_f64().unwrap(),
            case["ts"].as_f64().unwrap(),
        );
        let k = dlqr(&a, &b, &w.trolley, w.r[0]).unwrap();
        let expected: Vec<f64> = case["k"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        for (n, (ours, theirs)) in k.iter().zip(&expected).enumerate() {
            let scale = expected.iter().fold(0.0f64, |s, v| s.max(v.abs()));
            assert!(
                (ours - theirs).abs() <= 1e-6 * scale,
                "{} at l = {}: K[{n}] = {ours} vs SciPy {theirs}",
                case["name"],
                case["rope"]
            );
        }
        let rho = closed_loop_radius(&a, &b, &k);
        assert!(rho < 1.0, "{}: closed-loop spectral radius {rho}", case["name"]);
    }
}

#[test]
fn the_lqr_closed_loop_damps_a_swing_on_the_linear_model() {
    let c = Coefficients::from_params(&crane_model::CraneParams::default());
    let w = LqrWeights::default();
    for rope in [0.08, 0.2, 0.5] {
        let (a, b) = trolley_model(&c, 0, rope, 0.01);
        let k = dlqr(&a, &b, &w.trolley, w.r[0]).unwrap();
        // 2° of swing, everything else at rest; open loop it would swing on undamped.
        let mut z = [0.0, 0.0, 2f64.to_radians(), 0.0, 0.0];
        let mut open = z;
        for _ in 0..800 {
            let u: f64 = -(0..5).map(|j| k[j] * z[j]).sum::<f64>();
            z = std::array::from_fn(|i| (0..5).map(|j| a[i][j] * z[j]).sum::<f64>() + b[i] * u);
            open = std::array::from_fn(|i| (0..5).map(|j| a[i][j] * open[j]).sum::<f64>());
        }
        let amplitude = |z: [f64; 5]| z[2].hypot(z[3] / (9.81 / rope).sqrt()).to_degrees();
        assert!(amplitude(z) < 0.01, "l = {rope}: {} deg after 8 s", amplitude(z));
        // Open loop only the trolley's viscous friction drains the swing, slowly.
        assert!(amplitude(open) > 0.4, "l = {rope}: the open loop decays by itself: {}", amplitude(open));
        assert!(z[0].abs() < 1e-4, "l = {rope}: trolley {} m off", z[0]);
    }
}

#[test]
fn the_loop_with_the_observers_is_checked_and_an_unstable_design_refused() {
    use crane_control::lqr::{loop_radius, Lqr};
    use crane_control::ControllerConfig;
    let cfg = ControllerConfig::default();
    let c = Coefficients::from_params(&cfg.params);
    let w = LqrWeights::default();
    let swing = cfg.swing_observer;
    for i in 0..2 {
        for j in 0..=12 {
            let rope = 0.04 + 0.05 * j as f64;
            let (a, b) = trolley_model(&c, i, rope, 0.01);
            let k = dlqr(&a, &b, &w.trolley, w.r[0]).unwrap();
            let rho = loop_radius(&c, i, rope, 0.01, &k, cfg.gains[i].observer, swing);
            assert!(rho < 1.0, "axis {i}, l = {rope}: {rho}");
        }
    }
    // Bryson's tighter swing weights (0.2°, 0.02 rad/s): each part stable, the loop with the
    // paper's observers not, on the light y trolley with a long rope (and Python's eigenvalues
    // agree: 1.13 at 0.46 m, 1.23 at 0.64 m).
    let inv2 = |v: f64| 1.0 / (v * v);
    let tight = LqrWeights {
        trolley: [inv2(1e-3), inv2(0.02), inv2(0.2f64.to_radians()), inv2(0.02), inv2(5e-4)],
        ..w
    };
    let (a, b) = trolley_model(&c, 1, 0.64, 0.01);
    let k = dlqr(&a, &b, &tight.trolley, tight.r[0]).unwrap();
    assert!(closed_loop_radius(&a, &b, &k) < 1.0);
    let rho = loop_radius(&c, 1, 0.64, 0.01, &k, cfg.gains[1].observer, swing);
    assert!(rho > 1.1, "{rho}");
    let err = Lqr::new(cfg, tight, [0.04, 0.64], [0.1, 0.1, 0.2]).unwrap_err();
    assert!(err.to_string().contains("axis ") && err.to_string().contains("observers"), "{err}");
}
