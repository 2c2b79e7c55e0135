//! Any text: the experiment parser returns an experiment or an error, never panics; a parsed
//! experiment's plan is valid.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(exp) = crane_sim::parse(text, "fuzz.toml", "fuzz") {
            // Validation passed: the controller must build from it.
            if let crane_sim::Drive::ClosedLoop(plan) = &exp.drive {
                crane_control::Controller::new(exp.controller(), plan.start()).expect("validated");
            }
        }
    }
});
