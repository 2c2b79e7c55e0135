//! Every `log.csv` the command writes, read back as a user would: every row has as many fields as
//! the header, the header is the schema in `log.json`, and each named column holds what its name
//! says. Runs every registered method, closed and open loop, a faulted run, a comparison and a
//! run at another sampling time.

mod common;
use common::{crane, experiments};

fn scratch_(name: &str) -> std::path::PathBuf {
    common::scratch("logs", name)
}

use std::path::{Path, PathBuf};

use serde_json::Value as Json;

fn fast() -> String {
    let p = experiments().join("fast.toml");
    std::fs::read_to_string(p).unwrap().replace("repetitions = 3", "repetitions = 1")
}

fn logs_under(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            logs_under(&p, out);
        } else if p.file_name().is_some_and(|n| n == "log.csv") {
            out.push(p);
        }
    }
}

/// What a log must hold, whatever the method.
struct Expect {
    ts: f64,
    start: [f64; 3],
    voltage_limit: f64,
}

fn check_log(path: &Path, e: &Expect) {
    let what = path.display().to_string();
    let schema: Json =
        serde_json::from_str(&std::fs::read_to_string(path.with_file_name("log.json")).unwrap())
            .unwrap_or_else(|x| panic!("{what}: log.json: {x}"));
    let fields = schema["schema"]["fields"].as_array().unwrap();
    let mut rd = csv::Reader::from_path(path).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let names: Vec<&str> = fields.iter().map(|f| f["name"].as_str().unwrap()).collect();
    assert_eq!(header, names, "{what}: header and log.json disagree");
    for f in fields {
        assert!(
            f["unit"].is_string() && f["description"].as_str().is_some_and(|d| !d.is_empty()),
            "{what}: {f}"
        );
    }
    let col = |n: &str| header.iter().position(|h| h == n).unwrap_or_else(|| panic!("{what}: no column {n}"));
    let (t, x, y, l, xm, ux, zone, mv, fault) = (
        col("t"),
        col("x"),
        col("y"),
        col("l"),
        col("x_meas"),
        col("u_x"),
        col("zone"),
        col("move"),
        col("fault"),
    );
    let num = |r: &csv::StringRecord, j: usize| -> f64 {
        r[j].parse().unwrap_or_else(|_| panic!("{what}: {} = `{}` is not a number", header[j], &r[j]))
    };
    let zones = crane_control::Zone::ALL.map(|z| z.name());
    // The vocabulary every method shares (issue 10).
    assert_eq!(
        zones,
        ["idle", "accelerating", "constant_velocity", "decelerating", "settling", "dwell", "stopping"]
    );
    let mut rows = 0usize;
    for (k, rec) in rd.records().enumerate() {
        let rec = rec.unwrap();
        assert_eq!(
            rec.len(),
            header.len(),
            "{what}: row {k} has {} fields under {}",
            rec.len(),
            header.len()
        );
        // Types as the schema says.
        for (j, f) in fields.iter().enumerate() {
            match f["type"].as_str().unwrap() {
                "number" => {
                    num(&rec, j);
                }
                "integer" => assert!(rec[j].parse::<i64>().is_ok(), "{what}: {} = {}", header[j], &rec[j]),
                _ => {}
            }
        }
        // Time is k·Ts.
        assert!((num(&rec, t) - k as f64 * e.ts).abs() < 1e-9, "{what}: t at row {k} = {}", &rec[t]);
        if k == 0 {
            // The true state at t = 0 is the start; the encoder reads it within one count.
            for (j, s) in [x, y, l].into_iter().zip(e.start) {
                assert_eq!(num(&rec, j), s, "{what}: {} at t = 0", header[j]);
            }
            assert!((num(&rec, xm) - e.start[0]).abs() < 6e-5, "{what}: x_meas at t = 0 = {}", &rec[xm]);
        }
        assert!(num(&rec, ux).abs() <= e.voltage_limit, "{what}: u_x = {}", &rec[ux]);
        assert!(zones.contains(&&rec[zone]), "{what}: zone `{}`", &rec[zone]);
        assert!(rec[mv].parse::<u32>().is_ok(), "{what}: move `{}`", &rec[mv]);
        assert!(!rec[fault].is_empty(), "{what}: empty fault");
        rows += 1;
    }
    assert_eq!(schema["rows"].as_u64(), Some(rows as u64), "{what}: rows");
    assert!(rows > 10, "{what}: {rows} rows");
}

fn check_all(dir: &Path, e: &Expect, at_least: usize) {
    let mut logs = Vec::new();
    logs_under(dir, &mut logs);
    assert!(logs.len() >= at_least, "{} logs under {}", logs.len(), dir.display());
    for p in &logs {
        check_log(p, e);
    }
}

const START: [f64; 3] = [0.05, 0.05, 0.2];

#[test]
fn every_method_writes_a_log_whose_columns_say_what_they_hold() {
    let dir = scratch_("methods");
    std::fs::write(dir.join("trip.toml"), fast()).unwrap();
    let out = crane(&["run", "trip.toml", "--method", "zero", "--out", "zero", "--json"], &dir);
    // Nothing moves the crane: the plan runs its course, and the trolley is where it started, 0.45 m
    // short of each target.
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: Json = serde_json::from_slice(&out.stdout).unwrap();
    assert!((m["final_error_mm"]["x"].as_f64().unwrap() - 450.0).abs() < 1.0, "{}", m["final_error_mm"]);
    for m in ["I", "II", "III"] {
        let out = crane(&["run", "trip.toml", "--method", m, "--out", m], &dir);
        assert!(out.status.success(), "{m}: {}", String::from_utf8_lossy(&out.stderr));
    }
    let out = crane(&["compare", "trip.toml", "--methods", "I,III,zero", "--out", "cmp"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    check_all(&dir, &Expect { ts: 0.01, start: START, voltage_limit: 24.0 }, 7);
    // The paper's method logs its own signals; the do-nothing method only the common columns.
    let header = |p: &str| std::fs::read_to_string(dir.join(p)).unwrap().lines().next().unwrap().to_string();
    assert!(header("III/log.csv").split(',').any(|c| c == "omega_x_hat"));
    assert!(!header("zero/log.csv").split(',').any(|c| c == "omega_x_hat"));
}

#[test]
fn faulted_and_open_loop_runs_write_well_formed_logs() {
    let dir = scratch_("faulted");
    let src = format!(
        "{}\n[[faults.sensor]]\nchannel = \"x\"\nkind = \"nan\"\nstart = 1.5\nduration = 100.0\n",
        fast()
    );
    std::fs::write(dir.join("nan.toml"), src).unwrap();
    let out = crane(&["run", "nan.toml", "--out", "nan"], &dir);
    // Exit 3: simulated and written, but the crane stopped on the fault.
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("fault_stop"));
    let log = std::fs::read_to_string(dir.join("nan/log.csv")).unwrap();
    assert!(log.contains(",non_finite") && log.contains("stopping"), "the fault and the stop are logged");
    assert!(log.contains("NaN"), "the NaN reading is logged as NaN");
    check_all(&dir, &Expect { ts: 0.01, start: START, voltage_limit: 24.0 }, 1);

    let dir = scratch_("open");
    std::fs::write(
        dir.join("ol.toml"),
        "[open_loop]\nschedule = [[0, 5, 0, -1], [1, 0, 0, -1]]\n[simulation]\nduration = 2\n[initial]\nx = 0.3\ny = 0.4\nl = 0.25\n",
    )
    .unwrap();
    let out = crane(&["run", "ol.toml", "--out", "ol"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    check_all(&dir, &Expect { ts: 0.01, start: [0.3, 0.4, 0.25], voltage_limit: 24.0 }, 1);
}

#[test]
fn a_run_at_half_the_sampling_time_keeps_its_move_times_and_metrics() {
    let dir = scratch_("ts");
    std::fs::write(dir.join("half.toml"), format!("{}\n[simulation]\nts = 0.005\n", fast())).unwrap();
    let out = crane(&["run", "half.toml", "--out", "half", "--json"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: Json = serde_json::from_slice(&out.stdout).unwrap();
    // Two moves of t_f = 5 s, each with a 4 s dwell: 18 s, at 200 samples per second.
    for t in m["move_time_s"].as_array().unwrap() {
        assert_eq!(t["planned"], 5.0);
        assert!((t["actual"].as_f64().unwrap() - 5.0).abs() < 1e-9, "{t}");
    }
    assert!((m["duration_s"].as_f64().unwrap() - (18.0 - 0.005)).abs() < 1e-9, "{}", m["duration_s"]);
    assert!(m["final_error_mm"]["x"].as_f64().unwrap() < 1.0, "{}", m["final_error_mm"]);
    assert_eq!(m["moves_within_1mm"], 2);
    check_all(&dir, &Expect { ts: 0.005, start: START, voltage_limit: 24.0 }, 1);
    let rows = std::fs::read_to_string(dir.join("half/log.csv")).unwrap().lines().count() - 1;
    assert_eq!(rows, 3600);
}
