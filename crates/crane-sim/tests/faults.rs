//! Faults and the controlled stop, on the fast experiment.

use crane_sim::run::RunResult;
use crane_sim::{compute, parse, run, Metrics, FAST_TOML};

fn fast_with(extra: &str) -> (RunResult, Metrics) {
    let src = format!("{FAST_TOML}\n{extra}");
    let exp = parse(&src, "fault.toml", "fault").unwrap();
    let r = run(&exp).unwrap();
    let m = compute(&r, "fault", "III", exp.controller.voltage_limit);
    (r, m)
}

fn assert_controlled_stop(r: &RunResult, m: &Metrics) {
    let f = r.fault.expect("a fault is detected");
    let stop = f.stopped_at.expect("the stop completes");
    // Every voltage finite and within limits, the whole run.
    for s in &r.samples {
        assert!(s.volts.iter().all(|v| v.is_finite() && v.abs() <= 24.0), "t {}: {:?}", s.t, s.volts);
        assert!(s.estimate.iter().flatten().chain(s.reference.iter().flatten()).all(|v| v.is_finite()));
    }
    // The references decelerate within a_max (x, y) and the hoist limit.
    for s in r.samples.iter().filter(|s| s.t >= f.detected_at) {
        assert!(s.command[0].abs() <= 0.2 + 1e-9 && s.command[1].abs() <= 0.2 + 1e-9, "{:?}", s.command);
        assert!(s.command[2].abs() <= 0.1 + 1e-9);
    }
    // Halted: references at rest, and the trolley comes to rest near them.
    let last = r.samples.last().unwrap();
    assert!(last.t > stop + 2.0, "the run goes on to show the hold");
    for i in 0..3 {
        assert!(last.reference[i][1] == 0.0, "reference velocity {:?}", last.reference);
    }
    assert!(
        last.state.v[0].abs() < 0.01 && last.state.v[1].abs() < 0.01,
        "trolley still moving {:?}",
        last.state.v
    );
    assert_eq!(m.fault.as_ref().unwrap().stopped_at_s, Some(stop));
    assert!(r.events.iter().any(|e| e.kind == "fault_detected"));
    assert!(r.events.iter().any(|e| e.kind == "stop_complete"));
}

#[test]
fn normal_runs_raise_no_fault() {
    for extra in [
        "",
        "[controller]\nscenario = \"I\"\n",
        "[sensors]\nposition_noise = 2e-5\nangle_noise = 5e-4\nseed = 1\n",
    ] {
        let src = format!(
            "{}\n{extra}",
            FAST_TOML
                .replace("[controller]\nscenario = \"III\"\n", "")
                .replace("[sensors]\n", "[sensors_unused]\n")
        );
        let src = src.replace(
            "[sensors_unused]\n# Encoders with 4096 counts per revolution, no added noise.\nideal = false\n",
            "",
        );
        let exp = parse(&src, "ok.toml", "ok").unwrap();
        let r = run(&exp).unwrap();
        assert!(r.fault.is_none(), "{extra}: {:?}", r.fault);
    }
}

#[test]
fn a_nan_on_the_x_encoder_is_detected_within_one_sample_and_stops_the_crane() {
    let (r, m) =
        fast_with("[[faults.sensor]]\nchannel = \"x\"\nkind = \"nan\"\nstart = 1.5\nduration = 100.0\n");
    let f = r.fault.unwrap();
    assert_eq!(f.fault.kind.name(), "non_finite");
    assert_eq!(f.fault.channel, 0);
    assert!(f.detected_at - 1.5 < 0.01 + 1e-9, "detected at {}", f.detected_at);
    assert_controlled_stop(&r, &m);
    // Dead reckoning on x keeps the trolley near where the reference stopped.
    let last = r.samples.last().unwrap();
    assert!(
        (last.state.q[0] - last.reference[0][0]).abs() < 0.02,
        "{} vs {}",
        last.state.q[0],
        last.reference[0][0]
    );
}

#[test]
fn a_frozen_swing_encoder_during_a_fast_move_is_detected_and_the_swing_stays_bounded() {
    let (r, m) = fast_with("[[faults.sensor]]\nchannel = \"theta_x\"\nkind = \"frozen\"\nstart = 0.5\n");
    let f = r.fault.unwrap();
    assert_eq!(f.fault.kind.name(), "frozen", "{:?}", f.fault);
    assert_eq!(f.fault.channel, 3);
    assert!(f.detected_at < 2.0, "detected at {}", f.detected_at);
    assert_controlled_stop(&r, &m);
    let after = m.fault.as_ref().unwrap().max_swing_after_deg;
    assert!(after < 5.0, "swing after the stop {after} deg");
}

#[test]
fn a_dead_hoist_motor_is_detected_and_the_trolley_stops() {
    let (r, m) = fast_with("[[faults.motor]]\nmotor = \"l\"\nkind = \"dead\"\nstart = 0.5\n");
    let f = r.fault.unwrap();
    assert_eq!(f.fault.kind.name(), "not_following", "{:?}", f.fault);
    assert_eq!(f.fault.channel, 2);
    assert_controlled_stop(&r, &m);
    assert!(r.events.iter().any(|e| e.kind == "fault_injected" && e.detail.contains("motor l")));
}

#[test]
fn a_gust_mid_move_is_recovered_without_a_fault() {
    // 0.8 N on the load for 0.25 s in the constant-velocity zone of the first move: several
    // degrees of swing.
    let (r, m) = fast_with("[[wind.gusts]]\nstart = 2.2\nduration = 0.25\nforce = [0.8, -0.8, 0.0]\n");
    assert!(r.fault.is_none(), "{:?}", r.fault);
    let first_move_swing = r
        .samples
        .iter()
        .filter(|s| s.t > 2.2 && s.t < 3.0)
        .map(|s| s.state.q[3].abs().max(s.state.q[4].abs()).to_degrees())
        .fold(0.0, f64::max);
    assert!(first_move_swing > 3.0, "the gust swings the load: {first_move_swing} deg");
    let mv = r.moves[0];
    let e = mv.final_error.unwrap();
    let extended = mv.replan.unwrap().extended();
    assert!((e[0].abs() < 1e-3 && e[1].abs() < 1e-3) || extended, "final error {e:?}, extended {extended}");
    if extended {
        assert!(r.events.iter().any(|e| e.kind == "replan_extended"));
    }
    assert_eq!(m.moves_within_1mm, m.moves);
}

#[test]
fn lost_samples_for_too_long_and_spikes_are_faults_but_one_lost_sample_is_not() {
    let (r, _) =
        fast_with("[[faults.sensor]]\nchannel = \"y\"\nkind = \"lost\"\nstart = 1.0\nduration = 0.03\n");
    assert!(r.fault.is_none(), "{:?}", r.fault);
    assert!(r.samples.iter().any(|s| s.rejected & 2 != 0), "the controller saw the lost samples");
    let (r, m) =
        fast_with("[[faults.sensor]]\nchannel = \"y\"\nkind = \"lost\"\nstart = 1.0\nduration = 1.0\n");
    assert_eq!(r.fault.unwrap().fault.kind.name(), "lost");
    assert_controlled_stop(&r, &m);
    let (r, m) =
        fast_with("[[faults.sensor]]\nchannel = \"l\"\nkind = \"spike\"\nstart = 3.0\namount = 0.02\n");
    assert_eq!(r.fault.unwrap().fault.kind.name(), "jump");
    assert_controlled_stop(&r, &m);
}

#[test]
fn a_slow_drift_is_not_detected_from_the_measurements_alone() {
    // 1 mm/s on x: below every bound. The controller follows the drifting encoder; the true
    // trolley ends off target by about the drift. Recorded as a limit of the detection.
    let (r, m) =
        fast_with("[[faults.sensor]]\nchannel = \"x\"\nkind = \"drift\"\nstart = 0.0\namount = 0.001\n");
    assert!(r.fault.is_none());
    assert!(m.final_error_mm.x > 1.0);
}
