//! [`Method::PseudoInverse`](super::Method::PseudoInverse), the paper's eq. 23: `δ = T⁺ d`,
//! blind to fin failures, and the unconstrained solve every method starts from.
//!
//! With the fixed fins (stuck or floating, known to the failure-aware method) at their
//! angles `base`, the free fins take `P (d − T_eff base)`, `P` being the method's working
//! inverse (`T⁺` for the pseudo-inverse, the weighted inverse of `weighted.rs` otherwise).
//! When every free fin is then within its bounds that is the allocation; otherwise the
//! redistribution (`redistributed.rs`) or the saturation rule (`saturation.rs`,
//! `priority.rs`) takes over.

use nalgebra::{SMatrix, SVector};

use super::N_FINS;

/// Unconstrained solution over the free fins, around the fixed ones: `(base, r, base + P r)`
/// with `base` the fixed fins' angles (0 for the free fins) and `r = d − T_eff base`.
pub(super) fn solve(
    t_eff: &SMatrix<f64, 3, 4>,
    dv: &SVector<f64, 3>,
    fixed: &[Option<f64>; N_FINS],
    p: &SMatrix<f64, 4, 3>,
) -> (SVector<f64, N_FINS>, SVector<f64, 3>, SVector<f64, N_FINS>) {
    let mut base = SVector::<f64, N_FINS>::zeros();
    for i in 0..N_FINS {
        if let Some(a) = fixed[i] {
            base[i] = a;
        }
    }
    let residual = dv - t_eff * base;
    (base, residual, base + p * residual)
}

/// `true` iff every free fin of `x` is finite and within `[lo, hi]` (to 1e-12).
pub(super) fn within(
    x: &SVector<f64, N_FINS>,
    fixed: &[Option<f64>; N_FINS],
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
) -> bool {
    (0..N_FINS).all(|i| {
        fixed[i].is_some() || (x[i].is_finite() && x[i] >= lo[i] - 1e-12 && x[i] <= hi[i] + 1e-12)
    })
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::*;
    use proptest::prelude::*;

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
    }
}
