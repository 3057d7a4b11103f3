//! The per-segment, wrap-aware metrics on closed-loop runs (sim → evaluate): a 180° turn
//! and a turn back by −90°, flown by each controller on the paper's heading scenario.

mod common;

use xrudder::evaluate::compare::{compare, specs};
use xrudder::sim::controllers::ControllerKind;
use xrudder::sim::scenario::CommandPoint;

#[test]
fn a_180_degree_turn_then_a_90_degree_turn_back_are_two_segments_without_wrap_artefacts() {
    let mut scn = common::scenario("paper-heading.toml", None);
    // 0° → 180° at 5 s (commands[1] is the 60° step), then 180° → 90° at 40 s, to 70 s.
    scn.commands[1].heading_rad = Some(std::f64::consts::PI);
    scn.commands.push(CommandPoint {
        time_s: 40.0,
        depth_m: None,
        heading_rad: Some(std::f64::consts::FRAC_PI_2),
    });
    scn.timing.duration_s = 70.0;
    let kinds = [
        ControllerKind::Lqr,
        ControllerKind::L1ac,
        ControllerKind::Mrac,
    ];
    let c = compare(&scn, &specs(&kinds, &[])).unwrap();
    assert!(c.failures().is_empty(), "{:?}", c.failures());
    // Measured overshoots of the 180° turn: 0.63° (LQR, with the fitted model feedforward;
    // 0 before it), 0 (L1AC), 3.97° (MRAC); before the wrap-aware metrics each read 180°
    // (the wrapped error is +180° at the turn's start).
    for (i, (spec, _, m)) in c.runs.iter().enumerate() {
        let h = &c.segments[i].heading;
        let name = &spec.name;
        assert_eq!(h.len(), 3, "{name}: {h:?}");
        assert_eq!(c.segments[i].depth.len(), 1, "{name}");
        let steps: Vec<f64> = h.iter().map(|s| s.step.round()).collect();
        assert_eq!(steps, [0.0, 180.0, -90.0], "{name}");
        assert!((h[1].t0_s - 5.0).abs() < 1e-9 && (h[1].t1_s - 40.0).abs() < 1e-9);
        let most = match spec.kind {
            ControllerKind::Mrac => 4.5,
            ControllerKind::Lqr => 1.0,
            _ => 0.01,
        };
        assert!(h[1].overshoot < most, "{name}: {:?}", h[1]);
        // Both turns settle within their segments: measured 11.8, 12.7, 11.9 s (180°) and
        // 6.0, 7.4, 8.9 s (−90°) for LQR, L1AC and MRAC; steady errors at most 0.027° in
        // magnitude.
        for s in &h[1..] {
            assert!(s.settling_s > 4.0 && s.settling_s < 20.0, "{name}: {s:?}");
            assert!(s.steady_error.abs() < 0.1, "{name}: {s:?}");
        }
        // The top-level figures are the last segment's.
        assert_eq!(m.heading_overshoot_deg, h[2].overshoot, "{name}");
        assert_eq!(m.heading_settling_s, h[2].settling_s, "{name}");
        assert_eq!(m.heading_max_deviation_deg, h[2].max_deviation, "{name}");
    }
    let json = c.metrics_json();
    assert_eq!(
        json["lqr"]["segments"]["heading"].as_array().unwrap().len(),
        3
    );
    let csv = c.segments_csv();
    assert_eq!(csv.lines().count(), 1 + 3 * (3 + 1), "{csv}");
}
