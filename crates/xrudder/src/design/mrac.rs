//! MRAC baseline design (math.md section 5): the LQR closed loop as reference model,
//! P from A_mᵀ P + P A_m = −Q0, and a check of the adaptation gain against the controller
//! period: the design runs the discrete MRAC on the linear plane model for a reference step
//! and compares its command activity with the LQR's; a high ratio is reported as a risk.

use nalgebra::{DMatrix, SMatrix, SVector};
use serde::Serialize;
use xrudder_core::mrac::MracGains;

use crate::design::lqr::PlaneDesign;
use crate::linalg::{lyapunov, zoh, DesignError};

/// Largest accepted adaptation gain Γ (scenario `mrac.gamma`, `--mrac-gamma`).
pub const GAMMA_MAX: f64 = 1e9;

/// MRAC parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MracConfig {
    /// Adaptation gain Γ.
    pub gamma: f64,
    /// Bound θmax on ‖θ̂‖.
    pub theta_max: f64,
    /// Projection tolerance ε.
    pub epsilon: f64,
}

impl Default for MracConfig {
    fn default() -> Self {
        MracConfig {
            gamma: 1.0,
            theta_max: 2.0,
            epsilon: 0.1,
        }
    }
}

/// One plane's MRAC design.
#[derive(Debug, Clone, Serialize)]
pub struct MracPlaneDesign {
    /// A_m = A − B K.
    pub a_m: DMatrix<f64>,
    /// P (Q0 = I).
    pub p: DMatrix<f64>,
    /// P B.
    pub pb: DMatrix<f64>,
    /// K_g.
    pub k_g: f64,
    /// e^{A_m T}.
    pub ref_a: DMatrix<f64>,
    /// Φ(T) B K_g.
    pub ref_b: DMatrix<f64>,
    /// Φ(T) B.
    pub ref_bu: DMatrix<f64>,
    /// Command activity of MRAC over LQR's in the linear step test ([`probe_activity`]).
    pub activity_ratio: f64,
    /// The reference step of that test (output units).
    pub probe_step: f64,
    /// A warning when the ratio shows an oscillating (> 2) or diverging (> 10) adaptation.
    pub risk: Option<String>,
    /// Output index.
    pub output: usize,
    /// Controller period T.
    pub dt: f64,
    /// Parameters.
    pub config: MracConfig,
}

/// Design one plane's MRAC. `probe_step` is the reference step of the activity test (for
/// example twice the Bryson maximum of the output).
pub fn design_mrac_plane<const N: usize>(
    lqr: &PlaneDesign,
    output: usize,
    cfg: &MracConfig,
    dt: f64,
    probe_step: f64,
) -> Result<MracPlaneDesign, DesignError> {
    let a = &lqr.model.a;
    let b = &lqr.model.b;
    let n = a.nrows();
    if n != N {
        return Err(DesignError::DimensionMismatch(format!(
            "MRAC plane of {N} states given a model of {n}"
        )));
    }
    let a_m = a - b * &lqr.lqr.k;
    let p = lyapunov(&a_m, &DMatrix::identity(n, n))?;
    let pb = &p * b;
    let am_inv = a_m
        .clone()
        .try_inverse()
        .ok_or(DesignError::Singular("A_m"))?;
    let mut c = DMatrix::zeros(1, n);
    c[(0, output)] = 1.0;
    let k_g = -1.0 / (&c * &am_inv * b)[(0, 0)];
    let (ref_a, ref_b1) = zoh(&a_m, b, dt);
    let ref_b = &ref_b1 * k_g;
    let ref_bu = ref_b1;
    let mut d = MracPlaneDesign {
        a_m,
        p,
        pb,
        k_g,
        ref_a,
        ref_b,
        ref_bu,
        activity_ratio: 0.0,
        probe_step,
        risk: None,
        output,
        dt,
        config: *cfg,
    };
    let ratio = probe_activity::<N>(&d, lqr, probe_step);
    d.activity_ratio = ratio;
    d.risk = if !ratio.is_finite() || ratio > 10.0 {
        Some(format!(
            "Γ = {} diverges at T = {dt} s: in a linear step test the MRAC command moves {ratio:.1}x as much as the LQR's",
            cfg.gamma
        ))
    } else if ratio > 2.0 {
        Some(format!(
            "Γ = {} is high for T = {dt} s: in a linear step test the MRAC command moves {ratio:.1}x as much as the LQR's (oscillation)",
            cfg.gamma
        ))
    } else {
        None
    };
    Ok(d)
}

/// Rudder activity of MRAC relative to LQR in a linear test: the plane model discretised at
/// T, a reference step of `step` in the output with the command limited to ±`u_max`, 60 s.
/// Returns (total variation of the MRAC command) / (total variation of the LQR command), or
/// infinity if the MRAC run diverges.
pub fn probe_activity<const N: usize>(d: &MracPlaneDesign, lqr: &PlaneDesign, step: f64) -> f64 {
    use xrudder_core::mrac::MracPlane;
    use xrudder_core::plane::{LqrGains, LqrPlane, PlaneController};
    let (ad, bd) = zoh(&lqr.model.a, &lqr.model.b, d.dt);
    let ad = SMatrix::<f64, N, N>::from_fn(|i, j| ad[(i, j)]);
    let bd = SVector::<f64, N>::from_fn(|i, _| bd[(i, 0)]);
    let mut gains = d.gains::<N>(lqr);
    gains.x_trim = SVector::zeros();
    gains.u_trim = 0.0;
    let lgains = LqrGains {
        k: gains.k,
        x_trim: SVector::zeros(),
        u_trim: 0.0,
        u_max: gains.u_max,
        output: Some(d.output),
    };
    let mut tv = [0.0f64; 2];
    for (which, t) in tv.iter_mut().enumerate() {
        let mut mrac = MracPlane::new(gains);
        let mut lq = LqrPlane::new(lgains);
        let mut x = SVector::<f64, N>::zeros();
        let mut prev = 0.0;
        for _ in 0..600 {
            let u = if which == 0 {
                mrac.update(&x, step)
            } else {
                lq.update(&x, step)
            };
            *t += (u - prev).abs();
            prev = u;
            x = ad * x + bd * u;
            if !x.iter().all(|v| v.is_finite() && v.abs() < 1e6) {
                return f64::INFINITY;
            }
        }
    }
    tv[0] / tv[1].max(1e-12)
}

impl MracPlaneDesign {
    /// Online gains for a plane of `N` states.
    pub fn gains<const N: usize>(&self, lqr: &PlaneDesign) -> MracGains<N> {
        MracGains {
            k: SVector::from_fn(|i, _| lqr.lqr.k[(0, i)]),
            x_trim: SVector::from_fn(|i, _| lqr.x_trim[i]),
            u_trim: lqr.u_trim,
            u_max: lqr.u_max,
            output: self.output,
            k_g: self.k_g,
            ref_a: SMatrix::from_fn(|i, j| self.ref_a[(i, j)]),
            ref_b: SVector::from_fn(|i, _| self.ref_b[(i, 0)]),
            ref_bu: SVector::from_fn(|i, _| self.ref_bu[(i, 0)]),
            pb: SVector::from_fn(|i, _| self.pb[(i, 0)]),
            gamma: self.config.gamma,
            theta_max: self.config.theta_max,
            epsilon: self.config.epsilon,
            dt: self.dt,
        }
    }
}
