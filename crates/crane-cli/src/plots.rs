//! The paper's figures (section 6.2) as PNG: Fig. 8 trajectories, Fig. 9 voltages, Fig. 10 swing
//! observer, Fig. 11 swing angles, Fig. 12 original vs modified reference, Fig. 13 tracking
//! errors; and a top view of the trolley's and the load's paths. The time plots shade the zones
//! and mark move starts, arrivals and faults ([`Marks`]). Degrees and millimetres here, at the
//! edge; SI everywhere else.

use std::path::{Path, PathBuf};

use crane_control::signals::Value;
use crane_control::Description;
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
    /// Its own colour instead of the panel's next one.
    color: Option<RGBColor>,
    /// Line width \[px\].
    width: u32,
}

/// The colour of a true signal drawn beside its estimates.
const TRUE_COLOR: RGBColor = RGBColor(40, 40, 40);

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
    v.points(columns, f).map(|points| Curve { label, points, dashed: false, color: None, width: 1 })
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

/// The curve in `color`, `width` px wide.
fn styled(c: Option<Curve<'_>>, color: RGBColor, width: u32) -> Option<Curve<'_>> {
    c.map(|mut c| {
        c.color = Some(color);
        c.width = width;
        c
    })
}

/// The zones a time plot shades, with their colours, in the order of the key.
const ZONE_SHADES: [(&str, RGBColor); 5] = [
    ("accelerating", RGBColor(200, 235, 200)),
    ("decelerating", RGBColor(250, 215, 180)),
    ("settling", RGBColor(225, 210, 245)),
    ("dwell", RGBColor(228, 228, 228)),
    ("stopping", RGBColor(250, 195, 195)),
];
const START_COLOR: RGBColor = RGBColor(110, 110, 110);
const ARRIVAL_COLOR: RGBColor = RGBColor(0, 130, 60);
const FAULT_COLOR: RGBColor = RGBColor(200, 0, 0);

/// What the time plots mark behind the curves: the zones of the log's `zone` column as light
/// bands, move starts (grey lines), arrivals (green dashed lines) and faults, end stops and
/// injected faults (red lines) from the events.
#[derive(Clone, Debug, Default)]
pub struct Marks {
    /// `(from, to, index in ZONE_SHADES)` \[s\].
    bands: Vec<(f64, f64, usize)>,
    starts: Vec<f64>,
    arrivals: Vec<f64>,
    faults: Vec<f64>,
}

impl Marks {
    /// The marks of a run.
    pub fn of(r: &RunResult) -> Self {
        let mut m = Marks::default();
        let t = r.log.real("t").unwrap_or_default();
        let ts = if t.len() > 1 { t[1] - t[0] } else { 0.0 };
        if r.log.index("zone").is_some() {
            let mut open: Option<(f64, usize)> = None;
            for (i, &ti) in t.iter().enumerate() {
                let z = r.log.text(i, "zone").and_then(|z| ZONE_SHADES.iter().position(|(n, _)| *n == z));
                if open.map(|o| o.1) != z {
                    if let Some((a, k)) = open.take() {
                        m.bands.push((a, ti, k));
                    }
                    open = z.map(|k| (ti, k));
                }
            }
            if let (Some((a, k)), Some(&last)) = (open, t.last()) {
                m.bands.push((a, last + ts, k));
            }
        }
        for mv in &r.moves {
            m.starts.push(mv.start);
            if let Some(d) = mv.actual {
                m.arrivals.push(mv.start + d);
            }
        }
        for e in &r.events {
            if matches!(e.kind.name(), "fault_injected" | "fault_detected" | "end_stop") {
                m.faults.push(e.t);
            }
        }
        m
    }

    fn is_empty(&self) -> bool {
        self.bands.is_empty() && self.starts.is_empty() && self.faults.is_empty()
    }
}

/// One panel: title, axis labels, curves; `y_range` fixed or from the data; the run's marks
/// behind the curves, if any.
pub struct Panel<'a> {
    title: String,
    y_label: &'a str,
    curves: Vec<Curve<'a>>,
    y_range: Option<(f64, f64)>,
    marks: Option<&'a Marks>,
}

fn panel<'a>(title: impl Into<String>, y_label: &'a str, curves: Vec<Option<Curve<'a>>>) -> Panel<'a> {
    Panel {
        title: title.into(),
        y_label,
        curves: curves.into_iter().flatten().collect(),
        y_range: None,
        marks: None,
    }
}

impl<'a> Panel<'a> {
    /// The panel with `marks` behind its curves.
    fn marked(self, marks: &'a Marks) -> Self {
        Panel { marks: Some(marks), ..self }
    }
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
    let root = if panels.iter().any(|p| p.marks.is_some_and(|m| !m.is_empty())) {
        let (main, key) = root.split_vertically(root.dim_in_pixel().1 as i32 - 30);
        draw_key(&key).map_err(|x| e(&x))?;
        main
    } else {
        root
    };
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
        if let Some(m) = p.marks {
            draw_marks(&mut chart, m, (t0, t1), (y0, y1)).map_err(|x| e(&x))?;
        }
        let mut next = 0;
        for c in &p.curves {
            let color = c.color.unwrap_or_else(|| {
                next += 1;
                COLORS[(next - 1) % COLORS.len()]
            });
            let style = ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: c.width };
            let series = if c.dashed {
                chart
                    .draw_series(DashedLineSeries::new(c.points.iter().copied(), 7, 5, style))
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

/// The zone bands and the vertical lines of `m` within `t` on a panel spanning `y`.
fn draw_marks<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    m: &Marks,
    t: (f64, f64),
    y: (f64, f64),
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let inside = |a: f64, b: f64| b > t.0 && a < t.1;
    chart.draw_series(m.bands.iter().filter(|b| inside(b.0, b.1)).map(|&(a, b, k)| {
        Rectangle::new([(a.max(t.0), y.0), (b.min(t.1), y.1)], ZONE_SHADES[k].1.mix(0.55).filled())
    }))?;
    let line = |at: f64, color: RGBColor, width: u32| {
        PathElement::new(
            vec![(at, y.0), (at, y.1)],
            ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: width },
        )
    };
    chart.draw_series(m.starts.iter().filter(|&&a| inside(a, a)).map(|&a| line(a, START_COLOR, 1)))?;
    for &a in m.arrivals.iter().filter(|&&a| inside(a, a)) {
        let style = ShapeStyle { color: ARRIVAL_COLOR.to_rgba(), filled: false, stroke_width: 1 };
        chart.draw_series(DashedLineSeries::new([(a, y.0), (a, y.1)], 6, 4, style))?;
    }
    chart.draw_series(m.faults.iter().filter(|&&a| inside(a, a)).map(|&a| line(a, FAULT_COLOR, 2)))?;
    Ok(())
}

/// The key of the marks, one line at the foot of a figure.
fn draw_key<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    let mut x = 20;
    let y = 6;
    for (name, color) in ZONE_SHADES {
        area.draw(&Rectangle::new([(x, y), (x + 16, y + 16)], color.filled()))?;
        area.draw(&Text::new(name, (x + 22, y + 1), font.clone()))?;
        x += 34 + 8 * name.len() as i32;
    }
    for (name, color) in
        [("move start", START_COLOR), ("arrival", ARRIVAL_COLOR), ("fault / end stop", FAULT_COLOR)]
    {
        area.draw(&PathElement::new(vec![(x, y + 8), (x + 22, y + 8)], color.stroke_width(2)))?;
        area.draw(&Text::new(name, (x + 28, y + 1), font.clone()))?;
        x += 40 + 8 * name.len() as i32;
    }
    Ok(())
}

/// A tick label with as many decimals as ticks `span / 10` apart need, and never `-0`.
fn tick(v: f64, span: f64) -> String {
    let raw = (span / 10.0).abs();
    let decimals =
        if raw > 0.0 && raw.is_finite() { (-raw.log10().floor()).clamp(0.0, 9.0) as usize } else { 1 };
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.bytes().all(|b| b == b'0' || b == b'.') => rest.to_string(),
        _ => s,
    }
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
    let (xs, ys) = (chart.x_range(), chart.y_range());
    let (dx, dy) = (xs.end - xs.start, ys.end - ys.start);
    let fx = move |v: &f64| tick(*v, dx);
    let fy = move |v: &f64| tick(*v, dy);
    chart
        .configure_mesh()
        .x_label_formatter(&fx)
        .y_label_formatter(&fy)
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
/// swing observer's needs an estimate, the reference's a reference, the tracking error's the
/// reference followed (an open-loop run gets its trajectories, commands, swing and top view).
/// `d` is the description the run's controller was built from: its command limits and units,
/// workspace, encoder resolution and swing-observer gains.
pub fn run_figures(dir: &Path, name: &str, r: &RunResult, d: &Description) -> Result<Vec<PathBuf>, String> {
    let s = View::all(&r.log);
    let has = |column: &str| r.log.index(column).is_some();
    let tracked = has("x_ref");
    let marks = Marks::of(r);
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
            panel("travelling", "x [m]", vec![col("x", &s, "x"), dashed(col("x_ref", &s, "x_ref"))])
                .marked(&marks),
            panel("traversing", "y [m]", vec![col("y", &s, "y"), dashed(col("y_ref", &s, "y_ref"))])
                .marked(&marks),
            panel("hoisting", "l [m]", vec![col("l", &s, "l"), dashed(col("l_ref", &s, "l_ref"))])
                .marked(&marks),
        ],
    )?;
    out.push(p);
    let p = dir.join("fig09_voltages.png");
    commands_figure(&p, name, &s, d.command_limit, d.crane.command_units(), &marks)?;
    out.push(p);
    if has("theta_x_hat") || has("theta_x_reg") {
        let p = dir.join("fig10_swing_observer.png");
        observer_figure(&p, name, r, d, &marks)?;
        out.push(p);
    }
    let p = dir.join("fig11_swing.png");
    figure(
        &p,
        &format!("{name}: load swing (Fig. 11)"),
        1,
        1,
        &[swing_panel("swing angles", &s).marked(&marks)],
    )?;
    out.push(p);
    if has("x_nom") || tracked {
        let p = dir.join("fig12_reference.png");
        reference_figure(&p, name, r, &marks)?;
        out.push(p);
    }
    if tracked {
        let p = dir.join("fig13_tracking_error.png");
        figure(
            &p,
            &format!("{name}: trajectory tracking error (Fig. 13)"),
            1,
            1,
            &[error_panel("reference − actual: x_ref − x, y_ref − y, l_ref − l", &s).marked(&marks)],
        )?;
        out.push(p);
    }
    let p = dir.join("top_view.png");
    top_view(&p, name, &[("", r)], d)?;
    out.push(p);
    Ok(out)
}

/// Fig. 9: the drives' commands, in their unit where they share one and a limit, else as a share
/// of each one's limit.
fn commands_figure(
    p: &Path,
    name: &str,
    s: &View,
    limits: [f64; 3],
    units: [&str; 3],
    marks: &Marks,
) -> Result<(), String> {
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
                .marked(marks)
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
                .marked(marks)
            }],
        )?;
    }
    Ok(())
}

/// Fig. 10: the method's own swing estimates against the true swing over the first move. A
/// method with a regulator of its own (`zvd-damped`, `zvd-mpc`) feeds back that regulator's
/// observer (`theta_*_reg`, its rate not logged), the paper's methods the high-gain observer
/// (29)-(30) (`theta_*_hat`, `omega_*_hat`), whose rate differentiates the quantised encoder:
/// each count `q` steps the innovation by `q`, so `θ̂̇` jumps by `L₂·q`.
fn observer_figure(
    p: &Path,
    name: &str,
    r: &RunResult,
    d: &Description,
    marks: &Marks,
) -> Result<(), String> {
    let (t0, t1) = move_window(r, 0);
    let w = View::window(&r.log, t0, t1);
    let deg = |x: &[f64]| x[0].to_degrees();
    let err_deg = |x: &[f64]| (x[0] - x[1]).to_degrees();
    let own = r.log.index("theta_x_reg").is_some();
    let (ax, ay, whose) = if own {
        (
            "theta_x_reg",
            "theta_y_reg",
            "the regulator's own swing observer, theta_reg (encoder offset removed)",
        )
    } else {
        ("theta_x_hat", "theta_y_hat", "the high-gain swing observer (29), theta_hat")
    };
    let q = d.resolution[3].to_degrees();
    let pulse = d.gains.swing_observer[1] * q;
    let rate_title = if own {
        "true swing rates (the regulator's rate estimate is not logged; the high-gain \
         observer's omega_hat (30), which it does not feed back, is left out)"
            .to_string()
    } else {
        format!(
            "swing rates, estimate omega_hat (30) and true: omega_hat differentiates the encoder, \
             each count ({q:.3}°) a pulse of L₂·q = {pulse:.1} °/s"
        )
    };
    let true_rates = [
        styled(curve("θ̇x true", &w, &["omega_x"], deg), TRUE_COLOR, 2),
        dashed(styled(curve("θ̇y true", &w, &["omega_y"], deg), RGBColor(150, 150, 150), 2)),
    ];
    let mut rates = Vec::new();
    if !own {
        rates.push(curve("θ̇x estimate", &w, &["omega_x_hat"], deg));
        rates.push(dashed(curve("θ̇y estimate", &w, &["omega_y_hat"], deg)));
    }
    rates.extend(true_rates);
    figure(
        p,
        &format!("{name}: swing estimates the method feeds back, first move (Fig. 10)"),
        2,
        1,
        &[
            panel(
                format!("estimation error of {whose}, estimate − true"),
                "error [deg]",
                vec![
                    curve("θx", &w, &[ax, "theta_x"], err_deg),
                    dashed(curve("θy", &w, &[ay, "theta_y"], err_deg)),
                    styled(
                        curve("encoder θx − θx", &w, &["theta_x_meas", "theta_x"], err_deg),
                        RGBColor(170, 170, 170),
                        1,
                    ),
                ],
            )
            .marked(marks),
            panel(rate_title, "rate [deg/s]", rates).marked(marks),
        ],
    )?;
    Ok(())
}

/// Fig. 12: the original and the modified reference of x and y over the fifth move (the first
/// of a shorter plan).
fn reference_figure(p: &Path, name: &str, r: &RunResult, marks: &Marks) -> Result<(), String> {
    let idx = if r.moves.len() >= 5 { 4 } else { 0 };
    let (t0, t1) = move_window(r, idx);
    let w = View::window(&r.log, t0, t1);
    let mut panels = Vec::new();
    for axis in ["x", "y"] {
        let (nom, rf) = (format!("{axis}_nom"), format!("{axis}_ref"));
        let (vnom, vrf) = (format!("v{axis}_nom"), format!("v{axis}_ref"));
        let (anom, acmd) = (format!("a{axis}_nom"), format!("a{axis}_cmd"));
        panels.push(
            panel(
                format!("{axis}: position"),
                "position [m]",
                vec![col("original", &w, &nom), dashed(col("modified", &w, &rf))],
            )
            .marked(marks),
        );
        panels.push(
            panel(
                format!("{axis}: velocity"),
                "velocity [m/s]",
                vec![col("original", &w, &vnom), dashed(col("modified", &w, &vrf))],
            )
            .marked(marks),
        );
        panels.push(
            panel(
                format!("{axis}: acceleration"),
                "acceleration [m/s²]",
                vec![col("original", &w, &anom), col("modified u_c", &w, &acmd)],
            )
            .marked(marks),
        );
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

/// θx solid and θy dashed on top of it: on a diagonal move they are equal, and both stay visible.
fn swing_panel<'a>(title: &str, s: &View) -> Panel<'a> {
    let deg = |x: &[f64]| x[0].to_degrees();
    panel(
        title.to_string(),
        "swing [deg]",
        vec![
            styled(curve("θx", s, &["theta_x"], deg), COLORS[0], 2),
            dashed(styled(curve("θy (dashed)", s, &["theta_y"], deg), COLORS[1], 1)),
        ],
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
    let marks: Vec<Marks> = runs.iter().map(|(_, r)| Marks::of(r)).collect();
    let names = runs.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ");
    let cols = if runs.len() > 4 { 2 } else { 1 };
    let rows = runs.len().div_ceil(cols);
    let mut swing: Vec<Panel> = runs
        .iter()
        .zip(&views)
        .zip(&marks)
        .map(|(((n, _), s), m)| swing_panel(&format!("method {n}"), s).marked(m))
        .collect();
    let common = range(&swing.iter().collect::<Vec<_>>());
    for p in &mut swing {
        p.y_range = Some(common);
    }
    let p1 = dir.join("fig11_swing_compare.png");
    figure(&p1, &format!("{name}: load swing under {names} (Fig. 11)"), rows, cols, &swing)?;
    let trolley: Vec<Panel> = runs
        .iter()
        .zip(&views)
        .zip(&marks)
        .map(|(((n, _), s), m)| trolley_panel(&format!("method {n}"), s).marked(m))
        .collect();
    let p0 = dir.join("fig08_trolley_compare.png");
    figure(&p0, &format!("{name}: trolley positions under {names} (Fig. 8)"), rows, cols, &trolley)?;
    // Each method on its own scale: with feedforward the errors are a hundred times smaller.
    let err: Vec<Panel> = runs
        .iter()
        .zip(&views)
        .zip(&marks)
        .map(|(((n, _), s), m)| error_panel(&format!("method {n} (own scale)"), s).marked(m))
        .collect();
    let p2 = dir.join("fig13_tracking_error_compare.png");
    figure(&p2, &format!("{name}: tracking error under {names} (Fig. 13)"), rows, cols, &err)?;
    Ok(vec![p0, p1, p2])
}

const TOP_SIZE: (u32, u32) = (1200, 1100);

/// The top view: the trolley's path (solid) and the load's (thin, dashed for a comparison's
/// second method on) of each run seen from above, on equal scales in x and y, in the workspace
/// (its end stops, and dashed its part less the margin where targets may lie) with the targets
/// (crosses) and the start (a circle). The load's position is `crane_model::State::load_position`'s,
/// `[x + l·sinθx·cosθy, y + l·sinθy]`.
pub fn top_view(path: &Path, name: &str, runs: &[(&str, &RunResult)], d: &Description) -> Result<(), String> {
    png_atomic(path, TOP_SIZE, |buf| draw_top_view(path, buf, name, runs, d))
}

fn draw_top_view(
    path: &Path,
    buf: &mut [u8],
    name: &str,
    runs: &[(&str, &RunResult)],
    d: &Description,
) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| format!("{}: {x}", path.display());
    let (w, u) = (d.workspace, d.usable_workspace());
    let root = BitMapBackend::with_buffer(buf, TOP_SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let root = root
        .titled(&format!("{name}: top view, trolley and load paths"), ("sans-serif", 26))
        .map_err(|x| e(&x))?;
    // Equal scales: the plotting area (less the label areas and margins) sets the ranges' ratio.
    let (pw, ph) = root.dim_in_pixel();
    let (aw, ah) = (pw as f64 - 75.0 - 30.0, ph as f64 - 45.0 - 30.0);
    let (wx, wy) = (w.x.max - w.x.min, w.y.max - w.y.min);
    let pad = 0.05 * wx.max(wy);
    let scale = ((wx + 2.0 * pad) / aw).max((wy + 2.0 * pad) / ah);
    let (cx, cy) = ((w.x.min + w.x.max) / 2.0, (w.y.min + w.y.max) / 2.0);
    let (hx, hy) = (scale * aw / 2.0, scale * ah / 2.0);
    let mut chart = ChartBuilder::on(&root)
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(75)
        .build_cartesian_2d((cx - hx) * MM..(cx + hx) * MM, (cy - hy) * MM..(cy + hy) * MM)
        .map_err(|x| e(&x))?;
    mesh(&mut chart, "x (along the rails) [mm]", "y (along the bridge) [mm]").map_err(|x| e(&x))?;
    let rect = |x0: f64, x1: f64, y0: f64, y1: f64| {
        vec![
            (x0 * MM, y0 * MM),
            (x1 * MM, y0 * MM),
            (x1 * MM, y1 * MM),
            (x0 * MM, y1 * MM),
            (x0 * MM, y0 * MM),
        ]
    };
    chart
        .draw_series(std::iter::once(PathElement::new(
            rect(w.x.min, w.x.max, w.y.min, w.y.max),
            BLACK.stroke_width(2),
        )))
        .map_err(|x| e(&x))?
        .label("workspace (end stops)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], BLACK.stroke_width(2)));
    let grey = RGBColor(120, 120, 120);
    chart
        .draw_series(DashedLineSeries::new(
            rect(u.x.min, u.x.max, u.y.min, u.y.max),
            8,
            6,
            grey.stroke_width(1),
        ))
        .map_err(|x| e(&x))?
        .label(format!("less the margin {:.0} mm", d.margin * MM))
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], grey.stroke_width(1)));
    for (i, (method, r)) in runs.iter().enumerate() {
        let color = if runs.len() == 1 { COLORS[0] } else { COLORS[i % COLORS.len()] };
        let load_color = if runs.len() == 1 { COLORS[1] } else { color };
        let label =
            |what: &str| if method.is_empty() { what.to_string() } else { format!("{method}: {what}") };
        let xy = |cols: &[&str], f: fn(&[f64]) -> [f64; 2]| -> Vec<(f64, f64)> {
            let cols: Option<Vec<usize>> = cols.iter().map(|n| r.log.index(n)).collect();
            let Some(cols) = cols else { return Vec::new() };
            (0..r.log.rows())
                .map(|k| {
                    let row = r.log.row(k);
                    let v: Vec<f64> = cols
                        .iter()
                        .map(|&j| match row[j] {
                            Value::Real(x) => x,
                            Value::Int(n) => n as f64,
                            Value::Text(_) => f64::NAN,
                        })
                        .collect();
                    let [a, b] = f(&v);
                    (a * MM, b * MM)
                })
                .collect()
        };
        let trolley = xy(&["x", "y"], |v| [v[0], v[1]]);
        let load = xy(&["x", "y", "l", "theta_x", "theta_y"], |v| {
            [v[0] + v[2] * v[3].sin() * v[4].cos(), v[1] + v[2] * v[4].sin()]
        });
        let ts = ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: 2 };
        chart
            .draw_series(LineSeries::new(trolley.iter().copied(), ts))
            .map_err(|x| e(&x))?
            .label(label("trolley"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], ts));
        let ls = ShapeStyle { color: load_color.mix(0.8), filled: false, stroke_width: 1 };
        chart
            .draw_series(LineSeries::new(load.iter().copied(), ls))
            .map_err(|x| e(&x))?
            .label(label("load"))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], ls));
        if i == 0 {
            if let Some(&p0) = trolley.first() {
                chart
                    .draw_series(std::iter::once(Circle::new(p0, 8, BLACK.stroke_width(2))))
                    .map_err(|x| e(&x))?
                    .label("start")
                    .legend(|(x, y)| Circle::new((x + 11, y), 5, BLACK.stroke_width(2)));
            }
            let mut targets: Vec<(f64, f64)> = Vec::new();
            for m in &r.moves {
                let t = (m.target[0] * MM, m.target[1] * MM);
                if !targets.iter().any(|q| (q.0 - t.0).abs() < 1e-6 && (q.1 - t.1).abs() < 1e-6) {
                    targets.push(t);
                }
            }
            let tc = ShapeStyle { color: RGBColor(0, 130, 60).to_rgba(), filled: false, stroke_width: 3 };
            chart
                .draw_series(targets.iter().map(|&t| Cross::new(t, 12, tc)))
                .map_err(|x| e(&x))?
                .label("targets")
                .legend(move |(x, y)| Cross::new((x + 11, y), 6, tc));
        }
    }
    legend(&mut chart).map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))?;
    Ok(())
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
