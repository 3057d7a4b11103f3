//! `xrudder-ros2 autopilot`: the core's [`FlightController`] as a ROS 2 node.
//!
//! It subscribes to `odom` (`nav_msgs/Odometry`, ENU/FLU, converted back to NED/FRD by
//! [`crate::frames::ned_from_ros`]) and `setpoint` (`geometry_msgs/PoseStamped`: depth and
//! heading as a pose, [`crate::frames::setpoint_pose`], as [`crate::sil`] publishes them).
//! Each odometry sample with a stamp newer than the last one used is one controller call,
//! answered by one `fins` (`sensor_msgs/JointState`) with the same stamp: the four fin
//! angles, rad. The reference of an odometry stamped t is the newest setpoint stamped at
//! most t received so far (a setpoint stamped later waits for its state); until one
//! arrives, the depth and heading of the first state are held. When no state has come for
//! [`AutopilotOptions::link_timeout_s`] (wall clock) the link is lost: the last command from
//! an accepted measurement is published again every call period, stamped with the last
//! state's stamp, until states come again (as the MAVLink autopilot does). docs/ros2.md has
//! the topics.

use std::time::{Duration, Instant};

use xrudder_core::autopilot::{Measurement, Reference};
use xrudder_core::flight::{FlightController, FlightInput, FlightOutput};

use crate::frames::{ned_from_ros, setpoint_of_pose, NedState, RosState};
use crate::msgs::{self, Header, JointState, Odometry, PoseStamped, Time};
use crate::node::{reliable, Counts, Node, NodeError, Pub, RawSample, Sub};

/// The names of the four fins in a `fins` message, in the allocation's order.
pub const FIN_NAMES: [&str; 4] = ["fin1", "fin2", "fin3", "fin4"];

/// The controller's input from a state in xrudder's frames and the reference.
pub fn flight_input(s: &NedState, reference: Reference) -> FlightInput {
    let [u, v, w] = s.velocity_frd;
    let [p, q, r] = s.rates_frd;
    let [phi, theta, psi] = s.euler;
    FlightInput {
        measurement: Measurement {
            vertical: nalgebra::Vector4::new(w, q, theta, s.position_ned[2]),
            horizontal: nalgebra::Vector3::new(v, r, psi),
            roll: nalgebra::Vector2::new(p, phi),
        },
        reference,
        north_m: s.position_ned[0],
        east_m: s.position_ned[1],
        speed_mps: (u * u + v * v + w * w).sqrt(),
        fins_measured_rad: None,
    }
}

/// The reference of a `setpoint` pose (`None`: not finite, or not a unit quaternion).
pub fn setpoint(p: &PoseStamped) -> Option<Reference> {
    setpoint_of_pose(&p.position, &p.orientation).map(|(d, h)| Reference {
        depth_m: d,
        heading_rad: h,
    })
}

/// Setpoints waiting for their state, at most this many (older ones are dropped as stale).
pub const MAX_PENDING: usize = 64;

/// The state of an odometry message in xrudder's frames (`None`: not a unit quaternion).
pub fn state_of(o: &Odometry) -> Option<NedState> {
    ned_from_ros(&RosState {
        position_enu: o.position,
        orientation: o.orientation,
        velocity_flu: o.linear,
        rates_flu: o.angular,
    })
}

/// The bridge's state between messages (no I/O): what the replay drives too.
#[derive(Debug, Clone)]
pub struct Bridge {
    flight: FlightController,
    last_stamp: Option<Time>,
    reference: Option<Reference>,
    pending: Vec<(Time, Reference)>,
    /// The last command from an accepted measurement (what a lost link holds).
    pub last_safe: Option<[f64; 4]>,
}

impl Bridge {
    /// A bridge around `flight`, reset.
    pub fn new(mut flight: FlightController) -> Self {
        flight.reset();
        Bridge {
            flight,
            last_stamp: None,
            reference: None,
            pending: Vec::new(),
            last_safe: None,
        }
    }

    /// The controller's call period, s.
    pub fn call_period_s(&self) -> f64 {
        self.flight.call_period_s()
    }

    /// Take a setpoint (counted as rejected if it is not a depth and heading); it applies
    /// to the states stamped at or after its stamp.
    pub fn take_setpoint(&mut self, p: &PoseStamped, counts: &mut Counts) {
        match setpoint(p) {
            Some(r) => {
                if self.pending.len() >= MAX_PENDING {
                    self.pending.remove(0);
                    counts.stale += 1;
                }
                self.pending.push((p.header.stamp, r));
            }
            None => counts.rejected += 1,
        }
    }

    /// Take one odometry message: a new stamp gives a controller call (its output).
    pub fn take_odometry(&mut self, o: &Odometry, counts: &mut Counts) -> Option<FlightOutput> {
        if self.last_stamp.is_some_and(|t| o.header.stamp <= t) {
            counts.stale += 1;
            return None;
        }
        let Some(s) = state_of(o) else {
            counts.rejected += 1;
            return None;
        };
        // The newest pending setpoint stamped at most this state's time; the later stay.
        let t = o.header.stamp;
        let mut newest: Option<(Time, Reference)> = None;
        self.pending.retain(|&(ts, r)| {
            if ts <= t {
                if newest.is_none_or(|(tn, _)| ts >= tn) {
                    newest = Some((ts, r));
                }
                false
            } else {
                true
            }
        });
        if let Some((_, r)) = newest {
            self.reference = Some(r);
        }
        let reference = *self.reference.get_or_insert(Reference {
            depth_m: s.position_ned[2],
            heading_rad: s.euler[2],
        });
        self.last_stamp = Some(o.header.stamp);
        let out = self.flight.update(&flight_input(&s, reference));
        if !out.status.measurement_rejected {
            self.last_safe = Some(out.fins_rad);
        }
        Some(out)
    }
}

/// The `fins` message of a command at `stamp`.
pub fn fins_message(stamp: Time, fins_rad: &[f64; 4]) -> JointState {
    JointState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        name: FIN_NAMES.iter().map(|s| s.to_string()).collect(),
        position: fins_rad.to_vec(),
        velocity: Vec::new(),
        effort: Vec::new(),
    }
}

/// How the node runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AutopilotOptions {
    /// No state for this long (wall clock) is a lost link: the last safe command is
    /// published again every call period, s.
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
    /// Controller calls (commands published).
    pub calls: u64,
    /// Calls whose measurement the core rejected (it held its last command).
    pub measurement_rejected: u64,
    /// Times the link was lost (no state for the link time-out).
    pub link_losses: u64,
    /// Commands published again while the link was lost.
    pub held: u64,
    /// What the subscriptions received and dropped.
    pub counts: Counts,
}

impl std::fmt::Display for AutopilotSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "autopilot: {} calls, {} measurements rejected, {} link losses, {} held commands sent",
            self.calls, self.measurement_rejected, self.link_losses, self.held
        )?;
        writeln!(f, "  topics: {}", self.counts)
    }
}

/// The node's topics.
pub struct AutopilotTopics {
    odom: Sub,
    setpoint: Sub,
    fins: Pub,
}

impl AutopilotTopics {
    /// Create the readers and the writer on `node`.
    pub fn new(node: &Node) -> Result<Self, NodeError> {
        Ok(AutopilotTopics {
            odom: node.subscription("odom", msgs::ODOMETRY, reliable(10))?,
            setpoint: node.subscription("setpoint", msgs::POSE_STAMPED, reliable(10))?,
            fins: node.publisher("fins", msgs::JOINT_STATE, reliable(10))?,
        })
    }
}

fn decode_setpoint(s: &RawSample) -> Option<PoseStamped> {
    s.reader()
        .and_then(|mut r| PoseStamped::decode(&mut r))
        .ok()
}

fn decode_odometry(s: &RawSample) -> Option<Odometry> {
    s.reader().and_then(|mut r| Odometry::decode(&mut r)).ok()
}

/// Run the node with `flight` on `topics` until the options stop it.
pub fn run(
    flight: FlightController,
    topics: &mut AutopilotTopics,
    opt: &AutopilotOptions,
) -> Result<AutopilotSummary, NodeError> {
    let mut bridge = Bridge::new(flight);
    let period = Duration::from_secs_f64(bridge.call_period_s().max(1e-3));
    let link_timeout = Duration::from_secs_f64(opt.link_timeout_s.max(1e-3));
    let start = Instant::now();
    let end = opt
        .duration_s
        .map(|d| start + Duration::from_secs_f64(d.max(0.0)));
    let mut summary = AutopilotSummary {
        calls: 0,
        measurement_rejected: 0,
        link_losses: 0,
        held: 0,
        counts: Counts::default(),
    };
    let c = &mut summary.counts;
    // The arrival of the last state answered, and its stamp.
    let mut last_state: Option<(Instant, Time)> = None;
    let mut lost = false;
    let mut next_hold = start;
    loop {
        let now = Instant::now();
        if end.is_some_and(|e| now >= e) || opt.max_calls.is_some_and(|n| summary.calls >= n) {
            break;
        }
        if let Some((at, stamp)) = last_state {
            if !lost && now.duration_since(at) > link_timeout {
                lost = true;
                summary.link_losses += 1;
                next_hold = now;
            }
            if lost && now >= next_hold {
                if let Some(f) = bridge.last_safe {
                    topics.fins.publish(fins_message(stamp, &f).encode())?;
                    summary.held += 1;
                }
                next_hold = now + period;
            }
        }
        let mut got = false;
        let odom = topics.odom.take();
        // The setpoints after the state: one published before it (stamped at most its
        // time) is in the reader by the time the state is.
        while let Some(s) = topics.setpoint.take() {
            got = true;
            c.received += 1;
            match decode_setpoint(&s) {
                Some(p) => bridge.take_setpoint(&p, c),
                None => c.malformed += 1,
            }
        }
        if let Some(s) = odom {
            got = true;
            c.received += 1;
            match decode_odometry(&s) {
                Some(o) => {
                    if let Some(out) = bridge.take_odometry(&o, c) {
                        topics
                            .fins
                            .publish(fins_message(o.header.stamp, &out.fins_rad).encode())?;
                        summary.calls += 1;
                        summary.measurement_rejected += u64::from(out.status.measurement_rejected);
                        last_state = Some((Instant::now(), o.header.stamp));
                        lost = false;
                    }
                }
                None => c.malformed += 1,
            }
        }
        if !got {
            std::thread::sleep(Duration::from_micros(100));
        }
    }
    Ok(summary)
}

/// A replay row's fields: `sec nanosec  px py pz  qx qy qz qw  vx vy vz  wx wy wz
/// sp_z sp_qx sp_qy sp_qz sp_qw` (the odometry's stamp, ENU position, orientation, FLU
/// linear and angular velocity, then the z and orientation of the setpoint pose published
/// with the same stamp before it), f64 each.
pub const REPLAY_FIELDS: usize = 20;

/// A replay file's row that does not parse.
#[derive(Debug, thiserror::Error)]
#[error("replay line {line}: {what}")]
pub struct ReplayError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub what: String,
}

/// Parse replay rows (whitespace or commas; `#` starts a comment line).
pub fn parse_replay(text: &str) -> Result<Vec<[f64; REPLAY_FIELDS]>, ReplayError> {
    let mut rows = Vec::new();
    for (i, l) in text.lines().enumerate() {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let v: Vec<&str> = l
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|s| !s.is_empty())
            .collect();
        if v.len() != REPLAY_FIELDS {
            return Err(ReplayError {
                line: i + 1,
                what: format!("{} fields, expected {REPLAY_FIELDS}", v.len()),
            });
        }
        let mut row = [0.0; REPLAY_FIELDS];
        for (k, s) in v.iter().enumerate() {
            row[k] = s.parse::<f64>().map_err(|_| ReplayError {
                line: i + 1,
                what: format!("field {} ({s:?}) is not a number", k + 1),
            })?;
        }
        let ok_int = |x: f64, max: f64| x >= 0.0 && x <= max && x.fract() == 0.0;
        if !ok_int(row[0], i32::MAX as f64) || !ok_int(row[1], 999_999_999.0) {
            return Err(ReplayError {
                line: i + 1,
                what: "sec and nanosec must be whole numbers in range".into(),
            });
        }
        rows.push(row);
    }
    Ok(rows)
}

/// The commands the node answers to each row (stamp, fin angles); rows it does not answer
/// (an old stamp, a bad quaternion) are left out.
pub fn replay(flight: FlightController, rows: &[[f64; REPLAY_FIELDS]]) -> Vec<(Time, [f64; 4])> {
    let mut b = Bridge::new(flight);
    let mut counts = Counts::default();
    let mut out = Vec::new();
    for r in rows {
        let stamp = Time {
            sec: r[0] as i32,
            nanosec: r[1] as u32,
        };
        let header = Header {
            stamp,
            frame_id: String::new(),
        };
        let sp = PoseStamped {
            header: header.clone(),
            position: [0.0, 0.0, r[15]],
            orientation: [r[16], r[17], r[18], r[19]],
        };
        b.take_setpoint(&sp, &mut counts);
        let o = Odometry {
            header,
            position: [r[2], r[3], r[4]],
            orientation: [r[5], r[6], r[7], r[8]],
            linear: [r[9], r[10], r[11]],
            angular: [r[12], r[13], r[14]],
            ..Default::default()
        };
        if let Some(f) = b.take_odometry(&o, &mut counts) {
            out.push((o.header.stamp, f.fins_rad));
        }
    }
    out
}
