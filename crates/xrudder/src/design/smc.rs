//! Integral sliding-mode design (Fossen 2021, ch. 16; Slotine & Li 1991, ch. 7) on the
//! linearised plane models the LQR uses (`docs/controllers.md`): the law of
//! `xrudder_core::smc` on the reduced rate model of [`crate::design::pid::reduce`].
//!
//! - Surface bandwidth λ (σ = 0 is a double pole at −λ of the angle error): for heading by
//!   default the PID's outer bandwidth ω_o = ω_i / W, so both baselines are asked for the same
//!   speed; for pitch, the inner loop of the depth cascade, W λ (the PID's ω_i).
//! - Reaching gain k_d: by default half the PID's inner bandwidth ω_i, so that with the
//!   default boundary layer σ decays at ω_i inside it.
//! - Switching gain k_s = f |β| u_max: the rate acceleration of the fraction f (default 0.1)
//!   of full fin, the size of unmodelled acceleration the switching term dominates.
//! - Boundary layer φ: by default k_s / k_d, so inside the layer the switching term adds as
//!   much linear gain as the reaching term (the loop gain in the layer is 2 k_d). A thinner
//!   layer means a higher gain in the layer, closer to the switching law's chattering (at
//!   T = 0.2 s a gain (k_d + k_s/φ) T above about 1 makes the sampled loop ring); a thicker
//!   one leaves a larger error band |σ| ≤ φ to the integral term.
//! - Depth: the outer depth → pitch PI of the PID (successive loop closure), on the steady
//!   dive's depth rate per pitch ([`crate::design::pid::dive_gain`]), since the inner SMC's
//!   integral makes θ follow θ_d at DC. Its double pole is at −λ/2, not at the PID's −ω_o = −λ:
//!   the SMC pitch loop (the surface's double pole and the reaching pole, all at about ω_i)
//!   answers at about half the speed of the PID's pitch loop, and with the outer loop at λ the
//!   paper vehicle's depth hold at T = 0.2 s went into a ±0.17 m, ±9° pitch limit cycle
//!   (measured; at λ/2 none).

use nalgebra::SVector;
use serde::Serialize;
use xrudder_core::smc::{SmcGains, SmcOuter};

use crate::design::lqr::{LqrDesign, PlaneDesign};
use crate::design::pid::{
    dive_gain, reduce, CascadeDesignError, PidConfig, ReducedModel, HORIZONTAL, VERTICAL,
};

/// `[smc]` settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct SmcConfig {
    /// The heading surface's λ (the pitch surface's is W λ), rad/s; `None`: the PID's outer
    /// bandwidth ω_i / W.
    pub lambda_radps: Option<f64>,
    /// k_d, 1/s; `None`: half the PID's inner bandwidth.
    pub reaching_radps: Option<f64>,
    /// f of k_s = f |β| u_max; `None`: 0.1.
    pub switching_fraction: Option<f64>,
    /// φ, rad/s; `None`: k_s / k_d.
    pub boundary_layer_radps: Option<f64>,
}

/// Accepted switching fraction.
pub const SWITCHING_RANGE: (f64, f64) = (0.0, 1.0);

/// One plane's SMC design.
#[derive(Debug, Clone, Serialize)]
pub struct SmcPlaneDesign {
    /// The reduced model.
    pub model: ReducedModel,
    /// λ, rad/s.
    pub lambda_radps: f64,
    /// k_d, 1/s.
    pub k_d: f64,
    /// k_s, rad/s².
    pub k_s: f64,
    /// φ, rad/s.
    pub phi: f64,
    /// Depth loop (vertical only): k_o, k_i.
    pub outer: Option<(f64, f64)>,
    /// Depth rate per pitch in a steady dive (vertical only), m/s per rad.
    pub dive_gain: Option<f64>,
    /// Bound of the angle reference and of the integrals, rad.
    pub angle_max: f64,
    /// Controller period T, s.
    pub dt: f64,
}

impl SmcPlaneDesign {
    /// Online gains for a plane of `N` states (trim and limits from the LQR plane design).
    pub fn gains<const N: usize>(&self, p: &PlaneDesign) -> SmcGains<N> {
        let ix = if N == 4 { VERTICAL } else { HORIZONTAL };
        SmcGains {
            x_trim: SVector::from_fn(|i, _| p.x_trim[i]),
            u_trim: p.u_trim,
            u_max: p.u_max,
            angle: ix.angle,
            rate: ix.rate,
            outer: self.outer.map(|(k_outer, k_integral)| SmcOuter {
                output: ix.output,
                k_outer,
                k_integral,
            }),
            alpha_rate: self.model.alpha_rate,
            alpha_angle: self.model.alpha_angle,
            beta: self.model.beta,
            lambda: self.lambda_radps,
            k_d: self.k_d,
            k_s: self.k_s,
            phi: self.phi,
            angle_max: self.angle_max,
            dt: self.dt,
        }
    }
}

fn err(plane: &'static str, reason: String) -> CascadeDesignError {
    CascadeDesignError::Model { plane, reason }
}

/// Design both planes' SMC laws at controller period `dt`. `pid` supplies the default
/// bandwidths (its inner ω_i and separation W); `pitch_max_rad` is the envelope's pitch limit
/// (the pitch reference is bounded at half of it, as the shaper's dive).
///
/// # Errors
///
/// [`CascadeDesignError`] naming the plane when its model cannot be reduced or a derived
/// number is not usable.
pub fn design_smc(
    lqr: &LqrDesign,
    cfg: &SmcConfig,
    pid: &PidConfig,
    pitch_max_rad: f64,
    dt: f64,
) -> Result<(SmcPlaneDesign, SmcPlaneDesign), CascadeDesignError> {
    let wi = pid.inner_bandwidth(dt);
    let lambda = cfg.lambda_radps.unwrap_or(wi / pid.separation);
    let k_d = cfg.reaching_radps.unwrap_or(0.5 * wi);
    let f = cfg.switching_fraction.unwrap_or(0.1);
    let plane = |name: &'static str, p: &PlaneDesign, vertical: bool| {
        let ix = if vertical { VERTICAL } else { HORIZONTAL };
        let model = reduce(&p.model.a, &p.model.b, &ix)?;
        let k_s = f * model.beta.abs() * p.u_max;
        let phi = cfg
            .boundary_layer_radps
            .unwrap_or(if k_d > 0.0 { k_s / k_d } else { 0.0 });
        let surface = if vertical {
            pid.separation * lambda
        } else {
            lambda
        };
        let (outer, dive) = if vertical {
            let g = dive_gain(&p.model.a, &p.model.b).ok_or_else(|| {
                err(
                    name,
                    "the plane model has no steady dive to design the depth loop on".into(),
                )
            })?;
            let wo = 0.5 * lambda;
            (Some((2.0 * pid.damping * wo / g, wo * wo / g)), Some(g))
        } else {
            (None, None)
        };
        let d = SmcPlaneDesign {
            model,
            lambda_radps: surface,
            k_d,
            k_s,
            phi,
            outer,
            dive_gain: dive,
            angle_max: if vertical { 0.5 * pitch_max_rad } else { 0.5 },
            dt,
        };
        let nums = [surface, k_d, k_s, phi, d.angle_max];
        if !nums.iter().all(|v| v.is_finite() && *v >= 0.0) || surface <= 0.0 {
            return Err(err(
                name,
                format!("the SMC numbers are not usable (λ, k_d, k_s, φ, bound = {nums:?})"),
            ));
        }
        Ok(d)
    };
    Ok((
        plane("vertical", &lqr.vertical, true)?,
        plane("horizontal", &lqr.horizontal, false)?,
    ))
}
