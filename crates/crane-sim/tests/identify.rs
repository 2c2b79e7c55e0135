//! `identify` on logs of the simulated crane: cranes it was not told, run with the shipped
//! excitation `experiments/identify.toml` as `crane run` runs it, their `log.csv` read back as a
//! user's file would be.

use crane_identify::{identify, parse_log, Identification, Options, Prior};
use crane_model::{Axis, CraneParams, Plant, PlantConfig, SensorConfig, Sensors, State};
use crane_runtime::output::{LogCsv as Csv, LogFormat};
use crane_sim::experiment::Drive;
use crane_sim::Experiment;

const EXCITATION: &str = include_str!("../../../experiments/identify.toml");
/// What makes a `[crane]` fragment a whole experiment file (no plan to check against the crane).
const OPEN_LOOP: &str = "\n[open_loop]\nschedule = [[0.0, 0.0, 0.0, 0.0]]\n";

/// A uniform number in `[0, 1)` from `(seed, k)`.
fn u01(seed: u64, k: u64) -> f64 {
    let x = crane_model::rng::splitmix64(
        seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ crane_model::rng::splitmix64(k),
    );
    (x >> 11) as f64 / (1u64 << 53) as f64
}

/// The excitation with `extra` TOML appended (its `[plant]`, `[sensors]`, `[workspace]`).
fn experiment(extra: &str) -> Experiment {
    crane_sim::parse(&format!("{EXCITATION}\n{extra}\n"), "identify.toml", "identify").unwrap()
}

/// `[plant]` and `[sensors]` sections for a crane `p` with encoder noise.
fn plant_toml(p: &CraneParams, position_noise: f64, angle_noise: f64, seed: u64) -> String {
    let mut s = format!("[plant]\nload_mass = {:e}\n", p.load_mass);
    for a in Axis::ALL {
        let x = p.axis(a);
        s += &format!(
            "[plant.{}]\ninertia = {:e}\ndamping = {:e}\ncoulomb_pos = {:e}\ncoulomb_neg = {:e}\n",
            a.name(),
            x.inertia,
            x.damping,
            x.coulomb_pos,
            x.coulomb_neg
        );
    }
    s + &format!(
        "[sensors]\nposition_noise = {position_noise:e}\nangle_noise = {angle_noise:e}\nseed = {seed}\n"
    )
}

/// The log of a run, as `crane run` writes `log.csv`.
fn log_csv(exp: &Experiment) -> Vec<u8> {
    Csv.render(&crane_sim::run(exp).unwrap().log).unwrap()
}

/// A crane drawn from `seed`: each `J_e`, `B_e` within ±40 %, the Coulomb friction of each axis
/// ×0.5–2 (and each direction another ±5 %), the load 0.6–1.0 kg.
fn perturbed(seed: u64) -> CraneParams {
    let mut p = CraneParams::default();
    let mut k = 0;
    let mut r = |lo: f64, hi: f64| {
        k += 1;
        lo + (hi - lo) * u01(seed, k)
    };
    p.load_mass = r(0.6, 1.0);
    for a in Axis::ALL {
        let x = p.axis_mut(a);
        x.inertia *= r(0.6, 1.4);
        x.damping *= r(0.6, 1.4);
        let f = r(0.5, 2.0);
        x.coulomb_pos *= f * r(0.95, 1.05);
        x.coulomb_neg *= f * r(0.95, 1.05);
    }
    p
}

/// Relative errors `[J_e, B_e, α1, α2]` of every axis and of `m`; panics on a failed axis.
fn errors(id: &Identification, truth: &CraneParams) -> ([[f64; 4]; 3], f64) {
    let mut e = [[0.0; 4]; 3];
    for (i, (o, a)) in id.axes.iter().zip(Axis::ALL).enumerate() {
        let f = o.fit.as_ref().unwrap_or_else(|| panic!("axis {}: {:?}", o.axis, o.error));
        let t = truth.axis(a);
        e[i] = [
            f.inertia.value / t.inertia - 1.0,
            f.damping.value / t.damping - 1.0,
            f.coulomb_pos.value / t.coulomb_pos - 1.0,
            f.coulomb_neg.value / t.coulomb_neg - 1.0,
        ];
    }
    (e, id.load_mass.value / truth.load_mass - 1.0)
}

/// Every number the report and the fragment hold is finite, and the fragment is what the
/// experiment parser reads back as the identified crane.
fn check_outputs(id: &Identification) {
    let json = serde_json::to_string(id).unwrap();
    assert!(!json.contains("null") && !json.contains("NaN"), "{json}");
    let fragment = id.toml(false).expect("a complete fit writes its fragment");
    let exp = crane_sim::parse(&format!("{fragment}{OPEN_LOOP}"), "crane.toml", "c").unwrap();
    let back = exp.description.crane;
    for a in Axis::ALL {
        let (x, y) = (back.axis(a), id.params.axis(a));
        for (u, v) in [
            (x.inertia, y.inertia),
            (x.damping, y.damping),
            (x.coulomb_pos, y.coulomb_pos),
            (x.coulomb_neg, y.coulomb_neg),
            (x.gear_ratio, y.gear_ratio),
            (x.pulley_radius, y.pulley_radius),
            (x.voltage_gain, y.voltage_gain),
        ] {
            assert!((u / v - 1.0).abs() < 1e-5, "{u} read back for {v}");
        }
    }
    assert!((back.load_mass / id.params.load_mass - 1.0).abs() < 1e-5);
}

#[test]
fn perturbed_cranes_are_identified_within_3_percent_and_friction_within_10() {
    let mut worst = [[0.0f64; 4]; 3];
    let mut worst_m = 0.0f64;
    let mut seconds = 0.0f64;
    for seed in 0..6u64 {
        let truth = perturbed(seed);
        let noise = (5e-5 * u01(seed, 100), 1e-3 * u01(seed, 101));
        let exp = experiment(&plant_toml(&truth, noise.0, noise.1, seed));
        let data = parse_log(&log_csv(&exp), "log.csv").unwrap();
        let started = std::time::Instant::now();
        let id = identify(&data, &Prior::table1(), &Options::default());
        seconds = seconds.max(started.elapsed().as_secs_f64());
        assert!(id.ok(), "seed {seed}: {:?}", id.failures());
        assert!(id.load_mass.identified && id.coupling);
        let (e, em) = errors(&id, &truth);
        println!(
            "seed {seed}: m {:+.2} % | {}",
            100.0 * em,
            e.iter()
                .zip(["x", "y", "l"])
                .map(|(e, a)| format!(
                    "{a} J {:+.2} B {:+.2} α1 {:+.2} α2 {:+.2} %",
                    100.0 * e[0],
                    100.0 * e[1],
                    100.0 * e[2],
                    100.0 * e[3]
                ))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        for i in 0..3 {
            for j in 0..4 {
                worst[i][j] = worst[i][j].max(e[i][j].abs());
            }
            let a = id.axes[i].fit.as_ref().unwrap();
            assert!(a.r2 > 0.99, "seed {seed} axis {i}: R² {}", a.r2);
        }
        worst_m = worst_m.max(em.abs());
        check_outputs(&id);
    }
    println!(
        "worst |error| % (J, B, α1, α2) x {:.2?} y {:.2?} l {:.2?}; m {:.2} %; slowest fit {seconds:.3} s",
        worst[0].map(|x| 100.0 * x),
        worst[1].map(|x| 100.0 * x),
        worst[2].map(|x| 100.0 * x),
        100.0 * worst_m
    );
    for w in worst {
        assert!(w[0] < 0.03 && w[1] < 0.03, "J_e, B_e: {w:?}");
        assert!(w[2] < 0.10 && w[3] < 0.10, "α1, α2: {w:?}");
    }
    assert!(worst_m < 0.03, "m: {worst_m}");
}

/// The corners of the cranes the excitation is meant for.
fn corners() -> Vec<(String, CraneParams)> {
    let mut out = Vec::new();
    for j in [0.6, 1.4] {
        for b in [0.6, 1.4] {
            for f in [0.5, 2.0] {
                for m in [0.6, 1.0] {
                    let mut p = CraneParams { load_mass: m, ..CraneParams::default() };
                    for a in Axis::ALL {
                        let x = p.axis_mut(a);
                        x.inertia *= j;
                        x.damping *= b;
                        x.coulomb_pos *= f;
                        x.coulomb_neg *= f;
                    }
                    out.push((format!("J×{j} B×{b} friction×{f} m {m} kg"), p));
                }
            }
        }
    }
    out
}

#[test]
fn the_excitation_stays_inside_the_workspace_and_swings_the_load_on_every_corner_crane() {
    let mut least_swing = f64::INFINITY;
    let mut most_swing = 0.0f64;
    let mut least_margin = f64::INFINITY;
    for (name, p) in corners() {
        let exp = experiment(&plant_toml(&p, 0.0, 0.0, 0));
        let Drive::OpenLoop(rows) = &exp.drive else { panic!("open loop") };
        for r in rows {
            for (v, lim) in r[1..].iter().zip(exp.description.command_limit) {
                assert!(v.abs() <= lim);
            }
        }
        let r = crane_sim::run(&exp).unwrap();
        assert_eq!(r.metrics.end_stops, 0, "{name}: an end stop");
        let ws = exp.plant.workspace;
        for (col, range) in [("x", ws.x), ("y", ws.y), ("l", ws.l)] {
            let v = r.log.real(col).unwrap();
            let (lo, hi) =
                v.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
            least_margin = least_margin.min(lo - range.min).min(range.max - hi);
            assert!(lo > range.min + 0.05 && hi < range.max - 0.05, "{name}: {col} in [{lo}, {hi}]");
        }
        let swing = ["theta_x", "theta_y"]
            .iter()
            .map(|c| r.log.real(c).unwrap().iter().fold(0.0f64, |a, b| a.max(b.abs())).to_degrees())
            .fold(0.0f64, f64::max);
        least_swing = least_swing.min(swing);
        most_swing = most_swing.max(swing);
    }
    println!(
        "margin to the end stops ≥ {least_margin:.3} m; largest swing {least_swing:.1}° to {most_swing:.1}°"
    );
    // The swing is excited on every crane (the coupling is in the data), and bounded.
    assert!(least_swing > 3.0 && most_swing < 30.0, "{least_swing} {most_swing}");
}

#[test]
fn the_corner_cranes_are_identified_within_the_targets() {
    let mut worst = [0.0f64; 5];
    for (k, (name, truth)) in corners().into_iter().enumerate() {
        let exp = experiment(&plant_toml(&truth, 5e-5, 1e-3, 50 + k as u64));
        let data = parse_log(&log_csv(&exp), "log.csv").unwrap();
        let id = identify(&data, &Prior::table1(), &Options::default());
        assert!(id.ok(), "{name}: {:?}", id.failures());
        let (e, em) = errors(&id, &truth);
        for r in e {
            for j in 0..4 {
                worst[j] = worst[j].max(r[j].abs());
            }
        }
        worst[4] = worst[4].max(em.abs());
        assert!(e.iter().all(|r| r[0].abs() < 0.03 && r[1].abs() < 0.03), "{name}: {e:?}");
        assert!(e.iter().all(|r| r[2].abs() < 0.10 && r[3].abs() < 0.10), "{name}: {e:?}");
        assert!(em.abs() < 0.03, "{name}: m {em}");
    }
    println!(
        "corner cranes, worst |error| %: J {:.2} B {:.2} α1 {:.2} α2 {:.2} m {:.2}",
        100.0 * worst[0],
        100.0 * worst[1],
        100.0 * worst[2],
        100.0 * worst[3],
        100.0 * worst[4]
    );
}

fn modified(f: impl Fn(&mut [f64; 4]), extra: &str) -> Identification {
    let mut exp = experiment(extra);
    if let Drive::OpenLoop(rows) = &mut exp.drive {
        rows.iter_mut().for_each(f);
    }
    let data = parse_log(&log_csv(&exp), "log.csv").unwrap();
    identify(&data, &Prior::table1(), &Options::default())
}

#[test]
fn an_axis_without_voltage_fails_by_name_and_the_others_are_still_identified() {
    let id = modified(|r| r[2] = 0.0, "");
    assert!(!id.ok());
    let y = &id.axes[1];
    assert!(y.fit.is_none());
    let e = y.error.as_deref().unwrap();
    assert!(e.contains("no excitation") && e.contains("constant at 0 V"), "{e}");
    assert!(id.failures()[0].starts_with("axis y:"), "{:?}", id.failures());
    assert!(id.axes[0].fit.is_some() && id.axes[2].fit.is_some(), "{:?}", id.failures());
    // No fragment for a partial fit, unless asked; then y keeps the given values.
    assert!(id.toml(false).is_none());
    let partial = id.toml(true).unwrap();
    assert!(partial.contains("NOT IDENTIFIED"), "{partial}");
    let exp = crane_sim::parse(&format!("{partial}{OPEN_LOOP}"), "p.toml", "p").unwrap();
    assert_eq!(exp.description.crane.y, CraneParams::default().y);
}

#[test]
fn motion_in_one_direction_only_names_coulomb_neg() {
    // x driven one way only, on rails long enough not to stop it.
    let id = modified(|r| r[1] = r[1].abs(), "[workspace]\nx = { min = -20.0, max = 20.0 }\n");
    let e = id.axes[0].error.as_deref().unwrap_or_else(|| panic!("x identified: {:?}", id.axes[0].fit));
    assert!(e.contains("coulomb_neg") && e.contains("negative direction"), "{e}");
    assert!(id.axes[2].fit.is_some(), "{:?}", id.failures());
    // And the other way round.
    let id = modified(|r| r[1] = -r[1].abs(), "[workspace]\nx = { min = -20.0, max = 20.0 }\n");
    let e = id.axes[0].error.as_deref().unwrap();
    assert!(e.contains("coulomb_pos") && e.contains("positive direction"), "{e}");
}

#[test]
fn a_voltage_pinned_at_its_limit_is_saturation() {
    let id = modified(
        |r| r[3] = if r[3] > 0.0 { 24.0 } else { -24.0 },
        "[workspace]\nl = { min = 0.03, max = 50.0 }\n",
    );
    let e = id.axes[2].error.as_deref().unwrap();
    assert!(e.contains("saturated"), "{e}");
}

#[test]
fn an_end_stop_most_of_the_time_is_refused() {
    // x pushed to its end and held there.
    let id = modified(|r| r[1] = r[1].abs() + 3.0, "");
    let e = id.axes[0].error.as_deref().unwrap();
    assert!(e.contains("end stop"), "{e}");
}

#[test]
fn the_coupling_matters_on_a_swinging_load() {
    // A fit that takes the load as rigid is biased by the swing: compare it with the coupled fit,
    // both told the true load mass.
    let mut coupled = 0.0f64;
    let mut rigid = 0.0f64;
    for seed in [3u64, 7] {
        let truth = perturbed(seed);
        let exp = experiment(&plant_toml(&truth, 2e-5, 5e-4, seed));
        let data = parse_log(&log_csv(&exp), "log.csv").unwrap();
        let prior = Prior {
            params: CraneParams { load_mass: truth.load_mass, ..CraneParams::default() },
            ..Prior::table1()
        };
        let with = identify(&data, &prior, &Options::default());
        let without = identify(&data, &prior, &Options { coupling: false, ..Options::default() });
        assert!(with.coupling && !without.coupling && !without.load_mass.identified);
        let (a, _) = errors(&with, &truth);
        let (b, _) = errors(&without, &truth);
        println!(
            "seed {seed}: coupled J_e errors x {:+.2} %, y {:+.2} %; rigid load {:+.2} %, {:+.2} %",
            100.0 * a[0][0],
            100.0 * a[1][0],
            100.0 * b[0][0],
            100.0 * b[1][0]
        );
        for i in 0..2 {
            coupled = coupled.max(a[i][0].abs());
            rigid = rigid.max(b[i][0].abs());
        }
    }
    assert!(rigid > 3.0 * coupled && rigid > 0.01, "rigid {rigid}, coupled {coupled}");
}

/// A log written as a user's rig would: only `t, u_x, u_y, u_l, x, y, l`, uneven sampling
/// (5–15 ms), the voltages held from one sample to the next, six decimals.
fn foreign_log(truth: &CraneParams) -> String {
    let exp = experiment("");
    let Drive::OpenLoop(rows) = &exp.drive else { panic!("open loop") };
    let plant = Plant::new(PlantConfig { params: *truth, substeps: 100, ..PlantConfig::default() }).unwrap();
    let mut ps = plant.initial_state(State::at_rest(0.36, 0.44, 0.34)).unwrap();
    let mut sensors = Sensors::new(SensorConfig::default(), truth).unwrap();
    let mut text = String::from("t,u_x,u_y,u_l,x,y,l\n");
    let mut t = 0.0;
    let mut k = 0;
    while t < 44.0 {
        let row = rows.iter().rev().find(|r| r[0] <= t + 1e-9).unwrap();
        let u = [row[1], row[2], row[3]];
        let q = sensors.read(&ps.state);
        text += &format!("{t:.6},{:.4},{:.4},{:.4},{:.6},{:.6},{:.6}\n", u[0], u[1], u[2], q[0], q[1], q[2]);
        k += 1;
        let dt = 0.005 + 0.010 * u01(99, k);
        plant.step(&mut ps, u, dt);
        t += dt;
    }
    text
}

#[test]
fn a_foreign_log_with_plain_columns_and_uneven_sampling_is_identified() {
    let truth = perturbed(11);
    let text = foreign_log(&truth);
    let data = parse_log(text.as_bytes(), "rig.csv").unwrap();
    assert!(!data.has_angles());
    // Without angles the load is rigid and its mass given.
    let prior = Prior {
        params: CraneParams { load_mass: truth.load_mass, ..CraneParams::default() },
        ..Prior::table1()
    };
    let id = identify(&data, &prior, &Options::default());
    assert!(id.ok(), "{:?}", id.failures());
    assert!(!id.coupling && id.coupling_note.contains("no swing angle"));
    let (e, _) = errors(&id, &truth);
    println!("foreign log: {e:+.4?}");
    for w in e {
        // The swing the fit cannot see (no angle columns) costs accuracy: up to 5 % on J_e here.
        assert!(w[0].abs() < 0.06 && w[1].abs() < 0.03, "{w:?}");
        assert!(w[2].abs() < 0.10 && w[3].abs() < 0.10, "{w:?}");
    }
    check_outputs(&id);
}

#[test]
fn one_speed_each_way_without_transients_is_ill_conditioned() {
    // Triangle waves: the same speed each way and instant reversals, so the damping and the two
    // Coulomb terms make the same force.
    let tri = |t: f64, period: f64, amp: f64| {
        let p = (t / period).fract();
        if p < 0.5 {
            amp * (4.0 * p - 1.0)
        } else {
            amp * (3.0 - 4.0 * p)
        }
    };
    let volts = |t: f64, period: f64| if (t / period).fract() < 0.5 { 8.0 } else { -8.0 };
    let mut s = String::from("t,u_x,u_y,u_l,x,y,l\n");
    for k in 0..3000 {
        let t = k as f64 * 0.01;
        s += &format!(
            "{t},{},{},{},{},{},{}\n",
            volts(t, 1.7),
            volts(t, 1.3),
            volts(t, 0.9),
            0.36 + tri(t, 1.7, 0.05),
            0.44 + tri(t, 1.3, 0.04),
            0.3 + tri(t, 0.9, 0.02)
        );
    }
    let id = identify(&parse_log(s.as_bytes(), "tri.csv").unwrap(), &Prior::table1(), &Options::default());
    for a in &id.axes {
        let e = a.error.as_deref().unwrap_or_else(|| panic!("axis {} identified", a.axis));
        assert!(
            e.contains("ill-conditioned")
                && e.contains("damping (B_e), coulomb_pos (α1) and coulomb_neg (α2)"),
            "{e}"
        );
    }
}
