//! `crane identify LOG.csv`: the paper's axis model (7)–(9) with Coulomb friction (15) fitted to a
//! measured log (see `crane_identify`); writes the `[crane]` fragment an experiment file
//! takes, and a figure of the measured velocity against the fitted axis simulated with the
//! measured voltage. Velocities in mm/s at this edge.

use std::path::{Path, PathBuf};

use crane_identify::{self as identify, Identification, Options, Prior, Validation};
use plotters::prelude::*;

use crate::{emit, Failure};

/// The arguments of `crane identify`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Log (CSV with a header: t, u_x, u_y, u_l, x, y, l in SI; x_meas, … and theta_x, theta_y
    /// used when present; other columns ignored).
    log: PathBuf,
    /// TOML file whose `[crane]` section gives K_e, r_g, R_p, g and the fallback load mass (an
    /// experiment file or a fragment) [default: Table 1].
    #[arg(long)]
    crane: Option<PathBuf>,
    /// Where to write the identified `[crane]` fragment [default: out/identify/crane.toml].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Figure of measured vs fitted velocity (PNG) [default: out/identify/fit.png].
    #[arg(long)]
    figure: Option<PathBuf>,
    /// Print the result as JSON on stdout (and nothing else).
    #[arg(long)]
    json: bool,
    /// When an axis cannot be identified, still write the fragment, that axis keeping the given
    /// values (exit code 3 instead of 2).
    #[arg(long)]
    partial: bool,
}

/// Runs `crane identify`.
pub(crate) fn run(args: Args) -> Result<(), Failure> {
    let bad = |e: &dyn std::fmt::Display| Failure::BadInput(e.to_string());
    let out = args.out.unwrap_or_else(|| PathBuf::from("out").join("identify").join("crane.toml"));
    let fig = args.figure.unwrap_or_else(|| PathBuf::from("out").join("identify").join("fit.png"));
    // Where the results go is checked before the fit, which can take a while.
    crate::outdir::check_file(&out)?;
    crate::outdir::check_file(&fig)?;
    let data = identify::read_log(&args.log).map_err(|e| bad(&e))?;
    let prior = match &args.crane {
        Some(p) => crane_sim::experiment::load_prior(p).map_err(|e| bad(&e))?,
        None => Prior::table1(),
    };
    let started = std::time::Instant::now();
    let id = identify::identify(&data, &prior, &Options::default());
    let seconds = started.elapsed().as_secs_f64();
    let mut written = Vec::new();
    if id.axes.iter().any(|a| a.fit.is_some()) {
        figure(&fig, &id).map_err(Failure::Other)?;
        written.push(fig);
    }
    if let Some(text) = id.toml(args.partial) {
        crane_runtime::output::write_atomic(&out, text.as_bytes())
            .map_err(|e| Failure::Other(format!("{}: {e}", out.display())))?;
        written.push(out.clone());
    }
    let files: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    if args.json {
        let mut v = serde_json::to_value(&id).map_err(|e| Failure::Other(e.to_string()))?;
        if let Some(o) = v.as_object_mut() {
            o.insert("ok".into(), id.ok().into());
            o.insert("files".into(), files.clone().into());
            o.insert("seconds".into(), seconds.into());
        }
        emit(&format!("{}\n", serde_json::to_string_pretty(&v).map_err(|e| Failure::Other(e.to_string()))?))?;
    } else {
        emit(&id.summary())?;
        emit(&format!(
            "\nidentified in {:.2} s; wrote {}\n",
            seconds,
            if files.is_empty() { "nothing".to_string() } else { files.join(", ") }
        ))?;
    }
    if id.ok() {
        return Ok(());
    }
    let why = id.failures().join("; ");
    if args.partial {
        Err(Failure::Incomplete(format!(
            "{}: not every axis was identified ({why}); {} keeps the given values for those",
            data.file(),
            out.display()
        )))
    } else {
        Err(Failure::BadInput(format!(
            "{}: the data do not identify the crane: {why}; no {} written (--partial writes the axes that were \
             identified)",
            data.file(),
            out.display()
        )))
    }
}

const SIZE: (u32, u32) = (1600, 1100);
const MEASURED: RGBColor = RGBColor(31, 119, 180);
const FITTED: RGBColor = RGBColor(214, 39, 40);
const ERROR: RGBColor = RGBColor(120, 120, 120);

/// `text` in lines of at most `width` characters, broken at spaces.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split(' ') {
        let last = lines.last().map_or(0, |l| l.chars().count());
        if last > 0 && last + 1 + word.chars().count() > width {
            lines.push(String::new());
        }
        if let Some(l) = lines.last_mut() {
            if !l.is_empty() {
                l.push(' ');
            }
            l.push_str(word);
        }
    }
    lines
}

/// Measured and fitted velocity per axis, the whole log on the left and 4 s of it on the right.
fn figure(path: &Path, id: &Identification) -> Result<(), String> {
    use image::ImageEncoder as _;
    crate::plots::init_fonts();
    let mut buf = vec![0u8; SIZE.0 as usize * SIZE.1 as usize * 3];
    draw(path, &mut buf, id)?;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, SIZE.0, SIZE.1, image::ColorType::Rgb8)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    crane_runtime::output::write_atomic(path, &png).map_err(|e| format!("{}: {e}", path.display()))
}

fn draw(path: &Path, buf: &mut [u8], id: &Identification) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| format!("{}: {x}", path.display());
    let root = BitMapBackend::with_buffer(buf, SIZE).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let title = format!(
        "crane identify {}: measured velocity and the fitted axis run with the measured voltage",
        id.file
    );
    let root = root.titled(&title, ("sans-serif", 24)).map_err(|x| e(&x))?;
    let areas = root.split_evenly((3, 2));
    for (row, (axis, val)) in id.axes.iter().zip(&id.validation).enumerate() {
        let (whole, zoom) = (&areas[2 * row], &areas[2 * row + 1]);
        let Some(v) = val else {
            let msg = format!("{}: NOT IDENTIFIED: {}", axis.axis, axis.error.as_deref().unwrap_or("no fit"));
            let font = ("sans-serif", 18).into_font().color(&BLACK);
            for (k, line) in wrap(&msg, 140).iter().take(4).enumerate() {
                whole.draw_text(line, &font, (20, 40 + 26 * k as i32)).map_err(|x| e(&x))?;
            }
            continue;
        };
        let fit = axis.fit.as_ref();
        let caption = match fit {
            Some(f) => format!("{}: R² {:.5}, RMS {:.2} mm/s (whole log)", axis.axis, f.r2, f.rms * 1e3),
            None => axis.axis.to_string(),
        };
        let t0 = v.t.first().copied().unwrap_or(0.0);
        let t1 = v.t.last().copied().unwrap_or(1.0);
        panel(path, whole, &caption, v, (t0, t1), false)?;
        let mid = 0.5 * (t0 + t1);
        let (z0, z1) = ((mid - 2.0).max(t0), (mid + 2.0).min(t1));
        panel(path, zoom, &format!("{}: {:.0}–{:.0} s", axis.axis, z0, z1), v, (z0, z1), true)?;
    }
    root.present().map_err(|x| e(&x))?;
    Ok(())
}

fn panel(
    path: &Path,
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    caption: &str,
    v: &Validation,
    (t0, t1): (f64, f64),
    with_error: bool,
) -> Result<(), String> {
    let e = |x: &dyn std::fmt::Display| format!("{}: {x}", path.display());
    let pick = |y: &[f64]| -> Vec<(f64, f64)> {
        v.t.iter()
            .zip(y)
            .filter(|(t, y)| **t >= t0 && **t <= t1 && y.is_finite())
            .map(|(t, y)| (*t, y * 1e3))
            .collect()
    };
    let measured = pick(&v.measured);
    let fitted = pick(&v.simulated);
    let error: Vec<f64> = v.measured.iter().zip(&v.simulated).map(|(a, b)| a - b).collect();
    let error = if with_error { pick(&error) } else { Vec::new() };
    let (lo, hi) = measured
        .iter()
        .chain(&fitted)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(_, y)| (a.min(y), b.max(y)));
    let (lo, hi) = if lo < hi { (lo, hi) } else { (-1.0, 1.0) };
    let pad = 0.08 * (hi - lo);
    let (t0, t1) = if t0 < t1 { (t0, t1) } else { (t0, t0 + 1.0) };
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(38)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, (lo - pad)..(hi + pad))
        .map_err(|x| e(&x))?;
    crate::plots::mesh(&mut chart, "t [s]", "velocity [mm/s]").map_err(|x| e(&x))?;
    let mut series = vec![(measured, MEASURED, "measured (encoder)", 2), (fitted, FITTED, "fitted model", 1)];
    if !error.is_empty() {
        series.push((error, ERROR, "measured − fitted", 1));
    }
    for (points, color, label, width) in series {
        let style = ShapeStyle { color: color.to_rgba(), filled: false, stroke_width: width };
        chart
            .draw_series(LineSeries::new(points, style))
            .map_err(|x| e(&x))?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 22, y)], style));
    }
    crate::plots::legend(&mut chart).map_err(|x| e(&x))?;
    Ok(())
}
