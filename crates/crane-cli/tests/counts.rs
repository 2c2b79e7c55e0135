//! What a run that did not complete its plan reports, and the units of its commands: the moves
//! planned, started and arrived counted apart, no final error for a plan that did not arrive (in
//! `metrics.json`, the tables and `runs.csv`), exit 3 from `run`, `compare` and `sweep`, the
//! method's row marked; and every command figure in its drive's unit (V, N), under a key that
//! says `command`.

mod common;
use common::{column, crane, read_json, stderr, stdout};

use std::path::Path;

use serde_json::Value as Json;

/// Two short moves of the lab rig with a 3 s dwell between them; the first arrives at 2.84 s
/// (`crane check`), the second starts at 5.84 s.
const TWO: &str = "[trajectory]\nstart = [0.1, 0.1, 0.2]\n\
                   [[trajectory.moves]]\nto = [0.3, 0.25]\nrope_lift = 0.15\nrope_end = 0.2\ndwell = 3.0\n\
                   [[trajectory.moves]]\nto = [0.1, 0.1]\nrope_lift = 0.15\nrope_end = 0.2\ndwell = 1.0\n";

/// The x encoder reads NaN from 4.5 s on: in the first move's dwell, so the second never starts.
const FAULT_IN_DWELL: &str =
    "[[faults.sensor]]\nchannel = \"x\"\nkind = \"nan\"\nstart = 4.5\nduration = 100.0\n";

/// The counts and errors of a run stopped before its second move: 2 planned, 1 started, 1
/// arrived, and no final or settled error, since the plan did not arrive.
fn assert_stopped_after_first(m: &Json, what: &str) {
    assert_eq!(m["outcome"], "fault_stop", "{what}");
    assert_eq!(m["moves_planned"], 2, "{what}");
    assert_eq!(m["moves_started"], 1, "{what}");
    assert_eq!(m["moves_arrived"], 1, "{what}");
    assert_eq!(m["moves"], 2, "{what}: `moves` is the plan's");
    assert_eq!(m["moves_completed"], 1, "{what}: the alias of moves_arrived");
    for key in ["final_error_mm", "settled_error_mm"] {
        for axis in ["x", "y", "l"] {
            assert!(m[key][axis].is_null(), "{what}: {key}.{axis} = {}", m[key][axis]);
        }
    }
    for key in ["final_load_error_mm", "settled_load_error_mm"] {
        for axis in ["x", "y"] {
            assert!(m[key][axis].is_null(), "{what}: {key}.{axis} = {}", m[key][axis]);
        }
    }
}

#[test]
fn a_run_stopped_before_its_last_move_counts_its_moves_apart_and_has_no_final_error() {
    let dir = common::scratch("counts", "run");
    std::fs::write(dir.join("two.toml"), format!("{TWO}{FAULT_IN_DWELL}")).unwrap();
    let out = crane(&["run", "two.toml", "--out", "r"], &dir);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    let m = read_json(&dir.join("r/metrics.json"));
    assert_stopped_after_first(&m, "metrics.json");
    let text = stdout(&out);
    let head = text.lines().next().unwrap();
    assert!(head.contains("fault_stop; 1 of 2 moves arrived"), "{head}");
    let fin = text.lines().find(|l| l.trim_start().starts_with("final error")).unwrap();
    assert!(!fin.chars().any(|c| c.is_ascii_digit()), "no final error is printed: {fin}");
    assert!(stderr(&out).contains("1 of 2 moves arrived"), "{}", stderr(&out));
    // The same file without the fault completes: the counts agree with the plan.
    std::fs::write(dir.join("ok.toml"), TWO).unwrap();
    let out = crane(&["run", "ok.toml", "--out", "ok", "--json"], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    let m: Json = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(m["outcome"], "completed");
    for k in ["moves_planned", "moves_started", "moves_arrived", "moves"] {
        assert_eq!(m[k], 2, "{k}");
    }
    assert!(m["final_error_mm"]["x"].as_f64().is_some_and(f64::is_finite), "{}", m["final_error_mm"]);
}

#[test]
fn compare_exits_3_and_marks_a_method_that_did_not_complete() {
    let dir = common::scratch("counts", "compare");
    std::fs::write(dir.join("two.toml"), format!("{TWO}{FAULT_IN_DWELL}")).unwrap();
    let out = crane(&["compare", "two.toml", "--methods", "III,zvd", "--out", "c"], &dir);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(stderr(&out).contains("III (fault_stop, 1 of 2 moves arrived)"), "{}", stderr(&out));
    let table = std::fs::read_to_string(dir.join("c/comparison.txt")).unwrap();
    assert_eq!(stdout(&out).lines().next(), table.lines().next(), "the table on stdout");
    assert!(table.lines().next().unwrap().contains("2 moves planned"), "{table}");
    let head: Vec<&str> = table.lines().nth(1).unwrap().split_whitespace().collect();
    assert_eq!(&head[..2], ["III*", "zvd*"], "{table}");
    let row = |label: &str| {
        let l = table.lines().find(|l| l.starts_with(label)).unwrap_or_else(|| panic!("{label}: {table}"));
        l[label.len()..].split_whitespace().map(str::to_string).collect::<Vec<_>>()
    };
    assert_eq!(row("outcome")[..2], ["fault_stop", "fault_stop"], "{table}");
    assert_eq!(row("moves arrived")[..2], ["1/2", "1/2"], "{table}");
    assert_eq!(row("final error x [mm]")[..2], ["-", "-"], "{table}");
    assert!(table.contains("* III did not complete the plan: fault_stop"), "{table}");
    let all = read_json(&dir.join("c/compare.json"));
    for m in ["III", "zvd"] {
        assert_stopped_after_first(&all[m], &format!("compare.json {m}"));
    }
    // Without the fault: exit 0, no mark.
    std::fs::write(dir.join("ok.toml"), TWO).unwrap();
    let out = crane(&["compare", "ok.toml", "--methods", "III,zvd", "--out", "ok"], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stdout(&out).contains('*'), "{}", stdout(&out));
}

#[test]
fn a_sweep_with_runs_that_did_not_complete_exits_3_with_their_outcome_and_no_final_error() {
    let dir = common::scratch("counts", "sweep");
    std::fs::write(dir.join("two.toml"), format!("{TWO}{FAULT_IN_DWELL}")).unwrap();
    let out = crane(&["sweep", "two.toml", "--runs", "3", "--out", "s"], &dir);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert!(stderr(&out).contains("3 of 3 runs did not complete the plan"), "{}", stderr(&out));
    let mut rd = csv::Reader::from_path(dir.join("s/runs.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = |name: &str| h.iter().position(|c| c == name).unwrap_or_else(|| panic!("no {name}: {h:?}"));
    let (outcome, arrived, fin) = (col("outcome"), col("moves_arrived"), col("final_error_mm"));
    let (settled, longest) = (col("settled_error_mm"), col("longest_move_s"));
    let rows: Vec<csv::StringRecord> = rd.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 3);
    for r in &rows {
        assert_eq!(&r[outcome], "fault_stop", "{r:?}");
        assert_eq!(&r[arrived], "1", "{r:?}");
        // The schema's declared missing value: pandas reads it as a missing value.
        assert_eq!(&r[fin], "NaN", "no final error: {r:?}");
        assert_eq!(&r[settled], "NaN", "no settled error: {r:?}");
        assert_eq!(&r[longest], "NaN", "no longest move of a plan that did not arrive: {r:?}");
    }
    let schema = read_json(&dir.join("s/runs.json"));
    assert_eq!(schema["schema"]["missingValues"][0], "NaN");
    let summary = read_json(&dir.join("s/summary.json"));
    assert_eq!(summary["runs_incomplete"], 3);
    assert!(summary["final_error_mm"].is_null(), "{}", summary["final_error_mm"]);
}

/// `experiments/gantry.toml` (force drives, in N) with one short move instead of its plan.
fn short_gantry(dir: &Path) {
    let src = std::fs::read_to_string(common::experiments().join("gantry.toml")).unwrap();
    let cut = src.find("[trajectory]").unwrap();
    let text = format!(
        "{}[trajectory]\nstart = [2.0, 2.0, 10.0]\n[[trajectory.moves]]\nto = [3.0, 2.5]\n\
         rope_lift = 10.0\nrope_end = 10.0\ndwell = 2.0\n",
        &src[..cut]
    );
    std::fs::write(dir.join("gantry.toml"), text).unwrap();
}

#[test]
fn commands_are_in_their_drives_units_in_the_table_and_the_metrics() {
    let dir = common::scratch("counts", "units");
    short_gantry(&dir);
    let out = crane(&["compare", "gantry.toml", "--methods", "III", "--out", "g"], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    let table = stdout(&out);
    for label in ["max |u_x| [N]", "max |u_y| [N]", "max |u_l| [N]", "[N^2 s]", "within ±20000 (limit)"] {
        assert!(table.contains(label), "{label}: {table}");
    }
    assert!(!table.contains("[V") && !table.contains("±24"), "no volts on force drives: {table}");
    let m = read_json(&dir.join("g/III/metrics.json"));
    let log = dir.join("g/III/log.csv");
    let t = column(&log, "t");
    let ts = t[1] - t[0];
    for axis in ["x", "y", "l"] {
        assert_eq!(m["command_unit"][axis], "N", "{axis}");
        let u = column(&log, &format!("u_{axis}"));
        let max = u.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert_eq!(m["max_command"][axis].as_f64().unwrap(), max, "{axis}");
        assert_eq!(m["max_voltage_v"][axis], m["max_command"][axis], "{axis}: the alias");
        if axis != "l" {
            let effort: f64 = u.iter().map(|v| v * v * ts).sum();
            let got = m["command_effort"][axis].as_f64().unwrap();
            assert!((got - effort).abs() <= 1e-9 * effort, "{axis}: {got} N^2 s, the log's {effort}");
            assert_eq!(m["effort_v2s"][axis], m["command_effort"][axis], "{axis}: the alias");
        }
    }
    // The sweep's table and columns too.
    let out = crane(&["sweep", "gantry.toml", "--runs", "2", "--method", "III", "--out", "s"], &dir);
    assert!(matches!(out.status.code(), Some(0 | 3)), "{}", stderr(&out));
    assert!(stdout(&out).contains("max command [N]"), "{}", stdout(&out));
    let schema = read_json(&dir.join("s/runs.json"));
    let field =
        schema["schema"]["fields"].as_array().unwrap().iter().find(|f| f["name"] == "max_command").unwrap();
    assert_eq!(field["unit"], "N");
    // The paper's rig: volts.
    std::fs::write(dir.join("two.toml"), TWO).unwrap();
    let out = crane(&["run", "two.toml", "--out", "lab", "--json"], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    let m: Json = serde_json::from_slice(&out.stdout).unwrap();
    for axis in ["x", "y", "l"] {
        assert_eq!(m["command_unit"][axis], "V", "{axis}");
    }
}
