//! The command line as a user reads and types it: help that says what the registry holds and
//! what each command really runs, negative numbers where a flag takes them, and errors that say
//! what was wrong and where.

mod common;
use common::{crane, experiments, stderr, stdout};

use std::path::Path;

fn scratch_(name: &str) -> std::path::PathBuf {
    common::scratch("args", name)
}

/// The text of `crane ARGS --help`.
fn help(args: &[&str]) -> String {
    let mut all = args.to_vec();
    all.push("--help");
    let out = crane(&all, Path::new("."));
    assert!(out.status.success(), "{args:?}: {}", stderr(&out));
    stdout(&out)
}

/// The help of `--flag` in a long help: its line and the lines below it, up to the next option.
fn option_help<'a>(help: &'a str, flag: &str) -> &'a str {
    let start = help.find(&format!("      {flag} ")).unwrap_or_else(|| panic!("{flag} not in {help}"));
    let rest = &help[start..];
    let end = rest[flag.len() + 6..].find("\n      --").map_or(rest.len(), |e| e + flag.len() + 6);
    &rest[..end]
}

#[test]
fn bare_crane_help_names_every_method_it_runs() {
    let text = help(&[]);
    let about = &text[..text.find("Usage:").unwrap()];
    let words: Vec<&str> = about.split(|c: char| !(c.is_alphanumeric() || c == '-')).collect();
    for name in ["I", "II", "III", crane_methods::RECOMMENDED] {
        assert!(words.contains(&name), "{name} not named in {about}");
    }
}

#[test]
fn compare_help_names_the_methods_it_runs_by_default() {
    let dir = scratch_("compare");
    let file = common::one_trip(&dir);
    let out = crane(&["compare", file.to_str().unwrap(), "--out", "c", "--json"], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ran: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
    let text = help(&["compare"]);
    let methods = option_help(&text, "--methods");
    let at = methods.find("[default: ").unwrap_or_else(|| panic!("no default in {methods}")) + 10;
    let listed: Vec<String> =
        methods[at..methods[at..].find(']').unwrap() + at].split(',').map(|s| s.trim().to_string()).collect();
    let (mut a, mut b) = (ran.clone(), listed.clone());
    a.sort();
    b.sort();
    assert_eq!(a, b, "compare ran {ran:?}, its help says {listed:?}");
}

#[test]
fn run_method_help_lists_every_registered_method_and_the_real_default() {
    let text = help(&["run"]);
    let method = option_help(&text, "--method");
    for m in crane_methods::METHODS {
        assert!(method.contains(&format!("- {}:", m.name)), "{} not listed: {method}", m.name);
        let summary: String = m.summary.chars().take(40).collect();
        assert!(method.contains(&summary), "{}'s summary not shown: {method}", m.name);
    }
    // The default it names is the one a file that names no method runs.
    let at = method.find("else ").unwrap_or_else(|| panic!("no default in {method}")) + 5;
    let named: String = method[at..].chars().take_while(|c| *c != ']').collect();
    let dir = scratch_("method");
    let file = common::one_trip(&dir);
    let out = crane(&["run", file.to_str().unwrap(), "--out", "o", "--json"], &dir);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["method"], named.as_str(), "{method}");
}

#[test]
fn design_help_gives_each_default_once() {
    let text = help(&["design"]);
    for flag in ["--poles", "--lqr", "--observer-poles", "--swing-damping", "--out"] {
        let h = option_help(&text, flag);
        assert!(h.matches("default").count() <= 1, "{flag}: {h}");
        if let Some(at) = h.find("[default: ") {
            let value: String = h[at + 10..].chars().take_while(|c| *c != ']').collect();
            assert_eq!(h.matches(value.as_str()).count(), 1, "{flag}: `{value}` twice in {h}");
        }
    }
    assert!(option_help(&text, "--swing-damping").contains("[default: "), "{text}");
}

#[test]
fn negative_numbers_are_taken_as_the_values_of_the_flags_that_want_them() {
    let dir = scratch_("negative");
    let file = experiments().join("fast.toml");
    let file = file.to_str().unwrap();
    for (spaced, joined) in [
        (["--poles", "-8,-8"], "--poles=-8,-8"),
        (["--observer-poles", "-20,-20"], "--observer-poles=-20,-20"),
    ] {
        let a = crane(&["design", file, spaced[0], spaced[1], "--out", "a.toml"], &dir);
        assert!(a.status.success(), "{spaced:?}: {}", stderr(&a));
        let b = crane(&["design", file, joined, "--out", "b.toml"], &dir);
        assert!(b.status.success(), "{joined}: {}", stderr(&b));
        let (a, b) = (
            std::fs::read_to_string(dir.join("a.toml")).unwrap(),
            std::fs::read_to_string(dir.join("b.toml")).unwrap(),
        );
        assert_eq!(a, b, "{spaced:?} and {joined} design the same gains");
        let default = crane(&["design", file], &dir);
        assert!(!stdout(&default).contains(&a), "{spaced:?} changed nothing");
    }
    // A negative value where the flag wants a positive one reaches the flag's own check.
    for (args, words) in [
        (vec!["--swing-damping", "-1"], ["--swing-damping", "(0, 2]"]),
        (vec!["--lqr", "-1,1,1"], ["--lqr", ">= 0"]),
    ] {
        let mut all = vec!["design", file];
        all.extend(&args);
        let out = crane(&all, &dir);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        for w in words {
            assert!(err.contains(w), "{args:?}: `{w}` not in {err}");
        }
        assert!(!err.contains("-- -"), "{args:?}: {err}");
    }
}

#[test]
fn a_count_seed_or_index_out_of_range_names_the_flag_and_its_range() {
    let dir = scratch_("range");
    let file = common::one_trip(&dir);
    let file = file.to_str().unwrap();
    let whole = u64::MAX.to_string();
    for (flag, value, range) in [
        ("--runs", "-5", "[1, 1000000]".to_string()),
        ("--runs", "0", "[1, 1000000]".to_string()),
        ("--runs", "2.5", "[1, 1000000]".to_string()),
        ("--seed", "-1", format!("[0, {whole}]")),
        ("--seed", "x", format!("[0, {whole}]")),
        ("--replay", "-3", "[0, 999999]".to_string()),
    ] {
        let out = crane(&["sweep", file, flag, value, "--out", "s"], &dir);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{flag} {value}: {err}");
        for w in [flag, value, range.as_str(), "whole number"] {
            assert!(err.contains(w), "{flag} {value}: `{w}` not in {err}");
        }
        assert!(!err.contains("-- -"), "{flag} {value}: a misleading tip in {err}");
        assert!(!dir.join("s").exists(), "{flag} {value}");
    }
}

/// `crane ARGS` in `dir` exits 2 saying that `file` is a file, and leaves `file` as it was.
fn refused_under_file(dir: &Path, args: &[&str], file: &str) {
    let out = crane(args, dir);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(&format!("{file} is a file, not a directory")), "{args:?}: {err}");
    assert!(!err.contains("os error"), "{args:?}: {err}");
    assert_eq!(std::fs::read_to_string(dir.join(file)).unwrap(), "x", "{args:?}");
    let left: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(left.is_empty(), "{args:?} left {left:?}");
}

#[test]
fn an_output_path_through_a_regular_file_is_refused_naming_the_file() {
    let dir = scratch_("underfile");
    std::fs::write(dir.join("f"), "x").unwrap();
    let trip = common::one_trip(&dir);
    let trip = trip.to_str().unwrap();
    // A log identify can read (the data are never fitted: the outputs are checked first).
    let mut log = String::from("t,u_x,u_y,u_l,x,y,l\n");
    for k in 0..60 {
        log += &format!("{},1,2,3,0.1,0.2,0.3\n", k as f64 * 0.01);
    }
    std::fs::write(dir.join("log.csv"), log).unwrap();
    for out in ["f", "f/sub", "f/sub/deeper"] {
        refused_under_file(&dir, &["run", trip, "--out", out], "f");
        refused_under_file(&dir, &["compare", trip, "--methods", "III", "--out", out], "f");
        refused_under_file(&dir, &["sweep", trip, "--runs", "2", "--out", out], "f");
        refused_under_file(&dir, &["sweep", trip, "--replay", "1", "--out", out], "f");
    }
    for out in ["f/crane.toml", "f/sub/crane.toml"] {
        refused_under_file(&dir, &["identify", "log.csv", "--out", out, "--figure", "fit.png"], "f");
        refused_under_file(&dir, &["identify", "log.csv", "--out", "c.toml", "--figure", out], "f");
        refused_under_file(&dir, &["design", trip, "--out", out], "f");
        assert!(!dir.join("fit.png").exists() && !dir.join("c.toml").exists());
    }
}
