//! A follower's subscriptions that change while it runs (issue 19): the sweep topics of its
//! design's partners (exactly those: the isolation audit holds at every moment) and, once
//! promoted to leader (crate::promote), its own `gps` and `/formation/maneuver`. Each message is
//! checked on the wire before it enters the inbox.

use formation_msgs::msg::{AgentPose, ManeuverState, SweepMessage};
use formation_node::agent_shell::{known_now, AgentEvent, Resubscribe};
use formation_node::reader::{Inbox, Verdict};
use formation_node::{qos, NodeShell};

use crate::node::Accept;
use crate::promote::{AgentInput, LEADER_INPUTS};

/// Read exactly these sweep topics: (sender, kind code); the others this follower read are
/// dropped (the isolation audit holds at every moment). Each message is checked on the wire
/// against the fingerprints of [`Accept`]. `(own id, LEADER_INPUTS)` in the list: promoted
/// (crate::promote), read the agent's own `gps` (fixes older than `fix_age` s before the
/// clock shed) and `/formation/maneuver` from now on.
pub fn sweep_subscriber(
    clock: formation_node::Clock,
    accept: std::sync::Arc<std::sync::Mutex<Accept>>,
    loop_qos: formation_node::qos::LoopQos,
    (own, fix_age): (u32, Option<f64>),
) -> Resubscribe<AgentInput> {
    let mut leader_inputs = false;
    Box::new(move |shell: &mut NodeShell, inbox: &mut Inbox<AgentEvent<AgentInput>>, topics: &[(u32, u8)]| {
        let mut lines = Vec::new();
        if !leader_inputs && topics.contains(&(own, LEADER_INPUTS)) {
            leader_inputs = true;
            lines.extend(subscribe_leader_inputs(shell, inbox, &clock, loop_qos, (own, fix_age)));
        }
        let topics: Vec<(u32, u8)> = topics.iter().copied().filter(|&(_, k)| k != LEADER_INPUTS).collect();
        let topics = topics.as_slice();
        let want: Vec<String> = topics.iter().map(|&(i, k)| formation_node::agent_io::sweep_topic(i, k)).collect();
        for key in inbox.keys() {
            if key.starts_with("/agent_") && !want.contains(&key) {
                inbox.unforward(&key);
                lines.push(format!("unsubscribed {key}"));
            }
        }
        let have = inbox.keys();
        for &(i, code) in topics {
            let topic = formation_node::agent_io::sweep_topic(i, code);
            if have.contains(&topic) {
                continue;
            }
            let kind =
                if code == SweepMessage::KIND_BETA { crate::SweepKind::Beta } else { crate::SweepKind::Velocity };
            match shell.subscription::<SweepMessage>(&topic, qos::control_reader(loop_qos)) {
                Ok(sw) => {
                    let (c, acc) = (clock.clone(), accept.clone());
                    inbox.forward_keyed(&topic, sw, &topic, move |m: SweepMessage| {
                        let fps = acc.lock().unwrap_or_else(|e| e.into_inner()).fingerprints.clone();
                        let fp = if fps.contains(&m.design_fingerprint) || fps.contains(&0) {
                            m.design_fingerprint
                        } else {
                            fps.last().copied().unwrap_or(0)
                        };
                        match crate::wire::sweep_input(&m, i, kind, fp, known_now(&c)) {
                            Ok(input) => Verdict::Forward(AgentEvent::Input(AgentInput::Follower(input))),
                            Err(why) => Verdict::Reject(why.to_string()),
                        }
                    });
                    lines.push(format!("subscribed {topic}"));
                }
                Err(e) => lines.push(format!("subscribing {topic} failed: {e}")),
            }
        }
        lines
    })
}

/// A promoted follower's leader inputs, as leader_node reads them: its `gps` and the planner's
/// `/formation/maneuver`, each checked on the wire (leader_node::wire).
fn subscribe_leader_inputs(
    shell: &mut NodeShell,
    inbox: &mut Inbox<AgentEvent<AgentInput>>,
    clock: &formation_node::Clock,
    loop_qos: formation_node::qos::LoopQos,
    (id, fix_age): (u32, Option<f64>),
) -> Vec<String> {
    use leader_node::node::Input as L;
    let mut lines = Vec::new();
    match shell.subscription::<AgentPose>("gps", qos::control_reader(loop_qos)) {
        Ok(sub) => {
            let c = clock.clone();
            inbox.forward(sub, &format!("/agent_{id}/gps"), move |m: AgentPose| {
                match leader_node::wire::fix_input(&m, id, known_now(&c), fix_age) {
                    Ok(f) => Verdict::Forward(AgentEvent::Input(AgentInput::Leader(L::Fix(f)))),
                    Err(why) => Verdict::Reject(why.to_string()),
                }
            });
            lines.push(format!("subscribed /agent_{id}/gps"));
        }
        Err(e) => lines.push(format!("subscribing /agent_{id}/gps failed: {e}")),
    }
    match shell.subscription::<ManeuverState>("/formation/maneuver", qos::latched()) {
        Ok(sub) => {
            let c = clock.clone();
            inbox.forward(sub, "/formation/maneuver", move |m: ManeuverState| match leader_node::wire::maneuver_input(
                &m,
                known_now(&c),
            ) {
                Ok(x) => Verdict::Forward(AgentEvent::Input(AgentInput::Leader(L::Maneuver(x)))),
                Err(why) => Verdict::Reject(why.to_string()),
            });
            lines.push("subscribed /formation/maneuver".to_string());
        }
        Err(e) => lines.push(format!("subscribing /formation/maneuver failed: {e}")),
    }
    lines
}
