//! `crane serve-plant` and `crane control`: the two ends of the link of `docs/protocol.md`.
//!
//! - `serve-plant FILE --listen ADDR`: the file's simulated crane in real time behind the
//!   protocol ([`crane_link::plant`]): one session, its watchdog, `events.csv` and `serve.json`.
//! - `control FILE --connect ADDR`: the file's controller in real time against whatever speaks
//!   the protocol ([`crane_link::controller`]); the same outputs as `crane run`, and `link.json`.
//!
//! Both bind to loopback unless told otherwise.

use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use crane_link::{controller, plant};
use crane_runtime::events::Event;
use crane_runtime::observe::{End, EventLog, LogRecorder, MoveTracker, Observer};
use crane_runtime::output::{events_csv, write_atomic};
use crane_runtime::realtime::{RtOptions, RtReport};
use crane_runtime::record::Record;
use crane_runtime::stream::{StreamConfig, StreamEnd};
use crane_sim::experiment::{Drive, Experiment};

use crate::{errln, outln, Failure};

/// What both ends ask of the host for their loop's timing (docs/realtime.md).
#[derive(clap::Args)]
pub(crate) struct RtArgs {
    /// Run the loop under SCHED_FIFO at this priority, 1-99 (needs CAP_SYS_NICE or root; refused
    /// with a warning otherwise, and the loop runs at normal priority).
    #[arg(long, value_name = "PRIORITY", value_parser = clap::value_parser!(i32).range(1..=99))]
    fifo: Option<i32>,
    /// Pin the loop to this CPU (0-based).
    #[arg(long, value_parser = clap::value_parser!(usize))]
    cpu: Option<usize>,
    /// Lock the process's memory in RAM (mlockall), so the loop takes no page fault.
    #[arg(long)]
    mlock: bool,
}

impl RtArgs {
    fn options(&self) -> RtOptions {
        RtOptions { fifo_priority: self.fifo, cpu: self.cpu, lock_memory: self.mlock }
    }
}

/// The arguments of `crane serve-plant`.
#[derive(clap::Args)]
pub(crate) struct ServeArgs {
    /// Experiment file (TOML): its `[plant]`, `[sensors]`, `[faults]`, start and `Ts`.
    file: PathBuf,
    /// Address to listen on; port 0 picks a free one (printed) [default: 127.0.0.1:5005]. An
    /// address other than loopback lets any host that reaches it open the session.
    #[arg(long, default_value = "127.0.0.1:5005")]
    listen: SocketAddr,
    /// Samples without a valid command after which the watchdog switches the motors off.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=1000))]
    watchdog: u32,
    /// How long the crane goes on, motors off, after the watchdog tripped before it ends, in seconds.
    #[arg(long, default_value_t = 3.0, value_parser = crate::args::seconds)]
    linger: f64,
    /// Longest session, in seconds [default: until the controller ends it].
    #[arg(long, value_parser = crate::args::seconds)]
    duration: Option<f64>,
    /// How long to wait for a controller, in seconds [default: for ever].
    #[arg(long, value_parser = crate::args::seconds)]
    wait: Option<f64>,
    /// Send NaN for the true state, as a rig does: the controller's metrics then come from the
    /// encoders, as they would on the rig.
    #[arg(long)]
    no_truth: bool,
    #[command(flatten)]
    rt: RtArgs,
    /// Output directory [default: out/EXPERIMENT-plant].
    #[arg(long)]
    out: Option<PathBuf>,
}

/// The arguments of `crane control`.
#[derive(clap::Args)]
pub(crate) struct ControlArgs {
    /// Experiment file (TOML): the crane as believed, the gains, the method and the plan.
    file: PathBuf,
    #[command(flatten)]
    method: crate::MethodChoice,
    /// The crane's address (a rig's gateway, or `crane serve-plant`).
    #[arg(long)]
    connect: SocketAddr,
    /// Local address to speak from [default: 127.0.0.1:0; required when --connect is not on
    /// loopback].
    #[arg(long)]
    bind: Option<SocketAddr>,
    /// Longest run, in seconds [default: the plan's, with its re-plans and a stop's hold].
    #[arg(long, value_parser = crate::args::seconds)]
    duration: Option<f64>,
    /// No measurement frame for this long ends the run: the link is lost (seconds).
    #[arg(long, default_value_t = 0.5, value_parser = crate::args::seconds)]
    link_timeout: f64,
    /// How long to try to open the session, in seconds.
    #[arg(long, default_value_t = 5.0, value_parser = crate::args::seconds)]
    connect_timeout: f64,
    /// Start a new log segment (log.000001.csv, ...) when the current one reaches this size in MiB
    /// (0: never).
    #[arg(long, default_value_t = 64, value_parser = clap::value_parser!(u64).range(0..=1_048_576))]
    rotate_mib: u64,
    /// Start a new log segment after this many seconds [default: never, by time].
    #[arg(long, value_parser = crate::args::seconds)]
    rotate_every: Option<f64>,
    #[command(flatten)]
    rt: RtArgs,
    /// Output directory, written as the run goes [default: out/EXPERIMENT-METHOD-control].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the metrics as JSON on stdout (and nothing else).
    #[arg(long)]
    json: bool,
}

fn print_event(e: &Event) {
    // Live, to standard error: standard output is the command's result.
    errln!("t = {:>9.3} s  {}: {}", e.t, e.kind.name(), e.kind);
}

/// Runs `crane serve-plant`.
pub(crate) fn serve(a: ServeArgs) -> Result<(), Failure> {
    let exp = crate::load(&a.file)?;
    let dir = a.out.unwrap_or_else(|| PathBuf::from("out").join(format!("{}-plant", exp.name)));
    let set = crate::outdir::OutputSet::begin(&dir)?;
    let mut crane = crane_sim::SimulatedCrane::of(&exp).map_err(|e| Failure::BadInput(e.to_string()))?;
    let socket = UdpSocket::bind(a.listen)
        .map_err(|e| Failure::Other(format!("cannot listen on {}: {e}", a.listen)))?;
    let local = socket.local_addr().map_err(|e| Failure::Other(e.to_string()))?;
    if !local.ip().is_loopback() {
        errln!("warning: listening on {local}, not loopback: any host that reaches it may open the session");
    }
    let mut opts = plant::Options::new(exp.ts());
    opts.watchdog = a.watchdog;
    opts.linger = a.linger;
    opts.duration = a.duration;
    opts.wait_for_hello = a.wait;
    opts.send_truth = !a.no_truth;
    outln!(
        "serve-plant: {} listening on {local}, Ts = {} s, watchdog {} samples",
        exp.name,
        exp.ts(),
        a.watchdog
    );
    // Asked here, once, so a refusal is said before the session.
    let realtime = crane_runtime::realtime::apply(&a.rt.options());
    if let Some(w) = realtime.warning() {
        errln!("warning: {w}");
    }
    let served =
        plant::serve(&socket, &mut crane, opts, &RtOptions::default(), stop_flag(), &mut print_event)
            .map_err(|e| Failure::Other(e.to_string()))?;
    let json = serve_json(&exp, &served, local, a.watchdog, &realtime);
    let files = [
        ("events.csv", events_csv(&served.events).map_err(Failure::Other)?),
        ("serve.json", serde_json::to_vec_pretty(&json).map_err(|e| Failure::Other(e.to_string()))?),
    ];
    for (name, bytes) in files {
        let p = set.path().join(name);
        write_atomic(&p, &bytes).map_err(|e| Failure::Other(format!("{}: {e}", p.display())))?;
    }
    set.commit()?;
    let c = served.counts;
    outln!(
        "session ended: {} after {} samples; commands on time {}, late {}, dropped {} (out of order {}, duplicate {}, malformed {}, foreign {}); watchdog {} samples",
        served.end.text(),
        served.samples,
        c.on_time,
        c.late,
        c.out_of_order + c.duplicate + c.malformed + c.foreign,
        c.out_of_order,
        c.duplicate,
        c.malformed,
        c.foreign,
        c.watchdog_samples
    );
    outln!("outputs in {}: events.csv, serve.json", dir.display());
    match served.end {
        plant::End::Bye | plant::End::Duration => Ok(()),
        plant::End::Stopped => Err(Failure::Incomplete("serve-plant: stopped on request".into())),
        plant::End::NoSession => {
            Err(Failure::Incomplete("serve-plant: no controller opened a session".into()))
        }
        plant::End::Watchdog => Err(Failure::Incomplete(format!(
            "serve-plant: the watchdog switched the motors off at t = {} s and no command came back",
            served.watchdog_trips.last().map_or("?".into(), |t| format!("{t:.2}"))
        ))),
    }
}

fn serve_json(
    exp: &Experiment,
    s: &plant::Served,
    local: SocketAddr,
    watchdog: u32,
    realtime: &RtReport,
) -> serde_json::Value {
    let c = s.counts;
    serde_json::json!({
        "experiment": exp.name,
        "listen": local.to_string(),
        "peer": s.peer.map(|p| p.to_string()),
        "ts_s": exp.ts(),
        "watchdog_samples_limit": watchdog,
        "end": format!("{:?}", s.end).to_lowercase(),
        "end_text": s.end.text(),
        "samples": s.samples,
        "watchdog_trips_s": s.watchdog_trips,
        "timing": s.timing,
        "realtime": realtime.to_string(),
        "frames": {
            "published": c.published,
            "commands_on_time": c.on_time,
            "commands_late": c.late,
            "dropped_out_of_order": c.out_of_order,
            "dropped_duplicate": c.duplicate,
            "dropped_malformed": c.malformed,
            "dropped_foreign": c.foreign,
            "watchdog_samples": c.watchdog_samples,
        },
    })
}

fn stop_flag() -> &'static AtomicBool {
    &crate::STOP
}

/// Samples of a streamed run kept in memory for its figures and report: ten minutes at 100 Hz
/// (a longer run's figures are skipped; its log is on disk).
const FIGURE_SAMPLES: usize = 60_000;
/// Events kept in memory for the report (all are in the events files).
const REPORT_EVENTS: usize = 10_000;

/// The first [`FIGURE_SAMPLES`] records into a log, the moves, and the first
/// [`REPORT_EVENTS`] events: what the report and the figures of a streamed run need, in bounded
/// memory.
struct Bounded {
    log: LogRecorder,
    moves: MoveTracker,
    events: EventLog,
    rows: usize,
    seen_events: usize,
}

impl Observer for Bounded {
    fn record(&mut self, r: &Record) {
        if self.rows < FIGURE_SAMPLES {
            self.log.record(r);
        }
        self.rows += 1;
        self.moves.record(r);
        if self.seen_events < REPORT_EVENTS && !r.events.is_empty() {
            self.seen_events += r.events.len();
            self.events.record(r);
        }
    }
    fn finish(&mut self, end: &End) {
        self.log.finish(end);
        self.moves.finish(end);
        self.events.finish(end);
    }
}

/// Runs `crane control`.
pub(crate) fn control(a: ControlArgs) -> Result<(), Failure> {
    let exp = crate::with_method(crate::load(&a.file)?, a.method.chosen())?;
    let bind = match a.bind {
        Some(b) => b,
        None if a.connect.ip().is_loopback() => SocketAddr::new(IpAddr::from([127, 0, 0, 1]), 0),
        None => {
            return Err(Failure::BadInput(format!(
            "--connect {} is not on loopback: give --bind ADDR, the local address to speak to the crane from",
            a.connect
        )))
        }
    };
    if matches!(exp.drive, Drive::OpenLoop(_)) && a.duration.is_none() {
        return Err(Failure::BadInput(format!(
            "{}: an open-loop schedule over a link needs --duration (it has no plan that ends)",
            exp.name
        )));
    }
    if exp.sensors.load_cell.is_some() {
        return Err(Failure::BadInput(format!(
            "{}: `sensors.load_cell` weighs the simulated crane's load; over a link the crane is real: \
             give its load cell's reading as [crane] load_mass and leave load_cell out",
            exp.name
        )));
    }
    let (mut control, mut samples) =
        crane_sim::run::control_of(&exp).map_err(|e| Failure::BadInput(e.to_string()))?;
    if let Some(d) = a.duration {
        samples = (d / exp.ts()).round() as usize;
    }
    let mut session = crane_sim::run::session_of(&exp, samples, false);
    session.until_finished = true;
    let dir = a
        .out
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-{}-control", exp.name, exp.method_name())));
    crate::outdir::check_dir(&dir)?;
    let realtime = crane_runtime::realtime::apply(&a.rt.options());
    if let Some(w) = realtime.warning() {
        errln!("warning: {w}");
    }
    let mut opts = controller::Options::new(exp.ts());
    opts.link_timeout = a.link_timeout;
    opts.connect_timeout = a.connect_timeout;
    let link = controller::Link::connect(a.connect, bind, opts).map_err(|e| Failure::Other(e.to_string()))?;
    // The directory once the session is open: a crane that never answered leaves nothing.
    let out = crate::outdir::InPlace::begin(&dir)?;
    if !a.json {
        outln!(
            "control: {} / {} connected to {} (session {})",
            exp.name,
            exp.method_name(),
            a.connect,
            link.session()
        );
    }
    let cfg = StreamConfig {
        rotate_bytes: a.rotate_mib * 1024 * 1024,
        rotate_seconds: a.rotate_every.unwrap_or(0.0),
        ..StreamConfig::new(out.path())
    };
    let mut kept = Bounded {
        log: LogRecorder::expecting(samples.min(FIGURE_SAMPLES)),
        moves: MoveTracker::new(session.moves.clone(), exp.ts()),
        events: EventLog::new(session.injected_at),
        rows: 0,
        seen_events: 0,
    };
    let (mut io, mut clock) = (link.io(), link.clock());
    let result = session.stream(
        control.as_mut(),
        &mut io,
        &mut clock,
        &cfg,
        stop_flag(),
        &mut |c| {
            errln!("stopping the crane (controlled stop), then exiting; Ctrl-C again to exit at once");
            c.request_stop()
        },
        &mut [&mut kept],
    );
    link.bye();
    let summary = result.map_err(|e| Failure::Other(e.to_string()))?;
    let m = summary.metrics.clone();
    let (events, fault) = kept.events.into_parts();
    let r = crane_runtime::RunResult {
        log: kept.log.into_log(),
        moves: kept.moves.into_moves(),
        events,
        fault,
        metrics: m.clone(),
        load_final: m.load_final_m,
    };
    let mut files: Vec<PathBuf> =
        summary.log_segments.iter().chain(&summary.event_segments).cloned().collect();
    files.push(out.path().join("log.json"));
    files.push(out.path().join("metrics.json"));
    let c = link.counts();
    let lost = crane_runtime::CraneIo::ended(&io);
    let link_json = serde_json::json!({
        "crane": a.connect.to_string(),
        "session": link.session(),
        "ts_s": exp.ts(),
        "lost": lost,
        "realtime": realtime.to_string(),
        "frames": {
            "received": c.received,
            "samples_lost": c.lost,
            "dropped_late": c.late,
            "dropped_duplicate": c.duplicate,
            "dropped_malformed": c.malformed,
            "dropped_foreign": c.foreign,
            "commands_sent": c.sent,
            "watchdog_samples": c.watchdog_samples,
        },
    });
    let p = out.path().join("link.json");
    write_atomic(&p, &serde_json::to_vec_pretty(&link_json).map_err(|e| Failure::Other(e.to_string()))?)
        .map_err(|e| Failure::Other(format!("{}: {e}", p.display())))?;
    files.push(p);
    let figures = r.log.rows() as u64 == summary.samples;
    if figures {
        let title = format!("{} / method {} over the link", exp.name, exp.method_name());
        let d = &exp.description;
        files.extend(crate::plots::run_figures(out.path(), &title, &r, d).map_err(Failure::Other)?);
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&m).map_err(|e| Failure::Other(e.to_string()))?);
    } else {
        crate::emit(&crate::report::single(&exp, &m, &r))?;
        if let Some(t) = &m.timing {
            outln!(
                "timing: jitter p50 {:.0} / p99 {:.0} / max {:.0} us, compute p99 {:.0} us, {} deadline misses",
                t.jitter_us.p50,
                t.jitter_us.p99,
                t.jitter_us.max,
                t.compute_us.p99,
                t.deadline_misses
            );
        }
        outln!(
            "link: {} frames stepped on, {} samples lost, {} late, {} dropped",
            c.received,
            c.lost,
            c.late,
            c.duplicate + c.malformed + c.foreign
        );
        if !figures {
            outln!(
                "figures skipped: the run is longer than {} samples (its log is in the files)",
                FIGURE_SAMPLES
            );
        }
        outln!("outputs in {}: {}", dir.display(), crate::file_names(&files));
    }
    if let Some(why) = lost {
        return Err(Failure::LinkLost(format!(
            "{}: {why}; the crane's watchdog switches its motors off",
            exp.name
        )));
    }
    if summary.ended == StreamEnd::Stopped || summary.ended == StreamEnd::StopTimeout {
        return Err(Failure::Incomplete(format!("{}: stopped on request ({})", exp.name, m.outcome)));
    }
    crate::unless_incomplete(&exp, &m, &dir)
}
