//! The ROS shell of every agent process: it moves messages between DDS and the pure
//! [`AgentCore`](crate::control::AgentCore) and nothing else. The node's `main` sets up its
//! subscriptions (each through the node's one [`Inbox`], checked on the wire) and its publishers
//! ([`AgentOutputs`]); [`run_agent`] then waits on the inbox, the sim-time clock, the law's wake-up,
//! the `cmd_vel` schedule, the watchdog's deadline and the shutdown signal, hands each to the core
//! and carries out the [`Action`]s it answers with; at the end [`finish_agent`] says the closing
//! counters, sends a zero `cmd_vel` and shuts the node down.

use std::time::{Duration, Instant};

use crate::agent_io::AgentOutputs;
use crate::base::OdomFix;
use crate::control::{Action, AgentCore, ControlStep};
use crate::error::Result;
use crate::reader::Inbox;
use crate::NodeShell;

/// What an agent's inbox carries: the law's inputs, its base's odometry and (issue 19) the
/// supervisor's `/formation/design`.
pub enum AgentEvent<I> {
    Input(I),
    Odom(OdomFix),
    Design(Box<formation_msgs::msg::FormationDesign>),
}

/// Change the node's sweep subscriptions to exactly these (sender, kind code) topics; returns
/// lines to log. The node's `main` gives it (it knows the wire checks); see [`RunOptions`].
pub type Resubscribe<I> = Box<dyn FnMut(&mut NodeShell, &mut Inbox<AgentEvent<I>>, &[(u32, u8)]) -> Vec<String>>;

/// What [`run_agent`] does besides the law: heartbeats, design switches.
pub struct RunOptions<I> {
    /// s (wall) between `status` heartbeats; 0: none
    pub status_period: f64,
    /// how to change the sweep subscriptions when the law switches design (followers)
    pub resubscribe: Option<Resubscribe<I>>,
}

impl<I> RunOptions<I> {
    pub fn new(status_period: f64) -> Self {
        RunOptions { status_period, resubscribe: None }
    }
}

/// Run agent `core` until shutdown (module docs).
pub async fn run_agent<S>(
    mut shell: NodeShell,
    mut core: AgentCore<S>,
    outputs: AgentOutputs,
    mut inbox: Inbox<AgentEvent<S::Input>>,
    opts: RunOptions<S::Input>,
) -> Result<()>
where
    S: ControlStep,
    S::Input: Send + 'static,
{
    let label = core.step.label();
    let RunOptions { status_period, mut resubscribe } = opts;
    // heartbeats on `status` (issue 19), when asked for
    if !(status_period.is_finite() && status_period >= 0.0) {
        return Err(crate::Error::ParamStruct {
            node: label,
            name: "status_period".into(),
            source_desc: None,
            reason: format!("{status_period}: must be a finite number of seconds >= 0 (0: no heartbeats)"),
        });
    }
    let outputs = if status_period > 0.0 { outputs.with_status(&mut shell)? } else { outputs };
    let mut heartbeat = tokio::time::interval(Duration::from_secs_f64(status_period.max(1e-3)));
    let clock = shell.clock().clone();
    // sim time: the law follows the world's /clock
    let mut sim = if core.step.wants_clock() { clock.sim_watch() } else { None };
    let stats = inbox.stats();
    let token = shell.shutdown_token();
    let started = Instant::now();
    let wall = move || started.elapsed().as_secs_f64();
    // the watchdog runs on the node's clock: sim time with use_sim_time (in lockstep simulated time
    // stands still while the world waits for a slow tick: no false safe stop), else the wall clock
    let watch_clock = clock.clone();
    let watch_now = move || if watch_clock.is_sim() { watch_clock.now_secs() } else { wall() };
    let wants_poll = core.step.wants_poll();
    let mut poll = tokio::time::interval(Duration::from_secs_f64(AgentCore::<S>::POLL_S));
    let mut report = tokio::time::interval(Duration::from_secs(10));
    loop {
        let acts = tokio::select! {
            ev = inbox.recv() => match ev {
                None => break,
                Some(AgentEvent::Input(input)) => core.on_input(input, watch_now(), wall()),
                Some(AgentEvent::Odom(fix)) => core.on_odom(fix, watch_now()),
                Some(AgentEvent::Design(m)) => core.on_design(&m, clock.now_secs()),
            },
            _ = changed(&mut sim) => core.on_clock(clock.now_secs(), watch_now()),
            _ = sleep_until_wall(started, core.next_wake()) => core.on_wake(watch_now()),
            _ = wait_until_secs(&clock, core.next_due()) => core.on_due(clock.now_secs()),
            // a timer at the watchdog's deadline (on the same clock), not a poll: a wake-up per
            // tick is what costs (issue 7)
            _ = watchdog_sleep(&clock, started, core.watchdog_deadline()) => core.on_watchdog(watch_now()),
            _ = poll.tick(), if wants_poll => core.on_poll(),
            _ = heartbeat.tick(), if status_period > 0.0 => {
                let (stopped, stale) = core.health();
                outputs.status(clock.now_secs(), stopped, stale, core.late);
                vec![]
            }
            _ = report.tick() => {
                vec![Action::Debug(format!("{label}: {:?}; inbox dropped {}, rejected {}", core.step.counters(), stats.dropped(), stats.rejected()))]
            }
            _ = token.wait() => break,
        };
        if let Some(topics) = perform(&outputs, acts) {
            match resubscribe.as_mut() {
                Some(r) => {
                    for line in r(&mut shell, &mut inbox, &topics) {
                        log::info!("{line}");
                    }
                }
                None => log::warn!("{label}: switched design but cannot change its subscriptions"),
            }
        }
    }
    if let Some(line) = core.closing() {
        log::info!("{line}");
    }
    finish_agent(&label, core.step.counters(), &core.watchdog, outputs, inbox, shell, started).await
}

/// Carry out the core's actions, in order; the sweep topics to read from now on, if they change.
fn perform(outputs: &AgentOutputs, acts: Vec<Action>) -> Option<Vec<(u32, u8)>> {
    let mut resubscribe = None;
    for a in acts {
        match a {
            Action::FingerprintFrom { step, fingerprint } => outputs.fingerprint_from(step, fingerprint),
            Action::Resubscribe(topics) => resubscribe = Some(topics),
            Action::Sweep { step, stamp, kind, value } => outputs.sweep(step, stamp, kind, &value),
            Action::Command(o) => outputs.command(&o),
            Action::Stamped(o) => outputs.stamped(&o),
            Action::Twist(c) => outputs.twist(&c),
            Action::SafeStop { last_stamp } => outputs.safe_stop(last_stamp),
            Action::Warn(line) => log::warn!("{line}"),
            Action::Info(line) => log::info!("{line}"),
            Action::Debug(line) => log::debug!("{line}"),
        }
    }
    resubscribe
}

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
pub fn known_now(c: &crate::Clock) -> Option<f64> {
    let t = c.now_secs();
    (t > 0.0).then_some(t)
}

/// A node binary's `main`: a current-thread runtime, the shell started as `default_name`, then
/// `run`.
pub fn node_main<F, Fut>(default_name: &str, run: F) -> anyhow::Result<()>
where
    F: FnOnce(NodeShell) -> Fut,
    Fut: std::future::Future<Output = anyhow::Result<()>>,
{
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    rt.block_on(async {
        let shell = NodeShell::start(default_name, "/", std::env::args())?;
        run(shell).await
    })
}

/// The end of an agent process (leader or follower), in this order: the closing counters line
/// (`<who>: stopping; …`), a zero `cmd_vel`, the CPU/RSS usage line, the inbox's reader tasks
/// stopped, the publishers dropped, the node shut down.
pub async fn finish_agent<E: Send + 'static>(
    who: &str,
    counters: &dyn std::fmt::Debug,
    watchdog: &crate::watchdog::Watchdog,
    outputs: AgentOutputs,
    inbox: crate::reader::Inbox<E>,
    shell: NodeShell,
    started: std::time::Instant,
) -> Result<()> {
    let stats = inbox.stats();
    log::info!(
        "{who}: stopping; {counters:?}; watchdog stops {} ({:.3} s); messages received {}, published {} (the inbox's samples, not /clock), inbox dropped {}, rejected {}, read errors {}, /clock rejected {}",
        watchdog.trips,
        watchdog.stopped_s,
        stats.received(),
        outputs.published(),
        stats.dropped(),
        stats.rejected(),
        stats.read_errors(),
        shell.clock().rejected()
    );
    outputs.stop();
    crate::usage::log_usage(who, started.elapsed().as_secs_f64());
    inbox.stop().await;
    drop(outputs);
    shell.shutdown().await
}

/// Wait until `clock` reaches `t` seconds (forever if `t` is None, or the clock source is gone).
pub async fn wait_until_secs(clock: &crate::Clock, t: Option<f64>) {
    match t {
        Some(t) => {
            let at = ros2_client::ROSTime::from_nanos((t * 1e9).round() as i64);
            if clock.wait_until(at).await.is_err() {
                std::future::pending::<()>().await;
            }
        }
        None => std::future::pending().await,
    }
}

/// Sleep until `t` seconds after `origin` on the wall clock, plus 1 ms (a watchdog deadline: the
/// check trips only once the age *exceeds* the timeout); forever if `t` is None.
pub async fn sleep_until_wall(origin: std::time::Instant, t: Option<f64>) {
    match t {
        Some(t) if t.is_finite() => {
            let at = origin + std::time::Duration::from_secs_f64(t.max(0.0) + 0.001);
            tokio::time::sleep_until(tokio::time::Instant::from_std(at)).await
        }
        _ => std::future::pending().await,
    }
}

/// Sleep until a watchdog deadline `t` (None: forever) on the node's clock: sim time when the
/// clock is sim time, else wall seconds since `origin`; 1 ms after it (the check trips only once
/// the age *exceeds* the timeout).
pub async fn watchdog_sleep(clock: &crate::Clock, origin: std::time::Instant, t: Option<f64>) {
    if clock.is_sim() {
        wait_until_secs(clock, t.map(|t| t + 0.001)).await
    } else {
        sleep_until_wall(origin, t).await
    }
}
