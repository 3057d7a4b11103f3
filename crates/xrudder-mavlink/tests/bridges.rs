//! The decoder's checks, the frames' conventions, and the two bridges flying each other
//! over loopback (xrudder autopilot as the external autopilot of xrudder sil).

use mavlink::dialects::common::*;
use mavlink::MavHeader;
use xrudder::sim::controllers::{simulate, ControllerDesigns, ControllerKind};
use xrudder::sim::log::Log;
use xrudder::sim::scenario::Scenario;
use xrudder_mavlink::autopilot::{AutopilotOptions, Controller};
use xrudder_mavlink::link::{encode, Counts, Decoder, Endpoint, Link};
use xrudder_mavlink::sil::{self, SilOptions};

fn frame(seq: u8) -> Vec<u8> {
    let mut v = Vec::new();
    let h = MavHeader {
        system_id: 7,
        component_id: 3,
        sequence: seq,
    };
    let m = MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: 1234,
        roll: 0.1,
        pitch: -0.2,
        yaw: 0.3,
        rollspeed: 0.0,
        pitchspeed: 0.0,
        yawspeed: 0.01,
    });
    encode(&mut v, h, &m);
    v
}

fn decode(d: &mut Decoder, bytes: &[u8]) -> (Counts, usize) {
    let mut c = Counts::default();
    let mut out = Vec::new();
    d.decode(bytes, &mut c, &mut out);
    (c, out.len())
}

#[test]
fn a_valid_frame_decodes_and_every_truncation_is_counted() {
    let f = frame(0);
    let (c, n) = decode(&mut Decoder::new(), &f);
    assert_eq!((n, c.frames, c.dropped()), (1, 1, 0));
    for cut in 1..f.len() {
        let (c, n) = decode(&mut Decoder::new(), &f[..cut]);
        assert_eq!(n, 0, "cut at {cut}");
        assert_eq!(c.truncated, 1, "cut at {cut}");
    }
}

#[test]
fn every_flipped_byte_is_refused_and_counted() {
    let f = frame(0);
    for i in 0..f.len() {
        for bit in [0x01u8, 0x80] {
            let mut g = f.clone();
            g[i] ^= bit;
            let (c, n) = decode(&mut Decoder::new(), &g);
            // A flip in the length byte can still frame a shorter message whose CRC then
            // fails; nothing corrupted gets through.
            assert_eq!(n, 0, "byte {i} bit {bit:#x}");
            assert!(c.dropped() + c.junk_bytes > 0, "byte {i}: not counted");
        }
    }
}

#[test]
fn sequence_repeats_and_reversals_are_dropped_gaps_counted() {
    let mut d = Decoder::new();
    assert_eq!(decode(&mut d, &frame(10)).1, 1);
    let (c, n) = decode(&mut d, &frame(10));
    assert_eq!((n, c.out_of_order), (0, 1));
    let (c, n) = decode(&mut d, &frame(5));
    assert_eq!((n, c.out_of_order), (0, 1));
    let (c, n) = decode(&mut d, &frame(13));
    assert_eq!((n, c.sequence_gaps), (1, 2));
    // Wrapping past 255 is in order.
    let mut d = Decoder::new();
    decode(&mut d, &frame(255));
    assert_eq!(decode(&mut d, &frame(0)).1, 1);
}

#[test]
fn random_bytes_never_panic_and_are_counted() {
    // A seeded xorshift stream: 2,000 datagrams of up to 300 bytes, some with a valid frame
    // spliced in.
    let mut s = 0x9E37_79B9_7F4A_7C15u64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let mut d = Decoder::new();
    let mut valid = 0;
    let mut got = 0;
    for k in 0..2000u32 {
        let n = (next() % 300) as usize;
        let mut data: Vec<u8> = (0..n).map(|_| next() as u8).collect();
        if k % 4 == 0 {
            let at = if n == 0 { 0 } else { (next() as usize) % n };
            let f = frame((k / 4) as u8);
            data.splice(at..at, f);
            valid += 1;
        }
        let (c, m) = decode(&mut d, &data);
        got += m;
        assert!(c.junk_bytes + c.dropped() + c.frames > 0 || data.is_empty());
    }
    // Random bytes before a spliced frame can swallow it (a false start byte whose length
    // runs past it, or the end of the datagram): most still get through.
    assert!(got <= valid + 5 && got * 2 >= valid, "{got} of {valid}");
}

#[test]
fn endpoints_parse_and_bad_ones_are_refused() {
    assert!(matches!(
        Endpoint::parse("udpin:127.0.0.1:14560"),
        Ok(Endpoint::In(_))
    ));
    assert!(matches!(
        Endpoint::parse("udpout:127.0.0.1:14560"),
        Ok(Endpoint::Out(_))
    ));
    for bad in [
        "tcp:127.0.0.1:1",
        "udpin:127.0.0.1",
        "udpin",
        "udpout:",
        "x:y:z",
    ] {
        assert!(Endpoint::parse(bad).is_err(), "{bad}");
    }
}

#[test]
fn the_quaternion_and_the_rotation_are_the_models() {
    let (phi, theta, psi) = (0.3, -0.2, 2.5);
    let q = sil::quaternion(phi, theta, psi);
    let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
    // The rotation matrix of the quaternion (body to NED).
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let m = xrudder::vehicle::model::ned_from_body(phi, theta, psi);
    let a = xrudder_mavlink::autopilot::ned_from_body(phi, theta, psi);
    let mut worst = 0.0f64;
    for i in 0..3 {
        for j in 0..3 {
            worst = worst.max((r[i][j] - m[(i, j)]).abs());
            worst = worst.max((a[(i, j)] - m[(i, j)]).abs());
        }
    }
    eprintln!("largest rotation difference {worst:e}");
    // Measured: 1.1e-16 (one rounding).
    assert!(worst < 2e-15, "{worst}");
}

fn controller(scn: &Scenario) -> Controller {
    let designs = ControllerDesigns::new(scn, &[ControllerKind::Lqr]);
    let (gains, _) = xrudder::sim::controllers::gain_set_all(scn, &designs).expect("gains");
    Controller {
        flight: xrudder_core::flight::FlightController::new(&gains, ControllerKind::Lqr)
            .expect("controller"),
        fin_limit_rad: gains.allocation.fin_max_rad,
    }
}

#[test]
fn xrudder_autopilot_flies_xrudder_sil_like_the_simulator() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scn = Scenario::from_file(&root.join("scenarios/paper-heading.toml"), None).unwrap();
    let ctrl = controller(&scn);
    let mut sil_link = Link::open(Endpoint::In("127.0.0.1:0".parse().unwrap()), 1, 1).unwrap();
    let addr = sil_link.local_addr().unwrap();
    let ap = std::thread::spawn(move || {
        let mut link = Link::open(Endpoint::Out(addr), 1, 1).unwrap();
        let opt = AutopilotOptions {
            link_timeout_s: 5.0,
            duration_s: Some(60.0),
            max_calls: Some(601),
        };
        xrudder_mavlink::autopilot::run(ctrl, &mut link, &opt).unwrap()
    });
    let mut log = Log::new();
    let summary = sil::run(&scn, &mut sil_link, &mut log, &SilOptions::default()).unwrap();
    let ap = ap.join().unwrap();
    assert_eq!(summary.steps, 601);
    assert_eq!(ap.calls, 601);
    assert_eq!(summary.counts.dropped(), 0);
    assert_eq!(ap.counts.dropped(), 0);
    // Against the simulator's own LQR run: the bridge's autopilot sees f32 states, the
    // simulator's f64 ones. Measured: 2.5e-6 deg and 1.8e-7 m at most over the run.
    let sim = simulate(&scn, ControllerKind::Lqr).unwrap();
    let (a, b) = (log.series(), sim.log.series());
    assert_eq!(a.time_s(), b.time_s());
    let dh = a
        .heading_deg()
        .iter()
        .zip(b.heading_deg())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let dz = a
        .depth_m()
        .iter()
        .zip(b.depth_m())
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    eprintln!("largest differences: heading {dh:e} deg, depth {dz:e} m");
    assert!(dh < 5e-5 && dz < 3e-6, "heading {dh} deg, depth {dz} m");
}

#[test]
fn a_sil_without_a_peer_times_out() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scn = Scenario::from_file(&root.join("scenarios/paper-heading.toml"), None).unwrap();
    let mut link = Link::open(Endpoint::In("127.0.0.1:0".parse().unwrap()), 1, 1).unwrap();
    let t0 = std::time::Instant::now();
    let opt = SilOptions {
        timeout_s: 0.3,
        ..SilOptions::default()
    };
    let r = sil::run(&scn, &mut link, &mut Log::new(), &opt);
    assert!(matches!(r, Err(sil::SilError::Timeout(_))));
    let dt = t0.elapsed().as_secs_f64();
    assert!((0.3..5.0).contains(&dt), "{dt} s");
}

/// Rewrite the CRC of a MAVLink 2 frame after its payload was changed (so it passes the
/// decoder and reaches the bridge's logic).
fn reseal(f: &mut [u8]) {
    let len = f[1] as usize;
    let id = u32::from_le_bytes([f[7], f[8], f[9], 0]);
    let end = 10 + len;
    let crc = mavlink::calculate_crc(&f[1..end], <MavMessage as mavlink::Message>::extra_crc(id));
    f[end..end + 2].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn mutated_and_resealed_state_messages_never_break_the_autopilot_bridge() {
    // The MAVLink input's mutation stream: valid state, position and setpoint frames whose
    // payload bytes are overwritten at random (NaN, infinities, absurd values, wrong enums)
    // and resealed, so that they reach the bridge and the core. Oracles: no panic, every
    // answer's controls finite and within ±1, the core rejecting what it must.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scn = Scenario::from_file(&root.join("scenarios/paper-heading.toml"), None).unwrap();
    let mut bridge = xrudder_mavlink::autopilot::Bridge::new(controller(&scn));
    let mut dec = Decoder::new();
    let mut counts = Counts::default();
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let (mut calls, mut rejected) = (0u32, 0u32);
    let mut seq = 0u8;
    for k in 0..6000u32 {
        let t_ms = 100 * (k + 1);
        let msgs = [
            sil::setpoint_message(t_ms, 5.0, 1.0),
            MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: t_ms,
                roll: 0.01,
                pitch: 0.02,
                yaw: 0.5,
                rollspeed: 0.0,
                pitchspeed: 0.0,
                yawspeed: 0.01,
            }),
            MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: t_ms,
                x: 1.0,
                y: 2.0,
                z: 5.0,
                vx: 1.5,
                vy: 0.0,
                vz: 0.0,
            }),
        ];
        let mut data = Vec::new();
        for m in &msgs {
            let mut f = Vec::new();
            let h = MavHeader {
                system_id: 2,
                component_id: 1,
                sequence: seq,
            };
            seq = seq.wrapping_add(1);
            encode(&mut f, h, m);
            // Mutate one in two frames: 1 to 4 payload bytes (the time stamps included).
            if next() % 2 == 0 {
                let len = f[1] as usize;
                for _ in 0..1 + next() % 4 {
                    let i = 10 + (next() as usize) % len;
                    f[i] = match next() % 4 {
                        0 => 0xFF, // with neighbours: NaN and huge values
                        1 => 0x7F,
                        2 => 0x80,
                        _ => next() as u8,
                    };
                }
                reseal(&mut f);
            }
            data.extend_from_slice(&f);
        }
        let mut out = Vec::new();
        dec.decode(&data, &mut counts, &mut out);
        for (_, m) in &out {
            if let Some((_, _, o)) = bridge.take(m, &mut counts) {
                calls += 1;
                rejected += u32::from(o.status.measurement_rejected);
                let c = xrudder_mavlink::autopilot::controls(&o.fins_rad, bridge.fin_limit_rad());
                assert!(
                    c.iter().all(|v| v.is_finite() && v.abs() <= 1.0),
                    "step {k}: {c:?}"
                );
                assert!(o.fins_rad.iter().all(|f| f.is_finite()), "step {k}");
            }
        }
    }
    eprintln!("{calls} calls, {rejected} rejected; {counts}");
    // Measured (this seed): 3,095 calls, 524 rejected by the core's limits, 296 setpoints
    // refused, 126 payloads that do not parse, 2,888 stale (a mutated time stamp far ahead
    // makes the pairs after it old until the stream passes it).
    assert!(
        calls > 1000 && rejected > 0,
        "{calls} calls, {rejected} rejected"
    );
}
