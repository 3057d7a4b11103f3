//! The MRAC step (`xrudder_core::mrac`) on hand-built gains, against values derived here
//! from the law in the module docs (math.md 5), not from the code's output:
//!
//! ```text
//! x_m ← ref_a x_m + ref_b r_prev + ref_bu (u_applied − u_raw)_prev
//! e = x − x_m,   Φ = [x̄, 1] (x̄: x with the tracked output zeroed)
//! θ̂ ← θ̂ + T Γ Proj(θ̂, Φ eᵀPB)   (skipped after a saturated step), ‖θ̂‖ ≤ θmax
//! u = sat(u_trim − K x + K_g r − θ̂ᵀΦ)
//! ```
//!
//! The reference models are frozen (ref_a = I, ref_b = ref_bu = 0) unless a test is about
//! them, so that e is set by the measurement alone. Tolerances are a few ulps of the values.

use nalgebra::{SMatrix, SVector};
use xrudder_core::mrac::{MracGains, MracPlane};
use xrudder_core::plane::PlaneController;

/// Two states, output index 1 (so x̄ = [x0, 0]).
fn gains2() -> MracGains<2> {
    MracGains {
        k: SVector::<f64, 2>::new(0.5, 1.0),
        x_trim: SVector::zeros(),
        u_trim: 0.0,
        u_max: 10.0,
        output: 1,
        k_g: 1.0,
        ref_a: SMatrix::<f64, 2, 2>::identity(),
        ref_b: SVector::zeros(),
        ref_bu: SVector::zeros(),
        pb: SVector::<f64, 2>::new(2.0, -1.0),
        gamma: 5.0,
        theta_max: 10.0,
        epsilon: 0.1,
        dt: 0.1,
    }
}

/// One state that is also the output (x̄ = 0: only the constant term θ_b adapts), K = 1,
/// K_g = 0, PB = 1, T Γ = 0.05, θmax = 1, ε = 0.25.
fn gains1() -> MracGains<1> {
    MracGains {
        k: SVector::<f64, 1>::new(1.0),
        x_trim: SVector::zeros(),
        u_trim: 0.0,
        u_max: 100.0,
        output: 0,
        k_g: 0.0,
        ref_a: SMatrix::<f64, 1, 1>::new(1.0),
        ref_b: SVector::zeros(),
        ref_bu: SVector::zeros(),
        pb: SVector::<f64, 1>::new(1.0),
        gamma: 0.5,
        theta_max: 1.0,
        epsilon: 0.25,
        dt: 0.1,
    }
}

fn v1(x: f64) -> SVector<f64, 1> {
    SVector::<f64, 1>::new(x)
}

fn v2(a: f64, b: f64) -> SVector<f64, 2> {
    SVector::<f64, 2>::new(a, b)
}

const TOL: f64 = 1e-16;

#[test]
fn one_update_follows_the_lyapunov_rule_by_hand() {
    let g = gains2();
    let mut m = MracPlane::new(g);
    // Start: x_m = x0, e = 0, θ̂ stays 0; u = −K x0 + K_g r = −0.05 + 0.3.
    let r = 0.3;
    let u0 = m.update(&v2(0.1, 0.0), r);
    assert!((u0 - 0.25).abs() < TOL, "{u0}");
    assert_eq!(m.theta(), (SVector::zeros(), 0.0));
    // x1 = [0.3, 0.2] against x_m = [0.1, 0]: e = [0.2, 0.2], eᵀPB = 0.4 − 0.2 = 0.2,
    // Φ = [0.3, 0, 1], T Γ = 0.5 (θ̂ = 0 is deep inside the bound: no projection):
    // θ_x = 0.5 · 0.2 · [0.3, 0] = [0.03, 0], θ_b = 0.5 · 0.2 = 0.1.
    let u1 = m.update(&v2(0.3, 0.2), r);
    let (tx, tb) = m.theta();
    assert!((tx[0] - 0.03).abs() < TOL && tx[1] == 0.0, "θ_x {tx:?}");
    assert!((tb - 0.1).abs() < TOL, "θ_b {tb}");
    // u = −(0.5·0.3 + 1·0.2) + 0.3 − (0.03·0.3 + 0.1) = −0.159: the plant ahead of the
    // reference along PB raises θ̂ and lowers the command.
    assert!((u1 + 0.159).abs() < 2.0 * TOL, "{u1}");
    let s = m.mrac_status();
    assert!((s.tracking_error - 0.08f64.sqrt()).abs() < TOL);
    assert!((s.theta_norm - (0.03f64 * 0.03 + 0.01).sqrt()).abs() < TOL);

    // The other way: x1 = [−0.1, −0.2], e = [−0.2, −0.2], eᵀPB = −0.2, Φ = [−0.1, 0, 1]:
    // θ_x = 0.5 · (−0.2) · [−0.1, 0] = [0.01, 0], θ_b = −0.1.
    let mut m = MracPlane::new(g);
    m.update(&v2(0.1, 0.0), r);
    m.update(&v2(-0.1, -0.2), r);
    let (tx, tb) = m.theta();
    assert!((tx[0] - 0.01).abs() < TOL && tx[1] == 0.0, "θ_x {tx:?}");
    assert!((tb + 0.1).abs() < TOL, "θ_b {tb}");
}

/// f(θ) = ((1 + ε) θ² − θmax²)/(ε θmax²) and, for a scalar θ and update y, the
/// Lavretsky–Gibson projection: y (1 − f) when f > 0 and y θ > 0, y otherwise.
fn projected_step(theta: f64, y: f64, step: f64, theta_max: f64, eps: f64) -> f64 {
    let f = ((1.0 + eps) * theta * theta - theta_max * theta_max) / (eps * theta_max * theta_max);
    let p = if f > 0.0 && y * theta > 0.0 {
        y * (1.0 - f)
    } else {
        y
    };
    (theta + step * p).clamp(-theta_max, theta_max)
}

#[test]
fn projection_slows_the_estimate_inside_the_boundary_layer() {
    // e = 1 every step (x = 1 against x_m = 0), so y = eᵀPB = 1 and θ_b grows by 0.05 a step
    // until ‖θ‖² > θmax²/(1 + ε) = 0.8 (θ > 0.894), where the projection scales the step by
    // 1 − f; f = 1 at θmax, so θ creeps up to the bound without crossing it.
    let g = gains1();
    let mut m = MracPlane::new(g);
    m.update(&v1(0.0), 0.0);
    let mut want = 0.0;
    let mut in_layer = 0;
    for k in 0..60 {
        m.update(&v1(1.0), 0.0);
        let before = want;
        want = projected_step(want, 1.0, 0.05, 1.0, 0.25);
        let (tx, tb) = m.theta();
        assert_eq!(tx[0], 0.0, "x̄ = 0 here");
        assert!(
            (tb - want).abs() < 2.0 * TOL,
            "step {k}: θ_b {tb} vs {want}"
        );
        assert!(tb <= g.theta_max);
        if before * before > 0.8 {
            in_layer += 1;
            // Inside the layer the step is strictly less than the unprojected 0.05.
            assert!(want - before < 0.05);
        }
    }
    assert!(in_layer > 30, "{in_layer} steps in the boundary layer");
    assert!(want > 0.99 && want < 1.0, "{want}");
    // Pointing inwards (e = −1, y θ < 0) the projection does not act: full steps of 0.05.
    for k in 0..5 {
        m.update(&v1(-1.0), 0.0);
        let before = want;
        want = projected_step(want, -1.0, 0.05, 1.0, 0.25);
        assert!((before - want - 0.05).abs() < 2.0 * TOL);
        let (_, tb) = m.theta();
        assert!(
            (tb - want).abs() < 2.0 * TOL,
            "back step {k}: θ_b {tb} vs {want}"
        );
    }
}

#[test]
fn adaptation_pauses_after_a_saturated_step() {
    // u_max = 0.5. Step 2 (x = 1) adapts θ_b to 0.05 and saturates (u_raw = −1.05); steps 3
    // and 4 follow saturated steps and keep θ_b; step 4 (x = 0.3, u_raw = −0.35) is not
    // saturated, so step 5 adapts again: θ_b = 0.05 + 0.05 · 0.3 = 0.065.
    let mut g = gains1();
    g.u_max = 0.5;
    let mut m = MracPlane::new(g);
    let mut thetas = Vec::new();
    let mut saturated = Vec::new();
    for x in [0.0, 1.0, 1.0, 0.3, 0.3] {
        m.update(&v1(x), 0.0);
        thetas.push(m.theta().1);
        saturated.push(m.status().saturated);
    }
    assert_eq!(saturated, [false, true, true, false, false]);
    let want = [0.0, 0.05, 0.05, 0.05, 0.065];
    for (k, (got, w)) in thetas.iter().zip(want).enumerate() {
        assert!((got - w).abs() < TOL, "step {}: θ_b {got} vs {w}", k + 1);
    }
    let u = m.status().command;
    assert!((u + 0.365).abs() < TOL, "{u}");
}

#[test]
fn reference_model_takes_the_last_reference_and_the_control_deficit() {
    // No adaptation (Γ = 0). ref_b = 0.1, ref_bu = 0.5, u_max = 0.5.
    let mut g = gains1();
    g.gamma = 0.0;
    g.u_max = 0.5;
    g.ref_b = v1(0.1);
    g.ref_bu = v1(0.5);
    let mut m = MracPlane::new(g);
    // Step 1: x_m = x = 0, command 0 (no deficit).
    m.update(&v1(0.0), 1.0);
    // Step 2: x_m ← x_m + 0.1 · r_prev = 0.1; x = 1: u_raw = −1, u = −0.5, deficit +0.5.
    let u = m.update(&v1(1.0), 0.0);
    assert_eq!(u, -0.5);
    assert!((m.mrac_status().tracking_error - 0.9).abs() < TOL);
    // Step 3: x_m ← 0.1 + 0.1 · 0 + 0.5 · 0.5 = 0.35, e = 1 − 0.35.
    let mut twin = m;
    m.update(&v1(1.0), 0.0);
    assert!((m.mrac_status().tracking_error - 0.65).abs() < TOL);
    // Told that −0.2 was applied instead, the deficit is −0.2 − (−1) = 0.8:
    // x_m = 0.1 + 0.5 · 0.8 = 0.5.
    twin.applied(-0.2);
    twin.update(&v1(1.0), 0.0);
    assert!((twin.mrac_status().tracking_error - 0.5).abs() < TOL);
}

#[test]
fn non_finite_input_holds_the_command_and_touches_no_state() {
    let mut m = MracPlane::new(gains2());
    for x in [0.1, 0.2, 0.35] {
        m.update(&v2(x, 0.1), 0.3);
    }
    let mut twin = m;
    let held = m.status().command;
    for (x, r) in [
        (v2(f64::NAN, 0.0), 0.3),
        (v2(0.0, f64::INFINITY), 0.3),
        (v2(0.2, 0.1), f64::NAN),
    ] {
        assert_eq!(m.update(&x, r), held);
        assert!(m.status().input_rejected);
        assert_eq!(m.theta(), twin.theta());
    }
    assert_eq!(
        m.update(&v2(0.4, 0.1), 0.3),
        twin.update(&v2(0.4, 0.1), 0.3)
    );
    assert!(!m.status().input_rejected);
    assert_eq!(m, twin);
}

#[test]
fn degenerate_bounds_stop_adaptation() {
    // θmax = 0, ε = 0, θmax = NaN: no admissible θ̂, so it stays 0 and u = −K x + K_g r.
    for (theta_max, epsilon) in [(0.0, 0.1), (1.0, 0.0), (f64::NAN, 0.1)] {
        let mut g = gains2();
        g.theta_max = theta_max;
        g.epsilon = epsilon;
        let mut m = MracPlane::new(g);
        for x in [0.1, 0.5, -0.3] {
            let u = m.update(&v2(x, 0.2), 0.3);
            assert_eq!(
                m.theta(),
                (SVector::zeros(), 0.0),
                "θmax {theta_max}, ε {epsilon}"
            );
            assert!((u - (-0.5 * x - 0.2 + 0.3)).abs() < TOL, "{u}");
        }
    }
}

#[test]
fn reset_returns_to_the_initial_state() {
    let mut g = gains2();
    g.u_trim = -0.01;
    let fresh = MracPlane::new(g);
    assert_eq!(fresh.status().command, -0.01);
    let mut m = fresh;
    for x in [0.1, 0.4, 0.2] {
        m.update(&v2(x, 0.3), 0.5);
    }
    assert_ne!(m, fresh);
    m.reset();
    assert_eq!(m, fresh);
}
