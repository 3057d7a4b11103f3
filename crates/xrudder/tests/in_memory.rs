//! What the Python module (crates/xrudder-py) builds on: a scenario parsed from edited text
//! as if it were its file, gains checked from bytes, and a Monte Carlo that stops when asked.

mod common;

use std::sync::atomic::AtomicBool;

use common::repo;
use xrudder::sim::controllers::{simulate, ControllerKind};
use xrudder::sim::scenario::Scenario;

#[test]
fn parse_str_of_the_files_text_flies_the_files_run() {
    let path = repo().join("scenarios/paper-heading.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    // The vehicle path in the text is relative: it resolves against `path`'s directory.
    let a = Scenario::parse_str(&text, &path, None)
        .unwrap()
        .build()
        .unwrap();
    let b = Scenario::from_file(&path, None).unwrap();
    assert_eq!(a.source, b.source);
    assert_eq!(a.vehicle.source, b.vehicle.source);
    let ra = simulate(&a, ControllerKind::Lqr).unwrap();
    let rb = simulate(&b, ControllerKind::Lqr).unwrap();
    assert_eq!(ra.log, rb.log);
    let edited = text.replace("duration_s = 60.0", "duration_s = 20.0");
    let c = Scenario::parse_str(&edited, &path, None)
        .unwrap()
        .build()
        .unwrap();
    assert_eq!(c.timing.duration_s, 20.0);
}

#[test]
fn parse_str_errors_name_the_path_and_key() {
    let path = repo().join("scenarios/paper-heading.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let bad = text.replace("control_dt_s = 0.1", "control_dt_s = \"fast\"");
    let e = Scenario::parse_str(&bad, &path, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("paper-heading.toml") && e.contains("control_dt_s"),
        "{e}"
    );
    let elsewhere = std::env::temp_dir().join("no-such-dir-xrudder/s.toml");
    let e = Scenario::parse_str(&text, &elsewhere, None)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("vehicle") && e.contains("relative to the scenario file"),
        "{e}"
    );
}

#[test]
fn gains_from_bytes_names_the_label_and_key() {
    let label = std::path::Path::new("<gains>");
    let e = xrudder::sim::gains::from_bytes(b"nonsense", label).unwrap_err();
    match e {
        xrudder::Error::Input(xrudder::InputError::Invalid { file, key, .. }) => {
            assert_eq!(file, label);
            assert_eq!(key, "header");
        }
        e => panic!("not an input error: {e}"),
    }
}

#[test]
fn monte_carlo_until_stops() {
    let scn = Scenario::from_file(&repo().join("scenarios/paper-heading.toml"), None).unwrap();
    let kinds = [ControllerKind::Lqr];
    let stop = AtomicBool::new(true);
    let r =
        xrudder::evaluate::montecarlo::monte_carlo_until(&scn, &kinds, 50, 1, 1, &|_, _| {}, &stop);
    assert!(matches!(r, Err(xrudder::Error::Stopped)), "{r:?}");
    let go = AtomicBool::new(false);
    let a =
        xrudder::evaluate::montecarlo::monte_carlo_until(&scn, &kinds, 3, 1, 1, &|_, _| {}, &go)
            .unwrap();
    let b = xrudder::evaluate::montecarlo::monte_carlo(&scn, &kinds, 3, 1, 1).unwrap();
    // The same cases (compared as their CSV: NaN metrics are not equal to themselves).
    assert_eq!(a.csv(), b.csv());
}
