//! The simulator's autopilot calls replayed through the C ABI (as `examples/c/replay.c` does
//! from `simulate --io-log`, here in-process): every fin command equal bit for bit, for every
//! controller, on paper-heading (perfect sensing) and fin-failure (a stuck fin declared at
//! 8 s, the fault detector fed the measured fins).

use std::path::PathBuf;

use xrudder::sim::controllers::{run_gains_observed, ControllerDesigns, ControllerKind};
use xrudder::sim::log::Log;
use xrudder::sim::runner::CallRecord;
use xrudder::sim::scenario::Scenario;
use xrudder_core::allocation::FinHealth;
use xrudder_ffi::*;

fn c_health(h: &FinHealth) -> XrFinHealth {
    match *h {
        FinHealth::Healthy => XrFinHealth {
            state: XR_FIN_HEALTHY,
            ..Default::default()
        },
        FinHealth::Stuck(a) => XrFinHealth {
            state: XR_FIN_STUCK,
            stuck_angle_rad: a,
            ..Default::default()
        },
        FinHealth::Floating => XrFinHealth {
            state: XR_FIN_FLOATING,
            ..Default::default()
        },
        FinHealth::Degraded(e) => XrFinHealth {
            state: XR_FIN_DEGRADED,
            effectiveness: e,
            ..Default::default()
        },
    }
}

/// (calls, calls whose fin commands differ in any bit, health changes declared).
fn replay(bytes: &[u8], code: u32, calls: &[CallRecord]) -> (usize, usize, usize) {
    let mut h = std::ptr::null_mut();
    assert_eq!(
        unsafe { xr_autopilot_create(bytes.as_ptr(), bytes.len(), code, &mut h) },
        XR_OK
    );
    let mut health = [FinHealth::Healthy; 4];
    let (mut differ, mut changes) = (0, 0);
    for c in calls {
        if c.health != health {
            let hs = c.health.map(|x| c_health(&x));
            assert_eq!(
                unsafe { xr_autopilot_set_fin_health(h, hs.as_ptr()) },
                XR_OK
            );
            health = c.health;
            changes += 1;
        }
        let m = &c.measurement;
        let input = XrInput {
            w_mps: m.vertical[0],
            q_radps: m.vertical[1],
            theta_rad: m.vertical[2],
            depth_m: m.vertical[3],
            v_mps: m.horizontal[0],
            r_radps: m.horizontal[1],
            psi_rad: m.horizontal[2],
            p_radps: m.roll[0],
            phi_rad: m.roll[1],
            depth_cmd_m: c.reference.depth_m,
            heading_cmd_rad: c.reference.heading_rad,
            north_m: 0.0,
            east_m: 0.0,
            speed_mps: f64::NAN,
            fins_measured_rad: c.fins_measured_rad,
            fins_measured_valid: 1,
        };
        let mut o = XrOutput::default();
        assert_eq!(unsafe { xr_autopilot_update(h, &input, &mut o) }, XR_OK);
        let same = o
            .fins_rad
            .iter()
            .zip(&c.fins_rad)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        differ += usize::from(!same);
        assert_eq!(
            o.status & XR_STATUS_MEASUREMENT_REJECTED != 0,
            c.measurement_rejected
        );
    }
    assert_eq!(unsafe { xr_autopilot_free(h) }, XR_OK);
    (calls.len(), differ, changes)
}

#[test]
fn the_simulators_fin_commands_come_back_bit_for_bit_through_the_c_abi() {
    for (file, expect_changes) in [("paper-heading.toml", 0), ("fin-failure.toml", 1)] {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../scenarios")
            .join(file);
        let mut scn = Scenario::from_file(&path, None).expect("loads");
        scn.timing.duration_s = 20.0;
        let d = ControllerDesigns::new(&scn, &ControllerKind::ALL);
        let (g, refused) = xrudder::sim::controllers::gain_set_all(&scn, &d).expect("LQR designs");
        assert!(refused.is_empty(), "{file}: {refused:?}");
        let bytes = xrudder::sim::gains::to_bytes(&g);
        for (code, kind) in ControllerKind::ALL.into_iter().enumerate() {
            // The simulator flies its own design (not the loaded bytes), as `simulate` does.
            let own = xrudder::sim::controllers::gain_set_of(&scn, d.get(kind).expect("designed"));
            let mut calls = Vec::new();
            run_gains_observed(&scn, &own, kind, &mut Log::new(), &mut |c| calls.push(*c))
                .expect("runs");
            let (n, differ, changes) = replay(&bytes, code as u32, &calls);
            // 20 s at T = 0.1 s: 201 calls (one per control step, the L1AC's hold is 1 here).
            assert!(n >= 200, "{file} {kind:?}: {n} calls");
            assert_eq!(differ, 0, "{file} {kind:?}: {differ} of {n} calls differ");
            assert_eq!(changes, expect_changes, "{file} {kind:?}");
        }
    }
}
