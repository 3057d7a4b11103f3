//! `xrudder-ros2 sil`: xrudder is the vehicle simulator of a ROS 2 controller, in lockstep.
//!
//! Per control period T (simulated time t = k·T): `/clock`, `setpoint`, `depth`, `imu` and
//! `odom`, all stamped t (odom last: a peer that acts on it has the rest); then the
//! simulator waits for one `fins` (`sensor_msgs/JointState`) whose `header.stamp` is t, takes
//! its four positions as the fin angles (rad, clipped to the vehicle's limit) and advances
//! the plant by T. Simulated time moves only when that reply arrives: the run is as fast as
//! the peer and deterministic. While waiting, the period's messages are published again
//! every [`SilOptions::resend_s`] (the first ones may go out before discovery has matched
//! the peer). docs/ros2.md has the topic table.

use std::time::{Duration, Instant};

use xrudder::sim::log::LogSink;
use xrudder::sim::plant::PlantSim;
use xrudder::sim::runner::envelope_limits;
use xrudder::sim::scenario::Scenario;
use xrudder::vehicle::model::{
    self, State, IP, IPHI, IPSI, IQ, IR, ITHETA, IU, IV, IW, IX, IY, IZ,
};
use xrudder_core::autopilot::wrap_pi;
use xrudder_core::guidance::envelope::{EnvelopeMonitor, EnvelopeSample};

use crate::frames::{ned_from_frd, ros_from_ned, setpoint_pose, NedState};
use crate::msgs::{self, Header, Imu, JointState, Odometry, PoseStamped, Time};
use crate::node::{reliable, Counts, Node, NodeError, Pub, Sub};

/// The highest lockstep rate taken, Hz (1/T), as the MAVLink bridge.
pub const MAX_RATE_HZ: f64 = 250.0;

/// The world frame of `odom` (ENU).
pub const ODOM_FRAME: &str = "odom";
/// The body frame (FLU).
pub const BODY_FRAME: &str = "base_link";

/// Errors of a SIL run.
#[derive(Debug, thiserror::Error)]
pub enum SilError {
    /// The scenario cannot be flown by the bridge (exit 2).
    #[error("{0}")]
    Scenario(String),
    /// No peer, or the peer stopped answering (exit 1).
    #[error("{0}")]
    Timeout(String),
    /// The DDS side failed.
    #[error(transparent)]
    Node(#[from] NodeError),
    /// The simulator or the log failed.
    #[error(transparent)]
    Sim(#[from] xrudder::Error),
}

/// How the SIL waits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SilOptions {
    /// Longest wall-clock wait for each fin command (the first one included), s.
    pub timeout_s: f64,
    /// While waiting, the period's messages are published again this often, s.
    pub resend_s: f64,
}

impl Default for SilOptions {
    fn default() -> Self {
        SilOptions {
            timeout_s: 10.0,
            resend_s: 0.25,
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
    /// Wall-clock time from the first reply to the end, s.
    pub wall_s: f64,
    /// Final depth minus the final depth command, m.
    pub final_depth_error_m: f64,
    /// Final heading minus the final heading command, wrapped, deg.
    pub final_heading_error_deg: f64,
    /// Commands with a fin beyond the limit (clipped).
    pub saturated_steps: usize,
    /// Commands with a non-finite fin (the previous command was held).
    pub rejected_steps: usize,
    /// Periods whose messages were published again while waiting.
    pub resent: usize,
    /// What the subscription received and dropped.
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
        writeln!(f, "  topics: {}", self.counts)
    }
}

/// The vehicle's state in xrudder's frames.
pub fn ned_state(x: &State) -> NedState {
    NedState {
        position_ned: [x[IX], x[IY], x[IZ]],
        euler: [x[IPHI], x[ITHETA], x[IPSI]],
        velocity_frd: [x[IU], x[IV], x[IW]],
        rates_frd: [x[IP], x[IQ], x[IR]],
    }
}

/// The period's odometry and IMU at stamp `t`; `fins` are the commands held over the last
/// period (for the specific force the IMU reads).
pub fn state_messages(sim: &PlantSim, t: Time, fins: &[f64; 4]) -> (Odometry, Imu) {
    let x: &State = sim.state();
    let veh = sim.vehicle();
    let ros = ros_from_ned(&ned_state(x));
    let rt = ned_from_frd(x[IPHI], x[ITHETA], x[IPSI]).transpose();
    let nu = nalgebra::Vector3::new(x[IU], x[IV], x[IW]);
    let omega = nalgebra::Vector3::new(x[IP], x[IQ], x[IR]);
    // Specific force in the body (FRD): the acceleration ν̇ + ω × ν of the model in the
    // water now, less gravity; then to FLU.
    let dx = model::derivative(veh, x, fins, &sim.water_ned());
    let nu_dot = nalgebra::Vector3::new(dx[IU], dx[IV], dx[IW]);
    let g_body = rt * nalgebra::Vector3::new(0.0, 0.0, veh.g_mps2);
    let f = nu_dot + omega.cross(&nu) - g_body;
    let odom = Odometry {
        header: Header {
            stamp: t,
            frame_id: ODOM_FRAME.into(),
        },
        child_frame_id: BODY_FRAME.into(),
        position: ros.position_enu,
        orientation: ros.orientation,
        linear: ros.velocity_flu,
        angular: ros.rates_flu,
        ..Default::default()
    };
    let imu = Imu {
        header: Header {
            stamp: t,
            frame_id: BODY_FRAME.into(),
        },
        orientation: ros.orientation,
        angular_velocity: ros.rates_flu,
        linear_acceleration: [f[0], -f[1], -f[2]],
    };
    (odom, imu)
}

/// The `setpoint` of depth `depth_m` (m, down) and heading `heading_rad` (NED yaw) at
/// `stamp`: a pose in `odom` ([`setpoint_pose`]).
pub fn setpoint_message(stamp: Time, depth_m: f64, heading_rad: f64) -> PoseStamped {
    let (position, orientation) = setpoint_pose(depth_m, heading_rad);
    PoseStamped {
        header: Header {
            stamp,
            frame_id: ODOM_FRAME.into(),
        },
        position,
        orientation,
    }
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

/// The simulator's topics.
pub struct SilTopics {
    clock: Pub,
    setpoint: Pub,
    depth: Pub,
    imu: Pub,
    odom: Pub,
    fins: Sub,
}

impl SilTopics {
    /// Create the writers and the reader on `node`.
    pub fn new(node: &Node) -> Result<Self, NodeError> {
        Ok(SilTopics {
            clock: node.publisher("/clock", msgs::CLOCK, reliable(1))?,
            setpoint: node.publisher("setpoint", msgs::POSE_STAMPED, reliable(10))?,
            depth: node.publisher("depth", msgs::FLOAT64, reliable(10))?,
            imu: node.publisher("imu", msgs::IMU, reliable(10))?,
            odom: node.publisher("odom", msgs::ODOMETRY, reliable(10))?,
            fins: node.subscription("fins", msgs::JOINT_STATE, reliable(10))?,
        })
    }
}

/// What one `fins` sample means for the period stamped `t`.
#[derive(Debug, Clone, PartialEq)]
pub enum FinReply {
    /// The command for this period.
    Command([f64; 4]),
    /// A command of this period with a non-finite angle (the previous one is held).
    NonFinite,
    /// Not an answer (counted in `counts`).
    Dropped,
}

/// Judge one `fins` sample for the period stamped `t`, counting what is dropped.
pub fn fin_reply(sample: &crate::node::RawSample, t: Time, counts: &mut Counts) -> FinReply {
    counts.received += 1;
    let js = match sample.reader().and_then(|mut r| JointState::decode(&mut r)) {
        Ok(j) => j,
        Err(_) => {
            counts.malformed += 1;
            return FinReply::Dropped;
        }
    };
    if js.position.len() != 4 {
        counts.rejected += 1;
        return FinReply::Dropped;
    }
    if js.header.stamp != t {
        counts.stale += 1;
        return FinReply::Dropped;
    }
    if !js.position.iter().all(|v| v.is_finite()) {
        counts.rejected += 1;
        return FinReply::NonFinite;
    }
    FinReply::Command([
        js.position[0],
        js.position[1],
        js.position[2],
        js.position[3],
    ])
}

/// Fly `scn` with the fins of the peer on `topics`, the rows going to `sink`.
pub fn run(
    scn: &Scenario,
    topics: &mut SilTopics,
    sink: &mut dyn LogSink,
    opt: &SilOptions,
) -> Result<SilSummary, SilError> {
    check(scn)?;
    let mut sim = PlantSim::new(scn)?;
    let dt = scn.timing.control_dt_s;
    let timeout = Duration::from_secs_f64(opt.timeout_s.max(0.0));
    let resend = Duration::from_secs_f64(opt.resend_s.max(1e-3));
    let limit = sim.vehicle().fins.max_rad;
    let mut counts = Counts::default();
    let mut monitor = EnvelopeMonitor::new(envelope_limits(scn));
    sink.start(&[], sim.periods() + 1)?;
    let mut fins = sim.fin_angles();
    let (mut saturated_steps, mut rejected_steps, mut resent, mut steps) = (0, 0, 0, 0);
    let mut t0: Option<Instant> = None;
    loop {
        let k = sim.period();
        let t = sim.time_s();
        let stamp = Time::of_period(k, dt);
        let (depth_c, heading_c) = scn.reference_at(t);
        let (odom, imu) = state_messages(&sim, stamp, &fins);
        let bodies = [
            msgs::encode_clock(stamp),
            setpoint_message(stamp, depth_c, heading_c).encode(),
            msgs::encode_float64(sim.state()[IZ]),
            imu.encode(),
            odom.encode(),
        ];
        let publish = |topics: &SilTopics| -> Result<(), NodeError> {
            topics.clock.publish(bodies[0].clone())?;
            topics.setpoint.publish(bodies[1].clone())?;
            topics.depth.publish(bodies[2].clone())?;
            topics.imu.publish(bodies[3].clone())?;
            topics.odom.publish(bodies[4].clone())
        };
        publish(topics)?;
        let deadline = Instant::now() + timeout;
        let mut next_send = Instant::now() + resend;
        let reply = 'wait: loop {
            let mut got = false;
            while let Some(s) = topics.fins.take() {
                got = true;
                match fin_reply(&s, stamp, &mut counts) {
                    FinReply::Dropped => {}
                    r => break 'wait r,
                }
            }
            let now = Instant::now();
            if now >= deadline {
                let what = if t0.is_none() {
                    "no ROS 2 peer answered"
                } else {
                    "the peer stopped answering"
                };
                return Err(SilError::Timeout(format!(
                    "sil: {what}: no fins command stamped t = {t:.3} s within {:.1} s (--timeout-s); {counts}",
                    opt.timeout_s
                )));
            }
            if now >= next_send {
                publish(topics)?;
                resent += 1;
                next_send = now + resend;
            }
            if !got {
                std::thread::sleep(Duration::from_micros(100));
            }
        };
        t0.get_or_insert_with(Instant::now);
        let (mut sat, mut rej) = (false, false);
        match reply {
            FinReply::Command(c) => {
                for i in 0..4 {
                    sat |= c[i].abs() > limit;
                    fins[i] = c[i].clamp(-limit, limit);
                }
            }
            _ => rej = true,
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
        wall_s: t0.map_or(0.0, |t| t.elapsed().as_secs_f64()),
        final_depth_error_m: x[IZ] - depth_c,
        final_heading_error_deg: wrap_pi(x[IPSI] - heading_c).to_degrees(),
        saturated_steps,
        rejected_steps,
        resent,
        counts,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::node::RawSample;

    fn sample(stamp: Time, position: Vec<f64>) -> RawSample {
        let js = JointState {
            header: Header {
                stamp,
                frame_id: String::new(),
            },
            position,
            ..Default::default()
        };
        RawSample {
            encapsulation: [0, 1],
            body: js.encode(),
        }
    }

    #[test]
    fn fin_replies_are_judged_and_counted() {
        let t = Time::of_period(7, 0.1);
        let mut c = Counts::default();
        let ok = sample(t, vec![0.1, -0.1, 0.2, -0.2]);
        assert_eq!(
            fin_reply(&ok, t, &mut c),
            FinReply::Command([0.1, -0.1, 0.2, -0.2])
        );
        let old = sample(Time::of_period(6, 0.1), vec![0.0; 4]);
        assert_eq!(fin_reply(&old, t, &mut c), FinReply::Dropped);
        let three = sample(t, vec![0.0; 3]);
        assert_eq!(fin_reply(&three, t, &mut c), FinReply::Dropped);
        let nan = sample(t, vec![0.0, f64::NAN, 0.0, 0.0]);
        assert_eq!(fin_reply(&nan, t, &mut c), FinReply::NonFinite);
        let mut cut = ok.clone();
        cut.body.truncate(20);
        assert_eq!(fin_reply(&cut, t, &mut c), FinReply::Dropped);
        let mut xcdr2 = ok.clone();
        xcdr2.encapsulation = [0, 7];
        assert_eq!(fin_reply(&xcdr2, t, &mut c), FinReply::Dropped);
        assert_eq!(
            c,
            Counts {
                received: 6,
                malformed: 2,
                rejected: 2,
                stale: 1
            }
        );
    }
}
