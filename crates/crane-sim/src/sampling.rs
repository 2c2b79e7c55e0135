//! Designs of a sweep: where in the unit cube `[0, 1)^DIMS` run `i` takes its crane from. Each
//! drawn quantity of [`crate::sweep`] is one dimension ([`DIMS`], in the order
//! `SweepConfig::draw` draws them), mapped to its range `[a, b]` as `a + (b − a)·u`, the uniform
//! draw's own map.
//!
//! - [`DesignKind::Uniform`]: run `i` draws its `u`s from `Rng::for_stream(seed, i)`, as every
//!   sweep did before designs existed (the same cranes, to the last bit).
//! - [`DesignKind::Lhs`], a Latin hypercube (McKay, Beckman & Conover 1979): in dimension `d`,
//!   run `i` falls in stratum `π_d(i)` of the `N` equal strata, `π_d` a permutation of `0..N`
//!   keyed by `(seed, d)`, jittered uniformly inside the stratum. `π_d(i)` is computed alone (a
//!   4-round Feistel network on the smallest even number of bits holding `N − 1`, cycle-walked
//!   into `0..N`: Black & Rogaway 2002, "Ciphers with arbitrary finite domains"), so run `i`
//!   is reproducible from `(seed, N, i)` and a shard computes its slice without the others.
//! - [`DesignKind::Sobol`]: point `i` of the Sobol sequence in Gray-code order with the direction
//!   numbers of S. Joe and F. Y. Kuo, `new-joe-kuo-6.21201` (dimensions 2–14; dimension 1 is
//!   van der Corput's), from "Constructing Sobol sequences with better two-dimensional
//!   projections", SIAM J. Sci. Comput. 30 (2008) 2635–2654,
//!   <https://web.maths.unsw.edu.au/~fkuo/sobol/>, each coordinate digitally shifted (XOR of its
//!   32 bits) by a word drawn from the seed. A digital shift keeps the sequence's nets: the
//!   first `2^m` points fill every one of the `2^m` intervals of a dimension exactly once.

use crane_model::rng::{splitmix64, Rng};
use serde::{Deserialize, Serialize};

/// Dimensions of a sweep's draw: load mass, rope offset, friction x, y, l, damping, gust force,
/// gust direction, gust start, gust duration, position noise, angle noise, initial swing, its
/// direction.
pub const DIMS: usize = 14;

/// How the runs of a sweep spread over the `[sweep]` ranges.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DesignKind {
    /// Independent uniform draws per run (the default).
    #[default]
    Uniform,
    /// A Latin hypercube over the runs.
    Lhs,
    /// A digitally shifted Sobol sequence.
    Sobol,
}

impl DesignKind {
    /// Its name: `uniform`, `lhs` or `sobol`.
    pub fn name(self) -> &'static str {
        match self {
            DesignKind::Uniform => "uniform",
            DesignKind::Lhs => "lhs",
            DesignKind::Sobol => "sobol",
        }
    }

    /// Reads a name of [`DesignKind::name`].
    pub fn parse(text: &str) -> Result<DesignKind, String> {
        match text {
            "uniform" => Ok(DesignKind::Uniform),
            "lhs" => Ok(DesignKind::Lhs),
            "sobol" => Ok(DesignKind::Sobol),
            _ => Err(format!("design `{text}`: must be uniform, lhs or sobol")),
        }
    }

    /// True for the default, [`DesignKind::Uniform`] (which files written before designs leave
    /// out).
    pub fn is_uniform(&self) -> bool {
        *self == DesignKind::Uniform
    }
}

impl std::fmt::Display for DesignKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The design of one sweep: its kind, seed and number of runs (a Latin hypercube's strata).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Design {
    /// Which design.
    pub kind: DesignKind,
    /// The sweep's seed.
    pub seed: u64,
    /// Runs of the whole sweep, all shards.
    pub runs: u64,
}

impl Design {
    /// The uniform draws of `seed` (which need no run count).
    pub fn uniform(seed: u64) -> Design {
        Design { kind: DesignKind::Uniform, seed, runs: 0 }
    }

    /// Run `index`'s point in `[0, 1)^DIMS`; `None` for the uniform design, whose runs draw from
    /// their own stream as they need.
    pub fn point(&self, index: u64) -> Option<[f64; DIMS]> {
        match self.kind {
            DesignKind::Uniform => None,
            DesignKind::Lhs => Some(lhs_point(self.seed, self.runs, index)),
            DesignKind::Sobol => Some(sobol_point(self.seed, index)),
        }
    }
}

/// The largest double below 1.
const BELOW_ONE: f64 = 1.0 - f64::EPSILON / 2.0;

/// Run `index` of `runs` of a Latin hypercube keyed by `seed`.
pub fn lhs_point(seed: u64, runs: u64, index: u64) -> [f64; DIMS] {
    let n = runs.max(1);
    let mut jitter = Rng::for_stream(splitmix64(seed ^ 0x4C48_535F_4A49_5454), index);
    let mut p = [0.0; DIMS];
    for (d, u) in p.iter_mut().enumerate() {
        let key = splitmix64(seed ^ splitmix64(0x4C48_535F_5045_524D ^ d as u64));
        let stratum = permute(index % n, n, key);
        *u = ((stratum as f64 + jitter.uniform(0.0, 1.0)) / n as f64).min(BELOW_ONE);
    }
    p
}

/// `π(i)`, a permutation of `0..n` keyed by `key`: a 4-round balanced Feistel network on the
/// smallest even number of bits that holds `n − 1`, cycle-walked until it lands in `0..n`.
pub fn permute(i: u64, n: u64, key: u64) -> u64 {
    assert!(i < n, "permute: {i} is not in 0..{n}");
    if n == 1 {
        return 0;
    }
    let bits = 64 - (n - 1).leading_zeros();
    let half = bits.div_ceil(2);
    let mask = (1u64 << half) - 1;
    let mut x = i;
    loop {
        let (mut l, mut r) = (x >> half, x & mask);
        for round in 0..4u64 {
            let f = splitmix64(key ^ (round << 58) ^ r) & mask;
            (l, r) = (r, l ^ f);
        }
        x = (l << half) | r;
        // A permutation of 0..2^(2·half): the cycle through i comes back into 0..n.
        if x < n {
            return x;
        }
    }
}

/// `new-joe-kuo-6.21201`, dimensions 2–14: the degree `s` of the primitive polynomial, its
/// coefficients `a` and the initial direction numbers `m_1 … m_s`.
const JOE_KUO: [(u32, u32, &[u32]); DIMS - 1] = [
    (1, 0, &[1]),
    (2, 1, &[1, 3]),
    (3, 1, &[1, 3, 1]),
    (3, 2, &[1, 1, 1]),
    (4, 1, &[1, 1, 3, 3]),
    (4, 4, &[1, 3, 5, 13]),
    (5, 2, &[1, 1, 5, 5, 17]),
    (5, 4, &[1, 1, 5, 5, 5]),
    (5, 7, &[1, 1, 7, 11, 19]),
    (5, 11, &[1, 1, 5, 1, 1]),
    (5, 13, &[1, 1, 1, 3, 11]),
    (5, 14, &[1, 3, 5, 5, 31]),
    (6, 1, &[1, 3, 3, 9, 7, 49]),
];

/// Bits of a Sobol coordinate.
const BITS: usize = 32;

/// The direction numbers `v_k = m_k · 2^(32−k)` of every dimension (Joe & Kuo's recurrence).
fn directions() -> &'static [[u32; BITS]; DIMS] {
    static V: std::sync::OnceLock<[[u32; BITS]; DIMS]> = std::sync::OnceLock::new();
    V.get_or_init(|| {
        let mut v = [[0u32; BITS]; DIMS];
        for k in 0..BITS {
            v[0][k] = 1 << (BITS - 1 - k);
        }
        for (j, (s, a, m)) in JOE_KUO.iter().enumerate() {
            let (s, row) = (*s as usize, &mut v[j + 1]);
            for k in 0..BITS {
                row[k] = if k < s {
                    m[k] << (BITS - 1 - k)
                } else {
                    let mut x = row[k - s] ^ (row[k - s] >> s);
                    for i in 1..s {
                        if (a >> (s - 1 - i)) & 1 == 1 {
                            x ^= row[k - i];
                        }
                    }
                    x
                };
            }
        }
        v
    })
}

/// Point `index` (from 0, in Gray-code order) of the Sobol sequence, unshifted, as 32-bit
/// integers (`u = x / 2^32`).
pub fn sobol_bits(index: u64) -> [u32; DIMS] {
    assert!(index < 1 << BITS, "a Sobol sequence of 32-bit directions has 2^32 points");
    let gray = index ^ (index >> 1);
    let v = directions();
    let mut x = [0u32; DIMS];
    for (d, xd) in x.iter_mut().enumerate() {
        for (k, vk) in v[d].iter().enumerate() {
            if (gray >> k) & 1 == 1 {
                *xd ^= vk;
            }
        }
    }
    x
}

/// Point `index` of the Sobol sequence digitally shifted by words drawn from `seed`.
pub fn sobol_point(seed: u64, index: u64) -> [f64; DIMS] {
    let mut shift = Rng::for_stream(splitmix64(seed ^ 0x534F_424F_4C5F_5348), 0);
    let x = sobol_bits(index);
    let mut p = [0.0; DIMS];
    for (u, xd) in p.iter_mut().zip(x) {
        let s = (shift.next_u64() >> 32) as u32;
        *u = f64::from(xd ^ s) / (1u64 << BITS) as f64;
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The strata of dimension `d` that `runs` points fall in, sorted.
    fn strata(points: &[[f64; DIMS]], d: usize, n: u64) -> Vec<u64> {
        let mut s: Vec<u64> = points.iter().map(|p| (p[d] * n as f64).floor() as u64).collect();
        s.sort_unstable();
        s
    }

    #[test]
    fn a_latin_hypercube_hits_every_stratum_of_every_dimension_exactly_once() {
        for (seed, runs) in [(0, 1), (1, 2), (3, 7), (7, 100), (42, 1000), (5, 4097)] {
            let points: Vec<_> = (0..runs).map(|i| lhs_point(seed, runs, i)).collect();
            for d in 0..DIMS {
                assert_eq!(
                    strata(&points, d, runs),
                    (0..runs).collect::<Vec<_>>(),
                    "seed {seed} N {runs} d {d}"
                );
                assert!(points.iter().all(|p| (0.0..1.0).contains(&p[d])));
            }
        }
    }

    #[test]
    fn a_latin_hypercube_point_depends_on_seed_runs_and_index_alone_and_differs_by_seed() {
        assert_eq!(lhs_point(9, 50, 17), lhs_point(9, 50, 17));
        assert_ne!(lhs_point(9, 50, 17), lhs_point(10, 50, 17));
        // The dimensions' permutations are not all the same one.
        let points: Vec<_> = (0..50).map(|i| lhs_point(9, 50, i)).collect();
        let order = |d: usize| points.iter().map(|p| (p[d] * 50.0) as u64).collect::<Vec<_>>();
        assert_ne!(order(0), order(1));
    }

    #[test]
    fn the_permutation_is_a_bijection_of_0_to_n() {
        for n in [1u64, 2, 3, 5, 16, 17, 1000, 65_537] {
            let mut seen = vec![false; n as usize];
            for i in 0..n {
                let j = permute(i, n, 0xDEAD_BEEF ^ n) as usize;
                assert!(!seen[j], "n {n}: {j} twice");
                seen[j] = true;
            }
        }
    }

    #[test]
    fn the_unshifted_sobol_sequence_starts_as_joe_and_kuo_give_it() {
        // Dimensions 1 and 2 of the first 8 points (Gray-code order), as in Joe & Kuo's notes
        // and every implementation of their numbers (e.g. scipy.stats.qmc.Sobol, scramble=False).
        let want = [
            [0.0, 0.0],
            [0.5, 0.5],
            [0.75, 0.25],
            [0.25, 0.75],
            [0.375, 0.375],
            [0.875, 0.875],
            [0.625, 0.125],
            [0.125, 0.625],
        ];
        for (i, w) in want.iter().enumerate() {
            let x = sobol_bits(i as u64);
            let got = [f64::from(x[0]) / 2f64.powi(32), f64::from(x[1]) / 2f64.powi(32)];
            assert_eq!(&got, w, "point {i}");
        }
        // Dimension 3 (s = 2, a = 1, m = 1, 3): m_3 = 2·a_1·m_2 ⊕ 4·m_1 ⊕ m_1 = 6 ⊕ 4 ⊕ 1 = 3, so
        // v_1, v_2, v_3 = 1/2, 3/4, 3/8.
        let v = directions();
        assert_eq!(v[2][0], 1 << 31);
        assert_eq!(v[2][1], 3 << 30);
        assert_eq!(v[2][2], 3 << 29);
    }

    #[test]
    fn shifted_sobol_points_fill_every_interval_of_each_dimension_once_per_power_of_two() {
        for m in [0u32, 1, 4, 10] {
            let n = 1u64 << m;
            let points: Vec<_> = (0..n).map(|i| sobol_point(11, i)).collect();
            for d in 0..DIMS {
                assert_eq!(strata(&points, d, n), (0..n).collect::<Vec<_>>(), "2^{m}, dimension {d}");
            }
        }
        // The first two dimensions are a (0, 2)-sequence: 16 points put one in each box of a
        // 4 x 4 grid, shifted or not.
        let points: Vec<_> = (0..16).map(|i| sobol_point(11, i)).collect();
        let mut boxes: Vec<_> = points.iter().map(|p| ((p[0] * 4.0) as u32, (p[1] * 4.0) as u32)).collect();
        boxes.sort_unstable();
        boxes.dedup();
        assert_eq!(boxes.len(), 16);
        assert_ne!(sobol_point(11, 3), sobol_point(12, 3));
    }
}
