//! The bodies of the fuzz targets (`fuzz/fuzz_targets/*.rs`), here so that a stable test can
//! replay their corpus (`fuzz/corpus/<target>/`, `tests/fuzz_corpus.rs`) while `cargo fuzz`
//! explores new inputs with the same code. Each panics, as a fuzz target does, when what it
//! holds fails.

use crane_control::planner::{Limits, Plan, Planner, Preset};
use crane_control::supervisor::{Supervisor, SupervisorConfig};
use crane_control::{Controller, ControllerConfig, Measurement, ReferenceCommand};
use crane_model::Workspace;

/// Sampling time of the controller under test \[s\].
const TS: f64 = 0.01;

/// Bytes per sample of [`controller_step`]: five `f64` little-endian and a stale mask.
pub const CONTROLLER_STEP_CHUNK: usize = 41;

/// Any sequence of measurements, one per [`CONTROLLER_STEP_CHUNK`] bytes (`x, y, l, θx, θy` as
/// little-endian `f64`, then the stale mask), through the supervised controller of the fast round
/// trip, and through the bare controller with the measurement's bytes as its reference
/// accelerations: every command is finite and within the controller's `command_limit`.
///
/// # Panics
///
/// When a command is not finite or exceeds its limit, or the controller does not build.
pub fn controller_step(data: &[u8]) {
    let config = ControllerConfig::default();
    let limit = config.command_limit;
    let plan = Plan::round_trip(Preset::Fast, 1, 1.0, Limits::default(), &Workspace::default(), TS).unwrap();
    let ctl = Controller::new(config, plan.start()).unwrap();
    // The rig's encoder resolution [m, m, m, rad, rad].
    let cfg = SupervisorConfig::new(
        Workspace::default(),
        Limits::default(),
        [5.75e-5, 5.75e-5, 2.07e-5, 1.53e-3, 1.53e-3],
    );
    let mut sup = Supervisor::new(cfg, TS, Planner::new(plan), ctl).unwrap();
    let mut raw = Controller::new(config, plan.start()).unwrap();
    let within = |u: [f64; 3]| (0..3).all(|i| u[i].is_finite() && u[i].abs() <= limit[i]);
    for chunk in data.chunks_exact(CONTROLLER_STEP_CHUNK) {
        let f = |i: usize| f64::from_le_bytes(chunk[i * 8..i * 8 + 8].try_into().unwrap());
        let m =
            Measurement { x: f(0), y: f(1), l: f(2), theta_x: f(3), theta_y: f(4), stale: chunk[40] & 31 };
        let out = sup.step(&m);
        assert!(within(out.command), "supervised command {:?} for {m:?}", out.command);
        let cmd =
            ReferenceCommand { accel: [f(1), f(2), f(0)], swing_control: [true; 2], ..Default::default() };
        let out = raw.step(&m, &cmd);
        assert!(within(out.command), "command {:?} for {m:?} and {cmd:?}", out.command);
    }
}

/// Any bytes as experiment text: the parser returns an experiment or an error and never panics;
/// a parsed experiment's controller builds.
///
/// # Panics
///
/// When parsing panics, or a validated experiment's controller does not build.
pub fn experiment_parser(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(exp) = crate::parse(text, "fuzz.toml", "fuzz") {
            if let crate::Drive::ClosedLoop(plan) = &exp.drive {
                Controller::new(exp.controller(), plan.start())
                    .expect("a validated experiment's controller builds");
            }
        }
    }
}
