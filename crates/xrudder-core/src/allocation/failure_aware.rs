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

impl Allocator {
    /// What is left of each axis' authority with the fin health the allocator acts on, as
    /// fractions of the healthy tail's, `[rudder, stern, roll]`, each `(positive, negative)`
    /// direction: for axis k, the largest deflection of that axis alone that keeps every fin
    /// within ±δ_max, divided by the same with every fin healthy and the plain pseudo-inverse
    /// (`δ_max / max_i |T⁺ e_k|_i`). For the two planes, the other plane is held at zero and
    /// roll is left free, as the saturation rule does once a fin has failed (roll gives way
    /// first): the fixed fins' rudder and stern lift are cancelled by the free fins and the
    /// plane moved along the minimum-norm solution of the two plane rows. For roll, both
    /// planes are held and the fixed fins' lift cancelled on all three axes. Each is within
    /// [0, 1]; all are 1 when the method does not act on the health (every method but
    /// [`Method::FailureAware`](super::Method::FailureAware)) or every fin is healthy. A fin
    /// stuck at its limit leaves 0 in the directions it cannot be cancelled in.
    pub fn authority(&self) -> [(f64, f64); 3] {
        let nominal = self.fixed.iter().all(Option::is_none) && self.t_eff == self.t;
        if self.method != super::Method::FailureAware || nominal {
            return [(1.0, 1.0); 3];
        }
        let m = self.fin_max;
        let (lo, hi) = ([-m; N_FINS], [m; N_FINS]);
        let zero = nalgebra::SVector::<f64, 3>::zeros();
        // The fins that cancel the fixed fins' lift: on the planes only (roll free), and on
        // all three axes for the roll authority.
        let (base, mut r, _) =
            super::pseudo_inverse::solve(&self.t_eff, &zero, &self.fixed, &self.p_planes);
        r[super::Axis::Roll.index()] = 0.0;
        let planes0 = base + self.p_planes * r;
        let all0 = super::pseudo_inverse::solve(&self.t_eff, &zero, &self.fixed, &self.p).2;
        let mut out = [(1.0, 1.0); 3];
        for (k, o) in out.iter_mut().enumerate() {
            let (raw0, p) = if k == super::Axis::Roll.index() {
                (&all0, &self.p)
            } else {
                (&planes0, &self.p_planes)
            };
            // Without the fixed fins cancelled there is no reach.
            let cancelled = super::pseudo_inverse::within(raw0, &self.fixed, &lo, &hi);
            let healthy_col: nalgebra::SVector<f64, N_FINS> = self.t_pinv.column(k).into();
            let peak = healthy_col.amax();
            if peak.is_nan() || peak <= 0.0 {
                continue;
            }
            let healthy = m / peak;
            let col: nalgebra::SVector<f64, N_FINS> = p.column(k).into();
            let frac = |dir: &nalgebra::SVector<f64, N_FINS>| {
                let f = if cancelled {
                    super::saturation::max_step(dir, raw0, &lo, &hi, healthy) / healthy
                } else {
                    0.0
                };
                if f.is_finite() {
                    f.clamp(0.0, 1.0)
                } else {
                    0.0
                }
            };
            *o = (frac(&col), frac(&(-col)));
        }
        out
    }
}

/// The saturation rule of the failure-aware method once it knows of a failed fin: the
/// configured rule ([`SaturationMode`](super::SaturationMode)) on the depth and heading
/// demands alone (in the configured order, roll taken out of it) with roll left free, then
/// the rest of the roll demand with the room that is left. With a fin gone the tail can
/// seldom hold the roll trim (a propeller's torque) and both planes at once, and roll is the
/// one axis the hull restores by itself (the metacentric height, BG), while depth and heading
/// have no restoring: so roll gives way first. The planes are served along `pp`'s columns, the
/// weighted minimum-norm solution of the two plane rows alone (`weighted::planes_pinv`): they
/// do not hold roll at zero, which would spend fin travel on an axis that gives way anyway
/// and stop the planes short. The roll they leave (the demand less what the planes' fins
/// make, `t_eff`) is then served along `p`'s roll column, which moves no plane when three
/// fins are free. The healthy tail keeps the configured rule unchanged.
#[allow(clippy::too_many_arguments)]
pub(super) fn roll_last(
    mode: super::SaturationMode,
    order: [super::Axis; 3],
    r: &nalgebra::SVector<f64, 3>,
    base: &nalgebra::SVector<f64, N_FINS>,
    pp: &SMatrix<f64, 4, 3>,
    p: &SMatrix<f64, 4, 3>,
    t_eff: &SMatrix<f64, 3, 4>,
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
) -> nalgebra::SVector<f64, N_FINS> {
    use super::{Axis, SaturationMode};
    let mut planes_first = [Axis::Stern, Axis::Rudder, Axis::Roll];
    let mut n = 0;
    for a in order {
        if a != Axis::Roll {
            planes_first[n] = a;
            n += 1;
        }
    }
    planes_first[2] = Axis::Roll;
    let k = Axis::Roll.index();
    let mut planes = *r;
    planes[k] = 0.0;
    let from = match mode {
        SaturationMode::Scale => super::saturation::scale(&planes, base, pp, lo, hi),
        SaturationMode::Priority => {
            super::priority::prioritize(planes_first, &planes, base, pp, lo, hi)
        }
        SaturationMode::Balanced => {
            super::saturation::balanced(planes_first, &planes, base, pp, lo, hi)
        }
    };
    let mut roll = nalgebra::SVector::<f64, 3>::zeros();
    roll[k] = r[k] - (t_eff * (from - base))[k];
    super::priority::prioritize(planes_first, &roll, &from, p, lo, hi)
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
    fn authority_left_by_a_failed_fin() {
        let m = 0.4;
        let mut a = Allocator::x_rudder(m)
            .expect("valid")
            .with_method(Method::FailureAware);
        assert_eq!(a.authority(), [(1.0, 1.0); 3]);
        // Fin 1 stuck at 0.6 m: the free fins 2–4 cancel it at [−0.6 m, −0.6 m, 0.6 m] (hand
        // solution of the 3×3 minor). A unit deflection of one axis alone moves two free
        // fins by ±2 (rudder: fins 2 and 3 by +2; stern: 3 by +2, 4 by −2; roll: 2 by +2, 4
        // by −2), each from 0.6 m short of the limit on its way: (1 + 0.6) m / 2 = 0.8 m of
        // the healthy 1.0 m (δ_max / 1) in the positive direction, (1 − 0.6) m / 2 = 0.2 m in
        // the negative one.
        a.set_health([
            FinHealth::Stuck(0.6 * m),
            FinHealth::Healthy,
            FinHealth::Healthy,
            FinHealth::Healthy,
        ]);
        for (up, down) in a.authority() {
            assert!(close(up, 0.8, TOL) && close(down, 0.2, TOL), "{up} {down}");
        }
        // Floating (no lift, at 0): half either way.
        a.set_health([
            FinHealth::Floating,
            FinHealth::Healthy,
            FinHealth::Healthy,
            FinHealth::Healthy,
        ]);
        let (up, down) = a.authority()[1];
        assert!(close(up, 0.5, TOL) && close(down, 0.5, TOL), "{up} {down}");
        // Stuck at the limit: nothing left one way; a blind method keeps its full authority.
        a.set_health([
            FinHealth::Stuck(m),
            FinHealth::Healthy,
            FinHealth::Healthy,
            FinHealth::Healthy,
        ]);
        assert!(a.authority()[1].1.abs() < TOL);
        let b = a.with_method(Method::PseudoInverse);
        assert_eq!(b.authority(), [(1.0, 1.0); 3]);
    }

    #[test]
    fn with_a_fin_lost_roll_gives_way_to_the_planes() {
        // Cruciform, stern fin 1 floating: δs = ½ δ3, δr = ½ (δ2 + δ4), δp = ¼ (δ2 − δ3 − δ4).
        // Rudder 0.6 m and stern 0.45 m with no roll: δ3 = 0.9 m, and holding roll at zero
        // would need δ2 − δ4 = δ3, i.e. δ2 = 0.6 m + 0.45 m > m. With roll free the planes
        // take δ2 = δ4 = 0.6 m (roll −0.225 m), then roll gets what fin 2 has left: it moves
        // by +2 per unit roll (fin 4 by −2), 0.4 m of room, 0.2 m of roll: −0.025 m remains.
        let m = 0.4;
        let mut a = Allocator::new(cruciform_t(), m)
            .expect("valid")
            .with_method(Method::FailureAware);
        a.set_health([
            FinHealth::Floating,
            FinHealth::Healthy,
            FinHealth::Healthy,
            FinHealth::Healthy,
        ]);
        let d = Virtual::new(0.6 * m, 0.45 * m, 0.0);
        let out = a.allocate(d);
        assert!(out.saturated);
        check_invariants(&a, d, &out);
        assert_virtual_close(
            out.delivered,
            Virtual::new(0.6 * m, 0.45 * m, -0.025 * m),
            TOL,
        );
        let expect = [0.0, m, 0.9 * m, 0.2 * m];
        for (f, e) in out.fins.iter().zip(expect) {
            assert!(close(*f, e, TOL), "{:?}", out.fins);
        }
        // The stern authority with roll free: fin 3 alone (δs = ½ δ3), half of the healthy
        // tail's either way.
        let (up, down) = a.authority()[1];
        assert!(close(up, 0.5, TOL) && close(down, 0.5, TOL), "{up} {down}");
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
