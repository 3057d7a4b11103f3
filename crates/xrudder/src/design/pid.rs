//! Cascaded PID design by successive loop closure (Fossen 2021, ch. 15; Beard & McLain 2012,
//! ch. 6) on the linearised plane models the LQR uses (`docs/controllers.md`).
//!
//! 1. **Reduced model.** The sway (heading) or heave (depth) velocity, the plane's fastest
//!    stable mode, is residualised (its derivative set to zero, a singular perturbation):
//!    `ω̇ = α_ω ω + α_a a + β δ` for the yaw rate (ω = r, a = ψ, α_a = 0) or the pitch
//!    (ω = q, a = θ). Exact at DC; [`reduce`] refuses a plane whose velocity mode is not stable.
//! 2. **Inner loop, by pole placement on the reduced model.** Heading: `δ = k_c r_c − k_m r`
//!    puts the yaw-rate pole at −ω_i, `k_m = (α_ω + ω_i)/β`. Depth: `δ = k_c θ_c − k_m θ −
//!    k_q q` puts the pitch poles at `s² + 2ζω_i s + ω_i²`, `k_m = (α_a + ω_i²)/β`,
//!    `k_q = (α_ω + 2ζω_i)/β`. The reference gain k_c (ω_i/β, ω_i²/β) gives the inner loop unit
//!    steady gain on the reduced model: without it a pitch loop against a strong restoring
//!    moment (the paper vehicle: α_a = −1.68 s⁻², ω_i² = 2.25 s⁻² at T = 0.2 s) reaches only a
//!    quarter of its reference, and the bounded pitch reference cannot make up for it.
//! 3. **Outer loop at ω_o = ω_i / W** (bandwidth separation W). The closed inner loop on the
//!    full plane model (velocity state included) gives the steady output rate per unit of
//!    inner reference, `g` (ψ̇ per r_c, or ζ̇ per θ_c, about −U); the outer PI
//!    `m_c = k_o e + I`, `İ = k_i e` on `ẏ = g m_c` has the double pole at −ω_o for ζ = 1:
//!    `k_o = 2ζω_o/g`, `k_i = ω_o²/g`. Anti-windup back-calculation with `T_t = T_i = k_o/k_i`.
//! 4. **Inner bandwidth from the period.** By default `ω_i = min(0.3/T, 2 rad/s)`: the hold
//!    and the one-period computation delay then cost about ω_i T = 0.3 rad (17°) of phase at
//!    the inner crossover; `[pid] bandwidth_radps` overrides it.
//!
//! The margins of the loop as it runs (sampled, full plane model) are in
//! [`crate::design::margins::pid_loop`]; a design whose sampled loop is unstable is refused
//! above 0.2 s like the others.

use nalgebra::{DMatrix, SVector};
use serde::Serialize;
use xrudder_core::pid::PidGains;

use crate::design::lqr::{LqrDesign, PlaneDesign};

/// Smallest accepted inner bandwidth, rad/s.
pub const BANDWIDTH_MIN_RADPS: f64 = 0.05;
/// Largest accepted inner bandwidth, rad/s.
pub const BANDWIDTH_MAX_RADPS: f64 = 20.0;
/// The default inner bandwidth is this over the controller period, rad.
pub const BANDWIDTH_PERIOD_RAD: f64 = 0.3;
/// The default inner bandwidth is at most this, rad/s.
pub const BANDWIDTH_CAP_RADPS: f64 = 2.0;
/// Accepted bandwidth separation W.
pub const SEPARATION_RANGE: (f64, f64) = (2.0, 50.0);
/// Accepted damping ζ.
pub const DAMPING_RANGE: (f64, f64) = (0.3, 2.0);

/// `[pid]` settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PidConfig {
    /// Inner-loop bandwidth ω_i, rad/s; `None`: min(0.3/T, 2 rad/s).
    pub bandwidth_radps: Option<f64>,
    /// Bandwidth separation W = ω_i / ω_o.
    pub separation: f64,
    /// Damping ζ of the pitch loop and of the outer PI.
    pub damping: f64,
}

impl Default for PidConfig {
    fn default() -> Self {
        PidConfig {
            bandwidth_radps: None,
            separation: 8.0,
            damping: 1.0,
        }
    }
}

impl PidConfig {
    /// The inner bandwidth at controller period `dt`.
    pub fn inner_bandwidth(&self, dt: f64) -> f64 {
        self.bandwidth_radps
            .unwrap_or_else(|| (BANDWIDTH_PERIOD_RAD / dt).min(BANDWIDTH_CAP_RADPS))
    }
}

/// Why a PID (or SMC) plane could not be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CascadeDesignError {
    /// The plane model cannot be reduced or its numbers do not allow the design.
    #[error("{plane}: {reason}")]
    Model {
        /// `vertical` or `horizontal`.
        plane: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// The plane's reduced rate model `ω̇ = α_ω ω + α_a a + β δ`, deviations from trim.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReducedModel {
    /// α_ω, 1/s.
    pub alpha_rate: f64,
    /// α_a, 1/s².
    pub alpha_angle: f64,
    /// β, 1/s² per rad.
    pub beta: f64,
}

/// The indices of a plane: fast velocity (residualised), rate, angle, output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneIndices {
    /// Sway or heave velocity.
    pub velocity: usize,
    /// r or q.
    pub rate: usize,
    /// ψ or θ.
    pub angle: usize,
    /// ψ or ζ.
    pub output: usize,
}

/// Heading plane [v, r, ψ].
pub const HORIZONTAL: PlaneIndices = PlaneIndices {
    velocity: 0,
    rate: 1,
    angle: 2,
    output: 2,
};
/// Depth plane [w, q, θ, ζ].
pub const VERTICAL: PlaneIndices = PlaneIndices {
    velocity: 0,
    rate: 1,
    angle: 2,
    output: 3,
};

fn model_err(plane: &'static str, reason: impl Into<String>) -> CascadeDesignError {
    CascadeDesignError::Model {
        plane,
        reason: reason.into(),
    }
}

fn plane_name(ix: &PlaneIndices) -> &'static str {
    if ix.output == ix.angle {
        "horizontal"
    } else {
        "vertical"
    }
}

/// Residualise the velocity state of `(a, b)`: the reduced rate model (module docs, 1).
///
/// # Errors
///
/// When the velocity mode is not stable (A_vv ≥ 0), β is zero or a number is not finite.
pub fn reduce(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    ix: &PlaneIndices,
) -> Result<ReducedModel, CascadeDesignError> {
    let p = plane_name(ix);
    let (v, r, g) = (ix.velocity, ix.rate, ix.angle);
    let avv = a[(v, v)];
    if avv.is_nan() || avv >= 0.0 {
        return Err(model_err(
            p,
            format!("the velocity mode is not stable (A_vv = {avv}): it cannot be residualised"),
        ));
    }
    let m = ReducedModel {
        alpha_rate: a[(r, r)] - a[(r, v)] * a[(v, r)] / avv,
        alpha_angle: if ix.output == ix.angle {
            0.0
        } else {
            a[(r, g)] - a[(r, v)] * a[(v, g)] / avv
        },
        beta: b[(r, 0)] - a[(r, v)] * b[(v, 0)] / avv,
    };
    if !(m.alpha_rate.is_finite() && m.alpha_angle.is_finite() && m.beta.is_finite())
        || m.beta == 0.0
    {
        return Err(model_err(
            p,
            format!("the reduced model has no usable fin effectiveness ({m:?})"),
        ));
    }
    Ok(m)
}

/// The steady rate of the output per unit of inner reference with the inner law
/// `δ = k_c m_c − k_m x[m] − k_q x[q]` closed on the full plane model (the output state
/// removed: it is an integrator).
///
/// # Errors
///
/// When the inner closed loop is singular or the gain is not finite or zero.
pub fn outer_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    ix: &PlaneIndices,
    inner: usize,
    (k_reference, k_inner): (f64, f64),
    rate: Option<(usize, f64)>,
) -> Result<f64, CascadeDesignError> {
    let p = plane_name(ix);
    let n = a.nrows();
    let keep: Vec<usize> = (0..n).filter(|&i| i != ix.output).collect();
    let m = keep.len();
    let mut k = DMatrix::zeros(1, n);
    k[(0, inner)] += k_inner;
    if let Some((q, kq)) = rate {
        k[(0, q)] += kq;
    }
    let acl = a - b * &k;
    let asub = DMatrix::from_fn(m, m, |i, j| acl[(keep[i], keep[j])]);
    let worst = crate::linalg::eigenvalues(&asub)
        .iter()
        .fold(f64::NEG_INFINITY, |w, e| w.max(e.re));
    if worst.is_nan() || worst >= 0.0 {
        return Err(model_err(
            p,
            format!("the inner loop closed on the full plane model is not stable (an eigenvalue with real part {worst:.4})"),
        ));
    }
    let bsub = DMatrix::from_fn(m, 1, |i, _| b[(keep[i], 0)] * k_reference);
    let x = asub
        .lu()
        .solve(&(-bsub))
        .ok_or_else(|| model_err(p, "the closed inner loop is singular"))?;
    let g: f64 = (0..m).map(|i| a[(ix.output, keep[i])] * x[(i, 0)]).sum();
    if !g.is_finite() || g.abs() < 1e-9 {
        return Err(model_err(
            p,
            format!("the output does not respond to the inner loop (gain {g})"),
        ));
    }
    Ok(g)
}

/// The depth rate per rad of pitch in a steady straight dive of the plane model [w, q, θ, ζ]
/// (ẇ = q̇ = 0, q = 0: heave velocity and stern plane from the two equations), about −U.
pub fn dive_gain(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<f64> {
    let (w, q, th, z) = (
        VERTICAL.velocity,
        VERTICAL.rate,
        VERTICAL.angle,
        VERTICAL.output,
    );
    let m = DMatrix::from_row_slice(2, 2, &[a[(w, w)], b[(w, 0)], a[(q, w)], b[(q, 0)]]);
    let rhs = DMatrix::from_row_slice(2, 1, &[-a[(w, th)], -a[(q, th)]]);
    let x = m.lu().solve(&rhs)?;
    let g = a[(z, w)] * x[(0, 0)] + a[(z, th)];
    (g.is_finite() && g != 0.0).then_some(g)
}

/// One plane's cascaded PID design.
#[derive(Debug, Clone, Serialize)]
pub struct PidPlaneDesign {
    /// The reduced model the inner loop is placed on.
    pub model: ReducedModel,
    /// ω_i, rad/s.
    pub inner_bandwidth_radps: f64,
    /// ω_o = ω_i / W, rad/s.
    pub outer_bandwidth_radps: f64,
    /// The output rate per unit of inner reference through the closed inner loop.
    pub outer_plant_gain: f64,
    /// k_o.
    pub k_outer: f64,
    /// k_i.
    pub k_integral: f64,
    /// k_m (on the measured inner variable).
    pub k_inner: f64,
    /// k_c (on the inner reference).
    pub k_reference: f64,
    /// k_q (0 for heading).
    pub k_rate: f64,
    /// Bound of the inner reference and of the integrator.
    pub inner_max: f64,
    /// Back-calculation tracking time T_t = k_o/k_i, s.
    pub tracking_s: f64,
    /// Output index.
    pub output: usize,
    /// Inner-variable index.
    pub inner: usize,
    /// Rate index (depth only).
    pub rate: Option<usize>,
    /// Controller period T, s.
    pub dt: f64,
}

impl PidPlaneDesign {
    /// Online gains for a plane of `N` states (trim and limits from the LQR plane design).
    pub fn gains<const N: usize>(&self, p: &PlaneDesign) -> PidGains<N> {
        PidGains {
            x_trim: SVector::from_fn(|i, _| p.x_trim[i]),
            u_trim: p.u_trim,
            u_max: p.u_max,
            output: self.output,
            inner: self.inner,
            rate: self.rate,
            k_outer: self.k_outer,
            k_integral: self.k_integral,
            inner_max: self.inner_max,
            k_inner: self.k_inner,
            k_reference: self.k_reference,
            k_rate: self.k_rate,
            tracking_s: self.tracking_s,
            dt: self.dt,
        }
    }
}

/// The outer PI on `ẏ = g m_c` with the double pole at −ω_o (ζ = 1) or `s² + 2ζω_o s + ω_o²`.
fn outer_pi(g: f64, omega_o: f64, zeta: f64) -> (f64, f64) {
    (2.0 * zeta * omega_o / g, omega_o * omega_o / g)
}

/// The steady turn rate per rad of rudder of the (v, r) model, 1/s.
pub fn turn_rate_gain(p: &PlaneDesign) -> Option<f64> {
    let a = &p.model.a;
    let b = &p.model.b;
    let a2 = DMatrix::from_fn(2, 2, |i, j| a[(i, j)]);
    let b2 = DMatrix::from_fn(2, 1, |i, _| b[(i, 0)]);
    let x = a2.lu().solve(&(-b2))?;
    let k = x[(1, 0)];
    k.is_finite().then_some(k)
}

/// The bound of the heading law's yaw-rate reference: the steady turn rate of the linear
/// model at 70 % rudder (the shaper's turn, docs/guidance.md), at most 0.5 rad/s.
pub fn yaw_rate_bound(p: &PlaneDesign) -> f64 {
    let r = turn_rate_gain(p).map_or(0.2, |k| 0.7 * p.u_max * k.abs());
    if r.is_finite() && r > 0.0 {
        r.min(0.5)
    } else {
        0.2
    }
}

fn check_config(cfg: &PidConfig, dt: f64) -> Result<f64, CascadeDesignError> {
    let w = cfg.inner_bandwidth(dt);
    if !(w.is_finite() && w > 0.0 && dt.is_finite() && dt > 0.0) {
        return Err(model_err(
            "vertical",
            format!("the inner bandwidth {w} rad/s at T = {dt} s is not usable"),
        ));
    }
    Ok(w)
}

/// Design both planes' PID cascades from the LQR design's plane models at controller period
/// `dt`; `pitch_max_rad` is the envelope's pitch limit (the pitch reference is bounded at
/// half of it, as the shaper's dive).
///
/// # Errors
///
/// [`CascadeDesignError`] naming the plane when its model cannot be reduced or the inner loop
/// does not reach the output.
pub fn design_pid(
    lqr: &LqrDesign,
    cfg: &PidConfig,
    pitch_max_rad: f64,
    dt: f64,
) -> Result<(PidPlaneDesign, PidPlaneDesign), CascadeDesignError> {
    let wi = check_config(cfg, dt)?;
    let wo = wi / cfg.separation;
    let z = cfg.damping;
    // Depth: pitch PD on the reduced model, depth PI through it.
    let pv = &lqr.vertical;
    let mv = reduce(&pv.model.a, &pv.model.b, &VERTICAL)?;
    let k_m = (mv.alpha_angle + wi * wi) / mv.beta;
    let k_c = wi * wi / mv.beta;
    let k_q = (mv.alpha_rate + 2.0 * z * wi) / mv.beta;
    let g = outer_gain(
        &pv.model.a,
        &pv.model.b,
        &VERTICAL,
        VERTICAL.angle,
        (k_c, k_m),
        Some((VERTICAL.rate, k_q)),
    )?;
    let (k_o, k_i) = outer_pi(g, wo, z);
    let vertical = PidPlaneDesign {
        model: mv,
        inner_bandwidth_radps: wi,
        outer_bandwidth_radps: wo,
        outer_plant_gain: g,
        k_outer: k_o,
        k_integral: k_i,
        k_inner: k_m,
        k_reference: k_c,
        k_rate: k_q,
        inner_max: 0.5 * pitch_max_rad,
        tracking_s: k_o / k_i,
        output: VERTICAL.output,
        inner: VERTICAL.angle,
        rate: Some(VERTICAL.rate),
        dt,
    };
    // Heading: yaw-rate P on the reduced model, heading PI through it.
    let ph = &lqr.horizontal;
    let mh = reduce(&ph.model.a, &ph.model.b, &HORIZONTAL)?;
    let k_r = (mh.alpha_rate + wi) / mh.beta;
    let k_c = wi / mh.beta;
    let g = outer_gain(
        &ph.model.a,
        &ph.model.b,
        &HORIZONTAL,
        HORIZONTAL.rate,
        (k_c, k_r),
        None,
    )?;
    let (k_o, k_i) = outer_pi(g, wo, z);
    let horizontal = PidPlaneDesign {
        model: mh,
        inner_bandwidth_radps: wi,
        outer_bandwidth_radps: wo,
        outer_plant_gain: g,
        k_outer: k_o,
        k_integral: k_i,
        k_inner: k_r,
        k_reference: k_c,
        k_rate: 0.0,
        inner_max: yaw_rate_bound(ph),
        tracking_s: k_o / k_i,
        output: HORIZONTAL.output,
        inner: HORIZONTAL.rate,
        rate: None,
        dt,
    };
    for d in [&vertical, &horizontal] {
        let all = [
            d.k_outer,
            d.k_integral,
            d.k_inner,
            d.k_reference,
            d.k_rate,
            d.tracking_s,
        ];
        if !all.iter().all(|v| v.is_finite()) || d.k_reference == 0.0 {
            return Err(model_err(
                if d.output == 3 {
                    "vertical"
                } else {
                    "horizontal"
                },
                format!("the gains are not usable: {all:?}"),
            ));
        }
    }
    Ok((vertical, horizontal))
}
