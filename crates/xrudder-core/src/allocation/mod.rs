//! Control allocation for a four-fin tail (X-rudder or cruciform).
//!
//! The controllers compute three *virtual* deflections (rad): a rudder
//! `δr` (heading / yaw), a stern plane `δs` (depth / pitch) and a roll
//! deflection `δp`. The vehicle has four physical fins `δ = [δ1, δ2, δ3, δ4]`.
//! The caller supplies the effectiveness matrix `T` (3x4, rows `[δr, δs, δp]`)
//! that maps fin deflections to the virtual deflections they produce:
//!
//! ```text
//! v = T δ,        v = [δr, δs, δp]ᵀ
//! ```
//!
//! For the X-rudder (fins at roll angles 45°, 135°, 225°, 315° measured from
//! +y towards +z: fin 1 lower starboard, 2 lower port, 3 upper port, 4 upper
//! starboard) with the paper's sign convention,
//!
//! ```text
//!         ⎡ 1   1   1   1 ⎤
//! T = ¼ · ⎢ 1  −1   1  −1 ⎥        T⁺ = 4 Tᵀ
//!         ⎣ 1   1  −1  −1 ⎦
//! ```
//!
//! The allocator inverts `T` with the minimum-norm right inverse
//! (the paper's eq. 23, `Δx = Bᵀ(BBᵀ)⁻¹ Δs`)
//!
//! ```text
//! T⁺ = Tᵀ (T Tᵀ)⁻¹,        T T⁺ = I₃
//! ```
//!
//! and then handles fin saturation `|δi| ≤ δ_max` either by uniform scaling
//! ([`SaturationMode::Scale`]) or by serving the virtual axes one at a time in
//! priority order ([`SaturationMode::Priority`]).
//!
//! Everything here is `no_std`, allocation-free and panic-free; all angles are
//! in radians.
//!
//! # Layout
//!
//! In the manner of PX4's `control_allocation` (what each actuator does to each axis kept
//! apart from the allocators, one file per method):
//!
//! - `effectiveness.rs`: the matrix `T`, its checked right inverse `T⁺`, `v = T δ`;
//! - `pseudo_inverse.rs`: [`Method::PseudoInverse`] and the unconstrained solve every method
//!   starts from;
//! - `weighted.rs`: [`Method::Weighted`], the weighted inverse over the free fins;
//! - `redistributed.rs`: [`Method::Redistributed`], clamp and re-solve;
//! - `failure_aware.rs`: [`Method::FailureAware`], the working effectiveness from the health;
//! - `saturation.rs`: [`SaturationMode`] and the uniform scaling;
//! - `priority.rs`: the axis-by-axis [`SaturationMode::Priority`] and its [`Axis`] order;
//! - `rate.rs`: the rate window of [`Allocator::allocate_within`];
//! - `detector.rs`: the fin-fault [`FaultDetector`].
//!
//! This file holds the shared types and [`Allocator::allocate_within`], which chains the
//! steps: rate window, unconstrained solve, redistribution (if the method has it), then the
//! saturation rule. `docs/allocation.md` describes the methods for users.

use nalgebra::{SMatrix, SVector};

mod detector;
mod effectiveness;
mod failure_aware;
mod priority;
mod pseudo_inverse;
mod rate;
mod redistributed;
mod saturation;
#[cfg(test)]
mod test_util;
mod weighted;

pub use detector::FaultDetector;
pub use priority::Axis;
pub use saturation::SaturationMode;

/// Number of physical fins on the tail.
pub const N_FINS: usize = 4;

/// `|x|` without relying on `std` (clears the sign bit).
fn fabs(x: f64) -> f64 {
    f64::from_bits(x.to_bits() & !(1u64 << 63))
}

/// Symmetric clamp `x ↦ min(max(x, −m), m)`; a NaN maps to `0` so that the
/// result is always finite for finite `m`.
fn clamp_sym(x: f64, m: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else if x > m {
        m
    } else if x < -m {
        -m
    } else {
        x
    }
}

/// Virtual command / moment-equivalent deflections, rad.
///
/// The three components are the virtual rudder `δr` (heading), the virtual
/// stern plane `δs` (depth) and the roll deflection `δp`; as a vector they are
/// ordered `[δr, δs, δp]ᵀ`, matching the rows of the effectiveness matrix `T`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Virtual {
    /// Virtual rudder deflection `δr`, rad (for the X-rudder `δr = ¼(δ1 + δ2 + δ3 + δ4)`).
    pub rudder: f64,
    /// Virtual stern-plane deflection `δs`, rad (for the X-rudder `δs = ¼(δ1 − δ2 + δ3 − δ4)`).
    pub stern: f64,
    /// Virtual roll deflection `δp`, rad (for the X-rudder `δp = ¼(δ1 + δ2 − δ3 − δ4)`).
    pub roll: f64,
}

impl Virtual {
    /// Builds a virtual command `(δr, δs, δp)` from its components, rad.
    pub fn new(rudder: f64, stern: f64, roll: f64) -> Self {
        Self {
            rudder,
            stern,
            roll,
        }
    }

    /// Returns the column vector `v = [δr, δs, δp]ᵀ`.
    pub fn to_vector(&self) -> SVector<f64, 3> {
        SVector::<f64, 3>::new(self.rudder, self.stern, self.roll)
    }

    /// Builds a virtual command from `v = [δr, δs, δp]ᵀ`.
    pub fn from_vector(v: &SVector<f64, 3>) -> Self {
        Self::new(v.x, v.y, v.z)
    }

    /// `true` iff all three components are finite (neither NaN nor ±∞).
    pub fn is_finite(&self) -> bool {
        self.rudder.is_finite() && self.stern.is_finite() && self.roll.is_finite()
    }

    /// Replaces non-finite components by `0`; the flag tells whether any was replaced.
    fn sanitized(&self) -> (Self, bool) {
        let fix = |x: f64| if x.is_finite() { x } else { 0.0 };
        (
            Self::new(fix(self.rudder), fix(self.stern), fix(self.roll)),
            !self.is_finite(),
        )
    }
}

/// Result of one allocation.
///
/// Invariants: every fin is finite with `|δi| ≤ δ_max`;
/// `delivered = T δ` (or exactly the demand when not saturated) and
/// `delivered + undelivered = d`, where `d` is the demand with non-finite
/// components replaced by `0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocation {
    /// Fin deflections `δ = [δ1, δ2, δ3, δ4]`, rad, each within `±δ_max`.
    pub fins: [f64; N_FINS],
    /// Virtual deflections actually produced, `T δ`, rad.
    pub delivered: Virtual,
    /// Shortfall `d − T δ`, rad (zero when not saturated).
    pub undelivered: Virtual,
    /// `true` iff the unconstrained solution `T⁺ d` exceeded `±δ_max` on some fin.
    pub saturated: bool,
    /// `true` iff some demand component was NaN or ±∞ (it was then treated as `0`).
    pub input_rejected: bool,
}

/// Health of one fin, as the allocator knows it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum FinHealth {
    /// Works as designed.
    #[default]
    Healthy,
    /// Stuck at this angle (rad): it still makes lift there, but cannot be moved.
    Stuck(f64),
    /// Floating (disconnected): no lift, cannot be used.
    Floating,
    /// Partial loss of effectiveness: lift times this factor (0–1).
    Degraded(f64),
}

/// How the demand is distributed over the fins (`docs/allocation.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Method {
    /// The paper's eq. 23, `δ = T⁺ d`, blind to fin failures; saturation by [`SaturationMode`].
    #[default]
    PseudoInverse,
    /// Weighted pseudo-inverse `δ = W⁻¹Tᵀ(TW⁻¹Tᵀ)⁻¹ d` (weights from [`Allocator::with_weights`]).
    Weighted,
    /// Redistributed pseudo-inverse: fins that would pass their limit are clamped there and
    /// the rest of the demand re-solved with the other fins, then [`SaturationMode`].
    Redistributed,
    /// [`Method::Redistributed`] that also uses the known fin health: a stuck fin's force is
    /// subtracted and the rest re-solved with the healthy fins, a floating fin is removed,
    /// effectiveness factors weight the columns.
    FailureAware,
}

/// Pseudo-inverse allocator with saturation handling and, optionally, fin-failure handling.
///
/// Holds the effectiveness matrix `T` (3x4), its minimum-norm right inverse
/// `T⁺ = Tᵀ(TTᵀ)⁻¹` (4x3), the fin limit `δ_max`, the [`SaturationMode`], the priority
/// order used by [`SaturationMode::Priority`], the [`Method`] and the known fin health.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Allocator {
    t: SMatrix<f64, 3, 4>,
    t_pinv: SMatrix<f64, 4, 3>,
    fin_max: f64,
    mode: SaturationMode,
    priority: [Axis; 3],
    method: Method,
    weights: [f64; N_FINS],
    health: [FinHealth; N_FINS],
    /// The effectiveness the allocator works with: `T diag(η)`.
    t_eff: SMatrix<f64, 3, 4>,
    /// Working inverse over the free fins (zero rows for fixed fins).
    p: SMatrix<f64, 4, 3>,
    /// Fins whose angle is fixed (stuck, floating at 0).
    fixed: [Option<f64>; N_FINS],
    /// The failure-aware saturation rule's inverse with roll free (`weighted::planes_pinv`).
    p_planes: SMatrix<f64, 4, 3>,
}

impl Allocator {
    /// Returns the allocator with distribution method `method` (recomputes the working
    /// inverse for the current weights and fin health).
    pub fn with_method(mut self, method: Method) -> Self {
        self.method = method;
        self.reconfigure();
        self
    }

    /// The distribution method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Symmetric fin limit `δ_max`, rad: every allocated fin satisfies `|δi| ≤ δ_max`.
    pub fn fin_max(&self) -> f64 {
        self.fin_max
    }

    fn reconfigure(&mut self) {
        let (t_eff, fixed, free) = if self.method == Method::FailureAware {
            failure_aware::working_set(&self.t, &self.health)
        } else {
            (self.t, [None; N_FINS], [true; N_FINS])
        };
        self.t_eff = t_eff;
        self.fixed = fixed;
        // The failure-aware method on a healthy tail is the pseudo-inverse (with the weights,
        // if any): what it adds is for failed fins.
        let weighted = !matches!(self.method, Method::PseudoInverse | Method::FailureAware)
            || self.weights != [1.0; N_FINS];
        let healthy = fixed.iter().all(Option::is_none) && t_eff == self.t;
        self.p = if healthy && !weighted {
            self.t_pinv
        } else {
            weighted::restricted_pinv(&t_eff, &free, &self.weights)
        };
        self.p_planes = weighted::planes_pinv(&t_eff, &free, &self.weights, &self.p);
    }

    /// Allocates the virtual demand `d = [δr, δs, δp]ᵀ` to the four fins.
    ///
    /// 1. Non-finite components of `d` are replaced by `0` and
    ///    `input_rejected` is set.
    /// 2. If `u = T⁺ d` satisfies `|u_i| ≤ δ_max` for all fins, then
    ///    `δ = u`, `delivered = d`, `undelivered = 0`, `saturated = false`.
    /// 3. Otherwise `saturated = true` and
    ///    - [`SaturationMode::Scale`]: `δ = u · δ_max / max_i |u_i|` (computed
    ///      from `d / max_k |d_k|` so huge finite demands cannot overflow);
    ///    - [`SaturationMode::Priority`]: `δ ← 0`, then for each axis `k` in
    ///      priority order, with `c = T⁺ e_k d_k`,
    ///      `δ ← δ + α_k c` where
    ///      `α_k = max(0, min(1, min_{c_i>0} (δ_max − δ_i)/c_i, min_{c_i<0} (−δ_max − δ_i)/c_i))`.
    ///      Since `T T⁺ = I`, axis `k` then delivers `α_k d_k` and nothing on the others.
    ///
    ///    Then `delivered = T δ` and `undelivered = d − delivered`.
    ///
    /// Fins are finally clamped to `±δ_max` (a floating-point guard; a no-op
    /// up to rounding). Never panics; the fins are always finite.
    pub fn allocate(&self, demand: Virtual) -> Allocation {
        self.allocate_within(demand, None)
    }

    /// [`Allocator::allocate`] with a rate window: each fin may move at most `max_step`
    /// (rad) from `previous` in this step, on top of the ±δ_max limit. A fixed (stuck or
    /// floating) fin is commanded to its known angle.
    pub fn allocate_within(
        &self,
        demand: Virtual,
        window: Option<(&[f64; N_FINS], f64)>,
    ) -> Allocation {
        let (d, input_rejected) = demand.sanitized();
        let dv = d.to_vector();
        let m = self.fin_max;
        let (lo, hi) = rate::bounds(m, window);
        // Unconstrained solution over the free fins, around the fixed ones.
        let (base, residual, raw) = pseudo_inverse::solve(&self.t_eff, &dv, &self.fixed, &self.p);
        let nominal = self.fixed.iter().all(Option::is_none) && self.t_eff == self.t;
        if pseudo_inverse::within(&raw, &self.fixed, &lo, &hi) {
            let mut fins = [0.0; N_FINS];
            for (i, f) in fins.iter_mut().enumerate() {
                *f = raw[i].clamp(lo[i], hi[i]);
            }
            let delivered = if nominal {
                d
            } else {
                Virtual::from_vector(&(self.t_eff * SVector::from(fins)))
            };
            return Allocation {
                fins,
                delivered,
                undelivered: Virtual::from_vector(&(dv - delivered.to_vector())),
                saturated: false,
                input_rejected,
            };
        }
        // Redistribution: always for that method; for the failure-aware one only once it
        // knows of a failed fin (on the healthy tail it is the pseudo-inverse).
        let redistributes = match self.method {
            Method::Redistributed => true,
            Method::FailureAware => !nominal,
            _ => false,
        };
        let exact = if redistributes {
            redistributed::redistribute(&self.t_eff, &self.weights, &dv, raw, self.fixed, &lo, &hi)
        } else {
            None
        };
        // Not attainable exactly: the saturation rule on the allocator's own configuration
        // (not on the fins the redistribution clamped).
        let fins_v = match exact {
            Some(x) => x,
            // A failed fin the method knows of: depth and heading first, roll with what is
            // left (`failure_aware::roll_last`).
            None if self.method == Method::FailureAware && !nominal => failure_aware::roll_last(
                self.mode,
                self.priority,
                &residual,
                &base,
                &self.p_planes,
                &self.p,
                &self.t_eff,
                &lo,
                &hi,
            ),
            None => match self.mode {
                SaturationMode::Scale => saturation::scale(&residual, &base, &self.p, &lo, &hi),
                SaturationMode::Priority => {
                    priority::prioritize(self.priority, &residual, &base, &self.p, &lo, &hi)
                }
                SaturationMode::Balanced => {
                    saturation::balanced(self.priority, &residual, &base, &self.p, &lo, &hi)
                }
            },
        };
        let mut fins = [0.0; N_FINS];
        for (i, f) in fins.iter_mut().enumerate() {
            *f = if fins_v[i].is_finite() {
                fins_v[i].clamp(lo[i], hi[i])
            } else {
                0.0
            };
            if let Some(a) = self.fixed[i] {
                *f = clamp_sym(a, m);
            }
        }
        let delivered = Virtual::from_vector(&(self.t_eff * SVector::from(fins)));
        let undelivered = Virtual::from_vector(&(dv - delivered.to_vector()));
        Allocation {
            fins,
            delivered,
            undelivered,
            saturated: true,
            input_rejected,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::test_util::*;
    use super::*;

    #[test]
    fn virtual_round_trip_and_finiteness() {
        let v = Virtual::new(0.1, -0.2, 0.3);
        assert_eq!(Virtual::from_vector(&v.to_vector()), v);
        assert_eq!(v.to_vector(), SVector::<f64, 3>::new(0.1, -0.2, 0.3));
        assert!(v.is_finite());
        assert!(!Virtual::new(f64::NAN, 0.0, 0.0).is_finite());
        assert!(!Virtual::new(0.0, f64::INFINITY, 0.0).is_finite());
        assert!(!Virtual::new(0.0, 0.0, f64::NEG_INFINITY).is_finite());
        let a = Allocator::x_rudder(1.0).expect("valid");
        let fins = [0.3, -0.1, 0.2, 0.4];
        let out = a.virtual_of(&fins);
        assert!(close(out.rudder, 0.2, TOL));
        assert!(close(out.stern, 0.05, TOL));
        assert!(close(out.roll, -0.1, TOL));
    }
}
