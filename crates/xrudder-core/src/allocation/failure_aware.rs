//! [`Method::FailureAware`](super::Method::FailureAware): the redistributed pseudo-inverse on
//! the tail as it is, from the fin health the allocator was told ([`Allocator::set_health`]).
//!
//! A stuck fin is fixed at its angle (its lift there is subtracted from the demand and the
//! rest re-solved with the other fins); a floating fin makes no lift (its column of `T` is
//! zeroed) and is fixed at 0; a degraded fin's column is scaled by its effectiveness factor
//! η, `T_eff = T diag(η)`, and a fin with `η ≤ 10⁻⁶` is treated as floating. Any three fins
//! of the X-rudder span the three axes, so one failed fin costs no attainable demand that
//! the other three can reach.

use nalgebra::SMatrix;

use super::{clamp_sym, Allocator, FinHealth, N_FINS};

impl Allocator {
    /// The fin health the allocator was told.
    pub fn health(&self) -> [FinHealth; N_FINS] {
        self.health
    }

    /// Tell the allocator the fins' health. Only
    /// [`Method::FailureAware`](super::Method::FailureAware) acts on it; the others keep
    /// allocating as if every fin were healthy (the paper's baseline).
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
}

/// The working effectiveness `T_eff`, the fixed fins (angle) and the free fins for the fin
/// health `health`.
pub(super) fn working_set(
    t: &SMatrix<f64, 3, 4>,
    health: &[FinHealth; N_FINS],
) -> (SMatrix<f64, 3, 4>, [Option<f64>; N_FINS], [bool; N_FINS]) {
    let mut t_eff = *t;
    let mut fixed = [None; N_FINS];
    let mut free = [true; N_FINS];
    for j in 0..N_FINS {
        match health[j] {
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
    (t_eff, fixed, free)
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::*;
    use super::working_set;

    #[test]
    fn health_maps_to_the_working_effectiveness() {
        let t = x_rudder_t();
        let health = [
            FinHealth::Stuck(0.1),
            FinHealth::Floating,
            FinHealth::Degraded(0.5),
            FinHealth::Degraded(0.0),
        ];
        let (t_eff, fixed, free) = working_set(&t, &health);
        assert_eq!(fixed, [Some(0.1), Some(0.0), None, Some(0.0)]);
        assert_eq!(free, [false, false, true, false]);
        assert_eq!(t_eff.column(0), t.column(0));
        assert!(t_eff.column(1).iter().all(|x| *x == 0.0));
        assert_eq!(t_eff.column(2), t.column(2) * 0.5);
        assert!(t_eff.column(3).iter().all(|x| *x == 0.0));
        let (t_eff, fixed, free) = working_set(&t, &[FinHealth::Healthy; N_FINS]);
        assert_eq!((t_eff, fixed, free), (t, [None; N_FINS], [true; N_FINS]));
    }

    #[test]
    fn set_health_sanitises_and_only_failure_aware_acts_on_it() {
        let m = 0.4;
        let mut a = Allocator::x_rudder(m)
            .expect("valid")
            .with_method(Method::FailureAware);
        a.set_health([
            FinHealth::Stuck(1.0),
            FinHealth::Stuck(f64::NAN),
            FinHealth::Degraded(2.0),
            FinHealth::Degraded(f64::INFINITY),
        ]);
        assert_eq!(
            a.health(),
            [
                FinHealth::Stuck(m),
                FinHealth::Floating,
                FinHealth::Degraded(1.0),
                FinHealth::Floating,
            ]
        );
        let mut b = Allocator::x_rudder(m)
            .expect("valid")
            .with_method(Method::Redistributed);
        b.set_health([FinHealth::Floating; N_FINS]);
        assert_eq!(b.working_effectiveness(), b.effectiveness());
    }

    #[test]
    fn stuck_fin_is_commanded_to_its_angle_and_the_others_compensate() {
        let mut a = Allocator::x_rudder(0.4)
            .expect("valid")
            .with_method(Method::FailureAware);
        a.set_health([
            FinHealth::Healthy,
            FinHealth::Stuck(0.2),
            FinHealth::Healthy,
            FinHealth::Healthy,
        ]);
        let d = Virtual::new(0.05, 0.05, 0.0);
        let out = a.allocate(d);
        assert_eq!(out.fins[1], 0.2);
        assert_virtual_close(out.delivered, d, TOL);
        assert_virtual_close(a.virtual_of(&out.fins), d, TOL);
    }
}
