//! The supervisor on cranes other than believed (issue 22's done-when): on the lab rig, every
//! compared method runs the fast experiment's round trip without a fault on every corner of the
//! crane spread the frozen check takes for healthy (`crane_control::supervisor::CraneSpread`):
//! Coulomb friction ×0.5 and ×2.5 on every axis at once, viscous damping ×0.7 and ×1.5, the load
//! ×0.25 and ×2.5 of the believed 0.8 kg, with the rig's encoders. The detection of injected
//! faults on the same runs is `tools/detection_times.py`'s, and the reliability properties'.
//! On `experiments/gantry.toml` the same for its spread, its load weighed by its load cell.

use crane_model::CraneParams;
use crane_sim::{parse, run};

/// A `[plant]` section: the load `load` \[kg\] times `m`, and per axis `(name, damping,
/// coulomb_pos, coulomb_neg)` with the damping times `d` and the friction times `f`.
fn plant_section(load: f64, axes: [(&str, f64, f64, f64); 3], [f, d, m]: [f64; 3]) -> String {
    let mut s = format!("[plant]\nload_mass = {}\n", load * m);
    for (name, damping, pos, neg) in axes {
        s += &format!(
            "[plant.{name}]\ndamping = {}\ncoulomb_pos = {}\ncoulomb_neg = {}\n",
            damping * d,
            pos * f,
            neg * f
        );
    }
    s
}

/// The fast round trip on the plant `[friction, damping, load]` times Table 1's.
fn corner_text(corner: [f64; 3]) -> String {
    let p = CraneParams::default();
    let axes =
        [("x", p.x), ("y", p.y), ("l", p.l)].map(|(n, a)| (n, a.damping, a.coulomb_pos, a.coulomb_neg));
    String::from("[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n[sensors]\nideal = false\n")
        + &plant_section(p.load_mass, axes, corner)
}

/// The nominal crane and the eight corners, the load's at `loads` times the believed.
fn corners_with(loads: [f64; 2]) -> Vec<[f64; 3]> {
    let mut c = vec![[1.0, 1.0, 1.0]];
    for f in [0.5, 2.5] {
        for d in [0.7, 1.5] {
            for m in loads {
                c.push([f, d, m]);
            }
        }
    }
    c
}

/// The lab rig's spread: the load ×0.25 and ×2.5.
fn corners() -> Vec<[f64; 3]> {
    corners_with([0.25, 2.5])
}

/// `check` on every job, on two workers sharing one queue (the MPCs solve programs every
/// sample): what it found, in words.
fn on_two_workers(jobs: &[(&str, [f64; 3])], check: fn(&str, [f64; 3]) -> Option<String>) -> Vec<String> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let work = || {
        let mut found = Vec::new();
        loop {
            let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(&(m, c)) = jobs.get(k) else { return found };
            found.extend(check(m, c));
        }
    };
    std::thread::scope(|s| {
        let h = s.spawn(work);
        let mut v = work();
        v.extend(h.join().unwrap());
        v
    })
}

/// One method on one corner: `None` when it ran without a fault and completed both moves, else
/// what happened, in words.
fn failure(method: &str, corner: [f64; 3]) -> Option<String> {
    let text = corner_text(corner);
    let exp = parse(&text, "corner.toml", "corner").unwrap().with_method(method).unwrap();
    let r = run(&exp).unwrap();
    if let Some(f) = r.fault {
        Some(format!(
            "{method} on {corner:?}: {:?} on channel {} at {} s",
            f.fault.kind, f.fault.channel, f.detected_at
        ))
    } else if r.metrics.moves_arrived != 2 {
        Some(format!("{method} on {corner:?}: {} of 2 moves", r.metrics.moves_arrived))
    } else {
        None
    }
}

#[test]
fn no_method_faults_on_any_corner_of_the_crane_spread() {
    let methods: Vec<&str> = crane_methods::METHODS.iter().filter(|m| m.compared).map(|m| m.name).collect();
    assert!(methods.len() >= 11, "{methods:?}");
    let jobs: Vec<(&str, [f64; 3])> =
        methods.iter().flat_map(|m| corners().into_iter().map(move |c| (*m, c))).collect();
    let found = on_two_workers(&jobs, failure);
    assert!(found.is_empty(), "false faults:\n{}", found.join("\n"));
}

/// The test can fail: a crane beyond the spread (friction ×6 on every axis, which holds the hoist
/// and the trolleys against commands the least-motion model says must move them) is stopped.
#[test]
fn a_crane_beyond_the_spread_is_stopped() {
    let text = corner_text([6.0, 1.0, 1.0]);
    let r = run(&parse(&text, "beyond.toml", "beyond").unwrap()).unwrap();
    assert!(r.fault.is_some(), "friction x6: no fault");
}

/// `experiments/gantry.toml` (force drives, 1 mm encoders, a 10 kg load cell) on the plant
/// `[friction, damping, load]` times the file's crane.
fn gantry_corner_text(corner: [f64; 3]) -> String {
    let axes = [("x", 2000.0, 1200.0, 1200.0), ("y", 600.0, 400.0, 400.0), ("l", 3000.0, 1000.0, 1000.0)];
    String::from(include_str!("../../../experiments/gantry.toml"))
        + "\n"
        + &plant_section(5000.0, axes, corner)
}

/// The gantry's spread: friction ×0.5 and ×2.5, damping ×0.7 and ×1.5, the load ×0.25 and ×1.5
/// of the believed 5 t (×2.5, 12.5 t, is beyond its 80 kN hoist, which holds 8.2 t with its
/// friction; the plan's lift needs more than 80 kN from 8 t on).
fn gantry_corners() -> Vec<[f64; 3]> {
    corners_with([0.25, 1.5])
}

/// One method on one gantry corner: `None` when it ran without a fault and completed both moves.
fn gantry_failure(method: &str, corner: [f64; 3]) -> Option<String> {
    let exp =
        parse(&gantry_corner_text(corner), "gantry.toml", "gantry").unwrap().with_method(method).unwrap();
    let r = run(&exp).unwrap();
    match r.fault {
        Some(f) => Some(format!(
            "{method} on {corner:?}: {:?} on channel {} at {} s",
            f.fault.kind, f.fault.channel, f.detected_at
        )),
        None if r.metrics.moves_arrived != 2 => {
            Some(format!("{method} on {corner:?}: {} of 2 moves", r.metrics.moves_arrived))
        }
        None => None,
    }
}

/// Issue 22's done-when on the gantry: every compared method but I (refused before it runs, the
/// test below) and `mpc` (two programs a sample: `tools/detection_times.py --cranes gantry`
/// runs it in `.ci/run`) completes the round trip on every corner of the gantry's spread, the
/// load weighed by the file's load cell.
#[test]
fn no_method_faults_on_any_corner_of_the_gantry_spread() {
    let methods: Vec<&str> = crane_methods::METHODS
        .iter()
        .filter(|m| m.compared && m.name != "I" && m.name != "mpc")
        .map(|m| m.name)
        .collect();
    let jobs: Vec<(&str, [f64; 3])> =
        methods.iter().flat_map(|m| gantry_corners().into_iter().map(move |c| (*m, c))).collect();
    let found = on_two_workers(&jobs, gantry_failure);
    assert!(found.is_empty(), "faults on the gantry's spread:\n{}", found.join("\n"));
}

/// What the load cell does, and that the test above can fail: without it, a quarter of the
/// believed load is yanked up by the first samples' feedforward for 5 t (a true overspeed), and a
/// load half again as heavy sinks off its reference; weighed, both complete.
#[test]
fn the_gantry_needs_its_load_cell_for_a_load_other_than_believed() {
    for load in [0.25, 1.5] {
        let weighed = gantry_corner_text([1.0, 1.0, load]);
        let unweighed = weighed.replace("load_cell = 10.0", "");
        assert_ne!(weighed, unweighed);
        let r = run(&parse(&unweighed, "gantry.toml", "gantry").unwrap().with_method("zvd-damped").unwrap())
            .unwrap();
        assert!(r.fault.is_some(), "load x{load} without the load cell: no fault");
        assert_eq!(gantry_failure("zvd-damped", [1.0, 1.0, load]), None);
    }
}

/// Scenario I holds the load by the hoist's feedback alone: on the gantry that leaves 5 t 0.18 m
/// below its reference, beyond the 0.13 m follow bound, so it is refused with the reason before
/// it runs; on the lab rig it runs.
#[test]
fn scenario_i_is_refused_on_the_gantry_with_its_reason() {
    let e = parse(&gantry_corner_text([1.0, 1.0, 1.0]), "gantry.toml", "gantry").unwrap();
    let err = e.with_method("I").unwrap_err();
    // The file's hoist gain k1 against the weight 5 t·g (a force drive: 1 N per unit).
    let deflection = 5000.0 * 9.81 / 2.6782790417852823e5;
    assert!(err.contains("without the feedforward") && err.contains(&format!("{deflection:.3} m")), "{err}");
    assert!(e.with_method("II").is_ok());
    let lab = parse(&corner_text([1.0, 1.0, 1.0]), "lab.toml", "lab").unwrap();
    assert!(lab.with_method("I").is_ok());
}
