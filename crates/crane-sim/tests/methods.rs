//! Methods beyond the paper, each against its defining property on the simulated crane.

use crane_sim::{parse, run};

/// One fast move, then a long dwell with a 1 N, 0.5 s gust on the load at 7 s (the crane at rest).
const GUST_AT_REST: &str = "[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 8.0\n\
[[wind.gusts]]\nstart = 7.0\nduration = 0.5\nforce = [1.0, 0.0, 0.0]\n";

fn swing_after(method: &str) -> (f64, f64, f64) {
    let exp = parse(GUST_AT_REST, "gust.toml", "gust").unwrap().with_method(method).unwrap();
    let r = run(&exp).unwrap();
    assert!(r.fault.is_none(), "{method}: {:?}", r.fault);
    let log = &r.log;
    let (t, tx, ty, x) = (
        log.real("t").unwrap(),
        log.real("theta_x").unwrap(),
        log.real("theta_y").unwrap(),
        log.real("x").unwrap(),
    );
    let swing = |t0: f64, t1: f64| {
        (0..t.len())
            .filter(|&i| t[i] >= t0 && t[i] < t1)
            .map(|i| tx[i].hypot(ty[i]).to_degrees())
            .fold(0.0, f64::max)
    };
    // The dwell of the first move ends at 5 + 8 = 13 s.
    let k = t.iter().position(|&t| t >= 12.9).unwrap();
    (swing(7.5, 8.0), swing(12.5, 13.0), (x[k] - 0.5).abs())
}

#[test]
fn damped_damps_a_swing_at_rest_that_the_paper_leaves_ringing() {
    let (gust_iii, later_iii, _) = swing_after("III");
    let (gust, later, off) = swing_after("damped");
    println!("III: {gust_iii:.2} deg after the gust, {later_iii:.3} deg 5 s later; damped: {gust:.2}, {later:.3}, trolley {:.1} mm off", off * 1e3);
    assert!(gust > 5.0 && gust_iii > 5.0, "the gust swings the load: {gust}, {gust_iii}");
    // Swing control is off at rest in the paper: nothing damps the pendulum.
    assert!(later_iii > 0.8 * gust_iii, "III: {later_iii} of {gust_iii}");
    // The acceptance figure of the issue: under 0.3° within 5 s of the gust.
    assert!(later < 0.3, "damped: {later} deg 5 s after the gust");
    // And the trolley, moved to drain the swing, is on its way back to the target.
    assert!(off < 0.05, "damped: the trolley is {off} m off the target");
}

#[test]
fn damped_keeps_the_paper_accuracy_and_swings_less_on_the_fast_experiment() {
    let fast = |m: &str| {
        let exp = parse(crane_sim::FAST_TOML, "fast.toml", "fast").unwrap().with_method(m).unwrap();
        run(&exp).unwrap().metrics
    };
    let (iii, damped) = (fast("III"), fast("damped"));
    println!(
        "arrival swing III {:?} deg, settle {:?} s; damped {:?} deg, settle {:?} s",
        iii.arrival_swing_deg, iii.settle_time_s, damped.arrival_swing_deg, damped.settle_time_s
    );
    // III's swing rings through every 4 s dwell; damped settles under 0.3° in each.
    assert!(iii.settle_time_s.is_none(), "{:?}", iii.settle_time_s);
    assert!(damped.settle_time_s.is_some_and(|t| t < 4.0), "{:?}", damped.settle_time_s);
    assert_eq!(damped.moves_within_1mm, damped.moves, "{:?}", damped.final_error_mm);
    assert!(damped.fault.is_none() && damped.end_stops == 0);
    assert!(damped.max_swing_deg.x < iii.max_swing_deg.x && damped.max_swing_deg.y < iii.max_swing_deg.y);
}

#[test]
fn shaped_methods_and_lqr_damp_a_gust_at_rest() {
    for m in ["zv", "zvd", "ei", "lqr"] {
        let (gust, later, off) = swing_after(m);
        println!(
            "{m}: {gust:.2} deg after the gust, {later:.3} deg 5 s later, trolley {:.1} mm off",
            off * 1e3
        );
        assert!(gust > 5.0, "{m}: the gust swings the load: {gust}");
        assert!(later < 0.3, "{m}: {later} deg 5 s after the gust");
        assert!(off < 0.05, "{m}: the trolley is {off} m off the target");
    }
}

#[test]
fn every_compared_method_completes_the_fast_experiment_within_the_limits() {
    for spec in crane_sim::methods::METHODS.iter().filter(|m| m.compared) {
        let exp = parse(crane_sim::FAST_TOML, "fast.toml", "fast").unwrap().with_method(spec.name).unwrap();
        let r = run(&exp).unwrap();
        let m = &r.metrics;
        println!(
            "{}: max swing {:.2}/{:.2} deg, arrival {:?} deg, settled error {:?} mm",
            spec.name, m.max_swing_deg.x, m.max_swing_deg.y, m.arrival_swing_deg, m.settled_error_mm
        );
        assert!(r.fault.is_none() && m.end_stops == 0, "{}: {:?}", spec.name, r.fault);
        assert_eq!(m.moves_completed, m.moves, "{}", spec.name);
        for v in [m.max_voltage_v.x, m.max_voltage_v.y, m.max_voltage_v.l] {
            assert!(v <= 24.0 + 1e-9, "{}: {v} V", spec.name);
        }
        // Every method but the paper's Scenario I (no feedforward: friction leaves it 1.4 mm off
        // on x) brings the trolley and the rope within 1 mm by the end of each dwell.
        if spec.name == "I" {
            continue;
        }
        for e in [m.settled_error_mm.x, m.settled_error_mm.y, m.settled_error_mm.l] {
            assert!(e < 1.0, "{}: settled error {e} mm", spec.name);
        }
    }
}

#[test]
fn shaped_references_swing_less_than_the_paper_on_the_fast_experiment() {
    let fast = |m: &str| {
        let exp = parse(crane_sim::FAST_TOML, "fast.toml", "fast").unwrap().with_method(m).unwrap();
        run(&exp).unwrap().metrics
    };
    let iii = fast("III");
    for m in ["zv", "zvd", "ei"] {
        let s = fast(m);
        // The shaper removes the swing the LSPB excites: under half the paper's, on the way and
        // at the arrival; 0.42° per axis is the least a 5 s move can swing (reading notes §7).
        assert!(s.max_swing_deg.x < 0.5 * iii.max_swing_deg.x, "{m}: {:?}", s.max_swing_deg);
        assert!(s.max_swing_deg.y < 0.5 * iii.max_swing_deg.y, "{m}: {:?}", s.max_swing_deg);
        let (a, b) = (s.arrival_swing_deg.unwrap(), iii.arrival_swing_deg.unwrap());
        assert!(a < 0.25 * b, "{m}: arrival swing {a} vs III {b}");
    }
}
