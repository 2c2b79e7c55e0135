//! Helpers the `crane` command's tests share.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Runs `crane ARGS` in `cwd`.
pub fn crane(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_crane")).args(args).current_dir(cwd).output().unwrap()
}

/// A fresh empty directory for test `name` of suite `suite`.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("crane-{suite}-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The project's `experiments/` folder.
pub fn experiments() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments")
}

/// The fast experiment with one round trip, written into `dir`.
pub fn one_trip(dir: &Path) -> PathBuf {
    let src = std::fs::read_to_string(experiments().join("fast.toml"))
        .unwrap()
        .replace("repetitions = 3", "repetitions = 1");
    let p = dir.join("trip.toml");
    std::fs::write(&p, src).unwrap();
    p
}

/// A long sweep in `dir` sent `signal` (`INT`, `TERM`) after 1.5 s: its output, the rows of its
/// `runs.csv` and its `summary.json`.
pub fn interrupted_sweep(dir: &Path, signal: &str) -> (Output, usize, serde_json::Value) {
    let file = one_trip(dir);
    let child = Command::new(env!("CARGO_BIN_EXE_crane"))
        .args(["sweep", file.to_str().unwrap(), "--runs", "1000000", "--out", "s"])
        .current_dir(dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = Command::new("kill").args([&format!("-{signal}"), &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let out = child.wait_with_output().unwrap();
    let csv = std::fs::read_to_string(dir.join("s/runs.csv")).unwrap();
    let summary =
        serde_json::from_str(&std::fs::read_to_string(dir.join("s/summary.json")).unwrap()).unwrap();
    (out, csv.lines().count() - 1, summary)
}

/// The JSON file at `p`, parsed; a panic names the file.
pub fn read_json(p: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Column `name` of the CSV file at `p`, as numbers.
pub fn column(p: &Path, name: &str) -> Vec<f64> {
    let mut rd = csv::Reader::from_path(p).unwrap();
    let i = rd.headers().unwrap().iter().position(|h| h == name).unwrap_or_else(|| panic!("no {name}"));
    rd.records().map(|r| r.unwrap()[i].parse().unwrap()).collect()
}

/// A command's standard output, as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A command's standard error, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
