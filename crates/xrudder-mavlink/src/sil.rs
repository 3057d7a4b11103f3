//! `xrudder sil`: xrudder is the vehicle simulator of an external autopilot, in lockstep.
//!
//! Per control period T (simulated time t = k·T): one datagram with
//! SET_POSITION_TARGET_LOCAL_NED (the scenario's depth and heading commands), HIL_SENSOR,
//! HIL_STATE_QUATERNION, ATTITUDE and LOCAL_POSITION_NED, all stamped with t; then the simulator waits for
//! one HIL_ACTUATOR_CONTROLS stamped with the same t, maps its controls[0..4] (±1) to the
//! four fin angles (× the vehicle's fin limit) and advances the plant by T. Simulated time
//! moves only when that reply arrives: the run is as fast as the peer and deterministic.
//! docs/deploy.md § MAVLink has the message tables.

use std::time::{Duration, Instant};

use mavlink::dialects::common::*;
use xrudder::sim::log::LogSink;
use xrudder::sim::plant::PlantSim;
use xrudder::sim::runner::envelope_limits;
use xrudder::sim::scenario::Scenario;
use xrudder::vehicle::model::{
    self, State, IP, IPHI, IPSI, IQ, IR, ITHETA, IU, IV, IW, IX, IY, IZ,
};
use xrudder_core::autopilot::wrap_pi;
use xrudder_core::guidance::envelope::{EnvelopeMonitor, EnvelopeSample};

use crate::link::{heartbeat, Counts, Link, LinkError};

/// The highest lockstep rate taken, Hz (1/T): PX4 reports its HIL loop unstable above about
/// 250–300 Hz, so a scenario with T < 4 ms is refused.
pub const MAX_RATE_HZ: f64 = 250.0;

/// The Earth's magnetic field the HIL_SENSOR magnetometer reads, NED, gauss (a mid-latitude
/// field: 0.21 G north, 0.43 G down).
pub const MAG_NED_GAUSS: [f64; 3] = [0.21, 0.0, 0.43];

/// Sea-level air pressure added to the water column, Pa.
pub const AIR_PRESSURE_PA: f64 = 101_325.0;

/// The latitude and longitude of the scenario's NED origin in HIL_STATE_QUATERNION, deg
/// (flat Earth of radius [`EARTH_RADIUS_M`] around it).
pub const ORIGIN_LAT_LON_DEG: (f64, f64) = (0.0, 0.0);

/// The Earth radius of the flat-Earth latitude and longitude, m.
pub const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// Standard gravity for the accelerations in milli-g, m/s².
const G0: f64 = 9.80665;

/// Errors of a SIL run.
#[derive(Debug, thiserror::Error)]
pub enum SilError {
    /// The scenario cannot be flown by the bridge (exit 2).
    #[error("{0}")]
    Scenario(String),
    /// No peer, or the peer stopped answering (exit 1).
    #[error("{0}")]
    Timeout(String),
    /// The link failed.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// The simulator or the log failed.
    #[error(transparent)]
    Sim(#[from] xrudder::Error),
}

/// How the SIL waits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SilOptions {
    /// Longest wall-clock wait for the peer's first message and for each actuator reply, s.
    pub timeout_s: f64,
    /// While waiting for a reply, the period's datagram is sent again this often, s (a lost
    /// datagram does not stall the run; the peer answers a repeat with the same command).
    pub resend_s: f64,
}

impl Default for SilOptions {
    fn default() -> Self {
        SilOptions {
            timeout_s: 10.0,
            resend_s: 0.5,
        }
    }
}

/// How a SIL run went.
#[derive(Debug, Clone, PartialEq)]
pub struct SilSummary {
    /// Rows logged (control periods + 1).
    pub steps: usize,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall-clock time from the first contact to the end, s.
    pub wall_s: f64,
    /// Final depth minus the final depth command, m.
    pub final_depth_error_m: f64,
    /// Final heading minus the final heading command, wrapped, deg.
    pub final_heading_error_deg: f64,
    /// Actuator messages with a control beyond ±1 (clipped).
    pub saturated_steps: usize,
    /// Actuator messages with a non-finite control (the previous command was held).
    pub rejected_steps: usize,
    /// Datagrams sent again while waiting.
    pub resent: usize,
    /// What the link received and dropped.
    pub counts: Counts,
}

impl std::fmt::Display for SilSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "sil: {} steps, {:.1} s simulated in {:.2} s wall",
            self.steps, self.simulated_s, self.wall_s
        )?;
        writeln!(
            f,
            "  final depth error {:.4} m, heading error {:.3} deg; saturated {}, rejected {}, resent {}",
            self.final_depth_error_m,
            self.final_heading_error_deg,
            self.saturated_steps,
            self.rejected_steps,
            self.resent
        )?;
        writeln!(f, "  link: {}", self.counts)
    }
}

/// The time stamp of period `k`, µs.
pub fn time_usec(k: usize, dt_s: f64) -> u64 {
    (k as f64 * dt_s * 1e6).round() as u64
}

/// The attitude quaternion (w, x, y, z) of the body in NED for roll, pitch, yaw (ZYX).
pub fn quaternion(phi: f64, theta: f64, psi: f64) -> [f64; 4] {
    let (sr, cr) = (0.5 * phi).sin_cos();
    let (sp, cp) = (0.5 * theta).sin_cos();
    let (sy, cy) = (0.5 * psi).sin_cos();
    [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
}

/// The period's messages: the setpoint, the sensors, the state, the attitude and the local
/// position, stamped with `t_us`. `fins` are the commands held over the last period (for
/// the acceleration the accelerometer reads).
pub fn state_messages(
    sim: &PlantSim,
    t_us: u64,
    fins: &[f64; 4],
    depth_cmd_m: f64,
    heading_cmd_rad: f64,
) -> [MavMessage; 5] {
    let x: &State = sim.state();
    let veh = sim.vehicle();
    let r = model::ned_from_body(x[IPHI], x[ITHETA], x[IPSI]);
    let rt = r.transpose();
    let nu = nalgebra::Vector3::new(x[IU], x[IV], x[IW]);
    let omega = nalgebra::Vector3::new(x[IP], x[IQ], x[IR]);
    // Specific force in the body: the acceleration (ν̇ + ω × ν, of the plain model in the
    // water now) less gravity.
    let dx = model::derivative(veh, x, fins, &sim.water_ned());
    let nu_dot = nalgebra::Vector3::new(dx[IU], dx[IV], dx[IW]);
    let g_body = rt * nalgebra::Vector3::new(0.0, 0.0, veh.g_mps2);
    let f = nu_dot + omega.cross(&nu) - g_body;
    let mag = rt * nalgebra::Vector3::new(MAG_NED_GAUSS[0], MAG_NED_GAUSS[1], MAG_NED_GAUSS[2]);
    let v_ned = r * nu;
    let speed = sim.speed_through_water_mps();
    let pressure_pa = AIR_PRESSURE_PA + veh.rho_kgm3 * veh.g_mps2 * x[IZ];
    let q = quaternion(x[IPHI], x[ITHETA], x[IPSI]);
    let (lat0, lon0) = ORIGIN_LAT_LON_DEG;
    let lat = lat0 + (x[IX] / EARTH_RADIUS_M).to_degrees();
    let lon = lon0 + (x[IY] / (EARTH_RADIUS_M * lat0.to_radians().cos())).to_degrees();
    let t_ms = (t_us / 1000) as u32;
    let yaw = wrap_pi(x[IPSI]);
    let sat_i16 = |v: f64| v.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16;
    let sat_u16 = |v: f64| v.round().clamp(0.0, u16::MAX as f64) as u16;
    let sensor = MavMessage::HIL_SENSOR(HIL_SENSOR_DATA {
        time_usec: t_us,
        xacc: f[0] as f32,
        yacc: f[1] as f32,
        zacc: f[2] as f32,
        xgyro: x[IP] as f32,
        ygyro: x[IQ] as f32,
        zgyro: x[IR] as f32,
        xmag: mag[0] as f32,
        ymag: mag[1] as f32,
        zmag: mag[2] as f32,
        abs_pressure: (pressure_pa / 100.0) as f32,
        diff_pressure: (0.5 * veh.rho_kgm3 * speed * speed / 100.0) as f32,
        pressure_alt: (-x[IZ]) as f32,
        temperature: 15.0,
        fields_updated: HilSensorUpdatedFlags::from_bits_retain(0x1FFF),
    });
    let state = MavMessage::HIL_STATE_QUATERNION(HIL_STATE_QUATERNION_DATA {
        time_usec: t_us,
        attitude_quaternion: [q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32],
        rollspeed: x[IP] as f32,
        pitchspeed: x[IQ] as f32,
        yawspeed: x[IR] as f32,
        lat: (lat * 1e7).round() as i32,
        lon: (lon * 1e7).round() as i32,
        alt: (-x[IZ] * 1000.0).round() as i32,
        vx: sat_i16(v_ned[0] * 100.0),
        vy: sat_i16(v_ned[1] * 100.0),
        vz: sat_i16(v_ned[2] * 100.0),
        ind_airspeed: sat_u16(speed * 100.0),
        true_airspeed: sat_u16(speed * 100.0),
        xacc: sat_i16(f[0] / G0 * 1000.0),
        yacc: sat_i16(f[1] / G0 * 1000.0),
        zacc: sat_i16(f[2] / G0 * 1000.0),
    });
    let attitude = MavMessage::ATTITUDE(ATTITUDE_DATA {
        time_boot_ms: t_ms,
        roll: x[IPHI] as f32,
        pitch: x[ITHETA] as f32,
        yaw: yaw as f32,
        rollspeed: x[IP] as f32,
        pitchspeed: x[IQ] as f32,
        yawspeed: x[IR] as f32,
    });
    let position = MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
        time_boot_ms: t_ms,
        x: x[IX] as f32,
        y: x[IY] as f32,
        z: x[IZ] as f32,
        vx: v_ned[0] as f32,
        vy: v_ned[1] as f32,
        vz: v_ned[2] as f32,
    });
    let setpoint = setpoint_message(t_ms, depth_cmd_m, heading_cmd_rad);
    // The setpoint first: a peer that acts on the state pair has the period's command.
    [setpoint, sensor, state, attitude, position]
}

/// The type mask of a depth-and-heading setpoint: only z and yaw are used.
pub const SETPOINT_TYPE_MASK: u16 = 0b1001_1111_1011;

/// SET_POSITION_TARGET_LOCAL_NED with z = depth (m, NED: down positive) and yaw = heading
/// (rad, wrapped to ±π), everything else ignored (type mask [`SETPOINT_TYPE_MASK`]).
pub fn setpoint_message(t_ms: u32, depth_m: f64, heading_rad: f64) -> MavMessage {
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms: t_ms,
        x: 0.0,
        y: 0.0,
        z: depth_m as f32,
        vx: 0.0,
        vy: 0.0,
        vz: 0.0,
        afx: 0.0,
        afy: 0.0,
        afz: 0.0,
        yaw: wrap_pi(heading_rad) as f32,
        yaw_rate: 0.0,
        type_mask: PositionTargetTypemask::from_bits_retain(SETPOINT_TYPE_MASK),
        target_system: 0,
        target_component: 0,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
    })
}

/// Check that the bridge can fly `scn`: commands, not waypoints, and a rate within the cap.
pub fn check(scn: &Scenario) -> Result<(), SilError> {
    if !scn.guidance.waypoints.is_empty() {
        return Err(SilError::Scenario(format!(
            "{}: sil flies depth and heading commands only; this scenario has [[waypoints]]",
            scn.source.display()
        )));
    }
    let rate = 1.0 / scn.timing.control_dt_s;
    if rate > MAX_RATE_HZ * (1.0 + 1e-9) {
        return Err(SilError::Scenario(format!(
            "{}: control_dt_s = {} s is a lockstep rate of {rate:.0} Hz, above the cap of {MAX_RATE_HZ:.0} Hz",
            scn.source.display(),
            scn.timing.control_dt_s
        )));
    }
    Ok(())
}

/// Fly `scn` with the fins of the peer on `link`, the rows going to `sink`.
pub fn run(
    scn: &Scenario,
    link: &mut Link,
    sink: &mut dyn LogSink,
    opt: &SilOptions,
) -> Result<SilSummary, SilError> {
    check(scn)?;
    let mut sim = PlantSim::new(scn)?;
    let dt = scn.timing.control_dt_s;
    let timeout = Duration::from_secs_f64(opt.timeout_s.max(0.0));
    let resend = Duration::from_secs_f64(opt.resend_s.max(1e-3));
    let limit = sim.vehicle().fins.max_rad;
    let mut rx = Vec::new();
    // First contact: any valid frame from the peer.
    let start = Instant::now();
    let deadline = start + timeout;
    while link.peer().is_none() {
        if !link.recv(deadline, &mut rx)? {
            return Err(SilError::Timeout(format!(
                "sil: no MAVLink peer within {:.1} s (--timeout-s) on {}",
                opt.timeout_s,
                link.local_addr()?
            )));
        }
    }
    let t0 = Instant::now();
    let mut next_heartbeat = t0;
    let mut monitor = EnvelopeMonitor::new(envelope_limits(scn));
    sink.start(&[], sim.periods() + 1)?;
    let mut fins = sim.fin_angles();
    let (mut saturated_steps, mut rejected_steps, mut resent, mut steps) = (0, 0, 0, 0);
    loop {
        let k = sim.period();
        let t = sim.time_s();
        let t_us = time_usec(k, dt);
        let (depth_c, heading_c) = scn.reference_at(t);
        let msgs = state_messages(&sim, t_us, &fins, depth_c, heading_c);
        link.send(&msgs)?;
        let deadline = Instant::now() + timeout;
        let mut next_send = Instant::now() + resend;
        let controls = 'wait: loop {
            let now = Instant::now();
            if now >= next_heartbeat {
                link.send(&[heartbeat(MavState::MAV_STATE_ACTIVE)])?;
                next_heartbeat = now + Duration::from_secs(1);
            }
            if now >= deadline {
                return Err(SilError::Timeout(format!(
                    "sil: no HIL_ACTUATOR_CONTROLS for t = {t:.3} s within {:.1} s (--timeout-s)",
                    opt.timeout_s
                )));
            }
            if now >= next_send {
                link.send(&msgs)?;
                resent += 1;
                next_send = now + resend;
            }
            let until = deadline.min(next_send).min(next_heartbeat);
            if !link.recv(until, &mut rx)? {
                continue;
            }
            let mut found = None;
            for (_, m) in rx.drain(..) {
                match m {
                    MavMessage::HIL_ACTUATOR_CONTROLS(a) => {
                        if a.time_usec == t_us && found.is_none() {
                            found = Some(a.controls);
                        } else {
                            link.counts.stale += 1;
                        }
                    }
                    MavMessage::HEARTBEAT(_) => {}
                    _ => link.counts.unexpected += 1,
                }
            }
            if let Some(c) = found {
                break 'wait c;
            }
        };
        let (mut sat, mut rej) = (false, false);
        if controls[..4].iter().all(|c| c.is_finite()) {
            for i in 0..4 {
                let c = f64::from(controls[i]);
                sat |= c.abs() > 1.0;
                fins[i] = c.clamp(-1.0, 1.0) * limit;
            }
        } else {
            // A non-finite control: the previous command is held for this period.
            rej = true;
            link.counts.rejected += 1;
        }
        saturated_steps += usize::from(sat);
        rejected_steps += usize::from(rej);
        let x = *sim.state();
        let flags = monitor.update(
            &EnvelopeSample {
                pitch_rad: x[ITHETA],
                roll_rad: x[IPHI],
                depth_m: x[IZ],
                speed_mps: sim.speed_through_water_mps(),
                heading_error_rad: x[IPSI] - heading_c,
                depth_error_m: x[IZ] - depth_c,
                heading_ref_rate_radps: 0.0,
                depth_ref_rate_mps: 0.0,
                heading_ref_rad: heading_c,
                depth_ref_m: depth_c,
            },
            dt,
        );
        let record = sim.record(&fins, depth_c, heading_c, sat, rej, usize::from(flags.0));
        sink.push(&record, &[])?;
        steps += 1;
        if sim.finished() {
            break;
        }
        sim.advance(&fins)?;
    }
    sink.finish()?;
    let x = sim.state();
    let (depth_c, heading_c) = scn.reference_at(sim.time_s());
    Ok(SilSummary {
        steps,
        simulated_s: sim.time_s(),
        wall_s: t0.elapsed().as_secs_f64(),
        final_depth_error_m: x[IZ] - depth_c,
        final_heading_error_deg: wrap_pi(x[IPSI] - heading_c).to_degrees(),
        saturated_steps,
        rejected_steps,
        resent,
        counts: link.counts,
    })
}
