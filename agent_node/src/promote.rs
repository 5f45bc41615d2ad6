//! A follower that may become a leader (issue 19; docs/DESIGN.md "Reconfiguration"): when a
//! leader is lost for good, the supervisor's design promotes the surviving follower marked
//! `gps: true` nearest to it, and that follower's process runs the leader's law from the apply
//! tick on — the world gives it GPS from then, the maneuver goes on from the current s, τ.
//!
//! [`Promotable`] is pure, inputs in, outputs out, as [`Follower`] and leader_node's
//! [`LeaderNode`] are: it runs the follower until a design makes it a leader, then holds the new
//! [`LeaderNode`] pending. Inputs of steps before the apply tick still go to the follower (ahead
//! timings have earlier steps in progress at the switch); from the apply tick on, the follower's
//! inputs are ignored and the GPS fixes and planner samples go to the leader. Its sweep
//! subscriptions are dropped at the switch; its GPS and `/formation/maneuver` are read from the
//! promotion on ([`LEADER_INPUTS`] in the topic list the shell gets), so they have matched when
//! the switch comes. Every later design goes to the leader.

use formation_core::params::AgentParams;
use formation_core::reconfig::Role;
use formation_node::control::{ControlStep, DesignAnswer, Emit};
use formation_node::Timing;
use leader_node::node::LeaderNode;
use leader_node::{LeaderError, LeaderStep};

use crate::node::Follower;
use crate::{Input, Rejected};

/// In the topic list of [`ControlStep::take_resubscribe`]: `(own id, LEADER_INPUTS)` asks the
/// shell to read the agent's own `gps` and `/formation/maneuver` (no sweep kind has this code).
pub const LEADER_INPUTS: u8 = 0xFF;

/// What the inbox of an agent that may be promoted carries.
pub enum AgentInput {
    /// The follower's relative measurements and sweep messages.
    Follower(Input),
    /// Its GPS fixes and the planner's samples, once promoted.
    Leader(leader_node::node::Input),
}

/// Why an input was ignored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PromotableError {
    #[error("{0}")]
    Follower(Rejected),
    #[error(transparent)]
    Leader(#[from] LeaderError),
}

impl From<Rejected> for PromotableError {
    fn from(r: Rejected) -> Self {
        PromotableError::Follower(r)
    }
}

/// The leader's knobs a promoted follower runs with (`sync_maneuver`, `maneuver_timeout`,
/// `maneuver_hold`, `maneuver_rejoin`: formation_node::agent_params).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeaderKnobs {
    pub sync: bool,
    pub maneuver_timeout: f64,
    pub hold: f64,
    pub rejoin: f64,
}

impl Default for LeaderKnobs {
    fn default() -> Self {
        LeaderKnobs {
            sync: false,
            maneuver_timeout: 1.0,
            hold: leader_node::DEFAULT_HOLD_S,
            rejoin: leader_node::DEFAULT_REJOIN_S,
        }
    }
}

/// A follower that becomes a leader when a design says so (module docs).
pub struct Promotable {
    follower: Follower,
    knobs: LeaderKnobs,
    timing: Timing,
    rate: f64,
    /// the leader it becomes at the apply tick
    leader: Option<(u64, LeaderNode)>,
    /// an input of the apply tick or later came: the leader runs
    switched: bool,
    resubscribe: Option<Vec<(u32, u8)>>,
    /// inputs ignored: the follower's from the apply tick on, the leader's before it
    pub ignored: u64,
}

fn step_of(i: &Input) -> u64 {
    match i {
        Input::Relative { step, .. } | Input::Sweep { step, .. } => *step,
    }
}

impl Promotable {
    pub fn new(follower: Follower, knobs: LeaderKnobs, timing: Timing) -> Promotable {
        let rate = follower.sw.current().params().control_rate;
        Promotable { follower, knobs, timing, rate, leader: None, switched: false, resubscribe: None, ignored: 0 }
    }

    fn id(&self) -> u32 {
        self.follower.sw.id()
    }

    /// Promoted (the leader pending or running)?
    pub fn is_promoted(&self) -> bool {
        self.leader.is_some()
    }

    /// The leader runs (an input of its apply tick or later came).
    pub fn is_leader(&self) -> bool {
        self.switched
    }

    pub fn follower(&self) -> &Follower {
        &self.follower
    }

    /// The leader's law, once promoted.
    pub fn leader(&self) -> Option<&LeaderNode> {
        self.leader.as_ref().map(|l| &l.1)
    }

    /// The apply tick was reached: the sweep topics go, the leader's inputs stay.
    fn switch_now(&mut self) {
        if !self.switched {
            self.switched = true;
            self.resubscribe = Some(vec![(self.id(), LEADER_INPUTS)]);
        }
    }

    /// A design that makes this follower a leader: its [`LeaderNode`] takes the announcement
    /// (the same parameters: it accepts it, its epoch and its sweep fingerprint from the apply
    /// tick) and waits for the apply tick.
    fn promote(
        &mut self,
        m: &formation_msgs::msg::FormationDesign,
        now: f64,
        apply_tick: u64,
        p: formation_core::params::LeaderParams,
    ) -> DesignAnswer {
        let mut step = LeaderStep::with_timing(p, self.knobs.sync, self.timing);
        step.set_hold(self.knobs.hold, self.knobs.rejoin);
        let mut leader = LeaderNode::new(step, self.knobs.maneuver_timeout);
        let mut answer = leader.on_design(m, now);
        self.leader = Some((apply_tick, leader));
        // read the leader's inputs from now on (matched by the apply tick), the sweeps until then
        let mut topics: Vec<(u32, u8)> =
            self.follower.sw.sweep_inputs().into_iter().map(|(a, k)| (a, crate::wire::kind_code(k))).collect();
        topics.push((self.id(), LEADER_INPUTS));
        self.resubscribe = Some(topics);
        answer.lines.insert(
            0,
            (true, format!("follower {}: promoted to leader from tick {apply_tick} (gps: true)", self.id())),
        );
        answer
    }
}

impl ControlStep for Promotable {
    type Input = AgentInput;
    type Error = PromotableError;

    fn label(&self) -> String {
        match (&self.leader, self.switched) {
            (Some((_, l)), true) => l.label(),
            _ => self.follower.label(),
        }
    }

    fn handle(&mut self, input: AgentInput) -> Result<Vec<Emit>, PromotableError> {
        let at = self.leader.as_ref().map(|l| l.0);
        match input {
            AgentInput::Follower(i) => {
                if at.is_some_and(|at| step_of(&i) >= at) {
                    self.switch_now();
                    self.ignored += 1;
                    return Ok(vec![]);
                }
                Ok(self.follower.handle(i)?)
            }
            AgentInput::Leader(i) => {
                let Some(at) = at else {
                    self.ignored += 1;
                    return Ok(vec![]);
                };
                if let leader_node::node::Input::Fix(f) = &i {
                    if f.step < at {
                        self.ignored += 1;
                        return Ok(vec![]);
                    }
                    self.switch_now();
                }
                let (_, leader) = self.leader.as_mut().expect("checked");
                Ok(leader.handle(i)?)
            }
        }
    }

    fn sessions(&self) -> u64 {
        self.follower.sessions() + self.leader.as_ref().map_or(0, |l| l.1.sessions())
    }

    fn restart_note(&self) -> &'static str {
        match &self.leader {
            Some((_, l)) if self.switched => l.restart_note(),
            _ => self.follower.restart_note(),
        }
    }

    fn fresh_inputs(&self) -> &'static str {
        if self.switched {
            "a fresh GPS fix"
        } else {
            "fresh inputs"
        }
    }

    fn fresh_on_command(&self) -> bool {
        !self.switched
    }

    fn counters(&self) -> &dyn std::fmt::Debug {
        match &self.leader {
            Some((_, l)) if self.switched => l.counters(),
            _ => self.follower.counters(),
        }
    }

    fn wants_clock(&self) -> bool {
        true
    }

    fn on_clock(&mut self, now: f64) -> Result<Vec<Emit>, PromotableError> {
        if self.switched {
            return Ok(vec![]);
        }
        Ok(self.follower.on_clock(now)?)
    }

    fn wake_after(&self) -> Option<f64> {
        self.leader.as_ref().and_then(|l| l.1.wake_after()).or_else(|| self.follower.wake_after())
    }

    fn on_wake(&mut self) -> (Vec<Emit>, Vec<String>) {
        let (mut out, mut notes) = if self.switched { (vec![], vec![]) } else { self.follower.on_wake() };
        if let Some((_, l)) = self.leader.as_mut() {
            let (o, n) = l.on_wake();
            out.extend(o);
            notes.extend(n);
        }
        (out, notes)
    }

    fn wants_poll(&self) -> bool {
        true
    }

    fn poll(&mut self) -> Option<String> {
        self.leader.as_mut().and_then(|l| l.1.poll())
    }

    fn waiting_for(&self) -> Vec<u32> {
        if self.switched {
            vec![]
        } else {
            self.follower.waiting_for()
        }
    }

    fn epoch(&self) -> u32 {
        self.leader.as_ref().map_or_else(|| self.follower.epoch(), |l| l.1.epoch())
    }

    fn take_resubscribe(&mut self) -> Option<Vec<(u32, u8)>> {
        self.resubscribe.take().or_else(|| self.follower.take_resubscribe())
    }

    fn on_design(&mut self, m: &formation_msgs::msg::FormationDesign, now: f64) -> DesignAnswer {
        if let Some((_, l)) = self.leader.as_mut() {
            return l.on_design(m, now);
        }
        // a design that makes this follower a leader (checked as every node checks it)
        if let Ok(formation_node::design_msg::Received::Switch(a)) = formation_node::design_msg::received(m) {
            let tick = (now.max(0.0) * self.rate).round() as u64;
            if let Ok(Role::Member(AgentParams::Leader(p))) = a.accept_for(self.id(), self.follower.epoch(), tick) {
                return self.promote(m, now, a.apply_tick, p);
            }
        }
        self.follower.on_design(m, now)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{FollowerStep, SweepKind};
    use formation_core::config::FormationFile;
    use formation_core::reconfig::{Decision, Evidence, Supervisor, SupervisorConfig};
    use formation_core::Design;
    use nalgebra::Vector3;
    use std::path::Path;

    /// The paper's example with follower 6 marked `gps: true`.
    fn file() -> FormationFile {
        let mut f =
            FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
        for a in &mut f.formation.agents {
            a.gps = a.id == 6;
        }
        f
    }

    fn promotable() -> Promotable {
        let p = match Design::new(&file()).unwrap().agent_params(6).unwrap() {
            AgentParams::Follower(p) => p,
            _ => panic!("6 is a follower"),
        };
        let follower = Follower::new(FollowerStep::new(p), Timing::Reactive, false, 0);
        Promotable::new(follower, LeaderKnobs::default(), Timing::Reactive)
    }

    fn rel(step: u64, target: u32) -> AgentInput {
        AgentInput::Follower(Input::Relative {
            step,
            stamp: step as f64 * 0.01,
            target,
            g_rel: Vector3::new(1.0, 0.0, 0.0),
        })
    }

    /// Leader 1 lost: the supervisor promotes follower 6 (gps: true) from tick 100. Before it
    /// the process is the follower (its inputs taken, its sweeps read); from it the follower's
    /// inputs are ignored, the sweeps dropped, and a GPS fix with a planner sample makes the
    /// leader's command: with s = (1, 1, 1), τ = 0 the target is 6's nominal pose from the
    /// file, so u = −k_l (g − g̃_6).
    #[test]
    fn a_gps_follower_becomes_the_lost_leader_at_the_apply_tick() {
        let mut s = Supervisor::new(file(), SupervisorConfig { switch_margin_ticks: 10 }).unwrap();
        let Decision::Switch(a) = s.on_evidence(Evidence::Silent { id: 1 }, 90) else { panic!("no design") };
        assert_eq!((a.leaders, a.apply_tick), ([6, 2], 100));
        let msg = formation_node::design_msg::switch_msg(&a, formation_node::convert::world_header(0.9));
        let mut n = promotable();
        let before = n.follower().sw.current().neighbours();
        let answer = n.on_design(&msg, 0.9);
        assert!(answer.lines.iter().any(|(_, l)| l.contains("promoted to leader from tick 100")), "{answer:?}");
        assert_eq!(answer.fingerprint_from, Some((100, a.fingerprint)), "its sweeps carry the new fingerprint");
        assert!(n.is_promoted() && !n.is_leader());
        assert_eq!(n.epoch(), 1);
        let topics = n.take_resubscribe().unwrap();
        assert!(topics.contains(&(6, LEADER_INPUTS)), "{topics:?}");
        assert!(topics.iter().any(|&(k, _)| before.contains(&k)), "the sweeps stay until the switch: {topics:?}");
        // before the apply tick: the follower takes its inputs
        n.handle(rel(99, before[0])).unwrap();
        assert_eq!(n.ignored, 0);
        let old_fix = leader_node::Fix { step: 99, stamp: 0.99, pose: Vector3::zeros() };
        assert_eq!(n.handle(AgentInput::Leader(leader_node::node::Input::Fix(old_fix))), Ok(vec![]));
        assert_eq!(n.ignored, 1, "a fix before the apply tick is not the leader's");
        // the apply tick: the follower's inputs ignored, its sweeps dropped, the leader runs
        assert_eq!(n.handle(rel(100, before[0])), Ok(vec![]));
        assert!(n.is_leader() && n.label() == "leader 6", "{}", n.label());
        assert_eq!(n.take_resubscribe(), Some(vec![(6, LEADER_INPUTS)]));
        assert_eq!(n.waiting_for(), Vec::<u32>::new());
        let m = leader_node::Maneuver {
            stamp: 1.0,
            s: Vector3::new(1.0, 1.0, 1.0),
            tau: Vector3::zeros(),
            s_dot: Vector3::zeros(),
            tau_dot: Vector3::zeros(),
        };
        n.handle(AgentInput::Leader(leader_node::node::Input::Maneuver(m))).unwrap();
        let g = Vector3::new(-1.5, -3.25, 0.5);
        let fix = leader_node::Fix { step: 100, stamp: 1.0, pose: g };
        let out = n.handle(AgentInput::Leader(leader_node::node::Input::Fix(fix))).unwrap();
        let k_l = match &a.params[&6] {
            AgentParams::Leader(p) => p.k_l,
            p => panic!("{p:?}"),
        };
        let six = file().formation.agents.iter().find(|a| a.id == 6).cloned().unwrap();
        let nominal = Vector3::new(six.x.0, six.y.0, six.phi.0);
        let want = -k_l * (g - nominal);
        let got = out
            .iter()
            .find_map(|e| match e {
                Emit::Command { stamp, velocity } if (*stamp - 1.0).abs() < 1e-12 => Some(*velocity),
                _ => None,
            })
            .unwrap_or_else(|| panic!("no command for t = 1.0: {out:?}"));
        assert!((got - want).norm() < 1e-12, "u = {got:?}, want {want:?}");
        assert!(
            out.iter().any(|e| matches!(e, Emit::Sweep { step: 100, kind, .. } if *kind == crate::wire::kind_code(SweepKind::Velocity))),
            "the leader's velocity goes to the followers that sense it: {out:?}"
        );
    }

    /// A design that keeps the follower a follower goes to the follower (its own switch).
    #[test]
    fn a_design_that_keeps_it_a_follower_is_the_followers() {
        let mut s = Supervisor::new(file(), SupervisorConfig { switch_margin_ticks: 10 }).unwrap();
        let Decision::Switch(a) = s.on_evidence(Evidence::Silent { id: 5 }, 90) else { panic!("no design") };
        let msg = formation_node::design_msg::switch_msg(&a, formation_node::convert::world_header(0.9));
        let mut n = promotable();
        let answer = n.on_design(&msg, 0.9);
        assert!(!n.is_promoted(), "{answer:?}");
        assert!(answer.lines.iter().any(|(_, l)| l.contains("design of epoch 1")), "{answer:?}");
        assert_eq!(n.epoch(), 0, "pending until the apply tick");
    }
}
