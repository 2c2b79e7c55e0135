//! LSPB profiles ("linear segments with parabolic blends", Fig. 4 of the paper; Spong et al.).

/// An LSPB from `start` to `end` in `duration` with parabolic blends of length `blend`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lspb {
    /// Start position \[m\].
    pub start: f64,
    /// End position \[m\].
    pub end: f64,
    /// Blend time \[s\], `0 < blend ≤ duration/2`.
    pub blend: f64,
    /// Duration \[s\].
    pub duration: f64,
}

impl Lspb {
    /// Cruise velocity `(end − start)/(duration − blend)` [m/s].
    pub fn velocity_peak(&self) -> f64 {
        (self.end - self.start) / (self.duration - self.blend)
    }
    /// Blend acceleration [m/s²] (signed).
    pub fn accel_peak(&self) -> f64 {
        self.velocity_peak() / self.blend
    }
    /// Position at `t` (clamped to `[0, duration]`) \[m\].
    pub fn position(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration);
        let (v, a, tb, tf) = (self.velocity_peak(), self.accel_peak(), self.blend, self.duration);
        if t < tb {
            self.start + 0.5 * a * t * t
        } else if t <= tf - tb {
            self.start + 0.5 * a * tb * tb + v * (t - tb)
        } else {
            let r = tf - t;
            self.end - 0.5 * a * r * r
        }
    }
    /// Velocity at `t` [m/s] (zero outside `[0, duration]`).
    pub fn velocity(&self, t: f64) -> f64 {
        if t <= 0.0 || t >= self.duration {
            return 0.0;
        }
        let (v, a, tb, tf) = (self.velocity_peak(), self.accel_peak(), self.blend, self.duration);
        if t < tb {
            a * t
        } else if t <= tf - tb {
            v
        } else {
            a * (tf - t)
        }
    }
    /// Acceleration at `t` [m/s²].
    pub fn acceleration(&self, t: f64) -> f64 {
        let a = self.accel_peak();
        if t < 0.0 || t >= self.duration {
            0.0
        } else if t < self.blend {
            a
        } else if t <= self.duration - self.blend {
            0.0
        } else {
            -a
        }
    }
    /// Mean acceleration over the sample `[t, t + ts]` [m/s²].
    pub(crate) fn sample_accel(&self, t: f64, ts: f64) -> f64 {
        (self.velocity(t + ts) - self.velocity(t)) / ts
    }
}
