//! Per-sample timing of a real-time run, and its statistics in bounded memory.
//!
//! For sample `k` with deadline `d_k = k·Ts` (on the clock's own time base, 0 at its start):
//!
//! - **jitter** = wake − `d_k` \[s\]: how late the loop woke for the sample (never negative: an
//!   absolute sleep does not return early, and a sample whose deadline has passed starts at once);
//! - **compute** = written − wake \[s\]: from the wake to the command written to the I/O (reading
//!   the measurement, the control step, the write), not the logging after it;
//! - **deadline miss**: the command of sample `k` was written after the next deadline
//!   `d_{k+1} = (k+1)·Ts`, so the drives held the previous command for a whole sample longer
//!   than planned. A sample that wakes late but writes before `d_{k+1}` is not a miss.
//!
//! A clock that keeps real time reports them ([`crate::io::Clock::now`]); a virtual clock does
//! not, and its records carry no timing ([`crate::record::Record::timing`]).
//!
//! [`Histogram`] keeps quantiles of a stream of durations in a fixed 6.7 kB: bins 1 µs wide below
//! 64 µs, then 32 bins per octave (a bin is 1/32 of its lower edge wide, 3.1 %) up to 2^30 µs
//! (18 min), one overflow bin above. A quantile is the upper edge of the bin holding it (at
//! most the largest value seen), so it is at most one bin width above the exact one and never
//! below it.

use serde::{Deserialize, Serialize};

use crate::observe::Observer;
use crate::record::Record;

pub use crate::record::Timing;

/// Bins 1 µs wide below this \[µs\].
const LINEAR: usize = 64;
/// log2 of [`LINEAR`].
const LINEAR_OCTAVE: i32 = 6;
/// Bins per octave above [`LINEAR`].
const SUB: usize = 32;
/// Octaves above [`LINEAR`]: up to 2^30 µs.
const OCTAVES: usize = 24;
/// Bins, the last one the overflow.
const BINS: usize = LINEAR + OCTAVES * SUB + 1;

/// Quantiles of non-negative durations \[µs\] in fixed memory (see the module documentation for
/// the resolution).
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    counts: Box<[u64; BINS]>,
    n: u64,
    max: f64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram { counts: Box::new([0; BINS]), n: 0, max: 0.0 }
    }
}

impl Histogram {
    /// An empty histogram.
    pub fn new() -> Self {
        Self::default()
    }

    fn bin(v: f64) -> usize {
        if v < LINEAR as f64 {
            return v as usize;
        }
        // The exponent and mantissa of `v` from its bits: exact at powers of two.
        let e = ((v.to_bits() >> 52) & 0x7ff) as i32 - 1023;
        let octave = (e - LINEAR_OCTAVE) as usize;
        if octave >= OCTAVES {
            return BINS - 1;
        }
        let frac = v / f64::powi(2.0, e) - 1.0;
        LINEAR + octave * SUB + ((frac * SUB as f64) as usize).min(SUB - 1)
    }

    /// The upper edge of bin `i` \[µs\] (infinite for the overflow).
    fn upper(i: usize) -> f64 {
        if i < LINEAR {
            return (i + 1) as f64;
        }
        if i == BINS - 1 {
            return f64::INFINITY;
        }
        let (octave, sub) = ((i - LINEAR) / SUB, (i - LINEAR) % SUB);
        f64::powi(2.0, LINEAR_OCTAVE + octave as i32) * (1.0 + (sub + 1) as f64 / SUB as f64)
    }

    /// Adds `v` \[µs\]; a negative or NaN value counts as 0.
    pub fn add(&mut self, v: f64) {
        let v = if v > 0.0 { v } else { 0.0 };
        self.counts[Self::bin(v)] += 1;
        self.n += 1;
        self.max = self.max.max(v);
    }

    /// Values added.
    pub fn len(&self) -> u64 {
        self.n
    }

    /// True before the first value.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Largest value added \[µs\] (exact; 0 when empty).
    pub fn max(&self) -> f64 {
        self.max
    }

    /// The `f`-quantile (`0 ≤ f ≤ 1`) \[µs\]: of the values sorted, the one at index
    /// `round((n − 1)·f)`, given as the upper edge of its bin, at most [`Histogram::max`]; NaN
    /// when empty.
    pub fn quantile(&self, f: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let rank = ((self.n - 1) as f64 * f.clamp(0.0, 1.0)).round() as u64;
        let mut seen = 0;
        for (i, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen > rank {
                return Self::upper(i).min(self.max);
            }
        }
        self.max
    }

    /// Median, 99th percentile and maximum \[µs\].
    pub fn summary(&self) -> Quantiles {
        Quantiles { p50: self.quantile(0.5), p99: self.quantile(0.99), max: self.max }
    }
}

/// A duration's median, 99th percentile and maximum \[µs\].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quantiles {
    /// Median \[µs\] (within a bin: 1 µs below 64 µs, 3.1 % above).
    #[serde(deserialize_with = "crate::nullable::real")]
    pub p50: f64,
    /// 99th percentile \[µs\] (same resolution).
    #[serde(deserialize_with = "crate::nullable::real")]
    pub p99: f64,
    /// Largest \[µs\] (exact).
    #[serde(deserialize_with = "crate::nullable::real")]
    pub max: f64,
}

/// The timing of a real-time run in the metrics (`timing` in `metrics.json`, absent for a
/// simulated run).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingMetrics {
    /// Samples timed.
    pub samples: u64,
    /// Wake − deadline `k·Ts` \[µs\].
    pub jitter_us: Quantiles,
    /// Wake → command written \[µs\].
    pub compute_us: Quantiles,
    /// Samples whose command was written after the next deadline `(k+1)·Ts`.
    pub deadline_misses: u64,
}

/// Accumulates the timing of the records that carry one, in fixed memory.
#[derive(Clone, Debug, Default)]
pub struct TimingStats {
    jitter: Histogram,
    compute: Histogram,
    misses: u64,
}

impl TimingStats {
    /// No samples yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds one sample's timing.
    pub fn add(&mut self, t: &Timing) {
        self.jitter.add(t.jitter * 1e6);
        self.compute.add(t.compute * 1e6);
        self.misses += u64::from(t.deadline_miss);
    }

    /// The metrics, `None` when no record was timed (a virtual clock's run).
    pub fn metrics(&self) -> Option<TimingMetrics> {
        (!self.jitter.is_empty()).then(|| TimingMetrics {
            samples: self.jitter.len(),
            jitter_us: self.jitter.summary(),
            compute_us: self.compute.summary(),
            deadline_misses: self.misses,
        })
    }
}

impl Observer for TimingStats {
    fn record(&mut self, r: &Record) {
        if let Some(t) = &r.timing {
            self.add(t);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The index `round((n − 1)·f)` of `sorted`, the quantile the histogram approximates.
    fn exact(sorted: &[f64], f: f64) -> f64 {
        sorted[((sorted.len() - 1) as f64 * f).round() as usize]
    }

    fn width_at(v: f64) -> f64 {
        if v < LINEAR as f64 {
            1.0
        } else {
            f64::powi(2.0, ((v.to_bits() >> 52) & 0x7ff) as i32 - 1023) / SUB as f64
        }
    }

    fn check(values: &[f64]) {
        let mut h = Histogram::new();
        for &v in values {
            h.add(v);
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        for f in [0.0, 0.01, 0.1, 0.25, 0.5, 0.75, 0.9, 0.99, 0.999, 1.0] {
            let (q, e) = (h.quantile(f), exact(&sorted, f));
            assert!(q >= e && q - e <= width_at(e), "f = {f}: histogram {q}, exact {e}");
        }
        assert_eq!(h.max(), sorted[sorted.len() - 1]);
        assert_eq!(h.len(), values.len() as u64);
    }

    /// A deterministic pseudo-random sequence in [0, 1) (xorshift), no dependency.
    fn uniform(n: usize, mut s: u64) -> Vec<f64> {
        (0..n)
            .map(|_| {
                s ^= s << 13;
                s ^= s >> 7;
                s ^= s << 17;
                (s >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    #[test]
    fn quantiles_are_within_one_bin_above_the_sorted_reference() {
        // Uniform over 0–100 µs (both bin regimes), log-uniform over 0.1 µs–100 s (every octave),
        // a heavy tail of rare misses, and integers at the linear bins' edges.
        check(&uniform(10_000, 1).iter().map(|u| 100.0 * u).collect::<Vec<_>>());
        check(&uniform(10_000, 2).iter().map(|u| 10f64.powf(-1.0 + 9.0 * u)).collect::<Vec<_>>());
        let tail: Vec<f64> = uniform(5_000, 3)
            .iter()
            .enumerate()
            .map(|(i, u)| if i % 97 == 0 { 5e4 * u } else { 20.0 * u })
            .collect();
        check(&tail);
        check(&(0..200).map(f64::from).collect::<Vec<_>>());
        check(&[42.0]);
    }

    #[test]
    fn powers_of_two_open_their_bin_and_the_overflow_takes_the_rest() {
        assert_eq!(Histogram::bin(63.999), 63);
        assert_eq!(Histogram::bin(64.0), 64);
        assert_eq!(Histogram::bin(128.0), 64 + SUB);
        assert_eq!(Histogram::upper(64), 66.0);
        assert_eq!(Histogram::bin(2f64.powi(30)), BINS - 1);
        let mut h = Histogram::new();
        h.add(1e12);
        assert_eq!(h.quantile(0.5), 1e12);
    }

    #[test]
    fn negative_and_nan_count_as_zero_and_empty_is_nan() {
        let mut h = Histogram::new();
        assert!(h.quantile(0.5).is_nan());
        h.add(-3.0);
        h.add(f64::NAN);
        assert_eq!((h.len(), h.quantile(1.0), h.max()), (2, 0.0, 0.0));
    }

    #[test]
    fn a_run_without_timed_samples_has_no_timing_metrics() {
        assert_eq!(TimingStats::new().metrics(), None);
        let mut s = TimingStats::new();
        s.add(&Timing { jitter: 20e-6, compute: 5e-6, deadline_miss: false });
        s.add(&Timing { jitter: 30e-6, compute: 15e-3, deadline_miss: true });
        let m = s.metrics().unwrap();
        assert_eq!((m.samples, m.deadline_misses), (2, 1));
        assert!((m.compute_us.max - 15_000.0).abs() < 1e-6);
    }
}
