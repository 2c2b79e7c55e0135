//! `compare.json` read back: one entry per compared method, each the same run as `crane run
//! --method M` on the same file (the same numbers to the bit, but for wall-clock solve times), with
//! the keys of a run's `metrics.json`, and figures that agree with the method's own `log.csv`.

mod common;
use common::{column, crane, read_json};

use serde_json::Value as Json;

/// A short closed-loop experiment: one diagonal move with a lift and a 1 s dwell (4 s simulated).
const SHORT: &str = "[trajectory]\nstart = [0.1, 0.1, 0.2]\n[[trajectory.moves]]\nto = [0.3, 0.25]\n\
                     rope_lift = 0.15\nrope_end = 0.2\ndwell = 1.0\n";

/// The key paths of `v` (objects only; an array's elements by index), sorted.
fn key_paths(v: &Json, at: &str, out: &mut Vec<String>) {
    match v {
        Json::Object(m) => {
            for (k, x) in m {
                let p = format!("{at}.{k}");
                out.push(p.clone());
                key_paths(x, &p, out);
            }
        }
        Json::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                key_paths(x, &format!("{at}[{i}]"), out);
            }
        }
        _ => {}
    }
}

fn keys(v: &Json) -> Vec<String> {
    let mut out = Vec::new();
    key_paths(v, "", &mut out);
    out.sort();
    out
}

/// `a` and `b` equal, but for `solve_time_us`: wall-clock times of the solver, which differ from
/// one process to the next. Of those, the same keys, and the fallback count (an iteration budget,
/// not a clock) equal.
fn assert_same_run(a: &Json, b: &Json, what: &str) {
    assert_eq!(keys(a), keys(b), "{what}: keys");
    let (mut a, mut b) = (a.clone(), b.clone());
    let (sa, sb) = (a["solve_time_us"].take(), b["solve_time_us"].take());
    assert_eq!(a, b, "{what}");
    assert_eq!(sa.is_null(), sb.is_null(), "{what}: solve_time_us");
    if !sa.is_null() {
        assert_eq!(sa["fallback_steps"], sb["fallback_steps"], "{what}: fallback_steps");
        for s in [&sa, &sb] {
            let median = s["median"].as_f64().unwrap();
            assert!(median > 0.0 && median <= s["max"].as_f64().unwrap(), "{what}: {s}");
        }
    }
}

#[test]
fn compare_json_holds_each_compared_method_once_as_its_own_run_gives_it() {
    let dir = common::scratch("outputs", "compare");
    std::fs::write(dir.join("short.toml"), SHORT).unwrap();
    let out = crane(&["compare", "short.toml", "--out", "c", "--json"], &dir);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(dir.join("c/compare.json")).unwrap();
    let all: Json = serde_json::from_str(&text).unwrap();
    assert_eq!(all, serde_json::from_slice::<Json>(&out.stdout).unwrap(), "--json prints compare.json");
    let compared: Vec<&str> = crane_methods::METHODS.iter().filter(|m| m.compared).map(|m| m.name).collect();
    assert!(compared.len() >= 3, "{compared:?}");
    let obj = all.as_object().unwrap();
    let mut got: Vec<&str> = obj.keys().map(String::as_str).collect();
    let mut want = compared.clone();
    got.sort_unstable();
    want.sort_unstable();
    assert_eq!(got, want, "the methods `compare` runs by default");
    // A JSON object read into a map keeps one of two equal keys: count them in the text.
    for m in &compared {
        assert_eq!(text.matches(&format!("\n  \"{m}\": {{")).count(), 1, "{m} once in compare.json");
    }
    let limit = crane_sim::parse(SHORT, "short.toml", "short").unwrap().description.command_limit;
    for m in &compared {
        let entry = &obj[*m];
        assert_eq!(entry["method"], *m);
        assert_eq!(entry["scenario"], *m);
        assert_eq!(entry["experiment"], "short");
        // The comparison's own run directory holds the same run.
        let own = dir.join("c").join(m);
        assert_eq!(&read_json(&own.join("metrics.json")), entry, "{m}: c/{m}/metrics.json");
        // The same file run alone.
        let out_dir = format!("r-{m}");
        let run = crane(&["run", "short.toml", "--method", m, "--out", &out_dir, "--json"], &dir);
        assert!(run.status.success(), "{m}: {}", String::from_utf8_lossy(&run.stderr));
        let alone = read_json(&dir.join(&out_dir).join("metrics.json"));
        assert_eq!(serde_json::from_slice::<Json>(&run.stdout).unwrap(), alone, "{m}: --json");
        assert_same_run(entry, &alone, m);
        // The figures agree with the method's log, in its units: seconds, volts, degrees.
        let log = own.join("log.csv");
        let t = column(&log, "t");
        assert_eq!(entry["duration_s"].as_f64().unwrap(), *t.last().unwrap(), "{m}: duration");
        for (axis, k) in [("x", 0), ("y", 1), ("l", 2)] {
            let u = column(&log, &format!("u_{axis}")).iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let max_u = entry["max_command"][axis].as_f64().unwrap();
            assert_eq!(max_u, u, "{m}: max_command.{axis}");
            assert!(max_u <= limit[k], "{m}: {max_u} V over the {} V limit", limit[k]);
        }
        for axis in ["x", "y"] {
            let th = column(&log, &format!("theta_{axis}")).iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let deg = entry["max_swing_deg"][axis].as_f64().unwrap();
            assert!((deg - th.to_degrees()).abs() <= 1e-12 * deg.max(1.0), "{m}: {deg} deg, {th} rad");
        }
        assert_eq!(entry["moves"], 1, "{m}");
    }
}
