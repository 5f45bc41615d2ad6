//! A spare joining a running team (issue 19; docs/DESIGN.md "Joining"): `agent_node` started with
//! `join:=true`, `follow_design:=true` and only its `agent_id` of the formation's parameters. Until
//! a `/formation/design` adds it, it commands nothing and says so on `/agent_<k>/status`
//! (`STATE_JOINING`, the supervisor's evidence: `Supervisor::on_join`). The first announcement
//! that makes it a member, checked as every member checks one
//! ([`FollowerSwitch::join`](crate::switch::FollowerSwitch::join)), gives it its parameters, the
//! fingerprint and the tick it runs from; the node then starts as any follower does.

use std::time::Duration;

use formation_core::config::AgentId;
use formation_core::params::{AgentParams, FollowerParams};
use formation_msgs::msg::{AgentStatus, FormationDesign};
use formation_node::design_msg::{received, Received};
use formation_node::reader::{Inbox, Verdict};
use formation_node::{qos, NodeShell};

use formation_core::reconfig::Role;

use crate::switch::SwitchError;

/// Why a spare did not join.
#[derive(Debug, thiserror::Error)]
pub enum JoinError {
    #[error("spare {agent}: the team stopped (epoch {epoch}) before adding it: {reason}")]
    TeamStopped { agent: AgentId, epoch: u32, reason: String },
    #[error("spare {agent}: shut down before a design added it")]
    Shutdown { agent: AgentId },
    #[error("spare {agent}: parameter '{name}' is {given}, the design that added it has {design}")]
    Given { agent: AgentId, name: String, given: String, design: String },
    #[error("agent_node: join:=true needs agent_id:=K (an integer >= 1), got {got}")]
    AgentId { got: String },
    #[error(transparent)]
    Ros(#[from] formation_node::Error),
}

/// `join:=true` (a spare): its `agent_id`, the only formation parameter it has (None: not a spare).
pub fn joining(params: &formation_node::Params) -> Result<Option<AgentId>, JoinError> {
    use formation_node::ParamValue;
    if !matches!(params.get("join"), Some(ParamValue::Bool(true))) {
        return Ok(None);
    }
    match params.get("agent_id") {
        Some(ParamValue::Int(i)) if *i >= 1 && *i <= u32::MAX as i64 => Ok(Some(*i as u32)),
        other => Err(JoinError::AgentId { got: format!("{other:?}") }),
    }
}

/// The design that added the spare.
#[derive(Debug, Clone)]
pub struct Joined {
    pub params: FollowerParams,
    pub fingerprint: u64,
    pub epoch: u32,
    /// The first tick it commands.
    pub apply_tick: u64,
}

/// One `/formation/design` message for spare `id` at the node's time `now` (s): the design that
/// adds it, or what to log (and whether the spare must give up: the team stopped).
pub fn consider(m: &FormationDesign, id: AgentId, now: f64) -> Result<Joined, (bool, String)> {
    match received(m) {
        Err(e) => Err((false, format!("spare {id}: /formation/design rejected: {e}"))),
        Ok(Received::Stop { epoch, reason, .. }) => Err((true, format!("epoch {epoch}: {reason}"))),
        Ok(Received::Switch(a)) => {
            let rate = match a.params.get(&id) {
                Some(AgentParams::Follower(p)) => p.control_rate,
                Some(AgentParams::Leader(p)) => p.control_rate,
                None => 1.0,
            };
            let tick = (now.max(0.0) * rate).round() as u64;
            // checked as every member checks an announcement (Announcement::accept_for)
            match a.accept_for(id, 0, tick) {
                Ok(Role::Member(AgentParams::Follower(p))) => {
                    Ok(Joined { params: p, fingerprint: a.fingerprint, epoch: a.epoch, apply_tick: a.apply_tick })
                }
                Ok(Role::Member(AgentParams::Leader(_))) => Err((false, SwitchError::Promoted(id).to_string())),
                Ok(Role::Dropped) => {
                    Err((false, format!("{} (waiting)", SwitchError::NotAdded { agent: id, epoch: a.epoch })))
                }
                Err(e) => Err((false, format!("spare {id}: /formation/design of epoch {} rejected: {e}", a.epoch))),
            }
        }
    }
}

/// The formation parameters a spare was started with besides `agent_id` (`control_rate`, `law`:
/// launch scripts pass them to every follower) must be those of the design that added it.
pub fn check_given(j: &Joined, given: &[(&str, Option<formation_node::ParamValue>)]) -> Result<(), JoinError> {
    use formation_node::ParamValue;
    for (name, v) in given {
        let ok = match (*name, v) {
            (_, None) | ("agent_id", _) => true,
            ("control_rate", Some(ParamValue::Double(r))) => (r - j.params.control_rate).abs() <= 1e-9,
            ("control_rate", Some(ParamValue::Int(r))) => (*r as f64 - j.params.control_rate).abs() <= 1e-9,
            ("law", Some(ParamValue::Str(l))) => *l == j.params.law.to_string(),
            _ => false,
        };
        if !ok {
            return Err(JoinError::Given {
                agent: j.params.agent_id,
                name: name.to_string(),
                given: format!("{v:?}"),
                design: match *name {
                    "law" => j.params.law.to_string(),
                    _ => j.params.control_rate.to_string(),
                },
            });
        }
    }
    Ok(())
}

/// Announce spare `id` every `heartbeat` s (wall), with the nominal pose it was given (`[]`: none,
/// the file's is taken), until a design adds it.
pub async fn wait_to_join(
    shell: &mut NodeShell,
    id: AgentId,
    heartbeat: f64,
    nominal: &[f64],
) -> Result<Joined, JoinError> {
    let status = shell.publisher::<AgentStatus>("status", qos::commands())?;
    let sub = shell.subscription::<FormationDesign>("/formation/design", qos::latched())?;
    let mut inbox: Inbox<Box<FormationDesign>> = Inbox::new(16);
    inbox.forward(sub, "/formation/design", |m: FormationDesign| Verdict::Forward(Box::new(m)));
    let stop = shell.shutdown_token();
    let period = Duration::from_secs_f64(if heartbeat > 0.0 { heartbeat } else { 0.2 });
    let mut beat = tokio::time::interval(period);
    let pose =
        if nominal.is_empty() { "the file's nominal pose".to_string() } else { format!("nominal pose {nominal:?}") };
    log::info!(
        "spare {id}: joining ({pose}): announcing itself on /agent_{id}/status until a /formation/design adds it"
    );
    let out = loop {
        tokio::select! {
            _ = beat.tick() => {
                let msg = AgentStatus {
                    header: formation_node::convert::world_header(shell.clock().now_secs()),
                    agent_id: id,
                    epoch: 0,
                    design_fingerprint: 0,
                    state: AgentStatus::STATE_JOINING,
                    stale_inputs: vec![],
                    nominal_pose: nominal.to_vec(),
                    late_commands: 0,
                };
                if let Err(e) = status.publish(msg) {
                    log::warn!("spare {id}: status: {e:?}");
                }
            }
            m = inbox.recv() => {
                let Some(m) = m else { break Err(JoinError::Shutdown { agent: id }) };
                match consider(&m, id, shell.clock().now_secs()) {
                    Ok(j) => break Ok(j),
                    Err((true, why)) => {
                        let (epoch, reason) = (m.epoch, why);
                        break Err(JoinError::TeamStopped { agent: id, epoch, reason });
                    }
                    Err((false, why)) => log::warn!("{why}"),
                }
            }
            _ = stop.wait() => break Err(JoinError::Shutdown { agent: id }),
        }
    };
    inbox.stop().await;
    if let Ok(j) = &out {
        log::warn!(
            "spare {id}: joined: design of epoch {} (fingerprint {}) from tick {}: senses {:?}",
            j.epoch,
            j.fingerprint,
            j.apply_tick,
            j.params.neighbors
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_node::{ParamValue, Params};

    fn params(kv: &[(&str, ParamValue)]) -> Params {
        let kv: Vec<(String, ParamValue)> = kv.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
        Params::resolve("/agent_10/agent_node", &[], &kv).unwrap()
    }

    #[test]
    fn a_spare_is_join_true_with_a_positive_agent_id() {
        let yes = ParamValue::Bool(true);
        assert_eq!(joining(&params(&[("join", yes.clone()), ("agent_id", ParamValue::Int(10))])).unwrap(), Some(10));
        assert_eq!(joining(&params(&[("agent_id", ParamValue::Int(10))])).unwrap(), None, "not a spare");
        for bad in [vec![("join", yes.clone())], vec![("join", yes.clone()), ("agent_id", ParamValue::Int(0))]] {
            let e = joining(&params(&bad)).unwrap_err().to_string();
            assert!(e.contains("join:=true needs agent_id:=K"), "{bad:?}: {e}");
        }
    }
}
