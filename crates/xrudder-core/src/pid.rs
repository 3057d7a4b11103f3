//! Cascaded PID plane law by successive loop closure (Fossen 2021, ch. 15; Beard & McLain
//! 2012, ch. 6): an outer PI loop on the tracked output sets the reference of an inner
//! variable, which an inner proportional loop (with rate damping) tracks with the fin.
//!
//! ```text
//! depth:    ζ ─PI─► θ_c ─P on θ, D on measured q─► δs
//! heading:  ψ ─PI─► r_c ─P on r──────────────────► δr
//! ```
//!
//! In deviation from trim (x̄ = x − x_trim), with `e = reference − ζ` (or ψ) and the shaped
//! reference's plane state `x_ff` (zero without shaping):
//! ```text
//! I_k  = I_{k−1} + T (k_i e_k + d_{k−1} / T_t)          (integral with back-calculation)
//! m_c  = clamp(x_ff[m] + k_o e_k + I_k, ±m_max)          (inner reference: θ_c or r_c)
//! u    = u_trim + k_c m_c − k_m x̄[m] + k_q (x_ff[q] − x̄[q])   (derivative on measurement)
//! δ    = clamp(u, ±u_max)
//! d_k  = (m_c − m_raw) + (δ_applied − u) / k_c           (what did not get through, in m units)
//! ```
//! The inner loop is a two-degree-of-freedom proportional law (set-point weighting, Åström &
//! Hägglund 1995, §3.4): the reference gain k_c is chosen by the design so that the inner
//! loop has unit steady gain on the plane's reduced model (for a pitch loop it supplies the
//! fin that holds the pitch against the restoring moment; k_c = k_m is the plain
//! error-feedback law). The derivative term acts on the measured rate (q), never on the
//! error, so a reference step gives no derivative kick. Anti-windup is back-calculation (Åström & Hägglund 1995,
//! §3.5): the part of the command that the inner clamp or the allocation did not deliver,
//! `d`, is fed back into the integrator with the tracking time `T_t`, so the integrator stops
//! growing while saturated and unwinds as soon as the error reverses. With reference shaping
//! the integrator also holds while the shaped reference moves (its inner feedforward above
//! [`REFERENCE_AT_REST`] of the bound): during a turn or a dive the error is the lag of the
//! response, which an integrator would store and return as overshoot; the integral is for
//! the steady disturbance once the reference is at rest. `δ_applied` comes from
//! [`PlaneController::applied`] (the allocator's delivered command); without it the law's own
//! clamp is used. The integrator is also bounded by ±`m_max`.

use nalgebra::SVector;

use crate::plane::{all_finite, clamp_finite, PlaneController, PlaneStatus};

/// The shaped reference is taken to be at rest when its inner feedforward (θ_ff, r_ff) is
/// within this fraction of the inner bound: only then does the integrator charge.
pub const REFERENCE_AT_REST: f64 = 0.01;

/// Gains of one cascaded PID plane, designed offline (`xrudder::design::pid`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains<const N: usize> {
    /// Plane state at trim.
    pub x_trim: SVector<f64, N>,
    /// Virtual deflection at trim, rad.
    pub u_trim: f64,
    /// Command limit, rad.
    pub u_max: f64,
    /// Index of the tracked output (ζ = 3 or ψ = 2).
    pub output: usize,
    /// Index of the inner variable (θ = 2 for depth, r = 1 for heading).
    pub inner: usize,
    /// Index of the damped rate (q = 1 for depth), or `None`.
    pub rate: Option<usize>,
    /// Outer proportional gain k_o (inner units per output unit).
    pub k_outer: f64,
    /// Outer integral gain k_i (inner units per output unit and second).
    pub k_integral: f64,
    /// Bound of the inner reference (deviation from trim) and of the integrator.
    pub inner_max: f64,
    /// Inner proportional gain k_m on the measured inner variable, rad of fin per inner unit.
    pub k_inner: f64,
    /// Inner reference gain k_c, rad of fin per inner unit (never zero).
    pub k_reference: f64,
    /// Rate gain k_q, rad of fin per unit of rate (0 without a rate).
    pub k_rate: f64,
    /// Back-calculation tracking time T_t, s (≥ the period).
    pub tracking_s: f64,
    /// Controller period T, s.
    pub dt: f64,
}

/// What a PID plane reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PidStatus {
    /// Command, saturation and input-rejection flags.
    pub plane: PlaneStatus,
    /// The integrator I (inner units).
    pub integral: f64,
    /// The inner reference m_c after its clamp.
    pub inner_reference: f64,
}

/// The cascaded PID plane law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidPlane<const N: usize> {
    gains: PidGains<N>,
    integral: f64,
    deficit: f64,
    raw: f64,
    inner_deficit: f64,
    status: PidStatus,
}

impl<const N: usize> PidPlane<N> {
    /// A law with the given gains; the held command starts at the trim deflection.
    pub fn new(gains: PidGains<N>) -> Self {
        let mut s = PidPlane {
            gains,
            integral: 0.0,
            deficit: 0.0,
            raw: 0.0,
            inner_deficit: 0.0,
            status: PidStatus::default(),
        };
        s.reset();
        s
    }

    /// The gains.
    pub fn gains(&self) -> &PidGains<N> {
        &self.gains
    }

    /// The full status.
    pub fn pid_status(&self) -> PidStatus {
        self.status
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
        let e = reference - dev(g.output);
        let (m_ff, rate_ff) = match ff {
            Some(f) => (f[g.inner], g.rate.map_or(0.0, |i| f[i])),
            None => (0.0, 0.0),
        };
        let lim = if g.inner_max > 0.0 { g.inner_max } else { 0.0 };
        let tt = if g.tracking_s > g.dt {
            g.tracking_s
        } else {
            g.dt
        };
        // While the shaped reference moves (its inner feedforward is not negligible) the
        // error is mostly the lag of the response: it is left to the proportional path, and
        // only the back-calculation term acts.
        let moving = m_ff.abs() > REFERENCE_AT_REST * lim;
        let charge = if moving { 0.0 } else { g.k_integral * e };
        let integral = clamp_finite(self.integral + g.dt * (charge + self.deficit / tt), lim);
        let m_raw = m_ff + g.k_outer * e + integral;
        let m_c = clamp_finite(m_raw, lim);
        let rate_term = match g.rate {
            Some(i) => g.k_rate * (rate_ff - dev(i)),
            None => 0.0,
        };
        let u = g.u_trim + g.k_reference * m_c - g.k_inner * dev(g.inner) + rate_term;
        if !u.is_finite() || !m_raw.is_finite() {
            // Finite inputs whose command overflows: hold, as for non-finite ones.
            return self.reject();
        }
        let c = clamp_finite(u, g.u_max);
        self.integral = integral;
        self.raw = u;
        self.inner_deficit = m_c - m_raw;
        self.deficit = self.inner_deficit + self.fin_deficit(c);
        self.status = PidStatus {
            plane: PlaneStatus {
                command: c,
                saturated: u.abs() > g.u_max || m_raw.abs() > lim,
                input_rejected: false,
            },
            integral,
            inner_reference: m_c,
        };
        c
    }

    /// The undelivered fin command `applied − raw` in inner units (0 for a zero gain).
    fn fin_deficit(&self, applied: f64) -> f64 {
        let d = (applied - self.raw) / self.gains.k_reference;
        if d.is_finite() {
            d
        } else {
            0.0
        }
    }
}

impl<const N: usize> PlaneController<N> for PidPlane<N> {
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
            self.deficit = self.inner_deficit + self.fin_deficit(u_applied);
        }
    }

    fn reset(&mut self) {
        self.integral = 0.0;
        self.deficit = 0.0;
        self.raw = 0.0;
        self.inner_deficit = 0.0;
        self.status = PidStatus {
            plane: PlaneStatus {
                command: clamp_finite(self.gains.u_trim, self.gains.u_max),
                ..PlaneStatus::default()
            },
            ..PidStatus::default()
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

    // Signs of both shipped vehicles: a positive rudder gives a negative yaw rate, a positive
    // stern plane a nose-down (negative) pitch rate; diving at a negative pitch.
    fn heading() -> PidPlane<3> {
        PidPlane::new(PidGains {
            x_trim: Vector3::zeros(),
            u_trim: 0.0,
            u_max: 0.4,
            output: 2,
            inner: 1,
            rate: None,
            k_outer: 0.5,
            k_integral: 0.05,
            inner_max: 0.2,
            k_inner: -1.5,
            k_reference: -1.5,
            k_rate: 0.0,
            tracking_s: 10.0,
            dt: 0.1,
        })
    }

    fn depth() -> PidPlane<4> {
        PidPlane::new(PidGains {
            x_trim: Vector4::new(0.0, 0.0, 0.01, 0.0),
            u_trim: 0.02,
            u_max: 0.4,
            output: 3,
            inner: 2,
            rate: Some(1),
            k_outer: -0.2,
            k_integral: -0.01,
            inner_max: 0.3,
            k_inner: -1.2,
            k_reference: -1.2,
            k_rate: -0.8,
            tracking_s: 20.0,
            dt: 0.1,
        })
    }

    #[test]
    fn a_positive_error_gives_the_command_of_the_right_sign() {
        // Heading 0.1 rad short: r_c = 0.5·0.1 + 0.1·0.05·0.1 = 0.0505, δ = −1.5·0.0505.
        let mut h = heading();
        let u = h.update(&Vector3::zeros(), 0.1);
        assert!((u + 1.5 * 0.0505).abs() < 1e-15, "{u}");
        // A yaw rate already at r_c needs no rudder; one above it a positive rudder.
        let mut h = heading();
        assert!(h.update(&Vector3::new(0.0, 0.0505, 0.0), 0.1).abs() < 1e-15);
        // Deeper wanted (positive depth error): nose down, a positive stern plane.
        let mut d = depth();
        let u = d.update(&Vector4::new(0.0, 0.0, 0.01, 5.0), 6.0);
        assert!(u > 0.02, "{u}");
        // A nose-up pitch rate alone is damped by a positive (nose-down) stern plane.
        let mut d = depth();
        let u = d.update(&Vector4::new(0.0, 0.1, 0.01, 5.0), 5.0);
        assert!((u - (0.02 + 0.08)).abs() < 1e-15, "{u}");
        // The shaped reference's pitch and pitch rate are followed.
        let mut d = depth();
        let ff = Vector4::new(0.0, 0.05, -0.1, 0.0);
        let u = d.update_tracking(&Vector4::new(0.0, 0.05, 0.01 - 0.1, 5.0), 5.0, &ff);
        assert!((u - 0.02).abs() < 1e-15, "{u}");
    }

    #[test]
    fn large_errors_saturate_both_the_inner_reference_and_the_fin() {
        let mut h = heading();
        let u = h.update(&Vector3::zeros(), 3.0);
        // r_c clamped at 0.2 rad/s, δ = −1.5·0.2 = −0.3 (inside ±0.4).
        assert!((u + 0.3).abs() < 1e-15, "{u}");
        assert!(h.status().saturated);
        assert_eq!(h.pid_status().inner_reference, 0.2);
        // A fast opposite yaw rate: δ = −1.5 (0.2 + 0.5) beyond the limit.
        let u = h.update(&Vector3::new(0.0, -0.5, 0.0), 3.0);
        assert_eq!(u, -0.4);
        assert!(h.status().saturated);
    }

    #[test]
    fn the_integrator_stays_bounded_while_saturated_and_unwinds_quickly() {
        // 600 s against a fin stuck at zero (the allocator delivers nothing) with a constant
        // error: back-calculation holds I where k_i e = −d / T_t instead of letting it grow.
        // With the fin at zero d = −(k_o e + I), so I settles at (T_t k_i − k_o) e, which is 0
        // for T_t = T_i = k_o / k_i = 10 s (the design's choice).
        let mut h = heading();
        let x = Vector3::zeros();
        for _ in 0..6000 {
            h.update(&x, 0.3);
            h.applied(0.0);
        }
        let i_sat = h.pid_status().integral;
        // Without anti-windup it would be 0.05·0.3·600 = 9 (clamped at 0.2); measured 1.4e-17.
        assert!(i_sat.abs() < 1e-12, "{i_sat}");
        // The error reverses: the command changes sign at the first step.
        let u = h.update(&x, -0.05);
        assert!(u > 0.0, "{u}");
        // Without back-calculation (tracking time huge) the integrator winds up to its bound.
        let mut g = *h.gains();
        g.tracking_s = 1e12;
        let mut w = PidPlane::new(g);
        for _ in 0..6000 {
            w.update(&x, 0.3);
            w.applied(0.0);
        }
        assert!((w.pid_status().integral - 0.2).abs() < 1e-12);
        assert!(
            w.update(&x, -0.05) < 0.0,
            "a wound-up integrator keeps the old sign"
        );
    }

    #[test]
    fn the_integrator_holds_while_the_shaped_reference_moves() {
        // A shaped turn (r_ff = 0.1 rad/s, above 1 % of the 0.2 rad/s bound): no charge.
        let mut h = heading();
        let moving = Vector3::new(0.0, 0.1, 0.0);
        h.update_tracking(&Vector3::zeros(), 0.2, &moving);
        assert_eq!(h.pid_status().integral, 0.0);
        // At rest (r_ff within 1 %) it charges k_i e T = 0.05 · 0.2 · 0.1.
        let rest = Vector3::new(0.0, 0.001, 0.0);
        h.update_tracking(&Vector3::zeros(), 0.2, &rest);
        assert!((h.pid_status().integral - 0.001).abs() < 1e-15);
    }

    #[test]
    fn non_finite_or_overflowing_input_holds_the_last_command() {
        let mut d = depth();
        let u = d.update(&Vector4::new(0.0, 0.0, 0.01, 5.0), 6.0);
        let i = d.pid_status().integral;
        for (x, r) in [
            (Vector4::new(f64::NAN, 0.0, 0.0, 5.0), 6.0),
            (Vector4::new(0.0, 0.0, 0.0, 5.0), f64::INFINITY),
            (Vector4::new(0.0, 0.0, 0.0, 5.0), f64::NAN),
            (Vector4::new(0.0, 0.0, 0.0, 1e308), -1e308),
        ] {
            assert_eq!(d.update(&x, r), u);
            assert!(d.status().input_rejected);
            assert_eq!(d.pid_status().integral, i, "the state is left as it was");
        }
        let ff = Vector4::new(0.0, f64::NAN, 0.0, 0.0);
        assert_eq!(d.update_tracking(&Vector4::zeros(), 6.0, &ff), u);
        d.applied(f64::NAN);
        // A good input is accepted again.
        d.update(&Vector4::new(0.0, 0.0, 0.01, 5.0), 5.0);
        assert!(!d.status().input_rejected);
        d.reset();
        assert_eq!(d.status().command, 0.02);
        assert_eq!(d.pid_status().integral, 0.0);
    }
}
