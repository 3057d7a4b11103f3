//! The autopilot's defaults (reference shaping, the sampled LQR, balanced saturation) fly
//! large manoeuvres within the envelope on both shipped vehicles: a representative subset of
//! the classes of docs/guidance.md § 7 (the full set is 84 runs, measured in release), at the
//! longer controller period T = 0.2 s, with the paper's three controllers and the PID and SMC
//! baselines (which complete every class on both vehicles at 0.1 and 0.2 s:
//! docs/controllers.md § 5, `cargo run --release -p xrudder --example baselines -- classes`).

mod common;

use xrudder::sim::controllers::{simulate, ControllerKind};
use xrudder::sim::scenario::Scenario;

/// A scenario file for `vehicle` (from `depth0` m, heading 0) with these commands, at T = 0.2 s.
fn scenario(tag: &str, vehicle: &str, depth0: f64, commands: &str, duration_s: f64) -> Scenario {
    let v = common::repo().join("vehicles").join(vehicle);
    let text = format!(
        "name = \"{tag}\"\nvehicle = \"{}\"\nduration_s = {duration_s}\nplant_dt_s = 0.01\ncontrol_dt_s = 0.2\n\n[initial]\ndepth_m = {depth0}\nheading_deg = 0.0\n\n[[commands]]\ntime_s = 0.0\ndepth_m = {depth0}\nheading_deg = 0.0\n{commands}",
        v.display()
    );
    let dir = std::env::temp_dir().join(format!("xrudder-classes-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    let scn = Scenario::from_file(&p, None).unwrap_or_else(|e| panic!("{tag}: {e}"));
    std::fs::remove_dir_all(&dir).ok();
    scn
}

/// Mean |error| over the last 10 s of the run, against the final command (heading wrapped).
fn final_errors(r: &xrudder::sim::runner::Run) -> (f64, f64) {
    let s = r.log.series();
    let (t, h, hc, d, dc) = (
        s.time_s(),
        s.heading_deg(),
        s.heading_cmd_deg(),
        s.depth_m(),
        s.depth_cmd_m(),
    );
    let t_end = *t.last().unwrap();
    let (mut eh, mut ed, mut n) = (0.0, 0.0, 0.0);
    for i in 0..t.len() {
        if t[i] >= t_end - 10.0 {
            let e = (h[i] - hc[i] + 180.0).rem_euclid(360.0) - 180.0;
            eh += e.abs();
            ed += (d[i] - dc[i]).abs();
            n += 1.0;
        }
    }
    (eh / n, ed / n)
}

#[test]
fn large_turns_and_dives_stay_in_the_envelope_at_the_longer_period() {
    let cases = [
        (
            "paper-h180",
            "paper-xrudder.toml",
            5.0,
            "\n[[commands]]\ntime_s = 5.0\nheading_deg = 180.0\n",
            150.0,
        ),
        (
            "remus-combo",
            "remus100.toml",
            10.0,
            "\n[[commands]]\ntime_s = 5.0\ndepth_m = 20.0\nheading_deg = 90.0\n",
            150.0,
        ),
        (
            "remus-m135-dive20",
            "remus100.toml",
            10.0,
            "\n[[commands]]\ntime_s = 5.0\ndepth_m = 30.0\n\n[[commands]]\ntime_s = 100.0\nheading_deg = -135.0\n",
            220.0,
        ),
    ];
    for (tag, vehicle, depth0, commands, duration) in cases {
        let scn = scenario(tag, vehicle, depth0, commands, duration);
        for kind in [
            ControllerKind::Lqr,
            ControllerKind::L1ac,
            ControllerKind::Mrac,
            ControllerKind::Pid,
            ControllerKind::Smc,
        ] {
            let r = simulate(&scn, kind).unwrap();
            let s = &r.summary;
            let who = format!("{tag} {}", kind.name());
            assert!(!s.status.failed(), "{who}: {}", s.status);
            assert!(
                !s.lost_control,
                "{who}: {:?}",
                s.envelope_violations.first()
            );
            // Measured in release over the classes (docs/guidance.md § 7): |pitch| at most
            // 24.3°, |roll| 7.2°, final errors 0.22° and 0.002 m; the bounds are the
            // envelope's 30° and 1° / 0.1 m. None has degraded tracking.
            assert!(
                s.max_pitch_deg < 30.0 && s.max_roll_deg < 30.0,
                "{who}: {s:?}"
            );
            assert!(
                !s.tracking_degraded,
                "{who}: {:?}",
                s.tracking_events.first()
            );
            let (eh, ed) = final_errors(&r);
            assert!(eh < 1.0 && ed < 0.1, "{who}: final errors {eh} deg, {ed} m");
        }
    }
}
