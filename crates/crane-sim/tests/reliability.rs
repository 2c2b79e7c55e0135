//! Where users go: ordinary moves anywhere in the workspace never fault and end within 1 mm, and
//! under any combination of faults the stop holds, checked on the true plant state.

use crane_runtime::events::EventKind;
use crane_runtime::RunResult;
use crane_sim::{parse, run};
use proptest::prelude::*;
mod common;

use common::cases;

/// A move: target and rope lengths.
#[derive(Clone, Debug)]
struct MoveSpec {
    to: [f64; 2],
    rope_lift: f64,
    rope_end: f64,
}

/// What kind of move, and its random numbers.
type Draw = (usize, f64, f64, f64, f64, f64);

/// Moves of every kind: single-axis, hoist only, diagonal, short, long, anywhere.
fn a_move() -> impl Strategy<Value = Draw> {
    (0usize..6, 0.05f64..0.67, 0.05f64..0.83, 0.0005f64..0.005, 0.08f64..0.6, 0.08f64..0.6)
}

/// The target of a drawn move from `from`.
fn target(from: [f64; 2], (kind, x, y, short, _, _): Draw) -> [f64; 2] {
    match kind {
        0 => [x, from[1]],                                               // x only
        1 => [from[0], y],                                               // y only
        2 => from,                                                       // hoist only
        3 => [(from[0] + short).min(0.67), (from[1] - short).max(0.05)], // short
        4 => [if from[0] < 0.36 { 0.67 } else { 0.05 }, if from[1] < 0.44 { 0.83 } else { 0.05 }], // long
        _ => [x, y],                                                     // anywhere
    }
}

fn plan_text(start: [f64; 3], moves: &[MoveSpec], ideal: bool) -> String {
    let mut s = format!("[trajectory]\nstart = [{}, {}, {}]\ndwell = 2.0\n", start[0], start[1], start[2]);
    for m in moves {
        s.push_str(&format!(
            "[[trajectory.moves]]\nto = [{}, {}]\nrope_lift = {}\nrope_end = {}\n",
            m.to[0], m.to[1], m.rope_lift, m.rope_end
        ));
    }
    s.push_str(&format!("[sensors]\nideal = {ideal}\n"));
    s
}

fn plans() -> impl Strategy<Value = (String, usize)> {
    (0.05f64..0.67, 0.05f64..0.83, 0.08f64..0.6, any::<bool>(), prop::collection::vec(a_move(), 1..4))
        .prop_map(|(x, y, l, ideal, draws)| {
            // Each move starts where the last one ended.
            let mut from = [x, y];
            let moves: Vec<MoveSpec> = draws
                .iter()
                .map(|d| {
                    let to = target(from, *d);
                    from = to;
                    MoveSpec { to, rope_lift: d.4, rope_end: d.5 }
                })
                .collect();
            (plan_text([x, y, l], &moves, ideal), moves.len())
        })
}

proptest! {
    #![proptest_config(cases(256))]

    #[test]
    fn ordinary_moves_anywhere_never_fault_and_end_within_a_millimetre((text, n) in plans()) {
        let exp = match parse(&text, "moves.toml", "moves") {
            Ok(e) => e,
            // A plan the planner refuses says why; it is not a fault.
            Err(e) => { prop_assert!(e.to_string().starts_with("moves.toml"), "{e}"); return Ok(()); }
        };
        let r = run(&exp).unwrap();
        prop_assert!(r.fault.is_none(), "{text}\nfault {:?}", r.fault);
        prop_assert_eq!(r.moves.len(), n);
        for (i, m) in r.moves.iter().enumerate() {
            let e = m.final_error.unwrap_or([f64::NAN; 3]);
            prop_assert!(e.iter().all(|e| e.abs() <= 1e-3), "{text}\nmove {}: final error {:?} m", i + 1, e);
        }
        prop_assert_eq!(r.metrics.end_stops, 0);
    }
}

/// The fixed limits of a method on an ordinary plan: the settled error of every move (the trolley
/// within this of each target by the end of its 2 s dwell) \[m\] and the swing at each arrival
/// \[°\], each method's own, none growing with the run's swing:
/// - `zvd-damped` and `zvd-mpc` arrive still and in place: 2 mm (the README's figure) and 0.5°.
/// - The shapers' timing is that of the rope at the plan's start and end; hoisting in between
///   leaves up to about 2° (`zv` arrived with 1.2° after a hoist-only move followed by a lift at
///   0.08 m of rope), whose draining at rest (rest damping pulls the reference back at 1.5 rad/s,
///   slower than the pendulum) walks the trolley: 10 mm and 2°.
/// - `lqr` and `mpc` feed the swing back but follow an unshaped plan: on a 0.12 m move under
///   0.56 m of rope they arrived with 3.2° and 1.6°, within 2 mm: 5 mm and 3.5°.
/// - `damped` is the paper's III with damping at rest: III itself arrived with 4.5° on that
///   move, and `damped` with 4.8° and 5.1° on two such moves (more than the 4.7°, four times
///   `a_max/g`, that an unshaped plan lasting one pendulum period can excite: the swing correction
///   (39) adds to it), its draining of the swing leaving the trolley 32 mm off at the end of the
///   2 s dwell: 60 mm and 6°. These two rows are what the methods do (README, Reliability), not
///   targets.
fn limits(method: &str) -> (f64, f64) {
    match method {
        "zvd-damped" | "zvd-mpc" => (2e-3, 0.5),
        "zv" | "zvd" | "ei" => (10e-3, 2.0),
        "lqr" | "mpc" => (5e-3, 3.5),
        "damped" => (60e-3, 6.0),
        _ => panic!("no limits for {method}"),
    }
}

/// What every method must do on an ordinary plan: no fault, no end stop, every move arriving,
/// within its fixed [`limits`] of settled error and arrival swing, and its own command, before
/// the final clamp, finite.
fn check_method(text: &str, n: usize, method: &str) -> Result<(), TestCaseError> {
    let exp = match parse(text, "moves.toml", "moves") {
        Ok(e) => e,
        Err(e) => {
            prop_assert!(e.to_string().starts_with("moves.toml"), "{e}");
            return Ok(());
        }
    };
    let exp = exp.with_method(method).unwrap();
    let r = run(&exp).unwrap();
    prop_assert!(r.fault.is_none(), "{method}\n{text}\nfault {:?}", r.fault);
    prop_assert_eq!(r.metrics.end_stops, 0, "{}\n{}", method, text);
    prop_assert_eq!(r.metrics.moves_completed, n, "{}\n{}", method, text);
    let (settled, swing) = limits(method);
    let arrival = r.metrics.arrival_swing_deg.unwrap_or(f64::NAN);
    prop_assert!(arrival <= swing, "{method}\n{text}\narrival swing {arrival}° over {swing}°");
    for (i, m) in r.moves.iter().enumerate() {
        let e = m.settled_error.unwrap_or([f64::NAN; 3]);
        prop_assert!(
            e.iter().all(|e| e.abs() <= settled),
            "{method}\n{text}\nmove {}: settled error {:?} m over {settled} m",
            i + 1,
            e
        );
    }
    for u in ["u_unsat_x", "u_unsat_y", "u_unsat_l"] {
        prop_assert!(r.log.real(u).unwrap().iter().all(|u| u.is_finite()), "{method}: {u} not finite");
    }
    Ok(())
}

proptest! {
    #![proptest_config(cases(48))]

    #[test]
    fn every_method_beyond_the_paper_runs_ordinary_moves_anywhere((text, n) in plans(), which in 0usize..7) {
        check_method(&text, n, ["damped", "zv", "zvd", "ei", "zvd-damped", "lqr", "zvd-mpc"][which])?;
    }
}

proptest! {
    // The recommended method on its own, as often as the paper's scenario above.
    #![proptest_config(cases(64))]

    #[test]
    fn zvd_damped_runs_ordinary_moves_anywhere((text, n) in plans()) {
        check_method(&text, n, "zvd-damped")?;
    }
}

proptest! {
    // The MPC solves two quadratic programs a sample: fewer cases.
    #![proptest_config(cases(4))]

    #[test]
    fn mpc_runs_ordinary_moves_anywhere((text, n) in plans()) {
        check_method(&text, n, "mpc")?;
    }
}

#[test]
fn single_axis_moves_of_the_issue_do_not_fault() {
    for to in ["[0.4, 0.1]", "[0.1, 0.6]", "[0.1, 0.1]"] {
        for ideal in [false, true] {
            let text = format!(
                "[trajectory]\nstart = [0.1, 0.1, 0.3]\n[[trajectory.moves]]\nto = {to}\nrope_lift = 0.2\n[sensors]\nideal = {ideal}\n"
            );
            let r = run(&parse(&text, "one.toml", "one").unwrap()).unwrap();
            assert!(r.fault.is_none(), "to {to}, ideal {ideal}: {:?}", r.fault);
            let e = r.moves[0].final_error.unwrap();
            assert!(e.iter().all(|e| e.abs() < 1e-3), "to {to}: {e:?}");
        }
    }
}

const FAST_ONE_TRIP: &str = "[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n";

/// The motors (bits `x, y, l`) a fault file's `[[faults.motor]]` entries fail.
fn failed_motors(text: &str) -> u8 {
    ["x", "y", "l"]
        .iter()
        .enumerate()
        .filter(|(_, m)| text.contains(&format!("motor = \"{m}\"")))
        .fold(0, |bits, (i, _)| bits | 1 << i)
}

/// Invariants of a run with faults, on the true plant state, detected or not (`what` is the fault
/// file, for the message and for the motors it fails):
/// - without a detected fault: no end stop, and every axis still at the end (a creep behind a
///   fault nobody noticed shows there);
/// - with one: the speeds within the plan's limits after the detection, no end stop, the stop
///   complete; from its completion to the end of the run every axis whose motor works moves less
///   than 2 mm and ends below 1 mm/s (an axis whose motor is dead or limited is the physics' to
///   hold: the rig has no brake, and a hoist without its motor lowers on its friction), every
///   axis below 5 mm/s;
/// - the method's own command, before any clamp, finite throughout.
fn assert_stop_holds(r: &RunResult, what: &str) {
    let log = &r.log;
    let last = log.rows() - 1;
    for u in ["u_unsat_x", "u_unsat_y", "u_unsat_l"] {
        assert!(log.real(u).unwrap().iter().all(|u| u.is_finite()), "{what}: {u} not finite");
    }
    let Some(f) = r.fault else {
        assert_eq!(r.metrics.end_stops, 0, "{what}: end stop without a detected fault");
        for axis in ["vx", "vy", "vl"] {
            let v = log.at(last, axis);
            assert!(v.abs() < 0.005, "{what}: no fault detected, {axis} = {v} m/s at the end");
        }
        return;
    };
    let t = log.real("t").unwrap();
    let k0 = t.iter().position(|&t| t >= f.detected_at).unwrap();
    // Speed limits: the plan's v_max, a_max and the hoist's 0.1 m/s. The hoist tracks its
    // reference at the limit with a little overshoot, hence 10 %.
    for (axis, limit) in [("vx", 0.3), ("vy", 0.3), ("vl", 0.11)] {
        let v = log.real(axis).unwrap();
        let worst = v[k0..].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(
            worst <= limit,
            "{what}: {axis} reached {worst} m/s after the detection at {}",
            f.detected_at
        );
    }
    assert!(
        !r.events.iter().any(|e| e.t >= f.detected_at && matches!(e.kind, EventKind::EndStop { .. })),
        "{what}: an end stop after the detection: {:?}",
        r.events
    );
    let stopped = f.stopped_at.unwrap_or_else(|| panic!("{what}: the stop never completed"));
    let k1 = t.iter().position(|&t| t >= stopped).unwrap();
    let failed = failed_motors(what);
    // The known gap (README, Reliability): the stop holds the hoist about the command that held
    // it while it read at rest, so behind a hoist encoder that failed and was never found it
    // holds whatever that command does; a hold that needs no reading needs the load's weight
    // within its friction, which the supervisor does not learn yet.
    let distrusted = log.at(last, "distrusted") as u8;
    let hoist_unseen = what.contains("channel = \"l\"") && distrusted & 0b100 == 0;
    for (i, (q, v)) in [("x", "vx"), ("y", "vy"), ("l", "vl")].into_iter().enumerate() {
        let end = log.at(last, v).abs();
        if i == 2 && hoist_unseen {
            assert!(end < 0.01, "{what}: {v} = {end} m/s at the end behind an unnoticed hoist encoder");
            continue;
        }
        assert!(end < 0.005, "{what}: {v} = {end} m/s at the end");
        if failed & (1 << i) != 0 {
            continue;
        }
        let p = log.real(q).unwrap();
        let drift = p[k1..].iter().fold(0.0f64, |a, q| a.max((q - p[k1]).abs()));
        assert!(drift < 2e-3, "{what}: {q} drifted {drift} m after the stop completed at {stopped} s");
        assert!(end < 0.001, "{what}: {v} = {end} m/s at the end, its motor working");
    }
}

fn fault_spec() -> impl Strategy<Value = String> {
    let sensor = (
        prop::sample::select(vec!["x", "y", "l", "theta_x", "theta_y"]),
        prop::sample::select(vec!["nan", "inf", "spike", "frozen", "lost"]),
        0.2f64..9.0,
        prop::option::of(0.01f64..5.0),
        -0.05f64..0.05,
    )
        .prop_map(|(c, k, start, d, amount)| {
            let mut s = format!("[[faults.sensor]]\nchannel = \"{c}\"\nkind = \"{k}\"\nstart = {start}\n");
            if let Some(d) = d {
                s.push_str(&format!("duration = {d}\n"));
            }
            if k == "spike" {
                s.push_str(&format!("amount = {}\n", if amount.abs() < 0.01 { 0.02 } else { amount }));
            }
            s
        });
    let motor = (prop::sample::select(vec!["x", "y", "l"]), any::<bool>(), 0.2f64..9.0, 0.0f64..12.0)
        .prop_map(|(m, dead, start, limit)| {
            if dead {
                format!("[[faults.motor]]\nmotor = \"{m}\"\nkind = \"dead\"\nstart = {start}\n")
            } else {
                format!(
                    "[[faults.motor]]\nmotor = \"{m}\"\nkind = \"limit\"\nstart = {start}\nlimit = {limit}\n"
                )
            }
        });
    prop_oneof![3 => sensor, 1 => motor]
}

proptest! {
    #![proptest_config(cases(500))]

    #[test]
    fn under_any_combination_of_faults_the_stop_holds(faults in prop::collection::vec(fault_spec(), 1..6)) {
        let text = format!("{FAST_ONE_TRIP}{}", faults.concat());
        let exp = parse(&text, "faults.toml", "faults").unwrap();
        let r = run(&exp).unwrap();
        assert_stop_holds(&r, &text);
    }

    /// The methods with integral action: a frozen x encoder at rest (nothing to show it) and a
    /// stop for a frozen hoist had zvd's integrator wind the trolley off at 11 mm/s.
    #[test]
    fn under_any_combination_of_faults_the_stop_holds_with_integral_action(faults in prop::collection::vec(fault_spec(), 1..6), which in 0usize..3) {
        let text = format!("{FAST_ONE_TRIP}{}", faults.concat());
        let method = ["zvd", "zvd-damped", "zvd-mpc"][which];
        let exp = parse(&text, "faults.toml", "faults").unwrap().with_method(method).unwrap();
        let r = run(&exp).unwrap();
        assert_stop_holds(&r, &format!("{method}\n{text}"));
    }
}

#[test]
fn the_multiple_fault_cases_of_the_issue_hold() {
    let frozen =
        |c: &str, t: f64| format!("[[faults.sensor]]\nchannel = \"{c}\"\nkind = \"frozen\"\nstart = {t}\n");
    let all_frozen: String = ["x", "y", "l", "theta_x", "theta_y"].iter().map(|c| frozen(c, 3.0)).collect();
    let overlapping: String =
        [("x", "nan", 1.0), ("y", "frozen", 1.2), ("l", "lost", 1.4), ("theta_x", "inf", 1.6)]
            .iter()
            .map(|(c, k, t)| format!("[[faults.sensor]]\nchannel = \"{c}\"\nkind = \"{k}\"\nstart = {t}\n"))
            .collect();
    for (name, faults) in [
        ("y and l frozen", format!("{}{}", frozen("y", 3.0), frozen("l", 3.0))),
        ("all frozen", all_frozen),
        ("overlapping", overlapping),
    ] {
        let text = format!("{FAST_ONE_TRIP}{faults}");
        let r = run(&parse(&text, "f.toml", "f").unwrap()).unwrap();
        assert_stop_holds(&r, name);
        // The frozen y encoder is found during the move (its reference moves) and y falls back to
        // open loop; l, whose reference is at rest once the stop began, is held where it is.
        let last = r.log.rows() - 1;
        let open = r.log.at(last, "open_loop") as u8;
        if name != "overlapping" {
            assert!(open & 0b010 != 0, "{name}: y in open loop ({open:b})");
        } else {
            // x (NaN) and l (lost) fail their checks too: every failed channel is distrusted.
            assert_eq!(open & 0b101, 0b101, "{name}: x and l in open loop ({open:b})");
        }
    }
}

/// Found by the property above: an x encoder that freezes in the dwell, where its reference is at
/// rest and nothing shows it, then a frozen hoist encoder and its stop. The integrator of `zvd`
/// wound against the frozen reading and drove the trolley off at 11 mm/s through the stop.
#[test]
fn an_unnoticed_frozen_encoder_does_not_wind_the_integrator_through_a_stop() {
    let faults = "[[faults.sensor]]\nchannel = \"x\"\nkind = \"frozen\"\nstart = 7.77\n\
                  [[faults.sensor]]\nchannel = \"l\"\nkind = \"frozen\"\nstart = 7.94\n";
    for method in ["zvd", "zvd-damped"] {
        assert_stop_holds_where_it_stood(faults, method, "x", 2e-3);
    }
}

/// The fast experiment's round trip with `faults` under `method`: the stop holds
/// ([`assert_stop_holds`]) and `axis`, whose encoder froze at the first target (0.5 m), ends within
/// `bound` \[m\] of it.
fn assert_stop_holds_where_it_stood(faults: &str, method: &str, axis: &str, bound: f64) {
    let text = format!("{FAST_ONE_TRIP}{faults}");
    let exp = parse(&text, "f.toml", "f").unwrap().with_method(method).unwrap();
    let r = run(&exp).unwrap();
    assert_stop_holds(&r, method);
    let q = r.log.real(axis).unwrap();
    let drift = (q[q.len() - 1] - 0.5).abs();
    assert!(drift < bound, "{method}: the trolley ended {drift} m off where it stood on {axis}");
}

/// y freezes in the dwell, the hoist's encoder freezes as the next move begins, and one spike on
/// an angle encoder.
const FROZEN_Y_THEN_L: &str = "[[faults.sensor]]\nchannel = \"y\"\nkind = \"frozen\"\nstart = 7.71\n\
                  [[faults.sensor]]\nchannel = \"l\"\nkind = \"frozen\"\nstart = 8.33\n\
                  [[faults.sensor]]\nchannel = \"theta_x\"\nkind = \"spike\"\nstart = 3.4\namount = 0.02\n";

/// Also found by the property: y freezes unnoticed in the dwell, the hoist's encoder freezes and
/// stops the crane as the next move begins. `zvd-mpc`'s path was moving when the stop braked the
/// reference; the friction feedforward kept the path's sign and crept the trolley off at 7 mm/s.
/// Where the trolley ends: within 20 mm of where it stood (10 mm before the frozen check allowed
/// 2.5 times the believed friction: a frozen y is found later as a move starts, and `zvd` moved
/// it 13.8 mm before the stop); after the stop it holds within 2 mm ([`assert_stop_holds`]).
#[test]
fn a_stop_as_a_move_begins_leaves_no_friction_feedforward_behind_a_frozen_encoder() {
    for method in ["zvd", "zvd-damped", "zvd-mpc"] {
        assert_stop_holds_where_it_stood(FROZEN_Y_THEN_L, method, "y", 2e-2);
    }
}

/// The random case above, kept: a 0.48 m hoist-only lift to 0.08 m, then a move lowering to 0.43 m.
#[test]
fn after_a_long_hoist_only_lift_every_shaped_method_arrives_and_settles() {
    let text = "[trajectory]\nstart = [0.3125578564294982, 0.05, 0.5639856036562096]\ndwell = 2.0\n\
                [[trajectory.moves]]\nto = [0.3125578564294982, 0.05]\nrope_lift = 0.08\nrope_end = 0.08\n\
                [[trajectory.moves]]\nto = [0.4386228300388761, 0.05]\nrope_lift = 0.40112309671021473\n\
                rope_end = 0.4295830556499829\n[sensors]\nideal = false\n";
    for method in ["zv", "zvd", "ei", "zvd-damped"] {
        check_method(text, 2, method).unwrap();
    }
}

/// The same faults under the paper's III. The y encoder freezes in the dwell, where its reference
/// is at rest and nothing shows it; after the stop for the frozen hoist, III's feedback settled on
/// −1.2 to −1.4 V against the frozen reading (its observer balanced between the model's motion
/// and the frozen measurement), inside the frozen check's dead band, and the trolley crept on at
/// 5–9 mm/s (so from f7a5dae until the stop's hold, which keeps a trolley's command within the
/// least break-away of the cranes of the spread once the stop is complete).
#[test]
fn iii_holds_a_stop_behind_an_encoder_that_froze_unnoticed() {
    let text = format!("{FAST_ONE_TRIP}{FROZEN_Y_THEN_L}");
    let r = run(&parse(&text, "f.toml", "f").unwrap()).unwrap();
    assert_stop_holds(&r, "III");
}

/// Found by CI with a fresh random seed (stop 28): y freezes during the first return's start,
/// the hoist's motor fails (limit 0 V) just before; the hoist's encoder then reads a load that
/// does not follow and the crane stops on it. Behind the y encoder that froze unnoticed III
/// crept the trolley on at 8.9 mm/s through the stop.
#[test]
fn iii_holds_a_stop_behind_a_y_encoder_frozen_as_the_hoist_motor_fails() {
    let faults = "[[faults.sensor]]\nchannel = \"y\"\nkind = \"frozen\"\nstart = 5.954615566526435\n\
                  [[faults.motor]]\nmotor = \"l\"\nkind = \"limit\"\nstart = 5.281250399322299\nlimit = 0\n";
    let text = format!("{FAST_ONE_TRIP}{faults}");
    let r = run(&parse(&text, "f.toml", "f").unwrap()).unwrap();
    assert_stop_holds(&r, &text);
}

/// Found by `under_any_combination_of_faults_the_stop_holds_with_integral_action` (a random case):
/// the hoist encoder freezes in the dwell, where its reference is at rest and nothing shows it, and
/// `zvd`'s hoist integrator winds on the frozen reading's error (0.026 mm) until, at −2.1 V, it
/// breaks the hoist away; the load then lowers unobserved at 0.6 mm/s. An x encoder lost at 6.7 s
/// stops the crane; the stop held the integrator where it was, so the lowering went on through the
/// stop, and when the hoist encoder came back at 10.02 s the loop pulled the load back up and the
/// run ended with the hoist at 7 mm/s (so from e10f561 until the stop's hold about the command
/// that held the hoist at rest).
#[test]
fn zvd_holds_a_stop_behind_a_hoist_encoder_that_froze_unnoticed_at_rest() {
    let faults = "[[faults.sensor]]\nchannel = \"x\"\nkind = \"lost\"\nstart = 6.71630702556744\n\
                  [[faults.sensor]]\nchannel = \"l\"\nkind = \"frozen\"\nstart = 5.252409161484187\n\
                  duration = 4.76565126981863\n";
    let text = format!("{FAST_ONE_TRIP}{faults}");
    let exp = parse(&text, "f.toml", "f").unwrap().with_method("zvd").unwrap();
    assert_stop_holds(&run(&exp).unwrap(), "zvd");
}
