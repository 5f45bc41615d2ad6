//! `leader_node`: one leader as a ROS 2 process.
//!
//! Subscribes to its GPS (`gps`, in its namespace) and to `/formation/maneuver`; publishes
//! `cmd_vel`, `cmd_vel_stamped` and its `sweep/velocity` (what the followers that sense it need).
//! On a robot base (`platform` omni | diff_drive_payload) it reads the base's `odom` and
//! publishes the body-frame `cmd_vel`, `payload/cmd_vel` and `platform_cmd` (formation_node::base).
//! Parameters: the output of `formation params FILE --agent K`, plus the node's own
//! (`formation_node::agent_params::AgentNodeParams`: `sync_maneuver` — lockstep: wait for the planner's sample of
//! each tick —, `maneuver_timeout` (s), `maneuver_hold`, `maneuver_rejoin`, `timing` —
//! `reactive`, the default, or `predictive` / `pipelined`: the command for t_{k+1} from the fix
//! of t_k and the planner's sample for t_{k+1}, see `formation_node::timing`; `cmd_vel` then goes
//! out when the node's clock reaches t_{k+1} —, `loop_qos`, `watchdog_timeout`, the odometry
//! frames); an unknown name is an error. The loop is formation_node's one agent loop
//! (`formation_node::control::AgentCore` around `leader_node::node::LeaderNode`, run by
//! `formation_node::agent_shell::run_agent`). On shutdown it publishes a zero `cmd_vel`.

use anyhow::{Context as _, Result};
use formation_core::params::LeaderParams;
use formation_msgs::msg::{AgentPose, FormationDesign, ManeuverState};
use formation_node::agent_io::{AgentOutputs, BaseSetup};
use formation_node::agent_params::AgentNodeParams;
use formation_node::agent_shell::{known_now, node_main, run_agent, AgentEvent, RunOptions};
use formation_node::control::{watchdog_timeout, AgentCore};
use formation_node::core_params::ParamAudit;
use formation_node::reader::{self, Inbox, Verdict};
use formation_node::{qos, NodeShell};
use leader_node::node::{Input, LeaderNode};
use leader_node::LeaderStep;

async fn run(mut shell: NodeShell) -> Result<()> {
    let audit = ParamAudit::new(shell.params());
    let lookup = audit.lookup();
    let p = LeaderParams::from_lookup(&lookup).context("leader parameters (see `formation params FILE --agent K`)")?;
    let fingerprint = formation_core::params::fingerprint_param(&lookup).context("leader parameters")?;
    let id = p.agent_id;
    let platform = formation_core::params::platform_from_lookup(&lookup, id).context("leader parameters")?;
    drop(lookup);
    let own: AgentNodeParams = audit.rest("leader_node")?;
    anyhow::ensure!(
        !own.join && own.nominal_pose.is_none(),
        "leader_node {id}: join:=true and nominal_pose are for a spare, which joins as a follower (agent_node)"
    );
    let base = BaseSetup::new(platform, id, p.control_rate, own.base_knobs())?;
    let (timing, loop_qos, sync) = (own.timing, own.loop_qos, own.sync_maneuver.unwrap_or(false));
    log::info!(
        "leader {id}: nominal {:?}, k_l {}, sync_maneuver {sync}, timing {timing}, loop_qos {loop_qos}, rate {} Hz",
        p.nominal,
        p.k_l,
        p.control_rate
    );
    // Watchdog (the node's clock): no command from a fresh GPS fix for `watchdog_timeout` s → zero
    // command. A silent planner is not a fault: the last maneuver state is held.
    let watchdog_timeout = watchdog_timeout("leader_node", own.watchdog_timeout, p.control_rate)?;
    let rate = p.control_rate;
    let mut step = LeaderStep::with_timing(p, sync, timing);
    step.set_hold(
        own.maneuver_hold.unwrap_or(leader_node::DEFAULT_HOLD_S),
        own.maneuver_rejoin.unwrap_or(leader_node::DEFAULT_REJOIN_S),
    );
    let driver = base.driver(timing);
    if driver.needs_odometry() {
        log::info!("leader {id}: {}", base.describe());
    }
    let outputs = AgentOutputs::with_platform(&mut shell, id, false, base.platform.kind)?.with_fingerprint(fingerprint);

    // Every input through the one bounded inbox; every field checked first (leader_node::wire).
    let mut inbox: Inbox<AgentEvent<Input>> = Inbox::new(reader::DEFAULT_CAPACITY);
    let clock = shell.clock().clone();
    let c = clock.clone();
    // sim time: a fix stamped more than `max_input_age` (default the step window) before the
    // world's clock is old: shed (issue 21), counted with the inbox's rejections
    let periods = formation_node::control::max_input_age_periods("leader_node", own.max_input_age, rate)?;
    let max_age = clock.is_sim().then_some(periods.min(leader_node::STEP_WINDOW) as f64 / rate);
    if clock.is_sim() {
        log::info!("leader {id}: GPS fixes older than {periods} periods before the world's clock are shed");
    }
    inbox.forward(
        shell.subscription::<AgentPose>("gps", qos::control_reader(loop_qos))?,
        &format!("/agent_{id}/gps"),
        move |m: AgentPose| match leader_node::wire::fix_input(&m, id, known_now(&c), max_age) {
            Ok(f) => Verdict::Forward(AgentEvent::Input(Input::Fix(f))),
            Err(why) => Verdict::Reject(why.to_string()),
        },
    );
    let c = clock.clone();
    inbox.forward(
        shell.subscription::<ManeuverState>("/formation/maneuver", qos::latched())?,
        "/formation/maneuver",
        move |m: ManeuverState| match leader_node::wire::maneuver_input(&m, known_now(&c)) {
            Ok(x) => Verdict::Forward(AgentEvent::Input(Input::Maneuver(x))),
            Err(why) => Verdict::Reject(why.to_string()),
        },
    );
    base.subscribe(&mut shell, &mut inbox, id, AgentEvent::Odom)?;
    if own.follow_design {
        // the supervisor's designs (issue 19): the same law, its sweep fingerprint from the apply tick
        let d = shell.subscription::<FormationDesign>("/formation/design", qos::latched())?;
        inbox.forward(d, "/formation/design", |m: FormationDesign| Verdict::Forward(AgentEvent::Design(Box::new(m))));
        log::info!("leader {id}: follows /formation/design");
    }
    inbox.close();
    let core =
        AgentCore::new(LeaderNode::new(step, own.maneuver_timeout.unwrap_or(1.0)), driver, timing, watchdog_timeout);
    run_agent(shell, core, outputs, inbox, RunOptions::new(own.status_period)).await?;
    Ok(())
}

fn main() -> Result<()> {
    node_main("leader_node", run)
}
