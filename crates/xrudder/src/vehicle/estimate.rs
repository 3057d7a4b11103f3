//! First estimates of a vehicle's coefficients from its geometry (`xrudder estimate`).
//!
//! A geometry file (`docs/geometry.md`, shipped: `vehicles/geometry/remus100.toml`) gives a
//! Myring hull (Myring 1976, as Prestero 2001 §3.2 uses it), the mass properties or nothing
//! (then a neutrally buoyant solid of the hull's volume is assumed), four fins on the tail and
//! optionally a propeller. [`estimate`] turns it into every coefficient a vehicle file needs,
//! each with its method, by the semi-empirical route of Prestero 2001 ch. 4:
//!
//! - axial drag from Hoerner's streamlined-body formula (Hoerner 1965, ch. 6);
//! - cross-flow drag by strip integration of a cylinder's cross-flow drag coefficient along the
//!   hull, plus the fins' (Hoerner 1965, ch. 3; Prestero §4.3);
//! - added mass by strip theory: a circle's 2-D added mass along the hull, a circle with fins
//!   over the fins' chord, the rolling added inertia of the fins as a cruciform plate
//!   (Blevins 1979, table 14.1) and the axial added mass of the equivalent prolate spheroid
//!   (Lamb 1932, §373); the added-mass cross terms from the added-mass Coriolis matrix
//!   (Fossen 2021, §6.3; Prestero §4.4);
//! - body lift (Hoerner & Borst 1985, ch. 13; Prestero §4.5) and the Munk moment;
//! - fin lift from the effective aspect ratio (twice the geometric one: the hull acts as a
//!   reflection plane), Hoerner's low-aspect-ratio formula (Prestero eq. 4.44).
//!
//! As in Prestero's model, the hull coefficients Y_uv, Y_ur, Z_uw, Z_uq, M_uw, M_uq, N_uv and
//! N_ur hold the fins' lift, so the written fins have `inflow = false`; their lift slope is the
//! estimated one. Everything is in the body frame with its origin at the centre of buoyancy,
//! x forward.

use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;

use super::file::{SPEED_MAX_MPS, SPEED_MIN_MPS};
use super::params::N_FINS;
use crate::error::{InputError, Result};
use crate::input::{parse_toml, read_text, short, Checker};

/// Cross-flow drag coefficient of a circular cylinder (Hoerner 1965, ch. 3), the default.
pub const CYLINDER_CROSSFLOW_CD: f64 = 1.1;
/// Cross-flow drag coefficient of a low-aspect-ratio fin (Whicker & Fehlner 1958, as
/// Prestero §4.3 takes it), the default.
pub const FIN_CROSSFLOW_CD: f64 = 0.56;
/// Fraction of the thin-aerofoil 2-D lift slope 2π a fin section reaches (Hoerner & Borst
/// 1985: 0.9 for a NACA 00xx section), the default.
pub const SECTION_LIFT_FRACTION: f64 = 0.9;
/// Hoerner's body-lift slope per degree and per length-to-diameter ratio (Hoerner & Borst
/// 1985, ch. 13; Prestero §4.5).
pub const BODY_LIFT_PER_DEG: f64 = 0.003;
/// Where the body lift acts, as a fraction of the length from the nose (Hoerner & Borst;
/// Prestero §4.5).
pub const BODY_LIFT_CENTRE_FRACTION: f64 = 0.65;
/// Kinematic viscosity of sea water at 15 °C, m²/s (ITTC 2011 tables), for the default skin
/// friction.
pub const SEAWATER_NU_M2PS: f64 = 1.19e-6;

// ---------------------------------------------------------------------------------------
// The file
// ---------------------------------------------------------------------------------------

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GeometryFile {
    name: String,
    #[serde(default)]
    description: String,
    design_speed_mps: f64,
    water: WaterFile,
    hull: HullFile,
    mass: Option<MassFile>,
    fins: FinsFile,
    propeller: Option<PropellerFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WaterFile {
    rho_kgm3: f64,
    #[serde(default = "default_g")]
    g_mps2: f64,
}

fn default_g() -> f64 {
    9.81
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct HullFile {
    nose_length_m: f64,
    #[serde(default)]
    nose_offset_m: f64,
    mid_length_m: f64,
    tail_length_m: f64,
    #[serde(default)]
    tail_offset_m: f64,
    diameter_m: f64,
    #[serde(default = "default_exponent")]
    nose_exponent: f64,
    tail_angle_deg: f64,
    cb_from_nose_m: Option<f64>,
    skin_friction_coefficient: Option<f64>,
    axial_drag_coefficient: Option<f64>,
    crossflow_drag_coefficient: Option<f64>,
}

fn default_exponent() -> f64 {
    2.0
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MassFile {
    mass_kg: Option<f64>,
    buoyancy_n: Option<f64>,
    #[serde(default)]
    z_g_m: f64,
    ix_kgm2: Option<f64>,
    iy_kgm2: Option<f64>,
    iz_kgm2: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FinsFile {
    x_from_nose_m: f64,
    span_m: f64,
    area_m2: f64,
    #[serde(default)]
    first_roll_deg: f64,
    section_lift_fraction: Option<f64>,
    crossflow_drag_coefficient: Option<f64>,
    lift_slope_per_rad: Option<f64>,
    max_deg: f64,
    rate_max_dps: f64,
    time_constant_s: f64,
    stall_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PropellerFile {
    diameter_m: f64,
    kt0: f64,
    kt1: f64,
    kq0: f64,
    kq1: f64,
    wake_fraction: f64,
    thrust_deduction: f64,
    shaft_time_constant_s: f64,
    max_shaft_rps: f64,
    #[serde(default)]
    roll_torque_nm: f64,
}

/// A Myring hull profile (Myring 1976): an elliptic-power nose, a cylinder and a cubic tail.
/// Lengths in m, measured from the nose tip; the offsets truncate nose and tail.
#[derive(Debug, Clone, PartialEq)]
pub struct Myring {
    /// Nose length a of the full (untruncated) profile, m.
    pub nose_length_m: f64,
    /// Length cut off the nose tip, m.
    pub nose_offset_m: f64,
    /// Cylindrical mid-body length b, m.
    pub mid_length_m: f64,
    /// Tail length c of the full profile, m.
    pub tail_length_m: f64,
    /// Length cut off the tail end, m.
    pub tail_offset_m: f64,
    /// Maximum diameter d, m.
    pub diameter_m: f64,
    /// Nose exponent n (2: elliptic).
    pub nose_exponent: f64,
    /// Included tail half-angle θ at the tail's end, rad.
    pub tail_angle_rad: f64,
}

impl Myring {
    /// Length of the truncated hull, m.
    pub fn length(&self) -> f64 {
        self.forward_length() + self.tail_length_m - self.tail_offset_m
    }
    /// Where the tail starts, from the nose tip, m.
    pub fn forward_length(&self) -> f64 {
        self.nose_length_m - self.nose_offset_m + self.mid_length_m
    }
    /// Hull radius at `s` m from the nose tip (0 outside the hull).
    pub fn radius(&self, s: f64) -> f64 {
        let (a, d, c) = (self.nose_length_m, self.diameter_m, self.tail_length_m);
        let nose_end = a - self.nose_offset_m;
        let lf = self.forward_length();
        if !(0.0..=self.length()).contains(&s) {
            0.0
        } else if s < nose_end {
            let t = (s + self.nose_offset_m - a) / a;
            0.5 * d * (1.0 - t * t).max(0.0).powf(1.0 / self.nose_exponent)
        } else if s <= lf {
            0.5 * d
        } else {
            let t = s - lf;
            let tan = self.tail_angle_rad.tan();
            0.5 * d - (1.5 * d / (c * c) - tan / c) * t * t
                + (d / (c * c * c) - tan / (c * c)) * t * t * t
        }
    }
    /// The three sections' ends from the nose tip, m (the integration breaks there).
    fn breaks(&self) -> [f64; 4] {
        [
            0.0,
            self.nose_length_m - self.nose_offset_m,
            self.forward_length(),
            self.length(),
        ]
    }
}

/// The fins' geometry and actuators.
#[derive(Debug, Clone, PartialEq)]
pub struct FinGeometry {
    /// Fin post from the nose tip, m (the fin's centre of pressure in x).
    pub x_from_nose_m: f64,
    /// Span of one fin from its root on the hull to its tip, m.
    pub span_m: f64,
    /// Planform area of one fin, m².
    pub area_m2: f64,
    /// Roll angle of fin 1 (from +y towards +z), rad; the others follow at 90°.
    pub first_roll_rad: f64,
    /// Fraction of 2π the section's 2-D lift slope reaches.
    pub section_lift_fraction: f64,
    /// Cross-flow drag coefficient of one fin.
    pub crossflow_cd: f64,
    /// A lift slope given instead of the estimate, 1/rad.
    pub lift_slope_per_rad: Option<f64>,
    /// Deflection limit, rad.
    pub max_rad: f64,
    /// Rate limit, rad/s.
    pub rate_max_radps: f64,
    /// Servo time constant, s.
    pub time_constant_s: f64,
    /// Stall angle passed to the vehicle file, rad.
    pub stall_rad: Option<f64>,
}

/// The propeller, passed to the vehicle file as `model = "propeller"`.
#[derive(Debug, Clone, PartialEq)]
pub struct PropellerGeometry {
    /// Diameter, m.
    pub diameter_m: f64,
    /// K_T = kt0 + kt1 J.
    pub kt: [f64; 2],
    /// K_Q = kq0 + kq1 J.
    pub kq: [f64; 2],
    /// Wake fraction w.
    pub wake_fraction: f64,
    /// Thrust deduction t.
    pub thrust_deduction: f64,
    /// Shaft time constant, s.
    pub shaft_time_constant_s: f64,
    /// Shaft speed limit, rev/s.
    pub max_shaft_rps: f64,
    /// Constant roll torque under the paper profile, N m.
    pub roll_torque_nm: f64,
}

/// Mass properties given in the file (each `None`: estimated).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MassGiven {
    /// Mass, kg.
    pub mass_kg: Option<f64>,
    /// Buoyancy, N.
    pub buoyancy_n: Option<f64>,
    /// Centre of gravity below the centre of buoyancy, m.
    pub z_g_m: f64,
    /// Moments of inertia about the centre of gravity, kg m².
    pub inertia_kgm2: [Option<f64>; 3],
}

/// A checked geometry file.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    /// Vehicle name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// Design (trim) speed, m/s.
    pub design_speed_mps: f64,
    /// Water density, kg/m³.
    pub rho_kgm3: f64,
    /// Gravity, m/s².
    pub g_mps2: f64,
    /// Hull profile.
    pub hull: Myring,
    /// Centre of buoyancy from the nose tip, m (`None`: the hull volume's centroid).
    pub cb_from_nose_m: Option<f64>,
    /// Skin-friction coefficient (`None`: ITTC 1957 at the design speed).
    pub skin_friction: Option<f64>,
    /// Axial drag coefficient on the frontal area (`None`: Hoerner's formula).
    pub axial_cd: Option<f64>,
    /// Hull cross-flow drag coefficient.
    pub crossflow_cd: f64,
    /// Mass properties given.
    pub mass: MassGiven,
    /// Fins.
    pub fins: FinGeometry,
    /// Propeller, if any.
    pub propeller: Option<PropellerGeometry>,
}

impl Geometry {
    /// Read and check a geometry file.
    pub fn from_file(path: &Path) -> Result<Geometry> {
        let text = read_text(path)?;
        Geometry::from_toml_str(&text, path)
    }

    /// Parse and check geometry TOML `text` as if read from `path` (errors name `path`).
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Geometry> {
        let f: GeometryFile = parse_toml(text, path)?;
        Geometry::from_schema(f, path)
    }

    fn from_schema(f: GeometryFile, path: &Path) -> Result<Geometry> {
        let c = Checker::new(path);
        let h = &f.hull;
        let len = |k: &str, v: f64| -> Result<f64> {
            c.positive(k, v)?;
            c.range(k, v, 0.0, 1e3)
        };
        let rho = c.range("water.rho_kgm3", f.water.rho_kgm3, 500.0, 2000.0)?;
        let g = c.range("water.g_mps2", f.water.g_mps2, 1.0, 30.0)?;
        let speed = c.range(
            "design_speed_mps",
            f.design_speed_mps,
            SPEED_MIN_MPS,
            SPEED_MAX_MPS,
        )?;
        let hull = Myring {
            nose_length_m: len("hull.nose_length_m", h.nose_length_m)?,
            nose_offset_m: c.range("hull.nose_offset_m", h.nose_offset_m, 0.0, 1e3)?,
            mid_length_m: c.range("hull.mid_length_m", h.mid_length_m, 0.0, 1e3)?,
            tail_length_m: len("hull.tail_length_m", h.tail_length_m)?,
            tail_offset_m: c.range("hull.tail_offset_m", h.tail_offset_m, 0.0, 1e3)?,
            diameter_m: len("hull.diameter_m", h.diameter_m)?,
            nose_exponent: c.range("hull.nose_exponent", h.nose_exponent, 0.5, 10.0)?,
            tail_angle_rad: c
                .range("hull.tail_angle_deg", h.tail_angle_deg, 0.0, 60.0)?
                .to_radians(),
        };
        if hull.nose_offset_m >= hull.nose_length_m {
            return Err(InputError::invalid(
                path,
                "hull.nose_offset_m",
                "must be less than `hull.nose_length_m`",
            )
            .into());
        }
        if hull.tail_offset_m >= hull.tail_length_m {
            return Err(InputError::invalid(
                path,
                "hull.tail_offset_m",
                "must be less than `hull.tail_length_m`",
            )
            .into());
        }
        // The cubic tail must stay a hull: radius positive to the (truncated) end and never
        // above the mid-body's.
        let lf = hull.forward_length();
        let steps = 400;
        for i in 0..=steps {
            let s = lf + (hull.length() - lf) * i as f64 / steps as f64;
            let r = hull.radius(s);
            if !(r > 0.0 && r <= 0.5 * hull.diameter_m * (1.0 + 1e-9)) {
                return Err(InputError::invalid(
                    path,
                    "hull.tail_angle_deg",
                    format!(
                        "with `hull.tail_length_m`, `hull.tail_offset_m` and `hull.diameter_m` the tail's radius leaves (0, d/2] at {} m from the nose",
                        short(s)
                    ),
                )
                .into());
            }
        }
        let length = hull.length();
        let cb = match h.cb_from_nose_m {
            Some(v) => Some(c.range("hull.cb_from_nose_m", v, 0.0, length)?),
            None => None,
        };
        let opt = |k: &str, v: Option<f64>, lo: f64, hi: f64| -> Result<Option<f64>> {
            v.map(|v| c.range(k, v, lo, hi)).transpose()
        };
        let skin = opt(
            "hull.skin_friction_coefficient",
            h.skin_friction_coefficient,
            1e-4,
            0.1,
        )?;
        let axial = opt(
            "hull.axial_drag_coefficient",
            h.axial_drag_coefficient,
            1e-3,
            2.0,
        )?;
        let cross = opt(
            "hull.crossflow_drag_coefficient",
            h.crossflow_drag_coefficient,
            0.0,
            3.0,
        )?
        .unwrap_or(CYLINDER_CROSSFLOW_CD);

        let mass = match &f.mass {
            None => MassGiven::default(),
            Some(m) => MassGiven {
                mass_kg: opt("mass.mass_kg", m.mass_kg, 1e-3, 1e6)?,
                buoyancy_n: opt("mass.buoyancy_n", m.buoyancy_n, 1e-3, 1e8)?,
                z_g_m: c.range(
                    "mass.z_g_m",
                    m.z_g_m,
                    -0.5 * hull.diameter_m,
                    0.5 * hull.diameter_m,
                )?,
                inertia_kgm2: [
                    opt("mass.ix_kgm2", m.ix_kgm2, 1e-9, 1e9)?,
                    opt("mass.iy_kgm2", m.iy_kgm2, 1e-9, 1e9)?,
                    opt("mass.iz_kgm2", m.iz_kgm2, 1e-9, 1e9)?,
                ],
            },
        };

        let fi = &f.fins;
        let x_fin = c.range("fins.x_from_nose_m", fi.x_from_nose_m, 0.0, length)?;
        let span = len("fins.span_m", fi.span_m)?;
        let area = c.range("fins.area_m2", fi.area_m2, 1e-8, 1e4)?;
        c.positive("fins.area_m2", area)?;
        let chord = area / span;
        let (x_lo, x_hi) = (x_fin - 0.5 * chord, x_fin + 0.5 * chord);
        if x_lo < 0.0 || x_hi > length || hull.radius(x_fin) <= 0.0 {
            return Err(InputError::invalid(
                path,
                "fins.x_from_nose_m",
                format!(
                    "the fin's chord (`fins.area_m2` / `fins.span_m` = {} m) must lie on the hull, [0, {}] m from the nose",
                    short(chord),
                    short(length)
                ),
            )
            .into());
        }
        let fins = FinGeometry {
            x_from_nose_m: x_fin,
            span_m: span,
            area_m2: area,
            first_roll_rad: c
                .range("fins.first_roll_deg", fi.first_roll_deg, -360.0, 360.0)?
                .to_radians(),
            section_lift_fraction: opt(
                "fins.section_lift_fraction",
                fi.section_lift_fraction,
                0.1,
                1.0,
            )?
            .unwrap_or(SECTION_LIFT_FRACTION),
            crossflow_cd: opt(
                "fins.crossflow_drag_coefficient",
                fi.crossflow_drag_coefficient,
                0.0,
                3.0,
            )?
            .unwrap_or(FIN_CROSSFLOW_CD),
            lift_slope_per_rad: opt("fins.lift_slope_per_rad", fi.lift_slope_per_rad, 1e-3, 10.0)?,
            max_rad: c.range("fins.max_deg", fi.max_deg, 0.1, 60.0)?.to_radians(),
            rate_max_radps: c
                .range("fins.rate_max_dps", fi.rate_max_dps, 0.1, 1e4)?
                .to_radians(),
            time_constant_s: c.range("fins.time_constant_s", fi.time_constant_s, 0.0, 100.0)?,
            stall_rad: opt("fins.stall_deg", fi.stall_deg, 1.0, 39.0)?.map(f64::to_radians),
        };
        let propeller = match &f.propeller {
            None => None,
            Some(p) => Some(PropellerGeometry {
                diameter_m: len("propeller.diameter_m", p.diameter_m)?,
                kt: [
                    c.range("propeller.kt0", p.kt0, 1e-6, 10.0)?,
                    c.range("propeller.kt1", p.kt1, -100.0, 0.0)?,
                ],
                kq: [
                    c.range("propeller.kq0", p.kq0, 1e-6, 10.0)?,
                    c.range("propeller.kq1", p.kq1, -100.0, 0.0)?,
                ],
                wake_fraction: c.range("propeller.wake_fraction", p.wake_fraction, 0.0, 0.9)?,
                thrust_deduction: c.range(
                    "propeller.thrust_deduction",
                    p.thrust_deduction,
                    0.0,
                    0.9,
                )?,
                shaft_time_constant_s: c.range(
                    "propeller.shaft_time_constant_s",
                    p.shaft_time_constant_s,
                    1e-3,
                    100.0,
                )?,
                max_shaft_rps: c.range("propeller.max_shaft_rps", p.max_shaft_rps, 0.1, 1e3)?,
                roll_torque_nm: c.range("propeller.roll_torque_nm", p.roll_torque_nm, -1e6, 1e6)?,
            }),
        };
        Ok(Geometry {
            name: f.name,
            description: f.description,
            design_speed_mps: speed,
            rho_kgm3: rho,
            g_mps2: g,
            hull,
            cb_from_nose_m: cb,
            skin_friction: skin,
            axial_cd: axial,
            crossflow_cd: cross,
            mass,
            fins,
            propeller,
        })
    }
}

// ---------------------------------------------------------------------------------------
// The estimate
// ---------------------------------------------------------------------------------------

/// One estimated quantity: the vehicle-file key it is written to (or, for a term written
/// only for comparison, its name), its value in SI units and how it was found.
#[derive(Debug, Clone, PartialEq)]
pub struct Coefficient {
    /// Vehicle-file table (`physical`, `added_mass`, `hydrodynamics`, `fins`) or `derived`
    /// for a term that is not a key (the fin-lift control derivatives).
    pub table: &'static str,
    /// Key (`y_vdot_kg`) or name (`y_uudr`).
    pub key: &'static str,
    /// Value, SI.
    pub value: f64,
    /// Method and source.
    pub method: String,
}

/// Every coefficient a vehicle file needs, estimated from a [`Geometry`].
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The geometry it came from.
    pub geometry: Geometry,
    /// Every estimated quantity, in file order.
    pub coefficients: Vec<Coefficient>,
    /// Roll angles of the four fins, rad.
    pub roll_angles_rad: [f64; N_FINS],
}

impl Estimate {
    /// The value of a key or derived name (`y_uv`, `x_udot_kg`, `y_uudr`).
    pub fn get(&self, key: &str) -> Option<f64> {
        self.coefficients
            .iter()
            .find(|c| c.key == key)
            .map(|c| c.value)
    }
}

/// Composite Simpson of `f` over [a, b] with `n` (even) intervals.
fn simpson(f: &dyn Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    if b <= a {
        return 0.0;
    }
    let h = (b - a) / n as f64;
    let mut sum = f(a) + f(b);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        sum += w * f(a + h * i as f64);
    }
    sum * h / 3.0
}

/// ∫ f(s) ds along the hull from nose to tail, broken at the profile's sections and at
/// `extra` points (the fins' chord), 2000 Simpson intervals per piece.
fn along(hull: &Myring, extra: &[f64], f: &dyn Fn(f64) -> f64) -> f64 {
    let mut pts: Vec<f64> = hull.breaks().to_vec();
    pts.extend(
        extra
            .iter()
            .copied()
            .filter(|&p| p > 0.0 && p < hull.length()),
    );
    pts.sort_by(f64::total_cmp);
    pts.dedup();
    pts.windows(2).map(|w| simpson(f, w[0], w[1], 2000)).sum()
}

/// Lamb's axial added-mass coefficient k₁ of a prolate spheroid of length-to-diameter ratio
/// `ratio` (> 1): α₀ = 2(1 − e²)/e³ (½ ln((1 + e)/(1 − e)) − e), k₁ = α₀ / (2 − α₀)
/// (Lamb 1932, §373).
pub fn lamb_k1(ratio: f64) -> f64 {
    let e = (1.0 - 1.0 / (ratio * ratio)).sqrt();
    let a0 = 2.0 * (1.0 - e * e) / (e * e * e) * (0.5 * ((1.0 + e) / (1.0 - e)).ln() - e);
    a0 / (2.0 - a0)
}

/// Lamb's transverse added-mass coefficient k₂ of the same spheroid:
/// β₀ = 1/e² − (1 − e²)/(2e³) ln((1 + e)/(1 − e)), k₂ = β₀ / (2 − β₀).
pub fn lamb_k2(ratio: f64) -> f64 {
    let e = (1.0 - 1.0 / (ratio * ratio)).sqrt();
    let b0 = 1.0 / (e * e) - (1.0 - e * e) / (2.0 * e * e * e) * ((1.0 + e) / (1.0 - e)).ln();
    b0 / (2.0 - b0)
}

/// Hoerner's lift slope of a low-aspect-ratio wing, 1/rad (Prestero eq. 4.44):
/// 1/C_Lα = 1/(2π a₀) + 1/(π A_e), with a₀ the section's fraction of 2π and A_e the
/// effective aspect ratio.
pub fn fin_lift_slope(section_fraction: f64, effective_aspect_ratio: f64) -> f64 {
    use std::f64::consts::PI;
    1.0 / (1.0 / (2.0 * PI * section_fraction) + 1.0 / (PI * effective_aspect_ratio))
}

/// ITTC 1957 friction line: C_f = 0.075 / (log₁₀ Re − 2)².
pub fn ittc57(reynolds: f64) -> f64 {
    0.075 / (reynolds.log10() - 2.0).powi(2)
}

/// Estimate every coefficient of a vehicle file from `geo` (module docs for the methods).
pub fn estimate(geo: &Geometry) -> Estimate {
    use std::f64::consts::PI;
    let h = &geo.hull;
    let rho = geo.rho_kgm3;
    let d = h.diameter_m;
    let len = h.length();
    let r = |s: f64| h.radius(s);
    let mut out: Vec<Coefficient> = Vec::new();
    let mut put = |table: &'static str, key: &'static str, value: f64, method: String| {
        out.push(Coefficient {
            table,
            key,
            value,
            method,
        });
    };

    // Volume and centre of buoyancy.
    let volume = along(h, &[], &|s| PI * r(s).powi(2));
    let centroid = along(h, &[], &|s| s * PI * r(s).powi(2)) / volume;
    let (x_cb, cb_note) = match geo.cb_from_nose_m {
        Some(v) => (v, "given"),
        None => (centroid, "the hull volume's centroid"),
    };
    // Body x of a station s m from the nose (origin at the CB, x forward).
    let bx = move |s: f64| x_cb - s;

    // Fins.
    let fg = &geo.fins;
    let chord = fg.area_m2 / fg.span_m;
    let s_fin = fg.x_from_nose_m;
    let x_fin = bx(s_fin);
    let (s_lo, s_hi) = (s_fin - 0.5 * chord, s_fin + 0.5 * chord);
    let root = r(s_fin);
    let a_fin = root + fg.span_m; // tip radius
    let r_mean = root + 0.5 * fg.span_m;
    let roll: [f64; N_FINS] =
        std::array::from_fn(|i| fg.first_roll_rad + i as f64 * std::f64::consts::FRAC_PI_2);
    // A fin at roll angle φ lies along (0, cos φ, sin φ); sway acts on it through sin φ,
    // heave through cos φ.
    let sum = |f: &dyn Fn(f64) -> f64| roll.iter().map(|&p| f(p)).sum::<f64>();
    let lift_y = sum(&|p: f64| p.sin().powi(2));
    let lift_z = sum(&|p: f64| p.cos().powi(2));
    let drag_y = sum(&|p: f64| p.sin().abs().powi(3));
    let drag_z = sum(&|p: f64| p.cos().abs().powi(3));

    // Mass properties.
    let m_given = &geo.mass;
    let mass = m_given.mass_kg.unwrap_or(rho * volume);
    let buoy = m_given.buoyancy_n.unwrap_or(rho * geo.g_mps2 * volume);
    let solid = mass / volume; // density of the equivalent solid
    let ix_solid = along(h, &[], &|s| solid * PI * r(s).powi(4) / 2.0);
    let iy_solid = along(h, &[], &|s| {
        solid * PI * r(s).powi(2) * (r(s).powi(2) / 4.0 + bx(s).powi(2))
    });
    let mass_note = if m_given.mass_kg.is_some() {
        "given".to_string()
    } else {
        format!(
            "neutrally buoyant: rho x hull volume ({:.4} m^3, Myring profile)",
            volume
        )
    };
    put("physical", "mass_kg", mass, mass_note);
    put(
        "physical",
        "length_m",
        len,
        "Myring hull length a + b + c - offsets".into(),
    );
    put("physical", "rho_kgm3", rho, "given".into());
    put("physical", "g_mps2", geo.g_mps2, "given".into());
    put(
        "physical",
        "buoyancy_n",
        buoy,
        if m_given.buoyancy_n.is_some() {
            "given".into()
        } else {
            "rho g x hull volume".into()
        },
    );
    put(
        "physical",
        "z_g_m",
        m_given.z_g_m,
        "given (0 when not)".into(),
    );
    let inertia_note = |i: usize, v: f64| -> (f64, String) {
        match m_given.inertia_kgm2[i] {
            Some(g) => (g, "given".into()),
            None => (
                v,
                "solid of uniform density filling the hull, mass as above (strip integral)".into(),
            ),
        }
    };
    let (ix, n_ix) = inertia_note(0, ix_solid);
    let (iy, n_iy) = inertia_note(1, iy_solid);
    let (iz, n_iz) = inertia_note(2, iy_solid);
    put("physical", "ix_kgm2", ix, n_ix);
    put("physical", "iy_kgm2", iy, n_iy);
    put("physical", "iz_kgm2", iz, n_iz);
    put(
        "physical",
        "design_speed_mps",
        geo.design_speed_mps,
        "given".into(),
    );
    put("physical", "diameter_m", d, "given (Myring d)".into());

    // ----- Added mass (strip theory) -----
    let in_fins = |s: f64| s >= s_lo && s <= s_hi;
    // 2-D added mass per length: a circle, or a circle with two fins of tip radius a_fin
    // across the flow (Blevins 1979, table 14.1: ρπ(a² − R² + R⁴/a²)).
    let m2d = |s: f64| {
        let rr = r(s);
        if in_fins(s) {
            rho * PI * (a_fin * a_fin - rr * rr + rr.powi(4) / (a_fin * a_fin))
        } else {
            rho * PI * rr * rr
        }
    };
    let brk = [s_lo, s_hi];
    let y_vdot = -along(h, &brk, &|s| m2d(s));
    let m_wdot = along(h, &brk, &|s| bx(s) * m2d(s));
    let m_qdot = -along(h, &brk, &|s| bx(s).powi(2) * m2d(s));
    let k1 = lamb_k1(len / d);
    let x_udot = -k1 * 4.0 / 3.0 * PI * rho * (len / 2.0) * (d / 2.0).powi(2);
    let k_pdot = -(2.0 / PI) * rho * a_fin.powi(4) * chord;
    let strip = "strip theory: -int rho pi R^2 dx, rho pi (a^2 - R^2 + R^4/a^2) over the fins' chord (Prestero eq. 4.17-4.19, Blevins table 14.1)";
    put(
        "added_mass",
        "x_udot_kg",
        x_udot,
        format!("prolate spheroid of the hull's L and d, Lamb's k1 = {k1:.4} (Prestero eq. 4.14)"),
    );
    put("added_mass", "y_vdot_kg", y_vdot, strip.into());
    put(
        "added_mass",
        "z_wdot_kg",
        y_vdot,
        "= Y_vdot (axisymmetric)".into(),
    );
    put(
        "added_mass",
        "k_pdot_kgm2",
        k_pdot,
        "fins as a cruciform plate: -(2/pi) rho a^4 x chord (Blevins table 14.1, Prestero eq. 4.23)".into(),
    );
    put(
        "added_mass",
        "m_qdot_kgm2",
        m_qdot,
        "strip theory: -int x^2 m_a(x) dx (Prestero eq. 4.20)".into(),
    );
    put(
        "added_mass",
        "n_rdot_kgm2",
        m_qdot,
        "= M_qdot (axisymmetric)".into(),
    );
    put(
        "added_mass",
        "y_rdot_kgm",
        -m_wdot,
        "= -M_wdot (axisymmetric)".into(),
    );
    put(
        "added_mass",
        "n_vdot_kgm",
        -m_wdot,
        "= -M_wdot (axisymmetric)".into(),
    );
    put("added_mass", "z_qdot_kgm", m_wdot, "= M_wdot".into());
    put(
        "added_mass",
        "m_wdot_kgm",
        m_wdot,
        "strip theory: int x m_a(x) dx (Prestero eq. 4.19)".into(),
    );
    let (z_wdot, z_qdot, y_rdot, n_rdot) = (y_vdot, m_wdot, -m_wdot, m_qdot);

    // ----- Axial drag -----
    let a_front = PI * d * d / 4.0;
    let reynolds = geo.design_speed_mps * len / SEAWATER_NU_M2PS;
    let (cf, cf_note) = match geo.skin_friction {
        Some(v) => (v, "given".to_string()),
        None => (
            ittc57(reynolds),
            format!("ITTC 1957 at Re = {reynolds:.3e}"),
        ),
    };
    let hoerner = cf * PI * len * d / a_front * (1.0 + 60.0 * (d / len).powi(3) + 0.0025 * len / d);
    let (cd, cd_note) = match geo.axial_cd {
        Some(v) => (v, "C_d given".to_string()),
        None => (
            hoerner,
            format!(
                "C_d = {hoerner:.4} = c_f pi L d / A_f (1 + 60 (d/L)^3 + 0.0025 L/d), c_f = {cf:.4e} ({cf_note}) (Hoerner 1965 ch. 6, Prestero eq. 4.5)"
            ),
        ),
    };
    let x_uabsu = -0.5 * rho * cd * a_front;

    // ----- Cross-flow drag (strip integration) -----
    let cdc = geo.crossflow_cd;
    let f_fin = 0.5 * rho * fg.area_m2 * fg.crossflow_cd;
    let q = 0.5 * rho * cdc;
    let i0 = along(h, &[], &|s| 2.0 * r(s));
    let i1 = along(h, &[], &|s| 2.0 * r(s) * bx(s));
    let i2 = along(h, &[], &|s| 2.0 * r(s) * bx(s) * bx(s).abs());
    let i3 = along(h, &[], &|s| 2.0 * r(s) * bx(s).abs().powi(3));
    let xf = x_fin;
    let y_vabsv = -q * i0 - drag_y * f_fin;
    let z_wabsw = -q * i0 - drag_z * f_fin;
    // M = -x Z, N = x Y for a force at x.
    let m_wabsw = q * i1 + xf * drag_z * f_fin;
    let n_vabsv = -q * i1 - xf * drag_y * f_fin;
    let y_rabsr = -q * i2 - xf * xf.abs() * drag_y * f_fin;
    let z_qabsq = q * i2 + xf * xf.abs() * drag_z * f_fin;
    let m_qabsq = -q * i3 - xf.abs().powi(3) * drag_z * f_fin;
    let n_rabsr = -q * i3 - xf.abs().powi(3) * drag_y * f_fin;
    let k_pabsp = -(N_FINS as f64) * f_fin * r_mean.powi(3);
    let cross = format!(
        "cross-flow drag by strip integration, C_dc = {cdc} on 2R(x), fins C_df = {} on their area (Hoerner 1965 ch. 3, Prestero eq. 4.10-4.13)",
        fg.crossflow_cd
    );

    // ----- Lift -----
    let aspect_e = 2.0 * fg.span_m * fg.span_m / fg.area_m2;
    let cla_est = fin_lift_slope(fg.section_lift_fraction, aspect_e);
    let (cla, cla_note) = match fg.lift_slope_per_rad {
        Some(v) => (v, "given".to_string()),
        None => (
            cla_est,
            format!(
                "Hoerner's low-aspect-ratio slope, a0 = {} x 2 pi, effective aspect ratio 2 b^2/S = {aspect_e:.3} (Prestero eq. 4.44)",
                fg.section_lift_fraction
            ),
        ),
    };
    let q_fin = 0.5 * rho * fg.area_m2 * cla;
    let y_uvf = -q_fin * lift_y;
    let z_uwf = -q_fin * lift_z;
    let c_ydb = BODY_LIFT_PER_DEG * (len / d) * (180.0 / PI);
    let y_uvl = -0.5 * rho * d * d * c_ydb;
    let x_lift = bx(BODY_LIFT_CENTRE_FRACTION * len);
    // Added-mass (Munk) parts.
    let y_ura = x_udot;
    let z_uqa = -x_udot;
    let m_uwa = -(z_wdot - x_udot);
    let n_uva = -(x_udot - y_vdot);
    let m_uqa = -z_qdot;
    let n_ura = y_rdot;
    let y_uv = y_uvl + y_uvf;
    let z_uw = y_uvl + z_uwf;
    let y_ur = y_ura + xf * y_uvf;
    let z_uq = z_uqa - xf * z_uwf;
    let m_uw = m_uwa - x_lift * y_uvl - xf * z_uwf;
    let m_uq = m_uqa + xf * xf * z_uwf;
    let n_uv = n_uva + x_lift * y_uvl + xf * y_uvf;
    let n_ur = n_ura + xf * xf * y_uvf;
    let lift_note = format!(
        "body lift -1/2 rho d^2 c_yd, c_yd = 0.003 (L/d) per deg = {c_ydb:.3}/rad at {BODY_LIFT_CENTRE_FRACTION} L from the nose (Hoerner & Borst ch. 13, Prestero eq. 4.26-4.29)"
    );
    let fin_note = format!("fins: C_La = {cla:.3}/rad ({cla_note})");

    put(
        "hydrodynamics",
        "x_uabsu",
        x_uabsu,
        format!("axial drag -1/2 rho C_d A_f, {cd_note}"),
    );
    put(
        "hydrodynamics",
        "x_wq",
        z_wdot,
        "added mass: = Z_wdot (Prestero eq. 4.24)".into(),
    );
    put(
        "hydrodynamics",
        "x_qq",
        z_qdot,
        "added mass: = Z_qdot".into(),
    );
    put(
        "hydrodynamics",
        "x_vr",
        -y_vdot,
        "added mass: = -Y_vdot".into(),
    );
    put(
        "hydrodynamics",
        "x_rr",
        -y_rdot,
        "added mass: = -Y_rdot".into(),
    );
    put("hydrodynamics", "y_vabsv", y_vabsv, cross.clone());
    put("hydrodynamics", "y_rabsr", y_rabsr, cross.clone());
    put(
        "hydrodynamics",
        "y_uv",
        y_uv,
        format!("{lift_note} + {fin_note}"),
    );
    put(
        "hydrodynamics",
        "y_ur",
        y_ur,
        format!("Munk X_udot + fin lift at x_fin ({fin_note})"),
    );
    put(
        "hydrodynamics",
        "y_wp",
        -z_wdot,
        "added mass: = -Z_wdot".into(),
    );
    put(
        "hydrodynamics",
        "y_pq",
        -z_qdot,
        "added mass: = -Z_qdot".into(),
    );
    put("hydrodynamics", "z_wabsw", z_wabsw, cross.clone());
    put("hydrodynamics", "z_qabsq", z_qabsq, cross.clone());
    put(
        "hydrodynamics",
        "z_uw",
        z_uw,
        format!("{lift_note} + {fin_note}"),
    );
    put(
        "hydrodynamics",
        "z_uq",
        z_uq,
        format!("Munk -X_udot + fin lift at x_fin ({fin_note})"),
    );
    put(
        "hydrodynamics",
        "z_vp",
        y_vdot,
        "added mass: = Y_vdot".into(),
    );
    put(
        "hydrodynamics",
        "z_rp",
        y_rdot,
        "added mass: = Y_rdot".into(),
    );
    put(
        "hydrodynamics",
        "k_pabsp",
        k_pabsp,
        format!(
            "cross-flow drag of the {N_FINS} fins at their mean radius {r_mean:.4} m (Prestero eq. 4.15, every fin counted)"
        ),
    );
    put(
        "hydrodynamics",
        "k_p",
        0.0,
        "none (Prestero's model has no linear roll damping)".into(),
    );
    put("hydrodynamics", "m_wabsw", m_wabsw, cross.clone());
    put("hydrodynamics", "m_qabsq", m_qabsq, cross.clone());
    put(
        "hydrodynamics",
        "m_uw",
        m_uw,
        format!("Munk moment -(Z_wdot - X_udot) + {lift_note} + {fin_note}"),
    );
    put(
        "hydrodynamics",
        "m_uq",
        m_uq,
        format!("added mass -Z_qdot + fin lift x_fin^2 ({fin_note})"),
    );
    put(
        "hydrodynamics",
        "m_vp",
        -y_rdot,
        "added mass: = -Y_rdot".into(),
    );
    put(
        "hydrodynamics",
        "m_rp",
        k_pdot - n_rdot,
        "added mass: = K_pdot - N_rdot".into(),
    );
    put("hydrodynamics", "n_vabsv", n_vabsv, cross.clone());
    put("hydrodynamics", "n_rabsr", n_rabsr, cross);
    put(
        "hydrodynamics",
        "n_uv",
        n_uv,
        format!("Munk moment -(X_udot - Y_vdot) + {lift_note} + {fin_note}"),
    );
    put(
        "hydrodynamics",
        "n_ur",
        n_ur,
        format!("added mass Y_rdot + fin lift x_fin^2 ({fin_note})"),
    );
    put(
        "hydrodynamics",
        "n_wp",
        z_qdot,
        "added mass: = Z_qdot".into(),
    );
    put(
        "hydrodynamics",
        "n_pq",
        -(k_pdot - m_qdot),
        "added mass: = -(K_pdot - M_qdot)".into(),
    );

    // ----- Fins (per-fin lift model) -----
    put("fins", "x_m", x_fin, format!("fin post, {s_fin} m from the nose, in body x (origin at the CB: {x_cb:.4} m from the nose, {cb_note})"));
    put(
        "fins",
        "radius_m",
        r_mean,
        format!("mean fin radius: hull radius at the fin {root:.4} m + half the span"),
    );
    put("fins", "area_m2", fg.area_m2, "given".into());
    put("fins", "lift_slope_per_rad", cla, cla_note.clone());
    put(
        "fins",
        "drag_coefficient_per_rad2",
        cla * cla / (PI * aspect_e),
        "induced drag C_La^2 / (pi A_e), elliptic loading".into(),
    );
    // Control derivatives, for comparison with Prestero's tables (the model computes them
    // from the per-fin lift): a pair of rudders (fins 2, 4 of a cruciform) and of sterns.
    put("derived", "y_uudr", q_fin * lift_y, fin_note.clone());
    put("derived", "n_uudr", xf * q_fin * lift_y, fin_note.clone());
    put("derived", "z_uuds", -q_fin * lift_z, fin_note.clone());
    put("derived", "m_uuds", xf * q_fin * lift_z, fin_note);
    put("derived", "cb_from_nose_m", x_cb, cb_note.into());
    put(
        "derived",
        "volume_m3",
        volume,
        "Myring profile, Simpson".into(),
    );
    put("derived", "lift_centre_x_m", x_lift, lift_note);

    Estimate {
        geometry: geo.clone(),
        coefficients: out,
        roll_angles_rad: roll,
    }
}

/// A number for the TOML file: shortest round-trip digits, always with a decimal point or
/// an exponent so that TOML reads a float.
fn num(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

impl Estimate {
    /// The estimate as a vehicle file (TOML), every coefficient with its method in a comment.
    /// Thrust is left to the trim unless the geometry has a propeller; the controller weights
    /// are starting values (those of the shipped REMUS 100 file, with the fin limit).
    pub fn to_vehicle_toml(&self) -> String {
        let g = &self.geometry;
        let mut t = String::new();
        let _ = writeln!(
            t,
            "# Estimated by `xrudder estimate` from the geometry of {:?} (docs/geometry.md):\n# first estimates by the semi-empirical methods of Prestero 2001 ch. 4, each named\n# beside its value. Units in the key names; SNAME signs; origin at the centre of buoyancy.",
            g.name
        );
        let _ = writeln!(t, "\nname = {:?}", g.name);
        let desc = if g.description.is_empty() {
            format!("estimated from the geometry of {}", g.name)
        } else {
            format!("{} (estimated from geometry)", g.description)
        };
        let _ = writeln!(t, "description = {desc:?}");
        let section = |t: &mut String, table: &str| {
            for c in self.coefficients.iter().filter(|c| c.table == table) {
                let _ = writeln!(t, "{} = {}  # {}", c.key, num(c.value), c.method);
            }
        };
        let _ = writeln!(t, "\n[physical]");
        section(&mut t, "physical");
        let _ = writeln!(t, "\n[added_mass]");
        section(&mut t, "added_mass");
        let _ = writeln!(
            t,
            "coriolis = false  # the cross terms X_wq, Y_wp, M_uw, ... below hold the added-mass Coriolis terms"
        );
        let _ = writeln!(t, "\n[hydrodynamics]");
        let _ = writeln!(t, "linear_from = \"coefficients\"");
        section(&mut t, "hydrodynamics");
        let _ = writeln!(t, "\n[propulsion]");
        match &g.propeller {
            None => {
                let _ = writeln!(
                    t,
                    "# no propeller in the geometry: the thrust is trimmed to the design speed"
                );
            }
            Some(p) => {
                let _ = writeln!(t, "model = \"propeller\"  # from the geometry file");
                let _ = writeln!(t, "diameter_m = {}", num(p.diameter_m));
                let _ = writeln!(t, "kt0 = {}", num(p.kt[0]));
                let _ = writeln!(t, "kt1 = {}", num(p.kt[1]));
                let _ = writeln!(t, "kq0 = {}", num(p.kq[0]));
                let _ = writeln!(t, "kq1 = {}", num(p.kq[1]));
                let _ = writeln!(t, "wake_fraction = {}", num(p.wake_fraction));
                let _ = writeln!(t, "thrust_deduction = {}", num(p.thrust_deduction));
                let _ = writeln!(
                    t,
                    "shaft_time_constant_s = {}",
                    num(p.shaft_time_constant_s)
                );
                let _ = writeln!(t, "max_shaft_rps = {}", num(p.max_shaft_rps));
                let _ = writeln!(t, "roll_torque_nm = {}", num(p.roll_torque_nm));
            }
        }
        let f = &g.fins;
        let _ = writeln!(t, "\n[fins]");
        let _ = writeln!(
            t,
            "# four fins at 90 deg from fin 1's roll angle (from +y towards +z); signs as the shipped\n# REMUS 100 file: delta_s = (d1 + d3)/2, delta_r = (d2 + d4)/2 for a cruciform"
        );
        let _ = writeln!(t, "model = \"lift\"");
        let _ = writeln!(t, "max_deg = {}  # given", num(f.max_rad.to_degrees()));
        let _ = writeln!(
            t,
            "rate_max_dps = {}  # given",
            num(f.rate_max_radps.to_degrees())
        );
        let _ = writeln!(t, "time_constant_s = {}  # given", num(f.time_constant_s));
        let angles: Vec<String> = self
            .roll_angles_rad
            .iter()
            .map(|a| num((a.to_degrees() * 1e9).round() / 1e9))
            .collect();
        let _ = writeln!(t, "roll_angles_deg = [{}]", angles.join(", "));
        let _ = writeln!(t, "deflection_sign = [-1.0, -1.0, 1.0, 1.0]");
        let _ = writeln!(t, "effectiveness = [1.0, 1.0, 1.0, 1.0]");
        section(&mut t, "fins");
        let _ = writeln!(t, "drag_coefficient_0 = 0.0  # zero-lift drag is in X_u|u|");
        let _ = writeln!(
            t,
            "inflow = false  # Y_uv, Z_uw, M_uw, ... above already hold the fins' lift"
        );
        if let Some(s) = f.stall_rad {
            let _ = writeln!(t, "stall_deg = {}  # given", num(s.to_degrees()));
        }
        let fin_max = f.max_rad.to_degrees();
        let _ = writeln!(
            t,
            "\n# Bryson weights for the designs: starting values (the shipped REMUS 100 file's), to tune."
        );
        let _ = writeln!(t, "[controller.vertical]");
        let _ = writeln!(
            t,
            "w_max_mps = 0.3\nq_max_radps = 0.3\npitch_max_deg = 10.0\ndepth_max_m = 2.0\nstern_max_deg = {}",
            num(fin_max)
        );
        let _ = writeln!(t, "\n[controller.horizontal]");
        let _ = writeln!(
            t,
            "v_max_mps = 0.2\nr_max_radps = 0.3\nheading_max_deg = 30.0\nrudder_max_deg = {}",
            num(fin_max)
        );
        let _ = writeln!(t, "\n[controller.roll]");
        let _ = writeln!(
            t,
            "p_max_radps = 0.5\nroll_max_deg = 10.0\nroll_fin_max_deg = {}",
            num(fin_max.min(5.0))
        );
        let _ = writeln!(
            t,
            "\n# derived quantities, not keys (for comparison with published values):"
        );
        for c in self.coefficients.iter().filter(|c| c.table == "derived") {
            let _ = writeln!(t, "# {} = {}", c.key, num(c.value));
        }
        t
    }
}
