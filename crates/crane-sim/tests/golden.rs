//! The seams refactor changed no number: the fast and slow experiments under I, II and III give
//! the metrics and, column by column, the log values of the commit before it (bcd8f8a). The
//! golden files were made from that commit's logs by `tests/golden/make_golden.py` (which says
//! how); this test recomputes the same column hashes from the log as written now, read back with
//! a CSV reader.

use std::collections::BTreeMap;

use crane_sim::output::{csv::Csv, LogFormat};
use crane_sim::{parse, run, FAST_TOML, SLOW_TOML};
use serde_json::Value as Json;

const TEXT: [&str; 2] = ["zone", "fault"];

fn fnv(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h = (h ^ *b as u64).wrapping_mul(0x100000001b3);
    }
    h
}

fn column_hashes(csv_bytes: &[u8]) -> (usize, BTreeMap<String, String>) {
    let mut rd = csv::Reader::from_reader(csv_bytes);
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let mut h = vec![0xcbf29ce484222325u64; header.len()];
    let mut rows = 0;
    for rec in rd.records() {
        let rec = rec.unwrap();
        assert_eq!(
            rec.len(),
            header.len(),
            "row {rows} has {} fields, the header {}",
            rec.len(),
            header.len()
        );
        for (j, v) in rec.iter().enumerate() {
            h[j] = if TEXT.contains(&header[j].as_str()) {
                fnv(fnv(h[j], v.as_bytes()), &[0])
            } else {
                let x: f64 = v.parse().unwrap_or_else(|_| panic!("{}: `{v}` is not a number", header[j]));
                fnv(h[j], &x.to_le_bytes())
            };
        }
        rows += 1;
    }
    (rows, header.into_iter().zip(h).map(|(n, h)| (n, format!("{h:016x}"))).collect())
}

/// Every key of `golden` is in `now` with the same value (numbers to the last bit).
fn same(path: &str, golden: &Json, now: &Json) {
    match (golden, now) {
        (Json::Object(g), Json::Object(n)) => {
            for (k, v) in g {
                let w = n.get(k).unwrap_or_else(|| panic!("{path}.{k} is gone"));
                same(&format!("{path}.{k}"), v, w);
            }
        }
        (Json::Array(g), Json::Array(n)) => {
            assert_eq!(g.len(), n.len(), "{path}: length");
            for (i, (a, b)) in g.iter().zip(n).enumerate() {
                same(&format!("{path}[{i}]"), a, b);
            }
        }
        (Json::Number(a), Json::Number(b)) => {
            assert_eq!(
                a.as_f64().unwrap().to_bits(),
                b.as_f64().unwrap().to_bits(),
                "{path}: {a} then, {b} now"
            )
        }
        (a, b) => assert_eq!(a, b, "{path}"),
    }
}

fn check(toml: &str, experiment: &str, method: &str) {
    let golden: Json = serde_json::from_str(
        &std::fs::read_to_string(format!(
            "{}/tests/golden/{experiment}-{method}.json",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap(),
    )
    .unwrap();
    let exp = parse(toml, "builtin", experiment).unwrap().with_method(method).unwrap();
    let r = run(&exp).unwrap();
    let (rows, hashes) = column_hashes(&Csv.render(&r.log).unwrap());
    assert_eq!(rows as u64, golden["rows"].as_u64().unwrap(), "{experiment} {method}: rows");
    for (name, h) in golden["columns"].as_object().unwrap() {
        let now = hashes.get(name).unwrap_or_else(|| panic!("{experiment} {method}: column {name} is gone"));
        assert_eq!(now, h.as_str().unwrap(), "{experiment} {method}: column {name} changed");
    }
    same(
        &format!("{experiment}-{method}.metrics"),
        &golden["metrics"],
        &serde_json::to_value(&r.metrics).unwrap(),
    );
}

#[test]
fn the_fast_experiment_is_unchanged_under_every_scenario() {
    for m in ["I", "II", "III"] {
        check(FAST_TOML, "fast", m);
    }
}

#[test]
fn the_slow_experiment_is_unchanged_under_every_scenario() {
    for m in ["I", "II", "III"] {
        check(SLOW_TOML, "slow", m);
    }
}
