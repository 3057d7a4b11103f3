//! The L1 adaptive step (`xrudder_core::l1`) on hand-built gains, against values derived
//! here from the law's equations (module docs, math.md 3.3), not from the code's output.
//!
//! Scalar plane used throughout: the plant ẋ = a x + b (u + σ) with a = 0, b = 1 and the
//! baseline u1 = −k x, k = 1, so A_m = a − b k = −1, B_m = 1, [B_m B_um] = [1]. Sampled at
//! Ts = 0.1 s: e^{A_m Ts} = e^{−0.1}, Φ(Ts) = ∫₀^Ts e^{−t} dt = 1 − e^{−0.1}, and the
//! adaptation gain −[B_m]⁻¹ Φ⁻¹ e^{A_m Ts} = −e^{−0.1}/(1 − e^{−0.1}) = −1/(e^{0.1} − 1).
//! The output is x itself, so K_g = −(c A_m⁻¹ B_m)⁻¹ = 1. The u2 filter is
//! u2 = −C(s)[σ̂ − K_g r] with C(s) = ω/(s + ω), ω = 2 rad/s, discretised exactly:
//! x_f ← e^{−ωTs} x_f + (1 − e^{−ωTs}) (−σ̂ + K_g r), u2 = x_f.
//!
//! The tolerances are rounding: a few ulps of the values, 2 to 5 times the measured errors.

use nalgebra::{SMatrix, SVector};
use xrudder_core::l1::{DiscreteFilter, L1Gains, L1Plane, FILTER_MAX_INPUTS, FILTER_MAX_STATES};
use xrudder_core::plane::PlaneController;

const TS: f64 = 0.1;
const OMEGA: f64 = 2.0;

fn e_am() -> f64 {
    (-TS).exp()
}

fn phi() -> f64 {
    1.0 - (-TS).exp()
}

/// The first-order C(s) filter of −Σ wᵢ σ̂ᵢ + K_g r, with the weights `sigma_weights` of
/// the σ̂ components and the reference at input `r_index`.
fn filter(sigma_weights: &[f64], r_index: usize, k_g: f64) -> DiscreteFilter {
    let af = (-OMEGA * TS).exp();
    let mut a = SMatrix::<f64, FILTER_MAX_STATES, FILTER_MAX_STATES>::zeros();
    let mut b = SMatrix::<f64, FILTER_MAX_STATES, FILTER_MAX_INPUTS>::zeros();
    let mut c = SMatrix::<f64, 1, FILTER_MAX_STATES>::zeros();
    let mut per_r = SVector::<f64, FILTER_MAX_STATES>::zeros();
    a[(0, 0)] = af;
    for (i, w) in sigma_weights.iter().enumerate() {
        b[(0, i)] = -(1.0 - af) * w;
    }
    b[(0, r_index)] = (1.0 - af) * k_g;
    c[(0, 0)] = 1.0;
    per_r[0] = k_g;
    DiscreteFilter {
        a,
        b,
        c,
        d: SMatrix::zeros(),
        state_per_unit_reference: per_r,
    }
}

fn scalar_gains() -> L1Gains<1> {
    L1Gains {
        k: SVector::<f64, 1>::new(1.0),
        x_trim: SVector::zeros(),
        u_trim: 0.0,
        u_max: 10.0,
        output: 0,
        exp_am: SMatrix::<f64, 1, 1>::new(e_am()),
        phi: SMatrix::<f64, 1, 1>::new(phi()),
        b_m: SVector::<f64, 1>::new(1.0),
        b_full: SMatrix::<f64, 1, 1>::new(1.0),
        adapt: SMatrix::<f64, 1, 1>::new(-e_am() / phi()),
        filter: filter(&[1.0], 1, 1.0),
        hold: 1,
        sigma_max: 100.0,
    }
}

/// One Ts of the plant the predictor assumes, ẋ = A_m x + B_m (u − u_trim + K x) + B σ,
/// stepped exactly (scalar plane).
fn plant(x: f64, u: f64, sigma: f64) -> f64 {
    e_am() * x + phi() * ((u + x) + sigma)
}

fn x1(v: f64) -> SVector<f64, 1> {
    SVector::<f64, 1>::new(v)
}

#[test]
fn adaptive_law_zeroes_the_prediction_error_in_one_step() {
    let mut l1 = L1Plane::new(scalar_gains());
    let r = 0.5;
    // First step: the predictor and the filter start at the measured state, in equilibrium
    // for x0 = 0.2: σ̂ = 0, u2 = K_g x0 = 0.2, u = −k x0 + u2 = 0.
    let x0 = 0.2;
    let u0 = l1.update(&x1(x0), r);
    assert_eq!(u0, 0.0);
    assert_eq!(l1.l1_status().sigma[0], 0.0);
    assert_eq!(l1.l1_status().prediction_error, 0.0);

    // The plant moves as predicted, plus a kick δ = 0.05 the predictor does not know about:
    // x̃ = −δ and σ̂ = −x̃ e^{−Ts}/(1 − e^{−Ts}) = δ/(e^{Ts} − 1) = 0.4754.
    let delta = 0.05;
    let x_1 = plant(x0, u0, 0.0) + delta;
    let u1 = l1.update(&x1(x_1), r);
    let s = l1.l1_status();
    assert!(
        (s.prediction_error - delta).abs() < 5e-17,
        "{}",
        s.prediction_error
    );
    let sigma_want = delta / (TS.exp() - 1.0);
    assert!(
        (s.sigma[0] - sigma_want).abs() < 2.5e-16,
        "σ̂ {} vs {sigma_want}",
        s.sigma[0]
    );
    // σ̂ reaches u2 through the filter one step later: this step's u2 is the filter state
    // after one step of the reference, e^{−ωTs}·0.2 + (1 − e^{−ωTs})·0.5, and u = −k x + u2.
    let af = (-OMEGA * TS).exp();
    let u2_want = af * 0.2 + (1.0 - af) * 0.5;
    assert!((s.u2 - u2_want).abs() < 1e-16, "u2 {} vs {u2_want}", s.u2);
    assert!((u1 - (u2_want - x_1)).abs() < 1e-16, "u {u1}");

    // Next step without a kick: e^{−Ts} x̃ + Φ σ̂ = −δ e^{−Ts} + (1 − e^{−Ts}) δ e^{−Ts}/(1 −
    // e^{−Ts}) = 0, to rounding.
    let x_2 = plant(x_1, u1, 0.0);
    l1.update(&x1(x_2), r);
    let e = l1.l1_status().prediction_error;
    assert!(e < 1e-16, "prediction error after one step {e:e}");
}

#[test]
fn one_step_property_with_an_unmatched_channel() {
    // Two states, A_m = diag(−1, −2), B_m = [1, 0], B_um = [0, 1] ([B_m B_um] = I, K = 0):
    // e^{A_m Ts} = diag(e^{−0.1}, e^{−0.2}), Φ = diag(1 − e^{−0.1}, (1 − e^{−0.2})/2), and a
    // kick δ in the state gives σ̂ = −Φ⁻¹ e^{A_m Ts} x̃ = [δ1/(e^{0.1} − 1), 2 δ2/(e^{0.2} − 1)].
    let e = SMatrix::<f64, 2, 2>::new((-0.1f64).exp(), 0.0, 0.0, (-0.2f64).exp());
    let p = SMatrix::<f64, 2, 2>::new(
        1.0 - (-0.1f64).exp(),
        0.0,
        0.0,
        (1.0 - (-0.2f64).exp()) / 2.0,
    );
    let adapt = -p.try_inverse().unwrap() * e;
    let g = L1Gains {
        k: SVector::<f64, 2>::zeros(),
        x_trim: SVector::zeros(),
        u_trim: 0.0,
        u_max: 10.0,
        output: 0,
        exp_am: e,
        phi: p,
        b_m: SVector::<f64, 2>::new(1.0, 0.0),
        b_full: SMatrix::<f64, 2, 2>::identity(),
        adapt,
        // u2 = −C[σ̂1 + 0·σ̂2 − r] (H_m⁻¹H_um σ̂2 left out).
        filter: filter(&[1.0, 0.0], 2, 1.0),
        hold: 1,
        sigma_max: 100.0,
    };
    let mut l1 = L1Plane::new(g);
    let plant = |x: SVector<f64, 2>, u: f64| e * x + p * (g.b_m * u);
    let x0 = SVector::<f64, 2>::new(0.1, -0.2);
    let u0 = l1.update(&x0, 0.1);
    let delta = SVector::<f64, 2>::new(0.03, -0.04);
    let xk = plant(x0, u0) + delta;
    let u1 = l1.update(&xk, 0.1);
    let s = l1.l1_status();
    let want = [
        delta[0] / (0.1f64.exp() - 1.0),
        2.0 * delta[1] / (0.2f64.exp() - 1.0),
    ];
    for (i, (got, w)) in s.sigma.iter().zip(want).enumerate() {
        assert!((got - w).abs() < 2.5e-16, "σ̂{} {got} vs {w}", i + 1);
    }
    assert!((s.prediction_error - delta.norm()).abs() < 1e-16);
    l1.update(&plant(xk, u1), 0.1);
    let e_after = l1.l1_status().prediction_error;
    assert!(e_after < 1e-16, "after one step {e_after:e}");
}

#[test]
fn constant_matched_disturbance_leaves_only_the_sampling_residual() {
    // Plant with σ = 0.3 in the input channel. The error recursion is
    // x̃' = e^{−Ts} x̃ + Φ (σ̂ − σ) with σ̂ = −(e^{−Ts}/Φ) x̃, so x̃' = −Φ σ after one step
    // and σ̂ = e^{−Ts} σ from then on. The filter's DC gains (−1 from σ̂, K_g from r) give
    // u2 = K_g r − e^{−Ts} σ, and the plant's steady state x = u2 + σ is
    // r + (1 − e^{−Ts}) σ: the L1 loop leaves 1 − e^{−0.1} = 9.5 % of the LQR's offset σ.
    // The slowest mode is C(s)'s and A_m's e^{−t}: 40 s leave e^{−40}.
    let (sigma, r) = (0.3, 0.5);
    let mut l1 = L1Plane::new(scalar_gains());
    let mut x = 0.0;
    for _ in 0..400 {
        let u = l1.update(&x1(x), r);
        x = plant(x, u, sigma);
    }
    let s = l1.l1_status();
    let e = e_am();
    assert!((s.sigma[0] - e * sigma).abs() < 1e-15, "σ̂ {}", s.sigma[0]);
    assert!((s.u2 - (r - e * sigma)).abs() < 1e-15, "u2 {}", s.u2);
    assert!((x - (r + phi() * sigma)).abs() < 1e-15, "x {x}");
    assert!(!s.plane.saturated);
}

#[test]
fn saturated_commands_are_fed_to_the_predictor_not_learned() {
    // u_max = 0.05 with a step of r = 1 from 0: the command sits on the limit. The plant
    // obeys the predictor's model with the applied (clamped) command, so x̂ − x stays exactly
    // 0 (the same arithmetic on both sides) and σ̂ exactly 0.
    let mut g = scalar_gains();
    g.u_max = 0.05;
    let mut l1 = L1Plane::new(g);
    let mut x = 0.0;
    let mut saturated = 0;
    for _ in 0..100 {
        let u = l1.update(&x1(x), 1.0);
        let s = l1.l1_status();
        assert!(u.abs() <= 0.05);
        if s.plane.saturated {
            saturated += 1;
            assert_eq!(u.abs(), 0.05);
        }
        assert_eq!(s.prediction_error, 0.0);
        assert_eq!(s.sigma[0], 0.0);
        x = plant(x, u, 0.0);
    }
    assert!(saturated > 50, "saturated {saturated} of 100 steps");
}

#[test]
fn applied_command_replaces_the_planned_one_in_the_predictor() {
    // After `applied(ua)` the predictor propagates with ua (e.g. what allocation delivered):
    // a plant driven with ua leaves no prediction error, one driven with the plane's own
    // command leaves φ·(u − ua), here (1 − e^{−0.1}) · 0.2.
    let mut a = L1Plane::new(scalar_gains());
    let mut b = a;
    let x0 = 0.1;
    let u = a.update(&x1(x0), 1.0);
    b.update(&x1(x0), 1.0);
    let ua = u - 0.2;
    a.applied(ua);
    b.applied(ua);
    a.update(&x1(plant(x0, ua, 0.0)), 1.0);
    b.update(&x1(plant(x0, u, 0.0)), 1.0);
    assert!(a.l1_status().prediction_error < 1e-17);
    let want = phi() * 0.2;
    let got = b.l1_status().prediction_error;
    assert!((got - want).abs() < 3e-17, "{got} vs {want}");
    // Non-finite feedback is ignored.
    let mut c = L1Plane::new(scalar_gains());
    let mut d = c;
    c.update(&x1(x0), 1.0);
    d.update(&x1(x0), 1.0);
    c.applied(f64::NAN);
    assert_eq!(c, d);
}

#[test]
fn non_finite_input_holds_the_command_and_touches_no_state() {
    let mut l1 = L1Plane::new(scalar_gains());
    let mut x = 0.0;
    for _ in 0..5 {
        let u = l1.update(&x1(x), 0.5);
        x = plant(x, u, 0.1);
    }
    let twin = l1;
    let held = l1.status().command;
    for (xm, r) in [
        (f64::NAN, 0.5),
        (f64::INFINITY, 0.5),
        (x, f64::NAN),
        (x, f64::NEG_INFINITY),
    ] {
        assert_eq!(l1.update(&x1(xm), r), held);
        assert!(l1.status().input_rejected);
        assert_eq!(l1.predictor(), twin.predictor());
    }
    // Good data again: exactly the step the twin takes.
    let mut twin = twin;
    assert_eq!(l1.update(&x1(x), 0.5), twin.update(&x1(x), 0.5));
    assert!(!l1.status().input_rejected);
    assert_eq!(l1.l1_status(), twin.l1_status());
}

#[test]
fn sigma_is_bounded_by_sigma_max() {
    // A kick of 1 would give σ̂ = 1/(e^{0.1} − 1) = 9.5; the bound is 2.
    let mut g = scalar_gains();
    g.sigma_max = 2.0;
    let mut l1 = L1Plane::new(g);
    let u = l1.update(&x1(0.0), 0.0);
    l1.update(&x1(plant(0.0, u, 0.0) + 1.0), 0.0);
    assert_eq!(l1.l1_status().sigma[0], 2.0);
    let mut l1 = L1Plane::new(g);
    let u = l1.update(&x1(0.0), 0.0);
    l1.update(&x1(plant(0.0, u, 0.0) - 1.0), 0.0);
    assert_eq!(l1.l1_status().sigma[0], -2.0);
}

#[test]
fn command_is_refreshed_every_hold_steps_while_the_law_runs_every_ts() {
    // hold = 3: the command changes only at steps 0, 3, 6, … (T = 3 Ts), while the predictor
    // and σ̂ run at every step. With a disturbance σ_k that changes every step, the error
    // recursion x̃_{k+1} = e^{−Ts} x̃_k + Φ (σ̂_k − σ_k), σ̂_k = −(e^{−Ts}/Φ) x̃_k gives
    // x̃_{k+1} = −Φ σ_k and σ̂_{k+1} = e^{−Ts} σ_k: each step's estimate is the last period's
    // disturbance, whatever the command did.
    let mut g = scalar_gains();
    g.hold = 3;
    let mut l1 = L1Plane::new(g);
    let sigma = |k: usize| 0.1 + 0.05 * k as f64;
    let mut x = 0.0;
    let mut cmds = Vec::new();
    for k in 0..9 {
        let u = l1.update(&x1(x), 0.5);
        cmds.push(u);
        if k > 0 {
            let want = e_am() * sigma(k - 1);
            let got = l1.l1_status().sigma[0];
            assert!((got - want).abs() < 6e-16, "step {k}: σ̂ {got} vs {want}");
        }
        x = plant(x, u, sigma(k));
    }
    for k in 0..9 {
        let refresh = k - k % 3;
        assert_eq!(cmds[k], cmds[refresh], "step {k}");
    }
    assert!(cmds[0] != cmds[3] && cmds[3] != cmds[6], "{cmds:?}");
}

#[test]
fn reset_returns_to_the_initial_state() {
    let mut g = scalar_gains();
    g.u_trim = 0.02;
    let fresh = L1Plane::new(g);
    // Before any measurement the held command is the trim deflection.
    assert_eq!(fresh.status().command, 0.02);
    let mut l1 = fresh;
    let mut x = 0.0;
    for _ in 0..20 {
        let u = l1.update(&x1(x), 0.7);
        x = plant(x, u, 0.3);
    }
    assert_ne!(l1, fresh);
    l1.reset();
    assert_eq!(l1, fresh);
}
