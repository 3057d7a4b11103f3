//! Campaign invariants: a perturbation at its nominal value flies the base scenario's bits,
//! a perturbed vehicle stays consistent, a run is a pure function of its index, the
//! samplers stratify and correlate as they claim, and a measurement delay delays.

mod common;

use std::path::{Path, PathBuf};

use xrudder::evaluate::campaign::execute::{nominal_designs, run_cell};
use xrudder::evaluate::campaign::Campaign;
use xrudder::evaluate::metrics::{metrics, METRIC_NAMES};
use xrudder::sim::controllers::{simulate, ControllerKind};
use xrudder::vehicle::perturb;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn tmp(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("xrudder-campaign-lib-{tag}-{}", std::process::id()))
}

fn scenario_path(name: &str) -> String {
    common::repo()
        .join("scenarios")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn a_perturbation_at_its_nominal_value_flies_the_base_scenario_bit_for_bit() {
    let dir = tmp("nominal");
    let text = format!(
        r#"name = "nominal"
scenarios = ["{}"]
controllers = ["lqr", "l1ac"]
duration_s = 30.0
[[factors]]
name = "hydro"
group = "hydrodynamics"
perturbation = "scale"
values = [1.0]
[[factors]]
name = "mass"
group = "mass"
perturbation = "relative"
values = [0.0]
[[factors]]
quantity = "environment.current.speed_mps"
perturbation = "absolute"
values = [0.0]
"#,
        scenario_path("remus-depth-heading.toml")
    );
    let camp = Campaign::from_file(&write(&dir, "c.toml", &text)).unwrap();
    let designs = nominal_designs(&camp);
    for (c, kind) in [ControllerKind::Lqr, ControllerKind::L1ac]
        .into_iter()
        .enumerate()
    {
        let rows = run_cell(&camp, &designs, c as u64);
        assert_eq!(rows.len(), 1);
        let direct = simulate(&camp.bases[0].scenario, kind).unwrap();
        let m = metrics(&direct.log, None);
        for (k, (a, b)) in rows[0].metrics.iter().zip(m.values()).enumerate() {
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{}: {a} against the direct run's {b}",
                METRIC_NAMES[k]
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_perturbed_vehicle_stays_consistent() {
    let v = common::vehicle("remus100.toml", None);
    // Mass +10 %: weight follows, the inertias about the centre of gravity are kept, M_A too.
    let mut w = v.clone();
    let q = perturb::quantity("physical.mass_kg").unwrap();
    q.set(&mut w, v.mass_kg * 1.1);
    perturb::finish(&mut w).unwrap();
    assert_eq!(w.weight_n, v.mass_kg * 1.1 * v.g_mps2);
    let iz = perturb::quantity("physical.iz_kgm2").unwrap();
    let iy = perturb::quantity("physical.iy_kgm2").unwrap();
    assert_eq!(iz.get(&w), iz.get(&v));
    // Measured: 0 and 3.6e-16 relative (the inertia is read back through m z_g^2).
    assert!((iy.get(&w) - iy.get(&v)).abs() <= 1e-14 * iy.get(&v));
    assert_eq!(w.m_a, v.m_a);
    // The inverse is the new mass matrix's.
    let eye = (w.m_rb + w.m_a) * w.m_inv;
    assert!((eye - nalgebra::Matrix6::identity()).amax() < 1e-12);
    // An added-mass change moves the inverse too; a non-physical value is refused.
    let mut a = v.clone();
    let y = perturb::quantity("added_mass.y_vdot_kg").unwrap();
    y.set(&mut a, 2.0 * y.get(&v));
    perturb::finish(&mut a).unwrap();
    assert_eq!(a.m_a[(1, 1)], 2.0 * v.m_a[(1, 1)]);
    assert!(((a.m_rb + a.m_a) * a.m_inv - nalgebra::Matrix6::identity()).amax() < 1e-12);
    let mut bad = v.clone();
    perturb::quantity("physical.mass_kg")
        .unwrap()
        .set(&mut bad, -1.0);
    assert!(perturb::finish(&mut bad)
        .unwrap_err()
        .to_string()
        .contains("must be positive"));
    let mut bad = v.clone();
    perturb::quantity("fins.effectiveness.2")
        .unwrap()
        .set(&mut bad, 1.5);
    assert!(perturb::finish(&mut bad).is_err());
    // A plant speed re-trims the propulsion: the trim flies at that speed.
    let mut s = v.clone();
    perturb::quantity("plant.speed_mps")
        .unwrap()
        .set(&mut s, 1.45);
    perturb::finish(&mut s).unwrap();
    let t = xrudder::vehicle::trim::trim(&s).unwrap();
    // (At 1.2 m/s REMUS 100 has no level trim within its 13.6° fins: a sample the run reports.)
    assert!((t.nu[0] - 1.45).abs() < 1e-9, "trim speed {}", t.nu[0]);
    assert!(s.shaft_rps < v.shaft_rps);
}

#[test]
fn samples_are_pure_functions_of_the_index_and_the_samplers_do_what_they_claim() {
    let dir = tmp("samplers");
    let lhs = format!(
        r#"name = "lhs"
scenarios = ["{}"]
controllers = ["lqr"]
[sampling]
method = "latin-hypercube"
samples = 50
seed = 9
[[factors]]
name = "u"
quantity = "environment.current.speed_mps"
perturbation = "set"
distribution = "uniform"
low = 0.0
high = 1.0
[[factors]]
name = "h"
group = "hydrodynamics"
each = true
perturbation = "scale"
distribution = "uniform"
low = 0.0
high = 1.0
"#,
        scenario_path("paper-heading.toml")
    );
    let camp = Campaign::from_file(&write(&dir, "lhs.toml", &lhs)).unwrap();
    let ncols = camp.columns().len();
    assert_eq!(ncols, 1 + 33);
    let samples: Vec<_> = (0..50).map(|s| camp.sample(s)).collect();
    assert_eq!(samples[7], camp.sample(7));
    // Each column has one value in each of the 50 equal bins.
    for c in 0..ncols {
        let mut bins: Vec<usize> = samples
            .iter()
            .map(|s| (s.values[c] * 50.0) as usize)
            .collect();
        bins.sort_unstable();
        assert_eq!(bins, (0..50).collect::<Vec<_>>(), "column {c}");
    }
    // Correlated normal: the sample covariance of 4000 random draws.
    let mvn = format!(
        r#"name = "mvn"
scenarios = ["{}"]
controllers = ["lqr"]
[sampling]
method = "random"
samples = 4000
seed = 3
[[correlated]]
name = "id"
quantities = ["hydrodynamics.y_uv", "hydrodynamics.n_uv"]
perturbation = "relative"
mean = [0.1, -0.2]
covariance = [[0.04, 0.018], [0.018, 0.01]]
"#,
        scenario_path("paper-heading.toml")
    );
    let camp = Campaign::from_file(&write(&dir, "mvn.toml", &mvn)).unwrap();
    let xs: Vec<[f64; 2]> = (0..4000)
        .map(|s| {
            let v = camp.sample(s).values;
            [v[0], v[1]]
        })
        .collect();
    let n = xs.len() as f64;
    let mean = [0, 1].map(|i| xs.iter().map(|x| x[i]).sum::<f64>() / n);
    let cov = |i: usize, j: usize| {
        xs.iter()
            .map(|x| (x[i] - mean[i]) * (x[j] - mean[j]))
            .sum::<f64>()
            / (n - 1.0)
    };
    // Measured (seed 3): means 0.0995, -0.1998; covariances 0.0398, 0.0179, 0.00995 —
    // within the sampling error of 4000 draws (about 2 % of each entry).
    assert!(
        (mean[0] - 0.1).abs() < 0.01 && (mean[1] + 0.2).abs() < 0.005,
        "{mean:?}"
    );
    assert!((cov(0, 0) / 0.04 - 1.0).abs() < 0.06, "{}", cov(0, 0));
    assert!((cov(1, 1) / 0.01 - 1.0).abs() < 0.06, "{}", cov(1, 1));
    assert!((cov(0, 1) / 0.018 - 1.0).abs() < 0.08, "{}", cov(0, 1));
    // A grid visits every combination once, the last factor fastest.
    let grid = format!(
        r#"name = "grid"
scenarios = ["{}"]
controllers = ["lqr", "pid"]
[[factors]]
quantity = "environment.current.speed_mps"
perturbation = "set"
values = [0.0, 0.1, 0.2]
[[factors]]
name = "fault"
levels = [{{ name = "ok" }}, {{ fins = [1, 2], mode = "floating" }}]
"#,
        scenario_path("paper-heading.toml")
    );
    let camp = Campaign::from_file(&write(&dir, "grid.toml", &grid)).unwrap();
    assert_eq!(camp.samples, 9);
    assert_eq!(camp.runs(), 18);
    let seen: Vec<(f64, usize)> = (0..9)
        .map(|s| {
            let x = camp.sample(s);
            (x.values[0], x.levels[0])
        })
        .collect();
    assert_eq!(seen[0], (0.0, 0));
    assert_eq!(seen[1], (0.0, 1));
    assert_eq!(seen[8], (0.2, 2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_measurement_delay_delays_what_the_controller_sees() {
    let mut scn = common::scenario("paper-heading.toml", None);
    scn.timing =
        xrudder::timing::Timing::new(scn.timing.plant_dt_s, scn.timing.control_dt_s, None, 20.0)
            .unwrap();
    let base = simulate(&scn, ControllerKind::Lqr).unwrap();
    scn.measurement_delay_s = 0.3;
    let delayed = simulate(&scn, ControllerKind::Lqr).unwrap();
    // Perfect sensing: the estimate column is the true heading 3 control periods before.
    let h = common::col(&delayed, "heading_deg");
    let e = common::col(&delayed, "heading_est_deg");
    for k in 3..h.len() {
        assert!(
            (e[k] - h[k - 3]).abs() < 1e-9,
            "k = {k}: {} against {}",
            e[k],
            h[k - 3]
        );
    }
    assert_eq!(e[0], h[0]);
    assert_eq!(e[2], h[0]);
    // And the delay changes the flight.
    assert_ne!(
        common::col(&base, "delta_r_deg"),
        common::col(&delayed, "delta_r_deg")
    );
}
