//! Invariants over many random cases (proptest): the controller and the supervisor never panic
//! and never output a non-finite or out-of-range voltage; the planner returns a valid plan or an
//! error, and a plan designed inside the workspace is valid and respects its limits all along.

use crane_control::planner::{design_move, Limits, Move, Plan, Planner, Preset};
use crane_control::supervisor::{Supervisor, SupervisorConfig};
use crane_control::Measurement;
use crane_control::{Controller, ControllerConfig, ReferenceCommand, Zone};
use crane_model::Workspace;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// `n` cases from a fixed seed, so that a run of the tests reproduces; `PROPTEST_RNG_SEED=<u64>`
/// draws others and `PROPTEST_CASES` sets their number (`tools/soak_properties.sh`).
fn cases(n: u32) -> ProptestConfig {
    let mut c = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = n;
    }
    if c.rng_seed == RngSeed::Random {
        c.rng_seed = RngSeed::Fixed(0x6b5a_2019);
    }
    c
}

fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -1.0f64..1.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => prop::num::f64::ANY,
        1 => -1e12f64..1e12,
    ]
}

fn measurement() -> impl Strategy<Value = Measurement> {
    (any_value(), any_value(), any_value(), any_value(), any_value(), any::<u8>())
        .prop_map(|(x, y, l, a, b, s)| Measurement { x, y, l, theta_x: a, theta_y: b, stale: s & 31 })
}

proptest! {
    #![proptest_config(cases(2000))]

    #[test]
    fn controller_outputs_are_finite_and_within_limits(
        ms in prop::collection::vec(measurement(), 1..60),
        accels in prop::collection::vec((any_value(), any_value(), any_value()), 1..60),
        swing in any::<bool>(),
    ) {
        let mut c = Controller::new(ControllerConfig::default(), [0.1, 0.1, 0.2]).unwrap();
        for (k, m) in ms.iter().enumerate() {
            let a = accels[k % accels.len()];
            let cmd = ReferenceCommand { accel: [a.0, a.1, a.2], zone: Zone::Accelerating, swing_control: [swing; 2], reset: None, arrival_in: None, unsuppressed: false };
            let out = c.step(m, &cmd);
            for v in out.command {
                prop_assert!(v.is_finite() && v.abs() <= 24.0, "{v}");
            }
        }
        let s = c.state();
        prop_assert!(s.estimate.iter().chain(s.reference.state().iter()).chain(s.swing.iter()).flatten().all(|v| v.is_finite()));
    }

    #[test]
    fn supervised_steps_never_panic_and_stay_within_limits(
        ms in prop::collection::vec(measurement(), 1..200),
    ) {
        let plan = Plan::round_trip(Preset::Fast, 1, 1.0, Limits::default(), &Workspace::default(), 0.01).unwrap();
        let ctl = Controller::new(ControllerConfig::default(), plan.start()).unwrap();
        let cfg = SupervisorConfig::new(Workspace::default(), Limits::default(), [5.75e-5, 5.75e-5, 2.07e-5, 1.53e-3, 1.53e-3]);
        let mut s = Supervisor::new(cfg, 0.01, Planner::new(plan), ctl).unwrap();
        for m in &ms {
            let out = s.step(m);
            for v in out.command {
                prop_assert!(v.is_finite() && v.abs() <= 24.0);
            }
            if let Some(f) = out.fault {
                // Once latched, a fault stays until reset.
                let now = s.fault().unwrap();
                prop_assert_eq!((now.kind, now.channel, now.sample), (f.kind, f.channel, f.sample));
            }
        }
    }

    #[test]
    fn plans_from_any_values_are_valid_or_errors_and_never_panic(
        from in (any_value(), any_value()),
        to in (any_value(), any_value()),
        rope in (any_value(), any_value(), any_value()),
        t_b in any_value(),
        t_f in any_value(),
        blend in any_value(),
        dwell in any_value(),
        lim in (any_value(), any_value(), any_value(), any_value()),
    ) {
        // Almost no case lands in the workspace and the limits here: that is
        // `designed_plans_respect_their_limits_along_the_whole_plan`'s work.
        let limits = Limits { v_max: lim.0.abs(), a_max: lim.1.abs(), v_hoist_max: lim.2.abs(), a_hoist_max: lim.3.abs() };
        let ws = Workspace::default();
        let explicit = Move {
            from: [from.0, from.1],
            to: [to.0, to.1],
            rope_start: rope.0,
            rope_lift: rope.1,
            rope_end: rope.2,
            t_b: t_b.abs() * 10.0,
            t_f: t_f.abs() * 20.0,
            hoist_blend: blend.abs() * 5.0,
            dwell: dwell * 100.0,
        };
        let mut candidates = vec![explicit];
        if let Ok(m) = design_move([from.0, from.1], [to.0, to.1], [rope.0, rope.1, rope.2], &limits, 0.01, dwell.abs()) {
            candidates.push(m);
        }
        for m in candidates {
            if let Ok(plan) = Plan::new(&[m], limits, &ws, 0.01) {
                check_limits(&plan)?;
                run_planner(plan)?;
            }
        }
    }
}

/// A point inside `r`, drawn uniformly.
fn inside(r: crane_model::Range) -> impl Strategy<Value = f64> {
    r.min..=r.max
}

/// Trolley and hoist limits of the order of a crane's, from a crawl to a fast lab rig
/// [m/s, m/s², m/s, m/s²].
fn limits() -> impl Strategy<Value = Limits> {
    (0.02f64..1.0, 0.02f64..2.0, 0.01f64..0.5, 0.01f64..2.0).prop_map(
        |(v_max, a_max, v_hoist_max, a_hoist_max)| Limits { v_max, a_max, v_hoist_max, a_hoist_max },
    )
}

/// The plan's nominal path, sampled four times a sample from its start to its end: every speed
/// and acceleration within its limit and every position inside the workspace.
fn check_limits(plan: &Plan) -> Result<(), TestCaseError> {
    let (lim, ws) = (*plan.limits(), *plan.workspace());
    let tol = 1.0 + 1e-6;
    let dt = plan.ts() / 4.0;
    let n = (plan.nominal_duration() / dt).ceil() as usize;
    for k in 0..=n {
        let t = k as f64 * dt;
        let [x, y, l] = plan.nominal_at(t);
        for (axis, [p, v, a], range, v_max, a_max) in [
            ("x", x, ws.x, lim.v_max, lim.a_max),
            ("y", y, ws.y, lim.v_max, lim.a_max),
            ("l", l, ws.l, lim.v_hoist_max, lim.a_hoist_max),
        ] {
            prop_assert!(range.contains(p), "{axis} = {p} m at t = {t} s, outside {range:?}");
            prop_assert!(v.abs() <= v_max * tol, "{axis} speed {v} m/s at t = {t} s over {v_max}");
            prop_assert!(a.abs() <= a_max * tol, "{axis} acceleration {a} m/s² at t = {t} s over {a_max}");
        }
    }
    Ok(())
}

/// The plan through the planner with its own reference integrated: no panic, finite commands.
fn run_planner(plan: Plan) -> Result<(), TestCaseError> {
    let m = plan.moves()[0];
    let mut p = Planner::new(plan);
    let mut x = [[m.from[0], 0.0], [m.from[1], 0.0], [m.rope_start, 0.0]];
    let mut n = 0;
    while !p.finished() && n < 200_000 {
        let out = p.step(&x);
        if let Some(r) = out.command.reset {
            x = r;
        }
        for i in 0..3 {
            prop_assert!(out.command.accel[i].is_finite());
            x[i] = [x[i][0] + 0.01 * x[i][1], x[i][1] + 0.01 * out.command.accel[i]];
        }
        n += 1;
    }
    prop_assert!(p.finished(), "the planner did not finish in {n} samples");
    Ok(())
}

proptest! {
    #![proptest_config(cases(300))]

    #[test]
    fn designed_plans_respect_their_limits_along_the_whole_plan(
        stops in prop::collection::vec(
            (inside(Workspace::default().x), inside(Workspace::default().y), inside(Workspace::default().l), 0.0f64..5.0),
            2..6,
        ),
        lifts in prop::collection::vec(inside(Workspace::default().l), 5),
        limits in limits(),
    ) {
        // Moves through the drawn stops, each designed by design_move for the drawn limits and
        // lifted to its own rope length: every case is a valid plan whose limits are checked.
        let ws = Workspace::default();
        let mut moves = Vec::new();
        for (i, w) in stops.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let m = design_move([a.0, a.1], [b.0, b.1], [a.2, lifts[i], b.2], &limits, 0.01, b.3);
            prop_assert!(m.is_ok(), "{m:?}");
            moves.push(m.unwrap());
        }
        let plan = Plan::new(&moves, limits, &ws, 0.01);
        prop_assert!(plan.is_ok(), "a designed plan inside the workspace is refused: {plan:?}");
        let plan = plan.unwrap();
        check_limits(&plan)?;
        run_planner(plan)?;
    }
}

#[test]
fn near_the_workspace_end_the_supervisor_stops_before_the_end_stop() {
    // The plan goes to x = 0.5; the supervisor's workspace ends at 0.45.
    let plan =
        Plan::new(&[Preset::Fast.forward(1.0)], Limits::default(), &Workspace::default(), 0.01).unwrap();
    let ctl = Controller::new(ControllerConfig::default(), plan.start()).unwrap();
    let tight = Workspace { x: crane_model::Range::new(0.0, 0.45), ..Workspace::default() };
    let cfg = SupervisorConfig::new(tight, Limits::default(), [5.75e-5, 5.75e-5, 2.07e-5, 1.53e-3, 1.53e-3]);
    let mut s = Supervisor::new(cfg, 0.01, Planner::new(plan), ctl).unwrap();
    let mut max_ref: f64 = 0.0;
    for k in 0..800 {
        // The measurement follows the reference (an ideal axis) and the load swings a little.
        let r = s.method().reference();
        let a = 0.01 * (k as f64 * 0.3).sin();
        let m = Measurement { x: r[0][0], y: r[1][0], l: r[2][0], theta_x: a, theta_y: -a, stale: 0 };
        s.step(&m);
        max_ref = max_ref.max(s.method().reference()[0][0]);
    }
    let f = s.fault().expect("a workspace-limit fault");
    assert_eq!(f.kind.name(), "workspace_limit");
    assert!(max_ref < 0.45 - 0.005, "reference reached {max_ref}");
    assert_eq!(s.method().reference()[0][1], 0.0);
}
