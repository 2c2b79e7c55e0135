//! Sharded sweeps: a sweep of `runs` runs cut into `N` contiguous slices of run indices
//! ([`Shard::indices`]), each run anywhere (a cluster's job array) into a [`Partial`], and the
//! partials merged back ([`merge`]) into exactly the rows of the unsharded sweep, from which
//! [`crate::sweep::summarize`] and [`crate::sweep::runs_table`] give its summary and runs table.
//!
//! Exact because run `i` depends on `(seed, i)` alone (see [`crate::sweep`]), and because a
//! partial's floats are written as the shortest text that reads back to the same bits (`null`
//! for NaN, read back as NaN); with a space-filling design ([`crate::sampling`]) run `i` depends
//! on `(seed, runs, i)`. Partials of different experiments, sweep ranges, methods, seeds,
//! designs, run counts or versions are refused: the [`fingerprint`] is a hash of the validated experiment
//! and its `[sweep]` ranges, not of the file's name or path.
//!
//! ```
//! use crane_sim::shard::{merge, Partial, Shard};
//! use crane_sim::sweep::run_one;
//!
//! let src = crane_sim::FAST_TOML;
//! let loaded = crane_sim::experiment::parse(src, "fast.toml", "fast", crane_sim::Purpose::Run).unwrap();
//! let (exp, cfg) = (loaded.experiment, loaded.sweep.unwrap_or_default());
//! let parts: Vec<Partial> = (1..=2)
//!     .map(|k| {
//!         let shard = Shard::parse(&format!("{k}/2")).unwrap();
//!         let rows = shard.indices(3).map(|i| run_one(&exp, &cfg, 7, i)).collect();
//!         Partial::new(&exp, &cfg, 7, 3, shard, rows)
//!     })
//!     .collect();
//! let text = parts[1].to_json();
//! let back = Partial::from_json(&text, "b/shard.json").unwrap();
//! let whole = merge(vec![parts[0].clone(), back]).unwrap();
//! assert_eq!(whole.shard, Shard { k: 1, n: 1 });
//! assert_eq!(whole.rows.iter().map(|r| r.draw.index).collect::<Vec<_>>(), [0, 1, 2]);
//! ```

use std::collections::BTreeMap;
use std::ops::Range;

use crane_runtime::output::Rows;
use serde::{Deserialize, Serialize};

use crate::experiment::{Experiment, SweepConfig};
use crate::sampling::DesignKind;
use crate::sweep::{command_unit, runs_table_of, summarize, Summary, SweepRow};

/// Most shards a sweep is cut into.
pub const MAX_SHARDS: u64 = 10_000;

/// Shard `k` of `n` (1-based, `1 <= k <= n <=` [`MAX_SHARDS`]): written `K/N`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// Which slice, from 1.
    pub k: u64,
    /// How many slices.
    pub n: u64,
}

impl Shard {
    /// The whole sweep, `1/1`.
    pub const WHOLE: Shard = Shard { k: 1, n: 1 };

    /// `K/N`, e.g. `3/8`.
    pub fn parse(text: &str) -> Result<Shard, String> {
        let bad = |why: &str| format!("shard `{text}`: {why}");
        let (k, n) = text.split_once('/').ok_or_else(|| bad("write it K/N, e.g. 3/8 (shard 3 of 8)"))?;
        let num = |s: &str, what: &str| {
            s.trim().parse::<u64>().map_err(|_| bad(&format!("{what} `{s}` is not a whole number")))
        };
        let shard = Shard { k: num(k, "K")?, n: num(n, "N")? };
        shard.check().map_err(|e| bad(&e))?;
        Ok(shard)
    }

    /// Why `self` is not a shard, if it is not.
    fn check(&self) -> Result<(), String> {
        let Shard { k, n } = *self;
        if n == 0 || n > MAX_SHARDS {
            return Err(format!("N = {n} must be in [1, {MAX_SHARDS}]"));
        }
        if k == 0 || k > n {
            return Err(format!("K = {k} must be in [1, N = {n}]"));
        }
        Ok(())
    }

    /// The run indices of this shard of a sweep of `runs`: contiguous, the slices' sizes
    /// differing by at most one, the slices `1/N ..= N/N` together exactly `0..runs` (a shard of
    /// a sweep of fewer runs than shards may be empty).
    pub fn indices(&self, runs: u64) -> Range<u64> {
        let at = |k: u64| (u128::from(k) * u128::from(runs) / u128::from(self.n.max(1))) as u64;
        at(self.k.saturating_sub(1))..at(self.k)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// The fingerprint of a sweep of `exp` over `cfg`'s ranges: 16 hex digits of the FNV-1a 64 hash
/// of their `Debug` text (every validated value, floats to the last bit, and the experiment's
/// name, which its outputs carry; not its warnings) and the method's name. Two partials merge
/// only if their fingerprints are equal.
pub fn fingerprint(exp: &Experiment, cfg: &SweepConfig) -> String {
    let mut e = exp.clone();
    e.warnings.clear();
    let text = format!("{e:?}\n{cfg:?}\n{}", exp.method.name);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// What one shard of a sweep ran (`shard.json`), or, merged ([`merge`]), the whole sweep (shard
/// `1/1`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Partial {
    /// The version of the crate that ran it (`CARGO_PKG_VERSION`).
    pub version: String,
    /// [`fingerprint`] of the experiment and its ranges.
    pub fingerprint: String,
    /// The experiment's name.
    pub experiment: String,
    /// The method.
    pub method: String,
    /// The sweep's seed.
    pub seed: u64,
    /// The design of its draws (absent: uniform, as before designs existed).
    #[serde(default, skip_serializing_if = "DesignKind::is_uniform")]
    pub design: DesignKind,
    /// Runs of the whole sweep (all shards).
    pub runs: u64,
    /// Which slice of them.
    pub shard: Shard,
    /// The nominal load \[kg\]: the runs table's `load_mass` of a run that drew none.
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub load_mass: f64,
    /// The unit of the drives' commands ([`command_unit`]).
    pub command_unit: String,
    /// Cut short (Ctrl-C): some runs of the slice are missing; [`merge`] refuses it.
    pub interrupted: bool,
    /// Wall time it took \[s\] (merged: the sum of the shards').
    #[serde(deserialize_with = "crane_runtime::nullable::real")]
    pub elapsed_s: f64,
    /// Its runs, by index.
    pub rows: Vec<SweepRow>,
    /// Where it was read from, for messages (empty: built in memory); not in the JSON.
    #[serde(skip)]
    pub source: String,
}

impl Partial {
    /// The partial of `shard` of the sweep of `exp` over `cfg` with `seed` and `runs` in all,
    /// holding `rows` (marked interrupted when they are fewer than the slice's runs); its
    /// `elapsed_s` 0, for the caller to set.
    pub fn new(
        exp: &Experiment,
        cfg: &SweepConfig,
        seed: u64,
        runs: u64,
        shard: Shard,
        mut rows: Vec<SweepRow>,
    ) -> Partial {
        rows.sort_by_key(|r| r.draw.index);
        let slice = shard.indices(runs);
        Partial {
            version: env!("CARGO_PKG_VERSION").into(),
            fingerprint: fingerprint(exp, cfg),
            experiment: exp.name.clone(),
            method: exp.method.name.into(),
            seed,
            design: DesignKind::Uniform,
            runs,
            shard,
            load_mass: exp.plant.params.load_mass,
            command_unit: command_unit(exp).into(),
            interrupted: (rows.len() as u64) < slice.end - slice.start,
            elapsed_s: 0.0,
            rows,
            source: String::new(),
        }
    }

    /// The same partial of a sweep of `design` (whose rows the caller ran with it,
    /// [`crate::sweep::run_one_in`]).
    pub fn with_design(self, design: DesignKind) -> Partial {
        Partial { design, ..self }
    }

    /// As JSON: every float the shortest text that reads back to it, NaN as `null`.
    pub fn to_json(&self) -> String {
        // Nothing in a partial fails to serialise (no map with non-string keys).
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Reads a partial's JSON; errors name `file`. A partial of another version that does not
    /// read is refused naming both versions.
    pub fn from_json(text: &str, file: &str) -> Result<Partial, String> {
        let mut p: Partial = serde_json::from_str(text).map_err(|e| {
            let version = serde_json::from_str::<serde_json::Value>(text)
                .ok()
                .and_then(|v| v.get("version").and_then(|v| v.as_str()).map(String::from));
            match version {
                Some(v) if v != env!("CARGO_PKG_VERSION") => format!(
                    "{file}: written by crane {v}, which this crane ({}) cannot read: {e}",
                    env!("CARGO_PKG_VERSION")
                ),
                _ => format!("{file}: not a sweep shard's JSON: {e}"),
            }
        })?;
        p.shard.check().map_err(|e| format!("{file}: shard {}: {e}", p.shard))?;
        if crane_runtime::nullable::command_unit(&p.command_unit).is_none() {
            return Err(format!("{file}: command_unit `{}`: must be V, N, m/s or -", p.command_unit));
        }
        p.source = file.into();
        Ok(p)
    }

    /// How messages name it: its file and shard, or its shard.
    fn label(&self) -> String {
        match self.source.as_str() {
            "" => format!("shard {}", self.shard),
            s => format!("{s} (shard {})", self.shard),
        }
    }

    /// The summary of its rows (of the whole sweep once merged).
    pub fn summary(&self) -> Summary {
        summarize(&self.rows, self.runs, self.seed, &self.method)
    }

    /// The runs table of its rows, as [`crate::sweep::runs_table`] gives it for the experiment.
    pub fn runs_table(&self) -> Rows {
        let unit = crane_runtime::nullable::command_unit(&self.command_unit).unwrap_or("-");
        runs_table_of(self.load_mass, unit, &self.rows)
    }
}

/// The partials of every shard `1/N ..= N/N` of one sweep, combined into the whole sweep (shard
/// `1/1`, rows by index). Refuses, naming the partials and what differs: partials of different
/// versions (or of another version than this crate's), experiments or ranges (the fingerprint),
/// methods, seeds, designs or run counts; a set that is not every shard exactly once (a duplicate, a
/// missing one, different `N`); a shard whose rows are not exactly its slice's runs (one cut
/// short is incomplete).
pub fn merge(parts: Vec<Partial>) -> Result<Partial, String> {
    let first = parts.first().ok_or("no shards to merge")?.clone();
    let ours = env!("CARGO_PKG_VERSION");
    if first.version != ours {
        return Err(format!(
            "{}: written by crane {}, this crane is {ours}; merge with the version that ran the shards",
            first.label(),
            first.version
        ));
    }
    for p in &parts[1..] {
        let differs = |what: &str, a: &dyn std::fmt::Display, b: &dyn std::fmt::Display| {
            format!("{}: {what} {a}, but {} has {what} {b}", p.label(), first.label())
        };
        if p.version != first.version {
            return Err(differs("version", &p.version, &first.version));
        }
        if p.fingerprint != first.fingerprint {
            return Err(format!(
                "{}: a sweep of another experiment or other ranges than {} (fingerprint {}, not {}; \
                 experiment {} and {})",
                p.label(),
                first.label(),
                p.fingerprint,
                first.fingerprint,
                p.experiment,
                first.experiment
            ));
        }
        if p.method != first.method {
            return Err(differs("method", &p.method, &first.method));
        }
        if p.seed != first.seed {
            return Err(differs("seed", &p.seed, &first.seed));
        }
        if p.design != first.design {
            return Err(differs("design", &p.design, &first.design));
        }
        if p.runs != first.runs {
            return Err(differs("runs", &p.runs, &first.runs));
        }
        if p.shard.n != first.shard.n {
            return Err(format!(
                "{}: one of {} shards, but {} is one of {}",
                p.label(),
                p.shard.n,
                first.label(),
                first.shard.n
            ));
        }
    }
    let n = first.shard.n;
    let mut by_k: BTreeMap<u64, Partial> = BTreeMap::new();
    for p in parts {
        if let Some(q) = by_k.get(&p.shard.k) {
            return Err(format!("shard {} given twice: {} and {}", p.shard, q.label(), p.label()));
        }
        by_k.insert(p.shard.k, p);
    }
    let missing: Vec<String> =
        (1..=n).filter(|k| !by_k.contains_key(k)).map(|k| format!("{k}/{n}")).collect();
    if !missing.is_empty() {
        let shown = missing.iter().take(20).cloned().collect::<Vec<_>>().join(", ");
        let more =
            if missing.len() > 20 { format!(" and {} more", missing.len() - 20) } else { String::new() };
        return Err(format!("{} of the {n} shards missing: {shown}{more}", missing.len()));
    }
    let mut rows = Vec::with_capacity(first.runs.min(1 << 20) as usize);
    let mut elapsed = 0.0;
    for p in by_k.into_values() {
        let slice = p.shard.indices(p.runs);
        let mut got: Vec<SweepRow> = p.rows;
        got.sort_by_key(|r| r.draw.index);
        let label = if p.source.is_empty() { format!("shard {}", p.shard) } else { p.source.clone() };
        if let Some(r) = got.iter().find(|r| !slice.contains(&r.draw.index)) {
            return Err(format!(
                "{label}: holds run {}, not of its slice {}..{} of shard {}",
                r.draw.index, slice.start, slice.end, p.shard
            ));
        }
        if let Some(w) = got.windows(2).find(|w| w[0].draw.index == w[1].draw.index) {
            return Err(format!("{label}: holds run {} twice", w[0].draw.index));
        }
        let want = slice.end - slice.start;
        if (got.len() as u64) < want || p.interrupted {
            return Err(format!(
                "{label}: shard {} is incomplete{}: {} of its {want} runs ({}..{}); run it again",
                p.shard,
                if p.interrupted { " (interrupted)" } else { "" },
                got.len(),
                slice.start,
                slice.end
            ));
        }
        elapsed += p.elapsed_s;
        rows.extend(got);
    }
    Ok(Partial {
        shard: Shard::WHOLE,
        interrupted: false,
        elapsed_s: elapsed,
        rows,
        source: String::new(),
        ..first
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parse_reads_k_of_n_and_says_what_is_wrong() {
        assert_eq!(Shard::parse("3/8"), Ok(Shard { k: 3, n: 8 }));
        assert_eq!(Shard::parse("10000/10000"), Ok(Shard { k: 10_000, n: 10_000 }));
        for (text, says) in [
            ("3", "write it K/N"),
            ("", "write it K/N"),
            ("a/8", "K `a` is not a whole number"),
            ("3/b", "N `b` is not a whole number"),
            ("-1/8", "K `-1` is not a whole number"),
            ("0/8", "K = 0 must be in [1, N = 8]"),
            ("9/8", "K = 9 must be in [1, N = 8]"),
            ("1/0", "N = 0 must be in [1, 10000]"),
            ("1/10001", "N = 10001 must be in [1, 10000]"),
            ("1/2/3", "N `2/3` is not a whole number"),
        ] {
            let e = Shard::parse(text).unwrap_err();
            assert!(e.starts_with(&format!("shard `{text}`: ")) && e.contains(says), "{text}: {e}");
        }
    }

    #[test]
    fn fewer_runs_than_shards_leave_some_shards_empty() {
        let sizes: Vec<u64> =
            (1..=7).map(|k| Shard { k, n: 7 }.indices(3)).map(|r| r.end - r.start).collect();
        assert_eq!(sizes.iter().sum::<u64>(), 3);
        assert!(sizes.iter().all(|&s| s <= 1));
        assert_eq!(Shard::WHOLE.indices(14), 0..14);
    }

    fn fast() -> (Experiment, SweepConfig) {
        let loaded =
            crate::experiment::parse(crate::FAST_TOML, "fast.toml", "fast", crate::Purpose::Run).unwrap();
        (loaded.experiment, loaded.sweep.unwrap_or_default())
    }

    /// A row of every kind: a real run, one whose figures are NaN (no move arrived, a fault, a
    /// load not drawn), and one that failed to simulate.
    fn rows(exp: &Experiment, cfg: &SweepConfig) -> Vec<SweepRow> {
        let real = crate::sweep::run_one(exp, cfg, 1, 0);
        let mut m = real.result.clone().unwrap();
        m.final_error_mm.x = f64::NAN;
        m.residual_swing_deg.y = f64::NAN;
        m.load_final_m[1] = -0.0;
        m.arrival_swing_deg = None;
        m.fault = Some(crane_runtime::metrics::FaultMetrics {
            kind: "jump".into(),
            channel: "theta_x".into(),
            max_swing_after_deg: f64::NAN,
            ..Default::default()
        });
        let mut draw = cfg.draw(1, 1);
        draw.load_mass = f64::NAN;
        let failed = SweepRow { draw: cfg.draw(1, 2), result: Err("the plant diverged".into()) };
        vec![real, SweepRow { draw, result: Ok(m) }, failed]
    }

    #[test]
    fn a_partial_reads_back_to_the_last_bit_nan_included() {
        let (exp, cfg) = fast();
        let p = Partial::new(&exp, &cfg, 1, 3, Shard::WHOLE, rows(&exp, &cfg));
        let back = Partial::from_json(&p.to_json(), "p.json").unwrap();
        // Debug text: every float to the last bit, NaN as NaN (which `==` cannot compare).
        assert_eq!(format!("{:?}", back.rows), format!("{:?}", p.rows));
        assert!(back.rows[1].draw.load_mass.is_nan());
        assert!(back.rows[1].result.as_ref().unwrap().final_error_mm.x.is_nan());
        assert_eq!(back.source, "p.json");
        assert_eq!(Partial { source: String::new(), ..back.clone() }.to_json(), p.to_json());
        // And the runs table and summary it gives are those of the experiment's sweep.
        assert_eq!(
            crane_runtime::output::csv::render(&back.runs_table()),
            crane_runtime::output::csv::render(&crate::sweep::runs_table(&exp, &p.rows))
        );
        assert_eq!(
            format!("{:?}", back.summary()),
            format!("{:?}", summarize(&p.rows, 3, 1, exp.method.name))
        );
        assert!(Partial::from_json("{}", "x.json")
            .unwrap_err()
            .starts_with("x.json: not a sweep shard's JSON"));
    }

    #[test]
    fn merge_orders_the_shards_and_refuses_what_does_not_belong() {
        let (exp, cfg) = fast();
        let all = rows(&exp, &cfg);
        let part = |k, n, seed| {
            let s = Shard { k, n };
            let rows = all.iter().filter(|r| s.indices(3).contains(&r.draw.index)).cloned().collect();
            Partial::new(&exp, &cfg, seed, 3, s, rows)
        };
        let whole = merge(vec![part(2, 2, 1), part(1, 2, 1)]).unwrap();
        assert_eq!(format!("{:?}", whole.rows), format!("{:?}", all));
        assert_eq!((whole.shard, whole.interrupted), (Shard::WHOLE, false));
        let err = |parts: Vec<Partial>| merge(parts).unwrap_err();
        assert!(
            err(vec![part(1, 2, 1), part(2, 2, 9)]).contains("shard 2/2: seed 9, but shard 1/2 has seed 1")
        );
        assert!(err(vec![part(1, 2, 1)]).contains("1 of the 2 shards missing: 2/2"));
        assert!(err(vec![part(1, 2, 1), part(2, 2, 1).with_design(DesignKind::Lhs)])
            .contains("shard 2/2: design lhs, but shard 1/2 has design uniform"));
        assert!(err(vec![part(1, 2, 1), part(1, 2, 1)]).contains("shard 1/2 given twice"));
        assert!(err(vec![part(1, 2, 1), part(2, 3, 1)]).contains("one of 3 shards"));
        let mut other = part(2, 2, 1);
        other.version = "0.0.1".into();
        assert!(err(vec![part(1, 2, 1), other]).contains("version 0.0.1"));
        let mut cut = part(2, 2, 1);
        cut.rows.pop();
        assert!(err(vec![part(1, 2, 1), cut]).contains("shard 2/2 is incomplete: 1 of its 2 runs"));
        let mut stray = part(1, 2, 1);
        stray.rows[0].draw.index = 2;
        assert!(err(vec![stray, part(2, 2, 1)]).contains("holds run 2, not of its slice 0..1"));
        let e = exp.with_method("zvd").unwrap();
        let mut method = Partial::new(&e, &cfg, 1, 3, Shard { k: 2, n: 2 }, Vec::new());
        assert!(err(vec![part(1, 2, 1), method.clone()]).contains("another experiment"));
        method.fingerprint = part(1, 2, 1).fingerprint;
        assert!(err(vec![part(1, 2, 1), method]).contains("method zvd, but shard 1/2 has method III"));
        assert_ne!(
            fingerprint(&exp, &cfg),
            fingerprint(&exp, &SweepConfig { load_mass: None, ..cfg.clone() })
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn the_slices_cover_every_run_once_in_order_and_differ_by_at_most_one(
            n in 1u64..=MAX_SHARDS,
            runs in prop_oneof![0u64..50, 0u64..=1_000_000, Just(u64::MAX)],
        ) {
            let mut next = 0;
            let (mut small, mut large) = (u64::MAX, 0);
            for k in 1..=n {
                let r = Shard { k, n }.indices(runs);
                prop_assert_eq!(r.start, next);
                prop_assert!(r.end >= r.start);
                small = small.min(r.end - r.start);
                large = large.max(r.end - r.start);
                next = r.end;
            }
            prop_assert_eq!(next, runs);
            prop_assert!(large - small <= 1);
        }
    }
}
