//! Reference shaping of the autopilot's depth and heading commands: each passes through a
//! [`ReferenceModel`], the depth command first bounded by the envelope's depth range, and the
//! vertical plane gets the pitch (and pitch rate) that goes with the shaped depth rate at the
//! vehicle's speed: with ζ̇ = −U sin θ + w cos θ ≈ −U sin θ for small w, θ_d = −asin(ζ̇_d / U)
//! and q_d = θ̇_d = −ζ̈_d / (U cos θ_d).

use nalgebra::ComplexField;

use super::reference::{ReferenceConfig, ReferenceModel};

/// The shaper's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShapingConfig {
    /// Depth reference model (m, m/s, m/s²).
    pub depth: ReferenceConfig,
    /// Heading reference model (rad, rad/s, rad/s²; `angle` is forced on).
    pub heading: ReferenceConfig,
    /// The speed the pitch reference is computed at, m/s (> 0).
    pub speed_mps: f64,
    /// Depth commands are bounded to this range, m.
    pub depth_range_m: (f64, f64),
    /// The period of one call, s (> 0).
    pub dt_s: f64,
}

/// The shaped reference of one call.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Shaped {
    /// Depth, m.
    pub depth_m: f64,
    /// Depth rate, m/s.
    pub depth_rate_mps: f64,
    /// Depth acceleration, m/s².
    pub depth_accel_mps2: f64,
    /// Heading, rad (continuous).
    pub heading_rad: f64,
    /// Heading rate, rad/s.
    pub heading_rate_radps: f64,
    /// Heading acceleration, rad/s².
    pub heading_accel_radps2: f64,
    /// Pitch that goes with the depth rate (deviation from the level trim), rad.
    pub pitch_rad: f64,
    /// Its rate, rad/s.
    pub pitch_rate_radps: f64,
    /// The command was not finite (the previous one is kept) or was outside the depth range
    /// (bounded).
    pub command_limited: bool,
}

/// The two reference models.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shaper {
    config: ShapingConfig,
    depth: ReferenceModel,
    heading: ReferenceModel,
    started: bool,
    last: Shaped,
}

impl Shaper {
    /// A shaper; `None` if a reference model's parameters, the speed, the period or the
    /// depth range are not valid (finite, positive, min ≤ max).
    pub fn new(config: ShapingConfig) -> Option<Self> {
        let mut hc = config.heading;
        hc.angle = true;
        let mut dc = config.depth;
        dc.angle = false;
        let (lo, hi) = config.depth_range_m;
        let ok = config.speed_mps.is_finite()
            && config.speed_mps > 0.0
            && config.dt_s.is_finite()
            && config.dt_s > 0.0
            && !lo.is_nan()
            && !hi.is_nan()
            && lo <= hi;
        if !ok {
            return None;
        }
        Some(Shaper {
            config: ShapingConfig {
                depth: dc,
                heading: hc,
                ..config
            },
            depth: ReferenceModel::new(dc, 0.0)?,
            heading: ReferenceModel::new(hc, 0.0)?,
            started: false,
            last: Shaped::default(),
        })
    }

    /// The parameters.
    pub fn config(&self) -> &ShapingConfig {
        &self.config
    }

    /// Scale the depth and heading models' limits
    /// ([`ReferenceModel::scale_limits`]): `depth` and `heading` are the (up, down) rate
    /// factors (up: deeper, or heading increasing), the acceleration taking the smaller of
    /// the two. The autopilot does this when a declared fin failure leaves the planes less
    /// authority ([`Allocator::authority`](crate::allocation::Allocator::authority)), so the
    /// reference does not run away from a vehicle that can no longer follow it; `(1, 1)`
    /// restores the configured limits.
    pub fn derate(&mut self, depth: (f64, f64), heading: (f64, f64)) {
        self.depth
            .scale_limits(depth.0, depth.1, depth.0.min(depth.1));
        self.heading
            .scale_limits(heading.0, heading.1, heading.0.min(heading.1));
    }

    /// The depth and heading models' scale factors (up, down, acceleration).
    pub fn derating(&self) -> ((f64, f64, f64), (f64, f64, f64)) {
        (self.depth.scale(), self.heading.scale())
    }

    /// Start again from the next measurement.
    pub fn reset(&mut self) {
        self.started = false;
        self.last = Shaped::default();
    }

    /// The last shaped reference.
    pub fn last(&self) -> Shaped {
        self.last
    }

    /// Shape the commands (`depth_m`, `heading_rad`) over one period. The first call after
    /// [`Shaper::new`] or [`Shaper::reset`] starts both models at rest at the measured
    /// depth and heading (which must be finite; otherwise at the bounded commands).
    pub fn update(
        &mut self,
        depth_m: f64,
        heading_rad: f64,
        measured_depth_m: f64,
        measured_heading_rad: f64,
    ) -> Shaped {
        let (lo, hi) = self.config.depth_range_m;
        let mut limited = false;
        let depth_c = if depth_m.is_finite() {
            let c = depth_m.clamp(lo, hi);
            limited |= c != depth_m;
            c
        } else {
            limited = true;
            f64::NAN
        };
        limited |= !heading_rad.is_finite();
        if !self.started {
            let z0 = if measured_depth_m.is_finite() {
                measured_depth_m
            } else {
                depth_c
            };
            let p0 = if measured_heading_rad.is_finite() {
                measured_heading_rad
            } else {
                heading_rad
            };
            if z0.is_finite() && p0.is_finite() {
                self.depth.reset(z0);
                self.heading.reset(p0);
                self.started = true;
            }
        }
        let dt = self.config.dt_s;
        let z = self.depth.update(depth_c, dt);
        let h = self.heading.update(heading_rad, dt);
        let u = self.config.speed_mps;
        let s = (z.rate / u).clamp(-1.0, 1.0);
        let pitch = -ComplexField::asin(s);
        let c = ComplexField::cos(pitch);
        let pitch_rate = if c > 1e-6 { -z.accel / (u * c) } else { 0.0 };
        self.last = Shaped {
            depth_m: z.value,
            depth_rate_mps: z.rate,
            depth_accel_mps2: z.accel,
            heading_rad: h.value,
            heading_rate_radps: h.rate,
            heading_accel_radps2: h.accel,
            pitch_rad: pitch,
            pitch_rate_radps: pitch_rate,
            command_limited: limited,
        };
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shaper() -> Shaper {
        Shaper::new(ShapingConfig {
            depth: ReferenceConfig {
                omega_radps: 0.5,
                zeta: 1.0,
                rate_max: 0.4,
                accel_max: 0.1,
                angle: false,
            },
            heading: ReferenceConfig {
                omega_radps: 0.5,
                zeta: 1.0,
                rate_max: 0.1,
                accel_max: 0.05,
                angle: false,
            },
            speed_mps: 1.6,
            depth_range_m: (0.5, 100.0),
            dt_s: 0.1,
        })
        .expect("valid")
    }

    #[test]
    fn starts_at_the_vehicle_and_bounds_the_depth_command() {
        let mut s = shaper();
        let out = s.update(-3.0, 0.0, 5.0, 1.0);
        // The first call starts at the measured 5 m and 1 rad and moves towards 0.5 m.
        assert!(out.command_limited);
        assert!(out.depth_m < 5.0 && out.depth_m > 4.99, "{}", out.depth_m);
        assert!((out.heading_rad - 1.0).abs() < 1e-2, "{}", out.heading_rad);
        for _ in 0..2000 {
            s.update(-3.0, 0.0, 5.0, 1.0);
        }
        let out = s.last();
        // It settles on the bound, not the command (measured 0 error at 200 s).
        assert!((out.depth_m - 0.5).abs() < 1e-9, "{}", out.depth_m);
        assert!(out.heading_rad.abs() < 1e-9, "{}", out.heading_rad);
    }

    #[test]
    fn the_pitch_reference_goes_with_the_depth_rate() {
        let mut s = shaper();
        let mut max_pitch = 0.0f64;
        for _ in 0..300 {
            let o = s.update(40.0, 0.0, 5.0, 0.0);
            // θ_d = −asin(ζ̇_d / U) exactly, and a dive is nose down.
            assert!((o.pitch_rad + (o.depth_rate_mps / 1.6).asin()).abs() < 1e-15);
            max_pitch = max_pitch.max(-o.pitch_rad);
        }
        // At the 0.4 m/s rate limit: asin(0.25) = 14.48°.
        assert!((max_pitch - 0.25f64.asin()).abs() < 1e-12, "{max_pitch}");
        assert!(Shaper::new(ShapingConfig {
            speed_mps: 0.0,
            ..*s.config()
        })
        .is_none());
    }
}
