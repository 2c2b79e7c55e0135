//! Text reports for the terminal: the comparison table, a single run, the design checks.

use std::fmt::Write as _;

use crane_control::check_swing_gain;
use crane_runtime::{Metrics, RunResult};
use crane_sim::experiment::{Drive, Experiment};

fn row(s: &mut String, label: &str, values: &[String], paper: &str) {
    let _ = write!(s, "{label:<34}");
    for v in values {
        // At least one space between columns, however long a method's name or figure.
        let _ = write!(s, " {v:>11}");
    }
    let _ = writeln!(s, "   {paper}");
}

/// The table of `crane compare`: one column per scenario, the paper's figures beside.
pub fn comparison(exp: &Experiment, m: &[&Metrics]) -> String {
    let mut s = String::new();
    let lab = crane_model::CraneParams::default();
    let crane =
        if exp.plant.params == lab { "simulated crane Table 1" } else { "the file's simulated crane" };
    let gains = if exp.description.gains.axes == crane_control::controller::TABLE_3 {
        "Table 3"
    } else {
        "the file's"
    };
    let _ =
        writeln!(s, "{}: {} moves planned, {crane}, controller gains {gains}", exp.name, m[0].moves_planned);
    // A method that did not complete the plan is marked in the head and named below the table.
    let head: Vec<String> =
        m.iter().map(|m| if m.completed() { m.method.clone() } else { format!("{}*", m.method) }).collect();
    row(&mut s, "", &head, "paper, experiment (notes §8)");
    row(&mut s, "outcome", &m.iter().map(|m| m.outcome.clone()).collect::<Vec<_>>(), "");
    row(
        &mut s,
        "moves arrived",
        &m.iter().map(|m| format!("{}/{}", m.moves_arrived, m.moves_planned)).collect::<Vec<_>>(),
        "",
    );
    let f = |v: f64, d: usize| if v.is_finite() { format!("{v:.d$}") } else { "-".to_string() };
    let paper_fast = exp.name.contains("fast");
    row(
        &mut s,
        "max swing x / y [deg]",
        &m.iter()
            .map(|m| format!("{}/{}", f(m.max_swing_deg.x, 2), f(m.max_swing_deg.y, 2)))
            .collect::<Vec<_>>(),
        if paper_fast { "~5 / ~5 / ~2 (I / II / III)" } else { "" },
    );
    row(
        &mut s,
        "residual swing x / y [deg]",
        &m.iter()
            .map(|m| format!("{}/{}", f(m.residual_swing_deg.x, 2), f(m.residual_swing_deg.y, 2)))
            .collect::<Vec<_>>(),
        "",
    );
    let opt = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
    row(
        &mut s,
        "arrival swing, worst [deg]",
        &m.iter().map(|m| opt(m.arrival_swing_deg, 2)).collect::<Vec<_>>(),
        "",
    );
    row(
        &mut s,
        "settled under 0.3 deg after [s]",
        &m.iter().map(|m| opt(m.settle_time_s, 2)).collect::<Vec<_>>(),
        "- : some dwell ends above",
    );
    row(
        &mut s,
        "longest move [s]",
        &m.iter()
            .map(|m| opt(m.move_time_s.iter().filter_map(|t| t.actual).reduce(f64::max), 2))
            .collect::<Vec<_>>(),
        "",
    );
    figure_rows(&mut s, m, exp.description.command_limit);
    for m in m.iter().filter(|m| !m.completed()) {
        let fault = m.fault.as_ref().map_or(String::new(), |f| {
            format!(" ({} {} detected at {:.2} s)", f.kind, f.channel, f.detected_at_s)
        });
        let _ = writeln!(
            s,
            "* {} did not complete the plan: {}{fault}, {} of {} moves arrived, so no final or settled error ('-')",
            m.method, m.outcome, m.moves_arrived, m.moves_planned
        );
    }
    let _ = writeln!(
        s,
        "(Simulation of the identified model: the ordering should match the paper, not the absolute numbers.)"
    );
    s
}

/// Summary of one run.
pub fn single(exp: &Experiment, m: &Metrics, r: &RunResult) -> String {
    let mut s = String::new();
    let u = exp.description.crane.command_units();
    // A move that did not arrive has no error, a run that never dwelt no residual swing (NaN
    // inside, null in JSON): "-", never a number.
    let mm = |v: f64| if v.is_finite() { format!("{v:.3}") } else { "-".to_string() };
    if let Some(op) = &m.manual {
        // An operator's run has no planned moves: it is judged by its releases of the stick.
        let _ = writeln!(
            s,
            "{} / method {}: {:.2} s simulated, {}; an operator's run, {} releases of the stick",
            exp.name, m.method, m.duration_s, m.outcome, op.releases
        );
        let list =
            |v: &[f64], f: &dyn Fn(f64) -> String| v.iter().map(|x| f(*x)).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "  release to still   {} s (the load within 0.3 deg for good; - never)",
            list(&op.release_to_still_s, &|v| if v.is_finite() { format!("{v:.2}") } else { "-".into() })
        );
        let _ = writeln!(
            s,
            "  release travel     {} mm (the farthest the trolley went from where it was released)",
            list(&op.release_travel_m, &|v| format!("{:.1}", v * 1e3))
        );
        let _ = writeln!(
            s,
            "  max swing          x {:.3} deg, y {:.3} deg",
            m.max_swing_deg.x, m.max_swing_deg.y
        );
        let _ = writeln!(
            s,
            "  max command        x {:.2} {}, y {:.2} {}, l {:.2} {}",
            m.max_command.x, u[0], m.max_command.y, u[1], m.max_command.l, u[2]
        );
        for e in &r.events {
            let _ = writeln!(s, "  event t = {:.2} s  {}: {}", e.t, e.kind.name(), e.kind);
        }
        return s;
    }
    let _ = writeln!(
        s,
        "{} / method {}: {:.2} s simulated, {}; {} of {} moves arrived",
        exp.name, m.method, m.duration_s, m.outcome, m.moves_arrived, m.moves_planned
    );
    let _ =
        writeln!(s, "  max swing          x {:.3} deg, y {:.3} deg", m.max_swing_deg.x, m.max_swing_deg.y);
    let _ = writeln!(
        s,
        "  residual swing     x {} deg, y {} deg",
        mm(m.residual_swing_deg.x),
        mm(m.residual_swing_deg.y)
    );
    let _ = writeln!(
        s,
        "  final error        x {} mm, y {} mm, l {} mm",
        mm(m.final_error_mm.x),
        mm(m.final_error_mm.y),
        mm(m.final_error_mm.l)
    );
    let opt = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.3}"));
    let _ = writeln!(
        s,
        "  arrival swing      {} deg, settled under 0.3 deg after {} s",
        opt(m.arrival_swing_deg),
        opt(m.settle_time_s)
    );
    let _ = writeln!(
        s,
        "  settled error      x {} mm, y {} mm, l {} mm (end of the dwells)",
        mm(m.settled_error_mm.x),
        mm(m.settled_error_mm.y),
        mm(m.settled_error_mm.l)
    );
    let _ = writeln!(
        s,
        "  max tracking error x {} mm, y {} mm, l {} mm",
        mm(m.max_tracking_error_mm.x),
        mm(m.max_tracking_error_mm.y),
        mm(m.max_tracking_error_mm.l)
    );
    let _ = writeln!(
        s,
        "  max command        x {:.2} {}, y {:.2} {}, l {:.2} {}",
        m.max_command.x, u[0], m.max_command.y, u[1], m.max_command.l, u[2]
    );
    if let Some(t) = m.solve_time_us {
        let _ = writeln!(
            s,
            "  solve time         median {:.2} ms, p99 {:.2} ms, max {:.2} ms, {} steps over 10 ms, {} fallbacks",
            t.median / 1e3,
            t.p99 / 1e3,
            t.max / 1e3,
            t.over_10ms,
            t.fallback_steps
        );
    }
    let _ = writeln!(
        s,
        "  re-plans           {} ({} extended, largest +{:.2} s)",
        m.replans.count, m.replans.extended, m.replans.largest_extension_s
    );
    for e in &r.events {
        let _ = writeln!(s, "  event t = {:.2} s  {}: {}", e.t, e.kind.name(), e.kind);
    }
    s
}

/// The comparison's rows of errors, commands, solve times and re-plans, one column per method;
/// the commands in their drives' units, beside the drives' limits `command_limit`.
fn figure_rows(s: &mut String, m: &[&Metrics], command_limit: [f64; 3]) {
    // Large figures (the effort of a drive in newtons) in scientific notation, to fit a column.
    let f = |v: f64, d: usize| match v {
        v if !v.is_finite() => "-".to_string(),
        v if v.abs() >= 1e7 => format!("{v:.4e}"),
        v => format!("{v:.d$}"),
    };
    let u = m[0].command_unit;
    let units = [u.x, u.y, u.l];
    for (label, get) in [
        ("final error x [mm]", (|m: &Metrics| m.final_error_mm.x) as fn(&Metrics) -> f64),
        ("final error y [mm]", |m| m.final_error_mm.y),
        ("final error l [mm]", |m| m.final_error_mm.l),
        ("settled error x [mm]", |m| m.settled_error_mm.x),
        ("settled error y [mm]", |m| m.settled_error_mm.y),
        ("load error at arrival x [mm]", |m| m.final_load_error_mm.x),
        ("load error at arrival y [mm]", |m| m.final_load_error_mm.y),
        ("load error settled x [mm]", |m| m.settled_load_error_mm.x),
        ("load error settled y [mm]", |m| m.settled_load_error_mm.y),
        ("max tracking error x [mm]", |m| m.max_tracking_error_mm.x),
        ("max tracking error y [mm]", |m| m.max_tracking_error_mm.y),
        ("max tracking error l [mm]", |m| m.max_tracking_error_mm.l),
        ("rms tracking error x [mm]", |m| m.rms_tracking_error_mm.x),
    ] {
        let paper = match label {
            "final error x [mm]" | "final error y [mm]" => "< 1 with feedforward (II, III)",
            _ => "",
        };
        row(s, label, &m.iter().map(|m| f(get(m), 3)).collect::<Vec<_>>(), paper);
    }
    let axes = ["x", "y", "l"];
    for i in 0..3 {
        let cells: Vec<String> = m.iter().map(|m| f(m.max_command.to_array()[i], 3)).collect();
        let note = format!("within ±{} (limit)", command_limit[i]);
        row(s, &format!("max |u_{}| [{}]", axes[i], units[i]), &cells, &note);
    }
    for i in 0..2 {
        let cells: Vec<String> =
            m.iter().map(|m| f([m.command_effort.x, m.command_effort.y][i], 3)).collect();
        row(s, &format!("effort {}, int u^2 dt [{}^2 s]", axes[i], units[i]), &cells, "");
    }
    if m.iter().any(|m| m.solve_time_us.is_some()) {
        row(
            s,
            "solve time median / max [ms]",
            &m.iter()
                .map(|m| {
                    m.solve_time_us
                        .map_or("-".into(), |t| format!("{}/{}", f(t.median / 1e3, 1), f(t.max / 1e3, 1)))
                })
                .collect::<Vec<_>>(),
            "wall clock, this machine",
        );
    }
    row(
        s,
        "moves ending within 1 mm (x, y)",
        &m.iter().map(|m| format!("{}/{}", m.moves_within_1mm, m.moves_planned)).collect::<Vec<_>>(),
        "",
    );
    row(
        s,
        "re-plans (extended)",
        &m.iter().map(|m| format!("{} ({})", m.replans.count, m.replans.extended)).collect::<Vec<_>>(),
        "",
    );
    row(
        s,
        "re-plan cycles, most",
        &m.iter().map(|m| m.replans.max_cycles.to_string()).collect::<Vec<_>>(),
        "at most 15",
    );
}

/// The design checks and the planned moves.
pub fn check(exp: &Experiment) -> Result<String, String> {
    let mut s = String::new();
    let _ = writeln!(s, "{}: valid", exp.name);
    let report = crane_control::check(&exp.controller()).map_err(|e| e.to_string())?;
    let _ = writeln!(s, "design checks (section 4), Ts = {} s:", exp.ts());
    let _ = writeln!(s, "  axis   rho(A-BK)  rho(A-LC)  rho(A-BK-LC)   all must be < 1");
    for (name, a) in ["x", "y", "l"].iter().zip(report.axes) {
        let _ = writeln!(
            s,
            "  {name:<5} {:>10.4} {:>10.4} {:>13.4}",
            a.tracking, a.estimation, a.controller_error
        );
    }
    let _ = writeln!(s, "  swing observer rho(A_O - L_O C_O) = {:.4}", report.swing_observer);
    let _ = writeln!(s, "method {}: {}", exp.method.name, exp.method.summary);
    match &exp.drive {
        Drive::ClosedLoop(plan) => {
            let v = plan.max_hoist_speed();
            let cfg = exp.controller().with_switches(true, true);
            let verdict = match check_swing_gain(&cfg, v) {
                Ok(()) => "holds".to_string(),
                Err(e) => format!("FAILS: {e}"),
            };
            let _ = writeln!(
                s,
                "swing-gain condition (43): k_theta = [{}, {}] >= 1.5*|l'|max = {:.4} m/s: {verdict}",
                exp.description.gains.swing_gain[0],
                exp.description.gains.swing_gain[1],
                1.5 * v
            );
            let lim = plan.limits();
            let _ = writeln!(
                s,
                "limits: v_max {} m/s, a_max {} m/s^2, hoist {} m/s, {} m/s^2",
                lim.v_max, lim.a_max, lim.v_hoist_max, lim.a_hoist_max
            );
            let _ = writeln!(s, "planned moves:");
            let _ = writeln!(
                s,
                "  #   from (x, y) [m]      to (x, y) [m]        rope [m]            t_b [s]  t_f [s]  v [m/s]  a [m/s^2]  dwell [s]"
            );
            for (i, m) in plan.moves().iter().enumerate() {
                let x = m.trolley(0);
                let y = m.trolley(1);
                let v = x.velocity_peak().abs().max(y.velocity_peak().abs());
                let a = x.accel_peak().abs().max(y.accel_peak().abs());
                let _ = writeln!(
                    s,
                    "  {:<3} ({:.3}, {:.3})       ({:.3}, {:.3})       {:.3}->{:.3}->{:.3}   {:>6.2}   {:>6.2}   {:>6.3}   {:>8.4}   {:>7.2}",
                    i + 1,
                    m.from[0],
                    m.from[1],
                    m.to[0],
                    m.to[1],
                    m.rope_start,
                    m.rope_lift,
                    m.rope_end,
                    m.t_b,
                    m.t_f,
                    v,
                    a,
                    m.dwell
                );
            }
            let _ = writeln!(s, "nominal duration {:.2} s", plan.nominal_duration());
        }
        Drive::OpenLoop(schedule) => {
            let _ = writeln!(s, "open loop: {} schedule rows, no controller runs", schedule.len());
        }
    }
    Ok(s)
}
