//! Section 6 on the simulated crane: the fast experiment under Scenarios I, II and III.

use crane_runtime::output::{LogCsv as Csv, LogFormat};
use crane_runtime::Metrics;
use crane_runtime::RunResult;
use crane_sim::{parse, run, FAST_TOML, SLOW_TOML};

fn metrics(toml: &str, method: &str) -> Metrics {
    let exp = parse(toml, "builtin", "fast").unwrap().with_method(method).unwrap();
    run(&exp).unwrap().metrics
}

fn log_csv(r: &RunResult) -> Vec<u8> {
    Csv.render(&r.log).unwrap()
}

#[test]
fn fast_experiment_orders_the_scenarios_as_the_paper() {
    let [i, ii, iii] = ["I", "II", "III"].map(|s| metrics(FAST_TOML, s));
    for m in [&i, &ii, &iii] {
        println!("{}: {}", m.scenario, serde_json::to_string(m).unwrap());
        assert_eq!(m.moves, 6, "three round trips");
        // No voltage beyond the motors' 24 V.
        for v in [m.max_command.x, m.max_command.y, m.max_command.l] {
            assert!(v <= 24.0 + 1e-12, "{v} V");
        }
        // Every move ends at its target (Scenario I without feedforward: within 5 mm).
        for e in [m.final_error_mm.x, m.final_error_mm.y, m.final_error_mm.l] {
            assert!(e < 5.0, "final error {e} mm");
        }
        assert!(m.move_time_s.iter().all(|t| t.actual.is_some()));
        assert_eq!(m.end_stops, 0);
    }
    // Load-swing control clearly lowers the largest swing: at least 20 % below I and II.
    for axis in [|m: &Metrics| m.max_swing_deg.x, |m: &Metrics| m.max_swing_deg.y] {
        let worst_other = axis(&i).min(axis(&ii));
        assert!(axis(&iii) < 0.8 * worst_other, "III {} vs I/II {}", axis(&iii), worst_other);
    }
    // With feedforward every move ends within 1 mm on x and y.
    for m in [&ii, &iii] {
        assert_eq!(m.moves_within_1mm, m.moves, "scenario {}", m.scenario);
        assert!(m.final_error_mm.x < 1.0 && m.final_error_mm.y < 1.0);
    }
    // Feedforward is what buys the accuracy: Scenario I tracks worse.
    assert!(i.max_tracking_error_mm.x > 5.0 * ii.max_tracking_error_mm.x);
    // The re-planning runs once per move and stays within the paper's bound.
    assert_eq!(iii.replans.count, 6);
    assert!(iii.replans.max_cycles <= 15);
}

#[test]
fn slow_experiment_runs_within_limits() {
    let m = metrics(SLOW_TOML, "III");
    assert_eq!(m.moves_within_1mm, m.moves);
    assert!(m.max_command.x <= 24.0 && m.max_command.l <= 24.0);
}

#[test]
fn same_experiment_and_seed_give_a_bit_identical_log() {
    let noisy = format!("{FAST_TOML}\nposition_noise = 1e-4\nangle_noise = 1e-3\nseed = 9\n");
    let exp = parse(&noisy, "noisy", "noisy").unwrap();
    let a = log_csv(&run(&exp).unwrap());
    let b = log_csv(&run(&exp).unwrap());
    assert_eq!(a, b);
    // A different seed gives a different log: the noise is really there.
    let other = parse(&noisy.replace("seed = 9", "seed = 10"), "noisy", "noisy").unwrap();
    assert_ne!(a, log_csv(&run(&other).unwrap()));
}

#[test]
fn the_controller_sees_only_sensor_values() {
    // With a mismatched plant (heavier load than the controller believes), the run still works
    // and the logged measurements are the quantised true positions.
    let toml = format!("{FAST_TOML}\n[plant]\nload_mass = 1.0\n");
    let exp = parse(&toml, "mismatch", "mismatch").unwrap();
    assert_eq!(exp.plant.params.load_mass, 1.0);
    assert_eq!(exp.description.crane.load_mass, 0.8);
    let r = run(&exp).unwrap();
    let res = 2.0 * std::f64::consts::PI * 0.0375 / 4096.0;
    let (x, x_meas) = (r.log.real("x").unwrap(), r.log.real("x_meas").unwrap());
    for (x, m) in x.iter().zip(&x_meas).step_by(97) {
        let counts = (x / res).floor();
        assert!((m - counts * res).abs() < 1e-12);
    }
}

#[test]
fn an_open_loop_schedule_drives_the_plant_with_no_controller() {
    // 10 V on x with the hoist held: the trolley reaches (K_e·v − α1)/B_e; then 0 V and it stops.
    let src = "[open_loop]\nschedule = [[0, 10, 0, -0.984], [3, 0, 0, -0.984]]\n[simulation]\nduration = 5\n[initial]\nx = 0.1\ny = 0.3\nl = 0.3\n";
    let exp = parse(src, "ol.toml", "ol").unwrap();
    let r = run(&exp).unwrap();
    let p = crane_model::CraneParams::default();
    let expected = (p.x.voltage_gain * 10.0 - p.x.coulomb_pos) / p.x.damping;
    let t = r.log.real("t").unwrap();
    let at = |time: f64| t.iter().position(|s| (s - time).abs() < 1e-9).unwrap();
    let mean = (r.log.at(at(2.9), "x") - r.log.at(at(1.9), "x")) / 1.0;
    assert!((mean - expected).abs() < 0.01 * expected, "{mean} vs {expected}");
    let i = at(2.5);
    assert_eq!([r.log.at(i, "u_x"), r.log.at(i, "u_y"), r.log.at(i, "u_l")], [10.0, 0.0, -0.984]);
    assert!(r.log.at(at(4.9), "vx").abs() < 1e-9, "stopped by friction");
    assert!(r.metrics.max_tracking_error_mm.x.is_nan());
    assert_eq!(r.metrics.method, "open_loop");
}
