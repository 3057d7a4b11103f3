//! `xrudder autopilot`: the core's [`FlightController`] flies a vehicle (or a simulator)
//! that speaks MAVLink.
//!
//! It reads ATTITUDE (roll, pitch, yaw and the body rates), LOCAL_POSITION_NED (position
//! and NED velocity) and SET_POSITION_TARGET_LOCAL_NED (z = depth, yaw = heading). Each
//! pair of ATTITUDE and LOCAL_POSITION_NED with the same `time_boot_ms`, newer than the last
//! pair, is one controller call: the answer is one HIL_ACTUATOR_CONTROLS stamped with that
//! time, controls[0..4] = fin commands / fin limit. A HEARTBEAT goes out every second. When
//! no state has come for the link time-out, the last command computed from an accepted
//! measurement is held: sent again every call period, with the heartbeat's state CRITICAL,
//! until the states come back. docs/deploy.md § MAVLink has the message tables.

use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use xrudder_core::autopilot::{Measurement, Reference};
use xrudder_core::flight::{FlightController, FlightInput, FlightOutput};

use crate::link::{heartbeat, Counts, Link, LinkError};

/// The controller the bridge calls: the core's [`FlightController`] with the fin limit of
/// its gains (the scale of HIL_ACTUATOR_CONTROLS).
#[derive(Debug, Clone)]
pub struct Controller {
    /// The controller.
    pub flight: FlightController,
    /// The fin limit, rad: a control of ±1 is ± this angle.
    pub fin_limit_rad: f64,
}

/// What the bridge has of the vehicle's state at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSample {
    /// `time_boot_ms` of both messages.
    pub time_ms: u32,
    /// ATTITUDE.
    pub attitude: ATTITUDE_DATA,
    /// LOCAL_POSITION_NED.
    pub position: LOCAL_POSITION_NED_DATA,
}

/// The controller's input from one state sample and the reference: the plane states from
/// the f32 fields (NED velocity turned into the body frame for sway and heave).
pub fn flight_input(s: &StateSample, reference: Reference) -> FlightInput {
    let a = &s.attitude;
    let p = &s.position;
    let (phi, theta, psi) = (f64::from(a.roll), f64::from(a.pitch), f64::from(a.yaw));
    let r = ned_from_body(phi, theta, psi);
    let v_ned = nalgebra::Vector3::new(f64::from(p.vx), f64::from(p.vy), f64::from(p.vz));
    let v_b = r.transpose() * v_ned;
    FlightInput {
        measurement: Measurement {
            vertical: nalgebra::Vector4::new(
                v_b[2],
                f64::from(a.pitchspeed),
                theta,
                f64::from(p.z),
            ),
            horizontal: nalgebra::Vector3::new(v_b[1], f64::from(a.yawspeed), psi),
            roll: nalgebra::Vector2::new(f64::from(a.rollspeed), phi),
        },
        reference,
        north_m: f64::from(p.x),
        east_m: f64::from(p.y),
        speed_mps: v_b.norm(),
        fins_measured_rad: None,
    }
}

/// The rotation from body to NED for roll, pitch, yaw (ZYX).
pub fn ned_from_body(phi: f64, theta: f64, psi: f64) -> nalgebra::Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    nalgebra::Matrix3::new(
        cp * ct,
        cp * st * sf - sp * cf,
        cp * st * cf + sp * sf,
        sp * ct,
        sp * st * sf + cp * cf,
        sp * st * cf - cp * sf,
        -st,
        ct * sf,
        ct * cf,
    )
}

/// The controls of a command: fins / limit, as f32, in ±1.
pub fn controls(fins_rad: &[f64; 4], limit_rad: f64) -> [f32; 16] {
    let mut c = [0.0f32; 16];
    for i in 0..4 {
        c[i] = (fins_rad[i] / limit_rad).clamp(-1.0, 1.0) as f32;
    }
    c
}

/// A setpoint from SET_POSITION_TARGET_LOCAL_NED: the depth and heading if the frame is
/// LOCAL_NED, z and yaw are used by the type mask and both are finite.
pub fn setpoint(s: &SET_POSITION_TARGET_LOCAL_NED_DATA) -> Option<Reference> {
    let mask = s.type_mask.bits();
    let z_used = mask & 0x004 == 0;
    let yaw_used = mask & 0x400 == 0;
    if s.coordinate_frame != MavFrame::MAV_FRAME_LOCAL_NED
        || !z_used
        || !yaw_used
        || !s.z.is_finite()
        || !s.yaw.is_finite()
    {
        return None;
    }
    Some(Reference {
        depth_m: f64::from(s.z),
        heading_rad: f64::from(s.yaw),
    })
}

/// How the bridge runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutopilotOptions {
    /// No state for this long (wall clock) is a lost link: the last safe command is held, s.
    pub link_timeout_s: f64,
    /// Stop after this long (wall clock), s; `None`: run until killed.
    pub duration_s: Option<f64>,
    /// Stop after this many controller calls; `None`: no limit.
    pub max_calls: Option<u64>,
}

impl Default for AutopilotOptions {
    fn default() -> Self {
        AutopilotOptions {
            link_timeout_s: 1.0,
            duration_s: None,
            max_calls: None,
        }
    }
}

/// How an autopilot run went.
#[derive(Debug, Clone, PartialEq)]
pub struct AutopilotSummary {
    /// Controller calls (commands sent from fresh states).
    pub calls: u64,
    /// Calls whose measurement the core rejected (it held its last command).
    pub measurement_rejected: u64,
    /// Commands sent again while the link was lost.
    pub held: u64,
    /// Times the link was lost.
    pub link_losses: u64,
    /// In-bridge latency of each call, from the datagram's arrival to the command's send, s.
    pub latencies_s: Vec<f64>,
    /// What the link received and dropped.
    pub counts: Counts,
}

impl AutopilotSummary {
    /// The median and the 99th percentile of the latencies, s (NaN without calls).
    pub fn latency_median_p99(&self) -> (f64, f64) {
        let mut v = self.latencies_s.clone();
        if v.is_empty() {
            return (f64::NAN, f64::NAN);
        }
        v.sort_by(f64::total_cmp);
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        (q(0.5), q(0.99))
    }
}

impl std::fmt::Display for AutopilotSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (m, p) = self.latency_median_p99();
        writeln!(
            f,
            "autopilot: {} calls, {} measurements rejected, {} link losses, {} held commands sent",
            self.calls, self.measurement_rejected, self.link_losses, self.held
        )?;
        writeln!(
            f,
            "  latency message in -> command out: median {:.1} us, p99 {:.1} us",
            m * 1e6,
            p * 1e6
        )?;
        writeln!(f, "  link: {}", self.counts)
    }
}

/// The bridge's state between messages (no I/O): what a replay drives too.
#[derive(Debug, Clone)]
pub struct Bridge {
    ctrl: Controller,
    attitude: Option<ATTITUDE_DATA>,
    position: Option<LOCAL_POSITION_NED_DATA>,
    last_time_ms: Option<u32>,
    reference: Option<Reference>,
    /// The last command from an accepted measurement.
    pub last_safe: Option<[f64; 4]>,
}

impl Bridge {
    /// A bridge around `ctrl`, reset.
    pub fn new(mut ctrl: Controller) -> Self {
        ctrl.flight.reset();
        Bridge {
            ctrl,
            attitude: None,
            position: None,
            last_time_ms: None,
            reference: None,
            last_safe: None,
        }
    }

    /// The fin limit, rad.
    pub fn fin_limit_rad(&self) -> f64 {
        self.ctrl.fin_limit_rad
    }

    /// The controller's call period, s.
    pub fn call_period_s(&self) -> f64 {
        self.ctrl.flight.call_period_s()
    }

    /// Take one message; a complete, new state sample gives a controller call: its time
    /// stamp, input and output.
    pub fn take(
        &mut self,
        msg: &MavMessage,
        counts: &mut Counts,
    ) -> Option<(u32, FlightInput, FlightOutput)> {
        match msg {
            MavMessage::ATTITUDE(a) => {
                if self.last_time_ms.is_some_and(|t| a.time_boot_ms <= t) {
                    counts.stale += 1;
                    return None;
                }
                self.attitude = Some(a.clone());
            }
            MavMessage::LOCAL_POSITION_NED(p) => {
                if self.last_time_ms.is_some_and(|t| p.time_boot_ms <= t) {
                    counts.stale += 1;
                    return None;
                }
                self.position = Some(p.clone());
            }
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(s) => {
                match setpoint(s) {
                    Some(r) => self.reference = Some(r),
                    None => counts.rejected += 1,
                }
                return None;
            }
            // A heartbeat, and what a simulator sends besides the state (xrudder sil's
            // sensors and state quaternion), are not used and not anomalies.
            MavMessage::HEARTBEAT(_)
            | MavMessage::HIL_SENSOR(_)
            | MavMessage::HIL_STATE_QUATERNION(_)
            | MavMessage::HIL_GPS(_) => return None,
            _ => {
                counts.unexpected += 1;
                return None;
            }
        }
        let (a, p) = (self.attitude.clone()?, self.position.clone()?);
        if a.time_boot_ms != p.time_boot_ms {
            return None;
        }
        let (z, yaw) = (p.z, a.yaw);
        let sample = StateSample {
            time_ms: a.time_boot_ms,
            attitude: a,
            position: p,
        };
        // Until a setpoint arrives, hold the depth and heading of the first state.
        let reference = *self.reference.get_or_insert(Reference {
            depth_m: f64::from(z),
            heading_rad: f64::from(yaw),
        });
        let input = flight_input(&sample, reference);
        let out = self.ctrl.flight.update(&input);
        self.last_time_ms = Some(sample.time_ms);
        self.attitude = None;
        self.position = None;
        if !out.status.measurement_rejected {
            self.last_safe = Some(out.fins_rad);
        }
        Some((sample.time_ms, input, out))
    }
}

/// The HIL_ACTUATOR_CONTROLS of a command at `time_ms`.
pub fn actuator_message(time_ms: u32, fins_rad: &[f64; 4], limit_rad: f64) -> MavMessage {
    MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
        time_usec: u64::from(time_ms) * 1000,
        flags: HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP,
        controls: controls(fins_rad, limit_rad),
        mode: MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED | MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED,
    })
}

/// Fly the vehicle on `link` with `ctrl`.
pub fn run(
    ctrl: Controller,
    link: &mut Link,
    opt: &AutopilotOptions,
) -> Result<AutopilotSummary, LinkError> {
    let mut bridge = Bridge::new(ctrl);
    let limit = bridge.fin_limit_rad();
    let period = Duration::from_secs_f64(bridge.call_period_s().max(1e-3));
    let link_timeout = Duration::from_secs_f64(opt.link_timeout_s.max(1e-3));
    let start = Instant::now();
    let end = opt
        .duration_s
        .map(|d| start + Duration::from_secs_f64(d.max(0.0)));
    let mut summary = AutopilotSummary {
        calls: 0,
        measurement_rejected: 0,
        held: 0,
        link_losses: 0,
        latencies_s: Vec::new(),
        counts: Counts::default(),
    };
    let mut rx = Vec::new();
    let mut next_heartbeat = start;
    let mut last_state: Option<Instant> = None;
    let mut last_time_ms = 0u32;
    let mut lost = false;
    let mut next_hold = start;
    loop {
        let now = Instant::now();
        if end.is_some_and(|e| now >= e) || opt.max_calls.is_some_and(|n| summary.calls >= n) {
            break;
        }
        if let Some(ls) = last_state {
            if !lost && now.duration_since(ls) > link_timeout {
                lost = true;
                summary.link_losses += 1;
                next_hold = now;
                next_heartbeat = now;
            }
        }
        if now >= next_heartbeat {
            let st = if lost {
                MavState::MAV_STATE_CRITICAL
            } else {
                MavState::MAV_STATE_ACTIVE
            };
            link.send(&[heartbeat(st)])?;
            next_heartbeat = now + Duration::from_secs(1);
        }
        if lost && now >= next_hold {
            if let Some(f) = bridge.last_safe {
                link.send(&[actuator_message(last_time_ms, &f, limit)])?;
                summary.held += 1;
            }
            next_hold = now + period;
        }
        let mut until = next_heartbeat;
        if lost {
            until = until.min(next_hold);
        } else if let Some(ls) = last_state {
            until = until.min(ls + link_timeout + Duration::from_micros(1));
        }
        if let Some(e) = end {
            until = until.min(e);
        }
        if !link.recv(until, &mut rx)? {
            continue;
        }
        let arrived = Instant::now();
        for (_, m) in rx.drain(..) {
            if let Some((t_ms, _, out)) = bridge.take(&m, &mut link.counts) {
                link.send(&[actuator_message(t_ms, &out.fins_rad, limit)])?;
                summary.latencies_s.push(arrived.elapsed().as_secs_f64());
                summary.calls += 1;
                summary.measurement_rejected += u64::from(out.status.measurement_rejected);
                last_time_ms = t_ms;
                last_state = Some(arrived);
                lost = false;
            }
        }
    }
    summary.counts = link.counts;
    Ok(summary)
}
