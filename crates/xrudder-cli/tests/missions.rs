//! Runs that lose control and missions through the binary (issue 12): the "LOST CONTROL"
//! summary, exit 0 and exit 3 under `--strict`, `lost_control` and `envelope_violations` in
//! compare's metrics.json (checked against the log), and a mission that ends at its last
//! waypoint with its completion and cross-track figures (checked against the log).

mod common;

use std::path::{Path, PathBuf};

use common::workspace_root;

/// A temporary directory with a copy of `vehicles/` and a `scenarios/` holding one scenario,
/// removed on drop.
struct Sandbox {
    root: PathBuf,
}

impl Sandbox {
    fn new(tag: &str, scenario: &str) -> Sandbox {
        let root = common::temp_dir("xrudder-missions", tag);
        let ws = workspace_root();
        let vehicles = root.join("vehicles");
        std::fs::create_dir_all(&vehicles).unwrap();
        for entry in std::fs::read_dir(ws.join("vehicles")).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                std::fs::copy(&p, vehicles.join(p.file_name().unwrap())).unwrap();
            }
        }
        std::fs::create_dir_all(root.join("scenarios")).unwrap();
        std::fs::write(root.join("scenarios/case.toml"), scenario).unwrap();
        Sandbox { root }
    }

    fn scenario(&self) -> String {
        self.root.join("scenarios/case.toml").display().to_string()
    }

    fn out(&self, name: &str) -> PathBuf {
        self.root.join(name)
    }
}

impl Drop for Sandbox {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

/// The columns of a log, by name.
struct Log {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Log {
    fn read(path: &Path) -> Log {
        let text = std::fs::read_to_string(path).expect("read log");
        let mut lines = text.lines();
        let header = lines
            .next()
            .unwrap()
            .split(',')
            .map(str::to_string)
            .collect();
        let rows = lines
            .map(|l| l.split(',').map(str::to_string).collect())
            .collect();
        Log { header, rows }
    }

    fn col(&self, name: &str) -> Vec<f64> {
        let i = self
            .header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[i].parse().unwrap()).collect()
    }
}

/// REMUS 100 asked for an unshaped 30 m dive and a 180 deg turn at once: the step in depth
/// pitches it nose down past the envelope's 30 deg (it reaches 39.4 deg).
const LOSES_CONTROL: &str = r#"
name = "remus-lost"
description = "REMUS 100: unshaped 10 -> 40 m and 0 -> 180 deg at once"
vehicle = "../vehicles/remus100.toml"
duration_s = 20.0
plant_dt_s = 0.01
control_dt_s = 0.1

[initial]
depth_m = 10.0
heading_deg = 0.0

[guidance]
shaping = false

[[commands]]
time_s = 0.0
depth_m = 10.0
heading_deg = 0.0

[[commands]]
time_s = 5.0
depth_m = 40.0
heading_deg = 180.0
"#;

/// REMUS 100's envelope pitch limit (vehicles/remus100.toml), deg.
const REMUS_PITCH_MAX_DEG: f64 = 30.0;

#[test]
fn a_run_that_leaves_the_envelope_is_reported_and_strict_exits_3() {
    let sb = Sandbox::new("lost", LOSES_CONTROL);
    let s = sb.scenario();
    let out = sb.out("sim");
    let (code, stdout, stderr) = common::run_text(["simulate", &s, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(
        stdout.contains("LOST CONTROL: the vehicle left its envelope")
            && stdout.contains("pitch beyond the envelope"),
        "{stdout}"
    );
    // The log shows it: the pitch passes the limit (measured: 39.4 deg at most).
    let log = Log::read(&out.join("lqr.csv"));
    let pitch_max = log
        .col("pitch_deg")
        .iter()
        .fold(0.0f64, |m, p| m.max(p.abs()));
    assert!(
        pitch_max > REMUS_PITCH_MAX_DEG + 5.0,
        "max |pitch| {pitch_max} deg"
    );

    let (code, stdout, stderr) =
        common::run_text(["--strict", "simulate", &s, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 3, "{stdout}\n{stderr}");
    assert!(stdout.contains("LOST CONTROL"), "{stdout}");
    assert!(stderr.contains("lost control"), "{stderr}");
}

#[test]
fn compare_records_the_loss_of_control_in_metrics_json() {
    let sb = Sandbox::new("lost-compare", LOSES_CONTROL);
    let s = sb.scenario();
    let out = sb.out("cmp");
    let args = [
        "compare",
        &s,
        "--controllers",
        "lqr",
        "--out",
        out.to_str().unwrap(),
    ];
    let (code, stdout, stderr) = common::run_text(args);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(
        stdout.contains("LOST CONTROL lqr: pitch beyond the envelope"),
        "{stdout}"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let lqr = &m["lqr"];
    assert_eq!(lqr["lost_control"], true, "{lqr}");
    let events = lqr["envelope_violations"].as_array().expect("a list");
    assert!(!events.is_empty(), "{lqr}");
    let first = &events[0];
    assert_eq!(first["reason"], "pitch beyond the envelope", "{first}");
    let t_event = first["time_s"].as_f64().unwrap();
    // The event's time is that of the first logged step past the limit (measured 9.6 s), and
    // the log's envelope flags are raised there.
    let log = Log::read(&out.join("lqr.csv"));
    let (t, pitch, flags) = (
        log.col("time_s"),
        log.col("pitch_deg"),
        log.col("envelope_flags"),
    );
    let k = pitch
        .iter()
        .position(|p| p.abs() > REMUS_PITCH_MAX_DEG)
        .expect("the log passes the pitch limit");
    assert!(
        (t[k] - t_event).abs() < 1e-9,
        "log {} s, event {t_event} s",
        t[k]
    );
    assert!(flags[k] != 0.0 && flags[..k].iter().all(|f| *f == 0.0));
    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    assert!(csv.contains(",true,"), "{csv}");

    let (code, _, stderr) = common::run_text(["--strict"].into_iter().chain(args));
    assert_eq!(code, 3, "{stderr}");
}

/// The paper vehicle on two legs, 60 m north then 40 m east, in a 0.2 m/s current to the east.
const TWO_LEGS: &str = r#"
name = "two-legs"
description = "Paper vehicle: 60 m north, then 40 m east, at 5 m, 0.2 m/s cross current"
vehicle = "../vehicles/paper-xrudder.toml"
preset = "paper-corrected"
duration_s = 300.0
plant_dt_s = 0.01
control_dt_s = 0.1

[initial]
depth_m = 5.0
heading_deg = 0.0

[guidance]
lookahead_m = 6.0
los_kappa = 0.5
acceptance_radius_m = 5.0

[[waypoints]]
north_m = 60.0
east_m = 0.0
depth_m = 5.0

[[waypoints]]
north_m = 60.0
east_m = 40.0
depth_m = 5.0

[environment]
current_speed_mps = 0.2
current_direction_deg = 90.0
"#;

#[test]
fn a_mission_ends_at_its_last_waypoint_with_its_figures() {
    let sb = Sandbox::new("mission", TWO_LEGS);
    let s = sb.scenario();
    let out = sb.out("sim");
    let (code, stdout, stderr) = common::run_text(["simulate", &s, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(
        stdout.contains("mission:             complete at t ="),
        "{stdout}"
    );
    assert!(stdout.contains("cross-track error:"), "{stdout}");
    assert!(!stdout.contains("LOST CONTROL"), "{stdout}");
    // The log ends at the last waypoint (measured: t = 60.3 s, 4.84 m from it, inside its 5 m
    // acceptance circle), long before the 300 s duration.
    let log = Log::read(&out.join("lqr.csv"));
    let (t, n, e) = (log.col("time_s"), log.col("x_m"), log.col("y_m"));
    let last = t.len() - 1;
    assert!(t[last] < 150.0, "the log runs to {} s", t[last]);
    let dist = (n[last] - 60.0).hypot(e[last] - 40.0);
    assert!(dist <= 5.0 + 1e-9, "ends {dist} m from the last waypoint");
    assert_eq!(log.col("waypoint")[last], 2.0);

    let out = sb.out("cmp");
    let (code, stdout, stderr) = common::run_text([
        "compare",
        &s,
        "--controllers",
        "lqr",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let lqr = &m["lqr"];
    assert_eq!(lqr["mission_complete"], true, "{lqr}");
    assert_eq!(lqr["lost_control"], false, "{lqr}");
    assert_eq!(lqr["envelope_violations"].as_array().map(Vec::len), Some(0));
    let log = Log::read(&out.join("lqr.csv"));
    let t = log.col("time_s");
    let mission_time = lqr["mission_time_s"].as_f64().unwrap();
    assert!(
        (mission_time - t[t.len() - 1]).abs() < 1e-9,
        "{mission_time}"
    );
    // The cross-track figures against the log's own column (measured: rms 1.059 m, max
    // 4.907 m, the largest settled offset of a leg 0.358 m).
    let ye = log.col("cross_track_m");
    let max = ye.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    let rms = (ye.iter().map(|y| y * y).sum::<f64>() / ye.len() as f64).sqrt();
    let got_max = lqr["cross_track_max_m"].as_f64().unwrap();
    let got_rms = lqr["cross_track_rms_m"].as_f64().unwrap();
    let leg = lqr["cross_track_leg_offset_max_m"].as_f64().unwrap();
    assert!((got_max - max).abs() < 1e-9, "max {got_max} vs log {max}");
    assert!(
        (got_rms - rms).abs() < 0.005 * rms,
        "rms {got_rms} vs log {rms}"
    );
    assert!(
        leg > 0.0 && leg < 1.0 && leg <= got_max,
        "leg offset {leg} m"
    );
}
