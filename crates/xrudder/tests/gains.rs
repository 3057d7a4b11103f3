//! Exported gains: the binary round trip is exact, a vehicle-side `FlightController` built
//! from the loaded bytes replays the simulator's autopilot bit for bit (every controller,
//! with sensing, a declared fin failure and the fault detector), and every truncation and
//! flipped byte of a real export is refused.

mod common;

use xrudder::sim::controllers::{run_gains_observed, ControllerDesigns, ControllerKind};
use xrudder::sim::gains;
use xrudder::sim::log::Log;
use xrudder::sim::runner::CallRecord;
use xrudder_core::allocation::FinHealth;
use xrudder_core::flight::{FlightController, FlightInput};
use xrudder_core::gains::{GainSet, LoadError};

fn export(file: &str) -> (xrudder::sim::scenario::Scenario, GainSet, Vec<u8>) {
    let scn = common::scenario(file, None);
    let designs = ControllerDesigns::new(&scn, &ControllerKind::ALL);
    let (g, refused) =
        xrudder::sim::controllers::gain_set_all(&scn, &designs).expect("the LQR designs");
    assert!(refused.is_empty(), "{file}: refused {refused:?}");
    let bytes = gains::to_bytes(&g);
    (scn, g, bytes)
}

/// Replay the calls through a FlightController on the loaded gains; the number of calls
/// whose fin commands differ in any bit.
fn replay(loaded: &GainSet, kind: ControllerKind, calls: &[CallRecord]) -> usize {
    let mut f = FlightController::new(loaded, kind).expect("builds");
    let mut health = [FinHealth::Healthy; 4];
    let mut differ = 0;
    for c in calls {
        if c.health != health {
            f.set_fin_health(c.health);
            health = c.health;
        }
        let out = f.update(&FlightInput {
            measurement: c.measurement,
            reference: c.reference,
            north_m: 0.0,
            east_m: 0.0,
            speed_mps: f64::NAN,
            fins_measured_rad: Some(c.fins_measured_rad),
        });
        let same = out
            .fins_rad
            .iter()
            .zip(&c.fins_rad)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        differ += usize::from(!same);
        assert_eq!(out.status.measurement_rejected, c.measurement_rejected);
    }
    differ
}

#[test]
fn the_loaded_gains_fly_the_simulators_autopilot_bit_for_bit() {
    // paper-heading: perfect sensing; fin-failure: a stuck fin declared at 8 s and the fault
    // detector; lake-heading: sensors, Kalman filters and a current.
    for file in [
        "paper-heading.toml",
        "fin-failure.toml",
        "lake-heading.toml",
    ] {
        let (mut scn, g, bytes) = export(file);
        scn.timing.duration_s = 20.0;
        let loaded = GainSet::from_bytes(&bytes).expect("loads");
        assert_eq!(loaded, g, "{file}: the round trip is exact");
        for kind in ControllerKind::ALL {
            let mut calls = Vec::new();
            let mut log = Log::new();
            run_gains_observed(&scn, &loaded, kind, &mut log, &mut |c| calls.push(*c))
                .expect("runs");
            assert!(
                calls.len() >= 200,
                "{file} {}: {} calls",
                kind.name(),
                calls.len()
            );
            assert_eq!(
                replay(&loaded, kind, &calls),
                0,
                "{file} {}: fin commands differ",
                kind.name()
            );
        }
    }
}

#[test]
fn every_truncation_and_a_flipped_byte_of_a_real_export_are_refused() {
    let (_, _, bytes) = export("paper-heading.toml");
    for n in 0..bytes.len() {
        let e = GainSet::from_bytes(&bytes[..n]).expect_err("truncated");
        assert!(matches!(e, LoadError::Length), "truncated to {n}: {e:?}");
    }
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 0x10;
        let e = GainSet::from_bytes(&b).expect_err("flipped");
        assert!(
            matches!(
                e,
                LoadError::Magic | LoadError::Length | LoadError::Checksum
            ),
            "byte {i}: {e:?}"
        );
    }
}

#[test]
fn the_json_twin_names_every_controller_and_the_binarys_checksum() {
    let (_, g, bytes) = export("paper-heading.toml");
    let j = gains::to_json(&g);
    let crc = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into().unwrap());
    assert_eq!(j["crc32"], format!("{crc:08x}"));
    assert_eq!(j["controllers"].as_array().unwrap().len(), 5);
    // A value read back from the twin is the designed one (serde_json prints shortest
    // round-trip digits).
    let k = &j["gains"]["lqr_vertical"]["k"];
    for (i, v) in k.as_array().unwrap().iter().enumerate() {
        assert_eq!(v.as_f64().unwrap().to_bits(), g.lqr_vertical.k[i].to_bits());
    }
    assert_eq!(
        j["gains"]["l1"]["vertical"]["hold"],
        g.l1.unwrap().vertical.hold
    );
    // The L1 filter realisation is in it (6 × 6 state matrix, as rows).
    assert_eq!(
        j["gains"]["l1"]["vertical"]["filter"]["a"]
            .as_array()
            .unwrap()
            .len(),
        6
    );
}
