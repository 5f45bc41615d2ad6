//! What every agent process (leader or follower) publishes, in its namespace: `sweep/velocity`
//! and, a follower, `sweep/beta` (formation_msgs/SweepMessage; one topic per kind, so that a
//! neighbour receives only the kind it uses: [`sweep_topic`]) and `cmd_vel_stamped` (geometry_msgs/TwistStamped, stamped with
//! the time the command applies from) with the [`qos::control`] profile, and `cmd_vel`
//! (geometry_msgs/Twist) with [`qos::cmd_vel`] (volatile: a robot base must never be replayed a
//! stale command); the `cmd_vel` schedule of predictive timing ([`TwistSchedule`]); the zero
//! command on shutdown; and the orderly stop of the tasks that own the subscriptions.

use std::collections::VecDeque;

use formation_core::platform::{BaseCommand, PlatformKind};
use formation_msgs::geometry_msgs::{Twist, TwistStamped, Vector3 as Vector3Msg};
use formation_msgs::msg::{PlatformCommand, SweepMessage};
use formation_msgs::std_msgs::{Float64, Header};
use nalgebra::Vector3;
use ros2_client::Publisher;
use tokio::task::JoinHandle;

use crate::convert::{array_of, world_header};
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
    /// the single integrator's stamped command (world frame): what the world integrates
    cmd_stamped: Option<Publisher<TwistStamped>>,
    /// a base's stamped command (`platform_cmd`, formation_msgs/PlatformCommand), instead
    platform_cmd: Option<Publisher<PlatformCommand>>,
    /// the payload joint's rate (`payload/cmd_vel`, std_msgs/Float64), diff_drive_payload only
    payload: Option<Publisher<Float64>>,
    kind: PlatformKind,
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
        Self::with_platform(shell, id, beta, PlatformKind::SingleIntegrator)
    }

    /// The publishers of agent `id` on a platform of `kind`: a single integrator publishes its
    /// world-frame command on `cmd_vel_stamped`; a base its body-frame command on `platform_cmd`
    /// (formation_msgs/PlatformCommand) and, a diff drive with payload, the payload joint's rate
    /// on `payload/cmd_vel` (std_msgs/Float64, rad/s, volatile like `cmd_vel`).
    pub fn with_platform(shell: &mut NodeShell, id: u32, beta: bool, kind: PlatformKind) -> Result<Self> {
        let base = kind != PlatformKind::SingleIntegrator;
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
            cmd_stamped: if base { None } else { Some(shell.publisher("cmd_vel_stamped", qos::control())?) },
            platform_cmd: if base { Some(shell.publisher("platform_cmd", qos::control())?) } else { None },
            payload: if kind == PlatformKind::DiffDrivePayload {
                Some(shell.publisher("payload/cmd_vel", qos::cmd_vel())?)
            } else {
                None
            },
            kind,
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

    /// Publish a base command on `cmd_vel` (and `payload/cmd_vel`) and on its stamped topic
    /// (reactive timing: it applies now).
    pub fn command(&self, out: &crate::base::BaseOutput) {
        self.twist(&out.command);
        self.stamped(out);
    }

    /// Publish on the stamped topic only (`cmd_vel_stamped` or `platform_cmd`): the command that
    /// applies from `out.stamp`.
    pub fn stamped(&self, out: &crate::base::BaseOutput) {
        let c = &out.command;
        let twist = Twist {
            linear: Vector3Msg::new(c.linear_x, c.linear_y, 0.0),
            angular: Vector3Msg::new(0.0, 0.0, c.angular_z),
        };
        self.count();
        if let Some(p) = &self.cmd_stamped {
            if let Err(e) = p.publish(TwistStamped { header: world_header(out.stamp), twist }) {
                log::warn!("publish cmd_vel_stamped: {e:?}");
            }
        } else if let Some(p) = &self.platform_cmd {
            let msg = PlatformCommand {
                header: Header::new(
                    formation_msgs::builtin_interfaces::Time::from_secs_f64(out.stamp),
                    format!("agent_{}/base_link", self.id),
                ),
                twist,
                payload_rate: c.payload_rate,
                platform: platform_code(self.kind),
                scale: out.scale,
            };
            if let Err(e) = p.publish(msg) {
                log::warn!("publish platform_cmd: {e:?}");
            }
        }
    }

    /// Publish on `cmd_vel` (and `payload/cmd_vel`) only (the robot base's command, now) — if a
    /// base (any subscriber) is matched: volatile, so nobody could read it later anyway.
    pub fn twist(&self, c: &BaseCommand) {
        if self.matches.subscription_count(self.cmd.guid()) > 0 {
            self.count();
            let twist = Twist {
                linear: Vector3Msg::new(c.linear_x, c.linear_y, 0.0),
                angular: Vector3Msg::new(0.0, 0.0, c.angular_z),
            };
            if let Err(e) = self.cmd.publish(twist) {
                log::warn!("publish cmd_vel: {e:?}");
            }
        }
        if let Some(p) = &self.payload {
            if self.matches.subscription_count(p.guid()) > 0 {
                self.count();
                if let Err(e) = p.publish(Float64 { data: c.payload_rate }) {
                    log::warn!("publish payload/cmd_vel: {e:?}");
                }
            }
        }
    }

    /// Safe stop (the watchdog tripped): zero on `cmd_vel` (the robot base) and on the stamped
    /// topic, stamped like the newest command `last_stamp` so that the world replaces it (nothing
    /// there before the first command).
    pub fn safe_stop(&self, last_stamp: Option<f64>) {
        if let Some(s) = last_stamp {
            self.stamped(&crate::base::BaseOutput::zero(s));
        }
        self.twist(&BaseCommand::default());
    }

    /// On shutdown: a zero Twist on `cmd_vel` (the base stops instead of holding the last
    /// command).
    pub fn stop(&self) {
        self.twist(&BaseCommand::default());
    }
}

impl AgentOutputs {
    /// Send what the base driver released: reactive timing publishes `cmd_vel` and the stamped
    /// command now; predictive and pipelined the stamped command now and `cmd_vel` when the node's
    /// clock reaches the stamp (`schedule`). Returns the stale outputs (zero commands for want of
    /// odometry) for the node to log.
    pub fn deliver(
        &self,
        timing: crate::Timing,
        outs: &[crate::base::BaseOutput],
        schedule: &mut TwistSchedule,
    ) -> Vec<crate::base::BaseOutput> {
        let mut stale = vec![];
        for o in outs {
            match timing {
                crate::Timing::Reactive => self.command(o),
                crate::Timing::Predictive | crate::Timing::Pipelined => {
                    self.stamped(o);
                    schedule.push(o.stamp, o.command);
                }
            }
            if o.stale.is_some() {
                stale.push(*o);
            }
        }
        stale
    }
}

/// An agent's base as its parameters set it (docs/DESIGN.md, "Per-agent parameters"): the
/// platform (`platform`, `platform_offset`, `platform_*_max`, written by `formation params`),
/// the odometry frames it expects (`odom_frame`, default `odom`; `base_frame`, default
/// `agent_<k>/base_link`), how old odometry may be (`odom_timeout`, s, default 5 control
/// periods) and the odometry reader's reliability (`odom_qos`: reliable | best_effort).
#[derive(Debug, Clone)]
pub struct BaseSetup {
    pub platform: formation_core::platform::Platform,
    pub odom_frame: String,
    pub base_frame: String,
    pub odom_timeout: f64,
    pub odom_qos: qos::LoopQos,
}

impl BaseSetup {
    pub fn from_params(shell: &NodeShell, id: u32, control_rate: f64) -> Result<Self> {
        let p = shell.params();
        let bad = |name: &str, reason: String| crate::Error::ParamStruct {
            node: format!("agent {id}"),
            name: name.into(),
            source_desc: None,
            reason,
        };
        let platform = formation_core::params::platform_from_lookup(&crate::core_lookup(p), id)
            .map_err(|e| bad("platform", e.to_string()))?;
        let odom_timeout = p.get_f64_or("odom_timeout", 5.0 / control_rate)?;
        if !(odom_timeout.is_finite() && odom_timeout > 0.0) {
            return Err(bad("odom_timeout", format!("{odom_timeout} must be a positive number of seconds")));
        }
        let odom_qos: qos::LoopQos = p
            .get_string_or("odom_qos", "reliable".into())?
            .parse()
            .map_err(|e: String| bad("odom_qos", e.to_string()))?;
        Ok(BaseSetup {
            platform,
            odom_frame: p.get_string_or("odom_frame", "odom".into())?,
            base_frame: p.get_string_or("base_frame", format!("agent_{id}/base_link"))?,
            odom_timeout,
            odom_qos,
        })
    }

    /// The driver: with reactive timing a command waits for the odometry of its own stamp.
    pub fn driver(&self, timing: crate::Timing) -> crate::base::BaseDriver {
        crate::base::BaseDriver::new(self.platform, timing == crate::Timing::Reactive, self.odom_timeout)
    }

    /// Forward the base's `odom` into the node's inbox (each message checked by
    /// [`crate::base::odom_fix`]; a bad one rejected with the reason) — only when the platform
    /// needs odometry.
    pub fn subscribe<E: Send + 'static>(
        &self,
        shell: &mut NodeShell,
        inbox: &mut crate::reader::Inbox<E>,
        id: u32,
        wrap: impl Fn(crate::base::OdomFix) -> E + Send + 'static,
    ) -> Result<()> {
        if self.platform.kind == PlatformKind::SingleIntegrator {
            return Ok(());
        }
        let (frame, child) = (self.odom_frame.clone(), self.base_frame.clone());
        let sub =
            shell.subscription::<formation_msgs::nav_msgs::Odometry>("odom", qos::odometry_reader(self.odom_qos))?;
        inbox.forward(sub, &format!("/agent_{id}/odom"), move |m: formation_msgs::nav_msgs::Odometry| {
            match crate::base::odom_fix(&m, &frame, &child) {
                Ok(f) => crate::reader::Verdict::Forward(wrap(f)),
                Err(e) => crate::reader::Verdict::Reject(e.to_string()),
            }
        });
        Ok(())
    }
}

/// The `PlatformCommand.platform` code of a kind.
pub fn platform_code(kind: PlatformKind) -> u8 {
    match kind {
        PlatformKind::SingleIntegrator => PlatformCommand::PLATFORM_SINGLE_INTEGRATOR,
        PlatformKind::Omni => PlatformCommand::PLATFORM_OMNI,
        PlatformKind::DiffDrivePayload => PlatformCommand::PLATFORM_DIFF_DRIVE_PAYLOAD,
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
#[derive(Debug, Clone)]
pub struct TwistSchedule<T = BaseCommand> {
    /// (stamp, command), ordered by stamp.
    queue: VecDeque<(f64, T)>,
}

impl<T> Default for TwistSchedule<T> {
    fn default() -> Self {
        TwistSchedule { queue: VecDeque::new() }
    }
}

impl<T: Copy> TwistSchedule<T> {
    /// At most this many commands wait (older ones are dropped).
    pub const MAX: usize = 16;

    /// Schedule `velocity` for `stamp` (replaces a command for the same stamp).
    pub fn push(&mut self, stamp: f64, velocity: T) {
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
    pub fn pop_due(&mut self, now: f64) -> Option<T> {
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
        let mut s: TwistSchedule<Vector3<f64>> = TwistSchedule::default();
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
