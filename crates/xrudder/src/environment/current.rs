//! Ocean current: constant plus first-order Gauss–Markov speed and direction.
//!
//! The current is irrotational in the horizontal plane and has no vertical component
//! (Fossen 2011, *Handbook of Marine Craft Hydrodynamics and Motion Control*, §8.3). Its
//! speed V_c and direction β_c (where it flows **to**, from north, clockwise) are each a
//! nominal value plus an optional first-order Gauss–Markov (Ornstein–Uhlenbeck) process
//! (Fossen 2011 §8.3, there with a first-order Gauss–Markov speed model):
//!
//! ```text
//! ẋ = −(x − μ)/τ + w(t),      stationary std σ,      autocorrelation e^{−|Δt|/τ}
//! ```
//!
//! discretised **exactly** (no dependence of the statistics on the step size):
//!
//! ```text
//! x_{k+1} = μ + (x_k − μ) e^{−Δt/τ} + σ √(1 − e^{−2Δt/τ}) n_k,      n_k ~ N(0, 1)
//! ```
//!
//! The varying speed is clamped to [`CurrentConfig::speed_bounds_mps`] on output (the
//! underlying process is left unclamped, so its statistics are those of the Gauss–Markov
//! process). A linear shear profile scales the speed with depth d:
//!
//! ```text
//! V(d) = V_c · max(0, 1 + s (d − d_ref)),      v_NED = [V(d) cos β_c, V(d) sin β_c, 0]
//! ```
//!
//! # Reproducibility
//!
//! The normal numbers come from [`rand_chacha::ChaCha8Rng`] seeded with the `seed` of
//! [`Current::new`] (via `SeedableRng::seed_from_u64`, ChaCha stream [`RNG_STREAM`]), by
//! Box–Muller from the raw 64-bit outputs (53 bits → f64, two outputs per normal, the
//! cosine branch only). In each [`Current::step`] the speed draws first, then the direction;
//! a component without variation draws nothing. The random numbers are therefore
//! bit-identical on every machine; the states are bit-identical wherever the platform's
//! `exp`/`ln`/`cos`/`sqrt` give identical results.

use rand_chacha::ChaCha8Rng;

use crate::random::uniform_01;
use std::f64::consts::PI;

/// ChaCha stream used for the current, so that a current and another seeded model (e.g.
/// [`super::waves::WaveField`]) built from the same seed use independent random numbers.
pub const RNG_STREAM: u64 = 0x4355_5252; // "CURR"

/// A first-order Gauss–Markov process: stationary standard deviation `sigma` and
/// correlation time `tau_s` (autocorrelation `σ² e^{−|Δt|/τ}`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussMarkov {
    /// Stationary standard deviation σ (≥ 0), in the unit of the varied quantity (m/s for
    /// the speed, rad for the direction).
    pub sigma: f64,
    /// Correlation time τ, s (> 0).
    pub tau_s: f64,
}

/// Configuration of an ocean current.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentConfig {
    /// Nominal speed V_c at the reference depth, m/s (≥ 0, within `speed_bounds_mps`).
    pub speed_mps: f64,
    /// Nominal direction β_c the current flows **to**, from north, clockwise, rad.
    pub direction_rad: f64,
    /// Gauss–Markov variation of the speed (σ in m/s), or none.
    pub speed_variation: Option<GaussMarkov>,
    /// Gauss–Markov variation of the direction (σ in rad), or none.
    pub direction_variation: Option<GaussMarkov>,
    /// `(min, max)` clamp of the varying speed, m/s: `0 ≤ min ≤ speed_mps ≤ max`; `max` may
    /// be `f64::INFINITY` (no upper clamp).
    pub speed_bounds_mps: (f64, f64),
    /// Shear s, per metre of depth: `V(d) = V_c · max(0, 1 + s (d − d_ref))` (s < 0: the
    /// current weakens with depth).
    pub shear_per_m: f64,
    /// Reference depth d_ref at which the speed is V_c, m (positive down).
    pub reference_depth_m: f64,
}

impl CurrentConfig {
    /// A steady uniform current: no variation, bounds `(0, ∞)`, no shear.
    pub fn steady(speed_mps: f64, direction_rad: f64) -> Self {
        CurrentConfig {
            speed_mps,
            direction_rad,
            speed_variation: None,
            direction_variation: None,
            speed_bounds_mps: (0.0, f64::INFINITY),
            shear_per_m: 0.0,
            reference_depth_m: 0.0,
        }
    }
}

/// A bad current parameter. The message names the parameter, the requirement and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CurrentError {
    /// A parameter is NaN or infinite (only `speed_bounds_mps.max` may be +∞).
    #[error("{parameter} must be finite, got {value}")]
    NotFinite {
        /// The parameter, e.g. `speed_mps` or `speed_variation.tau_s`.
        parameter: &'static str,
        /// Its value.
        value: f64,
    },
    /// A parameter is out of its range.
    #[error("{parameter} must be {requirement}, got {value}")]
    OutOfRange {
        /// The parameter, e.g. `speed_mps` or `direction_variation.sigma`.
        parameter: &'static str,
        /// The requirement, e.g. `>= 0`.
        requirement: &'static str,
        /// Its value.
        value: f64,
    },
    /// The speed bounds are inverted.
    #[error("speed_bounds_mps must have min <= max, got ({min}, {max})")]
    InvertedBounds {
        /// The lower bound, m/s.
        min: f64,
        /// The upper bound, m/s.
        max: f64,
    },
    /// The nominal speed is outside the speed bounds.
    #[error("speed_mps must be within speed_bounds_mps ({min}, {max}), got {speed}")]
    SpeedOutsideBounds {
        /// The nominal speed, m/s.
        speed: f64,
        /// The lower bound, m/s.
        min: f64,
        /// The upper bound, m/s.
        max: f64,
    },
}

/// The state of one Gauss–Markov process (deviation from the nominal value).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Process {
    /// Parameters.
    gm: GaussMarkov,
    /// Deviation x − μ.
    deviation: f64,
}

impl Process {
    /// Exact update over `dt` with the standard normal `n`.
    fn advance(&mut self, dt: f64, n: f64) {
        let phi = (-dt / self.gm.tau_s).exp();
        // 1 − e^{−2Δt/τ} = −expm1(−2Δt/τ), accurate for small steps.
        let q = (-(-2.0 * dt / self.gm.tau_s).exp_m1()).max(0.0);
        self.deviation = self.deviation * phi + self.gm.sigma * q.sqrt() * n;
    }
}

/// A time-varying ocean current (see the [module documentation](self)).
#[derive(Debug, Clone)]
pub struct Current {
    /// Nominal speed V_c, m/s.
    speed_nominal: f64,
    /// Nominal direction β_c, rad.
    direction_nominal: f64,
    /// Speed variation state.
    speed: Option<Process>,
    /// Direction variation state.
    direction: Option<Process>,
    /// Speed clamp (min, max), m/s.
    bounds: (f64, f64),
    /// Shear s, 1/m.
    shear_per_m: f64,
    /// Reference depth, m.
    reference_depth_m: f64,
    /// Random numbers.
    rng: ChaCha8Rng,
}

/// Standard normal number by Box–Muller: `√(−2 ln u₁) cos(2π u₂)`, u₁ ∈ (0, 1], u₂ ∈ [0, 1).
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - uniform_01(rng);
    let u2 = uniform_01(rng);
    (-2.0 * u1.ln()).sqrt() * (2.0 * PI * u2).cos()
}

fn check_finite(parameter: &'static str, value: f64) -> Result<(), CurrentError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(CurrentError::NotFinite { parameter, value })
    }
}

fn check_gauss_markov(
    gm: Option<GaussMarkov>,
    sigma_name: &'static str,
    tau_name: &'static str,
) -> Result<Option<Process>, CurrentError> {
    let Some(gm) = gm else {
        return Ok(None);
    };
    check_finite(sigma_name, gm.sigma)?;
    if gm.sigma < 0.0 {
        return Err(CurrentError::OutOfRange {
            parameter: sigma_name,
            requirement: ">= 0",
            value: gm.sigma,
        });
    }
    check_finite(tau_name, gm.tau_s)?;
    if gm.tau_s <= 0.0 {
        return Err(CurrentError::OutOfRange {
            parameter: tau_name,
            requirement: "> 0",
            value: gm.tau_s,
        });
    }
    Ok(Some(Process { gm, deviation: 0.0 }))
}

impl Current {
    /// A current from `cfg`, with its random numbers seeded by `seed`. The processes start
    /// at their nominal values (zero deviation).
    ///
    /// # Errors
    ///
    /// [`CurrentError`] naming the parameter if `speed_mps < 0` or outside
    /// `speed_bounds_mps`, a `sigma < 0`, a `tau_s <= 0`, `speed_bounds_mps.min < 0` or
    /// `min > max`, or any value is NaN or infinite (except `speed_bounds_mps.max = +∞`).
    pub fn new(cfg: &CurrentConfig, seed: u64) -> Result<Self, CurrentError> {
        let (speed, direction) = cfg.checked()?;
        let (min, max) = cfg.speed_bounds_mps;
        let rng = crate::random::stream(seed, RNG_STREAM);
        Ok(Current {
            speed_nominal: cfg.speed_mps,
            direction_nominal: cfg.direction_rad,
            speed,
            direction,
            bounds: (min, max),
            shear_per_m: cfg.shear_per_m,
            reference_depth_m: cfg.reference_depth_m,
            rng,
        })
    }

    /// A constant uniform current, no randomness and no shear. The values are used as
    /// given (not validated; a negative speed flows towards `direction_rad + π`).
    pub fn constant(speed_mps: f64, direction_rad: f64) -> Self {
        let rng = crate::random::stream(0, RNG_STREAM);
        Current {
            speed_nominal: speed_mps,
            direction_nominal: direction_rad,
            speed: None,
            direction: None,
            bounds: (f64::NEG_INFINITY, f64::INFINITY),
            shear_per_m: 0.0,
            reference_depth_m: 0.0,
            rng,
        }
    }

    /// Advances the Gauss–Markov processes by `dt` seconds with the exact discretisation
    /// `x ← μ + (x − μ) e^{−dt/τ} + σ √(1 − e^{−2dt/τ}) n`, n ~ N(0, 1) (speed first,
    /// then direction). Does nothing if `dt` is not positive and finite, or without
    /// variations.
    pub fn step(&mut self, dt: f64) {
        if !dt.is_finite() || dt <= 0.0 {
            return;
        }
        if let Some(p) = self.speed.as_mut() {
            let n = standard_normal(&mut self.rng);
            p.advance(dt, n);
        }
        if let Some(p) = self.direction.as_mut() {
            let n = standard_normal(&mut self.rng);
            p.advance(dt, n);
        }
    }

    /// Current speed V_c at the reference depth, m/s: nominal plus the Gauss–Markov
    /// deviation, clamped to the speed bounds.
    pub fn speed_mps(&self) -> f64 {
        let dev = self.speed.map_or(0.0, |p| p.deviation);
        // max/min (not f64::clamp): never panics.
        (self.speed_nominal + dev)
            .max(self.bounds.0)
            .min(self.bounds.1)
    }

    /// Direction β_c the current flows to, from north, clockwise, rad: nominal plus the
    /// Gauss–Markov deviation (not wrapped, so it is continuous in time).
    pub fn direction_rad(&self) -> f64 {
        self.direction_nominal + self.direction.map_or(0.0, |p| p.deviation)
    }

    /// Water velocity in the NED frame at depth `depth_m` (positive down), m/s:
    ///
    /// ```text
    /// V(d) = V_c · max(0, 1 + s (d − d_ref)),      v = [V(d) cos β_c, V(d) sin β_c, 0]
    /// ```
    pub fn velocity_ned(&self, depth_m: f64) -> [f64; 3] {
        let factor = (1.0 + self.shear_per_m * (depth_m - self.reference_depth_m)).max(0.0);
        let v = self.speed_mps() * factor;
        let (s, c) = self.direction_rad().sin_cos();
        [v * c, v * s, 0.0]
    }
}

impl CurrentConfig {
    /// Check the configuration as [`Current::new`] would, without building the model: the
    /// scenario reader's check; the runner builds the current once per run, with its seed.
    ///
    /// # Errors
    ///
    /// As [`Current::new`].
    pub fn validate(&self) -> Result<(), CurrentError> {
        self.checked().map(|_| ())
    }

    /// The checks, returning the Gauss–Markov processes of the variations (speed, direction).
    fn checked(&self) -> Result<(Option<Process>, Option<Process>), CurrentError> {
        let cfg = self;
        check_finite("speed_mps", cfg.speed_mps)?;
        if cfg.speed_mps < 0.0 {
            return Err(CurrentError::OutOfRange {
                parameter: "speed_mps",
                requirement: ">= 0",
                value: cfg.speed_mps,
            });
        }
        check_finite("direction_rad", cfg.direction_rad)?;
        let speed = check_gauss_markov(
            cfg.speed_variation,
            "speed_variation.sigma",
            "speed_variation.tau_s",
        )?;
        let direction = check_gauss_markov(
            cfg.direction_variation,
            "direction_variation.sigma",
            "direction_variation.tau_s",
        )?;
        let (min, max) = cfg.speed_bounds_mps;
        check_finite("speed_bounds_mps.min", min)?;
        if min < 0.0 {
            return Err(CurrentError::OutOfRange {
                parameter: "speed_bounds_mps.min",
                requirement: ">= 0",
                value: min,
            });
        }
        if max.is_nan() || max == f64::NEG_INFINITY {
            return Err(CurrentError::NotFinite {
                parameter: "speed_bounds_mps.max",
                value: max,
            });
        }
        if min > max {
            return Err(CurrentError::InvertedBounds { min, max });
        }
        if cfg.speed_mps < min || cfg.speed_mps > max {
            return Err(CurrentError::SpeedOutsideBounds {
                speed: cfg.speed_mps,
                min,
                max,
            });
        }
        check_finite("shear_per_m", cfg.shear_per_m)?;
        check_finite("reference_depth_m", cfg.reference_depth_m)?;
        Ok((speed, direction))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn varying(seed: u64) -> Current {
        let cfg = CurrentConfig {
            speed_mps: 0.5,
            direction_rad: 1.0,
            speed_variation: Some(GaussMarkov {
                sigma: 0.05,
                tau_s: 20.0,
            }),
            direction_variation: Some(GaussMarkov {
                sigma: 0.2,
                tau_s: 20.0,
            }),
            speed_bounds_mps: (0.0, 10.0),
            shear_per_m: 0.0,
            reference_depth_m: 0.0,
        };
        Current::new(&cfg, seed).unwrap()
    }

    #[test]
    fn constant_current_components() {
        let c = Current::constant(0.3, 0.0);
        let v = c.velocity_ned(10.0);
        assert_eq!(v, [0.3, 0.0, 0.0]);
        let c = Current::constant(0.3, 90f64.to_radians());
        let v = c.velocity_ned(3.0);
        assert!(v[0].abs() < 1e-16 && (v[1] - 0.3).abs() < 1e-16 && v[2] == 0.0);
        // Flowing to the south-west.
        let v = Current::constant(1.0, 225f64.to_radians()).velocity_ned(0.0);
        let h = 0.5f64.sqrt();
        assert!((v[0] + h).abs() < 1e-15 && (v[1] + h).abs() < 1e-15);
        // No randomness: stepping changes nothing.
        let mut c = Current::constant(0.3, 0.4);
        c.step(1.0);
        assert_eq!(c.speed_mps(), 0.3);
        assert_eq!(c.direction_rad(), 0.4);
        // A steady config through `new` is the same.
        let c = Current::new(&CurrentConfig::steady(0.3, 0.0), 7).unwrap();
        assert_eq!(c.velocity_ned(5.0), [0.3, 0.0, 0.0]);
    }

    /// Mean, std and lag-τ autocorrelation of `x`.
    fn stats(x: &[f64], lag: usize) -> (f64, f64, f64) {
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
        let cov = x
            .windows(lag + 1)
            .map(|w| (w[0] - mean) * (w[lag] - mean))
            .sum::<f64>()
            / (x.len() - lag) as f64;
        (mean, var.sqrt(), cov / var)
    }

    #[test]
    fn gauss_markov_statistics() {
        // 10⁶ steps of 0.1 s with τ = 20 s (5000 τ): N_eff = N (1 − ρ)/(1 + ρ) ≈ 2500.
        let (dt, tau, n) = (0.1, 20.0, 1_000_000);
        let mut c = varying(2024);
        let mut speed = Vec::with_capacity(n);
        let mut dir = Vec::with_capacity(n);
        for _ in 0..n {
            c.step(dt);
            speed.push(c.speed_mps());
            dir.push(c.direction_rad());
        }
        let rho = (-dt / tau).exp();
        let n_eff = n as f64 * (1.0 - rho) / (1.0 + rho);
        let lag = (tau / dt).round() as usize;
        for (x, mu, sigma) in [(&speed, 0.5, 0.05), (&dir, 1.0, 0.2)] {
            let (mean, std, r) = stats(x, lag);
            assert!(
                (mean - mu).abs() < 3.0 * sigma / n_eff.sqrt(),
                "mean {mean} vs {mu}"
            );
            assert!((std / sigma - 1.0).abs() < 0.05, "std {std} vs {sigma}");
            assert!(
                (r - (-1.0f64).exp()).abs() < 0.05,
                "lag-τ autocorrelation {r}"
            );
        }
    }

    #[test]
    fn step_size_does_not_change_the_statistics() {
        // Exact discretisation: 1 s steps give the same σ and lag-τ correlation.
        let (dt, n) = (1.0, 200_000);
        let mut c = varying(5);
        let x: Vec<f64> = (0..n)
            .map(|_| {
                c.step(dt);
                c.speed_mps()
            })
            .collect();
        let (_, std, r) = stats(&x, 20);
        assert!((std / 0.05 - 1.0).abs() < 0.05, "std {std}");
        assert!((r - (-1.0f64).exp()).abs() < 0.05, "r {r}");
    }

    #[test]
    fn bounds_respected_at_all_times() {
        let cfg = CurrentConfig {
            speed_mps: 0.3,
            direction_rad: 0.0,
            speed_variation: Some(GaussMarkov {
                sigma: 0.2,
                tau_s: 5.0,
            }),
            direction_variation: None,
            speed_bounds_mps: (0.2, 0.45),
            shear_per_m: 0.0,
            reference_depth_m: 0.0,
        };
        let mut c = Current::new(&cfg, 3).unwrap();
        let (mut hit_low, mut hit_high) = (false, false);
        for _ in 0..100_000 {
            c.step(0.1);
            let s = c.speed_mps();
            assert!((0.2..=0.45).contains(&s), "{s}");
            let v = c.velocity_ned(0.0);
            assert!(((v[0] * v[0] + v[1] * v[1]).sqrt() - s).abs() < 1e-15);
            hit_low |= s == 0.2;
            hit_high |= s == 0.45;
        }
        assert!(hit_low && hit_high, "the clamp was exercised");
    }

    #[test]
    fn same_seed_same_sequence_different_seed_differs() {
        let (mut a, mut b, mut c) = (varying(9), varying(9), varying(10));
        let mut differ = 0;
        for _ in 0..1000 {
            a.step(0.1);
            b.step(0.1);
            c.step(0.1);
            assert_eq!(a.speed_mps().to_bits(), b.speed_mps().to_bits());
            assert_eq!(a.direction_rad().to_bits(), b.direction_rad().to_bits());
            if a.speed_mps() != c.speed_mps() {
                differ += 1;
            }
        }
        assert_eq!(differ, 1000);
        // A clone continues the same sequence.
        let mut d = a.clone();
        a.step(0.1);
        d.step(0.1);
        assert_eq!(a.velocity_ned(1.0), d.velocity_ned(1.0));
    }

    #[test]
    fn starts_at_the_nominal_values() {
        let c = varying(1);
        assert_eq!(c.speed_mps(), 0.5);
        assert_eq!(c.direction_rad(), 1.0);
        // Non-positive or non-finite steps do nothing (and draw nothing).
        let mut d = c.clone();
        d.step(0.0);
        d.step(-1.0);
        d.step(f64::NAN);
        assert_eq!(d.speed_mps(), 0.5);
        let (mut c, mut d) = (c, d);
        c.step(0.1);
        d.step(0.1);
        assert_eq!(c.speed_mps(), d.speed_mps());
    }

    #[test]
    fn first_random_numbers_are_pinned() {
        // Guards the seeding and the stream: the first two raw uniforms of seed 0, bit for
        // bit (ChaCha8 output and exact arithmetic only).
        let mut c = Current::new(&CurrentConfig::steady(0.1, 0.0), 0).unwrap();
        let u1 = uniform_01(&mut c.rng);
        let u2 = uniform_01(&mut c.rng);
        assert_eq!(
            (u1.to_bits(), u2.to_bits()),
            (0x3fe2_9728_7d52_6abd, 0x3fe3_f9b3_c34a_8d0f)
        );
    }

    #[test]
    fn shear_profile() {
        let cfg = CurrentConfig {
            speed_mps: 0.4,
            direction_rad: 0.0,
            speed_variation: None,
            direction_variation: None,
            speed_bounds_mps: (0.0, 1.0),
            shear_per_m: -0.02,
            reference_depth_m: 10.0,
        };
        let c = Current::new(&cfg, 0).unwrap();
        let north = |d: f64| c.velocity_ned(d)[0];
        // Factor 1 − 0.02 (d − 10).
        assert!((north(10.0) - 0.4).abs() < 1e-15);
        assert!((north(0.0) - 0.48).abs() < 1e-15);
        assert!((north(35.0) - 0.2).abs() < 1e-15);
        assert!(north(60.0).abs() < 1e-15); // factor exactly 0 at 60 m
        assert_eq!(north(100.0), 0.0); // clamped at 0, never reversed
                                       // Increasing with depth.
        let c2 = Current::new(
            &CurrentConfig {
                shear_per_m: 0.05,
                reference_depth_m: 0.0,
                ..cfg
            },
            0,
        )
        .unwrap();
        assert!((c2.velocity_ned(20.0)[0] - 0.8).abs() < 1e-15);
    }

    #[test]
    fn bad_parameters_are_named() {
        let ok = CurrentConfig {
            speed_mps: 0.5,
            direction_rad: 0.0,
            speed_variation: Some(GaussMarkov {
                sigma: 0.1,
                tau_s: 10.0,
            }),
            direction_variation: Some(GaussMarkov {
                sigma: 0.1,
                tau_s: 10.0,
            }),
            speed_bounds_mps: (0.0, 1.0),
            shear_per_m: 0.0,
            reference_depth_m: 0.0,
        };
        assert!(Current::new(&ok, 0).is_ok());
        let msg = |c: CurrentConfig| Current::new(&c, 0).unwrap_err().to_string();
        assert_eq!(
            msg(CurrentConfig {
                speed_mps: -0.1,
                ..ok
            }),
            "speed_mps must be >= 0, got -0.1"
        );
        assert_eq!(
            msg(CurrentConfig {
                speed_mps: f64::NAN,
                ..ok
            }),
            "speed_mps must be finite, got NaN"
        );
        assert_eq!(
            msg(CurrentConfig {
                direction_rad: f64::INFINITY,
                ..ok
            }),
            "direction_rad must be finite, got inf"
        );
        assert_eq!(
            msg(CurrentConfig {
                speed_variation: Some(GaussMarkov {
                    sigma: 0.1,
                    tau_s: 0.0
                }),
                ..ok
            }),
            "speed_variation.tau_s must be > 0, got 0"
        );
        assert_eq!(
            msg(CurrentConfig {
                speed_variation: Some(GaussMarkov {
                    sigma: -0.1,
                    tau_s: 1.0
                }),
                ..ok
            }),
            "speed_variation.sigma must be >= 0, got -0.1"
        );
        assert_eq!(
            msg(CurrentConfig {
                direction_variation: Some(GaussMarkov {
                    sigma: 0.1,
                    tau_s: -5.0
                }),
                ..ok
            }),
            "direction_variation.tau_s must be > 0, got -5"
        );
        assert_eq!(
            msg(CurrentConfig {
                direction_variation: Some(GaussMarkov {
                    sigma: f64::NAN,
                    tau_s: 1.0
                }),
                ..ok
            }),
            "direction_variation.sigma must be finite, got NaN"
        );
        assert_eq!(
            msg(CurrentConfig {
                speed_bounds_mps: (0.8, 0.2),
                speed_mps: 0.5,
                ..ok
            }),
            "speed_bounds_mps must have min <= max, got (0.8, 0.2)"
        );
        assert_eq!(
            msg(CurrentConfig {
                speed_bounds_mps: (-0.1, 1.0),
                ..ok
            }),
            "speed_bounds_mps.min must be >= 0, got -0.1"
        );
        assert_eq!(
            msg(CurrentConfig {
                speed_bounds_mps: (0.0, f64::NAN),
                ..ok
            }),
            "speed_bounds_mps.max must be finite, got NaN"
        );
        assert_eq!(
            msg(CurrentConfig {
                speed_bounds_mps: (0.6, 1.0),
                ..ok
            }),
            "speed_mps must be within speed_bounds_mps (0.6, 1), got 0.5"
        );
        assert_eq!(
            msg(CurrentConfig {
                shear_per_m: f64::NAN,
                ..ok
            }),
            "shear_per_m must be finite, got NaN"
        );
        assert_eq!(
            msg(CurrentConfig {
                reference_depth_m: f64::NEG_INFINITY,
                ..ok
            }),
            "reference_depth_m must be finite, got -inf"
        );
        // An unbounded upper clamp is allowed.
        assert!(Current::new(
            &CurrentConfig {
                speed_bounds_mps: (0.0, f64::INFINITY),
                ..ok
            },
            0
        )
        .is_ok());
    }
}
