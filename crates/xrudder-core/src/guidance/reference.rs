//! A third-order reference model with rate and acceleration limits (Fossen 2011, *Handbook
//! of Marine Craft Hydrodynamics and Motion Control*, §10.2.1: a first-order low-pass in
//! cascade with a mass–spring–damper), for a depth or a heading command:
//!
//! ```text
//! x⃛ = ω³ (r − x) − (2ζ + 1) ω² ẋ − (2ζ + 1) ω ẍ,      |ẋ| ≤ v_max,  |ẍ| ≤ a_max
//! ```
//!
//! Linear and unsaturated, the transfer function from r to x is
//! ω³ / ((s + ω)(s² + 2ζωs + ω²)): unit DC gain, no overshoot for ζ ≥ 1. For a heading the
//! error r − x is wrapped to (−π, π] (so a command exactly 180° away turns to positive,
//! i.e. to starboard) and the output is the continuous (unwrapped) reference.
//!
//! PX4 style: a pure step function, `dt` per call, no allocation. Each call integrates in
//! sub-steps of at most 0.02/ω (explicit Euler on the jerk; the limits applied in each
//! sub-step), so the result does not depend on the caller's period beyond the sampling of
//! the command.

use crate::autopilot::wrap_pi;

/// Largest ω·h of one integration sub-step.
const SUBSTEP_OMEGA_DT: f64 = 0.02;
/// Most sub-steps in one call (a call with a longer `dt` advances by at most this many).
const MAX_SUBSTEPS: usize = 1000;

/// The model's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceConfig {
    /// Natural frequency ω, rad/s (> 0).
    pub omega_radps: f64,
    /// Relative damping ζ (≥ 1 for no overshoot when unsaturated).
    pub zeta: f64,
    /// Largest |ẋ| (m/s for depth, rad/s for heading; > 0).
    pub rate_max: f64,
    /// Largest |ẍ| (> 0).
    pub accel_max: f64,
    /// Whether the quantity is an angle: the error is then wrapped to (−π, π].
    pub angle: bool,
}

/// The shaped reference at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// x (unwrapped for an angle).
    pub value: f64,
    /// ẋ.
    pub rate: f64,
    /// ẍ.
    pub accel: f64,
}

/// What the last call did with its inputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ReferenceStatus {
    /// The command was not finite: the previous command was kept.
    pub command_rejected: bool,
    /// `dt` was not finite or not positive: the reference did not move.
    pub dt_rejected: bool,
    /// The rate or the acceleration limit was active at the end of the call.
    pub limited: bool,
}

/// A third-order reference model (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceModel {
    config: ReferenceConfig,
    state: Reference,
    command: f64,
    status: ReferenceStatus,
    /// Rate limit factors up and down, acceleration limit factor.
    scale: (f64, f64, f64),
}

/// The smallest factor [`ReferenceModel::scale_limits`] takes: a reference that still moves
/// (a tenth of the configured rate) even when a stuck fin leaves an axis no authority in
/// one direction.
pub const SCALE_MIN: f64 = 0.1;

impl ReferenceModel {
    /// A model at rest at `x0`, commanded to `x0`. `None` if a parameter is not finite or
    /// not positive (ζ may be any finite value ≥ 0).
    pub fn new(config: ReferenceConfig, x0: f64) -> Option<Self> {
        let positive = |v: f64| v.is_finite() && v > 0.0;
        let ok = positive(config.omega_radps)
            && config.zeta.is_finite()
            && config.zeta >= 0.0
            && positive(config.rate_max)
            && positive(config.accel_max)
            && x0.is_finite();
        ok.then_some(ReferenceModel {
            config,
            state: Reference {
                value: x0,
                rate: 0.0,
                accel: 0.0,
            },
            command: x0,
            status: ReferenceStatus::default(),
            scale: (1.0, 1.0, 1.0),
        })
    }

    /// Back at rest at `x0` (ignored if not finite), commanded to `x0`.
    pub fn reset(&mut self, x0: f64) {
        if x0.is_finite() {
            self.state = Reference {
                value: x0,
                rate: 0.0,
                accel: 0.0,
            };
            self.command = x0;
        }
        self.status = ReferenceStatus::default();
    }

    /// The parameters.
    pub fn config(&self) -> &ReferenceConfig {
        &self.config
    }

    /// Scale the limits: the rate may reach `rate_max · up` upwards (increasing value) and
    /// `rate_max · down` downwards, the acceleration `accel_max · accel` either way (the
    /// state is kept; a rate beyond the new limit is brought back within it by the next
    /// [`ReferenceModel::update`]s, at the configured acceleration limit times the factor of
    /// the opposite direction, the one that slows it). Each factor is bounded to [`SCALE_MIN`, 1]; a non-finite
    /// one counts as 1. `(1, 1, 1)` restores the configuration's limits.
    pub fn scale_limits(&mut self, up: f64, down: f64, accel: f64) {
        let f = |x: f64| {
            if x.is_finite() {
                x.clamp(SCALE_MIN, 1.0)
            } else {
                1.0
            }
        };
        self.scale = (f(up), f(down), f(accel));
    }

    /// The scale factors of [`ReferenceModel::scale_limits`]: (up, down, acceleration).
    pub fn scale(&self) -> (f64, f64, f64) {
        self.scale
    }

    /// The reference now, without advancing it.
    pub fn reference(&self) -> Reference {
        self.state
    }

    /// What the last [`ReferenceModel::update`] did with its inputs.
    pub fn status(&self) -> ReferenceStatus {
        self.status
    }

    /// Advance by `dt` seconds towards `command` (held over the call) and return the
    /// reference at the end. A non-finite command keeps the previous one; a `dt` that is not
    /// finite and positive leaves the reference where it is; both are said in
    /// [`ReferenceModel::status`].
    pub fn update(&mut self, command: f64, dt: f64) -> Reference {
        let mut status = ReferenceStatus::default();
        if command.is_finite() {
            self.command = command;
        } else {
            status.command_rejected = true;
        }
        if !(dt.is_finite() && dt > 0.0) {
            status.dt_rejected = true;
            self.status = status;
            return self.state;
        }
        let c = self.config;
        let (r_up, r_down, a_max) = (
            c.rate_max * self.scale.0,
            c.rate_max * self.scale.1,
            c.accel_max * self.scale.2,
        );
        let w = c.omega_radps;
        let k = 2.0 * c.zeta + 1.0;
        let mut n = 1usize;
        while w * dt / (n as f64) > SUBSTEP_OMEGA_DT && n < MAX_SUBSTEPS {
            n += 1;
        }
        let h = dt / n as f64;
        let s = &mut self.state;
        for _ in 0..n {
            let mut e = self.command - s.value;
            if c.angle {
                e = wrap_pi(e);
            }
            let jerk = w * w * w * e - k * w * w * s.rate - k * w * s.accel;
            s.value += h * s.rate;
            if s.rate > r_up || s.rate < -r_down {
                // Beyond limits lowered since the last step (`scale_limits`): back within them
                // at the acceleration limit of the direction that slows it (slowing a rate
                // upwards takes the authority downwards), not at once: the reference never
                // asks for more deceleration than the shaping allows.
                s.rate = if s.rate > r_up {
                    (s.rate - h * c.accel_max * self.scale.1).max(r_up)
                } else {
                    (s.rate + h * c.accel_max * self.scale.0).min(-r_down)
                };
                s.accel = 0.0;
                continue;
            }
            s.rate = (s.rate + h * s.accel).clamp(-r_down, r_up);
            s.accel = (s.accel + h * jerk).clamp(-a_max, a_max);
            // At the rate limit the acceleration may not push further out.
            if (s.rate >= r_up && s.accel > 0.0) || (s.rate <= -r_down && s.accel < 0.0) {
                s.accel = 0.0;
            }
        }
        status.limited = s.rate >= r_up || s.rate <= -r_down || s.accel.abs() >= a_max;
        self.status = status;
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn config(angle: bool) -> ReferenceConfig {
        ReferenceConfig {
            omega_radps: 0.5,
            zeta: 1.0,
            rate_max: 0.2,
            accel_max: 0.1,
            angle,
        }
    }

    /// Run `m` towards `r` for `t` seconds at period `dt`; the largest |rate| and |accel|
    /// seen and the largest value.
    fn run(m: &mut ReferenceModel, r: f64, t: f64, dt: f64) -> (f64, f64, f64) {
        let (mut vmax, mut amax, mut xmax) = (0.0f64, 0.0f64, f64::NEG_INFINITY);
        let steps = (t / dt) as usize;
        for _ in 0..steps {
            let s = m.update(r, dt);
            vmax = vmax.max(s.rate.abs());
            amax = amax.max(s.accel.abs());
            xmax = xmax.max(s.value);
        }
        (vmax, amax, xmax)
    }

    #[test]
    fn scaled_limits_are_per_direction_and_restored() {
        let mut m = ReferenceModel::new(config(false), 0.0).expect("valid");
        m.scale_limits(0.5, 1.0, 0.25);
        assert_eq!(m.scale(), (0.5, 1.0, 0.25));
        // Up: the rate stops at 0.5 × 0.2, the acceleration at 0.25 × 0.1.
        let (v, a, _) = run(&mut m, 10.0, 60.0, 0.1);
        assert!((v - 0.1).abs() < 1e-12 && a <= 0.025 + 1e-12, "{v} {a}");
        // Down: the full 0.2.
        let (v, _, _) = run(&mut m, -10.0, 200.0, 0.1);
        assert!((v - 0.2).abs() < 1e-12, "{v}");
        // Bounded to [SCALE_MIN, 1]; a NaN counts as 1; (1, 1, 1) restores the limits.
        m.scale_limits(0.0, 2.0, f64::NAN);
        assert_eq!(m.scale(), (SCALE_MIN, 1.0, 1.0));
        m.scale_limits(1.0, 1.0, 1.0);
        let (v, _, _) = run(&mut m, 10.0, 200.0, 0.1);
        assert!((v - 0.2).abs() < 1e-12, "{v}");
    }

    #[test]
    fn a_rate_beyond_lowered_limits_comes_back_at_the_acceleration_limit() {
        let mut m = ReferenceModel::new(config(false), 0.0).expect("valid");
        let (v, _, _) = run(&mut m, 100.0, 60.0, 0.1);
        assert!((v - 0.2).abs() < 1e-12 && (m.reference().rate - 0.2).abs() < 1e-12);
        // Rate limit up to 0.25 × 0.2 = 0.05; slowing it takes the downward authority, 0.5 of
        // the acceleration limit 0.1: the rate falls by 0.05 per second (0.15 after 1 s),
        // reaches 0.05 after 3 s and stays there (whatever the acceleration factor).
        m.scale_limits(0.25, 0.5, 0.2);
        let mut prev = m.reference();
        for step in 1..=40 {
            let s = m.update(100.0, 0.1);
            let t = step as f64 * 0.1;
            let expect = (0.2 - 0.05 * t).max(0.05);
            assert!(
                (s.rate - expect).abs() < 1e-12,
                "t {t}: {} vs {expect}",
                s.rate
            );
            // Moving on with the rate it has (no jump in the value).
            assert!(s.value > prev.value && s.value - prev.value <= 0.1 * prev.rate + 1e-12);
            prev = s;
        }
        // Downwards the same with the upward factor: −0.2 towards −0.1 at 0.3 × 0.1 per second.
        let mut m = ReferenceModel::new(config(false), 0.0).expect("valid");
        run(&mut m, -100.0, 60.0, 0.1);
        m.scale_limits(0.3, 0.5, 1.0);
        let s = m.update(-100.0, 0.1);
        assert!((s.rate + 0.197).abs() < 1e-12, "{}", s.rate);
    }

    #[test]
    fn a_small_step_follows_the_linear_model_without_overshoot() {
        // Unsaturated (0.01 m with limits far above what it needs): the linear model's step
        // response, y(t) = 1 − e^{−t}(1 + t + t²/2) for ω = 1, ζ = 1 (triple pole at −1; the
        // inverse Laplace transform of 1/(s(s+1)³)).
        let cfg = ReferenceConfig {
            omega_radps: 1.0,
            zeta: 1.0,
            rate_max: 10.0,
            accel_max: 10.0,
            angle: false,
        };
        let mut m = ReferenceModel::new(cfg, 0.0).unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..=1000 {
            let s = m.update(0.01, 0.01);
            let t = 0.01 * k as f64;
            let y = 0.01 * (1.0 - libm_free_exp(-t) * (1.0 + t + t * t / 2.0));
            worst = worst.max((s.value - y).abs());
            assert!(
                s.value <= 0.01 * (1.0 + 1e-12),
                "overshoot at {t}: {}",
                s.value
            );
        }
        // Explicit Euler in sub-steps of 0.01 s (ω h = 0.01): first order, measured 1.47e-5
        // at worst, 0.15 % of the 0.01 m step, in the transient (the DC gain is exact).
        assert!(worst < 2e-5, "worst {worst:e}");
    }

    /// e^x by its series (the tests run without libm's exp on the no_std side).
    fn libm_free_exp(x: f64) -> f64 {
        let (mut term, mut sum) = (1.0, 1.0);
        for n in 1..60 {
            term *= x / n as f64;
            sum += term;
        }
        sum
    }

    #[test]
    fn a_large_step_respects_the_limits_and_settles() {
        // 20 m: the rate limit 0.2 m/s sets the pace (about 100 s of cruise).
        let mut m = ReferenceModel::new(config(false), 5.0).unwrap();
        let (vmax, amax, xmax) = run(&mut m, 25.0, 200.0, 0.1);
        assert!(vmax <= 0.2 + 1e-12 && amax <= 0.1 + 1e-12, "{vmax} {amax}");
        assert!(
            (vmax - 0.2).abs() < 1e-12,
            "it cruises at the limit: {vmax}"
        );
        let r = m.reference();
        // Settled after 200 s: measured 1.3e-13 m, 2.2e-14 m/s and 9.5e-26 m/s² off.
        assert!((r.value - 25.0).abs() < 1e-12, "{r:?}");
        // ζ = 1 and the limits: no overshoot (measured: the largest value is 1.3e-13 below
        // the command after 200 s).
        assert!(xmax <= 25.0, "overshoot {}", xmax - 25.0);
        assert!(r.rate.abs() < 4e-13 && r.accel.abs() < 1e-24, "{r:?}");
    }

    #[test]
    fn the_result_barely_depends_on_the_call_period() {
        // The sub-steps make 0.05 s, 0.1 s and 0.2 s calls agree to the discretisation
        // (sub-steps of 0.025, 0.033 and 0.04 s here): measured 3.8e-7 and 2.9e-7 m apart
        // after 40 s.
        let mut vals = [0.0; 3];
        for (i, dt) in [0.05, 0.1, 0.2].into_iter().enumerate() {
            let mut m = ReferenceModel::new(config(false), 0.0).unwrap();
            run(&mut m, 3.0, 40.0, dt);
            vals[i] = m.reference().value;
        }
        assert!(
            (vals[0] - vals[1]).abs() < 1e-6 && (vals[1] - vals[2]).abs() < 1e-6,
            "{vals:?}"
        );
    }

    #[test]
    fn a_heading_turns_the_short_way_and_180_degrees_to_starboard() {
        // From 170° to −170°: 20° to starboard, not 340° to port.
        let mut m = ReferenceModel::new(config(true), 170f64.to_radians()).unwrap();
        run(&mut m, -170f64.to_radians(), 100.0, 0.1);
        let v = m.reference().value;
        assert!(
            (wrap_pi(v) - (-170f64).to_radians()).abs() < 1e-3,
            "{}",
            v.to_degrees()
        );
        assert!(v > PI, "it went through 180°: {}", v.to_degrees());
        // Exactly 180° away: the wrapped error is +π, a turn to starboard.
        let mut m = ReferenceModel::new(config(true), 0.0).unwrap();
        let s = m.update(PI, 0.1);
        assert!(s.accel > 0.0, "{s:?}");
        let mut m = ReferenceModel::new(config(true), 0.0).unwrap();
        let s = m.update(-PI, 0.1);
        assert!(s.accel > 0.0, "−π is the same heading: {s:?}");
    }

    #[test]
    fn bad_inputs_keep_the_reference_finite_and_say_so() {
        let mut m = ReferenceModel::new(config(false), 1.0).unwrap();
        m.update(2.0, 0.1);
        let before = m.reference();
        let s = m.update(f64::NAN, 0.1);
        assert!(m.status().command_rejected && s.value.is_finite());
        // It moved on towards the last good command.
        assert!(s.value > before.value && s.accel > 0.0, "{s:?}");
        for dt in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let held = m.reference();
            let r = m.update(2.0, dt);
            assert!(m.status().dt_rejected, "{dt}");
            assert_eq!(r, held, "a rejected dt does not move it");
        }
        // Absurd commands: bounded rate and acceleration, finite state.
        let s = m.update(1e300, 1.0);
        assert!(s.value.is_finite() && s.rate.abs() <= 0.2 && s.accel.abs() <= 0.1);
        assert!(m.status().limited);
        // A huge dt is capped at MAX_SUBSTEPS sub-steps, still finite.
        let s = m.update(5.0, 1e9);
        assert!(s.value.is_finite());
        for bad in [
            ReferenceConfig {
                omega_radps: 0.0,
                ..config(false)
            },
            ReferenceConfig {
                rate_max: f64::NAN,
                ..config(false)
            },
            ReferenceConfig {
                accel_max: -1.0,
                ..config(false)
            },
            ReferenceConfig {
                zeta: -0.1,
                ..config(false)
            },
        ] {
            assert!(ReferenceModel::new(bad, 0.0).is_none(), "{bad:?}");
        }
        assert!(ReferenceModel::new(config(false), f64::NAN).is_none());
    }
}
