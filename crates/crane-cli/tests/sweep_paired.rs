//! `crane sweep FILE --methods A,B,...`: every method on the same cranes. Each method's
//! directory holds exactly what its one-method sweep with the same seed and design writes; one
//! method is the plain sweep; a Latin-hypercube sweep sharded merges exactly; `--shard` with
//! `--methods` is refused.

mod common;

use std::path::Path;

use common::{crane, experiments, read_json, scratch, stderr};

fn sweep_file() -> String {
    experiments().join("sweep.toml").to_str().unwrap().to_string()
}

/// `crane ARGS --quiet` in `dir`, which must succeed.
fn ok(dir: &Path, args: &[&str]) {
    let mut a = args.to_vec();
    a.push("--quiet");
    let o = crane(&a, dir);
    assert!(o.status.success(), "{a:?}: {:?}\n{}", o.status, stderr(&o));
}

fn bytes(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `summary.json` without `elapsed_s`, the one key that differs between two runs.
fn summary(dir: &Path) -> serde_json::Value {
    let mut v = read_json(&dir.join("summary.json"));
    v.as_object_mut().unwrap().remove("elapsed_s").expect("elapsed_s");
    v
}

/// Every file of the one-method sweep `one` is in `paired`, byte for byte (summary.json as JSON
/// but for `elapsed_s`), and no other.
fn same_sweep(one: &Path, paired: &Path, what: &str) {
    let names = |d: &Path| {
        let mut n: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
        n.sort();
        n
    };
    assert_eq!(names(one), names(paired), "{what}: the files");
    for f in names(one) {
        if f != "summary.json" {
            assert!(bytes(&one.join(&f)) == bytes(&paired.join(&f)), "{what}: {f:?} differs");
        }
    }
    assert_eq!(summary(one), summary(paired), "{what}: summary.json");
}

#[test]
fn a_paired_sweep_gives_each_method_the_rows_of_its_own_sweep_for_every_design() {
    let dir = scratch("paired", "rows");
    let file = sweep_file();
    for design in ["uniform", "lhs", "sobol"] {
        let p = format!("paired-{design}");
        ok(
            &dir,
            &[
                "sweep",
                &file,
                "--methods",
                "III,zvd",
                "--runs",
                "6",
                "--seed",
                "5",
                "--design",
                design,
                "--out",
                &p,
            ],
        );
        for m in ["III", "zvd"] {
            let one = format!("one-{design}-{m}");
            ok(
                &dir,
                &[
                    "sweep", &file, "--method", m, "--runs", "6", "--seed", "5", "--design", design, "--out",
                    &one,
                ],
            );
            same_sweep(&dir.join(&one), &dir.join(&p).join(m), &format!("{design} {m}"));
        }
        // The same cranes: the drawn columns of the two methods' runs.csv are equal.
        let drawn = |m: &str| {
            let text = String::from_utf8(bytes(&dir.join(&p).join(m).join("runs.csv"))).unwrap();
            text.lines().map(|l| l.split(',').take(15).collect::<Vec<_>>().join(",")).collect::<Vec<_>>()
        };
        assert_eq!(drawn("III"), drawn("zvd"), "{design}");
        let s = summary(&dir.join(&p).join("III"));
        assert_eq!(s.get("design").and_then(|d| d.as_str()), (design != "uniform").then_some(design));
    }
}

#[test]
fn one_method_under_methods_is_the_plain_sweep_and_the_comparison_reads_back() {
    let dir = scratch("paired", "one");
    let file = sweep_file();
    ok(&dir, &["sweep", &file, "--runs", "4", "--seed", "2", "--out", "plain"]);
    ok(&dir, &["sweep", &file, "--methods", "III", "--runs", "4", "--seed", "2", "--out", "paired"]);
    same_sweep(&dir.join("plain"), &dir.join("paired/III"), "one method");
    let p = read_json(&dir.join("paired/paired.json"));
    assert_eq!(p["pairs"].as_array().unwrap().len(), 0);
    assert_eq!(p["meeting"][0]["method"], "III");
    assert_eq!(p["targets"], serde_json::json!({"swing_deg": 0.3, "error_mm": 0.3}));

    // Two methods and other targets: a row per figure in paired.csv, every key in paired.json.
    ok(
        &dir,
        &[
            "sweep",
            &file,
            "--methods",
            "III,zvd",
            "--runs",
            "5",
            "--design",
            "lhs",
            "--targets",
            "swing_deg=2,error_mm=5",
            "--out",
            "two",
        ],
    );
    let p = read_json(&dir.join("two/paired.json"));
    assert_eq!((p["design"].as_str(), p["baseline"].as_str()), (Some("lhs"), None));
    assert_eq!(p["methods"], serde_json::json!(["III", "zvd"]));
    assert_eq!(p["targets"], serde_json::json!({"swing_deg": 2.0, "error_mm": 5.0}));
    let figures: Vec<&str> = p["pairs"][0]["differences"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["figure"].as_str().unwrap())
        .collect();
    assert_eq!(figures, ["arrival_swing_deg", "final_error_mm", "max_swing_deg", "effort"]);
    for d in p["pairs"][0]["differences"].as_array().unwrap() {
        let (lo, hi, mean) =
            (d["ci95"][0].as_f64().unwrap(), d["ci95"][1].as_f64().unwrap(), d["mean"].as_f64().unwrap());
        assert!(lo <= mean && mean <= hi, "{d}");
        assert_eq!(d["wilcoxon"]["method"], "exact");
        assert!((0.0..=1.0).contains(&d["wilcoxon"]["p"].as_f64().unwrap()));
    }
    for m in p["meeting"].as_array().unwrap() {
        let (met, runs) = (m["met"].as_u64().unwrap(), m["runs"].as_u64().unwrap());
        assert_eq!(runs, 5);
        assert_eq!(m["fraction"].as_f64().unwrap(), met as f64 / 5.0);
    }
    let mut csv = csv::Reader::from_path(dir.join("two/paired.csv")).unwrap();
    let header: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header[..5], ["baseline", "method", "figure", "unit", "runs"]);
    assert_eq!(csv.records().count(), 4);
    assert!(bytes(&dir.join("two/paired_differences.png")).starts_with(b"\x89PNG"));
}

#[test]
fn a_sharded_latin_hypercube_sweep_merges_exactly_and_a_sharded_paired_sweep_is_refused() {
    let dir = scratch("paired", "shard");
    let file = sweep_file();
    ok(&dir, &["sweep", &file, "--runs", "7", "--design", "lhs", "--out", "full"]);
    for k in 1..=3 {
        ok(
            &dir,
            &[
                "sweep",
                &file,
                "--runs",
                "7",
                "--design",
                "lhs",
                "--shard",
                &format!("{k}/3"),
                "--out",
                &format!("s{k}"),
            ],
        );
    }
    let o = crane(&["sweep", "merge", "s1", "s2", "s3", "--out", "merged"], &dir);
    assert!(o.status.success(), "merge: {}", stderr(&o));
    same_sweep(&dir.join("full"), &dir.join("merged"), "lhs merged");
    // A shard of another design does not merge in.
    ok(&dir, &["sweep", &file, "--runs", "7", "--shard", "3/3", "--out", "u3"]);
    let o = crane(&["sweep", "merge", "s1", "s2", "u3", "--out", "bad"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("design uniform, but"), "{}", stderr(&o));

    let o =
        crane(&["sweep", &file, "--methods", "III,zvd", "--runs", "4", "--shard", "1/2", "--out", "x"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--shard with --methods: a paired sweep is not sharded"), "{}", stderr(&o));
    let o = crane(&["sweep", &file, "--methods", "III,III", "--runs", "4", "--out", "x"], &dir);
    assert!(stderr(&o).contains("`III` given twice"), "{}", stderr(&o));
    let o = crane(&["sweep", &file, "--runs", "4", "--targets", "swing_deg=1", "--out", "x"], &dir);
    assert_eq!(o.status.code(), Some(2), "--targets without --methods");
}
