//! LQR, L1AC and MRAC on the nonlinear paper vehicle (paper sections 4.2, 4.3).

mod common;

use common::{col, max_dev};
use xrudder::sim::controllers::{simulate, ControllerKind};
use xrudder::sim::runner::Run;
use xrudder::sim::scenario::Scenario;

fn scenario(name: &str) -> Scenario {
    common::scenario(name, None)
}

#[test]
fn every_controller_reaches_the_heading_and_holds_depth() {
    let scn = scenario("paper-heading.toml");
    for kind in [
        ControllerKind::Lqr,
        ControllerKind::L1ac,
        ControllerKind::Mrac,
    ] {
        let r = simulate(&scn, kind).unwrap();
        let h = *col(&r, "heading_deg").last().unwrap();
        assert!((h - 60.0).abs() < 2.0, "{}: final heading {h}", kind.name());
        let dev = max_dev(&col(&r, "depth_m"), 5.0);
        assert!(dev < 0.3, "{}: depth deviation {dev}", kind.name());
    }
}

#[test]
fn every_controller_reaches_the_new_depth() {
    let scn = scenario("paper-depth.toml");
    for kind in [
        ControllerKind::Lqr,
        ControllerKind::L1ac,
        ControllerKind::Mrac,
    ] {
        let r = simulate(&scn, kind).unwrap();
        let d = *col(&r, "depth_m").last().unwrap();
        assert!((d - 6.0).abs() < 0.05, "{}: final depth {d}", kind.name());
    }
}

#[test]
fn l1_keeps_depth_and_pitch_closer_than_lqr_during_the_turn() {
    // Paper Fig. 6: the turn disturbs depth and pitch through the coupling; L1AC estimates and
    // compensates the coupling forces.
    let scn = scenario("paper-heading.toml");
    let lqr = simulate(&scn, ControllerKind::Lqr).unwrap();
    let l1 = simulate(&scn, ControllerKind::L1ac).unwrap();
    let (dl, d1) = (
        max_dev(&col(&lqr, "depth_m"), 5.0),
        max_dev(&col(&l1, "depth_m"), 5.0),
    );
    let (pl, p1) = (
        max_dev(&col(&lqr, "pitch_deg"), 0.0),
        max_dev(&col(&l1, "pitch_deg"), 0.0),
    );
    assert!(d1 < 0.5 * dl, "depth deviation L1 {d1} vs LQR {dl}");
    assert!(p1 < pl, "pitch L1 {p1} vs LQR {pl}");
}

#[test]
fn l1_estimates_are_small_in_steady_flight_and_larger_while_turning() {
    // Paper Figs. 8, 9.
    let scn = scenario("paper-heading.toml");
    let r = simulate(&scn, ControllerKind::L1ac).unwrap();
    let t = col(&r, "time_s");
    for name in ["sigma_h1", "sigma_h2", "sigma_v1", "sigma_v2"] {
        let s = col(&r, name);
        let steady = t
            .iter()
            .zip(&s)
            .filter(|(t, _)| **t < 4.9)
            .map(|(_, s)| s.abs())
            .fold(0.0, f64::max);
        let turning = t
            .iter()
            .zip(&s)
            .filter(|(t, _)| **t > 5.0 && **t < 15.0)
            .map(|(_, s)| s.abs())
            .fold(0.0, f64::max);
        let late = t
            .iter()
            .zip(&s)
            .filter(|(t, _)| **t > 50.0)
            .map(|(_, s)| s.abs())
            .fold(0.0, f64::max);
        assert!(steady < 1e-9, "{name}: before the turn {steady}");
        assert!(
            turning > 10.0 * late.max(1e-9),
            "{name}: turning {turning} vs settled {late}"
        );
    }
}

#[test]
fn l1_with_adaptation_at_20_hz_runs_and_tracks() {
    // Table 2 of the paper: Ts = 0.05 s with the algorithm at T = 0.1 s.
    let mut scn = scenario("paper-heading.toml");
    scn.l1.ts_s = 0.05;
    let r = simulate(&scn, ControllerKind::L1ac).unwrap();
    let h = *col(&r, "heading_deg").last().unwrap();
    assert!((h - 60.0).abs() < 1.0, "final heading {h}");
    assert!(max_dev(&col(&r, "depth_m"), 5.0) < 0.1);
    // The log stays one row per control period.
    let t = col(&r, "time_s");
    assert!((t[1] - t[0] - 0.1).abs() < 1e-12);
}

#[test]
fn l1_depth_command_is_a_low_passed_lqr_command() {
    // Paper Figs. 10, 11: L1AC's command is the low-pass filter output of the LQR's and its
    // response starts later. With the 25° limit both saturate for ≈ 1 s, so the lag shows at
    // the start of the manoeuvre (at 90 % L1AC is in fact earlier on this vehicle; see
    // docs/paper-reproduction.md).
    let scn = scenario("paper-depth.toml");
    let lqr = simulate(&scn, ControllerKind::Lqr).unwrap();
    let l1 = simulate(&scn, ControllerKind::L1ac).unwrap();
    let t = col(&lqr, "time_s");
    let k = t.iter().position(|t| *t > 5.0).unwrap();
    let (sl, s1) = (col(&lqr, "delta_s_deg")[k], col(&l1, "delta_s_deg")[k]);
    assert!((sl - 25.0).abs() < 1e-9, "LQR first command {sl}");
    // First step of C(s) = 2/(s + 2) discretised at 0.1 s: 1 − e^{−0.2} = 18 % of the step.
    assert!(s1 > 5.0 && s1 < 12.0, "L1 first command {s1}");
    let t10 = |r: &Run| {
        let d = col(r, "depth_m");
        t[d.iter().position(|v| *v >= 5.1).unwrap()]
    };
    let lag = t10(&l1) - t10(&lqr);
    assert!((0.05..1.0).contains(&lag), "lag at 10 %: {lag} s");
}

#[test]
fn monte_carlo_is_bit_identical_for_any_thread_count() {
    let mut scn = scenario("lake-heading.toml");
    scn.duration_s = 20.0;
    let kinds = [ControllerKind::Lqr, ControllerKind::L1ac];
    let one = xrudder::evaluate::montecarlo::monte_carlo(&scn, &kinds, 6, 100, 1).unwrap();
    let two = xrudder::evaluate::montecarlo::monte_carlo(&scn, &kinds, 6, 100, 2).unwrap();
    let three = xrudder::evaluate::montecarlo::monte_carlo(&scn, &kinds, 6, 100, 3).unwrap();
    assert_eq!(one.csv(), two.csv());
    assert_eq!(one.csv(), three.csv());
    assert_eq!(one.cases.len(), 12);
    // Different seeds, different seas: the cases differ from each other.
    let a = one.cases[0].metrics.rudder_total_variation_deg;
    let b = one.cases[2].metrics.rudder_total_variation_deg;
    assert_ne!(a, b);
    // And a case equals the single run with that seed.
    let mut single = scn.clone();
    single.seed = 101;
    if let Some(w) = &mut single.environment.waves {
        w.seed = 101;
    }
    let r = simulate(&single, ControllerKind::Lqr).unwrap();
    let m = xrudder::evaluate::metrics::metrics(&r.log, None);
    assert_eq!(
        m.rudder_total_variation_deg.to_bits(),
        one.cases[2].metrics.rudder_total_variation_deg.to_bits()
    );
}
