//! `crane design` end to end: each option moves the written gains the way the law it sets says,
//! a bad value exits 2 naming the option and leaves the output file as it was, and the gains it
//! writes, spliced into `experiments/gantry.toml`, run the gantry's moves.

mod common;
use common::{crane, experiments, scratch};

use std::path::Path;

use crane_control::Gains;
use serde_json::Value as Json;

fn gantry() -> String {
    std::fs::read_to_string(experiments().join("gantry.toml")).unwrap()
}

/// The sections of a TOML file of flat tables: (header line, its key lines); what comes before
/// the first header has an empty header.
fn sections(text: &str) -> Vec<(String, Vec<String>)> {
    let mut out = vec![(String::new(), Vec::new())];
    for line in text.lines() {
        if line.trim_start().starts_with('[') {
            out.push((line.trim().to_string(), Vec::new()));
        } else if let Some(s) = out.last_mut() {
            s.1.push(line.to_string());
        }
    }
    out
}

fn key(line: &str) -> Option<&str> {
    let l = line.trim();
    (!l.starts_with('#')).then(|| l.split_once('=').map(|(k, _)| k.trim())).flatten()
}

/// `file` with the tables of `designed` in place of its own: a designed key replaces the file's,
/// the file's other keys of that table (the method, the limits) stay.
fn splice(file: &str, designed: &str) -> String {
    let new = sections(designed);
    let mut out = String::new();
    for (header, lines) in sections(file) {
        out += &header;
        out.push('\n');
        match new.iter().find(|(h, _)| !h.is_empty() && *h == header) {
            Some((_, keys)) => {
                let set: Vec<&str> = keys.iter().filter_map(|l| key(l)).collect();
                for l in keys.iter().filter(|l| key(l).is_some()) {
                    out += &format!("{l}\n");
                }
                for l in lines.iter().filter(|l| key(l).is_none_or(|k| !set.contains(&k))) {
                    out += &format!("{l}\n");
                }
            }
            None => lines.iter().for_each(|l| out += &format!("{l}\n")),
        }
    }
    out
}

/// `crane design experiments/gantry.toml ARGS --out gains.toml` in `dir`: the gains, as the
/// experiment parser reads them from the gantry file with the design spliced in.
fn designed(dir: &Path, args: &[&str]) -> Gains {
    let file = experiments().join("gantry.toml");
    let mut all = vec!["design", file.to_str().unwrap()];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--out", "gains.toml"]);
    let out = crane(&all, dir);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(dir.join("gains.toml")).unwrap();
    crane_sim::parse(&splice(&gantry(), &text), "gantry.toml", "gantry").unwrap().description.gains
}

#[test]
fn each_design_option_moves_the_gains_its_law_says() {
    let dir = scratch("design", "options");
    let base = designed(&dir, &[]);
    let committed = crane_sim::parse(&gantry(), "gantry.toml", "gantry").unwrap().description.gains;
    assert_eq!(base, committed, "gantry.toml's gains are `crane design`'s");

    // A double pole at -w: k1 = M·w², k2 = 2·M·w − B (continuous time; at w·Ts <= 0.08 the
    // discrete design is within a few per cent of it). Doubling w: k1 x4, k2 about x2.
    let (slow, fast) = (designed(&dir, &["--poles=-4,-4"]), designed(&dir, &["--poles=-8,-8"]));
    for i in 0..3 {
        let (s, f) = (slow.axes[i].feedback, fast.axes[i].feedback);
        assert!(f[0] > s[0] && f[1] > s[1], "axis {i}: {s:?} -> {f:?}");
        assert!((f[0] / s[0] / 4.0 - 1.0).abs() < 0.1, "axis {i}: k1 x{}", f[0] / s[0]);
        if i < 2 {
            // The trolleys' damping is small beside 2·M·w.
            assert!((f[1] / s[1] / 2.0 - 1.0).abs() < 0.1, "axis {i}: k2 x{}", f[1] / s[1]);
        }
        // The poles set the feedback only.
        assert_eq!(slow.swing_gain, base.swing_gain);
    }
    // Faster observer poles: larger observer gains, the same feedback.
    let (os, of) =
        (designed(&dir, &["--observer-poles=-10,-10"]), designed(&dir, &["--observer-poles=-30,-30"]));
    for i in 0..3 {
        let (s, f) = (os.axes[i].observer, of.axes[i].observer);
        assert!(f[0] > s[0] && f[1] > s[1], "axis {i}: {s:?} -> {f:?}");
        assert_eq!(os.axes[i].feedback, base.axes[i].feedback, "axis {i}");
    }
    // LQR: a dearer command gives smaller gains, a dearer position error a larger position gain.
    let lqr = designed(&dir, &["--lqr=1e6,1e4,1e-8"]);
    let dear_u = designed(&dir, &["--lqr=1e6,1e4,1e-7"]);
    let dear_x = designed(&dir, &["--lqr=1e7,1e4,1e-8"]);
    for i in 0..3 {
        let (k, ku, kx) = (lqr.axes[i].feedback, dear_u.axes[i].feedback, dear_x.axes[i].feedback);
        assert!(ku[0] < k[0] && ku[1] < k[1], "axis {i}: {k:?} -> {ku:?}");
        assert!(kx[0] > k[0], "axis {i}: {k:?} -> {kx:?}");
    }
    // (39): k_theta = 2·zeta·sqrt(g·l) on the gantry's rope: twice the damping, twice the gain,
    // and the rope it implies is within the plan's (lifted to 9 m, 10 m at the ends).
    let (z1, z2) = (designed(&dir, &["--swing-damping=0.07"]), designed(&dir, &["--swing-damping=0.14"]));
    assert_eq!(z1, base, "0.07 is the default");
    for k in 0..2 {
        assert!((z2.swing_gain[k] / z1.swing_gain[k] - 2.0).abs() < 1e-12, "{:?}", z2.swing_gain);
        let g = crane_sim::parse(&gantry(), "gantry.toml", "gantry").unwrap().description.crane.gravity;
        let rope = (z1.swing_gain[k] / (2.0 * 0.07)).powi(2) / g;
        assert!((9.0..=10.0).contains(&rope), "a {rope} m rope");
    }
    assert_eq!(z2.axes, base.axes, "the swing damping sets the swing gain only");
}

#[test]
fn a_bad_design_option_exits_2_naming_it_and_leaves_the_output_file_as_it_was() {
    let dir = scratch("design", "bad");
    let file = experiments().join("gantry.toml");
    let file = file.to_str().unwrap();
    std::fs::write(dir.join("gains.toml"), "# keep me\n").unwrap();
    for (arg, names) in [
        ("--poles=1,-1", vec!["--poles", "1"]),
        ("--poles=-1", vec!["--poles", "-1", "2"]),
        ("--poles=nan,-1", vec!["--poles", "NaN"]),
        ("--poles=abc,-1", vec!["--poles", "abc"]),
        ("--observer-poles=0,-1", vec!["--observer-poles", "0"]),
        ("--lqr=1,1,0", vec!["--lqr", "0"]),
        ("--lqr=-1,1,1", vec!["--lqr", "-1"]),
        ("--lqr=1,1", vec!["--lqr", "3"]),
        ("--swing-damping=0", vec!["--swing-damping", "0"]),
        ("--swing-damping=3", vec!["--swing-damping", "3"]),
        ("--swing-damping=inf", vec!["--swing-damping", "inf"]),
        // Poles the sampled loop cannot follow: the design's checks name the file.
        ("--poles=-1000,-1000", vec!["gantry.toml", "spectral radius"]),
    ] {
        let out = crane(&["design", file, arg, "--out", "gains.toml"], &dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{arg}: {err}");
        for n in names {
            assert!(err.to_lowercase().contains(&n.to_lowercase()), "{arg}: `{n}` not in {err}");
        }
        assert!(err.len() < 400 && !err.contains("panicked"), "{arg}: {err}");
        assert!(out.stdout.is_empty(), "{arg}");
    }
    let out = crane(&["design", file, "--poles=-8,-8", "--lqr=1,1,1", "--out", "gains.toml"], &dir);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--poles") && err.contains("--lqr"), "{err}");
    assert_eq!(std::fs::read_to_string(dir.join("gains.toml")).unwrap(), "# keep me\n");
    // An output the design cannot write (under a file): bad input naming both, the file untouched.
    let out = crane(&["design", file, "--out", "gains.toml/x.toml"], &dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("gains.toml/x.toml: gains.toml is a file, not a directory"), "{err}");
    assert_eq!(std::fs::read_to_string(dir.join("gains.toml")).unwrap(), "# keep me\n");
    // A good run replaces it whole, leaving no temporary file beside it.
    let out = crane(&["design", file, "--out", "gains.toml"], &dir);
    assert!(out.status.success());
    let text = std::fs::read_to_string(dir.join("gains.toml")).unwrap();
    assert!(!text.contains("keep me") && text.contains("[controller.l]"), "{text}");
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, ["gains.toml"], "{names:?}");
}

fn run_metrics(dir: &Path, file: &str, out: &str) -> Json {
    let o = crane(&["run", file, "--out", out, "--json"], dir);
    assert!(o.status.success(), "{file}: {}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn designed_gains_spliced_into_the_gantry_run_its_moves_as_the_committed_file_does() {
    let dir = scratch("design", "roundtrip");
    let gains = designed(&dir, &[]);
    let text = std::fs::read_to_string(dir.join("gains.toml")).unwrap();
    // The same name as the committed file, so the metrics' `experiment` is the same too.
    std::fs::create_dir_all(dir.join("spliced")).unwrap();
    let spliced = splice(&gantry(), &text);
    // Each designed key once, in place of the file's own.
    for l in text.lines().filter(|l| key(l).is_some()) {
        assert_eq!(spliced.lines().filter(|s| s.trim() == l.trim()).count(), 1, "{l}");
    }
    assert_eq!(spliced.matches("feedback =").count(), 3, "{spliced}");
    std::fs::write(dir.join("spliced/gantry.toml"), spliced).unwrap();
    let m = run_metrics(&dir, "spliced/gantry.toml", "designed");
    assert_eq!(m["outcome"], "completed");
    assert_eq!(m["moves_arrived"], m["moves_planned"]);
    // Every move arrives within 0.1 % of the travel of the longest move (x and y: of their own
    // travel), measured on the log's true positions, with at most 0.3° of swing.
    let mut rd = csv::Reader::from_path(dir.join("designed/log.csv")).unwrap();
    let h: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<csv::StringRecord> = rd.records().map(Result::unwrap).collect();
    let travel = |c: &str| {
        let i = h.iter().position(|n| n == c).unwrap();
        let v: Vec<f64> = rows.iter().map(|r| r[i].parse().unwrap()).collect();
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    let (tx, ty) = (travel("x"), travel("y"));
    assert!(tx > 10.0 && ty > 1.0, "{tx} m, {ty} m");
    let err = |a: &str| m["final_error_mm"][a].as_f64().unwrap() * 1e-3;
    assert!(err("x") <= 1e-3 * tx && err("y") <= 1e-3 * ty, "{}", m["final_error_mm"]);
    assert!(err("l") <= 1e-3 * tx.max(ty), "{}", m["final_error_mm"]);
    assert!(m["arrival_swing_deg"].as_f64().unwrap() <= 0.3, "{}", m["arrival_swing_deg"]);
    // The design is the committed file's gains, so the run is the committed file's, to the bit.
    let committed = crane_sim::parse(&gantry(), "gantry.toml", "gantry").unwrap().description.gains;
    assert_eq!(gains, committed);
    let g = experiments().join("gantry.toml");
    assert_eq!(m, run_metrics(&dir, g.to_str().unwrap(), "committed"));
}
