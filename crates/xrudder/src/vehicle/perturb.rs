//! Perturbing a built vehicle (after calibration and trim): the numeric quantities a
//! robustness campaign may change, by their vehicle-file names, and the groups they belong
//! to. Setting a quantity keeps the vehicle consistent: a mass, inertia, centre of gravity or
//! added-mass change rebuilds the mass matrices and their inverse, a buoyancy change the
//! hull's displaced volume; `plant.speed_mps` re-trims the constant thrust or the shaft speed
//! to that speed without changing the speed the fin derivatives are given at.
//!
//! Names are the vehicle file's keys (`hydrodynamics.y_uv`, `physical.mass_kg`,
//! `fins.effectiveness.2`), in the file's units (degrees where the key says `_deg`/`_dps`).

use nalgebra::Matrix6;

use super::params::{FinModel, HullGeometry, Vehicle, N_FINS};
use crate::error::{Error, Result};

/// What a quantity of [`quantities`] describes: the groups a campaign can perturb at once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// The hydrodynamic derivatives of `[hydrodynamics]` (Prestero's set).
    Hydrodynamics,
    /// The added-mass derivatives of `[added_mass]`.
    AddedMass,
    /// Mass, inertia and buoyancy.
    Mass,
    /// The centre of gravity.
    CentreOfGravity,
    /// Each fin's effectiveness, and the fin lift derivatives.
    FinEffectiveness,
    /// The fin servos: rate limit and time constant.
    Actuator,
    /// The speed the propulsion holds.
    Speed,
    /// The per-fin lift model's pressure-centre position (`fins.x_m`): what `identify` fits
    /// with the lift slope for the moment of the fins' lift. Not a campaign group.
    FinGeometry,
}

impl Group {
    /// The group's name in campaign files.
    pub fn name(self) -> &'static str {
        match self {
            Group::Hydrodynamics => "hydrodynamics",
            Group::AddedMass => "added-mass",
            Group::Mass => "mass",
            Group::CentreOfGravity => "centre-of-gravity",
            Group::FinEffectiveness => "fin-effectiveness",
            Group::Actuator => "actuator",
            Group::Speed => "speed",
            Group::FinGeometry => "fin-geometry",
        }
    }
}

/// A perturbable quantity of a vehicle.
#[derive(Clone, Copy)]
pub struct Quantity {
    /// The dotted name (the vehicle file's key).
    pub name: &'static str,
    /// Its group.
    pub group: Group,
    get: fn(&Vehicle) -> f64,
    set: fn(&mut Vehicle, f64),
    /// The change needs the mass matrices rebuilt.
    mass: bool,
}

impl std::fmt::Debug for Quantity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Quantity")
            .field("name", &self.name)
            .field("group", &self.group)
            .finish()
    }
}

macro_rules! hydro {
    ($($f:ident),+ $(,)?) => {
        [$(Quantity {
            name: concat!("hydrodynamics.", stringify!($f)),
            group: Group::Hydrodynamics,
            get: |v| v.hydro.$f,
            set: |v, x| v.hydro.$f = x,
            mass: false,
        }),+]
    };
}

macro_rules! added {
    ($($name:literal => ($r:literal, $c:literal)),+ $(,)?) => {
        // The file gives −M_A's entries (the SNAME derivatives): M_A = −X_u̇ … A cross term
        // sets its symmetric twin too (Y_ṙ = N_v̇, Z_q̇ = M_ẇ), as the vehicle file requires.
        [$(Quantity {
            name: concat!("added_mass.", $name),
            group: Group::AddedMass,
            get: |v| -v.m_a[($r, $c)],
            set: |v, x| {
                v.m_a[($r, $c)] = -x;
                v.m_a[($c, $r)] = -x;
            },
            mass: true,
        }),+]
    };
}

const HYDRO: [Quantity; 33] = hydro!(
    x_uabsu, x_wq, x_qq, x_vr, x_rr, y_vabsv, y_rabsr, y_uv, y_ur, y_wp, y_pq, z_wabsw, z_qabsq,
    z_uw, z_uq, z_vp, z_rp, z_theta, k_pabsp, k_p, m_wabsw, m_qabsq, m_uw, m_uq, m_vp, m_rp,
    m_theta, n_vabsv, n_rabsr, n_uv, n_ur, n_wp, n_pq,
);

const ADDED: [Quantity; 8] = added!(
    "x_udot_kg" => (0, 0),
    "y_vdot_kg" => (1, 1),
    "z_wdot_kg" => (2, 2),
    "k_pdot_kgm2" => (3, 3),
    "m_qdot_kgm2" => (4, 4),
    "n_rdot_kgm2" => (5, 5),
    "y_rdot_kgm" => (1, 5),
    "z_qdot_kgm" => (2, 4),
);

/// The rigid-body inertias (I_x, I_y, I_z about the centre of gravity) of `v`'s mass matrix.
fn inertias(v: &Vehicle) -> [f64; 3] {
    let m = v.m_rb[(0, 0)];
    let zg2 = v.z_g_m * v.z_g_m;
    [
        v.m_rb[(3, 3)] - m * zg2,
        v.m_rb[(4, 4)] - m * zg2,
        v.m_rb[(5, 5)],
    ]
}

/// M_RB of mass `m`, inertias `i` and centre of gravity `z_g` below the centre of buoyancy
/// (the vehicle file's construction).
fn rigid_body(m: f64, i: [f64; 3], z_g: f64) -> Matrix6<f64> {
    let mut r = Matrix6::zeros();
    r[(0, 0)] = m;
    r[(1, 1)] = m;
    r[(2, 2)] = m;
    r[(3, 3)] = i[0] + m * z_g * z_g;
    r[(4, 4)] = i[1] + m * z_g * z_g;
    r[(5, 5)] = i[2];
    r[(0, 4)] = m * z_g;
    r[(4, 0)] = m * z_g;
    r[(1, 3)] = -m * z_g;
    r[(3, 1)] = -m * z_g;
    r
}

fn set_mass(v: &mut Vehicle, m: f64) {
    let i = inertias(v);
    v.mass_kg = m;
    v.weight_n = m * v.g_mps2;
    v.m_rb = rigid_body(m, i, v.z_g_m);
}

fn set_inertia(v: &mut Vehicle, k: usize, x: f64) {
    let mut i = inertias(v);
    i[k] = x;
    v.m_rb = rigid_body(v.mass_kg, i, v.z_g_m);
}

fn set_z_g(v: &mut Vehicle, z: f64) {
    let i = inertias(v);
    v.z_g_m = z;
    v.m_rb = rigid_body(v.mass_kg, i, z);
}

fn set_buoyancy(v: &mut Vehicle, b: f64) {
    v.buoyancy_n = b;
    // The displaced volume follows; the hull's diameter stays as it was.
    v.hull = HullGeometry::new(
        v.length_m,
        b,
        v.rho_kgm3,
        v.g_mps2,
        &v.m_a,
        Some(v.hull.diameter_m),
    );
}

/// The fin lift derivatives of the fin model, scaled together by `k` (their ratio to the
/// nominal is what `fins.lift_scale` reads back).
fn fin_lift(v: &Vehicle) -> f64 {
    match v.fins.model {
        FinModel::Virtual { z_ds, .. } => z_ds,
        FinModel::Lift { cl_alpha, .. } => cl_alpha,
    }
}

fn set_fin_lift(v: &mut Vehicle, x: f64) {
    let k = x / fin_lift(v);
    match &mut v.fins.model {
        FinModel::Virtual {
            z_ds,
            m_ds,
            y_dr,
            n_dr,
            k_dp,
            ..
        } => {
            *z_ds *= k;
            *m_ds *= k;
            *y_dr *= k;
            *n_dr *= k;
            *k_dp *= k;
        }
        FinModel::Lift { cl_alpha, .. } => *cl_alpha *= k,
    }
}

/// The speed the propulsion holds: the plant's trim speed (its design speed unless a
/// campaign set another); [`finish`] re-trims the propulsion to it.
fn plant_speed(v: &Vehicle) -> f64 {
    v.trim_speed_mps()
}

fn set_plant_speed(v: &mut Vehicle, u: f64) {
    v.plant_speed_mps = Some(u);
}

macro_rules! fin_eff {
    ($($i:literal),+) => {
        [$(Quantity {
            name: concat!("fins.effectiveness.", $i),
            group: Group::FinEffectiveness,
            get: |v| v.fins.effectiveness[$i - 1],
            set: |v, x| v.fins.effectiveness[$i - 1] = x,
            mass: false,
        }),+]
    };
}

/// The per-fin lift model's pressure-centre x (NaN for the virtual fin model, which has
/// no fin position: [`finish`] refuses it being set there).
fn fin_x(v: &Vehicle) -> f64 {
    match v.fins.model {
        FinModel::Lift { x, .. } => x,
        FinModel::Virtual { .. } => f64::NAN,
    }
}

fn set_fin_x(v: &mut Vehicle, x_new: f64) {
    if let FinModel::Lift { x, .. } = &mut v.fins.model {
        *x = x_new;
    }
}

const OTHER: [Quantity; 15] = {
    let [e1, e2, e3, e4] = fin_eff!(1, 2, 3, 4);
    [
        Quantity {
            name: "physical.mass_kg",
            group: Group::Mass,
            get: |v| v.mass_kg,
            set: set_mass,
            mass: true,
        },
        Quantity {
            name: "physical.buoyancy_n",
            group: Group::Mass,
            get: |v| v.buoyancy_n,
            set: set_buoyancy,
            mass: false,
        },
        Quantity {
            name: "physical.ix_kgm2",
            group: Group::Mass,
            get: |v| inertias(v)[0],
            set: |v, x| set_inertia(v, 0, x),
            mass: true,
        },
        Quantity {
            name: "physical.iy_kgm2",
            group: Group::Mass,
            get: |v| inertias(v)[1],
            set: |v, x| set_inertia(v, 1, x),
            mass: true,
        },
        Quantity {
            name: "physical.iz_kgm2",
            group: Group::Mass,
            get: |v| inertias(v)[2],
            set: |v, x| set_inertia(v, 2, x),
            mass: true,
        },
        Quantity {
            name: "physical.z_g_m",
            group: Group::CentreOfGravity,
            get: |v| v.z_g_m,
            set: set_z_g,
            mass: true,
        },
        e1,
        e2,
        e3,
        e4,
        Quantity {
            name: "fins.lift",
            group: Group::FinEffectiveness,
            get: fin_lift,
            set: set_fin_lift,
            mass: false,
        },
        Quantity {
            name: "fins.x_m",
            group: Group::FinGeometry,
            get: fin_x,
            set: set_fin_x,
            mass: false,
        },
        Quantity {
            name: "fins.rate_max_dps",
            group: Group::Actuator,
            get: |v| v.fins.rate_max_radps.to_degrees(),
            set: |v, x| v.fins.rate_max_radps = x.to_radians(),
            mass: false,
        },
        Quantity {
            name: "fins.time_constant_s",
            group: Group::Actuator,
            get: |v| v.fins.time_constant_s,
            set: |v, x| v.fins.time_constant_s = x,
            mass: false,
        },
        Quantity {
            name: "plant.speed_mps",
            group: Group::Speed,
            get: plant_speed,
            set: set_plant_speed,
            mass: false,
        },
    ]
};

/// Every perturbable vehicle quantity, in a fixed order: the hydrodynamic derivatives, the
/// added mass, then mass and buoyancy, centre of gravity, fins, servos and speed.
pub fn quantities() -> impl Iterator<Item = &'static Quantity> {
    HYDRO.iter().chain(ADDED.iter()).chain(OTHER.iter())
}

/// The quantity named `name`, if there is one.
pub fn quantity(name: &str) -> Option<&'static Quantity> {
    quantities().find(|q| q.name == name)
}

/// The quantities of group `g`, in [`quantities`] order.
pub fn group(g: Group) -> impl Iterator<Item = &'static Quantity> {
    quantities().filter(move |q| q.group == g)
}

/// The names of the fins' effectiveness quantities, fin 1 first.
pub const FIN_EFFECTIVENESS: [&str; N_FINS] = [
    "fins.effectiveness.1",
    "fins.effectiveness.2",
    "fins.effectiveness.3",
    "fins.effectiveness.4",
];

impl Quantity {
    /// The quantity's value on `v`.
    pub fn get(&self, v: &Vehicle) -> f64 {
        (self.get)(v)
    }

    /// Set it on `v` (call [`finish`] once every quantity is set).
    pub fn set(&self, v: &mut Vehicle, x: f64) {
        (self.set)(v, x);
    }

    /// Whether a change needs the mass matrices rebuilt.
    pub fn changes_mass(&self) -> bool {
        self.mass
    }
}

/// Make a perturbed vehicle consistent: check that every perturbed quantity is finite and
/// physical, rebuild M_RB + M_A and its inverse, the hull's wave mass, and re-trim the
/// propulsion when `plant.speed_mps` was set.
///
/// # Errors
///
/// A sample that makes the vehicle invalid (a non-finite value, a mass, inertia or buoyancy
/// not positive, a mass matrix that is not positive definite, a fin effectiveness outside
/// [0, 1], a servo rate or time constant not positive, a speed the propulsion cannot trim),
/// with the reason.
pub fn finish(v: &mut Vehicle) -> Result<()> {
    let bad = |m: String| Err(Error::Numerical(format!("invalid perturbed vehicle: {m}")));
    for q in quantities() {
        let x = q.get(v);
        // The virtual fin model has no fin position (its getter says NaN, its setter ignores).
        if q.name == "fins.x_m" && matches!(v.fins.model, FinModel::Virtual { .. }) {
            continue;
        }
        if !x.is_finite() {
            return bad(format!("{} = {x} is not finite", q.name));
        }
    }
    let i = inertias(v);
    if v.mass_kg <= 0.0 || i.iter().any(|x| *x <= 0.0) {
        return bad(format!(
            "mass {} kg and inertias {:?} kg m^2 must be positive",
            v.mass_kg, i
        ));
    }
    if v.buoyancy_n <= 0.0 {
        return bad(format!("buoyancy {} N must be positive", v.buoyancy_n));
    }
    if v.fins
        .effectiveness
        .iter()
        .any(|e| !(0.0..=1.0).contains(e))
    {
        return bad(format!(
            "fin effectiveness {:?} must be within [0, 1]",
            v.fins.effectiveness
        ));
    }
    if v.fins.rate_max_radps <= 0.0 || v.fins.time_constant_s < 0.0 {
        return bad(format!(
            "fin rate {} deg/s must be positive and time constant {} s not negative",
            v.fins.rate_max_radps.to_degrees(),
            v.fins.time_constant_s
        ));
    }
    let m = v.m_rb + v.m_a;
    if (m - m.transpose()).amax() > 1e-12 * m.amax() {
        return bad("the mass matrix M_RB + M_A is not symmetric".into());
    }
    if m.cholesky().is_none() {
        return bad("the mass matrix M_RB + M_A is not positive definite".into());
    }
    match m.try_inverse() {
        Some(inv) => v.m_inv = inv,
        None => return bad("the mass matrix M_RB + M_A is singular".into()),
    }
    v.hull = HullGeometry::new(
        v.length_m,
        v.buoyancy_n,
        v.rho_kgm3,
        v.g_mps2,
        &v.m_a,
        Some(v.hull.diameter_m),
    );
    if let Some(u) = v.plant_speed_mps {
        if u <= 0.0 {
            return bad(format!("plant.speed_mps = {u} must be positive"));
        }
        // Trim the propulsion at u; the fin derivatives stay given at the design speed.
        super::trim::trim_thrust(v).map_err(|e| {
            Error::Numerical(format!(
                "invalid perturbed vehicle: the propulsion does not trim at plant.speed_mps = {u}: {e}"
            ))
        })?;
    }
    Ok(())
}
