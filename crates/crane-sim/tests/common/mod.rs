//! What the property tests of this crate share.

use proptest::test_runner::{Config as ProptestConfig, RngSeed};

/// `n` cases drawn from a fixed seed, so that a run of the tests reproduces (and CI cannot fail at
/// random); `PROPTEST_RNG_SEED=<u64>` draws others and `PROPTEST_CASES` sets their number, as
/// `tools/soak_properties.sh` does with fresh seeds. A case it finds goes into the test's
/// `.proptest-regressions` file (replayed first on every run) or becomes a named test.
pub fn cases(n: u32) -> ProptestConfig {
    let mut c = ProptestConfig::default();
    if std::env::var_os("PROPTEST_CASES").is_none() {
        c.cases = n;
    }
    if c.rng_seed == RngSeed::Random {
        c.rng_seed = RngSeed::Fixed(0x6b5a_2019);
    }
    c
}
