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

/// The coefficients whose estimate departs from Prestero's ch. 4 value by more than 10 %,
/// with the estimate measured here (docs/geometry.md § Comparison gives the reasons).
///
/// - Fin lift (Y_uudr, Z_uuds, M_uuds, N_uudr, and through them Y_uv, Z_uw, M_uw, N_uv,
///   Y_ur, Z_uq, M_uq, N_ur): his eq. 4.44 gives C_La = 3.12/rad, rho C_La S_fin = 21.34,
///   while his tables use 9.64 (0.45 of it).
/// - Y_uv, Z_uw, M_uw, N_uv also hold the body lift of Hoerner's c_yd = 1.197/rad
///   (-22.55 kg/m); his tables imply -18.96.
/// - Cross-flow cross terms M_w|w|, N_v|v|, Y_r|r|, Z_q|q|: small differences of large strip
///   integrals; the sign of the fins' share in M_w|w| is the physical one (a drag on the tail
///   fins pitches the nose down), his is the opposite.
/// - K_p|p|: every one of the four fins counted; his value is one fin's.
const DEPARTURES: &[(&str, f64)] = &[
    ("y_uudr", 21.3417),
    ("z_uuds", -21.3417),
    ("m_uuds", -13.6160),
    ("n_uudr", -13.6160),
    ("y_uv", -43.8746),
    ("z_uw", -43.8746),
    ("m_uw", 15.6503),
    ("n_uv", -15.6503),
    ("y_ur", 12.6715),
    ("z_uq", -12.6715),
    ("m_uq", -6.7069),
    ("n_ur", -6.7069),
    ("m_wabsw", -4.4424),
    ("n_vabsv", 4.4424),
    ("y_rabsr", 3.0718),
    ("z_qabsq", -3.0718),
    ("k_pabsp", -0.0053845),
    ("m_qabsq", -8.4457),
    ("n_rabsr", -8.4457),
];

#[test]
fn remus_estimate_against_prestero_ch4() {
    let e = estimate(&remus());
    let mut worst = 0.0_f64;
    for (k, p) in PRESTERO {
        let v = e.get(k).unwrap_or_else(|| panic!("{k} estimated"));
        let rel = (v - p) / p.abs();
        match DEPARTURES.iter().find(|(d, _)| d == k) {
            // A named departure: held at the value measured (4-5 digits printed), so a change
            // of method shows.
            Some((_, measured)) => assert!(
                (v - measured).abs() <= 1e-4 * measured.abs(),
                "{k}: {v} (measured {measured})"
            ),
            None => {
                worst = worst.max(rel.abs());
                // Measured worst: K_pdot, -8.6 %.
                assert!(
                    rel.abs() <= 0.10,
                    "{k}: estimate {v}, Prestero {p}: {:.1} %",
                    100.0 * rel
                );
            }
        }
    }
    assert!(worst > 0.08 && worst < 0.09, "worst {worst}");
    // The departures are a documented list, not a catch-all: each is really off by > 10 %
    // except M_q|q| and N_r|r|, at 10.2 % (measured).
    for (k, v) in DEPARTURES {
        let p = PRESTERO.iter().find(|(q, _)| q == k).unwrap().1;
        assert!(((v - p) / p).abs() > 0.10, "{k}");
    }
    assert_eq!(DEPARTURES.len(), 19);
}

/// With the fin lift slope his tables imply (9.64 / (rho S_fin) = 1.407/rad) given in the
/// file, the control derivatives and the pure fin-lift combinations Y_ur, M_uq come within
/// 10 %: his combination formulas and ours agree; the departures are in the lift slope and
/// the body lift.
#[test]
fn with_prestero_fin_slope_the_combinations_agree() {
    let mut g = remus();
    g.fins.lift_slope_per_rad = Some(9.64 / (1030.0 * 0.00665));
    let e = estimate(&g);
    for (k, tol) in [
        ("y_uudr", 1e-9),
        ("m_uuds", 1e-3),
        ("y_ur", 0.01),
        ("z_uq", 0.01),
        ("m_uq", 0.04),
        ("n_ur", 0.04),
        ("m_uw", 0.05),
        ("n_uv", 0.05),
    ] {
        let p = PRESTERO.iter().find(|(q, _)| *q == k).unwrap().1;
        let v = e.get(k).unwrap();
        // Measured: Y_uudr 0 (given), M_uuds 0.005 %, Y_ur, Z_uq 0.27 %, M_uq, N_ur 2.8 %,
        // M_uw, N_uv 3.7 %.
        assert!(((v - p) / p).abs() <= tol, "{k}: {v} vs {p}");
    }
    // Y_uv keeps the body-lift difference: -32.17 against -28.6 (12.5 %, measured).
    let y_uv = e.get("y_uv").unwrap();
    assert!((y_uv + 32.173).abs() < 0.01, "{y_uv}");
}

/// Lamb's added-mass coefficients of prolate spheroids (Lamb 1932 §373; Newman, *Marine
/// Hydrodynamics*, 1977, table 4.2: k1, k2 for length/diameter 1 (sphere, 0.5), 2, 4, 8).
#[test]
fn lamb_coefficients_match_the_tables() {
    for (ratio, k1, k2) in [
        (1.0001, 0.5, 0.5),
        (2.0, 0.210, 0.704),
        (4.0, 0.082, 0.860),
        (8.0, 0.029, 0.945),
    ] {
        // Measured: at most 4.4e-4 (k1 at 4: the table's third digit).
        assert!((estimate::lamb_k1(ratio) - k1).abs() < 6e-4, "k1 {ratio}");
        assert!((estimate::lamb_k2(ratio) - k2).abs() < 6e-4, "k2 {ratio}");
    }
}

/// Hoerner's lift slope at known points: A -> infinity gives the section's 2 pi a0; A = 2.21,
/// a0 = 0.9 gives Prestero's 3.12.
#[test]
fn fin_lift_slope_limits() {
    let big = estimate::fin_lift_slope(0.9, 1e9);
    assert!((big - 0.9 * std::f64::consts::TAU).abs() < 1e-6);
    assert!((estimate::fin_lift_slope(0.9, 2.21) - 3.12).abs() < 0.005);
}

/// A Myring hull without offsets in closed form: volume = pi R^2 (2a/3 + b) + tail
/// polynomial, and the cross-flow strip integral int 2R dx = 2 (pi R a / 4 + R b + tail).
#[test]
fn strip_integrals_match_closed_forms() {
    let mut g = remus();
    g.hull.nose_offset_m = 0.0;
    g.hull.tail_offset_m = 0.0;
    g.fins.x_from_nose_m = 1.30;
    let h = &g.hull;
    let (a, b, c, rr) = (
        h.nose_length_m,
        h.mid_length_m,
        h.tail_length_m,
        h.diameter_m / 2.0,
    );
    let d = h.diameter_m;
    let tan = h.tail_angle_rad.tan();
    let ca = 1.5 * d / (c * c) - tan / c;
    let cb = d / (c * c * c) - tan / (c * c);
    use std::f64::consts::PI;
    let tail_v = rr * rr * c - 2.0 * rr * ca * c.powi(3) / 3.0
        + rr * cb * c.powi(4) / 2.0
        + ca * ca * c.powi(5) / 5.0
        - ca * cb * c.powi(6) / 3.0
        + cb * cb * c.powi(7) / 7.0;
    let volume = PI * rr * rr * (2.0 * a / 3.0 + b) + PI * tail_v;
    let e = estimate(&g);
    let v = e.get("volume_m3").unwrap();
    // Measured: 1.6e-14 relative.
    assert!((v - volume).abs() < 3e-13 * volume, "{v} vs {volume}");
    let tail_a = rr * c - ca * c.powi(3) / 3.0 + cb * c.powi(4) / 4.0;
    let i0 = 2.0 * (PI * rr * a / 4.0 + rr * b + tail_a);
    let f_fin = 0.5 * g.rho_kgm3 * g.fins.area_m2 * g.fins.crossflow_cd;
    let y_vv = -0.5 * g.rho_kgm3 * g.crossflow_cd * i0 - 2.0 * f_fin;
    let est = e.get("y_vabsv").unwrap();
    // Measured: 2.0e-7 relative (the square-root end of the quarter ellipse, Simpson).
    assert!((est - y_vv).abs() < 4e-6 * y_vv.abs(), "{est} vs {y_vv}");
}

fn written(g: &Geometry, tag: &str) -> xrudder::vehicle::file::ParsedVehicle {
    let text = estimate(g).to_vehicle_toml();
    let dir = std::env::temp_dir().join(format!("xrudder-estimate-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("v.toml");
    std::fs::write(&p, &text).unwrap();
    let v = xrudder::vehicle::file::ParsedVehicle::from_file(&p, None)
        .unwrap_or_else(|e| panic!("the written file parses: {e}\n{text}"));
    let _ = std::fs::remove_dir_all(&dir);
    v
}

#[test]
fn the_written_file_parses_builds_trims_and_designs() {
    for (tag, g) in [
        ("remus", remus()),
        ("no-propeller-no-mass", {
            let mut g = remus();
            g.propeller = None;
            g.mass = Default::default();
            g.cb_from_nose_m = None;
            g
        }),
    ] {
        let parsed = written(&g, tag);
        let read = parsed.as_read();
        let e = estimate(&g);
        assert_eq!(read.hydro.y_uv, e.get("y_uv").unwrap(), "{tag}");
        let veh = parsed
            .build()
            .unwrap_or_else(|err| panic!("{tag} builds: {err}"));
        let t = xrudder::vehicle::trim::trim(&veh).unwrap();
        // Measured: 4e-15 and 2e-15.
        assert!(t.residual_max() < 1e-13, "{tag}: {}", t.residual_max());
        let d = xrudder::design::lqr::design_lqr(&veh, &veh.controller)
            .unwrap_or_else(|err| panic!("{tag} LQR: {err}"));
        assert!(d.vertical.lqr.k.iter().all(|k| k.is_finite()));
    }
}

/// Without mass properties: the mass is rho times the hull volume, the CB the volume's
/// centroid, the inertia a solid hull's (Iy of a solid cylinder-like hull close to
/// m (L^2/12 + R^2/4) less the taper's share).
#[test]
fn estimated_mass_properties() {
    let mut g = remus();
    g.mass = Default::default();
    g.cb_from_nose_m = None;
    let e = estimate(&g);
    let vol = e.get("volume_m3").unwrap();
    assert_eq!(e.get("mass_kg").unwrap(), g.rho_kgm3 * vol);
    assert!((e.get("buoyancy_n").unwrap() - g.rho_kgm3 * g.g_mps2 * vol).abs() < 1e-9);
    let m = e.get("mass_kg").unwrap();
    let l = e.get("length_m").unwrap();
    let iy = e.get("iy_kgm2").unwrap();
    let cyl = m * (l * l / 12.0 + 0.0955f64.powi(2) / 4.0);
    // Measured: 0.738 of the cylinder's (the tapered ends carry less mass far out).
    assert!((iy / cyl - 0.738).abs() < 0.005, "{iy} vs {cyl}");
    // Measured: 0.6058 m from the nose (Prestero's CB: 0.611 m).
    let cb = e.get("cb_from_nose_m").unwrap();
    assert!((cb - 0.6058).abs() < 1e-3, "{cb}");
}

fn bad(text_edit: impl Fn(&str) -> String, key: &str) {
    let path = root().join("vehicles/geometry/remus100.toml");
    let text = text_edit(&std::fs::read_to_string(&path).unwrap());
    let err = Geometry::from_toml_str(&text, Path::new("g.toml"))
        .unwrap_err()
        .to_string();
    assert!(err.contains("g.toml") && err.contains(key), "{key}: {err}");
}

#[test]
fn bad_geometry_names_file_and_key() {
    bad(
        |t| t.replace("diameter_m = 0.191 ", "diameter_m = -0.191 "),
        "hull.diameter_m",
    );
    bad(
        |t| t.replace("tail_angle_deg = 24.98", "tail_angle_deg = 59.0"),
        "hull.tail_angle_deg",
    );
    bad(
        |t| t.replace("x_from_nose_m = 1.249", "x_from_nose_m = 1.33"),
        "fins.x_from_nose_m",
    );
    bad(
        |t| t.replace("span_m = 0.0857", "span_m = nan"),
        "fins.span_m",
    );
    bad(|t| t.replace("[fins]", "[fins]\ncolour = 1"), "fins.colour");
    bad(
        |t| t.replace("nose_offset_m = 0.0165", "nose_offset_m = 0.5"),
        "hull.nose_offset_m",
    );
    bad(|t| t.replace("area_m2 = 0.00665", ""), "fins.area_m2");
    bad(
        |t| t.replace("rho_kgm3 = 1030.0", "rho_kgm3 = 1e300"),
        "water.rho_kgm3",
    );
}
