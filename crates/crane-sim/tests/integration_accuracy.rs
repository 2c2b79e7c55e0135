//! Accuracy of the plant's integration against a fine reference, open loop: the fast experiment's
//! commands (its closed-loop run under `zvd-damped`, the recommended method) replayed into the
//! plant as configured by default and into the same plant at 1000 substeps per sample, the states
//! compared at every sample. Open loop because in closed loop a 1e-9 m difference can flip an
//! encoder count and change the command, which says nothing about the integration.

use crane_model::{Plant, PlantConfig, PlantState};
use crane_sim::Experiment;

/// The fast experiment under `zvd-damped`, the voltages its run applied sample by sample, and its
/// logged true `x` \[m\].
fn fast_commands() -> (Experiment, Vec<[f64; 3]>, Vec<f64>) {
    let exp =
        crane_sim::parse(crane_sim::FAST_TOML, "fast", "fast").unwrap().with_method("zvd-damped").unwrap();
    let log = crane_sim::run(&exp).unwrap().log;
    let u = ["u_x", "u_y", "u_l"].map(|n| log.real(n).unwrap());
    let volts = (0..log.rows()).map(|k| [u[0][k], u[1][k], u[2][k]]).collect();
    (exp, volts, log.real("x").unwrap())
}

/// The states after every sample of the replay on a plant with `substeps`.
fn replay(exp: &Experiment, volts: &[[f64; 3]], substeps: u32) -> Vec<PlantState> {
    let plant = Plant::new(PlantConfig { substeps, ..exp.plant }).unwrap();
    let mut ps = plant.initial_state(exp.initial).unwrap();
    volts
        .iter()
        .map(|u| {
            plant.step(&mut ps, *u, exp.ts());
            ps
        })
        .collect()
}

/// Largest differences over the run: positions `x, y, l` \[m\] and angles `θx, θy` \[rad\].
fn max_differences(a: &[PlantState], b: &[PlantState]) -> (f64, f64) {
    let (mut pos, mut ang) = (0f64, 0f64);
    for (a, b) in a.iter().zip(b) {
        for i in 0..3 {
            pos = pos.max((a.state.q[i] - b.state.q[i]).abs());
        }
        for i in 3..5 {
            ang = ang.max((a.state.q[i] - b.state.q[i]).abs());
        }
    }
    (pos, ang)
}

#[test]
fn the_default_integration_stays_within_1e_6_of_a_fine_reference_over_the_fast_experiment() {
    let (exp, volts, x) = fast_commands();
    assert_eq!(
        exp.plant.substeps,
        PlantConfig::default().substeps,
        "the fast experiment's plant is the default"
    );
    let ours = replay(&exp, &volts, exp.plant.substeps);
    // These are the voltages the run applied: replayed, they give its logged true state.
    assert!((1..x.len()).all(|k| x[k] == ours[k - 1].state.q[0]), "the replay is the run");
    let fine = replay(&exp, &volts, 1000);
    // The reference has converged: halving its substeps moves it by far less than the bound.
    let (pos, ang) = max_differences(&replay(&exp, &volts, 500), &fine);
    println!("reference, 500 against 1000 substeps: positions {pos:.3e} m, angles {ang:.3e} rad");
    assert!(pos < 1e-9 && ang < 1e-9, "{pos:e} m, {ang:e} rad");
    let (pos, ang) = max_differences(&ours, &fine);
    println!(
        "{} substeps against 1000: positions {pos:.3e} m, angles {ang:.3e} rad over {} samples",
        exp.plant.substeps,
        volts.len()
    );
    assert!(pos < 1e-6, "positions differ by {pos:e} m");
    assert!(ang < 1e-6, "angles differ by {ang:e} rad");
    // Friction switches many times in the run: the check covers the located mode changes.
    let switches = ours.windows(2).filter(|w| w[0].modes != w[1].modes).count();
    assert!(switches > 10, "{switches} samples with a mode change");
    println!("{switches} samples with a mode change");
}
