//! Statistics of paired samples and of proportions, for comparing methods on the same cranes:
//!
//! - [`bootstrap_mean_ci`]: the percentile bootstrap interval of a mean (Efron & Tibshirani,
//!   "An Introduction to the Bootstrap", 1993, §13.3): `B` resamples of the `n` values with
//!   replacement, drawn by a seeded [`Rng`], their means sorted, the interval from the
//!   `⌈B·α/2⌉`-th to the `⌈B·(1 − α/2)⌉`-th of them.
//! - [`wilcoxon`]: the Wilcoxon signed-rank test of a median difference of 0, two-sided. Zero
//!   differences are dropped (Wilcoxon's own treatment, SciPy's `zero_method="wilcox"`); ties
//!   share their mean rank. For `n ≤ 25` nonzero differences the p-value is exact: the
//!   statistic's distribution over the `2^n` sign patterns of the observed ranks (so exact under
//!   ties too), `p = min(1, 2·min(P(W⁺ ≤ w), P(W⁺ ≥ w)))`. Above, the normal approximation
//!   `z = (W⁺ − n(n+1)/4) / σ`, `σ² = n(n+1)(2n+1)/24 − Σ(t³ − t)/48` over the groups of `t` tied
//!   ranks, `p = erfc(|z|/√2)`, without continuity correction (SciPy's default).
//! - [`wilson`]: the Wilson score interval of a proportion (Wilson 1927; Newcombe 1998,
//!   "Two-sided confidence intervals for the single proportion", method 3).

use crane_model::rng::Rng;
use serde::Serialize;

/// `z` of a two-sided 95 % interval: `Φ⁻¹(0.975)`.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Largest `n` whose Wilcoxon p-value is exact.
pub const WILCOXON_EXACT_MAX: usize = 25;

/// Mean of `v` (NaN when empty).
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// Median of `v`, the mean of the middle two for an even count (NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// The percentile bootstrap `1 − alpha` interval `[lo, hi]` of the mean of `v` from `resamples`
/// resamples drawn by `Rng::new(seed)` (NaN for an empty sample).
pub fn bootstrap_mean_ci(v: &[f64], resamples: usize, alpha: f64, seed: u64) -> [f64; 2] {
    let n = v.len();
    if n == 0 || resamples == 0 {
        return [f64::NAN; 2];
    }
    let mut rng = Rng::new(seed);
    let mut means: Vec<f64> = (0..resamples)
        .map(|_| {
            let mut s = 0.0;
            for _ in 0..n {
                // An index in 0..n from 64 random bits (Lemire's multiply-shift; bias < n/2^64).
                let j = ((u128::from(rng.next_u64()) * n as u128) >> 64) as usize;
                s += v[j];
            }
            s / n as f64
        })
        .collect();
    means.sort_by(|a, b| a.total_cmp(b));
    let rank = |p: f64| means[((p * resamples as f64).ceil() as usize).clamp(1, resamples) - 1];
    [rank(alpha / 2.0), rank(1.0 - alpha / 2.0)]
}

/// How a Wilcoxon p-value was computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PMethod {
    /// The exact distribution of the statistic over the sign patterns.
    Exact,
    /// The normal approximation with the tie correction.
    Normal,
}

/// The Wilcoxon signed-rank test of a sample of differences.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Wilcoxon {
    /// Nonzero differences (the test's `n`).
    pub n: usize,
    /// Zero differences, dropped.
    pub zeros: usize,
    /// Sum of the ranks of the positive differences.
    pub w_plus: f64,
    /// Sum of the ranks of the negative differences.
    pub w_minus: f64,
    /// Two-sided p-value (NaN when every difference is 0).
    pub p: f64,
    /// How `p` was computed.
    pub method: PMethod,
}

/// The signed ranks' parts: the nonzero differences' mean ranks, whether each is positive, and
/// the zeros dropped.
fn signed_ranks(d: &[f64]) -> (Vec<f64>, Vec<bool>, usize) {
    let mut nz: Vec<f64> = d.iter().copied().filter(|x| *x != 0.0 && x.is_finite()).collect();
    let zeros = d.iter().filter(|x| **x == 0.0).count();
    nz.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let mut ranks = vec![0.0; nz.len()];
    let mut i = 0;
    while i < nz.len() {
        let mut j = i;
        while j + 1 < nz.len() && nz[j + 1].abs() == nz[i].abs() {
            j += 1;
        }
        let r = 0.5 * ((i + 1) + (j + 1)) as f64;
        ranks[i..=j].fill(r);
        i = j + 1;
    }
    let positive = nz.iter().map(|x| *x > 0.0).collect();
    (ranks, positive, zeros)
}

/// The two-sided Wilcoxon signed-rank test of the differences `d` (non-finite ones ignored),
/// exact for `n ≤` [`WILCOXON_EXACT_MAX`], else by the normal approximation.
pub fn wilcoxon(d: &[f64]) -> Wilcoxon {
    let n = d.iter().filter(|x| **x != 0.0 && x.is_finite()).count();
    wilcoxon_by(d, if n <= WILCOXON_EXACT_MAX { PMethod::Exact } else { PMethod::Normal })
}

/// [`wilcoxon`] with the p-value computed by `method` whatever `n` (the exact one costs
/// `O(n³)`).
pub fn wilcoxon_by(d: &[f64], method: PMethod) -> Wilcoxon {
    let (ranks, positive, zeros) = signed_ranks(d);
    let n = ranks.len();
    let w_plus: f64 = ranks.iter().zip(&positive).filter(|(_, p)| **p).map(|(r, _)| r).sum();
    let total = (n * (n + 1)) as f64 / 2.0;
    let w_minus = total - w_plus;
    let p = if n == 0 {
        f64::NAN
    } else {
        match method {
            PMethod::Exact => exact_p(&ranks, w_plus),
            PMethod::Normal => {
                let nf = n as f64;
                let mut ties = 0.0;
                let mut i = 0;
                while i < n {
                    let t = ranks[i..].iter().take_while(|r| **r == ranks[i]).count() as f64;
                    ties += t * t * t - t;
                    i += t as usize;
                }
                let var = nf * (nf + 1.0) * (2.0 * nf + 1.0) / 24.0 - ties / 48.0;
                let z = (w_plus - nf * (nf + 1.0) / 4.0) / var.sqrt();
                if var > 0.0 {
                    libm::erfc(z.abs() / core::f64::consts::SQRT_2)
                } else {
                    1.0
                }
            }
        }
    };
    Wilcoxon { n, zeros, w_plus, w_minus, p, method }
}

/// The exact two-sided p-value of `W⁺ = w_plus` given the (mean) `ranks`: the doubled ranks are
/// whole numbers, so the counts of sign patterns by their sum are a subset-sum table.
fn exact_p(ranks: &[f64], w_plus: f64) -> f64 {
    let r2: Vec<usize> = ranks.iter().map(|r| (2.0 * r).round() as usize).collect();
    let top: usize = r2.iter().sum();
    let mut count = vec![0.0f64; top + 1];
    count[0] = 1.0;
    let mut reach = 0;
    for &r in &r2 {
        for s in (0..=reach).rev() {
            if count[s] != 0.0 {
                count[s + r] += count[s];
            }
        }
        reach += r;
    }
    let all = 2f64.powi(ranks.len() as i32);
    let w = (2.0 * w_plus).round() as usize;
    let below: f64 = count[..=w].iter().sum();
    let above: f64 = count[w..].iter().sum();
    (2.0 * below.min(above) / all).min(1.0)
}

/// The Wilson score `1 − α` interval `[lo, hi]` (`z` = `Φ⁻¹(1 − α/2)`, e.g. [`Z95`]) of `k`
/// successes of `n` (NaN for `n = 0`).
pub fn wilson(k: u64, n: u64, z: f64) -> [f64; 2] {
    if n == 0 {
        return [f64::NAN; 2];
    }
    let (nf, p) = (n as f64, k as f64 / n as f64);
    let z2 = z * z;
    let den = 1.0 + z2 / nf;
    let centre = (p + z2 / (2.0 * nf)) / den;
    let half = z / den * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_median_of_small_samples() {
        assert_eq!(mean(&[1.0, 2.0, 6.0]), 3.0);
        assert_eq!(median(&[5.0, 1.0, 3.0]), 3.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(mean(&[]).is_nan() && median(&[]).is_nan());
    }

    /// The percentile bootstrap's 95 % interval of the mean difference covers the true shift
    /// of normal samples in about 95 % of seeds (a little less for n = 40: the percentile
    /// interval is known to undercover slightly); 600 seeds give a standard error of 0.9 %.
    #[test]
    fn the_bootstrap_interval_covers_a_known_mean_shift_about_95_percent_of_the_time() {
        let (shift, n, seeds) = (0.7, 40, 600);
        let mut covered = 0;
        let mut width = 0.0;
        for seed in 0..seeds {
            let mut rng = Rng::for_stream(1234, seed);
            // Paired: a crane's own figure plus noise; the differences are N(shift, 0.5²).
            let d: Vec<f64> = (0..n).map(|_| shift + 0.5 * rng.normal()).collect();
            let [lo, hi] = bootstrap_mean_ci(&d, 1000, 0.05, seed ^ 0xB007);
            assert!(lo <= mean(&d) && mean(&d) <= hi);
            if lo <= shift && shift <= hi {
                covered += 1;
            }
            width += hi - lo;
        }
        let coverage = covered as f64 / seeds as f64;
        assert!((0.915..=0.975).contains(&coverage), "coverage {coverage}");
        // And it is as wide as the normal theory says: 2·1.96·0.5/√40 = 0.31.
        let w = width / seeds as f64;
        assert!((0.28..0.33).contains(&w), "mean width {w}");
    }

    #[test]
    fn the_bootstrap_interval_is_reproducible_from_its_seed() {
        let d = [0.1, -0.4, 0.3, 0.9, 0.2];
        assert_eq!(bootstrap_mean_ci(&d, 2000, 0.05, 3), bootstrap_mean_ci(&d, 2000, 0.05, 3));
        assert_eq!(bootstrap_mean_ci(&[2.0; 7], 500, 0.05, 1), [2.0, 2.0]);
        assert!(bootstrap_mean_ci(&[], 500, 0.05, 1)[0].is_nan());
    }

    /// SciPy's documentation of `scipy.stats.wilcoxon` (Fisher's 15 height differences of
    /// cross- and self-fertilised plants): W = 24, exact p = 0.041259765625 (= 2·676/2^15: 676 of
    /// the 2^15 subsets of 1..15 sum to at most 24), normal approximation p = 0.04088813291185591
    /// (z = (24 − 60)/√310).
    #[test]
    fn wilcoxon_p_values_are_scipys_on_fishers_example() {
        let d = [6.0, 8.0, 14.0, 16.0, 23.0, 24.0, 28.0, 29.0, 41.0, -48.0, 49.0, 56.0, 60.0, -67.0, 75.0];
        let w = wilcoxon(&d);
        assert_eq!((w.n, w.w_minus, w.w_plus, w.method), (15, 24.0, 96.0, PMethod::Exact));
        assert_eq!(w.p, 0.041259765625);
        let a = wilcoxon_by(&d, PMethod::Normal);
        assert!((a.p - 0.040_888_132_911_855_91).abs() < 1e-12, "{}", a.p);
        // The signs reversed give the same two-sided p.
        let neg: Vec<f64> = d.iter().map(|x| -x).collect();
        assert_eq!(wilcoxon(&neg).p, w.p);
    }

    /// By hand: n = 8, one negative difference of rank 3 (W⁻ = 3). Subsets of 1..8 summing to
    /// at most 3: {}, {1}, {2}, {3}, {1,2}: 5 of 256, so p = 10/256. n = 5 all positive: p =
    /// 2/32, the smallest two-sided p of five.
    #[test]
    fn wilcoxon_exact_p_values_by_hand() {
        let d = [1.0, 2.0, -3.0, 4.0, 5.0, 6.0, 7.0, 8.0];
        assert_eq!(wilcoxon(&d).p, 10.0 / 256.0);
        assert_eq!(wilcoxon(&[0.5, 1.0, 1.5, 2.0, 2.5]).p, 0.0625);
        // Zeros are dropped: the same test, n = 5.
        let z = wilcoxon(&[0.5, 0.0, 1.0, 1.5, 0.0, 2.0, 2.5]);
        assert_eq!((z.n, z.zeros, z.p), (5, 2, 0.0625));
        // Symmetric: one of each sign of equal size is no evidence at all.
        assert_eq!(wilcoxon(&[1.0, -1.0]).p, 1.0);
        assert!(wilcoxon(&[0.0, 0.0]).p.is_nan());
    }

    /// By hand, with ties: d = 1, 1, −1, 2, 2, 3: the |d| ranks 2, 2, 2, 4.5, 4.5, 6, W⁺ = 19,
    /// mean 10.5, σ² = 6·7·13/24 − ((27 − 3) + (8 − 2))/48 = 22.125, z = 8.5/√22.125 = 1.80708,
    /// p = 0.0707499. Exact, with those ranks: the doubled ranks 4, 4, 4, 9, 9, 12 (sum 42) and
    /// W⁺ doubled 38 or more in 4 of the 64 sign patterns (all positive: 42; one of the 4s
    /// negative: 38, three ways), so p = 2·4/64.
    #[test]
    fn wilcoxon_with_ties_by_hand() {
        let d = [1.0, 1.0, -1.0, 2.0, 2.0, 3.0];
        let a = wilcoxon_by(&d, PMethod::Normal);
        assert_eq!(a.w_plus, 19.0);
        assert!((a.p - 0.070_749_867).abs() < 1e-8, "{}", a.p);
        assert_eq!(wilcoxon(&d).p, 8.0 / 64.0);
    }

    #[test]
    fn wilcoxon_switches_to_the_normal_approximation_above_25() {
        let d: Vec<f64> = (1..=26).map(|i| if i % 3 == 0 { -(i as f64) } else { i as f64 }).collect();
        let w = wilcoxon(&d);
        assert_eq!(w.method, PMethod::Normal);
        // Close to the exact value at that n.
        let e = wilcoxon_by(&d, PMethod::Exact);
        assert!((w.p - e.p).abs() < 0.01, "{} vs {}", w.p, e.p);
    }

    /// Newcombe (1998), Table I, method 3 (the Wilson score interval): 81/263, 15/148, 0/20,
    /// 1/29; and 8/10 by hand: centre (0.8 + 1.92/10)/1.384 = 0.7167, half-width 0.2266.
    #[test]
    fn wilson_intervals_are_newcombes() {
        for (k, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
            (1, 29, 0.0061, 0.1718),
            (8, 10, 0.4902, 0.9433),
        ] {
            let [a, b] = wilson(k, n, Z95);
            assert!((a - lo).abs() < 5e-5 && (b - hi).abs() < 5e-5, "{k}/{n}: [{a}, {b}]");
        }
        assert_eq!(wilson(5, 5, Z95)[1], 1.0);
        assert!(wilson(0, 0, Z95)[0].is_nan());
    }
}
