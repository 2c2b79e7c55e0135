//! Cranes that are not the paper's: designed gains, force and speed drives, a gantry, and what the
//! drives cannot do.

use crane_model::DriveKind;
use crane_sim::design::{design, Spec};
use crane_sim::experiment::Purpose;
use crane_sim::{parse, run};

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn gantry_path() -> std::path::PathBuf {
    std::path::Path::new(ROOT).join("experiments/gantry.toml")
}

/// A force-driven crane whose masses scale with the load `m` [kg]: bridge 2.4·m, trolley 0.6·m,
/// hoist drum 0.16·m, friction 0.7 % of the moving weight, limits that lift and accelerate it
/// with margin, 1 mm encoders on a 20 m × 10 m × 13 m workspace, one 15 m move. No gains.
fn scaled_gantry(m: f64, method: &str) -> String {
    let g = 9.81;
    let (mx, my, ml) = (2.4 * m, 0.6 * m, 0.16 * m);
    let fx = 0.007 * (mx + m) * g;
    let fy = 0.007 * (my + m) * g;
    format!(
        "[crane]\nload_mass = {m}\n\
         [crane.x]\ndrive = \"force\"\nmass = {mx}\ndamping = {bx}\ncoulomb_pos = {fx}\ncoulomb_neg = {fx}\n\
         [crane.y]\ndrive = \"force\"\nmass = {my}\ndamping = {by}\ncoulomb_pos = {fy}\ncoulomb_neg = {fy}\n\
         [crane.l]\ndrive = \"force\"\nmass = {ml}\ndamping = {bl}\ncoulomb_pos = {fl}\ncoulomb_neg = {fl}\n\
         [controller]\nmethod = \"{method}\"\ncommand_limit = [{ux}, {uy}, {ul}]\n\
         [workspace]\nx = {{ min = 0.0, max = 20.0 }}\ny = {{ min = 0.0, max = 10.0 }}\nl = {{ min = 1.0, max = 14.0 }}\n\
         [limits]\nv_max = 0.6\na_max = 0.3\nv_hoist_max = 0.15\na_hoist_max = 0.2\n\
         [sensors]\nposition_resolution = [1e-3, 1e-3, 1e-3]\n\
         [trajectory]\nstart = [2.0, 2.0, 10.0]\n[[trajectory.moves]]\nto = [17.0, 8.0]\nrope_lift = 9.0\n\
         rope_end = 10.0\ndwell = 15.0\n",
        bx = 0.17 * mx,
        by = 0.2 * my,
        bl = 3.75 * ml,
        fl = 0.2 * m,
        ux = 0.6 * (mx + m),
        uy = 0.6 * (my + m),
        ul = 1.6 * m * g,
    )
}

fn design_text(src: &str, name: &str) -> crane_sim::design::Design {
    let exp =
        crane_sim::experiment::parse(src, &format!("{name}.toml"), name, Purpose::Design).unwrap().experiment;
    design(&exp, &Spec::default()).unwrap()
}

/// `text` with the design's gains written into its `[controller]` section.
fn with_gains(text: &str, d: &crane_sim::design::Design) -> String {
    let c = &d.controller;
    let mut gains = format!("swing_gain = [{:e}, {:e}]\n", c.swing_gain[0], c.swing_gain[1]);
    let mut axes = String::new();
    for (i, a) in ["x", "y", "l"].iter().enumerate() {
        let g = c.gains[i];
        axes += &format!(
            "[controller.{a}]\nfeedback = [{:e}, {:e}]\nobserver = [{:e}, {:e}]\n",
            g.feedback[0], g.feedback[1], g.observer[0], g.observer[1]
        );
    }
    gains += &axes;
    text.replace("[workspace]", &format!("{gains}[workspace]"))
}

#[test]
fn designed_gains_are_stable_from_half_a_kilo_to_ten_tonnes() {
    // The lab rig with a 0.5 kg load (voltage drives, Table 1), then force-driven cranes.
    let lab = "[crane]\nload_mass = 0.5\n[trajectory]\npreset = \"fast\"\nrepetitions = 1\n";
    let mut designs = vec![("lab 0.5 kg".to_string(), design_text(lab, "lab"))];
    for m in [5.0, 50.0, 500.0, 5000.0, 10000.0] {
        designs.push((format!("{m} kg gantry"), design_text(&scaled_gantry(m, "zvd"), "g")));
    }
    for (name, d) in &designs {
        for (i, a) in d.report.axes.iter().enumerate() {
            assert!(a.worst() < 0.97, "{name}: axis {i}: spectral radius {}", a.worst());
            let [lo, hi] = d.margins[i];
            // At least 6 dB of gain margin up, and a loop that tolerates half the drive gain.
            assert!(hi >= 2.0 && lo <= 0.5, "{name}: axis {i}: gain margin [{lo}, {hi}]");
        }
        assert!(d.report.swing_observer < 1.0);
        // (43) with its margin.
        assert!(d.controller.swing_gain[0] >= 1.5 * 0.15 || name.starts_with("lab"), "{name}");
    }
    // Table 3's gains on the 10 t gantry: what the design replaces is barely stable.
    let mut table3 = designs.last().unwrap().1.controller;
    table3.gains = crane_control::ControllerConfig::default().gains;
    let r = crane_control::check(&table3).unwrap();
    assert!(r.axes[0].tracking > 0.99, "Table 3 on 10 t: {}", r.axes[0].tracking);
}

#[test]
fn a_ten_tonne_gantry_with_designed_gains_arrives_without_a_fault() {
    let text = scaled_gantry(10000.0, "zvd");
    let d = design_text(&text, "g10t");
    let exp = parse(&with_gains(&text, &d), "g10t.toml", "g10t").unwrap();
    arrives_within_a_thousandth(&exp);
}

/// Runs a gantry of 15 m and 6 m moves: no warning, no fault, every move arrived within 0.1 % of
/// its length (15 and 6 mm) and with the arrival swing (0.3°).
fn arrives_within_a_thousandth(exp: &crane_sim::Experiment) -> crane_runtime::RunResult {
    assert!(exp.warnings.is_empty(), "{:?}", exp.warnings);
    let r = run(exp).unwrap();
    let m = &r.metrics;
    assert!(r.fault.is_none(), "{:?}", r.fault);
    assert_eq!(m.outcome, "completed");
    assert!(m.final_error_mm.x <= 15.0 && m.final_error_mm.y <= 6.0, "{:?}", m.final_error_mm);
    assert!(m.arrival_swing_deg.unwrap() <= 0.3, "{:?}", m.arrival_swing_deg);
    r
}

#[test]
fn gantry_gains_are_crane_designs() {
    let exp = crane_sim::load(&gantry_path()).unwrap();
    let designed = crane_sim::experiment::load(&gantry_path(), Purpose::Design).unwrap().experiment;
    let d = design(&designed, &Spec::default()).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1.0);
    for i in 0..3 {
        let (g, want) = (exp.description.gains.axes[i], d.controller.gains[i]);
        for j in 0..2 {
            assert!(close(g.feedback[j], want.feedback[j]), "axis {i}: {:?} vs {:?}", g, want);
            assert!(close(g.observer[j], want.observer[j]), "axis {i}: {:?} vs {:?}", g, want);
        }
    }
    assert!(close(exp.description.gains.swing_gain[0], d.controller.swing_gain[0]));
    assert_eq!(exp.description.crane.command_units(), [DriveKind::Force.unit(); 3]);
}

#[test]
fn gantry_arrives_within_a_thousandth_of_its_move() {
    let r = arrives_within_a_thousandth(&crane_sim::load(&gantry_path()).unwrap());
    // The log's commands are forces, and log.json says so.
    let u = r.log.columns().iter().find(|c| c.name == "u_x").unwrap();
    assert_eq!(u.unit, "N");
    // A 5 t load needs tens of kN on the hoist: the command is a force, not a voltage.
    let ul = r.log.real("u_l").unwrap();
    let hold = ul.iter().map(|u| u.abs()).fold(0.0, f64::max);
    assert!(hold > 5000.0 * 9.81 * 0.9, "hoist force {hold} N");
}

#[test]
fn the_lab_gains_on_a_gantry_are_named_in_a_warning() {
    let exp = parse(&scaled_gantry(5000.0, "zvd"), "g.toml", "g").unwrap();
    assert!(
        exp.warnings.iter().any(|w| w.contains("Table 3") && w.contains("crane design")),
        "{:?}",
        exp.warnings
    );
}

#[test]
fn speed_drives_follow_their_reference() {
    // The trolleys on drives with their own speed loop (τ = 0.3 and 0.2 s), the hoist on force.
    let mut section = String::new();
    let text: String = scaled_gantry(5000.0, "zvd")
        .lines()
        .map(|line| {
            if line.starts_with('[') {
                section = line.to_string();
            }
            let tau = match section.as_str() {
                "[crane.x]" => "0.3",
                "[crane.y]" => "0.2",
                _ => return format!("{line}\n"),
            };
            if line.starts_with("drive") {
                "drive = \"speed\"\n".to_string()
            } else if line.starts_with("damping") {
                format!("time_constant = {tau}\n")
            } else {
                format!("{line}\n")
            }
        })
        .collect::<String>()
        .replace("command_limit = [10200, 4800,", "command_limit = [0.8, 0.8,");
    assert!(text.contains("time_constant = 0.3") && text.contains("[0.8, 0.8,"), "{text}");
    let d = design_text(&text, "speed");
    let exp = parse(&with_gains(&text, &d), "speed.toml", "speed").unwrap();
    assert_eq!(
        [exp.description.crane.x.drive, exp.description.crane.y.drive, exp.description.crane.l.drive],
        [DriveKind::Speed, DriveKind::Speed, DriveKind::Force]
    );
    // K_e = M/τ, B_e = M/τ: the drive's loop.
    assert!((exp.description.crane.x.voltage_gain - 12000.0 / 0.3).abs() < 1e-6);
    let r = run(&exp).unwrap();
    assert!(r.fault.is_none(), "{:?}", r.fault);
    let m = &r.metrics;
    assert!(m.final_error_mm.x <= 15.0 && m.final_error_mm.y <= 6.0, "{:?}", m.final_error_mm);
    // Speed references within their limit.
    assert!(m.max_command.x <= 0.8 + 1e-9);
}

fn error_of(src: &str) -> crane_runtime::FileError {
    match parse(src, "bad.toml", "bad") {
        Ok(_) => panic!("accepted:\n{src}"),
        Err(e) => e,
    }
}

#[test]
fn each_implausible_crane_names_its_key() {
    let fast = "[trajectory]\npreset = \"fast\"\nrepetitions = 1\n";
    // Grams typed as kilograms: the hoist cannot lift 2 t at 24 V.
    let e = error_of(&format!("[crane]\nload_mass = 2000\n{fast}"));
    assert_eq!(e.key.as_deref(), Some("crane.load_mass"), "{e}");
    assert!(e.to_string().contains("more than the hoist can lift"), "{e}");
    // 20 kg: more than 24 V can lift, though holding it needs only a little less.
    let e = error_of(&format!("[crane]\nload_mass = 20\n{fast}"));
    assert_eq!(e.key.as_deref(), Some("crane.load_mass"), "{e}");
    // A plan that needs more than the drive gives: 0.34 m/s on x takes 25 V against back EMF.
    let e = error_of(
        "[limits]\nv_max = 0.34\na_max = 0.2\n[trajectory]\nstart = [0.05, 0.05, 0.2]\n\
         [[trajectory.moves]]\nto = [0.65, 0.05]\n",
    );
    assert_eq!(e.key.as_deref(), Some("controller.voltage_limit"), "{e}");
    assert!(e.to_string().contains("trolley axis x"), "{e}");
    // The same, the limit written as its alias `command_limit`: named as written.
    let e = error_of(
        "[controller]
command_limit = [24.0, 24.0, 24.0]
[limits]
v_max = 0.34
a_max = 0.2
         [trajectory]
start = [0.05, 0.05, 0.2]
[[trajectory.moves]]
to = [0.65, 0.05]
",
    );
    assert_eq!(e.key.as_deref(), Some("controller.command_limit"), "{e}");
    // A simulated crane heavier than the hoist: a warning, the mismatch study still runs.
    let exp = parse(&format!("[plant]\nload_mass = 30\n{fast}"), "p.toml", "p").unwrap();
    assert!(exp.warnings.iter().any(|w| w.contains("plant.load_mass")), "{:?}", exp.warnings);
    // A move whose hoisting leaves the rope range.
    let e = error_of("[[trajectory.moves]]\nto = [0.5, 0.5]\nrope_lift = 0.01\nrope_end = 0.2\n");
    assert_eq!(e.key.as_deref(), Some("trajectory.moves[0].rope_lift"), "{e}");
}

#[test]
fn a_load_the_hoist_cannot_hold_is_reported_not_scored() {
    let exp =
        parse("[plant]\nload_mass = 30\n[trajectory]\npreset = \"fast\"\nrepetitions = 1\n", "p.toml", "p")
            .unwrap();
    let r = run(&exp).unwrap();
    let m = &r.metrics;
    assert_ne!(m.outcome, "completed", "{}", m.outcome);
    assert!(m.final_error_mm.x.is_nan() && m.final_error_mm.l.is_nan(), "{:?}", m.final_error_mm);
}

#[test]
fn a_force_axis_refuses_the_motor_keys_and_names_what_it_needs() {
    let base = "[trajectory]\npreset = \"fast\"\nrepetitions = 1\n";
    let e = error_of(&format!(
        "[crane.x]\ndrive = \"force\"\ninertia = 3.0\nmass = 10.0\ndamping = 200.0\n{base}"
    ));
    assert_eq!(e.key.as_deref(), Some("crane.x.inertia"), "{e}");
    let e = error_of(&format!("[crane.x]\ndrive = \"force\"\ndamping = 200.0\n{base}"));
    assert!(e.to_string().contains("crane.x.mass"), "{e}");
    let e = error_of(&format!("[crane.y]\ndrive = \"torque\"\n{base}"));
    assert_eq!(e.key.as_deref(), Some("crane.y.drive"), "{e}");
    let e = error_of(&format!("[plant.x]\ndrive = \"force\"\n{base}"));
    assert_eq!(e.key.as_deref(), Some("plant.x.drive"), "{e}");
    let e = error_of(&format!("[crane.x]\nmass = 10.0\n{base}"));
    assert_eq!(e.key.as_deref(), Some("crane.x.mass"), "{e}");
}

#[test]
fn the_lab_rig_keeps_its_supervisor_thresholds() {
    // Derived from the crane now; on the rig they are the values the reliability tests were
    // tuned with.
    let exp = parse("[trajectory]\npreset = \"fast\"\n", "f.toml", "f").unwrap();
    let s = exp.supervisor;
    assert_eq!(s.max_speed, [0.6, 0.6, 0.4]);
    assert_eq!(s.follow_error, [0.03; 3]);
    assert_eq!(s.frozen_time, [0.03, 1.0]);
    assert_eq!(s.frozen_distance, 0.002);
    // The gantry's follow the crane: 1 % of 20 m, 3 counts of 1 mm, a long rope's angle time.
    let g = crane_sim::load(&gantry_path()).unwrap().supervisor;
    assert!((g.follow_error[0] - 0.2).abs() < 1e-12, "{:?}", g.follow_error);
    assert!((g.frozen_distance - 0.003).abs() < 1e-12);
    assert!(g.frozen_time[0] >= 0.1 - 1e-12 && g.frozen_time[1] > 3.0, "{:?}", g.frozen_time);
}

/// The fast round trip on a simulated crane the controller was not told about.
fn mismatch(plant: &str, method: &str) -> crane_runtime::Metrics {
    let text = format!(
        "{plant}\n[controller]\nmethod = \"{method}\"\n[trajectory]\npreset = \"fast\"\nrepetitions = 1\ndwell = 4.0\n"
    );
    let r = run(&parse(&text, "m.toml", "m").unwrap()).unwrap();
    assert!(r.fault.is_none(), "{method} on {plant}: {:?}", r.fault);
    r.metrics
}

fn worst(m: &crane_runtime::Metrics) -> f64 {
    let e = m.final_error_mm;
    e.x.abs().max(e.y.abs()).max(e.l.abs())
}

#[test]
fn a_two_kilogram_load_believed_to_weigh_0_8_reaches_the_target_accuracy() {
    // The paper's loop would leave the hoist Δm·g/(k1·F_u) = 11.8 N / 30.6 kN/m = 0.38 mm short,
    // plus friction (III itself stops on a false frozen-hoist fault here: the supervisor's drive
    // model believes 0.8 kg, and III has no estimate to tell it otherwise); the online mass
    // estimate and integral action of the recommended zvd take it out.
    let zvd = mismatch("[plant]\nload_mass = 2.0", "zvd");
    assert!(worst(&zvd) <= 0.3, "zvd: {:?}", zvd.final_error_mm);
}

#[test]
fn more_friction_and_damping_than_believed_cost_no_accuracy() {
    // Coulomb friction ×1.5 on every axis and viscous damping ×1.3: the paper's loop stops where
    // friction holds it; the integral of the measured error does not. (The supervisor's frozen
    // check takes friction ×0.5–2.5 on every axis for healthy: `CraneSpread`.)
    let p = crane_model::CraneParams::default();
    let mut plant = String::from("[plant]");
    for (name, a) in [("x", p.x), ("y", p.y), ("l", p.l)] {
        plant += &format!(
            "\n[plant.{name}]\ncoulomb_pos = {}\ncoulomb_neg = {}\ndamping = {}",
            1.5 * a.coulomb_pos,
            1.5 * a.coulomb_neg,
            1.3 * a.damping
        );
    }
    let paper = mismatch(&plant, "III");
    let zvd = mismatch(&plant, "zvd");
    assert!(worst(&paper) > 0.3, "III: {:?}", paper.final_error_mm);
    assert!(worst(&zvd) <= 0.3, "zvd: {:?}", zvd.final_error_mm);
}

#[test]
fn the_hoist_weighs_a_load_it_was_not_told_of() {
    // After a lift and a lowering the estimate replaces the believed 0.8 kg; within 3 % of the
    // true mass, lighter and heavier, with the hoist's friction and damping off by 1.5 and 0.8
    // (a 2 kg load on a hoist with 1.5 times the friction raises a false frozen fault before the
    // estimate exists: the supervisor's drive model still believes 0.8 kg then).
    for (m, friction) in [(0.4, 1.5), (2.0, 1.0)] {
        let p = crane_model::CraneParams::default().l;
        let text = format!(
            "[plant]\nload_mass = {m}\n[plant.l]\ncoulomb_pos = {}\ncoulomb_neg = {}\ndamping = {}\n\
             [controller]\nmethod = \"zvd\"\n[trajectory]\npreset = \"fast\"\nrepetitions = 1\n",
            friction * p.coulomb_pos,
            friction * p.coulomb_neg,
            0.8 * p.damping
        );
        let r = run(&parse(&text, "m.toml", "m").unwrap()).unwrap();
        assert!(r.fault.is_none(), "{m} kg: {:?}", r.fault);
        let est = r.log.real("load_mass_est").unwrap();
        // Believed until the hoist has gone both ways.
        assert_eq!(est[0], 0.8);
        let last = *est.last().unwrap();
        assert!((last - m).abs() <= 0.03 * m, "{m} kg estimated {last}");
    }
}

/// Issue 22, item 3: the methods that do not shape their path run on the cranes `crane design`
/// supports: on `experiments/gantry.toml` (`damped` and `lqr` stopped there on a false frozen
/// fault at 33.5 and 32.2 s before the supervisor took a spread of cranes for healthy) and on a
/// 10 t gantry with designed gains, every move completes without a fault. (`mpc` completes on
/// both too, `crane run … --method mpc`; it solves two programs a sample, 40 s of test here.)
#[test]
fn damped_and_lqr_complete_on_the_gantry_and_on_ten_tonnes() {
    let gantry = std::fs::read_to_string(gantry_path()).unwrap();
    let ten = scaled_gantry(10000.0, "zvd");
    let ten = with_gains(&ten, &design_text(&ten, "g10t"));
    let mut cases = vec![("gantry.toml", gantry.as_str(), "damped"), ("gantry.toml", gantry.as_str(), "lqr")];
    for m in ["damped", "lqr"] {
        cases.push(("10 t", ten.as_str(), m));
    }
    for (name, text, method) in cases {
        let exp = parse(text, "g.toml", "g").unwrap().with_method(method).unwrap();
        let r = run(&exp).unwrap();
        assert!(r.fault.is_none(), "{name}, {method}: {:?}", r.fault);
        let n = match &exp.drive {
            crane_sim::Drive::ClosedLoop(p) => p.moves().len(),
            crane_sim::Drive::OpenLoop(_) => unreachable!(),
        };
        assert_eq!(r.metrics.moves_arrived, n, "{name}, {method}");
    }
}

/// The designed swing observer (`crane_sim::design::swing_observer`): Table 3's `[1, 25]` on the
/// lab rig's plans, whose shortest ropes swing faster than a seventh of its 69 rad/s; on the 10 m
/// gantry a double pole at seven times the pendulum's frequency on its shortest rope, 9 m (the
/// error dynamics' spectral radius is that pole), as `experiments/gantry.toml` carries it.
#[test]
fn the_swing_observer_is_designed_for_the_rope() {
    let lab = "[trajectory]\npreset = \"fast\"\nrepetitions = 1\n";
    assert_eq!(design_text(lab, "lab").controller.swing_observer, [1.0, 25.0]);
    let gantry = std::fs::read_to_string(gantry_path()).unwrap();
    let d = design_text(&gantry, "gantry");
    let ts = d.controller.ts;
    let z = (-7.0 * (9.81f64 / 9.0).sqrt() * ts).exp();
    let radius = crane_control::design::swing_observer_radius(ts, d.controller.swing_observer);
    assert!((radius - z).abs() < 1e-6, "radius {radius}, pole {z}");
    let file = parse(&gantry, "gantry.toml", "gantry").unwrap();
    assert_eq!(file.description.gains.swing_observer, d.controller.swing_observer);
}

/// The command's chatter in cruise: the p99 over the constant-velocity samples of the part of
/// u that changes within five samples (u less its centred five-sample mean), as a fraction of
/// the drive's limit, for x and y.
fn cruise_chatter(r: &crane_runtime::RunResult, limit: [f64; 3]) -> [f64; 2] {
    let log = &r.log;
    let cruise: Vec<bool> = (0..log.rows())
        .map(|i| matches!(log.get(i, "zone"), Some(crane_control::Value::Text("constant_velocity"))))
        .collect();
    std::array::from_fn(|i| {
        let u = log.real(["u_x", "u_y"][i]).unwrap();
        let mut hp: Vec<f64> = (2..u.len().saturating_sub(2))
            .filter(|&k| cruise[k])
            .map(|k| (u[k] - u[k - 2..=k + 2].iter().sum::<f64>() / 5.0).abs() / limit[i])
            .collect();
        assert!(hp.len() > 500, "{} cruise samples", hp.len());
        hp.sort_by(f64::total_cmp);
        hp[(0.99 * (hp.len() - 1) as f64).round() as usize]
    })
}

/// Issue 22, item 3: no command chatter above 5 % of the drive's limit in cruise on the gantry
/// (1 mm encoders, 0.088° angle encoders), for every compared method that runs in a test's time
/// (`mpc` solves two programs a sample, 25 s here: `python3 tools/chatter.py` checks it with the
/// others, in `.ci/run`). The swing observer's double pole at seven times the pendulum's
/// frequency keeps `lqr` under 4 %; at ten times it chattered at 6.1 % on y.
#[test]
fn no_method_chatters_in_cruise_on_the_gantry() {
    let gantry = std::fs::read_to_string(gantry_path()).unwrap();
    for method in ["III", "damped", "zvd", "zvd-damped", "lqr"] {
        let exp = parse(&gantry, "g.toml", "g").unwrap().with_method(method).unwrap();
        let r = run(&exp).unwrap();
        assert!(r.fault.is_none(), "{method}: {:?}", r.fault);
        let c = cruise_chatter(&r, exp.description.command_limit);
        assert!(
            c.iter().all(|v| *v <= 0.05),
            "{method}: chatter x {:.1} %, y {:.1} % of the limit",
            c[0] * 100.0,
            c[1] * 100.0
        );
    }
}
