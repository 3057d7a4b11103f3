//! Vehicle parameter files: TOML read into the typed, checked [`Vehicle`] ("parse, don't
//! validate"). Parsing only parses: it builds no model. A vehicle whose linear derivatives come
//! from a linear-model preset, or whose thrust is not given, is completed afterwards by
//! [`ParsedVehicle::build`] (in [`super::build`]).
//!
//! The file format is documented key by key in `docs/vehicle-file.md` and in the comments of
//! the shipped files `vehicles/paper-xrudder.toml` and `vehicles/remus100.toml`. Inside the
//! library everything is SI and radians; files carry the unit in the key name (`_deg`, `_m`).

use std::collections::BTreeMap;
use std::path::Path;

use nalgebra::Matrix6;
use serde::Deserialize;

use super::params::*;
use crate::error::{Error, InputError, Result};
use crate::input::{read_toml, short, Checker};
use xrudder_core::allocation::Allocator;

/// The largest `physical.mass_kg`, kg (a thousand tonnes: beyond any AUV).
pub const MASS_MAX_KG: f64 = 1e6;
/// The largest `physical.length_m`, m.
pub const LENGTH_MAX_M: f64 = 1e3;
/// The largest moment of inertia and added-mass magnitude, kg m² (and kg, kg m).
pub const INERTIA_MAX_KGM2: f64 = 1e9;
/// The smallest `physical.design_speed_mps`, m/s (the fins need flow).
pub const SPEED_MIN_MPS: f64 = 0.01;
/// The largest `physical.design_speed_mps`, m/s (as `initial.speed_mps`).
pub const SPEED_MAX_MPS: f64 = 20.0;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct VehicleFile {
    name: String,
    #[serde(default)]
    description: String,
    physical: PhysicalFile,
    added_mass: AddedMassFile,
    hydrodynamics: HydroFile,
    propulsion: PropulsionFile,
    fins: FinsFile,
    linear_model: Option<LinearModelFile>,
    controller: ControllerFile,
    profiles: Option<ProfilesFile>,
    envelope: Option<EnvelopeFile>,
}

/// `[envelope]`: the flight envelope (docs/vehicle-file.md, docs/guidance.md).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvelopeFile {
    rated_depth_m: Option<f64>,
    pitch_max_deg: Option<f64>,
    roll_max_deg: Option<f64>,
    depth_min_m: Option<f64>,
    speed_min_fraction: Option<f64>,
}

/// `[profiles.<name>]`: what a plant profile changes in the vehicle.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfilesFile {
    paper: Option<ProfileFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProfileFile {
    hydrodynamics: Option<QuadraticFile>,
}

/// The quadratic (cross-flow) damping a profile may set: the nonlinear extension of a vehicle
/// whose linear part is calibrated, which vanishes in the linearisation.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct QuadraticFile {
    y_vabsv: Option<f64>,
    y_rabsr: Option<f64>,
    z_wabsw: Option<f64>,
    z_qabsq: Option<f64>,
    k_pabsp: Option<f64>,
    m_wabsw: Option<f64>,
    m_qabsq: Option<f64>,
    n_vabsv: Option<f64>,
    n_rabsr: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PhysicalFile {
    mass_kg: f64,
    length_m: f64,
    rho_kgm3: f64,
    #[serde(default = "default_g")]
    g_mps2: f64,
    buoyancy_n: Option<f64>,
    z_g_m: f64,
    ix_kgm2: f64,
    iy_kgm2: f64,
    iz_kgm2: f64,
    design_speed_mps: f64,
    diameter_m: Option<f64>,
}

fn default_g() -> f64 {
    9.81
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AddedMassFile {
    x_udot_kg: f64,
    y_vdot_kg: f64,
    z_wdot_kg: f64,
    k_pdot_kgm2: f64,
    m_qdot_kgm2: f64,
    n_rdot_kgm2: f64,
    y_rdot_kgm: f64,
    n_vdot_kgm: f64,
    z_qdot_kgm: f64,
    m_wdot_kgm: f64,
    coriolis: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HydroFile {
    linear_from: String,
    x_uabsu: f64,
    y_vabsv: f64,
    y_rabsr: f64,
    z_wabsw: f64,
    z_qabsq: f64,
    k_pabsp: f64,
    m_wabsw: f64,
    m_qabsq: f64,
    n_vabsv: f64,
    n_rabsr: f64,
    y_uv: Option<f64>,
    y_ur: Option<f64>,
    z_uw: Option<f64>,
    z_uq: Option<f64>,
    m_uw: Option<f64>,
    m_uq: Option<f64>,
    n_uv: Option<f64>,
    n_ur: Option<f64>,
    #[serde(default)]
    x_wq: f64,
    #[serde(default)]
    x_qq: f64,
    #[serde(default)]
    x_vr: f64,
    #[serde(default)]
    x_rr: f64,
    #[serde(default)]
    y_wp: f64,
    #[serde(default)]
    y_pq: f64,
    #[serde(default)]
    z_vp: f64,
    #[serde(default)]
    z_rp: f64,
    #[serde(default)]
    m_vp: f64,
    #[serde(default)]
    m_rp: f64,
    #[serde(default)]
    n_wp: f64,
    #[serde(default)]
    n_pq: f64,
    #[serde(default)]
    k_p: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PropulsionFile {
    model: Option<String>,
    thrust_n: Option<f64>,
    #[serde(default)]
    roll_torque_nm: f64,
    // "propeller" model
    diameter_m: Option<f64>,
    kt0: Option<f64>,
    kt1: Option<f64>,
    kq0: Option<f64>,
    kq1: Option<f64>,
    wake_fraction: Option<f64>,
    thrust_deduction: Option<f64>,
    shaft_time_constant_s: Option<f64>,
    max_shaft_rps: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FinsFile {
    model: String,
    max_deg: f64,
    rate_max_dps: f64,
    time_constant_s: f64,
    #[serde(deserialize_with = "crate::input::exact")]
    roll_angles_deg: [f64; N_FINS],
    #[serde(deserialize_with = "crate::input::exact")]
    deflection_sign: [f64; N_FINS],
    #[serde(
        default = "unit_effectiveness",
        deserialize_with = "crate::input::exact"
    )]
    effectiveness: [f64; N_FINS],
    // "virtual" model
    z_ds_n: Option<f64>,
    m_ds_nm: Option<f64>,
    y_dr_n: Option<f64>,
    n_dr_nm: Option<f64>,
    k_dp_nm: Option<f64>,
    x_dd_n: Option<f64>,
    // "lift" model
    x_m: Option<f64>,
    radius_m: Option<f64>,
    area_m2: Option<f64>,
    lift_slope_per_rad: Option<f64>,
    drag_coefficient_0: Option<f64>,
    drag_coefficient_per_rad2: Option<f64>,
    inflow: Option<bool>,
    // stall (both models)
    stall_deg: Option<f64>,
    stall_drop_deg: Option<f64>,
    post_stall_fraction: Option<f64>,
    stall_lever_m: Option<f64>,
}

/// The largest `fins.stall_deg` + `fins.stall_drop_deg`, degrees: the flat-plate part of the
/// stall curve, sin 2α / sin 2(α_s + Δ), must start before its 45° peak.
pub const STALL_END_MAX_DEG: f64 = 44.0;

/// `fins.stall_drop_deg` when absent, degrees.
pub const STALL_DROP_DEFAULT_DEG: f64 = 5.0;

/// `fins.post_stall_fraction` when absent.
pub const POST_STALL_FRACTION_DEFAULT: f64 = 0.5;

/// `fins.stall_lever_m` when absent, as a fraction of `physical.length_m` aft of the centre
/// of buoyancy (a tail at the stern of a hull whose centre of buoyancy is near mid-length:
/// REMUS's fins sit 0.48 L aft).
pub const STALL_LEVER_DEFAULT_LENGTHS: f64 = 0.45;

fn unit_effectiveness() -> [f64; N_FINS] {
    [1.0; N_FINS]
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LinearModelFile {
    preset: String,
    presets: BTreeMap<String, LinearCoefficients>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerFile {
    vertical: VerticalWeightsFile,
    horizontal: HorizontalWeightsFile,
    roll: RollWeightsFile,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct VerticalWeightsFile {
    w_max_mps: f64,
    q_max_radps: f64,
    pitch_max_deg: f64,
    depth_max_m: f64,
    stern_max_deg: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct HorizontalWeightsFile {
    v_max_mps: f64,
    r_max_radps: f64,
    heading_max_deg: f64,
    rudder_max_deg: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RollWeightsFile {
    p_max_radps: f64,
    roll_max_deg: f64,
    roll_fin_max_deg: f64,
}

/// A vehicle file read and checked, not yet built: for a file with `linear_from =
/// "linear-model"` the linear derivatives are still to be calibrated, and the shaft speed of
/// an active propeller, or the thrust of a file without `propulsion.thrust_n`, still needs
/// its trim. [`ParsedVehicle::build`] does both.
#[derive(Debug, Clone)]
pub struct ParsedVehicle {
    pub(super) vehicle: Vehicle,
}

impl ParsedVehicle {
    /// Read and check a vehicle file. `preset` overrides the file's `linear_model.preset`.
    pub fn from_file(path: &Path, preset: Option<&str>) -> Result<ParsedVehicle> {
        let file: VehicleFile = read_toml(path)?;
        Ok(ParsedVehicle {
            vehicle: Vehicle::from_schema(file, path, preset)?,
        })
    }

    /// Read and check vehicle TOML `text` as if it had been read from `path` (errors name
    /// `path`): what `xrudder estimate` checks its file with before writing it.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<ParsedVehicle> {
        let file: VehicleFile = crate::input::parse_toml(text, path)?;
        Ok(ParsedVehicle {
            vehicle: Vehicle::from_schema(file, path, None)?,
        })
    }

    /// Put the plant under `profile` before it is built (the trim depends on it).
    pub fn set_profile(&mut self, profile: PlantProfile) {
        self.vehicle.set_profile(profile);
    }

    /// The vehicle as read, before calibration and trim.
    pub fn as_read(&self) -> &Vehicle {
        &self.vehicle
    }
}

impl Vehicle {
    fn from_schema(f: VehicleFile, path: &Path, preset: Option<&str>) -> Result<Vehicle> {
        let c = Checker::new(path);
        let p = &f.physical;
        // Upper bounds far beyond any AUV keep every product of the mass matrix, the weights
        // and the trim finite (docs/vehicle-file.md).
        let mass = c.positive("physical.mass_kg", p.mass_kg)?;
        c.range("physical.mass_kg", mass, 0.0, MASS_MAX_KG)?;
        let length = c.positive("physical.length_m", p.length_m)?;
        c.range("physical.length_m", length, 0.0, LENGTH_MAX_M)?;
        let rho = c.range("physical.rho_kgm3", p.rho_kgm3, 500.0, 2000.0)?;
        let g = c.range("physical.g_mps2", p.g_mps2, 0.1, 100.0)?;
        let weight = mass * g;
        let buoyancy = match p.buoyancy_n {
            Some(b) => c.positive("physical.buoyancy_n", b)?,
            None => weight,
        };
        c.finite("physical.z_g_m", p.z_g_m)?;
        if p.z_g_m.abs() > length {
            return Err(InputError::invalid(
                path,
                "physical.z_g_m",
                format!(
                    "must be within ±physical.length_m = ±{} m, got {}",
                    short(length),
                    short(p.z_g_m)
                ),
            )
            .into());
        }
        let z_g = p.z_g_m;
        let inertia = |k: &str, v: f64| -> Result<f64> {
            c.positive(k, v)?;
            c.range(k, v, 0.0, INERTIA_MAX_KGM2)
        };
        let ix = inertia("physical.ix_kgm2", p.ix_kgm2)?;
        let iy = inertia("physical.iy_kgm2", p.iy_kgm2)?;
        let iz = inertia("physical.iz_kgm2", p.iz_kgm2)?;
        let u0 = c.positive("physical.design_speed_mps", p.design_speed_mps)?;
        c.range(
            "physical.design_speed_mps",
            u0,
            SPEED_MIN_MPS,
            SPEED_MAX_MPS,
        )?;

        let mut m_rb = Matrix6::zeros();
        m_rb[(0, 0)] = mass;
        m_rb[(1, 1)] = mass;
        m_rb[(2, 2)] = mass;
        // Inertia about the centre of buoyancy (the body origin): parallel axis from the CG.
        m_rb[(3, 3)] = ix + mass * z_g * z_g;
        m_rb[(4, 4)] = iy + mass * z_g * z_g;
        m_rb[(5, 5)] = iz;
        // r_g = (0, 0, z_g): M_RB = [[m I, −m S(r_g)], [m S(r_g), I_o]].
        m_rb[(0, 4)] = mass * z_g;
        m_rb[(4, 0)] = mass * z_g;
        m_rb[(1, 3)] = -mass * z_g;
        m_rb[(3, 1)] = -mass * z_g;

        let a = &f.added_mass;
        let am = |k: &str, v: f64| -> Result<f64> {
            let key = format!("added_mass.{k}");
            c.nonpositive(&key, v)?;
            c.range(&key, v, -INERTIA_MAX_KGM2, 0.0)
        };
        let cross = |k: &str, v: f64| {
            c.range(
                &format!("added_mass.{k}"),
                v,
                -INERTIA_MAX_KGM2,
                INERTIA_MAX_KGM2,
            )
        };
        let mut m_a = Matrix6::zeros();
        m_a[(0, 0)] = -am("x_udot_kg", a.x_udot_kg)?;
        m_a[(1, 1)] = -am("y_vdot_kg", a.y_vdot_kg)?;
        m_a[(2, 2)] = -am("z_wdot_kg", a.z_wdot_kg)?;
        m_a[(3, 3)] = -am("k_pdot_kgm2", a.k_pdot_kgm2)?;
        m_a[(4, 4)] = -am("m_qdot_kgm2", a.m_qdot_kgm2)?;
        m_a[(5, 5)] = -am("n_rdot_kgm2", a.n_rdot_kgm2)?;
        let y_rdot = cross("y_rdot_kgm", a.y_rdot_kgm)?;
        let n_vdot = cross("n_vdot_kgm", a.n_vdot_kgm)?;
        let z_qdot = cross("z_qdot_kgm", a.z_qdot_kgm)?;
        let m_wdot = cross("m_wdot_kgm", a.m_wdot_kgm)?;
        m_a[(1, 5)] = -y_rdot;
        m_a[(5, 1)] = -n_vdot;
        m_a[(2, 4)] = -z_qdot;
        m_a[(4, 2)] = -m_wdot;
        let m_total = m_rb + m_a;
        for (a, b, va, vb) in [
            ("y_rdot_kgm", "n_vdot_kgm", y_rdot, n_vdot),
            ("z_qdot_kgm", "m_wdot_kgm", z_qdot, m_wdot),
        ] {
            if (va - vb).abs() > 1e-9 * va.abs().max(vb.abs()) {
                return Err(InputError::invalid(
                    path,
                    format!("added_mass.{a}"),
                    format!(
                        "the mass matrix must be symmetric: added_mass.{a} ({}) must equal added_mass.{b} ({})",
                        short(va),
                        short(vb)
                    ),
                )
                .into());
            }
        }
        if m_total.cholesky().is_none() {
            return Err(InputError::invalid(
                path,
                "added_mass",
                "the mass matrix M_RB + M_A is not positive definite (not invertible as a mass matrix): check the cross terms added_mass.y_rdot_kgm, added_mass.z_qdot_kgm and physical.z_g_m against the diagonal (physical.mass_kg, physical.ix_kgm2, physical.iy_kgm2, physical.iz_kgm2 and the added-mass diagonal)",
            )
            .into());
        }
        let m_inv = m_total.try_inverse().ok_or_else(|| {
            Error::from(InputError::invalid(
                path,
                "added_mass",
                "the mass matrix M_RB + M_A is singular",
            ))
        })?;

        let h = &f.hydrodynamics;
        let calibrated = match h.linear_from.as_str() {
            "coefficients" => false,
            "linear-model" => true,
            other => {
                return Err(InputError::invalid(
                    path,
                    "hydrodynamics.linear_from",
                    format!(
                        "unknown value \"{other}\": expected \"coefficients\" or \"linear-model\""
                    ),
                )
                .into())
            }
        };
        let lin = |k: &str, v: Option<f64>| -> Result<f64> {
            let key = format!("hydrodynamics.{k}");
            if calibrated {
                c.absent(
                    &key,
                    v,
                    "when hydrodynamics.linear_from = \"linear-model\" (it is computed from the linear model)",
                )?;
                Ok(0.0)
            } else {
                c.required(&key, v, "when hydrodynamics.linear_from = \"coefficients\"")
            }
        };
        let q = |k: &str, v: f64| c.finite(&format!("hydrodynamics.{k}"), v);
        let hydro = Hydro {
            x_uabsu: c.nonpositive("hydrodynamics.x_uabsu", h.x_uabsu)?,
            x_wq: q("x_wq", h.x_wq)?,
            x_qq: q("x_qq", h.x_qq)?,
            x_vr: q("x_vr", h.x_vr)?,
            x_rr: q("x_rr", h.x_rr)?,
            y_vabsv: c.nonpositive("hydrodynamics.y_vabsv", h.y_vabsv)?,
            y_rabsr: q("y_rabsr", h.y_rabsr)?,
            y_uv: lin("y_uv", h.y_uv)?,
            y_ur: lin("y_ur", h.y_ur)?,
            y_wp: q("y_wp", h.y_wp)?,
            y_pq: q("y_pq", h.y_pq)?,
            z_wabsw: c.nonpositive("hydrodynamics.z_wabsw", h.z_wabsw)?,
            z_qabsq: q("z_qabsq", h.z_qabsq)?,
            z_uw: lin("z_uw", h.z_uw)?,
            z_uq: lin("z_uq", h.z_uq)?,
            z_vp: q("z_vp", h.z_vp)?,
            z_rp: q("z_rp", h.z_rp)?,
            z_theta: 0.0,
            k_pabsp: c.nonpositive("hydrodynamics.k_pabsp", h.k_pabsp)?,
            k_p: c.nonpositive("hydrodynamics.k_p", h.k_p)?,
            m_wabsw: q("m_wabsw", h.m_wabsw)?,
            m_qabsq: c.nonpositive("hydrodynamics.m_qabsq", h.m_qabsq)?,
            m_uw: lin("m_uw", h.m_uw)?,
            m_uq: lin("m_uq", h.m_uq)?,
            m_vp: q("m_vp", h.m_vp)?,
            m_rp: q("m_rp", h.m_rp)?,
            m_theta: 0.0,
            n_vabsv: q("n_vabsv", h.n_vabsv)?,
            n_rabsr: c.nonpositive("hydrodynamics.n_rabsr", h.n_rabsr)?,
            n_uv: lin("n_uv", h.n_uv)?,
            n_ur: lin("n_ur", h.n_ur)?,
            n_wp: q("n_wp", h.n_wp)?,
            n_pq: q("n_pq", h.n_pq)?,
        };

        let paper_damping = match f
            .profiles
            .as_ref()
            .and_then(|p| p.paper.as_ref())
            .and_then(|p| p.hydrodynamics.as_ref())
        {
            None => QuadraticDamping::of(&hydro),
            Some(o) => {
                let k = |n: &str| format!("profiles.paper.hydrodynamics.{n}");
                let d = QuadraticDamping::of(&hydro);
                let neg = |n: &str, v: Option<f64>, base: f64| -> Result<f64> {
                    v.map_or(Ok(base), |v| c.nonpositive(&k(n), v))
                };
                let fin = |n: &str, v: Option<f64>, base: f64| -> Result<f64> {
                    v.map_or(Ok(base), |v| c.finite(&k(n), v))
                };
                QuadraticDamping {
                    y_vabsv: neg("y_vabsv", o.y_vabsv, d.y_vabsv)?,
                    y_rabsr: fin("y_rabsr", o.y_rabsr, d.y_rabsr)?,
                    z_wabsw: neg("z_wabsw", o.z_wabsw, d.z_wabsw)?,
                    z_qabsq: fin("z_qabsq", o.z_qabsq, d.z_qabsq)?,
                    k_pabsp: neg("k_pabsp", o.k_pabsp, d.k_pabsp)?,
                    m_wabsw: fin("m_wabsw", o.m_wabsw, d.m_wabsw)?,
                    m_qabsq: neg("m_qabsq", o.m_qabsq, d.m_qabsq)?,
                    n_vabsv: fin("n_vabsv", o.n_vabsv, d.n_vabsv)?,
                    n_rabsr: neg("n_rabsr", o.n_rabsr, d.n_rabsr)?,
                }
            }
        };
        let profile_damping = ProfileDamping {
            default: QuadraticDamping::of(&hydro),
            paper: paper_damping,
        };

        let (thrust_n, thrust_from_file) = match f.propulsion.thrust_n {
            Some(t) => (c.finite("propulsion.thrust_n", t)?, true),
            None => (0.0, false),
        };
        let roll_torque = c.finite("propulsion.roll_torque_nm", f.propulsion.roll_torque_nm)?;
        let propeller = Self::propeller(&c, &f.propulsion)?;

        let fins = Self::fins(&c, &f.fins, calibrated, f.physical.length_m)?;
        let effectiveness_matrix = effectiveness_matrix(&fins);
        let Some(allocator) = Allocator::new(effectiveness_matrix, fins.max_rad) else {
            return Err(InputError::invalid(
                path,
                "fins.roll_angles_deg",
                "this fin layout cannot produce pitch, yaw and roll moments independently (effectiveness matrix not of rank 3)",
            )
            .into());
        };

        let (preset_name, linear) = match (&f.linear_model, calibrated) {
            (None, true) => {
                return Err(InputError::invalid(
                    path,
                    "linear_model",
                    "missing: required when hydrodynamics.linear_from = \"linear-model\"",
                )
                .into())
            }
            (None, false) => {
                if let Some(p) = preset {
                    return Err(InputError::invalid(
                        path,
                        "linear_model.preset",
                        format!("preset \"{p}\" was asked for, but this vehicle has no linear-model presets"),
                    )
                    .into());
                }
                (None, None)
            }
            (Some(lm), _) => {
                let name = preset.unwrap_or(&lm.preset).to_string();
                let Some(coeffs) = lm.presets.get(&name) else {
                    let known: Vec<&str> = lm.presets.keys().map(String::as_str).collect();
                    return Err(InputError::invalid(
                        path,
                        "linear_model.preset",
                        format!(
                            "unknown preset \"{name}\": this file defines {}",
                            known.join(", ")
                        ),
                    )
                    .into());
                };
                let key = format!("linear_model.presets.{name}");
                for (k, v) in [
                    ("av11", coeffs.av11),
                    ("av12", coeffs.av12),
                    ("av13", coeffs.av13),
                    ("av21", coeffs.av21),
                    ("av22", coeffs.av22),
                    ("av23", coeffs.av23),
                    ("bv1", coeffs.bv1),
                    ("bv2", coeffs.bv2),
                    ("ah11", coeffs.ah11),
                    ("ah12", coeffs.ah12),
                    ("ah21", coeffs.ah21),
                    ("ah22", coeffs.ah22),
                    ("bh1", coeffs.bh1),
                    ("bh2", coeffs.bh2),
                ] {
                    c.finite(&format!("{key}.{k}"), v)?;
                }
                (Some(name), Some(*coeffs))
            }
        };

        let diameter = match p.diameter_m {
            Some(d) => {
                let d = c.positive("physical.diameter_m", d)?;
                Some(c.range("physical.diameter_m", d, 0.0, length)?)
            }
            None => None,
        };
        let hull = HullGeometry::new(length, buoyancy, rho, g, &m_a, diameter);

        let cw = &f.controller;
        let controller = ControllerWeights {
            vertical: vertical_weights(&c, "controller.vertical", &cw.vertical)?,
            horizontal: horizontal_weights(&c, "controller.horizontal", &cw.horizontal)?,
            roll: roll_weights(&c, "controller.roll", &cw.roll)?,
        };

        let envelope = envelope(&c, f.envelope.as_ref(), length)?;

        Ok(Vehicle {
            envelope,
            plant_speed_mps: None,
            name: f.name,
            description: f.description,
            source: path.to_path_buf(),
            mass_kg: mass,
            length_m: length,
            rho_kgm3: rho,
            g_mps2: g,
            weight_n: weight,
            buoyancy_n: buoyancy,
            z_g_m: z_g,
            design_speed_mps: u0,
            m_rb,
            m_a,
            m_inv,
            added_mass_coriolis: a.coriolis,
            hydro,
            thrust_n,
            thrust_from_file,
            roll_torque_nm: roll_torque,
            propeller,
            shaft_rps: 0.0,
            fins,
            effectiveness_matrix,
            allocator,
            preset: preset_name,
            linear,
            calibrated,
            controller,
            profile: PlantProfile::Default,
            physics: PlantProfile::Default.physics(),
            profile_damping,
            hull,
        })
    }

    fn stall(
        c: &Checker,
        f: &FinsFile,
        virtual_model: bool,
        length: f64,
    ) -> Result<Option<FinStall>> {
        let lever_why =
            "for fins.model = \"lift\" (the per-fin model takes the inflow at the fin itself)";
        if !virtual_model {
            c.absent("fins.stall_lever_m", f.stall_lever_m, lever_why)?;
        }
        let Some(stall) = f.stall_deg else {
            let why = "without fins.stall_deg (the fins do not stall)";
            c.absent("fins.stall_drop_deg", f.stall_drop_deg, why)?;
            c.absent("fins.post_stall_fraction", f.post_stall_fraction, why)?;
            c.absent("fins.stall_lever_m", f.stall_lever_m, why)?;
            return Ok(None);
        };
        let stall = c.range("fins.stall_deg", stall, 1.0, STALL_END_MAX_DEG - 0.5)?;
        let drop_deg = f.stall_drop_deg.unwrap_or(STALL_DROP_DEFAULT_DEG);
        let drop = c.range("fins.stall_drop_deg", drop_deg, 0.5, STALL_END_MAX_DEG)?;
        if stall + drop > STALL_END_MAX_DEG {
            // A rule on the pair: name both (and say when the drop is the default).
            let given = if f.stall_drop_deg.is_some() {
                ""
            } else {
                " (its default)"
            };
            return Err(InputError::invalid(
                c.file,
                "fins.stall_drop_deg",
                format!(
                    "{drop}{given} with key `fins.stall_deg` = {stall}: the fall must end by \
                     {STALL_END_MAX_DEG} deg (fins.stall_deg + fins.stall_drop_deg), so \
                     fins.stall_drop_deg can be at most {}",
                    STALL_END_MAX_DEG - stall
                ),
            )
            .into());
        }
        let post = c.range(
            "fins.post_stall_fraction",
            f.post_stall_fraction.unwrap_or(POST_STALL_FRACTION_DEFAULT),
            0.0,
            1.0,
        )?;
        let lever = match f.stall_lever_m {
            Some(l) => c.range("fins.stall_lever_m", l, 1e-3, 10.0 * length)?,
            None => STALL_LEVER_DEFAULT_LENGTHS * length,
        };
        Ok(Some(FinStall {
            angle_rad: stall.to_radians(),
            drop_rad: drop.to_radians(),
            post_fraction: post,
            lever_m: lever,
        }))
    }

    /// `[propulsion]`: `model = "constant"` (the default) or `"propeller"` with its curve.
    fn propeller(c: &Checker, f: &PropulsionFile) -> Result<Option<Propeller>> {
        let keys = [
            ("propulsion.diameter_m", f.diameter_m),
            ("propulsion.kt0", f.kt0),
            ("propulsion.kt1", f.kt1),
            ("propulsion.kq0", f.kq0),
            ("propulsion.kq1", f.kq1),
            ("propulsion.wake_fraction", f.wake_fraction),
            ("propulsion.thrust_deduction", f.thrust_deduction),
            ("propulsion.shaft_time_constant_s", f.shaft_time_constant_s),
            ("propulsion.max_shaft_rps", f.max_shaft_rps),
        ];
        match f.model.as_deref().unwrap_or("constant") {
            "constant" => {
                for (k, v) in keys {
                    c.absent(
                        k,
                        v,
                        "for propulsion.model = \"constant\" (it is a key of the \"propeller\" model)",
                    )?;
                }
                Ok(None)
            }
            "propeller" => {
                let need = |k: &str, v: Option<f64>, lo: f64, hi: f64| -> Result<f64> {
                    let key = format!("propulsion.{k}");
                    let v = c.required(&key, v, "for propulsion.model = \"propeller\"")?;
                    c.range(&key, v, lo, hi)
                };
                Ok(Some(Propeller {
                    diameter_m: c.positive(
                        "propulsion.diameter_m",
                        need("diameter_m", f.diameter_m, 0.0, 10.0)?,
                    )?,
                    kt0: c.positive("propulsion.kt0", need("kt0", f.kt0, 0.0, 2.0)?)?,
                    kt1: need("kt1", f.kt1, -10.0, 10.0)?,
                    kq0: c.positive("propulsion.kq0", need("kq0", f.kq0, 0.0, 2.0)?)?,
                    kq1: need("kq1", f.kq1, -10.0, 10.0)?,
                    wake_fraction: need("wake_fraction", f.wake_fraction, 0.0, 0.9)?,
                    thrust_deduction: need("thrust_deduction", f.thrust_deduction, 0.0, 0.9)?,
                    shaft_time_constant_s: need(
                        "shaft_time_constant_s",
                        f.shaft_time_constant_s,
                        1e-3,
                        100.0,
                    )?,
                    max_shaft_rps: c.positive(
                        "propulsion.max_shaft_rps",
                        need("max_shaft_rps", f.max_shaft_rps, 0.0, 1000.0)?,
                    )?,
                }))
            }
            other => Err(InputError::invalid(
                c.file,
                "propulsion.model",
                format!("unknown value \"{other}\": expected \"constant\" or \"propeller\""),
            )
            .into()),
        }
    }

    fn fins(c: &Checker, f: &FinsFile, calibrated: bool, length: f64) -> Result<Fins> {
        let max_deg = c.range("fins.max_deg", f.max_deg, 1e-3, 90.0)?;
        let rate = c.positive("fins.rate_max_dps", f.rate_max_dps)?;
        let tau = c.range("fins.time_constant_s", f.time_constant_s, 1e-3, 10.0)?;
        let mut roll_angle_rad = [0.0; N_FINS];
        let mut sign = [0.0; N_FINS];
        let mut eff = [0.0; N_FINS];
        for i in 0..N_FINS {
            roll_angle_rad[i] = c
                .finite(&format!("fins.roll_angles_deg[{i}]"), f.roll_angles_deg[i])?
                .to_radians();
            let s = f.deflection_sign[i];
            if s != 1.0 && s != -1.0 {
                return Err(InputError::invalid(
                    c.file,
                    format!("fins.deflection_sign[{i}]"),
                    format!("must be 1 or -1, got {}", short(s)),
                )
                .into());
            }
            sign[i] = s;
            eff[i] = c.range(
                &format!("fins.effectiveness[{i}]"),
                f.effectiveness[i],
                0.0,
                1.0,
            )?;
        }
        let model = match f.model.as_str() {
            "virtual" => {
                let why = "for fins.model = \"virtual\" (it is a key of the \"lift\" model)";
                for (k, v) in [
                    ("fins.x_m", f.x_m),
                    ("fins.radius_m", f.radius_m),
                    ("fins.area_m2", f.area_m2),
                    ("fins.lift_slope_per_rad", f.lift_slope_per_rad),
                    ("fins.drag_coefficient_0", f.drag_coefficient_0),
                    (
                        "fins.drag_coefficient_per_rad2",
                        f.drag_coefficient_per_rad2,
                    ),
                    ("fins.inflow", f.inflow.map(f64::from)),
                ] {
                    c.absent(k, v, why)?;
                }
                if let Some(i) = eff.iter().position(|e| calibrated && *e != 1.0) {
                    return Err(InputError::invalid(
                        c.file,
                        format!("fins.effectiveness[{i}]"),
                        "must be 1 for every fin when hydrodynamics.linear_from = \"linear-model\" (the linear model describes the healthy vehicle; inject fin faults from a scenario)",
                    )
                    .into());
                }
                let deriv = |k: &str, v: Option<f64>| -> Result<f64> {
                    let key = format!("fins.{k}");
                    if calibrated {
                        c.absent(&key, v, "when hydrodynamics.linear_from = \"linear-model\" (it is computed from the linear model)")?;
                        Ok(0.0)
                    } else {
                        c.required(&key, v, "for fins.model = \"virtual\"")
                    }
                };
                FinModel::Virtual {
                    z_ds: deriv("z_ds_n", f.z_ds_n)?,
                    m_ds: deriv("m_ds_nm", f.m_ds_nm)?,
                    y_dr: deriv("y_dr_n", f.y_dr_n)?,
                    n_dr: deriv("n_dr_nm", f.n_dr_nm)?,
                    k_dp: c.required("fins.k_dp_nm", f.k_dp_nm, "for fins.model = \"virtual\"")?,
                    x_dd: c.required("fins.x_dd_n", f.x_dd_n, "for fins.model = \"virtual\"")?,
                }
            }
            "lift" => {
                if calibrated {
                    return Err(InputError::invalid(
                        c.file,
                        "fins.model",
                        "\"lift\" cannot be combined with hydrodynamics.linear_from = \"linear-model\" (use \"virtual\")",
                    )
                    .into());
                }
                let why = "for fins.model = \"lift\" (it is a key of the \"virtual\" model)";
                for (k, v) in [
                    ("fins.z_ds_n", f.z_ds_n),
                    ("fins.m_ds_nm", f.m_ds_nm),
                    ("fins.y_dr_n", f.y_dr_n),
                    ("fins.n_dr_nm", f.n_dr_nm),
                    ("fins.k_dp_nm", f.k_dp_nm),
                    ("fins.x_dd_n", f.x_dd_n),
                ] {
                    c.absent(k, v, why)?;
                }
                let need = |k: &str, v: Option<f64>| {
                    c.required(&format!("fins.{k}"), v, "for fins.model = \"lift\"")
                };
                FinModel::Lift {
                    x: need("x_m", f.x_m)?,
                    radius: c.positive("fins.radius_m", need("radius_m", f.radius_m)?)?,
                    area: c.positive("fins.area_m2", need("area_m2", f.area_m2)?)?,
                    cl_alpha: c.positive(
                        "fins.lift_slope_per_rad",
                        need("lift_slope_per_rad", f.lift_slope_per_rad)?,
                    )?,
                    cd0: need("drag_coefficient_0", f.drag_coefficient_0)?,
                    cd2: need("drag_coefficient_per_rad2", f.drag_coefficient_per_rad2)?,
                    inflow: f.inflow.unwrap_or(true),
                }
            }
            other => {
                return Err(InputError::invalid(
                    c.file,
                    "fins.model",
                    format!("unknown value \"{other}\": expected \"virtual\" or \"lift\""),
                )
                .into())
            }
        };
        Ok(Fins {
            model,
            max_rad: max_deg.to_radians(),
            rate_max_radps: rate.to_radians(),
            time_constant_s: tau,
            roll_angle_rad,
            roll_trig: Fins::roll_trig_of(&roll_angle_rad),
            sign,
            effectiveness: eff,
            faults: PlantFinFaults::default(),
            stall: Self::stall(c, f, matches!(model, FinModel::Virtual { .. }), length)?,
        })
    }
}

/// The range of a Bryson maximum (`controller.*`): its inverse square is a weight, so a
/// tiny or huge maximum would overflow the design.
pub const BRYSON_RANGE: (f64, f64) = (1e-6, 1e6);

fn bryson(c: &Checker, key: &str, v: f64) -> Result<f64> {
    c.positive(key, v)?;
    c.range(key, v, BRYSON_RANGE.0, BRYSON_RANGE.1)
}

pub(crate) fn vertical_weights(
    c: &Checker,
    key: &str,
    w: &VerticalWeightsFile,
) -> Result<PlaneWeights> {
    let k = |n: &str| format!("{key}.{n}");
    Ok(PlaneWeights {
        state_max: [
            bryson(c, &k("w_max_mps"), w.w_max_mps)?,
            bryson(c, &k("q_max_radps"), w.q_max_radps)?,
            bryson(c, &k("pitch_max_deg"), w.pitch_max_deg)?.to_radians(),
            bryson(c, &k("depth_max_m"), w.depth_max_m)?,
        ],
        n: 4,
        input_max: bryson(c, &k("stern_max_deg"), w.stern_max_deg)?.to_radians(),
    })
}

pub(crate) fn horizontal_weights(
    c: &Checker,
    key: &str,
    w: &HorizontalWeightsFile,
) -> Result<PlaneWeights> {
    let k = |n: &str| format!("{key}.{n}");
    Ok(PlaneWeights {
        state_max: [
            bryson(c, &k("v_max_mps"), w.v_max_mps)?,
            bryson(c, &k("r_max_radps"), w.r_max_radps)?,
            bryson(c, &k("heading_max_deg"), w.heading_max_deg)?.to_radians(),
            1.0,
        ],
        n: 3,
        input_max: bryson(c, &k("rudder_max_deg"), w.rudder_max_deg)?.to_radians(),
    })
}

pub(crate) fn roll_weights(c: &Checker, key: &str, w: &RollWeightsFile) -> Result<PlaneWeights> {
    let k = |n: &str| format!("{key}.{n}");
    Ok(PlaneWeights {
        state_max: [
            bryson(c, &k("p_max_radps"), w.p_max_radps)?,
            bryson(c, &k("roll_max_deg"), w.roll_max_deg)?.to_radians(),
            1.0,
            1.0,
        ],
        n: 2,
        input_max: bryson(c, &k("roll_fin_max_deg"), w.roll_fin_max_deg)?.to_radians(),
    })
}

/// `[envelope]` with its defaults (docs/vehicle-file.md): |pitch|, |roll| ≤ 30°, depth ≥
/// 0.5 m, speed ≥ 40 % of the design speed; `rated_depth_m` is required in the table (a file
/// without the table has no rated depth).
fn envelope(c: &Checker, f: Option<&EnvelopeFile>, length: f64) -> Result<Envelope> {
    let d = Envelope::default();
    let Some(f) = f else {
        return Ok(d);
    };
    let rated = c.required(
        "envelope.rated_depth_m",
        f.rated_depth_m,
        "in [envelope]: the vehicle's rated depth, m",
    )?;
    let rated = c.range("envelope.rated_depth_m", rated, 0.0, 11_000.0)?;
    let angle = |key: &str, v: Option<f64>, default: f64| -> Result<f64> {
        match v {
            Some(v) => Ok(c.range(key, v, 1.0, 85.0)?.to_radians()),
            None => Ok(default),
        }
    };
    let pitch = angle("envelope.pitch_max_deg", f.pitch_max_deg, d.pitch_max_rad)?;
    let roll = angle("envelope.roll_max_deg", f.roll_max_deg, d.roll_max_rad)?;
    let depth_min = match f.depth_min_m {
        // Its relation to the rated depth is checked below, naming both keys.
        Some(v) => c.range("envelope.depth_min_m", v, 0.0, 11_000.0)?,
        None => d.depth_min_m,
    };
    if depth_min >= rated {
        return Err(InputError::invalid(
            c.file,
            "envelope.rated_depth_m",
            format!(
                "must be deeper than envelope.depth_min_m = {} m, got {} m",
                short(depth_min),
                short(rated)
            ),
        )
        .into());
    }
    let speed = match f.speed_min_fraction {
        Some(v) => c.range("envelope.speed_min_fraction", v, 0.0, 0.95)?,
        None => d.speed_min_fraction,
    };
    let _ = length;
    Ok(Envelope {
        pitch_max_rad: pitch,
        roll_max_rad: roll,
        depth_min_m: depth_min,
        rated_depth_m: Some(rated),
        speed_min_fraction: speed,
    })
}
