//! Fault-tolerant allocation (issue 6, math.md 6): any three fins of the X-rudder span pitch,
//! yaw and roll, so the failure-aware allocator reproduces any attainable demand with one
//! fin stuck or floating; no allocator ever commands a fin past its limit or rate.

use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;
use xrudder_core::allocation::{
    Allocator, Axis, FaultDetector, FinHealth, Method, SaturationMode, Virtual, N_FINS,
};

const MAX: f64 = 0.4363323129985824; // 25°

/// Rounding tolerance on fin angles and virtual commands (rad, at most 25° here): the largest
/// error measured over 2 × 20,000 random cases is 4.2e-17.
const TOL: f64 = 2e-16;

fn x_rudder(method: Method) -> Allocator {
    Allocator::x_rudder(MAX).unwrap().with_method(method)
}

/// What the true tail delivers: the stuck fin sits at its angle whatever it is commanded,
/// a floating fin makes no lift.
fn true_delivery(fins: &[f64; N_FINS], health: &[FinHealth; N_FINS]) -> SVector<f64, 3> {
    let t = *Allocator::x_rudder(MAX).unwrap().effectiveness();
    let mut f = SVector::<f64, N_FINS>::from_column_slice(fins);
    let mut tt: SMatrix<f64, 3, 4> = t;
    for i in 0..N_FINS {
        match health[i] {
            FinHealth::Stuck(a) => f[i] = a,
            FinHealth::Floating => {
                for r in 0..3 {
                    tt[(r, i)] = 0.0;
                }
            }
            FinHealth::Degraded(e) => {
                for r in 0..3 {
                    tt[(r, i)] *= e;
                }
            }
            FinHealth::Healthy => {}
        }
    }
    tt * f
}

fn health_strategy() -> impl Strategy<Value = (usize, FinHealth)> {
    (
        0usize..4,
        prop_oneof![
            (-MAX..MAX).prop_map(FinHealth::Stuck),
            Just(FinHealth::Floating)
        ],
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn failure_aware_reproduces_attainable_demands_with_one_failed_fin(
        (fin, h) in health_strategy(),
        r in -0.15f64..0.15, s in -0.15f64..0.15, p in -0.1f64..0.1,
    ) {
        let mut health = [FinHealth::Healthy; N_FINS];
        health[fin] = h;
        let mut fa = x_rudder(Method::FailureAware);
        fa.set_health(health);
        let d = Virtual::new(r, s, p);
        let out = fa.allocate(d);
        // Attainable: the three healthy fins reach it within their limits.
        prop_assume!(!out.saturated);
        let got = true_delivery(&out.fins, &health);
        prop_assert!((got - d.to_vector()).amax() < TOL, "delivered {got:?} for {d:?}");
        prop_assert!(out.undelivered.to_vector().amax() < TOL);
        for f in out.fins {
            prop_assert!(f.abs() <= MAX);
        }
        // The paper's pseudo-inverse, blind to the failure, misses the demand by what the
        // failed fin does not do.
        let mut base = x_rudder(Method::PseudoInverse);
        base.set_health(health);
        let b = base.allocate(d);
        let lost = match h {
            FinHealth::Stuck(a) => (b.fins[fin] - a).abs(),
            _ => b.fins[fin].abs(),
        };
        let miss = (true_delivery(&b.fins, &health) - d.to_vector()).amax();
        prop_assert!((miss - lost / 4.0).abs() < TOL, "baseline miss {miss} vs lost fin angle {lost}");
    }

    #[test]
    fn no_allocator_commands_past_limit_or_rate(
        method in prop_oneof![Just(Method::PseudoInverse), Just(Method::Weighted), Just(Method::Redistributed), Just(Method::FailureAware)],
        scale_mode in any::<bool>(),
        (fin, h) in health_strategy(),
        failed in any::<bool>(),
        r in -2.0f64..2.0, s in -2.0f64..2.0, p in -2.0f64..2.0,
        prev in proptest::array::uniform4(-MAX..MAX),
        step in 0.0f64..0.2,
        w in proptest::array::uniform4(0.2f64..5.0),
    ) {
        let mut a = x_rudder(method).with_weights(w);
        if scale_mode {
            a = a.with_mode(SaturationMode::Scale);
        }
        let mut health = [FinHealth::Healthy; N_FINS];
        if failed {
            health[fin] = h;
        }
        a.set_health(health);
        let out = a.allocate_within(Virtual::new(r, s, p), Some((&prev, step)));
        for i in 0..N_FINS {
            let f = out.fins[i];
            prop_assert!(f.is_finite() && f.abs() <= MAX, "fin {i}: {f}");
            let fixed = method == Method::FailureAware && matches!(health[i], FinHealth::Stuck(_) | FinHealth::Floating);
            if !fixed {
                // Measured overshoot of the rate window at most 2.8e-17.
                prop_assert!((f - prev[i]).abs() <= step + 1e-16, "fin {i} moved {} > {step}", (f - prev[i]).abs());
            }
        }
        // What it reports as delivered is what the tail makes of those fins (recomputed from
        // the fins and the true health): with all fins healthy for every method, and with a
        // failed fin for the failure-aware one (the others are blind to the failure by design).
        if !failed || method == Method::FailureAware {
            let truth = true_delivery(&out.fins, &health);
            prop_assert!((out.delivered.to_vector() - truth).amax() < TOL, "delivered {:?} vs {truth:?}", out.delivered);
        }
        // `undelivered` is the rest of the demand (a documented identity).
        let sum = out.delivered.to_vector() + out.undelivered.to_vector();
        prop_assert!((sum - SVector::<f64, 3>::new(r, s, p)).amax() <= 4.0 * f64::EPSILON * 2.0);
    }
}

#[test]
fn unattainable_demand_obeys_priority_and_reports_the_shortfall() {
    // The tolerances are rounding (measured 7e-18 at most in the tests below).
    // Fin 1 stuck at +10°. Demand δs = 0.3, δr = 0.3 rad, δp = 0 cannot be met by fins 2–4
    // within 25°: depth (stern) is served first, then roll, then heading.
    let stuck = 10f64.to_radians();
    let mut a = x_rudder(Method::FailureAware);
    let mut health = [FinHealth::Healthy; N_FINS];
    health[0] = FinHealth::Stuck(stuck);
    a.set_health(health);
    let d = Virtual::new(0.3, 0.3, 0.0);
    let out = a.allocate(d);
    assert!(out.saturated);
    assert_eq!(out.fins[0], stuck);
    let got = true_delivery(&out.fins, &health);
    // Reported delivery is the true one.
    assert!((got - out.delivered.to_vector()).amax() < TOL);
    assert!((out.delivered.to_vector() + out.undelivered.to_vector() - d.to_vector()).amax() < TOL);
    // Each axis moves along its own column of the re-solved inverse, so serving one does not
    // disturb the others. Stern: the stuck fin gives 10°/4, fins 3 and 4 at ±25° add 25°/2,
    // 15° in all; roll: the stuck fin's 2.5° of roll is cancelled by fins 2 and 4; rudder:
    // fin 3 is at its limit, only the stuck fin's 2.5° remains.
    let deg = f64::to_radians;
    assert!(
        (out.delivered.stern - deg(15.0)).abs() < TOL,
        "{:?}",
        out.delivered
    );
    assert!(out.delivered.roll.abs() < TOL, "{:?}", out.delivered);
    assert!(
        (out.delivered.rudder - deg(2.5)).abs() < TOL,
        "{:?}",
        out.delivered
    );
    assert!((out.undelivered.rudder - (0.3 - deg(2.5))).abs() < TOL);
    assert!((out.undelivered.stern - (0.3 - deg(15.0))).abs() < TOL);
    // With heading first the roles swap.
    let mut b =
        x_rudder(Method::FailureAware).with_priority([Axis::Rudder, Axis::Roll, Axis::Stern]);
    b.set_health(health);
    let o2 = b.allocate(d);
    assert!(
        (o2.delivered.rudder - deg(15.0)).abs() < TOL,
        "{:?}",
        o2.delivered
    );
    assert!(
        (o2.delivered.stern - deg(2.5)).abs() < TOL,
        "{:?}",
        o2.delivered
    );
    assert!(o2.delivered.roll.abs() < TOL);
    for f in out.fins.iter().chain(o2.fins.iter()) {
        assert!(f.abs() <= MAX);
    }
}

#[test]
fn redistribution_uses_the_unsaturated_fins() {
    // δs = 0.2, δr = 0.2, δp = 0.1: T⁺d = [0.5, 0.1, 0.3, −0.1] puts fin 1 past 25°; the
    // redistributed pseudo-inverse clamps it and re-solves exactly with fins 2–4.
    let d = Virtual::new(0.2, 0.2, 0.1);
    let pinv = x_rudder(Method::PseudoInverse).allocate(d);
    assert!(pinv.saturated && pinv.undelivered.to_vector().amax() > 1e-3);
    let red = x_rudder(Method::Redistributed).allocate(d);
    assert_eq!(red.fins[0], MAX, "{:?}", red.fins);
    let got = true_delivery(&red.fins, &[FinHealth::Healthy; N_FINS]);
    assert!((got - d.to_vector()).amax() < TOL, "{got:?}");
    assert!(red.undelivered.to_vector().amax() < TOL);
}

#[test]
fn weighted_pseudo_inverse_spares_heavy_fins() {
    // W⁻¹Tᵀ(TW⁻¹Tᵀ)⁻¹ with a large weight on fin 4: it moves less, the demand still holds.
    let d = Virtual::new(0.05, 0.03, 0.0);
    let plain = x_rudder(Method::PseudoInverse).allocate(d);
    let w = x_rudder(Method::Weighted)
        .with_weights([1.0, 1.0, 1.0, 10.0])
        .allocate(d);
    assert!(w.fins[3].abs() < plain.fins[3].abs());
    let got = true_delivery(&w.fins, &[FinHealth::Healthy; N_FINS]);
    assert!((got - d.to_vector()).amax() < TOL);
}

#[test]
fn degraded_fin_is_weighted_by_its_effectiveness() {
    let mut health = [FinHealth::Healthy; N_FINS];
    health[2] = FinHealth::Degraded(0.5);
    let mut a = x_rudder(Method::FailureAware);
    a.set_health(health);
    let d = Virtual::new(0.04, -0.06, 0.02);
    let out = a.allocate(d);
    assert!(!out.saturated);
    assert!((true_delivery(&out.fins, &health) - d.to_vector()).amax() < TOL);
}

#[test]
fn detector_declares_a_stuck_fin_after_its_persistence() {
    let mut det = FaultDetector::new(3f64.to_radians(), 0.2f64.to_radians(), 10);
    let cmd = [0.1, -0.1, 0.1, -0.1];
    let mut measured = cmd;
    measured[1] = 0.2; // fin 2 stays at 0.2 rad, commanded −0.1
    for k in 0..9 {
        assert_eq!(
            det.update(&cmd, &measured)[1],
            FinHealth::Healthy,
            "step {k}"
        );
    }
    assert_eq!(det.update(&cmd, &measured)[1], FinHealth::Stuck(0.2));
    // The healthy fins were never declared.
    assert_eq!(det.declared()[0], FinHealth::Healthy);
    // A fin that lags but moves is not declared.
    let mut det = FaultDetector::new(3f64.to_radians(), 0.2f64.to_radians(), 10);
    let mut m = [0.0; 4];
    for _ in 0..30 {
        m[0] += 0.05;
        det.update(&[0.4, 0.0, 0.0, 0.0], &m);
    }
    assert_eq!(det.declared()[0], FinHealth::Healthy);
}
