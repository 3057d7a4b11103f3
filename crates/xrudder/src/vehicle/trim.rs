//! Straight, level trim at the design speed: the operating point of the linear models.
//!
//! Unknowns: surge speed u (or the thrust, when it is being chosen), heave w, pitch θ and the
//! virtual stern-plane and roll deflections δs, δp; equations: u̇ = ẇ = q̇ = ṗ = 0 and ż = 0
//! (level flight), with φ = ψ = v = p = q = r = 0. A neutrally buoyant, symmetric vehicle
//! trims at w = θ = δ = 0; REMUS 100, 7 N buoyant, needs a small θ, w and δs.

use nalgebra::{SMatrix, SVector, Vector3, Vector6};

use crate::error::{Error, Result};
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
    /// Thrust, N.
    pub thrust_n: f64,
}

#[derive(Clone, Copy)]
enum Unknown {
    Thrust,
    Speed,
}

fn residual(veh: &Vehicle, z: &SVector<f64, 5>, which: Unknown) -> (SVector<f64, 5>, Trim) {
    let mut v = veh.clone();
    let u = match which {
        Unknown::Thrust => {
            v.thrust_n = z[0];
            veh.design_speed_mps
        }
        Unknown::Speed => z[0],
    };
    let (w, theta, ds, dp) = (z[1], z[2], z[3], z[4]);
    let alloc = veh.allocator();
    let pinv = alloc.pseudo_inverse();
    let fv = pinv * Vector3::new(0.0, ds, dp);
    let fins = [fv[0], fv[1], fv[2], fv[3]];
    let eta = Vector6::new(0.0, 0.0, 0.0, 0.0, theta, 0.0);
    let nu = Vector6::new(u, 0.0, w, 0.0, 0.0, 0.0);
    let (de, dn) = model::rigid_derivative(&v, &eta, &nu, &fins, &Vector3::zeros());
    let r = SVector::<f64, 5>::new(dn[0], dn[2], dn[4], de[2], dn[3]);
    let trim = Trim {
        eta,
        nu,
        fins,
        virtual_deflection: [0.0, ds, dp],
        thrust_n: v.thrust_n,
    };
    (r, trim)
}

fn solve(veh: &Vehicle, which: Unknown) -> Result<Trim> {
    let u0 = veh.design_speed_mps;
    let mut z = SVector::<f64, 5>::zeros();
    z[0] = match which {
        Unknown::Thrust => -veh.hydro.x_uabsu * u0 * u0,
        Unknown::Speed => u0,
    };
    for _ in 0..60 {
        let (r, trim) = residual(veh, &z, which);
        if r.norm() < 1e-11 {
            return check(veh, trim);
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
        let step = j.lu().solve(&r).ok_or_else(|| {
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

/// Choose the thrust that holds the design speed in level flight and store it in `veh`.
pub fn trim_thrust(veh: &mut Vehicle) -> Result<()> {
    let t = solve(veh, Unknown::Thrust)?;
    veh.thrust_n = t.thrust_n;
    Ok(())
}

/// The level-flight equilibrium at the vehicle's thrust.
pub fn trim(veh: &Vehicle) -> Result<Trim> {
    solve(veh, Unknown::Speed)
}
