//! Helpers shared by the integration tests of `xrudder`: the shipped files, designs, runs,
//! log columns and the few statistics the tests take of a trace.
//!
//! Each test binary compiles this module on its own (`mod common;`) and uses only part of
//! it, hence the `dead_code` allowance.
#![allow(dead_code)]

use std::path::PathBuf;

use xrudder::design::l1::L1Config;
use xrudder::design::mrac::MracConfig;
use xrudder::sim::controllers::{design_all, Designs};
use xrudder::sim::runner::Run;
use xrudder::sim::scenario::Scenario;
use xrudder::vehicle::params::{PlantProfile, Vehicle};

/// The workspace root (where `vehicles/` and `scenarios/` live).
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A shipped vehicle, `vehicles/<file>`, with an optional preset.
pub fn vehicle(file: &str, preset: Option<&str>) -> Vehicle {
    let p = repo().join("vehicles").join(file);
    Vehicle::from_file(&p, preset).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// `vehicles/paper-xrudder.toml` with an optional preset.
pub fn paper_vehicle(preset: Option<&str>) -> Vehicle {
    vehicle("paper-xrudder.toml", preset)
}

/// A shipped scenario, `scenarios/<file>`, with an optional preset.
pub fn scenario(file: &str, preset: Option<&str>) -> Scenario {
    let p = repo().join("scenarios").join(file);
    Scenario::from_file(&p, preset).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A shipped scenario in the paper's pinned configuration (the paper plant, no reference
/// shaping, axis-priority saturation: what `xrudder reproduce` flies): the tests that pin the paper's claims and the README's figures
/// of them use it.
pub fn paper_scenario(file: &str, preset: Option<&str>) -> Scenario {
    let p = repo().join("scenarios").join(file);
    Scenario::parse(&p, preset)
        .and_then(|s| s.paper_configuration().build())
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// A shipped vehicle on the paper's plant ([`PlantProfile::Paper`]: constant thrust, linear
/// fin lift), for tests of the equations the paper's physics keeps.
pub fn paper_plant_vehicle(file: &str, preset: Option<&str>) -> Vehicle {
    let p = repo().join("vehicles").join(file);
    let mut parsed = xrudder::vehicle::file::ParsedVehicle::from_file(&p, preset)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    parsed.set_profile(PlantProfile::Paper);
    parsed
        .build()
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// LQR, L1 (with `l1`) and MRAC (default) designs of the paper vehicle at T = 0.1 s.
pub fn designs_with(preset: &str, l1: &L1Config) -> Designs {
    let v = paper_vehicle(Some(preset));
    design_all(&v, &v.controller, l1, &MracConfig::default(), 0.1).unwrap()
}

/// [`designs_with`] the default L1 configuration.
pub fn designs(preset: &str) -> Designs {
    designs_with(preset, &L1Config::default())
}

/// A column of a run's log.
pub fn col(r: &Run, name: &str) -> Vec<f64> {
    r.log
        .column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// max |v − target|.
pub fn max_dev(v: &[f64], target: f64) -> f64 {
    v.iter().map(|x| (x - target).abs()).fold(0.0, f64::max)
}

/// max |v| over the samples whose time is in `[from, to)`.
pub fn max_abs_between(t: &[f64], v: &[f64], from: f64, to: f64) -> f64 {
    t.iter()
        .zip(v)
        .filter(|(t, _)| **t >= from && **t < to)
        .map(|(_, v)| v.abs())
        .fold(0.0, f64::max)
}

/// Mean of the last `v.len() / divisor` samples.
pub fn tail_mean(v: &[f64], divisor: usize) -> f64 {
    let n = v.len() / divisor;
    v[v.len() - n..].iter().sum::<f64>() / n as f64
}

/// The first time at which `y ≥ level`, if any.
pub fn first_time_at_or_above(t: &[f64], y: &[f64], level: f64) -> Option<f64> {
    t.iter().zip(y).find(|(_, y)| **y >= level).map(|(t, _)| *t)
}

/// Time after which `y` stays within ±`band` of `target` (last entry into the band).
pub fn settling_time(t: &[f64], y: &[f64], target: f64, band: f64) -> f64 {
    let mut ts = t[0];
    for i in 0..t.len() {
        if (y[i] - target).abs() > band {
            ts = t[(i + 1).min(t.len() - 1)];
        }
    }
    ts
}

/// Panics unless |got − want| ≤ tol.
#[track_caller]
pub fn assert_close(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        (got - want).abs() <= tol,
        "{what}: got {got}, want {want} ± {tol}"
    );
}
