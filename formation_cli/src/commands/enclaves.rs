//! `formation enclaves`: the DDS Security enclaves of a formation (issue 20) — one identity per
//! node, with the DDS topics it may publish and subscribe to, derived from the formation's own
//! graph: follower k publishes only its own `/agent_k/*` outputs and subscribes only to its
//! `/agent_k/relative` and to what its two sensed neighbours publish; a leader its GPS fix and
//! the maneuver; the world its sensor topics for every agent; the planner its topics; the
//! `/operator` may send goals, missions and obstacles. `tools/make_keystore.sh` turns this into an
//! SROS2 keystore.
//!
//! DDS topic names as ROS 2 maps them: `rt/` topics, `rq/`/`rr/` service requests and replies;
//! every node also has its ROS infrastructure (`ros_discovery_info`, `rt/rosout`,
//! `rt/parameter_events`, its own parameter services) and, with sim time, `rt/clock`.

use std::fmt::Write as _;
use std::path::Path;

use formation_core::config::AgentId;
use formation_core::config::FormationFile;
use formation_core::design::Design;

use super::emit;
use crate::error::Fail;

/// One node's identity: its enclave (= its fully qualified node name) and its DDS topics.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct EnclaveSpec {
    pub(crate) enclave: String,
    pub(crate) publish: Vec<String>,
    pub(crate) subscribe: Vec<String>,
}

const ACTION: &str = "formation/execute_maneuver/_action";

fn rt(names: &[&str]) -> Vec<String> {
    names.iter().map(|n| format!("rt/{n}")).collect()
}

/// What every node has: ROS discovery, rosout, parameter events and services, sim time.
fn node(enclave: String, mut publish: Vec<String>, mut subscribe: Vec<String>) -> EnclaveSpec {
    publish.extend(["ros_discovery_info".into(), "rt/rosout".into(), "rt/parameter_events".into()]);
    publish.push(format!("rr{enclave}/*"));
    subscribe.extend(["ros_discovery_info".into(), "rt/parameter_events".into(), "rt/clock".into()]);
    subscribe.push(format!("rq{enclave}/*"));
    EnclaveSpec { enclave, publish, subscribe }
}

/// The outputs of agent k (both roles): its sweep topics, commands, status heartbeat.
fn agent_outputs(k: AgentId, follower: bool) -> Vec<String> {
    let mut v = vec![format!("rt/agent_{k}/sweep/velocity")];
    if follower {
        v.push(format!("rt/agent_{k}/sweep/beta"));
    }
    for t in ["cmd_vel", "cmd_vel_stamped", "platform_cmd", "payload/cmd_vel", "status"] {
        v.push(format!("rt/agent_{k}/{t}"));
    }
    v
}

/// Every enclave of the formation: world, planner, each agent, the recorder, the operator.
pub(crate) fn enclaves(leaders: &[AgentId], sensing: &[(AgentId, [AgentId; 2])]) -> Vec<EnclaveSpec> {
    let all: Vec<AgentId> = {
        let mut v: Vec<AgentId> = leaders.iter().copied().chain(sensing.iter().map(|(k, _)| *k)).collect();
        v.sort_unstable();
        v
    };
    let mut out = Vec::new();
    let mut world_pub = rt(&["clock", "formation/state", "formation/markers", "tf"]);
    world_pub.extend(leaders.iter().map(|k| format!("rt/agent_{k}/gps")));
    world_pub.extend(sensing.iter().map(|(k, _)| format!("rt/agent_{k}/relative")));
    let mut world_sub = rt(&["formation/maneuver", "formation/design"]);
    for k in &all {
        world_sub.extend([format!("rt/agent_{k}/cmd_vel_stamped"), format!("rt/agent_{k}/platform_cmd")]);
    }
    out.push(node("/world_node".into(), world_pub, world_sub));

    let mut planner_pub = rt(&["formation/maneuver", "formation/planner_status", "formation/design"]);
    planner_pub.extend([format!("rt/{ACTION}/*"), format!("rr/{ACTION}/*")]);
    let mut planner_sub =
        rt(&["formation/maneuver_goal", "formation/mission", "formation/state", "formation/obstacles"]);
    planner_sub.extend(all.iter().map(|k| format!("rt/agent_{k}/status")));
    planner_sub.push(format!("rq/{ACTION}/*"));
    out.push(node("/planner_node".into(), planner_pub, planner_sub));

    for &k in leaders {
        let mut sub = vec![format!("rt/agent_{k}/gps"), format!("rt/agent_{k}/odom")];
        sub.extend(rt(&["formation/maneuver", "formation/design"]));
        out.push(node(format!("/agent_{k}/leader_node"), agent_outputs(k, false), sub));
    }
    for (k, pair) in sensing {
        let mut sub = vec![format!("rt/agent_{k}/relative"), format!("rt/agent_{k}/odom")];
        for i in pair {
            sub.extend([format!("rt/agent_{i}/sweep/velocity"), format!("rt/agent_{i}/sweep/beta")]);
        }
        sub.extend(rt(&["formation/design"]));
        out.push(node(format!("/agent_{k}/agent_node"), agent_outputs(*k, true), sub));
    }
    // the recorder (`run_example.sh --record`) and monitors read every topic, publish none
    out.push(node("/formation_record".into(), vec![], vec!["rt/*".into()]));
    let mut op_pub = rt(&["formation/maneuver_goal", "formation/mission", "formation/obstacles"]);
    op_pub.push(format!("rq/{ACTION}/*"));
    let mut op_sub = rt(&["formation/planner_status", "formation/state", "formation/maneuver"]);
    op_sub.extend([format!("rt/{ACTION}/*"), format!("rr/{ACTION}/*")]);
    out.push(node("/operator".into(), op_pub, op_sub));
    out
}

/// The text `tools/make_keystore.sh` reads: `fingerprint N`, then per enclave
/// `enclave NAME`, `publish TOPIC`…, `subscribe TOPIC`….
pub(crate) fn render(fingerprint: u64, specs: &[EnclaveSpec]) -> String {
    let mut s = format!("fingerprint {fingerprint}\n");
    for e in specs {
        let _ = writeln!(s, "enclave {}", e.enclave);
        for t in &e.publish {
            let _ = writeln!(s, "publish {t}");
        }
        for t in &e.subscribe {
            let _ = writeln!(s, "subscribe {t}");
        }
    }
    s
}

pub(crate) fn cmd_enclaves(path: &Path) -> Result<u8, Fail> {
    let file = FormationFile::load(path)?;
    let design = Design::new(&file)?;
    let fp = formation_core::params::fingerprint_of(&design)?;
    // the file's sensing graph, validated by Design::new: exactly two sensed agents each
    let sensing: Vec<(AgentId, [AgentId; 2])> =
        file.formation.sensing.iter().filter_map(|(&k, v)| Some((k, [*v.first()?, *v.get(1)?]))).collect();
    emit(&render(fp, &enclaves(&file.formation.leaders, &sensing)));
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Vec<EnclaveSpec> {
        // the paper example's graph (config/paper_example.yaml)
        let sensing = [(3, [2, 4]), (4, [3, 5]), (5, [1, 4]), (6, [5, 7]), (7, [1, 6]), (8, [3, 9]), (9, [2, 8])];
        enclaves(&[1, 2], &sensing)
    }

    fn find<'a>(specs: &'a [EnclaveSpec], name: &str) -> &'a EnclaveSpec {
        specs.iter().find(|e| e.enclave == name).unwrap_or_else(|| panic!("no enclave {name}"))
    }

    #[test]
    fn a_follower_publishes_its_own_and_reads_only_its_neighbours() {
        let s = paper();
        let a4 = find(&s, "/agent_4/agent_node");
        let own: Vec<&String> = a4.publish.iter().filter(|t| t.starts_with("rt/agent_")).collect();
        assert!(own.iter().all(|t| t.starts_with("rt/agent_4/")), "{own:?}");
        assert!(a4.publish.contains(&"rt/agent_4/sweep/velocity".to_string()));
        assert!(!a4.publish.iter().any(|t| t.contains('*') && !t.starts_with("rr/agent_4/agent_node/")));
        let agents: Vec<&String> = a4.subscribe.iter().filter(|t| t.starts_with("rt/agent_")).collect();
        for t in &agents {
            assert!(
                t.starts_with("rt/agent_3/sweep/")
                    || t.starts_with("rt/agent_5/sweep/")
                    || t.starts_with("rt/agent_4/"),
                "{t}"
            );
        }
        assert!(!a4.subscribe.contains(&"rt/agent_4/gps".to_string()));
        assert!(!a4.publish.contains(&"rt/agent_4/relative".to_string()), "it cannot forge its own measurements");
    }

    #[test]
    fn only_the_world_publishes_measurements_and_only_the_operator_goals() {
        let s = paper();
        for e in &s {
            let world = e.enclave == "/world_node";
            assert_eq!(
                e.publish.iter().any(|t| t.ends_with("/relative") || t.ends_with("/gps")),
                world,
                "{}",
                e.enclave
            );
            assert_eq!(e.publish.iter().any(|t| t == "rt/clock"), world, "{}", e.enclave);
            let op = e.enclave == "/operator";
            assert_eq!(e.publish.iter().any(|t| t == "rt/formation/maneuver_goal"), op, "{}", e.enclave);
        }
        let w = find(&s, "/world_node");
        assert!(w.publish.contains(&"rt/agent_1/gps".into()) && w.publish.contains(&"rt/agent_9/relative".into()));
        assert!(!w.publish.contains(&"rt/agent_1/relative".into()));
        assert_eq!(s.len(), 2 + 9 + 2);
    }

    #[test]
    fn rendered_for_the_script() {
        let text = render(7, &paper());
        assert!(text.starts_with("fingerprint 7\nenclave /world_node\npublish rt/clock\n"));
        assert!(text.contains("enclave /agent_1/leader_node\npublish rt/agent_1/sweep/velocity\n"));
        assert_eq!(text.lines().filter(|l| l.starts_with("enclave ")).count(), 13);
    }
}
