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
//! With `follow_design` it switches at each design's apply tick, and a design that makes it a
//! leader (it is marked `gps: true`, a leader was lost) promotes it: from then it reads its own
//! `gps` and `/formation/maneuver` and runs the leader's law (agent_node::promote).
//! With `join:=true` (a spare of the formation file, started with only `agent_id`) it first asks to
//! join on its status topic and waits for a design that adds it (agent_node::join).

use agent_node::node::Follower;
use agent_node::promote::{AgentInput, LeaderKnobs, Promotable};
use agent_node::FollowerStep;
use anyhow::{Context as _, Result};
use formation_core::params::FollowerParams;
use formation_msgs::msg::{FormationDesign, RelativeStates};
use formation_node::agent_io::{AgentOutputs, BaseSetup};
use formation_node::agent_params::AgentNodeParams;
use formation_node::agent_shell::{known_now, node_main, run_agent, AgentEvent, RunOptions};
use formation_node::control::{watchdog_timeout, AgentCore};
use formation_node::core_params::ParamAudit;
use formation_node::reader::{self, Inbox, Verdict};
use formation_node::{qos, NodeShell};

/// The follower's parameters, read once: the formation's (`formation params FILE --agent K`:
/// the law's, the design fingerprint, the platform) and then the node's own knobs from the rest.
struct Setup {
    p: FollowerParams,
    fingerprint: u64,
    /// a spare that joined (join:=true): the epoch and the first tick of the design that added it
    joined: Option<(u32, u64)>,
    base: BaseSetup,
    own: AgentNodeParams,
    watchdog_timeout: f64,
}

/// None: a spare shut down while it waited to join (a normal end).
async fn setup(shell: &mut NodeShell) -> Result<Option<Setup>> {
    let (p, fingerprint, platform, own, joined) = if let Some(id) = agent_node::join::joining(shell.params())? {
        let audit = ParamAudit::new(shell.params());
        // a rate or law given to a spare must be the design's (checked once it joined)
        let given: Vec<(&str, Option<formation_node::ParamValue>)> =
            ["agent_id", "control_rate", "law"].into_iter().map(|k| (k, audit.lookup()(k))).collect();
        let own = audit.rest::<AgentNodeParams>("agent_node")?.follower("agent_node")?;
        drop(audit);
        let nominal = own.nominal_pose.clone().unwrap_or_default();
        let j = match agent_node::join::wait_to_join(shell, id, own.status_period, &nominal).await {
            Err(agent_node::join::JoinError::Shutdown { .. }) => {
                log::info!("spare {id}: shut down before a design added it");
                return Ok(None);
            }
            j => j?,
        };
        agent_node::join::check_given(&j, &given)?;
        (j.params, j.fingerprint, Default::default(), own, Some((j.epoch, j.apply_tick)))
    } else {
        let audit = ParamAudit::new(shell.params());
        let lookup = audit.lookup();
        let p =
            FollowerParams::from_lookup(&lookup).context("agent parameters (see `formation params FILE --agent K`)")?;
        let fingerprint = formation_core::params::fingerprint_param(&lookup).context("agent parameters")?;
        let platform = formation_core::params::platform_from_lookup(&lookup, p.agent_id).context("agent parameters")?;
        drop(lookup);
        (p, fingerprint, platform, audit.rest::<AgentNodeParams>("agent_node")?.follower("agent_node")?, None)
    };
    let base = BaseSetup::new(platform, p.agent_id, p.control_rate, own.base_knobs())?;
    let watchdog_timeout = watchdog_timeout("agent_node", own.watchdog_timeout, p.control_rate)?;
    let id = p.agent_id;
    log::info!(
        "follower {id}: senses {:?}, law {}, timing {}, loop_qos {}, rate {} Hz, DEP {} position {}, sweep left {} ({}), right {}",
        p.neighbors,
        p.law,
        own.timing,
        own.loop_qos,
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
    Ok(Some(Setup { p, fingerprint, joined, base, own, watchdog_timeout }))
}

async fn run(mut shell: NodeShell) -> Result<()> {
    match setup(&mut shell).await? {
        Some(s) => follow(shell, s).await,
        None => Ok(()),
    }
}

async fn follow(mut shell: NodeShell, s: Setup) -> Result<()> {
    let Setup { p, fingerprint, joined, base, own, watchdog_timeout } = s;
    let (id, timing, loop_qos, rate) = (p.agent_id, own.timing, own.loop_qos, p.control_rate);
    let tracking = p.law == formation_core::config::LawKind::Tracking;
    let max_age = formation_node::control::max_input_age_periods("agent_node", own.max_input_age, p.control_rate)?;
    let mut step = FollowerStep::with_timing(p, timing);
    step.set_max_input_age(max_age);
    let driver = base.driver(timing);
    if driver.needs_odometry() {
        log::info!("follower {id}: {}", base.describe());
    }
    let outputs = AgentOutputs::with_platform(&mut shell, id, tracking, base.platform.kind)?
        .with_fingerprint(fingerprint)
        .with_epoch(joined.map_or(0, |j| j.0));

    // Every input through the one bounded inbox; every field checked first (agent_node::wire).
    let mut inbox: Inbox<AgentEvent<AgentInput>> = Inbox::new(reader::DEFAULT_CAPACITY);
    let clock = shell.clock().clone();
    // sim time: follow the world's /clock (old history replayed to a restarted follower is
    // rejected, a backward jump of the clock is a world restart; agent_node::FollowerStep::follow_clock)
    if clock.is_sim() {
        step.follow_clock();
        log::info!("follower {id}: inputs older than {max_age} periods before the world's clock are shed");
    }
    let sweep_inputs = step.sweep_inputs();
    let mut follower = Follower::new(step, timing, clock.is_sim(), fingerprint);
    if let Some((epoch, from)) = joined {
        follower = follower.joined_at(epoch, from);
    }
    let accept = follower.accept.clone();
    // both neighbours' relative measurements of a tick in one message (one DDS event, issue 7),
    // of the running design's neighbours (or, around a switch, the other design's)
    let rel = shell.subscription::<RelativeStates>("relative", qos::control_reader(loop_qos))?;
    let (c, acc) = (clock.clone(), accept.clone());
    inbox.forward(rel, &format!("/agent_{id}/relative"), move |m: RelativeStates| {
        let pairs = acc.lock().unwrap_or_else(|e| e.into_inner()).neighbours.clone();
        let parts = agent_node::wire::relatives_of_designs(&m, id, &pairs, known_now(&c));
        Verdict::Many(
            parts
                .into_iter()
                .map(|r| match r {
                    Ok(input) => Verdict::Forward(AgentEvent::Input(AgentInput::Follower(input))),
                    Err(why) => Verdict::Reject(why.to_string()),
                })
                .collect(),
        )
    });
    // only the sweep messages this follower uses, each kind on its own topic
    // a promoted follower's GPS fixes: shed past the same age bound as a leader's (issue 21)
    let fix_age = clock.is_sim().then_some(max_age.min(leader_node::STEP_WINDOW) as f64 / rate);
    let mut sweeps = agent_node::subscribe::sweep_subscriber(clock.clone(), accept.clone(), loop_qos, (id, fix_age));
    let codes: Vec<(u32, u8)> = sweep_inputs.iter().map(|&(i, k)| (i, agent_node::wire::kind_code(k))).collect();
    for line in sweeps(&mut shell, &mut inbox, &codes) {
        log::debug!("{line}");
    }
    base.subscribe(&mut shell, &mut inbox, id, AgentEvent::Odom)?;
    let mut opts = RunOptions::new(own.status_period);
    if own.follow_design {
        // the supervisor's designs (issue 19): the inbox stays open for the switch's subscriptions
        let d = shell.subscription::<FormationDesign>("/formation/design", qos::latched())?;
        inbox.forward(d, "/formation/design", |m: FormationDesign| Verdict::Forward(AgentEvent::Design(Box::new(m))));
        opts.resubscribe = Some(sweeps);
        log::info!("follower {id}: follows /formation/design (switches at its apply tick)");
    } else {
        inbox.close();
    }
    // a follower that follows the designs may be promoted to leader (issue 19)
    let knobs = LeaderKnobs {
        sync: own.sync_maneuver.unwrap_or(false),
        maneuver_timeout: own.maneuver_timeout.unwrap_or(1.0),
        hold: own.maneuver_hold.unwrap_or(leader_node::DEFAULT_HOLD_S),
        rejoin: own.maneuver_rejoin.unwrap_or(leader_node::DEFAULT_REJOIN_S),
    };
    let law = Promotable::new(follower, knobs, timing);
    // Watchdog: no command from fresh inputs for `watchdog_timeout` s → zero command.
    let core = AgentCore::new(law, driver, timing, watchdog_timeout);
    run_agent(shell, core, outputs, inbox, opts).await?;
    Ok(())
}

fn main() -> Result<()> {
    node_main("agent_node", run)
}
