//! `crane sweep FILE --replay INDEX`: run `INDEX` of the sweep alone, with its full log and
//! figures; the crane it drew shown by the names, values and units of the sweep's `runs.csv`
//! (and, with `--json`, as `{"draw": {NAME: {"value", "unit", "description"}}, "metrics": …}`).

use std::path::PathBuf;

use crane_runtime::output::csv::real;
use crane_sim::experiment::{Experiment, SweepConfig};

use crate::{Failure, Frame};

/// Replays run `index` of the sweep of `exp` of `design` (its seed; a Latin hypercube's run
/// count too).
pub fn replay(
    exp: &Experiment,
    cfg: &SweepConfig,
    design: &crane_sim::sampling::Design,
    index: u64,
    out: Option<PathBuf>,
    json: bool,
) -> Result<(), Failure> {
    cfg.validate(&exp.drive).map_err(|(k, m)| Failure::BadInput(format!("{}: `{k}`: {m}", exp.name)))?;
    let seed = design.seed;
    let draw = cfg.draw_in(design, index);
    let mut e = cfg.apply(exp, &draw, seed).map_err(Failure::Other)?;
    // Named for the run it is: its default directory is out/NAME-run-INDEX-seed-SEED-METHOD.
    e.name = format!("{}-run-{index}-seed-{seed}", exp.name);
    let mut rows = Vec::new();
    crane_sim::sweep::visit_draw(&draw, exp.plant.params.load_mass, &mut |s, v| {
        rows.push((s.name, v, s.unit, s.doc))
    });
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let values: Vec<String> = rows.iter().map(|r| real(r.1)).collect();
    let vwidth = values.iter().map(String::len).max().unwrap_or(0);
    let mut text = format!(
        "{} run {index} of seed {seed}, the crane it drew (as runs.csv names it; the controller stays \
         nominal):\n",
        exp.name
    );
    for ((name, _, unit, doc), value) in rows.iter().zip(&values) {
        text += &format!("  {name:<width$}  {value:>vwidth$}  {unit:<4} {doc}\n");
    }
    let draw_json: serde_json::Map<String, serde_json::Value> = rows
        .iter()
        .map(|(name, v, unit, doc)| {
            (name.to_string(), serde_json::json!({ "value": v, "unit": unit, "description": doc }))
        })
        .collect();
    let frame = Frame {
        text,
        json: Some(serde_json::json!({
            "experiment": exp.name,
            "seed": seed,
            "index": index,
            "draw": draw_json,
        })),
        view: false,
    };
    crate::run_one(&e, out, json, &frame)
}
