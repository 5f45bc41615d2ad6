//! `agent_node`: one follower as a ROS 2 process.
//!
//! Subscribes only to topics about its two neighbours: `relative` (its own measurements of both,
//! one formation_msgs/RelativeStates a tick, in its namespace) and the sweep topics of theirs it
//! uses (`/agent_<i>/sweep/velocity`, `/agent_<i>/sweep/beta`: `FollowerStep::sweep_inputs`).
//! Publishes its `sweep/beta` and `sweep/velocity`, `cmd_vel` (geometry_msgs/Twist) and
//! `cmd_vel_stamped` (TwistStamped, stamped with the time the command applies from). On a robot
//! base (`platform` omni | diff_drive_payload, formation_node::base) it also reads the base's
//! `odom` (nav_msgs/Odometry) and publishes the REP-103 body-frame `cmd_vel`, `payload/cmd_vel`
//! (std_msgs/Float64, a diff drive's payload joint) and `platform_cmd` (PlatformCommand) instead
//! of `cmd_vel_stamped`. Parameters: the output of `formation params FILE --agent K`, plus the
//! node's own (`formation_node::agent_params::AgentNodeParams`: `timing` — `reactive`, the default, `predictive`
//! or `pipelined`, see `formation_node::timing` —, `loop_qos`, `watchdog_timeout`, the odometry
//! frames); an unknown name is an error. The loop is formation_node's one agent loop
//! (`formation_node::control::AgentCore` around `FollowerStep`, run by
//! `formation_node::agent_shell::run_agent`). On shutdown it publishes a zero `cmd_vel`.

use agent_node::FollowerStep;
use anyhow::{Context as _, Result};
use formation_core::params::FollowerParams;
use formation_msgs::msg::{RelativeStates, SweepMessage};
use formation_node::agent_io::{AgentOutputs, BaseSetup};
use formation_node::agent_params::AgentNodeParams;
use formation_node::agent_shell::{known_now, node_main, run_agent, AgentEvent};
use formation_node::control::{watchdog_timeout, AgentCore};
use formation_node::core_params::ParamAudit;
use formation_node::reader::{self, Inbox, Verdict};
use formation_node::{qos, NodeShell};

async fn run(mut shell: NodeShell) -> Result<()> {
    let audit = ParamAudit::new(shell.params());
    let lookup = audit.lookup();
    let p = FollowerParams::from_lookup(&lookup).context("agent parameters (see `formation params FILE --agent K`)")?;
    let fingerprint = formation_core::params::fingerprint_param(&lookup).context("agent parameters")?;
    let id = p.agent_id;
    let platform = formation_core::params::platform_from_lookup(&lookup, id).context("agent parameters")?;
    drop(lookup);
    let own = audit.rest::<AgentNodeParams>("agent_node")?.follower("agent_node")?;
    let base = BaseSetup::new(platform, id, p.control_rate, own.base_knobs())?;
    let (timing, loop_qos) = (own.timing, own.loop_qos);
    let watchdog_timeout = watchdog_timeout("agent_node", own.watchdog_timeout, p.control_rate)?;
    let neighbours = p.neighbors;
    log::info!(
        "follower {id}: senses {neighbours:?}, law {}, timing {timing}, loop_qos {loop_qos}, rate {} Hz, DEP {} position {}, sweep left {} ({}), right {}",
        p.law,
        p.control_rate,
        p.dep_index,
        p.dep_position,
        p.sweep_left,
        if p.sweep_left_is_inner { "beta" } else { "velocity" },
        p.sweep_right
    );
    if fingerprint == 0 {
        log::warn!("follower {id}: no design_fingerprint in the parameters: sweep messages of another design cannot be told apart");
    }
    let tracking = p.law == formation_core::config::LawKind::Tracking;
    let mut step = FollowerStep::with_timing(p, timing);
    let driver = base.driver(timing);
    if driver.needs_odometry() {
        log::info!("follower {id}: {}", base.describe());
    }
    let outputs =
        AgentOutputs::with_platform(&mut shell, id, tracking, base.platform.kind)?.with_fingerprint(fingerprint);

    // Every input through the one bounded inbox; every field checked first (agent_node::wire).
    let mut inbox: Inbox<AgentEvent<agent_node::Input>> = Inbox::new(reader::DEFAULT_CAPACITY);
    let clock = shell.clock().clone();
    // sim time: follow the world's /clock (old history replayed to a restarted follower is
    // rejected, a backward jump of the clock is a world restart; agent_node::FollowerStep::follow_clock)
    if clock.is_sim() {
        step.follow_clock();
    }
    // both neighbours' relative measurements of a tick in one message (one DDS event, issue 7)
    let rel = shell.subscription::<RelativeStates>("relative", qos::control_reader(loop_qos))?;
    let c = clock.clone();
    inbox.forward(rel, &format!("/agent_{id}/relative"), move |m: RelativeStates| {
        Verdict::Many(
            agent_node::wire::relatives_input(&m, id, neighbours, known_now(&c))
                .into_iter()
                .map(|r| match r {
                    Ok(input) => Verdict::Forward(AgentEvent::Input(input)),
                    Err(why) => Verdict::Reject(why.to_string()),
                })
                .collect(),
        )
    });
    // only the sweep messages this follower uses, each kind on its own topic
    for (i, kind) in step.sweep_inputs() {
        let topic = agent_node::wire::sweep_topic(i, kind);
        let sw = shell.subscription::<SweepMessage>(&topic, qos::control_reader(loop_qos))?;
        let c = clock.clone();
        inbox.forward(sw, &topic, move |m: SweepMessage| {
            match agent_node::wire::sweep_input(&m, i, kind, fingerprint, known_now(&c)) {
                Ok(input) => Verdict::Forward(AgentEvent::Input(input)),
                Err(why) => Verdict::Reject(why.to_string()),
            }
        });
    }
    base.subscribe(&mut shell, &mut inbox, id, AgentEvent::Odom)?;
    inbox.close();
    // Watchdog: no command from fresh inputs for `watchdog_timeout` s → zero command.
    let core = AgentCore::new(step, driver, timing, watchdog_timeout);
    run_agent(shell, core, outputs, inbox, own.status_period).await?;
    Ok(())
}

fn main() -> Result<()> {
    node_main("agent_node", run)
}
