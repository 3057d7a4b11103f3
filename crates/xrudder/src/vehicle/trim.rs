//! Straight, level trim at the design speed: the operating point of the linear models.
//!
//! First the vertical-plane problem. Unknowns: surge speed u (or what holds the design
//! speed: the constant thrust, or the propeller's shaft speed n), heave w, pitch θ and the
//! virtual stern-plane and roll deflections δs, δp; equations: u̇ = ẇ = q̇ = ṗ = 0 and ż = 0
//! (level flight), with φ = ψ = v = p = q = r = 0 and δr = 0. A neutrally buoyant, symmetric
//! vehicle trims at w = θ = δ = 0; REMUS 100, 7 N buoyant, needs a small θ, w and δs.
//!
//! Then the full problem, only when the sway or yaw equation is not already in equilibrium
//! (an asymmetric vehicle: REMUS's fins at their trim angles have a differential drag that
//! leaves a yaw moment): the sway v and the virtual rudder δr join the unknowns and v̇ = ṙ = 0
//! the equations, all six force equations and ż = 0 solved together (docs/math.md 7b). A
//! symmetric vehicle takes no extra step, so its trim is the vertical-plane one, bit for bit.

use nalgebra::{SMatrix, SVector, Vector3, Vector6};

use crate::error::{Error, InputError, Result};
use crate::vehicle::model;
use crate::vehicle::params::{Vehicle, N_FINS};

/// An equilibrium of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Trim {
    /// Pose [x, y, z, φ, θ, ψ] (x, y, z, ψ zero).
    pub eta: Vector6<f64>,
    /// Body velocity [u, v, w, p, q, r].
    pub nu: Vector6<f64>,
    /// Fin angles, rad.
    pub fins: [f64; N_FINS],
    /// Virtual deflections [δr, δs, δp] at trim, rad.
    pub virtual_deflection: [f64; 3],
    /// Surge force of the propulsion on the hull, N: the constant thrust, or the propeller's
    /// (1 − t) T.
    pub thrust_n: f64,
    /// Shaft speed n, rev/s (the vehicle's trim shaft speed; 0 with constant thrust).
    pub shaft_rps: f64,
    /// Propeller thrust T, N (before thrust deduction; the constant thrust without a
    /// propeller).
    pub propeller_thrust_n: f64,
    /// Roll moment of the propulsion on the hull, N·m: −Q with the propeller (Q its shaft
    /// torque), the constant `roll_torque_nm` otherwise.
    pub roll_torque_nm: f64,
    /// Residuals of the six equations of motion at the trim point, (M_RB + M_A) ν̇ =
    /// [X, Y, Z, K, M, N], N and N·m (zero at an exact equilibrium).
    pub residual: [f64; 6],
    /// Depth rate ż at the trim point, m/s (zero in level flight).
    pub depth_rate_mps: f64,
}

impl Trim {
    /// The largest of the six force and moment residuals, N or N·m.
    pub fn residual_max(&self) -> f64 {
        self.residual.iter().fold(0.0f64, |m, r| m.max(r.abs()))
    }

    /// The full plant state at this trim: pose and velocity, the fins at their trim angles
    /// and the shaft at its trim speed (the one place a state is built from a trim, so that
    /// no part of it is left at zero).
    pub fn state(&self) -> model::State {
        let mut x = model::State::zeros();
        x.fixed_rows_mut::<6>(0).copy_from(&self.eta);
        x.fixed_rows_mut::<6>(6).copy_from(&self.nu);
        for i in 0..N_FINS {
            x[model::IFIN + i] = self.fins[i];
        }
        x[model::ISHAFT] = self.shaft_rps;
        x
    }
}

#[derive(Clone, Copy)]
enum Unknown {
    /// The constant thrust, at the design speed.
    Thrust,
    /// The surge speed, at the vehicle's thrust or trim shaft speed.
    Speed,
    /// The propeller's shaft speed, at the design speed.
    Shaft,
}

/// The model's derivatives at a candidate trim point: `z0` is the unknown `which` chooses,
/// `rest = [w, θ, δs, δp, v, δr]`.
fn evaluate(
    veh: &Vehicle,
    z0: f64,
    which: Unknown,
    rest: [f64; 6],
) -> (Vector6<f64>, Vector6<f64>, Trim) {
    let mut v = veh.clone();
    let mut shaft = veh.shaft_rps;
    let u = match which {
        Unknown::Thrust => {
            v.thrust_n = z0;
            veh.trim_speed_mps()
        }
        Unknown::Speed => z0,
        Unknown::Shaft => {
            shaft = z0;
            veh.trim_speed_mps()
        }
    };
    let [w, theta, ds, dp, sway, dr] = rest;
    let alloc = veh.allocator();
    let pinv = alloc.pseudo_inverse();
    let fv = pinv * Vector3::new(dr, ds, dp);
    let fins = [fv[0], fv[1], fv[2], fv[3]];
    let eta = Vector6::new(0.0, 0.0, 0.0, 0.0, theta, 0.0);
    let nu = Vector6::new(u, sway, w, 0.0, 0.0, 0.0);
    let (de, dn) = model::rigid_derivative_at(&v, &eta, &nu, &fins, shaft, &Vector3::zeros());
    let (thrust, roll) = model::propulsion(&v, u, shaft);
    let propeller_thrust = match v.active_propeller() {
        Some(p) => p.thrust_n(v.rho_kgm3, u, shaft),
        None => thrust,
    };
    let force = veh.mass_matrix() * dn;
    let trim = Trim {
        eta,
        nu,
        fins,
        virtual_deflection: [dr, ds, dp],
        thrust_n: thrust,
        shaft_rps: if v.active_propeller().is_some() {
            shaft
        } else {
            0.0
        },
        propeller_thrust_n: propeller_thrust,
        roll_torque_nm: roll,
        residual: [force[0], force[1], force[2], force[3], force[4], force[5]],
        depth_rate_mps: de[2],
    };
    (de, dn, trim)
}

fn residual(veh: &Vehicle, z: &SVector<f64, 5>, which: Unknown) -> (SVector<f64, 5>, Trim) {
    let (de, dn, trim) = evaluate(veh, z[0], which, [z[1], z[2], z[3], z[4], 0.0, 0.0]);
    let r = SVector::<f64, 5>::new(dn[0], dn[2], dn[4], de[2], dn[3]);
    (r, trim)
}

/// All six equations and ż: z = [z0, w, θ, δs, δp, v, δr].
fn residual_full(veh: &Vehicle, z: &SVector<f64, 7>, which: Unknown) -> (SVector<f64, 7>, Trim) {
    let (de, dn, trim) = evaluate(veh, z[0], which, [z[1], z[2], z[3], z[4], z[5], z[6]]);
    let r = SVector::<f64, 7>::from([dn[0], dn[1], dn[2], dn[3], dn[4], dn[5], de[2]]);
    (r, trim)
}

/// Convergence of the Newton iterations: the norm of the residual accelerations (m/s²,
/// rad/s²) and ż (m/s).
const TOLERANCE: f64 = 1e-11;

fn solve(veh: &Vehicle, which: Unknown) -> Result<Trim> {
    let z = solve_vertical(veh, which)?;
    let mut full = SVector::<f64, 7>::zeros();
    full.fixed_rows_mut::<5>(0).copy_from(&z);
    let (r, trim) = residual_full(veh, &full, which);
    if r.norm() < TOLERANCE {
        return check(veh, trim);
    }
    solve_full(veh, which, full)
}

fn solve_full(veh: &Vehicle, which: Unknown, mut z: SVector<f64, 7>) -> Result<Trim> {
    let u0 = veh.trim_speed_mps();
    for _ in 0..60 {
        let (r, trim) = residual_full(veh, &z, which);
        // Tighter than the first stage's: the sway and yaw residuals left there are small.
        if r.norm() < 1e-3 * TOLERANCE {
            return check(veh, trim);
        }
        let mut j = SMatrix::<f64, 7, 7>::zeros();
        for c in 0..7 {
            let d = 1e-7 * z[c].abs().max(1.0);
            let mut zp = z;
            let mut zm = z;
            zp[c] += d;
            zm[c] -= d;
            let col =
                (residual_full(veh, &zp, which).0 - residual_full(veh, &zm, which).0) / (2.0 * d);
            j.set_column(c, &col);
        }
        // An unknown without effect (e.g. the stern plane of a vehicle being calibrated, its fin
        // derivatives still zero) makes the Jacobian singular: then the least-norm step.
        let step = j.lu().solve(&r).or_else(|| least_norm_step(j, &r)).ok_or_else(|| {
            Error::Numerical(format!(
                "{}: full trim at {u0} m/s failed: singular trim Jacobian (can the rudder hold the yaw moment?)",
                veh.source.display()
            ))
        })?;
        let scale = (0.3 / step.amax()).min(1.0);
        z -= step * scale;
    }
    Err(Error::Numerical(format!(
        "{}: full trim at {u0} m/s did not converge (sway and yaw)",
        veh.source.display()
    )))
}

/// The vertical-plane problem (5 unknowns); returns its solution vector.
fn solve_vertical(veh: &Vehicle, which: Unknown) -> Result<SVector<f64, 5>> {
    let u0 = veh.trim_speed_mps();
    let mut z = SVector::<f64, 5>::zeros();
    z[0] = match which {
        Unknown::Thrust => -veh.hydro.x_uabsu * u0 * u0,
        Unknown::Speed => u0,
        Unknown::Shaft => {
            let p = veh.active_propeller().ok_or_else(|| {
                Error::Numerical("shaft-speed trim of a vehicle without a propeller".into())
            })?;
            p.shaft_for_force(veh.rho_kgm3, u0, -veh.hydro.x_uabsu * u0 * u0)
                .ok_or_else(|| {
                    Error::Numerical(format!(
                        "{}: the propeller cannot overcome the hull drag at {u0} m/s (K_T too low at this advance ratio)",
                        veh.source.display()
                    ))
                })?
        }
    };
    for _ in 0..60 {
        let (r, trim) = residual(veh, &z, which);
        if r.norm() < TOLERANCE {
            check(veh, trim)?;
            return Ok(z);
        }
        let mut j = SMatrix::<f64, 5, 5>::zeros();
        for c in 0..5 {
            let d = 1e-7 * z[c].abs().max(1.0);
            let mut zp = z;
            let mut zm = z;
            zp[c] += d;
            zm[c] -= d;
            let col = (residual(veh, &zp, which).0 - residual(veh, &zm, which).0) / (2.0 * d);
            j.set_column(c, &col);
        }
        // An unknown without effect (e.g. the stern plane of a vehicle being calibrated, its fin
        // derivatives still zero) makes the Jacobian singular: then the least-norm step.
        let step = j.lu().solve(&r).or_else(|| least_norm_step(j, &r)).ok_or_else(|| {
            Error::Numerical(format!(
                "{}: trim at {u0} m/s failed: singular trim Jacobian (is the vehicle able to hold level flight?)",
                veh.source.display()
            ))
        })?;
        // Damped Newton: keep angles sensible.
        let scale = (0.3 / step.amax()).min(1.0);
        z -= step * scale;
    }
    Err(Error::Numerical(format!(
        "{}: trim at {u0} m/s did not converge (the vehicle may be too heavy or buoyant for its fins)",
        veh.source.display()
    )))
}

/// The least-norm Newton step `J⁺ r` (singular values below 1e-12 of the largest dropped),
/// `None` when it does not reduce the linearised residual.
fn least_norm_step<const N: usize>(
    j: SMatrix<f64, N, N>,
    r: &SVector<f64, N>,
) -> Option<SVector<f64, N>> {
    let jd = nalgebra::DMatrix::from_column_slice(N, N, j.as_slice());
    let rd = nalgebra::DVector::from_column_slice(r.as_slice());
    let svd = jd.svd(true, true);
    let eps = 1e-12 * svd.singular_values.max();
    let step = SVector::<f64, N>::from_column_slice(svd.solve(&rd, eps).ok()?.as_slice());
    ((j * step - r).norm() < 0.5 * r.norm()).then_some(step)
}

fn check(veh: &Vehicle, trim: Trim) -> Result<Trim> {
    let lim = veh.fins.max_rad;
    if trim.fins.iter().any(|f| f.abs() > lim) || trim.eta[4].abs() > 0.5 || trim.nu[0] <= 0.0 {
        return Err(Error::Numerical(format!(
            "{}: no level trim within the fin limits (θ = {:.2}°, fins {:?} rad, u = {:.3} m/s)",
            veh.source.display(),
            trim.eta[4].to_degrees(),
            trim.fins,
            trim.nu[0]
        )));
    }
    Ok(trim)
}

/// Choose what holds the design speed in level flight and store it in `veh`: the shaft speed
/// (`veh.shaft_rps`, with the thrust it gives in `veh.thrust_n`) when the propeller is on,
/// else the constant thrust.
pub fn trim_thrust(veh: &mut Vehicle) -> Result<()> {
    if let Some(p) = veh.active_propeller() {
        let max = p.max_shaft_rps;
        let t = solve(veh, Unknown::Shaft)?;
        if t.shaft_rps > max {
            return Err(InputError::invalid(
                &veh.source,
                "propulsion.max_shaft_rps",
                format!(
                    "the design speed {} m/s needs a shaft speed of {:.3} rev/s at trim, above the limit {max} rev/s",
                    veh.trim_speed_mps(), t.shaft_rps
                ),
            )
            .into());
        }
        veh.shaft_rps = t.shaft_rps;
        veh.thrust_n = t.thrust_n;
    } else {
        let t = solve(veh, Unknown::Thrust)?;
        veh.thrust_n = t.thrust_n;
    }
    Ok(())
}

/// The level-flight equilibrium at the vehicle's thrust (or trim shaft speed).
pub fn trim(veh: &Vehicle) -> Result<Trim> {
    solve(veh, Unknown::Speed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicle::file::ParsedVehicle;
    use crate::vehicle::params::PlantProfile;
    use std::path::PathBuf;

    fn path(name: &str) -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("../../vehicles")
            .join(name)
    }

    fn built(name: &str, profile: PlantProfile) -> Vehicle {
        let mut p = ParsedVehicle::from_file(&path(name), None).unwrap();
        p.set_profile(profile);
        p.build().unwrap()
    }

    #[test]
    fn full_trim_balances_all_six_equations_under_the_default_profile() {
        for name in ["remus100.toml", "paper-xrudder.toml"] {
            let v = built(name, PlantProfile::Default);
            assert!(v.active_propeller().is_some(), "{name}");
            let t = trim(&v).unwrap();
            // Measured: at most 1.4e-13 N (paper vehicle, X), 1.5e-15 (REMUS).
            assert!(t.residual_max() < 1e-9, "{name}: {:?}", t.residual);
            assert!(t.depth_rate_mps.abs() < 1e-12, "{name}");
            // The residual is the model's own, recomputed independently of the solver.
            let (_, dn) = model::rigid_derivative_at(
                &v,
                &t.eta,
                &t.nu,
                &t.fins,
                t.shaft_rps,
                &Vector3::zeros(),
            );
            assert!((v.mass_matrix() * dn).amax() < 1e-9, "{name}");
            // The propeller holds the design speed at the trim shaft speed.
            assert!((t.nu[0] - v.design_speed_mps).abs() < 1e-9, "{name}");
            assert_eq!(t.shaft_rps, v.shaft_rps);
            let p = v.active_propeller().unwrap();
            let (x, k) = p.hull_force(v.rho_kgm3, t.nu[0], t.shaft_rps);
            assert!((x - t.thrust_n).abs() < 1e-9 && (k - t.roll_torque_nm).abs() < 1e-12);
        }
    }

    #[test]
    fn remus_full_trim_removes_the_yaw_moment_of_the_vertical_plane_trim() {
        let v = built("remus100.toml", PlantProfile::Default);
        // The vertical-plane trim alone (v = δr = 0) leaves a yaw moment from the fins'
        // differential drag (0.0585 N·m with the constant roll torque; measured 0.05845 N·m with the propeller).
        let z = solve_vertical(&v, Unknown::Speed).unwrap();
        let (_, _, vertical) =
            evaluate(&v, z[0], Unknown::Speed, [z[1], z[2], z[3], z[4], 0.0, 0.0]);
        assert!(vertical.residual[5].abs() > 0.03, "{:?}", vertical.residual);
        let t = trim(&v).unwrap();
        assert!(t.residual[5].abs() < 1e-9 && t.residual[1].abs() < 1e-9);
        // It takes a small rudder and sideslip to hold it.
        assert!(t.virtual_deflection[0] != 0.0 && t.nu[1] != 0.0);
        assert!(t.virtual_deflection[0].abs() < 1f64.to_radians());
    }

    #[test]
    fn paper_profile_trim_of_the_paper_vehicle_is_the_vertical_plane_trim_bit_for_bit() {
        let v = built("paper-xrudder.toml", PlantProfile::Paper);
        assert!(v.active_propeller().is_none());
        let t = trim(&v).unwrap();
        // The values of the vertical-plane trim before the full trim and the propeller
        // existed (commit c7d050c), bit for bit.
        assert_eq!(t.thrust_n.to_bits(), PAPER_THRUST_BITS, "{:e}", t.thrust_n);
        assert_eq!(t.nu[0].to_bits(), 1.543f64.to_bits());
        assert_eq!(
            (t.nu[1], t.virtual_deflection[0], t.shaft_rps),
            (0.0, 0.0, 0.0)
        );
        assert!(t.fins.iter().all(|f| *f == 0.0) && t.eta[4] == 0.0);
        assert_eq!(v.thrust_n.to_bits(), PAPER_THRUST_BITS);
    }

    /// Thrust of the paper vehicle's trim under the paper profile in the code before the
    /// propeller and the full trim (commit c7d050c): its Newton start −X_u|u| u0 u0 =
    /// 2.8 · 1.543 · 1.543 (left to right, = 6.666377199999999 N), where the residual of the
    /// symmetric, neutrally buoyant vehicle is exactly zero, so no step was taken.
    const PAPER_THRUST_BITS: u64 = 4619191691895845695;

    #[test]
    fn a_constant_thrust_file_still_trims() {
        let text = std::fs::read_to_string(path("remus100.toml")).unwrap();
        let mut kept = String::new();
        let mut in_prop = false;
        for l in text.lines() {
            if l.starts_with('[') {
                in_prop = l == "[propulsion]";
            }
            let k = l.split('=').next().unwrap_or("").trim();
            let propeller_key = [
                "model",
                "diameter_m",
                "kt0",
                "kt1",
                "kq0",
                "kq1",
                "wake_fraction",
                "thrust_deduction",
                "shaft_time_constant_s",
                "max_shaft_rps",
            ]
            .contains(&k);
            if !(in_prop && propeller_key) {
                kept.push_str(l);
                kept.push('\n');
            }
        }
        let dir = std::env::temp_dir().join(format!("xrudder-trim-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("remus-constant.toml");
        std::fs::write(&f, kept).unwrap();
        let v = Vehicle::from_file(&f, None).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(v.propeller.is_none() && v.physics.propeller);
        let t = trim(&v).unwrap();
        assert_eq!((t.shaft_rps, v.shaft_rps), (0.0, 0.0));
        assert_eq!(t.roll_torque_nm, -0.543);
        assert!(t.residual_max() < 1e-9, "{:?}", t.residual);
        // Same hull, same roll torque as the propeller file's trim: nearly the same thrust.
        let p = trim(&built("remus100.toml", PlantProfile::Default)).unwrap();
        assert!(
            (t.thrust_n - p.thrust_n).abs() < 1e-2,
            "{} {}",
            t.thrust_n,
            p.thrust_n
        );
    }

    #[test]
    fn the_shaft_state_follows_its_command_only_with_the_propeller_on() {
        use crate::vehicle::model::{derivative_commanded, State, ISHAFT};
        for (profile, on) in [(PlantProfile::Default, true), (PlantProfile::Paper, false)] {
            let v = built("remus100.toml", profile);
            let mut x = State::zeros();
            x[crate::vehicle::model::IU] = 1.5;
            x[ISHAFT] = 10.0;
            let dx = derivative_commanded(&v, &x, &[0.0; 4], 12.0, &Vector3::zeros());
            let want = if on { 2.0 / 1.0 } else { 0.0 };
            assert_eq!(dx[ISHAFT], want, "{profile:?}");
        }
    }
}
