//! The ROS 2 messages of the bridges, their DDS type names and their CDR bodies
//! (see [`crate::cdr`]). Field order and types follow the `.msg` definitions of ROS 2's
//! `common_interfaces` (`std_msgs`, `geometry_msgs`, `nav_msgs`, `sensor_msgs`) and
//! `rcl_interfaces` (`builtin_interfaces`, `rosgraph_msgs`); a DDS type name is the ROS
//! one with `dds_` and a trailing underscore (`nav_msgs::msg::dds_::Odometry_`), as the
//! ROS 2 DDS middlewares name them.

use crate::cdr::{CdrError, Reader, Writer};

/// `nav_msgs/msg/Odometry`.
pub const ODOMETRY: &str = "nav_msgs::msg::dds_::Odometry_";
/// `sensor_msgs/msg/Imu`.
pub const IMU: &str = "sensor_msgs::msg::dds_::Imu_";
/// `geometry_msgs/msg/PoseStamped`.
pub const POSE_STAMPED: &str = "geometry_msgs::msg::dds_::PoseStamped_";
/// `std_msgs/msg/Float64`.
pub const FLOAT64: &str = "std_msgs::msg::dds_::Float64_";
/// `sensor_msgs/msg/JointState`.
pub const JOINT_STATE: &str = "sensor_msgs::msg::dds_::JointState_";
/// `rosgraph_msgs/msg/Clock`.
pub const CLOCK: &str = "rosgraph_msgs::msg::dds_::Clock_";

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Default, Hash)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, below 1e9.
    pub nanosec: u32,
}

impl Time {
    /// The time of `ns` nanoseconds (saturating at `i32::MAX` seconds).
    pub fn from_nanos(ns: u64) -> Self {
        Time {
            sec: (ns / 1_000_000_000).min(i32::MAX as u64) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }

    /// The simulated time of control period `k` of period `dt_s`: k·dt rounded to 1 ns.
    pub fn of_period(k: usize, dt_s: f64) -> Self {
        Time::from_nanos((k as f64 * dt_s * 1e9).round() as u64)
    }

    /// Seconds as a float.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    fn write(&self, w: &mut Writer) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }

    fn read(r: &mut Reader) -> Result<Self, CdrError> {
        let sec = r.i32()?;
        let nanosec = r.u32()?;
        if nanosec >= 1_000_000_000 {
            return Err(CdrError::Value(format!("nanosec {nanosec} ≥ 1e9")));
        }
        Ok(Time { sec, nanosec })
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Header {
    /// Time stamp.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

impl Header {
    fn write(&self, w: &mut Writer) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }

    fn read(r: &mut Reader) -> Result<Self, CdrError> {
        Ok(Header {
            stamp: Time::read(r)?,
            frame_id: r.string()?,
        })
    }
}

fn write_arr(w: &mut Writer, v: &[f64]) {
    for &x in v {
        w.f64(x);
    }
}

fn read_arr<const N: usize>(r: &mut Reader) -> Result<[f64; N], CdrError> {
    let mut a = [0.0; N];
    for x in a.iter_mut() {
        *x = r.f64()?;
    }
    Ok(a)
}

/// `nav_msgs/msg/Odometry` (covariances all zero when written: the simulator's state is
/// exact; read but not used by the autopilot).
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    /// Stamp and the pose's frame (`odom`, ENU).
    pub header: Header,
    /// The twist's frame (`base_link`, FLU).
    pub child_frame_id: String,
    /// Position x, y, z in the header's frame, m.
    pub position: [f64; 3],
    /// Orientation quaternion x, y, z, w (child frame to header frame).
    pub orientation: [f64; 4],
    /// Pose covariance, row-major 6×6.
    pub pose_covariance: [f64; 36],
    /// Linear velocity in the child frame, m/s.
    pub linear: [f64; 3],
    /// Angular velocity in the child frame, rad/s.
    pub angular: [f64; 3],
    /// Twist covariance, row-major 6×6.
    pub twist_covariance: [f64; 36],
}

impl Default for Odometry {
    fn default() -> Self {
        Odometry {
            header: Header::default(),
            child_frame_id: String::new(),
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            pose_covariance: [0.0; 36],
            linear: [0.0; 3],
            angular: [0.0; 3],
            twist_covariance: [0.0; 36],
        }
    }
}

impl Odometry {
    /// The CDR body.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        self.header.write(&mut w);
        w.string(&self.child_frame_id);
        write_arr(&mut w, &self.position);
        write_arr(&mut w, &self.orientation);
        write_arr(&mut w, &self.pose_covariance);
        write_arr(&mut w, &self.linear);
        write_arr(&mut w, &self.angular);
        write_arr(&mut w, &self.twist_covariance);
        w.finish()
    }

    /// From a CDR body.
    pub fn decode(r: &mut Reader) -> Result<Self, CdrError> {
        let m = Odometry {
            header: Header::read(r)?,
            child_frame_id: r.string()?,
            position: read_arr(r)?,
            orientation: read_arr(r)?,
            pose_covariance: read_arr(r)?,
            linear: read_arr(r)?,
            angular: read_arr(r)?,
            twist_covariance: read_arr(r)?,
        };
        r.end()?;
        Ok(m)
    }
}

/// `geometry_msgs/msg/PoseStamped`.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseStamped {
    /// Stamp and frame.
    pub header: Header,
    /// Position x, y, z, m.
    pub position: [f64; 3],
    /// Orientation quaternion x, y, z, w.
    pub orientation: [f64; 4],
}

impl PoseStamped {
    /// The CDR body.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        self.header.write(&mut w);
        write_arr(&mut w, &self.position);
        write_arr(&mut w, &self.orientation);
        w.finish()
    }

    /// From a CDR body.
    pub fn decode(r: &mut Reader) -> Result<Self, CdrError> {
        let m = PoseStamped {
            header: Header::read(r)?,
            position: read_arr(r)?,
            orientation: read_arr(r)?,
        };
        r.end()?;
        Ok(m)
    }
}

/// `sensor_msgs/msg/Imu` (covariances zero: exact values).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Imu {
    /// Stamp and frame (`base_link`, FLU).
    pub header: Header,
    /// Orientation quaternion x, y, z, w (body FLU to ENU).
    pub orientation: [f64; 4],
    /// Angular velocity in the body, rad/s.
    pub angular_velocity: [f64; 3],
    /// Specific force (acceleration less gravity) in the body, m/s².
    pub linear_acceleration: [f64; 3],
}

impl Imu {
    /// The CDR body.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        self.header.write(&mut w);
        write_arr(&mut w, &self.orientation);
        write_arr(&mut w, &[0.0; 9]);
        write_arr(&mut w, &self.angular_velocity);
        write_arr(&mut w, &[0.0; 9]);
        write_arr(&mut w, &self.linear_acceleration);
        write_arr(&mut w, &[0.0; 9]);
        w.finish()
    }
}

/// `std_msgs/msg/Float64`.
pub fn encode_float64(v: f64) -> Vec<u8> {
    let mut w = Writer::new();
    w.f64(v);
    w.finish()
}

/// `sensor_msgs/msg/JointState`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointState {
    /// Stamp (and an unused frame).
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// Positions (here fin angles, rad).
    pub position: Vec<f64>,
    /// Velocities (unused).
    pub velocity: Vec<f64>,
    /// Efforts (unused).
    pub effort: Vec<f64>,
}

impl JointState {
    /// The CDR body.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = Writer::new();
        self.header.write(&mut w);
        let names: Vec<&str> = self.name.iter().map(String::as_str).collect();
        w.seq_string(&names);
        w.seq_f64(&self.position);
        w.seq_f64(&self.velocity);
        w.seq_f64(&self.effort);
        w.finish()
    }

    /// From a CDR body.
    pub fn decode(r: &mut Reader) -> Result<Self, CdrError> {
        let m = JointState {
            header: Header::read(r)?,
            name: r.seq_string()?,
            position: r.seq_f64()?,
            velocity: r.seq_f64()?,
            effort: r.seq_f64()?,
        };
        r.end()?;
        Ok(m)
    }
}

/// `rosgraph_msgs/msg/Clock`.
pub fn encode_clock(t: Time) -> Vec<u8> {
    let mut w = Writer::new();
    t.write(&mut w);
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn odometry_round_trip_and_size() {
        let mut o = Odometry {
            header: Header {
                stamp: Time::of_period(3, 0.1),
                frame_id: "odom".into(),
            },
            child_frame_id: "base_link".into(),
            position: [1.0, 2.0, -5.0],
            orientation: [0.0, 0.0, 0.5f64.sin(), 0.5f64.cos()],
            linear: [1.5, 0.0, 0.1],
            angular: [0.0, 0.01, -0.02],
            ..Default::default()
        };
        o.pose_covariance[0] = 1e-3;
        let b = o.encode();
        // stamp 8, "odom" 4+5 = 17, pad 20, "base_link" 4+10 = 34, pad 40, 3+4+36+3+3+36 doubles.
        assert_eq!(b.len(), 40 + 85 * 8);
        assert_eq!(
            Time::of_period(3, 0.1),
            Time {
                sec: 0,
                nanosec: 300_000_000
            }
        );
        let back = Odometry::decode(&mut Reader::new(&b, true)).unwrap();
        assert_eq!(back, o);
        // Any truncation is an error.
        for n in [0, 7, 20, 39, b.len() - 1] {
            assert!(
                Odometry::decode(&mut Reader::new(&b[..n], true)).is_err(),
                "{n}"
            );
        }
    }

    #[test]
    fn joint_state_and_array() {
        let j = JointState {
            header: Header {
                stamp: Time {
                    sec: 12,
                    nanosec: 5,
                },
                frame_id: String::new(),
            },
            name: vec!["fin1".into(), "fin2".into()],
            position: vec![0.1, -0.2],
            ..Default::default()
        };
        let b = j.encode();
        assert_eq!(JointState::decode(&mut Reader::new(&b, true)).unwrap(), j);
        let p = PoseStamped {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: "odom".into(),
            },
            position: [0.0, 0.0, -5.0],
            orientation: [0.0, 0.0, 0.1, 0.995],
        };
        let b = p.encode();
        // stamp 8 + "odom" 9 = 17, pad to 24, 7 doubles.
        assert_eq!(b.len(), 24 + 56);
        assert_eq!(PoseStamped::decode(&mut Reader::new(&b, true)).unwrap(), p);
        // A Float64 where a JointState is expected does not decode.
        assert!(JointState::decode(&mut Reader::new(&encode_float64(1.0), true)).is_err());
    }
}
