//! The loop stands without a simulator: `zvd-damped`, built from a plain description, driven
//! through the one loop by a second I/O (the measurements of a recorded run, replayed) and a
//! second clock (one that reports each sample's lateness), gives the recorded commands bit for
//! bit. This crate's dependencies hold no simulator, no TOML parser and no solver; neither does
//! this test's (`crane-methods` without its `solver` feature).
//!
//! `tests/data/fast-zvd-damped.csv` holds the columns `t`, `*_meas` and `u_*` of
//! `crane run experiments/fast.toml --method zvd-damped`'s `log.csv`; `crane-cli`'s test
//! `the_replay_fixture_is_the_run_it_says` checks that it still is.

use crane_control::planner::{Plan, Preset};
use crane_control::Description;
use crane_runtime::observe::Observer;
use crane_runtime::record::Record;
use crane_runtime::replay::Replay;
use crane_runtime::{Clock, RunError, Session, Tick};

fn fixture() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fast-zvd-damped.csv")
}

/// The recorded commands `[u_x, u_y, u_l]` of the fixture, read as a user would.
fn recorded_commands() -> Vec<[f64; 3]> {
    let mut rd = csv::Reader::from_path(fixture()).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|c| c == n).unwrap();
    let (x, y, l) = (col("u_x"), col("u_y"), col("u_l"));
    rd.records()
        .map(|r| {
            let r = r.unwrap();
            [x, y, l].map(|j| r[j].parse::<f64>().unwrap())
        })
        .collect()
}

/// A clock that says sample `k` came `k mod 7` tenths of a millisecond late.
struct Late {
    ts: f64,
}

impl Clock for Late {
    fn wait_until(&mut self, t: f64) -> Result<Tick, RunError> {
        let k = (t / self.ts).round() as u64;
        Ok(Tick { lateness: (k % 7) as f64 * 1e-4 })
    }
}

/// Keeps the lateness and the drives each record carries.
#[derive(Default)]
struct Seen {
    lateness: Vec<f64>,
    drives: Vec<[crane_model::DriveKind; 3]>,
}

impl Observer for Seen {
    fn record(&mut self, r: &Record) {
        self.lateness.push(r.tick.lateness);
        self.drives.push(r.drives);
    }
}

#[test]
fn the_loop_replays_a_recorded_run_through_another_io_and_clock() {
    // The paper's lab rig and its fast experiment, described in code (experiments/fast.toml).
    let desc = Description::default();
    let plan =
        Plan::round_trip(Preset::Fast, 3, 4.0, desc.limits, &desc.usable_workspace(), desc.ts).unwrap();
    let spec = crane_methods::find("zvd-damped").unwrap();
    let mut stack = crane_methods::supervised(spec, &desc, &plan, desc.supervisor()).unwrap();
    let mut io = Replay::read(&fixture()).unwrap();
    let samples = io.len();
    let session = Session {
        experiment: "fast".into(),
        method: spec.name.into(),
        ts: desc.ts,
        command_limit: desc.command_limit,
        drives: desc.crane.drives(),
        moves: Vec::new(),
        injected_at: None,
        samples,
        expected_samples: samples,
        until_finished: true,
        keep_log: false,
    };
    let mut seen = Seen::default();
    let end = session.drive(stack.as_mut(), &mut io, &mut Late { ts: desc.ts }, &mut [&mut seen]).unwrap();

    // The plan ended on the log's last sample, and every command is the recorded one, to the bit.
    assert_eq!(
        io.written().len(),
        samples,
        "the stack finished after {} of {samples} samples",
        io.written().len()
    );
    assert!((end.t - samples as f64 * desc.ts).abs() < 1e-9, "{}", end.t);
    assert!(end.truth.is_none(), "a replay does not know the true state");
    for (k, (now, then)) in io.written().iter().zip(recorded_commands()).enumerate() {
        assert_eq!(
            now.map(f64::to_bits),
            then.map(f64::to_bits),
            "sample {k}: {now:?} now, {then:?} recorded"
        );
    }
    // Each record carries what the clock said of its sample, and the drives' units.
    let want: Vec<f64> = (0..samples as u64).map(|k| (k % 7) as f64 * 1e-4).collect();
    assert_eq!(seen.lateness, want);
    assert!(seen.drives.iter().all(|d| *d == [crane_model::DriveKind::Voltage; 3]));
}

#[test]
fn a_replay_that_runs_out_or_skips_a_sample_says_so() {
    let mut io =
        Replay::parse(b"t,x,y,l,theta_x,theta_y\n0,0.05,0.05,0.2,0,0\n0.01,0.05,0.05,0.2,0,0\n", "two.csv")
            .unwrap();
    use crane_runtime::CraneIo;
    assert!(io.read(0.0).is_ok());
    let e = io.read(0.02).unwrap_err();
    assert!(e.0.contains("two.csv") && e.0.contains("0.02"), "{e}");
    assert!(io.read(0.01).is_ok());
    let e = io.read(0.02).unwrap_err();
    assert!(e.0.contains("ends after 2 samples"), "{e}");
    let e = Replay::parse(b"t,x_meas,y_meas\n0,1,2\n", "short.csv").unwrap_err();
    assert_eq!((e.line, e.column.as_deref()), (Some(1), Some("l")), "{e}");
    let e = Replay::parse(b"t,x,y,l,theta_x,theta_y\n0,1,2,3,4,5\n0,1,2,3,4,5\n", "t.csv").unwrap_err();
    assert_eq!((e.line, e.column.as_deref()), (Some(3), Some("t")), "{e}");
}
