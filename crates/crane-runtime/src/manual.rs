//! What an operator's run is judged by: from each release of the stick (the trolleys' stick
//! back to centre after it was deflected), the time until the load is still and stays so — its
//! swing within [`STILL_SWING`] on both axes — up to the next deflection or the end of the run,
//! and how far the trolley went from where it was released (to compare with the braking
//! distance the limits allow, [`crane_control::jog::Jog::braking_distance`]). Read from the
//! stack's own signals (`stick_x`, `stick_y` of [`crane_control::jog::Jog`]); a run without them
//! has none of this. The swing and the trolley are the true state's where the I/O knows it, else
//! the encoders'.

use serde::{Deserialize, Serialize};

use crate::nullable::real;
use crate::observe::{End, Observer};
use crate::record::Record;

/// Swing under which the load counts as still \[rad\] (0.3°, the arrival target of the README).
pub const STILL_SWING: f64 = 0.3 * core::f64::consts::PI / 180.0;

/// The figures of an operator's run (`metrics.json`'s `manual`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ManualMetrics {
    /// Releases of the trolleys' stick.
    pub releases: usize,
    /// From each release to the load still for good \[s\] (`null` for one after which it never
    /// was, up to the next deflection or the end).
    #[serde(deserialize_with = "nullable_vec")]
    pub release_to_still_s: Vec<f64>,
    /// The longest of them \[s\] (`null` when one never came still, or there was no release).
    #[serde(deserialize_with = "real")]
    pub worst_release_to_still_s: f64,
    /// From each release, the farthest the trolley went from where it was released \[m\].
    pub release_travel_m: Vec<f64>,
}

/// A list of reals with `null` for NaN (how `serde_json` writes NaN), read back as NaN.
fn nullable_vec<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let v: Vec<Option<f64>> = Deserialize::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// One release being watched.
#[derive(Clone, Copy, Debug)]
struct Release {
    at: f64,
    from: [f64; 2],
    travel: f64,
    /// The last sample since the release that was not still, if any.
    last_moving: Option<f64>,
}

/// The observer of [`ManualMetrics`].
#[derive(Clone, Debug, Default)]
pub struct ReleaseTracker {
    /// Whether the stack has a stick (known from the first record).
    has_stick: Option<bool>,
    deflected: bool,
    current: Option<Release>,
    done: Vec<f64>,
    travel: Vec<f64>,
    releases: usize,
    ts: f64,
}

impl ReleaseTracker {
    /// A tracker of a loop sampled every `ts` \[s\].
    pub fn new(ts: f64) -> Self {
        ReleaseTracker { ts, ..Default::default() }
    }

    fn close(&mut self, end: f64) {
        if let Some(r) = self.current.take() {
            // Still for good only if the last sample that was not still came before the end.
            let still_from = r.last_moving.map_or(r.at, |t| t + self.ts);
            self.done.push(if still_from < end - 1e-9 { still_from - r.at } else { f64::NAN });
            self.travel.push(r.travel);
        }
    }

    /// The figures, `None` for a run without a stick.
    pub fn metrics(&self) -> Option<ManualMetrics> {
        if self.has_stick != Some(true) {
            return None;
        }
        let worst = if self.done.is_empty() || self.done.iter().any(|v| v.is_nan()) {
            f64::NAN
        } else {
            self.done.iter().fold(0.0, |a: f64, b| a.max(*b))
        };
        Some(ManualMetrics {
            releases: self.releases,
            release_to_still_s: self.done.clone(),
            worst_release_to_still_s: worst,
            release_travel_m: self.travel.clone(),
        })
    }
}

impl Observer for ReleaseTracker {
    fn record(&mut self, r: &Record) {
        if self.has_stick == Some(false) {
            return;
        }
        let mut stick = [f64::NAN; 2];
        r.control.visit(&mut |s, v| {
            if let crane_control::Value::Real(x) = v {
                match s.name {
                    "stick_x" => stick[0] = x,
                    "stick_y" => stick[1] = x,
                    _ => {}
                }
            }
        });
        if self.has_stick.is_none() {
            self.has_stick = Some(stick.iter().all(|s| !s.is_nan()));
            if self.has_stick == Some(false) {
                return;
            }
        }
        let (swing, trolley) = match r.truth {
            Some(s) => (s.q[3].abs().max(s.q[4].abs()), [s.q[0], s.q[1]]),
            None => {
                let m = &r.measurement;
                (m.theta_x.abs().max(m.theta_y.abs()), [m.x, m.y])
            }
        };
        let deflected = stick.iter().any(|s| *s != 0.0);
        if deflected {
            // A new deflection ends the watch of the last release.
            self.close(r.t);
        } else if self.deflected {
            self.releases += 1;
            self.current = Some(Release { at: r.t, from: trolley, travel: 0.0, last_moving: None });
        }
        self.deflected = deflected;
        if let Some(rel) = &mut self.current {
            rel.travel = rel.travel.max(libm_hypot(trolley[0] - rel.from[0], trolley[1] - rel.from[1]));
            // A NaN reading counts as moving.
            if swing.is_nan() || swing > STILL_SWING {
                rel.last_moving = Some(r.t);
            }
        }
    }

    fn finish(&mut self, end: &End) {
        self.close(end.t);
    }
}

fn libm_hypot(a: f64, b: f64) -> f64 {
    (a * a + b * b).sqrt()
}
