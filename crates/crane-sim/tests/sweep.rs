//! Robustness sweeps: draws are reproducible alone, the controller stays nominal, statistics.

use crane_sim::experiment::SweepConfig;
use crane_sim::sweep::{run_one, Stats};
use crane_sim::{parse, Drive, FAST_TOML};

fn one_trip() -> crane_sim::Experiment {
    parse(&FAST_TOML.replace("repetitions = 3", "repetitions = 1"), "fast.toml", "fast").unwrap()
}

#[test]
fn a_run_is_reproducible_alone_from_seed_and_index() {
    let exp = one_trip();
    let cfg = SweepConfig::default();
    let a = run_one(&exp, &cfg, 7, 42);
    // Other runs in between change nothing.
    let _ = run_one(&exp, &cfg, 7, 41);
    let b = run_one(&exp, &cfg, 7, 42);
    assert_eq!(a, b);
    assert_ne!(a.draw, run_one(&exp, &cfg, 7, 43).draw);
    assert_ne!(a.draw, run_one(&exp, &cfg, 8, 42).draw);
}

#[test]
fn draws_stay_in_their_ranges_and_only_the_plant_changes() {
    let exp = one_trip();
    let cfg = SweepConfig::default();
    for i in 0..500 {
        let d = cfg.draw(3, i);
        assert!((0.6..=1.0).contains(&d.load_mass));
        assert!((0.0..=0.2).contains(&d.rope_offset));
        assert!(d.friction_scale.iter().all(|s| (0.5..=1.5).contains(s)));
        assert!(d.gust_force[0].hypot(d.gust_force[1]) <= 0.5 + 1e-12);
        assert!(d.initial_swing[0].hypot(d.initial_swing[1]) <= 0.035 + 1e-12);
        let e = cfg.apply(&exp, &d, 3).unwrap();
        assert_eq!(e.plant.params.load_mass, d.load_mass);
        assert_eq!(e.description, exp.description, "the controller keeps the nominal model");
        if let (Drive::ClosedLoop(p), Drive::ClosedLoop(q)) = (&e.drive, &exp.drive) {
            assert!((p.moves()[0].rope_lift - q.moves()[0].rope_lift - d.rope_offset).abs() < 1e-12);
        }
    }
}

#[test]
fn percentiles_use_nearest_rank() {
    let mut v: Vec<f64> = (1..=100).rev().map(f64::from).collect();
    v.push(f64::NAN);
    let s = Stats::of(&mut v).unwrap();
    assert_eq!(
        (s.median, s.p95, s.p99, s.worst),
        (50.0, 95.0, 99.0, 100.0),
        "NaN (a failed run) is left out"
    );
    // Statistics of nothing are absent, not zero.
    assert_eq!(Stats::of(&mut vec![f64::NAN]), None);
}

#[test]
fn sweep_ranges_are_validated_against_the_plan() {
    let src = format!("{FAST_TOML}\n[sweep]\nrope_offset = [-0.2, 0.0]\n");
    let e = parse(&src, "s.toml", "s").unwrap_err();
    assert_eq!(e.key.as_deref(), Some("sweep.rope_offset"), "{e}");
    let src = format!("{FAST_TOML}\n[sweep]\nload_mass = [1.0, 0.5]\n");
    assert_eq!(parse(&src, "s.toml", "s").unwrap_err().key.as_deref(), Some("sweep.load_mass"));
    let src = format!("{FAST_TOML}\n[sweep]\nload_mass = [0.7, 0.9]\nbogus = 1\n");
    assert!(parse(&src, "s.toml", "s").unwrap_err().message.contains("bogus"));
}

/// A gantry's loads are sweepable (the span was bounded to 1000 kg, below the gantry's 5 t): the
/// crane's own range of loads applies, a draw lands in the span and the run completes.
#[test]
fn the_gantry_s_load_can_be_swept() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../experiments/gantry.toml");
    let src = format!("{}\n[sweep]\nload_mass = [4000.0, 6000.0]\n", std::fs::read_to_string(root).unwrap());
    let loaded = crane_sim::experiment::parse(&src, "g.toml", "g", crane_sim::Purpose::Run)
        .unwrap_or_else(|e| panic!("{e}"));
    let cfg = loaded.sweep.expect("a [sweep] section");
    let r = run_one(&loaded.experiment, &cfg, 1, 0);
    assert!((4000.0..=6000.0).contains(&r.draw.load_mass), "{:?}", r.draw);
    let m = r.result.unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.outcome, "completed", "{:?}", r.draw);
}
