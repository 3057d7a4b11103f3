//! The two bridges flying each other over RustDDS on loopback: `autopilot` as the ROS 2
//! controller of `sil`, against the simulator's own LQR run of the same scenario.

use std::net::{IpAddr, Ipv4Addr};

use xrudder::sim::controllers::{simulate, ControllerDesigns, ControllerKind};
use xrudder::sim::log::Log;
use xrudder::sim::scenario::Scenario;
use xrudder_ros2::autopilot::{AutopilotOptions, AutopilotTopics};
use xrudder_ros2::node::Node;
use xrudder_ros2::sil::{self, SilOptions, SilTopics};

const LOOPBACK: [IpAddr; 1] = [IpAddr::V4(Ipv4Addr::LOCALHOST)];

fn scenario() -> Scenario {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    Scenario::from_file(&root.join("scenarios/paper-heading.toml"), None).unwrap()
}

#[test]
fn xrudder_autopilot_flies_xrudder_sil_like_the_simulator() {
    let scn = scenario();
    let designs = ControllerDesigns::new(&scn, &[ControllerKind::Lqr]);
    let (gains, _) = xrudder::sim::controllers::gain_set_all(&scn, &designs).expect("gains");
    let flight =
        xrudder_core::flight::FlightController::new(&gains, ControllerKind::Lqr).expect("lqr");
    let ap = std::thread::spawn(move || {
        let node = Node::new(45, "/pair", &LOOPBACK).unwrap();
        let mut topics = AutopilotTopics::new(&node).unwrap();
        let opt = AutopilotOptions {
            duration_s: Some(60.0),
            max_calls: Some(601),
            ..AutopilotOptions::default()
        };
        xrudder_ros2::autopilot::run(flight, &mut topics, &opt).unwrap()
    });
    let node = Node::new(45, "/pair", &LOOPBACK).unwrap();
    let mut topics = SilTopics::new(&node).unwrap();
    let mut log = Log::new();
    let summary = sil::run(&scn, &mut topics, &mut log, &SilOptions::default()).unwrap();
    let ap = ap.join().unwrap();
    eprintln!("{summary}{ap}");
    assert_eq!(summary.steps, 601);
    assert_eq!(ap.calls, 601);
    assert_eq!(summary.counts.malformed + summary.counts.rejected, 0);
    assert_eq!(ap.counts.malformed + ap.counts.rejected, 0);
    // Against the simulator's own LQR run: the autopilot sees the f64 state through the
    // ENU/FLU conversion and back (a rounding or two per quantity). Measured: 1.4e-14 deg of
    // heading and 0 m of depth at most over the run.
    let sim = simulate(&scn, ControllerKind::Lqr).unwrap();
    let (a, b) = (log.series(), sim.log.series());
    assert_eq!(a.time_s(), b.time_s());
    let worst = |x: &[f64], y: &[f64]| {
        x.iter()
            .zip(y)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()))
    };
    let dh = worst(a.heading_deg(), b.heading_deg());
    let dz = worst(a.depth_m(), b.depth_m());
    eprintln!("largest differences: heading {dh:e} deg, depth {dz:e} m");
    assert!(dh < 3e-13 && dz < 1e-12, "heading {dh} deg, depth {dz} m");
}

#[test]
fn a_sil_without_a_peer_times_out() {
    let scn = scenario();
    let node = Node::new(46, "", &LOOPBACK).unwrap();
    let mut topics = SilTopics::new(&node).unwrap();
    let t0 = std::time::Instant::now();
    let opt = SilOptions {
        timeout_s: 0.3,
        ..SilOptions::default()
    };
    let r = sil::run(&scn, &mut topics, &mut Log::new(), &opt);
    assert!(matches!(r, Err(sil::SilError::Timeout(_))));
    let dt = t0.elapsed().as_secs_f64();
    assert!((0.3..5.0).contains(&dt), "{dt} s");
}
