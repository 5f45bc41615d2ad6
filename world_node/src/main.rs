//! `world_node`: the simulated world as a ROS 2 node.
//!
//! Publishes `/clock`, each follower's relative measurements of exactly the agents it senses,
//! each leader's GPS, and `/formation/state`; integrates every agent's `cmd_vel_stamped`.
//! Modes: `lockstep` (deterministic: tick k waits for every agent's command for tick k) and
//! `realtime` (paced by the wall clock; late or missing commands are counted).
//!
//! Parameters: formation_file (required), scenario_file, mode (lockstep|realtime), rate,
//! duration, seed, real_time_factor, physics_substeps, step_timeout, startup_timeout,
//! startup_settle (realtime: seconds of discovery before tick 0, default 2),
//! out_dir, window_start, window_end, state_rate, timing (reactive|predictive), noise_pos (m),
//! noise_yaw (rad), noise_seed, loop_qos (reliable|best_effort: the cmd_vel_stamped readers).
//!
//! Timing: every `cmd_vel_stamped` is applied at its stamp — at once if the stamp has been
//! reached, else held back until the world's time reaches it (the previous command is held
//! meanwhile). `timing` sets what the world waits for and counts as a miss: `reactive`, the
//! command answering t_k (stamped t_k) by t_{k+1}; `predictive`, the command stamped t_{k+1}
//! by t_{k+1} (lockstep: before integrating from t_k). In realtime with `predictive`, tick 0 is
//! run in lockstep (the world waits for the commands of t_0 and t_1 before pacing starts).
//! Noise: zero-mean Gaussian, standard deviation noise_pos on x, y and noise_yaw on φ of every
//! relative measurement (not the GPS), from a generator seeded with noise_seed.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context as _, Result};
use formation_core::config::{AgentId, FormationFile, InitialSpec};
use formation_core::design::Design;
use formation_core::initial::initial_states;
use formation_core::maneuver::ManeuverTrajectory;
use formation_msgs::builtin_interfaces::Time;
use formation_msgs::geometry_msgs::TwistStamped;
use formation_msgs::msg::{AgentPose, AgentState, FormationState, ManeuverState, RelativeState, RelativeStates};
use formation_msgs::rosgraph_msgs::Clock;
use formation_node::convert::{
    array_of, pose2d_of as pose, twist_of as twist, vector_of_twist, world_header as header,
};
use formation_node::reader::{Inbox, Verdict};
use formation_node::{qos, NodeShell};
use formation_node::{Publisher, Timing};
use nalgebra::Vector3;
use world_node::{LatencyStats, Maneuver, World};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    Lockstep,
    Realtime,
}

struct Settings {
    file: FormationFile,
    mode: Mode,
    rate: f64,
    duration: f64,
    rtf: f64,
    substeps: u32,
    step_timeout: Duration,
    startup_timeout: Duration,
    /// realtime: how long the world lets discovery settle after every sensor matched, before tick 0
    startup_settle: Duration,
    out_dir: Option<PathBuf>,
    window: (f64, f64),
    state_every: u64,
    seed: Option<u64>,
    /// the followers' law, for the summary (the agents take it from their own parameters)
    law: String,
    timing: Timing,
    loop_qos: qos::LoopQos,
    noise_pos: f64,
    noise_yaw: f64,
    /// the imperfect world (world_node::imperfect): noise, loss, latency, saturation
    imperfect: world_node::imperfect::Imperfections,
    /// lockstep: total wait for one agent before it is declared dead (world_node::liveness)
    dead_after: f64,
}

fn settings(shell: &NodeShell) -> Result<Settings> {
    let p = shell.params();
    let formation_file =
        p.get_string("formation_file").context("parameter formation_file (path of the formation YAML) is required")?;
    let scenario_file = p.get_string_or("scenario_file", String::new())?;
    let mut file = FormationFile::load_with_scenario(
        std::path::Path::new(&formation_file),
        (!scenario_file.is_empty()).then(|| std::path::Path::new(scenario_file.as_str())),
    )?;
    let seed = p.get_i64_or("seed", -1)?;
    let seed = (seed >= 0).then_some(seed as u64);
    if let (Some(seed), Some(sc)) = (seed, file.scenario.as_mut()) {
        if let InitialSpec::Random(r) = &mut sc.initial {
            r.seed = seed;
        }
    }
    let mode = match p.get_string_or("mode", "lockstep".into())?.as_str() {
        "lockstep" => Mode::Lockstep,
        "realtime" => Mode::Realtime,
        other => bail!("parameter mode: `{other}` is not lockstep or realtime"),
    };
    let rate = p.get_f64_or("rate", file.formation.control_rate)?;
    if !(rate.is_finite() && rate > 0.0) {
        bail!("parameter rate: {rate} must be a positive number of Hz");
    }
    let scenario_duration = file
        .scenario
        .as_ref()
        .map(|s| s.duration.unwrap_or_else(|| s.table.last().map(|r| r[0].0).unwrap_or(0.0)))
        .unwrap_or(10.0);
    let duration = p.get_f64_or("duration", scenario_duration)?;
    let rtf = p.get_f64_or("real_time_factor", 1.0)?;
    if !(rtf.is_finite() && rtf > 0.0) {
        bail!("parameter real_time_factor: {rtf} must be positive");
    }
    let substeps = p.get_i64_or("physics_substeps", 4)?.max(1) as u32;
    let step_timeout = Duration::from_secs_f64(p.get_f64_or("step_timeout", 2.0)?.max(0.001));
    let startup_timeout = Duration::from_secs_f64(p.get_f64_or("startup_timeout", 60.0)?.max(0.001));
    let settle = p.get_f64_or("startup_settle", 2.0)?;
    if !(settle.is_finite() && settle >= 0.0) {
        bail!("parameter startup_settle: {settle} must be a number of seconds >= 0");
    }
    let startup_settle = Duration::from_secs_f64(settle);
    let out_dir = p.get_string_or("out_dir", String::new())?;
    let window = (p.get_f64_or("window_start", 40.0)?, p.get_f64_or("window_end", 45.0)?);
    let state_rate = p.get_f64_or("state_rate", 10.0)?;
    let state_every = ((rate / state_rate.max(1e-3)).round() as u64).max(1);
    let law = p.get_string_or("law", file.formation.law.to_string())?;
    if law != "tracking" && law != "gain" {
        bail!("parameter law: `{law}` is not tracking or gain");
    }
    let timing: Timing = p.get_string_or("timing", "reactive".into())?.parse().map_err(anyhow::Error::msg)?;
    let loop_qos: qos::LoopQos = p.get_string_or("loop_qos", "reliable".into())?.parse().map_err(anyhow::Error::msg)?;
    let noise_pos = p.get_f64_or("noise_pos", 0.0)?;
    let noise_yaw = p.get_f64_or("noise_yaw", 0.0)?;
    for (name, v) in [("noise_pos", noise_pos), ("noise_yaw", noise_yaw)] {
        if !(v.is_finite() && v >= 0.0) {
            bail!("parameter {name}: {v} must be a finite standard deviation >= 0");
        }
    }
    let noise_seed = p.get_i64_or("noise_seed", 1)?.max(0) as u64;
    let imperfect = world_node::imperfect::Imperfections {
        noise_position: noise_pos,
        noise_yaw,
        loss: p.get_f64_or("loss", 0.0)?,
        latency: p.get_f64_or("latency", 0.0)?,
        max_speed: p.get_f64_or("max_speed", f64::INFINITY)?,
        max_turn_rate: p.get_f64_or("max_turn_rate", f64::INFINITY)?,
        seed: noise_seed,
    };
    imperfect.validate()?;
    let dead_after = p.get_f64_or("dead_agent_timeout", 10.0)?;
    if !(dead_after.is_finite() && dead_after > 0.0) {
        bail!("parameter dead_agent_timeout: {dead_after} must be a positive number of seconds");
    }
    Ok(Settings {
        imperfect,
        dead_after,
        timing,
        loop_qos,
        noise_pos,
        noise_yaw,
        law,
        file,
        mode,
        rate,
        duration,
        rtf,
        substeps,
        step_timeout,
        startup_timeout,
        startup_settle,
        out_dir: (!out_dir.is_empty()).then(|| PathBuf::from(out_dir)),
        window,
        state_every,
        seed,
    })
}

/// What the subscription tasks forward.
enum Event {
    Command { id: AgentId, stamp: f64, velocity: Vector3<f64>, received: Instant },
    Maneuver(Maneuver),
}

/// A `cmd_vel_stamped` of agent `id`, checked (finite twist, valid stamp).
fn command_event(id: AgentId, m: &TwistStamped) -> Verdict<Event> {
    let velocity = vector_of_twist(&m.twist);
    if let Err(why) = formation_node::wire::finite(&format!("/agent_{id}/cmd_vel_stamped twist"), velocity.as_slice()) {
        return Verdict::Reject(why);
    }
    match formation_node::wire::stamp(
        &format!("/agent_{id}/cmd_vel_stamped header.stamp"),
        m.header.stamp.to_secs_f64(),
        None,
    ) {
        Ok(stamp) => Verdict::Forward(Event::Command { id, stamp, velocity, received: Instant::now() }),
        Err(why) => Verdict::Reject(why),
    }
}

/// A `/formation/maneuver` sample, checked (finite, valid stamp; "not in the future" is checked
/// against the world's time when it is applied).
fn maneuver_event(m: &ManeuverState) -> Verdict<Event> {
    let s = formation_node::convert::maneuver_of_msg(m);
    if !s.is_finite() {
        return Verdict::Reject(format!("/formation/maneuver: non-finite value in {s:?}"));
    }
    match formation_node::wire::stamp("/formation/maneuver header.stamp", s.stamp, None) {
        Ok(_) => Verdict::Forward(Event::Maneuver(s)),
        Err(why) => Verdict::Reject(why),
    }
}

struct Io {
    markers: Publisher<formation_msgs::visualization_msgs::MarkerArray>,
    edges: Vec<(AgentId, AgentId)>,
    clock: Publisher<Clock>,
    state: Publisher<FormationState>,
    gps: BTreeMap<AgentId, Publisher<AgentPose>>,
    /// per follower: its `relative` topic (both neighbours' measurements of a tick in one message)
    relative: BTreeMap<AgentId, Publisher<RelativeStates>>,
}

/// How many recent steps' sensor times the world keeps (for sense → act latency).
const SENT_RING: usize = 1024;

/// Bookkeeping of a run, reported in summary.json.
#[derive(Default)]
struct Record {
    /// the summary.json figures, sample by sample in constant memory; the poses go straight to
    /// `trajectory.csv`
    summary: formation_core::summary::SummaryBuilder,
    csv: Option<world_node::TrajectoryCsv>,
    missed: u64,
    missed_by_agent: BTreeMap<AgentId, u64>,
    /// agent-ticks missed in each second of simulated time (where in the run the misses are)
    missed_per_second: Vec<u64>,
    late: u64,
    step_timeouts: u64,
    maneuver_missing: u64,
    rejected: u64,
    latency: LatencyStats,
}

struct Sim {
    world: World,
    /// planner samples, ordered by stamp (the planner publishes one tick ahead)
    maneuvers: std::collections::VecDeque<Maneuver>,
    h: f64,
    timing: Timing,
    /// time of the current tick t_k (world.t runs through the substeps)
    tick_t: f64,
    /// commands received before their stamp, per agent: (stamp, velocity), ordered by stamp
    ahead: BTreeMap<AgentId, std::collections::VecDeque<(f64, Vector3<f64>)>>,
    record: Record,
    /// wall instant at which each step's sensor data went out
    /// when the sensors of step k went out: a ring of the recent steps (k mod SENT_RING)
    sent_at: Vec<Option<(u64, Instant)>>,
    sensors: world_node::imperfect::Sensors,
    /// added sense → act latency (s)
    latency: f64,
    liveness: world_node::liveness::Liveness,
    /// the newest stamp each agent sent (latency: commands are held back longer than their stamp)
    sent: BTreeMap<AgentId, f64>,
    /// the world has started ticking (before: a planner sample of any stamp is accepted)
    running: bool,
}

/// Tolerance when matching stamps.
const EPS: f64 = 1e-6;

impl Sim {
    fn apply(&mut self, ev: Event) {
        match ev {
            Event::Command { id, stamp, velocity, received } => {
                let velocity = self.sensors.model.saturate(&velocity);
                if !velocity.iter().all(|x| x.is_finite()) {
                    self.record.rejected += 1;
                    log::warn!("rejected a non-finite command from agent {id}: {:?}", velocity.as_slice());
                    return;
                }
                let horizon = self.tick_t + self.timing.lookahead() as f64 * self.h;
                if !stamp.is_finite() || stamp > horizon + EPS {
                    self.record.rejected += 1;
                    log::warn!("rejected a command from agent {id} stamped {stamp} s, after t = {horizon:.3} s (the current tick {:.3} s + the lookahead)", self.tick_t);
                    return;
                }
                let sent = self.sent.entry(id).or_insert(f64::NEG_INFINITY);
                *sent = sent.max(stamp);
                if self.liveness.is_dead(id) && stamp + EPS >= self.tick_t {
                    if let Some(world_node::liveness::Change::Alive { id }) = self.liveness.answered(id) {
                        log::warn!("agent {id} answers again (t = {:.3} s): waited for again", self.tick_t);
                    }
                }
                // the added latency: the command acts `latency` s after its stamp
                let stamp = stamp + self.latency;
                // never go back to an older command
                if self.world.command_stamp(id).is_some_and(|s| s > stamp + 1e-9) {
                    self.record.late += 1;
                    return;
                }
                if self.world.index_of(id).is_none() {
                    self.record.rejected += 1;
                    log::warn!("rejected command: command from unknown agent {id}");
                    return;
                }
                if stamp <= self.world.t + EPS {
                    if let Err(e) = self.world.set_command(id, stamp, velocity) {
                        self.record.rejected += 1;
                        log::warn!("rejected command: {e}");
                        return;
                    }
                } else {
                    let q = self.ahead.entry(id).or_default();
                    let at = q.iter().rposition(|(s, _)| *s <= stamp).map_or(0, |i| i + 1);
                    if at > 0 && (q[at - 1].0 - stamp).abs() < 1e-9 {
                        q[at - 1].1 = velocity;
                    } else {
                        q.insert(at, (stamp, velocity));
                    }
                }
                // sense → act: from the sensor data the command was computed from
                let step = (stamp / self.h).round() - self.timing.lookahead() as f64;
                if step >= 0.0 {
                    if let Some(Some((k, sent))) = self.sent_at.get(step as usize % SENT_RING) {
                        if *k == step as u64 {
                            self.record.latency.push(received.duration_since(*sent).as_secs_f64() * 1e3);
                        }
                    }
                }
            }
            Event::Maneuver(m) => {
                let horizon = self.tick_t + self.timing.lookahead() as f64 * self.h + formation_node::wire::MAX_AHEAD_S;
                if self.running && m.stamp > horizon {
                    self.record.rejected += 1;
                    let n = self.record.rejected;
                    if n <= 10 || n % 100 == 0 {
                        log::warn!(
                            "rejected a maneuver sample stamped {:.3} s: in the future (world time {:.3} s)",
                            m.stamp,
                            self.tick_t
                        );
                    }
                    return;
                }
                if m.is_finite() {
                    let q = &mut self.maneuvers;
                    let at = q.iter().rposition(|o| o.stamp <= m.stamp).map_or(0, |i| i + 1);
                    if at > 0 && (q[at - 1].stamp - m.stamp).abs() < 1e-9 {
                        q[at - 1] = m;
                    } else {
                        q.insert(at, m);
                    }
                    while q.len() > 64 {
                        q.pop_front();
                    }
                } else {
                    self.record.rejected += 1;
                    log::warn!("rejected a non-finite maneuver sample");
                }
            }
        }
    }

    /// Apply the commands held back whose stamp the world's time has reached.
    fn promote(&mut self) {
        let now = self.world.t + EPS;
        for (&id, q) in self.ahead.iter_mut() {
            let mut due = None;
            while let Some(&(s, v)) = q.front() {
                if s > now {
                    break;
                }
                q.pop_front();
                due = Some((s, v));
            }
            if let Some((s, v)) = due {
                let _ = self.world.set_command(id, s, v);
            }
        }
    }

    /// Integrate over `dt`, applying held-back commands at their stamps inside the interval
    /// (exact dead time with `latency`, which need not be a multiple of the tick).
    fn integrate_promoting(&mut self, dt: f64) {
        let end = self.world.t + dt;
        loop {
            self.promote();
            let next = self
                .ahead
                .values()
                .filter_map(|q| q.front().map(|(s, _)| *s))
                .filter(|&s| s > self.world.t + EPS && s < end - EPS)
                .fold(f64::INFINITY, f64::min);
            if next.is_finite() {
                let piece = next - self.world.t;
                self.world.integrate(piece);
                self.world.t = next;
            } else {
                let piece = end - self.world.t;
                if piece > 0.0 {
                    self.world.integrate(piece);
                }
                self.world.t = end;
                break;
            }
        }
    }

    /// Planner samples stamped far after the world's time belong to an old session (a world
    /// restarted while the planner kept its clock): dropped once the world runs.
    fn drop_future_maneuvers(&mut self) {
        let horizon = self.tick_t + self.timing.lookahead() as f64 * self.h + formation_node::wire::MAX_AHEAD_S;
        while self.maneuvers.len() > 1 && self.maneuvers.back().is_some_and(|m| m.stamp > horizon) {
            self.maneuvers.pop_back();
        }
    }

    /// The newest stamp of a command of agent `id`, held or waiting.
    fn newest_command(&self, id: AgentId) -> Option<f64> {
        let held = self.world.command_stamp(id);
        let ahead = self.ahead.get(&id).and_then(|q| q.back()).map(|(s, _)| *s);
        match (held, ahead) {
            (Some(a), Some(b)) => Some(a.max(b)),
            (a, b) => a.or(b),
        }
    }

    /// The planner's sample for time `t`: the newest not after it.
    fn maneuver_at(&self, t: f64) -> Option<Maneuver> {
        self.maneuvers.iter().rev().find(|m| m.stamp <= t + EPS).or(self.maneuvers.front()).copied()
    }

    fn publish_sensors(&mut self, io: &Io, step: u64) {
        let t = self.world.t;
        let _ = io.clock.publish(Clock { clock: Time::from_secs_f64(t) });
        let gps = self.sensors.gps(self.world.gps());
        for g in gps {
            if let Some(p) = io.gps.get(&g.agent) {
                let _ = p.publish(AgentPose { header: header(t), agent_id: g.agent, step, pose: pose(&g.pose) });
            }
        }
        let mut rel: BTreeMap<AgentId, Vec<RelativeState>> = BTreeMap::new();
        for r in self.sensors.relatives(self.world.relatives()) {
            rel.entry(r.observer).or_default().push(RelativeState {
                header: header(t),
                observer_id: r.observer,
                target_id: r.target,
                step,
                pose: pose(&r.pose),
                twist: twist(&r.velocity),
            });
        }
        for (k, p) in &io.relative {
            // both lost: nothing to send this tick
            if let Some(states) = rel.remove(k) {
                let _ = p.publish(RelativeStates { header: header(t), observer_id: *k, states });
            }
        }
        if self.sent_at.len() < SENT_RING {
            self.sent_at.resize(SENT_RING, None);
        }
        self.sent_at[step as usize % SENT_RING] = Some((step, Instant::now()));
    }

    /// Record tick `step` (state at t_k against g*(t_k)) and maybe publish FormationState.
    fn record(&mut self, io: &Io, step: u64, publish_state: bool) {
        let t = self.world.t;
        let (s, tau) = match self.maneuver_at(t) {
            Some(m) => {
                let m = m.at(t);
                (m.s, m.tau)
            }
            None => {
                self.record.maneuver_missing += 1;
                return;
            }
        };
        let rows = self.world.rows(&s, &tau);
        let targets: Vec<Vector3<f64>> = rows.iter().map(|r| r.target).collect();
        let max_err = rows.iter().map(|r| r.error).fold(0.0, f64::max);
        self.record.summary.push(t, max_err);
        if let Some(csv) = self.record.csv.as_mut() {
            csv.row(t, &self.world.recorded_states(&targets), &targets);
        }
        if publish_state {
            let agents = rows
                .iter()
                .map(|r| AgentState {
                    id: r.id,
                    is_leader: r.is_leader,
                    pose: pose(&r.pose),
                    target: pose(&r.target),
                    command: array_of(&r.command),
                    error: r.error,
                })
                .collect();
            let _ = io.markers.publish(world_node::markers::formation_markers(&header(t), &rows, &io.edges));
            let _ = io.state.publish(FormationState {
                header: header(t),
                step,
                s: array_of(&s),
                tau: array_of(&tau),
                agents,
                max_error: max_err,
                missed_commands: self.record.missed,
            });
        }
    }

    /// Lockstep: may the world integrate from tick `t`? Reactive: every agent's command for t is
    /// held. Predictive: also the command for t + h is in (unless `last`).
    fn all_answered(&self, t: f64, last: bool) -> bool {
        self.world.ids().iter().filter(|&&id| !self.liveness.is_dead(id)).all(|&id| {
            if self.latency > 0.0 {
                let want = if last { t } else { t + self.timing.lookahead() as f64 * self.h };
                return self.sent.get(&id).is_some_and(|&s| s + EPS >= want);
            }
            let now = self.world.command_stamp(id).is_some_and(|s| s + EPS >= t);
            let ahead = self.timing.lookahead() as f64 * self.h;
            let next = last || ahead == 0.0 || self.newest_command(id).is_some_and(|s| s + EPS >= t + ahead);
            now && next
        })
    }

    fn maneuver_ready(&self, t: f64) -> bool {
        self.maneuvers.back().is_some_and(|m| m.stamp + EPS >= t)
    }
}

/// Wait until every sensor topic has its subscriber (the agent behind it is up).
async fn wait_matched(shell: &NodeShell, io: &Io, deadline: Instant) -> Result<()> {
    loop {
        let mut missing = Vec::new();
        for (&id, p) in &io.gps {
            if shell.subscription_count(p) == 0 {
                missing.push(format!("leader {id} (gps)"));
            }
        }
        for (k, p) in &io.relative {
            if shell.subscription_count(p) == 0 {
                missing.push(format!("follower {k} (relative)"));
            }
        }
        if missing.is_empty() {
            return Ok(());
        }
        if Instant::now() > deadline {
            bail!("startup timeout: no subscriber yet for {}", missing.join(", "));
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn run(mut shell: NodeShell) -> Result<()> {
    let st = settings(&shell)?;
    let design = Design::new(&st.file)?;
    let scenario =
        st.file.scenario.clone().context("the formation file has no scenario (needed for the initial states)")?;
    let maneuver = ManeuverTrajectory::from_scenario(&scenario)?;
    let initial = initial_states(&design, &scenario, &maneuver);
    let sensing: BTreeMap<AgentId, [AgentId; 2]> =
        st.file.formation.sensing.iter().map(|(&k, v)| (k, [v[0], v[1]])).collect();
    let world = World::new(&design, sensing.clone(), initial).with_yaw(
        world_node::yaw_measurement(&shell.params().get_string_or("yaw_measurement", "wrapped".into())?)
            .map_err(anyhow::Error::msg)?,
    );
    let h = 1.0 / st.rate;
    let steps = (st.duration * st.rate).round() as u64;

    let io = Io {
        markers: shell
            .publisher::<formation_msgs::visualization_msgs::MarkerArray>("/formation/markers", qos::commands())?,
        edges: sensing.iter().flat_map(|(&k, s)| s.iter().map(move |&i| (i, k))).collect(),
        clock: shell.publisher::<Clock>("/clock", qos::clock())?,
        state: shell.publisher::<FormationState>("/formation/state", qos::commands())?,
        gps: design
            .leaders
            .iter()
            .map(|&l| Ok((l, shell.publisher::<AgentPose>(&format!("/agent_{l}/gps"), qos::control())?)))
            .collect::<Result<_>>()?,
        relative: sensing
            .keys()
            .map(|&k| Ok((k, shell.publisher::<RelativeStates>(&format!("/agent_{k}/relative"), qos::control())?)))
            .collect::<Result<_>>()?,
    };
    // every input through one bounded inbox (drops and rejections counted)
    let mut rx: Inbox<Event> = Inbox::new(formation_node::reader::DEFAULT_CAPACITY);
    for &id in &design.ids {
        let sub = shell
            .subscription::<TwistStamped>(&format!("/agent_{id}/cmd_vel_stamped"), qos::control_reader(st.loop_qos))?;
        rx.forward(sub, &format!("/agent_{id}/cmd_vel_stamped"), move |m: TwistStamped| command_event(id, &m));
    }
    rx.forward(
        shell.subscription::<ManeuverState>("/formation/maneuver", qos::latched())?,
        "/formation/maneuver",
        |m: ManeuverState| maneuver_event(&m),
    );
    rx.close();
    let token = shell.shutdown_token();

    log::info!(
        "world: {} agents, {:?} mode at {} Hz for {} s ({} steps), law {}, seed {:?}",
        design.ids.len(),
        st.mode,
        st.rate,
        st.duration,
        steps,
        st.law,
        st.seed
    );
    let started = Instant::now();
    let mut sim = Sim {
        world,
        maneuvers: Default::default(),
        h,
        timing: st.timing,
        tick_t: 0.0,
        ahead: BTreeMap::new(),
        record: Record {
            csv: trajectory_csv(&st, &design)?,
            summary: formation_core::summary::SummaryBuilder::new(st.window),
            ..Record::default()
        },
        sent_at: Vec::new(),
        sensors: world_node::imperfect::Sensors::new(st.imperfect, st.mode == Mode::Lockstep),
        latency: st.imperfect.latency,
        liveness: world_node::liveness::Liveness::new(st.dead_after),
        sent: BTreeMap::new(),
        running: false,
    };
    if !st.imperfect.is_perfect() {
        log::info!("world: imperfect: {}", st.imperfect.to_json());
    }

    // Startup: every sensor topic has its subscriber, and the planner's latched maneuver is in.
    let startup_deadline = Instant::now() + st.startup_timeout;
    tokio::select! {
        r = wait_matched(&shell, &io, startup_deadline) => r?,
        _ = token.wait() => { log::info!("interrupted during startup"); return finish(shell, rx, io, sim, &st, started, true).await; }
    }
    while sim.maneuvers.is_empty() {
        let left = startup_deadline.saturating_duration_since(Instant::now());
        tokio::select! {
            ev = rx.recv() => match ev { Some(ev) => sim.apply(ev), None => bail!("all subscriptions closed") },
            _ = tokio::time::sleep(left) => bail!("startup timeout: no /formation/maneuver from the planner"),
            _ = token.wait() => return finish(shell, rx, io, sim, &st, started, true).await,
        }
    }
    log::info!("world: all sensors matched after {:.2} s; starting", started.elapsed().as_secs_f64());
    sim.running = true;

    let mut interrupted = false;
    match st.mode {
        Mode::Lockstep => {
            clock_preamble(&io).await;
            'steps: for k in 0..=steps {
                sim.world.t = k as f64 * h;
                sim.tick_t = sim.world.t;
                sim.promote();
                sim.drop_future_maneuvers();
                let t = sim.world.t;
                sim.publish_sensors(&io, k);
                let timeout = if k == 0 { st.startup_timeout } else { st.step_timeout };
                let deadline = tokio::time::Instant::now() + timeout;
                let lookahead = if k < steps { sim.timing.lookahead() as f64 * h } else { 0.0 };
                while !(sim.all_answered(t, k == steps) && sim.maneuver_ready(t)) {
                    tokio::select! {
                        ev = rx.recv() => match ev { Some(ev) => sim.apply(ev), None => break 'steps },
                        _ = tokio::time::sleep_until(deadline) => {
                            sim.record.step_timeouts += 1;
                            let missing: Vec<AgentId> = sim.world.ids().iter().copied()
                                .filter(|&id| !sim.newest_command(id).is_some_and(|s| s + EPS >= t + lookahead)).collect();
                            for &id in &missing { *sim.record.missed_by_agent.entry(id).or_default() += 1; }
                            sim.record.missed += missing.len() as u64;
                            for &id in &missing {
                                if let Some(world_node::liveness::Change::Dead { id, waited }) = sim.liveness.waited_for(id, timeout.as_secs_f64(), t) {
                                    log::warn!("agent {id} declared dead at t = {t:.3} s after {waited:.1} s of waiting in total (dead_agent_timeout {} s): no longer waited for, its last command held", st.dead_after);
                                }
                            }
                            log::warn!("step {k} (t = {t:.3} s): timeout after {:.1} s waiting for agents {missing:?}{}",
                                timeout.as_secs_f64(), if sim.maneuver_ready(t) { "" } else { " and the planner" });
                            break;
                        }
                        _ = token.wait() => { interrupted = true; break 'steps; }
                    }
                }
                sim.record(&io, k, k % st.state_every == 0);
                if k % (st.rate as u64 * 5).max(1) == 0 {
                    log::info!("t = {t:5.1} s  max error {:.3e}", sim.record.summary.last_error().unwrap_or(f64::NAN));
                }
                if k < steps {
                    if sim.latency > 0.0 {
                        sim.integrate_promoting(h)
                    } else {
                        sim.world.integrate(h)
                    }
                }
            }
        }
        Mode::Realtime => {
            let dt = h / st.substeps as f64;
            let period = Duration::from_secs_f64(dt / st.rtf);
            let mut interval = tokio::time::interval(period);
            interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
            let total = steps * st.substeps as u64;
            let mut j: u64 = 0;
            sim.world.t = 0.0;
            sim.tick_t = 0.0;
            let mut started_tick0 = false;
            // Discovery goes on after our own sensors matched: the agents' sweep pairs, parameter
            // services, rosout, ros_discovery_info (hundreds of SEDP samples between a dozen
            // participants). Measured (issue 7): most realtime misses fell in the first 5 s. Let it
            // settle, handling events, before the clock starts.
            // Then every agent's /clock subscription must be matched too (a follower holds its
            // inputs until its first /clock: a /clock matched late stalls it, and in reactive
            // timing the transient that follows can leave the wrapped-yaw loop in another
            // equilibrium). Waited for up to the startup timeout, then only a warning: nodes
            // without use_sim_time have no /clock reader.
            {
                let settled = tokio::time::Instant::now() + st.startup_settle;
                let give_up = tokio::time::Instant::now() + st.startup_timeout;
                let agents = sim.world.ids().len();
                if !st.startup_settle.is_zero() {
                    log::info!("world: realtime: letting discovery settle for {:.1} s (startup_settle), and waiting for {agents} /clock readers", st.startup_settle.as_secs_f64());
                }
                let mut poll = tokio::time::interval(Duration::from_millis(50));
                loop {
                    let now = tokio::time::Instant::now();
                    let clocks = shell.subscription_count(&io.clock);
                    if now >= settled && clocks >= agents {
                        break;
                    }
                    if now >= give_up {
                        log::warn!("world: realtime: only {clocks} /clock readers matched for {agents} agents after the startup timeout; starting anyway");
                        break;
                    }
                    tokio::select! {
                        ev = rx.recv() => match ev { Some(ev) => sim.apply(ev), None => break },
                        _ = poll.tick() => {}
                        _ = token.wait() => { interrupted = true; break; }
                    }
                }
            }
            clock_preamble(&io).await;
            // the pacing starts now: not a burst of the ticks "missed" while settling
            interval.reset();
            if st.timing.is_ahead() && steps > 0 {
                // tick 0 in lockstep: the commands of t_0 (reactive, from the first measurements)
                // and of t_1 (the first prediction) are in before the clock starts running
                sim.publish_sensors(&io, 0);
                started_tick0 = true;
                let deadline = tokio::time::Instant::now() + st.startup_timeout;
                while !(sim.all_answered(0.0, false) && sim.maneuver_ready(0.0)) {
                    tokio::select! {
                        ev = rx.recv() => match ev { Some(ev) => sim.apply(ev), None => break },
                        _ = tokio::time::sleep_until(deadline) => { log::warn!("realtime start: not every agent answered tick 0 within the startup timeout"); break; }
                        _ = token.wait() => { interrupted = true; break; }
                    }
                }
                interval.reset();
            }
            'rt: loop {
                if interrupted {
                    break 'rt;
                }
                tokio::select! {
                    _ = interval.tick() => {
                        if j % st.substeps as u64 == 0 {
                            let k = j / st.substeps as u64;
                            let t = k as f64 * h;
                            sim.world.t = t;
                            sim.tick_t = t;
                            sim.promote();
                            sim.drop_future_maneuvers();
                            // deadline: reactive, each agent's command for the previous tick must
                            // be in by now; predictive, the command for this tick
                            if k > 0 {
                                let due = if st.timing.is_ahead() { t } else { t - h };
                                for &id in sim.world.ids().to_vec().iter() {
                                    if !sim.world.command_stamp(id).is_some_and(|s| s + EPS >= due) {
                                        sim.record.missed += 1;
                                        *sim.record.missed_by_agent.entry(id).or_default() += 1;
                                        let sec = t as usize;
                                        if sim.record.missed_per_second.len() <= sec {
                                            sim.record.missed_per_second.resize(sec + 1, 0);
                                        }
                                        sim.record.missed_per_second[sec] += 1;
                                    }
                                }
                            }
                            sim.record(&io, k, k % st.state_every == 0);
                            if k % (st.rate as u64 * 5).max(1) == 0 {
                                log::info!("t = {t:5.1} s  max error {:.3e}  missed {}", sim.record.summary.last_error().unwrap_or(f64::NAN), sim.record.missed);
                            }
                            if j >= total { break 'rt; }
                            if !(k == 0 && started_tick0) {
                                sim.publish_sensors(&io, k);
                            }
                        } else {
                            sim.promote();
                        }
                        sim.world.integrate(dt);
                        j += 1;
                    }
                    ev = rx.recv() => match ev { Some(ev) => sim.apply(ev), None => break 'rt },
                    _ = token.wait() => { interrupted = true; break 'rt; }
                }
            }
        }
    }
    finish(shell, rx, io, sim, &st, started, interrupted).await
}

/// `out_dir/trajectory.csv`, created (with its folder) before the run starts, when out_dir is set.
fn trajectory_csv(st: &Settings, design: &Design) -> Result<Option<world_node::TrajectoryCsv>> {
    let Some(dir) = &st.out_dir else { return Ok(None) };
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("trajectory.csv");
    let csv = world_node::TrajectoryCsv::create(&path, &design.ids)
        .with_context(|| format!("creating {}", path.display()))?;
    Ok(Some(csv))
}

async fn finish(
    shell: NodeShell,
    rx: Inbox<Event>,
    io: Io,
    mut sim: Sim,
    st: &Settings,
    started: Instant,
    interrupted: bool,
) -> Result<()> {
    if let Some(csv) = sim.record.csv.take() {
        if let Err(e) = csv.finish() {
            log::error!("world: trajectory.csv incomplete: {e}");
        }
    }
    let inbox = rx.stats();
    let wall = started.elapsed().as_secs_f64();
    let rec = &sim.record;
    if let Some(dir) = &st.out_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        if rec.summary.samples() > 0 {
            let mut s = rec.summary.finish();
            let lat = rec.latency.percentiles();
            let extra = serde_json::json!({
                "source": "distributed",
                "mode": match st.mode { Mode::Lockstep => "lockstep", Mode::Realtime => "realtime" },
                "timing": st.timing.to_string(),
                "loop_qos": st.loop_qos.to_string(),
                "noise_pos": st.noise_pos,
                "noise_yaw": st.noise_yaw,
                "rate": st.rate,
                "law": st.law,
                "seed": st.seed,
                "duration": st.duration,
                "real_time_factor": st.rtf,
                "steps_recorded": rec.summary.samples(),
                "interrupted": interrupted,
                "wall_time_s": wall,
                "missed_deadlines": rec.missed,
                "missed_by_agent": rec.missed_by_agent,
                "missed_per_second": rec.missed_per_second,
                "late_commands": rec.late,
                "step_timeouts": rec.step_timeouts,
                "rejected_messages": rec.rejected + inbox.rejected(),
                "inbox": {"dropped": inbox.dropped(), "rejected": inbox.rejected(), "read_errors": inbox.read_errors()},
                "imperfections": {
                    "noise_pos": st.imperfect.noise_position, "noise_yaw": st.imperfect.noise_yaw, "loss": st.imperfect.loss,
                    "latency": st.imperfect.latency, "max_speed": st.imperfect.to_json()["max_speed"], "max_turn_rate": st.imperfect.to_json()["max_turn_rate"],
                    "seed": st.imperfect.seed, "counters": sim.sensors.model.counters,
                },
                "dead_agents": sim.liveness.declared,
                "latency_ms": lat.map(|(p50, p99, max)| serde_json::json!({"p50": p50, "p99": p99, "max": max, "samples": rec.latency.len()})),
            });
            if let serde_json::Value::Object(map) = extra {
                s.extra.extend(map);
            }
            std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&s)?)?;
            log::info!("wrote {}/summary.json: max_error_window {:.3e}", dir.display(), s.max_error_window);
        }
    }
    log::info!(
        "world done in {wall:.1} s wall: {} steps, missed {}, timeouts {}, latency {:?}",
        rec.summary.samples(),
        rec.missed,
        rec.step_timeouts,
        rec.latency.percentiles()
    );
    formation_node::usage::log_usage("world", wall);
    rx.stop().await;
    drop(io);
    drop(sim);
    shell.shutdown().await?;
    Ok(())
}

/// How many times the world publishes its t = 0 on `/clock` before its first tick.
const CLOCK_PREAMBLE: usize = 5;

/// `/clock` = 0, [`CLOCK_PREAMBLE`] times 5 ms apart, before tick 0's sensors: every node's
/// `/clock` filter (formation_node::clock::ClockFilter) takes a jump only from consistent
/// evidence, so a restarted world's agents follow its clock back before its first measurements
/// arrive (else they would reject them as old history).
async fn clock_preamble(io: &Io) {
    for _ in 0..CLOCK_PREAMBLE {
        let _ = io.clock.publish(Clock { clock: Time::from_secs_f64(0.0) });
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

fn main() -> Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    rt.block_on(async {
        let shell = NodeShell::start("world_node", "/", std::env::args())?;
        run(shell).await
    })
}
