//! `crane`: runs the experiments of Khatamianfar & Savkin (2019) on the simulated crane and shows
//! what happened: logs, metrics, figures.
//!
//! Exit codes: 0 success, 2 bad input (message on stderr), 1 anything else.

mod plots;
mod report;
mod sweep;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use crane_control::Scenario;
use crane_sim::experiment::{parse_scenario, Drive, Experiment};
use crane_sim::output::{events_csv, log_csv, write_atomic};
use crane_sim::{Metrics, RunResult};

#[derive(Parser)]
#[command(
    name = "crane",
    version,
    about = "Real-time crane control (Khatamianfar & Savkin 2019) on a simulated 3D crane"
)]
#[command(
    long_about = "Without a command: the paper's fast experiment under Scenarios I, II and III, a comparison \
                        table on the terminal, and logs, metrics and figures under out/."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run one experiment.
    Run {
        /// Experiment file (TOML).
        file: PathBuf,
        /// Scenario: I (feedback only), II (+ feedforward), III (+ load-swing control).
        #[arg(long, value_parser = scenario_arg)]
        scenario: Option<Scenario>,
        /// Output directory [default: out/<experiment>-<scenario>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the metrics as JSON on stdout (and nothing else).
        #[arg(long)]
        json: bool,
    },
    /// Run an experiment under Scenarios I, II and III side by side.
    Compare {
        /// Experiment file (TOML).
        file: PathBuf,
        /// Output directory [default: out/<experiment>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the metrics as JSON on stdout, an object keyed I, II, III.
        #[arg(long)]
        json: bool,
    },
    /// Run the experiment on many cranes drawn from the [sweep] ranges (the controller stays nominal).
    Sweep {
        /// Experiment file (TOML).
        file: PathBuf,
        /// Number of runs.
        #[arg(long, default_value_t = 1000)]
        runs: u64,
        /// Seed; run i is reproducible alone from (seed, i).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Scenario of the controller [default: the file's].
        #[arg(long, value_parser = scenario_arg)]
        scenario: Option<Scenario>,
        /// Output directory [default: out/<experiment>-sweep-<scenario>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the summary as JSON on stdout (and nothing else).
        #[arg(long)]
        json: bool,
        /// Re-run one run of the sweep alone, with its full log and figures.
        #[arg(long, value_name = "INDEX")]
        replay: Option<u64>,
    },
    /// Validate an experiment: design checks (spectral radii, swing-gain condition) and planned moves.
    Check {
        /// Experiment file (TOML).
        file: PathBuf,
    },
}

fn scenario_arg(s: &str) -> Result<Scenario, String> {
    parse_scenario(s).ok_or_else(|| format!("`{s}`: must be I, II or III"))
}

/// Failure: bad input (exit 2) or anything else (exit 1).
pub(crate) enum Failure {
    BadInput(String),
    Other(String),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => default_job(),
        Some(Command::Run { file, scenario, out, json }) => {
            load(&file).and_then(|e| run_one(&e, scenario, out, json))
        }
        Some(Command::Compare { file, out, json }) => load(&file).and_then(|e| compare(&e, out, json)),
        Some(Command::Check { file }) => load(&file).and_then(|e| check(&e)),
        Some(Command::Sweep { file, runs, seed, scenario, out, json, replay }) => load(&file).and_then(|e| {
            let e = match scenario {
                Some(s) => e.with_scenario(s),
                None => e,
            };
            match replay {
                Some(i) => replay_one(&e, seed, i, out, json),
                None => sweep::sweep(&e, runs, seed, out, json),
            }
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::BadInput(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Err(Failure::Other(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
    }
}

fn load(path: &Path) -> Result<Experiment, Failure> {
    crane_sim::load(path).map_err(|e| Failure::BadInput(e.to_string()))
}

fn default_job() -> Result<(), Failure> {
    let exp = crane_sim::parse(crane_sim::FAST_TOML, "experiments/fast.toml (built in)", "fast")
        .map_err(|e| Failure::Other(format!("the built-in experiment is invalid: {e}")))?;
    compare(&exp, Some(PathBuf::from("out").join("fast")), false)
}

fn simulate(exp: &Experiment) -> Result<(RunResult, Metrics), Failure> {
    let r = crane_sim::run(exp).map_err(|e| Failure::Other(e.to_string()))?;
    let scenario = match exp.drive {
        Drive::ClosedLoop(_) => exp.scenario.name(),
        Drive::OpenLoop(_) => "open_loop",
    };
    let m = crane_sim::compute(&r, &exp.name, scenario, exp.controller.voltage_limit);
    Ok((r, m))
}

fn write_run(dir: &Path, exp: &Experiment, r: &RunResult, m: &Metrics) -> Result<Vec<PathBuf>, Failure> {
    let io = |p: &Path, e: std::io::Error| Failure::Other(format!("{}: {e}", p.display()));
    let mut files = Vec::new();
    for (name, bytes) in [
        ("log.csv", log_csv(r).into_bytes()),
        ("events.csv", events_csv(r).into_bytes()),
        ("metrics.json", serde_json::to_vec_pretty(m).map_err(|e| Failure::Other(e.to_string()))?),
    ] {
        let p = dir.join(name);
        write_atomic(&p, &bytes).map_err(|e| io(&p, e))?;
        files.push(p);
    }
    if let Drive::ClosedLoop(_) = exp.drive {
        let title = format!("{} / Scenario {}", exp.name, exp.scenario.name());
        files.extend(plots::run_figures(dir, &title, r).map_err(Failure::Other)?);
    }
    Ok(files)
}

fn run_one(
    exp: &Experiment,
    scenario: Option<Scenario>,
    out: Option<PathBuf>,
    json: bool,
) -> Result<(), Failure> {
    let exp = match scenario {
        Some(s) => exp.with_scenario(s),
        None => exp.clone(),
    };
    let (r, m) = simulate(&exp)?;
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{}-{}", exp.name, m.scenario)));
    let files = write_run(&dir, &exp, &r, &m)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&m).map_err(|e| Failure::Other(e.to_string()))?);
    } else {
        print!("{}", report::single(&exp, &m, &r));
        println!("outputs in {}: {}", dir.display(), file_names(&files));
    }
    Ok(())
}

fn file_names(files: &[PathBuf]) -> String {
    files
        .iter()
        .filter_map(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(", ")
}

fn compare(exp: &Experiment, out: Option<PathBuf>, json: bool) -> Result<(), Failure> {
    if let Drive::OpenLoop(_) = exp.drive {
        return Err(Failure::BadInput(format!(
            "{}: an [open_loop] experiment runs no controller, so there are no scenarios to compare",
            exp.name
        )));
    }
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&exp.name));
    let mut runs = Vec::new();
    for s in Scenario::ALL {
        let e = exp.with_scenario(s);
        let (r, m) = simulate(&e)?;
        if !json {
            eprintln!("scenario {:>3}: simulated {:.1} s", s.name(), m.duration_s);
        }
        write_run(&dir.join(s.name()), &e, &r, &m)?;
        runs.push((s, r, m));
    }
    let named: Vec<(&str, &RunResult)> = runs.iter().map(|(s, r, _)| (s.name(), r)).collect();
    let figs = plots::compare_figures(&dir, &exp.name, &named).map_err(Failure::Other)?;
    let mut obj = serde_json::Map::new();
    for (s, _, m) in &runs {
        obj.insert(s.name().to_string(), serde_json::to_value(m).map_err(|e| Failure::Other(e.to_string()))?);
    }
    let json_text = serde_json::to_string_pretty(&serde_json::Value::Object(obj))
        .map_err(|e| Failure::Other(e.to_string()))?;
    let p = dir.join("compare.json");
    write_atomic(&p, json_text.as_bytes()).map_err(|e| Failure::Other(format!("{}: {e}", p.display())))?;
    let metrics: Vec<&Metrics> = runs.iter().map(|(_, _, m)| m).collect();
    let table = report::comparison(exp, &metrics);
    let p = dir.join("comparison.txt");
    write_atomic(&p, table.as_bytes()).map_err(|e| Failure::Other(format!("{}: {e}", p.display())))?;
    if json {
        println!("{json_text}");
    } else {
        print!("{table}");
        println!(
            "outputs in {}: I/, II/, III/ (log.csv, metrics.json, figures), {}, compare.json, comparison.txt",
            dir.display(),
            file_names(&figs)
        );
    }
    Ok(())
}

fn check(exp: &Experiment) -> Result<(), Failure> {
    // Loading already validated everything; this prints what was checked.
    let text = report::check(exp).map_err(Failure::BadInput)?;
    print!("{text}");
    Ok(())
}

fn replay_one(
    exp: &Experiment,
    seed: u64,
    index: u64,
    out: Option<PathBuf>,
    json: bool,
) -> Result<(), Failure> {
    exp.sweep.validate(exp).map_err(|(k, m)| Failure::BadInput(format!("{}: `{k}`: {m}", exp.name)))?;
    let draw = exp.sweep.draw(seed, index);
    let mut e = exp.sweep.apply(exp, &draw, seed).map_err(Failure::Other)?;
    e.name = format!("{}-sweep-{seed}-{index}", exp.name);
    if !json {
        eprintln!("replaying run {index} of seed {seed}: {draw:?}");
    }
    run_one(&e, None, out, json)
}
