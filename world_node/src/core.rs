//! The world's pure core: events in, frames out. No DDS, no tokio, no clock of its own.
//!
//! [`WorldCore`] holds the [`World`] (true states, physics), the planner samples, the commands
//! held back until their stamp, liveness and the run's record. The shell (main.rs) only turns
//! subscriptions into [`Event`]s, [`SensorFrame`]s and [`StateFrame`]s into messages, and waits.
//!
//! Its two schedulers:
//! * lockstep — [`WorldCore::lockstep_begin`] (tick k's sensors), [`WorldCore::lockstep_ready`]
//!   (may the world integrate from t_k?), [`WorldCore::lockstep_timeout`] (a tick's wait ran out:
//!   misses counted, agents maybe declared dead), [`WorldCore::lockstep_end`] (record, integrate);
//! * realtime — [`WorldCore::realtime_substep`], one call per wall-paced substep.
//!
//! Timing: every `cmd_vel_stamped` (a single integrator's) and `platform_cmd` (a base's) is
//! applied at its stamp — at once if the stamp has been reached, else held back until the
//! world's time reaches it (the previous command is held meanwhile). `timing` sets what the
//! world waits for and counts as a miss.
//!
//! Platforms (docs/DESIGN.md, "Platforms"): with some agent a base, every tick's
//! [`SensorFrame`] carries every agent's base ([`crate::BaseOut`]: odometry and `/tf`, which the
//! shell publishes before the tick's measurements), trajectory.csv has the platform columns, and
//! the record counts saturated ticks (a tick at which some agent integrates a saturated command).

use std::collections::{BTreeMap, VecDeque};
use std::time::Instant;

use formation_core::config::AgentId;
use formation_core::platform::BaseCommand;
use formation_core::reconfig::{edge, Edge};
use formation_core::summary::SummaryBuilder;
use formation_node::logging::said;
use formation_node::Timing;
use nalgebra::Vector3;

use crate::imperfect::Sensors;
use crate::liveness::{Change, Liveness};
use crate::{AgentRow, BaseOut, Command, GpsOut, LatencyStats, Maneuver, RelativeOut, TrajectoryCsv, World};

/// What the subscriptions deliver to the core (checked on the wire already).
#[derive(Debug, Clone, Copy)]
pub enum Event {
    /// An agent's `cmd_vel_stamped`: the command that applies from `stamp`.
    Command { id: AgentId, stamp: f64, velocity: Vector3<f64>, received: Instant },
    /// A base's `platform_cmd`: its command (body frame) from `stamp`, scaled by `scale` ∈ (0, 1].
    Platform { id: AgentId, stamp: f64, command: BaseCommand, scale: f64, received: Instant },
    /// A `/formation/maneuver` sample.
    Maneuver(Maneuver),
}

/// One tick's sensor output: `/clock`, the leaders' GPS, the followers' relative measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorFrame {
    pub t: f64,
    pub step: u64,
    pub gps: Vec<GpsOut>,
    /// per follower, its measurements of this tick (absent when every one was lost)
    pub relative: BTreeMap<AgentId, Vec<RelativeOut>>,
    /// every agent's base (odometry, `/tf`) when some agent is a base; empty otherwise
    pub bases: Vec<BaseOut>,
}

/// One tick's record to publish on `/formation/state` and `/formation/markers`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateFrame {
    pub t: f64,
    pub step: u64,
    pub s: Vector3<f64>,
    pub tau: Vector3<f64>,
    pub rows: Vec<AgentRow>,
    pub max_error: f64,
    pub missed: u64,
}

/// The key of the planner's one entry in [`WorldCore::planner_liveness`] (agent ids start at 1).
pub const PLANNER: AgentId = 0;

/// A lockstep tick whose wait ran out.
#[derive(Debug, Clone, PartialEq)]
pub struct Timeout {
    /// agents whose command for the tick (or its lookahead) is missing
    pub missing: Vec<AgentId>,
    /// agents declared dead now: (id, total wait in s)
    pub declared_dead: Vec<(AgentId, f64)>,
    /// the planner's sample for the tick is missing too
    pub planner_missing: bool,
    /// the planner declared lost now, after this total wait (s)
    pub planner_lost: Option<f64>,
    /// the command stamp waited for (s), and each missing agent's newest (None: none yet)
    pub wanted: f64,
    pub newest: Vec<Option<f64>>,
}

/// What one realtime substep produced.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Substep {
    /// the tick this substep starts, if it starts one
    pub tick: Option<u64>,
    pub sensors: Option<SensorFrame>,
    pub state: Option<StateFrame>,
    /// the run's last tick was recorded: stop
    pub done: bool,
}

/// Bookkeeping of a run, reported in summary.json.
#[derive(Default)]
pub struct Record {
    /// the summary.json figures, sample by sample in constant memory; the poses go straight to
    /// `trajectory.csv`
    pub summary: SummaryBuilder,
    pub csv: Option<TrajectoryCsv>,
    pub missed: u64,
    pub missed_by_agent: BTreeMap<AgentId, u64>,
    /// agent-ticks missed in each second of simulated time (where in the run the misses are)
    pub missed_per_second: Vec<u64>,
    pub late: u64,
    pub step_timeouts: u64,
    pub maneuver_missing: u64,
    pub rejected: u64,
    pub latency: LatencyStats,
    /// ticks integrated (the summary's `control_ticks`)
    pub control_ticks: u64,
    /// ticks at which some agent integrated a saturated command
    pub saturated_ticks: u64,
    /// per agent: ticks at which it integrated a saturated command
    pub saturated_by_agent: BTreeMap<AgentId, u64>,
    /// the last tick counted in `saturated_ticks`, and per agent
    saturated_last: Option<u64>,
    saturated_last_by_agent: BTreeMap<AgentId, u64>,
}

impl Record {
    fn miss(&mut self, id: AgentId, t: Option<f64>) {
        self.missed += 1;
        *self.missed_by_agent.entry(id).or_default() += 1;
        if let Some(t) = t {
            let sec = t as usize;
            if self.missed_per_second.len() <= sec {
                self.missed_per_second.resize(sec + 1, 0);
            }
            self.missed_per_second[sec] += 1;
        }
    }
}

/// How many recent steps' sensor times the world keeps (for sense → act latency).
const SENT_RING: usize = 1024;

/// Tolerance when matching stamps.
pub const EPS: f64 = 1e-6;

/// How many planner samples the world keeps.
const MANEUVER_QUEUE: usize = 64;

/// A queue ordered by stamp; an element with the stamp of one already queued (within 1e-9)
/// replaces it.
pub fn insert_by_stamp<T>(q: &mut VecDeque<T>, item: T, stamp: impl Fn(&T) -> f64) {
    let s = stamp(&item);
    let at = q.iter().rposition(|o| stamp(o) <= s).map_or(0, |i| i + 1);
    if at > 0 && (stamp(&q[at - 1]) - s).abs() < 1e-9 {
        q[at - 1] = item;
    } else {
        q.insert(at, item);
    }
}

/// The world's core (module documentation).
pub struct WorldCore {
    pub world: World,
    /// planner samples, ordered by stamp (the planner publishes ahead)
    maneuvers: VecDeque<Maneuver>,
    h: f64,
    timing: Timing,
    /// time of the current tick t_k (world.t runs through the substeps)
    tick_t: f64,
    /// commands received before their stamp, per agent: (stamp, command), ordered by stamp
    ahead: BTreeMap<AgentId, VecDeque<(f64, Command)>>,
    pub record: Record,
    /// when the sensors of step k went out: a ring of the recent steps (k mod SENT_RING)
    sent_at: Vec<Option<(u64, Instant)>>,
    pub sensors: Sensors,
    /// added sense → act latency (s)
    latency: f64,
    pub liveness: Liveness,
    /// The planner's liveness in lockstep (one entry, [`PLANNER`]): past the same dead-agent
    /// timeout of waiting in total it is no longer waited for, and the world holds its last
    /// s, τ; a current sample makes it waited for again. Without it, a planner gone for good
    /// would cost the run one step timeout a tick.
    pub planner_liveness: Liveness,
    /// the newest stamp each agent sent (latency: commands are held back longer than their stamp)
    sent: BTreeMap<AgentId, f64>,
    /// the world has started ticking (before: a planner sample of any stamp is accepted)
    running: bool,
    /// realtime: integration substeps per tick, and whether tick 0's sensors already went out
    substeps: u32,
    sent_tick0: bool,
    /// the run's last tick
    steps: u64,
    /// `/formation/state` every this many ticks
    state_every: u64,
    /// agents lost for good (issue 19): held still, not waited for, their commands ignored, not
    /// in the recorded error
    lost: std::collections::BTreeSet<AgentId>,
    /// until the switch: the lost agents' sweep dependents, held still and not waited for
    stalled: std::collections::BTreeSet<AgentId>,
    /// spares not yet members (issue 19, joining): held still, not waited for, their commands
    /// ignored, not in the recorded error, until a design with them applies
    waiting: std::collections::BTreeSet<AgentId>,
    /// the announced design and the tick it applies from
    switch: Option<(u64, formation_core::Design)>,
    /// every reconfiguration taken: (epoch, lost so far, the tick it was taken at, the apply tick,
    /// the stalled dependents, the fingerprint) — summary.json `reconfigurations`
    pub reconfigurations: Vec<serde_json::Value>,
    /// The sweep's critical path of the design as launched (issue 21), set by the shell where it
    /// logs it — summary.json `sweep_critical_path`
    pub sweep_path: Option<formation_core::design::SweepPath>,
    /// What the relative sensing can see (issue 19; [`WorldCore::with_sight`]): off by default
    sight: Sight,
    /// A base's command timeout ([`WorldCore::with_cmd_timeout`]): off by default
    cmd_timeout: CmdTimeout,
    /// The control ticks (issue 21, the rate step): every tick of the nominal rate until a
    /// design at a lower rate applies; the numbering stays nominal (t_k = k·h)
    grid: formation_core::rate::TickGrid,
    /// the time of the previous control tick (reactive misses are judged against it)
    prev_tick_t: f64,
    /// summary.json `rate_changes`: each rate step taken (epoch, tick, from and to Hz)
    pub rate_changes: Vec<serde_json::Value>,
}

/// A base's command timeout (`cmd_vel_timeout`, as ros2_control's diff_drive_controller and
/// most robot bases have it): an agent whose newest command acts more than `limit` s before the
/// world's time — its process died or stalls — is stopped (zero command) until it commands again.
/// Without it the world would integrate a dead controller's last command for ever.
#[derive(Debug, Clone, Default)]
struct CmdTimeout {
    limit: Option<f64>,
    /// agents stopped by it now (until their next command), with their entry in `log` (none for
    /// a base that was still already)
    stopped: BTreeMap<AgentId, Option<usize>>,
    /// summary.json `cmd_timeouts`: each stop (agent, t, the time its last command acted from)
    /// and when it commanded again
    log: Vec<serde_json::Value>,
}

/// The world's line-of-sight and range limits on sensing edges (issue 19,
/// `scenario.sensing`), and the edges lost so far.
#[derive(Debug, Clone, Default)]
pub struct Sight {
    pub spec: formation_core::config::WorldSensingSpec,
    /// the scenario's obstacle polygons (name, vertices)
    pub obstacles: Vec<(String, Vec<[f64; 2]>)>,
    /// the design the world senses for (the followers' sweep dependencies on a lost edge)
    pub design: Option<formation_core::Design>,
    /// every sensing edge lost so far → the tick it was lost at
    cut: BTreeMap<Edge, u64>,
    /// the running design's followers blind through a lost edge and their sweep dependents:
    /// held still and not waited for until a design without the edge applies
    blind: std::collections::BTreeSet<AgentId>,
    /// summary.json `sensing_lost`: each edge lost, when and why
    log: Vec<serde_json::Value>,
}

/// How the core is set up (from the node's settings).
#[derive(Debug, Clone, Copy)]
pub struct CoreConfig {
    pub rate: f64,
    pub steps: u64,
    pub timing: Timing,
    pub substeps: u32,
    pub state_every: u64,
    /// lockstep: total wait for one agent before it is declared dead
    pub dead_after: f64,
}

impl WorldCore {
    pub fn new(world: World, sensors: Sensors, latency: f64, cfg: CoreConfig) -> Self {
        WorldCore {
            world,
            maneuvers: VecDeque::new(),
            h: 1.0 / cfg.rate,
            timing: cfg.timing,
            tick_t: 0.0,
            ahead: BTreeMap::new(),
            record: Record::default(),
            sent_at: vec![None; SENT_RING],
            sensors,
            latency,
            liveness: Liveness::new(cfg.dead_after),
            planner_liveness: Liveness::new(cfg.dead_after),
            sent: BTreeMap::new(),
            running: false,
            substeps: cfg.substeps.max(1),
            sent_tick0: false,
            steps: cfg.steps,
            state_every: cfg.state_every.max(1),
            lost: Default::default(),
            waiting: Default::default(),
            stalled: Default::default(),
            switch: None,
            reconfigurations: Vec::new(),
            sweep_path: None,
            sight: Sight::default(),
            cmd_timeout: CmdTimeout::default(),
            grid: Default::default(),
            prev_tick_t: 0.0,
            rate_changes: Vec::new(),
        }
    }

    /// The control ticks now (issue 21).
    pub fn grid(&self) -> formation_core::rate::TickGrid {
        self.grid
    }

    /// Is tick `k` a control tick (of the running grid, or of the pending design's from its
    /// apply tick on)? The world senses, waits and records only at control ticks.
    pub fn is_tick(&self, k: u64) -> bool {
        self.grid_of(k).contains(k)
    }

    /// The grid of tick `k`: the pending design's from its apply tick on, else the running one.
    fn grid_of(&self, k: u64) -> formation_core::rate::TickGrid {
        match &self.switch {
            Some((at, d)) if k >= *at => formation_core::rate::TickGrid::new(*at, self.stride_of(d.control_rate)),
            _ => self.grid,
        }
    }

    /// The stride of a design's control rate (the nominal one's whole divisor; a rate that is
    /// none was rejected with its announcement, see the shell).
    fn stride_of(&self, rate: f64) -> u64 {
        formation_core::rate::stride_of(1.0 / self.h, rate).unwrap_or(1)
    }

    /// The control period now: h · stride.
    fn period(&self) -> f64 {
        self.h * self.grid.stride as f64
    }

    /// How far ahead of the tick commands are computed (s): lookahead · the control period.
    fn ahead_s(&self) -> f64 {
        self.timing.lookahead() as f64 * self.period()
    }

    /// The control tick after `k`, across a pending rate step.
    fn next_tick(&self, k: u64) -> u64 {
        self.grid_of(k).next(k)
    }

    /// The latest stamp a command or planner sample may carry now (s): the lookahead-th control
    /// tick after the current one, across a pending rate step (a leader predicts over it).
    fn horizon(&self) -> f64 {
        let mut n = (self.tick_t / self.h).round() as u64;
        for _ in 0..self.timing.lookahead() {
            n = self.next_tick(n);
        }
        (n as f64 * self.h).max(self.tick_t + self.ahead_s())
    }

    /// Stop an agent whose newest command acts more than `limit` s before the world's time
    /// (module `CmdTimeout`); `None`: never.
    pub fn with_cmd_timeout(mut self, limit: Option<f64>) -> Self {
        self.cmd_timeout.limit = limit;
        self
    }

    /// summary.json `cmd_timeouts` so far.
    pub fn cmd_timeouts(&self) -> &[serde_json::Value] {
        &self.cmd_timeout.log
    }

    /// At tick time `t`: stop every agent whose command timed out.
    fn check_cmd_timeouts(&mut self, t: f64) {
        let Some(limit) = self.cmd_timeout.limit else { return };
        let late: Vec<(AgentId, f64)> = self
            .sent
            .iter()
            .map(|(&id, &s)| (id, s + self.latency))
            .filter(|&(id, acts)| {
                t - acts > limit + EPS && !self.cmd_timeout.stopped.contains_key(&id) && !self.held_still(id)
            })
            .collect();
        // a base already still (an agent in its safe stop sends one zero command) only stays so
        let (still, late): (Vec<_>, Vec<_>) = late.into_iter().partition(|&(id, _)| self.world.is_still(id));
        self.cmd_timeout.stopped.extend(still.into_iter().map(|(id, _)| (id, None)));
        for (id, acts) in late {
            log::warn!(
                "world: agent {id} sent no command for {:.3} s (cmd_vel_timeout {limit} s): its base stops (zero command) until it commands again",
                t - acts
            );
            self.hold_still(&[id]);
            self.cmd_timeout.stopped.insert(id, Some(self.cmd_timeout.log.len()));
            self.cmd_timeout
                .log
                .push(serde_json::json!({"agent": id, "t": t, "last_command": acts, "resumed_t": null}));
        }
    }

    /// Agent `id`'s command was taken at the world's tick time: a base stopped by the timeout
    /// runs again.
    fn cmd_resumed(&mut self, id: AgentId) {
        if let Some(Some(n)) = self.cmd_timeout.stopped.remove(&id) {
            let t = self.tick_t;
            log::warn!("world: agent {id} commands again at t = {t:.3} s: its base runs again");
            self.cmd_timeout.log[n]["resumed_t"] = serde_json::json!(t);
        }
    }

    /// Sensing limits (`scenario.sensing`, with the scenario's obstacles) for the running
    /// `design`: an edge out of range or occluded is lost for good (module `Sight`).
    pub fn with_sight(
        mut self,
        spec: formation_core::config::WorldSensingSpec,
        obstacles: Vec<(String, Vec<[f64; 2]>)>,
        design: formation_core::Design,
    ) -> Self {
        self.sight = Sight { spec, obstacles, design: Some(design), ..Sight::default() };
        self
    }

    /// The sensing edges lost so far and the tick each was lost at.
    pub fn lost_edges(&self) -> &BTreeMap<Edge, u64> {
        &self.sight.cut
    }

    /// Why the edge k–n is not seen at the current positions, if it is not.
    fn out_of_sight(&self, k: AgentId, n: AgentId) -> Option<String> {
        let (Some(a), Some(b)) = (self.world.state(k), self.world.state(n)) else { return None };
        let d = (a.x - b.x).hypot(a.y - b.y);
        if let Some(r) = self.sight.spec.range.filter(|&r| d > r) {
            return Some(format!("{d:.3} m apart, beyond the sensing range {r} m"));
        }
        if self.sight.spec.occlusion {
            for (name, poly) in &self.sight.obstacles {
                if formation_core::geometry::segment_meets_convex_polygon([a.x, a.y], [b.x, b.y], poly) {
                    return Some(format!("line of sight through obstacle {name:?}"));
                }
            }
        }
        None
    }

    /// At tick k (positions at t_k): sensing edges of the running design newly out of sight are
    /// lost; the followers blind through a lost edge of the running design, and their sweep
    /// dependents, are held still (formation_core::reconfig::held_still, as the reference).
    fn check_sight(&mut self, k: u64, switched: bool) {
        let spec = self.sight.spec;
        if spec.range.is_none() && !spec.occlusion {
            return;
        }
        let mut new = false;
        let pairs: Vec<(AgentId, AgentId)> =
            self.world.sensing().iter().flat_map(|(&f, ns)| ns.iter().map(move |&n| (f, n))).collect();
        for (f, n) in pairs {
            let e = edge(f, n);
            if self.sight.cut.contains_key(&e) || self.lost.contains(&f) || self.lost.contains(&n) {
                continue;
            }
            if let Some(why) = self.out_of_sight(f, n) {
                log::warn!("world: tick {k}: sensing edge {}-{} lost: {why}", e[0], e[1]);
                self.sight.cut.insert(e, k);
                self.sight.log.push(serde_json::json!({"edge": e, "tick": k, "t": self.tick_t, "why": why}));
                new = true;
            }
        }
        if !(new || switched) {
            return;
        }
        let Some(d) = self.sight.design.as_ref() else { return };
        let cut: std::collections::BTreeSet<Edge> = self.sight.cut.keys().copied().collect();
        let blind = formation_core::reconfig::held_still(d, &Default::default(), &cut);
        let newly: Vec<AgentId> = blind.difference(&self.sight.blind).copied().collect();
        if !newly.is_empty() {
            log::warn!("world: tick {k}: held still until a design without the lost edge(s): {blind:?}");
        }
        self.sight.blind = blind;
        self.hold_still(&newly);
    }

    /// Zero command for `ids` from now on (their held-back commands dropped).
    fn hold_still(&mut self, ids: &[AgentId]) {
        for &id in ids {
            self.ahead.remove(&id);
            let still = match self.world.platform(id).map(|p| p.kind) {
                Some(formation_core::platform::PlatformKind::SingleIntegrator) | None => {
                    Command::Velocity(Vector3::zeros())
                }
                Some(_) => Command::Base { command: BaseCommand::default(), scale: 1.0 },
            };
            let _ = self.world.hold(id, self.tick_t, still);
        }
    }

    /// Reconfiguration (issue 19; formation_core::reconfig, whose reference this follows): the
    /// agents `lost` are gone for good and `design` (the survivors') applies from tick
    /// `apply_tick`. From now on the lost agents and, until the switch, their sweep dependents
    /// under the running design (`stalled`) are held still (zero command), not waited for, and
    /// their commands ignored; at `apply_tick` the world senses for `design`.
    pub fn reconfigure(
        &mut self,
        lost: &[AgentId],
        lost_edges: &[Edge],
        stalled: std::collections::BTreeSet<AgentId>,
        apply_tick: u64,
        design: formation_core::Design,
    ) {
        self.lost.extend(lost.iter().copied());
        let k = (self.tick_t / self.h).round() as u64;
        self.reconfigurations.push(serde_json::json!({
            "lost": self.lost.iter().collect::<Vec<_>>(),
            "lost_at_tick": k,
            "lost_edges": lost_edges,
            // the tick the world lost each (null: not lost by this world's sight)
            "edges_lost_at_tick": lost_edges.iter().map(|e| self.sight.cut.get(e)).collect::<Vec<_>>(),
            "switch_at_tick": apply_tick.max(k + 1),
            "stalled": stalled.iter().collect::<Vec<_>>(),
            "members": design.ids,
            // the spares this design adds (issue 19, joining)
            "joined": design.ids.iter().filter(|k| self.waiting.contains(k)).collect::<Vec<_>>(),
            "sweep_critical_path_hops": design.sweep_critical_path().hops,
            "control_rate": design.control_rate,
        }));
        self.stalled = stalled;
        let still: Vec<AgentId> = self.lost.iter().chain(&self.stalled).copied().collect();
        self.hold_still(&still);
        self.switch = Some((apply_tick, design));
    }

    /// Lost, stalled until the switch, or a spare waiting: held still and not waited for.
    fn held_still(&self, id: AgentId) -> bool {
        self.lost.contains(&id)
            || self.stalled.contains(&id)
            || self.sight.blind.contains(&id)
            || self.waiting.contains(&id)
    }

    /// The world's spares (bodies of [`World::with_spare`]): waiting until a design with them
    /// applies.
    pub fn with_spares(mut self, spares: impl IntoIterator<Item = AgentId>) -> Self {
        self.waiting = spares.into_iter().collect();
        for &id in &self.waiting {
            assert!(self.world.index_of(id).is_some(), "spare {id} is a body of the world");
        }
        self
    }

    /// The spares still waiting.
    pub fn waiting(&self) -> &std::collections::BTreeSet<AgentId> {
        &self.waiting
    }

    /// The agents lost for good.
    pub fn lost(&self) -> &std::collections::BTreeSet<AgentId> {
        &self.lost
    }

    /// Record into `summary` (window) and stream rows to `csv`.
    pub fn with_record(mut self, summary: SummaryBuilder, csv: Option<TrajectoryCsv>) -> Self {
        self.record.summary = summary;
        self.record.csv = csv;
        self
    }

    pub fn h(&self) -> f64 {
        self.h
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Has the planner's first sample arrived (the world may start)?
    pub fn has_maneuver(&self) -> bool {
        !self.maneuvers.is_empty()
    }

    /// The world starts ticking: planner samples from now on are checked against its time.
    pub fn start(&mut self) {
        self.running = true;
    }

    /// One checked input (module documentation: commands are applied at their stamps).
    pub fn apply(&mut self, ev: Event) {
        match ev {
            Event::Command { id, stamp, velocity, received } => {
                self.on_command(id, stamp, Command::Velocity(velocity), received)
            }
            Event::Platform { id, stamp, command, scale, received } => {
                self.on_command(id, stamp, Command::Base { command, scale }, received)
            }
            Event::Maneuver(m) => self.on_maneuver(m),
        }
    }

    fn reject(&mut self, why: std::fmt::Arguments<'_>) {
        self.record.rejected += 1;
        let n = self.record.rejected;
        if said(n, 100) {
            log::warn!("rejected {why}");
        }
    }

    /// The world's own actuator limits (`max_speed`, `max_turn_rate`; crate::imperfect) on a
    /// command: on u for a single integrator, on the body twist (linear.x, linear.y, angular.z)
    /// for a base.
    fn actuator(&mut self, cmd: Command) -> Command {
        match cmd {
            Command::Velocity(u) => Command::Velocity(self.sensors.model.saturate(&u)),
            Command::Base { command: c, scale } => {
                let v = self.sensors.model.saturate(&Vector3::new(c.linear_x, c.linear_y, c.angular_z));
                Command::Base { command: BaseCommand { linear_x: v.x, linear_y: v.y, angular_z: v.z, ..c }, scale }
            }
        }
    }

    fn on_command(&mut self, id: AgentId, stamp: f64, cmd: Command, received: Instant) {
        if self.held_still(id) {
            self.record.late += 1;
            return;
        }
        let cmd = self.actuator(cmd);
        if let Command::Velocity(velocity) = cmd {
            if !velocity.iter().all(|x| x.is_finite()) {
                return self.reject(format_args!("a non-finite command from agent {id}: {:?}", velocity.as_slice()));
            }
        }
        let horizon = self.horizon();
        if !stamp.is_finite() || stamp > horizon + EPS {
            let tick = self.tick_t;
            return self.reject(format_args!(
                "a command from agent {id} stamped {stamp} s, after t = {horizon:.3} s (the current tick {tick:.3} s + the lookahead)"
            ));
        }
        if let Err(e) = self.world.check(id, &cmd) {
            return self.reject(format_args!("command: {e}"));
        }
        let sent = self.sent.entry(id).or_insert(f64::NEG_INFINITY);
        *sent = sent.max(stamp);
        if self.liveness.is_dead(id) && stamp + EPS >= self.tick_t {
            if let Some(Change::Alive { id }) = self.liveness.answered(id) {
                log::warn!("agent {id} answers again (t = {:.3} s): waited for again", self.tick_t);
            }
        }
        // the added latency: the command acts `latency` s after its stamp
        let stamp = stamp + self.latency;
        // never go back to an older command, nor take one its base would have timed out on
        if self.world.command_stamp(id).is_some_and(|s| s > stamp + 1e-9)
            || self.cmd_timeout.limit.is_some_and(|l| stamp < self.tick_t - l - EPS)
        {
            self.record.late += 1;
            return;
        }
        if stamp <= self.world.t + EPS {
            if let Err(e) = self.world.hold(id, stamp, cmd) {
                return self.reject(format_args!("command: {e}"));
            }
        } else {
            insert_by_stamp(self.ahead.entry(id).or_default(), (stamp, cmd), |c| c.0);
        }
        self.cmd_resumed(id);
        // sense → act: from the sensor data the command was computed from
        let step = ((stamp - self.ahead_s()) / self.h).round();
        if step >= 0.0 {
            if let Some(Some((k, sent))) = self.sent_at.get(step as usize % SENT_RING) {
                if *k == step as u64 {
                    self.record.latency.push(received.saturating_duration_since(*sent).as_secs_f64() * 1e3);
                }
            }
        }
    }

    fn on_maneuver(&mut self, m: Maneuver) {
        let horizon = self.horizon() + formation_node::wire::MAX_AHEAD_S;
        if self.running && m.stamp > horizon {
            let (stamp, tick) = (m.stamp, self.tick_t);
            return self.reject(format_args!(
                "a maneuver sample stamped {stamp:.3} s: in the future (world time {tick:.3} s)"
            ));
        }
        if !m.is_finite() {
            return self.reject(format_args!("a non-finite maneuver sample"));
        }
        if self.planner_liveness.is_dead(PLANNER) && m.stamp + EPS >= self.tick_t {
            if let Some(Change::Alive { .. }) = self.planner_liveness.answered(PLANNER) {
                log::warn!("the planner publishes again (t = {:.3} s): waited for again", self.tick_t);
            }
        }
        insert_by_stamp(&mut self.maneuvers, m, |m| m.stamp);
        while self.maneuvers.len() > MANEUVER_QUEUE {
            self.maneuvers.pop_front();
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
            if let Some((s, c)) = due {
                // the agent and its command were checked when the command was queued
                let _ = self.world.hold(id, s, c);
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
            if !next.is_finite() {
                let piece = end - self.world.t;
                if piece > 0.0 {
                    self.integrate_world(piece);
                }
                self.world.t = end;
                return;
            }
            let piece = next - self.world.t;
            self.integrate_world(piece);
            self.world.t = next;
        }
    }

    /// Integrate the world over `dt` (inside the current tick), counting the saturated commands
    /// it integrates: a tick counts once per agent, and once in all, however many pieces.
    fn integrate_world(&mut self, dt: f64) {
        let k = (self.tick_t / self.h).round() as u64;
        let rec = &mut self.record;
        let mut any = false;
        for (&id, &sat) in self.world.ids().iter().zip(self.world.saturated()) {
            if sat {
                any = true;
                if rec.saturated_last_by_agent.insert(id, k) != Some(k) {
                    *rec.saturated_by_agent.entry(id).or_default() += 1;
                }
            }
        }
        if any && rec.saturated_last.replace(k) != Some(k) {
            rec.saturated_ticks += 1;
        }
        self.world.integrate(dt);
    }

    /// Planner samples stamped far after the world's time belong to an old session (a world
    /// restarted while the planner kept its clock): dropped once the world runs.
    fn drop_future_maneuvers(&mut self) {
        let horizon = self.horizon() + formation_node::wire::MAX_AHEAD_S;
        while self.maneuvers.len() > 1 && self.maneuvers.back().is_some_and(|m| m.stamp > horizon) {
            self.maneuvers.pop_back();
        }
    }

    /// The newest stamp of a command of agent `id`, held or waiting.
    pub fn newest_command(&self, id: AgentId) -> Option<f64> {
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

    /// Enter tick k at t_k = k·h: held-back commands due by then applied, old-session samples dropped.
    fn enter_tick(&mut self, k: u64) -> f64 {
        let t = k as f64 * self.h;
        self.world.t = t;
        self.tick_t = t;
        let mut switched = false;
        if self.switch.as_ref().is_some_and(|(at, _)| *at <= k) {
            let (at, d) = self.switch.take().expect("checked");
            let stride = self.stride_of(d.control_rate);
            if stride != self.grid.stride {
                let (from, to) = (1.0 / self.period(), d.control_rate);
                log::warn!(
                    "world: control rate {from} Hz -> {to} Hz from tick {at} (t = {:.3} s): every {stride} ticks",
                    at as f64 * self.h
                );
                self.rate_changes.push(serde_json::json!({
                    "epoch": self.reconfigurations.len(), "tick": at, "t": at as f64 * self.h, "from_hz": from, "to_hz": to,
                }));
            }
            self.grid = formation_core::rate::TickGrid::new(at, stride);
            let sensing = d.followers().into_iter().filter_map(|f| d.row(f).map(|r| (f, r.neighbors))).collect();
            self.world.reconfigure(&d, sensing);
            self.stalled.clear();
            self.waiting.retain(|k| d.index_of(*k).is_none());
            if self.sight.design.is_some() {
                self.sight.design = Some(d);
            }
            switched = true;
        }
        self.check_sight(k, switched);
        self.promote();
        self.check_cmd_timeouts(t);
        self.drop_future_maneuvers();
        t
    }

    /// The sensor output of tick `step` (noise and loss applied), sent at wall instant `now`.
    fn sense(&mut self, step: u64, now: Instant) -> SensorFrame {
        let t = self.world.t;
        let gps = self.sensors.gps(self.world.gps());
        let mut relative: BTreeMap<AgentId, Vec<RelativeOut>> = BTreeMap::new();
        let seen =
            self.world.relatives().into_iter().filter(|r| !self.sight.cut.contains_key(&edge(r.observer, r.target)));
        for r in self.sensors.relatives(seen.collect()) {
            relative.entry(r.observer).or_default().push(r);
        }
        self.sent_at[step as usize % SENT_RING] = Some((step, now));
        let bases = if self.world.has_bases() { self.world.bases() } else { Vec::new() };
        SensorFrame { t, step, gps, relative, bases }
    }

    /// Record tick `step` (state at t_k against g*(t_k)); the frame to publish when `publish`.
    fn record_tick(&mut self, step: u64, publish: bool) -> Option<StateFrame> {
        let t = self.world.t;
        let Some(m) = self.maneuver_at(t) else {
            self.record.maneuver_missing += 1;
            return None;
        };
        let m = m.at(t);
        let rows = self.world.rows(&m.s, &m.tau);
        let targets: Vec<Vector3<f64>> = rows.iter().map(|r| r.target).collect();
        let member = |id: AgentId| !self.lost.contains(&id) && !self.waiting.contains(&id);
        let max_error = rows.iter().filter(|r| member(r.id)).map(|r| r.error).fold(0.0, f64::max);
        self.record.summary.push(t, max_error);
        if let Some(csv) = self.record.csv.as_mut() {
            let g = self.world.recorded_states(&targets);
            if csv.has_platform() {
                csv.row_with_platform(t, &g, &targets, &self.world.platform_columns());
            } else {
                csv.row(t, &g, &targets);
            }
        }
        publish.then_some(StateFrame { t, step, s: m.s, tau: m.tau, rows, max_error, missed: self.record.missed })
    }

    /// How far ahead of tick time `t` the world waits for commands (s): the lookahead, but not
    /// past the last control tick before a pending switch's apply tick — the running design's
    /// steps cannot compute that tick's command (its sweep messages belong to the new design),
    /// and the new design's steps start from its apply tick's measurements.
    fn wait_ahead(&self, t: f64) -> f64 {
        let ahead = self.ahead_s();
        let k = (t / self.h).round() as u64;
        match &self.switch {
            Some((at, _)) if k < *at => {
                let before = at.saturating_sub(self.grid.stride).max(k);
                ahead.min((before - k) as f64 * self.h)
            }
            _ => ahead,
        }
    }

    /// Lockstep: may the world integrate from tick `t`? Reactive: every live agent's command for
    /// t is held. Ahead timing: also the command for t + lookahead is in (unless `last`; not past
    /// a pending switch, [`Self::wait_ahead`]).
    fn all_answered(&self, t: f64, last: bool) -> bool {
        let ahead = self.wait_ahead(t);
        self.world.ids().iter().filter(|&&id| !self.liveness.is_dead(id) && !self.held_still(id)).all(|&id| {
            if self.latency > 0.0 {
                let want = if last { t } else { t + ahead };
                return self.sent.get(&id).is_some_and(|&s| s + EPS >= want);
            }
            let now = self.world.command_stamp(id).is_some_and(|s| s + EPS >= t);
            let next = last || ahead == 0.0 || self.newest_command(id).is_some_and(|s| s + EPS >= t + ahead);
            now && next
        })
    }

    fn maneuver_ready(&self, t: f64) -> bool {
        self.maneuvers.back().is_some_and(|m| m.stamp + EPS >= t)
    }

    // ---- lockstep ----

    /// Lockstep tick k: enter t_k and return its sensor output.
    pub fn lockstep_begin(&mut self, k: u64, now: Instant) -> SensorFrame {
        self.enter_tick(k);
        self.sense(k, now)
    }

    /// Lockstep tick k: every live agent answered and the planner's sample is in.
    pub fn lockstep_ready(&self, k: u64) -> bool {
        let t = self.tick_t;
        self.all_answered(t, k == self.steps) && (self.maneuver_ready(t) || self.planner_liveness.is_dead(PLANNER))
    }

    /// Lockstep tick k waited `waited` s in vain: the missing agents are counted (and declared
    /// dead once their total wait passes the dead-agent timeout); the world goes on.
    pub fn lockstep_timeout(&mut self, k: u64, waited: f64) -> Timeout {
        let t = self.tick_t;
        let lookahead = if k < self.steps { self.wait_ahead(t) } else { 0.0 };
        self.record.step_timeouts += 1;
        let missing: Vec<AgentId> = self
            .world
            .ids()
            .iter()
            .copied()
            .filter(|&id| !self.held_still(id) && !self.newest_command(id).is_some_and(|s| s + EPS >= t + lookahead))
            .collect();
        let mut declared_dead = Vec::new();
        for &id in &missing {
            self.record.miss(id, None);
            if let Some(Change::Dead { id, waited }) = self.liveness.waited_for(id, waited, t) {
                declared_dead.push((id, waited));
            }
        }
        let planner_missing = !self.maneuver_ready(t) && !self.planner_liveness.is_dead(PLANNER);
        let planner_lost = match planner_missing.then(|| self.planner_liveness.waited_for(PLANNER, waited, t)) {
            Some(Some(Change::Dead { waited, .. })) => Some(waited),
            _ => None,
        };
        let newest = missing.iter().map(|&id| self.newest_command(id)).collect();
        Timeout { missing, declared_dead, planner_missing, planner_lost, wanted: t + lookahead, newest }
    }

    /// Lockstep tick k is done: record it, then integrate to t_{k+1} (not after the last tick).
    pub fn lockstep_end(&mut self, k: u64) -> Option<StateFrame> {
        let frame = self.record_tick(k, k.is_multiple_of(self.state_every));
        if k < self.steps {
            self.record.control_ticks += 1;
            let dt = self.period();
            if self.latency > 0.0 {
                self.integrate_promoting(dt)
            } else {
                self.integrate_world(dt)
            }
        }
        frame
    }

    // ---- realtime ----

    /// Realtime with ahead timing: tick 0's sensors go out before the pacing starts (the world
    /// waits for the commands of t_0 and t_1 with [`WorldCore::realtime_tick0_ready`]).
    pub fn realtime_tick0(&mut self, now: Instant) -> SensorFrame {
        self.enter_tick(0);
        self.sent_tick0 = true;
        self.sense(0, now)
    }

    /// Every agent answered tick 0 (both commands of the lookahead) and the planner's sample is in.
    pub fn realtime_tick0_ready(&self) -> bool {
        self.all_answered(0.0, false) && self.maneuver_ready(0.0)
    }

    /// Realtime substep j (of `substeps` per tick): at a tick, the previous period's misses are
    /// counted (reactive: the command for t_{k−1}; ahead timing: the command for t_k), the tick
    /// is recorded and its sensors go out; then the world integrates one substep.
    pub fn realtime_substep(&mut self, j: u64, now: Instant) -> Substep {
        let dt = self.h / self.substeps as f64;
        let mut out = Substep::default();
        // a control tick, or the run's end (recorded wherever it falls)
        let at_tick = j.is_multiple_of(self.substeps as u64) && {
            let k = j / self.substeps as u64;
            self.is_tick(k) || k >= self.steps
        };
        if at_tick {
            let k = j / self.substeps as u64;
            let t = self.enter_tick(k);
            let prev = std::mem::replace(&mut self.prev_tick_t, t);
            if k > 0 {
                let due = if self.timing.is_ahead() { t } else { prev };
                for id in self.world.ids().to_vec() {
                    if !self.held_still(id) && !self.world.command_stamp(id).is_some_and(|s| s + EPS >= due) {
                        self.record.miss(id, Some(t));
                    }
                }
            }
            out.tick = Some(k);
            out.state = self.record_tick(k, k.is_multiple_of(self.state_every));
            if k >= self.steps {
                out.done = true;
                return out;
            }
            if !(k == 0 && self.sent_tick0) {
                out.sensors = Some(self.sense(k, now));
            }
            self.record.control_ticks += 1;
        } else {
            self.promote();
        }
        self.integrate_world(dt);
        out
    }

    /// Print-friendly last error (NaN before the first record).
    pub fn last_error(&self) -> f64 {
        self.record.summary.last_error().unwrap_or(f64::NAN)
    }
}

/// Counts of the shell's inbox, for the summary.
#[derive(Debug, Clone, Copy, Default)]
pub struct InboxCounts {
    pub dropped: u64,
    pub rejected: u64,
    pub read_errors: u64,
}

impl WorldCore {
    /// summary.json: the recorded figures and the run's settings and counters (None before the
    /// first recorded tick).
    pub fn summary(
        &self,
        st: &crate::settings::Settings,
        inbox: InboxCounts,
        wall: f64,
        interrupted: bool,
    ) -> Option<formation_core::summary::Summary> {
        let rec = &self.record;
        if rec.summary.samples() == 0 {
            return None;
        }
        let mut s = rec.summary.finish();
        let lat = rec.latency.percentiles();
        let imp = st.imperfect.to_json();
        let extra = serde_json::json!({
            "source": "distributed",
            "mode": st.mode.as_str(),
            "timing": st.timing.to_string(),
            "loop_qos": st.loop_qos.to_string(),
            "noise_pos": st.imperfect.noise_position,
            "noise_yaw": st.imperfect.noise_yaw,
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
            "rejected_messages": rec.rejected + inbox.rejected,
            "inbox": {"dropped": inbox.dropped, "rejected": inbox.rejected, "read_errors": inbox.read_errors},
            "imperfections": {
                "noise_pos": st.imperfect.noise_position, "noise_yaw": st.imperfect.noise_yaw,
                "loss": st.imperfect.loss, "latency": st.imperfect.latency,
                "max_speed": imp["max_speed"], "max_turn_rate": imp["max_turn_rate"],
                "seed": st.imperfect.seed, "counters": self.sensors.model.counters,
            },
            "dead_agents": self.liveness.declared,
            "planner_lost": self.planner_liveness.declared.iter().map(|d| serde_json::json!({"t": d.t, "waited_s": d.waited_s})).collect::<Vec<_>>(),
            "reconfigurations": self.reconfigurations,
            "rate_changes": self.rate_changes,
            "sensing_lost": self.sight.log,
            "cmd_timeouts": self.cmd_timeout.log,
            "sweep_critical_path": self.sweep_path.as_ref().map(|p| serde_json::json!({"hops": p.hops, "chain": p.to_string()})),
            "latency_ms": lat.map(|(p50, p99, max)| serde_json::json!({"p50": p50, "p99": p99, "max": max, "samples": rec.latency.len()})),
        });
        if let serde_json::Value::Object(map) = extra {
            s.extra.extend(map);
        }
        if !self.world.all_trivial() {
            let ids = self.world.ids();
            let platforms = self.world.platforms();
            let by_agent: Vec<(AgentId, usize)> =
                ids.iter().map(|&id| (id, rec.saturated_by_agent.get(&id).copied().unwrap_or(0) as usize)).collect();
            s = s
                .with("platform", platform_json(ids, platforms))
                .with("platforms", platforms_json(ids, platforms))
                .with_saturation(rec.control_ticks as usize, rec.saturated_ticks as usize, &by_agent);
        }
        Some(s)
    }
}

/// summary.json's `platform`: the kind when every agent has the same, else {"id": kind} (as
/// `formation simulate` writes it).
pub fn platform_json(ids: &[AgentId], platforms: &[formation_core::platform::Platform]) -> serde_json::Value {
    match platforms.first() {
        Some(p0) if platforms.iter().all(|p| p.kind == p0.kind) => serde_json::json!(p0.kind.to_string()),
        _ => serde_json::Value::Object(
            ids.iter().zip(platforms).map(|(k, p)| (k.to_string(), serde_json::json!(p.kind.to_string()))).collect(),
        ),
    }
}

/// summary.json's `platforms`: {"id": every parameter of the agent's platform}.
pub fn platforms_json(ids: &[AgentId], platforms: &[formation_core::platform::Platform]) -> serde_json::Value {
    serde_json::Value::Object(
        ids.iter()
            .zip(platforms)
            .map(|(k, p)| (k.to_string(), serde_json::to_value(p).unwrap_or(serde_json::Value::Null)))
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::imperfect::Imperfections;
    use crate::settings::{Settings, WorldParams};
    use nalgebra::Vector3;

    const RATE: f64 = 100.0;

    fn core(timing: Timing, steps: u64, dead_after: f64) -> WorldCore {
        let p = WorldParams {
            formation_file: concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml").into(),
            ..WorldParams::default()
        };
        let st = Settings::new(p).unwrap();
        let mut c = crate::shell::setup(&st).unwrap();
        c = WorldCore::new(
            c.world,
            Sensors::new(Imperfections::default(), true),
            0.0,
            CoreConfig { rate: RATE, steps, timing, substeps: 2, state_every: 1, dead_after },
        );
        c
    }

    fn sample(t: f64) -> Event {
        Event::Maneuver(Maneuver {
            stamp: t,
            s: Vector3::new(1.0, 1.0, 1.0),
            tau: Vector3::zeros(),
            s_dot: Vector3::zeros(),
            tau_dot: Vector3::zeros(),
        })
    }

    fn cmd(id: AgentId, stamp: f64, vx: f64) -> Event {
        Event::Command { id, stamp, velocity: Vector3::new(vx, 0.0, 0.0), received: Instant::now() }
    }

    fn answer_all_but(c: &mut WorldCore, t: f64, skip: &[AgentId]) {
        for id in c.world.ids().to_vec() {
            if !skip.contains(&id) {
                c.apply(cmd(id, t, 1.0));
            }
        }
    }

    /// An occluded sensing edge (issue 19): every agent moves at 1 m/s along x, a thin wall (1 m long)
    /// stands 0.105 m to the +x side of the 8–9 line of sight's midpoint: the edge is lost on
    /// the first tick whose segment reaches it, ceil(0.105 / 0.01) = 11; from then on nobody
    /// measures it, 8 and 9 (each senses the other; no one depends on them) stand still and are
    /// not waited for, and the others go on.
    #[test]
    fn an_occluded_edge_is_lost_and_its_blind_followers_held_still() {
        let design = formation_core::Design::new(
            &formation_core::config::FormationFile::load(std::path::Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../config/paper_example.yaml"
            )))
            .unwrap(),
        )
        .unwrap();
        let mut c = core(Timing::Reactive, 30, 10.0);
        let (a, b) = (c.world.state(8).unwrap(), c.world.state(9).unwrap());
        let (xm, ym) = ((a.x + b.x) / 2.0, (a.y + b.y) / 2.0);
        let x0 = xm + 0.105;
        let wall = vec![[x0, ym - 1e-6], [x0 + 1.0, ym - 1e-6], [x0 + 1.0, ym + 1e-6], [x0, ym + 1e-6]];
        let spec = formation_core::config::WorldSensingSpec { range: None, occlusion: true };
        c = c.with_sight(spec, vec![("wall".into(), wall)], design);
        c.start();
        let x3 = c.world.state(3).unwrap().x;
        let mut frozen = None;
        for k in 0..=20u64 {
            let t = k as f64 / RATE;
            c.apply(sample(t));
            let f = c.lockstep_begin(k, Instant::now());
            let sees = |o: AgentId, x: AgentId| f.relative.get(&o).is_some_and(|v| v.iter().any(|r| r.target == x));
            assert_eq!(sees(8, 9) && sees(9, 8), k < 11, "tick {k}");
            assert!(sees(8, 3) && sees(9, 2), "the other edges of 8 and 9 stay measured (tick {k})");
            if k == 11 {
                frozen = Some((c.world.state(8).unwrap(), c.world.state(9).unwrap()));
            }
            answer_all_but(&mut c, t, if k >= 11 { &[8, 9] } else { &[] });
            assert!(c.lockstep_ready(k), "8 and 9 are not waited for once blind (tick {k})");
            c.lockstep_end(k);
        }
        assert_eq!(c.lost_edges(), &BTreeMap::from([([8, 9], 11)]), "only that edge, at that tick");
        let (a8, a9) = frozen.unwrap();
        assert_eq!((c.world.state(8).unwrap(), c.world.state(9).unwrap()), (a8, a9), "held still");
        assert!((c.world.state(3).unwrap().x - x3 - 0.21).abs() < 1e-9, "3 moved on: 21 ticks at 1 m/s");
    }

    /// A rate step (issue 21): a design at 50 Hz applying from tick 4 makes only every second
    /// tick from 4 on a control tick; each holds its command over two ticks (u = 1 m/s moves an
    /// agent 0.02 m), the numbering and t_k = k·h stay, and the step is in `rate_changes`.
    #[test]
    fn a_design_at_half_the_rate_makes_every_second_tick_a_control_tick() {
        let mut file = formation_core::config::FormationFile::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/paper_example.yaml"
        )))
        .unwrap();
        file.formation.control_rate = RATE / 2.0;
        let slow = formation_core::Design::new(&file).unwrap();
        let mut c = core(Timing::Reactive, 12, 10.0);
        c.start();
        c.reconfigure(&[], &[], Default::default(), 4, slow);
        let x0 = c.world.state(3).unwrap().x;
        let mut ticks = vec![];
        for k in 0..=12u64 {
            if !c.is_tick(k) {
                continue;
            }
            ticks.push(k);
            let t = k as f64 / RATE;
            c.apply(sample(t));
            c.lockstep_begin(k, Instant::now());
            assert!((c.world.t - t).abs() < 1e-12, "t_k = k·h at tick {k}");
            answer_all_but(&mut c, t, &[]);
            assert!(c.lockstep_ready(k));
            c.lockstep_end(k);
        }
        assert_eq!(ticks, vec![0, 1, 2, 3, 4, 6, 8, 10, 12]);
        assert_eq!(c.grid(), formation_core::rate::TickGrid::new(4, 2));
        // 4 ticks of 0.01 s, then 4 of 0.02 s (the last tick, 12, is not integrated past)
        let moved = c.world.state(3).unwrap().x - x0;
        assert!((moved - (4.0 * 0.01 + 4.0 * 0.02)).abs() < 1e-9, "moved {moved}");
        assert_eq!(c.rate_changes.len(), 1);
        assert_eq!((c.rate_changes[0]["tick"].as_u64(), c.rate_changes[0]["to_hz"].as_f64()), (Some(4), Some(50.0)));
    }

    #[test]
    fn lockstep_waits_for_every_command_and_the_planner() {
        let mut c = core(Timing::Reactive, 3, 10.0);
        c.start();
        let f = c.lockstep_begin(0, Instant::now());
        assert_eq!((f.gps.len(), f.relative.len()), (2, 7), "two leaders' GPS, seven followers' measurements");
        assert!(f.relative.values().all(|v| v.len() == 2));
        answer_all_but(&mut c, 0.0, &[]);
        assert!(!c.lockstep_ready(0), "no planner sample yet");
        c.apply(sample(0.0));
        assert!(c.lockstep_ready(0));
        let x0 = c.world.state(3).unwrap()[0];
        let st = c.lockstep_end(0).unwrap();
        assert_eq!(st.rows.len(), 9);
        assert!((c.world.state(3).unwrap()[0] - (x0 + 1.0 / RATE)).abs() < 1e-12, "integrated u = 1 over h");
        assert!((c.world.t - 0.01).abs() < 1e-12);
    }

    #[test]
    fn a_missing_command_is_a_counted_timeout_and_the_old_command_is_held() {
        let mut c = core(Timing::Reactive, 3, 10.0);
        c.start();
        c.apply(sample(0.0));
        c.lockstep_begin(0, Instant::now());
        answer_all_but(&mut c, 0.0, &[]);
        c.lockstep_end(0);
        c.lockstep_begin(1, Instant::now());
        c.apply(sample(0.01));
        answer_all_but(&mut c, 0.01, &[5]);
        assert!(!c.lockstep_ready(1));
        let out = c.lockstep_timeout(1, 2.0);
        assert_eq!(out.missing, vec![5]);
        assert!(out.declared_dead.is_empty() && !out.planner_missing);
        assert_eq!((c.record.missed, c.record.step_timeouts, c.record.missed_by_agent[&5]), (1, 1, 1));
        let x = c.world.state(5).unwrap()[0];
        c.lockstep_end(1);
        assert!((c.world.state(5).unwrap()[0] - (x + 0.01)).abs() < 1e-12, "the last command (stamped t_0) is held");
    }

    #[test]
    fn a_dead_agent_is_no_longer_waited_for_until_it_answers_again() {
        let mut c = core(Timing::Reactive, 10, 1.0);
        c.start();
        c.apply(sample(0.0));
        for k in 0..3u64 {
            let t = k as f64 / RATE;
            c.lockstep_begin(k, Instant::now());
            c.apply(sample(t));
            answer_all_but(&mut c, t, &[5]);
            if !c.lockstep_ready(k) {
                let out = c.lockstep_timeout(k, 0.6);
                assert_eq!(
                    out.declared_dead.iter().map(|d| d.0).collect::<Vec<_>>(),
                    if k == 1 { vec![5] } else { vec![] }
                );
            }
            assert_eq!(c.lockstep_ready(k), k >= 1, "tick {k}: waited for 5 until it was declared dead");
            c.lockstep_end(k);
        }
        assert!(c.liveness.is_dead(5));
        c.lockstep_begin(3, Instant::now());
        c.apply(sample(0.03));
        answer_all_but(&mut c, 0.03, &[]);
        assert!(!c.liveness.is_dead(5), "a current command brings it back");
        assert!(c.lockstep_ready(3));
    }

    /// A base's command timeout (`cmd_vel_timeout`): agent 5 answers ticks 0–2 (1 m/s along x)
    /// and then dies; declared dead, it is no longer waited for, and its last command (stamped
    /// 0.02 s) is held until the first tick more than 0.05 s after it, t_8 = 0.08 s: it moved
    /// over the 8 intervals [t_0, t_8), 0.08 m, and no further. It answers again at tick 12 and
    /// moves from there: 0.08 + 4 · 0.01 m at t_16. A command of its backlog stamped before the
    /// stop is never applied. Agent 4, silent after one zero command (a safe stop), is still
    /// already: no stop to log; a command of its backlog older than the timeout is not applied.
    #[test]
    fn a_base_whose_commands_stop_is_stopped_after_its_timeout_and_runs_again() {
        let mut c = core(Timing::Reactive, 20, 0.05).with_cmd_timeout(Some(0.05));
        c.start();
        c.apply(sample(0.0));
        let x0 = c.world.state(5).unwrap()[0];
        let x3 = c.world.state(3).unwrap()[0];
        let x4 = c.world.state(4).unwrap()[0];
        for k in 0..16u64 {
            let t = k as f64 / RATE;
            c.lockstep_begin(k, Instant::now());
            c.apply(sample(t));
            let silent = (3..12).contains(&k);
            answer_all_but(&mut c, t, if silent || k == 2 { &[4, 5] } else { &[] });
            if k == 2 {
                // agent 4 stops (a safe stop: one zero command) and then falls silent too
                c.apply(cmd(4, t, 0.0));
                c.apply(cmd(5, t, 1.0));
            }
            if k == 10 {
                // a backlog replayed after the stop: never applied
                let late = c.record.late;
                c.apply(cmd(5, 0.03, 1.0));
                assert_eq!(c.record.late, late + 1, "a command from before the stop is late");
                // newer than agent 4's zero command, but its base would have timed out on it
                c.apply(cmd(4, 0.04, 1.0));
                assert_eq!(c.record.late, late + 2, "a command older than the timeout is late");
            }
            if !c.lockstep_ready(k) {
                c.lockstep_timeout(k, 0.6);
            }
            assert!(c.lockstep_ready(k), "tick {k}: a dead agent is not waited for");
            c.lockstep_end(k);
            let moved = c.world.state(5).unwrap()[0] - x0;
            let want = 0.01 * ((k + 1).min(8) + (k + 1).saturating_sub(12)) as f64;
            assert!((moved - want).abs() < 1e-12, "tick {k}: agent 5 moved {moved}, want {want}");
        }
        assert!((c.world.state(3).unwrap()[0] - x3 - 0.16).abs() < 1e-12, "agent 3 answered every tick: never stopped");
        assert!((c.world.state(4).unwrap()[0] - x4 - 0.06).abs() < 1e-12, "agent 4: ticks 0, 1 and 12–15");
        let log = c.cmd_timeouts();
        assert_eq!(log.len(), 1, "only agent 5's base was stopped (agent 4's stood still): {log:?}");
        assert_eq!((log[0]["agent"].as_u64(), log[0]["last_command"].as_f64()), (Some(5), Some(0.02)));
        assert!((log[0]["t"].as_f64().unwrap() - 0.08).abs() < 1e-12, "{log:?}");
        assert!((log[0]["resumed_t"].as_f64().unwrap() - 0.12).abs() < 1e-12, "{log:?}");
    }

    /// A planner gone for good in lockstep: waited for until the dead-agent timeout (in total),
    /// then the world goes on with its last s, τ, no longer waiting (not one step timeout a tick,
    /// the hang this fixes); a current sample makes it waited for again.
    #[test]
    fn a_lost_planner_is_no_longer_waited_for_until_it_publishes_again() {
        let mut c = core(Timing::Reactive, 10, 1.0);
        c.start();
        c.apply(sample(0.0));
        for k in 0..5u64 {
            let t = k as f64 / RATE;
            c.lockstep_begin(k, Instant::now());
            answer_all_but(&mut c, t, &[]);
            assert_eq!(c.lockstep_ready(k), k == 0 || k >= 3, "tick {k}");
            if !c.lockstep_ready(k) {
                let out = c.lockstep_timeout(k, 0.5);
                assert!(out.planner_missing && out.missing.is_empty(), "{out:?}");
                assert_eq!(
                    out.planner_lost,
                    if k == 2 { Some(1.0) } else { None },
                    "tick {k}: lost after 1 s in total"
                );
            }
            c.lockstep_end(k);
        }
        assert_eq!(c.record.step_timeouts, 2, "two timeouts, then no more waiting");
        assert_eq!(c.planner_liveness.declared.len(), 1);
        assert!((c.planner_liveness.declared[0].t - 0.02).abs() < 1e-12);
        c.lockstep_begin(5, Instant::now());
        answer_all_but(&mut c, 0.05, &[]);
        c.apply(sample(0.05));
        assert!(!c.planner_liveness.is_dead(PLANNER), "a current sample: waited for again");
        assert!(c.lockstep_ready(5));
        c.lockstep_end(5);
        c.lockstep_begin(6, Instant::now());
        answer_all_but(&mut c, 0.06, &[]);
        assert!(!c.lockstep_ready(6), "waited for again");
        let out = c.lockstep_timeout(6, 0.5);
        // the budget is for the whole run (as an agent's): spent, so lost again at the next wait
        assert!(out.planner_missing);
        assert_eq!(out.planner_lost, Some(1.5));
    }

    #[test]
    fn late_future_unknown_and_non_finite_commands() {
        let mut c = core(Timing::Predictive, 10, 10.0);
        c.start();
        c.apply(sample(0.0));
        c.apply(sample(0.01));
        c.lockstep_begin(0, Instant::now());
        c.apply(cmd(3, 0.0, 1.0));
        c.apply(cmd(3, 0.01, 2.0)); // predictive: the command for t_1 is held back
        assert_eq!(c.world.command_stamp(3), Some(0.0));
        assert_eq!(c.newest_command(3), Some(0.01));
        c.apply(cmd(3, 0.02, 3.0)); // beyond the lookahead
        c.apply(cmd(42, 0.0, 1.0)); // no such agent
        c.apply(cmd(4, 0.0, f64::NAN));
        assert_eq!(c.record.rejected, 3);
        answer_all_but(&mut c, 0.0, &[3]);
        answer_all_but(&mut c, 0.01, &[3]);
        assert!(c.lockstep_ready(0));
        let x = c.world.state(3).unwrap()[0];
        c.lockstep_end(0);
        assert!((c.world.state(3).unwrap()[0] - (x + 0.01)).abs() < 1e-12, "u = 1 over period 0, not the held-back 2");
        c.lockstep_begin(1, Instant::now());
        assert_eq!(c.world.command_stamp(3), Some(0.01), "promoted at its stamp");
        c.apply(cmd(3, 0.0, 9.0)); // older than the held one: late, not applied
        assert_eq!((c.record.late, c.world.command_stamp(3)), (1, Some(0.01)));
    }

    #[test]
    fn realtime_counts_misses_per_second_and_tick0_goes_out_once() {
        let mut c = core(Timing::Predictive, 3, 10.0);
        c.start();
        c.apply(sample(0.0));
        c.apply(sample(0.01));
        let f0 = c.realtime_tick0(Instant::now());
        assert_eq!(f0.step, 0);
        answer_all_but(&mut c, 0.0, &[]);
        answer_all_but(&mut c, 0.01, &[7]);
        assert!(!c.realtime_tick0_ready());
        c.apply(cmd(7, 0.01, 1.0));
        assert!(c.realtime_tick0_ready());
        let s0 = c.realtime_substep(0, Instant::now());
        assert_eq!(s0.tick, Some(0));
        assert!(s0.sensors.is_none(), "tick 0's sensors went out before the pacing");
        assert!(s0.state.is_some() && !s0.done);
        assert_eq!(c.realtime_substep(1, Instant::now()).tick, None, "2 substeps a tick");
        // tick 1: every command for t_1 is in; nobody has sent one for t_2
        let s2 = c.realtime_substep(2, Instant::now());
        assert_eq!(s2.tick, Some(1));
        assert!(s2.sensors.is_some());
        assert_eq!(c.record.missed, 0);
        c.realtime_substep(3, Instant::now());
        c.realtime_substep(4, Instant::now());
        assert_eq!(c.record.missed, 9, "tick 2: all nine commands for t_2 missing");
        assert_eq!(c.record.missed_per_second, vec![9]);
        c.realtime_substep(5, Instant::now());
        let end = c.realtime_substep(6, Instant::now());
        assert!(end.done && end.sensors.is_none());
        assert_eq!(c.record.summary.samples(), 4, "ticks 0..=3 recorded");
    }

    #[test]
    fn samples_of_an_old_session_are_dropped_once_the_world_runs() {
        let mut c = core(Timing::Reactive, 10, 10.0);
        // before the start a planner sample of any stamp is taken (a planner that kept its clock)
        c.apply(sample(500.0));
        assert!(c.has_maneuver());
        c.start();
        c.apply(sample(0.0));
        c.apply(sample(400.0)); // in the future of the running world: rejected
        assert_eq!(c.record.rejected, 1);
        c.lockstep_begin(0, Instant::now());
        answer_all_but(&mut c, 0.0, &[]);
        assert!(c.lockstep_ready(0));
        assert_eq!(c.maneuvers.len(), 1, "the old session's 500 s sample was dropped at tick 0");
        assert_eq!(c.maneuvers[0].stamp, 0.0);
    }

    // ---- platforms ----

    use formation_core::platform::{self as pf, Platform, PlatformKind, PlatformState};

    /// The paper's example with agent 3 a diff drive (offset 0.25 m, v_max 0.5 m/s, base heading
    /// 0.7 rad behind its formation point) and agent 4 an omni base; the rest single integrators.
    fn platform_core(timing: Timing, steps: u64, substeps: u32) -> WorldCore {
        let p = WorldParams {
            formation_file: concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml").into(),
            ..WorldParams::default()
        };
        let st = Settings::new(p).unwrap();
        let c = crate::shell::setup(&st).unwrap();
        let ids = c.world.ids().to_vec();
        let platforms: Vec<Platform> = ids
            .iter()
            .map(|&id| match id {
                3 => Platform { offset: 0.25, v_max: Some(0.5), ..Platform::of_kind(PlatformKind::DiffDrivePayload) },
                4 => Platform::of_kind(PlatformKind::Omni),
                _ => Platform::default(),
            })
            .collect();
        let states: Vec<PlatformState> = ids
            .iter()
            .zip(&platforms)
            .map(|(&id, p)| {
                let g = c.world.state(id).unwrap();
                pf::platform_state(p, &g, if id == 3 { 0.7 } else { g.z })
            })
            .collect();
        let world = c.world.with_platforms(platforms, states);
        WorldCore::new(
            world,
            Sensors::new(Imperfections::default(), true),
            0.0,
            CoreConfig { rate: RATE, steps, timing, substeps, state_every: 1, dead_after: 10.0 },
        )
    }

    fn base_cmd(id: AgentId, stamp: f64, command: BaseCommand, scale: f64) -> Event {
        Event::Platform { id, stamp, command, scale, received: Instant::now() }
    }

    /// Every agent's command of tick k: the single integrators u = 1 along x, the bases a turning
    /// command that changes every tick (agent 3 saturated on odd ticks).
    fn answer_tick(c: &mut WorldCore, k: u64) -> BaseCommand {
        let t = k as f64 / RATE;
        let dd = BaseCommand { linear_x: 0.4, linear_y: 0.0, angular_z: 1.5 - 0.2 * k as f64, payload_rate: 0.3 };
        let omni = BaseCommand { linear_x: 0.2, linear_y: -0.1, angular_z: 0.8, payload_rate: 0.0 };
        for id in c.world.ids().to_vec() {
            match id {
                3 => c.apply(base_cmd(3, t, dd, if k % 2 == 1 { 0.5 } else { 1.0 })),
                4 => c.apply(base_cmd(4, t, omni, 1.0)),
                _ => c.apply(cmd(id, t, 1.0)),
            }
        }
        dd
    }

    #[test]
    fn a_diff_drive_integrates_as_the_platform_model_step_for_step() {
        let steps = 6;
        let mut c = platform_core(Timing::Reactive, steps, 1);
        c.start();
        let p3 = *c.world.platform(3).unwrap();
        let mut x = c.world.platform_state(3).unwrap();
        assert_eq!(x.psi, 0.7);
        let g0 = c.world.state(3).unwrap();
        assert!((pf::formation_state(&p3, &x) - g0).norm() == 0.0, "g is the formation point");
        let si0 = c.world.state(5).unwrap();
        for k in 0..=steps {
            let f = c.lockstep_begin(k, Instant::now());
            assert_eq!(f.bases.len(), 9, "every agent's base with the sensors");
            let b3 = f.bases.iter().find(|b| b.agent == 3).unwrap();
            assert_eq!(b3.state, x, "tick {k}: the world's base state is the model's, bit for bit");
            assert_eq!(c.world.state(3).unwrap(), pf::formation_state(&p3, &x));
            c.apply(sample(k as f64 / RATE));
            let dd = answer_tick(&mut c, k);
            assert!(c.lockstep_ready(k));
            // the measured relative velocities: each base's command's rate at its current heading
            let omni = BaseCommand { linear_x: 0.2, linear_y: -0.1, angular_z: 0.8, payload_rate: 0.0 };
            let p4 = *c.world.platform(4).unwrap();
            let u_of = |id: AgentId| match id {
                3 => pf::from_command(&p3, x.psi, &dd),
                4 => pf::from_command(&p4, c.world.platform_state(4).unwrap().psi, &omni),
                _ => Vector3::new(1.0, 0.0, 0.0),
            };
            let rel = c.world.relatives();
            assert!(rel.iter().any(|r| r.target == 3 || r.observer == 3));
            for r in &rel {
                assert!((r.velocity - (u_of(r.target) - u_of(r.observer))).norm() < 1e-15, "tick {k}: {r:?}");
            }
            c.lockstep_end(k);
            if k < steps {
                x = pf::integrate(&p3, &x, &dd, 1.0 / RATE);
            }
        }
        // single integrators unchanged: g += u·h, bit for bit
        let mut si = si0;
        for _ in 0..steps {
            si += Vector3::new(1.0, 0.0, 0.0) * (1.0 / RATE);
        }
        assert_eq!(c.world.state(5).unwrap(), si);
        // agent 3 saturated on ticks 1, 3, 5 (scale 0.5); nobody else
        assert_eq!((c.record.control_ticks, c.record.saturated_ticks), (6, 3));
        assert_eq!(c.record.saturated_by_agent, BTreeMap::from([(3, 3)]));
        let st = Settings::new(WorldParams {
            formation_file: concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml").into(),
            ..WorldParams::default()
        })
        .unwrap();
        let s = c.summary(&st, InboxCounts::default(), 1.0, false).unwrap();
        assert_eq!(s.extra["control_ticks"], 6);
        assert_eq!(s.extra["saturated_ticks"], 3);
        assert_eq!(s.extra["saturated_ticks_by_agent"]["3"], 3);
        assert_eq!(s.extra["saturated_ticks_by_agent"]["5"], 0);
        assert_eq!(s.extra["platform"]["3"], "diff_drive_payload");
        assert_eq!(s.extra["platforms"]["3"]["offset"], 0.25);
    }

    #[test]
    fn realtime_substeps_compose_the_exact_arc() {
        let mut c = platform_core(Timing::Reactive, 3, 7);
        c.start();
        c.apply(sample(0.0));
        c.apply(sample(0.01));
        let p3 = *c.world.platform(3).unwrap();
        let p4 = *c.world.platform(4).unwrap();
        let (x3, x4) = (c.world.platform_state(3).unwrap(), c.world.platform_state(4).unwrap());
        let dd = answer_tick(&mut c, 0); // stamped t_0 = the world's time: held at once
        let omni = BaseCommand { linear_x: 0.2, linear_y: -0.1, angular_z: 0.8, payload_rate: 0.0 };
        let s0 = c.realtime_substep(0, Instant::now());
        assert_eq!(s0.tick, Some(0));
        assert_eq!(s0.sensors.as_ref().unwrap().bases.len(), 9);
        let h = 1.0 / RATE;
        for j in 1..7 {
            assert_eq!(c.realtime_substep(j, Instant::now()).tick, None, "7 substeps a tick");
        }
        // one tick of 7 substeps against one exact arc over h
        let one3 = pf::integrate(&p3, &x3, &dd, h);
        let one4 = pf::integrate(&p4, &x4, &omni, h);
        let (g3, g4) = (c.world.platform_state(3).unwrap(), c.world.platform_state(4).unwrap());
        for (got, want) in [(g3, one3), (g4, one4)] {
            let d = [got.x - want.x, got.y - want.y, got.psi - want.psi, got.phi - want.phi];
            assert!(d.iter().all(|v| v.abs() < 1e-12), "7 substeps vs one arc: {d:?}");
        }
        assert!((c.world.state(3).unwrap() - pf::formation_state(&p3, &one3)).norm() < 1e-12);
        assert!((g3.psi - x3.psi).abs() > 1e-3, "the base turned");
        assert_eq!(c.record.saturated_ticks, 0, "tick 0's commands were within their limits");
    }

    #[test]
    fn a_command_for_the_wrong_platform_is_rejected() {
        let mut c = platform_core(Timing::Reactive, 3, 1);
        c.start();
        c.apply(sample(0.0));
        c.lockstep_begin(0, Instant::now());
        c.apply(cmd(3, 0.0, 1.0)); // a velocity for the diff drive
        c.apply(base_cmd(5, 0.0, BaseCommand::default(), 1.0)); // a base command for a single integrator
        c.apply(base_cmd(3, 0.0, BaseCommand { linear_x: f64::NAN, ..Default::default() }, 1.0));
        c.apply(base_cmd(3, 0.0, BaseCommand::default(), 0.0));
        assert_eq!(c.record.rejected, 4);
        assert_eq!(c.world.command_stamp(3), None);
        assert_eq!(
            c.world.check(3, &Command::Velocity(Vector3::zeros())).unwrap_err().to_string(),
            "agent 3: a world-frame velocity (cmd_vel_stamped) for a diff_drive_payload platform (it takes a base command on platform_cmd)"
        );
    }

    #[test]
    fn a_single_integrator_on_its_limit_counts_as_saturated() {
        let p = Platform { v_max: Some(0.5), omega_max: Some(1.0), ..Platform::default() };
        assert!(crate::on_limit(&p, &Vector3::new(0.3, 0.4, 0.0)));
        assert!(crate::on_limit(&p, &Vector3::new(0.0, 0.0, -1.0)));
        assert!(!crate::on_limit(&p, &Vector3::new(0.3, 0.39, 0.9)));
        assert!(!crate::on_limit(&Platform::default(), &Vector3::new(1e9, 0.0, 0.0)), "no limits");
    }

    #[test]
    fn trajectory_csv_has_the_platform_columns_with_bases() {
        let dir = std::env::temp_dir().join(format!("world-core-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("trajectory.csv");
        let c = platform_core(Timing::Reactive, 2, 1);
        let ids = c.world.ids().to_vec();
        let csv = TrajectoryCsv::create_with_platform(&path, &ids, c.world.has_bases()).unwrap();
        let mut c = c.with_record(SummaryBuilder::new((0.0, 1.0)), Some(csv));
        c.start();
        for k in 0..=2 {
            c.lockstep_begin(k, Instant::now());
            c.apply(sample(k as f64 / RATE));
            answer_tick(&mut c, k);
            c.lockstep_end(k);
        }
        let x3 = c.world.platform_state(3).unwrap();
        c.record.csv.take().unwrap().finish().unwrap();
        let ((ids2, t, _, _), pf) = formation_core::summary::read_trajectory_csv_with_platform(&path).unwrap();
        assert_eq!((ids2, t.len()), (ids.clone(), 3));
        let pf = pf.expect("platform columns");
        let i3 = ids.iter().position(|&k| k == 3).unwrap();
        assert_eq!(pf[2][i3], [x3.psi, x3.phi], "agent 3's ψ and payload yaw at the last tick, as integrated");
        assert_ne!(x3.psi, x3.phi);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn stamp_ordered_insert_replaces_equal_stamps() {
        let mut q: VecDeque<(f64, u8)> = VecDeque::new();
        for (s, v) in [(0.02, 1), (0.0, 2), (0.01, 3), (0.01, 4)] {
            insert_by_stamp(&mut q, (s, v), |e| e.0);
        }
        assert_eq!(q.into_iter().collect::<Vec<_>>(), vec![(0.0, 2), (0.01, 4), (0.02, 1)]);
    }
}
