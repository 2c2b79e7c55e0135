//! Paired sweeps: several methods run on the same drawn cranes (the same design, seed and run
//! indices, [`crate::sweep::run_one_in`]), compared run by run against the first, the baseline.
//!
//! For each method `B` against the baseline `A` and each figure of [`FIGURES`], the differences
//! `d_i = B_i − A_i` over the runs where both have the figure: their mean and median, the
//! percentile bootstrap 95 % interval of the mean ([`RESAMPLES`] resamples,
//! [`crate::stats::bootstrap_mean_ci`]) and the Wilcoxon signed-rank test's two-sided p-value
//! ([`crate::stats::wilcoxon`]). For each method, the runs meeting the [`Targets`] with their
//! Wilson 95 % interval ([`crate::stats::wilson`]).

use std::collections::BTreeMap;

use crane_control::signals::{Signal, Value};
use crane_model::rng::splitmix64;
use crane_runtime::output::{Cell, Rows};
use crane_runtime::Metrics;
use serde::Serialize;

use crate::sampling::DesignKind;
use crate::stats::{bootstrap_mean_ci, mean, median, wilcoxon, wilson, Wilcoxon, Z95};
use crate::sweep::{visit_figures, SweepRow};

/// Resamples of every bootstrap interval.
pub const RESAMPLES: usize = 2000;

/// The figures compared: name, unit (`CMD` stands for the drives' command unit) and meaning.
pub const FIGURES: [(&str, &str, &str); 4] = [
    (
        "arrival_swing_deg",
        "deg",
        "arrival swing: the largest swing amplitude from a move's arrival to the end of its dwell, worst move",
    ),
    ("final_error_mm", "mm", "largest error of the trolley at the arrivals, the larger of x and y"),
    ("max_swing_deg", "deg", "largest swing, the larger of theta_x and theta_y"),
    ("effort", "CMD^2*s", "command effort of the trolley drives, the integral of u_x^2 + u_y^2 over the run"),
];

/// A run's figures of [`FIGURES`], NaN where it has none (a failed run has none).
pub fn figures(r: &SweepRow) -> [f64; 4] {
    let Ok(m) = &r.result else { return [f64::NAN; 4] };
    let mut by_name = BTreeMap::new();
    visit_figures(m, "", &mut |s, v| {
        by_name.insert(s.name, v);
    });
    let get = |n: &str| by_name.get(n).copied().unwrap_or(f64::NAN);
    [
        get("arrival_swing_deg"),
        get("final_error_mm"),
        get("max_swing_deg"),
        m.command_effort.x + m.command_effort.y,
    ]
}

/// The targets a run meets when its arrival swing and its final error are both within them (a
/// run without either, or that failed, does not).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Targets {
    /// Arrival swing \[deg\].
    pub swing_deg: f64,
    /// Final error \[mm\].
    pub error_mm: f64,
}

impl Default for Targets {
    /// The README's: 0.3° and 0.3 mm.
    fn default() -> Self {
        Targets { swing_deg: 0.3, error_mm: 0.3 }
    }
}

impl Targets {
    /// `swing_deg=V,error_mm=V` (either or both; the other keeps its default).
    pub fn parse(text: &str) -> Result<Targets, String> {
        let mut t = Targets::default();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let bad = |why: &str| format!("targets `{text}`: `{part}`: {why}");
            let (k, v) = part.split_once('=').ok_or_else(|| bad("write KEY=VALUE, e.g. swing_deg=0.3"))?;
            let v: f64 = v.trim().parse().map_err(|_| bad("not a number"))?;
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad("must be a finite number >= 0"));
            }
            match k.trim() {
                "swing_deg" => t.swing_deg = v,
                "error_mm" => t.error_mm = v,
                k => return Err(bad(&format!("unknown key `{k}`: must be swing_deg or error_mm"))),
            }
        }
        Ok(t)
    }

    /// Whether `m` meets both.
    pub fn met(&self, m: &Metrics) -> bool {
        let swing = m.arrival_swing_deg.unwrap_or(f64::NAN);
        let error = m.final_error_mm.x.max(m.final_error_mm.y);
        swing <= self.swing_deg && error <= self.error_mm
    }
}

/// The paired differences of one figure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Difference {
    /// The figure's name ([`FIGURES`]).
    pub figure: &'static str,
    /// Its unit.
    pub unit: String,
    /// Runs where both methods have the figure.
    pub runs: usize,
    /// The baseline's mean over them.
    pub mean_baseline: f64,
    /// The method's mean over them.
    pub mean_method: f64,
    /// Mean of the differences (method − baseline).
    pub mean: f64,
    /// Median of the differences.
    pub median: f64,
    /// Percentile bootstrap 95 % interval of the mean difference.
    pub ci95: [f64; 2],
    /// The Wilcoxon signed-rank test of the differences.
    pub wilcoxon: Wilcoxon,
    /// The differences, by run index (not in the JSON: for the figure).
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// A method against the baseline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Pair {
    /// The baseline (the first method).
    pub baseline: String,
    /// The method.
    pub method: String,
    /// One per figure, in [`FIGURES`]' order.
    pub differences: Vec<Difference>,
}

/// How many runs of a method met the targets.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Meeting {
    /// The method.
    pub method: String,
    /// Runs done (failed ones included: they do not meet).
    pub runs: u64,
    /// Runs that met both targets.
    pub met: u64,
    /// `met / runs`.
    pub fraction: f64,
    /// Wilson 95 % interval of the fraction.
    pub wilson95: [f64; 2],
}

/// A paired sweep's comparison (`paired.json`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Paired {
    /// The experiment.
    pub experiment: String,
    /// The design the runs shared.
    pub design: DesignKind,
    /// The sweep's seed.
    pub seed: u64,
    /// Runs asked for, per method.
    pub runs: u64,
    /// The methods, the baseline first.
    pub methods: Vec<String>,
    /// The targets of `meeting`.
    pub targets: Targets,
    /// Resamples of each bootstrap interval.
    pub bootstrap_resamples: usize,
    /// Every method but the baseline against it.
    pub pairs: Vec<Pair>,
    /// Every method's runs meeting the targets.
    pub meeting: Vec<Meeting>,
}

/// What a [`Paired`] is computed from besides the rows.
#[derive(Clone, Debug)]
pub struct Sweep<'a> {
    /// The experiment's name.
    pub experiment: &'a str,
    /// The design.
    pub design: DesignKind,
    /// Its seed.
    pub seed: u64,
    /// Runs asked for, per method.
    pub runs: u64,
    /// The drives' command unit ([`crate::sweep::command_unit`]).
    pub command_unit: &'a str,
    /// The targets.
    pub targets: Targets,
}

/// The comparison of `methods` (name and rows, the baseline first) run on the same cranes. The
/// bootstrap of pair `p` and figure `f` draws from `Rng::new(splitmix64(seed ^ (p << 8 | f)))`.
pub fn compare(sweep: &Sweep, methods: &[(&str, &[SweepRow])]) -> Paired {
    let by_index = |rows: &[SweepRow]| -> BTreeMap<u64, [f64; 4]> {
        rows.iter().map(|r| (r.draw.index, figures(r))).collect()
    };
    let base = methods.first().map(|(_, rows)| by_index(rows)).unwrap_or_default();
    let baseline = methods.first().map_or(String::new(), |(n, _)| n.to_string());
    let mut pairs = Vec::new();
    for (p, (name, rows)) in methods.iter().enumerate().skip(1) {
        let other = by_index(rows);
        let differences = FIGURES
            .iter()
            .enumerate()
            .map(|(f, (figure, unit, _))| {
                let (mut a, mut b, mut d) = (Vec::new(), Vec::new(), Vec::new());
                for (i, x) in &base {
                    if let Some(y) = other.get(i) {
                        if x[f].is_finite() && y[f].is_finite() {
                            a.push(x[f]);
                            b.push(y[f]);
                            d.push(y[f] - x[f]);
                        }
                    }
                }
                let seed = splitmix64(sweep.seed ^ ((p as u64) << 8 | f as u64));
                Difference {
                    figure,
                    unit: unit.replace("CMD", sweep.command_unit),
                    runs: d.len(),
                    mean_baseline: mean(&a),
                    mean_method: mean(&b),
                    mean: mean(&d),
                    median: median(&d),
                    ci95: bootstrap_mean_ci(&d, RESAMPLES, 0.05, seed),
                    wilcoxon: wilcoxon(&d),
                    values: d,
                }
            })
            .collect();
        pairs.push(Pair { baseline: baseline.clone(), method: name.to_string(), differences });
    }
    let meeting = methods
        .iter()
        .map(|(name, rows)| {
            let runs = rows.len() as u64;
            let met =
                rows.iter().filter(|r| r.result.as_ref().is_ok_and(|m| sweep.targets.met(m))).count() as u64;
            Meeting {
                method: name.to_string(),
                runs,
                met,
                fraction: if runs > 0 { met as f64 / runs as f64 } else { f64::NAN },
                wilson95: wilson(met, runs, Z95),
            }
        })
        .collect();
    Paired {
        experiment: sweep.experiment.into(),
        design: sweep.design,
        seed: sweep.seed,
        runs: sweep.runs,
        methods: methods.iter().map(|(n, _)| n.to_string()).collect(),
        targets: sweep.targets,
        bootstrap_resamples: RESAMPLES,
        pairs,
        meeting,
    }
}

/// `paired.csv`: a row per pair and figure.
pub fn table(p: &Paired) -> Rows {
    const T: fn(&'static str, &'static str) -> Signal = |n, d| Signal::new(n, "", d);
    let columns = vec![
        T("baseline", "the baseline method (the first of --methods)"),
        T("method", "the method compared with it"),
        T("figure", "the figure: arrival_swing_deg, final_error_mm, max_swing_deg or effort"),
        T("unit", "the figure's unit"),
        Signal::new("runs", "-", "runs where both methods have the figure"),
        Signal::new("mean_baseline", "", "the baseline's mean over those runs, in the figure's unit"),
        Signal::new("mean_method", "", "the method's mean over those runs"),
        Signal::new("mean_diff", "", "mean of the paired differences, method minus baseline"),
        Signal::new("median_diff", "", "median of the paired differences"),
        Signal::new("ci95_lo", "", "percentile bootstrap 95 % interval of mean_diff, lower end"),
        Signal::new("ci95_hi", "", "percentile bootstrap 95 % interval of mean_diff, upper end"),
        Signal::new("wilcoxon_p", "-", "two-sided p-value of the Wilcoxon signed-rank test"),
        T("wilcoxon_method", "exact (n <= 25 nonzero differences) or normal (tie-corrected)"),
        Signal::new("wilcoxon_n", "-", "nonzero differences the test ranked"),
    ];
    let mut rows = Rows::new(columns);
    for pair in &p.pairs {
        for d in &pair.differences {
            rows.push(vec![
                Cell::Text(pair.baseline.clone()),
                Cell::Text(pair.method.clone()),
                Cell::Text(d.figure.into()),
                Cell::Text(d.unit.clone()),
                Cell::from(Value::Int(d.runs as i64)),
                Cell::Real(d.mean_baseline),
                Cell::Real(d.mean_method),
                Cell::Real(d.mean),
                Cell::Real(d.median),
                Cell::Real(d.ci95[0]),
                Cell::Real(d.ci95[1]),
                Cell::Real(d.wilcoxon.p),
                Cell::Text(
                    match d.wilcoxon.method {
                        crate::stats::PMethod::Exact => "exact",
                        crate::stats::PMethod::Normal => "normal",
                    }
                    .into(),
                ),
                Cell::from(Value::Int(d.wilcoxon.n as i64)),
            ]);
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn targets_read_their_keys_and_say_what_is_wrong() {
        assert_eq!(Targets::parse("swing_deg=0.5"), Ok(Targets { swing_deg: 0.5, error_mm: 0.3 }));
        assert_eq!(
            Targets::parse("error_mm=1, swing_deg=0.2"),
            Ok(Targets { swing_deg: 0.2, error_mm: 1.0 })
        );
        assert!(Targets::parse("swing=1").unwrap_err().contains("unknown key `swing`"));
        assert!(Targets::parse("swing_deg=x").unwrap_err().contains("not a number"));
        assert!(Targets::parse("swing_deg=-1").unwrap_err().contains(">= 0"));
        assert!(Targets::parse("swing_deg").unwrap_err().contains("KEY=VALUE"));
    }

    #[test]
    fn a_method_against_itself_differs_by_nothing_and_meets_what_it_meets() {
        let loaded =
            crate::experiment::parse(crate::FAST_TOML, "fast.toml", "fast", crate::Purpose::Run).unwrap();
        let (exp, cfg) = (loaded.experiment, loaded.sweep.unwrap_or_default());
        let design = crate::sampling::Design { kind: DesignKind::Lhs, seed: 4, runs: 3 };
        let rows: Vec<SweepRow> = (0..3).map(|i| crate::sweep::run_one_in(&exp, &cfg, &design, i)).collect();
        let sweep = Sweep {
            experiment: "fast",
            design: DesignKind::Lhs,
            seed: 4,
            runs: 3,
            command_unit: "V",
            targets: Targets::default(),
        };
        let p = compare(&sweep, &[("III", &rows), ("III again", &rows)]);
        assert_eq!(p.pairs.len(), 1);
        for d in &p.pairs[0].differences {
            assert_eq!((d.mean, d.median, d.ci95), (0.0, 0.0, [0.0, 0.0]), "{}", d.figure);
            assert_eq!(d.wilcoxon.n, 0);
        }
        assert_eq!(p.pairs[0].differences[3].unit, "V^2*s");
        assert_eq!((p.meeting[0].met, p.meeting[0].wilson95), (p.meeting[1].met, p.meeting[1].wilson95));
        assert_eq!(crane_runtime::output::Table::rows(&table(&p)), 4);
    }
}
