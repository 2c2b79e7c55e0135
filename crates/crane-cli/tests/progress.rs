//! A sweep's (and a comparison's) progress on standard error when it is not a terminal (the harness pipes it), as a
//! user who redirects it or a wrapper that reads it sees it: `--progress plain|json|none`,
//! `--quiet`, and the interval of the periodic lines (`CRANE_PROGRESS_INTERVAL_S`).

mod common;
use common::stderr;

use std::process::{Command, Output};

/// `crane sweep` of one round trip with `runs` runs and `args`, the interval `interval` [s] (None:
/// the default), in a fresh directory named `name`.
fn sweep(name: &str, runs: u64, args: &[&str], interval: Option<&str>) -> Output {
    let dir = common::scratch("progress", name);
    let file = common::one_trip(&dir);
    let runs = runs.to_string();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_crane"));
    cmd.args(["sweep", file.to_str().unwrap(), "--runs", &runs, "--out", "s"]).args(args).current_dir(&dir);
    cmd.env_remove("CRANE_PROGRESS_INTERVAL_S");
    if let Some(i) = interval {
        cmd.env("CRANE_PROGRESS_INTERVAL_S", i);
    }
    cmd.output().unwrap()
}

/// As [`sweep`], which must succeed.
fn sweep_ok(name: &str, runs: u64, args: &[&str], interval: Option<&str>) -> Output {
    let out = sweep(name, runs, args, interval);
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    out
}

/// The progress lines of `plain`.
fn plain_lines(out: &Output) -> Vec<String> {
    stderr(out).lines().filter(|l| l.starts_with("sweep: ")).map(str::to_string).collect()
}

/// The progress lines of `json`, parsed.
fn json_lines(out: &Output) -> Vec<serde_json::Value> {
    stderr(out)
        .lines()
        .filter(|l| l.starts_with('{'))
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{l}: {e}")))
        .collect()
}

/// The number before `unit` in `line` (`0.42 runs/s` -> 0.42).
fn number_before(line: &str, unit: &str) -> Option<f64> {
    let head = &line[..line.find(unit)?];
    head.split([' ', ',', '(']).rfind(|w| !w.is_empty())?.parse().ok()
}

#[test]
fn with_stderr_piped_a_sweep_prints_plain_lines_with_a_rate_from_the_first_run_on() {
    let out = sweep_ok("plain", 6, &[], None);
    let lines = plain_lines(&out);
    assert!(lines.len() >= 3, "start, first run, end: {lines:?}");
    assert_eq!(lines[0], "sweep: 0/6 runs, starting, elapsed 0 s", "{lines:?}");
    assert!(lines[1].starts_with("sweep: 1/6 runs, ") && lines[1].contains(", ETA "), "{lines:?}");
    let last = lines.last().unwrap();
    assert!(last.starts_with("sweep: 6/6 runs, ") && last.contains(", done"), "{lines:?}");
    for l in &lines[1..] {
        let rate = number_before(l, " runs/s").unwrap_or_else(|| panic!("no rate: {l}"));
        assert!(rate.is_finite() && rate > 0.0, "{l}");
        assert!(!l.contains("inf") && !l.contains("NaN"), "{l}");
    }
    // The summary's rate is not rounded to 0 either.
    let summary = String::from_utf8_lossy(&out.stdout);
    let first = summary.lines().next().unwrap();
    assert!(number_before(first, " runs/s").is_some_and(|r| r > 0.0), "{first}");
}

#[test]
fn json_progress_lines_parse_count_up_and_end_at_the_total() {
    let out = sweep_ok("json", 8, &["--progress", "json"], Some("0"));
    let lines = json_lines(&out);
    // Interval 0: the start and every run, the last one as the end's line.
    assert_eq!(lines.len(), 9, "{}", stderr(&out));
    for (i, v) in lines.iter().enumerate() {
        assert_eq!(v["done"].as_u64(), Some(i as u64), "{v}");
        assert_eq!(v["total"].as_u64(), Some(8), "{v}");
        assert_eq!((v["failed"].as_u64(), v["incomplete"].as_u64()), (Some(0), Some(0)), "{v}");
        let elapsed = v["elapsed_s"].as_f64().unwrap();
        assert!(elapsed.is_finite() && elapsed >= 0.0, "{v}");
        if i == 0 {
            assert_eq!(v["state"], "starting");
            assert!(v["rate_per_s"].is_null() && v["eta_s"].is_null(), "no rate before a run: {v}");
        } else {
            let (rate, eta) = (v["rate_per_s"].as_f64().unwrap(), v["eta_s"].as_f64().unwrap());
            assert!(rate.is_finite() && rate > 0.0 && eta.is_finite() && eta >= 0.0, "{v}");
            assert!((rate - i as f64 / elapsed).abs() <= 1e-9 * rate, "runs done over elapsed: {v}");
        }
    }
    assert_eq!(lines[8]["state"], "done");
    assert_eq!(lines[8]["eta_s"].as_f64(), Some(0.0));
}

#[test]
fn the_periodic_line_waits_its_interval_but_the_first_run_and_the_end_always_print() {
    let out = sweep_ok("interval", 20, &["--progress", "plain"], Some("3600"));
    let lines = plain_lines(&out);
    assert_eq!(lines.len(), 3, "{lines:?}");
    assert!(
        lines[1].starts_with("sweep: 1/20 runs, ") && lines[2].starts_with("sweep: 20/20 runs, "),
        "{lines:?}"
    );
    let out = sweep_ok("every", 5, &["--progress", "plain"], Some("0"));
    let done: Vec<String> =
        plain_lines(&out).iter().map(|l| l.split(' ').nth(1).unwrap().to_owned()).collect();
    assert_eq!(done, ["0/5", "1/5", "2/5", "3/5", "4/5", "5/5"]);
}

#[test]
fn a_run_slower_than_the_interval_still_shows_signs_of_life_and_a_rate_under_one_per_second() {
    // One run of `mpc` takes seconds: the "(0 runs/s)" and the silence until the end.
    let out = sweep_ok("slow", 1, &["--method", "mpc", "--progress", "plain"], Some("0.25"));
    let lines = plain_lines(&out);
    assert!(lines.len() >= 3, "start, ticks, end: {lines:?}");
    assert!(
        lines[1..lines.len() - 1].iter().all(|l| l.starts_with("sweep: 0/1 runs, starting, elapsed ")),
        "{lines:?}"
    );
    let last = lines.last().unwrap();
    assert!(last.starts_with("sweep: 1/1 runs, ") && last.ends_with(", done"), "{lines:?}");
    let summary = String::from_utf8_lossy(&out.stdout);
    let first = summary.lines().next().unwrap();
    let rate = number_before(first, " runs/s").unwrap();
    assert!(rate > 0.0 && rate < 1.0, "{first}");
}

#[test]
fn compare_reports_its_methods_as_they_finish() {
    let dir = common::scratch("progress", "compare");
    let file = common::experiments().join("fast.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_crane"))
        .args(["compare", file.to_str().unwrap(), "--methods", "III,zvd", "--out", "c", "--json"])
        .args(["--progress", "json"])
        .env("CRANE_PROGRESS_INTERVAL_S", "0")
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let lines = json_lines(&out);
    let done: Vec<u64> = lines.iter().map(|v| v["done"].as_u64().unwrap()).collect();
    assert_eq!(done, [0, 1, 2], "{}", stderr(&out));
    assert!(lines.iter().all(|v| v["command"] == "compare" && v["total"] == 2), "{}", stderr(&out));
    let quiet = Command::new(env!("CARGO_BIN_EXE_crane"))
        .args(["compare", file.to_str().unwrap(), "--methods", "III", "--out", "q", "--quiet"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert!(quiet.status.success() && !stderr(&quiet).contains("compare: "), "{}", stderr(&quiet));
}

#[test]
fn quiet_and_progress_none_print_no_progress() {
    for args in [&["--quiet"][..], &["--progress", "none"], &["--progress", "none", "--json"]] {
        let out = sweep_ok(&format!("quiet{}", args.len()), 4, args, Some("0"));
        let err = stderr(&out);
        assert!(plain_lines(&out).is_empty() && json_lines(&out).is_empty(), "{args:?}: {err}");
        assert!(!err.contains("runs/s"), "{args:?}: {err}");
    }
}

#[test]
fn a_bad_progress_value_is_refused_naming_the_choices() {
    let out = sweep("bogus", 2, &["--progress", "bogus"], None);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(err.contains("'bogus'") && err.contains("auto, bar, plain, json, none"), "{err}");
    let out = sweep("both", 2, &["--progress", "json", "--quiet"], None);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("cannot be used with"), "{}", stderr(&out));
}
