//! Faults and the controlled stop, on the fast experiment.

use crane_runtime::events::EventKind;
use crane_runtime::Metrics;
use crane_runtime::RunResult;
use crane_sim::{parse, run, FAST_TOML};

fn fast_with(extra: &str) -> (RunResult, Metrics) {
    let src = format!("{FAST_TOML}\n{extra}");
    let exp = parse(&src, "fault.toml", "fault").unwrap();
    let r = run(&exp).unwrap();
    let m = r.metrics.clone();
    (r, m)
}

/// Column `name` of the log.
fn col(r: &RunResult, name: &str) -> Vec<f64> {
    r.log.real(name).unwrap_or_else(|| panic!("no column {name}"))
}

/// Rows at or after `t0`.
fn from(r: &RunResult, t0: f64) -> std::ops::Range<usize> {
    let t = col(r, "t");
    t.iter().position(|&t| t >= t0).unwrap_or(t.len())..t.len()
}

fn assert_controlled_stop(r: &RunResult, m: &Metrics) {
    let f = r.fault.expect("a fault is detected");
    let stop = f.stopped_at.expect("the stop completes");
    // Every voltage finite and within limits, the whole run.
    for name in ["u_x", "u_y", "u_l"] {
        assert!(col(r, name).iter().all(|v| v.is_finite() && v.abs() <= 24.0), "{name}");
    }
    for name in ["x_hat", "y_hat", "l_hat", "vx_hat", "vy_hat", "vl_hat", "x_ref", "y_ref", "l_ref", "vx_ref"]
    {
        assert!(col(r, name).iter().all(|v| v.is_finite()), "{name}");
    }
    // The references decelerate within a_max (x, y) and the hoist limit.
    let (ax, ay, al) = (col(r, "ax_cmd"), col(r, "ay_cmd"), col(r, "al_cmd"));
    for i in from(r, f.detected_at) {
        assert!(ax[i].abs() <= 0.2 + 1e-9 && ay[i].abs() <= 0.2 + 1e-9, "{} {}", ax[i], ay[i]);
        assert!(al[i].abs() <= 0.1 + 1e-9);
    }
    // Stopped: references at rest, and the trolley comes to rest near them.
    let last = r.log.rows() - 1;
    assert!(r.log.at(last, "t") > stop + 2.0, "the run goes on to show the hold");
    for v in ["vx_ref", "vy_ref", "vl_ref"] {
        assert!(r.log.at(last, v) == 0.0, "reference velocity {v} {}", r.log.at(last, v));
    }
    assert!(
        r.log.at(last, "vx").abs() < 0.01 && r.log.at(last, "vy").abs() < 0.01,
        "trolley still moving {} {}",
        r.log.at(last, "vx"),
        r.log.at(last, "vy")
    );
    assert_eq!(m.fault.as_ref().unwrap().stopped_at_s, Some(stop));
    assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::FaultDetected(_))));
    assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::StopComplete { .. })));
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
    // Without its encoder x cannot be held in closed loop: its motor is switched off and the
    // drive's damping stops the trolley within about v·J_e/B_e (0.15 m/s · 0.078 s = 12 mm),
    // while y and the hoist are braked and held in closed loop.
    let t = col(&r, "t");
    let k = t.iter().position(|&t| t >= f.detected_at).unwrap();
    let last = r.log.rows() - 1;
    let (x0, v0, x1) = (r.log.at(k, "x"), r.log.at(k, "vx"), r.log.at(last, "x"));
    let p = crane_model::CraneParams::default();
    let coast = v0.abs() * p.x.inertia / p.x.damping;
    assert!((x1 - x0).abs() <= coast * 1.2 + 1e-3, "coasted {} m, bound {coast} m", x1 - x0);
    assert!(col(&r, "u_x")[k..].iter().all(|&u| u == 0.0), "x motor off after the detection");
    assert_eq!(r.log.at(last, "open_loop"), 1.0, "x in open loop");
    assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::StopComplete { open_loop: 1 })));
}

#[test]
fn a_frozen_swing_encoder_during_a_fast_move_is_detected_and_the_swing_stays_bounded() {
    let (r, m) = fast_with("[[faults.sensor]]\nchannel = \"theta_x\"\nkind = \"frozen\"\nstart = 0.5\n");
    let f = r.fault.unwrap();
    assert_eq!(f.fault.kind.name(), "frozen", "{:?}", f.fault);
    assert_eq!(f.fault.channel, 3);
    // Frozen at 0.5 s mid-swing: a still pendulum at that reading needs a trolley acceleration
    // (−g·tan θ) the trolley does not have, so after `frozen_time` = 1 s it is frozen.
    assert!(f.detected_at >= 1.5 - 0.02 && f.detected_at <= 1.5 + 0.05, "detected at {}", f.detected_at);
    assert_controlled_stop(&r, &m);
    let after = m.fault.as_ref().unwrap().max_swing_after_deg;
    assert!(after < 5.0, "swing after the stop {after} deg");
}

#[test]
fn a_dead_hoist_motor_is_detected_and_the_trolley_stops() {
    let (r, m) = fast_with("[[faults.motor]]\nmotor = \"l\"\nkind = \"dead\"\nstart = 0.5\n");
    let f = r.fault.unwrap();
    // A dead motor and a frozen encoder look alike from the measurements: the reading does not
    // change while the reference moves.
    assert!(["not_following", "frozen"].contains(&f.fault.kind.name()), "{:?}", f.fault);
    assert_eq!(f.fault.channel, 2);
    assert_controlled_stop(&r, &m);
    assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::MotorFaultInjected(f) if f.motor == 2)));
}

#[test]
fn a_gust_mid_move_is_recovered_without_a_fault() {
    // 0.8 N on the load for 0.25 s in the constant-velocity zone of the first move: several
    // degrees of swing.
    let (r, m) = fast_with("[[wind.gusts]]\nstart = 2.2\nduration = 0.25\nforce = [0.8, -0.8, 0.0]\n");
    assert!(r.fault.is_none(), "{:?}", r.fault);
    let (t, tx, ty) = (col(&r, "t"), col(&r, "theta_x"), col(&r, "theta_y"));
    let first_move_swing = (0..t.len())
        .filter(|&i| t[i] > 2.2 && t[i] < 3.0)
        .map(|i| tx[i].abs().max(ty[i].abs()).to_degrees())
        .fold(0.0, f64::max);
    assert!(first_move_swing > 3.0, "the gust swings the load: {first_move_swing} deg");
    let mv = r.moves[0];
    let e = mv.final_error.unwrap();
    let extended = mv.replan.unwrap().extended();
    assert!((e[0].abs() < 1e-3 && e[1].abs() < 1e-3) || extended, "final error {e:?}, extended {extended}");
    if extended {
        assert!(r.events.iter().any(|e| matches!(e.kind, EventKind::ReplanExtended { .. })));
    }
    assert_eq!(m.moves_within_1mm, m.moves);
}

#[test]
fn lost_samples_for_too_long_and_spikes_are_faults_but_one_lost_sample_is_not() {
    let (r, _) =
        fast_with("[[faults.sensor]]\nchannel = \"y\"\nkind = \"lost\"\nstart = 1.0\nduration = 0.03\n");
    assert!(r.fault.is_none(), "{:?}", r.fault);
    assert!(col(&r, "rejected").iter().any(|&m| (m as i64) & 2 != 0), "the controller saw the lost samples");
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
