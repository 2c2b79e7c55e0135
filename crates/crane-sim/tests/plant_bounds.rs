//! Every value of `[crane]` and `[plant]` has a physical range (issue 22 item 6): the shipped
//! files, the lab rig, a 10 t gantry and the `[sweep]` spans are inside it, and a value far
//! outside makes `crane run` refuse the file (exit 2) with the key, the value and the range,
//! rather than start a run that diverges (exit 1).

use std::path::{Path, PathBuf};
use std::process::Command;

use crane_model::params::Num;
use crane_model::CraneParams;
use crane_sim::experiment::{self, Purpose};
use crane_sim::sweep::Draw;

fn experiments_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments")
}

fn gantry_toml() -> String {
    std::fs::read_to_string(experiments_dir().join("gantry.toml")).unwrap()
}

#[test]
fn every_shipped_experiment_file_validates() {
    let mut n = 0;
    for entry in std::fs::read_dir(experiments_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let loaded = experiment::load(&path, Purpose::Run).unwrap_or_else(|e| panic!("{e}"));
            loaded.experiment.plant.params.validate().unwrap();
            n += 1;
        }
    }
    // fast, fastest, gantry, identify, robust, slow, sweep at least.
    assert!(n >= 7, "only {n} experiment files found");
}

#[test]
fn the_lab_rig_and_a_10_t_gantry_are_in_range() {
    CraneParams::default().validate().unwrap();
    // gantry.toml with twice its load and masses, as the crane and as a mismatched plant.
    let heavy = gantry_toml()
        .replace("load_mass = 5000.0", "load_mass = 10000.0")
        .replace("mass = 12000.0", "mass = 24000.0")
        .replace("mass = 3000.0", "mass = 6000.0")
        // The hoist must lift 98 kN.
        .replace(
            "command_limit = [20000.0, 10000.0, 80000.0]",
            "command_limit = [40000.0, 20000.0, 160000.0]",
        );
    assert_ne!(heavy, gantry_toml(), "the variant changed nothing");
    let e =
        experiment::parse(&heavy, "heavy.toml", "heavy", Purpose::Design).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(e.experiment.plant.params.load_mass, 10_000.0);
    assert_eq!(e.experiment.plant.params.x.inertia, 24_000.0);
    let plant = format!(
        "{}\n[plant]\nload_mass = 10000.0\n[plant.x]\nmass = 24000.0\ndamping = 4000.0\ncoulomb_pos = 2400.0\n",
        gantry_toml()
    );
    let e = crane_sim::parse(&plant, "plant.toml", "plant").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(e.plant.params.x.inertia, 24_000.0);
}

#[test]
fn every_corner_of_the_shipped_sweeps_is_in_range() {
    for file in ["robust.toml", "sweep.toml", "fast.toml"] {
        let loaded = experiment::load(&experiments_dir().join(file), Purpose::Run).unwrap();
        // A file without [sweep] is swept over the defaults.
        let cfg = loaded.sweep.unwrap_or_default();
        let (m, f, d) = (cfg.load_mass.unwrap(), cfg.friction_scale.unwrap(), cfg.damping_scale.unwrap());
        for corner in 0..32u32 {
            let pick = |bit: u32, s: [f64; 2]| s[((corner >> bit) & 1) as usize];
            let draw = Draw {
                load_mass: pick(0, m),
                friction_scale: [pick(1, f[0]), pick(2, f[1]), pick(3, f[2])],
                damping_scale: pick(4, d),
                ..Default::default()
            };
            let e = cfg.apply(&loaded.experiment, &draw, 1).unwrap();
            assert_eq!(e.plant.params.load_mass, draw.load_mass);
            e.plant.params.validate().unwrap_or_else(|err| panic!("{file}, {draw:?}: {err}"));
        }
    }
}

/// The `crane` binary of this build, (re)built first so that it runs this code.
fn crane() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let profile_dir = exe.parent().and_then(Path::parent).unwrap();
    let mut build = Command::new(env!("CARGO"));
    build.args(["build", "--quiet", "-p", "crane-cli", "--bin", "crane"]);
    if profile_dir.ends_with("release") {
        build.arg("--release");
    }
    let status = build.env("CARGO_TARGET_DIR", profile_dir.parent().unwrap()).status().unwrap();
    assert!(status.success(), "building crane failed");
    profile_dir.join(format!("crane{}", std::env::consts::EXE_SUFFIX))
}

/// `crane run` of the fast experiment with `extra` appended: its exit code and standard error.
fn run(crane: &Path, dir: &Path, name: &str, extra: &str) -> (Option<i32>, String) {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, format!("[trajectory]\npreset = \"fast\"\n{extra}")).unwrap();
    let out = Command::new(crane).arg("run").arg(&file).arg("--out").arg(dir.join(name)).output().unwrap();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// The believed crane's axis tables for `drive` (none: Table 1), with `set` = (axis, key, value)
/// written into the one of `axis`, as TOML.
fn crane_tables(drive: Option<&str>, set: Option<(&str, &str, &str)>) -> String {
    // Of the order of the lab rig: mass [kg], then damping [N·s/m] or time constant [s].
    let axes = [("x", 15.0, 190.0), ("y", 8.0, 190.0), ("l", 38.0, 1400.0)];
    let mut out = String::new();
    for (axis, mass, damping) in axes {
        let mut keys: Vec<(String, String)> = match drive {
            None => vec![],
            Some("speed") => {
                vec![("mass".into(), format!("{mass:.1}")), ("time_constant".into(), "0.1".into())]
            }
            Some(_) => {
                vec![("mass".into(), format!("{mass:.1}")), ("damping".into(), format!("{damping:.1}"))]
            }
        };
        if let Some(d) = drive {
            keys.insert(0, ("drive".into(), format!("\"{d}\"")));
        }
        if let Some((_, k, v)) = set.filter(|(a, _, _)| *a == axis) {
            match keys.iter_mut().find(|(key, _)| key == k) {
                Some(slot) => slot.1 = v.to_string(),
                None => keys.push((k.to_string(), v.to_string())),
            }
        }
        if !keys.is_empty() {
            out += &format!("[crane.{axis}]\n");
            for (k, v) in keys {
                out += &format!("{k} = {v}\n");
            }
        }
    }
    out
}

#[test]
fn a_value_far_out_of_range_is_refused_with_exit_2_naming_the_key() {
    // (drive of every axis, axis or "" for the crane's own keys, key, value, words of the range)
    let mut cases: Vec<(Option<&str>, &str, &str, f64, &str)> = vec![
        (None, "", "load_mass", 1e-9, "[0.001, 100000] kg"),
        (None, "", "load_mass", 1e9, "[0.001, 100000] kg"),
        (None, "", "gravity", 0.0, "[0.1, 100] m/s^2"),
        (None, "", "gravity", -9.81, "[0.1, 100] m/s^2"),
    ];
    const TIME: &str = "time constant J_e/B_e (mass/damping) is in [0.001, 1e6] s";
    const WEIGHT: &str = "at most the weight of the axis and the load";
    for axis in ["x", "y", "l"] {
        cases.extend([
            (None, axis, "inertia", 1e-9, "moving mass, is in [0.1, 1e6] kg"),
            (None, axis, "inertia", 1e9, "moving mass, is in [0.1, 1e6] kg"),
            (None, axis, "damping", 1e12, TIME),
            (None, axis, "damping", -1.0, TIME),
            // Accepted before the ranges were physical: a time constant of microseconds.
            (None, axis, "damping", 1e3, TIME),
            (None, axis, "gear_ratio", 1e6, "[0.0001, 10]"),
            (None, axis, "gear_ratio", 0.0, "[0.0001, 10]"),
            (None, axis, "pulley_radius", 1e-9, "[0.001, 10] m"),
            (None, axis, "voltage_gain", 1e9, "[1e-6, 1000] m/s^2"),
            (None, axis, "voltage_gain", -1.0, "[1e-6, 1000] m/s^2"),
            (None, axis, "coulomb_pos", -1.0, WEIGHT),
            (None, axis, "coulomb_neg", 1e6, WEIGHT),
            (Some("force"), axis, "mass", 1e-9, "[0.1, 1e6] kg"),
            (Some("force"), axis, "mass", 1e12, "[0.1, 1e6] kg"),
            (Some("force"), axis, "damping", 1e12, TIME),
            (Some("force"), axis, "coulomb_pos", -1.0, "(mass + load_mass)·gravity] N"),
            (Some("force"), axis, "coulomb_neg", 1e9, "(mass + load_mass)·gravity] N"),
            (Some("speed"), axis, "mass", 1e-9, "[0.1, 1e6] kg"),
            (Some("speed"), axis, "time_constant", 1e6, "[0.001, 100] s"),
            (Some("speed"), axis, "time_constant", 1e-9, "[0.001, 100] s"),
            (Some("speed"), axis, "damping", 1e12, "at least 0.001 s"),
            (Some("speed"), axis, "damping", -1.0, ">= 0 N·s/m"),
        ]);
    }
    let crane = crane();
    let dir = std::env::temp_dir().join(format!("plant_bounds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut failures = Vec::new();
    for (i, (drive, axis, key, value, range)) in cases.into_iter().enumerate() {
        let text = if value.fract() == 0.0 && value.abs() < 1e15 {
            format!("{value:.1}")
        } else {
            format!("{value:e}")
        };
        // The same value in [plant] and in [crane]: each is named by its own section.
        for section in ["plant", "crane"] {
            let dotted =
                if axis.is_empty() { format!("{section}.{key}") } else { format!("{section}.{axis}.{key}") };
            let extra = match (section, axis) {
                (_, "") => format!("[{section}]\n{key} = {text}\n{}", crane_tables(drive, None)),
                ("crane", _) => crane_tables(drive, Some((axis, key, &text))),
                _ => format!("{}[plant.{axis}]\n{key} = {text}\n", crane_tables(drive, None)),
            };
            let (code, stderr) = run(&crane, &dir, &format!("case{i}-{section}"), &extra);
            let ok = code == Some(2)
                && stderr.contains(&format!("`{dotted}`"))
                && stderr.contains(&Num(value).to_string())
                && stderr.contains(range)
                && !stderr.contains("diverged");
            if !ok {
                failures.push(format!("{dotted} = {text}: exit {code:?}, {}", stderr.trim()));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(failures.is_empty(), "{} cases:\n{}", failures.len(), failures.join("\n"));
}
