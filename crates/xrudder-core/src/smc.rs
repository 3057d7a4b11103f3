//! Integral sliding-mode plane law with a boundary layer (Fossen 2021, ch. 16, the integral
//! SMC heading autopilot; Slotine & Li 1991, ch. 7, for the boundary layer).
//!
//! The law controls an attitude angle `a` (ψ for heading, θ for depth) and its rate `ω`
//! (r, q) on the plane's reduced model (deviations from trim, the sway or heave velocity
//! residualised by the design):
//! ```text
//! ω̇ = α_ω ω + α_a a + β δ
//! ```
//! With the errors ã = a − a_d, ω̃ = ω − ω_d and their integral z:
//! ```text
//! σ    = ω̃ + 2λ ã + λ² z                         (sliding surface; σ = 0: a double pole at −λ)
//! ω̇_r  = ω̇_d − 2λ ω̃ − λ² ã
//! δ    = u_trim + (ω̇_r − α_ω ω − α_a a − k_d σ − k_s sat(σ/φ)) / β
//! ```
//! so that on the model `σ̇ = −k_d σ − k_s sat(σ/φ)`: σ reaches the boundary layer |σ| ≤ φ in
//! finite time and decays inside it. `sat` in place of `sign` is the boundary layer: it
//! trades the chattering of a switching law (a discontinuous fin command at every sign change
//! of σ, which the fins cannot follow and the sampling turns into a limit cycle) for a
//! bounded error inside the layer, |ω̃ + 2λ ã + λ² z| ≤ φ; the integral term z removes the
//! steady part of that error.
//!
//! For depth an outer PI loop, the same as the PID's (successive loop closure), sets
//! `a_d = θ_d = clamp(θ_ff + k_o e + I, ±a_max)` from the depth error e; for heading
//! `a_d` is the (shaped) heading. `ω_d` is the shaped reference's rate (zero without shaping)
//! and `ω̇_d` its difference over one period.
//!
//! Anti-windup is conditional integration: while the command is saturated (by the law's own
//! limit or, through [`PlaneController::applied`], by the allocation) z and I integrate only
//! towards zero. Both are bounded (|λ z| ≤ a_max, |I| ≤ a_max). As the PID's, they hold while
//! the shaped reference moves (its angle or rate feedforward above
//! [`REFERENCE_AT_REST`] of a_max).

use nalgebra::SVector;

use crate::pid::REFERENCE_AT_REST;
use crate::plane::{all_finite, clamp_finite, PlaneController, PlaneStatus};

/// The outer depth → pitch PI loop of the vertical-plane SMC.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmcOuter {
    /// Index of the tracked output (ζ = 3).
    pub output: usize,
    /// Proportional gain (rad of pitch per m).
    pub k_outer: f64,
    /// Integral gain (rad of pitch per m and second).
    pub k_integral: f64,
}

/// Gains of one SMC plane, designed offline (`xrudder::design::smc`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmcGains<const N: usize> {
    /// Plane state at trim.
    pub x_trim: SVector<f64, N>,
    /// Virtual deflection at trim, rad.
    pub u_trim: f64,
    /// Command limit, rad.
    pub u_max: f64,
    /// Index of the controlled angle (ψ = 2 or θ = 2).
    pub angle: usize,
    /// Index of its rate (r = 1 or q = 1).
    pub rate: usize,
    /// The depth loop that sets the angle's reference, or `None` (the reference is the angle).
    pub outer: Option<SmcOuter>,
    /// Model α_ω, 1/s.
    pub alpha_rate: f64,
    /// Model α_a, 1/s².
    pub alpha_angle: f64,
    /// Model β, 1/s² per rad of fin (never zero).
    pub beta: f64,
    /// Surface bandwidth λ, rad/s.
    pub lambda: f64,
    /// Linear reaching gain k_d, 1/s.
    pub k_d: f64,
    /// Switching gain k_s, rad/s².
    pub k_s: f64,
    /// Boundary-layer width φ, rad/s.
    pub phi: f64,
    /// Bound of the angle reference (deviation from trim) and of λ z, I, rad.
    pub angle_max: f64,
    /// Controller period T, s.
    pub dt: f64,
}

/// What an SMC plane reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SmcStatus {
    /// Command, saturation and input-rejection flags.
    pub plane: PlaneStatus,
    /// The sliding variable σ, rad/s.
    pub sigma: f64,
    /// σ outside the boundary layer (the switching term at its full value).
    pub outside_layer: bool,
}

/// The integral sliding-mode plane law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmcPlane<const N: usize> {
    gains: SmcGains<N>,
    z: f64,
    integral: f64,
    last_rate_ref: Option<f64>,
    raw: f64,
    limited: bool,
    status: SmcStatus,
}

/// `v + dv` when that moves towards zero or `free`, else `v`.
#[inline]
fn conditional(v: f64, dv: f64, free: bool) -> f64 {
    if free || (v + dv).abs() < v.abs() {
        v + dv
    } else {
        v
    }
}

impl<const N: usize> SmcPlane<N> {
    /// A law with the given gains; the held command starts at the trim deflection.
    pub fn new(gains: SmcGains<N>) -> Self {
        let mut s = SmcPlane {
            gains,
            z: 0.0,
            integral: 0.0,
            last_rate_ref: None,
            raw: 0.0,
            limited: false,
            status: SmcStatus::default(),
        };
        s.reset();
        s
    }

    /// The gains.
    pub fn gains(&self) -> &SmcGains<N> {
        &self.gains
    }

    /// The full status.
    pub fn smc_status(&self) -> SmcStatus {
        self.status
    }

    /// The integral of the angle error z, rad·s, and the outer integrator I, rad.
    pub fn integrals(&self) -> (f64, f64) {
        (self.z, self.integral)
    }

    fn reject(&mut self) -> f64 {
        self.status.plane.input_rejected = true;
        self.status.plane.command
    }

    fn step(&mut self, x: &SVector<f64, N>, reference: f64, ff: Option<&SVector<f64, N>>) -> f64 {
        if !all_finite(x) || !reference.is_finite() || ff.is_some_and(|f| !all_finite(f)) {
            return self.reject();
        }
        let g = self.gains;
        let dev = |i: usize| x[i] - g.x_trim[i];
        let lim = if g.angle_max > 0.0 { g.angle_max } else { 0.0 };
        let free = !self.limited;
        let (a_ff, w_d) = match ff {
            Some(f) => (f[g.angle], f[g.rate]),
            None => (0.0, 0.0),
        };
        // While the shaped reference moves the integrals hold (as the PID's: the error is then
        // the lag of the response, which they would return as overshoot).
        let at_rest = REFERENCE_AT_REST * lim;
        let h = if a_ff.abs() > at_rest || w_d.abs() > at_rest {
            0.0
        } else {
            g.dt
        };
        let (a_d, integral, outer_limited) = match g.outer {
            Some(o) => {
                let e = reference - dev(o.output);
                let i = clamp_finite(conditional(self.integral, h * o.k_integral * e, free), lim);
                let raw = a_ff + o.k_outer * e + i;
                if !raw.is_finite() {
                    return self.reject();
                }
                (clamp_finite(raw, lim), i, raw.abs() > lim)
            }
            None => (reference - g.x_trim[g.angle], 0.0, false),
        };
        let a = dev(g.angle);
        let w = dev(g.rate);
        let ea = a - a_d;
        let ew = w - w_d;
        let z_max = if g.lambda > 0.0 { lim / g.lambda } else { 0.0 };
        let z = clamp_finite(conditional(self.z, h * ea, free), z_max);
        let lam = g.lambda;
        let sigma = ew + 2.0 * lam * ea + lam * lam * z;
        let wd_dot = match self.last_rate_ref {
            Some(prev) if g.dt > 0.0 => (w_d - prev) / g.dt,
            _ => 0.0,
        };
        let wr_dot = wd_dot - 2.0 * lam * ew - lam * lam * ea;
        let ratio = if g.phi > 0.0 {
            sigma / g.phi
        } else {
            sigma * f64::INFINITY
        };
        let sat = if ratio.is_nan() {
            0.0
        } else {
            ratio.clamp(-1.0, 1.0)
        };
        let u = g.u_trim
            + (wr_dot - g.alpha_rate * w - g.alpha_angle * a - g.k_d * sigma - g.k_s * sat)
                / g.beta;
        if !u.is_finite() || !sigma.is_finite() {
            return self.reject();
        }
        let c = clamp_finite(u, g.u_max);
        self.z = z;
        self.integral = integral;
        self.last_rate_ref = Some(w_d);
        self.raw = u;
        let saturated = u.abs() > g.u_max || outer_limited;
        self.limited = saturated;
        self.status = SmcStatus {
            plane: PlaneStatus {
                command: c,
                saturated,
                input_rejected: false,
            },
            sigma,
            outside_layer: ratio.abs() > 1.0,
        };
        c
    }
}

impl<const N: usize> PlaneController<N> for SmcPlane<N> {
    fn update(&mut self, x: &SVector<f64, N>, reference: f64) -> f64 {
        self.step(x, reference, None)
    }

    fn update_tracking(
        &mut self,
        x: &SVector<f64, N>,
        reference: f64,
        feedforward: &SVector<f64, N>,
    ) -> f64 {
        self.step(x, reference, Some(feedforward))
    }

    fn applied(&mut self, u_applied: f64) {
        if u_applied.is_finite() && !self.status.plane.input_rejected {
            // Saturated when the allocation delivered noticeably less than the raw command.
            let tol = 1e-9 * (1.0 + self.gains.u_max.abs());
            self.limited = self.status.plane.saturated || (u_applied - self.raw).abs() > tol;
        }
    }

    fn reset(&mut self) {
        self.z = 0.0;
        self.integral = 0.0;
        self.last_rate_ref = None;
        self.raw = 0.0;
        self.limited = false;
        self.status = SmcStatus {
            plane: PlaneStatus {
                command: clamp_finite(self.gains.u_trim, self.gains.u_max),
                ..PlaneStatus::default()
            },
            ..SmcStatus::default()
        };
    }

    fn status(&self) -> PlaneStatus {
        self.status.plane
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector3, Vector4};

    // Signs of the shipped vehicles: β < 0 (a positive fin gives a negative rate).
    fn heading() -> SmcPlane<3> {
        SmcPlane::new(SmcGains {
            x_trim: Vector3::zeros(),
            u_trim: 0.0,
            u_max: 0.4,
            angle: 2,
            rate: 1,
            outer: None,
            alpha_rate: -0.5,
            alpha_angle: 0.0,
            beta: -2.0,
            lambda: 0.3,
            k_d: 1.0,
            k_s: 0.1,
            phi: 0.05,
            angle_max: 0.5,
            dt: 0.1,
        })
    }

    fn depth() -> SmcPlane<4> {
        SmcPlane::new(SmcGains {
            x_trim: Vector4::new(0.0, 0.0, 0.01, 0.0),
            u_trim: 0.02,
            u_max: 0.4,
            angle: 2,
            rate: 1,
            outer: Some(SmcOuter {
                output: 3,
                k_outer: -0.2,
                k_integral: -0.01,
            }),
            alpha_rate: -0.5,
            alpha_angle: -0.7,
            beta: -2.0,
            lambda: 0.5,
            k_d: 1.0,
            k_s: 0.1,
            phi: 0.05,
            angle_max: 0.3,
            dt: 0.1,
        })
    }

    #[test]
    fn a_positive_error_gives_the_command_of_the_right_sign() {
        // Heading 0.01 rad short at rest: ã = −0.01, z = −0.001, σ = −0.006 09,
        // ω̇_r = 0.0009; δ = (0.0009 + 0.006 09 + 0.1 · (−0.1218)) / (−2) (inside the layer).
        let mut h = heading();
        let u = h.update(&Vector3::zeros(), 0.01);
        let sigma = 2.0 * 0.3 * -0.01 + 0.09 * -0.001;
        let want = (0.09 * 0.01 - sigma - 0.1 * sigma / 0.05) / -2.0;
        assert!((u - want).abs() < 1e-15, "{u} {want}");
        assert!(u < 0.0);
        assert!(!h.smc_status().outside_layer);
        // Deeper wanted: nose down, a positive stern plane.
        let mut d = depth();
        let u = d.update(&Vector4::new(0.0, 0.0, 0.01, 5.0), 6.0);
        assert!(u > 0.02, "{u}");
        // On the surface with the reference's rate: no correction beyond the model terms.
        let mut h = heading();
        let ff = Vector3::new(0.0, 0.1, 0.0);
        let u = h.update_tracking(&Vector3::new(0.0, 0.1, 0.0), 0.0, &ff);
        assert!((u - 0.5 * 0.1 / -2.0).abs() < 1e-15, "{u}");
    }

    #[test]
    fn large_errors_saturate_and_switch_at_full_gain() {
        let mut h = heading();
        let u = h.update(&Vector3::zeros(), 2.0);
        assert_eq!(u, -0.4);
        assert!(h.status().saturated);
        assert!(h.smc_status().outside_layer);
        let mut h = heading();
        assert_eq!(h.update(&Vector3::zeros(), -2.0), 0.4);
    }

    #[test]
    fn the_integrals_stay_bounded_while_saturated_and_unwind_quickly() {
        // 600 s with a constant error and the allocator delivering nothing: z integrates
        // once (the first step, before saturation is known) and then only towards zero.
        let mut h = heading();
        let x = Vector3::zeros();
        for _ in 0..6000 {
            h.update(&x, 0.8);
            h.applied(0.0);
        }
        let (z, _) = h.integrals();
        // Without anti-windup z would be −0.8·600 = −480 (bounded at −0.5/0.3); measured −0.08.
        assert!((z + 0.08).abs() < 1e-12, "{z}");
        // The error reverses: the command changes sign at once.
        assert!(h.update(&x, -0.05) > 0.0);
        // The depth loop's integrator too.
        let mut d = depth();
        let x = Vector4::new(0.0, 0.0, 0.01, 5.0);
        for _ in 0..6000 {
            d.update(&x, 50.0);
            d.applied(0.0);
        }
        let (z, i) = d.integrals();
        assert!(i.abs() <= 0.01 * 45.0 * 0.1 + 1e-15, "{i}");
        assert!(z.abs() <= 0.3 / 0.5, "{z}");
        assert!(
            d.update(&x, 4.0) < 0.02,
            "a shallower reference pitches up at once"
        );
    }

    #[test]
    fn the_integrals_hold_while_the_shaped_reference_moves() {
        let mut h = heading();
        let moving = Vector3::new(0.0, 0.1, 0.0);
        h.update_tracking(&Vector3::zeros(), 0.2, &moving);
        assert_eq!(h.integrals(), (0.0, 0.0));
        let rest = Vector3::new(0.0, 0.001, 0.0);
        h.update_tracking(&Vector3::zeros(), 0.2, &rest);
        // z = T ã = 0.1 · (0 − 0.2).
        assert!((h.integrals().0 + 0.02).abs() < 1e-15);
        let mut d = depth();
        let diving = Vector4::new(0.0, 0.0, -0.1, 0.0);
        d.update_tracking(&Vector4::new(0.0, 0.0, 0.01, 5.0), 6.0, &diving);
        assert_eq!(d.integrals(), (0.0, 0.0));
    }

    #[test]
    fn non_finite_or_overflowing_input_holds_the_last_command() {
        let mut d = depth();
        let u = d.update(&Vector4::new(0.0, 0.0, 0.01, 5.0), 6.0);
        let before = d.integrals();
        for (x, r) in [
            (Vector4::new(f64::NAN, 0.0, 0.0, 5.0), 6.0),
            (Vector4::new(0.0, 0.0, 0.0, 5.0), f64::INFINITY),
            (Vector4::new(0.0, 1.7e308, 0.0, 5.0), 5.0),
            (Vector4::new(0.0, 0.0, 0.0, 1e308), -1e308),
        ] {
            assert_eq!(d.update(&x, r), u);
            assert!(d.status().input_rejected);
            assert_eq!(d.integrals(), before);
        }
        let ff = Vector4::new(0.0, f64::INFINITY, 0.0, 0.0);
        assert_eq!(d.update_tracking(&Vector4::zeros(), 6.0, &ff), u);
        d.applied(f64::NAN);
        d.update(&Vector4::new(0.0, 0.0, 0.01, 5.0), 5.0);
        assert!(!d.status().input_rejected);
        d.reset();
        assert_eq!(d.status().command, 0.02);
        assert_eq!(d.integrals(), (0.0, 0.0));
    }
}
