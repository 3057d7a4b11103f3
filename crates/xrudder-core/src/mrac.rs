//! Model-reference adaptive control, the paper's third comparison (math.md section 5).
//!
//! In deviation from trim:
//! ```text
//! reference model  ẋ_m = A_m x_m + B K_g r              (the LQR closed loop)
//! control          u = −K x + K_g r − θ̂ᵀ Φ(x),   Φ = [x̄ᵀ, 1]ᵀ
//! error            e = x − x_m,    A_mᵀ P + P A_m = −Q0
//! adaptive law     θ̂̇ = Γ Proj(θ̂, Φ(x) eᵀ P B)
//! ```
//! x̄ is x with the tracked output (ζ or ψ) set to zero: the vehicle's dynamics do not depend
//! on its absolute depth or heading, so a regressor on them could only turn a depth of 5 m
//! into a spurious fin bias; the constant term still covers constant disturbances.
//!
//! Projection (Lavretsky–Gibson) with f(θ) = ((1+ε)‖θ‖² − θmax²)/(ε θmax²): when f > 0 and
//! yᵀ∇f > 0, Proj = y − ∇f∇fᵀ y f/‖∇f‖², else y. The law is integrated by explicit Euler
//! over the controller period and ‖θ̂‖ is clamped to θmax after each step.
//!
//! Saturation (Karason & Annaswamy 1994): the reference model is driven by the control
//! deficit, ẋ_m = A_m x_m + B K_g r + B (u_applied − u_unsaturated), so a saturated fin slows
//! the reference instead of growing the error e that adaptation would learn from; in
//! addition, adaptation pauses while the command is saturated.

use nalgebra::SVector;

use crate::guidance::feedforward::PlaneFeedforward;
use crate::plane::{all_finite, clamp_finite, PlaneController, PlaneStatus};

/// Gains of one MRAC plane, designed offline (`xrudder::design::mrac`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MracGains<const N: usize> {
    /// LQR gain K.
    pub k: SVector<f64, N>,
    /// Plane state at trim.
    pub x_trim: SVector<f64, N>,
    /// Virtual deflection at trim, rad.
    pub u_trim: f64,
    /// Command limit, rad.
    pub u_max: f64,
    /// Index of the tracked output.
    pub output: usize,
    /// Reference gain K_g = −(c A_m⁻¹ B)⁻¹.
    pub k_g: f64,
    /// Reference model over one period: e^{A_m T}.
    pub ref_a: nalgebra::SMatrix<f64, N, N>,
    /// Reference model input over one period: Φ(T) B K_g.
    pub ref_b: SVector<f64, N>,
    /// Reference model input of the control deficit over one period: Φ(T) B.
    pub ref_bu: SVector<f64, N>,
    /// P B, with P the solution of A_mᵀ P + P A_m = −Q0.
    pub pb: SVector<f64, N>,
    /// Adaptation gain Γ.
    pub gamma: f64,
    /// Bound θmax on ‖θ̂‖.
    pub theta_max: f64,
    /// Projection tolerance ε.
    pub epsilon: f64,
    /// Controller period T, s.
    pub dt: f64,
}

/// What an MRAC plane reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MracStatus {
    /// Command, saturation and input-rejection flags.
    pub plane: PlaneStatus,
    /// ‖θ̂‖.
    pub theta_norm: f64,
    /// ‖x − x_m‖.
    pub tracking_error: f64,
}

/// The MRAC plane law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MracPlane<const N: usize> {
    gains: MracGains<N>,
    x_m: SVector<f64, N>,
    theta_x: SVector<f64, N>,
    theta_b: f64,
    started: bool,
    raw: f64,
    deficit: f64,
    last_r: f64,
    last_extra: f64,
    status: MracStatus,
}

impl<const N: usize> MracPlane<N> {
    /// A law with the given gains.
    pub fn new(gains: MracGains<N>) -> Self {
        let mut s = MracPlane {
            gains,
            x_m: SVector::zeros(),
            theta_x: SVector::zeros(),
            theta_b: 0.0,
            started: false,
            raw: 0.0,
            deficit: 0.0,
            last_r: 0.0,
            last_extra: 0.0,
            status: MracStatus::default(),
        };
        s.reset();
        s
    }

    /// The full status.
    pub fn mrac_status(&self) -> MracStatus {
        self.status
    }

    /// θ̂ = [θ_x; θ_b].
    pub fn theta(&self) -> (SVector<f64, N>, f64) {
        (self.theta_x, self.theta_b)
    }

    fn theta_norm(&self) -> f64 {
        nalgebra::ComplexField::sqrt(self.theta_x.norm_squared() + self.theta_b * self.theta_b)
    }

    /// Lavretsky–Gibson projection of the update direction `(yx, yb)`.
    fn project(&self, yx: SVector<f64, N>, yb: f64) -> (SVector<f64, N>, f64) {
        let g = &self.gains;
        let tm2 = g.theta_max * g.theta_max;
        if !(tm2 > 0.0 && tm2.is_finite() && g.epsilon > 0.0 && g.epsilon.is_finite()) {
            // A degenerate bound: no adaptation rather than a non-finite update.
            return (SVector::zeros(), 0.0);
        }
        let n2 = self.theta_x.norm_squared() + self.theta_b * self.theta_b;
        let f = ((1.0 + g.epsilon) * n2 - tm2) / (g.epsilon * tm2);
        let c = 2.0 * (1.0 + g.epsilon) / (g.epsilon * tm2);
        let gx = self.theta_x * c;
        let gb = self.theta_b * c;
        let ydg = yx.dot(&gx) + yb * gb;
        if f > 0.0 && ydg > 0.0 {
            let gg = gx.norm_squared() + gb * gb;
            let s = ydg * f / gg;
            (yx - gx * s, yb - gb * s)
        } else {
            (yx, yb)
        }
    }
}

impl<const N: usize> MracPlane<N> {
    /// One step with `extra` (rad) added to the command and `model` to the reference
    /// model's input.
    fn step(&mut self, x_meas: &SVector<f64, N>, reference: f64, extra: f64, model: f64) -> f64 {
        if !all_finite(x_meas) || !reference.is_finite() {
            self.status.plane.input_rejected = true;
            return self.status.plane.command;
        }
        let g = self.gains;
        let x = x_meas - g.x_trim;
        let r = reference - g.x_trim[g.output];
        if !self.started {
            self.x_m = x;
            self.started = true;
        } else {
            // Over the last period the plant was driven with last step's reference.
            self.x_m = g.ref_a * self.x_m
                + g.ref_b * self.last_r
                + g.ref_bu * (self.deficit + self.last_extra);
        }
        let e = x - self.x_m;
        let mut reg = x;
        reg[g.output] = 0.0;
        if !self.status.plane.saturated {
            let s = e.dot(&g.pb);
            let (px, pb) = self.project(reg * s, s);
            let step = g.dt * g.gamma;
            self.theta_x += px * step;
            self.theta_b += pb * step;
            let n = self.theta_norm();
            if n > g.theta_max {
                let k = g.theta_max / n;
                self.theta_x *= k;
                self.theta_b *= k;
            }
        }
        let raw =
            g.u_trim - g.k.dot(&x) + g.k_g * r - (self.theta_x.dot(&reg) + self.theta_b) + extra;
        let u = if raw.is_finite() {
            clamp_finite(raw, g.u_max)
        } else {
            self.status.plane.command
        };
        self.raw = raw;
        self.last_r = r;
        self.last_extra = if raw.is_finite() { model } else { 0.0 };
        self.deficit = if raw.is_finite() { u - raw } else { 0.0 };
        self.status = MracStatus {
            plane: PlaneStatus {
                command: u,
                saturated: raw.abs() > g.u_max || !raw.is_finite(),
                input_rejected: false,
            },
            theta_norm: self.theta_norm(),
            tracking_error: e.norm(),
        };
        u
    }
}

impl<const N: usize> PlaneController<N> for MracPlane<N> {
    fn update(&mut self, x_meas: &SVector<f64, N>, reference: f64) -> f64 {
        self.step(x_meas, reference, 0.0, 0.0)
    }

    /// With a model feedforward the control becomes −K (x − x_d) + δ_d + K_g r − θ̂ᵀΦ, and
    /// the reference model is driven by K x_d + δ_d of the linear plane (`model_input`; the
    /// output component of `x_d` ignored): the model moves as the linear plane would with
    /// its own feedforward, and the vehicle's extra deflection (`input − model_input`, its
    /// nonlinearity) is not learnt as a mismatch.
    fn update_reference(
        &mut self,
        x: &SVector<f64, N>,
        reference: f64,
        feedforward: &PlaneFeedforward<N>,
    ) -> f64 {
        let (extra, model) = feedforward.law_inputs(&self.gains.k, self.gains.output);
        if !extra.is_finite() || !model.is_finite() {
            self.status.plane.input_rejected = true;
            return self.status.plane.command;
        }
        self.step(x, reference, extra, model)
    }

    fn applied(&mut self, u_applied: f64) {
        if u_applied.is_finite() && self.raw.is_finite() {
            self.deficit = u_applied - self.raw;
        }
    }

    fn reset(&mut self) {
        self.raw = 0.0;
        self.last_r = 0.0;
        self.last_extra = 0.0;
        self.deficit = 0.0;
        self.x_m = SVector::zeros();
        self.theta_x = SVector::zeros();
        self.theta_b = 0.0;
        self.started = false;
        self.status = MracStatus {
            plane: PlaneStatus {
                command: clamp_finite(self.gains.u_trim, self.gains.u_max),
                ..PlaneStatus::default()
            },
            ..MracStatus::default()
        };
    }

    fn status(&self) -> PlaneStatus {
        self.status.plane
    }
}
