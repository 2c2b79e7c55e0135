//! Input shapers against their definitions: the sensitivity curves by an oscillator integrated
//! numerically (not by the shaper's own formula), the residual vibration of a damped mode from its
//! definition (zero at the design for ZV and ZVD, EI's tolerance and humps), zero residual
//! vibration at the design frequency on a pendulum of any rope length, and a shaped reference
//! that ends exactly on its target.

use crane_control::planner::{design_move, Limits, Plan, Planner};
use crane_control::reference::{Reference, ReferenceModel, ReferenceSource};
use crane_control::shaper::{ShapedPlanner, Shaper, ShaperKind, EI_TOLERANCE};
use crane_control::Measurement;
use crane_model::Workspace;

const TS: f64 = 0.01;
const G: f64 = 9.81;

/// Residual vibration of an undamped oscillator of frequency `ratio` × the design frequency (design
/// period 1 s) after the shaper's impulses, relative to one unit impulse: the oscillator is
/// integrated with RK4 between the impulses.
fn oscillator_residual(s: &Shaper, ratio: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * ratio;
    let (mut q, mut v, mut t) = (0.0f64, 0.0f64, 0.0f64);
    let f = |q: f64, v: f64| (v, -w * w * q);
    for n in 0..s.len {
        let t_n = s.fractions[n];
        let steps = ((t_n - t) / 1e-4).ceil() as usize;
        if steps > 0 {
            let h = (t_n - t) / steps as f64;
            for _ in 0..steps {
                let (k1q, k1v) = f(q, v);
                let (k2q, k2v) = f(q + h / 2.0 * k1q, v + h / 2.0 * k1v);
                let (k3q, k3v) = f(q + h / 2.0 * k2q, v + h / 2.0 * k2v);
                let (k4q, k4v) = f(q + h * k3q, v + h * k3v);
                q += h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
                v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            }
        }
        t = t_n;
        v += s.amplitudes[n];
    }
    (w * q).hypot(v)
}

#[test]
fn sensitivity_curves_match_their_closed_forms() {
    let pi = std::f64::consts::PI;
    let v = EI_TOLERANCE;
    for i in 0..=40 {
        let r = 0.5 + i as f64 * 0.025;
        let closed = [
            (pi * r / 2.0).cos().abs(),
            (pi * r / 2.0).cos().powi(2),
            ((1.0 + v) / 2.0 * (pi * r).cos() + (1.0 - v) / 2.0).abs(),
        ];
        for (kind, expected) in [ShaperKind::Zv, ShaperKind::Zvd, ShaperKind::Ei].into_iter().zip(closed) {
            let s = Shaper::of(kind);
            let simulated = oscillator_residual(&s, r);
            assert!(
                (simulated - expected).abs() < 1e-6,
                "{kind:?} at {r}: simulated {simulated}, closed form {expected}"
            );
            assert!((s.residual(r) - expected).abs() < 1e-12, "{kind:?} at {r}: {}", s.residual(r));
        }
    }
    // At the design frequency: ZV and ZVD leave nothing, EI its tolerance.
    assert!(Shaper::of(ShaperKind::Zv).residual(1.0) < 1e-12);
    assert!(Shaper::of(ShaperKind::Zvd).residual(1.0) < 1e-12);
    assert!((Shaper::of(ShaperKind::Ei).residual(1.0) - v).abs() < 1e-12);
    // Insensitivity: ±10 % off the frequency ZVD and EI stay below 5 % where ZV does not.
    for r in [0.9, 1.1] {
        assert!(Shaper::of(ShaperKind::Zv).residual(r) > 0.15);
        assert!(Shaper::of(ShaperKind::Zvd).residual(r) < 0.05);
        assert!(Shaper::of(ShaperKind::Ei).residual(r) < 0.05);
    }
    // Damped ZV: amplitudes summing to 1 (its residual: the next test).
    let z = Shaper::zv(0.1);
    assert!((z.amplitudes.iter().sum::<f64>() - 1.0).abs() < 1e-12);
}

/// The residual vibration of a mode of natural frequency `ratio·ω` and damping `zeta` after the
/// shaper's impulses, the shaper designed for `ω` and `zeta` (its impulses at `c_i·T_d`, `T_d` the
/// design mode's damped period), relative to one unit impulse at 0, from its definition:
/// `V = e^{−ζω't_n}·|Σ A_i·e^{ζω't_i}·e^{jω'_d t_i}|` with `ω' = ratio·ω`, `ω'_d = ω'·√(1−ζ²)`.
/// `ω` is 2π rad/s (any other scales the times and leaves `V` as it is).
fn damped_residual(s: &Shaper, zeta: f64, ratio: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI;
    let t_d = 2.0 * std::f64::consts::PI / (w * (1.0 - zeta * zeta).sqrt());
    let (w1, w1d) = (ratio * w, ratio * w * (1.0 - zeta * zeta).sqrt());
    let t_n = s.fractions[s.len - 1] * t_d;
    let (mut re, mut im) = (0.0, 0.0);
    for i in 0..s.len {
        let t = s.fractions[i] * t_d;
        let a = s.amplitudes[i] * (zeta * w1 * (t - t_n)).exp();
        re += a * (w1d * t).cos();
        im += a * (w1d * t).sin();
    }
    re.hypot(im)
}

#[test]
fn zv_and_zvd_leave_no_residual_vibration_of_a_damped_mode_at_its_design_and_more_off_it() {
    for zeta in [0.0, 0.02, 0.1, 0.3, 0.6] {
        for (name, s) in [("ZV", Shaper::zv(zeta)), ("ZVD", Shaper::zvd(zeta))] {
            let at_design = damped_residual(&s, zeta, 1.0);
            assert!(at_design < 1e-9, "{name} at zeta {zeta}: {at_design:e}");
            // The shaper of another damping leaves some: the design is for this one.
            let other = if name == "ZV" { Shaper::zv(zeta + 0.1) } else { Shaper::zvd(zeta + 0.1) };
            assert!(damped_residual(&other, zeta, 1.0) > 1e-3, "{name} for zeta {zeta} + 0.1");
            // Off the design frequency the residual grows with the distance, on both sides.
            let mut last = at_design;
            for off in [0.02, 0.05, 0.1, 0.2, 0.4] {
                let (below, above) =
                    (damped_residual(&s, zeta, 1.0 - off), damped_residual(&s, zeta, 1.0 + off));
                assert!(
                    below > last && above > last,
                    "{name}, zeta {zeta}, ±{off}: {below}, {above} after {last}"
                );
                last = below.min(above);
            }
        }
        // ZVD's derivative is zero too: its residual grows as the square of the frequency error
        // near the design (twice the error, four times the residual) where ZV's grows linearly.
        let growth = |s: &Shaper| damped_residual(s, zeta, 1.002) / damped_residual(s, zeta, 1.001);
        let (zv, zvd) = (growth(&Shaper::zv(zeta)), growth(&Shaper::zvd(zeta)));
        assert!((zv - 2.0).abs() < 0.05 && (zvd - 4.0).abs() < 0.1, "zeta {zeta}: ZV x{zv}, ZVD x{zvd}");
    }
}

#[test]
fn ei_leaves_its_tolerance_at_the_design_none_at_its_humps_and_at_most_it_over_a_wider_band_than_zvd() {
    let v = EI_TOLERANCE;
    let ei = Shaper::of(ShaperKind::Ei);
    let zvd = Shaper::of(ShaperKind::Zvd);
    // EI is an undamped shaper: its residual at the design frequency is V, not 0.
    assert!((damped_residual(&ei, 0.0, 1.0) - v).abs() < 1e-12);
    // Its zeros, where (1+V)/2·cos(π·r) = −(1−V)/2, one on each side of the design.
    let hump = (-(1.0 - v) / (1.0 + v)).acos() / std::f64::consts::PI;
    for r in [hump, 2.0 - hump] {
        assert!(damped_residual(&ei, 0.0, r) < 1e-9, "at {r}: {}", damped_residual(&ei, 0.0, r));
    }
    // The design is a local maximum of the residual between the zeros (zero derivative), and the
    // residual stays within V over ±19 %, where ZVD's leaves 5 % at ±15 %.
    assert!(damped_residual(&ei, 0.0, 0.999) < v && damped_residual(&ei, 0.0, 1.001) < v);
    for i in 0..=380 {
        let r = 0.81 + i as f64 * 1e-3;
        assert!(
            damped_residual(&ei, 0.0, r) <= v * (1.0 + 1e-12),
            "EI at {r}: {}",
            damped_residual(&ei, 0.0, r)
        );
    }
    for r in [0.85, 1.15] {
        assert!(damped_residual(&zvd, 0.0, r) > v, "ZVD at {r}");
    }
    // Further off it grows past V.
    for r in [0.7, 1.3] {
        assert!(damped_residual(&ei, 0.0, r) > 2.0 * v, "EI at {r}");
    }
}

fn plan(rope: [f64; 3], to: [f64; 2]) -> Plan {
    let lim = Limits::default();
    let m = design_move([0.05, 0.05], to, rope, &lim, TS, 3.0).unwrap();
    Plan::new(&[m], lim, &Workspace::default(), TS).unwrap()
}

/// The crane exactly on reference `r`, the load hanging still.
fn at(r: &Reference) -> Measurement {
    Measurement::from_array([r[0][0], r[1][0], r[2][0], 0.0, 0.0])
}

/// Runs `source` through the reference model and a pendulum `l·θ̈ + 2·l̇·θ̇ + g·θ = −ẍ` driven by
/// the reference's accelerations on the reference's rope length: the swing amplitude left at the
/// end \[rad\], the reference at the end, and the largest reference speed and acceleration of x.
fn pendulum(source: &mut dyn ReferenceSource, start: [f64; 3]) -> (f64, [[f64; 2]; 3], f64, f64) {
    let mut r = ReferenceModel::at_rest(start, TS);
    let (mut th, mut om) = (0.0f64, 0.0f64);
    let (mut vmax, mut amax) = (0.0f64, 0.0f64);
    let mut k = 0;
    while !source.finished() && k < 100_000 {
        let out = source.next(&r.state(), &at(&r.state()));
        if let Some(reset) = out.command.reset {
            r.reset(reset);
        }
        let [l, vl] = r.state()[2];
        let a = out.command.accel[0];
        let h = TS / 20.0;
        for _ in 0..20 {
            let dd = (-a - 2.0 * vl * om - G * th) / l;
            om += h * dd;
            th += h * om;
        }
        amax = amax.max(a.abs());
        r.step(out.command.accel);
        vmax = vmax.max(r.state()[0][1].abs());
        k += 1;
    }
    let l = r.state()[2][0];
    (th.hypot(om / (G / l).sqrt()), r.state(), vmax, amax)
}

#[test]
fn a_zv_shaped_move_leaves_no_swing_at_any_rope_length_and_ends_on_its_target() {
    for rope in [0.08, 0.2, 0.5] {
        let p = plan([rope; 3], [0.5, 0.3]);
        let (unshaped, ..) = pendulum(&mut Planner::new(p), p.start());
        let mut zv = ShapedPlanner::new(p, Shaper::of(ShaperKind::Zv), G);
        let (shaped, end, vmax, amax) = pendulum(&mut zv, p.start());
        // A shaper designed for another period (gravity off by 4×: half or twice the period).
        let (wrong, ..) =
            pendulum(&mut ShapedPlanner::new(p, Shaper::of(ShaperKind::Zv), 4.0 * G), p.start());
        println!(
            "l = {rope}: unshaped {unshaped:.2e}, ZV {shaped:.2e}, ZV for the wrong period {wrong:.2e} rad"
        );
        assert!(unshaped > 1e-3, "the LSPB move swings: {unshaped}");
        assert!(shaped < 0.01 * unshaped, "l = {rope}: ZV leaves {shaped} of {unshaped}");
        assert!(wrong > 0.3 * unshaped, "l = {rope}: a wrong period still cancels: {wrong}");
        assert!((end[0][0] - 0.5).abs() < 1e-12 && (end[1][0] - 0.3).abs() < 1e-12, "{end:?}");
        assert!(end.iter().all(|r| r[1].abs() < 1e-12), "{end:?}");
        let lim = Limits::default();
        assert!(vmax <= lim.v_max * (1.0 + 1e-9) && amax <= lim.a_max * (1.0 + 1e-6), "{vmax} {amax}");
    }
}

#[test]
fn while_hoisting_the_shaper_follows_the_rope_and_zvd_beats_zv() {
    // Lifted from 0.4 m to 0.15 m and lowered back to 0.3 m on the way: the period changes by
    // 40 %. Every shaper, its delays following the rope, still removes most of the swing.
    let p = plan([0.4, 0.15, 0.3], [0.6, 0.05]);
    let (unshaped, ..) = pendulum(&mut Planner::new(p), p.start());
    let mut left = Vec::new();
    for kind in [ShaperKind::Zv, ShaperKind::Zvd, ShaperKind::Ei] {
        let (shaped, end, ..) = pendulum(&mut ShapedPlanner::uncorrected(p, Shaper::of(kind), G), p.start());
        let (corrected, end_c, vmax, amax) =
            pendulum(&mut ShapedPlanner::new(p, Shaper::of(kind), G), p.start());
        println!("{kind:?}: {shaped:.2e}, corrected {corrected:.2e} of {unshaped:.2e} rad");
        assert!(shaped < 0.2 * unshaped, "{kind:?}: {shaped} of {unshaped}");
        // The residual correction computed on this pendulum cancels what the shaper leaves.
        assert!(corrected < 0.002 * unshaped, "{kind:?}: corrected {corrected} of {unshaped}");
        for e in [end, end_c] {
            assert!((e[0][0] - 0.6).abs() < 1e-12 && (e[2][0] - 0.3).abs() < 1e-12, "{e:?}");
        }
        let lim = Limits::default();
        assert!(vmax <= lim.v_max * (1.0 + 1e-9) && amax <= lim.a_max * (1.0 + 1e-9), "{vmax} {amax}");
        left.push(shaped);
    }
    // The time-varying period is where robustness to it pays: ZVD leaves less than ZV.
    assert!(left[1] < left[0], "ZVD {} vs ZV {}", left[1], left[0]);
}

/// `ShapedPlanner::feedforward` commands its own copy of the reference model onto the shaped
/// path: a reference that the method has pushed off the path (here by a constant 5 mm and
/// 1 cm/s, as a swing regulator would) is neither pulled back nor reset at the start, and the
/// commands are those of the undisturbed run sample for sample, ending exactly on the target.
#[test]
fn the_feedforward_planner_leaves_the_method_its_offset_and_still_ends_on_the_target() {
    let p = plan([0.2, 0.1, 0.2], [0.5, 0.3]);
    let run = |offset: f64| {
        let mut s = ShapedPlanner::feedforward(p, Shaper::of(ShaperKind::Zvd), G);
        let mut own = ReferenceModel::at_rest(p.start(), TS);
        let mut accels = Vec::new();
        while !s.finished() && accels.len() < 100_000 {
            let mut seen = own.state();
            seen[0] = [seen[0][0] + offset, seen[0][1] + 2.0 * offset];
            let out = s.next(&seen, &at(&seen));
            if let Some(reset) = out.command.reset {
                own.reset(reset);
            }
            accels.push(out.command.accel);
            own.step(out.command.accel);
        }
        (accels, own.state())
    };
    let (clean, end) = run(0.0);
    let (pushed, _) = run(0.005);
    assert_eq!(clean, pushed, "the method's offset changed the commands");
    assert!((end[0][0] - 0.5).abs() < 1e-9 && (end[1][0] - 0.3).abs() < 1e-9, "{end:?}");
    assert!(end.iter().all(|r| r[1].abs() < 1e-9), "{end:?}");
    // The same shaped path as the planner that pulls the reference onto it.
    let (shaped, ..) = pendulum(&mut ShapedPlanner::new(p, Shaper::of(ShaperKind::Zvd), G), p.start());
    let (ff, ..) = pendulum(&mut ShapedPlanner::feedforward(p, Shaper::of(ShaperKind::Zvd), G), p.start());
    assert!((shaped - ff).abs() < 1e-9, "residual swing {shaped} vs {ff}");
}

/// Runs a feedforward planner whose method holds its reference `offset(t)` \[m, m/s\] off the
/// path on x (y on it) while the measured trolley stands `measured` off that reference on x,
/// `stale` its flags: the sample of the arrival, and per sample the zone and the time to the
/// arrival the planner hands on.
fn arrival_of(
    planner: ShapedPlanner,
    offset: &dyn Fn(f64) -> [f64; 2],
    measured: f64,
    stale: u8,
) -> (usize, Vec<(crane_control::Zone, Option<f64>)>) {
    let mut s = planner;
    let p = plan([0.2, 0.1, 0.2], [0.5, 0.3]);
    let mut own = ReferenceModel::at_rest(p.start(), TS);
    let mut commands = Vec::new();
    for k in 0..100_000 {
        let mut seen = own.state();
        let [d, v] = offset(k as f64 * TS);
        seen[0] = [seen[0][0] + d, seen[0][1] + v];
        let mut y = at(&seen);
        y.x += measured;
        y.stale = stale;
        let out = s.next(&seen, &y);
        if let Some(reset) = out.command.reset {
            own.reset(reset);
        }
        own.step(out.command.accel);
        commands.push((out.command.zone, out.command.arrival_in));
        if out.progress.arrived {
            return (k, commands);
        }
    }
    panic!("no arrival");
}

/// [`InPosition`]: a move waits past its path's end until the method's reference is at rest on
/// the target and the measured trolley is on it, for `settle` seconds, at most `max`.
/// - A crane on its path arrives when the path ends, with the commands of a planner that does
///   not wait, sample for sample.
/// - A regulator's offset decaying as `3 mm·e^(−(t − t_end)/0.2 s)` enters the 0.15 mm window
///   0.6 s after the path's end (at 0.75 mm/s, inside 1 mm/s): the move arrives once it has been
///   inside for `settle`, and the planner meanwhile says it is settling with the arrival 0 s
///   away.
/// - A measured trolley 1 mm off, or a stale x encoder, holds the arrival to exactly `max`.
#[test]
fn a_feedforward_move_arrives_in_position_or_after_its_longest_wait() {
    use crane_control::shaper::InPosition;
    let p = plan([0.2, 0.1, 0.2], [0.5, 0.3]);
    let plain = || ShapedPlanner::feedforward(p, Shaper::of(ShaperKind::Zvd), G);
    let wait = InPosition::default();
    let waiting = || plain().with_arrival_wait(wait);
    let none = |_: f64| [0.0; 2];
    let (end, plain_commands) = arrival_of(plain(), &none, 0.0, 0);
    let (k, commands) = arrival_of(waiting(), &none, 0.0, 0);
    assert_eq!(k, end, "a crane on its path waited");
    assert_eq!(commands, plain_commands);

    let t_end = end as f64 * TS;
    let tau = 0.2;
    let decaying = |t: f64| {
        let d = 3e-3 * (-(t - t_end) / tau).exp();
        [d, -d / tau]
    };
    let (k, commands) = arrival_of(waiting(), &decaying, 0.0, 0);
    // The first sample the method's reference is inside, and the arrival `settle` later.
    let inside = (0..).find(|&j| decaying(j as f64 * TS)[0] <= wait.reference[0]).unwrap();
    assert!(inside > end + 50, "inside at {inside}, the path ends at {end}");
    let settle = (wait.settle / TS).round() as usize;
    assert_eq!(k, inside + settle - 1, "arrived at {k}, inside from {inside}");
    assert!(decaying(k as f64 * TS)[1].abs() <= wait.reference[1]);
    for (zone, arrival_in) in &commands[end + 1..k] {
        assert_eq!((*zone, *arrival_in), (crane_control::Zone::Settling, Some(0.0)));
    }

    let longest = end + (wait.max / TS).round() as usize;
    assert_eq!(arrival_of(waiting(), &none, 1e-3, 0).0, longest, "a trolley held 1 mm off");
    assert_eq!(arrival_of(waiting(), &none, 0.0, 1).0, longest, "a stale x encoder");
    // No wait at all: the path's end.
    let no_wait = plain().with_arrival_wait(InPosition { max: 0.0, ..wait });
    assert_eq!(arrival_of(no_wait, &none, 1e-3, 0).0, end);
}
