//! The paper's figures (section 6.2) as PNG: Fig. 8 trajectories, Fig. 9 voltages, Fig. 10 swing
//! observer, Fig. 11 swing angles, Fig. 12 original vs modified reference, Fig. 13 tracking
//! errors. Degrees and millimetres here, at the edge; SI everywhere else.

use std::path::{Path, PathBuf};

use crane_sim::run::{RunResult, Sample};
use plotters::prelude::*;
use plotters::style::FontStyle;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const SIZE: (u32, u32) = (1400, 1000);
const COLORS: [RGBColor; 4] =
    [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44), RGBColor(120, 120, 120)];

/// Registers the bundled font once (plotters draws text with it; no system fonts needed).
pub fn init_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// One curve.
pub struct Curve<'a> {
    label: &'a str,
    points: Vec<(f64, f64)>,
    dashed: bool,
}

fn curve<'a>(label: &'a str, samples: &[&Sample], f: impl Fn(&Sample) -> f64) -> Curve<'a> {
    Curve { label, points: samples.iter().map(|s| (s.t, f(s))).collect(), dashed: false }
}

fn dashed(mut c: Curve<'_>) -> Curve<'_> {
    c.dashed = true;
    c
}

/// One panel: title, axis labels, curves; `y_range` fixed or from the data.
pub struct Panel<'a> {
    title: String,
    y_label: &'a str,
    curves: Vec<Curve<'a>>,
    y_range: Option<(f64, f64)>,
}

fn panel<'a>(title: impl Into<String>, y_label: &'a str, curves: Vec<Curve<'a>>) -> Panel<'a> {
    Panel { title: title.into(), y_label, curves, y_range: None }
}

fn range(panels: &[&Panel]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for p in panels {
        for c in &p.curves {
            for &(_, y) in &c.points {
                if y.is_finite() {
                    lo = lo.min(y);
                    hi = hi.max(y);
                }
            }
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-9 + 1e-3 * hi.abs().max(lo.abs()));
    (lo - pad, hi + pad)
}

/// Draws panels on a `rows × cols` grid into `path` (through a temporary file and a rename).
pub fn figure(path: &Path, title: &str, rows: usize, cols: usize, panels: &[Panel]) -> Result<(), String> {
    png_atomic(path, |tmp| draw(tmp, title, rows, cols, panels))
}

/// Draws a PNG to a temporary file beside `path` (its name ends in `.png`, so the encoder picks
/// PNG) and renames it into place; on failure nothing is left behind.
fn png_atomic(path: &Path, draw: impl FnOnce(&Path) -> Result<(), String>) -> Result<(), String> {
    init_fonts();
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp: PathBuf = dir.join(format!(".{name}.{}.tmp.png", std::process::id()));
    let result =
        draw(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(|e| format!("{}: {e}", path.display())));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

fn draw(path: &Path, title: &str, rows: usize, cols: usize, panels: &[Panel]) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| format!("{}: {x}", path.display());
    let root = BitMapBackend::new(path, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, ("sans-serif", 26)).map_err(|x| e(&x))?;
    let areas = root.split_evenly((rows, cols));
    for (area, p) in areas.iter().zip(panels) {
        let (t0, t1) = p
            .curves
            .iter()
            .flat_map(|c| c.points.first().into_iter().chain(c.points.last()))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(t, _)| (a.min(t), b.max(t)));
        let (t0, t1) = if t0 < t1 { (t0, t1) } else { (0.0, 1.0) };
        let (y0, y1) = p.y_range.unwrap_or_else(|| range(&[p]));
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(75)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(p.y_label)
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|x| e(&x))?;
        for (i, c) in p.curves.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let style = ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: 1 };
            let series = if c.dashed {
                // Dashed: draw every other short run of points.
                let pts: Vec<(f64, f64)> = c.points.clone();
                chart
                    .draw_series(pts.chunks(12).step_by(2).map(|seg| PathElement::new(seg.to_vec(), style)))
                    .map_err(|x| e(&x))?
            } else {
                chart.draw_series(LineSeries::new(c.points.iter().copied(), style)).map_err(|x| e(&x))?
            };
            series.label(c.label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font(("sans-serif", 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

fn window(r: &RunResult, t0: f64, t1: f64) -> Vec<&Sample> {
    r.samples.iter().filter(|s| s.t >= t0 - 1e-9 && s.t <= t1 + 1e-9).collect()
}

fn all(r: &RunResult) -> Vec<&Sample> {
    r.samples.iter().collect()
}

/// Time window of move `index` and its dwell, or the whole run.
fn move_window(r: &RunResult, index: usize) -> (f64, f64) {
    let end = r.samples.last().map(|s| s.t).unwrap_or(0.0);
    match (r.moves.get(index), r.moves.get(index + 1)) {
        (Some(m), Some(n)) => (m.start, n.start),
        (Some(m), None) => (m.start, end),
        _ => (0.0, end),
    }
}

const MM: f64 = 1e3;

/// Writes the figures of one closed-loop run into `dir`; returns their paths.
pub fn run_figures(dir: &Path, name: &str, r: &RunResult) -> Result<Vec<PathBuf>, String> {
    let s = all(r);
    let mut out = Vec::new();
    let p = dir.join("fig08_trajectories.png");
    figure(
        &p,
        &format!("{name}: actual and reference trajectories (Fig. 8)"),
        3,
        1,
        &[
            panel(
                "travelling",
                "x [m]",
                vec![curve("x", &s, |s| s.state.q[0]), dashed(curve("x_ref", &s, |s| s.reference[0][0]))],
            ),
            panel(
                "traversing",
                "y [m]",
                vec![curve("y", &s, |s| s.state.q[1]), dashed(curve("y_ref", &s, |s| s.reference[1][0]))],
            ),
            panel(
                "hoisting",
                "l [m]",
                vec![curve("l", &s, |s| s.state.q[2]), dashed(curve("l_ref", &s, |s| s.reference[2][0]))],
            ),
        ],
    )?;
    out.push(p);
    let p = dir.join("fig09_voltages.png");
    let limit = 24.0;
    figure(
        &p,
        &format!("{name}: control input voltages (Fig. 9)"),
        1,
        1,
        &[Panel {
            y_range: Some((-limit * 1.08, limit * 1.08)),
            ..panel(
                "motor voltages, limits ±24 V",
                "u [V]",
                vec![
                    curve("u_x", &s, |s| s.volts[0]),
                    curve("u_y", &s, |s| s.volts[1]),
                    curve("u_l", &s, |s| s.volts[2]),
                ],
            )
        }],
    )?;
    out.push(p);
    let (t0, t1) = move_window(r, 0);
    let w = window(r, t0, t1);
    let p = dir.join("fig10_swing_observer.png");
    figure(
        &p,
        &format!("{name}: swing observer, first move (Fig. 10)"),
        2,
        1,
        &[
            panel(
                "estimation error θ̂ − θ",
                "error [deg]",
                vec![
                    curve("θx", &w, |s| (s.swing_estimate[0][0] - s.state.q[3]).to_degrees()),
                    curve("θy", &w, |s| (s.swing_estimate[1][0] - s.state.q[4]).to_degrees()),
                ],
            ),
            panel(
                "swing rates: estimate and true",
                "rate [deg/s]",
                vec![
                    curve("θ̇x estimate", &w, |s| s.swing_estimate[0][1].to_degrees()),
                    curve("θ̇y estimate", &w, |s| s.swing_estimate[1][1].to_degrees()),
                    dashed(curve("θ̇x true", &w, |s| s.state.v[3].to_degrees())),
                ],
            ),
        ],
    )?;
    out.push(p);
    let p = dir.join("fig11_swing.png");
    figure(&p, &format!("{name}: load swing (Fig. 11)"), 1, 1, &[swing_panel("swing angles", &s)])?;
    out.push(p);
    let idx = if r.moves.len() >= 5 { 4 } else { 0 };
    let (t0, t1) = move_window(r, idx);
    let w = window(r, t0, t1);
    let p = dir.join("fig12_reference.png");
    let mut panels = Vec::new();
    for (i, axis) in ["x", "y"].iter().enumerate() {
        panels.push(panel(
            format!("{axis}: position"),
            "position [m]",
            vec![
                curve("original", &w, move |s| s.nominal[i][0]),
                dashed(curve("modified", &w, move |s| s.reference[i][0])),
            ],
        ));
        panels.push(panel(
            format!("{axis}: velocity"),
            "velocity [m/s]",
            vec![
                curve("original", &w, move |s| s.nominal[i][1]),
                dashed(curve("modified", &w, move |s| s.reference[i][1])),
            ],
        ));
        panels.push(panel(
            format!("{axis}: acceleration"),
            "acceleration [m/s²]",
            vec![
                curve("original", &w, move |s| s.nominal[i][2]),
                curve("modified u_c", &w, move |s| s.command[i]),
            ],
        ));
    }
    figure(
        &p,
        &format!("{name}: original and modified reference, move {} (Fig. 12)", idx + 1),
        2,
        3,
        &panels,
    )?;
    out.push(p);
    let p = dir.join("fig13_tracking_error.png");
    figure(
        &p,
        &format!("{name}: trajectory tracking error (Fig. 13)"),
        1,
        1,
        &[error_panel("x_ref − x", &s)],
    )?;
    out.push(p);
    Ok(out)
}

fn swing_panel<'a>(title: &str, s: &[&Sample]) -> Panel<'a> {
    panel(
        title.to_string(),
        "swing [deg]",
        vec![curve("θx", s, |s| s.state.q[3].to_degrees()), curve("θy", s, |s| s.state.q[4].to_degrees())],
    )
}

fn error_panel<'a>(title: &str, s: &[&Sample]) -> Panel<'a> {
    panel(
        title.to_string(),
        "error [mm]",
        vec![
            curve("x", s, |s| (s.reference[0][0] - s.state.q[0]) * MM),
            curve("y", s, |s| (s.reference[1][0] - s.state.q[1]) * MM),
            curve("l", s, |s| (s.reference[2][0] - s.state.q[2]) * MM),
        ],
    )
}

/// Fig. 11 and Fig. 13 with the three scenarios on one figure each.
pub fn compare_figures(dir: &Path, name: &str, runs: &[(&str, &RunResult)]) -> Result<Vec<PathBuf>, String> {
    let samples: Vec<Vec<&Sample>> = runs.iter().map(|(_, r)| all(r)).collect();
    let mut swing: Vec<Panel> =
        runs.iter().zip(&samples).map(|((n, _), s)| swing_panel(&format!("Scenario {n}"), s)).collect();
    let common = range(&swing.iter().collect::<Vec<_>>());
    for p in &mut swing {
        p.y_range = Some(common);
    }
    let p1 = dir.join("fig11_swing_compare.png");
    figure(&p1, &format!("{name}: load swing under Scenarios I, II, III (Fig. 11)"), runs.len(), 1, &swing)?;
    // Each scenario on its own scale: with feedforward the errors are a hundred times smaller.
    let err: Vec<Panel> = runs
        .iter()
        .zip(&samples)
        .map(|((n, _), s)| error_panel(&format!("Scenario {n} (own scale)"), s))
        .collect();
    let p2 = dir.join("fig13_tracking_error_compare.png");
    figure(
        &p2,
        &format!("{name}: tracking error under Scenarios I, II, III (Fig. 13)"),
        runs.len(),
        1,
        &err,
    )?;
    Ok(vec![p1, p2])
}

/// A histogram of `values` with `bins` bins, `x_label` with units.
pub fn histogram(path: &Path, title: &str, x_label: &str, values: &[f64], bins: usize) -> Result<(), String> {
    png_atomic(path, |tmp| draw_histogram(tmp, title, x_label, values, bins))
}

fn draw_histogram(
    path: &Path,
    title: &str,
    x_label: &str,
    values: &[f64],
    bins: usize,
) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| format!("{}: {x}", path.display());
    let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let lo = finite.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = finite.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 0.5, lo + 0.5)
    } else {
        (0.0, 1.0)
    };
    let width = (hi - lo) / bins as f64;
    let mut counts = vec![0usize; bins];
    for v in &finite {
        let b = (((v - lo) / width) as usize).min(bins - 1);
        counts[b] += 1;
    }
    let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
    let root = BitMapBackend::new(path, (1000, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(lo..hi, 0.0..top)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("runs")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|x| e(&x))?;
    let fill = COLORS[0].filled();
    chart
        .draw_series(counts.iter().enumerate().map(|(i, c)| {
            let x0 = lo + i as f64 * width;
            Rectangle::new([(x0, 0.0), (x0 + width * 0.95, *c as f64)], fill)
        }))
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
}
