//! The crane's five encoders (section 6.1, reading notes §3): 4096 counts per revolution, on the
//! pulleys for the positions (`2π·R_p/4096` per count) and on the rope's gimbal for the swing
//! angles (`2π/4096` per count), with optional seeded Gaussian noise.
//!
//! A count is `floor(value/resolution)`: an incremental encoder reports the edges it has passed.

use crate::dynamics::State;
use crate::params::{require_in, CraneParams, ParamError};
use crate::rng::Rng;

/// Encoder settings.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields, default))]
pub struct SensorConfig {
    /// Exact state, no quantisation and no noise (for tests).
    pub ideal: bool,
    /// Counts per revolution of every encoder (the paper prints 4069; reading notes §3: 4096).
    pub counts_per_rev: u32,
    /// Standard deviation of additive Gaussian noise on `[x, y, l]` \[m\].
    pub position_noise: f64,
    /// Standard deviation of additive Gaussian noise on `[θx, θy]` \[rad\].
    pub angle_noise: f64,
    /// Seed of the noise.
    pub seed: u64,
    /// Resolution of the position encoders `[x, y, l]` \[m\], instead of `2π·R_p/counts_per_rev`
    /// (for a crane whose positions come from absolute encoders or lasers, or whose drives take a
    /// force or speed and have no pulley in the model).
    pub position_resolution: Option<[f64; 3]>,
    /// Resolution of a load cell on the hoist \[kg\], if the crane has one: it weighs the load
    /// hanging at rest before the run starts (the rated capacity limiter that EN 15011 asks of
    /// a crane of 1 t or more reads the same rope force), and the controller is built for the
    /// weighed load instead of the believed one. A force-driven hoist needs it: its first
    /// command holds the weight it is told, and at 100 Hz no loop catches a load far lighter or
    /// heavier than that (README, Reliability).
    pub load_cell: Option<f64>,
}

impl Default for SensorConfig {
    fn default() -> Self {
        SensorConfig {
            ideal: false,
            counts_per_rev: 4096,
            position_noise: 0.0,
            angle_noise: 0.0,
            seed: 0,
            position_resolution: None,
            load_cell: None,
        }
    }
}

impl SensorConfig {
    /// Validates counts and noise levels.
    pub fn validate(&self) -> Result<(), ParamError> {
        require_in("sensors.counts_per_rev", self.counts_per_rev as f64, 1.0, 1e9, "an integer in [1, 1e9]")?;
        require_in("sensors.position_noise", self.position_noise, 0.0, 0.1, "in [0, 0.1] m")?;
        require_in("sensors.angle_noise", self.angle_noise, 0.0, 0.1, "in [0, 0.1] rad")?;
        for r in self.position_resolution.into_iter().flatten() {
            require_in("sensors.position_resolution", r, 1e-9, 0.1, "in [1e-9, 0.1] m")?;
        }
        if let Some(r) = self.load_cell {
            require_in("sensors.load_cell", r, 1e-6, 1e3, "in [1e-6, 1000] kg (the load cell's resolution)")?;
        }
        Ok(())
    }

    /// What the load cell reads of a load of `mass` \[kg\] hanging at rest: the mass to its
    /// resolution (at least one step), or `None` without a load cell.
    pub fn weigh(&self, mass: f64) -> Option<f64> {
        self.load_cell.map(|r| (libm::round(mass / r) * r).max(r))
    }
}

/// The five encoders. Holds the noise generator's state.
#[derive(Clone, Copy, Debug)]
pub struct Sensors {
    config: SensorConfig,
    resolution: [f64; 5],
    rng: Rng,
}

impl Sensors {
    /// Encoders for a crane with pulley radii from `params`.
    pub fn new(config: SensorConfig, params: &CraneParams) -> Result<Self, ParamError> {
        config.validate()?;
        let per_rev = config.counts_per_rev as f64;
        let tau = core::f64::consts::TAU;
        let [rx, ry, rl] = config.position_resolution.unwrap_or([
            tau * params.x.pulley_radius / per_rev,
            tau * params.y.pulley_radius / per_rev,
            tau * params.l.pulley_radius / per_rev,
        ]);
        let resolution = [rx, ry, rl, tau / per_rev, tau / per_rev];
        Ok(Sensors { config, resolution, rng: Rng::new(config.seed) })
    }

    /// Resolution of each encoder `[x, y, l, θx, θy]` [m or rad per count].
    pub fn resolution(&self) -> [f64; 5] {
        self.resolution
    }

    /// Counts an encoder shows for `value` (no noise).
    pub fn counts(&self, index: usize, value: f64) -> i64 {
        libm::floor(value / self.resolution[index]) as i64
    }

    /// Reads the encoders at the plant state `s`: `[x, y, l, θx, θy]` [m, rad].
    pub fn read(&mut self, s: &State) -> [f64; 5] {
        if self.config.ideal {
            return s.q;
        }
        let mut out = [0.0; 5];
        for (i, o) in out.iter_mut().enumerate() {
            let counts = self.counts(i, s.q[i]);
            let sigma = if i < 3 { self.config.position_noise } else { self.config.angle_noise };
            let noise = if sigma > 0.0 { sigma * self.rng.normal() } else { 0.0 };
            *o = counts as f64 * self.resolution[i] + noise;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensors() -> Sensors {
        Sensors::new(SensorConfig::default(), &CraneParams::default()).unwrap()
    }

    #[test]
    fn resolutions_are_pulley_arc_and_angle_per_count() {
        let s = sensors();
        let r = s.resolution();
        // 2π·37.5 mm / 4096 and 2π·13.5 mm / 4096, 2π/4096 rad.
        assert!((r[0] - 5.7524e-5).abs() < 1e-8);
        assert!((r[2] - 2.0709e-5).abs() < 1e-8);
        assert!((r[3].to_degrees() - 0.087890625).abs() < 1e-12);
    }

    #[test]
    fn a_load_cell_weighs_to_its_resolution_and_only_when_there_is_one() {
        let p = CraneParams::default();
        assert_eq!(SensorConfig::default().weigh(1234.0), None);
        let cell = SensorConfig { load_cell: Some(10.0), ..SensorConfig::default() };
        assert!(Sensors::new(cell, &p).is_ok());
        assert_eq!(cell.weigh(1234.0), Some(1230.0));
        assert_eq!(cell.weigh(1236.0), Some(1240.0));
        // Never nothing: a load lighter than a step reads one step.
        assert_eq!(cell.weigh(2.0), Some(10.0));
        for bad in [0.0, -1.0, 2e3, f64::NAN] {
            let e = Sensors::new(SensorConfig { load_cell: Some(bad), ..SensorConfig::default() }, &p)
                .unwrap_err();
            assert_eq!(e.key, "sensors.load_cell");
        }
    }

    #[test]
    fn counts_at_known_positions() {
        let mut s = sensors();
        let r = s.resolution();
        let state =
            State { q: [1000.5 * r[0], 0.25 * r[1], 7.999 * r[2], -0.5 * r[3], 41.0001 * r[4]], v: [0.0; 5] };
        assert_eq!(s.counts(0, state.q[0]), 1000);
        assert_eq!(s.counts(1, state.q[1]), 0);
        assert_eq!(s.counts(2, state.q[2]), 7);
        assert_eq!(s.counts(3, state.q[3]), -1);
        assert_eq!(s.counts(4, state.q[4]), 41);
        let m = s.read(&state);
        assert!((m[0] - 1000.0 * r[0]).abs() < 1e-15);
        assert_eq!(m[1], 0.0);
        assert!((m[3] + r[3]).abs() < 1e-15);
        // A full revolution of the angle encoder is 4096 counts.
        assert_eq!(s.counts(3, core::f64::consts::TAU * (1.0 + 1e-12)), 4096);
    }

    #[test]
    fn ideal_sensors_return_the_exact_state() {
        let mut s = Sensors::new(SensorConfig { ideal: true, ..Default::default() }, &CraneParams::default())
            .unwrap();
        let state = State { q: [0.123456789, 0.2, 0.3, 0.01, -0.02], v: [0.0; 5] };
        assert_eq!(s.read(&state), state.q);
    }

    #[test]
    fn noise_is_seeded_and_has_the_configured_spread() {
        let cfg = SensorConfig { position_noise: 1e-3, angle_noise: 0.0, seed: 3, ..Default::default() };
        let mut a = Sensors::new(cfg, &CraneParams::default()).unwrap();
        let mut b = Sensors::new(cfg, &CraneParams::default()).unwrap();
        let state = State::at_rest(0.3, 0.3, 0.3);
        let mut s2 = 0.0;
        let exact = a.counts(0, 0.3) as f64 * a.resolution()[0];
        for _ in 0..20_000 {
            let ma = a.read(&state);
            assert_eq!(ma, b.read(&state));
            s2 += (ma[0] - exact) * (ma[0] - exact);
            assert_eq!(ma[3], 0.0);
        }
        let std = libm::sqrt(s2 / 20_000.0);
        assert!((std - 1e-3).abs() < 3e-5, "std {std}");
    }
}
