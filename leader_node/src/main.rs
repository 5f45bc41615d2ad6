//! `leader_node`: one leader as a ROS 2 process.
//!
//! Subscribes to its GPS (`gps`, in its namespace) and to `/formation/maneuver`; publishes
//! `cmd_vel`, `cmd_vel_stamped` and its `sweep/velocity` (what the followers that sense it need).
//! On a robot base (`platform` omni | diff_drive_payload) it reads the base's `odom` and
//! publishes the body-frame `cmd_vel`, `payload/cmd_vel` and `platform_cmd` (formation_node::base).
//! Parameters: the output of `formation params FILE --agent K`, plus `sync_maneuver` (lockstep:
//! wait for the planner's sample of each tick), `maneuver_timeout` (s) and `timing` (`reactive`,
//! the default, or `predictive`: the command for t_{k+1} from the fix of t_k and the planner's
//! sample for t_{k+1}, see `formation_node::timing`; `cmd_vel` then goes out when the node's clock
//! reaches t_{k+1}). On shutdown it publishes a zero `cmd_vel`.

use std::time::Duration;

use anyhow::{Context as _, Result};
use formation_core::params::LeaderParams;
use formation_msgs::msg::{AgentPose, ManeuverState, SweepMessage};
use formation_node::agent_io::{wait_until_secs, watchdog_sleep, AgentOutputs, BaseSetup, TwistSchedule};
use formation_node::base::OdomFix;
use formation_node::reader::{self, Inbox, Verdict};
use formation_node::watchdog::{Transition, Watchdog};
use formation_node::{core_lookup, qos, NodeShell, Timing};
use leader_node::{Command, Fix, LeaderStep, Maneuver};

enum Event {
    Fix(Fix),
    Maneuver(Maneuver),
    Odom(OdomFix),
}

async fn run(mut shell: NodeShell) -> Result<()> {
    let p = LeaderParams::from_lookup(&core_lookup(shell.params()))
        .context("leader parameters (see `formation params FILE --agent K`)")?;
    let sync = shell.params().get_bool_or("sync_maneuver", false)?;
    let timeout = Duration::from_secs_f64(shell.params().get_f64_or("maneuver_timeout", 1.0)?.max(0.001));
    let timing: Timing =
        shell.params().get_string_or("timing", "reactive".into())?.parse().map_err(anyhow::Error::msg)?;
    let loop_qos: qos::LoopQos =
        shell.params().get_string_or("loop_qos", "reliable".into())?.parse().map_err(anyhow::Error::msg)?;
    let id = p.agent_id;
    log::info!(
        "leader {id}: nominal {:?}, k_l {}, sync_maneuver {sync}, timing {timing}, loop_qos {loop_qos}, rate {} Hz",
        p.nominal,
        p.k_l,
        p.control_rate
    );
    let watchdog_timeout = shell.params().get_f64_or("watchdog_timeout", 5.0 / p.control_rate)?;
    if !(watchdog_timeout.is_finite() && watchdog_timeout > 0.0) {
        anyhow::bail!("parameter watchdog_timeout: {watchdog_timeout} must be a positive number of seconds");
    }
    let hold = shell.params().get_f64_or("maneuver_hold", leader_node::DEFAULT_HOLD_S)?;
    let rejoin = shell.params().get_f64_or("maneuver_rejoin", leader_node::DEFAULT_REJOIN_S)?;
    let fingerprint =
        formation_core::params::fingerprint_param(&core_lookup(shell.params())).context("leader parameters")?;
    let base = BaseSetup::from_params(&shell, id, p.control_rate)?;
    let mut step = LeaderStep::with_timing(p, sync, timing);
    step.set_hold(hold, rejoin);
    let driver = std::cell::RefCell::new(base.driver(timing));
    if driver.borrow().needs_odometry() {
        log::info!(
            "leader {id}: platform {:?}: reads odom ({} → {}, odom_timeout {} s, {}), publishes body-frame cmd_vel",
            base.platform,
            base.odom_frame,
            base.base_frame,
            base.odom_timeout,
            base.odom_qos
        );
    }

    let outputs = AgentOutputs::with_platform(&mut shell, id, false, base.platform.kind)?.with_fingerprint(fingerprint);

    // Every input through the one bounded inbox; every field checked first (leader_node::wire).
    let mut inbox: Inbox<Event> = Inbox::new(reader::DEFAULT_CAPACITY);
    let clock = shell.clock().clone();
    let c = clock.clone();
    // sim time: a fix stamped more than the step window before the world's clock is old
    let max_age = clock.is_sim().then_some(leader_node::STEP_WINDOW as f64 / step.params().control_rate);
    inbox.forward(
        shell.subscription::<AgentPose>("gps", qos::control_reader(loop_qos))?,
        &format!("/agent_{id}/gps"),
        move |m: AgentPose| match leader_node::wire::fix_input(&m, id, known_now(&c), max_age) {
            Ok(f) => Verdict::Forward(Event::Fix(f)),
            Err(why) => Verdict::Reject(why.to_string()),
        },
    );
    let c = clock.clone();
    inbox.forward(
        shell.subscription::<ManeuverState>("/formation/maneuver", qos::latched())?,
        "/formation/maneuver",
        move |m: ManeuverState| match leader_node::wire::maneuver_input(&m, known_now(&c)) {
            Ok(x) => Verdict::Forward(Event::Maneuver(x)),
            Err(why) => Verdict::Reject(why.to_string()),
        },
    );
    base.subscribe(&mut shell, &mut inbox, id, Event::Odom)?;
    inbox.close();

    let mut schedule = TwistSchedule::default();
    let mut last_stamp: Option<f64> = None;
    // the sweep message goes out at once; the base command once the driver has the heading
    let deliver =
        |outs: Vec<formation_node::base::BaseOutput>, schedule: &mut TwistSchedule, last_stamp: &mut Option<f64>| {
            let d = driver.borrow();
            for s in outputs.deliver(timing, &outs, schedule) {
                let n = d.counters.stale;
                if let (Some(why), true) = (s.stale, n <= 10 || n.is_multiple_of(100)) {
                    log::warn!("leader {id}: zero command for t = {:.3}: {why} ({n} so far)", s.stamp);
                }
            }
            for o in outs.iter().filter(|o| o.stale.is_none()) {
                *last_stamp = Some(o.stamp);
            }
        };
    let publish = |cs: Vec<Command>, schedule: &mut TwistSchedule, last_stamp: &mut Option<f64>| {
        for c in cs {
            outputs.sweep(c.step, c.stamp, SweepMessage::KIND_VELOCITY, &c.velocity);
            let outs = driver.borrow_mut().on_command(c.stamp, c.velocity);
            deliver(outs, schedule, last_stamp);
        }
    };

    let token = shell.shutdown_token();
    let started = std::time::Instant::now();
    let mut waiting_since: Option<tokio::time::Instant> = None;
    // Watchdog (the node's clock): no command from a fresh GPS fix for `watchdog_timeout` s → zero
    // command. A silent planner is not a fault: the last maneuver state is held.
    let mut watchdog = Watchdog::new(watchdog_timeout);
    // the planner-silence log line is polled slowly; the watchdog sleeps until its deadline
    let mut holding_poll = tokio::time::interval(Duration::from_millis(250));
    // the watchdog runs on the node's clock: sim time with use_sim_time (in lockstep simulated time
    // stands still while the world waits for a slow tick: no false safe stop), else the wall clock
    let watch_clock = shell.clock().clone();
    let watch_now = move || if watch_clock.is_sim() { watch_clock.now_secs() } else { started.elapsed().as_secs_f64() };
    let mut flushes: u64 = 0;
    let mut was_holding = false;
    loop {
        let flush_at = waiting_since.map(|t| t + timeout);
        tokio::select! {
            ev = inbox.recv() => {
                let Some(ev) = ev else { break };
                let is_fix = matches!(ev, Event::Fix(_));
                let sessions = step.counters.sessions;
                let r = match ev {
                    Event::Fix(f) => step.on_fix(f),
                    Event::Maneuver(m) => step.on_maneuver(m),
                    Event::Odom(fix) => {
                        let outs = driver.borrow_mut().on_odom(fix);
                        deliver(outs, &mut schedule, &mut last_stamp);
                        continue;
                    }
                };
                if step.counters.sessions != sessions {
                    log::warn!("leader {id}: the world restarted (a GPS fix older than the newest): new session {}, old commands dropped", step.counters.sessions);
                    schedule = TwistSchedule::default();
                    driver.borrow_mut().reset();
                }
                match r {
                    Ok(cs) => {
                        if is_fix || !cs.is_empty() {
                            if let Some(Transition::Resumed { down }) = watchdog.fresh(watch_now()) {
                                log::warn!("leader {id}: resumed after {down:.3} s of safe stop (fresh GPS again)");
                            }
                        }
                        publish(cs, &mut schedule, &mut last_stamp)
                    }
                    Err(e) => log::warn!("leader {id}: ignored input: {e}"),
                }
                waiting_since = if step.has_pending() { waiting_since.or(Some(tokio::time::Instant::now())) } else { None };
            }
            _ = async { match flush_at { Some(t) => tokio::time::sleep_until(t).await, None => std::future::pending().await } } => {
                let cs = step.flush();
                if let Some(c) = cs.last() {
                    flushes += 1;
                    if flushes <= 10 || flushes.is_multiple_of(1000) {
                        log::warn!("leader {id}: no maneuver sample for t = {:.3} s after {:.3} s; extrapolated {:.3} s ({flushes} so far)", c.stamp, timeout.as_secs_f64(), c.extrapolated);
                    }
                }
                publish(cs, &mut schedule, &mut last_stamp);
                waiting_since = None;
                if step.is_holding() != was_holding {
                    was_holding = step.is_holding();
                    if was_holding {
                        log::warn!("leader {id}: the planner is silent: holding the last maneuver state");
                    }
                }
            }
            _ = wait_until_secs(&clock, schedule.next_due()) => {
                if let Some(v) = schedule.pop_due(clock.now_secs()) {
                    outputs.twist(&v);
                }
            }
            _ = holding_poll.tick() => {
                if step.is_holding() != was_holding {
                    was_holding = step.is_holding();
                    log::warn!("leader {id}: {}", if was_holding { "the planner is silent: holding the last maneuver state" } else { "the planner is back: blending onto its samples" });
                }
            }
            _ = watchdog_sleep(&clock, started, watchdog.deadline()) => {
                if let Some(Transition::Tripped { age }) = watchdog.check(watch_now()) {
                    schedule = TwistSchedule::default();
                    outputs.safe_stop(last_stamp);
                    log::warn!("leader {id}: safe stop: no command from a fresh GPS fix for {age:.3} s (watchdog_timeout {watchdog_timeout} s); zero command (stop {})", watchdog.trips);
                }
            }
            _ = token.wait() => break,
        }
    }
    if driver.borrow().needs_odometry() {
        log::info!("leader {id}: base {:?}", driver.borrow().counters);
    }
    formation_node::agent_io::finish_agent(
        &format!("leader {id}"),
        &step.counters,
        &watchdog,
        outputs,
        inbox,
        shell,
        started,
    )
    .await?;
    Ok(())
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
        let shell = NodeShell::start("leader_node", "/", std::env::args())?;
        run(shell).await
    })
}
