//! Manual operation on the simulated crane: a scripted operator (`[[operator]]`) drives each
//! method with a manual mode through its jog; a release at full speed under the recommended
//! method leaves the load still after the shaped brake and its braking distance, and without
//! sway suppression it swings on; the true state stays inside the workspace whatever the stick
//! does; bad scripts are refused naming the key.

use crane_control::shaper::pendulum_period;
use crane_model::rng::Rng;
use crane_sim::{parse, run};

/// A crane at rest at (0.05, 0.30) m on a 0.30 m rope; `entries` the operator's script.
fn operator(method: &str, duration: f64, entries: &str) -> String {
    format!(
        "[trajectory]\nstart = [0.05, 0.3, 0.3]\n[controller]\nmethod = \"{method}\"\n\
         [simulation]\nduration = {duration}\n{entries}"
    )
}

fn entry(t: f64, stick: [f64; 3], suppression: bool) -> String {
    format!(
        "[[operator]]\nt = {t}\nstick = [{}, {}, {}]\nsuppression = {suppression}\n",
        stick[0], stick[1], stick[2]
    )
}

/// Full stick on x from 0.5 s for 3 s (the shaped reference then cruises at v_max = 0.3 m/s:
/// 1.5 s to v_max, a ZVD's period more for the shaped path), then released, on a 2 m runway
/// (the lab rig's 0.72 m is too short to brake from full speed shaped); the run's metrics.
fn release(method: &str, suppression: bool) -> crane_runtime::Metrics {
    let script = entry(0.0, [0.0; 3], suppression)
        + &entry(0.5, [1.0, 0.0, 0.0], suppression)
        + &entry(3.5, [0.0; 3], suppression);
    let text = operator(method, 16.0, &script)
        + "[workspace]
x = { min = 0.0, max = 2.0 }
";
    let exp = parse(&text, "release.toml", "release").unwrap();
    let r = run(&exp).unwrap();
    assert!(r.fault.is_none(), "{method}: {:?}", r.fault);
    assert_eq!(r.metrics.outcome, "completed", "{method}");
    r.metrics
}

#[test]
fn a_release_at_full_speed_is_still_after_the_shaped_brake_with_suppression_and_swings_without() {
    let (v, a, rope) = (0.3, 0.2, 0.3);
    let period = pendulum_period(rope, 9.81);
    let on = release("zvd-damped", true);
    let m = on.manual.as_ref().expect("an operator's run has release figures");
    assert_eq!(m.releases, 1);
    // The shaped brake lasts v/a plus the ZVD's period; the load is still (within 0.3°) by its
    // end, give or take the sampling and the tracking loop.
    let still = m.release_to_still_s[0];
    assert!(still <= v / a + period + 0.1, "still {still} s after the release (brake {} s)", v / a + period);
    // The trolley brakes over v²/(2a) + v·T/2 (the jog's braking distance), within the loop's
    // tracking error.
    let d = v * v / (2.0 * a) + v * period / 2.0;
    assert!(
        (m.release_travel_m[0] - d).abs() < 0.01,
        "travel {} m, braking distance {d} m",
        m.release_travel_m[0]
    );
    assert!(on.residual_swing_deg.x < 0.3, "residual {}°", on.residual_swing_deg.x);

    let off = release("zvd-damped", false);
    let m_off = off.manual.as_ref().unwrap();
    // Unshaped, the brake at a_max leaves the load swinging with about a_max/g (1.2°), until the
    // method's damping at rest drains it: longer to still, a larger swing.
    let still_off = m_off.release_to_still_s[0];
    assert!(
        still_off.is_nan() || still_off > still + period,
        "without suppression still after {still_off} s"
    );
    assert!(
        off.max_swing_deg.x > on.max_swing_deg.x + 0.5,
        "max swing {} vs {}",
        off.max_swing_deg.x,
        on.max_swing_deg.x
    );
    // And the trolley stops sooner: v²/(2a) alone.
    assert!(
        (m_off.release_travel_m[0] - v * v / (2.0 * a)).abs() < 0.01,
        "travel {}",
        m_off.release_travel_m[0]
    );
}

/// A stick held into the room's edge for good: the jog holds the trolley there, and the
/// recommended method's damping at rest still drains the swing its braking left. (Built in the
/// jog's room, the method's bounds could only push the trolley inward at the edge, and the load
/// swung at about 1° for as long as the stick was held.)
#[test]
fn a_stick_held_into_the_rooms_edge_leaves_the_load_still() {
    let script = entry(0.0, [0.0; 3], true) + &entry(0.5, [1.0, 0.0, 0.0], true);
    let exp = parse(&operator("zvd-damped", 16.0, &script), "edge.toml", "edge").unwrap();
    let room = crane_methods::manual_room(&exp.description);
    let r = run(&exp).unwrap();
    assert!(r.fault.is_none(), "{:?}", r.fault);
    let (t, x) = (r.log.real("t").unwrap(), r.log.real("x").unwrap());
    let (tx, ty) = (r.log.real("theta_x").unwrap(), r.log.real("theta_y").unwrap());
    let k = t.iter().position(|&t| t >= 8.0).unwrap();
    // At the edge: within 5 mm of the room's end, and not past the supervisor's band.
    assert!(
        x[k..].iter().all(|x| (x - room.x.max).abs() < 5e-3),
        "x {} against the edge {}",
        x[k],
        room.x.max
    );
    let swing = (k..t.len()).map(|i| tx[i].hypot(ty[i]).to_degrees()).fold(0.0, f64::max);
    assert!(swing < 0.3, "swing {swing}° from 8 s on, the stick held into the edge");
}

#[test]
fn any_operator_keeps_every_manual_method_inside_the_workspace_without_a_fault() {
    let ws = crane_model::Workspace::default();
    let methods = ["III", "damped", "zv", "zvd", "ei", "zvd-damped", "lqr", "I"];
    for (seed, method) in (0..6).flat_map(|round| methods.iter().map(move |m| (round, m))).enumerate() {
        let (seed, method) = (seed, method.1);
        let mut rng = Rng::for_stream(11, seed as u64);
        let mut script = String::new();
        let mut t = 0.2;
        for _ in 0..8 {
            let s = [0, 1, 2].map(|_| rng.uniform(-1.3, 1.3).clamp(-1.0, 1.0));
            script += &entry((t * 100.0f64).round() / 100.0, s, rng.uniform(0.0, 1.0) < 0.7);
            t += rng.uniform(0.3, 2.5);
        }
        script += &entry((t * 100.0f64).round() / 100.0, [0.0; 3], true);
        let text = operator(method, t + 8.0, &script);
        if let Ok(dir) = std::env::var("CRANE_MANUAL_DUMP") {
            std::fs::write(format!("{dir}/{method}.toml"), &text).unwrap();
        }
        let exp = parse(&text, "random.toml", "random").unwrap();
        let r = run(&exp).unwrap();
        if ["III", "damped"].contains(method) {
            // A known gap (README): load-swing control (39) moves the reference off the jog's
            // path, up to 20 mm after a full-speed reversal, so near an edge the trolley can
            // enter the supervisor's band. That stop, and only it, is allowed here.
            if let Some(f) = &r.fault {
                assert_eq!(
                    f.fault.kind,
                    crane_control::fault::FaultKind::WorkspaceLimit,
                    "{method}: {f:?}\n{script}"
                );
            }
        } else {
            assert!(r.fault.is_none(), "{method}: {:?}\n{script}", r.fault);
        }
        assert_eq!(r.metrics.end_stops, 0, "{method}");
        let log = &r.log;
        for (name, range) in [("x", ws.x), ("y", ws.y), ("l", ws.l)] {
            let v = log.real(name).unwrap();
            assert!(v.iter().all(|p| range.contains(*p)), "{method}: the true {name} left {range:?}");
        }
        if r.fault.is_none() {
            assert!(r.metrics.manual.as_ref().is_some_and(|m| m.releases >= 1), "{method}");
        }
    }
}

#[test]
fn bad_operator_scripts_are_refused_naming_the_key() {
    let ok = entry(0.5, [1.0, 0.0, 0.0], true);
    let err = |text: &str| parse(text, "op.toml", "op").unwrap_err().key;
    let no_duration = "[trajectory]\nstart = [0.1, 0.3, 0.3]\n".to_string() + &ok;
    assert_eq!(err(&no_duration).as_deref(), Some("simulation.duration"));
    assert_eq!(err(&operator("mpc", 5.0, &ok)).as_deref(), Some("controller.method"));
    assert_eq!(
        err(&operator("III", 5.0, &entry(0.5, [1.5, 0.0, 0.0], true))).as_deref(),
        Some("operator.stick")
    );
    let twice = entry(1.0, [0.0; 3], true) + &entry(1.0, [0.0; 3], true);
    assert_eq!(err(&operator("III", 5.0, &twice)).as_deref(), Some("operator.t"));
    let with_moves = "[trajectory]\npreset = \"fast\"\n[simulation]\nduration = 5.0\n".to_string() + &ok;
    assert_eq!(err(&with_moves).as_deref(), Some("trajectory.preset"));
    let outside = "[trajectory]\nstart = [0.9, 0.3, 0.3]\n[simulation]\nduration = 5.0\n".to_string() + &ok;
    assert_eq!(err(&outside).as_deref(), Some("trajectory.start"));
}
