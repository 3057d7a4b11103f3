//! The autopilot a vehicle flies: one of the five controllers built from a [`GainSet`], with
//! the line of sight over a waypoint list and the envelope monitor on what it measures, in
//! one allocation-free value (what the C ABI and the MAVLink bridge wrap).
//!
//! Call [`FlightController::update`] every [`FlightController::call_period_s`] (the control
//! period, or its `1/hold` for the L1AC, which adapts at the faster rate). It runs the same
//! autopilot, built by the same [`GainSet`] methods, as the simulator, so a replay of the
//! simulator's controller inputs gives its fin commands bit for bit.

use crate::allocation::{FinHealth, Virtual, N_FINS};
use crate::autopilot::{Autopilot, AutopilotStatus, Command, Measurement, Reference};
use crate::gains::{ControllerKind, GainSet, LoadError};
use crate::guidance::envelope::{EnvelopeMonitor, EnvelopeSample, Violations};
use crate::guidance::los::{LineOfSight, LosConfig, Waypoint};
use crate::guidance::shaping::Shaped;
use crate::l1::L1Plane;
use crate::mrac::MracPlane;
use crate::pid::PidPlane;
use crate::plane::LqrPlane;
use crate::smc::SmcPlane;

/// Most waypoints a mission may have.
pub const MAX_WAYPOINTS: usize = 64;

/// What the vehicle measures (or estimates) at one call, SI units and rad, NED.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FlightInput {
    /// The plane states.
    pub measurement: Measurement,
    /// The commanded depth and heading (ignored while a mission is loaded).
    pub reference: Reference,
    /// North position, m (used by the line of sight only).
    pub north_m: f64,
    /// East position, m (used by the line of sight only).
    pub east_m: f64,
    /// Speed through the water, m/s, for the envelope's low-speed check (non-finite: not
    /// checked; the shaping speed is used instead).
    pub speed_mps: f64,
    /// The measured fin angles, rad, for the fault detector (if the gains have one).
    pub fins_measured_rad: Option<[f64; N_FINS]>,
}

/// One call's result.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightOutput {
    /// The fin commands, rad (fins 1–4).
    pub fins_rad: [f64; N_FINS],
    /// The plane laws' virtual commands before allocation.
    pub demand: Virtual,
    /// What the allocation delivered of them.
    pub delivered: Virtual,
    /// The autopilot's status (saturation, a rejected measurement, a limited reference).
    pub status: AutopilotStatus,
    /// The commands the laws were given: the input's, or the line of sight's.
    pub reference: Reference,
    /// The shaped reference, if shaping is on.
    pub shaped: Option<Shaped>,
    /// Envelope and loss-of-control criteria violated now (on the measured state).
    pub envelope: Violations,
    /// The waypoint the mission is heading for (0 without a mission).
    pub waypoint: usize,
    /// The mission's last waypoint has been reached.
    pub mission_complete: bool,
}

type LqrAp = Autopilot<LqrPlane<4>, LqrPlane<3>, LqrPlane<2>>;
type L1Ap = Autopilot<L1Plane<4>, L1Plane<3>, LqrPlane<2>>;
type MracAp = Autopilot<MracPlane<4>, MracPlane<3>, LqrPlane<2>>;
type PidAp = Autopilot<PidPlane<4>, PidPlane<3>, LqrPlane<2>>;
type SmcAp = Autopilot<SmcPlane<4>, SmcPlane<3>, LqrPlane<2>>;

#[derive(Debug, Clone, Copy)]
#[allow(clippy::large_enum_variant)]
enum Law {
    Lqr(LqrAp),
    L1(L1Ap),
    Mrac(MracAp),
    Pid(PidAp),
    Smc(SmcAp),
}

macro_rules! each {
    ($law:expr, $ap:ident => $body:expr) => {
        match $law {
            Law::Lqr($ap) => $body,
            Law::L1($ap) => $body,
            Law::Mrac($ap) => $body,
            Law::Pid($ap) => $body,
            Law::Smc($ap) => $body,
        }
    };
}

/// A controller ready to fly. See the module documentation.
#[derive(Debug, Clone, Copy)]
pub struct FlightController {
    kind: ControllerKind,
    law: Law,
    control_period_s: f64,
    calls: u32,
    call: u32,
    nominal_speed_mps: f64,
    los_config: LosConfig,
    los: LineOfSight,
    waypoints: [Waypoint; MAX_WAYPOINTS],
    n_waypoints: usize,
    mission_reference: Reference,
    waypoint: usize,
    mission_complete: bool,
    monitor: EnvelopeMonitor,
    envelope: Violations,
}

/// Why a waypoint list was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissionError {
    /// Fewer than two waypoints, or more than [`MAX_WAYPOINTS`].
    Count,
    /// A waypoint with a non-finite coordinate or a radius that is not positive (its index).
    Waypoint(usize),
}

impl FlightController {
    /// Build controller `kind` from `gains` (checked as [`GainSet::from_bytes`] checks it).
    pub fn new(gains: &GainSet, kind: ControllerKind) -> Result<Self, LoadError> {
        gains.check()?;
        let not = LoadError::NotDesigned(kind);
        let law = match kind {
            ControllerKind::Lqr => Law::Lqr(gains.lqr_autopilot().ok_or(not)?),
            ControllerKind::L1ac => Law::L1(gains.l1_autopilot().ok_or(not)?),
            ControllerKind::Mrac => Law::Mrac(gains.mrac_autopilot().ok_or(not)?),
            ControllerKind::Pid => Law::Pid(gains.pid_autopilot().ok_or(not)?),
            ControllerKind::Smc => Law::Smc(gains.smc_autopilot().ok_or(not)?),
        };
        let los = LineOfSight::new(gains.los).ok_or(LoadError::Invalid {
            structure: "LosConfig",
            field: "lookahead_m",
        })?;
        let mut fc = FlightController {
            kind,
            law,
            control_period_s: gains.control_period_s,
            calls: gains.calls_per_period(kind),
            call: 0,
            nominal_speed_mps: gains.shaping.map_or(f64::INFINITY, |s| s.speed_mps),
            los_config: gains.los,
            los,
            waypoints: [Waypoint {
                north_m: 0.0,
                east_m: 0.0,
                depth_m: 0.0,
                radius_m: 1.0,
            }; MAX_WAYPOINTS],
            n_waypoints: 0,
            mission_reference: Reference::default(),
            waypoint: 0,
            mission_complete: false,
            monitor: EnvelopeMonitor::new(gains.envelope),
            envelope: Violations::default(),
        };
        fc.reset();
        Ok(fc)
    }

    /// The controller.
    pub fn kind(&self) -> ControllerKind {
        self.kind
    }

    /// How often to call [`FlightController::update`], s.
    pub fn call_period_s(&self) -> f64 {
        self.control_period_s / self.calls as f64
    }

    /// Fly a mission: the line of sight along `waypoints` (NED, from the first towards the
    /// last) gives the depth and heading commands from the next call on.
    pub fn set_waypoints(&mut self, waypoints: &[Waypoint]) -> Result<(), MissionError> {
        if waypoints.len() < 2 || waypoints.len() > MAX_WAYPOINTS {
            return Err(MissionError::Count);
        }
        for (i, w) in waypoints.iter().enumerate() {
            let ok = w.north_m.is_finite()
                && w.east_m.is_finite()
                && w.depth_m.is_finite()
                && w.radius_m.is_finite()
                && w.radius_m > 0.0;
            if !ok {
                return Err(MissionError::Waypoint(i));
            }
        }
        self.waypoints[..waypoints.len()].copy_from_slice(waypoints);
        self.n_waypoints = waypoints.len();
        self.restart_mission();
        Ok(())
    }

    fn restart_mission(&mut self) {
        // A fresh follower (the configuration was checked at construction).
        if let Some(l) = LineOfSight::new(self.los_config) {
            self.los = l;
        }
        self.waypoint = 0;
        self.mission_complete = false;
        self.call = 0;
    }

    /// Fly the commands of [`FlightInput::reference`] again (no mission).
    pub fn clear_waypoints(&mut self) {
        self.n_waypoints = 0;
        self.restart_mission();
    }

    /// The loaded waypoints.
    pub fn waypoints(&self) -> &[Waypoint] {
        &self.waypoints[..self.n_waypoints]
    }

    /// Declare fin health known (from the vehicle's diagnostics).
    pub fn set_fin_health(&mut self, health: [FinHealth; N_FINS]) {
        each!(&mut self.law, ap => ap.set_fin_health(health))
    }

    /// Start again: every law, the shaper, the mission's progress and the monitor.
    pub fn reset(&mut self) {
        each!(&mut self.law, ap => ap.reset());
        self.monitor.reset();
        self.envelope = Violations::default();
        self.restart_mission();
    }

    /// One call. Never panics; a non-finite or implausible measurement holds the last
    /// command and says so in `status.measurement_rejected`.
    pub fn update(&mut self, input: &FlightInput) -> FlightOutput {
        let first = self.call == 0;
        let dt = self.control_period_s;
        if self.n_waypoints >= 2 && first {
            let o = self.los.update(
                &self.waypoints[..self.n_waypoints],
                input.north_m,
                input.east_m,
                dt,
            );
            self.mission_reference = Reference {
                depth_m: o.depth_m,
                heading_rad: o.heading_rad,
            };
            self.waypoint = o.target;
            self.mission_complete = o.complete;
        }
        let reference = if self.n_waypoints >= 2 {
            self.mission_reference
        } else {
            input.reference
        };
        let m = &input.measurement;
        let (cmd, status, shaped): (Command, AutopilotStatus, Option<Shaped>) = each!(&mut self.law, ap => {
            if let Some(f) = &input.fins_measured_rad {
                ap.observe_fins(f);
            }
            let c = ap.update(m, &reference);
            (c, ap.status(), ap.shaped())
        });
        if first {
            let (href, dref, hrate, drate) = match &shaped {
                Some(s) => (
                    s.heading_rad,
                    s.depth_m,
                    s.heading_rate_radps,
                    s.depth_rate_mps,
                ),
                None => (reference.heading_rad, reference.depth_m, 0.0, 0.0),
            };
            let speed = if input.speed_mps.is_finite() {
                input.speed_mps
            } else {
                self.nominal_speed_mps
            };
            let sample = EnvelopeSample {
                pitch_rad: m.vertical[2],
                roll_rad: m.roll[1],
                depth_m: m.vertical[3],
                speed_mps: speed,
                heading_error_rad: m.horizontal[2] - href,
                depth_error_m: m.vertical[3] - dref,
                heading_ref_rate_radps: hrate,
                depth_ref_rate_mps: drate,
                heading_ref_rad: href,
                depth_ref_m: dref,
            };
            self.envelope = if status.measurement_rejected {
                Violations::INVALID
            } else {
                self.monitor.update(&sample, dt)
            };
        }
        self.call = (self.call + 1) % self.calls.max(1);
        FlightOutput {
            fins_rad: cmd.allocation.fins,
            demand: cmd.demand,
            delivered: cmd.allocation.delivered,
            status,
            reference,
            shaped,
            envelope: self.envelope,
            waypoint: if self.n_waypoints >= 2 {
                self.waypoint
            } else {
                0
            },
            mission_complete: self.n_waypoints >= 2 && self.mission_complete,
        }
    }
}
