//! Any sequence of measurements through the supervised controller: commands always finite and
//! within their limit, no panic ([`crane_sim::fuzz::controller_step`], which
//! `crates/crane-sim/tests/fuzz_corpus.rs` replays on `fuzz/corpus/controller_step/`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| crane_sim::fuzz::controller_step(data));
