//! [`SaturationMode::Priority`](super::SaturationMode::Priority): axis-by-axis allocation
//! under saturation. Starting from the fixed fins, for each [`Axis`] in the priority order
//! add the largest fraction `α_k ∈ [0, 1]` of that axis' share `P e_k r_k` that keeps every
//! fin within its bounds; since `T P = I`, axis `k` then gets `α_k r_k` and nothing on the
//! others. The first axis gets as much as it can alone, later axes what is left (the default
//! order is depth, roll, heading).

use nalgebra::{SMatrix, SVector};

use super::saturation::max_step;
use super::{fabs, Allocator, N_FINS};

/// One of the three virtual axes (rows of `T`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Axis {
    /// Virtual rudder `δr` (heading), row 0 of `T`.
    #[cfg_attr(feature = "serde", serde(alias = "heading"))]
    Rudder,
    /// Virtual stern plane `δs` (depth), row 1 of `T`.
    #[cfg_attr(feature = "serde", serde(alias = "depth"))]
    Stern,
    /// Roll `δp`, row 2 of `T`.
    Roll,
}

impl Axis {
    /// Row index of this axis in `T` (column index in `T⁺`).
    pub(super) fn index(self) -> usize {
        match self {
            Axis::Rudder => 0,
            Axis::Stern => 1,
            Axis::Roll => 2,
        }
    }
}

/// Default priority order: depth first, then roll, then heading.
pub(super) const DEFAULT_PRIORITY: [Axis; 3] = [Axis::Stern, Axis::Roll, Axis::Rudder];

impl Allocator {
    /// Returns the allocator with priority order `order` (first entry served
    /// first) for [`SaturationMode::Priority`](super::SaturationMode::Priority).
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

    /// Current priority order (first entry served first) for
    /// [`SaturationMode::Priority`](super::SaturationMode::Priority).
    pub fn priority(&self) -> [Axis; 3] {
        self.priority
    }
}

/// How far axis `k` alone can go towards its demand `dk` from `from`: the unit-demand column
/// `w = sign(dk) P e_k` and the largest amount `β ∈ (0, |dk|]` along it that keeps every fin
/// within its bounds; `None` for no demand, a non-finite one, or no room.
pub(super) fn axis_reach(
    k: usize,
    dk: f64,
    p: &SMatrix<f64, 4, 3>,
    from: &SVector<f64, N_FINS>,
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
) -> Option<(SVector<f64, N_FINS>, f64)> {
    if dk == 0.0 || !dk.is_finite() {
        return None;
    }
    let sign = if dk > 0.0 { 1.0 } else { -1.0 };
    let w: SVector<f64, N_FINS> = p.column(k) * sign;
    let beta = max_step(&w, from, lo, hi, fabs(dk));
    (beta.is_finite() && beta > 0.0).then_some((w, beta))
}

/// Axis-by-axis priority allocation (see
/// [`SaturationMode::Priority`](super::SaturationMode::Priority)) of the residual demand `r`
/// over the free fins, starting from `base` (the fixed fins), serving the axes in `order`.
///
/// Works with the amount `β = α_k |r_k| ∈ [0, |r_k|]` along the unit-demand column
/// `w = sign(r_k) P e_k`, so that no product `P e_k r_k` can overflow.
pub(super) fn prioritize(
    order: [Axis; 3],
    r: &SVector<f64, 3>,
    base: &SVector<f64, N_FINS>,
    p: &SMatrix<f64, 4, 3>,
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
) -> SVector<f64, N_FINS> {
    let mut fins = *base;
    for axis in order {
        let Some((w, beta)) = axis_reach(axis.index(), r[axis.index()], p, &fins, lo, hi) else {
            continue;
        };
        fins += w * beta;
        for i in 0..N_FINS {
            fins[i] = fins[i].clamp(lo[i], hi[i]);
        }
    }
    fins
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::*;
    use proptest::prelude::*;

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
    fn invalid_priority_is_ignored() {
        let a = Allocator::x_rudder(0.3).expect("valid");
        let b = a.with_priority([Axis::Rudder, Axis::Rudder, Axis::Roll]);
        assert_eq!(b.priority(), [Axis::Stern, Axis::Roll, Axis::Rudder]);
        let c = a
            .with_priority([Axis::Roll, Axis::Rudder, Axis::Stern])
            .with_priority([Axis::Stern, Axis::Stern, Axis::Stern]);
        assert_eq!(c.priority(), [Axis::Roll, Axis::Rudder, Axis::Stern]);
    }

    proptest! {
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
