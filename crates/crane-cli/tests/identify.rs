//! `crane identify` end to end: a log from `crane run experiments/identify.toml`, the fragment it
//! writes read back by the experiment parser, and the exit codes of logs it cannot use.

mod common;

use std::path::Path;

use common::{crane, experiments, scratch};

const OPEN_LOOP: &str = "\n[open_loop]\nschedule = [[0.0, 0.0, 0.0, 0.0]]\n";

fn text(out: &std::process::Output) -> (String, String) {
    (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// `crane run` of `experiment` into `dir/run`; returns the log's path relative to `dir`.
fn run_log(dir: &Path, experiment: &Path) -> &'static str {
    let out = crane(&["run", experiment.to_str().unwrap(), "--out", "run"], dir);
    assert_eq!(out.status.code(), Some(0), "{:?}", text(&out));
    "run/log.csv"
}

#[test]
fn identify_writes_a_fragment_the_experiment_parser_reads_and_a_figure() {
    let dir = scratch("identify", "roundtrip");
    let log = run_log(&dir, &experiments().join("identify.toml"));
    let out = crane(&["identify", log, "--out", "crane.toml", "--figure", "fit.png"], &dir);
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(stdout.contains("load_mass") && stdout.contains("axis l:"), "{stdout}");
    let fragment = std::fs::read_to_string(dir.join("crane.toml")).unwrap();
    let exp = crane_sim::parse(&format!("{fragment}{OPEN_LOOP}"), "crane.toml", "crane").unwrap();
    // The simulated crane is Table 1's.
    let (got, truth) = (exp.description.crane, crane_model::CraneParams::default());
    assert!((got.load_mass / truth.load_mass - 1.0).abs() < 0.03, "{}", got.load_mass);
    for a in crane_model::Axis::ALL {
        let (g, t) = (got.axis(a), truth.axis(a));
        for (x, y) in [(g.inertia, t.inertia), (g.damping, t.damping)] {
            assert!((x / y - 1.0).abs() < 0.03, "{a:?}: {x} for {y}");
        }
        for (x, y) in [(g.coulomb_pos, t.coulomb_pos), (g.coulomb_neg, t.coulomb_neg)] {
            assert!((x / y - 1.0).abs() < 0.10, "{a:?}: {x} for {y}");
        }
        assert_eq!(
            (g.gear_ratio, g.pulley_radius, g.voltage_gain),
            (t.gear_ratio, t.pulley_radius, t.voltage_gain)
        );
    }
    let png = std::fs::read(dir.join("fit.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"), "not a PNG");

    // JSON only on stdout; the fragment as the prior of another fit.
    let out = crane(
        &["identify", log, "--crane", "crane.toml", "--json", "--out", "again.toml", "--figure", "again.png"],
        &dir,
    );
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["ok"], true);
    assert_eq!(v["given"], "crane.toml");
    assert_eq!(v["axes"].as_array().unwrap().len(), 3);
    assert!(v["axes"][0]["fit"]["inertia"]["ci95"].as_f64().unwrap() > 0.0);
    assert!(dir.join("again.toml").exists() && dir.join("again.png").exists());
}

#[test]
fn a_bad_log_exits_2_naming_the_file_line_and_column_and_writes_nothing() {
    let dir = scratch("identify", "bad");
    let mut csv = String::from("t,u_x,v_y,u_l,x,y,l\n");
    for k in 0..100 {
        csv += &format!("{},1,0,0,0.1,0.2,0.3\n", k as f64 * 0.01);
    }
    std::fs::write(dir.join("bad.csv"), &csv).unwrap();
    let out = crane(&["identify", "bad.csv", "--out", "crane.toml", "--figure", "fit.png"], &dir);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad.csv:1") && stderr.contains("`u_y`"), "{stderr}");
    std::fs::write(
        dir.join("nan.csv"),
        csv.replace("v_y", "u_y").replacen("0.05,1,0,0,0.1", "0.05,1,0,0,NaN", 1),
    )
    .unwrap();
    let out = crane(&["identify", "nan.csv", "--out", "crane.toml", "--figure", "fit.png"], &dir);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("nan.csv:7") && stderr.contains("`x`"), "{stderr}");
    let out = crane(&["identify", "missing.csv"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(!dir.join("crane.toml").exists() && !dir.join("fit.png").exists() && !dir.join("out").exists());
}

#[test]
fn an_axis_the_data_cannot_identify_exits_2_and_partial_writes_the_others() {
    let dir = scratch("identify", "partial");
    // The shipped excitation with no voltage on y.
    let src = std::fs::read_to_string(experiments().join("identify.toml")).unwrap();
    let still: String = src
        .lines()
        .map(|l| match l.trim().strip_prefix('[').and_then(|r| r.strip_suffix("],")) {
            Some(row) if row.split(',').count() == 4 => {
                let mut v: Vec<&str> = row.split(',').map(str::trim).collect();
                v[2] = "0";
                format!("  [{}],\n", v.join(", "))
            }
            _ => format!("{l}\n"),
        })
        .collect();
    std::fs::write(dir.join("still.toml"), still).unwrap();
    let log = run_log(&dir, &dir.join("still.toml"));
    let out = crane(&["identify", log, "--out", "crane.toml", "--figure", "fit.png"], &dir);
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
    assert!(stderr.contains("axis y: no excitation"), "{stderr}");
    assert!(stdout.contains("axis y: NOT IDENTIFIED"), "{stdout}");
    assert!(!dir.join("crane.toml").exists());
    let out = crane(&["identify", log, "--partial", "--out", "crane.toml", "--figure", "fit.png"], &dir);
    assert_eq!(out.status.code(), Some(3), "{:?}", text(&out));
    let fragment = std::fs::read_to_string(dir.join("crane.toml")).unwrap();
    assert!(fragment.contains("NOT IDENTIFIED"), "{fragment}");
    crane_sim::parse(&format!("{fragment}{OPEN_LOOP}"), "crane.toml", "crane").unwrap();
}
