//! The measurements of docs/controllers.md, regenerated:
//!
//! ```sh
//! cargo run --release -p xrudder --example baselines -- scenarios   # the five controllers
//! cargo run --release -p xrudder --example baselines -- classes     # the manoeuvre classes
//! ```
//!
//! `scenarios` flies every shipped scenario with LQR, L1AC, MRAC, PID and SMC and prints a
//! markdown table of their metrics (`docs/metrics.md`); `classes` flies PID and SMC (or the
//! controllers named after it) through the manoeuvre classes of docs/guidance.md § 7 on both
//! shipped vehicles at T = 0.2 s and prints, per run, whether it completes within the
//! criteria of `crates/xrudder/tests/manoeuvre_classes.rs` and why not.

use std::path::{Path, PathBuf};

use xrudder::evaluate::metrics::metrics;
use xrudder::sim::controllers::{run_design, ControllerDesigns, ControllerKind};
use xrudder::sim::scenario::Scenario;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn kinds(args: &[String], default: &[ControllerKind]) -> Vec<ControllerKind> {
    if args.is_empty() {
        return default.to_vec();
    }
    args.iter()
        .map(|a| match a.as_str() {
            "lqr" => ControllerKind::Lqr,
            "l1ac" => ControllerKind::L1ac,
            "mrac" => ControllerKind::Mrac,
            "pid" => ControllerKind::Pid,
            "smc" => ControllerKind::Smc,
            other => panic!("unknown controller {other}"),
        })
        .collect()
}

fn fmt(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

fn scenarios(ks: &[ControllerKind]) {
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo().join("scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    println!("| scenario | controller | heading steady error (°) | heading overshoot (°) | heading settling (s) | depth steady error (m) | depth overshoot (m) | depth settling (s) | rudder RMS (°) | rudder TV (°) | mean speed (m/s) | speed loss (%) | saturated (%) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for f in files {
        let scn = Scenario::from_file(&f, None).unwrap();
        let d = ControllerDesigns::new(&scn, ks);
        let u0 = scn.vehicle.design_speed_mps;
        for &k in ks {
            let name = scn.name.clone();
            let design = match d.get(k) {
                Ok(d) => d,
                Err(e) => {
                    println!("| {name} | {} | refused: {e} |||||||||", k.name());
                    continue;
                }
            };
            let run = run_design(&scn, design).unwrap();
            let fault = scn.faults.first().map(|f| f.time_s);
            let m = metrics(&run.log, fault);
            let status = if run.summary.status.failed() {
                format!(" ({})", run.summary.status)
            } else if run.summary.lost_control {
                " (lost control)".to_string()
            } else {
                String::new()
            };
            println!(
                "| {name} | {}{status} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                k.name(),
                fmt(m.heading_steady_error_deg, 2),
                fmt(m.heading_overshoot_deg, 2),
                fmt(m.heading_settling_s, 1),
                fmt(m.depth_steady_error_m, 3),
                fmt(m.depth_overshoot_m, 3),
                fmt(m.depth_settling_s, 1),
                fmt(m.rudder_rms_deg, 2),
                fmt(m.rudder_total_variation_deg, 0),
                fmt(m.mean_speed_mps, 3),
                fmt(100.0 * (1.0 - m.mean_speed_mps / u0), 1),
                fmt(100.0 * m.saturated_fraction, 1),
            );
        }
    }
}

/// A scenario file for `vehicle` (from `depth0` m, heading 0) with these commands.
fn class_scenario(
    tag: &str,
    vehicle: &str,
    depth0: f64,
    commands: &str,
    duration_s: f64,
    dt: f64,
) -> Scenario {
    let v = repo().join("vehicles").join(vehicle);
    let text = format!(
        "name = \"{tag}\"\nvehicle = \"{}\"\nduration_s = {duration_s}\nplant_dt_s = 0.01\ncontrol_dt_s = {dt}\n\n[initial]\ndepth_m = {depth0}\nheading_deg = 0.0\n\n[[commands]]\ntime_s = 0.0\ndepth_m = {depth0}\nheading_deg = 0.0\n{commands}",
        v.display()
    );
    let dir = std::env::temp_dir().join(format!("xrudder-baselines-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    let scn = Scenario::from_file(&p, None).unwrap_or_else(|e| panic!("{tag}: {e}"));
    std::fs::remove_dir_all(&dir).ok();
    scn
}

/// Mean |error| over the last 10 s against the final command (heading wrapped).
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
            eh += ((h[i] - hc[i] + 180.0).rem_euclid(360.0) - 180.0).abs();
            ed += (d[i] - dc[i]).abs();
            n += 1.0;
        }
    }
    (eh / n, ed / n)
}

fn cmd(t: f64, depth: Option<f64>, heading: Option<f64>) -> String {
    let mut s = format!("\n[[commands]]\ntime_s = {t}\n");
    if let Some(d) = depth {
        s.push_str(&format!("depth_m = {d}\n"));
    }
    if let Some(h) = heading {
        s.push_str(&format!("heading_deg = {h}\n"));
    }
    s
}

fn classes(ks: &[ControllerKind], dt: f64) {
    println!("| vehicle | class | controller | completes | final heading error (°) | final depth error (m) | max \\|pitch\\| (°) | max \\|roll\\| (°) | saturated (%) | why not |");
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for (vehicle, short, z0) in [
        ("paper-xrudder.toml", "paper", 5.0),
        ("remus100.toml", "REMUS", 10.0),
    ] {
        let cases: Vec<(&str, String, f64)> = vec![
            ("+90°", cmd(5.0, None, Some(90.0)), 150.0),
            ("180°", cmd(5.0, None, Some(180.0)), 150.0),
            ("−135°", cmd(5.0, None, Some(-135.0)), 150.0),
            ("+10 m", cmd(5.0, Some(z0 + 10.0), None), 150.0),
            ("+20 m", cmd(5.0, Some(z0 + 20.0), None), 200.0),
            (
                "+10 m and 90°",
                cmd(5.0, Some(z0 + 10.0), Some(90.0)),
                150.0,
            ),
            (
                "5-step sequence",
                [
                    cmd(5.0, Some(z0 + 5.0), None),
                    cmd(80.0, None, Some(120.0)),
                    cmd(160.0, Some(z0 + 20.0), Some(-60.0)),
                    cmd(260.0, None, Some(30.0)),
                    cmd(340.0, Some(z0 + 22.0), None),
                ]
                .concat(),
                420.0,
            ),
        ];
        for (class, commands, duration) in &cases {
            let tag: String = format!("{short}-{class}")
                .chars()
                .filter(|c| c.is_ascii_alphanumeric())
                .collect();
            let scn = class_scenario(&tag, vehicle, z0, commands, *duration, dt);
            let d = ControllerDesigns::new(&scn, ks);
            for &k in ks {
                let design = match d.get(k) {
                    Ok(d) => d,
                    Err(e) => {
                        println!(
                            "| {short} | {class} | {} | no | | | | | | design refused: {e} |",
                            k.name()
                        );
                        continue;
                    }
                };
                let r = run_design(&scn, design).unwrap();
                let s = &r.summary;
                let (eh, ed) = final_errors(&r);
                let mut why = Vec::new();
                if s.status.failed() {
                    why.push(format!("{}", s.status));
                }
                if s.lost_control {
                    why.push(format!(
                        "lost control: {}",
                        s.envelope_violations
                            .first()
                            .map(|e| format!("{e:?}"))
                            .unwrap_or_default()
                    ));
                }
                if s.max_pitch_deg.max(s.max_roll_deg).is_nan()
                    || s.max_pitch_deg >= 30.0
                    || s.max_roll_deg >= 30.0
                {
                    why.push("pitch or roll beyond 30°".into());
                }
                if eh.is_nan() || eh >= 1.0 {
                    why.push(format!("final heading error {eh:.2}°"));
                }
                if ed.is_nan() || ed >= 0.1 {
                    why.push(format!("final depth error {ed:.3} m"));
                }
                let sat = 100.0 * s.saturated_steps as f64 / s.steps.max(1) as f64;
                println!(
                    "| {short} | {class} | {} | {} | {eh:.2} | {ed:.3} | {:.1} | {:.1} | {sat:.1} | {} |",
                    k.name(),
                    if why.is_empty() { "yes" } else { "no" },
                    s.max_pitch_deg,
                    s.max_roll_deg,
                    why.join("; ")
                );
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let all = [
        ControllerKind::Lqr,
        ControllerKind::L1ac,
        ControllerKind::Mrac,
        ControllerKind::Pid,
        ControllerKind::Smc,
    ];
    match args.first().map(String::as_str) {
        Some("scenarios") => scenarios(&kinds(&args[1..], &all)),
        Some("classes") => {
            let dt = std::env::var("XRUDDER_CLASSES_DT")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0.2);
            classes(
                &kinds(&args[1..], &[ControllerKind::Pid, ControllerKind::Smc]),
                dt,
            )
        }
        _ => eprintln!("usage: baselines scenarios|classes [controllers...]"),
    }
}
