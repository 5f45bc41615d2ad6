//! Conversions between the nodes' nalgebra vectors g = (x, y, φ) and ROS message types.
//!
//! Velocities as `geometry_msgs/Twist`: `linear.x = u_x`, `linear.y = u_y`, `angular.z = ω`
//! (world frame, single integrator); poses as `geometry_msgs/Pose2D` (x, y, theta = φ).

use formation_msgs::builtin_interfaces::Time;
use formation_msgs::geometry_msgs::{Pose2D, Twist, Vector3 as RosVector3};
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
}
