//! The effectiveness matrix `T` (what each fin does to each virtual axis, `v = T δ`) and its
//! minimum-norm right inverse `T⁺ = Tᵀ(TTᵀ)⁻¹`, the paper's eq. 23, built once by
//! [`Allocator::new`].
//!
//! The inversion is guarded for numerical robustness: each row of `T` is normalised by its
//! largest absolute entry (`T = D T̂`, then `T⁺ = T̂⁺ D⁻¹`, exact for full row rank, so the
//! result does not depend on the units of the rows), full row rank is tested with the
//! Hadamard ratio `det(T̂T̂ᵀ) / Π(T̂T̂ᵀ)ᵢᵢ ∈ [0, 1]`, and the result must satisfy
//! `T T⁺ = I₃` to 1e-9. Also here: the X-rudder's `T` ([`Allocator::x_rudder`]) and the
//! working effectiveness `T diag(η)` the failure-aware method uses.

use nalgebra::{SMatrix, SVector};

use super::priority::DEFAULT_PRIORITY;
use super::{fabs, Allocator, FinHealth, Method, SaturationMode, Virtual, N_FINS};

/// Minimum accepted value of the row-normalised Gram determinant
/// `det(T̂ T̂ᵀ) / Π (T̂ T̂ᵀ)ᵢᵢ ∈ [0, 1]` (Hadamard ratio); below it `T` is
/// treated as numerically rank-deficient.
const RANK_TOL: f64 = 1e-9;

/// Maximum accepted entry of `|T T⁺ − I|` after the inversion.
const IDENTITY_TOL: f64 = 1e-9;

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
            p_planes: t_pinv,
        })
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

    /// Effectiveness matrix `T` (3x4), `v = T δ`.
    pub fn effectiveness(&self) -> &SMatrix<f64, 3, 4> {
        &self.t
    }

    /// Minimum-norm right inverse `T⁺ = Tᵀ(TTᵀ)⁻¹` (4x3), `T T⁺ = I₃`.
    pub fn pseudo_inverse(&self) -> &SMatrix<f64, 4, 3> {
        &self.t_pinv
    }

    /// The effectiveness matrix the allocator works with, `T diag(η)` for its known health.
    pub fn working_effectiveness(&self) -> &SMatrix<f64, 3, 4> {
        &self.t_eff
    }

    /// Virtual deflections produced by the fin deflections `fins`: `v = T δ`.
    pub fn virtual_of(&self, fins: &[f64; N_FINS]) -> Virtual {
        let d = SVector::<f64, N_FINS>::from_column_slice(fins);
        Virtual::from_vector(&(self.t * d))
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::*;
    use nalgebra::SMatrix;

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
        let t = x_rudder_t();
        for skip in 0..N_FINS {
            let mut m = SMatrix::<f64, 3, 3>::zeros();
            for (c, j) in (0..N_FINS).filter(|&j| j != skip).enumerate() {
                m.set_column(c, &t.column(j));
            }
            // Each minor is 1/4³ times a ±1 matrix of determinant ±4 (without fin 4:
            // det [[1, 1, 1], [1, −1, 1], [1, 1, −1]] = 0 + 2 + 2 = 4), so ±4/64 = ±1/16.
            let det = fabs(m.determinant());
            assert!(
                close(det, 1.0 / 16.0, TOL),
                "minor without fin {skip}: {det}"
            );
        }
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
}
