//! Model feedforward: the plane state and the virtual deflection that go with a shaped
//! reference, from the linearised plane models, so that a law follows a moving reference
//! without first building up the error that would command the deflection (Fossen 2021,
//! §15.2, reference feedforward; here on the linear planes the laws are designed on).
//!
//! In deviation from trim, with the plane models ẋ = A x + B δ:
//!
//! - horizontal [v, r, ψ]: given the shaped yaw rate r_d and its rate ṙ_d, the sway v_d and
//!   the rudder δ_d with v̇ = 0 and ṙ = ṙ_d (rows 0 and 1 of A; ψ does not enter them);
//! - vertical [w, q, θ, ζ]: given the shaped depth rate ζ̇_d and pitch rate q_d (q̇_d taken as
//!   0: the shaped pitch changes slowly), the heave w_d, the pitch θ_d and the stern plane
//!   δ_d with ẇ = 0, q̇ = 0 and ζ̇ = ζ̇_d (rows 0, 1 and 3): the pitch and angle of attack of
//!   a steady dive, and the plane that holds them against the restoring moment. q_d is the
//!   rate of that pitch, dθ_d/dζ̇ · ζ̈_d, so that it is the derivative of the θ_d given.
//!
//! Both are linear maps computed once ([`Feedforward::from_planes`]). The linear model is
//! the slope at the trim: a vehicle with quadratic damping needs more deflection for a fast
//! turn or dive than it says (REMUS 100's linear set, several times more at 70 % rudder). A
//! quadratic term in the rate, r|r| (ζ̇|ζ̇|), fitted so that the map also passes through a
//! steady manoeuvre of the vehicle itself ([`Feedforward::with_steady_turn`],
//! [`Feedforward::with_steady_dive`]; e.g. its open-loop turn at 70 % rudder), keeps the
//! slope at the origin and is exact at that rate. A step is two small matrix-vector products.
//! Pure, no allocation.

use nalgebra::{Matrix2, Matrix3, Matrix4, Vector2, Vector3, Vector4};

use crate::guidance::shaping::Shaped;

/// The feedforward maps of both planes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feedforward {
    /// [w_d, θ_d, δs_d] = `vertical` · [ζ̇_d, q_d, q̇_d] + `vertical_quadratic` ζ̇_d|ζ̇_d|.
    pub vertical: Matrix3<f64>,
    /// The quadratic term of the vertical map (0 from the linear model alone).
    pub vertical_quadratic: Vector3<f64>,
    /// [v_d, δr_d] = `horizontal` · [r_d, ṙ_d] + `horizontal_quadratic` r_d|r_d|.
    pub horizontal: Matrix2<f64>,
    /// The quadratic term of the horizontal map (0 from the linear model alone).
    pub horizontal_quadratic: Vector2<f64>,
}

/// A plane's state reference and deflection (deviation from trim; the output component of
/// the state is 0, the laws take the output reference on its own).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneFeedforward<const N: usize> {
    /// The plane state that goes with the reference.
    pub state: nalgebra::SVector<f64, N>,
    /// The virtual deflection that holds it on the vehicle, rad (the fitted map).
    pub input: f64,
    /// The deflection that holds it on the linear plane, rad (the linear map alone): what a
    /// law's internal linear model (L1's predictor, MRAC's reference model) is to be told,
    /// so that the difference, which only makes up for the vehicle's nonlinearity, is not
    /// learnt as a disturbance.
    pub model_input: f64,
}

impl<const N: usize> PlaneFeedforward<N> {
    /// No feedforward.
    pub fn zero() -> Self {
        PlaneFeedforward {
            state: nalgebra::SVector::zeros(),
            input: 0.0,
            model_input: 0.0,
        }
    }

    /// What a law with gain `k` (tracking the state component `output` through its own
    /// reference path) adds to its command, `K x_d + δ_d` with x_d's output component left
    /// out, and what its internal linear model is to be told, `K x_d + δ_d` of the linear
    /// plane: (command, model). Not finite if the feedforward or the gain is not.
    pub fn law_inputs(&self, k: &nalgebra::SVector<f64, N>, output: usize) -> (f64, f64) {
        let mut xd = self.state;
        if output < N {
            xd[output] = 0.0;
        }
        let kxd = k.dot(&xd);
        (kxd + self.input, kxd + self.model_input)
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.state.iter().all(|v| v.is_finite())
            && self.input.is_finite()
            && self.model_input.is_finite()
    }
}

impl Feedforward {
    /// The maps of the vertical plane (A 4×4, B 4×1, state [w, q, θ, ζ]) and the horizontal
    /// plane (A 3×3, B 3×1, state [v, r, ψ]); `None` if either system is singular or a map
    /// is not finite (a plane whose deflection cannot hold a steady turn or dive).
    pub fn from_planes(
        av: &Matrix4<f64>,
        bv: &Vector4<f64>,
        ah: &Matrix3<f64>,
        bh: &Vector3<f64>,
    ) -> Option<Self> {
        // Unknowns [w, θ, δ]: rows ẇ = 0, q̇ = q̇_d, ζ̇ = ζ̇_d.
        let sv = Matrix3::new(
            av[(0, 0)],
            av[(0, 2)],
            bv[0],
            av[(1, 0)],
            av[(1, 2)],
            bv[1],
            av[(3, 0)],
            av[(3, 2)],
            bv[3],
        );
        // Right-hand sides as a map of [ζ̇_d, q_d, q̇_d].
        let rv = Matrix3::new(
            0.0,
            -av[(0, 1)],
            0.0,
            0.0,
            -av[(1, 1)],
            1.0,
            1.0,
            -av[(3, 1)],
            0.0,
        );
        let vertical = sv.try_inverse()? * rv;
        // Unknowns [v, δ]: rows v̇ = 0, ṙ = ṙ_d.
        let sh = Matrix2::new(ah[(0, 0)], bh[0], ah[(1, 0)], bh[1]);
        let rh = Matrix2::new(-ah[(0, 1)], 0.0, -ah[(1, 1)], 1.0);
        let horizontal = sh.try_inverse()? * rh;
        let finite = vertical
            .iter()
            .chain(horizontal.iter())
            .all(|v| v.is_finite());
        finite.then_some(Feedforward {
            vertical,
            vertical_quadratic: Vector3::zeros(),
            horizontal,
            horizontal_quadratic: Vector2::zeros(),
        })
    }

    /// Fit the horizontal map's quadratic term through a steady turn of the vehicle: yaw rate
    /// `rate` (rad/s) with sway `sway` (m/s) and rudder `rudder` (rad), deviations from trim.
    /// Unchanged if the turn is not usable (not finite, or a rate below 1e-6 rad/s).
    pub fn with_steady_turn(mut self, rate: f64, sway: f64, rudder: f64) -> Self {
        let lin = self.horizontal.column(0) * rate;
        let k = rate * rate.abs();
        let q = (Vector2::new(sway, rudder) - lin) / k;
        if rate.abs() > 1e-6 && q.iter().all(|v| v.is_finite()) {
            self.horizontal_quadratic = q;
        }
        self
    }

    /// Fit the vertical map's quadratic term through a steady dive of the vehicle: depth
    /// rate `rate` (m/s) with heave `heave` (m/s), pitch `pitch` (rad) and stern plane
    /// `stern` (rad), deviations from trim. Unchanged if the dive is not usable.
    pub fn with_steady_dive(mut self, rate: f64, heave: f64, pitch: f64, stern: f64) -> Self {
        let lin = self.vertical.column(0) * rate;
        let k = rate * rate.abs();
        let q = (Vector3::new(heave, pitch, stern) - lin) / k;
        if rate.abs() > 1e-6 && q.iter().all(|v| v.is_finite()) {
            self.vertical_quadratic = q;
        }
        self
    }

    /// The vertical plane's state [w_d, q_d, θ_d, 0] and δs_d for a shaped reference (q_d
    /// from its depth acceleration; its `pitch_rad`, `pitch_rate_radps` are not used).
    pub fn vertical(&self, s: &Shaped) -> PlaneFeedforward<4> {
        let z = s.depth_rate_mps;
        // The rate of θ_d(ζ̇) along the shaped depth acceleration.
        let slope = self.vertical[(1, 0)] + 2.0 * self.vertical_quadratic[1] * z.abs();
        let q = slope * s.depth_accel_mps2;
        let lin = self.vertical * Vector3::new(z, q, 0.0);
        let y = lin + self.vertical_quadratic * (z * z.abs());
        PlaneFeedforward {
            state: Vector4::new(y[0], q, y[1], 0.0),
            input: y[2],
            model_input: lin[2],
        }
    }

    /// The horizontal plane's state [v_d, r_d, 0] and δr_d for a shaped reference.
    pub fn horizontal(&self, s: &Shaped) -> PlaneFeedforward<3> {
        let r = s.heading_rate_radps;
        let lin = self.horizontal * Vector2::new(r, s.heading_accel_radps2);
        let y = lin + self.horizontal_quadratic * (r * r.abs());
        PlaneFeedforward {
            state: Vector3::new(y[0], s.heading_rate_radps, 0.0),
            input: y[1],
            model_input: lin[1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // A plane model with couplings in every entry the maps use (numbers of the paper
    // vehicle's order, not its values).
    fn planes() -> (Matrix4<f64>, Vector4<f64>, Matrix3<f64>, Vector3<f64>) {
        let av = Matrix4::new(
            -0.9, 1.4, 0.05, 0.0, //
            0.6, -1.1, -0.45, 0.0, //
            0.0, 1.0, 0.0, 0.0, //
            1.0, 0.0, -1.5, 0.0,
        );
        let bv = Vector4::new(-0.3, -1.2, 0.0, 0.0);
        let ah = Matrix3::new(
            -1.0, -1.3, 0.0, //
            -0.5, -1.2, 0.0, //
            0.0, 1.0, 0.0,
        );
        let bh = Vector3::new(0.35, -0.9, 0.0);
        (av, bv, ah, bh)
    }

    #[test]
    fn the_reference_state_and_deflection_satisfy_the_plane_model() {
        let (av, bv, ah, bh) = planes();
        let ff = Feedforward::from_planes(&av, &bv, &ah, &bh).expect("regular");
        let s = Shaped {
            depth_rate_mps: 0.3,
            depth_accel_mps2: 0.05,
            heading_rate_radps: 0.2,
            heading_accel_radps2: 0.1,
            ..Shaped::default()
        };
        // Horizontal: A x + B δ has v̇ = 0 and ṙ = ṙ_d (and ψ̇ = r_d by the kinematics row).
        let h = ff.horizontal(&s);
        let dh = ah * h.state + bh * h.input;
        // Rounding only (measured 0 to 3e-17).
        assert!(dh[0].abs() < 1e-15, "{dh}");
        assert!((dh[1] - 0.1).abs() < 1e-15, "{dh}");
        assert!((dh[2] - 0.2).abs() < 1e-15, "{dh}");
        // Vertical: ẇ = 0, q̇ = 0 (q̇_d is taken as 0), ζ̇ = ζ̇_d.
        let v = ff.vertical(&s);
        let dv = av * v.state + bv * v.input;
        assert!(dv[0].abs() < 1e-15, "{dv}");
        assert!(dv[1].abs() < 1e-15, "{dv}");
        assert!((dv[3] - 0.3).abs() < 1e-15, "{dv}");
        // q_d is dθ_d/dζ̇ · ζ̈_d of the linear map (its quadratic term is 0 here).
        assert_eq!(v.state[1], ff.vertical[(1, 0)] * 0.05);
        // At rest, nothing.
        let z = ff.vertical(&Shaped::default());
        assert_eq!(z, PlaneFeedforward::zero());
        assert_eq!(ff.horizontal(&Shaped::default()).input, 0.0);
    }

    #[test]
    fn the_fitted_map_keeps_the_slope_and_passes_through_the_steady_manoeuvre() {
        let (av, bv, ah, bh) = planes();
        let lin = Feedforward::from_planes(&av, &bv, &ah, &bh).expect("regular");
        // A turn of -0.2 rad/s that takes 3x the linear rudder and half its sway.
        let at = |r: f64| Shaped {
            heading_rate_radps: r,
            ..Shaped::default()
        };
        let l = lin.horizontal(&at(-0.2));
        let ff = lin.with_steady_turn(-0.2, 0.5 * l.state[0], 3.0 * l.input);
        let f = ff.horizontal(&at(-0.2));
        // Rounding only (measured below 1e-16).
        assert!(
            (f.input - 3.0 * l.input).abs() < 1e-15,
            "{} {}",
            f.input,
            l.input
        );
        assert!((f.state[0] - 0.5 * l.state[0]).abs() < 1e-15);
        // The slope at the origin is the linear model's: at 1e-4 of the rate the maps
        // differ by the quadratic term only, (1e-4)² of the fitted difference at the full
        // rate (2 |l|): 2e-8 |l|, measured to rounding.
        let (a, b) = (ff.horizontal(&at(-2e-5)), lin.horizontal(&at(-2e-5)));
        let d = (a.input - b.input).abs();
        let want = 1e-8 * (2.0 * l.input.abs());
        assert!((d - want).abs() <= 1e-3 * want, "{d} {want}");
        // Odd in the rate: the mirrored turn takes the mirrored rudder.
        assert!((ff.horizontal(&at(0.2)).input + f.input).abs() < 1e-15);
        // The linear model is told the linear map's deflection.
        assert_eq!(f.model_input, l.input);
        assert_eq!(l.model_input, l.input);
        // A dive through (0.3 m/s, w 0.01, θ −0.15, δ 0.2).
        let dz = Shaped {
            depth_rate_mps: 0.3,
            ..Shaped::default()
        };
        let fd = lin.with_steady_dive(0.3, 0.01, -0.15, 0.2).vertical(&dz);
        assert!((fd.state[0] - 0.01).abs() < 1e-15);
        assert!((fd.state[2] + 0.15).abs() < 1e-15);
        assert!((fd.input - 0.2).abs() < 1e-15);
        // Unusable manoeuvres leave the map as it was.
        assert_eq!(lin.with_steady_turn(0.0, 1.0, 1.0), lin);
        assert_eq!(lin.with_steady_dive(f64::NAN, 1.0, 1.0, 1.0), lin);
    }

    #[test]
    fn a_plane_whose_deflection_has_no_effect_has_no_feedforward() {
        let (av, _, ah, bh) = planes();
        assert!(Feedforward::from_planes(&av, &Vector4::zeros(), &ah, &bh).is_none());
        let (av, bv, ah, _) = planes();
        assert!(Feedforward::from_planes(&av, &bv, &ah, &Vector3::zeros()).is_none());
    }
}
