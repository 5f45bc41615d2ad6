//! From the wire to the leader's inputs, every field checked (formation_node::wire), each
//! rejection naming topic, field and value:
//! * `/agent_<k>/gps`: agent_id = k (the topic's owner), finite pose, valid stamp, with sim time
//!   not older than the window before the node's clock (a stray fix stamped long ago would
//!   otherwise look like a restarted world);
//! * `/formation/maneuver`: finite values, valid stamp, not more than
//!   [`formation_node::wire::MAX_AHEAD_S`] after this node's clock (a sample stamped in the future
//!   would otherwise be "the newest" for ever and freeze g*).

use formation_core::config::AgentId;
use formation_msgs::msg::{AgentPose, ManeuverState};
use formation_node::convert::{maneuver_of_msg, vector_of_pose2d};
use formation_node::wire::{self, WireError};

use crate::{Fix, Maneuver};

/// `max_age`: with sim time (the world's clock), how far before `now` a fix may be stamped;
/// `None` with wall time (a world on sim time stamps in its own time base).
pub fn fix_input(m: &AgentPose, me: AgentId, now: Option<f64>, max_age: Option<f64>) -> Result<Fix, WireError> {
    let topic = format!("/agent_{me}/gps");
    wire::owner(&topic, "agent_id", m.agent_id, me)?;
    let pose = vector_of_pose2d(&m.pose);
    wire::finite(&format!("{topic} pose"), pose.as_slice())?;
    let stamp = wire::stamp(&format!("{topic} header.stamp"), m.header.stamp.to_secs_f64(), now)?;
    if let Some(max_age) = max_age {
        wire::recent(&format!("{topic} header.stamp"), stamp, now, max_age)?;
    }
    Ok(Fix { step: m.step, stamp, pose })
}

pub fn maneuver_input(m: &ManeuverState, now: Option<f64>) -> Result<Maneuver, WireError> {
    let s = maneuver_of_msg(m);
    for (name, v) in [("s", s.s), ("tau", s.tau), ("s_dot", s.s_dot), ("tau_dot", s.tau_dot)] {
        wire::finite(&format!("/formation/maneuver {name}"), v.as_slice())?;
    }
    wire::stamp("/formation/maneuver header.stamp", s.stamp, now)?;
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_msgs::geometry_msgs::Pose2D;
    use formation_node::convert::world_header;

    #[test]
    fn gps_and_maneuver_checks() {
        let gps = |id: u32, x: f64, t: f64| AgentPose {
            header: world_header(t),
            agent_id: id,
            step: 3,
            pose: Pose2D { x, y: 0.0, theta: 0.0 },
        };
        assert_eq!(fix_input(&gps(1, 2.0, 0.03), 1, Some(0.03), Some(0.64)).unwrap().pose[0], 2.0);
        assert!(fix_input(&gps(7, 2.0, 0.03), 1, None, None)
            .unwrap_err()
            .to_string()
            .contains("agent_id = 7 on /agent_1/gps"));
        assert!(fix_input(&gps(1, f64::NAN, 0.03), 1, None, None).unwrap_err().to_string().contains("non-finite"));
        assert!(fix_input(&gps(1, 2.0, 2e9), 1, Some(5.0), None).unwrap_err().to_string().contains("in the future"));
        assert!(fix_input(&gps(1, 2.0, 0.0), 1, Some(10.0), Some(0.64)).unwrap_err().to_string().contains("old"));
        assert!(fix_input(&gps(1, 2.0, 0.0), 1, Some(10.0), None).is_ok(), "wall time: no age check");
        let man = |s0: f64, t: f64| ManeuverState { header: world_header(t), s: [s0, 1.0, 1.0], ..Default::default() };
        assert_eq!(maneuver_input(&man(2.0, 4.0), Some(4.0)).unwrap().s[0], 2.0);
        assert!(maneuver_input(&man(f64::NAN, 4.0), Some(4.0)).unwrap_err().to_string().contains("non-finite"));
        let e = maneuver_input(&man(9.0, 2e9), Some(15.0)).unwrap_err();
        assert!(e.to_string().contains("in the future"), "{e}");
    }
}
