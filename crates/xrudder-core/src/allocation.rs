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

use nalgebra::{SMatrix, SVector};

/// Number of physical fins on the tail.
pub const N_FINS: usize = 4;

/// Minimum accepted value of the row-normalised Gram determinant
/// `det(T̂ T̂ᵀ) / Π (T̂ T̂ᵀ)ᵢᵢ ∈ [0, 1]` (Hadamard ratio); below it `T` is
/// treated as numerically rank-deficient.
const RANK_TOL: f64 = 1e-9;

/// Maximum accepted entry of `|T T⁺ − I|` after the inversion.
const IDENTITY_TOL: f64 = 1e-9;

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

/// Largest absolute entry `max_i |x_i|`, or `None` if any entry is not finite.
fn max_abs_finite<const N: usize>(x: &SVector<f64, N>) -> Option<f64> {
    let mut m = 0.0_f64;
    for &xi in x.iter() {
        if !xi.is_finite() {
            return None;
        }
        let a = fabs(xi);
        if a > m {
            m = a;
        }
    }
    Some(m)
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

/// How fin saturation is handled when `max_i |(T⁺ d)_i| > δ_max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SaturationMode {
    /// Direction-preserving uniform scaling:
    /// `δ = T⁺ d · δ_max / max_i |(T⁺ d)_i|`, so the delivered command is
    /// `λ d` with `0 < λ < 1` (same direction, smaller magnitude).
    Scale,
    /// Axis-by-axis priority: starting from `δ = 0`, for each axis `k` in the
    /// priority order add `α_k T⁺ e_k d_k` with the largest `α_k ∈ [0, 1]` that
    /// keeps every fin within `±δ_max`. The first axis gets as much as it can
    /// alone, later axes get what is left.
    #[default]
    Priority,
}

/// One of the three virtual axes (rows of `T`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Axis {
    /// Virtual rudder `δr` (heading), row 0 of `T`.
    Rudder,
    /// Virtual stern plane `δs` (depth), row 1 of `T`.
    Stern,
    /// Roll `δp`, row 2 of `T`.
    Roll,
}

impl Axis {
    /// Row index of this axis in `T` (column index in `T⁺`).
    fn index(self) -> usize {
        match self {
            Axis::Rudder => 0,
            Axis::Stern => 1,
            Axis::Roll => 2,
        }
    }
}

/// Default priority order: depth first, then roll, then heading.
const DEFAULT_PRIORITY: [Axis; 3] = [Axis::Stern, Axis::Roll, Axis::Rudder];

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
}

/// `W⁻¹ T_Fᵀ (T_F W⁻¹ T_Fᵀ)⁻¹` over the free fins F (columns of the others zeroed). When the
/// free fins do not span the three axes (two or more failed), a damped least-squares inverse
/// `W⁻¹T_Fᵀ(T_F W⁻¹ T_Fᵀ + λI)⁻¹` gives the best effort instead.
fn restricted_pinv(
    t: &SMatrix<f64, 3, 4>,
    free: &[bool; N_FINS],
    w: &[f64; N_FINS],
) -> SMatrix<f64, 4, 3> {
    let mut tf = *t;
    let mut winv = SMatrix::<f64, 4, 4>::zeros();
    for j in 0..N_FINS {
        if free[j] && w[j] > 0.0 && w[j].is_finite() {
            winv[(j, j)] = 1.0 / w[j];
        } else {
            for i in 0..3 {
                tf[(i, j)] = 0.0;
            }
        }
    }
    let a = winv * tf.transpose();
    let g = tf * a;
    let diag = g[(0, 0)] * g[(1, 1)] * g[(2, 2)];
    let det = g.determinant();
    if diag > 0.0 && det.is_finite() && det / diag >= 1e-9 {
        if let Some(gi) = g.try_inverse() {
            return a * gi;
        }
    }
    let lambda = 1e-6 * (g[(0, 0)] + g[(1, 1)] + g[(2, 2)]).max(1e-12);
    match (g + SMatrix::<f64, 3, 3>::identity() * lambda).try_inverse() {
        Some(gi) => a * gi,
        None => SMatrix::zeros(),
    }
}

impl Allocator {
    /// Builds an allocator for the effectiveness matrix `t` (rows `[δr, δs, δp]`,
    /// columns fins 1..4) and the symmetric fin limit `fin_max_rad` (`δ_max`, rad).
    ///
    /// Computes `T⁺ = Tᵀ (T Tᵀ)⁻¹`. For numerical robustness each row of `T` is
    /// first normalised by its largest absolute entry, `T = D T̂`, and
    /// `T⁺ = T̂⁺ D⁻¹` (exact identity for full-row-rank `T`).
    ///
    /// Returns `None` if
    /// - `fin_max_rad` is not finite or not `> 0`;
    /// - `t` has a non-finite entry or an all-zero row;
    /// - `t` is (numerically) not of full row rank 3: the Hadamard ratio
    ///   `det(T̂T̂ᵀ) / Π(T̂T̂ᵀ)ᵢᵢ` is below `1e-9`, the inverse fails, or
    ///   `max |T T⁺ − I| > 1e-9`.
    ///
    /// Defaults: [`SaturationMode::Priority`] with order `[Stern, Roll, Rudder]`.
    pub fn new(t: SMatrix<f64, 3, 4>, fin_max_rad: f64) -> Option<Self> {
        if !(fin_max_rad.is_finite() && fin_max_rad > 0.0) {
            return None;
        }
        if !t.iter().all(|x| x.is_finite()) {
            return None;
        }
        // Row scaling T = D T̂ with D = diag(max_j |T_ij|).
        let mut row_scale = [0.0_f64; 3];
        let mut t_hat = t;
        for (i, scale) in row_scale.iter_mut().enumerate() {
            let mut m = 0.0_f64;
            for j in 0..N_FINS {
                let a = fabs(t[(i, j)]);
                if a > m {
                    m = a;
                }
            }
            if m <= 0.0 {
                return None;
            }
            *scale = m;
            for j in 0..N_FINS {
                t_hat[(i, j)] = t[(i, j)] / m;
            }
        }
        let gram: SMatrix<f64, 3, 3> = t_hat * t_hat.transpose();
        let diag_prod = gram[(0, 0)] * gram[(1, 1)] * gram[(2, 2)];
        let det = gram.determinant();
        if !(diag_prod > 0.0 && det.is_finite() && det / diag_prod >= RANK_TOL) {
            return None;
        }
        let gram_inv = gram.try_inverse()?;
        let mut t_pinv: SMatrix<f64, 4, 3> = t_hat.transpose() * gram_inv;
        for (j, scale) in row_scale.iter().enumerate() {
            for i in 0..N_FINS {
                t_pinv[(i, j)] /= *scale;
            }
        }
        if !t_pinv.iter().all(|x| x.is_finite()) {
            return None;
        }
        let residual = t * t_pinv - SMatrix::<f64, 3, 3>::identity();
        if !residual.iter().all(|x| fabs(*x) <= IDENTITY_TOL) {
            return None;
        }
        Some(Self {
            t,
            t_pinv,
            fin_max: fin_max_rad,
            mode: SaturationMode::default(),
            priority: DEFAULT_PRIORITY,
            method: Method::PseudoInverse,
            weights: [1.0; N_FINS],
            health: [FinHealth::Healthy; N_FINS],
            t_eff: t,
            p: t_pinv,
            fixed: [None; N_FINS],
        })
    }

    /// Returns the allocator with distribution method `method` (recomputes the working
    /// inverse for the current weights and fin health).
    pub fn with_method(mut self, method: Method) -> Self {
        self.method = method;
        self.reconfigure();
        self
    }

    /// Returns the allocator with fin weights `w` (positive; larger = used less) for
    /// [`Method::Weighted`] and the redistributing methods. Invalid weights are ignored.
    pub fn with_weights(mut self, w: [f64; N_FINS]) -> Self {
        if w.iter().all(|x| x.is_finite() && *x > 0.0) {
            self.weights = w;
            self.reconfigure();
        }
        self
    }

    /// The distribution method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The fin health the allocator was told.
    pub fn health(&self) -> [FinHealth; N_FINS] {
        self.health
    }

    /// Tell the allocator the fins' health. Only [`Method::FailureAware`] acts on it; the
    /// others keep allocating as if every fin were healthy (the paper's baseline).
    /// Stuck angles are clamped to the fin limit and effectiveness factors to [0, 1].
    pub fn set_health(&mut self, health: [FinHealth; N_FINS]) {
        let m = self.fin_max;
        let mut h = health;
        for x in h.iter_mut() {
            *x = match *x {
                FinHealth::Stuck(a) if a.is_finite() => FinHealth::Stuck(clamp_sym(a, m)),
                FinHealth::Stuck(_) => FinHealth::Floating,
                FinHealth::Degraded(e) if e.is_finite() => FinHealth::Degraded(e.clamp(0.0, 1.0)),
                FinHealth::Degraded(_) => FinHealth::Floating,
                other => other,
            };
        }
        self.health = h;
        self.reconfigure();
    }

    fn reconfigure(&mut self) {
        let mut t_eff = self.t;
        let mut fixed = [None; N_FINS];
        let mut free = [true; N_FINS];
        if self.method == Method::FailureAware {
            for j in 0..N_FINS {
                match self.health[j] {
                    FinHealth::Healthy => {}
                    FinHealth::Stuck(a) => {
                        fixed[j] = Some(a);
                        free[j] = false;
                    }
                    FinHealth::Floating => {
                        fixed[j] = Some(0.0);
                        free[j] = false;
                        for i in 0..3 {
                            t_eff[(i, j)] = 0.0;
                        }
                    }
                    FinHealth::Degraded(e) => {
                        for i in 0..3 {
                            t_eff[(i, j)] *= e;
                        }
                        if e <= 1e-6 {
                            fixed[j] = Some(0.0);
                            free[j] = false;
                        }
                    }
                }
            }
        }
        self.t_eff = t_eff;
        self.fixed = fixed;
        let weighted = self.method != Method::PseudoInverse || self.weights != [1.0; N_FINS];
        let healthy = fixed.iter().all(Option::is_none) && t_eff == self.t;
        self.p = if healthy && !weighted {
            self.t_pinv
        } else {
            restricted_pinv(&t_eff, &free, &self.weights)
        };
    }

    /// The effectiveness matrix the allocator works with, `T diag(η)` for its known health.
    pub fn working_effectiveness(&self) -> &SMatrix<f64, 3, 4> {
        &self.t_eff
    }

    /// Allocator for the paper's X-rudder,
    ///
    /// ```text
    /// δr = ¼ (δ1 + δ2 + δ3 + δ4)
    /// δs = ¼ (δ1 − δ2 + δ3 − δ4)
    /// δp = ¼ (δ1 + δ2 − δ3 − δ4)
    /// ```
    ///
    /// so `T⁺ = 4Tᵀ`, i.e. `δ1 = δr + δs + δp`, `δ2 = δr − δs + δp`,
    /// `δ3 = δr + δs − δp`, `δ4 = δr − δs − δp`. Without roll the attainable
    /// set is `|δr| + |δs| ≤ δ_max`. Returns `None` if `fin_max_rad` is not
    /// finite and positive.
    pub fn x_rudder(fin_max_rad: f64) -> Option<Self> {
        let t = SMatrix::<f64, 3, 4>::new(
            1.0, 1.0, 1.0, 1.0, //
            1.0, -1.0, 1.0, -1.0, //
            1.0, 1.0, -1.0, -1.0,
        ) * 0.25;
        Self::new(t, fin_max_rad)
    }

    /// Returns the allocator with saturation handling `mode`.
    pub fn with_mode(mut self, mode: SaturationMode) -> Self {
        self.mode = mode;
        self
    }

    /// Returns the allocator with priority order `order` (first entry served
    /// first) for [`SaturationMode::Priority`].
    ///
    /// `order` must be a permutation of `{Rudder, Stern, Roll}`; otherwise it
    /// is ignored and the current order (the default `[Stern, Roll, Rudder]`
    /// unless set before) is kept.
    pub fn with_priority(mut self, order: [Axis; 3]) -> Self {
        let has = |a: Axis| order.contains(&a);
        if has(Axis::Rudder) && has(Axis::Stern) && has(Axis::Roll) {
            self.priority = order;
        }
        self
    }

    /// Effectiveness matrix `T` (3x4), `v = T δ`.
    pub fn effectiveness(&self) -> &SMatrix<f64, 3, 4> {
        &self.t
    }

    /// Minimum-norm right inverse `T⁺ = Tᵀ(TTᵀ)⁻¹` (4x3), `T T⁺ = I₃`.
    pub fn pseudo_inverse(&self) -> &SMatrix<f64, 4, 3> {
        &self.t_pinv
    }

    /// Symmetric fin limit `δ_max`, rad: every allocated fin satisfies `|δi| ≤ δ_max`.
    pub fn fin_max(&self) -> f64 {
        self.fin_max
    }

    /// Current saturation handling mode.
    pub fn mode(&self) -> SaturationMode {
        self.mode
    }

    /// Current priority order (first entry served first) for [`SaturationMode::Priority`].
    pub fn priority(&self) -> [Axis; 3] {
        self.priority
    }

    /// Virtual deflections produced by the fin deflections `fins`: `v = T δ`.
    pub fn virtual_of(&self, fins: &[f64; N_FINS]) -> Virtual {
        let d = SVector::<f64, N_FINS>::from_column_slice(fins);
        Virtual::from_vector(&(self.t * d))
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
        let mut lo = [-m; N_FINS];
        let mut hi = [m; N_FINS];
        if let Some((prev, step)) = window {
            if step.is_finite() && step >= 0.0 {
                for i in 0..N_FINS {
                    let p = if prev[i].is_finite() {
                        clamp_sym(prev[i], m)
                    } else {
                        0.0
                    };
                    lo[i] = lo[i].max(p - step);
                    hi[i] = hi[i].min(p + step);
                }
            }
        }
        let mut fixed = self.fixed;
        let mut p = self.p;
        // Unconstrained solution over the free fins, around the fixed ones.
        let solve = |fixed: &[Option<f64>; N_FINS], p: &SMatrix<f64, 4, 3>| {
            let mut base = SVector::<f64, N_FINS>::zeros();
            for i in 0..N_FINS {
                if let Some(a) = fixed[i] {
                    base[i] = a;
                }
            }
            let residual = dv - self.t_eff * base;
            (base, residual, base + p * residual)
        };
        let within = |x: &SVector<f64, N_FINS>, fixed: &[Option<f64>; N_FINS]| {
            (0..N_FINS).all(|i| {
                fixed[i].is_some()
                    || (x[i].is_finite() && x[i] >= lo[i] - 1e-12 && x[i] <= hi[i] + 1e-12)
            })
        };
        let (mut base, mut residual, raw) = solve(&fixed, &p);
        let nominal = fixed.iter().all(Option::is_none) && self.t_eff == self.t;
        if within(&raw, &fixed) {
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
        let mut fins_v = None;
        if matches!(self.method, Method::Redistributed | Method::FailureAware) {
            let mut x = raw;
            for _ in 0..N_FINS {
                let mut changed = false;
                for i in 0..N_FINS {
                    if fixed[i].is_none() && x[i].is_finite() && (x[i] < lo[i] || x[i] > hi[i]) {
                        fixed[i] = Some(x[i].clamp(lo[i], hi[i]));
                        changed = true;
                    }
                }
                if !changed {
                    break;
                }
                let free = [
                    fixed[0].is_none(),
                    fixed[1].is_none(),
                    fixed[2].is_none(),
                    fixed[3].is_none(),
                ];
                p = restricted_pinv(&self.t_eff, &free, &self.weights);
                let r = solve(&fixed, &p);
                base = r.0;
                residual = r.1;
                x = r.2;
                // Exact only if the free fins still span the residual.
                if within(&x, &fixed)
                    && (self.t_eff * x - dv)
                        .iter()
                        .all(|e| fabs(*e) <= 1e-9 * (1.0 + dv.amax()))
                {
                    fins_v = Some(x);
                    break;
                }
            }
        }
        if fins_v.is_none() {
            // Not attainable exactly: fall back to the saturation rule on the allocator's own
            // configuration (not on the fins the redistribution clamped).
            let r = solve(&self.fixed, &self.p);
            base = r.0;
            residual = r.1;
            p = self.p;
        }
        let fins_v = match fins_v {
            Some(x) => x,
            None => match self.mode {
                SaturationMode::Scale => self.scale(&residual, &base, &p, &lo, &hi),
                SaturationMode::Priority => self.prioritize(&residual, &base, &p, &lo, &hi),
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

    /// Direction-preserving scaling of the free fins' share: `δ = base + s P r`, with the
    /// largest `s ≤ 1` that keeps every fin within its bounds (computed on `r / max|r|` so
    /// huge finite demands cannot overflow).
    fn scale(
        &self,
        r: &SVector<f64, 3>,
        base: &SVector<f64, N_FINS>,
        p: &SMatrix<f64, 4, 3>,
        lo: &[f64; N_FINS],
        hi: &[f64; N_FINS],
    ) -> SVector<f64, N_FINS> {
        let r_max = match max_abs_finite(r) {
            Some(x) if x > 0.0 => x,
            _ => return *base,
        };
        let u = p * (r / r_max);
        let s = max_step(&u, base, lo, hi, r_max);
        if s.is_nan() || s <= 0.0 {
            return *base;
        }
        base + u * s
    }

    /// Axis-by-axis priority allocation (see [`SaturationMode::Priority`]) of the residual
    /// demand `r` over the free fins, starting from `base` (the fixed fins).
    ///
    /// Works with the amount `β = α_k |r_k| ∈ [0, |r_k|]` along the unit-demand column
    /// `w = sign(r_k) P e_k`, so that no product `P e_k r_k` can overflow.
    fn prioritize(
        &self,
        r: &SVector<f64, 3>,
        base: &SVector<f64, N_FINS>,
        p: &SMatrix<f64, 4, 3>,
        lo: &[f64; N_FINS],
        hi: &[f64; N_FINS],
    ) -> SVector<f64, N_FINS> {
        let mut fins = *base;
        for axis in self.priority {
            let k = axis.index();
            let dk = r[k];
            if dk == 0.0 || !dk.is_finite() {
                continue;
            }
            let sign = if dk > 0.0 { 1.0 } else { -1.0 };
            let w: SVector<f64, N_FINS> = p.column(k) * sign;
            let beta = max_step(&w, &fins, lo, hi, fabs(dk));
            if beta.is_nan() || beta <= 0.0 {
                continue;
            }
            fins += w * beta;
            for i in 0..N_FINS {
                fins[i] = fins[i].clamp(lo[i], hi[i]);
            }
        }
        fins
    }
}

/// The largest step `s ≤ cap` along `dir` from `from` that keeps every fin within
/// `[lo, hi]` (fins that do not move along `dir` impose nothing).
fn max_step(
    dir: &SVector<f64, N_FINS>,
    from: &SVector<f64, N_FINS>,
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
    cap: f64,
) -> f64 {
    let mut s = cap;
    for i in 0..N_FINS {
        let d = dir[i];
        let bound = if d > 0.0 {
            (hi[i] - from[i]) / d
        } else if d < 0.0 {
            (lo[i] - from[i]) / d
        } else {
            continue;
        };
        if bound < s {
            s = bound;
        }
    }
    s
}

/// Fin-failure detector: compares the commanded with the measured fin angles (fin position
/// is a sensor). A fin whose measured angle stays more than `threshold` away from its command
/// while it does not move (less than `still` per step) for `persistence` consecutive steps is
/// declared stuck at the measured angle. A floating fin, which weathervanes to about zero
/// angle, is declared stuck near zero, which for allocation is the same as no lift. A
/// declaration is final until [`FaultDetector::reset`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultDetector {
    threshold: f64,
    still: f64,
    persistence: u32,
    count: [u32; N_FINS],
    last: [f64; N_FINS],
    declared: [FinHealth; N_FINS],
    started: bool,
}

impl FaultDetector {
    /// A detector with mismatch `threshold_rad`, stillness `still_rad` per step and
    /// `persistence_steps` steps.
    pub fn new(threshold_rad: f64, still_rad: f64, persistence_steps: u32) -> Self {
        FaultDetector {
            threshold: fabs(threshold_rad),
            still: fabs(still_rad),
            persistence: persistence_steps.max(1),
            count: [0; N_FINS],
            last: [0.0; N_FINS],
            declared: [FinHealth::Healthy; N_FINS],
            started: false,
        }
    }

    /// One step with last step's `commanded` angles and the `measured` ones now. Returns the
    /// health declared so far. Non-finite measurements are ignored for that fin.
    pub fn update(
        &mut self,
        commanded: &[f64; N_FINS],
        measured: &[f64; N_FINS],
    ) -> [FinHealth; N_FINS] {
        for i in 0..N_FINS {
            if !measured[i].is_finite()
                || !commanded[i].is_finite()
                || self.declared[i] != FinHealth::Healthy
            {
                continue;
            }
            let moving = self.started && fabs(measured[i] - self.last[i]) > self.still;
            if fabs(commanded[i] - measured[i]) > self.threshold && !moving {
                self.count[i] += 1;
                if self.count[i] >= self.persistence {
                    self.declared[i] = FinHealth::Stuck(measured[i]);
                }
            } else {
                self.count[i] = 0;
            }
            self.last[i] = measured[i];
        }
        self.started = true;
        self.declared
    }

    /// What has been declared.
    pub fn declared(&self) -> [FinHealth; N_FINS] {
        self.declared
    }

    /// Forget every declaration.
    pub fn reset(&mut self) {
        self.count = [0; N_FINS];
        self.declared = [FinHealth::Healthy; N_FINS];
        self.started = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Rounding tolerance (scaled by 1 + |value| where the values grow): the largest
    /// measured error of these tests, relative to 1 + |value|, is 1.8e-16.
    const TOL: f64 = 1e-15;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        fabs(a - b) <= tol
    }

    fn assert_virtual_close(a: Virtual, b: Virtual, tol: f64) {
        assert!(
            close(a.rudder, b.rudder, tol)
                && close(a.stern, b.stern, tol)
                && close(a.roll, b.roll, tol),
            "{a:?} != {b:?} (tol {tol})"
        );
    }

    fn x_rudder_t() -> SMatrix<f64, 3, 4> {
        SMatrix::<f64, 3, 4>::new(
            1.0, 1.0, 1.0, 1.0, //
            1.0, -1.0, 1.0, -1.0, //
            1.0, 1.0, -1.0, -1.0,
        ) * 0.25
    }

    /// Cruciform tail: fins 1, 3 horizontal (stern planes), 2, 4 vertical (rudders).
    fn cruciform_t() -> SMatrix<f64, 3, 4> {
        SMatrix::<f64, 3, 4>::new(
            0.0, 0.5, 0.0, 0.5, //
            0.5, 0.0, 0.5, 0.0, //
            0.25, 0.25, -0.25, -0.25,
        )
    }

    fn both_modes(a: Allocator) -> [Allocator; 2] {
        [
            a.with_mode(SaturationMode::Scale),
            a.with_mode(SaturationMode::Priority),
        ]
    }

    fn check_invariants(a: &Allocator, demand: Virtual, out: &Allocation) {
        let m = a.fin_max();
        for f in out.fins {
            assert!(f.is_finite(), "non-finite fin in {out:?}");
            assert!(fabs(f) <= m, "fin {f} beyond {m} in {out:?}");
        }
        assert!(out.delivered.is_finite() && out.undelivered.is_finite());
        let (d, rejected) = demand.sanitized();
        assert_eq!(out.input_rejected, rejected);
        let sum = out.delivered.to_vector() + out.undelivered.to_vector();
        let dv = d.to_vector();
        for k in 0..3 {
            assert!(
                close(sum[k], dv[k], TOL * (1.0 + fabs(dv[k]))),
                "delivered + undelivered != demand: {out:?} vs {d:?}"
            );
        }
        let tv = a.virtual_of(&out.fins);
        assert_virtual_close(tv, out.delivered, TOL * (1.0 + m));
    }

    #[test]
    fn x_rudder_pseudo_inverse_is_4_t_transpose() {
        let a = Allocator::x_rudder(0.4).expect("valid");
        let t = *a.effectiveness();
        let expected = t.transpose() * 4.0;
        let diff = a.pseudo_inverse() - expected;
        assert!(diff.iter().all(|x| fabs(*x) <= TOL), "{diff}");
        let id = t * a.pseudo_inverse() - SMatrix::<f64, 3, 3>::identity();
        assert!(id.iter().all(|x| fabs(*x) <= TOL), "{id}");
        assert_eq!(a.fin_max(), 0.4);
        assert_eq!(a.mode(), SaturationMode::Priority);
        assert_eq!(a.priority(), [Axis::Stern, Axis::Roll, Axis::Rudder]);
    }

    #[test]
    fn x_rudder_every_3x3_minor_full_rank() {
        // Each minor is 1/4³ times a ±1 matrix of determinant ±4 (without fin 4:
        // det [[1, 1, 1], [1, −1, 1], [1, 1, −1]] = 0 + 2 + 2 = 4), so ±4/64 = ±1/16.
        let t = x_rudder_t();
        for skip in 0..N_FINS {
            let mut m = SMatrix::<f64, 3, 3>::zeros();
            for (c, j) in (0..N_FINS).filter(|&j| j != skip).enumerate() {
                m.set_column(c, &t.column(j));
            }
            let det = fabs(m.determinant());
            assert!(
                close(det, 1.0 / 16.0, TOL),
                "minor without fin {skip}: {det}"
            );
        }
    }

    #[test]
    fn eq23_pattern_without_roll() {
        let a = Allocator::x_rudder(1.0).expect("valid");
        let (r, s) = (0.1, 0.25);
        let out = a.allocate(Virtual::new(r, s, 0.0));
        assert!(!out.saturated && !out.input_rejected);
        assert!(close(out.fins[0], r + s, TOL));
        assert!(close(out.fins[2], r + s, TOL));
        assert!(close(out.fins[1], r - s, TOL));
        assert!(close(out.fins[3], r - s, TOL));
        assert_eq!(out.delivered, Virtual::new(r, s, 0.0));
        assert_eq!(out.undelivered, Virtual::default());
    }

    #[test]
    fn eq23_pattern_with_roll() {
        let a = Allocator::x_rudder(1.0).expect("valid");
        let (r, s, p) = (0.1, -0.2, 0.05);
        let out = a.allocate(Virtual::new(r, s, p));
        assert!(!out.saturated);
        let expected = [r + s + p, r - s + p, r + s - p, r - s - p];
        for (f, e) in out.fins.iter().zip(expected) {
            assert!(close(*f, e, TOL), "{:?} vs {expected:?}", out.fins);
        }
    }

    #[test]
    fn sign_facts() {
        let a = Allocator::x_rudder(0.5).expect("valid");
        let s = a.allocate(Virtual::new(0.0, 0.2, 0.0)).fins;
        assert!(
            s[0] > 0.0 && s[2] > 0.0 && s[1] < 0.0 && s[3] < 0.0,
            "{s:?}"
        );
        assert!(close(s[0], s[2], TOL) && close(s[1], s[3], TOL));
        assert!(close(s[0], 0.2, TOL) && close(s[1], -0.2, TOL));
        let r = a.allocate(Virtual::new(0.2, 0.0, 0.0)).fins;
        assert!(r.iter().all(|f| close(*f, 0.2, TOL)), "{r:?}");
        let p = a.allocate(Virtual::new(0.0, 0.0, 0.2)).fins;
        assert!(
            p[0] > 0.0 && p[1] > 0.0 && p[2] < 0.0 && p[3] < 0.0,
            "{p:?}"
        );
    }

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

    #[test]
    fn priority_stern_first_exact_numbers() {
        for m in [1.0, 0.4, 0.35] {
            let a = Allocator::x_rudder(m).expect("valid");
            let out = a.allocate(Virtual::new(0.8 * m, 0.8 * m, 0.0));
            assert!(out.saturated && !out.input_rejected);
            assert_virtual_close(out.delivered, Virtual::new(0.2 * m, 0.8 * m, 0.0), TOL);
            assert_virtual_close(out.undelivered, Virtual::new(0.6 * m, 0.0, 0.0), TOL);
            let expected = [m, -0.6 * m, m, -0.6 * m];
            for (f, e) in out.fins.iter().zip(expected) {
                assert!(close(*f, e, TOL), "{:?} vs {expected:?}", out.fins);
            }
            check_invariants(&a, Virtual::new(0.8 * m, 0.8 * m, 0.0), &out);
        }
    }

    #[test]
    fn priority_rudder_first_swaps_roles() {
        let m = 0.4;
        let a = Allocator::x_rudder(m).expect("valid").with_priority([
            Axis::Rudder,
            Axis::Stern,
            Axis::Roll,
        ]);
        assert_eq!(a.priority(), [Axis::Rudder, Axis::Stern, Axis::Roll]);
        let out = a.allocate(Virtual::new(0.8 * m, 0.8 * m, 0.0));
        assert!(out.saturated);
        assert_virtual_close(out.delivered, Virtual::new(0.8 * m, 0.2 * m, 0.0), TOL);
        assert_virtual_close(out.undelivered, Virtual::new(0.0, 0.6 * m, 0.0), TOL);
    }

    #[test]
    fn priority_negative_demands() {
        let m = 0.5;
        let a = Allocator::x_rudder(m).expect("valid");
        let out = a.allocate(Virtual::new(-0.8 * m, -0.8 * m, 0.0));
        assert_virtual_close(out.delivered, Virtual::new(-0.2 * m, -0.8 * m, 0.0), TOL);
        assert_virtual_close(out.undelivered, Virtual::new(-0.6 * m, 0.0, 0.0), TOL);
        // Stern alone beyond its limit: clipped to δ_max, nothing left for the rest.
        let out = a.allocate(Virtual::new(0.3, 2.0 * m, 0.1));
        assert_virtual_close(out.delivered, Virtual::new(0.0, m, 0.0), TOL);
        assert_virtual_close(out.undelivered, Virtual::new(0.3, m, 0.1), TOL);
    }

    #[test]
    fn scale_mode_exact_numbers() {
        let m = 0.4;
        let a = Allocator::x_rudder(m)
            .expect("valid")
            .with_mode(SaturationMode::Scale);
        let out = a.allocate(Virtual::new(0.8 * m, 0.8 * m, 0.0));
        assert!(out.saturated);
        let expected = [m, 0.0, m, 0.0];
        for (f, e) in out.fins.iter().zip(expected) {
            assert!(close(*f, e, TOL), "{:?}", out.fins);
        }
        assert_virtual_close(out.delivered, Virtual::new(0.5 * m, 0.5 * m, 0.0), TOL);
        assert_virtual_close(out.undelivered, Virtual::new(0.3 * m, 0.3 * m, 0.0), TOL);
    }

    #[test]
    fn invalid_priority_is_ignored() {
        let a = Allocator::x_rudder(0.3).expect("valid");
        let b = a.with_priority([Axis::Rudder, Axis::Rudder, Axis::Roll]);
        assert_eq!(b.priority(), [Axis::Stern, Axis::Roll, Axis::Rudder]);
        let c = a
            .with_priority([Axis::Roll, Axis::Rudder, Axis::Stern])
            .with_priority([Axis::Stern, Axis::Stern, Axis::Stern]);
        assert_eq!(c.priority(), [Axis::Roll, Axis::Rudder, Axis::Stern]);
    }

    #[test]
    fn cruciform_works() {
        let m = 0.35;
        let a = Allocator::new(cruciform_t(), m).expect("full rank");
        let id = cruciform_t() * a.pseudo_inverse() - SMatrix::<f64, 3, 3>::identity();
        assert!(id.iter().all(|x| fabs(*x) <= TOL));
        let d = Virtual::new(0.1, -0.15, 0.05);
        let out = a.allocate(d);
        assert!(!out.saturated);
        // δ1 = δs + δp, δ2 = δr + δp, δ3 = δs − δp, δ4 = δr − δp
        let expected = [-0.15 + 0.05, 0.1 + 0.05, -0.15 - 0.05, 0.1 - 0.05];
        for (f, e) in out.fins.iter().zip(expected) {
            assert!(close(*f, e, TOL), "{:?} vs {expected:?}", out.fins);
        }
        assert_virtual_close(a.virtual_of(&out.fins), d, TOL);
        // Saturated cruciform: stern first gets everything it asks for.
        let big = Virtual::new(0.3, 0.3, 0.2);
        let out = a.allocate(big);
        assert!(out.saturated);
        assert!(close(out.delivered.stern, 0.3, TOL));
        check_invariants(&a, big, &out);
    }

    #[test]
    fn non_finite_demand_is_rejected() {
        let m = 0.4;
        for a in both_modes(Allocator::x_rudder(m).expect("valid")) {
            for d in [
                Virtual::new(f64::NAN, 0.1, 0.0),
                Virtual::new(0.1, f64::INFINITY, 0.0),
                Virtual::new(0.1, 0.2, f64::NEG_INFINITY),
                Virtual::new(f64::NAN, f64::NAN, f64::NAN),
                Virtual::new(f64::INFINITY, 5.0, -5.0),
            ] {
                let out = a.allocate(d);
                assert!(out.input_rejected, "{d:?}");
                check_invariants(&a, d, &out);
            }
            let out = a.allocate(Virtual::new(f64::NAN, 0.1, 0.0));
            assert!(!out.saturated);
            assert_virtual_close(out.delivered, Virtual::new(0.0, 0.1, 0.0), TOL);
            let ok = a.allocate(Virtual::new(0.1, 0.1, 0.0));
            assert!(!ok.input_rejected);
        }
    }

    #[test]
    fn huge_finite_demand_stays_finite() {
        let m = 0.4;
        for a in both_modes(Allocator::x_rudder(m).expect("valid")) {
            for d in [
                Virtual::new(f64::MAX, f64::MAX, f64::MAX),
                Virtual::new(-f64::MAX, f64::MAX, 1.0),
                Virtual::new(1e300, -1e300, 0.0),
            ] {
                let out = a.allocate(d);
                assert!(out.saturated && !out.input_rejected);
                let mm = a.fin_max();
                assert!(out.fins.iter().all(|f| f.is_finite() && fabs(*f) <= mm));
                assert!(out.delivered.is_finite() && out.undelivered.is_finite());
            }
        }
    }

    #[test]
    fn new_rejects_bad_inputs() {
        // Rank-deficient: row 3 = row 1 + row 2.
        let rank2 = SMatrix::<f64, 3, 4>::new(
            1.0, 1.0, 1.0, 1.0, //
            1.0, -1.0, 1.0, -1.0, //
            2.0, 0.0, 2.0, 0.0,
        );
        assert!(Allocator::new(rank2, 0.4).is_none());
        // Numerically rank-deficient.
        let mut nearly = rank2;
        nearly[(2, 1)] = 1e-14;
        assert!(Allocator::new(nearly, 0.4).is_none());
        // Zero row.
        let mut zero_row = x_rudder_t();
        zero_row.set_row(2, &nalgebra::RowSVector::<f64, 4>::zeros());
        assert!(Allocator::new(zero_row, 0.4).is_none());
        // Non-finite entry.
        let mut nan_t = x_rudder_t();
        nan_t[(0, 0)] = f64::NAN;
        assert!(Allocator::new(nan_t, 0.4).is_none());
        // Bad fin limits.
        for m in [0.0, -0.1, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(Allocator::new(x_rudder_t(), m).is_none(), "{m}");
            assert!(Allocator::x_rudder(m).is_none(), "{m}");
        }
        // Scaled rows are fine (units-independent).
        let scaled = SMatrix::<f64, 3, 4>::new(
            1e-120, 1e-120, 1e-120, 1e-120, //
            1e3, -1e3, 1e3, -1e3, //
            1.0, 1.0, -1.0, -1.0,
        );
        assert!(Allocator::new(scaled, 0.4).is_some());
    }

    fn unsaturated_demand(m: f64, a: f64, b: f64, c: f64, t: f64) -> Virtual {
        let l1 = fabs(a) + fabs(b) + fabs(c);
        let k = if l1 > 1.0 { t * m / l1 } else { t * m };
        Virtual::new(a * k, b * k, c * k)
    }

    proptest! {
        #[test]
        fn unsaturated_demands_reproduced(
            m in 0.05f64..1.0,
            a in -1.0f64..1.0, b in -1.0f64..1.0, c in -1.0f64..1.0,
            t in 0.0f64..=1.0,
        ) {
            let d = unsaturated_demand(m, a, b, c, t);
            for alloc in both_modes(Allocator::x_rudder(m).expect("valid"))
                .into_iter()
                .chain(both_modes(Allocator::new(cruciform_t(), m).expect("valid")))
            {
                let out = alloc.allocate(d);
                check_invariants(&alloc, d, &out);
                assert_virtual_close(out.delivered, d, TOL);
                assert_virtual_close(alloc.virtual_of(&out.fins), d, TOL);
                assert_virtual_close(out.undelivered, Virtual::default(), TOL);
                let u = alloc.pseudo_inverse() * d.to_vector();
                for (f, e) in out.fins.iter().zip(u.iter()) {
                    prop_assert!(close(*f, *e, TOL));
                }
            }
        }

        #[test]
        fn arbitrary_demands_respect_limits(
            m in 0.05f64..1.0,
            a in -5.0f64..5.0, b in -5.0f64..5.0, c in -5.0f64..5.0,
        ) {
            let d = Virtual::new(a * m, b * m, c * m);
            for alloc in both_modes(Allocator::x_rudder(m).expect("valid"))
                .into_iter()
                .chain(both_modes(Allocator::new(cruciform_t(), m).expect("valid")))
            {
                let out = alloc.allocate(d);
                check_invariants(&alloc, d, &out);
                prop_assert!(!out.input_rejected);
            }
        }

        #[test]
        fn scale_preserves_direction(
            m in 0.05f64..1.0,
            a in -5.0f64..5.0, b in -5.0f64..5.0, c in -5.0f64..5.0,
        ) {
            let alloc = Allocator::x_rudder(m).expect("valid").with_mode(SaturationMode::Scale);
            let d = Virtual::new(a * m, b * m, c * m);
            let dv = d.to_vector();
            prop_assume!(dv.norm_squared() > 1e-6);
            let out = alloc.allocate(d);
            let v = out.delivered.to_vector();
            let lambda = v.dot(&dv) / dv.norm_squared();
            prop_assert!(lambda > 0.0 && lambda <= 1.0 + TOL, "lambda {}", lambda);
            let resid = v - dv * lambda;
            prop_assert!(resid.iter().all(|x| fabs(*x) <= TOL * (1.0 + m)), "{:?}", resid);
            if out.saturated {
                let peak = out.fins.iter().fold(0.0f64, |acc, f| acc.max(fabs(*f)));
                prop_assert!(close(peak, m, TOL));
            }
        }

        #[test]
        fn priority_serves_axes_in_order(
            m in 0.05f64..1.0,
            a in -5.0f64..5.0, b in -5.0f64..5.0, c in -5.0f64..5.0,
            perm in 0usize..6,
        ) {
            const PERMS: [[Axis; 3]; 6] = [
                [Axis::Rudder, Axis::Stern, Axis::Roll],
                [Axis::Rudder, Axis::Roll, Axis::Stern],
                [Axis::Stern, Axis::Rudder, Axis::Roll],
                [Axis::Stern, Axis::Roll, Axis::Rudder],
                [Axis::Roll, Axis::Rudder, Axis::Stern],
                [Axis::Roll, Axis::Stern, Axis::Rudder],
            ];
            let order = PERMS[perm];
            let alloc = Allocator::x_rudder(m).expect("valid").with_priority(order);
            let d = Virtual::new(a * m, b * m, c * m);
            let dv = d.to_vector();
            let out = alloc.allocate(d);
            check_invariants(&alloc, d, &out);
            let v = out.delivered.to_vector();
            // Each axis gets a fraction α ∈ [0, 1] of its demand, same sign.
            for k in 0..3 {
                prop_assert!(fabs(v[k]) <= fabs(dv[k]) + TOL);
                prop_assert!(v[k] * dv[k] >= -TOL);
            }
            // X-rudder: one axis alone needs |d_k| ≤ δ_max, so the first axis
            // gets min(|d_k|, δ_max).
            let first = order[0].index();
            let want = fabs(dv[first]).min(m);
            prop_assert!(close(fabs(v[first]), want, TOL), "{:?} {:?}", out, order);
        }
    }
}
