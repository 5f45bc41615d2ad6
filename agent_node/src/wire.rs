//! From the wire to [`Input`]: every field a follower receives is checked before the state machine
//! sees it (formation_node::wire), each rejection naming topic, field and value:
//! * `relative` (formation_msgs/RelativeStates, both neighbours' measurements of a tick in one
//!   message): observer_id = this agent (the topic's owner) in the message and in each element, at
//!   most two elements, each about one of the two sensed neighbours, with a finite pose and a valid
//!   stamp (not in the future of this node's clock); each element is taken or rejected on its own;
//! * `/agent_<i>/sweep/beta`, `/agent_<i>/sweep/velocity`: sender_id = i (the topic's owner,
//!   never the body's word), the topic's kind, finite value, valid stamp, the design fingerprint
//!   of this agent's parameters.
//!
//! Steps are checked against the step window by [`crate::FollowerStep`] (saturating arithmetic).

use formation_core::config::AgentId;
use formation_msgs::msg::{RelativeState, RelativeStates, SweepMessage};
use formation_node::convert::vector_of_pose2d;
use formation_node::wire::{self, WireError};
use nalgebra::Vector3;

use crate::{Input, SweepKind};

/// The relative measurements of one tick received on `/agent_<me>/relative` by agent `me`, which
/// senses `neighbours`: one result per element (a bad element does not cost the good one), or one
/// rejection for the whole message when its own observer_id or size is wrong.
pub fn relatives_input(
    m: &RelativeStates,
    me: AgentId,
    neighbours: [AgentId; 2],
    now: Option<f64>,
) -> Vec<Result<Input, WireError>> {
    let topic = format!("/agent_{me}/relative");
    if let Err(why) = wire::owner(&topic, "observer_id", m.observer_id, me) {
        return vec![Err(why)];
    }
    if m.states.len() > neighbours.len() {
        return vec![Err(WireError::Invalid(format!(
            "{topic}: {} states in one message; agent {me} senses {} neighbours ({neighbours:?})",
            m.states.len(),
            neighbours.len()
        )))];
    }
    m.states
        .iter()
        .enumerate()
        .map(|(n, s)| relative_input(s, &format!("{topic} states[{n}]"), me, neighbours, now))
        .collect()
}

/// [`relatives_input`] against the neighbour pairs of every accepted design (the running one
/// first; around a switch, the announced one too): the first pair for which every element
/// checks, else the running pair's verdicts.
pub fn relatives_of_designs(
    m: &RelativeStates,
    me: AgentId,
    pairs: &[[AgentId; 2]],
    now: Option<f64>,
) -> Vec<Result<Input, WireError>> {
    let mut tries = pairs.iter().map(|&n| relatives_input(m, me, n, now));
    let first = tries.next().unwrap_or_default();
    if first.iter().all(Result::is_ok) {
        return first;
    }
    tries.find(|t| t.iter().all(Result::is_ok)).unwrap_or(first)
}

/// One element (`field`, for the reasons) of a `relative` message.
fn relative_input(
    m: &RelativeState,
    field: &str,
    me: AgentId,
    neighbours: [AgentId; 2],
    now: Option<f64>,
) -> Result<Input, WireError> {
    if m.observer_id != me {
        return Err(WireError::Invalid(format!(
            "{field}.observer_id = {}, but the topic's owner is {me}",
            m.observer_id
        )));
    }
    let target = m.target_id;
    if !neighbours.contains(&target) {
        return Err(WireError::Invalid(format!("{field}.target_id = {target}: a message about agent {target}, which agent {me} does not sense (it senses {neighbours:?})")));
    }
    let g_rel = vector_of_pose2d(&m.pose);
    wire::finite(&format!("{field}.pose"), g_rel.as_slice())?;
    let stamp = wire::stamp(&format!("{field}.header.stamp"), m.header.stamp.to_secs_f64(), now)?;
    Ok(Input::Relative { step: m.step, stamp, target, g_rel })
}

/// The wire value of `kind`.
pub fn kind_code(kind: SweepKind) -> u8 {
    match kind {
        SweepKind::Beta => SweepMessage::KIND_BETA,
        SweepKind::Velocity => SweepMessage::KIND_VELOCITY,
    }
}

/// The topic of `owner`'s sweep messages of `kind`.
pub fn sweep_topic(owner: AgentId, kind: SweepKind) -> String {
    formation_node::agent_io::sweep_topic(owner, kind_code(kind))
}

/// A sweep message received on `owner`'s topic of `kind` ([`sweep_topic`]) by an agent whose
/// parameters carry design fingerprint `fingerprint` (0: not known, not checked).
pub fn sweep_input(
    m: &SweepMessage,
    owner: AgentId,
    kind: SweepKind,
    fingerprint: u64,
    now: Option<f64>,
) -> Result<Input, WireError> {
    let topic = sweep_topic(owner, kind);
    wire::owner(&topic, "sender_id", m.sender_id, owner)?;
    if m.kind != kind_code(kind) {
        return Err(WireError::Invalid(format!(
            "{topic}: kind {} on the topic of kind {} ({kind:?})",
            m.kind,
            kind_code(kind)
        )));
    }
    if fingerprint != 0 && m.design_fingerprint != fingerprint {
        return Err(WireError::Invalid(format!(
            "{topic}: design fingerprint {} differs from this agent's {fingerprint}: agent {owner} runs the parameters of another design (regenerate every agent's parameters with `formation params FILE --all`)",
            m.design_fingerprint
        )));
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
        RelativeState {
            header: world_header(t),
            observer_id: observer,
            target_id: target,
            step: 5,
            pose: Pose2D { x, y: 0.0, theta: 0.0 },
            ..Default::default()
        }
    }

    fn sweep(sender: u32, kind: u8, v: f64, t: f64, fp: u64) -> SweepMessage {
        SweepMessage {
            header: world_header(t),
            sender_id: sender,
            step: 5,
            kind,
            value: [v, 0.0, 0.0],
            design_fingerprint: fp,
        }
    }

    fn bundle(observer: u32, states: Vec<RelativeState>) -> RelativeStates {
        RelativeStates { header: world_header(0.05), observer_id: observer, states }
    }

    /// The one element's verdict of a one-element message.
    fn one(s: RelativeState, now: Option<f64>) -> Result<Input, WireError> {
        let mut v = relatives_input(&bundle(4, vec![s]), 4, [3, 5], now);
        assert_eq!(v.len(), 1);
        v.remove(0)
    }

    #[test]
    fn around_a_switch_either_designs_neighbours_are_taken() {
        let m = bundle(4, vec![rel(4, 3, 1.0, 0.05), rel(4, 6, 2.0, 0.05)]);
        // running design senses 3 and 5, the announced one 3 and 6
        let v = relatives_of_designs(&m, 4, &[[3, 5], [3, 6]], None);
        assert!(
            matches!(v[..], [Ok(Input::Relative { target: 3, .. }), Ok(Input::Relative { target: 6, .. })]),
            "{v:?}"
        );
        // neither design's: the running design's reasons
        let v = relatives_of_designs(&m, 4, &[[3, 5], [3, 7]], None);
        assert!(matches!(&v[..], [Ok(_), Err(e)] if e.to_string().contains("target_id = 6")), "{v:?}");
        // no design accepted at all: nothing taken
        assert!(relatives_of_designs(&m, 4, &[], None).is_empty());
    }

    #[test]
    fn relative_checks() {
        let both = relatives_input(&bundle(4, vec![rel(4, 3, 1.0, 0.05), rel(4, 5, 2.0, 0.05)]), 4, [3, 5], Some(0.05));
        assert!(
            matches!(
                both[..],
                [Ok(Input::Relative { step: 5, target: 3, .. }), Ok(Input::Relative { step: 5, target: 5, .. })]
            ),
            "{both:?}"
        );
        // the message's own observer, and its size
        let e = relatives_input(&bundle(6, vec![rel(4, 3, 1.0, 0.05)]), 4, [3, 5], None);
        assert!(
            matches!(&e[..], [Err(e)] if e.to_string().contains("observer_id = 6") && e.to_string().contains("/agent_4/relative")),
            "{e:?}"
        );
        let e = relatives_input(&bundle(4, vec![rel(4, 3, 1.0, 0.05); 3]), 4, [3, 5], None);
        assert!(matches!(&e[..], [Err(e)] if e.to_string().contains("3 states")), "{e:?}");
        // each element on its own: a bad one does not cost the good one
        let v = relatives_input(&bundle(4, vec![rel(4, 9, 1.0, 0.05), rel(4, 5, 2.0, 0.05)]), 4, [3, 5], None);
        assert!(
            matches!(&v[..], [Err(e), Ok(Input::Relative { target: 5, .. })] if e.to_string().contains("states[0].target_id = 9")),
            "{v:?}"
        );
        assert!(one(rel(6, 3, 1.0, 0.05), None).unwrap_err().to_string().contains("states[0].observer_id = 6"));
        assert!(one(rel(4, 3, f64::INFINITY, 0.05), None).unwrap_err().to_string().contains("non-finite"));
        assert!(one(rel(4, 3, 1.0, 2e9), Some(10.0)).unwrap_err().to_string().contains("in the future"));
        assert!(relatives_input(&bundle(4, vec![]), 4, [3, 5], None).is_empty());
    }

    #[test]
    fn sweep_checks() {
        let fp = 12345;
        let v = SweepKind::Velocity;
        assert!(matches!(
            sweep_input(&sweep(3, 1, 1.0, 0.0, fp), 3, v, fp, Some(0.0)),
            Ok(Input::Sweep { sender: 3, kind: SweepKind::Velocity, .. })
        ));
        assert!(matches!(
            sweep_input(&sweep(3, 0, 1.0, 0.0, fp), 3, SweepKind::Beta, fp, Some(0.0)),
            Ok(Input::Sweep { sender: 3, kind: SweepKind::Beta, .. })
        ));
        // the sender is the topic's owner, whatever the body says
        assert!(sweep_input(&sweep(9, 1, 1.0, 0.0, fp), 3, v, fp, None)
            .unwrap_err()
            .to_string()
            .contains("sender_id = 9 on /agent_3/sweep/velocity"));
        // the kind is the topic's
        assert!(sweep_input(&sweep(3, 7, 1.0, 0.0, fp), 3, v, fp, None)
            .unwrap_err()
            .to_string()
            .contains("kind 7 on the topic of kind 1"));
        assert!(sweep_input(&sweep(3, 0, 1.0, 0.0, fp), 3, v, fp, None)
            .unwrap_err()
            .to_string()
            .contains("/agent_3/sweep/velocity: kind 0"));
        assert!(sweep_input(&sweep(3, 1, f64::NAN, 0.0, fp), 3, v, fp, None)
            .unwrap_err()
            .to_string()
            .contains("non-finite"));
        assert!(sweep_input(&sweep(3, 1, 1.0, 2e9, fp), 3, v, fp, Some(3.0))
            .unwrap_err()
            .to_string()
            .contains("in the future"));
        let e = sweep_input(&sweep(3, 1, 1.0, 0.0, 0xDEAD), 3, v, fp, None).unwrap_err();
        assert!(
            e.to_string().contains("fingerprint") && e.to_string().contains("57005") && e.to_string().contains("12345"),
            "{e}"
        );
        // an agent without a fingerprint in its parameters does not check
        assert!(sweep_input(&sweep(3, 1, 1.0, 0.0, 0xDEAD), 3, v, 0, None).is_ok());
    }
}
