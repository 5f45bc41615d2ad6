//! What every agent process (leader or follower) publishes, in its namespace: `sweep/velocity`
//! and, a follower, `sweep/beta` (formation_msgs/SweepMessage; one topic per kind, so that a
//! neighbour receives only the kind it uses: [`sweep_topic`]) and `cmd_vel_stamped` (geometry_msgs/TwistStamped, stamped with
//! the time the command applies from) with the [`qos::control`] profile, and `cmd_vel`
//! (geometry_msgs/Twist) with [`qos::cmd_vel`] (volatile: a robot base must never be replayed a
//! stale command), the zero command on shutdown, and the base an agent drives ([`BaseSetup`]).
//! The loop that uses them: formation_node::control (pure) and formation_node::agent_shell.

use formation_core::platform::{BaseCommand, PlatformKind};
use formation_msgs::geometry_msgs::{Twist, TwistStamped, Vector3 as Vector3Msg};
use formation_msgs::msg::{AgentStatus, PlatformCommand, SweepMessage};
use formation_msgs::std_msgs::{Float64, Header};
use nalgebra::Vector3;
use ros2_client::Publisher;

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
    /// The design fingerprint carried by every sweep message (0: unknown): (from step, fingerprint),
    /// ascending; a design switch adds one (issue 19)
    fingerprints: std::sync::Mutex<Vec<(u64, u64)>>,
    /// the design epoch, for `status`
    epoch: std::sync::atomic::AtomicU32,
    /// Samples published (each one DDS event).
    published: std::sync::atomic::AtomicU64,
    /// `status` heartbeats (issue 19), when the node was asked for them (`status_period` > 0)
    status: Option<Publisher<AgentStatus>>,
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
            fingerprints: std::sync::Mutex::new(vec![(0, 0)]),
            epoch: Default::default(),
            published: Default::default(),
            status: None,
        })
    }

    /// Also publish `status` heartbeats (formation_msgs/AgentStatus, [`qos::commands`]).
    pub fn with_status(mut self, shell: &mut NodeShell) -> Result<Self> {
        self.status = Some(shell.publisher("status", qos::commands())?);
        Ok(self)
    }

    /// One heartbeat: safe-stopped or running, the inputs that went stale, and the node's count
    /// of late commands.
    pub fn status(&self, stamp: f64, safe_stop: bool, stale: Vec<u32>, late_commands: u64) {
        let Some(p) = &self.status else { return };
        let msg = AgentStatus {
            header: world_header(stamp),
            agent_id: self.id,
            epoch: self.epoch.load(std::sync::atomic::Ordering::Relaxed),
            design_fingerprint: self
                .fingerprints
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .last()
                .map(|f| f.1)
                .unwrap_or(0),
            state: if safe_stop { AgentStatus::STATE_SAFE_STOP } else { AgentStatus::STATE_RUNNING },
            stale_inputs: stale,
            nominal_pose: vec![],
            late_commands,
        };
        if let Err(e) = p.publish(msg) {
            log::warn!("agent {}: status: {e:?}", self.id);
        }
    }

    /// Samples published so far.
    pub fn published(&self) -> u64 {
        self.published.load(std::sync::atomic::Ordering::Relaxed)
    }

    fn count(&self) {
        self.published.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// Carry this design fingerprint (formation_core::params::fingerprint_of) in every sweep message.
    pub fn with_fingerprint(self, fingerprint: u64) -> Self {
        *self.fingerprints.lock().unwrap_or_else(|e| e.into_inner()) = vec![(0, fingerprint)];
        self
    }

    /// A spare that joined (issue 19): its status carries the epoch of the design that added it.
    pub fn with_epoch(self, epoch: u32) -> Self {
        self.epoch.store(epoch, std::sync::atomic::Ordering::Relaxed);
        self
    }

    /// A design switch: sweep messages of steps from `step` on carry `fingerprint`.
    pub fn fingerprint_from(&self, step: u64, fingerprint: u64) {
        let mut f = self.fingerprints.lock().unwrap_or_else(|e| e.into_inner());
        f.retain(|&(s, _)| s < step);
        f.push((step, fingerprint));
        self.epoch.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// The fingerprint of step `step`'s sweep messages.
    fn fingerprint_of(&self, step: u64) -> u64 {
        let f = self.fingerprints.lock().unwrap_or_else(|e| e.into_inner());
        f.iter().rev().find(|&&(s, _)| s <= step).or(f.first()).map(|&(_, fp)| fp).unwrap_or(0)
    }

    /// Publish a sweep message (`kind`: [`SweepMessage::KIND_BETA`] or `KIND_VELOCITY`).
    pub fn sweep(&self, step: u64, stamp: f64, kind: u8, value: &Vector3<f64>) {
        let msg = SweepMessage {
            header: world_header(stamp),
            sender_id: self.id,
            step,
            kind,
            value: array_of(value),
            design_fingerprint: self.fingerprint_of(step),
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

/// The base knobs of an agent node's typed parameters (agent_node / leader_node `NodeParams`).
#[derive(Debug, Clone)]
pub struct BaseKnobs {
    pub odom_frame: String,
    /// default `agent_<k>/base_link`
    pub base_frame: Option<String>,
    /// s; default 5 control periods
    pub odom_timeout: Option<f64>,
    pub odom_qos: qos::LoopQos,
}

impl BaseSetup {
    /// Agent `id`'s base: its `platform` (formation_core::params::platform_from_lookup) and the
    /// node's own `knobs`; an odom_timeout that is not a positive number of seconds is an error
    /// naming it.
    pub fn new(
        platform: formation_core::platform::Platform,
        id: u32,
        control_rate: f64,
        knobs: BaseKnobs,
    ) -> Result<Self> {
        let bad = |name: &str, reason: String| crate::Error::ParamStruct {
            node: format!("agent {id}"),
            name: name.into(),
            source_desc: None,
            reason,
        };
        let odom_timeout = knobs.odom_timeout.unwrap_or(5.0 / control_rate);
        if !(odom_timeout.is_finite() && odom_timeout > 0.0) {
            return Err(bad("odom_timeout", format!("{odom_timeout} must be a positive number of seconds")));
        }
        Ok(BaseSetup {
            platform,
            odom_frame: knobs.odom_frame,
            base_frame: knobs.base_frame.unwrap_or_else(|| format!("agent_{id}/base_link")),
            odom_timeout,
            odom_qos: knobs.odom_qos,
        })
    }

    /// For the start-up line.
    pub fn describe(&self) -> String {
        format!(
            "platform {:?}: reads odom ({} → {}, odom_timeout {} s, {}), publishes body-frame cmd_vel",
            self.platform, self.odom_frame, self.base_frame, self.odom_timeout, self.odom_qos
        )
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
