//! The one place where xrudder's frames become ROS 2's and back.
//!
//! xrudder (like the marine-vehicle literature, Fossen 2011, section 2.1) uses a local
//! North-East-Down (NED) world frame and a Forward-Right-Down (FRD) body frame. ROS 2
//! uses East-North-Up (ENU) for the world (`odom`, REP 105) and Forward-Left-Up (FLU) for
//! the body (`base_link`, REP 103). The conversions are two fixed axis swaps:
//!
//! - a world vector: (e, n, u) = (y_NED, x_NED, −z_NED) — the matrix `T` below;
//! - a body vector: (f, l, u) = (x_FRD, −y_FRD, −z_FRD) — the matrix `F`;
//! - the attitude: R_ENU←FLU = T · R_NED←FRD · F (both `T` and `F` are their own
//!   inverses, so the way back is the same product).
//!
//! [`ros_from_ned`] maps a vehicle state to an ENU/FLU pose and twist; [`ned_from_ros`]
//! maps back. A level vehicle heading north (ψ = 0) has ENU yaw +90°; nose up
//! (θ > 0) is a negative FLU pitch.

use nalgebra::{Matrix3, Vector3};

/// NED → ENU for world vectors (and back: it is its own inverse).
pub fn t_enu_ned() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// FLU → FRD for body vectors (and back).
pub fn f_frd_flu() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

/// The rotation from the body (FRD) to NED for roll φ, pitch θ, yaw ψ (ZYX Euler angles).
pub fn ned_from_frd(phi: f64, theta: f64, psi: f64) -> Matrix3<f64> {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    Matrix3::new(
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

/// The unit quaternion (x, y, z, w) of a rotation matrix, w ≥ 0 (Shepperd's method: the
/// largest of the four squares is taken first, so it is accurate for every rotation).
pub fn quaternion_of(r: &Matrix3<f64>) -> [f64; 4] {
    let tr = r[(0, 0)] + r[(1, 1)] + r[(2, 2)];
    let q = if tr > 0.0 {
        let s = 2.0 * (1.0 + tr).sqrt();
        [
            (r[(2, 1)] - r[(1, 2)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
            (r[(1, 0)] - r[(0, 1)]) / s,
            0.25 * s,
        ]
    } else if r[(0, 0)] > r[(1, 1)] && r[(0, 0)] > r[(2, 2)] {
        let s = 2.0 * (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt();
        [
            0.25 * s,
            (r[(0, 1)] + r[(1, 0)]) / s,
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(2, 1)] - r[(1, 2)]) / s,
        ]
    } else if r[(1, 1)] > r[(2, 2)] {
        let s = 2.0 * (1.0 + r[(1, 1)] - r[(0, 0)] - r[(2, 2)]).sqrt();
        [
            (r[(0, 1)] + r[(1, 0)]) / s,
            0.25 * s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            (r[(0, 2)] - r[(2, 0)]) / s,
        ]
    } else {
        let s = 2.0 * (1.0 + r[(2, 2)] - r[(0, 0)] - r[(1, 1)]).sqrt();
        [
            (r[(0, 2)] + r[(2, 0)]) / s,
            (r[(1, 2)] + r[(2, 1)]) / s,
            0.25 * s,
            (r[(1, 0)] - r[(0, 1)]) / s,
        ]
    };
    if q[3] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}

/// The rotation matrix of a quaternion (x, y, z, w), normalised first; `None` if it is not
/// finite or its norm is not within 1 ± 0.01 (not an attitude).
pub fn matrix_of(q: &[f64; 4]) -> Option<Matrix3<f64>> {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    if !n.is_finite() || (n - 1.0).abs() > 0.01 {
        return None;
    }
    let (x, y, z, w) = (q[0] / n, q[1] / n, q[2] / n, q[3] / n);
    Some(Matrix3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - z * w),
        2.0 * (x * z + y * w),
        2.0 * (x * y + z * w),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - x * w),
        2.0 * (x * z - y * w),
        2.0 * (y * z + x * w),
        1.0 - 2.0 * (x * x + y * y),
    ))
}

/// A vehicle's pose and twist in xrudder's frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NedState {
    /// Position north, east, down, m.
    pub position_ned: [f64; 3],
    /// Roll φ, pitch θ, yaw ψ (ZYX, FRD to NED), rad.
    pub euler: [f64; 3],
    /// Body velocity u, v, w (FRD), m/s.
    pub velocity_frd: [f64; 3],
    /// Body rates p, q, r (FRD), rad/s.
    pub rates_frd: [f64; 3],
}

/// The same in ROS 2's frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RosState {
    /// Position east, north, up in `odom`, m.
    pub position_enu: [f64; 3],
    /// Orientation (x, y, z, w) of `base_link` (FLU) in `odom` (ENU).
    pub orientation: [f64; 4],
    /// Body velocity forward, left, up, m/s.
    pub velocity_flu: [f64; 3],
    /// Body rates about forward, left, up, rad/s.
    pub rates_flu: [f64; 3],
}

/// NED/FRD → ENU/FLU (REP 103/105): see the module's text.
pub fn ros_from_ned(s: &NedState) -> RosState {
    let [n, e, d] = s.position_ned;
    let [u, v, w] = s.velocity_frd;
    let [p, q, r] = s.rates_frd;
    let rot = t_enu_ned() * ned_from_frd(s.euler[0], s.euler[1], s.euler[2]) * f_frd_flu();
    RosState {
        position_enu: [e, n, -d],
        orientation: quaternion_of(&rot),
        velocity_flu: [u, -v, -w],
        rates_flu: [p, -q, -r],
    }
}

/// ENU/FLU → NED/FRD, the inverse of [`ros_from_ned`]; `None` if the orientation is not a
/// unit quaternion (see [`matrix_of`]). Pitch is in [−90°, 90°], roll and yaw in (−180°, 180°].
pub fn ned_from_ros(s: &RosState) -> Option<NedState> {
    let rot = t_enu_ned() * matrix_of(&s.orientation)? * f_frd_flu();
    let phi = rot[(2, 1)].atan2(rot[(2, 2)]);
    let theta = -rot[(2, 0)].clamp(-1.0, 1.0).asin();
    let psi = rot[(1, 0)].atan2(rot[(0, 0)]);
    let [e, n, up] = s.position_enu;
    let [f, l, u] = s.velocity_flu;
    let [pf, pl, pu] = s.rates_flu;
    Some(NedState {
        position_ned: [n, e, -up],
        euler: [phi, theta, psi],
        velocity_frd: [f, -l, -u],
        rates_frd: [pf, -pl, -pu],
    })
}

/// A depth-and-heading setpoint as a pose in `odom` (ENU): position (0, 0, −depth) and the
/// attitude of a level vehicle on that heading (ENU yaw = 90° − heading). x and y carry
/// nothing.
pub fn setpoint_pose(depth_m: f64, heading_rad: f64) -> ([f64; 3], [f64; 4]) {
    let r = ros_from_ned(&NedState {
        position_ned: [0.0, 0.0, depth_m],
        euler: [0.0, 0.0, heading_rad],
        velocity_frd: [0.0; 3],
        rates_frd: [0.0; 3],
    });
    (r.position_enu, r.orientation)
}

/// The depth (m) and heading (rad, wrapped to ±π) of a setpoint pose, the inverse of
/// [`setpoint_pose`] (roll and pitch of the pose are ignored); `None` if a value is not
/// finite or the orientation is not a unit quaternion.
pub fn setpoint_of_pose(position: &[f64; 3], orientation: &[f64; 4]) -> Option<(f64, f64)> {
    if !position[2].is_finite() {
        return None;
    }
    let s = ned_from_ros(&RosState {
        position_enu: *position,
        orientation: *orientation,
        velocity_flu: [0.0; 3],
        rates_flu: [0.0; 3],
    })?;
    Some((-position[2], s.euler[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn level(psi: f64, theta: f64) -> NedState {
        NedState {
            position_ned: [10.0, 20.0, 5.0],
            euler: [0.0, theta, psi],
            velocity_frd: [1.5, 0.1, 0.2],
            rates_frd: [0.01, 0.02, 0.03],
        }
    }

    #[test]
    fn heading_north_is_enu_yaw_90() {
        let r = ros_from_ned(&level(0.0, 0.0));
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let q = r.orientation;
        assert!((q[0]).abs() < 1e-15 && q[1].abs() < 1e-15, "{q:?}");
        assert!(
            (q[2] - h).abs() < 1e-15 && (q[3] - h).abs() < 1e-15,
            "{q:?}"
        );
        assert_eq!(r.position_enu, [20.0, 10.0, -5.0]);
        assert_eq!(r.velocity_flu, [1.5, -0.1, -0.2]);
        assert_eq!(r.rates_flu, [0.01, -0.02, -0.03]);
        // Heading 60° (clockwise from north) is ENU yaw 30° (anticlockwise from east).
        let q = ros_from_ned(&level(60f64.to_radians(), 0.0)).orientation;
        let yaw = 2.0 * q[2].atan2(q[3]);
        assert!((yaw - 30f64.to_radians()).abs() < 1e-15, "{yaw}");
    }

    #[test]
    fn nose_up_points_the_body_axis_up() {
        // θ = 0.2 rad nose up, heading east (ψ = 90°): the forward axis in ENU is
        // (cos θ, 0, sin θ), from geometry alone.
        let theta = 0.2;
        let r = ros_from_ned(&level(std::f64::consts::FRAC_PI_2, theta));
        let m = matrix_of(&r.orientation).unwrap();
        let fwd = m * Vector3::new(1.0, 0.0, 0.0);
        let want = Vector3::new(theta.cos(), 0.0, theta.sin());
        assert!((fwd - want).norm() < 1e-15, "{fwd:?}");
        // The left axis points north.
        let left = m * Vector3::new(0.0, 1.0, 0.0);
        assert!(
            (left - Vector3::new(0.0, 1.0, 0.0)).norm() < 1e-15,
            "{left:?}"
        );
    }

    #[test]
    fn setpoint_pose_is_depth_down_and_enu_yaw() {
        let (p, q) = setpoint_pose(5.0, 60f64.to_radians());
        assert_eq!(p, [0.0, 0.0, -5.0]);
        let yaw = 2.0 * q[2].atan2(q[3]);
        assert!((yaw - 30f64.to_radians()).abs() < 1e-15, "{yaw}");
        let (d, h) = setpoint_of_pose(&p, &q).unwrap();
        assert_eq!(d, 5.0);
        assert!((h - 60f64.to_radians()).abs() < 1e-15, "{h}");
        assert!(setpoint_of_pose(&[0.0, 0.0, f64::NAN], &q).is_none());
    }

    #[test]
    fn round_trip() {
        let mut worst = 0.0f64;
        for i in 0..200 {
            let a = i as f64 * 0.37;
            let s = NedState {
                position_ned: [a, -a, 0.5 * a],
                euler: [
                    (a * 1.3).sin() * 3.0,
                    (a * 0.7).sin() * 1.5,
                    (a * 2.1).sin() * 3.1,
                ],
                velocity_frd: [a, 0.1, -0.2],
                rates_frd: [0.3, -0.1, a],
            };
            let back = ned_from_ros(&ros_from_ned(&s)).unwrap();
            for k in 0..3 {
                worst = worst.max((back.euler[k] - s.euler[k]).abs());
                assert_eq!(back.position_ned[k], s.position_ned[k]);
                assert_eq!(back.velocity_frd[k], s.velocity_frd[k]);
                assert_eq!(back.rates_frd[k], s.rates_frd[k]);
            }
        }
        // Measured: 6.9e-15 rad worst over the 200 attitudes (|θ| ≤ 1.5 rad).
        assert!(worst < 1e-13, "{worst}");
        assert!(ned_from_ros(&RosState {
            position_enu: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 0.5],
            velocity_flu: [0.0; 3],
            rates_flu: [0.0; 3],
        })
        .is_none());
    }
}
