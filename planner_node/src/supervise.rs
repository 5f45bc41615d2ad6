//! The supervisor as planner_node runs it (issue 19; docs/DESIGN.md "Reconfiguration"): the pure
//! [`formation_core::reconfig::Supervisor`] fed by the agents' `/agent_<k>/status` heartbeats.
//!
//! [`SuperviseCore`] is pure. Heartbeats come in with the wall time they arrived at and the
//! control tick the planner is at; a periodic check passes the wall time. What comes out is the
//! supervisor's decisions. An agent is `Silent` when a heartbeat was seen from it and none for
//! `silence` s (an agent never seen has not joined yet). A safe-stopped agent's `stale_inputs`
//! are held for `silence / 2` s and become `InputStale` evidence only if the input has since been
//! silent for that long (`InputStale`: evidence about the input agent), or has said since that it
//! runs — or that it waits for the reporter in turn — (`EdgeLost`: the pair's link is lost, an
//! occluded or out-of-range sensing edge; the agents are fine). A stall propagates down the sweep: when follower 5 dies, 4 and 6 wait for
//! it, 3 waits for 4, 8 waits for 3, 9 waits for 8. Only the first link of that chain is evidence,
//! and the others explain themselves by their own safe stop. Each (reporter, input) pair is given
//! to the supervisor once per epoch. Stale reports are not evidence from each decision until
//! `silence` s after the planner's tick reached the new design's apply tick: the team is
//! switching, and its new subscriptions take a moment to match (in lockstep under load, the
//! apply tick itself may come seconds of wall time after the decision).

use std::collections::{BTreeMap, BTreeSet};

use formation_core::config::{AgentId, FormationFile};
use formation_core::rate::{RateAdvice, RateGovernor, RateRule};
use formation_core::reconfig::{Decision, Evidence, Supervisor, SupervisorConfig};
use formation_core::FormationError;

/// One heartbeat, as the shell reads it off `/agent_<k>/status`.
#[derive(Debug, Clone, PartialEq)]
pub struct Heartbeat {
    pub agent_id: AgentId,
    pub safe_stop: bool,
    /// a spare asking to join (`AgentStatus::STATE_JOINING`)
    pub joining: bool,
    pub stale_inputs: Vec<AgentId>,
    /// a joining spare's announced nominal pose [x, y, phi] (None: none announced)
    pub nominal: Option<[f64; 3]>,
    /// the node's count of late commands since it started (`AgentStatus.late_commands`)
    pub late_commands: u64,
}

/// Why a status message is no heartbeat.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HeartbeatError {
    #[error("agent {agent}: status state {state} is none of running (0), safe stop (1), joining (2)")]
    State { agent: AgentId, state: u8 },
    #[error("agent {agent}: status nominal_pose {values:?}: must be empty or 3 finite numbers [x, y, phi], and only while joining")]
    NominalPose { agent: AgentId, values: Vec<f64> },
}

impl Heartbeat {
    /// `/agent_<k>/status` as the supervisor reads it: an unknown state, or a nominal pose that
    /// is not 3 finite numbers given while joining, is an error naming the agent and the field.
    pub fn from_status(m: &formation_msgs::msg::AgentStatus) -> Result<Heartbeat, HeartbeatError> {
        use formation_msgs::msg::AgentStatus as S;
        let agent = m.agent_id;
        if ![S::STATE_RUNNING, S::STATE_SAFE_STOP, S::STATE_JOINING].contains(&m.state) {
            return Err(HeartbeatError::State { agent, state: m.state });
        }
        let joining = m.state == S::STATE_JOINING;
        let nominal = match m.nominal_pose.as_slice() {
            [] => None,
            &[x, y, phi] if joining && [x, y, phi].iter().all(|v| v.is_finite()) => Some([x, y, phi]),
            v => return Err(HeartbeatError::NominalPose { agent, values: v.to_vec() }),
        };
        Ok(Heartbeat {
            agent_id: agent,
            safe_stop: m.state == S::STATE_SAFE_STOP,
            joining,
            stale_inputs: m.stale_inputs.clone(),
            nominal,
            late_commands: m.late_commands,
        })
    }
}

/// The supervisor and the liveness of the team's heartbeats.
#[derive(Debug, Clone)]
pub struct SuperviseCore {
    sup: Supervisor,
    silence: f64,
    /// wall s of each member's newest heartbeat (members seen at least once)
    last_seen: BTreeMap<AgentId, f64>,
    /// (reporter, input) pairs already given to the supervisor this epoch
    reported: BTreeSet<(AgentId, AgentId)>,
    /// each member's newest heartbeat: safe-stopped?
    safe_stopped: BTreeMap<AgentId, bool>,
    /// each member's newest heartbeat: the inputs it reports stale
    stale_of: BTreeMap<AgentId, Vec<AgentId>>,
    /// stale reports waiting for confirmation: (reporter, input) → wall s of the first report
    pending: BTreeMap<(AgentId, AgentId), f64>,
    /// wall s until which stale reports are not evidence: `silence` s after the tick reached the
    /// newest design's apply tick, while the team switches and its new subscriptions match
    grace_until: f64,
    /// the newest design's apply tick: until the planner's tick reaches it, the grace goes on
    grace_tick: u64,
    /// spares that asked to join, not yet decided, with the nominal pose each announced
    joining: BTreeMap<AgentId, Option<[f64; 3]>>,
    /// spares whose join was declined (not tried again)
    declined: BTreeSet<AgentId>,
    /// the rate step-down's rule over the members' late commands (None: the design's rate is
    /// below the rule's floor)
    rate: Option<RateGovernor>,
    /// planned rate steps still to come: (the tick they apply from, divisor), in time
    rate_plan: std::collections::VecDeque<(u64, u64)>,
    /// adopt the rule's advice (`rate_adapt`)
    adapt: bool,
    /// advice to adopt at the next check (the divisor)
    advised: Option<u32>,
}

/// A planned rate step is announced this long (s of the team's clock) before its tick, so that
/// every node has it in time however fast a lockstep world runs.
pub const RATE_STEP_LEAD_S: f64 = 2.0;

impl SuperviseCore {
    /// `silence`: s (wall) without a heartbeat before a member is declared silent.
    pub fn new(file: FormationFile, cfg: SupervisorConfig, silence: f64) -> Result<SuperviseCore, FormationError> {
        let sup = Supervisor::new(file, cfg)?;
        let rate = RateGovernor::new(RateRule::default(), sup.current().control_rate).ok();
        Ok(SuperviseCore {
            sup,
            silence,
            last_seen: BTreeMap::new(),
            reported: BTreeSet::new(),
            safe_stopped: BTreeMap::new(),
            stale_of: BTreeMap::new(),
            pending: BTreeMap::new(),
            grace_until: f64::NEG_INFINITY,
            grace_tick: 0,
            joining: BTreeMap::new(),
            declined: BTreeSet::new(),
            rate,
            rate_plan: Default::default(),
            adapt: false,
            advised: None,
        })
    }

    /// Planned rate steps (`steps`: (s, divisor), in time) and whether the rate rule's advice is
    /// adopted (issue 21).
    pub fn with_rate_steps(mut self, steps: &[(f64, u64)], adapt: bool) -> SuperviseCore {
        let nominal = self.sup.nominal_rate();
        self.rate_plan = steps.iter().map(|&(t, d)| ((t * nominal - 1e-9).ceil().max(0.0) as u64, d)).collect();
        self.adapt = adapt;
        self
    }

    /// Does the supervisor adopt the rate rule's advice?
    pub fn adapts(&self) -> bool {
        self.adapt
    }

    /// Planned rate steps, announced `RATE_STEP_LEAD_S` ahead of their tick; then the rule's
    /// advice (with `rate_adapt`).
    fn rate_checks(&mut self, wall: f64, tick: u64, out: &mut Vec<Decision>) {
        let lead = (RATE_STEP_LEAD_S * self.sup.nominal_rate()) as u64;
        while let Some(&(at, divisor)) = self.rate_plan.front() {
            if tick + lead < at {
                break;
            }
            self.rate_plan.pop_front();
            let epoch = self.sup.epoch();
            let d = self.sup.on_rate_at(divisor, tick, at);
            self.rate_stepped(d, divisor, epoch, wall, out);
        }
        if let Some(divisor) = self.advised.take() {
            let epoch = self.sup.epoch();
            let d = self.sup.on_rate(divisor as u64, tick);
            self.rate_stepped(d, divisor as u64, epoch, wall, out);
        }
    }

    /// A rate step decided at `wall`: the grace of a switch, the rule judging at the new rate.
    fn rate_stepped(&mut self, d: Decision, divisor: u64, epoch: u32, wall: f64, out: &mut Vec<Decision>) {
        if self.sup.epoch() != epoch {
            self.switching(&d, wall);
            self.reported.clear();
            self.pending.clear();
            if let Some(r) = self.rate.as_mut() {
                r.adopt(divisor as u32, wall);
            }
        }
        out.push(d);
    }

    pub fn supervisor(&self) -> &Supervisor {
        &self.sup
    }

    /// The control tick at clock time `t` (s): the numbering is the nominal rate's, whatever
    /// rate the team runs at (issue 21).
    pub fn tick_at(&self, t: f64) -> u64 {
        (t.max(0.0) * self.sup.nominal_rate()).round() as u64
    }

    fn member(&self, k: AgentId) -> bool {
        self.sup.current().index_of(k).is_some()
    }

    fn feed(&mut self, ev: Evidence, tick: u64, wall: f64, out: &mut Vec<Decision>) {
        let epoch = self.sup.epoch();
        let d = self.sup.on_evidence(ev, tick);
        if self.sup.epoch() != epoch {
            self.switching(&d, wall);
            // a new design (or the stop): liveness of the members only, stale reports afresh
            let members: BTreeSet<AgentId> = self.sup.current().ids.iter().copied().collect();
            self.last_seen.retain(|k, _| members.contains(k) && !self.sup.lost().contains(k));
            self.reported.clear();
            self.pending.clear();
        }
        out.push(d);
    }

    /// A decision changed the epoch: stale reports are not evidence until `silence` s after the
    /// tick reached its apply tick.
    fn switching(&mut self, d: &Decision, wall: f64) {
        self.grace_until = wall + self.silence;
        if let Decision::Switch(a) = d {
            self.grace_tick = a.apply_tick;
        }
    }

    /// A heartbeat from `hb.agent_id`, arrived at wall time `wall` (decisions come from
    /// [`SuperviseCore::on_check`]).
    ///
    /// A member's count of late commands goes to the rate step-down's rule
    /// ([`formation_core::rate`]); its advice comes back (the shell says it: the step itself is
    /// not built yet, so none is adopted).
    pub fn on_heartbeat(&mut self, hb: &Heartbeat, wall: f64) -> Option<RateAdvice> {
        if hb.joining && !self.member(hb.agent_id) && !self.declined.contains(&hb.agent_id) {
            self.joining.insert(hb.agent_id, hb.nominal);
            return None;
        }
        if !self.member(hb.agent_id) || self.sup.lost().contains(&hb.agent_id) {
            return None;
        }
        self.last_seen.insert(hb.agent_id, wall);
        self.safe_stopped.insert(hb.agent_id, hb.safe_stop);
        self.stale_of.insert(hb.agent_id, if hb.safe_stop { hb.stale_inputs.clone() } else { vec![] });
        if hb.safe_stop && wall >= self.grace_until {
            for &input in &hb.stale_inputs {
                if !self.reported.contains(&(hb.agent_id, input)) {
                    self.pending.entry((hb.agent_id, input)).or_insert(wall);
                }
            }
        } else {
            // running again: its reports are void
            self.pending.retain(|(r, _), _| *r != hb.agent_id);
        }
        let team = self.sup.current().ids.iter().filter(|k| !self.sup.lost().contains(k)).count();
        let in_grace = wall < self.grace_until || self.grace_tick > 0;
        let governor = self.rate.as_mut()?;
        let advice = governor.on_report(wall, hb.agent_id, hb.late_commands, team);
        if in_grace {
            // a switch's own transient (each new design starts its steps from measurements,
            // late) is no evidence about the rate: the window starts again after the grace
            let divisor = governor.divisor();
            governor.adopt(divisor, wall);
            return None;
        }
        let advice = advice?;
        if self.adapt {
            self.advised = Some(advice.to_divisor);
        }
        Some(advice)
    }

    /// Is the wait of `a` and `b` explained by another agent? Following the waits (each stopped
    /// agent's stale inputs) from the pair: one that is lost or silent (half the timeout) — a stall
    /// down the sweep — or one that runs — a lost link elsewhere, its own evidence.
    fn explained_elsewhere(&self, a: AgentId, b: AgentId, wall: f64) -> bool {
        let mut seen: BTreeSet<AgentId> = BTreeSet::from([a, b]);
        let mut stack = vec![a, b];
        while let Some(k) = stack.pop() {
            for &x in self.stale_of.get(&k).map(Vec::as_slice).unwrap_or_default() {
                if seen.contains(&x) {
                    continue;
                }
                let silent = self.sup.lost().contains(&x)
                    || self.last_seen.get(&x).is_none_or(|&t| wall - t >= self.silence / 2.0);
                if silent || !self.safe_stopped.get(&x).copied().unwrap_or(false) {
                    return true;
                }
                seen.insert(x);
                stack.push(x);
            }
        }
        false
    }

    /// The periodic check at wall time `wall`: stale reports confirmed (held `silence / 2` s, the
    /// input not safe-stopped itself), then members silent for longer than `silence`.
    pub fn on_check(&mut self, wall: f64, tick: u64) -> Vec<Decision> {
        self.on_check_vetted(wall, tick, &|_| Ok(()))
    }

    /// [`SuperviseCore::on_check`] where `vet` checks a join's new team (the planner's
    /// constraints: `Supervisor::on_join_vetted`).
    pub fn on_check_vetted(
        &mut self,
        wall: f64,
        tick: u64,
        vet: &dyn Fn(&formation_core::reconfig::Redesign) -> Result<(), formation_core::reconfig::Refusal>,
    ) -> Vec<Decision> {
        let mut out = Vec::new();
        self.rate_checks(wall, tick, &mut out);
        // a spare asking to join: one decision each (a new design, or declined for good)
        for (id, nominal) in std::mem::take(&mut self.joining) {
            let epoch = self.sup.epoch();
            let d = self.sup.on_join_vetted(id, nominal, tick, vet);
            if matches!(d, Decision::Declined { .. }) {
                self.declined.insert(id);
            }
            if self.sup.epoch() != epoch {
                self.switching(&d, wall);
                self.reported.clear();
                self.pending.clear();
            }
            out.push(d);
        }
        if tick < self.grace_tick {
            // the switch has not happened yet: the grace runs from when it does
            self.grace_until = self.grace_until.max(wall + self.silence);
            self.pending.clear();
        } else {
            // reached once (a world restarted later, its clock from 0, does not extend it)
            self.grace_tick = 0;
        }
        let ripe: Vec<(AgentId, AgentId)> =
            self.pending.iter().filter(|(_, &t)| wall - t >= self.silence / 2.0).map(|(&k, _)| k).collect();
        let epoch = self.sup.epoch();
        for (reporter, input) in ripe {
            if self.sup.epoch() != epoch {
                break; // a new design: the other reports were about the old one
            }
            let reported_at = self.pending.remove(&(reporter, input)).unwrap_or(wall);
            // evidence only if the input is silent since, or said since that it runs (a heartbeat
            // older than the report tells nothing; a safe stop explains the stall)
            let seen = self.last_seen.get(&input).copied();
            let silent = seen.is_none_or(|t| wall - t >= self.silence / 2.0);
            let heard_since = seen.is_some_and(|t| t > reported_at);
            let input_stopped = self.safe_stopped.get(&input).copied().unwrap_or(false);
            let runs_since = heard_since && !input_stopped;
            // two heard agents each waiting for the other, their stall their own (no chain of
            // waits from them ends at a silent agent or at a running one): their link is lost
            let mutual = heard_since
                && input_stopped
                && self.stale_of.get(&input).is_some_and(|v| v.contains(&reporter))
                && !self.explained_elsewhere(reporter, input, wall);
            if !(silent || runs_since || mutual)
                || self.sup.lost().contains(&input)
                || !self.reported.insert((reporter, input))
            {
                continue;
            }
            let ev =
                if silent { Evidence::InputStale { reporter, input } } else { Evidence::EdgeLost { reporter, input } };
            self.feed(ev, tick, wall, &mut out);
        }
        let silent: Vec<AgentId> =
            self.last_seen.iter().filter(|(_, &t)| wall - t > self.silence).map(|(&k, _)| k).collect();
        for id in silent {
            self.last_seen.remove(&id);
            if self.member(id) && !self.sup.lost().contains(&id) {
                self.feed(Evidence::Silent { id }, tick, wall, &mut out);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_core::reconfig::Announcement;
    use std::path::Path;

    fn core() -> SuperviseCore {
        let f =
            FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
        SuperviseCore::new(f, SupervisorConfig::default(), 1.0).unwrap()
    }

    fn alive(c: &mut SuperviseCore, ids: &[AgentId], wall: f64) {
        for &k in ids {
            c.on_heartbeat(
                &Heartbeat {
                    agent_id: k,
                    safe_stop: false,
                    joining: false,
                    stale_inputs: vec![],
                    nominal: None,
                    late_commands: 0,
                },
                wall,
            );
        }
    }

    #[test]
    fn a_silent_member_is_lost_once_and_the_design_switches() {
        let mut c = core();
        let all = [1, 2, 3, 4, 5, 6, 7, 8, 9];
        alive(&mut c, &all, 0.0);
        assert!(c.on_check(0.9, 90).is_empty(), "within the silence timeout");
        alive(&mut c, &[1, 2, 3, 4, 6, 7, 8, 9], 0.9); // 5 falls silent
        let d = c.on_check(1.05, 1500);
        let [Decision::Switch(a)] = d.as_slice() else { panic!("{d:?}") };
        assert_eq!((a.epoch, a.apply_tick, a.lost.clone()), (1, 1510, vec![5]));
        assert!(c.on_check(5.0, 1600).len() == 8, "the others, now silent too, are lost one by one");
        assert!(c.supervisor().stopped().is_some(), "down to nothing: stopped");
    }

    /// The members' late-command counts feed the rate rule (formation_core::rate): the paper
    /// example's 9 members at 100 Hz each 10 late a second (10 % of their ticks) are told to step
    /// down to 50 Hz after one window (1 s), once a window while nothing is adopted; counts of an
    /// agent that is no member, or of a joining spare, are no evidence.
    #[test]
    fn the_members_late_commands_advise_a_rate_step_down() {
        let hb = |k, late, joining| Heartbeat {
            agent_id: k,
            safe_stop: false,
            joining,
            stale_inputs: vec![],
            nominal: None,
            late_commands: late,
        };
        let run = |c: &mut SuperviseCore, ids: &[AgentId], joining: bool| {
            let mut advice = vec![];
            for i in 0..=25u64 {
                let wall = i as f64 * 0.1;
                for &k in ids {
                    if let Some(a) = c.on_heartbeat(&hb(k, i, joining), wall) {
                        advice.push((wall, a));
                    }
                }
            }
            advice
        };
        let mut c = core();
        let advice = run(&mut c, &[1, 2, 3, 4, 5, 6, 7, 8, 9], false);
        assert_eq!(advice.len(), 2, "at 1.0 s and 2.0 s: {advice:?}");
        let (wall, a) = &advice[0];
        assert!((wall - 1.0).abs() < 1e-9, "{wall}");
        assert_eq!((a.from_rate, a.to_rate, a.to_divisor), (100.0, 50.0, 2));
        assert!(a.late_fraction > 0.05 && a.why.contains("step down to 50 Hz"), "{a:?}");
        let mut c = core();
        assert!(run(&mut c, &[10, 11], false).is_empty(), "no members");
        assert!(run(&mut c, &[10], true).is_empty(), "a joining spare");
    }

    /// Issue 21: a planned step (5 s: divisor 2) is announced `RATE_STEP_LEAD_S` ahead and
    /// applies at its tick; with `rate_adapt` the rule's advice is adopted at the next check (a
    /// step down at the advised divisor, on the running grid), and without it nothing changes.
    #[test]
    fn planned_rate_steps_and_adopted_advice_are_announced_on_the_grid() {
        use formation_core::rate::TickGrid;
        let switch = |d: &[Decision]| match d {
            [Decision::Switch(a)] => (**a).clone(),
            d => panic!("{d:?}"),
        };
        let mut c = core().with_rate_steps(&[(5.0, 2), (9.0, 1)], false);
        assert!(c.on_check(0.1, 299).is_empty(), "2 s ahead of tick 500, not before");
        let a = switch(&c.on_check(0.2, 300));
        assert_eq!((a.epoch, a.apply_tick), (1, 500));
        assert_eq!(c.supervisor().grid(), TickGrid::new(500, 2));
        assert!(c.on_check(0.3, 301).is_empty());
        let b = switch(&c.on_check(0.4, 700));
        assert_eq!((b.epoch, b.apply_tick, c.supervisor().grid()), (2, 900, TickGrid::new(900, 1)));
        assert_eq!(c.tick_at(9.0), 900, "the numbering stays the nominal rate's");
        // advice adopted
        let hb = |k, late| Heartbeat {
            agent_id: k,
            safe_stop: false,
            joining: false,
            stale_inputs: vec![],
            nominal: None,
            late_commands: late,
        };
        for adapt in [false, true] {
            let mut c = core().with_rate_steps(&[], adapt);
            let mut decided = vec![];
            for i in 0..=12u64 {
                let wall = i as f64 * 0.1;
                for k in 1..=9 {
                    c.on_heartbeat(&hb(k, i), wall);
                }
                decided.extend(c.on_check(wall, 100 + i));
            }
            if adapt {
                let a = switch(&decided);
                assert_eq!((a.epoch, a.apply_tick), (1, 120), "advised at 1.0 s (tick 110) + the margin");
                assert_eq!(c.supervisor().grid(), TickGrid::new(120, 2));
            } else {
                assert!(decided.is_empty(), "{decided:?}");
                assert_eq!(c.supervisor().epoch(), 0);
            }
        }
    }

    #[test]
    fn a_spare_asking_to_join_is_decided_once() {
        let f = FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_with_spare.yaml"))
            .unwrap();
        let mut c = SuperviseCore::new(f, SupervisorConfig::default(), 1.0).unwrap();
        let ask = |c: &mut SuperviseCore, k: AgentId, wall: f64| {
            c.on_heartbeat(
                &Heartbeat {
                    agent_id: k,
                    safe_stop: false,
                    joining: true,
                    stale_inputs: vec![],
                    nominal: None,
                    late_commands: 0,
                },
                wall,
            )
        };
        let all = [1, 2, 3, 4, 5, 6, 7, 8, 9];
        alive(&mut c, &all, 0.0);
        // a member saying it is joining is not a join; an unknown agent is declined once
        ask(&mut c, 4, 0.1);
        ask(&mut c, 12, 0.1);
        let d = c.on_check(0.2, 20);
        assert!(matches!(d.as_slice(), [Decision::Declined { id: 12, .. }]), "{d:?}");
        ask(&mut c, 12, 0.3);
        assert!(c.on_check(0.4, 40).is_empty(), "declined once, not asked again");
        // spare 10: asked twice before the check, one design with it
        ask(&mut c, 10, 0.5);
        ask(&mut c, 10, 0.55);
        alive(&mut c, &all, 0.6);
        let d = c.on_check(0.6, 60);
        let [Decision::Switch(a)] = d.as_slice() else { panic!("{d:?}") };
        assert_eq!((a.epoch, a.apply_tick, a.params.len()), (1, 70, 10));
        // a joining heartbeat after it joined (it is a member now) changes nothing; its running
        // heartbeats make it a member whose silence is a loss like any other's
        ask(&mut c, 10, 0.7);
        alive(&mut c, &[1, 2, 3, 4, 5, 6, 7, 8, 9, 10], 0.8);
        assert!(c.on_check(0.9, 90).is_empty());
        alive(&mut c, &all, 1.9);
        let d = c.on_check(1.95, 195);
        let [Decision::Switch(b)] = d.as_slice() else { panic!("{d:?}") };
        assert_eq!((b.epoch, b.lost.clone()), (2, vec![10]));
    }

    #[test]
    fn a_status_message_is_read_as_a_heartbeat_or_rejected_naming_what_is_wrong() {
        use formation_msgs::msg::AgentStatus as S;
        let status = |state: u8, nominal: Vec<f64>| S { agent_id: 10, state, nominal_pose: nominal, ..S::default() };
        let hb = Heartbeat::from_status(&status(S::STATE_JOINING, vec![2.0, -2.5, 0.39])).unwrap();
        assert!(hb.joining && !hb.safe_stop && hb.nominal == Some([2.0, -2.5, 0.39]), "{hb:?}");
        let hb = Heartbeat::from_status(&status(S::STATE_JOINING, vec![])).unwrap();
        assert_eq!(hb.nominal, None);
        assert!(Heartbeat::from_status(&status(S::STATE_SAFE_STOP, vec![])).unwrap().safe_stop);
        for (state, nominal) in [
            (S::STATE_JOINING, vec![2.0, -2.5]),
            (S::STATE_JOINING, vec![2.0, f64::INFINITY, 0.0]),
            (0, vec![1.0, 2.0, 3.0]),
        ] {
            let e = Heartbeat::from_status(&status(state, nominal.clone())).unwrap_err().to_string();
            assert!(e.contains("agent 10") && e.contains("nominal_pose"), "{nominal:?}: {e}");
        }
        let e = Heartbeat::from_status(&status(7, vec![])).unwrap_err().to_string();
        assert!(e.contains("agent 10") && e.contains("state 7"), "{e}");
    }

    /// A spare that announces a nominal pose other than the file's is declined, naming both,
    /// and the team runs on; the file's pose, announced, joins.
    #[test]
    fn a_spare_announcing_another_nominal_pose_is_declined() {
        let f = FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_with_spare.yaml"))
            .unwrap();
        let spare = f.formation.spares[0].clone();
        let file_pose = [spare.x.0, spare.y.0, spare.phi.0];
        let ask = |c: &mut SuperviseCore, nominal: [f64; 3], wall: f64| {
            let hb = Heartbeat {
                agent_id: 10,
                safe_stop: false,
                joining: true,
                stale_inputs: vec![],
                nominal: Some(nominal),
                late_commands: 0,
            };
            c.on_heartbeat(&hb, wall)
        };
        let mut c = SuperviseCore::new(f.clone(), SupervisorConfig::default(), 1.0).unwrap();
        alive(&mut c, &[1, 2, 3, 4, 5, 6, 7, 8, 9], 0.0);
        ask(&mut c, [file_pose[0] + 0.5, file_pose[1], file_pose[2]], 0.1);
        let d = c.on_check(0.2, 20);
        let [Decision::Declined { id: 10, reason }] = d.as_slice() else { panic!("{d:?}") };
        assert!(reason.contains("not the file's"), "{reason}");
        assert_eq!(c.supervisor().epoch(), 0, "the team runs on as it is");
        let mut c = SuperviseCore::new(f, SupervisorConfig::default(), 1.0).unwrap();
        alive(&mut c, &[1, 2, 3, 4, 5, 6, 7, 8, 9], 0.0);
        ask(&mut c, file_pose, 0.1);
        let d = c.on_check(0.2, 20);
        assert!(matches!(d.as_slice(), [Decision::Switch(a)] if a.params.len() == 10), "{d:?}");
    }

    /// Heartbeats every 0.2 s over [from, to): `states(k, t)` is agent k's (safe stop, stale
    /// inputs) at t, None for no heartbeat; a check every 0.05 s; every decision returned.
    fn beat(
        c: &mut SuperviseCore,
        from: f64,
        to: f64,
        states: impl Fn(AgentId, f64) -> Option<(bool, Vec<AgentId>)>,
    ) -> Vec<Decision> {
        let mut out = Vec::new();
        let mut t = from;
        let mut next_beat = from;
        while t < to {
            if t + 1e-9 >= next_beat {
                for k in 1..=9 {
                    if let Some((safe_stop, stale_inputs)) = states(k, t) {
                        c.on_heartbeat(
                            &Heartbeat {
                                agent_id: k,
                                safe_stop,
                                joining: false,
                                stale_inputs,
                                nominal: None,
                                late_commands: 0,
                            },
                            t,
                        );
                    }
                }
                next_beat += 0.2;
            }
            out.extend(c.on_check(t, (t * 100.0) as u64 + 1000));
            t += 0.05;
        }
        out
    }

    fn switches(d: &[Decision]) -> Vec<&Announcement> {
        d.iter().filter_map(|d| if let Decision::Switch(a) = d { Some(&**a) } else { None }).collect()
    }

    #[test]
    fn a_stale_report_about_a_running_input_is_a_lost_link() {
        // 6 senses [5, 7], 7 senses [6, 1]. 7 runs (its heartbeats say so) but 6 gets nothing
        // from it: the link 6-7 is lost, not agent 7; the team re-forms without that pair.
        let mut c = core();
        let d = beat(&mut c, 0.0, 1.0, |k, t| Some(if k == 6 && t > 0.1 { (true, vec![7]) } else { (false, vec![]) }));
        let s = switches(&d);
        assert_eq!(s.len(), 1, "{d:?}");
        assert_eq!((s[0].lost.clone(), s[0].lost_edges.clone()), (vec![], vec![[6, 7]]));
        assert_eq!(s[0].params.len(), 9);
        // the same report again (the heartbeat repeats): nothing more
        let d = beat(&mut c, 1.0, 3.0, |k, _| Some((k == 6, if k == 6 { vec![7] } else { vec![] })));
        assert!(switches(&d).is_empty(), "{d:?}");
        assert_eq!(c.supervisor().epoch(), 1);
    }

    #[test]
    fn a_report_about_an_agent_that_stopped_itself_is_no_evidence() {
        // 9 waits for 8, but 8 says it is safe-stopped itself: no loss, however long
        let mut c = core();
        let d = beat(&mut c, 0.0, 3.0, |k, t| {
            Some(match k {
                9 if t > 0.1 => (true, vec![8]),
                8 if t > 0.1 => (true, vec![3]),
                3 if t > 0.1 => (true, vec![4]),
                4 if t > 0.1 => (true, vec![]),
                _ => (false, vec![]),
            })
        });
        assert!(switches(&d).is_empty(), "{d:?}");
    }

    #[test]
    fn two_heard_agents_waiting_for_each_other_lost_their_link() {
        // the sensing pair 3-4 occluded: 3 (senses [2, 4]) and 4 (senses [3, 5]) wait for each
        // other, 5 waits for 4 and 8 for 3 (their own stops explained by those)
        let mut c = core();
        let d = beat(&mut c, 0.0, 2.0, |k, t| {
            Some(match k {
                3 if t > 0.1 => (true, vec![4]),
                4 if t > 0.1 => (true, vec![3, 5]),
                5 if t > 0.1 => (true, vec![4]),
                8 if t > 0.1 => (true, vec![3]),
                _ => (false, vec![]),
            })
        });
        let s = switches(&d);
        assert_eq!(s.len(), 1, "{d:?}");
        assert_eq!((s[0].lost.clone(), s[0].lost_edges.clone()), (vec![], vec![[3, 4]]));
        // the same mutual wait behind a silent leader is that leader's loss, not a lost link
        let mut c = core();
        let d = beat(&mut c, 0.0, 3.0, |k, t| {
            if t < 0.1 {
                return Some((false, vec![]));
            }
            Some(match k {
                2 => return None,
                3 => (true, vec![2, 4]),
                4 => (true, vec![3]),
                9 => (true, vec![2]),
                _ => (false, vec![]),
            })
        });
        assert!(switches(&d).is_empty(), "{d:?}");
        assert!(d.iter().any(|d| matches!(d, Decision::Stop { .. })), "leader 2 lost, no GPS follower: {d:?}");
    }

    /// After a switch the grace runs from when the planner's tick reaches the apply tick: in
    /// lockstep under load the tick may stand still for seconds after the decision, while the
    /// new pairs wait for each other (their subscriptions matching). Such a wait is no lost link
    /// until it outlasts the grace plus the confirmation (`silence / 2`) after the apply tick.
    #[test]
    fn a_wait_while_the_switch_is_still_to_come_is_no_lost_link() {
        let mut c = core();
        let all = [1, 2, 3, 4, 5, 6, 7, 8, 9];
        alive(&mut c, &all, 0.0);
        alive(&mut c, &[1, 2, 3, 4, 6, 7, 8, 9], 0.9);
        let d = c.on_check(1.05, 1000);
        let [Decision::Switch(a)] = d.as_slice() else { panic!("{d:?}") };
        let apply = a.apply_tick;
        assert_eq!(apply, 1010);
        // 3 and 4 (neighbours before and after) wait for each other; the others run
        let run = |c: &mut SuperviseCore, from: f64, to: f64, tick: &dyn Fn(f64) -> u64| {
            let mut decisions = vec![];
            let mut t = from;
            while t < to {
                for k in [1, 2, 3, 4, 6, 7, 8, 9] {
                    let (stop, stale) = match k {
                        3 => (true, vec![4]),
                        4 => (true, vec![3]),
                        _ => (false, vec![]),
                    };
                    c.on_heartbeat(
                        &Heartbeat {
                            agent_id: k,
                            safe_stop: stop,
                            joining: false,
                            stale_inputs: stale,
                            nominal: None,
                            late_commands: 0,
                        },
                        t,
                    );
                }
                decisions.extend(c.on_check(t + 0.1, tick(t)));
                t += 0.2;
            }
            decisions
        };
        // the tick stands still short of the apply tick for 3 s of wall time
        let mut decisions = run(&mut c, 1.1, 4.1, &|_| apply - 5);
        // then the team runs on: the switch happens at 4.1 s; 1.3 s later still within the grace
        decisions.extend(run(&mut c, 4.1, 5.4, &|t| apply + ((t - 4.1) * 100.0) as u64));
        assert!(decisions.is_empty(), "a wait before the switch, or within the grace after it: {decisions:?}");
        // the wait outlasts the grace (1 s) and its confirmation (0.5 s) after the switch
        let decisions = run(&mut c, 5.4, 7.0, &|t| apply + ((t - 4.1) * 100.0) as u64);
        let s = switches(&decisions);
        assert_eq!(s.len(), 1, "{decisions:?}");
        assert_eq!((s[0].epoch, s[0].lost_edges.clone()), (2, vec![[3, 4]]));
    }

    /// As CI saw it (pipelined, realtime): with 5 dead, 8 and 9 of DEP 3 wait for each other, but
    /// 8 also waits for its entry 3, stopped itself for 4: a stall down the sweep, no lost link.
    #[test]
    fn a_mutual_wait_inside_a_stalled_dep_is_no_lost_link() {
        let mut c = core();
        let d = beat(&mut c, 0.0, 3.0, |k, t| {
            if t < 0.1 {
                return Some((false, vec![]));
            }
            Some(match k {
                5 => return None,
                4 => (true, vec![3, 5]),
                6 => (true, vec![5, 7]),
                3 => (true, vec![4]),
                8 => (true, vec![3, 9]),
                9 => (true, vec![8]),
                7 => (true, vec![6]),
                _ => (false, vec![]),
            })
        });
        let s = switches(&d);
        assert_eq!(s.len(), 1, "only 5 is lost: {d:?}");
        assert_eq!((s[0].lost.clone(), s[0].lost_edges.clone()), (vec![5], vec![]));
    }

    #[test]
    fn a_stall_down_the_sweep_is_not_a_loss() {
        // follower 5 dies at 0.05 s: 4 and 6 wait for it, 3 for 4, 8 for 3, 9 for 8, 7 for 6
        // (each safe-stopped and saying so)
        let mut c = core();
        let d = beat(&mut c, 0.0, 3.0, |k, t| {
            if t < 0.1 {
                return Some((false, vec![]));
            }
            Some(match k {
                5 => return None,
                4 | 6 => (true, vec![5]),
                3 => (true, vec![4]),
                8 => (true, vec![3]),
                9 => (true, vec![8]),
                7 => (true, vec![6]),
                _ => (false, vec![]),
            })
        });
        let s = switches(&d);
        assert_eq!(s.len(), 1, "only 5 is lost: {d:?}");
        assert_eq!(s[0].lost, vec![5]);
    }

    #[test]
    fn an_agent_never_seen_is_not_silent() {
        let mut c = core();
        alive(&mut c, &[1, 2], 0.0);
        assert!(c.on_check(0.5, 10).is_empty());
        assert_eq!(c.tick_at(15.004), 1500);
    }
}
