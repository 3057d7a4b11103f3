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
//!   an episode whose error (wrapped, for the heading) has grown by [`FAST_GROWTH`]
//!   thresholds counts at once (a spin away from the reference is not given the set time);
//!   a step of the reference by at least the threshold (an unshaped command) starts the
//!   episodes again, since the error it makes is not the vehicle's doing;
//! - a sample that is not finite.
//!
//! And one criterion of degraded tracking, which is not a loss of control: the heading or
//! depth error held above its hold limit (by default 5°, 0.5 m) for longer than the hold
//! time against a still reference without converging (an episode restarts whenever the
//! error has fallen by the hysteresis since it began): a fin stuck at its stop, a current
//! the law cannot cancel. [`Violations::is_loss`] tells the two kinds apart.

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
    /// The wrapped |heading error| above which, held for `hold_time_s` against a still
    /// reference, tracking counts as degraded, rad.
    pub heading_hold_rad: f64,
    /// The |depth error| above which, held for `hold_time_s` against a still reference,
    /// tracking counts as degraded, m.
    pub depth_hold_m: f64,
    /// How long an error may stay above its hold limit, s.
    pub hold_time_s: f64,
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
    /// The heading hold limit of the defaults, rad (5°).
    pub const HEADING_HOLD_RAD: f64 = 5.0 * core::f64::consts::PI / 180.0;
    /// The depth hold limit of the defaults, m.
    pub const DEPTH_HOLD_M: f64 = 0.5;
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
    /// The heading reference, rad (any turn): a jump of at least the heading threshold
    /// between samples (a new step command) starts new episodes.
    pub heading_ref_rad: f64,
    /// The depth reference, m: a jump of at least the depth threshold starts new episodes.
    pub depth_ref_m: f64,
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
    /// The heading error stayed above its hold limit for longer than the hold time
    /// (degraded tracking, not a loss of control).
    pub const HEADING_NOT_HELD: Violations = Violations(1 << 9);
    /// The depth error stayed above its hold limit for longer than the hold time
    /// (degraded tracking, not a loss of control).
    pub const DEPTH_NOT_HELD: Violations = Violations(1 << 10);
    /// The criteria of degraded tracking (the others are losses of control).
    pub const DEGRADED: Violations = Violations((1 << 9) | (1 << 10));
    /// Every criterion, in the order of [`Violations::reason`].
    pub const ALL: [Violations; 11] = [
        Violations::PITCH,
        Violations::ROLL,
        Violations::SHALLOW,
        Violations::SURFACE,
        Violations::DEEP,
        Violations::SLOW,
        Violations::HEADING_DIVERGING,
        Violations::DEPTH_DIVERGING,
        Violations::INVALID,
        Violations::HEADING_NOT_HELD,
        Violations::DEPTH_NOT_HELD,
    ];

    /// Whether a criterion of `self` is a loss of control (any but [`Violations::DEGRADED`]'s).
    pub fn is_loss(self) -> bool {
        !self.without(Violations::DEGRADED).is_empty()
    }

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
            Violations::HEADING_NOT_HELD => "heading not held",
            Violations::DEPTH_NOT_HELD => "depth not held",
            _ => "",
        }
    }
}

/// A growth of this many thresholds within one episode counts at once, however short the
/// episode (50° of heading, 5 m of depth with the defaults): no follower of a still reference
/// moves that far away from it.
pub const FAST_GROWTH: f64 = 5.0;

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
        // A fast divergence (a spin, a plunge) counts at once: the error, as the autopilot
        // sees it (wrapped for an angle), has grown by FAST_GROWTH thresholds in the episode.
        let seen = if angle { wrap_error(e).abs() } else { a };
        (self.time > limit_s && self.peak - self.start >= min)
            || seen - self.start >= FAST_GROWTH * min
    }
}

/// How long an error has stayed above its hold limit against a still reference without
/// converging: an episode restarts whenever |error| falls by the hysteresis below where it
/// began (a slow but steady convergence is progress, not a held error).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Hold {
    time: f64,
    /// |error| where the episode began (0: none).
    anchor: f64,
    /// The largest |error| of the episode, for the report.
    peak: f64,
}

impl Hold {
    /// Advance with |error| `a` over `dt`; whether it has stayed above `limit` for longer
    /// than `limit_s`, never falling by `hyst` below the episode's start.
    fn update(
        &mut self,
        a: f64,
        still: bool,
        dt: f64,
        (limit, hyst): (f64, f64),
        limit_s: f64,
    ) -> bool {
        if !still || a <= limit {
            *self = Hold::default();
            return false;
        }
        if self.anchor == 0.0 || a < self.anchor - hyst {
            *self = Hold {
                time: 0.0,
                anchor: a,
                peak: a,
            };
        }
        self.peak = self.peak.max(a);
        self.time += dt;
        self.time > limit_s
    }
}

/// The monitor's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnvelopeMonitor {
    limits: EnvelopeLimits,
    heading: Growth,
    depth: Growth,
    heading_hold: Hold,
    depth_hold: Hold,
    /// The references of the last sample (`None` before the first).
    last_refs: Option<(f64, f64)>,
    active: Violations,
}

impl EnvelopeMonitor {
    /// A monitor with these limits.
    pub fn new(limits: EnvelopeLimits) -> Self {
        EnvelopeMonitor {
            limits,
            heading: Growth::default(),
            depth: Growth::default(),
            heading_hold: Hold::default(),
            depth_hold: Hold::default(),
            last_refs: None,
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
        self.heading_hold = Hold::default();
        self.depth_hold = Hold::default();
        self.last_refs = None;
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

    /// How long the current heading and depth growth episodes have lasted, s (0 when none):
    /// a flagged episode shorter than the growth time was a fast divergence.
    pub fn growth_times(&self) -> (f64, f64) {
        (self.heading.time, self.depth.time)
    }

    /// The largest |heading error| (wrapped, rad) and |depth error| (m) of the current
    /// episodes above the hold limits (0 when below them), for the report.
    pub fn held_errors(&self) -> (f64, f64) {
        (self.heading_hold.peak, self.depth_hold.peak)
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
            && s.depth_ref_rate_mps.is_finite()
            && s.heading_ref_rad.is_finite()
            && s.depth_ref_m.is_finite();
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
        // A step of the reference (an unshaped command) is movement too: the error it makes
        // is not growth, so the episodes start again from it.
        let (heading_jump, depth_jump) = match self.last_refs {
            Some((h, d)) => (
                wrap_pi(s.heading_ref_rad - h).abs() >= l.heading_error_min_rad,
                (s.depth_ref_m - d).abs() >= l.depth_error_min_m,
            ),
            None => (false, false),
        };
        self.last_refs = Some((s.heading_ref_rad, s.depth_ref_m));
        let heading_moving =
            heading_jump || s.heading_ref_rate_radps.abs() > l.heading_rate_still_radps;
        let depth_moving = depth_jump || s.depth_ref_rate_mps.abs() > l.depth_rate_still_mps;
        let h = self.heading.update(
            s.heading_error_rad,
            true,
            heading_moving,
            dt,
            l.heading_error_min_rad,
            l.heading_hysteresis_rad,
            l.growth_time_s,
        );
        flag(&mut v, h, Violations::HEADING_DIVERGING);
        let d = self.depth.update(
            s.depth_error_m,
            false,
            depth_moving,
            dt,
            l.depth_error_min_m,
            l.depth_hysteresis_m,
            l.growth_time_s,
        );
        flag(&mut v, d, Violations::DEPTH_DIVERGING);
        let hh = self.heading_hold.update(
            wrap_error(s.heading_error_rad).abs(),
            !heading_moving,
            dt,
            (l.heading_hold_rad, l.heading_hysteresis_rad),
            l.hold_time_s,
        );
        flag(&mut v, hh, Violations::HEADING_NOT_HELD);
        let dh = self.depth_hold.update(
            s.depth_error_m.abs(),
            !depth_moving,
            dt,
            (l.depth_hold_m, l.depth_hysteresis_m),
            l.hold_time_s,
        );
        flag(&mut v, dh, Violations::DEPTH_NOT_HELD);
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
            heading_hold_rad: EnvelopeLimits::HEADING_HOLD_RAD,
            depth_hold_m: EnvelopeLimits::DEPTH_HOLD_M,
            hold_time_s: EnvelopeLimits::GROWTH_TIME_S,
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
            heading_ref_rad: 0.0,
            depth_ref_m: 5.0,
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
        // Circling at 5°/s against a fixed reference: the error reaches 10° at t = 2 s and has
        // grown by 50° (FAST_GROWTH thresholds) at t = 12 s: flagged then, not 30 s later
        // (measured: t = 12.0 s; 12.1 s if the 120 sums of 0.1 fall short).
        // Drifting at 1°/s: 10° at t = 10 s, 40° when the episode has lasted 30 s (t = 40 s),
        // below the fast growth: flagged by the set time (300 sums of 0.1 exceed 30 by
        // rounding: measured t = 39.9 s).
        for (rate, lo, hi) in [(5.0, 11.95, 12.15), (1.0, 39.85, 40.05)] {
            let mut m = EnvelopeMonitor::new(limits());
            let mut flagged = None;
            for k in 0..1000 {
                let t = k as f64 * dt;
                let mut s = level();
                s.heading_error_rad = wrap_pi((rate * t).to_radians());
                if m.update(&s, dt).contains(Violations::HEADING_DIVERGING) {
                    flagged = Some(t);
                    break;
                }
            }
            let t = flagged.expect("circling flagged");
            assert!((lo..=hi).contains(&t), "{rate} deg/s: {t}");
        }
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
        // A heading error held at 11° (what a cross current could leave an LQR) for 200 s:
        // not growing, never a loss of control; tracking is degraded once it has been held
        // above 5° for more than 30 s: at the 300th call (k = 299), where 300 sums of 0.1 s
        // exceed 30 by rounding (measured).
        let mut m = EnvelopeMonitor::new(limits());
        let mut degraded = None;
        for k in 0..2000 {
            let mut s = level();
            s.heading_error_rad = 11f64.to_radians();
            let v = m.update(&s, 0.1);
            assert!(!v.is_loss(), "{v:?}");
            if !v.is_empty() && degraded.is_none() {
                assert_eq!(v, Violations::HEADING_NOT_HELD);
                assert!((m.held_errors().0 - 11f64.to_radians()).abs() < 1e-12);
                degraded = Some(k);
            }
        }
        assert_eq!(degraded, Some(299));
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

    #[test]
    fn a_held_error_is_degraded_and_a_slow_convergence_is_not() {
        let dt = 0.1;
        // A depth error decaying from 20 m with a 20 s time constant (an unshaped dive):
        // above 0.5 m until t = 74 s, but it keeps falling by more than 0.2 m per 30 s
        // until then, so it is never held.
        let mut m = EnvelopeMonitor::new(limits());
        for k in 0..2000 {
            let t = k as f64 * dt;
            let mut s = level();
            s.depth_error_m = 20.0 * (-t / 20.0).exp();
            assert!(m.update(&s, dt).is_empty(), "at {t}");
        }
        // 0.6 m, shrinking by 0.1 m per 30 s (less than the 0.2 m hysteresis): held.
        let mut m = EnvelopeMonitor::new(limits());
        let mut first = None;
        for k in 0..1000 {
            let t = k as f64 * dt;
            let mut s = level();
            s.depth_error_m = -(0.6 - 0.1 * t / 30.0);
            let v = m.update(&s, dt);
            if v.contains(Violations::DEPTH_NOT_HELD) && first.is_none() {
                assert!(!v.is_loss());
                first = Some(t);
            }
        }
        // More than 30 s of 0.1 s calls: measured at t = 29.9 s (300 sums exceed 30).
        let t = first.expect("held");
        assert!((29.85..=30.05).contains(&t), "{t}");
        // Below the limit, or with the reference moving, never.
        let mut m = EnvelopeMonitor::new(limits());
        for k in 0..1000 {
            let mut s = level();
            s.depth_error_m = if k % 2 == 0 { 0.5 } else { 3.0 };
            s.depth_ref_rate_mps = if k % 2 == 0 { 0.0 } else { 0.4 };
            assert!(m.update(&s, dt).is_empty());
        }
        assert!(Violations::PITCH.with(Violations::DEPTH_NOT_HELD).is_loss());
        assert!(!Violations::DEGRADED.is_loss());
        assert_eq!(Violations::HEADING_NOT_HELD.reason(), "heading not held");
    }

    #[test]
    fn a_new_step_command_is_not_a_fast_growth() {
        // Without shaping the reference rate is 0: a 10 m step while 1.45 m off, or a 90°
        // step while 40° off, jumps the error by more than five thresholds in one sample. It
        // must start a new episode, not count as growth (the reviewer's cases).
        let dt = 0.1;
        for heading in [false, true] {
            let mut m = EnvelopeMonitor::new(limits());
            let mut s = level();
            if heading {
                s.heading_error_rad = 40f64.to_radians();
            } else {
                s.depth_error_m = 1.45;
                s.depth_ref_m = 5.0;
            }
            for _ in 0..10 {
                assert!(m.update(&s, dt).is_empty());
            }
            if heading {
                s.heading_ref_rad = 90f64.to_radians();
                s.heading_error_rad = -50f64.to_radians();
            } else {
                s.depth_ref_m = 15.0;
                s.depth_error_m = -8.55;
            }
            for k in 0..50 {
                assert!(m.update(&s, dt).is_empty(), "heading {heading}, sample {k}");
            }
        }
        // A ramp of small steps (a line of sight's command) is not a jump: a vehicle
        // circling against it is still caught by the fast rule.
        let mut m = EnvelopeMonitor::new(limits());
        let mut flagged = false;
        for k in 0..400 {
            let t = k as f64 * dt;
            let mut s = level();
            s.heading_ref_rad = (0.5 * t).to_radians();
            s.heading_error_rad = wrap_pi((5.0 * t).to_radians());
            flagged |= m.update(&s, dt).contains(Violations::HEADING_DIVERGING);
        }
        assert!(flagged);
    }
}
