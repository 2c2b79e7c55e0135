//! What the command writes stays what it was: every registered method on the fast experiment
//! (`crane compare` and `crane run --method zero`), the slow experiment under the paper's three,
//! the gantry on force drives, three sweeps' `runs.csv` and `summary.json`, and `compare.json`.
//!
//! Per file the golden keeps a hash of every column (FNV-1a 64 over the values: a number as the 8
//! little-endian bytes of its `f64` as read back, an empty or `NaN` field as NaN, a text as its
//! bytes and a 0 byte), the row count, the unit of every log column (`log.json`), and the JSON
//! documents whole, numbers compared to the last bit. Wall-clock figures (solve times, a sweep's
//! elapsed time) are left out: they are the machine's, not the program's.
//!
//! The goldens were written by this test on the commit before the architecture step (issue 21),
//! `CRANE_BLESS_GOLDEN=1 cargo test -p crane-cli --test golden`, and a change that moves code
//! must leave them as they are; one that changes a figure on purpose re-blesses them and says why.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{crane, experiments, read_json, scratch};
use serde_json::{json, Value as Json};

/// Columns that hold text: hashed as bytes.
const TEXT: [&str; 6] = ["zone", "fault", "saturated", "error", "kind", "outcome"];

/// Wall-clock columns and keys, left out.
fn wall_clock(name: &str) -> bool {
    name.ends_with("_solve_us") || name == "elapsed_s"
}

fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h = (h ^ *b as u64).wrapping_mul(0x100000001b3);
    }
    h
}

/// `{"rows": N, "columns": {name: hash}}` of a CSV file.
fn csv_hashes(path: &Path) -> Json {
    let mut rd = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let mut h = vec![0xcbf29ce484222325u64; header.len()];
    let mut rows = 0u64;
    for rec in rd.records() {
        let rec = rec.unwrap();
        assert_eq!(rec.len(), header.len(), "{}: row {rows}", path.display());
        for (j, v) in rec.iter().enumerate() {
            let name = header[j].as_str();
            h[j] = if TEXT.contains(&name) || name == "detail" {
                fnv(fnv(h[j], v.as_bytes()), &[0])
            } else {
                let x: f64 = if v.is_empty() {
                    f64::NAN
                } else {
                    v.parse().unwrap_or_else(|_| panic!("{}: {name} = `{v}`", path.display()))
                };
                fnv(h[j], &x.to_le_bytes())
            };
        }
        rows += 1;
    }
    let columns: BTreeMap<String, String> = header
        .into_iter()
        .zip(h)
        .filter(|(n, _)| !wall_clock(n))
        .map(|(n, h)| (n, format!("{h:016x}")))
        .collect();
    json!({ "rows": rows, "columns": columns })
}

/// `doc` without its wall-clock keys (at any depth) and the solve times' wall-clock statistics.
fn deterministic(doc: &Json) -> Json {
    match doc {
        Json::Object(m) => Json::Object(
            m.iter()
                .filter(|(k, _)| !wall_clock(k))
                .map(|(k, v)| {
                    if k == "solve_time_us" {
                        // Only the fallback count is the program's; the times are the machine's.
                        (k.clone(), v.get("fallback_steps").cloned().map_or(Json::Null, |f| json!(f)))
                    } else {
                        (k.clone(), deterministic(v))
                    }
                })
                .collect(),
        ),
        Json::Array(a) => Json::Array(a.iter().map(deterministic).collect()),
        v => v.clone(),
    }
}

/// The golden record of one run directory: its log, events, units and metrics.
fn run_record(dir: &Path) -> Json {
    let schema = read_json(&dir.join("log.json"));
    let units: BTreeMap<String, String> = schema["schema"]["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| (f["name"].as_str().unwrap().to_string(), f["unit"].as_str().unwrap().to_string()))
        .collect();
    json!({
        "log": csv_hashes(&dir.join("log.csv")),
        "units": units,
        "events": csv_hashes(&dir.join("events.csv")),
        "metrics": deterministic(&read_json(&dir.join("metrics.json"))),
    })
}

/// The golden record of a sweep directory.
fn sweep_record(dir: &Path) -> Json {
    json!({
        "runs": csv_hashes(&dir.join("runs.csv")),
        "summary": deterministic(&read_json(&dir.join("summary.json"))),
    })
}

/// Every key of `golden` is in `now` with the same value (numbers to the last bit).
fn same(path: &str, golden: &Json, now: &Json, diffs: &mut Vec<String>) {
    match (golden, now) {
        (Json::Object(g), Json::Object(n)) => {
            for (k, v) in g {
                match n.get(k) {
                    Some(w) => same(&format!("{path}.{k}"), v, w, diffs),
                    None => diffs.push(format!("{path}.{k} is gone")),
                }
            }
        }
        (Json::Array(g), Json::Array(n)) => {
            if g.len() != n.len() {
                diffs.push(format!("{path}: {} elements then, {} now", g.len(), n.len()));
                return;
            }
            for (i, (a, b)) in g.iter().zip(n).enumerate() {
                same(&format!("{path}[{i}]"), a, b, diffs);
            }
        }
        (Json::Number(a), Json::Number(b))
            if a.as_f64().map(f64::to_bits) != b.as_f64().map(f64::to_bits) =>
        {
            diffs.push(format!("{path}: {a} then, {b} now"));
        }
        (Json::Number(_), Json::Number(_)) => {}
        (a, b) if a != b => diffs.push(format!("{path}: {a} then, {b} now")),
        _ => {}
    }
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// Compares `now` with the golden `name`, or writes it when blessing.
fn check(name: &str, now: Json) {
    let path = golden_dir().join(format!("{name}.json"));
    if std::env::var_os("CRANE_BLESS_GOLDEN").is_some() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        std::fs::write(&path, serde_json::to_string_pretty(&now).unwrap() + "\n").unwrap();
        return;
    }
    let golden = read_json(&path);
    let mut diffs = Vec::new();
    same(name, &golden, &now, &mut diffs);
    assert!(
        diffs.is_empty(),
        "{name} differs from its golden in {} places:\n{}",
        diffs.len(),
        diffs.join("\n")
    );
}

fn ok(args: &[&str], cwd: &Path) {
    let out = crane(args, cwd);
    assert!(out.status.success(), "crane {args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn every_method_on_the_fast_experiment_writes_what_it_wrote() {
    let dir = scratch("golden", "fast");
    let fast = experiments().join("fast.toml");
    ok(&["compare", fast.to_str().unwrap(), "--out", "c"], &dir);
    ok(&["run", fast.to_str().unwrap(), "--method", "zero", "--out", "zero"], &dir);
    let compare = read_json(&dir.join("c/compare.json"));
    let methods: Vec<String> = compare.as_object().unwrap().keys().cloned().collect();
    assert_eq!(methods.len(), 11, "{methods:?}");
    for m in &methods {
        check(&format!("fast-{m}"), run_record(&dir.join("c").join(m)));
    }
    check("fast-zero", run_record(&dir.join("zero")));
    check("fast-compare", deterministic(&compare));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_slow_experiment_and_the_gantry_write_what_they_wrote() {
    let dir = scratch("golden", "slow");
    let slow = experiments().join("slow.toml");
    ok(&["compare", slow.to_str().unwrap(), "--methods", "I,II,III", "--out", "c"], &dir);
    for m in ["I", "II", "III"] {
        check(&format!("slow-{m}"), run_record(&dir.join("c").join(m)));
    }
    let gantry = experiments().join("gantry.toml");
    ok(&["run", gantry.to_str().unwrap(), "--out", "g"], &dir);
    check("gantry-zvd", run_record(&dir.join("g")));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweeps_write_what_they_wrote() {
    let dir = scratch("golden", "sweep");
    let sweep = experiments().join("sweep.toml");
    let file = sweep.to_str().unwrap();
    for (method, runs) in [("III", "60"), ("zvd-damped", "60"), ("zvd-mpc", "12")] {
        let out = format!("s-{method}");
        ok(&["sweep", file, "--runs", runs, "--seed", "5", "--method", method, "--out", &out], &dir);
        check(&format!("sweep-{method}"), sweep_record(&dir.join(&out)));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The columns of a CSV file, by name, as read back (numbers to the last bit).
fn csv_columns(path: &Path, names: &[&str]) -> Vec<Vec<u64>> {
    let mut rd = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header = rd.headers().unwrap().clone();
    let cols: Vec<usize> = names
        .iter()
        .map(|n| {
            header.iter().position(|h| h == *n).unwrap_or_else(|| panic!("{}: no column {n}", path.display()))
        })
        .collect();
    let mut out = vec![Vec::new(); names.len()];
    for rec in rd.records() {
        let rec = rec.unwrap();
        for (o, &j) in out.iter_mut().zip(&cols) {
            o.push(rec[j].parse::<f64>().unwrap().to_bits());
        }
    }
    out
}

/// The recorded run that `crane-runtime`'s replay test and `crane-methods`' description test feed
/// their loops is what `crane run experiments/fast.toml --method zvd-damped` writes now.
#[test]
fn the_replay_fixture_is_the_run_it_says() {
    let dir = scratch("golden", "fixture");
    let fast = experiments().join("fast.toml");
    ok(&["run", fast.to_str().unwrap(), "--method", "zvd-damped", "--out", "r"], &dir);
    let names = ["t", "x_meas", "y_meas", "l_meas", "theta_x_meas", "theta_y_meas", "u_x", "u_y", "u_l"];
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../crane-runtime/tests/data/fast-zvd-damped.csv");
    let (then, now) = (csv_columns(&fixture, &names), csv_columns(&dir.join("r/log.csv"), &names));
    for (name, (a, b)) in names.iter().zip(then.iter().zip(&now)) {
        assert_eq!(a, b, "column {name} of the fixture is not the run's");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
