//! Shared helpers of the allocation unit tests: tolerances, the X-rudder and cruciform
//! effectiveness matrices and the invariants every allocation must satisfy.

use nalgebra::SMatrix;

use super::{fabs, Allocation, Allocator, SaturationMode, Virtual};

/// Rounding tolerance (scaled by 1 + |value| where the values grow): the largest measured
/// error of the allocation tests, relative to 1 + |value|, is 1.8e-16.
pub(super) const TOL: f64 = 1e-15;

pub(super) fn close(a: f64, b: f64, tol: f64) -> bool {
    fabs(a - b) <= tol
}

pub(super) fn assert_virtual_close(a: Virtual, b: Virtual, tol: f64) {
    assert!(
        close(a.rudder, b.rudder, tol)
            && close(a.stern, b.stern, tol)
            && close(a.roll, b.roll, tol),
        "{a:?} != {b:?} (tol {tol})"
    );
}

pub(super) fn x_rudder_t() -> SMatrix<f64, 3, 4> {
    SMatrix::<f64, 3, 4>::new(
        1.0, 1.0, 1.0, 1.0, //
        1.0, -1.0, 1.0, -1.0, //
        1.0, 1.0, -1.0, -1.0,
    ) * 0.25
}

/// Cruciform tail: fins 1, 3 horizontal (stern planes), 2, 4 vertical (rudders).
pub(super) fn cruciform_t() -> SMatrix<f64, 3, 4> {
    SMatrix::<f64, 3, 4>::new(
        0.0, 0.5, 0.0, 0.5, //
        0.5, 0.0, 0.5, 0.0, //
        0.25, 0.25, -0.25, -0.25,
    )
}

pub(super) fn both_modes(a: Allocator) -> [Allocator; 2] {
    [
        a.with_mode(SaturationMode::Scale),
        a.with_mode(SaturationMode::Priority),
    ]
}

pub(super) fn check_invariants(a: &Allocator, demand: Virtual, out: &Allocation) {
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
