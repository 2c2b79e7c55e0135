//! `crane identify` end to end: a log from `crane run experiments/identify.toml`, the fragment it
//! writes read back by the experiment parser, and the exit codes of logs it cannot use.

mod common;

use std::path::Path;

use common::{crane, experiments, scratch};

const OPEN_LOOP: &str = "\n[open_loop]\nschedule = [[0.0, 0.0, 0.0, 0.0]]\n";

fn text(out: &std::process::Output) -> (String, String) {
    (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// `crane run` of `experiment` into `dir/run`; returns the log's path relative to `dir`.
fn run_log(dir: &Path, experiment: &Path) -> &'static str {
    let out = crane(&["run", experiment.to_str().unwrap(), "--out", "run"], dir);
    assert_eq!(out.status.code(), Some(0), "{:?}", text(&out));
    "run/log.csv"
}

#[test]
fn identify_writes_a_fragment_the_experiment_parser_reads_and_a_figure() {
    let dir = scratch("identify", "roundtrip");
    let log = run_log(&dir, &experiments().join("identify.toml"));
    let out = crane(&["identify", log, "--out", "crane.toml", "--figure", "fit.png"], &dir);
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(stdout.contains("load_mass") && stdout.contains("axis l:"), "{stdout}");
    let fragment = std::fs::read_to_string(dir.join("crane.toml")).unwrap();
    let exp = crane_sim::parse(&format!("{fragment}{OPEN_LOOP}"), "crane.toml", "crane").unwrap();
    // The simulated crane is Table 1's.
    let (got, truth) = (exp.description.crane, crane_model::CraneParams::default());
    assert!((got.load_mass / truth.load_mass - 1.0).abs() < 0.03, "{}", got.load_mass);
    for a in crane_model::Axis::ALL {
        let (g, t) = (got.axis(a), truth.axis(a));
        for (x, y) in [(g.inertia, t.inertia), (g.damping, t.damping)] {
            assert!((x / y - 1.0).abs() < 0.03, "{a:?}: {x} for {y}");
        }
        for (x, y) in [(g.coulomb_pos, t.coulomb_pos), (g.coulomb_neg, t.coulomb_neg)] {
            assert!((x / y - 1.0).abs() < 0.10, "{a:?}: {x} for {y}");
        }
        assert_eq!(
            (g.gear_ratio, g.pulley_radius, g.voltage_gain),
            (t.gear_ratio, t.pulley_radius, t.voltage_gain)
        );
    }
    let png = std::fs::read(dir.join("fit.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"), "not a PNG");

    // JSON only on stdout; the fragment as the prior of another fit.
    let out = crane(
        &["identify", log, "--crane", "crane.toml", "--json", "--out", "again.toml", "--figure", "again.png"],
        &dir,
    );
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["ok"], true);
    assert_eq!(v["given"], "crane.toml");
    assert_eq!(v["axes"].as_array().unwrap().len(), 3);
    assert!(v["axes"][0]["fit"]["inertia"]["ci95"].as_f64().unwrap() > 0.0);
    assert!(dir.join("again.toml").exists() && dir.join("again.png").exists());
}

#[test]
fn a_bad_log_exits_2_naming_the_file_line_and_column_and_writes_nothing() {
    let dir = scratch("identify", "bad");
    let mut csv = String::from("t,u_x,v_y,u_l,x,y,l\n");
    for k in 0..100 {
        csv += &format!("{},1,0,0,0.1,0.2,0.3\n", k as f64 * 0.01);
    }
    std::fs::write(dir.join("bad.csv"), &csv).unwrap();
    let out = crane(&["identify", "bad.csv", "--out", "crane.toml", "--figure", "fit.png"], &dir);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("bad.csv:1") && stderr.contains("`u_y`"), "{stderr}");
    std::fs::write(
        dir.join("nan.csv"),
        csv.replace("v_y", "u_y").replacen("0.05,1,0,0,0.1", "0.05,1,0,0,NaN", 1),
    )
    .unwrap();
    let out = crane(&["identify", "nan.csv", "--out", "crane.toml", "--figure", "fit.png"], &dir);
    let (_, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("nan.csv:7") && stderr.contains("`x`"), "{stderr}");
    let out = crane(&["identify", "missing.csv"], &dir);
    assert_eq!(out.status.code(), Some(2));
    assert!(!dir.join("crane.toml").exists() && !dir.join("fit.png").exists() && !dir.join("out").exists());
}

#[test]
fn an_axis_the_data_cannot_identify_exits_2_and_partial_writes_the_others() {
    let dir = scratch("identify", "partial");
    // The shipped excitation with no voltage on y.
    let src = std::fs::read_to_string(experiments().join("identify.toml")).unwrap();
    let still: String = src
        .lines()
        .map(|l| match l.trim().strip_prefix('[').and_then(|r| r.strip_suffix("],")) {
            Some(row) if row.split(',').count() == 4 => {
                let mut v: Vec<&str> = row.split(',').map(str::trim).collect();
                v[2] = "0";
                format!("  [{}],\n", v.join(", "))
            }
            _ => format!("{l}\n"),
        })
        .collect();
    std::fs::write(dir.join("still.toml"), still).unwrap();
    let log = run_log(&dir, &dir.join("still.toml"));
    let out = crane(&["identify", log, "--out", "crane.toml", "--figure", "fit.png"], &dir);
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(2), "{stdout}\n{stderr}");
    assert!(stderr.contains("axis y: no excitation"), "{stderr}");
    assert!(stdout.contains("axis y: NOT IDENTIFIED"), "{stdout}");
    assert!(!dir.join("crane.toml").exists());
    let out = crane(&["identify", log, "--partial", "--out", "crane.toml", "--figure", "fit.png"], &dir);
    assert_eq!(out.status.code(), Some(3), "{:?}", text(&out));
    let fragment = std::fs::read_to_string(dir.join("crane.toml")).unwrap();
    assert!(fragment.contains("NOT IDENTIFIED"), "{fragment}");
    crane_sim::parse(&format!("{fragment}{OPEN_LOOP}"), "crane.toml", "crane").unwrap();
}

/// `log` (this project's CSV) as another tool writes it: a UTF-8 byte-order mark, CRLF line ends,
/// `t` first and the other columns in another order, columns `identify` does not know, and the
/// data rows `keep` says.
fn foreign(log: &str, keep: impl Fn(usize, &[&str], &[&str]) -> bool) -> Vec<u8> {
    let mut lines = log.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let order =
        ["t", "l_meas", "theta_y_meas", "u_l", "x_meas", "u_x", "theta_x_meas", "y_meas", "u_y", "zone"];
    let idx: Vec<usize> = order.iter().map(|c| header.iter().position(|h| h == c).unwrap()).collect();
    let mut out = b"\xEF\xBB\xBF".to_vec();
    out.extend(format!("{},operator,ambient_C\r\n", order.join(",")).bytes());
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    for (k, row) in rows.iter().enumerate() {
        if k == 0 || keep(k, row, &rows[k - 1]) {
            let fields: Vec<&str> = idx.iter().map(|&i| row[i]).collect();
            out.extend(format!("{},op 1,21.5\r\n", fields.join(",")).bytes());
        }
    }
    out
}

/// `crane identify FILE --json` in `dir`, with the report's figures by name: `load_mass` and
/// each axis's four estimates, each (value, ci95).
fn fit(dir: &Path, file: &str) -> Vec<(String, f64, f64)> {
    let out =
        crane(&["identify", file, "--json", "--out", &format!("{file}.toml"), "--figure", "f.png"], dir);
    let (stdout, stderr) = text(&out);
    assert_eq!(out.status.code(), Some(0), "{file}: {stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["warnings"].as_array().map(Vec::len), Some(0), "{file}: {}", v["warnings"]);
    let mut got = vec![("load_mass".to_string(), &v["load_mass"])];
    for a in v["axes"].as_array().unwrap() {
        for k in ["inertia", "damping", "coulomb_pos", "coulomb_neg"] {
            got.push((format!("{} {k}", a["axis"].as_str().unwrap()), &a["fit"][k]));
        }
    }
    got.into_iter().map(|(n, e)| (n, e["value"].as_f64().unwrap(), e["ci95"].as_f64().unwrap())).collect()
}

#[test]
fn a_log_rewritten_by_another_tool_fits_the_same_crane() {
    let dir = scratch("identify", "foreign");
    let log = run_log(&dir, &experiments().join("identify.toml"));
    let text_log = std::fs::read_to_string(dir.join(log)).unwrap();
    let reference = fit(&dir, log);
    assert_eq!(reference.len(), 13);
    // BOM, CRLF, reordered and unknown columns: the same numbers, to the bit.
    std::fs::write(dir.join("excel.csv"), foreign(&text_log, |_, _, _| true)).unwrap();
    assert_eq!(fit(&dir, "excel.csv"), reference);
    // Uneven sampling: a logger that misses every 7th sample where the voltages did not change
    // (so the rows kept still say which voltage was held when). The data lose nothing the model
    // needs; only the window integrals' grid changes. The same crane within 1 % (J_e, B_e, m) and
    // 2 % (Coulomb friction): a third and a fifth of what the fit is held to against the
    // simulated crane (the first test here).
    let u: Vec<usize> = ["u_x", "u_y", "u_l"]
        .iter()
        .map(|c| text_log.lines().next().unwrap().split(',').position(|h| h == *c).unwrap())
        .collect();
    let held = |k: usize, row: &[&str], prev: &[&str]| k % 7 != 6 || u.iter().any(|&i| row[i] != prev[i]);
    let uneven = foreign(&text_log, held);
    let kept = uneven.split(|b| *b == b'\n').count() - 2;
    let all = text_log.lines().count() - 1;
    assert!(kept < all - all / 10, "{kept} of {all} rows kept");
    std::fs::write(dir.join("uneven.csv"), uneven).unwrap();
    for ((name, got, ci), (_, want, _)) in fit(&dir, "uneven.csv").iter().zip(&reference) {
        let tol = if name.contains("coulomb") { 0.02 } else { 0.01 };
        assert!((got / want - 1.0).abs() < tol, "{name}: {got} for {want}");
        assert!(*ci > 0.0 && ci / got < 0.05, "{name}: ±{ci}");
    }
}

#[test]
fn a_log_identify_cannot_read_exits_2_saying_why_at_its_line() {
    let dir = scratch("identify", "unreadable");
    let log = run_log(&dir, &experiments().join("identify.toml"));
    let text_log = std::fs::read_to_string(dir.join(log)).unwrap();
    let mut units = text_log.lines().map(|l| format!("{l}\n")).collect::<Vec<_>>();
    let unit_row: Vec<&str> = units[0].trim().split(',').map(|c| if c == "t" { "s" } else { "-" }).collect();
    units.insert(1, format!("{}\n", unit_row.join(",")));
    let mut repeated: Vec<String> = text_log.lines().map(|l| format!("{l}\n")).collect();
    repeated[101] = repeated[100].clone();
    for (name, body, want) in [
        // A spreadsheet in a locale with a decimal comma.
        ("semicolons.csv", text_log.replace(',', ";"), ["semicolons.csv:1", "comma-separated"]),
        ("tabs.csv", text_log.replace(',', "\t"), ["tabs.csv:1", "comma-separated"]),
        // A row of units under the header.
        ("units.csv", units.concat(), ["units.csv:2", "`t`"]),
        // A logger that wrote one sample twice.
        ("repeated.csv", repeated.concat(), ["repeated.csv:102", "does not increase"]),
    ] {
        std::fs::write(dir.join(name), body).unwrap();
        let out = crane(&["identify", name, "--out", "crane.toml", "--figure", "fit.png"], &dir);
        let (stdout, stderr) = text(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
        for w in want {
            assert!(stderr.contains(w), "{name}: `{w}` not in {stderr}");
        }
        assert!(stdout.is_empty() && !stderr.contains("panicked"), "{name}");
        assert!(!dir.join("crane.toml").exists() && !dir.join("fit.png").exists(), "{name}");
    }
}

#[test]
fn a_bad_value_is_reported_on_the_line_an_editor_shows() {
    let dir = scratch("identify", "lines");
    // 200 data rows; the value on editor line `bad` (the header is line 1) is not a number.
    let lines = |bad: usize, blank_at: Option<usize>| -> Vec<String> {
        let mut v = vec!["t,u_x,u_y,u_l,x,y,l".to_string()];
        for k in 0..200 {
            v.push(format!("{},1,2,3,0.1,0.2,0.3", k as f64 * 0.01));
        }
        if let Some(b) = blank_at {
            v.insert(b - 1, String::new());
        }
        v[bad - 1] = v[bad - 1].replacen(",0.1,", ",abc,", 1);
        v
    };
    for (name, bom, end, blank_at) in [
        ("unix.csv", false, "\n", None),
        ("windows.csv", true, "\r\n", None),
        ("windows-blank.csv", true, "\r\n", Some(40)),
        ("mac.csv", false, "\r", None),
        ("unix-blank.csv", false, "\n", Some(3)),
    ] {
        for bad in [2, 3, 101, 150].into_iter().filter(|&b| blank_at.is_none_or(|at| b > at)) {
            let mut bytes = if bom { b"\xEF\xBB\xBF".to_vec() } else { Vec::new() };
            bytes.extend((lines(bad, blank_at).join(end) + end).bytes());
            std::fs::write(dir.join(name), &bytes).unwrap();
            let out = crane(&["identify", name, "--out", "crane.toml", "--figure", "fit.png"], &dir);
            let (_, stderr) = text(&out);
            assert_eq!(out.status.code(), Some(2), "{name}: {stderr}");
            assert!(stderr.contains(&format!("{name}:{bad}: column `x`")), "{name} line {bad}: {stderr}");
        }
    }
}
