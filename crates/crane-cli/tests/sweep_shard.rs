//! `crane sweep FILE --shard K/N` and `crane sweep merge DIR... --out DIR`: merged shards write
//! exactly what the unsharded sweep writes (`summary.json`'s `elapsed_s` aside), and a merge of
//! shards that do not belong together is refused, naming the file and what differs.

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{crane, experiments, read_json, scratch, stderr};

fn sweep_file() -> String {
    experiments().join("sweep.toml").to_str().unwrap().to_string()
}

fn ok(o: Output, what: &str) {
    assert!(o.status.success(), "{what}: {:?}\n{}", o.status, stderr(&o));
}

/// `crane sweep FILE --runs RUNS --seed SEED [--shard SHARD] --out OUT` in `dir`, quietly.
fn sweep(dir: &Path, file: &str, runs: u64, seed: u64, shard: Option<&str>, out: &str) {
    let (runs, seed) = (runs.to_string(), seed.to_string());
    let mut args = vec!["sweep", file, "--runs", &runs, "--seed", &seed, "--out", out, "--quiet"];
    if let Some(s) = shard {
        args.extend(["--shard", s]);
    }
    ok(crane(&args, dir), &format!("{args:?}"));
}

/// `crane sweep merge DIRS --out OUT` in `dir`.
fn merge(dir: &Path, dirs: &[&str], out: &str) -> Output {
    let mut args = vec!["sweep", "merge"];
    args.extend(dirs);
    args.extend(["--out", out]);
    crane(&args, dir)
}

/// `summary.json` without the key that differs, `elapsed_s`.
fn summary(dir: &Path) -> serde_json::Value {
    let mut v = read_json(&dir.join("summary.json"));
    v.as_object_mut().unwrap().remove("elapsed_s").expect("elapsed_s");
    v
}

fn bytes(p: PathBuf) -> Vec<u8> {
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Every file the unsharded sweep in `full` wrote is in `merged`, byte for byte, but
/// `summary.json`, equal as JSON but for `elapsed_s`.
fn same_outputs(full: &Path, merged: &Path, what: &str) {
    for f in
        ["runs.csv", "runs.json", "hist_max_swing.png", "hist_residual_swing.png", "hist_final_error.png"]
    {
        assert!(bytes(full.join(f)) == bytes(merged.join(f)), "{what}: {f} differs");
    }
    assert_eq!(summary(full), summary(merged), "{what}: summary.json differs");
    let mut names: Vec<_> = std::fs::read_dir(merged).unwrap().map(|e| e.unwrap().file_name()).collect();
    let mut want: Vec<_> = std::fs::read_dir(full).unwrap().map(|e| e.unwrap().file_name()).collect();
    names.sort();
    want.sort();
    assert_eq!(names, want, "{what}: the files");
}

#[test]
fn merged_shards_write_exactly_what_the_unsharded_sweep_writes() {
    let dir = scratch("shard", "equal");
    let file = sweep_file();
    for (runs, shards) in [(14, &[1, 2, 7][..]), (3, &[7][..])] {
        let full = format!("full-{runs}");
        sweep(&dir, &file, runs, 3, None, &full);
        let full_csv = std::fs::read_to_string(dir.join(&full).join("runs.csv")).unwrap();
        let full_rows: Vec<&str> = full_csv.lines().collect();
        for &n in shards {
            let mut dirs = Vec::new();
            // In reverse: the merge orders shards by K, not by its arguments.
            for k in (1..=n).rev() {
                let d = format!("s{runs}-{k}of{n}");
                sweep(&dir, &file, runs, 3, Some(&format!("{k}/{n}")), &d);
                // A shard's runs.csv is its slice of the whole one's rows.
                let csv = std::fs::read_to_string(dir.join(&d).join("runs.csv")).unwrap();
                let lines: Vec<&str> = csv.lines().collect();
                let (a, b) = ((k - 1) * runs / n, k * runs / n);
                assert_eq!(lines[0], full_rows[0]);
                assert_eq!(&lines[1..], &full_rows[1 + a as usize..1 + b as usize], "{d}");
                assert!(!dir.join(&d).join("summary.json").exists());
                dirs.push(d);
            }
            let out = format!("m{runs}-{n}");
            let refs: Vec<&str> = dirs.iter().map(String::as_str).collect();
            ok(merge(&dir, &refs, &out), &out);
            same_outputs(&dir.join(&full), &dir.join(&out), &out);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Refused with exit 2, the message holding every one of `says`, nothing written.
fn refused(dir: &Path, dirs: &[&str], says: &[&str]) {
    let o = merge(dir, dirs, "m");
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{dirs:?}: {e}");
    for s in says {
        assert!(e.contains(s), "{dirs:?}: {e} does not say {s:?}");
    }
    assert!(!dir.join("m").exists(), "{dirs:?}");
}

/// Edits `DIR/shard.json` as JSON.
fn edit(dir: &Path, shard: &str, f: impl FnOnce(&mut serde_json::Value)) {
    let p = dir.join(shard).join("shard.json");
    let mut v = read_json(&p);
    f(&mut v);
    std::fs::write(&p, serde_json::to_string(&v).unwrap()).unwrap();
}

#[test]
fn a_merge_of_shards_that_do_not_belong_together_is_refused_naming_them() {
    let dir = scratch("shard", "refused");
    let file = sweep_file();
    for (k, out) in [("1/2", "a1"), ("2/2", "a2")] {
        sweep(&dir, &file, 6, 0, Some(k), out);
    }
    sweep(&dir, &file, 6, 1, Some("2/2"), "seed1");
    sweep(&dir, &file, 7, 0, Some("2/2"), "runs7");
    sweep(&dir, &file, 6, 0, Some("2/3"), "of3");
    // The same name, other ranges; and the same text read from another path.
    std::fs::create_dir_all(dir.join("other")).unwrap();
    std::fs::create_dir_all(dir.join("copy")).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    std::fs::write(
        dir.join("other/sweep.toml"),
        text.replace("load_mass = [0.6, 1.0]", "load_mass = [0.6, 1.1]"),
    )
    .unwrap();
    std::fs::write(dir.join("copy/sweep.toml"), &text).unwrap();
    sweep(&dir, "other/sweep.toml", 6, 0, Some("2/2"), "other");
    sweep(&dir, "copy/sweep.toml", 6, 0, Some("2/2"), "copy");
    ok(merge(&dir, &["a1", "copy"], "m"), "a copy of the file elsewhere");
    std::fs::remove_dir_all(dir.join("m")).unwrap();

    refused(
        &dir,
        &["a1", "seed1"],
        &["seed1/shard.json (shard 2/2): seed 1, but a1/shard.json (shard 1/2) has seed 0"],
    );
    refused(&dir, &["a1", "runs7"], &["runs7/shard.json", "runs 7", "runs 6"]);
    refused(&dir, &["a1", "other"], &["other/shard.json", "another experiment or other ranges"]);
    refused(
        &dir,
        &["a1", "of3"],
        &["of3/shard.json", "one of 3 shards", "a1/shard.json (shard 1/2) is one of 2"],
    );
    refused(&dir, &["a1"], &["1 of the 2 shards missing: 2/2"]);
    refused(
        &dir,
        &["a2", "a1", "a1"],
        &["shard 1/2 given twice: a1/shard.json (shard 1/2) and a1/shard.json"],
    );
    refused(&dir, &["a1", "nowhere"], &["nowhere/shard.json: no such file"]);

    // A newer crane's shard; and a shard cut short (Ctrl-C).
    for d in ["v", "cut"] {
        std::fs::create_dir_all(dir.join(d)).unwrap();
        std::fs::copy(dir.join("a2/shard.json"), dir.join(d).join("shard.json")).unwrap();
    }
    edit(&dir, "v", |v| v["version"] = "9.9.9".into());
    refused(
        &dir,
        &["a1", "v"],
        &["v/shard.json (shard 2/2): version 9.9.9, but a1/shard.json (shard 1/2) has version"],
    );
    refused(&dir, &["v", "a1"], &["v/shard.json (shard 2/2): written by crane 9.9.9, this crane is"]);
    edit(&dir, "cut", |v| {
        v["rows"].as_array_mut().unwrap().pop();
        v["interrupted"] = true.into();
    });
    refused(
        &dir,
        &["a1", "cut"],
        &["cut/shard.json: shard 2/2 is incomplete (interrupted): 2 of its 3 runs (3..6)"],
    );
    edit(&dir, "cut", |v| v["rows"] = "none".into());
    refused(&dir, &["a1", "cut"], &["cut/shard.json: not a sweep shard's JSON"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_shard_cut_short_by_ctrl_c_is_marked_interrupted_and_refused_by_the_merge() {
    let dir = scratch("shard", "interrupted");
    let file = common::one_trip(&dir);
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_crane"))
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--runs",
            "1000000",
            "--shard",
            "1/1",
            "--out",
            "s",
            "--quiet",
        ])
        .current_dir(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let sent = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(sent.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
    let v = read_json(&dir.join("s/shard.json"));
    assert_eq!(v["interrupted"], true);
    let n = v["rows"].as_array().unwrap().len();
    assert!(n > 0 && n < 1_000_000, "{n}");
    refused(&dir, &["s"], &["s/shard.json: shard 1/1 is incomplete (interrupted)"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_shard_is_bad_input_and_conflicts_with_replay() {
    let dir = scratch("shard", "badarg");
    let file = sweep_file();
    for (shard, says) in
        [("0/4", "K = 0 must be in [1, N = 4]"), ("5/4", "K = 5"), ("3", "write it K/N"), ("1/0", "N = 0")]
    {
        let o = crane(&["sweep", &file, "--runs", "4", "--shard", shard, "--out", "x"], &dir);
        assert_eq!(o.status.code(), Some(2), "{shard}");
        assert!(stderr(&o).contains(says), "{shard}: {}", stderr(&o));
    }
    let o = crane(&["sweep", &file, "--shard", "1/2", "--replay", "3"], &dir);
    assert_eq!(o.status.code(), Some(2));
    assert!(!dir.join("x").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
