//! `crane`: runs the experiments of Khatamianfar & Savkin (2019) on the simulated crane and shows
//! what happened: logs, metrics, figures.
//!
//! Exit codes: 0 success; 2 bad input (message on stderr); 3 the runs were simulated and their
//! outputs written, but the crane did not complete the plan (a fault stop, an end stop, the run
//! cut short, a stop asked for) in `run`, `control`, under some method in `compare`, or in some
//! run of a `sweep`, or `serve-plant`'s session ended by its watchdog or a stop; 4 `control`
//! lost its link to the crane (outputs written); 1 anything else. A closed standard output
//! (`crane ... | head`) ends the command quietly.

mod args;
mod identify;
mod link;
mod outdir;
mod plots;
mod progress;
mod replay;
mod report;
mod serve;
mod sweep;
mod view;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use crane_methods::MethodSpec;
use crane_runtime::output::{events_csv, write_atomic, LOG_FORMATS};
use crane_runtime::{Metrics, RunResult};
use crane_sim::experiment::{parse_scenario, Drive, Experiment, Purpose};
use crane_sim::paired::Targets;
use crane_sim::sampling::DesignKind;
use crane_sim::shard::Shard;

#[derive(Parser)]
#[command(
    name = "crane",
    version,
    about = "Real-time crane control (Khatamianfar & Savkin 2019) on a simulated 3D crane"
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
        #[command(flatten)]
        method: MethodChoice,
        /// Output directory [default: out/EXPERIMENT-METHOD].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the metrics as JSON on stdout (and nothing else).
        #[arg(long)]
        json: bool,
        /// Write view.html too (as `crane view` does).
        #[arg(long)]
        view: bool,
    },
    /// Run an experiment under several methods side by side.
    Compare {
        /// Experiment file (TOML).
        file: PathBuf,
        /// Methods to compare, comma separated [default: the registered methods marked compared].
        #[arg(long, value_delimiter = ',', value_parser = args::method_arg())]
        methods: Vec<&'static MethodSpec>,
        /// Output directory [default: out/EXPERIMENT].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the metrics as JSON on stdout, an object keyed by method.
        #[arg(long)]
        json: bool,
        /// Write view.html too, the methods side by side (as `crane view` does).
        #[arg(long)]
        view: bool,
        #[command(flatten)]
        progress: progress::Choice,
    },
    /// Write a self-contained HTML page of a run's (or a comparison's) directory: the crane in
    /// 3D animated from the log, a time slider and linked plots; works offline.
    View {
        /// The directory `crane run` or `crane compare` wrote.
        #[arg(value_name = "RUN_DIR")]
        dir: PathBuf,
        /// The page [default: RUN_DIR/view.html].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run the experiment on many cranes drawn from the [sweep] ranges (the controller stays nominal).
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Sweep {
        #[command(subcommand)]
        merge: Option<SweepCommand>,
        /// Experiment file (TOML).
        #[arg(required = true)]
        file: Option<PathBuf>,
        /// Number of runs.
        #[arg(long, default_value_t = 1000, value_parser = args::runs, allow_hyphen_values = true)]
        runs: u64,
        /// Seed; run i is reproducible alone from (seed, i).
        #[arg(long, default_value_t = 0, value_parser = args::seed, allow_hyphen_values = true)]
        seed: u64,
        #[command(flatten)]
        method: MethodChoice,
        /// Run every one of these methods on the same cranes, comma separated, the first the
        /// baseline: DIR/METHOD/ each (a sweep's outputs), paired.json, paired.csv and
        /// paired_differences.png [default out: out/EXPERIMENT-paired-A-B-...].
        #[arg(long, value_delimiter = ',', value_parser = args::method_arg(),
              conflicts_with_all = ["method", "scenario", "replay"])]
        methods: Vec<&'static MethodSpec>,
        /// How the runs spread over the `[sweep]` ranges: uniform (independent draws per run),
        /// lhs (a Latin hypercube over the N runs) or sobol (a digitally shifted Sobol sequence).
        #[arg(long, default_value = "uniform", value_parser = DesignKind::parse)]
        design: DesignKind,
        /// With --methods: the targets whose runs are counted, e.g. swing_deg=0.3,error_mm=0.3
        /// (arrival swing in degrees and final error in millimetres; default both 0.3).
        #[arg(long, value_parser = Targets::parse, requires = "methods")]
        targets: Option<Targets>,
        /// Output directory [default: out/EXPERIMENT-sweep-METHOD].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the summary as JSON on stdout (and nothing else).
        #[arg(long)]
        json: bool,
        /// Re-run one run of the sweep alone, with its full log and figures.
        #[arg(long, value_name = "INDEX", value_parser = args::replay, allow_hyphen_values = true)]
        replay: Option<u64>,
        /// Run only shard K of N (1-based) of the runs, a contiguous slice of their indices: writes
        /// `shard.json` (for `crane sweep merge`) and the slice's runs.csv and runs.json.
        #[arg(long, value_name = "K/N", value_parser = Shard::parse, conflicts_with = "replay")]
        shard: Option<Shard>,
        #[command(flatten)]
        progress: progress::Choice,
    },
    /// Fit the axis model (7)-(9) with Coulomb friction (15) to a measured log; writes a `[crane]` fragment.
    Identify(identify::Args),
    /// Serve the file's simulated crane in real time over UDP (docs/protocol.md), with a watchdog.
    ServePlant(link::ServeArgs),
    /// Run the file's controller in real time against a crane over UDP (docs/protocol.md).
    Control(link::ControlArgs),
    /// Drive the file's simulated crane live from a browser: manual jog with the method's sway
    /// suppression, click-to-target moves, live plots; loopback only unless --public.
    Serve(serve::ServeArgs),
    /// Validate an experiment: design checks (spectral radii, swing-gain condition) and planned moves.
    Check {
        /// Experiment file (TOML).
        file: PathBuf,
    },
    /// Design the gains for the crane of an experiment file: feedback, observer, swing observer and
    /// swing gain, with the checks of section 4 and the gain margins; prints a `[controller]` section.
    Design {
        /// Experiment file (TOML); its own gains are ignored.
        file: PathBuf,
        /// Two real poles of A-BK for every axis [rad/s, negative], e.g. --poles -8,-8 [default: the
        /// bandwidth rule of `crane_sim::design`].
        // Hyphen values: `-8,-8` is not one number, which is all `allow_negative_numbers` takes.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true, conflicts_with = "lqr")]
        poles: Option<Vec<f64>>,
        /// LQR weights instead of poles: position [1/m^2], velocity [1/(m/s)^2], command [1/unit^2].
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        lqr: Option<Vec<f64>>,
        /// Two real poles of A-LC [rad/s, negative] [default: 2.5 times the feedback's].
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        observer_poles: Option<Vec<f64>>,
        /// Damping ratio the swing gain (39) gives the pendulum, in (0, 2] (as Table 3's gain does on
        /// the lab rig).
        #[arg(long, default_value_t = 0.07, allow_negative_numbers = true)]
        swing_damping: f64,
        /// Write the `[controller]` section to this file (atomically) instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// `crane sweep`'s subcommands.
#[derive(Subcommand)]
enum SweepCommand {
    /// Merge the directories of every shard of a sweep (`crane sweep FILE --shard K/N`) into the
    /// outputs the unsharded sweep writes; refuses shards of different files, ranges, methods,
    /// seeds, run counts or versions, and a set missing a shard or holding one twice.
    Merge {
        /// The shards' output directories, each with its `shard.json`, in any order.
        #[arg(required = true, value_name = "DIR")]
        dirs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long)]
        out: PathBuf,
        /// Print the summary as JSON on stdout (and nothing else).
        #[arg(long)]
        json: bool,
    },
}

/// The command line, its help naming what the registry holds: what bare `crane` runs, the
/// methods `compare` runs by default (the registered ones marked compared) and the method a file
/// that names none runs.
fn parse_args() -> Cli {
    let cmd = Cli::command()
        .long_about(args::default_job_help())
        .mut_subcommand("compare", |c| c.mut_arg("methods", |a| a.help(args::compare_methods_help())))
        .mut_subcommand("run", |c| c.mut_arg("method", |a| a.help(args::method_help())))
        .mut_subcommand("sweep", |c| c.mut_arg("method", |a| a.help(args::method_help())));
    Cli::from_arg_matches(&cmd.get_matches()).unwrap_or_else(|e| e.exit())
}

/// The method of `crane run` and `crane sweep`: `--method`, or the paper's `--scenario` alias.
#[derive(clap::Args)]
pub(crate) struct MethodChoice {
    /// Control method [default: the file's, else the registry's default].
    #[arg(long, value_parser = args::method_arg(), conflicts_with = "scenario")]
    method: Option<&'static MethodSpec>,
    /// The paper's scenario, an alias of --method: I, II or III.
    #[arg(long, value_parser = scenario_arg)]
    scenario: Option<&'static MethodSpec>,
}

impl MethodChoice {
    /// The method asked for, if any.
    pub(crate) fn chosen(&self) -> Option<&'static MethodSpec> {
        self.method.or(self.scenario)
    }
}

fn scenario_arg(s: &str) -> Result<&'static MethodSpec, String> {
    parse_scenario(s).ok_or_else(|| format!("`{s}`: must be I, II or III"))
}

/// Failure: bad input (exit 2), a run the crane did not complete (exit 3), a lost link to a
/// crane (exit 4), a closed standard output (quiet, exit 0) or anything else (exit 1).
pub(crate) enum Failure {
    BadInput(String),
    Incomplete(String),
    LinkLost(String),
    ClosedPipe,
    Other(String),
}

/// Writes to standard output; a closed pipe or a full disk is a [`Failure`], never a panic.
pub(crate) fn emit(text: &str) -> Result<(), Failure> {
    use std::io::Write as _;
    let mut o = std::io::stdout().lock();
    o.write_all(text.as_bytes()).and_then(|_| o.flush()).map_err(|e| match e.kind() {
        std::io::ErrorKind::BrokenPipe => Failure::ClosedPipe,
        _ => Failure::Other(format!("writing to standard output: {e}")),
    })
}

/// `print!` that returns a [`Failure`] instead of panicking.
macro_rules! out {
    ($($a:tt)*) => { $crate::emit(&format!($($a)*))? };
}
/// `println!` that returns a [`Failure`] instead of panicking.
macro_rules! outln {
    ($($a:tt)*) => { $crate::emit(&format!("{}\n", format!($($a)*)))? };
}
/// `eprintln!` that ignores a closed standard error.
macro_rules! errln {
    ($($a:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($a)*);
    }};
}
pub(crate) use errln;
pub(crate) use outln;

/// Set by the first Ctrl-C or SIGTERM: work stops at the next safe point and keeps what is done.
pub(crate) static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// True once Ctrl-C or SIGTERM was received.
pub(crate) fn interrupted() -> bool {
    STOP.load(std::sync::atomic::Ordering::SeqCst)
}

fn main() -> ExitCode {
    // The first Ctrl-C or SIGTERM asks to stop at the next safe point; the second forces the exit.
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, std::sync::atomic::Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    let cli = parse_args();
    let result = match cli.command {
        None => default_job(),
        Some(Command::Run { file, method, out, json, view }) => load(&file)
            .and_then(|e| with_method(e, method.chosen()))
            .and_then(|e| run_one(&e, out, json, &Frame { view, ..Frame::default() })),
        Some(Command::Compare { file, methods, out, json, view, progress }) => {
            load(&file).and_then(|e| compare(&e, &methods, out, json, view, progress.mode()))
        }
        Some(Command::View { dir, out }) => view::command(&dir, out),
        Some(Command::Check { file }) => load(&file).and_then(|e| check(&e)),
        Some(Command::ServePlant(args)) => link::serve(args),
        Some(Command::Control(args)) => link::control(args),
        Some(Command::Serve(args)) => serve::serve(args),
        Some(Command::Identify(args)) => identify::run(args),
        Some(Command::Design { file, poles, lqr, observer_poles, swing_damping, out }) => {
            design(&file, poles, lqr, observer_poles, swing_damping, out)
        }
        Some(Command::Sweep { merge: Some(SweepCommand::Merge { dirs, out, json }), .. }) => {
            sweep::merge(&dirs, &out, json)
        }
        Some(Command::Sweep {
            merge: None,
            file,
            runs,
            seed,
            method,
            methods,
            design,
            targets,
            out,
            json,
            replay,
            shard,
            progress,
        }) => {
            // clap requires FILE without a subcommand.
            let file = file.unwrap_or_default();
            load_file(&file, Purpose::Run).and_then(|loaded| {
                let cfg = loaded.sweep.unwrap_or_default();
                let runs = sweep::Runs { total: runs, seed, shard, design };
                if !methods.is_empty() {
                    let exps = methods
                        .iter()
                        .map(|m| with_method(loaded.experiment.clone(), Some(m)))
                        .collect::<Result<Vec<_>, _>>()?;
                    let targets = targets.unwrap_or_default();
                    return sweep::paired(&exps, &cfg, runs, targets, out, json, progress.mode());
                }
                let e = with_method(loaded.experiment, method.chosen())?;
                match replay {
                    Some(i) => replay::replay(
                        &e,
                        &cfg,
                        &crane_sim::sampling::Design { kind: design, seed, runs: runs.total },
                        i,
                        out,
                        json,
                    ),
                    None => sweep::sweep(&e, &cfg, runs, out, json, progress.mode()),
                }
            })
        }
    };
    match result {
        Ok(()) | Err(Failure::ClosedPipe) => ExitCode::SUCCESS,
        Err(Failure::BadInput(m)) => {
            errln!("error: {m}");
            ExitCode::from(2)
        }
        Err(Failure::Incomplete(m)) => {
            errln!("{m}");
            ExitCode::from(3)
        }
        Err(Failure::LinkLost(m)) => {
            errln!("error: {m}");
            ExitCode::from(4)
        }
        Err(Failure::Other(m)) => {
            errln!("error: {m}");
            ExitCode::from(1)
        }
    }
}

/// The one loader: the experiment file (and its `[sweep]`), its warnings printed.
fn load_file(path: &Path, purpose: Purpose) -> Result<crane_sim::Loaded, Failure> {
    let loaded = crane_sim::experiment::load(path, purpose).map_err(|e| Failure::BadInput(e.to_string()))?;
    for w in &loaded.experiment.warnings {
        errln!("warning: {w}");
    }
    Ok(loaded)
}

pub(crate) fn load(path: &Path) -> Result<Experiment, Failure> {
    Ok(load_file(path, Purpose::Run)?.experiment)
}

pub(crate) fn with_method(
    exp: Experiment,
    method: Option<&'static MethodSpec>,
) -> Result<Experiment, Failure> {
    match method {
        Some(m) => exp.with_method(m.name).map_err(|e| Failure::BadInput(format!("{}: {e}", exp.name))),
        None => Ok(exp),
    }
}

fn default_job() -> Result<(), Failure> {
    let exp = crane_sim::parse(crane_sim::FAST_TOML, "experiments/fast.toml (built in)", "fast")
        .map_err(|e| Failure::Other(format!("the built-in experiment is invalid: {e}")))?;
    // The paper's comparison and the method the README recommends.
    let chosen: Vec<&'static MethodSpec> = args::DEFAULT_JOB
        .iter()
        .map(|n| {
            crane_methods::find(n).ok_or_else(|| Failure::Other(format!("method {n} is not registered")))
        })
        .collect::<Result<_, _>>()?;
    compare(
        &exp,
        &chosen,
        Some(PathBuf::from("out").join("fast")),
        false,
        false,
        progress::Mode::Auto.resolved(),
    )
}

fn simulate(exp: &Experiment) -> Result<(RunResult, Metrics), Failure> {
    let r = crane_sim::run(exp).map_err(|e| Failure::Other(e.to_string()))?;
    let m = r.metrics.clone();
    Ok((r, m))
}

pub(crate) fn write_run(
    dir: &Path,
    exp: &Experiment,
    r: &RunResult,
    m: &Metrics,
) -> Result<Vec<PathBuf>, Failure> {
    let other = |e: String| Failure::Other(e);
    let mut outputs: Vec<(&str, Vec<u8>)> = Vec::new();
    for f in LOG_FORMATS {
        outputs.push((f.file_name(), f.render(&r.log).map_err(other)?));
    }
    outputs.push(("events.csv", events_csv(&r.events).map_err(other)?));
    outputs.push(("metrics.json", serde_json::to_vec_pretty(m).map_err(|e| Failure::Other(e.to_string()))?));
    outputs.push(("scene.json", view::scene_json(exp, r)?));
    let mut files = Vec::new();
    for (name, bytes) in outputs {
        let p = dir.join(name);
        write_atomic(&p, &bytes).map_err(|e| Failure::Other(format!("{}: {e}", p.display())))?;
        files.push(p);
    }
    // An open-loop run too: the figures of what it measured and commanded.
    let title = format!("{} / method {}", exp.name, exp.method_name());
    let d = &exp.description;
    files.extend(plots::run_figures(dir, &title, r, d).map_err(Failure::Other)?);
    Ok(files)
}

/// What a caller puts around a run's report: text before it, and the JSON object its metrics go
/// in (as `metrics`; without one, the metrics alone).
#[derive(Default)]
struct Frame {
    text: String,
    json: Option<serde_json::Value>,
    /// Write view.html too.
    view: bool,
}

fn run_one(exp: &Experiment, out: Option<PathBuf>, json: bool, frame: &Frame) -> Result<(), Failure> {
    // The directory's lock is taken before the simulation: a second run into it is refused at
    // once, not after it too has simulated (and then replaces the first's outputs).
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(format!("{}-{}", exp.name, exp.method_name())));
    let set = outdir::OutputSet::begin(&dir)?;
    let (r, m) = simulate(exp)?;
    let mut files = write_run(set.path(), exp, &r, &m)?;
    if frame.view {
        let p = set.path().join(view::FILE);
        view::write(set.path(), &p, &exp.name)?;
        files.push(p);
    }
    set.unless_interrupted()?.commit()?;
    if json {
        let text = match frame.json.clone() {
            None => serde_json::to_string_pretty(&m),
            Some(mut framed) => serde_json::to_value(&m).and_then(|v| {
                framed["metrics"] = v;
                serde_json::to_string_pretty(&framed)
            }),
        };
        outln!("{}", text.map_err(|e| Failure::Other(e.to_string()))?);
    } else {
        out!("{}{}", frame.text, report::single(exp, &m, &r));
        outln!("outputs in {}: {}", dir.display(), file_names(&files));
    }
    unless_incomplete(exp, &m, &dir)
}

/// A run that did not complete its plan is [`Failure::Incomplete`], naming why and where its
/// events are.
pub(crate) fn unless_incomplete(exp: &Experiment, m: &Metrics, dir: &Path) -> Result<(), Failure> {
    if m.completed() {
        return Ok(());
    }
    Err(Failure::Incomplete(format!(
        "{}: the crane did not complete the plan ({}; {} of {} moves arrived); see {}",
        exp.name,
        m.outcome,
        m.moves_arrived,
        m.moves_planned,
        dir.join("events.csv").display()
    )))
}

pub(crate) fn file_names(files: &[PathBuf]) -> String {
    files
        .iter()
        .filter_map(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join(", ")
}

fn compare(
    exp: &Experiment,
    chosen: &[&'static MethodSpec],
    out: Option<PathBuf>,
    json: bool,
    view: bool,
    progress: progress::Mode,
) -> Result<(), Failure> {
    if let Drive::OpenLoop(_) = exp.drive {
        return Err(Failure::BadInput(format!(
            "{}: an [open_loop] experiment runs no controller, so there are no methods to compare",
            exp.name
        )));
    }
    // The default set leaves out, with its reason, a method this crane cannot run (Scenario I on a
    // hoist that only the feedforward holds); a method asked for by name is refused instead.
    let mut left_out = Vec::new();
    let (chosen, exps): (Vec<&MethodSpec>, Vec<Experiment>) = if chosen.is_empty() {
        let mut kept = (Vec::new(), Vec::new());
        for spec in crane_methods::METHODS.iter().filter(|m| m.compared) {
            match with_method(exp.clone(), Some(spec)) {
                Ok(e) => {
                    kept.0.push(spec);
                    kept.1.push(e);
                }
                Err(Failure::BadInput(m)) => left_out.push(m),
                Err(other) => return Err(other),
            }
        }
        kept
    } else {
        let exps =
            chosen.iter().map(|spec| with_method(exp.clone(), Some(spec))).collect::<Result<_, _>>()?;
        (chosen.to_vec(), exps)
    };
    for l in &left_out {
        errln!("warning: left out of the comparison: {l}");
    }
    let target = out.unwrap_or_else(|| PathBuf::from("out").join(&exp.name));
    let set = outdir::OutputSet::begin(&target)?;
    let dir = set.path().to_path_buf();
    // The methods run side by side, one thread each (each run is independent and deterministic).
    let bar = progress::Progress::start("compare", "methods", progress, exps.len() as u64);
    let results: Vec<Result<(RunResult, Metrics), Failure>> = std::thread::scope(|scope| {
        let bar = &bar;
        let handles: Vec<_> = exps
            .iter()
            .map(|e| {
                scope.spawn(move || {
                    let r = simulate(e);
                    bar.finished(r.is_err(), r.as_ref().is_ok_and(|(_, m)| !m.completed()));
                    r
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(Failure::Other("a simulation thread panicked".into()))))
            .collect()
    });
    bar.finish(interrupted());
    if interrupted() {
        return Err(Failure::Other(format!("interrupted: {} left as it was", target.display())));
    }
    let mut runs = Vec::new();
    for ((spec, e), result) in chosen.iter().zip(&exps).zip(results) {
        let (r, m) = result?;
        if !json {
            errln!("method {:>6}: simulated {:.1} s", spec.name, m.duration_s);
        }
        write_run(&dir.join(spec.name), e, &r, &m)?;
        runs.push((spec.name, r, m));
    }
    let named: Vec<(&str, &RunResult)> = runs.iter().map(|(s, r, _)| (*s, r)).collect();
    let figs = plots::compare_figures(&dir, &exp.name, &named).map_err(Failure::Other)?;
    let mut obj = serde_json::Map::new();
    for (s, _, m) in &runs {
        obj.insert(s.to_string(), serde_json::to_value(m).map_err(|e| Failure::Other(e.to_string()))?);
    }
    let json_text = serde_json::to_string_pretty(&serde_json::Value::Object(obj))
        .map_err(|e| Failure::Other(e.to_string()))?;
    let p = dir.join("compare.json");
    write_atomic(&p, json_text.as_bytes()).map_err(|e| Failure::Other(format!("{}: {e}", p.display())))?;
    let metrics: Vec<&Metrics> = runs.iter().map(|(_, _, m)| m).collect();
    let mut table = report::comparison(exp, &metrics);
    for l in &left_out {
        table.push_str(&format!("left out: {l}\n"));
    }
    let p = dir.join("comparison.txt");
    write_atomic(&p, table.as_bytes()).map_err(|e| Failure::Other(format!("{}: {e}", p.display())))?;
    let mut figs = figs;
    if view {
        let p = dir.join(view::FILE);
        view::write(&dir, &p, &exp.name)?;
        figs.push(p);
    }
    set.unless_interrupted()?.commit()?;
    let dir = target;
    if json {
        outln!("{json_text}");
    } else {
        out!("{table}");
        let subdirs: Vec<String> = runs.iter().map(|(s, _, _)| format!("{s}/")).collect();
        outln!(
            "outputs in {}: {} (log.csv, log.json, metrics.json, figures), {}, compare.json, comparison.txt",
            dir.display(),
            subdirs.join(", "),
            file_names(&figs)
        );
    }
    let short: Vec<String> = runs
        .iter()
        .filter(|(_, _, m)| !m.completed())
        .map(|(s, _, m)| {
            format!("{s} ({}, {} of {} moves arrived)", m.outcome, m.moves_arrived, m.moves_planned)
        })
        .collect();
    if !short.is_empty() {
        return Err(Failure::Incomplete(format!(
            "{}: not every method completed the plan: {}; see the events.csv of each in {}",
            exp.name,
            short.join(", "),
            dir.display()
        )));
    }
    Ok(())
}

fn check(exp: &Experiment) -> Result<(), Failure> {
    // Loading already validated everything; this prints what was checked.
    let text = report::check(exp).map_err(Failure::BadInput)?;
    out!("{text}");
    Ok(())
}

fn design(
    file: &Path,
    poles: Option<Vec<f64>>,
    lqr: Option<Vec<f64>>,
    observer: Option<Vec<f64>>,
    swing_damping: f64,
    out: Option<PathBuf>,
) -> Result<(), Failure> {
    use crane_sim::design::Spec;
    if let Some(path) = &out {
        outdir::check_file(path)?;
    }
    let exp = load_file(file, Purpose::Design)?.experiment;
    let spec = Spec::checked(poles.as_deref(), lqr.as_deref(), observer.as_deref(), swing_damping, &|n| {
        format!("--{}", n.replace('_', "-"))
    })
    .map_err(Failure::BadInput)?;
    let d = crane_sim::design::design(&exp, &spec)
        .map_err(|e| Failure::BadInput(format!("{}: {e}", file.display())))?;
    let toml = crane_sim::design::to_toml(&d, &file.display().to_string());
    match out {
        Some(path) => {
            write_atomic(&path, toml.as_bytes())
                .map_err(|e| Failure::Other(format!("{}: {e}", path.display())))?;
            out!("{}", crane_sim::design::describe(&d));
            outln!("gains written to {}", path.display());
        }
        None => {
            out!(
                "{}",
                crane_sim::design::describe(&d).lines().map(|l| format!("# {l}\n")).collect::<String>()
            );
            out!("{toml}");
        }
    }
    Ok(())
}
