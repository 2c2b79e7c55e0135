//! Any text: the experiment parser returns an experiment or an error, never panics; a parsed
//! experiment's controller builds ([`crane_sim::fuzz::experiment_parser`], which
//! `crates/crane-sim/tests/fuzz_corpus.rs` replays on `fuzz/corpus/experiment_parser/`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| crane_sim::fuzz::experiment_parser(data));
