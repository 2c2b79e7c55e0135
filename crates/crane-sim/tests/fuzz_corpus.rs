//! The fuzz targets' corpus (`fuzz/corpus/<target>/`, written by `tools/fuzz_corpus.py`)
//! replayed through the targets' own bodies ([`crane_sim::fuzz`]) on stable Rust, so that what
//! `cargo fuzz` holds is checked by every test run: no input panics, every command is finite and
//! within its limit, every experiment that parses builds its controller.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use crane_sim::fuzz::{controller_step, experiment_parser, CONTROLLER_STEP_CHUNK};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The corpus of `target`, sorted by name.
fn corpus(target: &str) -> Vec<(String, Vec<u8>)> {
    let dir = root().join("fuzz/corpus").join(target);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

/// The inputs on which `body` panicked, with the panic's message.
fn failures(inputs: &[(String, Vec<u8>)], body: fn(&[u8])) -> Vec<String> {
    inputs
        .iter()
        .filter_map(|(name, data)| {
            catch_unwind(AssertUnwindSafe(|| body(data))).err().map(|p| {
                let why = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                format!("{name}: {why}")
            })
        })
        .collect()
}

#[test]
fn the_controller_step_corpus_gives_finite_commands_within_their_limit() {
    let inputs = corpus("controller_step");
    assert!(inputs.len() >= 24, "only {} inputs", inputs.len());
    // Empty and partial inputs, and long ones: a corpus of only short inputs checks no step.
    assert!(inputs.iter().any(|(_, d)| d.len() < CONTROLLER_STEP_CHUNK));
    assert!(inputs.iter().any(|(_, d)| d.len() >= 500 * CONTROLLER_STEP_CHUNK));
    let failed = failures(&inputs, controller_step);
    assert!(failed.is_empty(), "{} inputs failed:\n{}", failed.len(), failed.join("\n"));
}

#[test]
fn the_experiment_parser_corpus_and_every_shipped_file_parse_or_are_refused_without_a_panic() {
    let mut inputs = corpus("experiment_parser");
    assert!(inputs.len() >= 24, "only {} inputs", inputs.len());
    for entry in std::fs::read_dir(root().join("experiments")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            inputs.push((path.display().to_string(), std::fs::read(&path).unwrap()));
        }
    }
    // Both of the body's branches are taken: some inputs parse (and build a controller), some
    // are refused.
    let parses = |d: &[u8]| std::str::from_utf8(d).is_ok_and(|t| crane_sim::parse(t, "f.toml", "f").is_ok());
    let parsed = inputs.iter().filter(|(_, d)| parses(d)).count();
    assert!(parsed >= 5 && parsed < inputs.len() - 20, "{parsed} of {} parse", inputs.len());
    let failed = failures(&inputs, experiment_parser);
    assert!(failed.is_empty(), "{} inputs failed:\n{}", failed.len(), failed.join("\n"));
}

#[test]
fn the_committed_corpus_is_the_generators() {
    // tools/fuzz_corpus.py writes the corpus; a hand edit would not be reproducible. Skipped
    // where there is no python3.
    let Ok(out) = std::process::Command::new("python3")
        .arg(root().join("tools/fuzz_corpus.py"))
        .arg("--check")
        .output()
    else {
        eprintln!("no python3: the corpus is not compared with its generator");
        return;
    };
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}
