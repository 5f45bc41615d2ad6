//! The world node's ROS shell: publishers, the inbox of its subscriptions, and the waits of its
//! two schedulers — everything else is [`crate::core::WorldCore`] (pure, tested).
//!
//! Publishes `/clock`, each follower's relative measurements of exactly the agents it senses,
//! each leader's GPS, and `/formation/state`; integrates every single integrator's
//! `cmd_vel_stamped` and every base's `platform_cmd`. With some agent a base (omni or
//! diff_drive_payload; crate::bases): each base's `/agent_<k>/odom` (nav_msgs/Odometry, QoS
//! `control` like the other sensor topics) and one `/tf` (tf2_msgs/TFMessage, reliable, volatile,
//! keep-last 100) per tick, both published before the tick's measurements and `/clock`, so that
//! an agent that has tick k's measurements has (usually) its odometry too.
//! Parameters: [`crate::settings::WorldParams`] (unknown names are rejected).

use std::collections::BTreeMap;
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use crate::core::{Event, InboxCounts, SensorFrame, StateFrame, WorldCore};
use crate::settings::{Mode, Settings, WorldParams};
use crate::shell::{command_event, formation_state, maneuver_event, relative_states, setup, CLOCK_PREAMBLE};
use anyhow::{bail, Result};
use formation_core::config::AgentId;
use formation_core::platform::PlatformKind;
use formation_msgs::builtin_interfaces::Time;
use formation_msgs::geometry_msgs::TwistStamped;
use formation_msgs::msg::{AgentPose, FormationDesign, ManeuverState, PlatformCommand, RelativeStates};
use formation_msgs::nav_msgs::Odometry;
use formation_msgs::rosgraph_msgs::Clock;
use formation_msgs::tf2_msgs::TFMessage;
use formation_msgs::visualization_msgs::MarkerArray;
use formation_node::reader::{Inbox, Verdict};

/// What the world's inbox carries: the core's events, and (issue 19) the supervisor's designs.
enum Input {
    Core(Event),
    Design(Box<FormationDesign>),
}

use formation_node::{qos, NodeShell, Publisher};

struct Io {
    markers: Publisher<MarkerArray>,
    edges: Vec<(AgentId, AgentId)>,
    clock: Publisher<Clock>,
    state: Publisher<formation_msgs::msg::FormationState>,
    gps: BTreeMap<AgentId, Publisher<AgentPose>>,
    /// per follower: its `relative` topic (both neighbours' measurements of a tick in one message)
    relative: BTreeMap<AgentId, Publisher<RelativeStates>>,
    /// per base (omni, diff drive): its `odom`
    odom: BTreeMap<AgentId, Publisher<Odometry>>,
    /// `/tf`, when some agent is a base
    tf: Option<Publisher<TFMessage>>,
}

impl Io {
    /// `gps_too`: followers that may be promoted to leader (issue 19: `gps: true`, with
    /// `follow_design`): their `gps` topic exists from the start, so it has matched when they are.
    fn new(shell: &mut NodeShell, core: &WorldCore, gps_too: &[AgentId]) -> Result<Io> {
        let sensing = core.world.sensing();
        let topic = |k: AgentId, name: &str| format!("/agent_{k}/{name}");
        Ok(Io {
            markers: shell.publisher("/formation/markers", qos::commands())?,
            edges: sensing.iter().flat_map(|(&k, s)| s.iter().map(move |&i| (i, k))).collect(),
            clock: shell.publisher("/clock", qos::clock())?,
            state: shell.publisher("/formation/state", qos::commands())?,
            gps: core
                .world
                .leaders()
                .iter()
                .chain(gps_too)
                .map(|&l| Ok((l, shell.publisher(&topic(l, "gps"), qos::control())?)))
                .collect::<Result<_>>()?,
            // the followers' and the spares' (a spare senses once a design adds it)
            relative: sensing
                .keys()
                .chain(core.waiting())
                .map(|&k| Ok((k, shell.publisher(&topic(k, "relative"), qos::control())?)))
                .collect::<Result<_>>()?,
            odom: core
                .world
                .ids()
                .iter()
                .zip(core.world.platforms())
                .filter(|(_, p)| p.kind != PlatformKind::SingleIntegrator)
                .map(|(&k, _)| Ok((k, shell.publisher(&topic(k, "odom"), qos::control())?)))
                .collect::<Result<_>>()?,
            tf: if core.world.has_bases() { Some(shell.publisher("/tf", crate::bases::tf_qos())?) } else { None },
        })
    }

    fn clock(&self, t: f64) {
        let _ = self.clock.publish(Clock { clock: Time::from_secs_f64(t) });
    }

    fn sensors(&self, f: SensorFrame) {
        // the bases' odometry and /tf first: an agent converts tick k's command at tick k's odometry
        for b in &f.bases {
            if let Some(p) = self.odom.get(&b.agent) {
                let _ = p.publish(crate::bases::odometry(f.t, b));
            }
        }
        if let Some(tf) = &self.tf {
            let _ = tf.publish(crate::bases::tf_message(f.t, &f.bases));
        }
        self.clock(f.t);
        for g in &f.gps {
            if let Some(p) = self.gps.get(&g.agent) {
                let _ = p.publish(crate::shell::gps_message(f.t, f.step, g));
            }
        }
        for (k, states) in &f.relative {
            if let Some(p) = self.relative.get(k) {
                let _ = p.publish(relative_states(f.t, f.step, *k, states));
            }
        }
    }

    fn state(&self, f: Option<StateFrame>) {
        let Some(f) = f else { return };
        let header = formation_node::convert::world_header(f.t);
        let _ = self.markers.publish(crate::markers::formation_markers(&header, &f.rows, &self.edges));
        let _ = self.state.publish(formation_state(&f));
    }

    /// Every sensor topic has its subscriber (the agent behind it is up); else who is missing.
    /// A follower's `gps` (it may be promoted) has none until it is.
    /// A spare waiting to join (`waiting`) has no reader yet either.
    fn unmatched(
        &self,
        shell: &NodeShell,
        leaders: [AgentId; 2],
        waiting: &std::collections::BTreeSet<AgentId>,
    ) -> Vec<String> {
        let gps = self
            .gps
            .iter()
            .filter(|(id, p)| leaders.contains(id) && shell.subscription_count(p) == 0)
            .map(|(id, _)| format!("leader {id} (gps)"));
        let rel = self
            .relative
            .iter()
            .filter(|(k, p)| !waiting.contains(k) && shell.subscription_count(p) == 0)
            .map(|(k, _)| format!("follower {k} (relative)"));
        // a base's odometry reader is volatile: it must be matched before tick 0's odometry goes out
        let odom =
            self.odom.iter().filter(|(_, p)| shell.subscription_count(p) == 0).map(|(k, _)| format!("base {k} (odom)"));
        gps.chain(rel).chain(odom).collect()
    }

    /// `/clock` = 0 [`CLOCK_PREAMBLE`] times, 5 ms apart, before tick 0 (crate::shell).
    async fn clock_preamble(&self) {
        for _ in 0..CLOCK_PREAMBLE {
            self.clock(0.0);
            tokio::time::sleep(Duration::from_millis(5)).await;
        }
    }
}

/// Why a wait ended.
enum Woke {
    Ready,
    Deadline,
    Closed,
    Interrupted,
}

struct Node {
    shell: NodeShell,
    st: Settings,
    core: WorldCore,
    io: Io,
    rx: Inbox<Input>,
    token: formation_node::shutdown::ShutdownToken,
    /// the design the world senses for (issue 19: the supervisor's, once switched)
    design: formation_core::Design,
    /// that design's own file (a rate step keeps its graph) and the team it was designed for:
    /// (lost, lost sensing pairs, spares joined)
    design_file: formation_core::config::FormationFile,
    team: (BTreeSet<AgentId>, BTreeSet<formation_core::reconfig::Edge>, BTreeSet<AgentId>),
}

/// Why the world does not take an announced design (its control rate, or no such design here).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct DesignRejected(String);

/// The one control rate of an announcement's members (issue 21), or what is wrong with it.
fn announced_rate(a: &formation_core::reconfig::Announcement, nominal: f64) -> Result<f64, DesignRejected> {
    let rates: Vec<f64> = a.params.values().map(formation_core::params::AgentParams::control_rate).collect();
    let first = *rates.first().ok_or_else(|| DesignRejected("no members".into()))?;
    if let Some(r) = rates.iter().find(|r| (**r - first).abs() > 1e-9) {
        return Err(DesignRejected(format!("members at different control rates ({first} and {r} Hz)")));
    }
    formation_core::rate::stride_of(nominal, first).map(|_| first).ok_or_else(|| {
        DesignRejected(format!("control_rate {first} Hz is not the world's {nominal} Hz divided by a whole number"))
    })
}

impl Node {
    /// A `/formation/design` message: checked, the survivors' design computed here from the
    /// formation file for the announced lost agents and compared with the announced fingerprint,
    /// then taken by the core (docs/DESIGN.md "Reconfiguration"). A stop is logged: the agents
    /// stop themselves, the world goes on simulating.
    fn on_design(&mut self, m: &FormationDesign) {
        use formation_node::design_msg::{received, Received};
        let a = match received(m) {
            Err(e) => return log::warn!("world: /formation/design rejected: {e}"),
            Ok(Received::Stop { epoch, reason, .. }) => {
                return log::warn!("world: the team stops (epoch {epoch}): {reason}")
            }
            Ok(Received::Switch(a)) => a,
        };
        let epoch = self.core.reconfigurations.len() as u32;
        if a.epoch <= epoch {
            return log::warn!(
                "world: /formation/design rejected: stale epoch {} (the world runs epoch {epoch})",
                a.epoch
            );
        }
        if let Err(e) = a.check() {
            return log::warn!("world: /formation/design of epoch {} rejected: {e}", a.epoch);
        }
        let lost: std::collections::BTreeSet<AgentId> = a.lost.iter().copied().collect();
        // the spares in it (members now, or lost after they joined)
        let joined: std::collections::BTreeSet<AgentId> = self
            .st
            .file
            .formation
            .spares
            .iter()
            .map(|s| s.id)
            .filter(|k| a.params.contains_key(k) || lost.contains(k))
            .collect();
        let lost_edges_set: BTreeSet<formation_core::reconfig::Edge> = a.lost_edges.iter().copied().collect();
        let (r, rate_step) = match self.world_design(&a, &lost, &lost_edges_set, &joined) {
            Ok(x) => x,
            Err(e) => return log::warn!("world: /formation/design of epoch {} rejected: {e}", a.epoch),
        };
        let rate = r.design.control_rate;
        let newly: std::collections::BTreeSet<AgentId> = lost.difference(self.core.lost()).copied().collect();
        let stalled = formation_core::reconfig::dependents(&self.design, &newly);
        if rate_step {
            log::warn!(
                "world: epoch {}: control rate {} Hz -> {rate} Hz from tick {} (the same design; {})",
                a.epoch,
                self.design.control_rate,
                a.apply_tick,
                a.notes.join("; ")
            );
        } else {
            log::warn!(
            "world: epoch {}: agents {:?} and sensing edges {:?} lost; held still with their dependents {:?} until tick {}, then the design for {:?}",
            a.epoch,
            a.lost,
            a.lost_edges,
            stalled,
            a.apply_tick,
            r.design.ids
            );
        }
        self.core.reconfigure(&a.lost, &a.lost_edges, stalled, a.apply_tick, r.design.clone());
        self.design = r.design;
        self.design_file = r.file;
        self.team = (lost, lost_edges_set, joined);
    }

    /// The design the world computes for announcement `a` (the team it names): a rate step of
    /// the running design when only the control rate changes (issue 21), else the survivors'
    /// design at the announced rate; its fingerprint must be the announced one. Whether it is a
    /// rate step.
    fn world_design(
        &self,
        a: &formation_core::reconfig::Announcement,
        lost: &BTreeSet<AgentId>,
        lost_edges: &BTreeSet<formation_core::reconfig::Edge>,
        joined: &BTreeSet<AgentId>,
    ) -> Result<(formation_core::reconfig::Redesign, bool), DesignRejected> {
        let rate = announced_rate(a, 1.0 / self.core.h())?;
        let rate_step = (lost.clone(), lost_edges.clone(), joined.clone()) == self.team
            && (rate - self.design.control_rate).abs() > 1e-9;
        let no = |e: &dyn std::fmt::Display| DesignRejected(format!("no design here: {e}"));
        let r = if rate_step {
            formation_core::reconfig::rate_step(&self.design_file, lost, lost_edges, joined, rate)
                .map_err(|e| no(&e))?
        } else {
            formation_core::reconfig::redesign_team(&self.st.file, lost, lost_edges, joined)
                .map_err(|e| no(&e))?
                .at_rate(rate)
                .map_err(|e| no(&e))?
        };
        if r.fingerprint != a.fingerprint {
            return Err(DesignRejected(format!(
                "fingerprint {} is not the design for lost {:?}, lost edges {:?} ({})",
                a.fingerprint, a.lost, a.lost_edges, r.fingerprint
            )));
        }
        Ok((r, rate_step))
    }

    /// Handle events until `ready(core)`, the deadline, the end of the inputs or an interrupt.
    async fn wait(&mut self, deadline: tokio::time::Instant, ready: impl Fn(&WorldCore) -> bool) -> Woke {
        while !ready(&self.core) {
            tokio::select! {
                ev = self.rx.recv() => match ev {
                    Some(Input::Core(ev)) => self.core.apply(ev),
                    Some(Input::Design(m)) => self.on_design(&m),
                    None => return Woke::Closed,
                },
                _ = tokio::time::sleep_until(deadline) => return Woke::Deadline,
                _ = self.token.wait() => return Woke::Interrupted,
            }
        }
        Woke::Ready
    }

    /// Startup: every sensor topic has its subscriber, and the planner's latched maneuver is in.
    async fn startup(&mut self) -> Result<bool> {
        let deadline = tokio::time::Instant::now() + self.st.startup_timeout;
        loop {
            let missing = self.io.unmatched(&self.shell, self.core.world.leaders(), self.core.waiting());
            if missing.is_empty() {
                break;
            }
            if tokio::time::Instant::now() > deadline {
                bail!("startup timeout: no subscriber yet for {}", missing.join(", "));
            }
            let poll = tokio::time::Instant::now() + Duration::from_millis(100);
            if let Woke::Interrupted = self.wait(poll, |_| false).await {
                return Ok(false);
            }
        }
        match self.wait(deadline, WorldCore::has_maneuver).await {
            Woke::Ready => Ok(true),
            Woke::Deadline => bail!("startup timeout: no /formation/maneuver from the planner"),
            Woke::Closed => bail!("all subscriptions closed"),
            Woke::Interrupted => Ok(false),
        }
    }

    /// Lockstep: tick k waits for every agent's command for tick k (a timeout is reported).
    async fn lockstep(&mut self) -> bool {
        self.io.clock_preamble().await;
        let every = (self.st.rate as u64 * 5).max(1);
        let mut next_log = 0;
        for k in 0..=self.core.steps() {
            // a rate step (issue 21): only the control ticks of the running grid
            if !self.core.is_tick(k) {
                continue;
            }
            let frame = self.core.lockstep_begin(k, Instant::now());
            let t = frame.t;
            self.io.sensors(frame);
            let timeout = if k == 0 { self.st.startup_timeout } else { self.st.step_timeout };
            match self.wait(tokio::time::Instant::now() + timeout, |c| c.lockstep_ready(k)).await {
                Woke::Ready => {}
                Woke::Deadline => crate::shell::log_timeout(
                    k,
                    t,
                    timeout,
                    self.st.dead_after,
                    &self.core.lockstep_timeout(k, timeout.as_secs_f64()),
                ),
                Woke::Closed => return false,
                Woke::Interrupted => return true,
            }
            self.io.state(self.core.lockstep_end(k));
            // every 5 s: the first control tick at or after each multiple
            if k >= next_log {
                next_log = (k / every + 1) * every;
                log::info!(
                    "t = {:5.1} s  max error {:.3e}",
                    (k / every * every) as f64 * self.core.h(),
                    self.core.last_error()
                );
            }
        }
        false
    }

    /// Realtime: paced by the wall clock; late or missing commands are counted.
    async fn realtime(&mut self) -> bool {
        if self.settle().await {
            return true;
        }
        self.io.clock_preamble().await;
        if self.st.timing.is_ahead() && self.core.steps() > 0 {
            // tick 0 in lockstep: the commands of t_0 and t_1 are in before the clock runs
            let f = self.core.realtime_tick0(Instant::now());
            self.io.sensors(f);
            match self
                .wait(tokio::time::Instant::now() + self.st.startup_timeout, WorldCore::realtime_tick0_ready)
                .await
            {
                Woke::Deadline => {
                    log::warn!("realtime start: not every agent answered tick 0 within the startup timeout")
                }
                Woke::Interrupted => return true,
                Woke::Ready | Woke::Closed => {}
            }
        }
        let period = Duration::from_secs_f64(self.core.h() / self.st.substeps as f64 / self.st.rtf);
        let mut interval = tokio::time::interval(period);
        interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
        interval.reset();
        let mut j = 0u64;
        let every = (self.st.rate as u64 * 5).max(1);
        let mut next_log = 0;
        loop {
            tokio::select! {
                _ = interval.tick() => {
                    let out = self.core.realtime_substep(j, Instant::now());
                    j += 1;
                    self.io.state(out.state);
                    if let Some(k) = out.tick.filter(|&k| k >= next_log) {
                        next_log = (k / every + 1) * every;
                        log::info!("t = {:5.1} s  max error {:.3e}  missed {}", (k / every * every) as f64 * self.core.h(), self.core.last_error(), self.core.record.missed);
                    }
                    if out.done { return false; }
                    if let Some(f) = out.sensors { self.io.sensors(f); }
                }
                ev = self.rx.recv() => match ev {
                    Some(Input::Core(ev)) => self.core.apply(ev),
                    Some(Input::Design(m)) => self.on_design(&m),
                    None => return false,
                },
                _ = self.token.wait() => return true,
            }
        }
    }

    /// Realtime: discovery goes on after our own sensors matched (the agents' sweep pairs,
    /// parameter services, rosout): let it settle `startup_settle` s, and wait (up to the startup
    /// timeout) until every agent's /clock reader is matched. True when interrupted.
    async fn settle(&mut self) -> bool {
        let settled = tokio::time::Instant::now() + self.st.startup_settle;
        let give_up = tokio::time::Instant::now() + self.st.startup_timeout;
        let agents = self.core.world.ids().len();
        log::info!("world: realtime: letting discovery settle for {:.1} s (startup_settle), and waiting for {agents} /clock readers", self.st.startup_settle.as_secs_f64());
        loop {
            let now = tokio::time::Instant::now();
            let clocks = self.shell.subscription_count(&self.io.clock);
            if now >= settled && clocks >= agents {
                return false;
            }
            if now >= give_up {
                log::warn!("world: realtime: only {clocks} /clock readers matched for {agents} agents after the startup timeout; starting anyway");
                return false;
            }
            match self.wait(now + Duration::from_millis(50), |_| false).await {
                Woke::Interrupted => return true,
                Woke::Closed => return false,
                _ => {}
            }
        }
    }

    async fn finish(mut self, started: Instant, interrupted: bool) -> Result<()> {
        let stats = self.rx.stats();
        let inbox =
            InboxCounts { dropped: stats.dropped(), rejected: stats.rejected(), read_errors: stats.read_errors() };
        crate::shell::write_outputs(&mut self.core, &self.st, inbox, started.elapsed().as_secs_f64(), interrupted)?;
        formation_node::usage::log_usage("world", started.elapsed().as_secs_f64());
        self.rx.stop().await;
        drop(self.io);
        self.shell.shutdown().await?;
        Ok(())
    }
}

pub async fn run(mut shell: NodeShell) -> Result<()> {
    let st = Settings::new(shell.params().typed::<WorldParams>("world_node")?)?;
    let core = setup(&st)?;
    let gps_too: Vec<AgentId> = if st.follow_design {
        st.file.formation.agents.iter().filter(|a| a.gps && !core.world.is_leader(a.id)).map(|a| a.id).collect()
    } else {
        Vec::new()
    };
    let io = Io::new(&mut shell, &core, &gps_too)?;
    // every input through one bounded inbox (drops and rejections counted)
    let mut rx: Inbox<Input> = Inbox::new(formation_node::reader::DEFAULT_CAPACITY);
    for (&id, p) in core.world.ids().iter().zip(core.world.platforms()) {
        let kind = p.kind;
        if kind == PlatformKind::SingleIntegrator {
            let topic = format!("/agent_{id}/cmd_vel_stamped");
            let sub = shell.subscription::<TwistStamped>(&topic, qos::control_reader(st.loop_qos))?;
            rx.forward(sub, &topic, move |m: TwistStamped| command_event(id, &m).map(Input::Core));
        } else {
            let topic = format!("/agent_{id}/platform_cmd");
            let sub = shell.subscription::<PlatformCommand>(&topic, qos::control_reader(st.loop_qos))?;
            rx.forward(sub, &topic, move |m: PlatformCommand| {
                crate::bases::platform_command_event(id, kind, &m).map(Input::Core)
            });
        }
    }
    rx.forward(
        shell.subscription::<ManeuverState>("/formation/maneuver", qos::latched())?,
        "/formation/maneuver",
        |m| maneuver_event(&m).map(Input::Core),
    );
    if st.follow_design {
        rx.forward(
            shell.subscription::<FormationDesign>("/formation/design", qos::latched())?,
            "/formation/design",
            |m: FormationDesign| Verdict::Forward(Input::Design(Box::new(m))),
        );
        log::info!("world: follows /formation/design");
    }
    rx.close();
    let token = shell.shutdown_token();
    let started = Instant::now();
    let mut design_file = st.file.clone();
    design_file.formation.control_rate = st.rate;
    // the design at the rate the world runs (run_example.sh --rate may differ from the file's)
    let design = formation_core::Design::new(&design_file)?;
    let path = design.sweep_critical_path();
    log::info!(
        "world: sweep critical path {path} (timing {}: the sweep of a step has {} period(s))",
        st.timing,
        st.timing.lookahead().max(1)
    );
    let mut node = Node { shell, st, core, io, rx, token, design, design_file, team: Default::default() };
    node.core.sweep_path = Some(path);
    if !node.startup().await? {
        log::info!("interrupted during startup");
        return node.finish(started, true).await;
    }
    log::info!("world: all sensors matched after {:.2} s; starting", started.elapsed().as_secs_f64());
    node.core.start();
    let interrupted = match node.st.mode {
        Mode::Lockstep => node.lockstep().await,
        Mode::Realtime => node.realtime().await,
    };
    node.finish(started, interrupted).await
}
