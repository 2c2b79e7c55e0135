//! The paper's figures (section 6.2) as PNG: Fig. 8 trajectories, Fig. 9 voltages, Fig. 10 swing
//! observer, Fig. 11 swing angles, Fig. 12 original vs modified reference, Fig. 13 tracking
//! errors. Degrees and millimetres here, at the edge; SI everywhere else.

use std::path::{Path, PathBuf};

use crane_control::signals::Value;
use crane_runtime::observe::Log;
use crane_runtime::RunResult;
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

/// The samples of a run (or a window of it) and the columns they are read from, by name.
#[derive(Clone, Copy)]
struct View<'a> {
    log: &'a Log,
    rows: (usize, usize),
}

impl<'a> View<'a> {
    fn all(log: &'a Log) -> Self {
        View { log, rows: (0, log.rows()) }
    }
    /// Rows with `t0 ≤ t ≤ t1`.
    fn window(log: &'a Log, t0: f64, t1: f64) -> Self {
        let t = log.real("t").unwrap_or_default();
        let a = t.iter().position(|&x| x >= t0 - 1e-9).unwrap_or(t.len());
        let b = t.iter().rposition(|&x| x <= t1 + 1e-9).map_or(a, |i| i + 1);
        View { log, rows: (a, b.max(a)) }
    }
    /// `(t, f(columns))` for every row, `None` when a column is missing (a method without it).
    fn points(&self, names: &[&str], f: impl Fn(&[f64]) -> f64) -> Option<Vec<(f64, f64)>> {
        let cols: Option<Vec<usize>> = names.iter().map(|n| self.log.index(n)).collect();
        let cols = cols?;
        let t = self.log.index("t")?;
        let num = |v: Value| match v {
            Value::Real(x) => x,
            Value::Int(n) => n as f64,
            Value::Text(_) => f64::NAN,
        };
        let mut vals = vec![0.0; cols.len()];
        Some(
            (self.rows.0..self.rows.1)
                .map(|i| {
                    let row = self.log.row(i);
                    for (v, &j) in vals.iter_mut().zip(&cols) {
                        *v = num(row[j]);
                    }
                    (num(row[t]), f(&vals))
                })
                .collect(),
        )
    }
}

/// A curve of `f` over `columns`, or nothing when the run has no such column.
fn curve<'a>(label: &'a str, v: &View, columns: &[&str], f: impl Fn(&[f64]) -> f64) -> Option<Curve<'a>> {
    v.points(columns, f).map(|points| Curve { label, points, dashed: false })
}

/// The column itself.
fn col<'a>(label: &'a str, v: &View, column: &str) -> Option<Curve<'a>> {
    curve(label, v, &[column], |x| x[0])
}

fn dashed(c: Option<Curve<'_>>) -> Option<Curve<'_>> {
    c.map(|mut c| {
        c.dashed = true;
        c
    })
}

/// One panel: title, axis labels, curves; `y_range` fixed or from the data.
pub struct Panel<'a> {
    title: String,
    y_label: &'a str,
    curves: Vec<Curve<'a>>,
    y_range: Option<(f64, f64)>,
}

fn panel<'a>(title: impl Into<String>, y_label: &'a str, curves: Vec<Option<Curve<'a>>>) -> Panel<'a> {
    Panel { title: title.into(), y_label, curves: curves.into_iter().flatten().collect(), y_range: None }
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
/// The figure grows by [`ROW_HEIGHT`] a row from four rows on, so that a comparison of many
/// methods keeps panels as tall as the paper's figures.
pub fn figure(path: &Path, title: &str, rows: usize, cols: usize, panels: &[Panel]) -> Result<(), String> {
    let size = (SIZE.0, SIZE.1.max(ROW_HEIGHT * rows as u32 + 100));
    png_atomic(path, size, |buf| draw(path, buf, size, title, rows, cols, panels))
}

/// Height of a panel row in a figure of four rows or more \[px\].
const ROW_HEIGHT: u32 = 280;

/// Draws an RGB picture of `size` in memory, encodes it as PNG and writes it with
/// [`crane_runtime::output::write_atomic`]; on failure nothing is left behind.
fn png_atomic(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&mut [u8]) -> Result<(), String>,
) -> Result<(), String> {
    use image::ImageEncoder as _;
    init_fonts();
    let mut buf = vec![0u8; size.0 as usize * size.1 as usize * 3];
    draw(&mut buf)?;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, size.0, size.1, image::ColorType::Rgb8)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    crane_runtime::output::write_atomic(path, &png).map_err(|e| format!("{}: {e}", path.display()))
}

fn draw(
    path: &Path,
    buf: &mut [u8],
    size: (u32, u32),
    title: &str,
    rows: usize,
    cols: usize,
    panels: &[Panel],
) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| format!("{}: {x}", path.display());
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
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
        mesh(&mut chart, "t [s]", p.y_label).map_err(|x| e(&x))?;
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
        legend(&mut chart).map_err(|x| e(&x))?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// The grid and axis labels of a panel: one style for every figure.
pub(crate) fn mesh<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    x_desc: &str,
    y_desc: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
}

/// The legend of a panel's curves, top right on a light box: one style for every figure.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
}

/// Time window of move `index` and its dwell, or the whole run.
fn move_window(r: &RunResult, index: usize) -> (f64, f64) {
    let end = r.log.real("t").and_then(|t| t.last().copied()).unwrap_or(0.0);
    match (r.moves.get(index), r.moves.get(index + 1)) {
        (Some(m), Some(n)) => (m.start, n.start),
        (Some(m), None) => (m.start, end),
        _ => (0.0, end),
    }
}

const MM: f64 = 1e3;

/// Writes the figures of one run into `dir`; returns their paths. Curves of signals a method does
/// not have are left out, and so are the figures that need a signal the run does not have: the
/// swing observer's needs its estimate, the reference's a reference, the tracking error's the
/// reference followed (an open-loop run gets its trajectories, commands and swing).
pub fn run_figures(
    dir: &Path,
    name: &str,
    r: &RunResult,
    limits: [f64; 3],
    units: [&str; 3],
) -> Result<Vec<PathBuf>, String> {
    let s = View::all(&r.log);
    let has = |column: &str| r.log.index(column).is_some();
    let tracked = has("x_ref");
    let mut out = Vec::new();
    let p = dir.join("fig08_trajectories.png");
    figure(
        &p,
        &format!(
            "{name}: {} (Fig. 8)",
            if tracked { "actual and reference trajectories" } else { "trajectories" }
        ),
        3,
        1,
        &[
            panel("travelling", "x [m]", vec![col("x", &s, "x"), dashed(col("x_ref", &s, "x_ref"))]),
            panel("traversing", "y [m]", vec![col("y", &s, "y"), dashed(col("y_ref", &s, "y_ref"))]),
            panel("hoisting", "l [m]", vec![col("l", &s, "l"), dashed(col("l_ref", &s, "l_ref"))]),
        ],
    )?;
    out.push(p);
    let p = dir.join("fig09_voltages.png");
    commands_figure(&p, name, &s, limits, units)?;
    out.push(p);
    if has("theta_x_hat") {
        let p = dir.join("fig10_swing_observer.png");
        observer_figure(&p, name, r)?;
        out.push(p);
    }
    let p = dir.join("fig11_swing.png");
    figure(&p, &format!("{name}: load swing (Fig. 11)"), 1, 1, &[swing_panel("swing angles", &s)])?;
    out.push(p);
    if has("x_nom") || tracked {
        let p = dir.join("fig12_reference.png");
        reference_figure(&p, name, r)?;
        out.push(p);
    }
    if tracked {
        let p = dir.join("fig13_tracking_error.png");
        figure(
            &p,
            &format!("{name}: trajectory tracking error (Fig. 13)"),
            1,
            1,
            &[error_panel("x_ref − x", &s)],
        )?;
        out.push(p);
    }
    Ok(out)
}

/// Fig. 9: the drives' commands, in their unit where they share one and a limit, else as a share
/// of each one's limit.
fn commands_figure(p: &Path, name: &str, s: &View, limits: [f64; 3], units: [&str; 3]) -> Result<(), String> {
    let [ux, uy, ul] = limits;
    if units.iter().all(|u| *u == units[0]) && ux == uy && uy == ul {
        let (limit, unit) = (ux, units[0]);
        let label = format!("u [{unit}]");
        figure(
            p,
            &format!("{name}: control inputs (Fig. 9)"),
            1,
            1,
            &[Panel {
                y_range: Some((-limit * 1.08, limit * 1.08)),
                ..panel(
                    format!("drive commands, limits ±{limit} {unit}"),
                    &label,
                    vec![col("u_x", s, "u_x"), col("u_y", s, "u_y"), col("u_l", s, "u_l")],
                )
            }],
        )?;
    } else {
        // Drives of different kinds or limits share one panel as a share of each one's limit.
        let share = |lim: f64| move |x: &[f64]| 100.0 * x[0] / lim;
        figure(
            p,
            &format!("{name}: control inputs (Fig. 9)"),
            1,
            1,
            &[Panel {
                y_range: Some((-108.0, 108.0)),
                ..panel(
                    format!(
                        "drive commands, % of their limits ±{ux} {}, ±{uy} {}, ±{ul} {}",
                        units[0], units[1], units[2]
                    ),
                    "u [% of limit]",
                    vec![
                        curve("u_x", s, &["u_x"], share(ux)),
                        curve("u_y", s, &["u_y"], share(uy)),
                        curve("u_l", s, &["u_l"], share(ul)),
                    ],
                )
            }],
        )?;
    }
    Ok(())
}

/// Fig. 10: the swing observer's error and rates over the first move.
fn observer_figure(p: &Path, name: &str, r: &RunResult) -> Result<(), String> {
    let (t0, t1) = move_window(r, 0);
    let w = View::window(&r.log, t0, t1);
    let deg = |x: &[f64]| x[0].to_degrees();
    let err_deg = |x: &[f64]| (x[0] - x[1]).to_degrees();
    figure(
        p,
        &format!("{name}: swing observer, first move (Fig. 10)"),
        2,
        1,
        &[
            panel(
                "estimation error θ̂ − θ",
                "error [deg]",
                vec![
                    curve("θx", &w, &["theta_x_hat", "theta_x"], err_deg),
                    curve("θy", &w, &["theta_y_hat", "theta_y"], err_deg),
                ],
            ),
            panel(
                "swing rates: estimate and true",
                "rate [deg/s]",
                vec![
                    curve("θ̇x estimate", &w, &["omega_x_hat"], deg),
                    curve("θ̇y estimate", &w, &["omega_y_hat"], deg),
                    dashed(curve("θ̇x true", &w, &["omega_x"], deg)),
                ],
            ),
        ],
    )?;
    Ok(())
}

/// Fig. 12: the original and the modified reference of x and y over the fifth move (the first
/// of a shorter plan).
fn reference_figure(p: &Path, name: &str, r: &RunResult) -> Result<(), String> {
    let idx = if r.moves.len() >= 5 { 4 } else { 0 };
    let (t0, t1) = move_window(r, idx);
    let w = View::window(&r.log, t0, t1);
    let mut panels = Vec::new();
    for axis in ["x", "y"] {
        let (nom, rf) = (format!("{axis}_nom"), format!("{axis}_ref"));
        let (vnom, vrf) = (format!("v{axis}_nom"), format!("v{axis}_ref"));
        let (anom, acmd) = (format!("a{axis}_nom"), format!("a{axis}_cmd"));
        panels.push(panel(
            format!("{axis}: position"),
            "position [m]",
            vec![col("original", &w, &nom), dashed(col("modified", &w, &rf))],
        ));
        panels.push(panel(
            format!("{axis}: velocity"),
            "velocity [m/s]",
            vec![col("original", &w, &vnom), dashed(col("modified", &w, &vrf))],
        ));
        panels.push(panel(
            format!("{axis}: acceleration"),
            "acceleration [m/s²]",
            vec![col("original", &w, &anom), col("modified u_c", &w, &acmd)],
        ));
    }
    figure(
        p,
        &format!("{name}: original and modified reference, move {} (Fig. 12)", idx + 1),
        2,
        3,
        &panels,
    )?;
    Ok(())
}

fn swing_panel<'a>(title: &str, s: &View) -> Panel<'a> {
    let deg = |x: &[f64]| x[0].to_degrees();
    panel(
        title.to_string(),
        "swing [deg]",
        vec![curve("θx", s, &["theta_x"], deg), curve("θy", s, &["theta_y"], deg)],
    )
}

fn error_panel<'a>(title: &str, s: &View) -> Panel<'a> {
    let mm = |x: &[f64]| (x[0] - x[1]) * MM;
    panel(
        title.to_string(),
        "error [mm]",
        vec![
            curve("x", s, &["x_ref", "x"], mm),
            curve("y", s, &["y_ref", "y"], mm),
            curve("l", s, &["l_ref", "l"], mm),
        ],
    )
}

fn trolley_panel<'a>(title: &str, s: &View) -> Panel<'a> {
    let mm = |x: &[f64]| x[0] * MM;
    panel(
        title.to_string(),
        "position [mm]",
        vec![
            dashed(curve("x_ref", s, &["x_ref"], mm)),
            curve("x", s, &["x"], mm),
            dashed(curve("y_ref", s, &["y_ref"], mm)),
            curve("y", s, &["y"], mm),
        ],
    )
}

/// Fig. 11, the trolley positions (Fig. 8) and Fig. 13 with every method of a comparison on one
/// figure each, on one column up to four methods and on two beyond.
pub fn compare_figures(dir: &Path, name: &str, runs: &[(&str, &RunResult)]) -> Result<Vec<PathBuf>, String> {
    let views: Vec<View> = runs.iter().map(|(_, r)| View::all(&r.log)).collect();
    let names = runs.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ");
    let cols = if runs.len() > 4 { 2 } else { 1 };
    let rows = runs.len().div_ceil(cols);
    let mut swing: Vec<Panel> =
        runs.iter().zip(&views).map(|((n, _), s)| swing_panel(&format!("method {n}"), s)).collect();
    let common = range(&swing.iter().collect::<Vec<_>>());
    for p in &mut swing {
        p.y_range = Some(common);
    }
    let p1 = dir.join("fig11_swing_compare.png");
    figure(&p1, &format!("{name}: load swing under {names} (Fig. 11)"), rows, cols, &swing)?;
    let trolley: Vec<Panel> =
        runs.iter().zip(&views).map(|((n, _), s)| trolley_panel(&format!("method {n}"), s)).collect();
    let p0 = dir.join("fig08_trolley_compare.png");
    figure(&p0, &format!("{name}: trolley positions under {names} (Fig. 8)"), rows, cols, &trolley)?;
    // Each method on its own scale: with feedforward the errors are a hundred times smaller.
    let err: Vec<Panel> = runs
        .iter()
        .zip(&views)
        .map(|((n, _), s)| error_panel(&format!("method {n} (own scale)"), s))
        .collect();
    let p2 = dir.join("fig13_tracking_error_compare.png");
    figure(&p2, &format!("{name}: tracking error under {names} (Fig. 13)"), rows, cols, &err)?;
    Ok(vec![p0, p1, p2])
}

/// A histogram of `values` with `bins` bins, `x_label` with units.
pub fn histogram(path: &Path, title: &str, x_label: &str, values: &[f64], bins: usize) -> Result<(), String> {
    png_atomic(path, HIST_SIZE, |buf| draw_histogram(path, buf, title, x_label, values, bins))
}

const HIST_SIZE: (u32, u32) = (1000, 650);

fn draw_histogram(
    path: &Path,
    buf: &mut [u8],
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
    let root = BitMapBackend::with_buffer(buf, HIST_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(lo..hi, 0.0..top)
        .map_err(|x| e(&x))?;
    mesh(&mut chart, x_label, "runs").map_err(|x| e(&x))?;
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

/// One panel of [`paired_differences`]: a figure's axis label and, per method against the
/// baseline, its name, its paired differences, their mean and the mean's 95 % interval.
pub struct DiffPanel {
    pub label: String,
    pub methods: Vec<(String, Vec<f64>, f64, [f64; 2])>,
}

const PAIRED_SIZE: (u32, u32) = (1200, 900);

/// The paired differences, a panel per figure (two by two): per method, its differences as a
/// strip of points (jittered sideways), their box (quartiles, median), and the mean with its
/// 95 % interval as a bar beside it; a dashed line at 0, no difference.
pub fn paired_differences(path: &Path, title: &str, panels: &[DiffPanel]) -> Result<(), String> {
    png_atomic(path, PAIRED_SIZE, |buf| draw_paired(path, buf, title, panels))
}

fn draw_paired(path: &Path, buf: &mut [u8], title: &str, panels: &[DiffPanel]) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| format!("{}: {x}", path.display());
    let root = BitMapBackend::with_buffer(buf, PAIRED_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(|x| e(&x))?;
    let areas = root.split_evenly((2, 2));
    for (area, p) in areas.iter().zip(panels) {
        let k = p.methods.len().max(1);
        let mut lo = 0.0f64;
        let mut hi = 0.0f64;
        for (_, v, m, ci) in &p.methods {
            for x in v.iter().chain([m, &ci[0], &ci[1]]).filter(|x| x.is_finite()) {
                lo = lo.min(*x);
                hi = hi.max(*x);
            }
        }
        let pad = ((hi - lo) * 0.08).max(1e-9);
        let (lo, hi) = (lo - pad, hi + pad);
        let mut chart = ChartBuilder::on(area)
            .margin(12)
            .x_label_area_size(30)
            .y_label_area_size(75)
            .build_cartesian_2d(-0.5..(k as f64 - 0.5), lo..hi)
            .map_err(|x| e(&x))?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .y_desc(p.label.as_str())
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|x| e(&x))?;
        let dash = |x: f64| [(x - 0.5, 0.0), (x + 0.5, 0.0)];
        for j in 0..k {
            chart
                .draw_series(DashedLineSeries::new(dash(j as f64), 6, 4, BLACK.stroke_width(1)))
                .map_err(|x| e(&x))?;
        }
        for (j, (name, v, mean, ci)) in p.methods.iter().enumerate() {
            let x0 = j as f64;
            let color = COLORS[(j + 1) % COLORS.len()];
            // A fixed jitter by rank, so the figure is the same for the same runs.
            let jitter =
                |i: usize| (crane_model::rng::splitmix64(i as u64) >> 11) as f64 / (1u64 << 53) as f64;
            chart
                .draw_series(
                    v.iter().enumerate().filter(|(_, y)| y.is_finite()).map(|(i, y)| {
                        Circle::new((x0 - 0.35 + 0.3 * jitter(i), *y), 3, color.mix(0.5).filled())
                    }),
                )
                .map_err(|x| e(&x))?;
            let mut s: Vec<f64> = v.iter().copied().filter(|y| y.is_finite()).collect();
            s.sort_by(|a, b| a.total_cmp(b));
            if !s.is_empty() {
                let q = |p: f64| s[((p * (s.len() - 1) as f64).round() as usize).min(s.len() - 1)];
                let (q1, q2, q3) = (q(0.25), q(0.5), q(0.75));
                chart
                    .draw_series([
                        Rectangle::new([(x0 - 0.05, q1), (x0 + 0.1, q3)], BLACK.stroke_width(2)),
                        Rectangle::new([(x0 - 0.05, q2), (x0 + 0.1, q2)], BLACK.stroke_width(3)),
                    ])
                    .map_err(|x| e(&x))?;
            }
            let red = RGBColor(200, 30, 30);
            let xc = x0 + 0.3;
            if ci[0].is_finite() && ci[1].is_finite() {
                chart
                    .draw_series([
                        PathElement::new(vec![(xc, ci[0]), (xc, ci[1])], red.stroke_width(4)),
                        PathElement::new(vec![(xc - 0.05, ci[0]), (xc + 0.05, ci[0])], red.stroke_width(2)),
                        PathElement::new(vec![(xc - 0.05, ci[1]), (xc + 0.05, ci[1])], red.stroke_width(2)),
                    ])
                    .map_err(|x| e(&x))?;
            }
            if mean.is_finite() {
                chart.draw_series([Circle::new((xc, *mean), 5, red.filled())]).map_err(|x| e(&x))?;
            }
            let label = format!("{name}: mean {} [{}, {}]", short(*mean), short(ci[0]), short(ci[1]));
            chart
                .draw_series([Text::new(
                    label,
                    (x0 - 0.45, hi - (hi - lo) * 0.02),
                    ("sans-serif", 14).into_font().color(&BLACK),
                )])
                .map_err(|x| e(&x))?;
        }
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

/// A number in four significant digits.
fn short(x: f64) -> String {
    if !x.is_finite() {
        return "-".into();
    }
    let digits = (3 - x.abs().max(1e-12).log10().floor() as i32).clamp(0, 6) as usize;
    format!("{x:.digits$}")
}
