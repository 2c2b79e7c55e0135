//! `crane view`: one self-contained HTML page of a run directory (or of a comparison's, its
//! methods side by side on one time line) that works offline: a 3D view of the crane animated
//! from the log, play, speed and a time slider, and linked plots of swing, positions and
//! commands. three.js (r170) and uPlot (1.6.32), both MIT, are vendored under
//! `assets/view/` with their licences and inlined with their licence headers; the page's
//! Content-Security-Policy allows no origin at all, only its own script (by hash) and styles.
//!
//! The log is embedded compactly: per column the values as integers of a quantum (0.01 mm for
//! positions and rope, 1e-5 rad for angles, 1e-3 of the drive's unit for commands, 1 µs for
//! time), delta-coded, so a slowly changing signal costs a few characters a sample. The
//! workspace and the targets come from the run's `scene.json` (written with every run); a
//! directory without one gets the box its paths span and no targets.

use std::path::{Path, PathBuf};

use crane_runtime::output::write_atomic;
use crane_runtime::RunResult;
use crane_sim::experiment::Experiment;
use serde_json::{json, Value as Json};

use crate::Failure;

const TEMPLATE: &str = include_str!("../assets/view/view.html");
const CSS: &str = include_str!("../assets/view/view.css");
const APP: &str = include_str!("../assets/view/view.js");
const THREE: &str = include_str!("../assets/view/three.module.min.js");
const UPLOT: &str = include_str!("../assets/view/uPlot.iife.min.js");
pub(crate) const UPLOT_CSS: &str = include_str!("../assets/view/uPlot.min.css");
const THREE_LICENSE: &str = include_str!("../assets/view/three-LICENSE.txt");
const UPLOT_LICENSE: &str = include_str!("../assets/view/uPlot-LICENSE.txt");

/// The name of the page in a run's directory.
pub const FILE: &str = "view.html";

/// The columns embedded and their quanta; the first six every log has.
const COLUMNS: [(&str, f64); 12] = [
    ("x", 1e-5),
    ("y", 1e-5),
    ("l", 1e-5),
    ("theta_x", 1e-5),
    ("theta_y", 1e-5),
    ("u_x", 1e-3),
    ("u_y", 1e-3),
    ("u_l", 1e-3),
    ("x_ref", 1e-5),
    ("y_ref", 1e-5),
    ("l_ref", 1e-5),
    ("t", 1e-6),
];

/// `scene.json` of a run: what the view needs beyond the log (the workspace, the margin the
/// targets keep, the targets as `[x, y, l]` in plan order).
pub fn scene_json(exp: &Experiment, r: &RunResult) -> Result<Vec<u8>, Failure> {
    let w = exp.description.workspace;
    let doc = json!({
        "experiment": exp.name,
        "method": exp.method_name(),
        "ts_s": exp.description.ts,
        "workspace_m": { "x": [w.x.min, w.x.max], "y": [w.y.min, w.y.max], "l": [w.l.min, w.l.max] },
        "margin_m": exp.description.margin,
        "targets_m": r.moves.iter().map(|m| m.target.to_vec()).collect::<Vec<_>>(),
        "command_unit": exp.description.crane.command_units()[0],
    });
    serde_json::to_vec_pretty(&doc).map_err(|e| Failure::Other(e.to_string()))
}

/// Writes the page of `dir` (a run's directory, or a comparison's: `compare.json` and a
/// directory per method) to `out`; returns the page's size in bytes.
pub fn write(dir: &Path, out: &Path, title: &str) -> Result<usize, Failure> {
    let page = page(dir, title)?;
    write_atomic(out, page.as_bytes()).map_err(|e| Failure::Other(format!("{}: {e}", out.display())))?;
    Ok(page.len())
}

/// `crane view RUN_DIR [--out FILE]`.
pub fn command(dir: &Path, out: Option<PathBuf>) -> Result<(), Failure> {
    let out = out.unwrap_or_else(|| dir.join(FILE));
    crate::outdir::check_file(&out)?;
    let title = dir.canonicalize().ok().and_then(|d| d.file_name().map(|n| n.to_string_lossy().into_owned()));
    let size = write(dir, &out, &title.unwrap_or_else(|| dir.display().to_string()))?;
    crate::outln!("{} written ({:.1} MB)", out.display(), size as f64 / 1e6);
    Ok(())
}

/// The runs of `dir`: itself, or a comparison's method directories in `compare.json`'s order.
fn runs_of(dir: &Path) -> Result<Vec<(String, PathBuf)>, Failure> {
    let bad = |m: String| Failure::BadInput(m);
    if dir.join("log.csv").is_file() {
        let name = std::fs::read(dir.join("metrics.json"))
            .ok()
            .and_then(|b| serde_json::from_slice::<Json>(&b).ok())
            .and_then(|m| m["method"].as_str().map(String::from))
            .unwrap_or_default();
        return Ok(vec![(name, dir.to_path_buf())]);
    }
    let cj = dir.join("compare.json");
    let text = std::fs::read(&cj).map_err(|_| {
        bad(format!(
            "{}: neither a run's directory (log.csv) nor a comparison's (compare.json)",
            dir.display()
        ))
    })?;
    let doc: Json = serde_json::from_slice(&text).map_err(|e| bad(format!("{}: {e}", cj.display())))?;
    let methods: Vec<(String, PathBuf)> = doc
        .as_object()
        .map(|o| {
            o.keys().map(|k| (k.clone(), dir.join(k))).filter(|(_, p)| p.join("log.csv").is_file()).collect()
        })
        .unwrap_or_default();
    if methods.is_empty() {
        return Err(bad(format!("{}: no method directory with a log.csv", cj.display())));
    }
    Ok(methods)
}

/// Integers of `q`, delta-coded; a value that is not finite holds the previous one.
fn delta(values: &[f64], q: f64) -> Vec<i64> {
    let mut last = 0i64;
    let mut held = 0i64;
    values
        .iter()
        .map(|v| {
            let k = if v.is_finite() { (v / q).round() as i64 } else { held };
            held = k;
            let d = k - last;
            last = k;
            d
        })
        .collect()
}

/// One run's embedded data.
fn run_data(method: &str, dir: &Path) -> Result<Json, Failure> {
    let path = dir.join("log.csv");
    let bad = |e: &dyn std::fmt::Display| Failure::BadInput(format!("{}: {e}", path.display()));
    let mut rd = csv::Reader::from_path(&path).map_err(|e| bad(&e))?;
    let header: Vec<String> = rd.headers().map_err(|e| bad(&e))?.iter().map(String::from).collect();
    let find = |n: &str| header.iter().position(|h| h == n);
    for need in ["t", "x", "y", "l", "theta_x", "theta_y"] {
        if find(need).is_none() {
            return Err(bad(&format!("no `{need}` column")));
        }
    }
    let present: Vec<(&str, f64, usize)> =
        COLUMNS.iter().filter_map(|&(n, q)| find(n).map(|j| (n, q, j))).collect();
    let zone = find("zone");
    let mut values: Vec<Vec<f64>> = vec![Vec::new(); present.len()];
    let mut zones: Vec<(usize, String)> = Vec::new();
    for (i, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| bad(&e))?;
        for (v, &(_, _, j)) in values.iter_mut().zip(&present) {
            v.push(rec.get(j).and_then(|s| s.parse::<f64>().ok()).unwrap_or(f64::NAN));
        }
        if let Some(z) = zone.and_then(|j| rec.get(j)) {
            if zones.last().is_none_or(|(_, last)| last != z) {
                zones.push((i, z.to_string()));
            }
        }
    }
    if values[0].is_empty() {
        return Err(bad(&"no samples"));
    }
    let mut cols = serde_json::Map::new();
    let mut t = Json::Null;
    for ((name, q, _), v) in present.iter().zip(&values) {
        let c = json!({ "q": q, "d": delta(v, *q) });
        if *name == "t" {
            t = c;
        } else {
            cols.insert(name.to_string(), c);
        }
    }
    let mut events = Vec::new();
    if let Ok(mut rd) = csv::Reader::from_path(dir.join("events.csv")) {
        for rec in rd.records().flatten() {
            let t: f64 = rec.get(0).and_then(|s| s.parse().ok()).unwrap_or(f64::NAN);
            events.push(json!([t, rec.get(1).unwrap_or(""), rec.get(2).unwrap_or("")]));
        }
    }
    let metrics = std::fs::read(dir.join("metrics.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<Json>(&b).ok())
        .map(|m| json!({ "outcome": m["outcome"], "max_swing_deg": m["max_swing_deg"], "residual_swing_deg": m["residual_swing_deg"] }))
        .unwrap_or(Json::Null);
    Ok(json!({
        "method": method,
        "t": t,
        "cols": cols,
        "zones": zones.into_iter().map(|(i, z)| json!([i, z])).collect::<Vec<_>>(),
        "events": events,
        "metrics": metrics,
    }))
}

/// three.js's ES module as a classic script: its `export{a as B,…}` becomes the object `THREE`
/// (the module has no imports), so the page needs one inline script and no module loader.
fn three_classic() -> Result<String, Failure> {
    let broken = || Failure::Other("the vendored three.module.min.js has no final export list".into());
    let at = THREE.rfind("export{").ok_or_else(broken)?;
    let list = THREE[at + "export{".len()..].trim_end().strip_suffix("};").ok_or_else(broken)?;
    let mut fields = Vec::new();
    for item in list.split(',') {
        let (local, exported) = item.split_once(" as ").unwrap_or((item, item));
        fields.push(format!("{}:{}", exported.trim(), local.trim()));
    }
    Ok(format!("const THREE=(()=>{{{}\nreturn{{{}}};}})();", &THREE[..at], fields.join(",")))
}

fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// uPlot with its licence header (for `crane serve`'s page).
pub(crate) fn uplot_script() -> String {
    format!("/*! uPlot 1.6.32, https://github.com/leeoniya/uPlot\n{UPLOT_LICENSE}*/\n{UPLOT}")
}

/// three.js as one classic script with its licence header (for `crane serve`'s page).
pub(crate) fn three_script() -> Result<String, Failure> {
    Ok(format!("/*! three.js r170, https://threejs.org\n{THREE_LICENSE}*/\n{}", three_classic()?))
}

/// The page of `dir`.
fn page(dir: &Path, title: &str) -> Result<String, Failure> {
    let runs = runs_of(dir)?;
    let data: Vec<Json> = runs.iter().map(|(m, d)| run_data(m, d)).collect::<Result<_, _>>()?;
    let scene = std::fs::read(runs[0].1.join("scene.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<Json>(&b).ok());
    let scene_js = scene.as_ref().map(|s| {
        let w = &s["workspace_m"];
        json!({ "workspace": { "x": w["x"], "y": w["y"], "l": w["l"] }, "targets": s["targets_m"] })
    });
    let unit = scene.as_ref().and_then(|s| s["command_unit"].as_str().map(String::from)).unwrap_or_default();
    let methods: Vec<&str> = runs.iter().map(|(m, _)| m.as_str()).filter(|m| !m.is_empty()).collect();
    let full_title =
        if methods.is_empty() { title.to_string() } else { format!("{title}: {}", methods.join(", ")) };
    let doc = json!({
        "title": full_title,
        "kind": if runs.len() > 1 || !dir.join("log.csv").is_file() { "compare" } else { "run" },
        "scene": scene_js,
        "command_unit": unit,
        "runs": data,
    });
    // `</` never ends the data block early (JSON allows `<\/` in its strings).
    let data = serde_json::to_string(&doc).map_err(|e| Failure::Other(e.to_string()))?.replace("</", "<\\/");
    let script = format!(
        "/*! uPlot 1.6.32, https://github.com/leeoniya/uPlot\n{UPLOT_LICENSE}*/\n{UPLOT}\n\
         /*! three.js r170, https://threejs.org\n{THREE_LICENSE}*/\n{}\n{APP}",
        three_classic()?
    );
    if script.contains("</script") {
        return Err(Failure::Other("a vendored script holds `</script`".into()));
    }
    use sha2::Digest as _;
    let hash = base64(&sha2::Sha256::digest(script.as_bytes()));
    // No origin at all: the one inline script by its hash, inline styles (uPlot sets them), the
    // canvas's own images; no fetch, no frame, no form, no base.
    let csp = format!(
        "default-src 'none'; script-src 'sha256-{hash}'; style-src 'unsafe-inline'; img-src data: blob:; \
         base-uri 'none'; form-action 'none'"
    );
    let html_escape =
        |s: &str| s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;");
    // The data last: nothing is substituted inside the log's text.
    Ok(TEMPLATE
        .replace("{{CSP}}", &csp)
        .replace("{{VERSION}}", env!("CARGO_PKG_VERSION"))
        .replace("{{TITLE}}", &html_escape(&full_title))
        .replace("{{UPLOT_CSS}}", UPLOT_CSS)
        .replace("{{VIEW_CSS}}", CSS)
        .replace("{{SCRIPT}}", &script)
        .replace("{{DATA}}", &data))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delta_coding_round_trips_to_the_quantum() {
        let v = [0.1234567, 0.1234612, f64::NAN, -0.5];
        let d = delta(&v, 1e-5);
        let mut acc = 0i64;
        let back: Vec<f64> = d
            .iter()
            .map(|k| {
                acc += k;
                acc as f64 * 1e-5
            })
            .collect();
        assert!((back[0] - v[0]).abs() <= 0.5e-5 && (back[1] - v[1]).abs() <= 0.5e-5);
        assert_eq!(back[2], back[1], "a NaN holds the previous value");
        assert!((back[3] + 0.5).abs() < 1e-12);
    }

    #[test]
    fn base64_is_the_standard_alphabet_with_padding() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn three_becomes_one_classic_script_exporting_its_classes() {
        let Ok(s) = three_classic() else { panic!("no export list") };
        assert!(s.starts_with("const THREE=(()=>{") && s.ends_with("};})();"));
        for name in ["WebGLRenderer:", "BoxGeometry:", "PerspectiveCamera:", "REVISION:"] {
            assert!(s.contains(name), "{name}");
        }
        assert!(!s.contains("export{"));
    }
}
