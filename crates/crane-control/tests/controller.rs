//! The controller of sections 3–4 against its own analysis: error dynamics (46)–(49), the
//! feedforward identities, the swing observer, the swing correction, design checks and gains.

use crane_control::controller::{check, Controller, ControllerConfig, ControllerError};
use crane_control::design::{dlqr, place_feedback, place_observer, AxisCheck, Poles};
use crane_control::disturbance::{disturbance, load_terms, DisturbanceInput};
use crane_control::linalg::{eigenvalues, spectral_radius};
use crane_control::model::AxisModel;
use crane_control::swing::{correction, h_theta, h_theta_inv, high_gain, observer_step};
use crane_control::Measurement;
use crane_control::{ReferenceCommand, Zone};
use crane_model::dynamics::{accelerations, Coefficients, Forces, State};
use crane_model::rng::Rng;
use crane_model::CraneParams;

const TS: f64 = 0.01;

/// A crane whose load is negligible (1 g) and whose friction is zero: `f̂_d ≈ 0`.
fn no_disturbance_params() -> CraneParams {
    // The smallest load the parameters accept (1 g).
    let mut p = CraneParams { load_mass: 1e-3, ..Default::default() };
    for a in [&mut p.x, &mut p.y, &mut p.l] {
        a.coulomb_pos = 0.0;
        a.coulomb_neg = 0.0;
    }
    p
}

fn command(k: usize) -> ReferenceCommand {
    let t = k as f64 * TS;
    ReferenceCommand {
        accel: [0.05 * (1.3 * t).sin(), -0.04 * (0.7 * t).cos(), 0.02 * (2.0 * t).sin()],
        zone: Zone::ConstantVelocity,
        swing_control: [false; 2],
        reset: None,
        arrival_in: None,
        unsuppressed: false,
    }
}

/// Runs the controller on the linear model (20) with disturbance `fd(k, telemetry)` and checks
/// the error recursions step by step. Returns the final tracking error norm.
fn linear_loop(
    config: ControllerConfig,
    disturbance_of: impl Fn(&[f64; 3]) -> [f64; 3],
    check_47: bool,
) -> f64 {
    let start = [0.2, 0.3, 0.25];
    let mut c = Controller::new(config, start).unwrap();
    let models = *c.models();
    // True state off the estimate: the observer has something to do.
    let mut x = [[0.2 + 0.004, 0.01], [0.3 - 0.003, -0.02], [0.25 + 0.002, 0.0]];
    let mut last = 0.0;
    for k in 0..1500 {
        let s = *c.state();
        let meas =
            Measurement { x: x[0][0], y: x[1][0], l: x[2][0], theta_x: 0.01, theta_y: -0.02, stale: 0 };
        let out = c.step(&meas, &command(k));
        let tel = out.telemetry;
        assert_eq!(tel.unsaturated, out.command, "the analysis assumes no saturation");
        let fd = disturbance_of(&tel.disturbance);
        let next: [[f64; 2]; 3] = std::array::from_fn(|i| models[i].step(x[i], out.command[i], fd[i]));
        let s1 = *c.state();
        let gains = config.gains;
        for i in 0..3 {
            let m = &models[i];
            let (k1, k2) = (gains[i].feedback[0], gains[i].feedback[1]);
            let (l1, l2) = (gains[i].observer[0], gains[i].observer[1]);
            let e = [s.reference.state()[i][0] - x[i][0], s.reference.state()[i][1] - x[i][1]];
            let eh = [x[i][0] - s.estimate[i][0], x[i][1] - s.estimate[i][1]];
            let e1 = [s1.reference.state()[i][0] - next[i][0], s1.reference.state()[i][1] - next[i][1]];
            let eh1 = [next[i][0] - s1.estimate[i][0], next[i][1] - s1.estimate[i][1]];
            let dfd = fd[i] - tel.disturbance[i];
            // (46): ê[k+1] = (A − LC)·ê[k] + W_d·(f_d − f̂_d).
            let pred_eh = [(1.0 - l1) * eh[0] + TS * eh[1], -l2 * eh[0] + m.a1 * eh[1] - m.bd1 * dfd];
            for j in 0..2 {
                assert!((eh1[j] - pred_eh[j]).abs() < 1e-10, "(46) axis {i} k {k}");
            }
            if check_47 {
                // (47) with ê = x − x̂: e[k+1] = (A − BK)·e − BK·ê + W_d·(f̂_d − f_d). (The printed
                // (47) carries the opposite sign on BK·ê and on the disturbance; its block-triangular
                // structure, hence the stability argument, is the same.)
                let bk_e = m.b1 * (k1 * e[0] + k2 * e[1]);
                let bk_eh = m.b1 * (k1 * eh[0] + k2 * eh[1]);
                let pred_e = [e[0] + TS * e[1], m.a1 * e[1] - bk_e - bk_eh + m.bd1 * dfd];
                for j in 0..2 {
                    assert!(
                        (e1[j] - pred_e[j]).abs() < 1e-10,
                        "(47) axis {i} k {k}: {} vs {}",
                        e1[j],
                        pred_e[j]
                    );
                }
                // (49): e_c[k+1] = (A − BK − LC)·e_c + LC·e, with e_c = x_rm − x̂.
                let ec = [e[0] + eh[0], e[1] + eh[1]];
                let ec1 = [e1[0] + eh1[0], e1[1] + eh1[1]];
                let pred_ec = [
                    (1.0 - l1) * ec[0] + TS * ec[1] + l1 * e[0],
                    (-m.b1 * k1 - l2) * ec[0] + (m.a1 - m.b1 * k2) * ec[1] + l2 * e[0],
                ];
                for j in 0..2 {
                    assert!((ec1[j] - pred_ec[j]).abs() < 1e-10, "(49) axis {i} k {k}");
                }
            }
            last = f64::max(
                if i == 0 { 0.0 } else { last },
                e1[0].abs() + e1[1].abs() + eh1[0].abs() + eh1[1].abs(),
            );
        }
        x = next;
    }
    last
}

#[test]
fn on_the_linear_model_errors_follow_46_47_49_and_decay() {
    let config = ControllerConfig { params: no_disturbance_params(), ..Default::default() };
    // The plant's disturbance is the one the controller computes (the 1 g load's weight on the
    // hoist): f_d − f̂_d = 0, so (46)–(49) are homogeneous and the errors decay.
    let final_error = linear_loop(config, |fd_hat| *fd_hat, true);
    assert!(final_error < 1e-9, "errors after 15 s: {final_error:e}");
}

#[test]
fn feedforward_removes_a_known_disturbance_on_the_linear_model() {
    // Real load and friction: f̂_d carries gravity on the hoist and swing terms. The plant gets
    // exactly that disturbance; with feedforward the errors still decay to zero.
    let config = ControllerConfig::default();
    let with_ff = linear_loop(config, |fd| *fd, true);
    assert!(with_ff < 1e-9, "errors with feedforward: {with_ff:e}");
    // Identities of section 4.2 behind it: A_m − BΦ_ff = A, B_m = BΓ_ff, BΛ_ff = −W_d.
    for p in [CraneParams::default().x, CraneParams::default().l] {
        let m = AxisModel::discretize(&p, TS);
        let phi = (1.0 - m.a1) / m.b1;
        assert!(((1.0 - m.b1 * phi) - m.a1).abs() < 1e-15);
        assert!((m.b1 * (TS / m.b1) - TS).abs() < 1e-15);
        assert!((m.b1 * (m.bd1 / m.b1) - m.bd1).abs() < 1e-18);
    }
    // Without feedforward the same disturbance leaves a tracking error (the check can fail).
    let config = ControllerConfig { feedforward: false, ..Default::default() };
    let without = linear_loop(config, |fd| *fd, false);
    assert!(without > 1e-4, "errors without feedforward: {without:e}");
}

#[test]
fn table3_passes_the_design_checks_with_the_radii_of_the_notes() {
    let r = check(&ControllerConfig::default()).unwrap();
    // Reading notes §4: x axis A − BK ≈ {0.887, 0.800}, A − LC ≈ {0.871, 0.579}; swing observer 0.5.
    let x: AxisCheck = r.axes[0];
    let mut t = [x.tracking_poles[0].0, x.tracking_poles[1].0];
    t.sort_by(|a, b| b.partial_cmp(a).unwrap());
    assert!((t[0] - 0.887).abs() < 1e-3 && (t[1] - 0.800).abs() < 1e-3, "{t:?}");
    let mut e = [x.estimation_poles[0].0, x.estimation_poles[1].0];
    e.sort_by(|a, b| b.partial_cmp(a).unwrap());
    assert!((e[0] - 0.871).abs() < 1e-3 && (e[1] - 0.579).abs() < 1.5e-3, "{e:?}");
    assert!((r.swing_observer - 0.5).abs() < 1e-6);
    for a in r.axes {
        assert!(a.worst() < 1.0);
    }
    // Table 3's L_θ = [1, 25]ᵀ is the high-gain form with ε = 1, δ1 = −1, δ2 = 0.25.
    let l = high_gain(1.0, -1.0, 0.25, TS);
    assert!((l[0] - 1.0).abs() < 1e-12 && (l[1] - 25.0).abs() < 1e-9);
}

#[test]
fn a_destabilising_gain_is_rejected_with_the_axis_matrix_and_margin() {
    let mut config = ControllerConfig::default();
    config.gains[1].feedback = [25.9e2, -200.0];
    match check(&config) {
        Err(ControllerError::Unstable { axis: "y", matrix: "A-BK", radius }) => assert!(radius > 1.0),
        other => panic!("expected an unstable y axis, got {other:?}"),
    }
    let msg = Controller::new(config, [0.1, 0.1, 0.2]).unwrap_err().to_string();
    assert!(msg.contains("axis y") && msg.contains("A-BK"), "{msg}");
    let config = ControllerConfig { swing_observer: [2.5, 25.0], ..Default::default() };
    assert!(matches!(check(&config), Err(ControllerError::Unstable { matrix: "A_O-L_O*C_O", .. })));
}

#[test]
fn swing_correction_is_k_theta_h_inverse_theta_dot() {
    let mut rng = Rng::new(39);
    for _ in 0..1000 {
        let th = [rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2)];
        let w = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        let k = [rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0)];
        let h = h_theta(th);
        let hi = h_theta_inv(th);
        // H⁻¹·H = I.
        for i in 0..2 {
            for j in 0..2 {
                let p = hi[i][0] * h[0][j] + hi[i][1] * h[1][j];
                assert!((p - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
        // Independent inverse by the adjugate of (32).
        let det = h[0][0] * h[1][1] - h[0][1] * h[1][0];
        let inv = [[h[1][1] / det, -h[0][1] / det], [-h[1][0] / det, h[0][0] / det]];
        let c = correction(k, th, w);
        let expected =
            [k[0] * (inv[0][0] * w[0] + inv[0][1] * w[1]), k[1] * (inv[1][0] * w[0] + inv[1][1] * w[1])];
        for i in 0..2 {
            assert!((c[i] - expected[i]).abs() < 1e-10 * (1.0 + expected[i].abs()));
        }
    }
}

#[test]
fn swing_observer_tracks_the_rate_of_a_quantised_sinusoid_within_its_bound() {
    let gain = [1.0, 25.0];
    let q = std::f64::consts::TAU / 4096.0;
    let amp = 5f64.to_radians();
    let omega = std::f64::consts::TAU / 0.9;
    let theta = |t: f64| amp * (omega * t).sin();
    let rate = |t: f64| amp * omega * (omega * t).cos();
    // Error e = x̂ − x obeys e[k+1] = (A − LC)·e + L·n − w with quantisation error |n| < q and
    // model residual w = x[k+1] − A·x[k]. The ℓ1 norms of the impulse responses give the bound
    // on the rate error once the transient has died.
    let f = [[1.0 - gain[0], TS], [-gain[1], 1.0]];
    let (mut gn, mut gw0, mut gw1) = (0.0, 0.0, 0.0);
    let mut p = [[1.0, 0.0], [0.0, 1.0]];
    for _ in 0..400 {
        gn += (p[1][0] * gain[0] + p[1][1] * gain[1]).abs();
        gw0 += p[1][0].abs();
        gw1 += p[1][1].abs();
        p = [
            [f[0][0] * p[0][0] + f[0][1] * p[1][0], f[0][0] * p[0][1] + f[0][1] * p[1][1]],
            [f[1][0] * p[0][0] + f[1][1] * p[1][0], f[1][0] * p[0][1] + f[1][1] * p[1][1]],
        ];
    }
    // |w0| ≤ Ts²/2·max|θ̈|, |w1| ≤ Ts·max|θ̈|.
    let acc = amp * omega * omega;
    let bound = gn * q + gw0 * TS * TS / 2.0 * acc + gw1 * TS * acc;
    let mut x = [0.0, 0.0];
    let mut worst: f64 = 0.0;
    for k in 0..1000 {
        let t = k as f64 * TS;
        if t > 1.0 {
            worst = worst.max((x[1] - rate(t)).abs());
        }
        let measured = (theta(t) / q).floor() * q;
        x = observer_step(x, measured, gain, TS);
    }
    println!(
        "swing observer: worst rate error {worst:.4} rad/s, bound {bound:.4} rad/s, peak rate {:.3}",
        amp * omega
    );
    assert!(worst <= bound, "rate error {worst} above bound {bound}");
    // The bound is informative: well below the signal.
    assert!(bound < 0.5 * amp * omega);
}

#[test]
fn disturbance_12_to_14_equals_the_plant_load_forces() {
    // With the true accelerations, (12)–(14) must equal K·v − M·q̈ − B·q̇ − f_cf on each axis of the
    // nonlinear plant: the swing accelerations were eliminated exactly (reading notes §1).
    let p = CraneParams::default();
    let c = Coefficients::from_params(&p);
    let mut rng = Rng::new(12);
    for _ in 0..1000 {
        let s = State {
            q: [0.3, 0.3, rng.uniform(0.05, 0.6), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)],
            v: [
                rng.uniform(-0.3, 0.3),
                rng.uniform(-0.3, 0.3),
                rng.uniform(-0.1, 0.1),
                rng.uniform(-2.0, 2.0),
                rng.uniform(-2.0, 2.0),
            ],
        };
        let volts = [rng.uniform(-24.0, 24.0), rng.uniform(-24.0, 24.0), rng.uniform(-24.0, 24.0)];
        let (a, _) = accelerations(&c, &s, &Forces { volts, ..Default::default() }, true, [false; 5]);
        let d = DisturbanceInput {
            accel: [a[0], a[1], a[2]],
            velocity: [s.v[0], s.v[1], s.v[2]],
            rope: s.q[2],
            theta: [s.q[3], s.q[4]],
            omega: [s.v[3], s.v[4]],
        };
        let terms = load_terms(&c, &d);
        for i in 0..3 {
            let actual = c.force_per_volt[i] * volts[i] - c.mass[i] * a[i] - c.damping[i] * s.v[i];
            assert!((terms[i] - actual).abs() < 1e-9, "axis {i}: {} vs {actual}", terms[i]);
        }
        // Friction (15) adds α1 forward, −α2 backward.
        let fd = disturbance(&c, &d);
        for i in 0..3 {
            let f = if s.v[i] > 0.0 { c.coulomb_pos[i] } else { -c.coulomb_neg[i] };
            assert!((fd[i] - terms[i] - f).abs() < 1e-12);
        }
    }
}

#[test]
fn pole_placement_puts_the_poles_where_asked() {
    let m = AxisModel::discretize(&CraneParams::default().y, TS);
    for poles in [Poles::real(0.9, 0.8), Poles::complex(0.85, 0.2), Poles::from_bandwidth(8.0, 0.7, TS)] {
        let k = place_feedback(&m, poles);
        let l = place_observer(&m, poles);
        let want = poles.roots();
        for got in [
            eigenvalues(&crane_control::design::tracking_matrix(&m, k)),
            eigenvalues(&crane_control::design::estimation_matrix(&m, l)),
        ] {
            for w in want {
                let close =
                    got.iter().any(|g| (g.0 - w.0).abs() < 1e-9 && (g.1.abs() - w.1.abs()).abs() < 1e-9);
                assert!(close, "{got:?} vs {want:?}");
            }
        }
    }
}

#[test]
fn gain_design_agrees_with_scipy() {
    // Numbers from SciPy 1.17 for the x axis of Table 1 at Ts = 0.01 (force units):
    //   python3 -c "import numpy as np, scipy.linalg as sl, scipy.signal as ss
    //   Ts=0.01; Je=75e-4; Be=96.3e-3; Ke=14e-4
    //   a1=np.exp(-Be*Ts/Je); b1=Ke/Be*(1-a1)
    //   A=np.array([[1,Ts],[0,a1]]); B=np.array([[0],[b1]])
    //   P=sl.solve_discrete_are(A,B,np.diag([1e4,10.0]),np.array([[1e-2]]))
    //   print(np.linalg.solve(1e-2+B.T@P@B, B.T@P@A))            # dlqr
    //   print(ss.place_poles(A,B,[0.9,0.85]).gain_matrix)        # place K
    //   print(ss.place_poles(A.T,np.array([[1],[0]]),[0.6,0.5]).gain_matrix)"   # place L
    let m = AxisModel::discretize(&CraneParams::default().x, TS);
    assert!((m.a1 - 0.8795015081718721).abs() < 1e-14);
    assert!((m.b1 - 0.0017517953121430846).abs() < 1e-16);
    let k = dlqr(&m, [[1e4, 0.0], [0.0, 10.0]], 1e-2).unwrap();
    assert!((k[0] - 945.97389342).abs() < 1e-5 && (k[1] - 62.24271936).abs() < 1e-6, "{k:?}");
    let k = place_feedback(&m, Poles::real(0.9, 0.85));
    assert!((k[0] - 856.26442176).abs() < 1e-6 && (k[1] - 73.92502267).abs() < 1e-7, "{k:?}");
    let l = place_observer(&m, Poles::real(0.6, 0.5));
    assert!((l[0] - 0.77950151).abs() < 1e-8 && (l[1] - 10.60712439).abs() < 1e-7, "{l:?}");
    // And the LQR closed loop is stable.
    assert!(spectral_radius(&crane_control::design::tracking_matrix(&m, k)) < 1.0);
    assert!(dlqr(&m, [[-1.0, 0.0], [0.0, 1.0]], 1.0).is_none());
}

#[test]
fn absurd_measurements_never_give_a_non_finite_or_out_of_range_voltage() {
    absurd_measurements_on(ControllerConfig::default());
}

/// The same with everything `zvd-damped` adds: the swing regulator, integral action, the load-mass
/// and the friction estimates (whose sums see the absurd samples too).
#[test]
fn absurd_measurements_never_give_a_non_finite_voltage_with_the_estimates() {
    use crane_control::controller::{IntegralAction, MassEstimate, SwingRegulator};
    let config = ControllerConfig {
        regulator: Some(SwingRegulator::default()),
        integral: Some(IntegralAction { speed: f64::INFINITY, ..IntegralAction::default() }),
        mass_estimate: Some(MassEstimate::default()),
        friction_estimate: Some(crane_control::friction::FrictionEstimate::default()),
        ..ControllerConfig::default().with_switches(true, false)
    };
    let c = absurd_measurements_on(config);
    let range = crane_control::friction::FrictionEstimate::default().range;
    for s in c.state().friction.scales() {
        assert!(s.is_finite() && (range[0]..=range[1]).contains(&s), "friction scale {s}");
    }
}

/// 20 000 steps of random and absurd measurements and commands: every voltage finite and within
/// ±24 V, the observers' and the reference's states finite.
fn absurd_measurements_on(config: ControllerConfig) -> Controller {
    let mut c = Controller::new(config, [0.1, 0.1, 0.2]).unwrap();
    let mut rng = Rng::new(6);
    let specials = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308, 0.0, -0.0, 1e-320, 5.0, -5.0];
    for k in 0..20_000 {
        let pick = |r: &mut Rng| {
            if r.uniform(0.0, 1.0) < 0.5 {
                specials[(r.next_u64() % specials.len() as u64) as usize]
            } else {
                r.uniform(-2.0, 2.0)
            }
        };
        let m = Measurement {
            x: pick(&mut rng),
            y: pick(&mut rng),
            l: pick(&mut rng),
            theta_x: pick(&mut rng),
            theta_y: pick(&mut rng),
            stale: (rng.next_u64() % 32) as u8,
        };
        let cmd = ReferenceCommand {
            accel: [pick(&mut rng), pick(&mut rng), pick(&mut rng)],
            zone: Zone::Accelerating,
            swing_control: [true; 2],
            reset: if k % 97 == 0 { Some([[pick(&mut rng), 1e300], [0.0, 0.0], [0.2, 0.0]]) } else { None },
            arrival_in: None,
            unsuppressed: false,
        };
        let out = c.step(&m, &cmd);
        for v in out.command {
            assert!(v.is_finite() && v.abs() <= 24.0, "step {k}: {v}");
        }
        let s = c.state();
        assert!(s
            .estimate
            .iter()
            .chain(s.reference.state().iter())
            .chain(s.swing.iter())
            .flatten()
            .all(|v| v.is_finite()));
    }
    c
}

/// The swing regulator's gains put the poles of `d̈ = a`, `l·φ̈ = −a − g·φ`, `a = −k·[d, ḋ, φ, φ̇]`
/// where its documentation says: the characteristic polynomial of the closed-loop matrix (by
/// Faddeev–LeVerrier, from the matrix, not from the closed form the gains come from) is
/// `(s² + 2ζ_s·ω_s·s + ω_s²)(s² + 2ζ_t·ω_t·s + ω_t²)` on every rope.
#[test]
fn the_swing_regulator_places_its_poles_on_every_rope() {
    use crane_control::controller::SwingRegulator;
    let g = 9.81;
    for (reg, rope) in [
        (SwingRegulator::default(), 0.1),
        (SwingRegulator::default(), 0.6),
        (
            SwingRegulator { swing_zeta: 0.9, trolley_ratio: 0.6, trolley_zeta: 0.8, ..Default::default() },
            2.0,
        ),
        (
            SwingRegulator { swing_zeta: 0.3, trolley_ratio: 1.7, trolley_zeta: 1.2, ..Default::default() },
            10.0,
        ),
    ] {
        let k = reg.gains(rope, g);
        // x = [d, ḋ, φ, φ̇]: ẋ = A·x with the feedback closed.
        let a = [
            [0.0, 1.0, 0.0, 0.0],
            [-k[0], -k[1], -k[2], -k[3]],
            [0.0, 0.0, 0.0, 1.0],
            [k[0] / rope, k[1] / rope, (k[2] - g) / rope, k[3] / rope],
        ];
        let mul = |x: &[[f64; 4]; 4], y: &[[f64; 4]; 4]| {
            let mut z = [[0.0; 4]; 4];
            for i in 0..4 {
                for j in 0..4 {
                    z[i][j] = (0..4).map(|n| x[i][n] * y[n][j]).sum();
                }
            }
            z
        };
        // Faddeev–LeVerrier: M_k = A·M_{k−1} + c_{n−k+1}·I, c_{n−k} = −tr(A·M_k)/k.
        let mut m = [[0.0; 4]; 4];
        let mut c = [0.0; 5];
        c[4] = 1.0;
        for step in 1..=4 {
            let mut next = mul(&a, &m);
            for (i, row) in next.iter_mut().enumerate() {
                row[i] += c[5 - step];
            }
            m = next;
            let am = mul(&a, &m);
            c[4 - step] = -(0..4).map(|i| am[i][i]).sum::<f64>() / step as f64;
        }
        let w0 = (g / rope).sqrt();
        let wt = reg.trolley_ratio * w0;
        let ws = reg.swing_ratio * w0;
        let (p1, p0) = (2.0 * reg.swing_zeta * ws, ws * ws);
        let (q1, q0) = (2.0 * reg.trolley_zeta * wt, wt * wt);
        let want = [p0 * q0, p1 * q0 + p0 * q1, p0 + q0 + p1 * q1, p1 + q1, 1.0];
        for i in 0..5 {
            assert!(
                (c[i] - want[i]).abs() <= 1e-9 * want[i].abs().max(1.0),
                "l = {rope}: s^{i} coefficient {} vs {}",
                c[i],
                want[i]
            );
        }
    }
}
