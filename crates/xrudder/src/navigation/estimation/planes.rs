//! The plane models as the filters see them. The vertical filter runs the vertical plane
//! model `[w, q, θ, ζ]` as it is; the horizontal one appends the cross-current sway `c`
//! (a random walk seen only by the DVL) to `[v_r, r, ψ]`; the roll one appends a roll
//! angular-acceleration disturbance `d` (a random walk driving ṗ) to `[p, φ]` (the module
//! documentation of [`estimation`](super) says why). Also the checks of a plane model and
//! the trim values the filters' deviation states are taken about.

use nalgebra::DMatrix;

use super::EstimationError;
use crate::vehicle::linearise::PlaneModel;
use crate::vehicle::model::{IPSI, IZ};
use crate::vehicle::trim::Trim;

/// `(A, B)` of the horizontal model augmented with the cross-current sway `c` as a random walk
/// (it does not enter the dynamics, only the DVL reading): `[[A, 0], [0, 0]]`, `[B; 0]`.
pub(super) fn with_current_state(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut aa = DMatrix::zeros(n + 1, n + 1);
    aa.view_mut((0, 0), (n, n)).copy_from(a);
    let mut bb = DMatrix::zeros(n + 1, 1);
    bb.view_mut((0, 0), (n, 1)).copy_from(b);
    (aa, bb)
}

/// `(A, B)` of an n-state plane model whose first state is a rate, augmented with a
/// disturbance acceleration `d` on that rate (a random walk): `[[A, e₁], [0, 0]]`, `[B; 0]`.
pub(super) fn with_rate_disturbance(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut aa = DMatrix::zeros(n + 1, n + 1);
    aa.view_mut((0, 0), (n, n)).copy_from(a);
    aa[(0, n)] = 1.0;
    let mut bb = DMatrix::zeros(n + 1, 1);
    bb.view_mut((0, 0), (n, 1)).copy_from(b);
    (aa, bb)
}

/// Check a plane model's shape, layout and entries.
pub(super) fn check_model(
    m: &PlaneModel,
    plane: &'static str,
    indices: &[usize],
) -> Result<(), EstimationError> {
    let n = indices.len();
    let err = |reason: String| EstimationError::Model { plane, reason };
    if m.a.shape() != (n, n) || m.b.shape() != (n, 1) {
        return Err(err(format!(
            "expected A {n}×{n} and B {n}×1, got A {:?} and B {:?}",
            m.a.shape(),
            m.b.shape()
        )));
    }
    if m.indices != indices {
        return Err(err(format!(
            "expected the states at indices {indices:?} of the full state, got {:?}",
            m.indices
        )));
    }
    if !m.a.iter().chain(m.b.iter()).all(|v| v.is_finite()) {
        return Err(err("A or B has a non-finite entry".into()));
    }
    Ok(())
}

/// The trim value of full-state index `i` (depth and heading are absolute: 0).
pub(super) fn trim_value(trim: &Trim, i: usize) -> f64 {
    match i {
        IZ | IPSI => 0.0,
        0..=5 => trim.eta[i],
        6..=11 => trim.nu[i - 6],
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn augmentations_add_one_random_walk_state() {
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, 3.0, -4.0]);
        let b = DMatrix::from_row_slice(2, 1, &[5.0, 6.0]);
        let (ac, bc) = with_current_state(&a, &b);
        assert_eq!(
            ac,
            DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 0.0, 3.0, -4.0, 0.0, 0.0, 0.0, 0.0])
        );
        assert_eq!(bc, DMatrix::from_row_slice(3, 1, &[5.0, 6.0, 0.0]));
        let (ad, bd) = with_rate_disturbance(&a, &b);
        assert_eq!(
            ad,
            DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 1.0, 3.0, -4.0, 0.0, 0.0, 0.0, 0.0])
        );
        assert_eq!(bd, bc);
    }
}
