//! From the wire to [`Input`]: every field a follower receives is checked before the state machine
//! sees it (formation_node::wire), each rejection naming topic, field and value:
//! * `relative/agent_<i>`: observer_id = this agent, target_id = i (the topic's owner pair),
//!   finite pose, valid stamp (not in the future of this node's clock);
//! * `/agent_<i>/sweep`: sender_id = i (the topic's owner, never the body's word), a known kind,
//!   finite value, valid stamp, the design fingerprint of this agent's parameters.
//!
//! Steps are checked against the step window by [`crate::FollowerStep`] (saturating arithmetic).

use formation_core::config::AgentId;
use formation_msgs::msg::{RelativeState, SweepMessage};
use formation_node::convert::vector_of_pose2d;
use formation_node::wire;
use nalgebra::Vector3;

use crate::{Input, SweepKind};

/// A relative measurement received on `relative/agent_<target>` by agent `me`.
pub fn relative_input(m: &RelativeState, me: AgentId, target: AgentId, now: Option<f64>) -> Result<Input, String> {
    let topic = format!("/agent_{me}/relative/agent_{target}");
    wire::owner(&topic, "observer_id", m.observer_id, me)?;
    if m.target_id != target {
        return Err(format!("target_id = {} on {topic}, whose owner is {target}: a message about agent {}, which this agent does not sense on this topic", m.target_id, m.target_id));
    }
    let g_rel = vector_of_pose2d(&m.pose);
    wire::finite(&format!("{topic} pose"), g_rel.as_slice())?;
    let stamp = wire::stamp(&format!("{topic} header.stamp"), m.header.stamp.to_secs_f64(), now)?;
    Ok(Input::Relative { step: m.step, stamp, target, g_rel })
}

/// A sweep message received on `/agent_<owner>/sweep` by an agent whose parameters carry design
/// fingerprint `fingerprint` (0: not known, not checked).
pub fn sweep_input(m: &SweepMessage, owner: AgentId, fingerprint: u64, now: Option<f64>) -> Result<Input, String> {
    let topic = format!("/agent_{owner}/sweep");
    wire::owner(&topic, "sender_id", m.sender_id, owner)?;
    let kind = match m.kind {
        SweepMessage::KIND_BETA => SweepKind::Beta,
        SweepMessage::KIND_VELOCITY => SweepKind::Velocity,
        other => return Err(format!("{topic}: unknown kind {other}")),
    };
    if fingerprint != 0 && m.design_fingerprint != fingerprint {
        return Err(format!(
            "{topic}: design fingerprint {} differs from this agent's {fingerprint}: agent {owner} runs the parameters of another design (regenerate every agent's parameters with `formation params FILE --all`)",
            m.design_fingerprint
        ));
    }
    let value = Vector3::from(m.value);
    wire::finite(&format!("{topic} value"), value.as_slice())?;
    let stamp = wire::stamp(&format!("{topic} header.stamp"), m.header.stamp.to_secs_f64(), now)?;
    Ok(Input::Sweep { step: m.step, stamp, sender: owner, kind, value })
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_msgs::geometry_msgs::Pose2D;
    use formation_node::convert::world_header;

    fn rel(observer: u32, target: u32, x: f64, t: f64) -> RelativeState {
        RelativeState { header: world_header(t), observer_id: observer, target_id: target, step: 5, pose: Pose2D { x, y: 0.0, theta: 0.0 }, ..Default::default() }
    }

    fn sweep(sender: u32, kind: u8, v: f64, t: f64, fp: u64) -> SweepMessage {
        SweepMessage { header: world_header(t), sender_id: sender, step: 5, kind, value: [v, 0.0, 0.0], design_fingerprint: fp }
    }

    #[test]
    fn relative_checks() {
        assert!(matches!(relative_input(&rel(4, 3, 1.0, 0.05), 4, 3, Some(0.05)), Ok(Input::Relative { step: 5, target: 3, .. })));
        let e = relative_input(&rel(6, 3, 1.0, 0.05), 4, 3, None).unwrap_err();
        assert!(e.contains("observer_id = 6") && e.contains("/agent_4/relative/agent_3"), "{e}");
        assert!(relative_input(&rel(4, 9, 1.0, 0.05), 4, 3, None).unwrap_err().contains("target_id = 9"));
        assert!(relative_input(&rel(4, 3, f64::INFINITY, 0.05), 4, 3, None).unwrap_err().contains("non-finite"));
        assert!(relative_input(&rel(4, 3, 1.0, 2e9), 4, 3, Some(10.0)).unwrap_err().contains("in the future"));
    }

    #[test]
    fn sweep_checks() {
        let fp = 12345;
        assert!(matches!(sweep_input(&sweep(3, 1, 1.0, 0.0, fp), 3, fp, Some(0.0)), Ok(Input::Sweep { sender: 3, kind: SweepKind::Velocity, .. })));
        // the sender is the topic's owner, whatever the body says
        assert!(sweep_input(&sweep(9, 1, 1.0, 0.0, fp), 3, fp, None).unwrap_err().contains("sender_id = 9 on /agent_3/sweep"));
        assert!(sweep_input(&sweep(3, 7, 1.0, 0.0, fp), 3, fp, None).unwrap_err().contains("unknown kind 7"));
        assert!(sweep_input(&sweep(3, 1, f64::NAN, 0.0, fp), 3, fp, None).unwrap_err().contains("non-finite"));
        assert!(sweep_input(&sweep(3, 1, 1.0, 2e9, fp), 3, fp, Some(3.0)).unwrap_err().contains("in the future"));
        let e = sweep_input(&sweep(3, 1, 1.0, 0.0, 0xDEAD), 3, fp, None).unwrap_err();
        assert!(e.contains("fingerprint") && e.contains("57005") && e.contains("12345"), "{e}");
        // an agent without a fingerprint in its parameters does not check
        assert!(sweep_input(&sweep(3, 1, 1.0, 0.0, 0xDEAD), 3, 0, None).is_ok());
    }
}
