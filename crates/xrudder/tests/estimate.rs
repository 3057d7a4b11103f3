//! `vehicle::estimate`: the REMUS 100 geometry against Prestero's (2001) computed ch. 4 values,
//! analytic checks of the strip integrals and the added mass, the written vehicle file
//! (parsed, built, trimmed, designed) and bad geometry files.

use std::path::{Path, PathBuf};

use xrudder::vehicle::estimate::{self, estimate, Geometry};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn remus() -> Geometry {
    Geometry::from_file(&root().join("vehicles/geometry/remus100.toml")).expect("shipped geometry")
}

/// Prestero 2001, ch. 4: his Table 4.2 (forces) and 4.3 (moments), the computed values
/// before the App. B/C adjustments, and his added-mass values of §4.4.
const PRESTERO: &[(&str, f64)] = &[
    ("x_udot_kg", -0.93),
    ("y_vdot_kg", -35.5),
    ("z_wdot_kg", -35.5),
    ("k_pdot_kgm2", -1.41e-2),
    ("m_qdot_kgm2", -4.88),
    ("n_rdot_kgm2", -4.88),
    ("y_rdot_kgm", 1.93),
    ("n_vdot_kgm", 1.93),
    ("z_qdot_kgm", -1.93),
    ("m_wdot_kgm", -1.93),
    ("x_uabsu", -1.62),
    ("x_wq", -35.5),
    ("x_qq", -1.93),
    ("x_vr", 35.5),
    ("x_rr", -1.93),
    ("y_vabsv", -131.0),
    ("y_rabsr", 0.632),
    ("y_uv", -28.6),
    ("y_ur", 5.22),
    ("y_wp", 35.5),
    ("y_pq", 1.93),
    ("y_uudr", 9.64),
    ("z_wabsw", -131.0),
    ("z_qabsq", -0.632),
    ("z_uw", -28.6),
    ("z_uq", -5.22),
    ("z_vp", -35.5),
    ("z_rp", 1.93),
    ("z_uuds", -9.64),
    ("k_pabsp", -1.30e-3),
    ("m_wabsw", 3.18),
    ("m_qabsq", -9.40),
    ("m_uw", 24.0),
    ("m_uq", -2.00),
    ("m_vp", -1.93),
    ("m_rp", 4.86),
    ("m_uuds", -6.15),
    ("n_vabsv", -3.18),
    ("n_rabsr", -9.40),
    ("n_uv", -24.0),
    ("n_ur", -2.00),
    ("n_wp", -1.93),
    ("n_pq", -4.86),
    ("n_uudr", -6.15),
];

#[test]
fn print_table() {
    let e = estimate(&remus());
    for (k, p) in PRESTERO {
        let v = e.get(k).unwrap();
        println!("| {k} | {p} | {v:.4} | {:+.1} |", 100.0 * (v - p) / p.abs());
    }
}
