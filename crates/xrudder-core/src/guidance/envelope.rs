//! The flight envelope and the loss-of-control monitor: pure, `dt` per call, no allocation,
//! so the same check runs in the simulator and on the vehicle.
//!
//! Each call takes the vehicle's attitude, depth, speed through the water and its errors
//! against the (shaped) reference, and says which criteria are violated now:
//!
//! - |pitch| or |roll| beyond the envelope's limits;
//! - depth above the envelope's minimum (or above the surface), or below its maximum;
//! - speed through the water below the minimum;
//! - the heading error (continuous, so circling keeps growing) or the depth error growing
//!   for longer than the set time while its reference is still: an episode starts when
//!   |error| is above its threshold and lasts while |error| stays within a hysteresis band
//!   below the episode's peak; it counts once it has lasted longer than the set time and the
//!   error has grown by at least the threshold since the episode began (a steady offset, e.g.
//!   a heading error a current leaves, is not a loss); while the reference moves faster than
//!   its "still" rate the episode is reset (a follower lags a moving reference by design; an
//!   error that keeps growing once the reference has stopped is a vehicle out of control);
//! - a sample that is not finite.

use crate::autopilot::wrap_pi;

/// A heading error wrapped to [−π, π): the autopilot takes ψc ← ψ + wrap(ψc − ψ) with
/// wrap(±π) = +π, so an error ψ − ψc of exactly ±π is −π (the vehicle turns to starboard,
/// the error rises towards 0).
fn wrap_error(e: f64) -> f64 {
    -wrap_pi(-e)
}

/// The envelope and the loss-of-control criteria, SI and rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopeLimits {
    /// Largest |pitch|, rad.
    pub pitch_max_rad: f64,
    /// Largest |roll|, rad.
    pub roll_max_rad: f64,
    /// Smallest depth, m (down positive).
    pub depth_min_m: f64,
    /// Largest depth, m (the rated depth; infinite if none).
    pub depth_max_m: f64,
    /// Smallest speed through the water, m/s.
    pub speed_min_mps: f64,
    /// How long an error may keep growing, s.
    pub growth_time_s: f64,
    /// The heading error above which growth counts, rad.
    pub heading_error_min_rad: f64,
    /// The depth error above which growth counts, m.
    pub depth_error_min_m: f64,
    /// How far below its peak an error must fall to end a growth episode (heading, rad).
    pub heading_hysteresis_rad: f64,
    /// How far below its peak an error must fall to end a growth episode (depth, m).
    pub depth_hysteresis_m: f64,
    /// The heading reference counts as still below this rate, rad/s.
    pub heading_rate_still_radps: f64,
    /// The depth reference counts as still below this rate, m/s.
    pub depth_rate_still_mps: f64,
}

/// Defaults of the growth criterion: 30 s, 10° and 1 m, with 2° and 0.2 m of hysteresis.
impl EnvelopeLimits {
    /// The growth time of the defaults, s.
    pub const GROWTH_TIME_S: f64 = 30.0;
    /// The heading threshold of the defaults, rad (10°).
    pub const HEADING_ERROR_MIN_RAD: f64 = 10.0 * core::f64::consts::PI / 180.0;
    /// The depth threshold of the defaults, m.
    pub const DEPTH_ERROR_MIN_M: f64 = 1.0;
    /// The heading hysteresis of the defaults, rad (2°).
    pub const HEADING_HYSTERESIS_RAD: f64 = 2.0 * core::f64::consts::PI / 180.0;
    /// The depth hysteresis of the defaults, m.
    pub const DEPTH_HYSTERESIS_M: f64 = 0.2;
}

/// What the monitor sees at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EnvelopeSample {
    /// Pitch θ, rad.
    pub pitch_rad: f64,
    /// Roll φ, rad.
    pub roll_rad: f64,
    /// Depth, m.
    pub depth_m: f64,
    /// Speed through the water, m/s.
    pub speed_mps: f64,
    /// Heading minus its reference, rad (any turn; it is unwrapped by increments).
    pub heading_error_rad: f64,
    /// Depth minus its reference, m.
    pub depth_error_m: f64,
    /// Rate of the heading reference, rad/s (0 for a step command).
    pub heading_ref_rate_radps: f64,
    /// Rate of the depth reference, m/s.
    pub depth_ref_rate_mps: f64,
}

/// A set of violated criteria (a bit set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
pub struct Violations(pub u16);

impl Violations {
    /// |pitch| beyond the limit.
    pub const PITCH: Violations = Violations(1);
    /// |roll| beyond the limit.
    pub const ROLL: Violations = Violations(1 << 1);
    /// Shallower than the envelope's minimum depth.
    pub const SHALLOW: Violations = Violations(1 << 2);
    /// Above the surface (depth < 0).
    pub const SURFACE: Violations = Violations(1 << 3);
    /// Deeper than the rated depth.
    pub const DEEP: Violations = Violations(1 << 4);
    /// Slower than the minimum speed.
    pub const SLOW: Violations = Violations(1 << 5);
    /// The heading error kept growing for longer than the set time.
    pub const HEADING_DIVERGING: Violations = Violations(1 << 6);
    /// The depth error kept growing for longer than the set time.
    pub const DEPTH_DIVERGING: Violations = Violations(1 << 7);
    /// A sample was not finite.
    pub const INVALID: Violations = Violations(1 << 8);
    /// Every criterion, in the order of [`Violations::reason`].
    pub const ALL: [Violations; 9] = [
        Violations::PITCH,
        Violations::ROLL,
        Violations::SHALLOW,
        Violations::SURFACE,
        Violations::DEEP,
        Violations::SLOW,
        Violations::HEADING_DIVERGING,
        Violations::DEPTH_DIVERGING,
        Violations::INVALID,
    ];

    /// No criterion violated.
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Whether every criterion of `other` is in `self`.
    pub fn contains(self, other: Violations) -> bool {
        self.0 & other.0 == other.0
    }

    /// The criteria of `self` that are not in `other`.
    pub fn without(self, other: Violations) -> Violations {
        Violations(self.0 & !other.0)
    }

    /// The union.
    pub fn with(self, other: Violations) -> Violations {
        Violations(self.0 | other.0)
    }

    /// A short name of a single criterion (empty for a set of several or none).
    pub fn reason(self) -> &'static str {
        match self {
            Violations::PITCH => "pitch beyond the envelope",
            Violations::ROLL => "roll beyond the envelope",
            Violations::SHALLOW => "shallower than the envelope's minimum depth",
            Violations::SURFACE => "above the surface",
            Violations::DEEP => "deeper than the rated depth",
            Violations::SLOW => "speed through the water below the envelope's minimum",
            Violations::HEADING_DIVERGING => "heading error growing",
            Violations::DEPTH_DIVERGING => "depth error growing",
            Violations::INVALID => "non-finite state",
            _ => "",
        }
    }
}

/// One error's growth episode.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Growth {
    /// The continuous error (the heading's unwrapped by increments).
    value: f64,
    /// The last wrapped input (heading only).
    last_input: f64,
    started: bool,
    /// |error| when the episode began.
    start: f64,
    /// Peak |error| of the episode.
    peak: f64,
    /// How long the episode has lasted, s.
    time: f64,
}

impl Growth {
    /// Advance with the error `e` (wrapped for an angle) over `dt`; whether the episode has
    /// lasted longer than `limit_s`.
    #[allow(clippy::too_many_arguments)]
    fn update(
        &mut self,
        e: f64,
        angle: bool,
        moving: bool,
        dt: f64,
        min: f64,
        hyst: f64,
        limit_s: f64,
    ) -> bool {
        if !angle {
            self.value = e;
        } else if !self.started {
            self.value = wrap_error(e);
        } else {
            let w = wrap_error(e);
            if w.abs() < min {
                // Near the reference: anchor the continuous error to the wrapped one, so the
                // turn count of a step's ±π ambiguity cannot accumulate.
                self.value = w;
            } else {
                self.value += wrap_error(e - self.last_input);
            }
        }
        self.started = true;
        self.last_input = e;
        let a = self.value.abs();
        if moving || a < min || a < self.peak - hyst {
            // The reference is on its way (lag is not loss), or the error is below the
            // threshold or falling: a new episode would start from here.
            self.time = 0.0;
            self.peak = if a < min { 0.0 } else { a };
            self.start = self.peak;
            return false;
        }
        if self.time == 0.0 && self.start == 0.0 {
            self.start = a;
        }
        if a > self.peak {
            self.peak = a;
        }
        self.time += dt;
        self.time > limit_s && self.peak - self.start >= min
    }
}

/// The monitor's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopeMonitor {
    limits: EnvelopeLimits,
    heading: Growth,
    depth: Growth,
    active: Violations,
}

impl EnvelopeMonitor {
    /// A monitor with these limits.
    pub fn new(limits: EnvelopeLimits) -> Self {
        EnvelopeMonitor {
            limits,
            heading: Growth::default(),
            depth: Growth::default(),
            active: Violations::default(),
        }
    }

    /// The limits.
    pub fn limits(&self) -> &EnvelopeLimits {
        &self.limits
    }

    /// Forget the growth episodes (e.g. after a new mission starts).
    pub fn reset(&mut self) {
        self.heading = Growth::default();
        self.depth = Growth::default();
        self.active = Violations::default();
    }

    /// The criteria violated at the last call.
    pub fn active(&self) -> Violations {
        self.active
    }

    /// The heading error as the monitor tracks it, unwrapped by increments since the start,
    /// rad (a circling vehicle's keeps growing).
    pub fn heading_error_rad(&self) -> f64 {
        self.heading.value
    }

    /// Check one sample, `dt` after the last; returns the criteria violated now.
    pub fn update(&mut self, s: &EnvelopeSample, dt: f64) -> Violations {
        let l = &self.limits;
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        let finite = s.pitch_rad.is_finite()
            && s.roll_rad.is_finite()
            && s.depth_m.is_finite()
            && s.speed_mps.is_finite()
            && s.heading_error_rad.is_finite()
            && s.depth_error_m.is_finite()
            && s.heading_ref_rate_radps.is_finite()
            && s.depth_ref_rate_mps.is_finite();
        if !finite {
            self.active = Violations::INVALID;
            return self.active;
        }
        let mut v = Violations::default();
        let flag = |v: &mut Violations, cond: bool, f: Violations| {
            if cond {
                *v = v.with(f);
            }
        };
        flag(
            &mut v,
            s.pitch_rad.abs() > l.pitch_max_rad,
            Violations::PITCH,
        );
        flag(&mut v, s.roll_rad.abs() > l.roll_max_rad, Violations::ROLL);
        flag(&mut v, s.depth_m < l.depth_min_m, Violations::SHALLOW);
        flag(&mut v, s.depth_m < 0.0, Violations::SURFACE);
        flag(&mut v, s.depth_m > l.depth_max_m, Violations::DEEP);
        flag(&mut v, s.speed_mps < l.speed_min_mps, Violations::SLOW);
        let h = self.heading.update(
            s.heading_error_rad,
            true,
            s.heading_ref_rate_radps.abs() > l.heading_rate_still_radps,
            dt,
            l.heading_error_min_rad,
            l.heading_hysteresis_rad,
            l.growth_time_s,
        );
        flag(&mut v, h, Violations::HEADING_DIVERGING);
        let d = self.depth.update(
            s.depth_error_m,
            false,
            s.depth_ref_rate_mps.abs() > l.depth_rate_still_mps,
            dt,
            l.depth_error_min_m,
            l.depth_hysteresis_m,
            l.growth_time_s,
        );
        flag(&mut v, d, Violations::DEPTH_DIVERGING);
        self.active = v;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn limits() -> EnvelopeLimits {
        EnvelopeLimits {
            pitch_max_rad: 30f64.to_radians(),
            roll_max_rad: 30f64.to_radians(),
            depth_min_m: 0.5,
            depth_max_m: 100.0,
            speed_min_mps: 0.6,
            growth_time_s: EnvelopeLimits::GROWTH_TIME_S,
            heading_error_min_rad: EnvelopeLimits::HEADING_ERROR_MIN_RAD,
            depth_error_min_m: EnvelopeLimits::DEPTH_ERROR_MIN_M,
            heading_hysteresis_rad: EnvelopeLimits::HEADING_HYSTERESIS_RAD,
            depth_hysteresis_m: EnvelopeLimits::DEPTH_HYSTERESIS_M,
            heading_rate_still_radps: 0.1f64.to_radians(),
            depth_rate_still_mps: 0.02,
        }
    }

    fn level() -> EnvelopeSample {
        EnvelopeSample {
            pitch_rad: 0.0,
            roll_rad: 0.0,
            depth_m: 5.0,
            speed_mps: 1.5,
            heading_error_rad: 0.0,
            depth_error_m: 0.0,
            heading_ref_rate_radps: 0.0,
            depth_ref_rate_mps: 0.0,
        }
    }

    #[test]
    fn each_limit_is_flagged_just_beyond_it_and_not_at_it() {
        let l = limits();
        type Set = fn(&mut EnvelopeSample, f64);
        let cases: [(Set, f64, f64, Violations); 5] = [
            (
                |s, v| s.pitch_rad = v,
                l.pitch_max_rad,
                1e-9,
                Violations::PITCH,
            ),
            (
                |s, v| s.roll_rad = -v,
                l.roll_max_rad,
                1e-9,
                Violations::ROLL,
            ),
            (
                |s, v| s.depth_m = v,
                l.depth_min_m,
                -1e-9,
                Violations::SHALLOW,
            ),
            (|s, v| s.depth_m = v, l.depth_max_m, 1e-9, Violations::DEEP),
            (
                |s, v| s.speed_mps = v,
                l.speed_min_mps,
                -1e-9,
                Violations::SLOW,
            ),
        ];
        for (set, at, beyond, flag) in cases {
            let mut m = EnvelopeMonitor::new(l);
            let mut s = level();
            set(&mut s, at);
            assert!(m.update(&s, 0.1).is_empty(), "{}", flag.reason());
            set(&mut s, at + beyond);
            assert_eq!(m.update(&s, 0.1), flag, "{}", flag.reason());
        }
        let mut m = EnvelopeMonitor::new(l);
        let mut s = level();
        s.depth_m = -0.01;
        assert_eq!(
            m.update(&s, 0.1),
            Violations::SHALLOW.with(Violations::SURFACE)
        );
        s.speed_mps = f64::NAN;
        assert_eq!(m.update(&s, 0.1), Violations::INVALID);
    }

    #[test]
    fn circling_is_caught_after_the_growth_time_and_a_converging_turn_is_not() {
        let dt = 0.1;
        // Circling at 5°/s against a fixed reference: the wrapped error passes ±180° but the
        // unwrapped one keeps growing; it reaches 10° at t = 2 s, each call from then adds
        // its 0.1 s, and the episode must last more than 30 s: flagged at the 301st call
        // (t = 32 s), or the 300th where 300 sums of 0.1 exceed 30 by rounding (measured:
        // t = 31.9 s).
        let mut m = EnvelopeMonitor::new(limits());
        let mut flagged = None;
        for k in 0..1000 {
            let t = k as f64 * dt;
            let mut s = level();
            s.heading_error_rad = wrap_pi((5.0 * t).to_radians());
            if m.update(&s, dt).contains(Violations::HEADING_DIVERGING) {
                flagged = Some(t);
                break;
            }
        }
        let t = flagged.expect("circling flagged");
        assert!((31.85..=32.05).contains(&t), "{t}");
        // A 170° step error that decays (a normal turn) never counts, nor does one that
        // oscillates ±15° with a 20 s period (each rise lasts 10 s < 30 s).
        for shape in [0, 1] {
            let mut m = EnvelopeMonitor::new(limits());
            for k in 0..3000 {
                let t = k as f64 * dt;
                let e = if shape == 0 {
                    170f64.to_radians() * (-t / 20.0).exp()
                } else {
                    15f64.to_radians() * (2.0 * PI * t / 20.0).sin()
                };
                let mut s = level();
                s.heading_error_rad = e;
                assert!(m.update(&s, dt).is_empty(), "shape {shape} at {t}");
            }
        }
    }

    #[test]
    fn a_step_of_exactly_180_degrees_settling_slowly_is_not_growth() {
        // A step command 180° away without shaping: the error ψ − ψc jumps to −π (the
        // autopilot turns to starboard), then rises to 0 over 60 s. The continuous error
        // must fall with it, not climb from +π to 2π.
        let mut m = EnvelopeMonitor::new(limits());
        let dt = 0.1;
        let mut s = level();
        m.update(&s, dt);
        for k in 0..1200 {
            let t = k as f64 * dt;
            s.heading_error_rad = -PI * (1.0 - t / 60.0).max(0.0);
            assert!(m.update(&s, dt).is_empty(), "at {t}");
            assert!(
                m.heading_error_rad() <= 1e-12,
                "at {t}: {}",
                m.heading_error_rad()
            );
        }
        // Started 340° off in the sense of the numbers (350° against 10°): that is −20°.
        let mut m = EnvelopeMonitor::new(limits());
        s.heading_error_rad = 340f64.to_radians();
        m.update(&s, dt);
        assert!((m.heading_error_rad() + 20f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn a_lag_behind_a_moving_reference_is_not_growth() {
        // A depth reference ramping at 0.4 m/s for 60 s that the vehicle follows 4 m behind
        // (the error rising to 4 m and staying there): nothing while it moves; once it
        // stops the error falls (the vehicle catches up) and nothing is flagged.
        let mut m = EnvelopeMonitor::new(limits());
        let dt = 0.1;
        for k in 0..1500 {
            let t = k as f64 * dt;
            let mut s = level();
            let moving = t < 60.0;
            s.depth_ref_rate_mps = if moving { 0.4 } else { 0.0 };
            s.depth_error_m = if moving {
                -4.0 * (1.0 - (-t / 10.0).exp())
            } else {
                -4.0 * (1.0 - (-6.0f64).exp()) * (-(t - 60.0) / 10.0).exp()
            };
            assert!(m.update(&s, dt).is_empty(), "at {t}");
        }
        // The vehicle stops following when the reference stops and the error keeps growing
        // (0.1 m/s from 4 m at t = 60 s): flagged 30 s after the reference stopped, with
        // the error 3 m larger.
        let mut m = EnvelopeMonitor::new(limits());
        let mut first = None;
        for k in 0..1500 {
            let t = k as f64 * dt;
            let mut s = level();
            s.depth_ref_rate_mps = if t < 60.0 { 0.4 } else { 0.0 };
            s.depth_error_m = if t < 60.0 {
                -4.0 * t / 60.0
            } else {
                -4.0 - 0.1 * (t - 60.0)
            };
            if m.update(&s, dt).contains(Violations::DEPTH_DIVERGING) && first.is_none() {
                first = Some(t);
            }
        }
        let t = first.expect("flagged");
        assert!((89.85..=90.15).contains(&t), "{t}");
    }

    #[test]
    fn a_steady_offset_is_not_growth_and_a_drift_is() {
        // A heading error held at 11° (what a cross current leaves an LQR) for 200 s: not
        // growing, never flagged.
        let mut m = EnvelopeMonitor::new(limits());
        for _ in 0..2000 {
            let mut s = level();
            s.heading_error_rad = 11f64.to_radians();
            assert!(m.update(&s, 0.1).is_empty());
        }
        // A depth error drifting from 0 at 0.05 m/s: above 1 m from t = 20 s, grown by 1 m
        // (to 2 m) at t = 40 s, and the episode longer than 30 s after t = 50 s: flagged at
        // the first call past both, 30.5 s into the episode (calls every 0.5 s count their
        // dt from the first, at t = 20 s).
        let mut m = EnvelopeMonitor::new(limits());
        let dt = 0.5;
        let mut first = None;
        for k in 0..200 {
            let t = k as f64 * dt;
            let mut s = level();
            s.depth_error_m = 0.05 * t;
            if m.update(&s, dt).contains(Violations::DEPTH_DIVERGING) && first.is_none() {
                first = Some(t);
            }
        }
        assert_eq!(first, Some(50.0));
        assert_eq!(Violations::DEPTH_DIVERGING.reason(), "depth error growing");
        assert_eq!(Violations::PITCH.with(Violations::ROLL).reason(), "");
    }
}
