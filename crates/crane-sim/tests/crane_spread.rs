//! The supervisor on cranes other than believed (issue 22's done-when): on the lab rig, every
//! compared method runs the fast experiment's round trip without a fault on every corner of the
//! crane spread the frozen check takes for healthy (`crane_control::supervisor::CraneSpread`):
//! Coulomb friction ×0.5 and ×2.5 on every axis at once, viscous damping ×0.7 and ×1.5, the load
//! ×0.25 and ×2.5 of the believed 0.8 kg, with the rig's encoders. The detection of injected
//! faults on the same runs is `tools/detection_times.py`'s, and the reliability properties'.

use crane_model::CraneParams;
use crane_sim::{parse, run};

/// The fast round trip on the plant `[friction, damping, load]` times Table 1's.
fn corner_text([f, d, m]: [f64; 3]) -> String {
    let p = CraneParams::default();
    let mut s = String::from(
        "[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n[sensors]\nideal = false\n[plant]\n",
    );
    s += &format!("load_mass = {}\n", p.load_mass * m);
    for (name, a) in [("x", p.x), ("y", p.y), ("l", p.l)] {
        s += &format!(
            "[plant.{name}]\ndamping = {}\ncoulomb_pos = {}\ncoulomb_neg = {}\n",
            a.damping * d,
            a.coulomb_pos * f,
            a.coulomb_neg * f
        );
    }
    s
}

/// The nominal crane and the eight corners.
fn corners() -> Vec<[f64; 3]> {
    let mut c = vec![[1.0, 1.0, 1.0]];
    for f in [0.5, 2.5] {
        for d in [0.7, 1.5] {
            for m in [0.25, 2.5] {
                c.push([f, d, m]);
            }
        }
    }
    c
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
    // Two workers on one queue: the MPCs solve programs every sample.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let work = || {
        let mut found = Vec::new();
        loop {
            let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(&(m, c)) = jobs.get(k) else { return found };
            found.extend(failure(m, c));
        }
    };
    let found: Vec<String> = std::thread::scope(|s| {
        let h = s.spawn(work);
        let mut v = work();
        v.extend(h.join().unwrap());
        v
    });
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
