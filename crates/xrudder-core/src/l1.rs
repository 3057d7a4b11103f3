//! L1 adaptive augmentation of the LQR plane law (paper section 3.2, eqs. 14–21; math.md 3).
//!
//! Plant with the baseline inside, in deviation from trim (x ← x − x_trim, u ← u − u_trim):
//! ```text
//! u = u1 + u2,   u1 = −K x                        (eq. 14: state feedback only)
//! ẋ = A_m x + B_m (u2 + σ1) + B_um σ2,  A_m = A − B_m K
//! ```
//! One step, every `Ts` (math.md 3.3), with x̃ = x̂ − x:
//! ```text
//! σ̂ = [σ̂1; σ̂2] = −[B_m B_um]⁻¹ Φ(Ts)⁻¹ e^{A_m Ts} x̃          (eqs. 19, 20)
//! u2 = −C(s) [σ̂1 + H_m⁻¹ H_um σ̂2 − K_g r]                       (eq. 21, one LTI filter)
//! u  = sat(u_trim − K x + u2)
//! x̂ ← e^{A_m Ts} x̂ + Φ(Ts) (B_m (u_applied − u_trim + K x) + [B_m B_um] σ̂)   (eq. 18)
//! ```
//! The predictor is fed the control actually applied (after saturation and allocation), so
//! saturation is not mistaken for a disturbance. The output command is refreshed every
//! `hold` steps (controller period T = hold · Ts) and held in between, while the predictor,
//! the adaptive law and the filter run at every step.

use nalgebra::{SMatrix, SVector};

use crate::guidance::feedforward::PlaneFeedforward;
use crate::plane::{all_finite, clamp_finite, PlaneController, PlaneStatus};

/// Largest number of states of the discretised u2 filter.
pub const FILTER_MAX_STATES: usize = 6;
/// Largest number of filter inputs: σ̂ (up to 4 components) and r.
pub const FILTER_MAX_INPUTS: usize = 5;

/// A discrete-time LTI filter `x_f ← A x_f + B v`, `u2 = C x_f + D v`, with inputs
/// `v = [σ̂1, σ̂2…, r]` (σ̂ first, all N components, then the reference at index N),
/// zero-padded to the fixed maximum sizes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteFilter {
    /// State matrix (ZOH-discretised at Ts).
    pub a: SMatrix<f64, FILTER_MAX_STATES, FILTER_MAX_STATES>,
    /// Input matrix.
    pub b: SMatrix<f64, FILTER_MAX_STATES, FILTER_MAX_INPUTS>,
    /// Output row.
    pub c: SMatrix<f64, 1, FILTER_MAX_STATES>,
    /// Feed-through row.
    pub d: SMatrix<f64, 1, FILTER_MAX_INPUTS>,
    /// Filter state in steady state for a unit reference and σ̂ = 0 (used to start the
    /// filter in equilibrium at the initial output).
    pub state_per_unit_reference: SVector<f64, FILTER_MAX_STATES>,
}

/// Gains of one L1 plane, designed offline (`xrudder::design::l1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct L1Gains<const N: usize> {
    /// LQR gain K of the baseline u1 = −K x.
    pub k: SVector<f64, N>,
    /// Plane state at trim.
    pub x_trim: SVector<f64, N>,
    /// Virtual deflection at trim, rad.
    pub u_trim: f64,
    /// Command limit, rad.
    pub u_max: f64,
    /// Index of the tracked output (ζ or ψ) in the plane state.
    pub output: usize,
    /// e^{A_m Ts}.
    pub exp_am: SMatrix<f64, N, N>,
    /// Φ(Ts) = ∫₀^Ts e^{A_m t} dt.
    pub phi: SMatrix<f64, N, N>,
    /// B_m.
    pub b_m: SVector<f64, N>,
    /// [B_m B_um] (n×n, invertible).
    pub b_full: SMatrix<f64, N, N>,
    /// Adaptation gain −[B_m B_um]⁻¹ Φ(Ts)⁻¹ e^{A_m Ts}.
    pub adapt: SMatrix<f64, N, N>,
    /// The u2 filter.
    pub filter: DiscreteFilter,
    /// Controller steps per command refresh (T / Ts, at least 1).
    pub hold: u32,
    /// Bound on each σ̂ component (a projection-free safety limit), same units as B σ.
    pub sigma_max: f64,
}

/// What an L1 plane reports.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct L1Status {
    /// Command, saturation and input-rejection flags.
    pub plane: PlaneStatus,
    /// σ̂ = [σ̂1, σ̂2…] (the first N components are used).
    pub sigma: [f64; 4],
    /// u1 = −K x of the last refresh, rad.
    pub u1: f64,
    /// u2 (filter output) of the last step, rad.
    pub u2: f64,
    /// ‖x̂ − x‖ at the last step.
    pub prediction_error: f64,
}

/// The L1 adaptive plane law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct L1Plane<const N: usize> {
    gains: L1Gains<N>,
    x_hat: SVector<f64, N>,
    x_f: SVector<f64, FILTER_MAX_STATES>,
    sigma: SVector<f64, N>,
    v_prev: SVector<f64, FILTER_MAX_INPUTS>,
    u2_eff: f64,
    excess: f64,
    kx: f64,
    held: f64,
    u1: f64,
    counter: u32,
    started: bool,
    status: L1Status,
}

impl<const N: usize> L1Plane<N> {
    /// A law with the given gains; it starts on its first measurement.
    pub fn new(gains: L1Gains<N>) -> Self {
        let mut s = L1Plane {
            gains,
            x_hat: SVector::zeros(),
            x_f: SVector::zeros(),
            sigma: SVector::zeros(),
            v_prev: SVector::zeros(),
            u2_eff: 0.0,
            excess: 0.0,
            kx: 0.0,
            held: 0.0,
            u1: 0.0,
            counter: 0,
            started: false,
            status: L1Status::default(),
        };
        s.reset();
        s
    }

    /// The gains.
    pub fn gains(&self) -> &L1Gains<N> {
        &self.gains
    }

    /// The full L1 status (σ̂, u1, u2, prediction error).
    pub fn l1_status(&self) -> L1Status {
        self.status
    }

    /// The predictor state x̂ (deviation from trim).
    pub fn predictor(&self) -> &SVector<f64, N> {
        &self.x_hat
    }

    fn filter_input(&self, r: f64) -> SVector<f64, FILTER_MAX_INPUTS> {
        let mut v = SVector::<f64, FILTER_MAX_INPUTS>::zeros();
        for i in 0..N.min(FILTER_MAX_INPUTS - 1) {
            v[i] = self.sigma[i];
        }
        v[N.min(FILTER_MAX_INPUTS - 1)] = r;
        v
    }
}

impl<const N: usize> PlaneController<N> for L1Plane<N> {
    fn update(&mut self, x_meas: &SVector<f64, N>, reference: f64) -> f64 {
        self.step(x_meas, reference, 0.0, 0.0)
    }

    /// With a model feedforward the baseline becomes −K (x − x_d) + δ_d: `K x_d + δ_d` is
    /// added to the command at each refresh (the output component of `x_d` is ignored; the
    /// reference enters through K_g r). The predictor is fed what was applied less the part
    /// of δ_d beyond the linear plane's (`input − model_input`, which only makes up for the
    /// vehicle's nonlinearity), so it sees the linear feedforward as input and the rest as
    /// nothing to adapt to.
    fn update_reference(
        &mut self,
        x: &SVector<f64, N>,
        reference: f64,
        feedforward: &PlaneFeedforward<N>,
    ) -> f64 {
        let (extra, model) = feedforward.law_inputs(&self.gains.k, self.gains.output);
        let excess = extra - model;
        if !extra.is_finite() || !excess.is_finite() {
            self.status.plane.input_rejected = true;
            return self.held;
        }
        self.step(x, reference, extra, excess)
    }

    fn applied(&mut self, u_applied: f64) {
        if u_applied.is_finite() {
            self.u2_eff = u_applied - self.gains.u_trim + self.kx - self.excess;
        }
    }

    fn reset(&mut self) {
        self.reset_state();
    }

    fn status(&self) -> PlaneStatus {
        self.status.plane
    }
}

impl<const N: usize> L1Plane<N> {
    /// One step with `extra` (rad) added to the command at a refresh, `excess` of it not
    /// shown to the predictor.
    fn step(&mut self, x_meas: &SVector<f64, N>, reference: f64, extra: f64, excess: f64) -> f64 {
        if !all_finite(x_meas) || !reference.is_finite() {
            self.status.plane.input_rejected = true;
            return self.held;
        }
        let g = self.gains;
        let x = x_meas - g.x_trim;
        let r = reference - g.x_trim[g.output];
        let kx = g.k.dot(&x);
        if !kx.is_finite() || !r.is_finite() {
            // Finite but overflowing input: reject it before it reaches any state.
            self.status.plane.input_rejected = true;
            return self.held;
        }
        if !self.started {
            // Start the filter in steady state for the output the vehicle has now, so a
            // command that differs from it is low-passed like any later step.
            self.x_hat = x;
            self.x_f = g.filter.state_per_unit_reference * x[g.output];
            self.started = true;
        } else {
            // Propagate the predictor and the filter over the last Ts with what was applied.
            let drive = g.b_m * self.u2_eff + g.b_full * self.sigma;
            self.x_hat = g.exp_am * self.x_hat + g.phi * drive;
            self.x_f = g.filter.a * self.x_f + g.filter.b * self.v_prev;
        }
        let x_tilde = self.x_hat - x;
        self.sigma = g.adapt * x_tilde;
        for s in self.sigma.iter_mut() {
            *s = clamp_finite(*s, g.sigma_max);
        }
        let v = self.filter_input(r);
        let u2 = (g.filter.c * self.x_f + g.filter.d * v)[0];
        self.kx = kx;
        let mut saturated = self.status.plane.saturated;
        let mut rejected = false;
        if self.counter.is_multiple_of(g.hold.max(1)) {
            let raw = g.u_trim - self.kx + u2 + extra;
            if raw.is_finite() {
                self.u1 = -self.kx;
                self.held = clamp_finite(raw, g.u_max);
                // The part of the held command the predictor is not shown, kept with it.
                self.excess = excess;
                saturated = raw.abs() > g.u_max;
            } else {
                // Finite inputs that overflow: hold the last command.
                rejected = true;
            }
        }
        self.counter = self.counter.wrapping_add(1);
        self.v_prev = v;
        self.u2_eff = self.held - g.u_trim + self.kx - excess;
        let mut sig = [0.0; 4];
        for (i, s) in sig.iter_mut().enumerate().take(N.min(4)) {
            *s = self.sigma[i];
        }
        self.status = L1Status {
            plane: PlaneStatus {
                command: self.held,
                saturated,
                input_rejected: rejected,
            },
            sigma: sig,
            u1: self.u1,
            u2,
            prediction_error: x_tilde.norm(),
        };
        self.held
    }

    fn reset_state(&mut self) {
        self.x_hat = SVector::zeros();
        self.x_f = SVector::zeros();
        self.sigma = SVector::zeros();
        self.v_prev = SVector::zeros();
        self.u2_eff = 0.0;
        self.excess = 0.0;
        self.kx = 0.0;
        self.held = clamp_finite(self.gains.u_trim, self.gains.u_max);
        self.u1 = 0.0;
        self.counter = 0;
        self.started = false;
        self.status = L1Status {
            plane: PlaneStatus {
                command: self.held,
                ..PlaneStatus::default()
            },
            ..L1Status::default()
        };
    }
}
