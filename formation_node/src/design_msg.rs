//! `/formation/design` (formation_msgs/FormationDesign) ↔ the supervisor's decisions
//! (formation_core::reconfig, issue 19), and `/agent_<k>/status` (AgentStatus). Pure.
//!
//! A member's parameters travel as the ROS 2 parameter YAML `formation params FILE --agent K`
//! writes (signed with the design fingerprint): the text a node reads at start-up, parsed by the
//! same reader (`formation_core::params::parse_ros_params_yaml`). A received message is checked
//! for its own shape here ([`DesignMsgError`]); [`formation_core::reconfig::Announcement::accept_for`]
//! then checks its contents (epoch, fingerprint, graph, tick).

use formation_core::config::AgentId;
use formation_core::params::{parse_ros_params_yaml, AgentParams};
use formation_core::reconfig::{edge, Announcement, Refusal};
use formation_msgs::msg::FormationDesign;
use formation_msgs::std_msgs::Header;

/// What a `/formation/design` message says.
#[derive(Debug, Clone, PartialEq)]
pub enum Received {
    /// Switch to this design at its apply tick (after [`Announcement::accept_for`]).
    Switch(Announcement),
    /// No admissible design: the team stops (`reason` says why).
    Stop { epoch: u32, lost: Vec<AgentId>, reason: String },
}

/// A `/formation/design` message that is not well formed, naming the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignMsgError {
    #[error("decision {0} is neither DECISION_SWITCH (0) nor DECISION_STOP (1)")]
    Decision(u8),
    #[error("{members} members but {params} parameter sets")]
    Lengths { members: usize, params: usize },
    #[error("members {0:?} are not ascending and distinct")]
    Members(Vec<AgentId>),
    #[error("lost_edges {0:?}: not pairs of two different agents")]
    LostEdges(Vec<AgentId>),
    #[error("params of member {member}: {reason}")]
    Params { member: AgentId, reason: String },
}

/// The message of a [`Decision::Switch`](formation_core::reconfig::Decision::Switch).
pub fn switch_msg(a: &Announcement, header: Header) -> FormationDesign {
    let members: Vec<AgentId> = a.params.keys().copied().collect();
    FormationDesign {
        header,
        decision: FormationDesign::DECISION_SWITCH,
        epoch: a.epoch,
        apply_tick: a.apply_tick,
        design_fingerprint: a.fingerprint,
        leaders: a.leaders,
        lost: a.lost.clone(),
        lost_edges: a.lost_edges.iter().flatten().copied().collect(),
        theta: a.theta,
        theta_kept: a.theta_kept,
        params: a.params.values().map(|p| p.to_ros_params_yaml_signed(a.fingerprint)).collect(),
        members,
        notes: a.notes.clone(),
        reason: String::new(),
    }
}

/// The message of a [`Decision::Stop`](formation_core::reconfig::Decision::Stop).
pub fn stop_msg(epoch: u32, lost: &[AgentId], reason: &Refusal, header: Header) -> FormationDesign {
    FormationDesign {
        header,
        decision: FormationDesign::DECISION_STOP,
        epoch,
        lost: lost.to_vec(),
        reason: reason.to_string(),
        ..Default::default()
    }
}

/// Read a `/formation/design` message (its shape; the contents are `accept_for`'s to check).
pub fn received(m: &FormationDesign) -> Result<Received, DesignMsgError> {
    match m.decision {
        FormationDesign::DECISION_STOP => {
            return Ok(Received::Stop { epoch: m.epoch, lost: m.lost.clone(), reason: m.reason.clone() })
        }
        FormationDesign::DECISION_SWITCH => {}
        d => return Err(DesignMsgError::Decision(d)),
    }
    if m.members.len() != m.params.len() {
        return Err(DesignMsgError::Lengths { members: m.members.len(), params: m.params.len() });
    }
    if m.members.windows(2).any(|w| w[0] >= w[1]) {
        return Err(DesignMsgError::Members(m.members.clone()));
    }
    if !m.lost_edges.len().is_multiple_of(2) || m.lost_edges.chunks(2).any(|p| p[0] == p[1]) {
        return Err(DesignMsgError::LostEdges(m.lost_edges.clone()));
    }
    let lost_edges = m.lost_edges.chunks(2).map(|p| edge(p[0], p[1])).collect();
    let mut params = std::collections::BTreeMap::new();
    for (&member, text) in m.members.iter().zip(&m.params) {
        let bad = |reason: String| DesignMsgError::Params { member, reason };
        let map = parse_ros_params_yaml(text).map_err(|e| bad(e.to_string()))?;
        let p = AgentParams::from_lookup(&|k| map.get(k).cloned()).map_err(|e| bad(e.to_string()))?;
        params.insert(member, p);
    }
    Ok(Received::Switch(Announcement {
        epoch: m.epoch,
        apply_tick: m.apply_tick,
        fingerprint: m.design_fingerprint,
        leaders: m.leaders,
        lost: m.lost.clone(),
        lost_edges,
        theta: m.theta,
        theta_kept: m.theta_kept,
        params,
        notes: m.notes.clone(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_core::config::FormationFile;
    use formation_core::reconfig::{Decision, Evidence, Rejection, Supervisor, SupervisorConfig};
    use std::path::Path;

    fn supervisor() -> Supervisor {
        let f =
            FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
        Supervisor::new(f, SupervisorConfig::default()).unwrap()
    }

    #[test]
    fn a_switch_survives_the_wire_exactly() {
        let mut s = supervisor();
        let Decision::Switch(a) = s.on_evidence(Evidence::Silent { id: 5 }, 1500) else { panic!() };
        let m = switch_msg(&a, Header::default());
        assert_eq!(m.members, vec![1, 2, 3, 4, 6, 7, 8, 9]);
        assert!(m.params[0].contains("design_fingerprint"), "signed: {}", m.params[0]);
        let Received::Switch(back) = received(&m).unwrap() else { panic!() };
        assert_eq!(back, *a, "every parameter bit for bit");
        assert!(back.accept_for(6, 0, 1500).is_ok());
        // (the CDR bytes of FormationDesign are checked against Cyclone DDS in msgs/tests/cdr_python.rs)
    }

    #[test]
    fn malformed_messages_name_the_field() {
        let mut s = supervisor();
        let Decision::Switch(a) = s.on_evidence(Evidence::Silent { id: 5 }, 10) else { panic!() };
        let good = switch_msg(&a, Header::default());
        let mut m = good.clone();
        m.params.pop();
        assert_eq!(received(&m).unwrap_err(), DesignMsgError::Lengths { members: 8, params: 7 });
        let mut m = good.clone();
        m.members.swap(0, 1);
        assert!(matches!(received(&m).unwrap_err(), DesignMsgError::Members(_)));
        let mut m = good.clone();
        m.params[2] = m.params[2].replace("role: follower", "role: pilot");
        let e = received(&m).unwrap_err().to_string();
        assert!(e.starts_with("params of member 3: ") && e.contains("pilot"), "{e}");
        let mut m = good.clone();
        m.decision = 7;
        assert_eq!(received(&m).unwrap_err(), DesignMsgError::Decision(7));
        // well formed, but the fingerprint is not the parameters': accept_for refuses
        let mut m = good;
        m.design_fingerprint += 1;
        let Received::Switch(forged) = received(&m).unwrap() else { panic!() };
        assert!(matches!(forged.accept_for(3, 0, 10), Err(Rejection::WrongFingerprint { .. })));
    }

    #[test]
    fn a_stop_carries_its_reason() {
        let r = Refusal::TooFew { left: 2, survivors: vec![1, 2] };
        let m = stop_msg(4, &[3, 4], &r, Header::default());
        assert_eq!(received(&m).unwrap(), Received::Stop { epoch: 4, lost: vec![3, 4], reason: r.to_string() });
    }
}
