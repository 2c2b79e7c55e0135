//! SIGTERM and the output lock for every command that writes an output directory (`run`,
//! `compare`, `sweep`), and concurrent writers of the one-file outputs (`design`, `identify`).
//! The README: a run, a comparison or a sweep is written into a hidden directory and renamed into
//! place when complete; a second run writing the same directory at the same time is refused;
//! SIGTERM stops at the next safe point, a sweep keeping its finished runs.

mod common;
use common::{crane, experiments, scratch};

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn spawn(args: &[&str], dir: &Path) -> Child {
    Command::new(env!("CARGO_BIN_EXE_crane"))
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The names in `dir`.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Waits until `child` has begun writing `dir/o` (its hidden `.o.tmp*` directory exists, so it
/// holds the lock); panics if it ends first or takes more than 20 s.
fn wait_for_the_lock(child: &mut Child, dir: &Path) {
    let start = Instant::now();
    while !names(dir).iter().any(|n| n.starts_with(".o.tmp")) {
        assert!(child.try_wait().unwrap().is_none(), "ended before it began writing");
        assert!(start.elapsed() < Duration::from_secs(20), "no output directory begun");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The fast experiment repeated `n` times, in `dir`.
fn repeated(dir: &Path, n: usize) -> &'static str {
    let src = std::fs::read_to_string(experiments().join("fast.toml")).unwrap();
    std::fs::write(dir.join("long.toml"), src.replace("repetitions = 3", &format!("repetitions = {n}")))
        .unwrap();
    "long.toml"
}

/// `cmd` into `o`, which holds an earlier set: a second `cmd` into `o` while the first works is
/// refused at once and touches nothing; SIGTERM then ends the first with exit 1 and
/// "interrupted". Returns the first's stderr.
fn busy_then_terminated(dir: &Path, cmd: &[&str]) -> String {
    std::fs::create_dir_all(dir.join("o")).unwrap();
    std::fs::write(dir.join("o/earlier.txt"), "the earlier set").unwrap();
    let mut args = cmd.to_vec();
    args.extend_from_slice(&["--out", "o"]);
    let mut first = spawn(&args, dir);
    wait_for_the_lock(&mut first, dir);
    let asked = Instant::now();
    let second = crane(&args, dir);
    let err = String::from_utf8_lossy(&second.stderr);
    assert_eq!(second.status.code(), Some(1), "{cmd:?}: {err}");
    assert!(err.contains("another crane run is writing") && err.contains(".o.lock"), "{cmd:?}: {err}");
    // Refused at the start, not after doing the work too.
    assert!(asked.elapsed() < Duration::from_secs(2), "{cmd:?}: refused after {:?}", asked.elapsed());
    assert!(first.try_wait().unwrap().is_none(), "{cmd:?}: the first ended before the signal");
    assert_eq!(names(&dir.join("o")), ["earlier.txt"], "{cmd:?}: the refused run touched it");
    let sent = Command::new("kill").args(["-TERM", &first.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let out = first.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{cmd:?}: {err}");
    assert!(err.contains("interrupted") && !err.contains("panicked"), "{cmd:?}: {err}");
    // No hidden directory of the set is left beside it.
    let left: Vec<String> =
        names(dir).into_iter().filter(|n| n.starts_with(".o.") && n != ".o.lock").collect();
    assert!(left.is_empty(), "{cmd:?}: left {left:?}");
    err
}

#[test]
fn sigterm_during_a_run_or_a_comparison_leaves_the_earlier_set_and_a_second_is_refused() {
    for (name, cmd) in [
        ("run", vec!["run", "long.toml", "--method", "zvd"]),
        ("compare", vec!["compare", "long.toml", "--methods", "zvd,III"]),
    ] {
        let dir = scratch("signals", name);
        repeated(&dir, 20);
        let err = busy_then_terminated(&dir, &cmd);
        assert!(err.contains("left as it was"), "{name}: {err}");
        assert_eq!(names(&dir.join("o")), ["earlier.txt"], "{name}: the set was not put in place");
        assert_eq!(std::fs::read_to_string(dir.join("o/earlier.txt")).unwrap(), "the earlier set");
    }
}

#[test]
fn sigterm_during_a_sweep_puts_its_finished_runs_in_place_whole_and_a_second_is_refused() {
    let dir = scratch("signals", "sweep");
    let file = common::one_trip(&dir);
    let file = file.file_name().unwrap().to_str().unwrap();
    busy_then_terminated(&dir, &["sweep", file, "--runs", "1000000"]);
    // The earlier set replaced whole by a complete one marked interrupted.
    let mut want = vec![
        "hist_final_error.png",
        "hist_max_swing.png",
        "hist_residual_swing.png",
        "runs.csv",
        "runs.json",
        "summary.json",
    ];
    want.sort_unstable();
    assert_eq!(names(&dir.join("o")), want);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("o/summary.json")).unwrap()).unwrap();
    assert_eq!(v["interrupted"], true);
    let rows = std::fs::read_to_string(dir.join("o/runs.csv")).unwrap().lines().count() - 1;
    assert!(rows > 0 && rows < 1_000_000, "{rows}");
    assert_eq!(v["runs_done"].as_u64().unwrap() as usize, rows);
}

#[test]
fn concurrent_designs_and_identifications_into_one_file_leave_one_whole_file() {
    let dir = scratch("signals", "files");
    let gantry = experiments().join("gantry.toml");
    let g = gantry.to_str().unwrap();
    let poles = ["--poles=-4,-4", "--poles=-5,-5", "--poles=-6,-6", "--poles=-7,-7"];
    // What each writes alone.
    let alone: Vec<String> = poles
        .iter()
        .map(|p| {
            let out = crane(&["design", g, p, "--out", "alone.toml"], &dir);
            assert!(out.status.success());
            std::fs::read_to_string(dir.join("alone.toml")).unwrap()
        })
        .collect();
    assert!(alone.windows(2).all(|w| w[0] != w[1]));
    for _ in 0..5 {
        let children: Vec<Child> =
            poles.iter().map(|p| spawn(&["design", g, p, "--out", "g.toml"], &dir)).collect();
        for c in children {
            assert!(c.wait_with_output().unwrap().status.success());
        }
        let got = std::fs::read_to_string(dir.join("g.toml")).unwrap();
        assert!(alone.contains(&got), "a mix of writers: {got}");
    }
    // identify: the fragment and the figure, each whole.
    let run = crane(&["run", experiments().join("identify.toml").to_str().unwrap(), "--out", "id"], &dir);
    assert!(run.status.success());
    let children: Vec<Child> = (0..3)
        .map(|_| spawn(&["identify", "id/log.csv", "--out", "crane.toml", "--figure", "fit.png"], &dir))
        .collect();
    for c in children {
        assert!(c.wait_with_output().unwrap().status.success());
    }
    let alone = crane(&["identify", "id/log.csv", "--out", "alone.toml", "--figure", "alone.png"], &dir);
    assert!(alone.status.success());
    let fragment = std::fs::read_to_string(dir.join("crane.toml")).unwrap();
    assert_eq!(fragment, std::fs::read_to_string(dir.join("alone.toml")).unwrap());
    assert_eq!(std::fs::read(dir.join("fit.png")).unwrap(), std::fs::read(dir.join("alone.png")).unwrap());
    let left: Vec<String> = names(&dir).into_iter().filter(|n| n.ends_with(".tmp")).collect();
    assert!(left.is_empty(), "{left:?}");
}
