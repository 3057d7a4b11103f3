//! [`Method::Weighted`](super::Method::Weighted): the weighted minimum-norm inverse
//!
//! ```text
//! δ = W⁻¹Tᵀ(TW⁻¹Tᵀ)⁻¹ d,        W = diag(w)
//! ```
//!
//! the `δ` of least `δᵀWδ` with `Tδ = d`, so a larger weight spares that fin. It is built over
//! the free fins only (the columns of fixed fins zeroed), which makes it also the working
//! inverse of the redistributing methods. When the free fins no longer span the three axes
//! (two or more fixed), the damped least-squares inverse `W⁻¹T_Fᵀ(T_F W⁻¹ T_Fᵀ + λI)⁻¹`,
//! `λ = 10⁻⁶ tr(T_F W⁻¹ T_Fᵀ)`, gives the best effort instead.

use nalgebra::SMatrix;

use super::{Allocator, N_FINS};

impl Allocator {
    /// Returns the allocator with fin weights `w` (positive; larger = used less) for
    /// [`Method::Weighted`](super::Method::Weighted) and the redistributing methods. Invalid
    /// weights are ignored.
    pub fn with_weights(mut self, w: [f64; N_FINS]) -> Self {
        if w.iter().all(|x| x.is_finite() && *x > 0.0) {
            self.weights = w;
            self.reconfigure();
        }
        self
    }
}

/// `W⁻¹ T_Fᵀ (T_F W⁻¹ T_Fᵀ)⁻¹` over the free fins F (columns of the others zeroed). When the
/// free fins do not span the three axes (two or more failed), a damped least-squares inverse
/// `W⁻¹T_Fᵀ(T_F W⁻¹ T_Fᵀ + λI)⁻¹` gives the best effort instead.
pub(super) fn restricted_pinv(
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

/// The plane columns of the failure-aware saturation rule: the rudder and stern columns are
/// the weighted minimum-norm solution of the two plane rows of `t` alone over the free fins,
/// `W⁻¹T₂ᵀ(T₂W⁻¹T₂ᵀ)⁻¹` (roll left to fall where it may); the roll column is `p`'s. When
/// the free fins do not span the two planes, `p` itself.
pub(super) fn planes_pinv(
    t: &SMatrix<f64, 3, 4>,
    free: &[bool; N_FINS],
    w: &[f64; N_FINS],
    p: &SMatrix<f64, 4, 3>,
) -> SMatrix<f64, 4, 3> {
    let mut t2 = SMatrix::<f64, 2, 4>::zeros();
    let mut winv = SMatrix::<f64, 4, 4>::zeros();
    for j in 0..N_FINS {
        if free[j] && w[j] > 0.0 && w[j].is_finite() {
            winv[(j, j)] = 1.0 / w[j];
            t2[(0, j)] = t[(0, j)];
            t2[(1, j)] = t[(1, j)];
        }
    }
    let a = winv * t2.transpose();
    let g = t2 * a;
    let diag = g[(0, 0)] * g[(1, 1)];
    let det = g.determinant();
    let mut out = *p;
    if diag > 0.0 && det.is_finite() && det / diag >= 1e-9 {
        if let Some(gi) = g.try_inverse() {
            let q = a * gi;
            if q.iter().all(|x| x.is_finite()) {
                out.set_column(0, &q.column(0));
                out.set_column(1, &q.column(1));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::*;
    use super::{planes_pinv, restricted_pinv};

    #[test]
    fn unit_weights_over_all_fins_give_the_pseudo_inverse() {
        let t = x_rudder_t();
        let p = restricted_pinv(&t, &[true; N_FINS], &[1.0; N_FINS]);
        let diff = p - t.transpose() * 4.0;
        assert!(diff.iter().all(|x| fabs(*x) <= TOL), "{diff}");
    }

    #[test]
    fn fixed_fins_get_no_share() {
        let t = x_rudder_t();
        // Any three fins span the three axes: still an exact right inverse.
        let p = restricted_pinv(&t, &[true, true, false, true], &[1.0, 2.0, 1.0, 3.0]);
        assert!(p.row(2).iter().all(|x| *x == 0.0));
        let id = t * p - SMatrix::<f64, 3, 3>::identity();
        assert!(id.iter().all(|x| fabs(*x) <= TOL), "{id}");
        // Two fins cannot: the damped inverse is finite and uses only the free fins.
        let p = restricted_pinv(&t, &[true, false, false, true], &[1.0; N_FINS]);
        assert!(p.iter().all(|x| x.is_finite()));
        assert!(p.row(1).iter().chain(p.row(2).iter()).all(|x| *x == 0.0));
    }

    #[test]
    fn plane_columns_leave_roll_free() {
        let t = cruciform_t();
        // Fin 1 (a stern fin) lost: the stern plane comes from fin 3 alone, δs = ½ δ3, so a
        // unit stern demand is δ3 = 2, and the rudder from fins 2 and 4 equally (δr = ½(δ2 +
        // δ4): 1 each), whatever roll they make; the roll column stays the exact inverse's.
        let free = [false, true, true, true];
        let p = restricted_pinv(&t, &free, &[1.0; N_FINS]);
        let q = planes_pinv(&t, &free, &[1.0; N_FINS], &p);
        let expect = [[0.0, 0.0], [1.0, 0.0], [0.0, 2.0], [1.0, 0.0]];
        for (i, row) in expect.iter().enumerate() {
            for (k, e) in row.iter().enumerate() {
                assert!(close(q[(i, k)], *e, TOL), "{q}");
            }
        }
        assert_eq!(q.column(2), p.column(2));
        let planes = (t * q).fixed_view::<2, 2>(0, 0).into_owned();
        assert!((planes - nalgebra::Matrix2::identity())
            .iter()
            .all(|x| fabs(*x) <= TOL));
        // Both rudder fins gone: no rudder, the exact (damped) inverse is kept.
        let free = [true, false, true, false];
        let p = restricted_pinv(&t, &free, &[1.0; N_FINS]);
        assert_eq!(planes_pinv(&t, &free, &[1.0; N_FINS], &p), p);
    }

    #[test]
    fn invalid_weights_are_ignored() {
        let a = Allocator::x_rudder(0.4)
            .expect("valid")
            .with_method(Method::Weighted);
        for w in [
            [1.0, 0.0, 1.0, 1.0],
            [1.0, -1.0, 1.0, 1.0],
            [f64::NAN, 1.0, 1.0, 1.0],
        ] {
            assert_eq!(a.with_weights(w), a);
        }
    }
}
