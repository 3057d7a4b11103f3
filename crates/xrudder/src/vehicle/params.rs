//! The typed vehicle: SI and radians inside, every quantity checked by [`super::file`] and,
//! for vehicles whose linear derivatives come from a linear model, completed by
//! [`super::build`] (calibration and thrust trim).
//!
//! Sign conventions (SNAME / Fossen): body frame x forward, y starboard, z down; added-mass
//! and damping derivatives are written as they appear in the force, so `z_wdot_kg` is the
//! (negative) Z_ẇ of the literature.

use std::path::PathBuf;

use nalgebra::{Matrix6, SMatrix};
use serde::Deserialize;

use xrudder_core::allocation::Allocator;

pub use super::propeller::Propeller;

/// Number of fins of the tail.
pub const N_FINS: usize = xrudder_core::allocation::N_FINS;

/// The paper's linear-model coefficients (Table 1), normalised by the mass matrix.
///
/// Vertical: `A_v = [[av11, av12, av13, 0], [av21, av22, av23, 0], [0, 1, 0, 0], [1, 0, −u0, 0]]`,
/// `B_v = [bv1, bv2, 0, 0]ᵀ`. Horizontal: `A_h = [[ah11, ah12, 0], [ah21, ah22, 0], [0, 1, 0]]`,
/// `B_h = [bh1, bh2, 0]ᵀ` (math.md section 1).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct LinearCoefficients {
    pub av11: f64,
    pub av12: f64,
    pub av13: f64,
    pub av21: f64,
    pub av22: f64,
    pub av23: f64,
    pub bv1: f64,
    pub bv2: f64,
    pub ah11: f64,
    pub ah12: f64,
    pub ah21: f64,
    pub ah22: f64,
    pub bh1: f64,
    pub bh2: f64,
}

/// Hydrodynamic coefficients in Prestero's (2001) form, SI units, body frame at the centre
/// of buoyancy. `x_uabsu` is X_{u|u|}, `z_uw` is Z_{uw}, and so on. The force they give is
/// evaluated in the velocity relative to the water.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[allow(missing_docs)]
pub struct Hydro {
    pub x_uabsu: f64,
    pub x_wq: f64,
    pub x_qq: f64,
    pub x_vr: f64,
    pub x_rr: f64,
    pub y_vabsv: f64,
    pub y_rabsr: f64,
    pub y_uv: f64,
    pub y_ur: f64,
    pub y_wp: f64,
    pub y_pq: f64,
    pub z_wabsw: f64,
    pub z_qabsq: f64,
    pub z_uw: f64,
    pub z_uq: f64,
    pub z_vp: f64,
    pub z_rp: f64,
    /// Z_θ: force per radian of pitch (paper eq. 3), applied as Z_θ sin θ. Zero for physical
    /// vehicles; for `linear_from = "linear-model"` it absorbs what Table 1 holds beyond the
    /// physical restoring force.
    pub z_theta: f64,
    pub k_pabsp: f64,
    pub k_p: f64,
    pub m_wabsw: f64,
    pub m_qabsq: f64,
    pub m_uw: f64,
    pub m_uq: f64,
    pub m_vp: f64,
    pub m_rp: f64,
    /// M_θ: moment per radian of pitch beyond the physical restoring moment (see `z_theta`).
    pub m_theta: f64,
    pub n_vabsv: f64,
    pub n_rabsr: f64,
    pub n_uv: f64,
    pub n_ur: f64,
    pub n_wp: f64,
    pub n_pq: f64,
}

/// The quadratic (cross-flow) damping of [`Hydro`]: what a plant profile may change.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[allow(missing_docs)]
pub struct QuadraticDamping {
    pub y_vabsv: f64,
    pub y_rabsr: f64,
    pub z_wabsw: f64,
    pub z_qabsq: f64,
    pub k_pabsp: f64,
    pub m_wabsw: f64,
    pub m_qabsq: f64,
    pub n_vabsv: f64,
    pub n_rabsr: f64,
}

impl QuadraticDamping {
    /// The quadratic damping of `h`.
    pub fn of(h: &Hydro) -> Self {
        QuadraticDamping {
            y_vabsv: h.y_vabsv,
            y_rabsr: h.y_rabsr,
            z_wabsw: h.z_wabsw,
            z_qabsq: h.z_qabsq,
            k_pabsp: h.k_pabsp,
            m_wabsw: h.m_wabsw,
            m_qabsq: h.m_qabsq,
            n_vabsv: h.n_vabsv,
            n_rabsr: h.n_rabsr,
        }
    }

    /// Put this damping into `h` (its other coefficients are kept).
    pub fn apply(&self, h: &mut Hydro) {
        h.y_vabsv = self.y_vabsv;
        h.y_rabsr = self.y_rabsr;
        h.z_wabsw = self.z_wabsw;
        h.z_qabsq = self.z_qabsq;
        h.k_pabsp = self.k_pabsp;
        h.m_wabsw = self.m_wabsw;
        h.m_qabsq = self.m_qabsq;
        h.n_vabsv = self.n_vabsv;
        h.n_rabsr = self.n_rabsr;
    }
}

/// The quadratic damping of each plant profile: the file's `[hydrodynamics]` for the default
/// profile, with `[profiles.paper.hydrodynamics]` applied for the paper profile.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ProfileDamping {
    /// Under [`PlantProfile::Default`].
    pub default: QuadraticDamping,
    /// Under [`PlantProfile::Paper`].
    pub paper: QuadraticDamping,
}

/// How fin deflections become forces.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub enum FinModel {
    /// The paper's eq. 3: the fin angles (each times its effectiveness) are mapped by eq. 2 to
    /// the virtual δr, δs, δp, which drive control derivatives given at the design speed and
    /// scaled by (u/u0)|u/u0|.
    Virtual {
        /// Z_δs at the design speed, N/rad.
        z_ds: f64,
        /// M_δs, N·m/rad.
        m_ds: f64,
        /// Y_δr, N/rad.
        y_dr: f64,
        /// N_δr, N·m/rad.
        n_dr: f64,
        /// K_δp, N·m/rad.
        k_dp: f64,
        /// Fin drag: X = −x_dd Σ ηᵢ δᵢ² (u/u0)², N/rad².
        x_dd: f64,
    },
    /// Per-fin lift and drag: fin i at (x, r cos γᵢ, r sin γᵢ), lift ½ρSC_Lα u² αᵢ along the
    /// fin normal (0, −sin γᵢ, cos γᵢ) times its deflection sign, drag ½ρS(C_D0 + C_D2 αᵢ²)u².
    Lift {
        /// Fin pressure-centre x, m (negative: aft of the centre of buoyancy).
        x: f64,
        /// Radial position of the pressure centre, m.
        radius: f64,
        /// Planform area of one fin, m².
        area: f64,
        /// Lift slope C_Lα, 1/rad.
        cl_alpha: f64,
        /// Zero-lift drag coefficient.
        cd0: f64,
        /// Drag growth with the square of the angle of attack, 1/rad².
        cd2: f64,
        /// Whether the local inflow (v, w, p, q, r at the fin) changes the angle of attack.
        /// Off when the hull coefficients already include the fins' lift (Prestero's do).
        inflow: bool,
    },
}

/// Fins and their actuators.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Fins {
    /// The force model.
    pub model: FinModel,
    /// Mechanical limit, rad (symmetric).
    pub max_rad: f64,
    /// Rate limit, rad/s.
    pub rate_max_radps: f64,
    /// First-order lag time constant, s.
    pub time_constant_s: f64,
    /// Roll angle of each fin, from +y towards +z, rad.
    pub roll_angle_rad: [f64; N_FINS],
    /// Each fin's roll angle with its sine and cosine, taken when the fins were built
    /// ([`Fins::roll_sin_cos`] falls back to computing them if `roll_angle_rad` has changed).
    #[serde(skip)]
    pub(crate) roll_trig: [(f64, f64, f64); N_FINS],
    /// Deflection sign of each fin (+1 or −1): positive fin angle moves the fin's force along
    /// sign × (0, −sin γ, cos γ).
    pub sign: [f64; N_FINS],
    /// Effectiveness factor of each fin (1 = healthy), used by the plant.
    pub effectiveness: [f64; N_FINS],
    /// Plant faults injected by a scenario (never read from a vehicle file).
    pub faults: PlantFinFaults,
    /// Stall of the fin lift (`None`: lift linear in the angle of attack at any angle, as
    /// without `fins.stall_deg`). Used only when [`PlantPhysics::stall`] is on.
    pub stall: Option<FinStall>,
}

impl Fins {
    /// The `(angle, sin, cos)` cache of roll angles `angles` for [`Fins::roll_sin_cos`].
    pub(crate) fn roll_trig_of(angles: &[f64; N_FINS]) -> [(f64, f64, f64); N_FINS] {
        let mut t = [(0.0, 0.0, 0.0); N_FINS];
        for (ti, a) in t.iter_mut().zip(angles) {
            let (s, c) = a.sin_cos();
            *ti = (*a, s, c);
        }
        t
    }

    /// `(sin γ, cos γ)` of fin `i`'s roll angle γ: the values cached at build (the model
    /// needs them at every evaluation), the same numbers as `roll_angle_rad[i].sin_cos()`.
    #[inline]
    pub fn roll_sin_cos(&self, i: usize) -> (f64, f64) {
        let (a, s, c) = self.roll_trig[i];
        if a.to_bits() == self.roll_angle_rad[i].to_bits() {
            (s, c)
        } else {
            self.roll_angle_rad[i].sin_cos()
        }
    }
}

/// The fins' stall (docs/math.md, "Fin stall"): the normalised lift curve
/// [`crate::vehicle::model::stall_curve`] is linear up to `angle_rad`, falls linearly to
/// `post_fraction` of its peak over `drop_rad`, then follows the flat plate's sin 2α shape
/// (zero at 90°).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FinStall {
    /// Stall angle of attack α_s, rad.
    pub angle_rad: f64,
    /// Width of the post-stall fall, rad.
    pub drop_rad: f64,
    /// Lift after the fall as a fraction of the peak (at α_s).
    pub post_fraction: f64,
    /// Distance aft of the centre of buoyancy at which the virtual fin model takes the local
    /// inflow angle, m (`fins.stall_lever_m`; not used by the per-fin model, which uses the
    /// fin's own position).
    pub lever_m: f64,
}

/// Fin faults of the true plant, injected from a scenario's timeline (`docs/allocation.md`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PlantFinFaults {
    /// The fin does not move (its angle is held).
    pub stuck: [bool; N_FINS],
    /// The fin is disconnected: it weathervanes to zero angle and makes no lift.
    pub floating: [bool; N_FINS],
    /// Multiplier of the rate limit (1 = healthy, < 1 slow).
    pub rate_factor: [f64; N_FINS],
    /// Multiplier of the servo time constant (1 = healthy, > 1 slow).
    pub lag_factor: [f64; N_FINS],
}

impl Default for PlantFinFaults {
    fn default() -> Self {
        PlantFinFaults {
            stuck: [false; N_FINS],
            floating: [false; N_FINS],
            rate_factor: [1.0; N_FINS],
            lag_factor: [1.0; N_FINS],
        }
    }
}

/// LQR weights by Bryson's rule, SI (maxima).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PlaneWeights {
    /// Maximum acceptable value of each state (SI, rad).
    pub state_max: [f64; 4],
    /// Number of states used (4 vertical, 3 horizontal, 2 roll).
    pub n: usize,
    /// Maximum acceptable virtual deflection, rad.
    pub input_max: f64,
}

impl PlaneWeights {
    /// The state maxima as a slice of length `n`.
    pub fn maxima(&self) -> &[f64] {
        &self.state_max[..self.n]
    }
}

/// Controller weights for the three planes.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ControllerWeights {
    /// [w, q, θ, ζ] and δs.
    pub vertical: PlaneWeights,
    /// [v, r, ψ] and δr.
    pub horizontal: PlaneWeights,
    /// [p, φ] and δp.
    pub roll: PlaneWeights,
}

/// A named set of plant settings: which of the plant's physics are on.
///
/// `Default` is the most faithful plant xrudder has; `Paper` is the plant of the paper's
/// reproduction (constant thrust, no stall, no hull wave forces, no free surface), which
/// `reproduce` uses so that its table keeps the paper's physics (`docs/vehicle-validation.md`
/// compares the two where they differ).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantProfile {
    /// Every model the vehicle file describes: propeller, fin stall, hull wave forces, free
    /// surface.
    #[default]
    Default,
    /// The paper's plant: constant thrust, linear fin lift, waves only through the relative
    /// velocity, no free surface.
    Paper,
}

impl PlantProfile {
    /// The switches of this profile.
    pub fn physics(self) -> PlantPhysics {
        match self {
            PlantProfile::Default => PlantPhysics {
                propeller: true,
                stall: true,
                hull_waves: true,
                free_surface: true,
            },
            PlantProfile::Paper => PlantPhysics {
                propeller: false,
                stall: false,
                hull_waves: false,
                free_surface: false,
            },
        }
    }

    /// The profile's name in files and flags.
    pub fn name(self) -> &'static str {
        match self {
            PlantProfile::Default => "default",
            PlantProfile::Paper => "paper",
        }
    }
}

/// Which parts of the plant's physics are on (set from a [`PlantProfile`]). A part the
/// vehicle file does not describe (e.g. a propeller on a vehicle with `model = "constant"`)
/// stays off whatever the switch says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct PlantPhysics {
    /// Thrust and torque from the propeller's shaft speed and advance ratio (off: the
    /// constant thrust of the trim).
    pub propeller: bool,
    /// Fin lift with stall (off: linear in the angle of attack at any angle).
    pub stall: bool,
    /// Froude–Krylov and added-mass forces of the wave acceleration on the hull (off: waves
    /// act only through the relative velocity).
    pub hull_waves: bool,
    /// The free surface: above it the hull is not in the water (off: hydrodynamics at any
    /// depth, as in the paper).
    pub free_surface: bool,
}

impl Default for PlantPhysics {
    fn default() -> Self {
        PlantProfile::Default.physics()
    }
}

/// A checked vehicle, SI inside.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// Name from the file.
    pub name: String,
    /// Free text from the file.
    pub description: String,
    /// The file it came from.
    pub source: PathBuf,
    /// Rigid-body mass, kg.
    pub mass_kg: f64,
    /// Length, m.
    pub length_m: f64,
    /// Water density, kg/m³.
    pub rho_kgm3: f64,
    /// Gravity, m/s².
    pub g_mps2: f64,
    /// Weight W = m g, N.
    pub weight_n: f64,
    /// Buoyancy B, N.
    pub buoyancy_n: f64,
    /// Centre of gravity below the centre of buoyancy, m (z down).
    pub z_g_m: f64,
    /// Design (trim) speed u0, m/s.
    pub design_speed_mps: f64,
    /// Rigid-body mass matrix M_RB about the centre of buoyancy.
    pub m_rb: Matrix6<f64>,
    /// Added mass M_A (positive-definite convention: M_A = −diag(X_u̇, …)).
    pub m_a: Matrix6<f64>,
    /// Inverse of M_RB + M_A.
    pub m_inv: Matrix6<f64>,
    /// Whether the added-mass Coriolis and centripetal terms C_A(ν_r)ν_r are computed from
    /// M_A (true), or already contained in the hydrodynamic coefficients (false, Prestero).
    pub added_mass_coriolis: bool,
    /// Hydrodynamic coefficients.
    pub hydro: Hydro,
    /// Surge force of the propulsion, N: the constant thrust, or with an active propeller the
    /// (1 − t) T of its trim shaft speed at the trim.
    pub thrust_n: f64,
    /// Whether the thrust was given in the file (false: set by trim at the design speed).
    pub thrust_from_file: bool,
    /// Propeller roll torque K_prop, N·m (constant; the propeller model's reaction −Q
    /// replaces it when the propeller is on).
    pub roll_torque_nm: f64,
    /// The propeller (`propulsion.model = "propeller"`), if the file describes one.
    pub propeller: Option<Propeller>,
    /// Shaft speed at trim, rev/s: the shaft command the runner holds (0 without an active
    /// propeller).
    pub shaft_rps: f64,
    /// Fins and actuators.
    pub fins: Fins,
    /// Effectiveness matrix T (rows δr, δs, δp) from the fin geometry, math.md section 6.
    pub effectiveness_matrix: SMatrix<f64, 3, N_FINS>,
    /// Pseudo-inverse allocator built on `effectiveness_matrix` and the fin limit.
    pub allocator: Allocator,
    /// The linear-model preset in use, if the file has presets.
    pub preset: Option<String>,
    /// The preset's coefficients, if any.
    pub linear: Option<LinearCoefficients>,
    /// Whether the linear hydrodynamic and fin derivatives were calibrated from `linear`.
    pub calibrated: bool,
    /// Controller weights.
    pub controller: ControllerWeights,
    /// The plant profile in force and its physics switches.
    pub profile: PlantProfile,
    /// Which parts of the plant's physics are on.
    pub physics: PlantPhysics,
    /// The quadratic damping of each profile (the one in force is in `hydro`).
    pub profile_damping: ProfileDamping,
    /// The hull as the wave forces and the free surface see it.
    pub hull: HullGeometry,
    /// The flight envelope (`[envelope]`).
    pub envelope: Envelope,
    /// The speed the propulsion is trimmed to when it is not the design speed (a campaign's
    /// `plant.speed_mps`; `None` in a vehicle file): the fin derivatives stay given at the
    /// design speed.
    pub plant_speed_mps: Option<f64>,
}

/// The flight envelope of a vehicle (`[envelope]`, docs/guidance.md): what the autopilot
/// never commands beyond and every run checks. The LQR weight `controller.vertical.
/// pitch_max_deg` is a design weight (Bryson's scale of an acceptable pitch excursion), not a
/// limit: the envelope's pitch limit is the one the runs are judged by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Envelope {
    /// Largest |pitch|, rad.
    pub pitch_max_rad: f64,
    /// Largest |roll|, rad.
    pub roll_max_rad: f64,
    /// Smallest depth, m.
    pub depth_min_m: f64,
    /// The rated depth, m (`None` for a file without `[envelope]`: no depth limit).
    pub rated_depth_m: Option<f64>,
    /// Smallest speed through the water as a fraction of the design speed.
    pub speed_min_fraction: f64,
}

impl Default for Envelope {
    fn default() -> Self {
        Envelope {
            pitch_max_rad: 30f64.to_radians(),
            roll_max_rad: 30f64.to_radians(),
            depth_min_m: 0.5,
            rated_depth_m: None,
            speed_min_fraction: 0.4,
        }
    }
}

impl Envelope {
    /// The largest depth, m (infinite without a rated depth).
    pub fn depth_max_m(&self) -> f64 {
        self.rated_depth_m.unwrap_or(f64::INFINITY)
    }
}

/// The hull as a circular cylinder for the wave forces and the free surface (docs/math.md,
/// "Wave forces on the hull"): its displaced volume ∇ = B/(ρ g) spread uniformly over the
/// length, centred on the centre of buoyancy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HullGeometry {
    /// Displaced volume ∇ = B/(ρ g), m³.
    pub volume_m3: f64,
    /// Hull diameter, m: `physical.diameter_m`, or that of the cylinder of volume ∇ and the
    /// vehicle's length, √(4∇/(πL)).
    pub diameter_m: f64,
    /// The mass matrix of the wave's inertia forces, M_FK + M_A: the displaced water's
    /// rigid-body mass ρ∇ diag(1, 1, 1, 0, L²/12, L²/12) (a uniform slender cylinder about its
    /// centre) plus the added mass. Times the generalised wave acceleration it gives the
    /// Froude–Krylov and added-mass force.
    pub wave_mass: Matrix6<f64>,
}

impl HullGeometry {
    /// The hull of a vehicle of length `length_m`, buoyancy `buoyancy_n`, water density
    /// `rho`, gravity `g`, added mass `m_a` and, if given, diameter `diameter_m`.
    pub fn new(
        length_m: f64,
        buoyancy_n: f64,
        rho: f64,
        g: f64,
        m_a: &Matrix6<f64>,
        diameter_m: Option<f64>,
    ) -> Self {
        let volume = buoyancy_n / (rho * g);
        let diameter =
            diameter_m.unwrap_or_else(|| (4.0 * volume / (std::f64::consts::PI * length_m)).sqrt());
        let mut wave_mass = *m_a;
        let m = rho * volume;
        for i in 0..3 {
            wave_mass[(i, i)] += m;
        }
        let rot = m * length_m * length_m / 12.0;
        wave_mass[(4, 4)] += rot;
        wave_mass[(5, 5)] += rot;
        HullGeometry {
            volume_m3: volume,
            diameter_m: diameter,
            wave_mass,
        }
    }
}

impl Vehicle {
    /// `", preset P"` when the vehicle has a linear-model preset, else empty (for labels).
    pub fn preset_label(&self) -> String {
        self.preset
            .as_ref()
            .map(|p| format!(", preset {p}"))
            .unwrap_or_default()
    }

    /// The speed [`crate::vehicle::trim::trim_thrust`] trims the propulsion to: the design
    /// speed unless a campaign set `plant_speed_mps`.
    pub fn trim_speed_mps(&self) -> f64 {
        self.plant_speed_mps.unwrap_or(self.design_speed_mps)
    }

    /// The vehicle's pseudo-inverse allocator (a copy).
    pub fn allocator(&self) -> Allocator {
        self.allocator
    }

    /// M_RB + M_A.
    pub fn mass_matrix(&self) -> Matrix6<f64> {
        self.m_rb + self.m_a
    }

    /// The propeller, when the file has one and the profile's `propeller` switch is on; else
    /// the thrust is the constant `thrust_n`.
    pub fn active_propeller(&self) -> Option<&Propeller> {
        self.propeller.as_ref().filter(|_| self.physics.propeller)
    }

    /// Put the plant under `profile` (its physics switches).
    /// The linear (calibrated) coefficients are kept; the quadratic damping becomes the
    /// profile's (`[profiles.paper.hydrodynamics]` of the vehicle file).
    pub fn set_profile(&mut self, profile: PlantProfile) {
        self.profile = profile;
        self.physics = profile.physics();
        let d = match profile {
            PlantProfile::Default => self.profile_damping.default,
            PlantProfile::Paper => self.profile_damping.paper,
        };
        d.apply(&mut self.hydro);
    }
}

/// Effectiveness matrix T (3×4, rows δr, δs, δp) from the fin geometry (math.md section 6).
///
/// Fin i pushes along dᵢ = sᵢ (0, −sin γᵢ, cos γᵢ) for a positive angle. Its rudder effect is
/// d_y (sideways force at the tail: N < 0), its stern-plane effect −d_z (upward force at the
/// tail: nose down), its roll effect −(cos γᵢ d_z − sin γᵢ d_y) (negative roll moment K). Each
/// row is normalised so that its absolute entries sum to one, which gives the paper's
/// `T = ¼[[1,1,1,1],[1,−1,1,−1],[1,1,−1,−1]]` for the X-tail.
pub fn effectiveness_matrix(fins: &Fins) -> SMatrix<f64, 3, N_FINS> {
    let mut t = SMatrix::<f64, 3, N_FINS>::zeros();
    for i in 0..N_FINS {
        let (sg, cg) = fins.roll_angle_rad[i].sin_cos();
        let dy = -fins.sign[i] * sg;
        let dz = fins.sign[i] * cg;
        t[(0, i)] = dy;
        t[(1, i)] = -dz;
        t[(2, i)] = -(cg * dz - sg * dy);
    }
    for r in 0..3 {
        let mut s: f64 = (0..N_FINS).map(|i| t[(r, i)].abs()).sum();
        if s < 1e-12 {
            s = 1.0;
        }
        for i in 0..N_FINS {
            let v = t[(r, i)] / s;
            // Snap rounding noise of the trigonometry to zero.
            t[(r, i)] = if v.abs() < 1e-12 { 0.0 } else { v };
        }
    }
    t
}
