//! `[sweep]`: the ranges `crane sweep` draws its cranes from (see [`crate::sweep`], which runs
//! them).

use serde::{Deserialize, Serialize};

use super::Drive;

/// A closed interval `[lo, hi]` to draw from uniformly.
pub type Span = [f64; 2];

/// The `[sweep]` section: what varies, and over which ranges. Missing keys keep the nominal
/// value; without a `[sweep]` section the defaults below apply.
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct SweepConfig {
    /// Load mass \[kg\]; default `[0.6, 1.0]` (0.8 ± 25 %).
    #[serde(deserialize_with = "crate::exact::opt")]
    pub load_mass: Option<Span>,
    /// Offset added to every rope length of the moves \[m\]; default `[0, 0.2]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub rope_offset: Option<Span>,
    /// Scale of the Coulomb friction per axis `[x, y, l]`; default `[0.5, 1.5]` each.
    #[serde(deserialize_with = "crate::exact::opt_spans3")]
    pub friction_scale: Option<[Span; 3]>,
    /// Scale of the viscous damping of all axes; default `[0.8, 1.2]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub damping_scale: Option<Span>,
    /// Peak force of one horizontal wind gust in a random direction \[N\]; default `[0, 0.5]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub gust_force: Option<Span>,
    /// Start of the gust \[s\]; default `[0, 5]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub gust_start: Option<Span>,
    /// Duration of the gust \[s\]; default `[0.1, 0.5]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub gust_duration: Option<Span>,
    /// Encoder noise on positions \[m\]; default `[0, 5e-5]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub position_noise: Option<Span>,
    /// Encoder noise on angles \[rad\]; default `[0, 1e-3]`.
    #[serde(deserialize_with = "crate::exact::opt")]
    pub angle_noise: Option<Span>,
    /// Initial swing amplitude in a random direction \[rad\]; default `[0, 0.035]` (2°).
    #[serde(deserialize_with = "crate::exact::opt")]
    pub initial_swing: Option<Span>,
}

impl Default for SweepConfig {
    fn default() -> Self {
        SweepConfig {
            load_mass: Some([0.6, 1.0]),
            rope_offset: Some([0.0, 0.2]),
            friction_scale: Some([[0.5, 1.5]; 3]),
            damping_scale: Some([0.8, 1.2]),
            gust_force: Some([0.0, 0.5]),
            gust_start: Some([0.0, 5.0]),
            gust_duration: Some([0.1, 0.5]),
            position_noise: Some([0.0, 5e-5]),
            angle_noise: Some([0.0, 1e-3]),
            initial_swing: Some([0.0, 0.035]),
        }
    }
}

fn check_span(key: &str, s: Option<Span>, lo: f64, hi: f64) -> Result<(), (String, String)> {
    if let Some([a, b]) = s {
        if !(a.is_finite() && b.is_finite() && a <= b && a >= lo && b <= hi) {
            return Err((
                format!("sweep.{key}"),
                format!("[{a}, {b}] is invalid: must be an ordered range inside [{lo}, {hi}]"),
            ));
        }
    }
    Ok(())
}

impl SweepConfig {
    /// Validates the ranges against what drives the crane (the rope offsets must keep the plan
    /// valid); errors are `(key, message)`.
    pub fn validate(&self, drive: &Drive) -> Result<(), (String, String)> {
        // The crane's own range of loads (a gram to 100 t), so a gantry's 5 t can be swept.
        let m = crane_model::params::ranges::LOAD_MASS;
        check_span("load_mass", self.load_mass, m.lo, m.hi)?;
        check_span("gust_force", self.gust_force, 0.0, 1e6)?;
        check_span("rope_offset", self.rope_offset, -1.0, 1.0)?;
        if let Some(f) = self.friction_scale {
            for s in f {
                check_span("friction_scale", Some(s), 0.0, 100.0)?;
            }
        }
        check_span("damping_scale", self.damping_scale, 1e-3, 100.0)?;
        check_span("gust_start", self.gust_start, 0.0, 1e5)?;
        check_span("gust_duration", self.gust_duration, 0.0, 1e5)?;
        check_span("position_noise", self.position_noise, 0.0, 0.1)?;
        check_span("angle_noise", self.angle_noise, 0.0, 0.1)?;
        check_span("initial_swing", self.initial_swing, 0.0, 1.0)?;
        if let (Some([a, b]), Drive::ClosedLoop(plan)) = (self.rope_offset, drive) {
            for off in [a, b] {
                plan.with_rope_offset(off)
                    .map_err(|e| ("sweep.rope_offset".into(), format!("offset {off} m: {e}")))?;
            }
        }
        if let Drive::OpenLoop(_) = drive {
            return Err(("sweep".into(), "a sweep needs a [trajectory]: it tests the controller".into()));
        }
        Ok(())
    }
}
