//! Steps one controller N times on the benchmark's inputs, for instruction counts that do not
//! depend on the machine's load: `valgrind --tool=callgrind target/release/examples/step_count
//! zvd 20000` (and `0` samples for the set-up alone; `III` for the paper's controller).
//! The criterion benchmark `realtime` times the same step.

use std::hint::black_box;

use crane_control::{ControlMethod, Controller, ControllerConfig};

#[path = "../benches/step_input/mod.rs"]
mod step_input;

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
    for k in 1..=n {
        let m = step_input::measurement(k);
        black_box(ctl.step(black_box(&m), black_box(&step_input::COMMAND)));
    }
}
