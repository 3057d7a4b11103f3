//! The LQR autopilot on the nonlinear paper vehicle: the acceptance figures, the
//! signs of math.md section 6, symmetry and reproducibility.

mod common;

use common::{col, settling_time};
use nalgebra::{DMatrix, Vector3};
use xrudder::design::lqr::{design_lqr, lqr_autopilot};
use xrudder::linalg::eigenvalues;
use xrudder::sim::runner::{run, Run};
use xrudder::sim::scenario::Scenario;
use xrudder::vehicle::model::{self, State, IP, IPHI, IQ, IR, ITHETA, IU};
use xrudder::vehicle::params::Vehicle;

/// The plain LQR autopilot (no scenario allocation options) on a shipped scenario.
fn simulate(file: &str, preset: Option<&str>) -> (Scenario, Run) {
    let scn = common::scenario(file, preset);
    let d = design_lqr(&scn.vehicle, &scn.weights).unwrap();
    let mut ap = lqr_autopilot(&d, &scn.vehicle);
    let r = run(&scn, &mut ap, 1, None).unwrap();
    (scn, r)
}

#[test]
fn heading_change_reaches_60_deg_and_holds_depth() {
    let (_, r) = simulate("paper-heading.toml", Some("paper-corrected"));
    let heading = col(&r, "heading_deg");
    let depth = col(&r, "depth_m");
    let last = *heading.last().unwrap();
    assert!((last - 60.0).abs() < 2.0, "final heading {last}");
    let worst = depth.iter().map(|d| (d - 5.0).abs()).fold(0.0, f64::max);
    assert!(worst < 0.3, "depth deviation {worst} m");
    // Fins never past their limit.
    for f in [
        "fin1_deg",
        "fin2_deg",
        "fin3_deg",
        "fin4_deg",
        "fin1_actual_deg",
        "fin4_actual_deg",
    ] {
        assert!(
            col(&r, f).iter().all(|a| a.abs() <= 25.0 + 1e-9),
            "{f} past 25 deg"
        );
    }
}

#[test]
fn depth_change_reaches_6_m_in_about_ten_seconds_on_corrected_preset() {
    let (_, r) = simulate("paper-depth.toml", Some("paper-corrected"));
    let t = col(&r, "time_s");
    let depth = col(&r, "depth_m");
    let last = *depth.last().unwrap();
    assert!((last - 6.0).abs() < 0.05, "final depth {last}");
    // math.md section 8: ≈ 10–11 s for 1 m on paper-corrected (command at t = 5 s).
    let ts = settling_time(&t, &depth, 6.0, 0.05) - 5.0;
    assert!(ts > 6.0 && ts < 16.0, "settling time {ts} s");
}

#[test]
fn literal_preset_is_about_three_times_slower_in_depth() {
    let (_, lit) = simulate("paper-depth.toml", Some("paper-literal"));
    let (_, cor) = simulate("paper-depth.toml", Some("paper-corrected"));
    let t = col(&lit, "time_s");
    // Time to cover 90 % of the 1 m step.
    let t90 = |r: &Run| {
        let d = col(r, "depth_m");
        t.iter()
            .zip(d.iter())
            .find(|(_, d)| **d >= 5.9)
            .map(|(t, _)| *t - 5.0)
            .unwrap_or(f64::INFINITY)
    };
    let (tl, tc) = (t90(&lit), t90(&cor));
    // math.md: literal ≈ 30 s for the full step, corrected ≈ 10 s.
    assert!(tl > 2.0 * tc, "literal t90 {tl} s vs corrected {tc} s");
    assert!(tl > 15.0 && tl < 50.0, "literal t90 {tl}");
}

#[test]
fn command_signs_follow_math_md() {
    // Deeper command on paper-corrected: the first stern-plane command is positive (nose down, dive).
    let (_, r) = simulate("paper-depth.toml", Some("paper-corrected"));
    let t = col(&r, "time_s");
    let ds = col(&r, "delta_s_deg");
    let pitch = col(&r, "pitch_deg");
    let k = t.iter().position(|t| *t >= 5.0).unwrap();
    assert!(ds[k] > 1.0, "delta_s at the step {}", ds[k]);
    assert!(
        pitch[k + 10] < -1.0,
        "pitch 1 s after the step {}",
        pitch[k + 10]
    );
    // δs > 0 puts δ1 = δ3 > 0 and δ2 = δ4 < 0 (eq. 23).
    let f1 = col(&r, "fin1_deg");
    let f2 = col(&r, "fin2_deg");
    assert!(f1[k] > 0.0 && f2[k] < 0.0);
    // Starboard turn (ψc = 60°): the rudder command is negative (positive δr turns to port).
    let (_, h) = simulate("paper-heading.toml", Some("paper-corrected"));
    let t = col(&h, "time_s");
    let dr = col(&h, "delta_r_deg");
    let k = t.iter().position(|t| *t >= 5.0).unwrap();
    assert!(dr[k] < -1.0, "delta_r at the turn {}", dr[k]);
    assert!(col(&h, "yaw_rate_dps")[k + 10] > 0.0);
}

#[test]
fn port_and_starboard_turns_are_mirror_images() {
    let scn = common::scenario("paper-heading.toml", None);
    let mut mirrored = scn.clone();
    for c in &mut mirrored.commands {
        c.heading_rad = c.heading_rad.map(|h| -h);
    }
    let d = design_lqr(&scn.vehicle, &scn.weights).unwrap();
    let a = run(&scn, &mut lqr_autopilot(&d, &scn.vehicle), 1, None).unwrap();
    let b = run(&mirrored, &mut lqr_autopilot(&d, &scn.vehicle), 1, None).unwrap();
    let diff = |name: &str, sign: f64| {
        let (x, y) = (col(&a, name), col(&b, name));
        x.iter()
            .zip(y.iter())
            .map(|(x, y)| (x - sign * y).abs())
            .fold(0.0, f64::max)
    };
    assert!(
        diff("depth_m", 1.0) < 1e-9,
        "depth differs by {}",
        diff("depth_m", 1.0)
    );
    assert!(diff("pitch_deg", 1.0) < 1e-7);
    assert!(diff("heading_deg", -1.0) < 1e-7);
    assert!(diff("roll_deg", -1.0) < 1e-7);
    assert!(diff("delta_r_deg", -1.0) < 1e-7);
    // The turn does disturb depth (coupling), so the test is not trivially about zeros.
    let dev = col(&a, "depth_m")
        .iter()
        .map(|d| (d - 5.0).abs())
        .fold(0.0, f64::max);
    assert!(dev > 1e-4, "no coupling at all? {dev}");
}

#[test]
fn same_scenario_gives_identical_csv_bytes() {
    let (_, a) = simulate("paper-heading.toml", None);
    let (_, b) = simulate("paper-heading.toml", None);
    assert_eq!(a.log.to_csv(), b.log.to_csv());
}

#[test]
fn zero_order_hold_at_controller_period_keeps_loops_stable() {
    // math.md 2: the continuous K stays stable applied through a ZOH at T = 0.1 s.
    for preset in ["paper-literal", "paper-corrected"] {
        let v = common::paper_vehicle(Some(preset));
        let d = design_lqr(&v, &v.controller).unwrap();
        for p in [&d.vertical, &d.horizontal, &d.roll] {
            let n = p.model.a.nrows();
            let mut m = DMatrix::zeros(n + 1, n + 1);
            m.view_mut((0, 0), (n, n)).copy_from(&(&p.model.a * 0.1));
            m.view_mut((0, n), (n, 1)).copy_from(&(&p.model.b * 0.1));
            let e = m.exp();
            let ad = e.view((0, 0), (n, n)).into_owned();
            let bd = e.view((0, n), (n, 1)).into_owned();
            let cl = ad - bd * &p.lqr.k;
            let rho = eigenvalues(&cl)
                .iter()
                .map(|z| z.norm())
                .fold(0.0, f64::max);
            assert!(rho < 1.0, "{preset}: spectral radius {rho}");
            assert!(p.lqr.residual < 1e-9);
        }
    }
}

fn accel(v: &Vehicle, setup: impl Fn(&mut State), fins: [f64; 4]) -> State {
    let mut x = State::zeros();
    x[IU] = v.design_speed_mps;
    setup(&mut x);
    for i in 0..4 {
        x[12 + i] = fins[i];
    }
    model::derivative(v, &x, &fins, &Vector3::zeros())
}

#[test]
fn restoring_and_fin_signs_of_the_nonlinear_model() {
    for (file, preset) in [
        ("paper-xrudder.toml", Some("paper-corrected")),
        ("remus100.toml", None),
    ] {
        let v = common::vehicle(file, preset);
        let base = accel(&v, |_| {}, [0.0; 4]);
        // Pitched nose up, the restoring moment pitches it back down.
        let up = accel(&v, |x| x[ITHETA] = 0.1, [0.0; 4]);
        assert!(up[IQ] < base[IQ], "{file}: pitch restoring sign");
        // Rolled to starboard, the restoring moment rolls it back.
        let rolled = accel(&v, |x| x[IPHI] = 0.1, [0.0; 4]);
        assert!(rolled[IP] < base[IP], "{file}: roll restoring sign");
        // Positive virtual stern plane: nose down. Positive virtual rudder: turn to port.
        let pinv = v.allocator().pseudo_inverse().to_owned();
        let fins = |c: [f64; 3]| {
            let f = pinv * nalgebra::Vector3::from(c);
            [f[0], f[1], f[2], f[3]]
        };
        let dive = accel(&v, |_| {}, fins([0.0, 0.1, 0.0]));
        assert!(dive[IQ] < base[IQ], "{file}: +delta_s must pitch nose down");
        let port = accel(&v, |_| {}, fins([0.1, 0.0, 0.0]));
        assert!(port[IR] < base[IR], "{file}: +delta_r must give N < 0");
        // A pure rudder gives (almost) no pitch acceleration and a pure stern plane no yaw:
        // what is left is fin drag acting through the surge-pitch mass coupling m z_g.
        let (q_dive, q_port) = ((dive[IQ] - base[IQ]).abs(), (port[IQ] - base[IQ]).abs());
        let (r_port, r_dive) = ((port[IR] - base[IR]).abs(), (dive[IR] - base[IR]).abs());
        assert!(
            q_port < 0.02 * q_dive,
            "{file}: rudder pitches {q_port} vs {q_dive}"
        );
        assert!(
            r_dive < 1e-9 * r_port.max(1.0),
            "{file}: stern plane yaws {r_dive}"
        );
    }
}
