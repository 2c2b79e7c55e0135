//! What is checked once an experiment is built: plausibility of the plan on the crane (its drives'
//! limits), and a controller that cannot be built named by the key that makes it so.

use crane_control::ControllerError;
use crane_runtime::FileError;

use super::keys::{locate_key, Ctx};
use super::{Drive, Experiment};
use crate::plausible;

pub(crate) fn plausibility(ctx: &Ctx, exp: &Experiment) -> Result<Vec<String>, FileError> {
    let plan = match &exp.drive {
        Drive::ClosedLoop(p) => Some(p.as_ref()),
        Drive::OpenLoop(_) => None,
    };
    let d = &exp.description;
    let limit = d.command_limit;
    let mut warnings = Vec::new();
    // The limit's key as the file spells it: `command_limit` is `voltage_limit`'s alias.
    let limit_key = if locate_key(ctx.src, "controller.command_limit").is_some() {
        "controller.command_limit"
    } else {
        "controller.voltage_limit"
    };
    let say = |f: &plausible::Finding| format!("{}: `{}`: {}", ctx.file, f.key, f.message);
    if plan.is_some() {
        if let Some(e) = plausible::check(&d.crane, plan, limit, "crane", limit_key).first() {
            return Err(ctx.error(&e.key, e.message.clone()));
        }
    }
    if plan.is_none() || exp.plant.params != d.crane {
        for f in plausible::check(&exp.plant.params, plan, limit, "plant", limit_key) {
            warnings.push(format!("{} (the simulated crane)", say(&f)));
        }
    }
    Ok(warnings)
}

/// A controller that cannot be built, at the key the file wrote that makes it so.
pub(crate) fn controller_error(ctx: &Ctx, e: ControllerError) -> FileError {
    match e {
        ControllerError::Param(p) => ctx.param("", p),
        ControllerError::Unstable { axis, .. } => {
            // The gains, the crane and the sampling time together make the error dynamics: blame
            // the first of them the file wrote, and say which are defaults.
            let candidates: Vec<String> = match axis {
                "theta_x" | "theta_y" => {
                    ["controller.swing_observer", "controller.high_gain", "simulation.ts"]
                        .map(String::from)
                        .to_vec()
                }
                a => vec![
                    format!("controller.{a}"),
                    format!("crane.{a}"),
                    "crane.load_mass".into(),
                    "simulation.ts".into(),
                ],
            };
            let written = candidates.iter().find(|k| locate_key(ctx.src, k).is_some());
            let key = written.cloned().unwrap_or_else(|| candidates[0].clone());
            let note = if written.is_some() {
                "; the gains (Table 3 unless given), the crane and ts together set it"
            } else {
                " with the default gains (Table 3), crane and ts"
            };
            let mut err = ctx.error(&key, format!("{e}{note}"));
            if err.line.is_none() {
                err.line = locate_key(ctx.src, "controller");
            }
            err
        }
        ControllerError::Design { .. } => {
            let key = if locate_key(ctx.src, "crane").is_some() { "crane" } else { "controller.method" };
            ctx.error(key, e.to_string())
        }
        ControllerError::Unheld { .. } => ctx.error("controller.method", e.to_string()),
        ControllerError::SwingGain { .. } => {
            let mut err = ctx.error("controller.swing_gain", e.to_string());
            if err.line.is_none() {
                err.line = locate_key(ctx.src, "controller");
            }
            err
        }
    }
}
