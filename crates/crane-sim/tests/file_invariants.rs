//! Any experiment text: parsing returns an experiment or an error naming the file, never a panic;
//! an experiment that parses runs without an error, and its method's commands stay finite.

use crane_sim::{parse, run};
use proptest::prelude::*;
mod common;

use common::cases;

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
                // A file that validates runs: no error from the run itself (a crane that
                // diverges is a bound the validation lacks), and the method's own command,
                // before the final clamp, finite.
                let r = run(&exp);
                prop_assert!(r.is_ok(), "{text}\nthe run failed: {:?}", r.err());
                let r = r.unwrap();
                for axis in ["u_unsat_x", "u_unsat_y", "u_unsat_l"] {
                    if let Some(u) = r.log.real(axis) {
                        prop_assert!(u.iter().all(|v| v.is_finite()), "{text}\n{axis} not finite");
                    }
                }
            }
        }
    }
}
