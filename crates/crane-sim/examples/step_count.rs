//! Steps one controller N times on the benchmark's inputs, for instruction counts that do not
//! depend on the machine's load: `valgrind --tool=callgrind target/release/examples/step_count
//! zvd 20000` (and `0` samples for the set-up alone; `III` for the paper's controller).
//! The criterion benchmark `realtime` times the same step.

use std::hint::black_box;

use crane_control::{ControlMethod, Controller, ControllerConfig, Measurement, ReferenceCommand, Zone};

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "zvd".into());
    let n: u32 = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(20_000);
    let exp = crane_sim::parse(crane_sim::FAST_TOML, "fast", "fast").expect("the built-in experiment");
    let crane_sim::Drive::ClosedLoop(plan) = &exp.drive else { unreachable!("a plan") };
    let mut ctl: Box<dyn ControlMethod> = if which == "III" {
        Box::new(Controller::new(ControllerConfig::default(), [0.05, 0.05, 0.2]).expect("Table 3"))
    } else {
        let spec = crane_methods::find("zvd-damped").expect("registered");
        Box::new((spec.build)(&exp.description, plan).expect("builds"))
    };
    let cmd = ReferenceCommand {
        accel: [0.075, 0.075, -0.1],
        zone: Zone::Accelerating,
        swing_control: [true; 2],
        reset: None,
        arrival_in: None,
    };
    for k in 1..=n {
        let t = k as f64 * 1e-3;
        let m = Measurement {
            x: 0.05 + 1e-3 * t,
            y: 0.05,
            l: 0.2,
            theta_x: 0.01 * t.sin(),
            theta_y: -0.01,
            stale: 0,
        };
        black_box(ctl.step(black_box(&m), black_box(&cmd)));
    }
}
