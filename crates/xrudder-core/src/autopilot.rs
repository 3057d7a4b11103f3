//! The depth-and-heading autopilot: three plane laws (vertical, horizontal, roll) and the
//! X-rudder allocation, in one allocation-free step.

use nalgebra::{SVector, Vector2, Vector3, Vector4};

use crate::allocation::{Allocation, Allocator, FaultDetector, FinHealth, Virtual, N_FINS};
use crate::guidance::feedforward::Feedforward;
use crate::guidance::shaping::{Shaped, Shaper};
use crate::plane::{PlaneController, PlaneStatus};

/// Wrap an angle to (−π, π].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    let two_pi = 2.0 * core::f64::consts::PI;
    let mut x = a % two_pi;
    if x > core::f64::consts::PI {
        x -= two_pi;
    } else if x <= -core::f64::consts::PI {
        x += two_pi;
    }
    x
}

/// The plane states the controllers need (measured or estimated), SI and rad.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// [w, q, θ, ζ].
    pub vertical: Vector4<f64>,
    /// [v, r, ψ]; ψ may be in any turn, it is wrapped against the reference.
    pub horizontal: Vector3<f64>,
    /// [p, φ].
    pub roll: Vector2<f64>,
}

/// Plausibility limits of the measured plane states: a measurement outside them is rejected
/// like a non-finite one (the last command is held and the status says so), so that a
/// corrupted but finite sensor value cannot drive the adaptive laws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeasurementLimits {
    /// |w|, |v| at most, m/s.
    pub velocity_mps: f64,
    /// |p|, |q|, |r| at most, rad/s.
    pub rate_radps: f64,
    /// |θ|, |φ| at most, rad.
    pub angle_rad: f64,
    /// Depth range, m (down positive).
    pub depth_m: (f64, f64),
}

impl Default for MeasurementLimits {
    fn default() -> Self {
        MeasurementLimits {
            velocity_mps: 10.0,
            rate_radps: 5.0,
            angle_rad: 1.5,
            depth_m: (-20.0, 11_000.0),
        }
    }
}

impl MeasurementLimits {
    /// Whether `m` is within the limits (and finite; the heading may take any value).
    pub fn accepts(&self, m: &Measurement) -> bool {
        let v = self.velocity_mps;
        let r = self.rate_radps;
        let a = self.angle_rad;
        let within = |x: f64, lim: f64| x.is_finite() && x.abs() <= lim;
        within(m.vertical[0], v)
            && within(m.vertical[1], r)
            && within(m.vertical[2], a)
            && m.vertical[3].is_finite()
            && m.vertical[3] >= self.depth_m.0
            && m.vertical[3] <= self.depth_m.1
            && within(m.horizontal[0], v)
            && within(m.horizontal[1], r)
            && m.horizontal[2].is_finite()
            && within(m.roll[0], r)
            && within(m.roll[1], a)
    }
}

/// What the autopilot is asked to hold.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Reference {
    /// Commanded depth ζc, m (positive down).
    pub depth_m: f64,
    /// Commanded heading ψc, rad.
    pub heading_rad: f64,
}

/// One step's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// Virtual commands of the plane laws before allocation.
    pub demand: Virtual,
    /// Fin angles and what could not be delivered.
    pub allocation: Allocation,
}

/// Status of the whole autopilot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AutopilotStatus {
    /// Vertical plane.
    pub vertical: PlaneStatus,
    /// Horizontal plane.
    pub horizontal: PlaneStatus,
    /// Roll.
    pub roll: PlaneStatus,
    /// Allocation saturated.
    pub allocation_saturated: bool,
    /// The last measurement was outside [`MeasurementLimits`] (or not finite): the last
    /// command was held and no law saw it.
    pub measurement_rejected: bool,
    /// The shaper bounded a command (outside the envelope's depth range) or kept the last one
    /// (not finite).
    pub reference_limited: bool,
}

/// Depth, heading and roll laws plus allocation.
#[derive(Debug, Clone, Copy)]
pub struct Autopilot<V, H, R> {
    /// Depth law (vertical plane, output ζ).
    pub vertical: V,
    /// Heading law (horizontal plane, output ψ).
    pub horizontal: H,
    /// Roll law.
    pub roll: R,
    /// Fin allocation.
    pub allocator: Allocator,
    status: AutopilotStatus,
    heading_unwrapped: Option<f64>,
    detector: Option<FaultDetector>,
    known_health: [FinHealth; N_FINS],
    last_fins: [f64; N_FINS],
    rate_step: Option<f64>,
    fins_started: bool,
    limits: MeasurementLimits,
    last: Option<Command>,
    shaper: Option<Shaper>,
    feedforward: Option<Feedforward>,
}

impl<V: PlaneController<4>, H: PlaneController<3>, R: PlaneController<2>> Autopilot<V, H, R> {
    /// Assemble an autopilot.
    pub fn new(vertical: V, horizontal: H, roll: R, allocator: Allocator) -> Self {
        Autopilot {
            vertical,
            horizontal,
            roll,
            allocator,
            status: AutopilotStatus::default(),
            heading_unwrapped: None,
            detector: None,
            known_health: [FinHealth::Healthy; N_FINS],
            last_fins: [0.0; N_FINS],
            rate_step: None,
            fins_started: false,
            limits: MeasurementLimits::default(),
            last: None,
            shaper: None,
            feedforward: None,
        }
    }

    /// Shape the depth and heading commands through `shaper`'s reference models (its period
    /// is that of one [`Autopilot::update`] call); the LQR laws also get the plane states
    /// that go with the shaped rates ([`PlaneController::update_tracking`]).
    pub fn with_shaping(mut self, shaper: Shaper) -> Self {
        self.shaper = Some(shaper);
        self
    }

    /// With shaping, give the laws the model feedforward of the shaped reference as well:
    /// the plane states and deflections that hold it ([`PlaneController::update_reference`];
    /// every law of this crate uses it).
    pub fn with_feedforward(mut self, feedforward: Feedforward) -> Self {
        self.feedforward = Some(feedforward);
        self
    }

    /// The shaped reference of the last step (`None` without shaping).
    pub fn shaped(&self) -> Option<Shaped> {
        self.shaper.as_ref().map(|s| s.last())
    }

    /// Use a fin-failure detector on the measured fin angles ([`Autopilot::observe_fins`]).
    pub fn with_detector(mut self, detector: FaultDetector) -> Self {
        self.detector = Some(detector);
        self
    }

    /// Limit each fin's commanded change per step to `max_step` rad (the servo's rate limit
    /// times the step), so no allocator commands faster than the fins can move.
    pub fn with_rate_limit(mut self, max_step: f64) -> Self {
        if max_step.is_finite() && max_step > 0.0 {
            self.rate_step = Some(max_step);
        }
        self
    }

    /// Use these plausibility limits for the measurements.
    pub fn with_limits(mut self, limits: MeasurementLimits) -> Self {
        self.limits = limits;
        self
    }

    /// Declare fin health known (e.g. from the vehicle's own diagnostics). Merged with what
    /// the detector declares; a failure-aware allocator re-solves with the healthy fins.
    pub fn set_fin_health(&mut self, health: [FinHealth; N_FINS]) {
        self.known_health = health;
        self.apply_health();
    }

    fn apply_health(&mut self) {
        let mut h = self.known_health;
        if let Some(d) = &self.detector {
            for (hi, di) in h.iter_mut().zip(d.declared().iter()) {
                if *hi == FinHealth::Healthy {
                    *hi = *di;
                }
            }
        }
        if h != self.allocator.health() {
            self.allocator.set_health(h);
            // The reference follows what the tail can still do (1 when the allocator does
            // not act on the health, as the blind pseudo-inverse).
            // Deeper needs a positive stern plane (nose down), a heading increase a negative
            // rudder (N > 0, docs/allocation.md).
            if let Some(s) = &mut self.shaper {
                let [rudder, stern, _] = self.allocator.authority();
                s.derate(stern, (rudder.1, rudder.0));
            }
        }
    }

    /// Feed the measured fin angles to the detector (if any) before [`Autopilot::update`].
    pub fn observe_fins(&mut self, measured: &[f64; N_FINS]) {
        if let Some(d) = &mut self.detector {
            let before = d.declared();
            let after = d.update(&self.last_fins, measured);
            if after != before {
                self.apply_health();
            }
        }
    }

    /// The fin commands of the last step.
    pub fn last_fins(&self) -> [f64; N_FINS] {
        self.last_fins
    }

    /// One control step. The measured heading is unwrapped against the previous step (so it
    /// is continuous for the laws' internal states), and the command is taken the short way
    /// round from it (ψc ← ψ + wrap(ψc − ψ)): a turn from 350° to 10° is a 20° turn.
    pub fn update(&mut self, m: &Measurement, r: &Reference) -> Command {
        if !self.limits.accepts(m) {
            self.status.measurement_rejected = true;
            return match self.last {
                Some(c) => c,
                None => {
                    // Nothing to hold yet: trim deflections.
                    let demand = Virtual::new(
                        self.horizontal.status().command,
                        self.vertical.status().command,
                        self.roll.status().command,
                    );
                    let allocation = self.allocator.allocate(demand);
                    Command { demand, allocation }
                }
            };
        }
        let mut xh = m.horizontal;
        let mut heading_ref = r.heading_rad;
        // With a shaper the laws follow the shaped heading (a non-finite command is held
        // there), so the measurement is unwrapped whatever the command.
        if xh[2].is_finite() && (heading_ref.is_finite() || self.shaper.is_some()) {
            let psi = match self.heading_unwrapped {
                Some(prev) => prev + wrap_pi(xh[2] - prev),
                None => xh[2],
            };
            self.heading_unwrapped = Some(psi);
            xh[2] = psi;
            heading_ref = psi + wrap_pi(heading_ref - psi);
        }
        let mut reference_limited = false;
        let (ds, dr) = match &mut self.shaper {
            None => (
                self.vertical.update(&m.vertical, r.depth_m),
                self.horizontal.update(&xh, heading_ref),
            ),
            Some(shaper) => {
                let sh = shaper.update(r.depth_m, r.heading_rad, m.vertical[3], xh[2]);
                reference_limited = sh.command_limited;
                let psi_ref = xh[2] + wrap_pi(sh.heading_rad - xh[2]);
                match &self.feedforward {
                    Some(ff) => {
                        let (fv, fh) = (ff.vertical(&sh), ff.horizontal(&sh));
                        (
                            self.vertical.update_reference(&m.vertical, sh.depth_m, &fv),
                            self.horizontal.update_reference(&xh, psi_ref, &fh),
                        )
                    }
                    None => {
                        let ffv = Vector4::new(0.0, sh.pitch_rate_radps, sh.pitch_rad, 0.0);
                        let ffh = Vector3::new(0.0, sh.heading_rate_radps, 0.0);
                        (
                            self.vertical.update_tracking(&m.vertical, sh.depth_m, &ffv),
                            self.horizontal.update_tracking(&xh, psi_ref, &ffh),
                        )
                    }
                }
            }
        };
        let dp = self.roll.update(&m.roll, 0.0);
        let demand = Virtual::new(dr, ds, dp);
        let allocation = match self.rate_step {
            Some(step) if self.fins_started => self
                .allocator
                .allocate_within(demand, Some((&self.last_fins, step))),
            _ => self.allocator.allocate(demand),
        };
        self.last_fins = allocation.fins;
        self.fins_started = true;
        self.vertical.applied(allocation.delivered.stern);
        self.horizontal.applied(allocation.delivered.rudder);
        self.roll.applied(allocation.delivered.roll);
        self.status = AutopilotStatus {
            vertical: self.vertical.status(),
            horizontal: self.horizontal.status(),
            roll: self.roll.status(),
            allocation_saturated: allocation.saturated,
            measurement_rejected: false,
            reference_limited,
        };
        self.last = Some(Command { demand, allocation });
        Command { demand, allocation }
    }

    /// Reset every law (the declared fin health is kept; call the detector's reset through
    /// a new autopilot to forget it).
    pub fn reset(&mut self) {
        self.vertical.reset();
        self.horizontal.reset();
        self.roll.reset();
        self.status = AutopilotStatus::default();
        self.heading_unwrapped = None;
        self.fins_started = false;
        self.last = None;
        if let Some(s) = &mut self.shaper {
            s.reset();
        }
    }

    /// Status of the last step.
    pub fn status(&self) -> AutopilotStatus {
        self.status
    }
}

/// Convenience: a plane state from a slice of its components.
pub fn plane_state<const N: usize>(v: [f64; N]) -> SVector<f64, N> {
    SVector::<f64, N>::from(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_pi_is_in_range_and_preserves_angle() {
        use core::f64::consts::PI;
        // The range is exact: (−π, π] in f64 (x − 2π is exact for π < x < 2π, Sterbenz).
        for k in -40..40 {
            let a = k as f64 * 0.7;
            let w = wrap_pi(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            // a − w is a whole number of turns (measured exact; a few ulps of 28 / 2π allowed).
            let d = (a - w) / (2.0 * PI);
            assert!((d - d.round()).abs() < 2e-15, "{a} -> {w}");
        }
        assert_eq!(wrap_pi(PI), PI);
        assert_eq!(wrap_pi(-PI), PI);
        assert_eq!(wrap_pi(0.0), 0.0);
        // 340° is −20° (measured 3.9e-16 off).
        assert!(
            (wrap_pi(350f64.to_radians() - 10f64.to_radians()) + 20f64.to_radians()).abs()
                < 1.5e-15
        );
    }
}
