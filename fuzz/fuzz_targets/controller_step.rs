//! Any sequence of measurements through the supervised controller: voltages always finite and
//! within ±24 V, no panic.
#![no_main]

use crane_control::planner::{Limits, Plan, Planner, Preset};
use crane_control::supervisor::{Supervisor, SupervisorConfig};
use crane_control::{Controller, ControllerConfig};
use crane_control::Measurement;
use crane_model::Workspace;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let plan = Plan::round_trip(Preset::Fast, 1, 1.0, Limits::default(), &Workspace::default(), 0.01).unwrap();
    let ctl = Controller::new(ControllerConfig::default(), plan.start()).unwrap();
    let cfg = SupervisorConfig::new(Workspace::default(), Limits::default(), [5.75e-5, 5.75e-5, 2.07e-5, 1.53e-3, 1.53e-3]);
    let mut sup = Supervisor::new(cfg, 0.01, Planner::new(plan), ctl).unwrap();
    let mut raw = Controller::new(ControllerConfig::default(), plan.start()).unwrap();
    for chunk in data.chunks_exact(41) {
        let f = |i: usize| f64::from_le_bytes(chunk[i * 8..i * 8 + 8].try_into().unwrap());
        let m = Measurement { x: f(0), y: f(1), l: f(2), theta_x: f(3), theta_y: f(4), stale: chunk[40] & 31 };
        let out = sup.step(&m);
        assert!(out.command.iter().all(|v| v.is_finite() && v.abs() <= 24.0));
        let cmd = crane_control::ReferenceCommand { accel: [f(1), f(2), f(0)], swing_control: [true; 2], ..Default::default() };
        let out = raw.step(&m, &cmd);
        assert!(out.command.iter().all(|v| v.is_finite() && v.abs() <= 24.0));
    }
});
