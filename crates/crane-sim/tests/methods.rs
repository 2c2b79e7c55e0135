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
    for m in ["zv", "zvd", "ei", "zvd-damped", "lqr"] {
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

/// One fast move with a start swing of 1.8° and a 0.3 N, 0.3 s gust across it at 1.5 s, well
/// before the arrival (5.9 s with the ZVD's period), then a 4 s dwell.
const DISTURBED_MOVE: &str = "[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n\
[initial]\ntheta_x = 0.025\ntheta_y = -0.02\n\
[[wind.gusts]]\nstart = 1.5\nduration = 0.3\nforce = [0.2, -0.22, 0.0]\n";

#[test]
fn zvd_damped_takes_out_a_start_swing_and_a_gust_on_the_way_and_arrives_still_on_target() {
    let go = |m: &str| {
        let exp = parse(DISTURBED_MOVE, "disturbed.toml", "disturbed").unwrap().with_method(m).unwrap();
        let r = run(&exp).unwrap();
        assert!(r.fault.is_none(), "{m}: {:?}", r.fault);
        r
    };
    let (zvd, damped) = (go("zvd"), go("zvd-damped"));
    let (a, b) = (zvd.metrics.arrival_swing_deg.unwrap(), damped.metrics.arrival_swing_deg.unwrap());
    let fe = damped.metrics.final_error_mm;
    println!("arrival swing zvd {a:.3} deg, zvd-damped {b:.3} deg; zvd-damped final error {fe:?} mm");
    // The shaper alone cannot know the disturbance: the swing it met rings on through the dwell.
    assert!(a > 1.0, "zvd: {a} deg");
    // The regulator takes it out on the way, and the reference still ends on the target.
    assert!(b < 0.3, "zvd-damped: {b} deg");
    assert!(fe.x < 0.3 && fe.y < 0.3, "zvd-damped: {fe:?} mm");
    // On the true plant: the load hangs still under the trolley at the end of the dwell.
    let log = &damped.log;
    let (tx, ty) = (log.real("theta_x").unwrap(), log.real("theta_y").unwrap());
    let n = tx.len();
    let end = (n - 50..n).map(|i| tx[i].hypot(ty[i]).to_degrees()).fold(0.0, f64::max);
    assert!(end < 0.3, "zvd-damped: {end} deg at the end of the dwell");
}

#[test]
fn zvd_damped_stays_on_the_shaped_path_when_nothing_disturbs_it() {
    let exp = parse(crane_sim::FAST_TOML, "fast.toml", "fast").unwrap().with_method("zvd-damped").unwrap();
    let r = run(&exp).unwrap();
    let m = &r.metrics;
    let off =
        ["x_offset", "y_offset"].map(|k| r.log.real(k).unwrap().iter().fold(0.0f64, |a, v| a.max(v.abs())));
    println!("zvd-damped on the fast experiment: offset from the path {off:?} m, {m:?}");
    // The nominal crane swings as the path plans: the regulator has next to nothing to do.
    assert!(off[0] < 1e-3 && off[1] < 1e-3, "{off:?} m");
    // The target for some method on the fast experiment.
    assert!(m.max_swing_deg.x <= 0.7 && m.max_swing_deg.y <= 0.7, "{:?}", m.max_swing_deg);
    assert!(m.arrival_swing_deg.unwrap() <= 0.1, "{:?}", m.arrival_swing_deg);
    assert!(m.final_error_mm.x <= 0.3 && m.final_error_mm.y <= 0.3, "{:?}", m.final_error_mm);
    assert!(m.max_command.x <= 24.0 && m.max_command.y <= 24.0);
}

#[test]
fn every_compared_method_completes_the_fast_experiment_within_the_limits() {
    for spec in crane_methods::METHODS.iter().filter(|m| m.compared) {
        let exp = parse(crane_sim::FAST_TOML, "fast.toml", "fast").unwrap().with_method(spec.name).unwrap();
        let r = run(&exp).unwrap();
        let m = &r.metrics;
        println!(
            "{}: max swing {:.2}/{:.2} deg, arrival {:?} deg, settled error {:?} mm",
            spec.name, m.max_swing_deg.x, m.max_swing_deg.y, m.arrival_swing_deg, m.settled_error_mm
        );
        assert!(r.fault.is_none() && m.end_stops == 0, "{}: {:?}", spec.name, r.fault);
        assert_eq!(m.moves_arrived, m.moves, "{}", spec.name);
        for v in [m.max_command.x, m.max_command.y, m.max_command.l] {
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

#[test]
fn the_fastest_moves_arrive_still_in_the_kinematic_minimum_plus_half_a_period() {
    let src = include_str!("../../../experiments/fastest.toml");
    let exp = parse(src, "fastest.toml", "fastest").unwrap();
    assert_eq!(exp.method.name, "zv");
    let r = run(&exp).unwrap();
    let m = &r.metrics;
    assert_eq!(m.outcome, "completed");
    // 0.45 m within v_max = 0.3 m/s, a_max = 0.2 m/s²: 3.0 s at least; ZV adds half a period at
    // the 0.2 m rope (reading notes §7).
    let half_period = std::f64::consts::PI * (0.2f64 / 9.81).sqrt();
    for t in &m.move_time_s {
        let actual = t.actual.unwrap();
        assert!((t.planned - 3.0).abs() < 1e-9, "{t:?}");
        assert!(actual <= 3.5 && actual >= 3.0 + half_period - 0.011, "{actual} s");
    }
    println!("fastest: arrival swing {:?} deg, final error {:?} mm", m.arrival_swing_deg, m.final_error_mm);
    assert!(m.arrival_swing_deg.unwrap() <= 0.2, "{:?}", m.arrival_swing_deg);
    assert!(m.final_error_mm.x <= 0.3 && m.final_error_mm.y <= 0.3, "{:?}", m.final_error_mm);
    assert!(m.max_command.x <= 24.0 && m.max_command.y <= 24.0);
    // The same moves unshaped (the paper's III) swing and arrive swinging.
    let iii = run(&exp.with_method("III").unwrap()).unwrap().metrics;
    assert!(
        iii.arrival_swing_deg.unwrap() > 5.0 * m.arrival_swing_deg.unwrap(),
        "{:?}",
        iii.arrival_swing_deg
    );
}

/// The fast experiment's first round trip with the drives limited to 13 V (the feedforward needs
/// 12.5 V at full speed, so little is left to act on the swing) and the MPC's swing bound at 0.5°.
const TIGHT: &str = "[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n\
[controller]\nmpc_swing_limit = 0.5\nvoltage_limit = [13.0, 13.0, 24.0]\n[sensors]\nideal = false\n";

#[test]
fn mpc_keeps_the_constraints_that_the_unconstrained_law_breaks() {
    let exp = parse(TIGHT, "tight.toml", "tight").unwrap();
    let column = |r: &crane_runtime::RunResult, name: &str| r.log.real(name).unwrap();
    let lqr = run(&exp.with_method("lqr").unwrap()).unwrap();
    let mpc = run(&exp.with_method("mpc").unwrap()).unwrap();
    for r in [&lqr, &mpc] {
        assert_eq!(r.metrics.outcome, "completed", "{}", r.metrics.method);
    }
    let worst = |v: &[f64]| v.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    let fallback = column(&mpc, "mpc_fallback");
    assert!(fallback.iter().all(|&n| n == 0.0), "the solver converged within its iterations every step");
    // The voltage limit is a hard constraint of the program: its first move is within it at every
    // step, before any clipping.
    for axis in ["x", "y"] {
        let u = column(&mpc, &format!("u_unsat_{axis}"));
        assert!(worst(&u) <= 13.0 + 1e-6, "mpc asked {} V of {axis}", worst(&u));
    }
    // The swing bound is soft (a slack where it cannot be met): on the true plant, with the rig's
    // 0.088° angle counts, the model's mismatch and 0.5 V of drive left, it holds to within three
    // counts, where the LQR (the same weights unconstrained) goes further past it.
    let (sm, sl) = (mpc.metrics.max_swing_deg, lqr.metrics.max_swing_deg);
    println!("max swing: mpc {sm:?}, lqr {sl:?} deg");
    assert!(sm.x <= 0.5 + 0.27 && sm.y <= 0.5 + 0.27, "{sm:?}");
    assert!(sl.x > sm.x + 0.1 && sl.y > sm.y + 0.05, "{sl:?} vs {sm:?}");
    let solve = mpc.metrics.solve_time_us.unwrap();
    assert!(solve.median > 0.0 && solve.fallback_steps == 0, "{solve:?}");
}

#[test]
fn the_mpc_program_keeps_limits_that_its_unconstrained_optimum_breaks() {
    use crane_control::lqr::{Lqr, LqrWeights};
    use crane_methods::mpc::{Mpc, MpcLimits};
    let exp = parse(crane_sim::FAST_TOML, "fast.toml", "fast").unwrap();
    let cfg = exp.controller().with_switches(true, false);
    let crane_sim::Drive::ClosedLoop(plan) = exp.drive else { panic!() };
    let w = LqrWeights::default();
    let travel = [[0.01, 0.71], [0.01, 0.87]];
    let mpc = |swing_deg: f64| {
        let lqr = Lqr::new(cfg, w, [0.04, 0.64], plan.start()).unwrap();
        Mpc::new(lqr, w, MpcLimits { swing: swing_deg.to_radians(), travel }, *plan).unwrap()
    };
    let rope = 0.2;
    let worst = |m: &Mpc| m.last_plan().iter().fold(0.0f64, |a, b| a.max(b.abs()));
    for axis in 0..2 {
        // 100 mm behind the reference: the unconstrained optimum (the LQR) asks 350 V.
        let z0 = [-0.1, 0.0, 0.0, 0.0, 0.0];
        let mut loose = mpc(30.0);
        let k = loose.lqr().gain(axis, rope);
        let unconstrained = -(0..5).map(|n| k[n] * z0[n]).sum::<f64>();
        assert!(unconstrained > 24.0, "{unconstrained}");
        // With a loose swing bound the voltage limit binds in the plan, and holds in all of it.
        let (du, _) = loose.solve_at_rest(axis, z0, 0.3, rope).unwrap();
        println!(
            "axis {axis}: unconstrained {unconstrained:.1} V; mpc {du:.2} V now, {:.2} V at most planned",
            worst(&loose)
        );
        assert!(du > 0.0 && worst(&loose) <= 24.0 + 1e-6 && worst(&loose) > 23.99, "{du} {}", worst(&loose));
        // With the 0.5° bound a 10 mm error is closed more gently than without: the swing bound
        // limits the voltage.
        let z0 = [-0.01, 0.0, 0.0, 0.0, 0.0];
        let mut tight = mpc(0.5);
        tight.solve_at_rest(axis, z0, 0.3, rope).unwrap();
        loose.solve_at_rest(axis, z0, 0.3, rope).unwrap();
        assert!(worst(&tight) < 0.8 * worst(&loose), "{} vs {}", worst(&tight), worst(&loose));
        // A swing at 0.4° growing at 0.05 rad/s would pass 0.5° within the horizon if left
        // alone; the program meets the bound without slack.
        let (_, slack) =
            tight.solve_at_rest(axis, [0.0, 0.0, 0.4f64.to_radians(), 0.05, 0.0], 0.3, rope).unwrap();
        assert!(slack < 1e-6, "axis {axis}: slack {slack}");
    }
    // 10 mm from the end of the travel, the trolley running at it at 0.1 m/s: the program brakes
    // at once and keeps it inside without slack.
    let mut m = mpc(30.0);
    let (du, slack) = m.solve_at_rest(0, [0.0, 0.1, 0.0, 0.0, 0.0], 0.70, rope).unwrap();
    assert!(du < -5.0 && slack < 1e-5, "{du} {slack}");
}

/// `zvd-mpc`'s defining property, on its own linear model (exact zero-order hold, a correction
/// held per block, re-planned every block): from a 4° swing the path did not plan, the load
/// passing under the trolley at its fastest (as a gust leaves it) 1.2 s before the arrival on a
/// 0.2 m rope, it brings the trolley within 0.3 mm and the swing within 0.3° at the
/// arrival and keeps every correction within its limit, where the regulator it stands above
/// (the same limit, its pole placement) arrives outside one of them.
#[test]
fn zvd_mpc_plans_the_correction_to_the_arrival() {
    use crane_control::controller::SwingRegulator;
    use crane_methods::zvd_mpc::{exact_zoh, plan, BLOCK};
    let (g, ts, rope, limit) = (9.81, 0.01, 0.2, 0.4);
    let dt = BLOCK as f64 * ts;
    let (a, b) = exact_zoh(rope, g, ts);
    let step = |z: [f64; 4], u: f64| -> [f64; 4] {
        std::array::from_fn(|s| (0..4).map(|t| a[s][t] * z[t]).sum::<f64>() + b[s] * u)
    };
    let w0 = (g / rope).sqrt();
    let amplitude = |z: [f64; 4]| z[2].hypot(z[3] / w0).to_degrees();
    let start = [0.0, 0.0, 0.0, 4f64.to_radians() * w0];
    let arrival = 1.2;
    let samples = (arrival / ts).round() as usize;
    // The planned correction, re-planned every block.
    let (mut z, mut worst) = (start, 0.0f64);
    let mut held = 0.0;
    for k in 0..samples {
        if k % BLOCK == 0 {
            let left = arrival - k as f64 * ts;
            held = plan(z, rope, left, limit, g, ts).expect("the planner converges")[0];
        }
        worst = worst.max(held.abs());
        z = step(z, held);
    }
    let planned = z;
    // The regulator alone.
    let k = SwingRegulator::default().gains(rope, g);
    let mut z = start;
    for _ in 0..samples {
        let u = (-(k[0] * z[0] + k[1] * z[1] + k[2] * z[2] + k[3] * z[3])).clamp(-limit, limit);
        z = step(z, u);
    }
    let regulated = z;
    println!(
        "at the arrival: planned d {:.3} mm, swing {:.3} deg; regulator d {:.3} mm, swing {:.3} deg (blocks of {dt} s)",
        planned[0] * 1e3,
        amplitude(planned),
        regulated[0] * 1e3,
        amplitude(regulated)
    );
    assert!(worst <= limit + 1e-9, "a correction of {worst} m/s^2");
    assert!(planned[0].abs() <= 3e-4 && amplitude(planned) <= 0.3, "{planned:?}");
    assert!(regulated[0].abs() > 3e-4 || amplitude(regulated) > 0.3, "{regulated:?}");
}

/// The twelve late gusts of the tests below: 0.3–0.37 N for 0.3 s ending 1.3–0.9 s before the
/// path's arrival (5.9 s), from four directions; each run's metrics under `method`, the moves
/// waiting at most `wait` seconds to arrive in position.
fn late_gusts(method: &str, wait: f64) -> Vec<crane_runtime::Metrics> {
    let mut out = Vec::new();
    for start in [4.3, 4.5, 4.7] {
        for force in [[0.3, 0.0], [0.2, 0.2], [-0.1, 0.35], [0.25, -0.15]] {
            let text = format!(
                "[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n\
                 [controller]\narrival_wait = {wait:?}\n\
                 [[wind.gusts]]\nstart = {start}\nduration = 0.3\nforce = [{}, {}, 0.0]\n",
                force[0], force[1]
            );
            let exp = parse(&text, "gust.toml", "gust").unwrap().with_method(method).unwrap();
            let r = run(&exp).unwrap();
            assert!(r.fault.is_none(), "{method}: {:?}", r.fault);
            out.push(r.metrics);
        }
    }
    out
}

/// The larger of arrival swing / 0.3° and final error / 0.3 mm: at most 1 meets both targets.
fn worst_ratio(m: &crane_runtime::Metrics) -> f64 {
    (m.arrival_swing_deg.unwrap() / 0.3).max(m.final_error_mm.x / 0.3).max(m.final_error_mm.y / 0.3)
}

/// On the simulated crane, after the twelve late gusts, with the arrival where the path ends (no
/// wait): planning the correction to the arrival meets both 0.3° and 0.3 mm in at least as many of
/// them as the regulator alone, and misses by less on average. (Before the regulator's deadband
/// acted on the excess and its friction at rest on the error, it met them in 3 against 5; now the
/// count ties and the mean miss still tells them apart.)
#[test]
fn zvd_mpc_misses_the_arrival_targets_by_less_than_zvd_damped_after_late_gusts() {
    let mut score = std::collections::BTreeMap::new();
    for method in ["zvd-damped", "zvd-mpc"] {
        let ratios: Vec<f64> = late_gusts(method, 0.0).iter().map(worst_ratio).collect();
        let met = ratios.iter().filter(|&&r| r <= 1.0).count();
        let miss = ratios.iter().sum::<f64>() / ratios.len() as f64;
        println!("{method}: both targets met after {met} of 12 gusts, mean worst ratio {miss:.2}");
        score.insert(method, (met, miss));
    }
    let (damped, mpc) = (score["zvd-damped"], score["zvd-mpc"]);
    assert!(mpc.0 >= damped.0, "met: zvd-mpc {} vs zvd-damped {}", mpc.0, damped.0);
    assert!(mpc.1 < damped.1, "mean miss: zvd-mpc {} vs zvd-damped {}", mpc.1, damped.1);
}

/// A move that waits to arrive in position: after the twelve late gusts, `zvd-damped` with its
/// default wait meets both targets in at least as many runs as without one and misses by less
/// on average, each move taking at most the path's 5.9 s plus the 2 s wait; on the calm crane
/// every move arrives when its path ends.
#[test]
fn a_move_that_waits_to_arrive_in_position_meets_the_targets_after_late_gusts() {
    let max = crane_control::shaper::InPosition::default().max;
    let mut score = Vec::new();
    for wait in [0.0, max] {
        let runs = late_gusts("zvd-damped", wait);
        let ratios: Vec<f64> = runs.iter().map(worst_ratio).collect();
        let met = ratios.iter().filter(|&&r| r <= 1.0).count();
        let miss = ratios.iter().sum::<f64>() / ratios.len() as f64;
        let longest =
            runs.iter().flat_map(|m| m.move_time_s.iter().map(|t| t.actual.unwrap())).fold(0.0f64, f64::max);
        println!("wait {wait} s: both targets met after {met} of 12 gusts, mean worst ratio {miss:.2}, longest move {longest:.2} s");
        assert!(longest <= 5.9 + wait + 1e-6, "a move of {longest} s");
        score.push((met, miss));
    }
    assert!(score[1].0 >= score[0].0 && score[1].1 < score[0].1, "{score:?}");
    assert!(score[1].0 >= 10, "{score:?}");
    let calm = parse("[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n", "calm.toml", "calm")
        .unwrap()
        .with_method("zvd-damped")
        .unwrap();
    let r = run(&calm).unwrap();
    for t in &r.metrics.move_time_s {
        assert!((t.actual.unwrap() - 5.9).abs() < 1e-6, "a calm move of {:?} s", t.actual);
    }
}

/// The fast experiment's round trip on a simulated crane whose trolleys have `friction` times
/// Table 1's Coulomb friction (x, y) and `damping` times its viscous damping, the controller
/// keeping Table 1; `extra` is appended to the file.
fn on_crane(method: &str, friction: [f64; 2], damping: f64, extra: &str) -> crane_runtime::RunResult {
    let text = format!("[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n{extra}");
    let mut exp = parse(&text, "crane.toml", "crane").unwrap().with_method(method).unwrap();
    let p = &mut exp.plant.params;
    for (a, f) in [&mut p.x, &mut p.y].into_iter().zip(friction) {
        a.coulomb_pos *= f;
        a.coulomb_neg *= f;
        a.damping *= damping;
    }
    let r = run(&exp).unwrap();
    assert!(r.fault.is_none(), "{method}: {:?}", r.fault);
    r
}

/// `zvd-damped` learns the crane's friction while the trolleys slide: at the end of the round
/// trip, the scale it uses is within 5 % of the simulated crane's, on x and y, whether the
/// crane's damping is above or below Table 1's (at 0.1 m/s it is as large as the friction and
/// must be told apart from it); with `[controller] friction_estimate = false` the log carries no
/// estimate and the controller keeps Table 1's.
#[test]
fn zvd_damped_learns_the_trolleys_friction_while_they_slide() {
    for (friction, damping) in [([1.0, 1.0], 1.0), ([1.4, 0.6], 0.85), ([0.6, 1.45], 1.15)] {
        let r = on_crane("zvd-damped", friction, damping, "");
        let learnt =
            ["friction_scale_x", "friction_scale_y"].map(|k| *r.log.real(k).unwrap().last().unwrap());
        println!("crane friction {friction:?}, damping x{damping}: learnt {learnt:?}");
        for (l, f) in learnt.into_iter().zip(friction) {
            assert!((l - f).abs() < 0.05 * f, "learnt {l} for {f} (damping x{damping})");
        }
    }
    let r = on_crane("zvd-damped", [1.4, 1.4], 1.0, "[controller]\nfriction_estimate = false\n");
    assert!(r.log.real("friction_scale_x").is_none());
}

/// What learning the friction is for: after the twelve late gusts on a crane with 1.4 times
/// Table 1's trolley friction, `zvd-damped` meets both 0.3° and 0.3 mm at the arrival in more of
/// them with the estimate than with Table 1's friction, and misses by less on average.
#[test]
fn learning_the_friction_meets_the_arrival_targets_after_late_gusts_on_a_crane_of_more_friction() {
    let mut score = Vec::new();
    for learn in [false, true] {
        let mut ratios = Vec::new();
        for start in [4.3, 4.5, 4.7] {
            for force in [[0.3, 0.0], [0.2, 0.2], [-0.1, 0.35], [0.25, -0.15]] {
                let extra = format!(
                    "[controller]\nfriction_estimate = {learn}\n\
                     [[wind.gusts]]\nstart = {start}\nduration = 0.3\nforce = [{}, {}, 0.0]\n",
                    force[0], force[1]
                );
                ratios.push(worst_ratio(&on_crane("zvd-damped", [1.4, 1.4], 1.0, &extra).metrics));
            }
        }
        let met = ratios.iter().filter(|&&r| r <= 1.0).count();
        let miss = ratios.iter().sum::<f64>() / ratios.len() as f64;
        println!(
            "friction learnt {learn}: both targets met after {met} of 12 gusts, mean worst ratio {miss:.2}"
        );
        score.push((met, miss));
    }
    assert!(score[1].0 > score[0].0 && score[1].1 < score[0].1, "{score:?}");
}
