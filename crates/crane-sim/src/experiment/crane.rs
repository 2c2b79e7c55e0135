//! The crane as the controller knows it (`[crane]`, `[crane.x]`, …) and the simulated one
//! (`[plant]`, the same keys as overrides): per axis a drive (`voltage`, the paper's DC motor in
//! Table 1's units; `force`; `speed`, [`crane_model::DriveKind`]) and its keys.

use crane_model::params::{ranges, Num};
use crane_model::{Axis, AxisParams, CraneParams, DriveKind};
use crane_runtime::FileError;
use serde::Deserialize;

use super::keys::Ctx;

/// `[crane.x]` and the like: a drive and its keys.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AxisSection {
    /// `"voltage"` (default, the paper's DC motor), `"force"` or `"speed"`: what the drive takes.
    drive: Option<String>,
    inertia: Option<f64>,
    /// Force and speed drives: the axis' moving mass without the load \[kg\].
    mass: Option<f64>,
    damping: Option<f64>,
    gear_ratio: Option<f64>,
    pulley_radius: Option<f64>,
    voltage_gain: Option<f64>,
    coulomb_pos: Option<f64>,
    coulomb_neg: Option<f64>,
    /// Speed drives: the time constant of the drive's speed loop \[s\].
    time_constant: Option<f64>,
}

impl AxisSection {
    /// The drive the section names, as written.
    pub(crate) fn drive_name(&self) -> Option<&str> {
        self.drive.as_deref()
    }

    /// Writes the section into `a`, a `kind` axis; `key` is its section (`crane.x`, `plant.y`).
    fn apply(&self, ctx: &Ctx, key: &str, kind: DriveKind, a: &mut AxisParams) -> Result<(), FileError> {
        let set = |d: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *d = v;
            }
        };
        let refuse = |name: &str, v: Option<f64>, why: &str| match v {
            Some(_) => Err(ctx.error(&format!("{key}.{name}"), why.to_string())),
            None => Ok(()),
        };
        if kind == DriveKind::Voltage {
            let why =
                "is for a drive = \"force\" or \"speed\" axis; a voltage drive takes inertia (Table 1 units)";
            refuse("mass", self.mass, why)?;
            refuse("time_constant", self.time_constant, why)?;
            set(&mut a.inertia, self.inertia);
            set(&mut a.damping, self.damping);
            set(&mut a.gear_ratio, self.gear_ratio);
            set(&mut a.pulley_radius, self.pulley_radius);
            set(&mut a.voltage_gain, self.voltage_gain);
            set(&mut a.coulomb_pos, self.coulomb_pos);
            set(&mut a.coulomb_neg, self.coulomb_neg);
            return Ok(());
        }
        let why = format!(
            "is for a voltage drive; this axis has drive = \"{}\", which takes mass [kg], damping [N·s/m] and \
             coulomb_pos, coulomb_neg [N]{}",
            kind.name(),
            if kind == DriveKind::Speed { " and time_constant [s]" } else { "" }
        );
        refuse("inertia", self.inertia, &why)?;
        refuse("gear_ratio", self.gear_ratio, &why)?;
        refuse("pulley_radius", self.pulley_radius, &why)?;
        refuse("voltage_gain", self.voltage_gain, &why)?;
        if kind == DriveKind::Force {
            refuse("time_constant", self.time_constant, "is for a drive = \"speed\" axis")?;
        }
        let gain_before = a.voltage_gain;
        set(&mut a.inertia, self.mass);
        set(&mut a.coulomb_pos, self.coulomb_pos);
        set(&mut a.coulomb_neg, self.coulomb_neg);
        match kind {
            DriveKind::Force => set(&mut a.damping, self.damping),
            _ => {
                // B_e = B + M/τ: keep the mechanical part apart from the loop's.
                let mut mechanical = a.damping - gain_before;
                if let Some(b) = self.damping {
                    // `max` below would take a NaN or a negative damping for 0.
                    if !(b.is_finite() && b >= 0.0) {
                        return Err(ctx.error(
                            &format!("{key}.damping"),
                            format!(
                                "{} is invalid: must be finite and >= 0 N·s/m (the mechanical damping besides \
                                 the speed loop's)",
                                Num(b)
                            ),
                        ));
                    }
                    mechanical = b;
                }
                if let Some(tau) = self.time_constant {
                    // Checked here: K_e = M/τ below would hide a NaN or a zero τ.
                    if !ranges::SPEED_LOOP.contains(tau) {
                        return Err(ctx.error(
                            &format!("{key}.time_constant"),
                            format!("{} is invalid: must be {}", Num(tau), ranges::SPEED_LOOP.allowed),
                        ));
                    }
                    a.voltage_gain = a.inertia / tau;
                }
                a.damping = mechanical.max(0.0) + a.voltage_gain;
            }
        }
        Ok(())
    }

    /// A `kind` axis before its section is applied: `r_g = R_p = K_e = 1` and the keys the file
    /// must give unset (NaN), so that a missing one is named.
    fn fresh(kind: DriveKind) -> AxisParams {
        AxisParams {
            drive: kind,
            inertia: f64::NAN,
            damping: f64::NAN,
            gear_ratio: 1.0,
            pulley_radius: 1.0,
            voltage_gain: if kind == DriveKind::Speed { f64::NAN } else { 1.0 },
            coulomb_pos: 0.0,
            coulomb_neg: 0.0,
        }
    }
}

/// `[crane]`: the load, gravity and the axes.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CraneSection {
    load_mass: Option<f64>,
    gravity: Option<f64>,
    x: Option<AxisSection>,
    y: Option<AxisSection>,
    l: Option<AxisSection>,
}

impl CraneSection {
    /// The axes' sections by name.
    pub(crate) fn axes(&self) -> [(&'static str, Option<&AxisSection>); 3] {
        [("x", self.x.as_ref()), ("y", self.y.as_ref()), ("l", self.l.as_ref())]
    }

    /// The drive of each axis (`[crane.x] drive`), checked.
    fn drives(&self, ctx: &Ctx) -> Result<[DriveKind; 3], FileError> {
        let mut out = [DriveKind::Voltage; 3];
        for (i, (s, name)) in [(&self.x, "x"), (&self.y, "y"), (&self.l, "l")].into_iter().enumerate() {
            if let Some(d) = s.as_ref().and_then(|s| s.drive.as_deref()) {
                out[i] = DriveKind::parse(d).ok_or_else(|| {
                    ctx.error(
                        &format!("crane.{name}.drive"),
                        format!("\"{d}\" is invalid: must be \"voltage\", \"force\" or \"speed\""),
                    )
                })?;
            }
        }
        Ok(out)
    }

    fn apply(&self, ctx: &Ctx, drives: [DriveKind; 3], p: &mut CraneParams) -> Result<(), FileError> {
        if let Some(m) = self.load_mass {
            p.load_mass = m;
        }
        if let Some(g) = self.gravity {
            p.gravity = g;
        }
        for (i, (s, a)) in
            [(&self.x, &mut p.x), (&self.y, &mut p.y), (&self.l, &mut p.l)].into_iter().enumerate()
        {
            let key = format!("crane.{}", Axis::ALL[i].name());
            if drives[i] != DriveKind::Voltage {
                *a = AxisSection::fresh(drives[i]);
            }
            if let Some(s) = s {
                s.apply(ctx, &key, drives[i], a)?;
            }
            if drives[i] != DriveKind::Voltage {
                let required: &[(&str, f64)] = match drives[i] {
                    DriveKind::Speed => &[("mass", a.inertia), ("time_constant", a.voltage_gain)],
                    _ => &[("mass", a.inertia), ("damping", a.damping)],
                };
                if let Some((k, _)) = required.iter().find(|(_, v)| v.is_nan()) {
                    return Err(
                        ctx.error(&key, format!("drive = \"{}\" needs `{key}.{k}`", drives[i].name()))
                    );
                }
            }
        }
        Ok(())
    }
}

/// `[plant]`: the simulated crane's overrides.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PlantSection {
    load_mass: Option<f64>,
    gravity: Option<f64>,
    x: Option<AxisSection>,
    y: Option<AxisSection>,
    l: Option<AxisSection>,
    /// Coulomb friction with stiction (default true).
    friction: Option<bool>,
    /// Viscous damping (default true).
    damping: Option<bool>,
}

/// The crane of `[crane]` (Table 1 where it says nothing), validated.
pub(crate) fn believed(ctx: &Ctx, section: Option<&CraneSection>) -> Result<CraneParams, FileError> {
    let mut params = CraneParams::default();
    if let Some(c) = section {
        let drives = c.drives(ctx)?;
        c.apply(ctx, drives, &mut params)?;
    }
    params.validate().map_err(|e| ctx.param("", e))?;
    Ok(params)
}

/// The simulated crane of `[plant]` over the believed `params` (whose drives it keeps), validated,
/// and its `friction` and `damping` switches.
pub(crate) fn simulated(
    ctx: &Ctx,
    section: Option<&PlantSection>,
    params: &CraneParams,
) -> Result<(CraneParams, bool, bool), FileError> {
    let mut plant = *params;
    let (mut friction, mut damping) = (true, true);
    if let Some(p) = section {
        CraneSection { load_mass: p.load_mass, gravity: p.gravity, x: None, y: None, l: None }.apply(
            ctx,
            [DriveKind::Voltage; 3],
            &mut plant,
        )?;
        let drives = [params.x.drive, params.y.drive, params.l.drive];
        for (i, (s, a)) in
            [(&p.x, &mut plant.x), (&p.y, &mut plant.y), (&p.l, &mut plant.l)].into_iter().enumerate()
        {
            if let Some(s) = s {
                let key = format!("plant.{}", Axis::ALL[i].name());
                if s.drive.is_some() {
                    return Err(ctx.error(
                        &format!("{key}.drive"),
                        format!("the drive is the crane's: set it in [crane.{}]", Axis::ALL[i].name()),
                    ));
                }
                s.apply(ctx, &key, drives[i], a)?;
            }
        }
        friction = p.friction.unwrap_or(true);
        damping = p.damping.unwrap_or(true);
    }
    plant.validate().map_err(|e| ctx.param("plant.", e))?;
    Ok((plant, friction, damping))
}
