//! The operator's jog against what it promises: the limits and the workspace whatever the stick
//! does, a release at full speed that leaves the nominal pendulum at rest with suppression on
//! (and swinging without), the braking distance, and the scripted operator.

use crane_control::jog::{Jog, StickEntry, StickScript};
use crane_control::planner::Limits;
use crane_control::shaper::{pendulum_period, Shaper, ShaperKind};
use crane_control::{Measurement, Reference, ReferenceSource, Zone};
use crane_model::params::{Range, Workspace};
use crane_model::rng::Rng;

const TS: f64 = 0.01;
const G: f64 = 9.81;

fn workspace() -> Workspace {
    Workspace { x: Range::new(0.05, 0.67), y: Range::new(0.05, 0.83), l: Range::new(0.08, 0.6) }
}

fn jog(kind: ShaperKind, rope: f64) -> Jog {
    Jog::new([0.1, 0.1, rope], workspace(), Limits::default(), TS, G, Some(Shaper::of(kind))).unwrap()
}

/// A long runway, for a release at full speed far from the edges.
fn runway(kind: ShaperKind, rope: f64) -> Jog {
    let ws = Workspace { x: Range::new(0.0, 5.0), ..workspace() };
    Jog::new([0.1, 0.1, rope], ws, Limits::default(), TS, G, Some(Shaper::of(kind))).unwrap()
}

/// The reference the jog's accelerations build, and the nominal pendulum `l·θ̈ = −g·θ − ẍ` it
/// drives (constant rope), sample by sample.
struct Follow {
    r: Reference,
    theta: [[f64; 2]; 2],
}

impl Follow {
    fn new(j: &Jog, at: [f64; 3]) -> Self {
        let _ = j;
        Follow { r: at.map(|p| [p, 0.0]), theta: [[0.0; 2]; 2] }
    }
    /// One sample; returns the command's accelerations and zone.
    fn step(&mut self, j: &mut Jog) -> ([f64; 3], Zone) {
        let out = j.next(&self.r, &Measurement::default());
        let a = out.command.accel;
        let l = self.r[2][0];
        // The pendulum over the sample under a constant trolley acceleration, in fine steps.
        for i in 0..2 {
            let n = 20;
            let h = TS / n as f64;
            for _ in 0..n {
                let [th, w] = self.theta[i];
                let acc = -(G * th + a[i]) / l;
                self.theta[i] = [th + h * w + 0.5 * h * h * acc, w + h * acc];
            }
        }
        for i in 0..3 {
            let [p, v] = self.r[i];
            self.r[i] = [p + TS * v, v + TS * a[i]];
        }
        (a, out.command.zone)
    }
    /// The swing's amplitude on axis `i` \[rad\]: `√(θ² + (θ̇/ω)²)`.
    fn amplitude(&self, i: usize) -> f64 {
        let w = (G / self.r[2][0]).sqrt();
        let [th, dth] = self.theta[i];
        (th * th + (dth / w) * (dth / w)).sqrt()
    }
}

#[test]
fn any_stick_keeps_the_reference_within_the_limits_and_the_workspace() {
    let lim = Limits::default();
    let ws = workspace();
    for seed in 0..20u64 {
        let mut rng = Rng::for_stream(seed, 7);
        let mut j = jog(ShaperKind::Zvd, 0.3);
        let mut f = Follow::new(&j, [0.1, 0.1, 0.3]);
        let mut stick = [0.0; 3];
        for k in 0..3000 {
            if k % 37 == 0 {
                // Full deflections and everything between, the suppression switched too.
                stick = [0, 1, 2].map(|_| rng.uniform(-1.2, 1.2).clamp(-1.0, 1.0));
                j.set_stick(stick, rng.uniform(0.0, 1.0) < 0.7);
            }
            let (a, _) = f.step(&mut j);
            let r = f.r;
            for (i, range) in [ws.x, ws.y, ws.l].iter().enumerate() {
                assert!(
                    r[i][0] >= range.min - 1e-9 && r[i][0] <= range.max + 1e-9,
                    "seed {seed}, sample {k}: axis {i} at {} outside {range:?} (stick {stick:?})",
                    r[i][0]
                );
            }
            // The hoist is not shaped; the trolleys' speed stays within v_max on either path (the
            // suppression switch waits for rest).
            assert!(a[2].abs() <= lim.a_hoist_max * (1.0 + 1e-9) + 1e-9, "hoist accel {} at {k}", a[2]);
            for i in 0..2 {
                assert!(
                    r[i][1].abs() <= lim.v_max * (1.0 + 1e-9) + 1e-9,
                    "seed {seed}: v {} on axis {i} at {k}",
                    r[i][1]
                );
            }
            assert!(r[2][1].abs() <= lim.v_hoist_max * (1.0 + 1e-9) + 1e-9);
        }
    }
}

#[test]
fn with_a_constant_rope_the_shaped_acceleration_stays_within_a_max() {
    let lim = Limits::default();
    for kind in [ShaperKind::Zv, ShaperKind::Zvd, ShaperKind::Ei] {
        let mut j = jog(kind, 0.4);
        let mut f = Follow::new(&j, [0.1, 0.1, 0.4]);
        for k in 0..1500 {
            // Full stick on x, then reversed, then released: the hardest stick for the limits.
            let s = if k < 300 {
                1.0
            } else if k < 600 {
                -1.0
            } else if k < 700 {
                1.0
            } else {
                0.0
            };
            j.set_stick([s, 0.5 * s, 0.0], true);
            let (a, _) = f.step(&mut j);
            for i in 0..2 {
                assert!(a[i].abs() <= lim.a_max * (1.0 + 1e-6) + 1e-9, "{kind:?}: a = {} at {k}", a[i]);
            }
        }
    }
}

#[test]
fn a_release_at_full_speed_leaves_the_load_still_with_suppression_and_swinging_without() {
    let rope = 0.4;
    let period = pendulum_period(rope, G);
    let lim = Limits::default();
    for (kind, suppression) in [(ShaperKind::Zvd, true), (ShaperKind::Zv, true), (ShaperKind::Zvd, false)] {
        let mut j = runway(kind, rope);
        j.set_stick([0.0; 3], suppression);
        let mut f = Follow::new(&j, [0.1, 0.1, rope]);
        // At rest, the switch takes effect.
        f.step(&mut j);
        assert_eq!(j.suppression(), suppression);
        // Full stick on x until the reference cruises at v_max, then release.
        let mut k = 0;
        j.set_stick([1.0, 0.0, 0.0], suppression);
        while k < 400 {
            f.step(&mut j);
            k += 1;
        }
        assert!((f.r[0][1] - lim.v_max).abs() < 1e-9, "cruising at {}", f.r[0][1]);
        let released_at = f.r[0][0];
        j.set_stick([0.0; 3], suppression);
        // The unshaped brake takes v/a; the shaped one a shaper's length more.
        let settle = lim.v_max / lim.a_max + period;
        let n = (settle / TS).ceil() as usize + 2;
        for _ in 0..n {
            f.step(&mut j);
        }
        let amplitude = f.amplitude(0).to_degrees();
        let travelled = f.r[0][0] - released_at;
        if suppression {
            assert!(amplitude < 0.05, "{kind:?}: {amplitude}° after the release");
            assert!(f.r[0][1].abs() < 1e-9, "{kind:?}: still moving at {}", f.r[0][1]);
            let d = j.braking_distance(lim.v_max, rope);
            assert!(
                (travelled - d).abs() < 2.0 * lim.v_max * TS,
                "{kind:?}: braked over {travelled} m, formula {d} m"
            );
        } else {
            // An unshaped brake at a_max = 0.2 m/s² from 0.3 m/s: the pendulum keeps most of
            // a_max/g of swing.
            assert!(amplitude > 0.3, "without suppression {amplitude}° only");
            let d = lim.v_max * lim.v_max / (2.0 * lim.a_max);
            assert!((travelled - d).abs() < 2.0 * lim.v_max * TS, "braked over {travelled} m, not {d} m");
        }
    }
}

#[test]
fn holding_the_stick_into_an_edge_stops_the_reference_inside() {
    let ws = workspace();
    let mut j = jog(ShaperKind::Zvd, 0.5);
    let mut f = Follow::new(&j, [0.1, 0.1, 0.5]);
    j.set_stick([1.0, -1.0, 1.0], true);
    for _ in 0..2000 {
        f.step(&mut j);
    }
    // At rest on the usable workspace's edges (within a few encoder counts' worth).
    assert!((f.r[0][0] - ws.x.max).abs() < 2e-3 && f.r[0][1].abs() < 1e-9, "x {:?}", f.r[0]);
    assert!((f.r[1][0] - ws.y.min).abs() < 2e-3 && f.r[1][1].abs() < 1e-9, "y {:?}", f.r[1]);
    assert!((f.r[2][0] - ws.l.max).abs() < 2e-3 && f.r[2][1].abs() < 1e-9, "l {:?}", f.r[2]);
}

#[test]
fn a_scripted_operator_drives_the_jog_and_bad_scripts_are_refused() {
    let e = |t: f64, s: [f64; 3]| StickEntry { t, stick: s, suppression: true };
    let script = StickScript::new(&[e(0.5, [1.0, 0.0, 0.0]), e(2.0, [0.0; 3])]).unwrap();
    assert_eq!(script.at(0.0), ([0.0; 3], true));
    assert_eq!(script.at(1.0).0, [1.0, 0.0, 0.0]);
    assert_eq!(script.at(5.0).0, [0.0; 3]);
    let mut j = jog(ShaperKind::Zvd, 0.3).scripted(script);
    let mut f = Follow::new(&j, [0.1, 0.1, 0.3]);
    let mut zones = Vec::new();
    for _ in 0..600 {
        zones.push(f.step(&mut j).1);
    }
    assert_eq!(zones[10], Zone::Idle, "before the stick moves");
    assert!(zones.contains(&Zone::Accelerating) && zones.contains(&Zone::Decelerating));
    assert_eq!(*zones.last().unwrap(), Zone::Dwell, "at rest after the move");
    assert!(f.r[0][0] > 0.3, "the trolley went along x: {}", f.r[0][0]);
    // A live stick does not move a scripted jog.
    j.set_stick([0.0, 1.0, 0.0], true);
    f.step(&mut j);
    assert_eq!(j.stick().0, [0.0; 3]);

    assert!(StickScript::new(&[e(1.0, [0.0; 3]), e(1.0, [0.0; 3])]).is_err(), "times must increase");
    assert!(StickScript::new(&[e(-1.0, [0.0; 3])]).is_err());
    assert!(StickScript::new(&[e(0.0, [1.5, 0.0, 0.0])]).is_err());
    assert!(StickScript::new(&[e(0.0, [f64::NAN, 0.0, 0.0])]).is_err());
}

#[test]
fn a_rope_whose_period_outlasts_the_history_is_refused() {
    let mut ws = workspace();
    ws.l = Range::new(1.0, 200.0);
    let r = Jog::new([0.1, 0.1, 1.0], ws, Limits::default(), TS, G, Some(Shaper::of(ShaperKind::Zvd)));
    assert!(r.is_err());
}
