//! Waves on the hull (issue 11): the Froude–Krylov and added-mass force of the wave
//! acceleration on a slender cylinder against analytic cases and strip integration, and the
//! free surface (broaching) in a run.

mod common;

use std::f64::consts::PI;

use common::{paper_vehicle, repo};
use nalgebra::{Matrix6, Vector6};
use xrudder::environment::waves::WaveField;
use xrudder::vehicle::hull_waves::{axis_ned, wave_force};
use xrudder::vehicle::params::{HullGeometry, PlantProfile, Vehicle};

const G: f64 = 9.81;

/// The force of a single Airy wave (amplitude a, frequency ω, phase φ, travelling towards
/// β) on a vehicle centred at depth d with attitude (0, θ, ψ), at time t.
fn force(veh: &Vehicle, wave: &WaveField, d: f64, theta: f64, psi: f64, t: f64) -> Vector6<f64> {
    let h = wave.hull_kinematics(0.0, 0.0, d, t, axis_ned(theta, psi), veh.length_m);
    wave_force(
        veh,
        0.0,
        theta,
        psi,
        h.acceleration_ned,
        h.acceleration_slope_ned,
    )
}

#[test]
fn long_wave_limit_is_displaced_plus_added_mass_times_the_acceleration() {
    let veh = paper_vehicle(Some("paper-corrected"));
    let rho_vol = veh.rho_kgm3 * veh.buoyancy_n / (veh.rho_kgm3 * veh.g_mps2);
    // ω = 0.2 rad/s: λ = 1540 m against L = 2.2 m; phase 0 at t = 0: a crest over the centre,
    // where the vertical acceleration is largest (downwards) and the horizontal one zero.
    let (a, w, d) = (0.5, 0.2, 3.0);
    let k = w * w / G;
    let wave = WaveField::regular(a, w, 0.0, 0.0, G);
    let f = force(&veh, &wave, d, 0.0, 0.0, 0.0);
    let a_down = w * w * a * (-k * d).exp();
    // Heave: (ρ∇ − Z_ẇ) a_z, Z_ẇ = −71 kg (vehicle file); sinc(kL/2) = 1 − 3.4e-6.
    let expected = (rho_vol + 71.0) * a_down;
    assert!(
        (f[2] / expected - 1.0).abs() < 1e-5,
        "{} vs {expected}",
        f[2]
    );
    // Surge: the horizontal acceleration is zero under the crest.
    assert!(f[0].abs() < 1e-12 * expected.abs());
    // A quarter period later the horizontal acceleration is largest:
    // (ρ∇ − X_u̇) ω² a e^{−kd}, X_u̇ = −2.1 kg.
    let f = force(&veh, &wave, d, 0.0, 0.0, -PI / 2.0 / w);
    let expected = (rho_vol + 2.1) * a_down;
    assert!(
        (f[0] / expected - 1.0).abs() < 1e-5,
        "{} vs {expected}",
        f[0]
    );
}

#[test]
fn finite_length_gives_the_sinc_factor_in_heave_and_the_pitch_moment() {
    let veh = paper_vehicle(Some("paper-corrected"));
    let l = veh.length_m;
    let rho_vol = veh.hull.volume_m3 * veh.rho_kgm3;
    // A wave along the hull with k L / 2 = 2 (λ = 3.5 m on a 2.2 m hull).
    let k = 4.0 / l;
    let w = (G * k).sqrt();
    let (a, d) = (0.2, 2.0);
    let aa = w * w * a * (-k * d).exp();
    let wave = WaveField::regular(a, w, 0.0, 0.0, G);
    // Crest over the centre: the vertical acceleration is symmetric about it (no pitch
    // excitation from the slope) and the heave force is cut by sinc(2) = 0.455.
    let f = force(&veh, &wave, d, 0.0, 0.0, 0.0);
    let expected = (rho_vol + 71.0) * aa * 2f64.sin() / 2.0;
    assert!(
        (f[2] / expected - 1.0).abs() < 1e-12,
        "{} vs {expected}",
        f[2]
    );
    // A node over the centre (θ = π/2 at t = −T/4... here t such that −ωt = π/2): the
    // vertical acceleration is antisymmetric along the hull, the heave mean zero and the
    // pitch moment (ρ∇ L²/12 − M_q̇) α, α = k a_w j(2) with j(x) = 3 (sin x − x cos x)/x³.
    let t = -PI / 2.0 / w;
    let f = force(&veh, &wave, d, 0.0, 0.0, t);
    let j = 3.0 * (2f64.sin() - 2.0 * 2f64.cos()) / 8.0;
    let alpha = aa * k * j;
    let expected_m = (rho_vol * l * l / 12.0 + 26.8) * alpha;
    // The coupling Z_q̇ = −6.4 kg m moves α into heave: 6.4 α.
    assert!(
        (f[4] / expected_m - 1.0).abs() < 1e-12,
        "{} vs {expected_m}",
        f[4]
    );
    assert!((f[2] - 6.4 * alpha).abs() < 1e-12 * expected_m.abs());
}

#[test]
fn froude_krylov_part_matches_strip_theory() {
    // The Froude–Krylov part alone (no added mass): force ρA ∫ a(s) ds and moments
    // ρA ∫ s e₁ × a(s) ds by Simpson over 2000 strips of the point acceleration, for a
    // pitched hull heading 30° off the waves in a short wave.
    let veh = paper_vehicle(Some("paper-corrected"));
    let mut fk = veh.clone();
    fk.hull = HullGeometry::new(
        veh.length_m,
        veh.buoyancy_n,
        veh.rho_kgm3,
        veh.g_mps2,
        &Matrix6::zeros(),
        None,
    );
    let (theta, psi, d, t) = (0.15, 0.5 + 30f64.to_radians(), 1.5, 2.3);
    let wave = WaveField::regular(0.15, 3.5, 0.4, 0.5, G);
    let f = force(&fk, &wave, d, theta, psi, t);
    let rot = xrudder::vehicle::model::ned_from_body(0.0, theta, psi);
    let axis = axis_ned(theta, psi);
    let l = veh.length_m;
    let area = fk.hull.volume_m3 / l;
    let n = 2000;
    let h = l / n as f64;
    let mut want = Vector6::zeros();
    for i in 0..=n {
        let s = -0.5 * l + i as f64 * h;
        let wgt = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        } * h
            / 3.0;
        // The depth along the hull is held at the centre's, as the model assumes.
        let a = wave.orbital_acceleration_ned(s * axis[0], s * axis[1], d, t);
        let ab = rot.transpose() * nalgebra::Vector3::from(a);
        let df = ab * (veh.rho_kgm3 * area * wgt);
        let dm = nalgebra::Vector3::new(s, 0.0, 0.0).cross(&df);
        want += Vector6::new(df[0], df[1], df[2], dm[0], dm[1], dm[2]);
    }
    let scale = want.amax();
    for i in 0..6 {
        // Simpson over 2000 strips against the closed form: measured 3e-15 of the largest
        // component.
        assert!(
            (f[i] - want[i]).abs() < 1e-12 * scale,
            "{i}: {} vs {}",
            f[i],
            want[i]
        );
    }
}

#[test]
fn waves_along_the_hull_give_no_sway_and_none_at_depth() {
    let veh = paper_vehicle(Some("paper-corrected"));
    let beta = 1.1;
    let wave = WaveField::regular(0.3, 1.8, 0.2, beta, G);
    for t in [0.0, 0.7, 1.9] {
        let f = force(&veh, &wave, 2.0, 0.0, beta, t);
        let scale = f.amax();
        assert!(scale > 1.0);
        // Sway force, roll and yaw moments: rounding of the rotation only (measured 1e-16).
        for i in [1, 3, 5] {
            assert!(f[i].abs() < 1e-13 * scale, "{t} {i}: {}", f[i]);
        }
        // Far below the waves (e^{−k d} = e^{−165}) nothing is left.
        let f = force(&veh, &wave, 500.0, 0.0, beta, t);
        assert!(f.amax() < 1e-60, "{}", f.amax());
    }
}

/// A scenario from `paper-heading.toml` with the initial depth `depth_m`, lasting
/// `duration_s`, under `profile`.
fn run_from(
    depth_m: f64,
    duration_s: f64,
    profile: PlantProfile,
    tag: &str,
) -> xrudder::sim::runner::Run {
    let text = std::fs::read_to_string(repo().join("scenarios/paper-heading.toml")).unwrap();
    let text = text
        .replace(
            "vehicle = \"../vehicles/paper-xrudder.toml\"",
            &format!(
                "vehicle = \"{}\"",
                repo().join("vehicles/paper-xrudder.toml").display()
            ),
        )
        .replacen(
            "duration_s = 60.0",
            &format!("duration_s = {duration_s}"),
            1,
        );
    let dir = std::env::temp_dir().join(format!("xrudder-hull-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    let mut scn = xrudder::sim::scenario::Scenario::parse(&p, None)
        .unwrap()
        .with_profile(profile)
        .build()
        .unwrap();
    // Set after the checks: a file may not start outside the envelope (above 0.5 m), a test
    // of the free surface must.
    scn.initial.depth_m = depth_m;
    let r =
        xrudder::sim::controllers::simulate(&scn, xrudder::sim::controllers::ControllerKind::Lqr)
            .unwrap();
    std::fs::remove_dir_all(&dir).ok();
    r
}

#[test]
fn a_vehicle_above_the_surface_falls_back_and_the_run_says_it_broached() {
    // Started 1 m above the mean surface (5 hull diameters: nothing in the water).
    let r = run_from(-1.0, 1.0, PlantProfile::Default, "fall");
    assert_eq!(r.summary.broached_at_s, Some(0.0));
    assert_eq!(r.summary.min_depth_m, -1.0);
    // And it lost control: the first events at t = 0 are the shallow and surface criteria.
    assert!(r.summary.lost_control);
    let first: Vec<&str> = r.summary.envelope_violations[..2]
        .iter()
        .map(|e| e.reason)
        .collect();
    assert_eq!(
        first,
        [
            "shallower than the envelope's minimum depth",
            "above the surface"
        ]
    );
    assert_eq!(r.summary.envelope_violations[0].time_s, 0.0);
    let s = r.log.series();
    let (t, z) = (s.time_s(), s.depth_m());
    // In air the weight alone acts (no buoyancy, no added mass): free fall, ½ g t², until
    // the hull reaches the surface at about 0.4 s. At 0.3 s: −1 + 0.441 m (the run starts at
    // the trim's heave speed, 0 for the neutrally buoyant paper vehicle).
    let i = t.iter().position(|&x| (x - 0.3).abs() < 1e-9).unwrap();
    assert!((z[i] - (-1.0 + 0.5 * G * 0.09)).abs() < 1e-3, "{}", z[i]);
    // The paper profile has no free surface: the vehicle flies level in the air.
    let r = run_from(-1.0, 1.0, PlantProfile::Paper, "fly");
    assert_eq!(r.summary.broached_at_s, Some(0.0));
    let s = r.log.series();
    assert!((s.depth_m()[i] + 1.0).abs() < 1e-3, "{}", s.depth_m()[i]);
}

#[test]
fn a_deep_run_does_not_broach() {
    let r = run_from(2.0, 5.0, PlantProfile::Default, "deep");
    assert_eq!(r.summary.broached_at_s, None);
    assert!(r.summary.min_depth_m > 1.9 && r.summary.min_depth_m <= 2.0);
    assert!(
        !r.summary.lost_control,
        "{:?}",
        r.summary.envelope_violations
    );
}
