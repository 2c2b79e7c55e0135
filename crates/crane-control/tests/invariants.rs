//! Invariants over many random cases (proptest): the controller and the supervisor never panic
//! and never output a non-finite or out-of-range voltage; the planner returns a valid plan or an
//! error, and a valid plan respects its limits.

use crane_control::planner::{design_move, Limits, Move, Plan, Planner, Preset};
use crane_control::supervisor::{Supervisor, SupervisorConfig};
use crane_control::Measurement;
use crane_control::{Controller, ControllerConfig, ReferenceCommand, Zone};
use crane_model::Workspace;
use proptest::prelude::*;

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
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn controller_outputs_are_finite_and_within_limits(
        ms in prop::collection::vec(measurement(), 1..60),
        accels in prop::collection::vec((any_value(), any_value(), any_value()), 1..60),
        swing in any::<bool>(),
    ) {
        let mut c = Controller::new(ControllerConfig::default(), [0.1, 0.1, 0.2]).unwrap();
        for (k, m) in ms.iter().enumerate() {
            let a = accels[k % accels.len()];
            let cmd = ReferenceCommand { accel: [a.0, a.1, a.2], zone: Zone::Accelerating, swing_control: [swing; 2], reset: None, arrival_in: None };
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
    fn plans_are_valid_or_errors_and_valid_plans_respect_limits(
        from in (any_value(), any_value()),
        to in (any_value(), any_value()),
        rope in (any_value(), any_value(), any_value()),
        t_b in any_value(),
        t_f in any_value(),
        blend in any_value(),
        dwell in any_value(),
        lim in (any_value(), any_value(), any_value(), any_value()),
    ) {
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
                let m = plan.moves()[0];
                for ax in 0..2 {
                    let l = m.trolley(ax);
                    prop_assert!(l.velocity_peak().abs() <= limits.v_max * (1.0 + 1e-6));
                    prop_assert!(l.accel_peak().abs() <= limits.a_max * (1.0 + 1e-6));
                }
                prop_assert!(ws.x.contains(m.to[0]) && ws.y.contains(m.to[1]));
                // Running it through the planner never panics and the commands stay finite.
                let mut p = Planner::new(plan);
                let mut x = [[m.from[0], 0.0], [m.from[1], 0.0], [m.rope_start, 0.0]];
                let mut n = 0;
                while !p.finished() && n < 200_000 {
                    let out = p.step(&x);
                    if let Some(r) = out.command.reset { x = r; }
                    for i in 0..3 {
                        prop_assert!(out.command.accel[i].is_finite());
                        x[i] = [x[i][0] + 0.01 * x[i][1], x[i][1] + 0.01 * out.command.accel[i]];
                    }
                    n += 1;
                }
            }
        }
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
