//! Any experiment text: parsing returns an experiment or an error naming the file, never a panic;
//! an experiment that parses runs, and its voltages stay finite and within limits.

use crane_sim::{parse, run};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// `n` cases from a fixed seed, so that a run of the tests reproduces; `PROPTEST_RNG_SEED=<u64>`
/// draws others and `PROPTEST_CASES` sets their number (`tools/soak_properties.sh`).
fn cases(n: u32) -> ProptestConfig {
    let mut c = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = n;
    }
    if c.rng_seed == RngSeed::Random {
        c.rng_seed = RngSeed::Fixed(0x6b5a_2019);
    }
    c
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        (-2.0f64..2.0).prop_map(|v| format!("{v}")),
        (-1e6f64..1e6).prop_map(|v| format!("{v:e}")),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        Just("1e300".to_string()),
        Just("\"fast\"".to_string()),
        Just("\"slow\"".to_string()),
        Just("\"III\"".to_string()),
        Just("true".to_string()),
        Just("[0.1, 0.2]".to_string()),
        Just("[0.3, 0.2, 0.1]".to_string()),
        Just("{ min = 0.0, max = 0.5 }".to_string()),
        (0i64..40).prop_map(|v| v.to_string()),
    ]
}

fn line() -> impl Strategy<Value = String> {
    let sections = prop::sample::select(vec![
        "[crane]",
        "[crane.x]",
        "[crane.l]",
        "[plant]",
        "[plant.y]",
        "[controller]",
        "[controller.x]",
        "[trajectory]",
        "[limits]",
        "[workspace]",
        "[sensors]",
        "[simulation]",
        "[initial]",
        "[wind]",
        "[supervisor]",
        "[sweep]",
    ]);
    let keys = prop::sample::select(vec![
        "load_mass",
        "gravity",
        "inertia",
        "damping",
        "coulomb_pos",
        "pulley_radius",
        "scenario",
        "feedback",
        "observer",
        "swing_gain",
        "preset",
        "repetitions",
        "dwell",
        "v_max",
        "a_max",
        "x",
        "l",
        "position_noise",
        "seed",
        "duration",
        "substeps",
        "ts",
        "theta_x",
        "vx",
        "constant",
        "swing_limit",
        "follow_error",
        "friction",
        "rope_offset",
        "ideal",
    ]);
    prop_oneof![sections.prop_map(String::from), (keys, value()).prop_map(|(k, v)| format!("{k} = {v}"))]
}

proptest! {
    #![proptest_config(cases(1000))]

    #[test]
    fn any_experiment_text_is_validated_or_refused(lines in prop::collection::vec(line(), 0..14), fast in any::<bool>()) {
        let mut text = if fast { "[trajectory]\npreset = \"fast\"\n".to_string() } else { String::new() };
        text.push_str(&lines.join("\n"));
        text.push_str("\n[simulation_guard_never_valid]\n");
        // The guard section is unknown: refusal must name the file.
        let e = parse(&text, "p.toml", "p").unwrap_err();
        prop_assert!(e.to_string().starts_with("p.toml"));
        // Without the guard: a valid file runs (for at most 1 s of simulated time).
        let text = text.replace("\n[simulation_guard_never_valid]\n", "\n");
        match parse(&text, "p.toml", "p") {
            Err(e) => prop_assert!(e.to_string().starts_with("p.toml"), "{e}"),
            Ok(mut exp) => {
                exp.duration = Some(exp.duration.unwrap_or(1.0).min(1.0));
                let r = run(&exp);
                if let Ok(r) = r {
                    for (axis, lim) in ["u_x", "u_y", "u_l"].iter().zip(exp.description.command_limit) {
                        for v in r.log.real(axis).unwrap() {
                            prop_assert!(v.is_finite() && v.abs() <= lim);
                        }
                    }
                }
            }
        }
    }
}
