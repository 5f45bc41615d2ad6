//! Conversions between the nodes' nalgebra vectors g = (x, y, φ) and ROS message types.
//!
//! Velocities as `geometry_msgs/Twist`: `linear.x = u_x`, `linear.y = u_y`, `angular.z = ω`
//! (world frame, single integrator); poses as `geometry_msgs/Pose2D` (x, y, theta = φ).

use formation_core::maneuver::{ManeuverSample, StampedManeuver};
use formation_msgs::builtin_interfaces::Time;
use formation_msgs::geometry_msgs::{Pose2D, Twist, Vector3 as RosVector3};
use formation_msgs::msg::ManeuverState;
use formation_msgs::std_msgs::Header;
use nalgebra::Vector3;

/// The frame id of every world-aligned quantity.
pub const WORLD_FRAME: &str = "world";

pub fn twist_of(v: &Vector3<f64>) -> Twist {
    Twist { linear: RosVector3 { x: v[0], y: v[1], z: 0.0 }, angular: RosVector3 { x: 0.0, y: 0.0, z: v[2] } }
}

pub fn vector_of_twist(t: &Twist) -> Vector3<f64> {
    Vector3::new(t.linear.x, t.linear.y, t.angular.z)
}

pub fn pose2d_of(v: &Vector3<f64>) -> Pose2D {
    Pose2D { x: v[0], y: v[1], theta: v[2] }
}

pub fn vector_of_pose2d(p: &Pose2D) -> Vector3<f64> {
    Vector3::new(p.x, p.y, p.theta)
}

pub fn array_of(v: &Vector3<f64>) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

/// A header stamped `t` seconds in the world frame.
pub fn world_header(t: f64) -> Header {
    Header { stamp: Time::from_secs_f64(t), frame_id: WORLD_FRAME.into() }
}

/// THE conversion of a received `/formation/maneuver` sample (every subscriber uses it).
pub fn maneuver_of_msg(m: &ManeuverState) -> StampedManeuver {
    let v = Vector3::from;
    StampedManeuver {
        stamp: m.header.stamp.to_secs_f64(),
        s: v(m.s),
        tau: v(m.tau),
        s_dot: v(m.s_dot),
        tau_dot: v(m.tau_dot),
    }
}

/// THE conversion of a planner sample valid at `header.stamp` into a `ManeuverState`.
pub fn msg_of_maneuver(header: Header, m: &ManeuverSample) -> ManeuverState {
    ManeuverState {
        header,
        s: array_of(&m.s),
        tau: array_of(&m.tau),
        s_dot: array_of(&m.s_dot),
        tau_dot: array_of(&m.tau_dot),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips() {
        let v = Vector3::new(1.5, -2.0, 0.25);
        assert_eq!(vector_of_twist(&twist_of(&v)), v);
        assert_eq!(vector_of_pose2d(&pose2d_of(&v)), v);
        assert_eq!(twist_of(&v).linear.z, 0.0);
        let h = world_header(12.25);
        assert_eq!(h.frame_id, "world");
        assert_eq!(h.stamp.to_secs_f64(), 12.25);
    }

    #[test]
    fn maneuver_round_trip() {
        let sample = ManeuverSample {
            s: Vector3::new(1.0, 2.0, 3.0),
            tau: Vector3::new(-1.0, 0.5, 0.25),
            s_dot: Vector3::new(0.1, 0.2, 0.3),
            tau_dot: Vector3::new(4.0, 5.0, 6.0),
        };
        let msg = msg_of_maneuver(world_header(7.5), &sample);
        assert_eq!(msg.s, [1.0, 2.0, 3.0]);
        let back = maneuver_of_msg(&msg);
        assert_eq!(back.stamp, 7.5);
        assert_eq!((back.s, back.tau, back.s_dot, back.tau_dot), (sample.s, sample.tau, sample.s_dot, sample.tau_dot));
    }
}
