//! Online reconfiguration of the sensing graph (issue 19): the team re-forms when agents are
//! lost for good — the paper's open problem (Section "Impact of Practical Factors on the Sensing
//! Graph": "online graph reconfiguration would be required").
//!
//! Everything here is pure (no ROS, no clock); the nodes carry it:
//!
//! * [`redesign`]: the survivors' design. Their nominal poses are unchanged; the sensing graph is
//!   built anew by the library's designer ([`crate::sensing_design::design_graph`]); θ is kept
//!   when the designer finds an admissible graph at it, else re-chosen (`theta: auto`) and said
//!   so; a lost leader is replaced by the surviving follower marked `gps: true` nearest to it.
//!   Refusals ([`Refusal`]) name why no design exists (too few agents, no GPS follower, the
//!   designer's reason).
//! * [`Supervisor`]: the one place that decides. Evidence in ([`Evidence`]: an agent silent, a
//!   follower's input stale), a [`Decision`] out: a new design to announce (an [`Announcement`]:
//!   epoch, fingerprint, the tick it applies from, every member's parameters), a safe stop with
//!   its reason, or nothing yet (and why).
//! * [`Announcement::accept_for`]: what every node checks before it switches — a stale epoch, a
//!   fingerprint that is not its parameters', parameters that do not match their own graph, or a
//!   switch tick already past are rejected ([`Rejection`], naming what is wrong).
//! * [`ReconfigSchedule`] and [`simulate_reconfig`]: the centralized reference across switches
//!   (sampled law), so a lockstep run can be compared with it.
//!
//! Semantics of a loss at tick `lost_at` switched at tick `switch_at` (≥ `lost_at`): from
//! `lost_at` on, a lost agent is held still (its process is gone; its base's command timeout
//! stops it) and stays where it is (still sensed by the world as a body, no longer part of the
//! formation). On the degraded ticks `lost_at ≤ t_k < switch_at`, every agent whose command needs
//! a lost agent's messages ([`dependents`]: with the tracking law, every follower whose sweep
//! passes through it; with the gain law none — it needs only measured relative poses) commands
//! zero (the fail-safe stop), the others run the old law. From `switch_at` on, the survivors run
//! the new design from their current states.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::config::{AgentId, FormationFile, InitialSpec, LawKind, ShapeFile, ShapeSpec, ThetaSpec};
use crate::design::Design;
use crate::error::FormationError;
use crate::geometry::wrap_angle;
use crate::maneuver::Maneuver;
use crate::params::{design_fingerprint, AgentParams};
use crate::sensing_design::design_graph_avoiding;
pub use crate::sensing_design::{edge, Edge};
use crate::sim::{Simulator, Trajectory, YawModel};

/// Why no design exists for the survivors (the team stops safely and says this).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Refusal {
    #[error("agent {0} is not a member of the team")]
    UnknownAgent(AgentId),
    #[error("agent {0} is not a spare of this formation (`formation.spares`)")]
    NotASpare(AgentId),
    #[error("the new team breaks a constraint: {0}")]
    Constraint(String),
    #[error("{left} agent(s) would be left ({survivors:?}): a formation needs two leaders and at least one follower")]
    TooFew { left: usize, survivors: Vec<AgentId> },
    #[error("leader {leader} is lost and no surviving follower is marked `gps: true` to take its place")]
    NoGpsFollower { leader: AgentId },
    #[error("no admissible design for the survivors {survivors:?}: {reason}")]
    NoDesign { survivors: Vec<AgentId>, reason: String },
}

/// The survivors' design ([`redesign`]).
#[derive(Debug, Clone)]
pub struct Redesign {
    /// Every agent lost so far (not only the latest).
    pub lost: BTreeSet<AgentId>,
    /// Every sensing pair lost so far between members: no member senses the other through it.
    pub lost_edges: BTreeSet<Edge>,
    /// Every spare that joined so far (a member unless also lost).
    pub joined: BTreeSet<AgentId>,
    /// The survivors' formation file (what `formation check` accepts; the designer's graph).
    pub file: FormationFile,
    pub design: Design,
    /// [`design_fingerprint`] of every member's parameters.
    pub fingerprint: u64,
    /// θ of the previous design kept (else the designer chose another; see `notes`).
    pub theta_kept: bool,
    /// (lost leader, the follower promoted in its place).
    pub promoted: Vec<(AgentId, AgentId)>,
    /// What a user should read: θ re-chosen, a leader promoted.
    pub notes: Vec<String>,
}

impl Redesign {
    /// The same team at control rate `rate` (a rate step, issue 21): the design rebuilt from the
    /// file at that rate (its sampled laws checked at h = 1 / `rate`), the fingerprint with it.
    pub fn at_rate(mut self, rate: f64) -> Result<Redesign, FormationError> {
        if (self.design.control_rate - rate).abs() <= 1e-12 * rate.abs().max(1.0) {
            return Ok(self);
        }
        self.file.formation.control_rate = rate;
        self.design = Design::new(&self.file)?;
        self.fingerprint = crate::params::fingerprint_of(&self.design)?;
        Ok(self)
    }

    /// Every member's parameters, by id.
    pub fn params(&self) -> Result<BTreeMap<AgentId, AgentParams>, FormationError> {
        self.design.ids.iter().map(|&k| Ok((k, self.design.agent_params(k)?))).collect()
    }
}

/// The running team's design at control rate `rate` (a rate step, issue 21): `file` (the
/// running design's own file, its sensing graph as it is) at that rate, its sampled laws checked
/// at h = 1 / `rate`. The same members, graph and θ; only `control_rate` and so the fingerprint
/// change.
pub fn rate_step(
    file: &FormationFile,
    lost: &BTreeSet<AgentId>,
    lost_edges: &BTreeSet<Edge>,
    joined: &BTreeSet<AgentId>,
    rate: f64,
) -> Result<Redesign, FormationError> {
    let mut file = file.clone();
    let from = file.formation.control_rate;
    file.formation.control_rate = rate;
    let design = Design::new(&file)?;
    Ok(Redesign {
        lost: lost.clone(),
        lost_edges: lost_edges.clone(),
        joined: joined.clone(),
        fingerprint: crate::params::fingerprint_of(&design)?,
        file,
        design,
        theta_kept: true,
        promoted: vec![],
        notes: vec![format!("control rate {from} Hz -> {rate} Hz (the same design)")],
    })
}

/// `base` without the agents in `lost`: every per-agent entry (initial state, heading, platform)
/// of a lost agent dropped. The sensing graph is left as it is (it still names them).
fn without(base: &FormationFile, lost: &BTreeSet<AgentId>) -> FormationFile {
    let mut f = base.clone();
    f.formation.agents.retain(|a| !lost.contains(&a.id));
    f.platform.agents.retain(|k, _| !lost.contains(k));
    if let Some(sc) = &mut f.scenario {
        sc.initial_headings.retain(|k, _| !lost.contains(k));
        if let InitialSpec::Explicit(m) = &mut sc.initial {
            m.retain(|k, _| !lost.contains(k));
        }
    }
    f
}

/// `base` with the spares in `joined` as members (their nominal poses; with an explicit
/// `scenario.initial`, their `start` as their initial state) and no longer spares.
pub fn with_joined(base: &FormationFile, joined: &BTreeSet<AgentId>) -> Result<FormationFile, Refusal> {
    let mut f = base.clone();
    for &k in joined {
        let Some(i) = f.formation.spares.iter().position(|s| s.id == k) else {
            return Err(Refusal::NotASpare(k));
        };
        let spare = f.formation.spares.remove(i);
        f.formation.agents.push(spare.agent());
        if let Some(InitialSpec::Explicit(m)) = f.scenario.as_mut().map(|sc| &mut sc.initial) {
            m.insert(k, spare.start_state().map(crate::config::Real));
        }
    }
    Ok(f)
}

/// The survivors' design when the agents in `lost` (every one lost so far) are gone from `base`
/// (the team as first designed). θ: `base`'s designed θ if admissible for the survivors, else
/// re-chosen. See the module documentation.
pub fn redesign(base: &FormationFile, lost: &BTreeSet<AgentId>) -> Result<Redesign, Refusal> {
    redesign_avoiding(base, lost, &BTreeSet::new())
}

/// [`redesign`] where, besides the agents in `lost`, the sensing pairs in `lost_edges` are gone
/// (a line of sight occluded, a pair out of sensing range): the designer builds a graph in which
/// neither agent of such a pair senses the other. Pairs with a lost agent are dropped (moot).
pub fn redesign_avoiding(
    base: &FormationFile,
    lost: &BTreeSet<AgentId>,
    lost_edges: &BTreeSet<Edge>,
) -> Result<Redesign, Refusal> {
    redesign_team(base, lost, lost_edges, &BTreeSet::new())
}

/// [`redesign_avoiding`] where the spares in `joined` (every one joined so far) are members too
/// (issue 19, joining): the designer builds the graph for the team as launched plus them, minus
/// `lost`. θ: `base`'s designed θ if admissible for that team, else re-chosen.
pub fn redesign_team(
    base_launched: &FormationFile,
    lost: &BTreeSet<AgentId>,
    lost_edges: &BTreeSet<Edge>,
    joined: &BTreeSet<AgentId>,
) -> Result<Redesign, Refusal> {
    let base = &with_joined(base_launched, joined)?;
    let ids = base.agent_ids();
    if let Some(&k) = lost.iter().chain(lost_edges.iter().flatten()).find(|k| !ids.contains(k)) {
        return Err(Refusal::UnknownAgent(k));
    }
    let lost_edges: BTreeSet<Edge> =
        lost_edges.iter().filter(|e| !lost.contains(&e[0]) && !lost.contains(&e[1])).copied().collect();
    let survivors: Vec<AgentId> = ids.iter().copied().filter(|k| !lost.contains(k)).collect();
    if survivors.len() < 3 {
        return Err(Refusal::TooFew { left: survivors.len(), survivors });
    }
    let choices = leader_choices(base, lost)?;
    let theta0 = Design::new(base_launched)
        .map_err(|e| Refusal::NoDesign { survivors: survivors.clone(), reason: format!("the team's own design: {e}") })?
        .theta;
    let rest = without(base, lost);
    let mut last_reason = String::new();
    for &a in &choices[0] {
        for &b in &choices[1] {
            if a == b {
                continue;
            }
            match design_for(&rest, [a, b], theta0, &lost_edges) {
                Ok((file, design, theta_kept)) => {
                    let all: Result<Vec<AgentParams>, _> = design.ids.iter().map(|&k| design.agent_params(k)).collect();
                    let all =
                        all.map_err(|e| Refusal::NoDesign { survivors: survivors.clone(), reason: e.to_string() })?;
                    let mut promoted = Vec::new();
                    let mut notes = Vec::new();
                    for (&old, new) in base.formation.leaders.iter().zip([a, b]) {
                        if old != new {
                            promoted.push((old, new));
                            notes.push(format!("leader {old} lost: follower {new} (gps: true) promoted to leader"));
                        }
                    }
                    for &k in joined.iter().filter(|k| !lost.contains(k)) {
                        notes.push(format!("spare {k} joined"));
                    }
                    if !theta_kept {
                        notes.push(format!(
                            "theta {theta0} is not admissible for the survivors: re-chosen as {}",
                            design.theta
                        ));
                    }
                    return Ok(Redesign {
                        lost: lost.clone(),
                        lost_edges: lost_edges.clone(),
                        joined: joined.clone(),
                        fingerprint: design_fingerprint(&all),
                        file,
                        design,
                        theta_kept,
                        promoted,
                        notes,
                    });
                }
                Err(e) => last_reason = e.to_string(),
            }
        }
    }
    Err(Refusal::NoDesign { survivors, reason: last_reason })
}

/// The leaders' candidates: each surviving leader itself, each lost one the surviving `gps: true`
/// followers, nearest first.
fn leader_choices(base: &FormationFile, lost: &BTreeSet<AgentId>) -> Result<Vec<Vec<AgentId>>, Refusal> {
    let nominal = |k: AgentId| base.formation.agents.iter().find(|a| a.id == k).map(|a| (a.x.0, a.y.0));
    // The leaders: the surviving ones, each lost one replaced by a GPS follower (nearest first).
    let mut choices: Vec<Vec<AgentId>> = Vec::new();
    for &l in &base.formation.leaders {
        if !lost.contains(&l) {
            choices.push(vec![l]);
            continue;
        }
        let (lx, ly) = nominal(l).expect("a leader is a listed agent");
        let mut cands: Vec<(f64, AgentId)> = base
            .formation
            .agents
            .iter()
            .filter(|a| a.gps && !lost.contains(&a.id) && !base.formation.leaders.contains(&a.id))
            .map(|a| ((a.x.0 - lx).hypot(a.y.0 - ly), a.id))
            .collect();
        cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        if cands.is_empty() {
            return Err(Refusal::NoGpsFollower { leader: l });
        }
        choices.push(cands.into_iter().map(|c| c.1).collect());
    }
    Ok(choices)
}

/// Design `rest` (the survivors) with leaders `leaders`: at θ = `theta0` first, then `auto`.
fn design_for(
    rest: &FormationFile,
    leaders: [AgentId; 2],
    theta0: f64,
    avoid: &BTreeSet<Edge>,
) -> Result<(FormationFile, Design, bool), FormationError> {
    let f = &rest.formation;
    let shape = |theta: ThetaSpec| ShapeFile {
        formation: ShapeSpec {
            agents: f.agents.clone(),
            leaders: leaders.to_vec(),
            theta,
            gains: f.gains,
            law: f.law,
            control_rate: f.control_rate,
            max_range: None,
        },
        scenario: rest.scenario.clone(),
        platform: rest.platform.clone(),
    };
    let (gd, kept) = match design_graph_avoiding(&shape(ThetaSpec::Value(theta0)), avoid) {
        Ok(gd) => (gd, true),
        Err(first) => match design_graph_avoiding(&shape(ThetaSpec::Auto), avoid) {
            Ok(gd) => (gd, false),
            Err(second) => {
                return Err(FormationError::NotAdmissible {
                    reasons: vec![format!("at theta {theta0}: {first}"), format!("with theta auto: {second}")],
                })
            }
        },
    };
    let design = Design::new(&gd.file)?;
    Ok((gd.file, design, kept))
}

/// The followers whose command needs a message of an agent in `lost` under `design` (module
/// documentation): with the tracking law, the sweep of a follower's DEP passes through its inner
/// agents and its entries (and, through an entry's velocity, that entry's own dependencies);
/// with the gain law, a follower needs only measured relative poses. Ascending, `lost` excluded.
pub fn dependents(design: &Design, lost: &BTreeSet<AgentId>) -> BTreeSet<AgentId> {
    if design.law == LawKind::Gain {
        return BTreeSet::new();
    }
    // upstream(k): the agents k's command needs (its DEP's inner agents and entries, and theirs).
    let mut dep_of: BTreeMap<AgentId, usize> = BTreeMap::new();
    for (i, d) in design.deps.iter().enumerate() {
        for &a in &d.inner {
            dep_of.insert(a, i);
        }
    }
    let mut out = BTreeSet::new();
    for k in design.followers() {
        if lost.contains(&k) {
            continue;
        }
        let mut seen = BTreeSet::new();
        let mut stack = vec![k];
        while let Some(a) = stack.pop() {
            if !seen.insert(a) {
                continue;
            }
            if let Some(&i) = dep_of.get(&a) {
                let d = &design.deps[i];
                stack.extend(d.inner.iter().copied());
                stack.extend(d.entries.iter().copied());
            }
        }
        if seen.iter().any(|a| lost.contains(a)) {
            out.insert(k);
        }
    }
    out
}

/// The followers of `design` that sense through a pair in `edges` (they lack that measurement):
/// ascending.
pub fn blind(design: &Design, edges: &BTreeSet<Edge>) -> BTreeSet<AgentId> {
    design
        .followers()
        .into_iter()
        .filter(|&k| design.row(k).is_some_and(|r| r.neighbors.iter().any(|&j| edges.contains(&edge(k, j)))))
        .collect()
}

/// Who stands still on a degraded tick of `design` (module documentation): the agents in
/// `gone` (lost), the followers blind through a pair in `edges`, and every follower whose command
/// needs a message of either ([`dependents`]).
pub fn held_still(design: &Design, gone: &BTreeSet<AgentId>, edges: &BTreeSet<Edge>) -> BTreeSet<AgentId> {
    let mut stop: BTreeSet<AgentId> = gone.iter().copied().filter(|&k| design.index_of(k).is_some()).collect();
    stop.extend(blind(design, edges));
    let more = dependents(design, &stop);
    stop.extend(more);
    stop
}

// ---------------------------------------------------------------------------------------------
// The announcement and what a node checks

/// A design to switch to (what the supervisor publishes, latched).
#[derive(Debug, Clone, PartialEq)]
pub struct Announcement {
    /// 1 for the first re-design; the team as launched is epoch 0.
    pub epoch: u32,
    /// The control tick from which the new design applies (every member switches at it).
    pub apply_tick: u64,
    /// [`design_fingerprint`] of `params`.
    pub fingerprint: u64,
    pub leaders: [AgentId; 2],
    /// Every agent lost so far.
    pub lost: Vec<AgentId>,
    /// Every sensing pair lost so far (no member senses the other through it).
    pub lost_edges: Vec<Edge>,
    /// θ of the new design, and whether it is the previous one.
    pub theta: f64,
    pub theta_kept: bool,
    /// Every member's parameters (the members are the keys).
    pub params: BTreeMap<AgentId, AgentParams>,
    /// What changed, for a user (θ re-chosen, a leader promoted).
    pub notes: Vec<String>,
}

/// Why a node rejects an announcement (it keeps its current design and logs this).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Rejection {
    #[error("stale epoch {got}: this node already runs epoch {have}")]
    StaleEpoch { got: u32, have: u32 },
    #[error("fingerprint {got} is not the parameters' own ({computed})")]
    WrongFingerprint { got: u64, computed: u64 },
    #[error("agent {agent}: {what}")]
    Graph { agent: AgentId, what: String },
    #[error("apply tick {apply_tick} has passed (this node is at tick {now})")]
    Late { apply_tick: u64, now: u64 },
}

/// What an accepted announcement means for one node.
#[derive(Debug, Clone, PartialEq)]
pub enum Role {
    /// Run these parameters from the apply tick on.
    Member(AgentParams),
    /// Not a member of the new design (declared lost): stop and stay stopped.
    Dropped,
}

impl Announcement {
    /// The announcement of a [`Redesign`].
    pub fn of(r: &Redesign, epoch: u32, apply_tick: u64) -> Result<Announcement, FormationError> {
        Ok(Announcement {
            epoch,
            apply_tick,
            fingerprint: r.fingerprint,
            leaders: r.design.leaders,
            lost: r.lost.iter().copied().collect(),
            lost_edges: r.lost_edges.iter().copied().collect(),
            theta: r.design.theta,
            theta_kept: r.theta_kept,
            params: r.params()?,
            notes: r.notes.clone(),
        })
    }

    /// Self-consistency, as every receiver checks it: the fingerprint is the parameters', each
    /// member's parameters are its own, the leaders are members with leader parameters and the
    /// only ones, every follower's neighbours and sweep partners are other members, no lost agent
    /// is a member.
    pub fn check(&self) -> Result<(), Rejection> {
        let computed = design_fingerprint(self.params.values());
        if computed != self.fingerprint {
            return Err(Rejection::WrongFingerprint { got: self.fingerprint, computed });
        }
        let graph = |agent: AgentId, what: String| Err(Rejection::Graph { agent, what });
        for &l in &self.leaders {
            if !matches!(self.params.get(&l), Some(AgentParams::Leader(_))) {
                return graph(l, "is a leader without leader parameters".into());
            }
        }
        for &k in &self.lost {
            if self.params.contains_key(&k) {
                return graph(k, "is listed as lost and as a member".into());
            }
        }
        for (&k, p) in &self.params {
            if p.agent_id() != k {
                return graph(k, format!("carries the parameters of agent {}", p.agent_id()));
            }
            match p {
                AgentParams::Leader(_) if !self.leaders.contains(&k) => {
                    return graph(k, "has leader parameters but is not a leader".into());
                }
                AgentParams::Leader(_) => {}
                AgentParams::Follower(f) => {
                    let [i, j] = f.neighbors;
                    if i == j || i == k || j == k {
                        return graph(k, format!("senses {i} and {j}: two other agents needed"));
                    }
                    if let Some(e) = [i, j].into_iter().map(|n| edge(k, n)).find(|e| self.lost_edges.contains(e)) {
                        return graph(k, format!("senses through the lost edge {}-{}", e[0], e[1]));
                    }
                    for (what, a) in [
                        ("neighbour", i),
                        ("neighbour", j),
                        ("sweep_left", f.sweep_left),
                        ("sweep_right", f.sweep_right),
                    ] {
                        if !self.params.contains_key(&a) {
                            return graph(k, format!("{what} {a} is not a member of the new design"));
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Node `own`, running epoch `have_epoch` and at tick `now`: switch (its parameters, or
    /// dropped) or reject.
    pub fn accept_for(&self, own: AgentId, have_epoch: u32, now: u64) -> Result<Role, Rejection> {
        if self.epoch <= have_epoch {
            return Err(Rejection::StaleEpoch { got: self.epoch, have: have_epoch });
        }
        self.check()?;
        if self.apply_tick < now {
            return Err(Rejection::Late { apply_tick: self.apply_tick, now });
        }
        Ok(match self.params.get(&own) {
            Some(p) => Role::Member(p.clone()),
            None => Role::Dropped,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// The supervisor

/// What the supervisor learns from the nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evidence {
    /// The agent's node left the ROS graph or stayed silent past the timeout.
    Silent { id: AgentId },
    /// Follower `reporter` says its input from `input` went stale.
    InputStale { reporter: AgentId, input: AgentId },
    /// Follower `reporter` lacks its input from `input` while `input` runs (it said so since the
    /// report): the pair's sensing link is lost (occluded, out of range), not the agent.
    EdgeLost { reporter: AgentId, input: AgentId },
}

/// The supervisor's answer to one piece of evidence.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    /// Announce this design (latched).
    Switch(Box<Announcement>),
    /// No admissible design: the whole team stops safely; the reason goes on the status topic.
    Stop { epoch: u32, reason: Refusal },
    /// Recorded; not enough for a decision yet (why).
    Noted(String),
    /// A spare's join refused (no admissible design with it, or its announced nominal pose is
    /// not the file's): the team runs on as it is; the reason goes on the status topic.
    Declined { id: AgentId, reason: String },
    /// Not evidence about the current team (why).
    Ignored(String),
}

/// The supervisor's knobs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupervisorConfig {
    /// Ticks between the evidence and the switch: the time every node has to receive the
    /// announcement (at 100 Hz, 10 ticks = 0.1 s).
    #[serde(default = "SupervisorConfig::default_margin")]
    pub switch_margin_ticks: u64,
}

impl SupervisorConfig {
    fn default_margin() -> u64 {
        10
    }
}

impl Default for SupervisorConfig {
    fn default() -> Self {
        SupervisorConfig { switch_margin_ticks: Self::default_margin() }
    }
}

/// The one place that decides (module documentation). Pure: evidence and the tick it was seen
/// at in, a [`Decision`] out.
#[derive(Debug, Clone)]
pub struct Supervisor {
    base: FormationFile,
    cfg: SupervisorConfig,
    epoch: u32,
    lost: BTreeSet<AgentId>,
    lost_edges: BTreeSet<Edge>,
    /// spares that joined
    joined: BTreeSet<AgentId>,
    current: Design,
    /// input → the followers that reported it stale (this epoch)
    stale: BTreeMap<AgentId, BTreeSet<AgentId>>,
    stopped: Option<Refusal>,
    /// The control ticks of the running epoch (issue 21: the rate is nominal / stride).
    grid: crate::rate::TickGrid,
    /// The running design's own file (a rate step keeps its graph).
    current_file: FormationFile,
}

impl Supervisor {
    /// The team as launched (epoch 0).
    pub fn new(base: FormationFile, cfg: SupervisorConfig) -> Result<Supervisor, FormationError> {
        let current = Design::new(&base)?;
        Ok(Supervisor {
            base: base.clone(),
            cfg,
            epoch: 0,
            lost: BTreeSet::new(),
            lost_edges: BTreeSet::new(),
            joined: BTreeSet::new(),
            current,
            stale: BTreeMap::new(),
            stopped: None,
            grid: crate::rate::TickGrid::default(),
            current_file: base,
        })
    }

    /// The control ticks of the running epoch (the apply tick of the pending one, once decided).
    pub fn grid(&self) -> crate::rate::TickGrid {
        self.grid
    }

    /// The team's nominal control rate (the file's).
    pub fn nominal_rate(&self) -> f64 {
        self.base.formation.control_rate
    }

    /// The team steps its control rate to nominal / `divisor` (issue 21: [`crate::rate`]'s advice
    /// adopted, or a user's command), seen at tick `tick`: the same team's design at that rate,
    /// applying from a tick of the running grid at least the margin (in the running rate's
    /// ticks) ahead. Declined, the team running on as it is, when the divisor is the running
    /// one or the sampled laws are unstable at that rate.
    pub fn on_rate(&mut self, divisor: u64, tick: u64) -> Decision {
        self.on_rate_at(divisor, tick, 0)
    }

    /// [`Self::on_rate`] applying from tick `at` (a planned step: a user's schedule, announced
    /// ahead), or the first tick of the running grid the margin allows after it.
    pub fn on_rate_at(&mut self, divisor: u64, tick: u64, at: u64) -> Decision {
        if let Some(r) = &self.stopped {
            return Decision::Ignored(format!("the team is stopped: {r}"));
        }
        let divisor = divisor.max(1);
        if divisor == self.grid.stride {
            return Decision::Ignored(format!("the team already runs at 1/{divisor} of its nominal rate"));
        }
        let epoch = self.epoch + 1;
        let apply = self.apply_tick(tick, at);
        let rate = self.nominal_rate() / divisor as f64;
        let proposal = rate_step(&self.current_file, &self.lost, &self.lost_edges, &self.joined, rate)
            .and_then(|r| Announcement::of(&r, epoch, apply).map(|a| (r, a)));
        match proposal {
            Ok((r, a)) => {
                self.current_file = r.file;
                self.commit(self.lost.clone(), self.lost_edges.clone(), self.joined.clone());
                self.grid = crate::rate::TickGrid::new(a.apply_tick, divisor);
                self.current = r.design;
                Decision::Switch(Box::new(a))
            }
            Err(reason) => Decision::Ignored(format!(
                "no step to {} Hz (1/{divisor} of {} Hz): {reason}",
                self.nominal_rate() / divisor as f64,
                self.nominal_rate()
            )),
        }
    }

    pub fn epoch(&self) -> u32 {
        self.epoch
    }

    /// The design the team runs now.
    pub fn current(&self) -> &Design {
        &self.current
    }

    pub fn lost(&self) -> &BTreeSet<AgentId> {
        &self.lost
    }

    /// Every sensing pair declared lost so far.
    pub fn lost_edges(&self) -> &BTreeSet<Edge> {
        &self.lost_edges
    }

    /// The formation's spares (`formation.spares`), joined or not.
    pub fn spares(&self) -> Vec<AgentId> {
        self.base.formation.spares.iter().map(|s| s.id).collect()
    }

    /// Every spare that joined so far.
    pub fn joined(&self) -> &BTreeSet<AgentId> {
        &self.joined
    }

    /// Spare `id` announced itself at control tick `tick`, with the nominal pose it was started
    /// with (`None`: it takes the file's). A new design with it, or why not: not a spare, already
    /// a member, lost before, a pose that is not the file's (each component within 1e-9), a
    /// nominal position that is a member's (their targets coincide for every s and τ), or no
    /// admissible design for the team with it ([`Decision::Declined`]: the team runs on as it
    /// is, unlike a refusal after a loss).
    pub fn on_join(&mut self, id: AgentId, nominal: Option<[f64; 3]>, tick: u64) -> Decision {
        self.on_join_vetted(id, nominal, tick, &|_| Ok(()))
    }

    /// [`Supervisor::on_join`] where `vet` has the last word on the new team's design (the
    /// planner's constraints for the maneuver it runs: collision, range); its `Err` declines.
    pub fn on_join_vetted(
        &mut self,
        id: AgentId,
        nominal: Option<[f64; 3]>,
        tick: u64,
        vet: &dyn Fn(&Redesign) -> Result<(), Refusal>,
    ) -> Decision {
        if let Some(r) = &self.stopped {
            return Decision::Ignored(format!("the team is stopped: {r}"));
        }
        if self.current.index_of(id).is_some() {
            return Decision::Ignored(format!("agent {id} is already a member of epoch {}", self.epoch));
        }
        if self.lost.contains(&id) {
            return Decision::Ignored(format!("agent {id} was lost for good; it does not join again"));
        }
        let Some(spare) = self.base.formation.spares.iter().find(|s| s.id == id) else {
            return Decision::Declined { id, reason: Refusal::NotASpare(id).to_string() };
        };
        if let Some(p) = nominal {
            let file = [spare.x.0, spare.y.0, spare.phi.0];
            if p.iter().zip(&file).any(|(a, b)| !((a - b).abs() <= 1e-9)) {
                return Decision::Declined {
                    id,
                    reason: format!("announced nominal pose {p:?} is not the file's {file:?}"),
                };
            }
        }
        let same_place = self
            .current
            .ids
            .iter()
            .zip(&self.current.nominal)
            .find(|(_, p)| (p[0] - spare.x.0).hypot(p[1] - spare.y.0) < 1e-6);
        if let Some((k, _)) = same_place {
            return Decision::Declined {
                id,
                reason: format!(
                    "its nominal position ({}, {}) is agent {k}'s: their targets coincide for every s and tau (a collision)",
                    spare.x.0, spare.y.0
                ),
            };
        }
        let mut joined = self.joined.clone();
        joined.insert(id);
        let proposal = self.propose(&self.lost, &self.lost_edges, &joined, tick);
        match proposal.and_then(|(r, a)| vet(&r).map(|()| (r, a))) {
            Ok((r, a)) => {
                self.commit(self.lost.clone(), self.lost_edges.clone(), joined);
                self.grid = crate::rate::TickGrid::new(a.apply_tick, self.grid.stride);
                self.current_file = r.file;
                self.current = r.design;
                Decision::Switch(Box::new(a))
            }
            Err(reason) => Decision::Declined { id, reason: reason.to_string() },
        }
    }

    /// Why the team stopped, once it has.
    pub fn stopped(&self) -> Option<&Refusal> {
        self.stopped.as_ref()
    }

    /// One piece of evidence, seen at control tick `tick`.
    pub fn on_evidence(&mut self, ev: Evidence, tick: u64) -> Decision {
        if let Some(r) = &self.stopped {
            return Decision::Ignored(format!("the team is stopped: {r}"));
        }
        let member = |k: AgentId| self.current.index_of(k).is_some();
        let senses = |k: AgentId, j: AgentId| self.current.row(k).is_some_and(|r| r.neighbors.contains(&j));
        let lost_now = match ev {
            Evidence::EdgeLost { reporter, input } => {
                if !member(reporter) || !member(input) {
                    return Decision::Ignored(format!(
                        "follower {reporter} reporting the link to {input}: not both members of epoch {}",
                        self.epoch
                    ));
                }
                if !senses(reporter, input) {
                    return Decision::Ignored(format!("follower {reporter} does not sense agent {input}"));
                }
                let mut edges = self.lost_edges.clone();
                edges.insert(edge(reporter, input));
                return self.decide(self.lost.clone(), edges, tick);
            }
            Evidence::Silent { id } if !member(id) => {
                return Decision::Ignored(format!("agent {id} is not a member of epoch {}", self.epoch));
            }
            Evidence::Silent { id } => id,
            Evidence::InputStale { reporter, input } => {
                if !member(reporter) || !member(input) {
                    return Decision::Ignored(format!(
                        "follower {reporter} reporting input {input}: not both members of epoch {}",
                        self.epoch
                    ));
                }
                let observers: BTreeSet<AgentId> =
                    self.current.followers().into_iter().filter(|&f| senses(f, input)).collect();
                if !observers.contains(&reporter) {
                    return Decision::Ignored(format!("follower {reporter} does not sense agent {input}"));
                }
                let seen = self.stale.entry(input).or_default();
                seen.insert(reporter);
                if *seen != observers {
                    let missing: Vec<AgentId> = observers.difference(seen).copied().collect();
                    return Decision::Noted(format!(
                        "agent {input} stale at follower(s) {:?}; waiting for {missing:?} (all of its observers) before declaring it lost",
                        seen.iter().collect::<Vec<_>>()
                    ));
                }
                input
            }
        };
        let mut lost = self.lost.clone();
        lost.insert(lost_now);
        self.decide(lost, self.lost_edges.clone(), tick)
    }

    /// The next epoch's design and announcement for this team (nothing changed yet).
    fn propose(
        &self,
        lost: &BTreeSet<AgentId>,
        lost_edges: &BTreeSet<Edge>,
        joined: &BTreeSet<AgentId>,
        tick: u64,
    ) -> Result<(Redesign, Announcement), Refusal> {
        self.propose_at(lost, lost_edges, joined, self.grid.stride, tick)
    }

    /// The apply tick of a decision at `tick`: a tick of the running grid, `switch_margin_ticks`
    /// of the running rate later, and not before `at`.
    fn apply_tick(&self, tick: u64, at: u64) -> u64 {
        self.grid.at_or_after((tick + self.cfg.switch_margin_ticks * self.grid.stride).max(at))
    }

    /// [`Self::propose`] at nominal rate / `divisor`. The apply tick is a tick of the running
    /// grid, `switch_margin_ticks` of the running rate after `tick`.
    fn propose_at(
        &self,
        lost: &BTreeSet<AgentId>,
        lost_edges: &BTreeSet<Edge>,
        joined: &BTreeSet<AgentId>,
        divisor: u64,
        tick: u64,
    ) -> Result<(Redesign, Announcement), Refusal> {
        let epoch = self.epoch + 1;
        let apply = self.apply_tick(tick, 0);
        let rate = self.nominal_rate() / divisor as f64;
        let no = |e: FormationError| Refusal::NoDesign { survivors: vec![], reason: e.to_string() };
        redesign_team(&self.base, lost, lost_edges, joined).and_then(|r| {
            let r = r.at_rate(rate).map_err(no)?;
            Announcement::of(&r, epoch, apply).map(|a| (r, a)).map_err(no)
        })
    }

    /// Enter the next epoch with this team.
    fn commit(&mut self, lost: BTreeSet<AgentId>, lost_edges: BTreeSet<Edge>, joined: BTreeSet<AgentId>) {
        self.epoch += 1;
        self.lost_edges = lost_edges.into_iter().filter(|e| !lost.contains(&e[0]) && !lost.contains(&e[1])).collect();
        self.lost = lost;
        self.joined = joined;
        self.stale.clear();
    }

    /// The next epoch without `lost` and `lost_edges` (everything lost so far).
    fn decide(&mut self, lost: BTreeSet<AgentId>, lost_edges: BTreeSet<Edge>, tick: u64) -> Decision {
        let out = self.propose(&lost, &lost_edges, &self.joined, tick);
        self.commit(lost, lost_edges, self.joined.clone());
        match out {
            Ok((r, a)) => {
                self.grid = crate::rate::TickGrid::new(a.apply_tick, self.grid.stride);
                self.current_file = r.file;
                self.current = r.design;
                Decision::Switch(Box::new(a))
            }
            Err(reason) => {
                self.stopped = Some(reason.clone());
                Decision::Stop { epoch: self.epoch, reason }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The centralized reference across switches

/// Agents lost at one tick and the tick the survivors' design applies from.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Loss {
    /// The agents lost (their processes gone for good).
    #[serde(default)]
    pub lose: Vec<AgentId>,
    /// The sensing pairs lost (`[a, b]`: neither senses the other from `lost_at_tick` on).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lose_edges: Vec<Edge>,
    /// First tick without them.
    pub lost_at_tick: u64,
    /// First tick of the new design (≥ `lost_at_tick`); default: `lost_at_tick`.
    #[serde(default)]
    pub switch_at_tick: Option<u64>,
}

impl Loss {
    pub fn switch_tick(&self) -> u64 {
        self.switch_at_tick.unwrap_or(self.lost_at_tick)
    }
}

/// A reconfiguration schedule: `formation simulate --reconfigure FILE` (YAML `losses: [...]`).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReconfigSchedule {
    #[serde(default)]
    pub losses: Vec<Loss>,
    /// Sensing edges the world lost (out of sight) and the tick of each, whether or not a design
    /// avoided them yet: from that tick the followers blind through one (and their dependents)
    /// stand still while the running design senses through it. A `lose_edges` pair not listed
    /// here is lost at its loss's `lost_at_tick`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensing_lost: Vec<EdgeLoss>,
    /// Spares joining (`formation.spares`), in time; each switch at a tick of its own.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joins: Vec<Join>,
    /// Control rate steps (issue 21), in time: from `switch_at_tick` the team runs at the
    /// nominal rate / `divisor` (every `divisor`-th tick; the numbering stays nominal).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rates: Vec<RateStep>,
}

/// A control rate step ([`ReconfigSchedule::rates`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateStep {
    pub divisor: u64,
    pub switch_at_tick: u64,
}

/// Spares that join at one tick: until `switch_at_tick` they wait still at their `start`, from
/// it they are members of the design that adds them ([`redesign_team`]).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Join {
    pub join: Vec<AgentId>,
    pub switch_at_tick: u64,
}

/// A sensing edge lost at a tick ([`ReconfigSchedule::sensing_lost`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeLoss {
    pub edge: Edge,
    pub tick: u64,
}

impl ReconfigSchedule {
    /// Parse and check the order: losses in time, each agent loss after the previous switch (a
    /// lost edge may come before it), the switches in order.
    pub fn from_yaml(text: &str, origin: &str) -> Result<ReconfigSchedule, FormationError> {
        let s: ReconfigSchedule = serde_yaml::from_str(text)
            .map_err(|e| FormationError::Parse { path: origin.into(), message: e.to_string() })?;
        s.validate()?;
        Ok(s)
    }

    pub fn validate(&self) -> Result<(), FormationError> {
        let mut prev_switch = None;
        for (n, l) in self.losses.iter().enumerate() {
            let item = format!("losses[{n}]");
            if l.lose.is_empty() && l.lose_edges.is_empty() {
                return Err(FormationError::Invalid {
                    item,
                    message: "`lose` lists no agent and `lose_edges` no pair".into(),
                });
            }
            if let Some(e) = l.lose_edges.iter().find(|e| e[0] == e[1]) {
                return Err(FormationError::Invalid {
                    item,
                    message: format!("lose_edges pair [{}, {}] names one agent twice", e[0], e[1]),
                });
            }
            if l.switch_tick() < l.lost_at_tick {
                return Err(FormationError::Invalid {
                    item,
                    message: format!("switch_at_tick {} is before lost_at_tick {}", l.switch_tick(), l.lost_at_tick),
                });
            }
            if let Some(p) = prev_switch {
                // an edge may be lost while the previous switch is pending (the world keeps
                // sensing); an agent loss waits for it
                if !l.lose.is_empty() && l.lost_at_tick < p {
                    return Err(FormationError::Invalid {
                        item,
                        message: format!(
                            "lost_at_tick {} is before the previous loss's switch (tick {p}): one reconfiguration at a time",
                            l.lost_at_tick
                        ),
                    });
                }
                if l.switch_tick() < p {
                    return Err(FormationError::Invalid {
                        item,
                        message: format!("switch_at_tick {} is before the previous switch (tick {p})", l.switch_tick()),
                    });
                }
            }
            prev_switch = Some(l.switch_tick());
        }
        self.validate_joins()?;
        self.validate_rates()
    }

    /// Rate steps: divisors of at least 1, in time, none at another switch's tick, each apply
    /// tick a tick of the grid before it.
    fn validate_rates(&self) -> Result<(), FormationError> {
        let mut grid = crate::rate::TickGrid::default();
        let others: Vec<u64> =
            self.losses.iter().map(Loss::switch_tick).chain(self.joins.iter().map(|j| j.switch_at_tick)).collect();
        for (n, r) in self.rates.iter().enumerate() {
            let bad = |message: String| Err(FormationError::Invalid { item: format!("rates[{n}]"), message });
            if r.divisor == 0 {
                return bad("divisor 0: at least 1 (the nominal rate)".into());
            }
            if r.switch_at_tick < grid.origin || (n > 0 && r.switch_at_tick == grid.origin) {
                return bad(format!("switch_at_tick {} is not after the previous step's", r.switch_at_tick));
            }
            if !grid.contains(r.switch_at_tick) {
                return bad(format!(
                    "switch_at_tick {} is not a control tick of the grid before it (from {}, every {})",
                    r.switch_at_tick, grid.origin, grid.stride
                ));
            }
            if others.contains(&r.switch_at_tick) {
                return bad(format!("switch_at_tick {} is another switch's: one change at a time", r.switch_at_tick));
            }
            grid = crate::rate::TickGrid::new(r.switch_at_tick, r.divisor);
        }
        Ok(())
    }

    /// Joins: each lists a spare, in time, none while a loss is pending (between its
    /// `lost_at_tick` and its switch) or at another switch's tick.
    fn validate_joins(&self) -> Result<(), FormationError> {
        let mut prev = None;
        for (n, j) in self.joins.iter().enumerate() {
            let bad = |message: String| Err(FormationError::Invalid { item: format!("joins[{n}]"), message });
            if j.join.is_empty() {
                return bad("`join` lists no agent".into());
            }
            if prev.is_some_and(|p| j.switch_at_tick <= p) {
                return bad(format!("switch_at_tick {} is not after the previous join's", j.switch_at_tick));
            }
            prev = Some(j.switch_at_tick);
            for (m, l) in self.losses.iter().enumerate() {
                let pending = (!l.lose.is_empty() && (l.lost_at_tick..l.switch_tick()).contains(&j.switch_at_tick))
                    || l.switch_tick() == j.switch_at_tick;
                if pending {
                    return bad(format!(
                        "switch_at_tick {} meets losses[{m}] (lost at {}, switched at {}): one reconfiguration at a time",
                        j.switch_at_tick,
                        l.lost_at_tick,
                        l.switch_tick()
                    ));
                }
            }
        }
        Ok(())
    }
}

/// One design of a reconfigured run.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// First tick of this design.
    pub from_tick: u64,
    pub epoch: u32,
    pub ids: Vec<AgentId>,
    pub leaders: [AgentId; 2],
    pub theta: f64,
    pub fingerprint: u64,
    pub notes: Vec<String>,
}

/// A reconfigured run ([`simulate_reconfig`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ReconfigRun {
    /// Every agent of the team as launched and every spare (`traj.ids`); a lost agent's pose stays where it
    /// stopped, its target is that of the design it last belonged to.
    pub traj: Trajectory,
    pub segments: Vec<Segment>,
    /// Agent → the first tick without it.
    pub lost_at: BTreeMap<AgentId, u64>,
    /// Sensing pair → the first tick without it.
    pub edges_lost_at: BTreeMap<Edge, u64>,
    /// The formation's spares (in `traj.ids` too: still at their starts until they join).
    pub spares: BTreeSet<AgentId>,
    /// Spare → its first tick as a member.
    pub joined_at: BTreeMap<AgentId, u64>,
    /// `h` of the run (s).
    pub h: f64,
}

impl ReconfigRun {
    /// Whether agent `k` is a member at control tick `tick`: launched or joined by then, and not
    /// lost by then.
    pub fn is_member(&self, k: AgentId, tick: u64) -> bool {
        let joined = !self.spares.contains(&k) || self.joined_at.get(&k).is_some_and(|&j| tick >= j);
        joined && self.lost_at.get(&k).is_none_or(|&l| tick < l)
    }

    /// Per recorded time, max ‖g_k − g*_k‖ over the agents members at that time.
    pub fn survivor_max_errors(&self) -> Vec<f64> {
        self.traj
            .t
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                let tick = (t / self.h).round() as u64;
                self.traj
                    .ids
                    .iter()
                    .enumerate()
                    .filter(|(_, &k)| self.is_member(k, tick))
                    .map(|(a, _)| (self.traj.g[i][a] - self.traj.g_star[i][a]).norm())
                    .fold(0.0, f64::max)
            })
            .collect()
    }
}

/// A design of a reconfigured run: the tick it applies from, the design, its [`Segment`].
type Scheduled = (u64, Design, Segment);

/// What a reconfigured run does ([`designs_of`]).
struct Plan {
    /// The designs in order: from which tick each applies, the design, its [`Segment`].
    designs: Vec<Scheduled>,
    /// Per lost agent, the first tick without it.
    lost_at: BTreeMap<AgentId, u64>,
    /// Per lost sensing pair, the first tick without it.
    edges_lost_at: BTreeMap<Edge, u64>,
    /// Per joined spare, its first tick as a member.
    joined_at: BTreeMap<AgentId, u64>,
}

/// One change of a reconfigured run, in the order of the switches.
enum Change<'a> {
    Loss(usize, &'a Loss),
    Join(usize, &'a Join),
    Rate(usize, &'a RateStep),
}

impl Change<'_> {
    fn switch_tick(&self) -> u64 {
        match self {
            Change::Loss(_, l) => l.switch_tick(),
            Change::Join(_, j) => j.switch_at_tick,
            Change::Rate(_, r) => r.switch_at_tick,
        }
    }
}

/// Who is in the team while [`designs_of`] walks the changes.
#[derive(Default)]
struct Team {
    members: BTreeSet<AgentId>,
    spares: BTreeSet<AgentId>,
    lost: BTreeSet<AgentId>,
    joined: BTreeSet<AgentId>,
    /// pairs the designs avoid
    avoided: BTreeSet<Edge>,
    /// the control rate is the nominal one / this (0 before the first change: 1)
    divisor: u64,
}

impl Team {
    /// Apply one change (checked against who is a member then), recording its ticks in `plan`;
    /// returns its name in the schedule.
    fn apply(&mut self, c: &Change, plan: &mut Plan) -> Result<String, FormationError> {
        match c {
            Change::Loss(n, l) => {
                for &[a, b] in &l.lose_edges {
                    if !self.members.contains(&a) || !self.members.contains(&b) {
                        return Err(FormationError::Invalid {
                            item: format!("losses[{n}] pair [{a}, {b}]"),
                            message: "is not a pair of members at that time".into(),
                        });
                    }
                    plan.edges_lost_at.entry(edge(a, b)).or_insert(l.lost_at_tick);
                    self.avoided.insert(edge(a, b));
                }
                for &k in &l.lose {
                    if !self.members.remove(&k) {
                        return Err(FormationError::Invalid {
                            item: format!("losses[{n}] agent {k}"),
                            message: "is not a member at that time".into(),
                        });
                    }
                    self.lost.insert(k);
                    plan.lost_at.insert(k, l.lost_at_tick);
                }
                Ok(format!("losses[{n}]"))
            }
            Change::Join(n, j) => {
                for &k in &j.join {
                    if !self.spares.contains(&k) || self.joined.contains(&k) {
                        return Err(FormationError::Invalid {
                            item: format!("joins[{n}] agent {k}"),
                            message: "is not a spare waiting at that time".into(),
                        });
                    }
                    self.joined.insert(k);
                    self.members.insert(k);
                    plan.joined_at.insert(k, j.switch_at_tick);
                }
                Ok(format!("joins[{n}]"))
            }
            Change::Rate(n, r) => {
                self.divisor = r.divisor;
                Ok(format!("rates[{n}]"))
            }
        }
    }
}

/// The designs of a reconfigured run and when each agent and pair is lost and each spare joins
/// ([`Plan`]).
fn designs_of(base: &FormationFile, schedule: &ReconfigSchedule, first: Design) -> Result<Plan, FormationError> {
    let spares: BTreeSet<AgentId> = base.formation.spares.iter().map(|s| s.id).collect();
    let ids: BTreeSet<AgentId> = first.ids.iter().copied().chain(spares.iter().copied()).collect();
    let mut designs: Vec<Scheduled> = Vec::new();
    let seg0 = Segment {
        from_tick: 0,
        epoch: 0,
        ids: first.ids.clone(),
        leaders: first.leaders,
        theta: first.theta,
        fingerprint: crate::params::fingerprint_of(&first)?,
        notes: vec![],
    };
    let members: BTreeSet<AgentId> = first.ids.iter().copied().collect();
    designs.push((0, first, seg0));
    let mut plan =
        Plan { designs: vec![], lost_at: BTreeMap::new(), edges_lost_at: BTreeMap::new(), joined_at: BTreeMap::new() };
    for e in &schedule.sensing_lost {
        let [a, b] = e.edge;
        if !ids.contains(&a) || !ids.contains(&b) || a == b {
            return Err(FormationError::Invalid {
                item: format!("sensing_lost pair [{a}, {b}]"),
                message: "is not a pair of two agents of the team".into(),
            });
        }
        let t = plan.edges_lost_at.entry(edge(a, b)).or_insert(e.tick);
        *t = (*t).min(e.tick);
    }
    let mut changes: Vec<Change> = schedule.losses.iter().enumerate().map(|(n, l)| Change::Loss(n, l)).collect();
    changes.extend(schedule.joins.iter().enumerate().map(|(n, j)| Change::Join(n, j)));
    changes.extend(schedule.rates.iter().enumerate().map(|(n, r)| Change::Rate(n, r)));
    changes.sort_by_key(|c| c.switch_tick());
    let mut team = Team { members, spares, divisor: 1, ..Team::default() };
    let mut file = base.clone();
    for (epoch, c) in changes.iter().enumerate() {
        let item = team.apply(c, &mut plan)?;
        let rate = base.formation.control_rate / team.divisor as f64;
        let r = match c {
            Change::Rate(..) => rate_step(&file, &team.lost, &team.avoided, &team.joined, rate),
            _ => redesign_team(base, &team.lost, &team.avoided, &team.joined)
                .map_err(|e| FormationError::Invalid { item: item.clone(), message: e.to_string() })
                .and_then(|r| r.at_rate(rate)),
        }
        .map_err(|e| FormationError::Invalid { item, message: e.to_string() })?;
        file = r.file.clone();
        let seg = Segment {
            from_tick: c.switch_tick(),
            epoch: epoch as u32 + 1,
            ids: r.design.ids.clone(),
            leaders: r.design.leaders,
            theta: r.design.theta,
            fingerprint: r.fingerprint,
            notes: r.notes.clone(),
        };
        designs.push((c.switch_tick(), r.design, seg));
    }
    plan.designs = designs;
    Ok(plan)
}

/// A degraded tick `k` of `d`: the lost agents `gone`, the followers blind through a pair lost by
/// then, and their dependents stand still (their `u` zero).
fn degrade(d: &Design, gone: &BTreeSet<AgentId>, edges_lost_at: &BTreeMap<Edge, u64>, k: u64, u: &mut [Vector3<f64>]) {
    let cut: BTreeSet<Edge> = edges_lost_at.iter().filter(|(_, &l)| k >= l).map(|(&e, _)| e).collect();
    if gone.is_empty() && cut.is_empty() {
        return;
    }
    let stop = held_still(d, gone, &cut);
    for (j, id) in d.ids.iter().enumerate() {
        if stop.contains(id) {
            u[j] = Vector3::zeros();
        }
    }
}

/// One row of a reconfigured run: the states (yaw on the branch of each target when wrapped)
/// and the targets at `t`.
fn record_row(traj: &mut Trajectory, t: f64, g: &[Vector3<f64>], target: &[Vector3<f64>], yaw: YawModel) {
    traj.t.push(t);
    traj.g.push(
        g.iter()
            .zip(target)
            .map(|(x, gs)| match yaw {
                YawModel::Linear => *x,
                YawModel::Wrapped => Vector3::new(x[0], x[1], gs[2] + wrap_angle(x[2] - gs[2])),
            })
            .collect(),
    );
    traj.g_star.push(target.to_vec());
}

/// The control ticks of `design` from tick `from` (its rate a whole divisor of `nominal`).
fn grid_of(nominal: f64, from: u64, design: &Design) -> Result<crate::rate::TickGrid, FormationError> {
    let stride = crate::rate::stride_of(nominal, design.control_rate).ok_or_else(|| FormationError::Invalid {
        item: "simulation".into(),
        message: format!("rate {} Hz is not the nominal {nominal} Hz divided by a whole number", design.control_rate),
    })?;
    Ok(crate::rate::TickGrid::new(from, stride))
}

/// The sampled law (zero-order hold at `design`'s control rate) from `g0` (by index in `base`'s
/// ids) over `ticks` control ticks, with the agents lost and the designs switched as `schedule`
/// says (module documentation). Each switch's design is [`redesign`]'s for everyone lost so far;
/// a refusal is an error naming the loss.
pub fn simulate_reconfig(
    base: &FormationFile,
    schedule: &ReconfigSchedule,
    maneuver: &dyn Maneuver,
    g0: &[Vector3<f64>],
    ticks: u64,
    yaw: YawModel,
) -> Result<ReconfigRun, FormationError> {
    schedule.validate()?;
    let first = Design::new(base)?;
    if g0.len() != first.ids.len() {
        return Err(FormationError::Invalid {
            item: "simulation".into(),
            message: format!("{} initial states for {} agents", g0.len(), first.ids.len()),
        });
    }
    let h = 1.0 / first.control_rate;
    let nominal_rate = first.control_rate;
    // the team as launched, then the spares waiting at their starts (by id)
    let mut start: BTreeMap<AgentId, Vector3<f64>> = first.ids.iter().copied().zip(g0.iter().copied()).collect();
    for sp in &base.formation.spares {
        start.insert(sp.id, Vector3::from(sp.start_state()));
    }
    let ids: Vec<AgentId> = start.keys().copied().collect();
    let spares: BTreeSet<AgentId> = base.formation.spares.iter().map(|s| s.id).collect();
    let Plan { designs, lost_at, edges_lost_at, joined_at } = designs_of(base, schedule, first)?;
    let sims: Vec<Simulator> = designs
        .iter()
        .map(|(_, d, _)| Ok(Simulator::new(d, d.law)?.with_yaw(yaw)))
        .collect::<Result<_, FormationError>>()?;
    // index of each design's agents in `ids`
    let maps: Vec<Vec<usize>> = designs
        .iter()
        .map(|(_, d, _)| d.ids.iter().map(|k| ids.binary_search(k).expect("a member")).collect())
        .collect();
    let mut traj = Trajectory { ids: ids.clone(), ..Default::default() };
    let mut g: Vec<Vector3<f64>> = start.values().copied().collect();
    // a spare's target is where it waits until it joins
    let mut last_target: Vec<Vector3<f64>> =
        ids.iter().map(|k| if spares.contains(k) { start[k] } else { Vector3::zeros() }).collect();
    let mut seg = 0;
    // the control ticks (issue 21: a rate step keeps the numbering; the hold lasts `stride` ticks)
    let mut grid = crate::rate::TickGrid::default();
    for k in 0..=ticks {
        while seg + 1 < designs.len() && designs[seg + 1].0 <= k {
            seg += 1;
            grid = grid_of(nominal_rate, designs[seg].0, &designs[seg].1)?;
        }
        if !grid.contains(k) {
            continue;
        }
        let t = k as f64 * h;
        let (d, sim, map) = (&designs[seg].1, &sims[seg], &maps[seg]);
        let is_lost = |a: usize| lost_at.get(&ids[a]).is_some_and(|&l| k >= l);
        // the targets of this design's members; the others keep their last
        let m = maneuver.eval(t);
        for (j, &a) in map.iter().enumerate() {
            if !is_lost(a) {
                last_target[a] = crate::geometry::target(&d.nominal[j], d.theta, &m.s, &m.tau);
            }
        }
        record_row(&mut traj, t, &g, &last_target, yaw);
        if k == ticks {
            break;
        }
        let local: Vec<Vector3<f64>> = map.iter().map(|&a| g[a]).collect();
        let mut u = sim.velocity(maneuver, t, &local);
        let gone: BTreeSet<AgentId> = map.iter().filter(|&&a| is_lost(a)).map(|&a| ids[a]).collect();
        degrade(d, &gone, &edges_lost_at, k, &mut u);
        let hold = h * (grid.next(k).min(ticks) - k) as f64;
        for (j, &a) in map.iter().enumerate() {
            g[a] += hold * u[j];
        }
    }
    let segments = designs.into_iter().map(|(_, _, s)| s).collect();
    Ok(ReconfigRun { traj, segments, lost_at, edges_lost_at, spares, joined_at, h })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn paper() -> FormationFile {
        FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap()
    }

    fn set(ids: &[AgentId]) -> BTreeSet<AgentId> {
        ids.iter().copied().collect()
    }

    #[test]
    fn losing_follower_5_keeps_theta_and_every_other_agent() {
        let base = paper();
        let r = redesign(&base, &set(&[5])).unwrap();
        assert_eq!(r.design.ids, vec![1, 2, 3, 4, 6, 7, 8, 9]);
        assert_eq!(r.design.leaders, [1, 2]);
        assert!(r.theta_kept && r.design.theta == 0.0, "θ = 0 stays admissible: {:?}", r.notes);
        assert!(r.promoted.is_empty() && r.notes.is_empty());
        // the written file is admissible as written (formation check) and nominal poses are unchanged
        let back = FormationFile::from_yaml(&r.file.to_yaml(&[]), "redesign").unwrap();
        assert!(crate::design::check(&back).admissible);
        for a in &back.formation.agents {
            let orig = base.formation.agents.iter().find(|b| b.id == a.id).unwrap();
            assert_eq!((a.x, a.y, a.phi), (orig.x, orig.y, orig.phi));
        }
        // nobody senses the lost agent
        assert!(r.file.formation.sensing.values().all(|v| !v.contains(&5)));
        assert_eq!(r.fingerprint, crate::params::fingerprint_of(&r.design).unwrap());
    }

    #[test]
    fn refusals_name_the_reason() {
        let base = paper();
        assert_eq!(redesign(&base, &set(&[12])).unwrap_err(), Refusal::UnknownAgent(12));
        let e = redesign(&base, &set(&[3, 4, 5, 6, 7, 8, 9])).unwrap_err();
        assert!(matches!(e, Refusal::TooFew { left: 2, .. }), "{e}");
        assert_eq!(redesign(&base, &set(&[1])).unwrap_err(), Refusal::NoGpsFollower { leader: 1 });
    }

    #[test]
    fn a_lost_leader_is_replaced_by_the_nearest_gps_follower() {
        let mut base = paper();
        // agents 6 (at (-2,-3)) and 7 (at (-3,-4)) have GPS; 7 is nearer to leader 1 at (-4,-2)? no:
        // |7-1| = hypot(1, 2) = 2.236, |6-1| = hypot(2, 1) = 2.236: equal, the lower id wins.
        for a in &mut base.formation.agents {
            a.gps = a.id == 6 || a.id == 7 || a.id == 9;
        }
        let r = redesign(&base, &set(&[1])).unwrap();
        assert_eq!(r.promoted, vec![(1, 6)]);
        assert_eq!(r.design.leaders, [6, 2]);
        assert!(r.notes[0].contains("follower 6 (gps: true) promoted"), "{:?}", r.notes);
        assert!(matches!(r.design.agent_params(6).unwrap(), AgentParams::Leader(_)));
    }

    #[test]
    fn dependents_follow_the_sweep() {
        // paper: DEP 1: 2 -> 3 <-> 4 <-> 5 <- 1; DEP 2: 5 -> 6 <-> 7 <- 1; DEP 3: 3 -> 8 <-> 9 <- 2
        let d = Design::new(&paper()).unwrap();
        assert_eq!(dependents(&d, &set(&[5])), set(&[3, 4, 6, 7, 8, 9]), "5 is inner of DEP 1, the root of all");
        assert_eq!(dependents(&d, &set(&[7])), set(&[6]));
        assert_eq!(dependents(&d, &set(&[9])), set(&[8]));
        assert_eq!(dependents(&d, &set(&[1])), set(&[3, 4, 5, 6, 7, 8, 9]));
        let mut gain = paper();
        gain.formation.law = LawKind::Gain;
        let dg = Design::new(&gain).unwrap();
        assert!(dependents(&dg, &set(&[5])).is_empty(), "the gain law needs no messages");
    }

    #[test]
    fn supervisor_declares_an_agent_lost_on_silence_or_when_all_its_observers_report() {
        let mut s = Supervisor::new(paper(), SupervisorConfig::default()).unwrap();
        // 9 is sensed by 8 only... 8 senses [3, 9]; 9 senses [8, 2]. Observers of 9: {8}.
        // Observers of 4: 3 ([2,4]) and 5 ([4,1]).
        match s.on_evidence(Evidence::InputStale { reporter: 3, input: 4 }, 100) {
            Decision::Noted(m) => assert!(m.contains("waiting for [5]"), "{m}"),
            d => panic!("{d:?}"),
        }
        assert!(matches!(s.on_evidence(Evidence::InputStale { reporter: 9, input: 4 }, 100), Decision::Ignored(_)));
        let Decision::Switch(a) = s.on_evidence(Evidence::InputStale { reporter: 5, input: 4 }, 101) else {
            panic!("all observers of 4 reported it");
        };
        assert_eq!((a.epoch, a.apply_tick, a.lost.clone()), (1, 111, vec![4]));
        assert!(a.check().is_ok());
        assert!(!a.params.contains_key(&4));
        // silence of a member: the next epoch, everyone lost so far
        let Decision::Switch(b) = s.on_evidence(Evidence::Silent { id: 9 }, 200) else { panic!() };
        assert_eq!((b.epoch, b.lost.clone()), (2, vec![4, 9]));
        assert!(matches!(s.on_evidence(Evidence::Silent { id: 9 }, 201), Decision::Ignored(_)), "already lost");
        // losing agents until no design exists: a stop with the reason, then nothing more
        let mut last = None;
        for id in [3, 5, 6, 7, 8] {
            last = Some(s.on_evidence(Evidence::Silent { id }, 300));
            if matches!(last, Some(Decision::Stop { .. })) {
                break;
            }
        }
        match last.unwrap() {
            Decision::Stop { reason, .. } => assert!(s.stopped() == Some(&reason)),
            d => panic!("expected a stop: {d:?}"),
        }
        assert!(matches!(s.on_evidence(Evidence::Silent { id: 2 }, 400), Decision::Ignored(_)));
    }

    #[test]
    fn nodes_reject_stale_forged_or_inconsistent_announcements() {
        let mut s = Supervisor::new(paper(), SupervisorConfig::default()).unwrap();
        let Decision::Switch(a) = s.on_evidence(Evidence::Silent { id: 5 }, 10) else { panic!() };
        let a = *a;
        assert!(matches!(a.accept_for(6, 0, 15), Ok(Role::Member(AgentParams::Follower(_)))));
        assert_eq!(a.accept_for(5, 0, 15), Ok(Role::Dropped));
        assert_eq!(a.accept_for(6, 1, 15), Err(Rejection::StaleEpoch { got: 1, have: 1 }));
        assert_eq!(a.accept_for(6, 0, 21), Err(Rejection::Late { apply_tick: 20, now: 21 }));
        let mut forged = a.clone();
        forged.fingerprint ^= 2;
        assert!(matches!(forged.accept_for(6, 0, 15), Err(Rejection::WrongFingerprint { .. })));
        // parameters that do not match their own graph (fingerprint recomputed, so only the graph is wrong)
        let mut bad = a.clone();
        if let Some(AgentParams::Follower(f)) = bad.params.get_mut(&6) {
            f.neighbors[0] = 5;
        }
        bad.fingerprint = design_fingerprint(bad.params.values());
        assert_eq!(
            bad.accept_for(7, 0, 15).unwrap_err().to_string(),
            "agent 6: neighbour 5 is not a member of the new design"
        );
        let mut swapped = a.clone();
        let p3 = swapped.params[&3].clone();
        swapped.params.insert(4, p3);
        swapped.fingerprint = design_fingerprint(swapped.params.values());
        assert_eq!(swapped.check().unwrap_err().to_string(), "agent 4: carries the parameters of agent 3");
    }

    #[test]
    fn a_lost_edge_is_designed_around_and_announced() {
        let mut s = Supervisor::new(paper(), SupervisorConfig::default()).unwrap();
        // 4 senses [3, 5]; 3 senses [2, 4]
        assert!(matches!(s.on_evidence(Evidence::EdgeLost { reporter: 9, input: 4 }, 100), Decision::Ignored(_)));
        let Decision::Switch(a) = s.on_evidence(Evidence::EdgeLost { reporter: 4, input: 3 }, 100) else {
            panic!("a lost pair is a new design")
        };
        assert_eq!((a.epoch, a.apply_tick, a.lost.clone(), a.lost_edges.clone()), (1, 110, vec![], vec![[3, 4]]));
        assert_eq!(a.params.len(), 9, "every agent stays a member");
        assert!(a.check().is_ok());
        assert_eq!(s.lost_edges(), &BTreeSet::from([[3, 4]]));
        // parameters that sense through the lost pair are rejected by name
        let mut bad = a.clone();
        bad.lost_edges.push(edge(8, 3));
        assert_eq!(bad.check().unwrap_err().to_string(), "agent 8: senses through the lost edge 3-8");
        // the next loss keeps the pair out: 5 silent → epoch 2 without 5 and without 3-4
        let Decision::Switch(b) = s.on_evidence(Evidence::Silent { id: 5 }, 200) else { panic!() };
        assert_eq!((b.epoch, b.lost.clone(), b.lost_edges.clone()), (2, vec![5], vec![[3, 4]]));
        assert!(b.check().is_ok());
        // a pair with a lost agent is moot
        let Decision::Switch(c) = s.on_evidence(Evidence::Silent { id: 4 }, 300) else { panic!() };
        assert!(c.lost_edges.is_empty(), "{:?}", c.lost_edges);
    }

    /// The paper's team with spare 10 at nominal pose `(x, y, 0)`.
    fn paper_spare(x: f64, y: f64) -> FormationFile {
        let mut f = paper();
        f.formation.spares.push(crate::config::SpareSpec {
            id: 10,
            x: crate::config::Real(x),
            y: crate::config::Real(y),
            phi: crate::config::Real(0.0),
            gps: false,
            start: None,
        });
        f.validate().unwrap();
        f
    }

    #[test]
    fn a_spare_joins_once_with_its_own_pose_and_a_design_that_exists() {
        let mut s = Supervisor::new(paper_spare(2.0, -2.5), SupervisorConfig::default()).unwrap();
        assert_eq!(s.current().ids.len(), 9, "a spare is not a member as launched");
        // not a spare, a wrong pose: declined by name, the team runs on at epoch 0
        match s.on_join(11, None, 50) {
            Decision::Declined { id: 11, reason } => assert!(reason.contains("not a spare"), "{reason}"),
            d => panic!("{d:?}"),
        }
        match s.on_join(10, Some([2.0, -2.4, 0.0]), 50) {
            Decision::Declined { id: 10, reason } => assert!(reason.contains("is not the file's"), "{reason}"),
            d => panic!("{d:?}"),
        }
        assert!(matches!(s.on_join(5, None, 50), Decision::Ignored(_)), "a member does not join");
        assert_eq!(s.epoch(), 0);
        let Decision::Switch(a) = s.on_join(10, Some([2.0, -2.5, 0.0]), 100) else { panic!("the spare joins") };
        assert_eq!((a.epoch, a.apply_tick, a.lost.clone()), (1, 110, vec![]));
        assert_eq!(a.params.keys().copied().collect::<Vec<_>>(), (1..=10).collect::<Vec<_>>());
        assert!(a.check().is_ok());
        assert!(matches!(a.accept_for(10, 0, 105), Ok(Role::Member(AgentParams::Follower(_)))));
        assert!(a.notes.iter().any(|n| n == "spare 10 joined"), "{:?}", a.notes);
        // the joined file is admissible as written (formation check), the spare a listed agent
        let r = redesign_team(&s.base, &BTreeSet::new(), &BTreeSet::new(), s.joined()).unwrap();
        let back = FormationFile::from_yaml(&r.file.to_yaml(&[]), "joined").unwrap();
        assert!(crate::design::check(&back).admissible && back.formation.spares.is_empty());
        assert!(matches!(s.on_join(10, None, 120), Decision::Ignored(_)), "already a member");
        // a joined spare can be lost like any member, and does not join again
        let Decision::Switch(b) = s.on_evidence(Evidence::Silent { id: 10 }, 200) else { panic!() };
        assert_eq!((b.epoch, b.lost.clone(), b.params.len()), (2, vec![10], 9));
        assert!(matches!(s.on_join(10, None, 300), Decision::Ignored(m) if m.contains("lost for good")));
    }

    #[test]
    fn a_spare_that_would_collide_is_declined_and_the_team_runs_on() {
        // at agent 3's nominal position (0, 1): the designer admits it, the targets coincide
        let mut s = Supervisor::new(paper_spare(0.0, 1.0), SupervisorConfig::default()).unwrap();
        assert!(redesign_team(&s.base, &BTreeSet::new(), &BTreeSet::new(), &BTreeSet::from([10])).is_ok());
        match s.on_join(10, None, 100) {
            Decision::Declined { id: 10, reason } => assert!(reason.contains("is agent 3's"), "{reason}"),
            d => panic!("{d:?}"),
        }
        assert_eq!((s.epoch(), s.current().ids.len(), s.stopped()), (0, 9, None));
        // 0.5 m from agent 3: a vetting rule (here: nominal positions 1 m apart, computed from the
        // new team's own file) declines it by its reason
        let mut s = Supervisor::new(paper_spare(0.5, 1.0), SupervisorConfig::default()).unwrap();
        let apart = |r: &Redesign| {
            let a = &r.file.formation.agents;
            for (i, p) in a.iter().enumerate() {
                for q in &a[i + 1..] {
                    let d = (p.x.0 - q.x.0).hypot(p.y.0 - q.y.0);
                    if d < 1.0 {
                        return Err(Refusal::Constraint(format!("agents {} and {} are {d} m apart", p.id, q.id)));
                    }
                }
            }
            Ok(())
        };
        match s.on_join_vetted(10, None, 100, &apart) {
            Decision::Declined { id: 10, reason } => {
                assert_eq!(reason, "the new team breaks a constraint: agents 3 and 10 are 0.5 m apart")
            }
            d => panic!("{d:?}"),
        }
        assert_eq!(s.epoch(), 0);
        // and the team still re-forms after a loss
        assert!(matches!(s.on_evidence(Evidence::Silent { id: 5 }, 200), Decision::Switch(_)));
    }

    #[test]
    fn schedule_checks_its_order() {
        let bad = "losses:\n  - { lose: [5], lost_at_tick: 100, switch_at_tick: 90 }\n";
        assert!(ReconfigSchedule::from_yaml(bad, "s").unwrap_err().to_string().contains("before lost_at_tick"));
        let overlap = "losses:\n  - { lose: [5], lost_at_tick: 100, switch_at_tick: 120 }\n  - { lose: [7], lost_at_tick: 110 }\n";
        assert!(ReconfigSchedule::from_yaml(overlap, "s")
            .unwrap_err()
            .to_string()
            .contains("one reconfiguration at a time"));
        assert!(ReconfigSchedule::from_yaml("losses: []\nextra: 1\n", "s").is_err(), "unknown fields refused");
        let empty = "losses:\n  - { lost_at_tick: 100 }\n";
        assert!(ReconfigSchedule::from_yaml(empty, "s").unwrap_err().to_string().contains("no pair"));
        let twice = "losses:\n  - { lose_edges: [[3, 3]], lost_at_tick: 100 }\n";
        assert!(ReconfigSchedule::from_yaml(twice, "s").unwrap_err().to_string().contains("one agent twice"));
        let edges = "losses:\n  - { lose_edges: [[4, 3]], lost_at_tick: 100, switch_at_tick: 110 }\n  - { lose_edges: [[8, 9]], lost_at_tick: 105, switch_at_tick: 120 }\n";
        assert_eq!(ReconfigSchedule::from_yaml(edges, "s").unwrap().losses[0].lose_edges, vec![[4, 3]]);
    }

    #[test]
    fn a_rate_step_keeps_the_graph_applies_on_the_grid_and_later_designs_keep_the_rate() {
        use crate::params::AgentParams;
        let rate_of = |a: &Announcement| {
            let r: BTreeSet<u64> = a.params.values().map(|p| p.control_rate().to_bits()).collect();
            assert_eq!(r.len(), 1, "one rate for every member");
            f64::from_bits(*r.first().unwrap())
        };
        let base = paper();
        let launched = Design::new(&base).unwrap();
        let mut s = Supervisor::new(base, SupervisorConfig::default()).unwrap();
        let a = match s.on_rate(2, 1003) {
            Decision::Switch(a) => *a,
            d => panic!("{d:?}"),
        };
        assert_eq!((a.epoch, a.apply_tick, rate_of(&a)), (1, 1013, 50.0));
        assert!(a.lost.is_empty() && a.notes[0].contains("100 Hz -> 50 Hz"), "{:?}", a.notes);
        for k in launched.followers() {
            let (AgentParams::Follower(now), AgentParams::Follower(then)) =
                (&a.params[&k], launched.agent_params(k).unwrap())
            else {
                panic!()
            };
            assert_eq!(
                (now.neighbors, now.w_jk, now.d),
                (then.neighbors, then.w_jk, then.d),
                "follower {k}: the same law"
            );
        }
        assert_eq!(s.grid(), crate::rate::TickGrid::new(1013, 2));
        assert!(matches!(s.on_rate(2, 1100), Decision::Ignored(_)), "already there");
        // a loss at 50 Hz: the margin is 10 ticks of the running rate, on its grid, and the
        // survivors' design runs at 50 Hz too
        let b = match s.on_evidence(Evidence::Silent { id: 5 }, 1500) {
            Decision::Switch(b) => *b,
            d => panic!("{d:?}"),
        };
        assert_eq!((b.epoch, b.apply_tick, rate_of(&b)), (2, 1521, 50.0));
        assert!(!b.params.contains_key(&5));
        let c = match s.on_rate(1, 2000) {
            Decision::Switch(c) => *c,
            d => panic!("{d:?}"),
        };
        assert_eq!((c.epoch, c.apply_tick, rate_of(&c)), (3, 2021, 100.0));
        assert_eq!(s.grid(), crate::rate::TickGrid::new(2021, 1));
        assert_eq!(c.params.keys().collect::<Vec<_>>(), b.params.keys().collect::<Vec<_>>());
        // unstable sampled laws at the lower rate: declined, the team runs on
        let mut fast = paper();
        fast.formation.gains.k_f = 60.0;
        fast.formation.control_rate = 100.0;
        Design::new(&fast).expect("stable at 100 Hz");
        let mut s = Supervisor::new(fast, SupervisorConfig::default()).unwrap();
        match s.on_rate(8, 100) {
            Decision::Ignored(why) => assert!(why.contains("12.5 Hz") && why.contains("diverges"), "{why}"),
            d => panic!("{d:?}"),
        }
        assert_eq!((s.epoch(), s.grid()), (0, crate::rate::TickGrid::default()));
    }
}
