//! The autopilot bridge's latency over loopback: `cargo bench -p xrudder-mavlink --bench
//! latency [-- N]`. A Rust peer sends N state datagrams (setpoint, ATTITUDE,
//! LOCAL_POSITION_NED) to `xrudder autopilot`'s bridge (the LQR of paper-heading's gains)
//! and waits for each HIL_ACTUATOR_CONTROLS. Printed: the median and p99 of the in-bridge
//! latency (datagram received → command sent, timed by the bridge) and of the peer's round
//! trip (send → command received, both sockets' system calls and the scheduler included).

use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use xrudder::sim::controllers::{ControllerDesigns, ControllerKind};
use xrudder::sim::scenario::Scenario;
use xrudder_mavlink::autopilot::{AutopilotOptions, Controller};
use xrudder_mavlink::link::{Endpoint, Link};
use xrudder_mavlink::sil::setpoint_message;

fn quantiles(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    (q(0.5), q(0.99))
}

fn main() {
    let n: u64 = std::env::args()
        .skip(1)
        .find_map(|a| a.parse().ok())
        .unwrap_or(5000);
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scn = Scenario::from_file(&root.join("scenarios/paper-heading.toml"), None)
        .expect("paper-heading");
    let designs = ControllerDesigns::new(&scn, &[ControllerKind::Lqr]);
    let (gains, _) = xrudder::sim::controllers::gain_set_all(&scn, &designs).expect("gains");
    let flight = xrudder_core::flight::FlightController::new(&gains, ControllerKind::Lqr)
        .expect("controller");
    let ctrl = Controller {
        flight,
        fin_limit_rad: gains.allocation.fin_max_rad,
    };
    let mut bridge_link =
        Link::open(Endpoint::In("127.0.0.1:0".parse().unwrap()), 1, 1).expect("bind");
    let addr = bridge_link.local_addr().expect("addr");
    let bridge = std::thread::spawn(move || {
        let opt = AutopilotOptions {
            link_timeout_s: 5.0,
            duration_s: Some(120.0),
            max_calls: Some(n),
        };
        xrudder_mavlink::autopilot::run(ctrl, &mut bridge_link, &opt).expect("bridge")
    });
    let mut peer = Link::open(Endpoint::Out(addr), 2, 1).expect("peer");
    let mut rx = Vec::new();
    let mut rtt = Vec::with_capacity(n as usize);
    for k in 0..n {
        let t_ms = (100 * (k + 1)) as u32;
        let yaw = (0.001 * k as f32).sin();
        let msgs = [
            setpoint_message(t_ms, 5.0, 1.0),
            MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: t_ms,
                roll: 0.0,
                pitch: 0.01,
                yaw,
                rollspeed: 0.0,
                pitchspeed: 0.0,
                yawspeed: 0.01,
            }),
            MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: t_ms,
                x: 0.0,
                y: 0.0,
                z: 5.0,
                vx: 1.5,
                vy: 0.0,
                vz: 0.0,
            }),
        ];
        let t0 = Instant::now();
        peer.send(&msgs).expect("send");
        let deadline = t0 + Duration::from_secs(2);
        'wait: loop {
            if !peer.recv(deadline, &mut rx).expect("recv") {
                panic!("no command for t = {t_ms} ms within 2 s");
            }
            for (_, m) in rx.drain(..) {
                if let MavMessage::HIL_ACTUATOR_CONTROLS(a) = m {
                    if a.time_usec == u64::from(t_ms) * 1000 {
                        break 'wait;
                    }
                }
            }
        }
        rtt.push(t0.elapsed().as_secs_f64());
    }
    let summary = bridge.join().expect("bridge thread");
    let (bm, bp) = summary.latency_median_p99();
    let (rm, rp) = quantiles(rtt);
    println!("MAVLink autopilot bridge, loopback, {n} calls (LQR, paper-heading gains):");
    println!(
        "  in-bridge (datagram in -> command out): median {:.1} us, p99 {:.1} us",
        bm * 1e6,
        bp * 1e6
    );
    println!(
        "  peer round trip (send -> command received): median {:.1} us, p99 {:.1} us",
        rm * 1e6,
        rp * 1e6
    );
    println!("  bridge link: {}", summary.counts);
}
