//! [`Method::Redistributed`](super::Method::Redistributed) (and the redistribution step of
//! the failure-aware method): when the unconstrained solution passes a fin's bounds, that
//! fin is clamped there and the rest of the demand is re-solved with the remaining free fins
//! (the weighted inverse of `weighted.rs` over them), repeated until the solution is within
//! the bounds or no more fins pass (at most one round per fin). The result is accepted only
//! if it reproduces the demand exactly (`|T_eff δ − d| ≤ 10⁻⁹ (1 + max|d|)`); otherwise the
//! caller falls back to the saturation rule (`docs/allocation.md`). This is the classic
//! redistributed pseudo-inverse of control allocation (see e.g. Durham, Bordignon & Beck,
//! *Aircraft Control Allocation*, Wiley 2017).

use nalgebra::{SMatrix, SVector};

use super::pseudo_inverse::{solve, within};
use super::weighted::restricted_pinv;
use super::{fabs, N_FINS};

/// The exact redistributed solution for the demand `dv`, starting from the unconstrained
/// solution `raw` with the allocator's fixed fins `fixed`, or `None` when the demand is not
/// attainable within `[lo, hi]` this way.
pub(super) fn redistribute(
    t_eff: &SMatrix<f64, 3, 4>,
    weights: &[f64; N_FINS],
    dv: &SVector<f64, 3>,
    raw: SVector<f64, N_FINS>,
    mut fixed: [Option<f64>; N_FINS],
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
) -> Option<SVector<f64, N_FINS>> {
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
        let p = restricted_pinv(t_eff, &free, weights);
        x = solve(t_eff, dv, &fixed, &p).2;
        // Exact only if the free fins still span the residual.
        if within(&x, &fixed, lo, hi)
            && (t_eff * x - dv)
                .iter()
                .all(|e| fabs(*e) <= 1e-9 * (1.0 + dv.amax()))
        {
            return Some(x);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::*;

    #[test]
    fn saturated_fin_is_clamped_and_the_others_take_the_rest() {
        // T⁺ d = [0.5, 0.1, 0.1, -0.3]: fin 1 passes 0.4, the other three can make up for it.
        let m = 0.4;
        let d = Virtual::new(0.1, 0.2, 0.2);
        let a = Allocator::x_rudder(m)
            .expect("valid")
            .with_method(Method::Redistributed);
        let out = a.allocate(d);
        assert!(out.saturated);
        assert!(close(out.fins[0], m, TOL), "{:?}", out.fins);
        assert_virtual_close(out.delivered, d, 1e-9);
        check_invariants(&a, d, &out);
        // The plain pseudo-inverse cannot deliver it, nor the failure-aware method on the
        // healthy tail, which is the pseudo-inverse until a fin fails.
        let a = Allocator::x_rudder(m).expect("valid");
        assert!(!close(
            a.allocate(d).undelivered.to_vector().amax(),
            0.0,
            1e-9
        ));
        let fa = a.with_method(Method::FailureAware);
        assert_eq!(fa.allocate(d), a.allocate(d));
        // With fin 4 known floating it re-solves with fins 1–3.
        let mut fa = fa;
        fa.set_health([
            FinHealth::Healthy,
            FinHealth::Healthy,
            FinHealth::Healthy,
            FinHealth::Floating,
        ]);
        let d = Virtual::new(0.05, 0.05, 0.0);
        let out = fa.allocate(d);
        assert!(!out.saturated && out.fins[3] == 0.0, "{out:?}");
        assert_virtual_close(out.delivered, d, TOL);
    }

    #[test]
    fn unattainable_demand_falls_back_to_the_saturation_rule() {
        let m = 0.4;
        let d = Virtual::new(0.8 * m, 0.8 * m, 0.0);
        let plain = Allocator::x_rudder(m).expect("valid");
        let redistributed = plain.with_method(Method::Redistributed);
        assert_eq!(redistributed.allocate(d), plain.allocate(d));
    }
}
