//! What every agent process (leader or follower) publishes, in its namespace: `sweep/velocity`
//! and, a follower, `sweep/beta` (formation_msgs/SweepMessage; one topic per kind, so that a
//! neighbour receives only the kind it uses: [`sweep_topic`]) and `cmd_vel_stamped` (geometry_msgs/TwistStamped, stamped with
//! the time the command applies from) with the [`qos::control`] profile, and `cmd_vel`
//! (geometry_msgs/Twist) with [`qos::cmd_vel`] (volatile: a robot base must never be replayed a
//! stale command); the `cmd_vel` schedule of predictive timing ([`TwistSchedule`]); the zero
//! command on shutdown; and the orderly stop of the tasks that own the subscriptions.

use std::collections::VecDeque;

use formation_msgs::geometry_msgs::{Twist, TwistStamped};
use formation_msgs::msg::SweepMessage;
use nalgebra::Vector3;
use ros2_client::Publisher;
use tokio::task::JoinHandle;

use crate::convert::{array_of, twist_of, world_header};
use crate::error::Result;
use crate::{qos, NodeShell};

/// The publishers of agent `id`.
pub struct AgentOutputs {
    id: u32,
    /// who is matched with `cmd` (a publication nobody reads still wakes the DDS thread)
    matches: std::sync::Arc<crate::spinner::MatchTracker>,
    /// `sweep/beta` (followers with the tracking law) and `sweep/velocity`
    sweep_beta: Option<Publisher<SweepMessage>>,
    sweep_velocity: Publisher<SweepMessage>,
    cmd: Publisher<Twist>,
    cmd_stamped: Publisher<TwistStamped>,
    /// The design fingerprint carried by every sweep message (0: unknown).
    fingerprint: u64,
    /// Samples published (each one DDS event).
    published: std::sync::atomic::AtomicU64,
}

/// The topic of agent `owner`'s sweep messages of `kind` ([`SweepMessage::KIND_BETA`]:
/// `/agent_<owner>/sweep/beta`, else `/agent_<owner>/sweep/velocity`).
pub fn sweep_topic(owner: u32, kind: u8) -> String {
    format!("/agent_{owner}/{}", sweep_suffix(kind))
}

fn sweep_suffix(kind: u8) -> &'static str {
    if kind == SweepMessage::KIND_BETA {
        "sweep/beta"
    } else {
        "sweep/velocity"
    }
}

impl AgentOutputs {
    /// The publishers of agent `id`; `beta`: it also publishes β (a follower with the tracking
    /// law; a leader publishes only its velocity).
    pub fn new(shell: &mut NodeShell, id: u32, beta: bool) -> Result<Self> {
        Ok(AgentOutputs {
            id,
            matches: std::sync::Arc::clone(shell.matches()),
            sweep_beta: if beta {
                Some(shell.publisher(sweep_suffix(SweepMessage::KIND_BETA), qos::control())?)
            } else {
                None
            },
            sweep_velocity: shell.publisher(sweep_suffix(SweepMessage::KIND_VELOCITY), qos::control())?,
            cmd: shell.publisher("cmd_vel", qos::cmd_vel())?,
            cmd_stamped: shell.publisher("cmd_vel_stamped", qos::control())?,
            fingerprint: 0,
            published: Default::default(),
        })
    }

    /// Samples published so far.
    pub fn published(&self) -> u64 {
        self.published.load(std::sync::atomic::Ordering::Relaxed)
    }

    fn count(&self) {
        self.published.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// Carry this design fingerprint (formation_core::params::fingerprint_of) in every sweep message.
    pub fn with_fingerprint(mut self, fingerprint: u64) -> Self {
        self.fingerprint = fingerprint;
        self
    }

    /// Publish a sweep message (`kind`: [`SweepMessage::KIND_BETA`] or `KIND_VELOCITY`).
    pub fn sweep(&self, step: u64, stamp: f64, kind: u8, value: &Vector3<f64>) {
        let msg = SweepMessage {
            header: world_header(stamp),
            sender_id: self.id,
            step,
            kind,
            value: array_of(value),
            design_fingerprint: self.fingerprint,
        };
        let publisher =
            if kind == SweepMessage::KIND_BETA { self.sweep_beta.as_ref() } else { Some(&self.sweep_velocity) };
        let Some(publisher) = publisher else {
            log::warn!("agent {}: a β sweep message for step {step}, but this agent publishes no sweep/beta", self.id);
            return;
        };
        self.count();
        if let Err(e) = publisher.publish(msg) {
            log::warn!("publish {}: {e:?}", sweep_suffix(kind));
        }
    }

    /// Publish a velocity command on `cmd_vel` and `cmd_vel_stamped` (reactive timing: it applies
    /// now).
    pub fn command(&self, stamp: f64, velocity: &Vector3<f64>) {
        self.twist(velocity);
        self.stamped(stamp, velocity);
    }

    /// Publish on `cmd_vel_stamped` only: the command that applies from `stamp`.
    pub fn stamped(&self, stamp: f64, velocity: &Vector3<f64>) {
        let stamped = TwistStamped { header: world_header(stamp), twist: twist_of(velocity) };
        self.count();
        if let Err(e) = self.cmd_stamped.publish(stamped) {
            log::warn!("publish cmd_vel_stamped: {e:?}");
        }
    }

    /// Publish on `cmd_vel` only (the robot base's command, now) — if a base (any subscriber) is
    /// matched: volatile, so nobody could read it later anyway.
    pub fn twist(&self, velocity: &Vector3<f64>) {
        if self.matches.subscription_count(self.cmd.guid()) == 0 {
            return;
        }
        self.count();
        if let Err(e) = self.cmd.publish(twist_of(velocity)) {
            log::warn!("publish cmd_vel: {e:?}");
        }
    }

    /// Safe stop (the watchdog tripped): zero on `cmd_vel` (the robot base) and on
    /// `cmd_vel_stamped`, stamped like the newest command `last_stamp` so that the world replaces
    /// it (nothing there before the first command).
    pub fn safe_stop(&self, last_stamp: Option<f64>) {
        let zero = Vector3::zeros();
        if let Some(s) = last_stamp {
            self.stamped(s, &zero);
        }
        self.twist(&zero);
    }

    /// On shutdown: a zero Twist on `cmd_vel` (the base stops instead of holding the last
    /// command).
    pub fn stop(&self) {
        self.twist(&Vector3::zeros());
    }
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

/// Commands waiting for their tick (predictive timing): `cmd_vel` carries the command for
/// t_{k+1} only once the node's clock reaches t_{k+1}.
#[derive(Debug, Default, Clone)]
pub struct TwistSchedule {
    /// (stamp, velocity), ordered by stamp.
    queue: VecDeque<(f64, Vector3<f64>)>,
}

impl TwistSchedule {
    /// At most this many commands wait (older ones are dropped).
    pub const MAX: usize = 16;

    /// Schedule `velocity` for `stamp` (replaces a command for the same stamp).
    pub fn push(&mut self, stamp: f64, velocity: Vector3<f64>) {
        let at = self.queue.iter().rposition(|(s, _)| *s <= stamp).map_or(0, |i| i + 1);
        if at > 0 && (self.queue[at - 1].0 - stamp).abs() < 1e-9 {
            self.queue[at - 1].1 = velocity;
        } else {
            self.queue.insert(at, (stamp, velocity));
        }
        while self.queue.len() > Self::MAX {
            self.queue.pop_front();
        }
    }

    /// The stamp of the next command to publish.
    pub fn next_due(&self) -> Option<f64> {
        self.queue.front().map(|(s, _)| *s)
    }

    /// The newest command due at `now` (dropping the older due ones), if any.
    pub fn pop_due(&mut self, now: f64) -> Option<Vector3<f64>> {
        let mut due = None;
        while let Some(&(s, v)) = self.queue.front() {
            if s > now + 1e-9 {
                break;
            }
            self.queue.pop_front();
            due = Some(v);
        }
        due
    }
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

/// Stop the tasks that own subscriptions and wait for them, so the subscriptions are dropped
/// before the node shuts down (otherwise RustDDS logs spurious "Cannot remove Reader" errors).
pub async fn stop_readers(readers: Vec<JoinHandle<()>>) {
    for r in &readers {
        r.abort();
    }
    for r in readers {
        let _ = r.await;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_releases_commands_at_their_stamp() {
        let mut s = TwistSchedule::default();
        s.push(0.02, Vector3::new(2.0, 0.0, 0.0));
        s.push(0.01, Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(s.next_due(), Some(0.01));
        assert_eq!(s.pop_due(0.005), None);
        assert_eq!(s.pop_due(0.01), Some(Vector3::new(1.0, 0.0, 0.0)));
        s.push(0.02, Vector3::new(3.0, 0.0, 0.0)); // replaces
        assert_eq!(s.pop_due(0.5), Some(Vector3::new(3.0, 0.0, 0.0)));
        assert_eq!(s.next_due(), None);
    }
}
