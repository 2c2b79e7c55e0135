//! The command as a process among others: closed pipes, full disks, signals, symlinks, two runs
//! into one directory, a directory reused.

mod common;
use common::experiments;

fn scratch_(name: &str) -> std::path::PathBuf {
    common::scratch("process", name)
}

use std::io::Read as _;
use std::path::PathBuf;
use std::process::{Command, Stdio};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crane"))
}

fn fast() -> PathBuf {
    experiments().join("fast.toml")
}

#[test]
fn a_closed_pipe_is_quiet_and_a_full_disk_is_an_error() {
    let dir = scratch_("pipe");
    let file = fast();
    let file = file.to_str().unwrap();
    for args in [vec!["run", file, "--out", "o", "--json"], vec!["check", file]] {
        let mut child = bin()
            .args(&args)
            .current_dir(&dir)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Read one byte, then close the pipe: the command must not panic.
        let mut out = child.stdout.take().unwrap();
        let mut b = [0u8; 1];
        let _ = out.read(&mut b);
        drop(out);
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(o.status.code() == Some(0), "{args:?}: {:?} {err}", o.status);
    }
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let o = bin().args(["check", fast().to_str().unwrap()]).stdout(full).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("No space left") && !err.contains("panicked"), "{err}");
}

#[test]
fn sigterm_stops_a_sweep_and_keeps_the_finished_runs() {
    let dir = scratch_("sigterm");
    let (out, rows, v) = common::interrupted_sweep(&dir, "TERM");
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(rows > 0 && rows < 1_000_000, "{rows} rows");
    assert_eq!(v["interrupted"], true);
}

#[test]
fn a_second_ctrl_c_forces_the_exit() {
    let dir = scratch_("second");
    let file = common::one_trip(&dir);
    let child = bin()
        .args(["sweep", file.to_str().unwrap(), "--runs", "1000000", "--out", "s"])
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(800));
    // Two signals sent close together can merge into one pending signal (POSIX signals do not
    // queue), so keep sending until the process has gone: the second one delivered must end it.
    let mut child = child;
    for _ in 0..200 {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130));
}

#[test]
fn a_reused_directory_holds_only_the_new_run_and_a_busy_one_is_refused() {
    let dir = scratch_("reuse");
    let ok = bin().args(["run", fast().to_str().unwrap(), "--out", "o"]).current_dir(&dir).output().unwrap();
    assert!(ok.status.success());
    assert!(dir.join("o/fig08_trajectories.png").is_file());
    std::fs::write(
        dir.join("ol.toml"),
        "[open_loop]\nschedule = [[0, 1, 0, -0.984]]\n[simulation]\nduration = 1\n",
    )
    .unwrap();
    let ok = bin().args(["run", "ol.toml", "--out", "o"]).current_dir(&dir).output().unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let names: Vec<String> = std::fs::read_dir(dir.join("o"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    // An open-loop run has no reference: the closed-loop run's figures of one are gone.
    for f in ["fig10_swing_observer.png", "fig12_reference.png", "fig13_tracking_error.png"] {
        assert!(!names.iter().any(|n| n == f), "the previous run's {f} is gone: {names:?}");
    }
    assert!(names.iter().any(|n| n == "log.csv"));
    // Another run holding the directory's lock: refused, nothing touched.
    let log = std::fs::read(dir.join("o/log.csv")).unwrap();
    let lock =
        std::fs::File::options().create(true).truncate(false).write(true).open(dir.join(".o.lock")).unwrap();
    lock.lock().unwrap();
    let busy =
        bin().args(["run", fast().to_str().unwrap(), "--out", "o"]).current_dir(&dir).output().unwrap();
    assert_eq!(busy.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&busy.stderr).contains("another crane run"));
    // The busy directory is untouched: still the open-loop run, without a closed-loop run's figures.
    assert_eq!(std::fs::read(dir.join("o/log.csv")).unwrap(), log, "the busy directory is untouched");
    assert!(!dir.join("o/fig12_reference.png").exists(), "the busy directory is untouched");
    drop(lock);
    // No temporary file or directory is left beside or inside it.
    for d in [dir.clone(), dir.join("o")] {
        for e in std::fs::read_dir(&d).unwrap() {
            let n = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(!n.contains(".tmp") && !n.contains(".old"), "{} left {n}", d.display());
        }
    }
}

#[test]
fn planted_symlinks_are_not_followed() {
    let dir = scratch_("symlink");
    let victim = dir.join("victim.txt");
    std::fs::write(&victim, "keep me").unwrap();
    std::fs::create_dir_all(dir.join("o")).unwrap();
    // Links where a writer with predictable names (the name, a pid) would write.
    for name in ["log.csv", "metrics.json", "events.csv", "fig08_trajectories.png"] {
        for pid in 0..64u32 {
            let _ = std::os::unix::fs::symlink(&victim, dir.join("o").join(format!(".{name}.{pid}.tmp")));
        }
    }
    let _ = std::os::unix::fs::symlink(&victim, dir.join(".o.tmpXXXXXX"));
    let ok = bin().args(["run", fast().to_str().unwrap(), "--out", "o"]).current_dir(&dir).output().unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep me");
    assert!(dir.join("o/log.csv").is_file());
}

#[test]
fn an_output_path_under_a_file_is_refused_and_leaves_nothing() {
    let dir = scratch_("underfile");
    std::fs::write(dir.join("f"), "x").unwrap();
    let o = bin().args(["run", fast().to_str().unwrap(), "--out", "f"]).current_dir(&dir).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(dir.join("f")).unwrap(), "x");
}

#[test]
fn what_a_file_or_a_flag_may_ask_for_is_bounded() {
    let dir = scratch_("bounds");
    // An endless input is refused, not read without limit.
    let o = bin().args(["check", "/dev/zero"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("larger than"));
    // A sweep too large to keep in memory is refused before it starts.
    let o = bin()
        .args(["sweep", fast().to_str().unwrap(), "--runs", "10000000", "--out", "s"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!dir.join("s").exists());
    // Overriding the scenario is validated like a file naming it: (43) with a weak swing gain.
    std::fs::write(
        dir.join("weak.toml"),
        "[trajectory]\npreset = \"fast\"\n[controller]\nscenario = \"I\"\nswing_gain = [0.05, 0.05]\n",
    )
    .unwrap();
    let o = bin().args(["check", "weak.toml"]).current_dir(&dir).output().unwrap();
    assert!(o.status.success(), "valid without swing control: {}", String::from_utf8_lossy(&o.stderr));
    let o = bin()
        .args(["run", "weak.toml", "--scenario", "III", "--out", "w"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("(43)"), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!dir.join("w").exists());
}

/// The names in `dir` that start with a dot: what a writer left beside its outputs.
fn hidden(dir: &std::path::Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn no_lock_file_is_left_beside_an_output_once_its_writer_ends() {
    let dir = scratch_("nolock");
    let trip = common::one_trip(&dir);
    let trip = trip.to_str().unwrap();
    let run = |args: &[&str]| {
        let o = bin().args(args).current_dir(&dir).output().unwrap();
        assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    };
    run(&["run", trip, "--out", "r"]);
    // Twice: a directory written before is replaced under the lock, which goes too.
    run(&["run", trip, "--out", "r"]);
    run(&["compare", trip, "--methods", "I,III", "--out", "c"]);
    run(&["sweep", trip, "--runs", "2", "--out", "s"]);
    run(&["sweep", trip, "--replay", "1", "--out", "p"]);
    run(&["design", trip, "--out", "gains.toml"]);
    run(&["run", trip]);
    for d in [dir.clone(), dir.join("out")] {
        assert_eq!(hidden(&d), Vec::<String>::new(), "in {}", d.display());
    }
    // Interrupted: the finished runs are kept, the lock goes.
    let (out, _, _) = common::interrupted_sweep(&dir, "INT");
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(hidden(&dir), Vec::<String>::new());
}

#[test]
fn of_two_runs_started_together_into_one_directory_one_is_refused_and_no_lock_remains() {
    let dir = scratch_("race");
    let trip = common::one_trip(&dir);
    for round in 0..3 {
        let spawn = || {
            bin()
                .args(["sweep", trip.to_str().unwrap(), "--runs", "4", "--out", "o"])
                .current_dir(&dir)
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn(), spawn());
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        let codes = [a.status.code(), b.status.code()];
        let refused = [&a, &b]
            .iter()
            .filter(|o| String::from_utf8_lossy(&o.stderr).contains("another crane run"))
            .count();
        // Either they overlapped (one refused) or one ran after the other (both succeeded).
        assert!(codes.contains(&Some(0)), "round {round}: {codes:?}");
        assert!(
            refused == 0 && codes == [Some(0), Some(0)] || refused == 1 && codes.contains(&Some(1)),
            "round {round}: {codes:?}"
        );
        assert!(dir.join("o/runs.csv").is_file());
        assert_eq!(hidden(&dir), Vec::<String>::new(), "round {round}");
    }
}
