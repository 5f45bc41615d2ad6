//! `/formation/markers` (visualization_msgs/MarkerArray) for RViz: each agent as an arrow at its
//! true pose (leaders red, followers blue), its target as a small sphere, and the sensing edges as
//! one line list. Frame `world`.

use formation_msgs::builtin_interfaces::Duration;
use formation_msgs::geometry_msgs::{Point, Pose, Quaternion, Vector3 as RosVector3};
use formation_msgs::std_msgs::{ColorRGBA, Header};
use formation_msgs::visualization_msgs::{Marker, MarkerArray};

use crate::AgentRow;
use formation_core::config::AgentId;

fn marker(header: &Header, ns: &str, id: i32, kind: i32) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.into(),
        id,
        r#type: kind,
        action: Marker::ADD,
        pose: Pose { orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }, ..Default::default() },
        // markers vanish if the world stops publishing
        lifetime: Duration { sec: 1, nanosec: 0 },
        ..Default::default()
    }
}

/// The markers for one FormationState: 2 per agent (ns "agents", "targets") and one line list
/// of the sensing edges (ns "sensing"), each edge from the sensed agent to the sensing follower.
pub fn formation_markers(header: &Header, rows: &[AgentRow], sensing: &[(AgentId, AgentId)]) -> MarkerArray {
    let mut markers = Vec::with_capacity(2 * rows.len() + 1);
    for r in rows {
        let mut a = marker(header, "agents", r.id as i32, Marker::ARROW);
        a.pose.position = Point { x: r.pose[0], y: r.pose[1], z: 0.0 };
        a.pose.orientation = Quaternion::from_yaw(r.pose[2]);
        a.scale = RosVector3 { x: 1.2, y: 0.25, z: 0.25 };
        a.color = if r.is_leader { ColorRGBA::new(0.9, 0.1, 0.1, 1.0) } else { ColorRGBA::new(0.1, 0.3, 0.9, 1.0) };
        markers.push(a);
        let mut t = marker(header, "targets", r.id as i32, Marker::SPHERE);
        t.pose.position = Point { x: r.target[0], y: r.target[1], z: 0.0 };
        t.scale = RosVector3 { x: 0.3, y: 0.3, z: 0.3 };
        t.color = ColorRGBA::new(0.2, 0.8, 0.2, 0.6);
        markers.push(t);
    }
    let mut lines = marker(header, "sensing", 0, Marker::LINE_LIST);
    lines.scale = RosVector3 { x: 0.05, y: 0.0, z: 0.0 };
    lines.color = ColorRGBA::new(0.5, 0.5, 0.5, 0.8);
    let pos = |id: AgentId| rows.iter().find(|r| r.id == id).map(|r| Point { x: r.pose[0], y: r.pose[1], z: 0.0 });
    for &(i, k) in sensing {
        if let (Some(a), Some(b)) = (pos(i), pos(k)) {
            lines.points.push(a);
            lines.points.push(b);
        }
    }
    markers.push(lines);
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn one_arrow_and_target_per_agent_and_the_edges() {
        let rows: Vec<AgentRow> = (1..=3)
            .map(|id| AgentRow {
                id,
                is_leader: id == 1,
                pose: Vector3::new(id as f64, 0.0, std::f64::consts::FRAC_PI_2),
                target: Vector3::new(id as f64, 1.0, 0.0),
                command: Vector3::zeros(),
                error: 1.0,
            })
            .collect();
        let h = Header::new(Default::default(), "world");
        let m = formation_markers(&h, &rows, &[(1, 3), (2, 3)]);
        assert_eq!(m.markers.len(), 7);
        let arrow = &m.markers[0];
        assert_eq!(arrow.r#type, Marker::ARROW);
        // yaw π/2 about z
        assert!(
            (arrow.pose.orientation.z - (0.5f64).sqrt()).abs() < 1e-12
                && (arrow.pose.orientation.w - (0.5f64).sqrt()).abs() < 1e-12
        );
        let lines = m.markers.last().unwrap();
        assert_eq!(lines.points.len(), 4);
        assert_eq!(lines.points[1].x, 3.0);
    }
}
