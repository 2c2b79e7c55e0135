//! Speed of the real-time parts and of the simulator (issue 7 targets in brackets):
//! one controller step [≤ 500 ns] (the paper's, and `zvd-damped`'s), `zvd-damped`'s whole supervised
//! stack (what the firmware runs, docs/firmware.md), the worst-case re-plan [≤ 10 µs], one plant sample in the
//! default substeps with its mode changes located [≤ 1.5 µs, issue 26], one `mpc` step [within the 10 ms
//! sample], one `zvd-mpc` plan at its longest horizon (the arrival 2.5 s away: 70 blocks; two a planning
//! step) [within the 10 ms sample], a whole closed-loop run of the fast experiment [≥ 5000× real time,
//! issue 26].
//!
//! `cargo bench -p crane-sim --bench realtime`

use std::hint::black_box;

use crane_control::planner::{replan, Limits, Plan, Planner, Preset};
use crane_control::Measurement;
use crane_control::{ControlMethod, Controller, ControllerConfig, ReferenceCommand, Zone};
use crane_model::{Plant, PlantConfig, State, Workspace};
use criterion::{criterion_group, criterion_main, Criterion};

mod step_input;

/// One step of a method at rest at the fast experiment's start, as the loop runs it.
fn bench_step(c: &mut Criterion, name: &str, mut ctl: impl ControlMethod) {
    let mut k = 0u32;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let m = step_input::measurement(k);
            // As the loop runs it: the method's step, its signals kept for the log.
            black_box(ControlMethod::step(&mut ctl, black_box(&m), black_box(&step_input::COMMAND)))
        })
    });
}

/// The paper's Scenario III.
fn controller_step(c: &mut Criterion) {
    bench_step(
        c,
        "controller_step",
        Controller::new(ControllerConfig::default(), [0.05, 0.05, 0.2]).unwrap(),
    );
}

/// `zvd-damped`'s controller as the registry builds it for the fast experiment: the swing
/// regulator, integral action, the load-mass and the friction estimates (the friction's fit runs
/// whenever a sample counts).
fn zvd_damped_controller_step(c: &mut Criterion) {
    let exp = crane_sim::parse(crane_sim::FAST_TOML, "fast", "fast").unwrap();
    let crane_sim::Drive::ClosedLoop(plan) = &exp.drive else { unreachable!() };
    let method = crane_methods::find("zvd-damped").unwrap();
    bench_step(c, "zvd_damped_controller_step", (method.build)(&exp.description, plan).unwrap());
}

/// `zvd-damped`'s whole supervised stack as `crane run` builds it (source, method, supervisor):
/// one step on the measurements of the fast experiment's run under it, in order, the stack
/// rebuilt (untimed) when the run's samples are used up. What the firmware times per step under
/// QEMU (docs/firmware.md); most of it is the ZVD source's path, not the controller.
fn zvd_damped_stack_step(c: &mut Criterion) {
    let exp =
        crane_sim::parse(crane_sim::FAST_TOML, "fast", "fast").unwrap().with_method("zvd-damped").unwrap();
    let crane_sim::Drive::ClosedLoop(plan) = &exp.drive else { unreachable!() };
    let build = || crane_methods::supervised(exp.method, &exp.description, plan, exp.supervisor).unwrap();
    let log = crane_sim::run(&exp).unwrap().log;
    let y = ["x_meas", "y_meas", "l_meas", "theta_x_meas", "theta_y_meas"].map(|n| log.real(n).unwrap());
    let samples: Vec<Measurement> =
        (0..log.rows()).map(|k| Measurement::from_array([0, 1, 2, 3, 4].map(|i| y[i][k]))).collect();
    let (mut stack, mut k) = (build(), 0);
    c.bench_function("zvd_damped_stack_step", |b| {
        b.iter_custom(|iters| {
            let mut time = std::time::Duration::ZERO;
            for _ in 0..iters {
                if k == samples.len() {
                    (stack, k) = (build(), 0);
                }
                let t0 = std::time::Instant::now();
                black_box(stack.step(black_box(&samples[k])));
                time += t0.elapsed();
                k += 1;
            }
            time
        })
    });
}

fn planner_step(c: &mut Criterion) {
    let plan =
        Plan::round_trip(Preset::Fast, 3, 4.0, Limits::default(), &Workspace::default(), 0.01).unwrap();
    let mut planner = Planner::new(plan);
    let x = [[0.05, 0.0], [0.05, 0.0], [0.2, 0.0]];
    c.bench_function("planner_step", |b| {
        b.iter(|| {
            if planner.finished() {
                planner = Planner::new(plan);
            }
            black_box(planner.step(black_box(&x)))
        })
    });
}

fn replan_worst_case(c: &mut Criterion) {
    // Both extensions and the hoisting re-timing: every block of the flowchart runs.
    let lim = Limits::default();
    let r = replan([0.3, 0.35], [0.5, 0.5], 50, [0.18, 0.2], 0.25, &lim, 0.01);
    assert!(r.velocity_limited && r.accel_limited && r.cycles >= 8, "{r:?}");
    c.bench_function("replan_worst_case", |b| {
        b.iter(|| black_box(replan(black_box([0.3, 0.35]), [0.5, 0.5], 50, [0.18, 0.2], 0.25, &lim, 0.01)))
    });
}

fn plant_sample(c: &mut Criterion) {
    let plant = Plant::new(PlantConfig::default()).unwrap();
    let s0 = State { q: [0.3, 0.3, 0.3, 0.05, -0.03], v: [0.1, -0.1, 0.01, 0.2, 0.1] };
    let mut ps = plant.initial_state(s0).unwrap();
    c.bench_function("plant_sample", |b| {
        b.iter(|| {
            if ps.t > 1.0 {
                ps = plant.initial_state(s0).unwrap();
            }
            black_box(plant.step(&mut ps, black_box([3.0, -3.0, -1.0]), 0.01))
        })
    });
}

/// One `mpc` step (two quadratic programs solved by Clarabel) in the middle of a move: the
/// trolley 2 mm behind a reference accelerating at 0.075 m/s², the load swinging.
fn mpc_step(c: &mut Criterion) {
    use crane_control::lqr::{Lqr, LqrWeights};
    use crane_methods::mpc::{Mpc, MpcLimits};
    let exp = crane_sim::parse(crane_sim::FAST_TOML, "fast", "fast").unwrap();
    let cfg = exp.controller().with_switches(true, false);
    let crane_sim::Drive::ClosedLoop(plan) = exp.drive else { unreachable!() };
    let w = LqrWeights::default();
    let lqr = Lqr::new(cfg, w, [0.08, 0.22], plan.start()).unwrap();
    let limits = MpcLimits { swing: 0.6f64.to_radians(), travel: [[0.01, 0.71], [0.01, 0.87]] };
    let mut mpc = Mpc::new(lqr, w, limits, *plan).unwrap();
    let cmd =
        ReferenceCommand { accel: [0.075, 0.075, -0.1], zone: Zone::Accelerating, ..Default::default() };
    let mut k = 0u32;
    c.bench_function("mpc_step", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let t = (k % 100) as f64 * 1e-2;
            let m = Measurement {
                x: 0.048 + 1e-3 * t,
                y: 0.048,
                l: 0.2,
                theta_x: 0.008 * (7.0 * t).sin(),
                theta_y: -0.004,
                stale: 0,
            };
            if k.is_multiple_of(100) {
                mpc.reset([0.05, 0.05, 0.2]);
            }
            black_box(ControlMethod::step(&mut mpc, black_box(&m), black_box(&cmd)))
        })
    });
}

fn zvd_mpc_plan(c: &mut Criterion) {
    use crane_methods::zvd_mpc::{plan, WINDOW};
    // A 3° swing and a 5 mm offset drifting at 2 cm/s on a 0.15 m rope, the arrival as far as the
    // layer plans.
    let z = [0.005, 0.02, 3f64.to_radians(), 0.1];
    c.bench_function("zvd_mpc_plan_longest_horizon", |b| {
        b.iter(|| black_box(plan(black_box(z), 0.15, WINDOW, 0.4, 9.81, 0.01)))
    });
}

fn fast_run(c: &mut Criterion) {
    let exp = crane_sim::parse(crane_sim::FAST_TOML, "fast", "fast").unwrap();
    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(20);
    g.bench_function("fast_experiment_54s", |b| b.iter(|| black_box(crane_sim::run(&exp).unwrap())));
    g.finish();
}

criterion_group!(
    benches,
    controller_step,
    zvd_damped_controller_step,
    zvd_damped_stack_step,
    planner_step,
    replan_worst_case,
    plant_sample,
    mpc_step,
    zvd_mpc_plan,
    fast_run
);
criterion_main!(benches);
