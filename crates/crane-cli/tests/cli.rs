//! The `crane` command end to end: exit codes, JSON on stdout, no partial files.

mod common;
use common::{crane, experiments};

fn scratch_(name: &str) -> std::path::PathBuf {
    common::scratch("cli", name)
}

use std::path::Path;
use std::process::Command;

#[test]
fn run_json_prints_only_the_metrics_and_writes_the_outputs() {
    let dir = scratch_("run");
    let file = experiments().join("fast.toml");
    let out = crane(&["run", file.to_str().unwrap(), "--scenario", "II", "--out", "o", "--json"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert_eq!(v["scenario"], "II");
    assert!(v["final_error_mm"]["x"].as_f64().unwrap() < 1.0);
    for f in ["log.csv", "metrics.json", "events.csv", "fig08_trajectories.png", "fig12_reference.png"] {
        assert!(dir.join("o").join(f).is_file(), "{f}");
    }
    let log = std::fs::read_to_string(dir.join("o/log.csv")).unwrap();
    let header = log.lines().next().unwrap();
    for col in ["t", "x", "theta_y", "x_meas", "ax_ref", "omega_y_hat", "u_l", "zone"] {
        assert!(header.split(',').any(|c| c == col), "{col}");
    }
    // Nothing temporary is left behind.
    assert!(std::fs::read_dir(dir.join("o")).unwrap().all(|e| !e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .starts_with('.')));
}

#[test]
fn compare_json_is_keyed_by_scenario() {
    let dir = scratch_("compare");
    let file = experiments().join("fast.toml");
    let out = crane(&["compare", file.to_str().unwrap(), "--out", "c", "--json"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["I", "II", "III"] {
        assert_eq!(v[k]["scenario"], k);
    }
    assert!(dir.join("c/fig11_swing_compare.png").is_file());
}

#[test]
fn check_prints_the_design_checks() {
    let dir = scratch_("check");
    let file = experiments().join("slow.toml");
    let out = crane(&["check", file.to_str().unwrap()], &dir);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("rho(A-BK)") && text.contains("(43)") && text.contains("planned moves"), "{text}");
    assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "check writes nothing");
}

#[test]
fn bad_input_exits_2_with_a_message_and_leaves_no_files() {
    let dir = scratch_("bad");
    std::fs::write(dir.join("bad.toml"), "[trajectory]\npreset = \"fast\"\n[crane]\nload_mass = -1\n")
        .unwrap();
    for args in [
        vec!["run", "bad.toml"],
        vec!["compare", "bad.toml"],
        vec!["check", "bad.toml"],
        vec!["run", "missing.toml"],
        vec!["run", "bad.toml", "--scenario", "IV"],
    ] {
        let out = crane(&args, &dir);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.is_empty(), "{args:?}");
        assert!(out.stdout.is_empty(), "{args:?}");
    }
    let out = crane(&["run", "bad.toml"], &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml:4") && err.contains("crane.load_mass"), "{err}");
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), 1, "only the input file remains: {left:?}");
}

#[test]
fn every_broken_file_exits_2_with_a_message_naming_it_and_writes_nothing() {
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/broken");
    let mut n = 0;
    for entry in std::fs::read_dir(&corpus).unwrap() {
        let file = entry.unwrap().path();
        let dir = scratch_(&format!("broken-{n}"));
        for cmd in ["run", "compare", "check"] {
            let out = crane(
                &[cmd, file.to_str().unwrap(), "--out", "o"][..if cmd == "check" { 2 } else { 4 }],
                &dir,
            );
            assert_eq!(out.status.code(), Some(2), "{cmd} {}", file.display());
            let err = String::from_utf8_lossy(&out.stderr);
            let name = file.file_name().unwrap().to_string_lossy();
            assert!(err.contains(name.as_ref()), "{cmd} {name}: {err}");
            // The file, its line and the key the user wrote: `file:LINE: `key`: ...`, but for what
            // is wrong with the whole file (no section to run, not text).
            let whole_file = ["needs a [trajectory] or an [open_loop] section", "not UTF-8 text"];
            let at = err.find(name.as_ref()).unwrap() + name.len();
            let rest = &err[at..];
            let line: String =
                rest.strip_prefix(':').unwrap_or("").chars().take_while(char::is_ascii_digit).collect();
            if !whole_file.iter().any(|w| err.contains(w)) {
                assert!(!line.is_empty(), "{cmd} {name}: no line in {err}");
                assert!(rest.contains(": `"), "{cmd} {name}: no key in {err}");
            }
            assert!(err.len() < 600, "{cmd} {name}: a {} byte message", err.len());
            assert!(out.stdout.is_empty());
        }
        assert!(std::fs::read_dir(&dir).unwrap().next().is_none(), "{} left files", file.display());
        n += 1;
    }
    assert!(n >= 35, "the corpus has {n} files");
}

#[test]
fn sweep_results_do_not_depend_on_the_number_of_threads() {
    let dir = scratch_("sweep");
    let file = common::one_trip(&dir);
    let mut csv = Vec::new();
    for threads in ["1", "2"] {
        let out = Command::new(env!("CARGO_BIN_EXE_crane"))
            .args([
                "sweep",
                file.to_str().unwrap(),
                "--runs",
                "12",
                "--seed",
                "5",
                "--out",
                threads,
                "--json",
            ])
            .env("RAYON_NUM_THREADS", threads)
            .current_dir(&dir)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["runs_done"], 12);
        for f in [
            "runs.csv",
            "summary.json",
            "hist_max_swing.png",
            "hist_residual_swing.png",
            "hist_final_error.png",
        ] {
            assert!(dir.join(threads).join(f).is_file(), "{f}");
        }
        csv.push(std::fs::read_to_string(dir.join(threads).join("runs.csv")).unwrap());
    }
    assert_eq!(csv[0], csv[1]);
    assert_eq!(csv[0].lines().count(), 13);
    // A replayed run gives the row's numbers.
    let out = crane(
        &["sweep", file.to_str().unwrap(), "--seed", "5", "--replay", "7", "--out", "r", "--json"],
        &dir,
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = &v["metrics"];
    let row: Vec<&str> = csv[0].lines().nth(8).unwrap().split(',').collect();
    assert_eq!(row[0], "7");
    let swing = m["max_swing_deg"]["x"].as_f64().unwrap().max(m["max_swing_deg"]["y"].as_f64().unwrap());
    assert_eq!(row[15].parse::<f64>().unwrap(), swing);
}

#[test]
fn ctrl_c_stops_a_sweep_and_keeps_the_finished_runs() {
    let dir = scratch_("sigint");
    let (out, rows, v) = common::interrupted_sweep(&dir, "INT");
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("interrupted"));
    assert!(rows > 0 && rows < 1_000_000, "{rows} rows");
    assert_eq!(v["interrupted"], true);
    assert_eq!(v["runs_done"].as_u64().unwrap() as usize, rows);
}

/// The runs table of a sweep in `dir/DIR`: its header and its rows, by column name.
fn runs_csv(dir: &Path) -> Vec<std::collections::HashMap<String, String>> {
    let text = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| header.iter().map(|h| h.to_string()).zip(l.split(',').map(str::to_string)).collect())
        .collect()
}

#[test]
fn a_replay_shows_the_drawn_crane_as_runs_csv_names_it() {
    let dir = scratch_("replay");
    // The shipped sweep, as a user copies it: its experiment is named `sweep`.
    std::fs::copy(experiments().join("sweep.toml"), dir.join("sweep.toml")).unwrap();
    let out = crane(&["sweep", "sweep.toml", "--runs", "3", "--seed", "5", "--out", "s"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rows = runs_csv(&dir.join("s"));
    let schema: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("s/runs.json")).unwrap()).unwrap();
    let unit = |name: &str| {
        schema["schema"]["fields"].as_array().unwrap().iter().find(|f| f["name"] == name).unwrap()["unit"]
            .as_str()
            .unwrap()
            .to_string()
    };

    // As text: one line per drawn parameter, its runs.csv name, value and unit; no debug dump.
    let out = crane(&["sweep", "sweep.toml", "--seed", "5", "--replay", "2"], &dir);
    let (text, err) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "{err}");
    assert!(!err.contains("Draw {") && !text.contains("Draw {"), "{err}{text}");
    let mut shown = 0;
    for line in text.lines() {
        let cells: Vec<&str> = line.split_whitespace().collect();
        let Some(value) = cells.first().and_then(|name| rows[2].get(*name)) else { continue };
        if cells[0] == "index" || cells.len() < 3 {
            continue;
        }
        assert_eq!(cells[1], value, "{line}");
        assert_eq!(cells[2], unit(cells[0]), "{line}");
        shown += 1;
    }
    for name in ["load_mass", "rope_offset", "friction_x", "gust_fx", "swing0_y"] {
        assert!(text.lines().any(|l| l.split_whitespace().next() == Some(name)), "{name} not in {text}");
    }
    assert!(shown >= 14, "{shown} parameters in {text}");
    // Named for the run it replays, once "sweep": its default directory says which run it is.
    let names: Vec<String> = std::fs::read_dir(dir.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["sweep-run-2-seed-5-III"], "{text}");
    assert!(text.contains("sweep-run-2-seed-5 / method III"), "{text}");

    // As JSON: the draw by the same names beside the run's metrics.
    let out = crane(&["sweep", "sweep.toml", "--seed", "5", "--replay", "1", "--out", "r", "--json"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is one JSON value");
    assert_eq!((v["seed"].as_u64(), v["index"].as_u64()), (Some(5), Some(1)));
    let draw = v["draw"].as_object().unwrap();
    assert!(draw.len() >= 14, "{draw:?}");
    for (name, p) in draw {
        let csv: f64 = rows[1][name].parse().unwrap();
        assert_eq!(p["value"].as_f64(), Some(csv), "{name}");
        assert_eq!(p["unit"].as_str(), Some(unit(name).as_str()), "{name}");
    }
    let m = &v["metrics"];
    assert_eq!(
        m["max_swing_deg"]["x"].as_f64().unwrap().max(m["max_swing_deg"]["y"].as_f64().unwrap()),
        rows[1]["max_swing_deg"].parse::<f64>().unwrap()
    );
}

#[test]
fn an_open_loop_run_writes_the_figures_it_has_and_prints_no_nan() {
    let dir = scratch_("openloop");
    std::fs::write(
        dir.join("ol.toml"),
        "[open_loop]\nschedule = [[0, 3, -2, 0], [0.5, 0, 0, 0]]\n[simulation]\nduration = 2\n",
    )
    .unwrap();
    let out = crane(&["run", "ol.toml", "--out", "o"], &dir);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!text.to_lowercase().contains("nan"), "{text}");
    // What was measured and commanded, drawn; nothing that needs a reference or an estimate.
    for f in ["fig08_trajectories.png", "fig09_voltages.png", "fig11_swing.png"] {
        let png = std::fs::read(dir.join("o").join(f)).unwrap_or_else(|e| panic!("{f}: {e}\n{text}"));
        assert!(png.starts_with(b"\x89PNG"), "{f}");
        assert!(text.contains(f), "{f} not listed in {text}");
    }
    for f in ["fig10_swing_observer.png", "fig12_reference.png", "fig13_tracking_error.png"] {
        assert!(!dir.join("o").join(f).exists(), "{f}");
    }
    // No dwell after a move, so no residual swing (it read 0.000 deg); no reference, so no
    // tracking error: null, not 0.
    assert!(text.contains("residual swing     x - deg, y - deg"), "{text}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/metrics.json")).unwrap()).unwrap();
    for key in ["residual_swing_deg", "max_tracking_error_mm"] {
        assert!(m[key]["x"].is_null() && m[key]["y"].is_null(), "{key}: {}", m[key]);
    }
}
