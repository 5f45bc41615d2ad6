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
//! of `cmd_vel_stamped`. Parameters: the output of `formation params FILE --agent K`,
//! plus `timing` (`reactive`, the default, or `predictive`: see `formation_node::timing`; with
//! `predictive`, `cmd_vel` is published when the node's clock reaches the command's tick). On
//! shutdown it publishes a zero `cmd_vel`.

use agent_node::{FollowerStep, Input, Output};
use anyhow::{Context as _, Result};
use formation_core::params::FollowerParams;
use formation_msgs::msg::{RelativeStates, SweepMessage};
use formation_node::agent_io::{wait_until_secs, watchdog_sleep, AgentOutputs, BaseSetup, TwistSchedule};
use formation_node::base::OdomFix;
use formation_node::reader::{self, Inbox, Verdict};
use formation_node::watchdog::{Transition, Watchdog};
use formation_node::{core_lookup, qos, NodeShell, Timing};

/// What the inbox carries: the follower's inputs and its base's odometry.
enum Event {
    Step(Input),
    Odom(OdomFix),
}

async fn run(mut shell: NodeShell) -> Result<()> {
    let p = FollowerParams::from_lookup(&core_lookup(shell.params()))
        .context("agent parameters (see `formation params FILE --agent K`)")?;
    let timing: Timing =
        shell.params().get_string_or("timing", "reactive".into())?.parse().map_err(anyhow::Error::msg)?;
    let loop_qos: qos::LoopQos =
        shell.params().get_string_or("loop_qos", "reliable".into())?.parse().map_err(anyhow::Error::msg)?;
    let id = p.agent_id;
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
    let p_rate = p.control_rate;
    let p_law = p.law;
    let mut step = FollowerStep::with_timing(p, timing);

    let fingerprint =
        formation_core::params::fingerprint_param(&core_lookup(shell.params())).context("agent parameters")?;
    if fingerprint == 0 {
        log::warn!("follower {id}: no design_fingerprint in the parameters: sweep messages of another design cannot be told apart");
    }
    let watchdog_timeout = shell.params().get_f64_or("watchdog_timeout", 5.0 / p_rate)?;
    if !(watchdog_timeout.is_finite() && watchdog_timeout > 0.0) {
        anyhow::bail!("parameter watchdog_timeout: {watchdog_timeout} must be a positive number of seconds");
    }
    let base = BaseSetup::from_params(&shell, id, p_rate)?;
    let mut driver = base.driver(timing);
    if driver.needs_odometry() {
        log::info!(
            "follower {id}: platform {:?}: reads odom ({} → {}, odom_timeout {} s, {}), publishes body-frame cmd_vel",
            base.platform,
            base.odom_frame,
            base.base_frame,
            base.odom_timeout,
            base.odom_qos
        );
    }
    let publishers = AgentOutputs::with_platform(
        &mut shell,
        id,
        p_law == formation_core::config::LawKind::Tracking,
        base.platform.kind,
    )?
    .with_fingerprint(fingerprint);

    // Every input through the one bounded inbox; every field checked first (agent_node::wire).
    let mut inbox: Inbox<Event> = Inbox::new(reader::DEFAULT_CAPACITY);
    let clock = shell.clock().clone();
    // sim time: follow the world's /clock (old history replayed to a restarted follower is
    // rejected, a backward jump of the clock is a world restart; agent_node::FollowerStep::follow_clock)
    let mut sim = clock.sim_watch();
    if sim.is_some() {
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
                    Ok(input) => Verdict::Forward(Event::Step(input)),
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
                Ok(input) => Verdict::Forward(Event::Step(input)),
                Err(why) => Verdict::Reject(why.to_string()),
            }
        });
    }
    base.subscribe(&mut shell, &mut inbox, id, Event::Odom)?;
    inbox.close();
    let stats = inbox.stats();
    let token = shell.shutdown_token();
    let started = std::time::Instant::now();
    let mut rejected_logged: u64 = 0;
    let mut report = tokio::time::interval(std::time::Duration::from_secs(10));
    let mut schedule = TwistSchedule::default();
    // Watchdog: no command from fresh inputs for `watchdog_timeout` s → zero command.
    let mut watchdog = Watchdog::new(watchdog_timeout);
    let mut last_stamp: Option<f64> = None;
    // the watchdog runs on the node's clock: sim time with use_sim_time (in lockstep simulated time
    // stands still while the world waits for a slow tick: no false safe stop), else the wall clock
    let watch_clock = clock.clone();
    let watch_now = move || if watch_clock.is_sim() { watch_clock.now_secs() } else { started.elapsed().as_secs_f64() };
    // inputs held for the first /clock are released after HOLD_FOR_CLOCK of wall time
    let mut hold_until: Option<tokio::time::Instant> = None;
    loop {
        let sessions = step.counters.sessions;
        let res = tokio::select! {
            input = inbox.recv() => {
                let Some(input) = input else { break };
                let input = match input {
                    Event::Step(input) => input,
                    Event::Odom(fix) => {
                        let outs = driver.on_odom(fix);
                        send(&publishers, &mut driver, &outs, timing, &mut schedule, &mut watchdog, watch_now(), &mut last_stamp, id);
                        continue;
                    }
                };
                let r = step.handle(input);
                if step.is_holding() {
                    hold_until = hold_until.or(Some(tokio::time::Instant::now() + HOLD_FOR_CLOCK));
                }
                r
            }
            _ = changed(&mut sim) => {
                hold_until = None;
                Ok(step.clock(clock.now_secs()))
            }
            _ = async { match hold_until { Some(t) => tokio::time::sleep_until(t).await, None => std::future::pending().await } } => {
                hold_until = None;
                log::warn!("follower {id}: no /clock {:.1} s after the first input: taking the held inputs unchecked", HOLD_FOR_CLOCK.as_secs_f64());
                Ok(step.release_held())
            }
            _ = wait_until_secs(&clock, schedule.next_due()) => {
                if let Some(v) = schedule.pop_due(clock.now_secs()) {
                    publishers.twist(&v);
                }
                continue;
            }
            // a timer at the watchdog's deadline (on the same clock), not a poll: a wake-up per
            // tick is what costs (issue 7)
            _ = watchdog_sleep(&clock, started, watchdog.deadline()) => {
                if let Some(Transition::Tripped { age }) = watchdog.check(watch_now()) {
                    // safe stop, the scheduled commands dropped
                    schedule = TwistSchedule::default();
                    publishers.safe_stop(last_stamp);
                    log::warn!("follower {id}: safe stop: no command from fresh inputs for {age:.3} s (watchdog_timeout {watchdog_timeout} s); zero command (stop {})", watchdog.trips);
                }
                continue;
            }
            _ = report.tick() => {
                log::debug!("follower {id}: {:?}; inbox dropped {}, rejected {}", step.counters, stats.dropped(), stats.rejected());
                continue;
            }
            _ = token.wait() => break,
        };
        if step.counters.sessions != sessions {
            log::warn!("follower {id}: the world restarted (its clock went back or its steps started again): new session {}, step window reset", step.counters.sessions);
            schedule = TwistSchedule::default();
            driver.reset();
        }
        match res {
            Ok(outputs) => {
                for out in outputs {
                    match out {
                        Output::Sweep { step: k, stamp, kind, value } => {
                            publishers.sweep(k, stamp, agent_node::wire::kind_code(kind), &value);
                        }
                        Output::Command { stamp, velocity, .. } => {
                            let outs = driver.on_command(stamp, velocity);
                            send(
                                &publishers,
                                &mut driver,
                                &outs,
                                timing,
                                &mut schedule,
                                &mut watchdog,
                                watch_now(),
                                &mut last_stamp,
                                id,
                            );
                        }
                    }
                }
            }
            Err(why) => {
                // say why, without flooding the log: the first few, then every 100th
                rejected_logged += 1;
                if rejected_logged <= 10 || rejected_logged.is_multiple_of(100) {
                    log::warn!("follower {id}: ignored input ({rejected_logged} so far): {why}");
                }
            }
        }
    }
    if driver.needs_odometry() {
        log::info!("follower {id}: base {:?}", driver.counters);
    }
    formation_node::agent_io::finish_agent(
        &format!("follower {id}"),
        &step.counters,
        &watchdog,
        publishers,
        inbox,
        shell,
        started,
    )
    .await?;
    Ok(())
}

/// Publish what the base driver released; a command that went out marks the inputs fresh for
/// the watchdog, a zero command for want of odometry is said (rate-limited).
#[allow(clippy::too_many_arguments)]
fn send(
    publishers: &AgentOutputs,
    driver: &mut formation_node::base::BaseDriver,
    outs: &[formation_node::base::BaseOutput],
    timing: Timing,
    schedule: &mut TwistSchedule,
    watchdog: &mut Watchdog,
    now: f64,
    last_stamp: &mut Option<f64>,
    id: u32,
) {
    for s in publishers.deliver(timing, outs, schedule) {
        let n = driver.counters.stale;
        if let (Some(why), true) = (s.stale, n <= 10 || n.is_multiple_of(100)) {
            log::warn!("follower {id}: zero command for t = {:.3}: {why} ({n} so far)", s.stamp);
        }
    }
    for o in outs.iter().filter(|o| o.stale.is_none()) {
        *last_stamp = Some(o.stamp);
        if let Some(Transition::Resumed { down }) = watchdog.fresh(now) {
            log::warn!("follower {id}: resumed after {down:.3} s of safe stop (fresh inputs again)");
        }
    }
}

/// How long inputs wait for the first `/clock` (agent_node::FollowerStep::release_held).
const HOLD_FOR_CLOCK: std::time::Duration = std::time::Duration::from_secs(1);

/// The next change of the sim-time channel (never, for wall time or once the source is gone).
async fn changed<T>(rx: &mut Option<tokio::sync::watch::Receiver<T>>) {
    match rx {
        Some(r) => {
            if r.changed().await.is_err() {
                *rx = None;
            }
        }
        None => std::future::pending().await,
    }
}

/// The node's time, once its clock has started (sim time: the first /clock); before that a
/// stamp cannot be judged "in the future" (a node restarted during a run sees the recent history
/// before its first /clock).
fn known_now(c: &formation_node::Clock) -> Option<f64> {
    let t = c.now_secs();
    (t > 0.0).then_some(t)
}

fn main() -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    rt.block_on(async {
        let shell = NodeShell::start("agent_node", "/", std::env::args())?;
        run(shell).await
    })
}
