//! L1AC and MRAC behaviour on the linear plane models (math.md 3.5) and on the nonlinear
//! vehicle: disturbance rejection, nominal closeness to LQR, the one-step property of the
//! adaptive law, saturation and non-finite inputs.

mod common;

use common::{designs, designs_with};
use nalgebra::{DMatrix, SMatrix, SVector};
use xrudder::design::l1::L1Config;
use xrudder::design::mrac::MracConfig;
use xrudder::sim::controllers::design_all;
use xrudder_core::l1::L1Plane;
use xrudder_core::mrac::MracPlane;
use xrudder_core::plane::{LqrPlane, PlaneController};

/// Controller period of the linear runs, s.
const TS: f64 = 0.1;

/// Simulate `ẋ = A x + B u + d` by RK4 at 5 ms with the law called every `TS` (ZOH), for
/// `t_end` seconds, reference `r`. Returns (time, output, command) traces.
fn linear_run<const N: usize>(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    d: &SVector<f64, N>,
    law: &mut dyn PlaneController<N>,
    output: usize,
    r: f64,
    t_end: f64,
) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let ts = TS;
    let a = SMatrix::<f64, N, N>::from_fn(|i, j| a[(i, j)]);
    let b = SVector::<f64, N>::from_fn(|i, _| b[(i, 0)]);
    let mut x = SVector::<f64, N>::zeros();
    let (mut t, mut y, mut us) = (vec![], vec![], vec![]);
    let h = 0.005;
    let sub = (ts / h).round() as usize;
    let steps = (t_end / ts).round() as usize;
    for k in 0..steps {
        let u = law.update(&x, r);
        t.push(k as f64 * ts);
        y.push(x[output]);
        us.push(u);
        let f = |x: &SVector<f64, N>| a * x + b * u + d;
        for _ in 0..sub {
            x = xrudder::sim::integrate::rk4_step(f, &x, h);
        }
    }
    (t, y, us)
}

/// Mean of the last tenth of a trace.
fn mean_tail(v: &[f64]) -> f64 {
    common::tail_mean(v, 10)
}

#[test]
fn l1_removes_constant_yaw_disturbance() {
    // math.md 3.5: ṙ disturbance 0.05 rad/s²: steady heading error 0.0099 rad (LQR) vs 1.8e−4 (L1).
    let d = designs("paper-literal");
    let p = &d.lqr.horizontal;
    let dist = SVector::<f64, 3>::new(0.0, 0.05, 0.0);
    let mut lqr = LqrPlane::new(d.lqr.horizontal_gains());
    let mut l1 = L1Plane::new(d.l1.1.gains::<3>(p));
    let (_, y_lqr, _) = linear_run(&p.model.a, &p.model.b, &dist, &mut lqr, 2, 0.0, 80.0);
    let (_, y_l1, _) = linear_run(&p.model.a, &p.model.b, &dist, &mut l1, 2, 0.0, 80.0);
    let (e_lqr, e_l1) = (mean_tail(&y_lqr).abs(), mean_tail(&y_l1).abs());
    // Independent check of the LQR figure: x_ss = −(A − B K)⁻¹ d.
    let am = &p.model.a - &p.model.b * &p.lqr.k;
    let xss = -(am.try_inverse().unwrap()) * DMatrix::from_column_slice(3, 1, dist.as_slice());
    // Measured: the simulated tail mean is within 7.7e-11 (relative) of x_ss.
    assert!(
        (e_lqr - xss[(2, 0)].abs()).abs() < 4e-10 * e_lqr,
        "LQR {e_lqr} vs analytic {}",
        xss[(2, 0)]
    );
    // math.md's figures, to their last digit: 0.0099 rad and 1.8e−4 rad (measured 0.009911,
    // 1.788e−4); README: L1AC's error is more than 20× smaller.
    assert!((e_lqr - 0.0099).abs() < 5e-5, "LQR steady error {e_lqr}");
    assert!((e_l1 - 1.8e-4).abs() < 5e-6, "L1 steady error {e_l1}");
    assert!(e_l1 < e_lqr / 20.0, "L1 {e_l1} vs LQR {e_lqr}");
}

#[test]
fn l1_removes_constant_pitch_moment_and_heave_force() {
    // math.md 3.5: vertical, constant pitch-moment disturbance: 0.108 m (LQR) vs 3e−5 m (L1).
    let d = designs("paper-literal");
    let p = &d.lqr.vertical;
    for dist in [
        SVector::<f64, 4>::new(0.0, 0.05, 0.0, 0.0),
        SVector::<f64, 4>::new(0.03, 0.0, 0.0, 0.0),
    ] {
        let mut lqr = LqrPlane::new(d.lqr.vertical_gains());
        let mut l1 = L1Plane::new(d.l1.0.gains::<4>(p));
        let (_, y_lqr, _) = linear_run(&p.model.a, &p.model.b, &dist, &mut lqr, 3, 0.0, 150.0);
        let (_, y_l1, _) = linear_run(&p.model.a, &p.model.b, &dist, &mut l1, 3, 0.0, 150.0);
        let (e_lqr, e_l1) = (mean_tail(&y_lqr).abs(), mean_tail(&y_l1).abs());
        let am = &p.model.a - &p.model.b * &p.lqr.k;
        let xss = -(am.try_inverse().unwrap()) * DMatrix::from_column_slice(4, 1, dist.as_slice());
        // Measured: within 1.3e-6 (relative) of x_ss after 150 s.
        assert!(
            (e_lqr - xss[(3, 0)].abs()).abs() < 5e-6 * e_lqr,
            "{dist:?}: LQR {e_lqr} vs analytic {}",
            xss[(3, 0)]
        );
        assert!(e_l1 < e_lqr / 20.0, "{dist:?}: L1 {e_l1} vs LQR {e_lqr}");
    }
}

#[test]
fn l1_tracks_like_a_low_passed_lqr_on_the_nominal_plant() {
    // docs/l1ac.md: horizontal 60° step, t90 = 7.0 s (LQR) and 7.7 s (L1AC), peak rudder 25°
    // (saturated) and 9.1°.
    let d = designs("paper-literal");
    let p = &d.lqr.horizontal;
    let zero = SVector::<f64, 3>::zeros();
    let r = 60f64.to_radians();
    let mut lqr = LqrPlane::new(d.lqr.horizontal_gains());
    let mut l1 = L1Plane::new(d.l1.1.gains::<3>(p));
    let (t, y_lqr, u_lqr) = linear_run(&p.model.a, &p.model.b, &zero, &mut lqr, 2, r, 40.0);
    let (_, y_l1, u_l1) = linear_run(&p.model.a, &p.model.b, &zero, &mut l1, 2, r, 40.0);
    let t90 = |y: &[f64]| common::first_time_at_or_above(&t, y, 0.9 * r).unwrap();
    let (a, b) = (t90(&y_lqr), t90(&y_l1));
    // Sampled every 0.1 s.
    assert!((a - 7.0).abs() < 0.05, "LQR t90 {a}");
    assert!((b - 7.7).abs() < 0.05, "L1 t90 {b}");
    let peak = |u: &[f64]| u.iter().fold(0.0f64, |m, v| m.max(v.abs())).to_degrees();
    assert!(
        (peak(&u_lqr) - 25.0).abs() < 1e-12,
        "LQR peak {}",
        peak(&u_lqr)
    );
    // The L1 peak is its first command: one ZOH step of C(s) = 2/(s + 2) at 0.1 s applied to
    // K_g r = (25°/30°) · 60° = 50° (K_g = −K_ψ, √(q_ψ/r) with the Bryson weights), i.e.
    // 50 (1 − e^{−0.2})° = 9.0635° (measured to 2e−15°).
    let want = 50.0 * (1.0 - (-0.2f64).exp());
    assert!(
        (peak(&u_l1) - want).abs() < 1e-13,
        "L1 peak {} vs {want}",
        peak(&u_l1)
    );
    // σ̂ stays near zero on the nominal plant (no disturbance, no model error): measured
    // 2.4e-9 at the end (the continuous predictor sees the ZOH of u1 while turning).
    let s = l1.l1_status().sigma;
    assert!(s.iter().all(|v| v.abs() < 1e-8), "σ̂ {s:?}");
    // Both reach the command: measured 6.5e-6 and 5.3e-6 rad short after 40 s.
    let (f1, fl) = (y_l1.last().unwrap() - r, y_lqr.last().unwrap() - r);
    assert!(
        f1.abs() < 2e-5 && fl.abs() < 2e-5,
        "final errors {f1}, {fl}"
    );
}

/// The plant the predictor assumes: the continuous closed loop ẋ = A_m x + B_m u2 with
/// u2 = u − u_trim + K x held over Ts, stepped exactly.
fn am_plant<const N: usize>(
    g: &xrudder_core::l1::L1Gains<N>,
    x: &SVector<f64, N>,
    u: f64,
) -> SVector<f64, N> {
    let u2 = u - g.u_trim + g.k.dot(x);
    g.exp_am * x + g.phi * (g.b_m * u2)
}

#[test]
fn adaptive_law_zeroes_the_prediction_error_in_one_step() {
    // Disturbance-free plant that obeys the predictor's model: after a measurement that
    // disagrees with the predictor, the σ̂ of that step makes the next prediction exact
    // (math.md 3.3: the law's defining property).
    let d = designs("paper-corrected");
    let g = d.l1.1.gains::<3>(&d.lqr.horizontal);
    let mut l1 = L1Plane::new(g);
    let mut x = SVector::<f64, 3>::new(0.01, -0.02, 0.1);
    let u0 = l1.update(&x, 0.3);
    x = am_plant(&g, &x, u0);
    // A kick the predictor does not know about.
    x += SVector::<f64, 3>::new(0.05, 0.02, -0.01);
    let u1 = l1.update(&x, 0.3);
    let kicked = l1.l1_status().prediction_error;
    assert!(kicked > 1e-2, "{kicked}");
    assert!(l1.l1_status().sigma.iter().any(|s| s.abs() > 1e-2));
    x = am_plant(&g, &x, u1);
    l1.update(&x, 0.3);
    let e = l1.l1_status().prediction_error;
    // Rounding only: measured 2.5e-17 after a kick of 0.055.
    assert!(
        e < 8.0 * f64::EPSILON * kicked,
        "prediction error after one step: {e:e} (kick {kicked})"
    );
}

#[test]
fn saturation_is_not_learned_as_a_disturbance() {
    // A large heading step saturates the rudder. The predictor is fed the applied command, so
    // on a plant that obeys the predictor's model the prediction error stays at rounding level
    // although the command sits on its limit (fed the unsaturated u2 it would grow).
    let d = designs("paper-literal");
    let mut g = d.l1.1.gains::<3>(&d.lqr.horizontal);
    g.u_max = 3f64.to_radians();
    let mut l1 = L1Plane::new(g);
    let mut x = SVector::<f64, 3>::zeros();
    let mut worst = 0.0f64;
    let mut saturated = 0;
    for _ in 0..300 {
        let u = l1.update(&x, 1.5);
        saturated += usize::from(l1.status().saturated);
        worst = worst.max(l1.l1_status().prediction_error);
        x = am_plant(&g, &x, u);
    }
    assert!(saturated > 20, "saturated steps {saturated}");
    // With x̂ = x and σ̂ = 0 the plant and the predictor do the same arithmetic: exactly 0.
    assert_eq!(worst, 0.0, "prediction error under saturation");
    // Measured 3.0e-4 rad short after 30 s.
    assert!(
        (x[2] - 1.5).abs() < 1e-3,
        "still reaches the command: {}",
        x[2]
    );
}

#[test]
fn non_finite_measurements_hold_a_bounded_command_and_flag_it() {
    let d = designs("paper-corrected");
    let mut l1 = L1Plane::new(d.l1.1.gains::<3>(&d.lqr.horizontal));
    let mut mrac = MracPlane::new(d.mrac.1.gains::<3>(&d.lqr.horizontal));
    let good = SVector::<f64, 3>::new(0.0, 0.01, 0.2);
    let bad = [
        SVector::<f64, 3>::new(f64::NAN, 0.0, 0.0),
        SVector::<f64, 3>::new(0.0, f64::INFINITY, 0.0),
        SVector::<f64, 3>::new(0.0, 0.0, f64::NEG_INFINITY),
    ];
    let u_l1 = l1.update(&good, 0.5);
    let u_m = mrac.update(&good, 0.5);
    // Twins that never see the bad data.
    let (mut l1_twin, mut mrac_twin) = (l1, mrac);
    for b in bad {
        assert_eq!(l1.update(&b, 0.5), u_l1);
        assert!(l1.status().input_rejected);
        assert_eq!(mrac.update(&b, 0.5), u_m);
        assert!(mrac.status().input_rejected);
    }
    assert_eq!(l1.update(&good, f64::NAN), u_l1);
    assert!(l1.status().input_rejected);
    assert_eq!(mrac.update(&good, f64::INFINITY), u_m);
    assert!(mrac.status().input_rejected);
    // Recovers on good data exactly as if the bad steps had not happened: no state was
    // touched.
    let u = l1.update(&good, 0.5);
    assert!(!l1.status().input_rejected);
    assert_eq!(u, l1_twin.update(&good, 0.5));
    assert_eq!(l1.predictor(), l1_twin.predictor());
    assert_eq!(l1.l1_status(), l1_twin.l1_status());
    assert_eq!(mrac.update(&good, 0.5), mrac_twin.update(&good, 0.5));
    assert!(!mrac.status().input_rejected);
    assert_eq!(mrac.theta(), mrac_twin.theta());
}

#[test]
fn mrac_compensates_matched_disturbance_within_its_bound() {
    let d = designs("paper-literal");
    let p = &d.lqr.horizontal;
    // Matched: d = B σ with σ = 2°.
    let sigma = 2f64.to_radians();
    let dist = SVector::<f64, 3>::from_fn(|i, _| p.model.b[(i, 0)] * sigma);
    let mut lqr = LqrPlane::new(d.lqr.horizontal_gains());
    let mut mrac = MracPlane::new(d.mrac.1.gains::<3>(p));
    let (_, y_lqr, _) = linear_run(&p.model.a, &p.model.b, &dist, &mut lqr, 2, 0.0, 200.0);
    let theta_max = d.mrac.1.config.theta_max;
    let (_, y_m, _) = linear_run(&p.model.a, &p.model.b, &dist, &mut mrac, 2, 0.0, 200.0);
    let (e_lqr, e_m) = (mean_tail(&y_lqr).abs(), mean_tail(&y_m).abs());
    // LQR: in steady state K_ψ e = σ with |K_ψ| = 25°/30° (Bryson) and σ = 2°, so
    // |e| = 2.4° = 0.0419 rad (measured to 2e-15); MRAC: measured 5.6e-17 rad.
    let e_want = sigma / (25.0 / 30.0);
    assert!((e_lqr - e_want).abs() < 1e-14, "LQR {e_lqr} vs {e_want}");
    assert!(e_m < 3e-16, "MRAC {e_m} vs LQR {e_lqr}");
    // The constant regressor term learns the matched disturbance: θ_b = σ (measured to 5e-17).
    let (_, theta_b) = mrac.theta();
    assert!(
        (theta_b - sigma).abs() < 3e-16,
        "θ_b {theta_b} vs σ {sigma}"
    );
    assert!(mrac.mrac_status().theta_norm <= theta_max);
    // A tiny θmax caps the estimate: the bound holds even when it cannot compensate.
    let mut g = d.mrac.1.gains::<3>(p);
    g.theta_max = 0.01;
    g.gamma = 50.0;
    let mut capped = MracPlane::new(g);
    let a = SMatrix::<f64, 3, 3>::from_fn(|i, j| p.model.a[(i, j)]);
    let b = SVector::<f64, 3>::from_fn(|i, _| p.model.b[(i, 0)]);
    let mut x = SVector::<f64, 3>::zeros();
    for _ in 0..2000 {
        let u = capped.update(&x, 0.0);
        assert!(capped.mrac_status().theta_norm <= 0.01 + 1e-12);
        for _ in 0..20 {
            x = xrudder::sim::integrate::rk4_step(|x| a * x + b * u + dist, &x, 0.005);
        }
    }
}

#[test]
fn sampled_data_predictor_keeps_estimates_at_zero_on_the_nominal_plant() {
    // The plant with the LQR feedback held over Ts is exactly what the sampled predictor
    // models, so a 60° step leaves σ̂ at rounding level; the paper's continuous predictor
    // sees the hold as a disturbance while the vehicle turns.
    use xrudder::design::l1::Predictor;
    let r = 60f64.to_radians();
    let zero = SVector::<f64, 3>::zeros();
    let peak_sigma = |pred: Predictor| {
        let d = designs_with(
            "paper-literal",
            &L1Config {
                predictor: pred,
                ..L1Config::default()
            },
        );
        let p = &d.lqr.horizontal;
        let (ad, bd) = xrudder::linalg::zoh(&p.model.a, &p.model.b, TS);
        let ad = SMatrix::<f64, 3, 3>::from_fn(|i, j| ad[(i, j)]);
        let bd = SVector::<f64, 3>::from_fn(|i, _| bd[(i, 0)]);
        let mut l1 = L1Plane::new(d.l1.1.gains::<3>(p));
        let mut x = zero;
        let mut peak = 0.0f64;
        for _ in 0..400 {
            let u = l1.update(&x, r);
            peak = l1
                .l1_status()
                .sigma
                .iter()
                .fold(peak, |m, s| m.max(s.abs()));
            x = ad * x + bd * u;
        }
        (peak, x[2])
    };
    let (cont, _) = peak_sigma(Predictor::Continuous);
    let (samp, final_psi) = peak_sigma(Predictor::Sampled);
    // Measured peaks 0.032 (continuous) and 4.5e-15 (sampled); final error 6.1e-6 rad.
    assert!(cont > 0.01, "continuous predictor σ̂ peak {cont}");
    assert!(samp < 2e-14, "sampled predictor σ̂ peak {samp:e}");
    assert!(
        (final_psi - r).abs() < 2e-5,
        "reaches the command: {final_psi}"
    );
}

#[test]
fn sampled_data_predictor_still_rejects_a_constant_disturbance() {
    use xrudder::design::l1::Predictor;
    let d = designs_with(
        "paper-literal",
        &L1Config {
            predictor: Predictor::Sampled,
            ..L1Config::default()
        },
    );
    let p = &d.lqr.horizontal;
    let dist = SVector::<f64, 3>::new(0.0, 0.05, 0.0);
    let mut lqr = LqrPlane::new(d.lqr.horizontal_gains());
    let mut l1 = L1Plane::new(d.l1.1.gains::<3>(p));
    let (_, y_lqr, _) = linear_run(&p.model.a, &p.model.b, &dist, &mut lqr, 2, 0.0, 80.0);
    let (_, y_l1, _) = linear_run(&p.model.a, &p.model.b, &dist, &mut l1, 2, 0.0, 80.0);
    let (e_lqr, e_l1) = (mean_tail(&y_lqr).abs(), mean_tail(&y_l1).abs());
    assert!(e_l1 < e_lqr / 20.0, "L1 {e_l1} vs LQR {e_lqr}");
    // And it needs Ts = T.
    let v = common::paper_vehicle(None);
    let cfg = L1Config {
        predictor: Predictor::Sampled,
        ts_s: 0.05,
        ..L1Config::default()
    };
    assert!(design_all(&v, &v.controller, &cfg, &MracConfig::default(), 0.1).is_err());
}

#[test]
fn mrac_with_a_degenerate_bound_does_not_adapt() {
    // θmax = 0, ε = 0 or θmax = NaN leave no room for θ̂: the law must not adapt (θ̂ stays
    // exactly 0) and reduce to the LQR with the reference gain, u = u_trim − K x + K_g r
    // (clamped), computed here from the gains.
    let d = designs("paper-corrected");
    for (theta_max, eps) in [(0.0, 0.1), (1.0, 0.0), (f64::NAN, 0.1)] {
        let mut g = d.mrac.1.gains::<3>(&d.lqr.horizontal);
        g.theta_max = theta_max;
        g.epsilon = eps;
        let mut m = MracPlane::new(g);
        let mut saturated = 0;
        for k in 0..50 {
            // Yaw rate from −0.5 to 0.48 rad/s: saturated at the ends, not in the middle.
            let x = SVector::<f64, 3>::new(0.01 * k as f64, 0.02 * k as f64 - 0.5, 0.3);
            let u = m.update(&x, 0.5);
            let xd = x - g.x_trim;
            let r = 0.5 - g.x_trim[g.output];
            let raw = g.u_trim - g.k.dot(&xd) + g.k_g * r;
            let want = raw.clamp(-g.u_max, g.u_max);
            assert!(
                (u - want).abs() <= 2.0 * f64::EPSILON * g.u_max,
                "θmax {theta_max}, ε {eps}, step {k}: {u} vs {want}"
            );
            assert_eq!(m.theta(), (SVector::<f64, 3>::zeros(), 0.0));
            saturated += usize::from(raw.abs() > g.u_max);
        }
        // Some steps saturate, some do not, so both branches are seen.
        assert!(saturated > 0 && saturated < 50, "saturated {saturated}");
    }
}

#[test]
fn absurd_but_finite_measurements_are_rejected_by_the_autopilot() {
    // A corrupted depth of 1e6 m (finite) must not reach the adaptive laws: the autopilot
    // holds its last command, says so, and carries on when the data is good again.
    use nalgebra::{Vector2, Vector3, Vector4};
    use xrudder_core::autopilot::{Measurement, Reference};
    let d = designs("paper-corrected");
    let v = common::paper_vehicle(None);
    let mut ap = xrudder::sim::controllers::l1_autopilot(&d, &v);
    let good = Measurement {
        vertical: Vector4::new(0.0, 0.0, 0.0, 5.0),
        horizontal: Vector3::new(0.0, 0.0, 0.1),
        roll: Vector2::zeros(),
    };
    let r = Reference {
        depth_m: 5.5,
        heading_rad: 0.3,
    };
    let c0 = ap.update(&good, &r);
    assert!(!ap.status().measurement_rejected);
    for bad in [1e6, -1e3, f64::NAN] {
        let mut m = good;
        m.vertical[3] = bad;
        let c = ap.update(&m, &r);
        assert_eq!(c, c0, "depth {bad}: command changed");
        assert!(ap.status().measurement_rejected);
    }
    let mut m = good;
    m.vertical[1] = 50.0; // 50 rad/s pitch rate
    assert_eq!(ap.update(&m, &r), c0);
    assert!(ap.status().measurement_rejected);
    // The laws' states were untouched: the next good step is the one that would have come.
    let mut fresh = xrudder::sim::controllers::l1_autopilot(&d, &v);
    fresh.update(&good, &r);
    let a = ap.update(&good, &r);
    let b = fresh.update(&good, &r);
    assert_eq!(a, b);
    assert!(!ap.status().measurement_rejected);
}
