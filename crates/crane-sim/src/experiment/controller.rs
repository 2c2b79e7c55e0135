//! `[controller]`: the method, the gains (Table 3 unless given), the command limits and the
//! methods' own options, written into the [`Description`] the methods are built from.

use crane_control::Description;
use crane_methods::MethodSpec;
use crane_model::params::Num;
use crane_runtime::FileError;
use serde::Deserialize;

use super::keys::Ctx;
use crate::exact;

/// `[controller.x]` and the like.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GainSection {
    #[serde(default, deserialize_with = "exact::opt")]
    feedback: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "exact::opt")]
    observer: Option<[f64; 2]>,
}

/// `[controller]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ControllerSection {
    /// A registered method (see `crane_methods::METHODS`).
    method: Option<String>,
    /// The paper's scenario, an alias of `method` for `I`, `II`, `III`.
    scenario: Option<String>,
    x: Option<GainSection>,
    y: Option<GainSection>,
    l: Option<GainSection>,
    #[serde(default, deserialize_with = "exact::opt")]
    swing_observer: Option<[f64; 2]>,
    /// `[ε, δ1, δ2]` of (30), instead of `swing_observer`.
    #[serde(default, deserialize_with = "exact::opt")]
    high_gain: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "exact::opt")]
    swing_gain: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "exact::opt")]
    voltage_limit: Option<[f64; 3]>,
    /// `voltage_limit` under the name that fits a force or speed drive (N, m/s).
    #[serde(default, deserialize_with = "exact::opt")]
    command_limit: Option<[f64; 3]>,
    /// The `mpc` method's swing bound \[deg\].
    mpc_swing_limit: Option<f64>,
    /// The longest in-position wait of `zvd-damped` and `zvd-mpc` \[s\].
    arrival_wait: Option<f64>,
    /// Whether `zvd-damped` and `zvd-mpc` learn the trolleys' friction online.
    friction_estimate: Option<bool>,
}

impl ControllerSection {
    /// Whether the file gives any feedback or observer gain of its own.
    pub(crate) fn gains_given(&self) -> bool {
        [&self.x, &self.y, &self.l]
            .iter()
            .any(|g| g.as_ref().is_some_and(|g| g.feedback.is_some() || g.observer.is_some()))
    }
}

/// The paper's scenario `"I"`, `"II"`, `"III"` (also `1`, `2`, `3`) as its method.
pub fn parse_scenario(s: &str) -> Option<&'static MethodSpec> {
    match s {
        "I" | "1" => crane_methods::find("I"),
        "II" | "2" => crane_methods::find("II"),
        "III" | "3" => crane_methods::find("III"),
        _ => None,
    }
}

/// The method `[controller]` names ([`crane_methods::DEFAULT`] when it names none).
pub(crate) fn method(ctx: &Ctx, c: Option<&ControllerSection>) -> Result<&'static MethodSpec, FileError> {
    let default = crane_methods::find(crane_methods::DEFAULT)
        .ok_or_else(|| ctx.whole("the default method is not registered"))?;
    let Some(c) = c else { return Ok(default) };
    if c.method.is_some() && c.scenario.is_some() {
        return Err(ctx.error("controller.scenario", "give method or scenario (its alias), not both".into()));
    }
    if let Some(s) = &c.scenario {
        return parse_scenario(s).ok_or_else(|| {
            ctx.error("controller.scenario", format!("\"{s}\" is invalid: must be \"I\", \"II\" or \"III\""))
        });
    }
    match &c.method {
        Some(s) => crane_methods::find(s).ok_or_else(|| {
            ctx.error(
                "controller.method",
                format!("\"{s}\" is invalid: must be one of {}", crane_methods::quoted_names()),
            )
        }),
        None => Ok(default),
    }
}

/// The options of `[controller]` into `desc.options`.
pub(crate) fn options(ctx: &Ctx, c: &ControllerSection, desc: &mut Description) -> Result<(), FileError> {
    if let Some(v) = c.arrival_wait {
        if !(v.is_finite() && (0.0..=60.0).contains(&v)) {
            return Err(ctx.error(
                "controller.arrival_wait",
                format!("{} is invalid: must be in [0, 60] s (0: arrive when the path ends)", Num(v)),
            ));
        }
        desc.options.arrival_wait = v;
    }
    if let Some(v) = c.mpc_swing_limit {
        if !(v.is_finite() && v > 0.0 && v <= 30.0) {
            return Err(ctx.error(
                "controller.mpc_swing_limit",
                format!("{} is invalid: must be in (0, 30] deg", Num(v)),
            ));
        }
        desc.options.mpc_swing_limit = Some(v.to_radians());
    }
    if let Some(v) = c.friction_estimate {
        desc.options.friction_estimate = v;
    }
    Ok(())
}

/// The gains, the swing observer and gain, and the command limits of `[controller]` into `desc`
/// (Table 3 and 24 V where the file gives none).
pub(crate) fn gains(ctx: &Ctx, c: &ControllerSection, desc: &mut Description) -> Result<(), FileError> {
    for (i, g) in [&c.x, &c.y, &c.l].iter().enumerate() {
        if let Some(g) = g {
            if let Some(k) = g.feedback {
                desc.gains.axes[i].feedback = k;
            }
            if let Some(l) = g.observer {
                desc.gains.axes[i].observer = l;
            }
        }
    }
    if c.swing_observer.is_some() && c.high_gain.is_some() {
        return Err(ctx.error("controller.high_gain", "give swing_observer or high_gain, not both".into()));
    }
    if let Some(l) = c.swing_observer {
        desc.gains.swing_observer = l;
    }
    if let Some([eps, d1, d2]) = c.high_gain {
        if !(eps.is_finite() && eps > 0.0) {
            return Err(ctx.error("controller.high_gain", format!("epsilon = {eps} is invalid: must be > 0")));
        }
        desc.gains.swing_observer = crane_control::swing::high_gain(eps, d1, d2, desc.ts);
    }
    if let Some(k) = c.swing_gain {
        desc.gains.swing_gain = k;
    }
    if c.voltage_limit.is_some() && c.command_limit.is_some() {
        return Err(ctx.error(
            "controller.command_limit",
            "give voltage_limit or command_limit (its alias), not both".into(),
        ));
    }
    let (key, given) = match (c.voltage_limit, c.command_limit) {
        (Some(v), _) => ("controller.voltage_limit", Some(v)),
        (_, v) => ("controller.command_limit", v),
    };
    if let Some(v) = given {
        if let Some(bad) = v.iter().find(|u| !(u.is_finite() && (1e-3..=1e9).contains(*u))) {
            return Err(ctx.error(
                key,
                format!("{} is invalid: must be in [0.001, 1e9] (the drive's unit: V, N or m/s)", Num(*bad)),
            ));
        }
        desc.command_limit = v;
    } else if let Some(axis) = desc.crane.drives().iter().position(|d| *d != crane_model::DriveKind::Voltage)
    {
        // The default, ±24 V, is the lab rig's voltage: a force or speed drive has no default.
        return Err(ctx.error(
            "controller.command_limit",
            format!(
                "missing: the {} axis has a {} drive, whose limit has no default (give one per axis, in N or m/s)",
                ["x", "y", "l"][axis],
                desc.crane.drives()[axis].name()
            ),
        ));
    }
    Ok(())
}
