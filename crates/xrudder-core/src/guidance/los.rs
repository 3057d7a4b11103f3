//! Integral line-of-sight path following along straight legs between waypoints (Børhaug,
//! Pavlov and Pettersen 2008, "Integral LOS control for path following of underactuated
//! marine surface vessels in the presence of constant ocean currents"; Fossen 2011 §10.3.2).
//!
//! On the leg from waypoint k to k + 1, with path angle α = atan2(Δe, Δn), the cross-track
//! error (positive to starboard of the path) and the commanded heading are
//!
//! ```text
//! y_e = −(n − n_k) sin α + (e − e_k) cos α
//! ψ_d = α − atan((y_e + κ y_int) / Δ),     ẏ_int = Δ y_e / (Δ² + (y_e + κ y_int)²)
//! ```
//!
//! with the lookahead distance Δ and the integral gain κ: the integral term takes out the
//! steady cross-track offset a constant current would leave (a crab angle), and its rate
//! falls as the vehicle is far from the path (no wind-up on the approach). A waypoint is
//! reached inside its acceptance circle, or when the vehicle has passed the line through it
//! normal to the leg; the mission is complete at the last one.
//!
//! PX4 style: a pure step function, `dt` per call, no allocation; the waypoints are the
//! caller's slice. Not yet wired into the autopilot (issue 12).

use nalgebra::{ComplexField, RealField};

use crate::autopilot::wrap_pi;

/// One waypoint, NED.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    /// North, m.
    pub north_m: f64,
    /// East, m.
    pub east_m: f64,
    /// Depth, m (held on the leg towards this waypoint).
    pub depth_m: f64,
    /// Acceptance radius, m (> 0).
    pub radius_m: f64,
}

/// The path follower's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LosConfig {
    /// Lookahead distance Δ, m (> 0; typically 1.5–3 vehicle lengths).
    pub lookahead_m: f64,
    /// Integral gain κ (≥ 0; 0 is plain LOS).
    pub kappa: f64,
}

/// What the follower asks for at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LosOutput {
    /// Commanded heading ψ_d, rad, in (−π, π].
    pub heading_rad: f64,
    /// Commanded depth, m: that of the waypoint the vehicle is heading for.
    pub depth_m: f64,
    /// Cross-track error y_e, m (positive to starboard of the leg).
    pub cross_track_m: f64,
    /// Index of the waypoint the vehicle is heading for.
    pub target: usize,
    /// The last waypoint has been reached.
    pub complete: bool,
}

/// The follower's state: the current leg and the cross-track integral.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LineOfSight {
    config: LosConfig,
    target: usize,
    integral: f64,
    complete: bool,
    /// The last (along-track, cross-track) position on the current leg.
    last: Option<(f64, f64)>,
}

/// The integral advances only while the course over the ground is within this angle of the
/// leg (anti-windup: not while the vehicle turns onto a leg or swings across it).
pub const INTEGRAL_COURSE_GATE_RAD: f64 = 15.0 * core::f64::consts::PI / 180.0;

impl LineOfSight {
    /// A follower heading for waypoint 1 (the leg from waypoint 0). `None` if Δ is not
    /// finite and positive or κ not finite and non-negative.
    pub fn new(config: LosConfig) -> Option<Self> {
        let ok = config.lookahead_m.is_finite()
            && config.lookahead_m > 0.0
            && config.kappa.is_finite()
            && config.kappa >= 0.0;
        ok.then_some(LineOfSight {
            config,
            target: 1,
            integral: 0.0,
            complete: false,
            last: None,
        })
    }

    /// The index of the waypoint it is heading for.
    pub fn target(&self) -> usize {
        self.target
    }

    /// Advance by `dt` at position (`north_m`, `east_m`) along `waypoints` (at least two; with
    /// fewer, or non-finite inputs, the output holds the last leg's heading and says nothing
    /// new: `complete` for fewer than two). The integral is not advanced for a `dt` that is
    /// not finite and positive.
    pub fn update(
        &mut self,
        waypoints: &[Waypoint],
        north_m: f64,
        east_m: f64,
        dt: f64,
    ) -> LosOutput {
        let n = waypoints.len();
        if n < 2 {
            self.complete = true;
            let depth = waypoints.first().map_or(0.0, |w| w.depth_m);
            return LosOutput {
                heading_rad: 0.0,
                depth_m: depth,
                cross_track_m: 0.0,
                target: 0,
                complete: true,
            };
        }
        // Switch legs: inside the acceptance circle, or past the normal through the waypoint.
        while !self.complete {
            let (a, b) = (waypoints[self.target - 1], waypoints[self.target]);
            let (dn, de) = (b.north_m - a.north_m, b.east_m - a.east_m);
            let (rn, re) = (north_m - b.north_m, east_m - b.east_m);
            let inside = rn * rn + re * re <= b.radius_m * b.radius_m;
            let passed = rn * dn + re * de > 0.0;
            if !(inside || passed) {
                break;
            }
            if self.target + 1 < n {
                self.target += 1;
                self.integral = 0.0;
                self.last = None;
            } else {
                self.complete = true;
            }
        }
        let (a, b) = (waypoints[self.target - 1], waypoints[self.target]);
        let alpha = RealField::atan2(b.east_m - a.east_m, b.north_m - a.north_m);
        let (sa, ca) = (ComplexField::sin(alpha), ComplexField::cos(alpha));
        let ye = -(north_m - a.north_m) * sa + (east_m - a.east_m) * ca;
        let along = (north_m - a.north_m) * ca + (east_m - a.east_m) * sa;
        let c = self.config;
        let delta = c.lookahead_m;
        // The course over the ground relative to the leg, from the last position.
        let on_course = match self.last {
            Some((s0, y0)) if along.is_finite() && ye.is_finite() => {
                let (ds, dy) = (along - s0, ye - y0);
                ds > 0.0
                    && ComplexField::abs(dy) <= ds * ComplexField::tan(INTEGRAL_COURSE_GATE_RAD)
            }
            _ => false,
        };
        if along.is_finite() && ye.is_finite() {
            self.last = Some((along, ye));
        }
        if on_course && dt.is_finite() && dt > 0.0 && !self.complete {
            let arg = ye + c.kappa * self.integral;
            self.integral += dt * delta * ye / (delta * delta + arg * arg);
        }
        let arg = ye + c.kappa * self.integral;
        let heading = if arg.is_finite() {
            wrap_pi(alpha - ComplexField::atan(arg / delta))
        } else {
            wrap_pi(alpha)
        };
        LosOutput {
            heading_rad: heading,
            depth_m: b.depth_m,
            cross_track_m: if ye.is_finite() { ye } else { 0.0 },
            target: self.target,
            complete: self.complete,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::{FRAC_PI_2, FRAC_PI_4};

    fn wp(n: f64, e: f64) -> Waypoint {
        Waypoint {
            north_m: n,
            east_m: e,
            depth_m: 5.0,
            radius_m: 5.0,
        }
    }

    /// A point vehicle at constant speed `u` through the water, turning instantly to the
    /// commanded heading, in a current (cn, ce); returns the cross-track errors and the
    /// follower's last output.
    fn fly(
        los: &mut LineOfSight,
        path: &[Waypoint],
        u: f64,
        current: (f64, f64),
        t: f64,
    ) -> (alloc_free::Track, LosOutput) {
        let dt = 0.1;
        let (mut n, mut e) = (path[0].north_m, path[0].east_m);
        let mut track = alloc_free::Track::default();
        let mut out = los.update(path, n, e, dt);
        for k in 0..(t / dt) as usize {
            out = los.update(path, n, e, dt);
            if out.complete {
                break;
            }
            let psi = out.heading_rad;
            n += dt * (u * ComplexField::cos(psi) + current.0);
            e += dt * (u * ComplexField::sin(psi) + current.1);
            track.push(k as f64 * dt, out.cross_track_m, out.target);
        }
        (track, out)
    }

    mod alloc_free {
        /// The last cross-track errors of the last leg flown, fixed size.
        pub struct Track {
            pub last: [f64; 200],
            pub len: usize,
            pub target: usize,
        }
        impl Default for Track {
            fn default() -> Self {
                Track {
                    last: [0.0; 200],
                    len: 0,
                    target: 0,
                }
            }
        }
        impl Track {
            pub fn push(&mut self, _t: f64, ye: f64, target: usize) {
                if target != self.target {
                    self.target = target;
                    self.len = 0;
                }
                self.last[self.len % 200] = ye;
                self.len += 1;
            }
            pub fn max_abs_recent(&self) -> f64 {
                let k = self.len.min(200);
                self.last[..k].iter().fold(0.0, |m, v| m.max(v.abs()))
            }
        }
    }

    #[test]
    fn the_cross_track_error_sign_and_the_heading_towards_the_path() {
        // A leg due north; the vehicle 10 m east (starboard) of it: y_e = +10 and the
        // command points back to port of north.
        let mut los = LineOfSight::new(LosConfig {
            lookahead_m: 10.0,
            kappa: 0.0,
        })
        .unwrap();
        let path = [wp(0.0, 0.0), wp(100.0, 0.0)];
        let out = los.update(&path, 20.0, 10.0, 0.1);
        assert!((out.cross_track_m - 10.0).abs() < 1e-12, "{out:?}");
        // ψ_d = 0 − atan(10/10) = −45°.
        assert!((out.heading_rad + FRAC_PI_4).abs() < 1e-12, "{out:?}");
        // A leg due east, the vehicle north (port) of it: y_e = −(n) sin(90°) < 0, turn right.
        let path = [wp(0.0, 0.0), wp(0.0, 100.0)];
        let mut los = LineOfSight::new(LosConfig {
            lookahead_m: 10.0,
            kappa: 0.0,
        })
        .unwrap();
        let out = los.update(&path, 10.0, 20.0, 0.1);
        assert!((out.cross_track_m + 10.0).abs() < 1e-12, "{out:?}");
        assert!(
            (out.heading_rad - (FRAC_PI_2 + FRAC_PI_4)).abs() < 1e-12,
            "{out:?}"
        );
    }

    #[test]
    fn integral_los_removes_the_offset_of_a_cross_current_and_plain_los_does_not() {
        // 1.5 m/s along a 400 m leg due north in a 0.3 m/s current to the east.
        let path = [wp(0.0, 0.0), wp(400.0, 0.0)];
        let mut plain = LineOfSight::new(LosConfig {
            lookahead_m: 6.0,
            kappa: 0.0,
        })
        .unwrap();
        let (tp, _) = fly(&mut plain, &path, 1.5, (0.0, 0.3), 240.0);
        let mut ilos = LineOfSight::new(LosConfig {
            lookahead_m: 6.0,
            kappa: 0.4,
        })
        .unwrap();
        let (ti, _) = fly(&mut ilos, &path, 1.5, (0.0, 0.3), 240.0);
        // Plain LOS settles where atan(y_e/Δ) is the crab angle asin(0.3/1.5): y_e = Δ tan(…)
        // = 1.22 m; ILOS drives it to zero.
        let crab = libm_free_asin(0.2);
        let plain_offset = 6.0 * (ComplexField::tan(crab));
        let recent_plain = tp.last[(tp.len - 1) % 200];
        // Measured: plain LOS 4.7e-15 m from the analytic offset, ILOS 3.1e-11 m at most over
        // its last 20 s.
        assert!(
            (recent_plain - plain_offset).abs() < 5e-14,
            "{recent_plain} vs {plain_offset}"
        );
        assert!(
            ti.max_abs_recent() < 5e-10,
            "ILOS offset {}",
            ti.max_abs_recent()
        );
    }

    /// What a turn-rate-limited point vehicle does on `path`: speed `u` through the water,
    /// heading turned towards the command at most `rate` rad/s, current (cn, ce), starting at
    /// waypoint 0 heading `psi0`. Besides the follower's own integral, a shadow integral
    /// advances by the same law at every step, ungated (what the integral would have wound up
    /// to without [`INTEGRAL_COURSE_GATE_RAD`]); both are read at the end of each leg.
    struct Flight {
        track: alloc_free::Track,
        out: LosOutput,
        /// Per leg (index of its target waypoint): the largest |y_e| on it, the follower's
        /// integral and the shadow integral at its end (or at the end of the flight).
        legs: [(f64, f64, f64); 8],
    }

    fn fly_turning(
        los: &mut LineOfSight,
        path: &[Waypoint],
        u: f64,
        rate: f64,
        current: (f64, f64),
        psi0: f64,
        t: f64,
    ) -> Flight {
        let dt = 0.1;
        let (mut n, mut e, mut psi) = (path[0].north_m, path[0].east_m, psi0);
        let mut track = alloc_free::Track::default();
        let mut legs = [(0.0f64, 0.0f64, 0.0f64); 8];
        let mut shadow = 0.0;
        let mut target = los.target();
        let mut out = los.update(path, n, e, dt);
        for k in 0..(t / dt) as usize {
            out = los.update(path, n, e, dt);
            if out.target != target {
                target = out.target;
                shadow = 0.0;
            }
            if out.complete {
                break;
            }
            let ye = out.cross_track_m;
            let delta = los.config.lookahead_m;
            let arg = ye + los.config.kappa * shadow;
            shadow += dt * delta * ye / (delta * delta + arg * arg);
            let leg = &mut legs[out.target];
            leg.0 = leg.0.max(ye.abs());
            leg.1 = los.integral;
            leg.2 = shadow;
            let step = wrap_pi(out.heading_rad - psi);
            psi = wrap_pi(psi + step.clamp(-rate * dt, rate * dt));
            n += dt * (u * ComplexField::cos(psi) + current.0);
            e += dt * (u * ComplexField::sin(psi) + current.1);
            track.push(k as f64 * dt, ye, out.target);
        }
        Flight { track, out, legs }
    }

    #[test]
    fn the_course_gate_keeps_a_turn_overshoot_out_of_the_integral_and_a_current_is_still_removed() {
        // 1.5 m/s, at most 6 deg/s of turn (a turning radius of 14 m, over twice the 6 m
        // lookahead): north 100 m, then a 90 deg turn onto a 300 m leg east, overshooting it.
        let path = [wp(0.0, 0.0), wp(100.0, 0.0), wp(100.0, 300.0)];
        let cfg = LosConfig {
            lookahead_m: 6.0,
            kappa: 0.5,
        };
        let rate = 6.0f64.to_radians();
        let mut los = LineOfSight::new(cfg).unwrap();
        let f = fly_turning(&mut los, &path, 1.5, rate, (0.0, 0.0), 0.0, 200.0);
        assert_eq!(f.out.target, 2, "{:?}", f.out);
        let (overshoot, integral, shadow) = f.legs[2];
        // Measured: the turn overshoots the east leg by 9.35 m; ungated, the integral would
        // have wound up to -5.42 m on it (an offset of κ y_int = 2.7 m to unwind), gated it
        // ends at -6.3e-6 m, and |y_e| over the last 20 s is at most 1.06e-5 m.
        assert!(overshoot > 5.0, "no overshoot to test: {overshoot} m");
        assert!(
            shadow < -2.0,
            "the turn would not have wound up the integral: {shadow}"
        );
        assert!(integral.abs() < 1e-4, "gated integral {integral} m");
        assert!(
            f.track.max_abs_recent() < 2e-4,
            "lasting offset {} m",
            f.track.max_abs_recent()
        );

        // The same flight in a 0.3 m/s current to the north (across the east leg): the
        // integral still takes the crab angle's offset out. At rest on the leg the command
        // must be the crab angle asin(0.3/1.5) to port: κ y_int = −Δ tan(crab).
        let mut los = LineOfSight::new(cfg).unwrap();
        let f = fly_turning(&mut los, &path, 1.5, rate, (0.3, 0.0), 0.0, 200.0);
        assert_eq!(f.out.target, 2, "{:?}", f.out);
        let (overshoot, integral, shadow) = f.legs[2];
        let expected = -6.0 * ComplexField::tan(libm_free_asin(0.2)) / 0.5;
        // Measured: overshoot 14.06 m, the ungated integral would be -9.39 m, the gated one
        // is 5.9e-6 m from −Δ tan(crab)/κ = −2.449 m, and |y_e| over the last 20 s is at most
        // 3.5e-5 m.
        assert!(overshoot > 5.0, "no overshoot to test: {overshoot} m");
        assert!(
            shadow < -5.0,
            "the turn would not have wound up the integral: {shadow}"
        );
        assert!(
            (integral - expected).abs() < 1e-4,
            "integral {integral} m, the crab needs {expected} m"
        );
        assert!(
            f.track.max_abs_recent() < 7e-4,
            "lasting offset {} m",
            f.track.max_abs_recent()
        );
    }

    fn libm_free_asin(x: f64) -> f64 {
        RealField::atan2(x, ComplexField::sqrt(1.0 - x * x))
    }

    #[test]
    fn legs_switch_at_the_acceptance_circle_and_the_mission_completes() {
        let path = [
            wp(0.0, 0.0),
            wp(100.0, 0.0),
            wp(100.0, 100.0),
            wp(0.0, 100.0),
        ];
        let mut los = LineOfSight::new(LosConfig {
            lookahead_m: 8.0,
            kappa: 0.2,
        })
        .unwrap();
        let (_, out) = fly(&mut los, &path, 1.5, (0.0, 0.0), 600.0);
        assert!(out.complete && out.target == 3, "{out:?}");
    }

    #[test]
    fn bad_inputs_give_a_finite_command() {
        assert!(LineOfSight::new(LosConfig {
            lookahead_m: 0.0,
            kappa: 0.0
        })
        .is_none());
        assert!(LineOfSight::new(LosConfig {
            lookahead_m: 5.0,
            kappa: f64::NAN
        })
        .is_none());
        let mut los = LineOfSight::new(LosConfig {
            lookahead_m: 5.0,
            kappa: 0.3,
        })
        .unwrap();
        let path = [wp(0.0, 0.0), wp(100.0, 0.0)];
        for (n, e, dt) in [
            (f64::NAN, 0.0, 0.1),
            (0.0, f64::INFINITY, 0.1),
            (10.0, 1.0, f64::NAN),
            (10.0, 1e300, 0.1),
        ] {
            let out = los.update(&path, n, e, dt);
            assert!(
                out.heading_rad.is_finite() && out.cross_track_m.is_finite(),
                "{out:?}"
            );
        }
        let out = los.update(&path[..1], 0.0, 0.0, 0.1);
        assert!(out.complete);
    }
}
