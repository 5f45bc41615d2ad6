//! A follower killed and restarted in a running team, in-process: every follower's `FollowerStep`
//! exchanges sweep messages as over DDS: each topic's history is replayed, topic by topic, to a
//! subscriber that joins late (the control QoS is reliable, transient-local, keep-last 20; but a
//! RustDDS reliable writer removes only *acknowledged* samples beyond the depth
//! (`remove_all_acked_changes_but_keep_depth`), so a writer whose reader was killed keeps every
//! sample since, until the dead participant's lease expires, and replays them all: hundreds of
//! steps). While follower 5 is dead its downstream followers cannot complete a step; once a fresh
//! follower 5 has joined (history first, then live messages), every follower completes every new
//! step again, and the replay is not taken for a world restart.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::Path;

use agent_node::{FollowerStep, Input, Output, SweepKind, Timing};
use formation_core::config::{AgentId, FormationFile};
use formation_core::params::AgentParams;
use formation_core::Design;
use nalgebra::Vector3;

const H: f64 = 0.01;

type Msg = (u64, f64, SweepKind, Vector3<f64>);

/// (step, stamp, g_rel) of one relative measurement
type RelSample = (u64, f64, Vector3<f64>);

struct Team {
    file: FormationFile,
    design: Design,
    timing: Timing,
    /// how many samples of each topic a late joiner is replayed
    history: usize,
    /// the followers follow the world's clock (sim time)
    sim_time: bool,
    nodes: BTreeMap<AgentId, FollowerStep>,
    /// each sender's sweep topic history (keep-last HISTORY)
    sweeps: BTreeMap<AgentId, VecDeque<Msg>>,
    /// each (observer, target) relative topic history
    rels: BTreeMap<(AgentId, AgentId), VecDeque<RelSample>>,
    /// commanded steps per follower
    commanded: BTreeMap<AgentId, BTreeSet<u64>>,
}

fn keep<T>(q: &mut VecDeque<T>, x: T, history: usize) {
    q.push_back(x);
    while q.len() > history {
        q.pop_front();
    }
}

impl Team {
    fn new(timing: Timing, history: usize, sim_time: bool) -> Self {
        let file =
            FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
        let design = Design::new(&file).unwrap();
        let mut t = Team {
            file,
            design,
            timing,
            history,
            sim_time,
            nodes: BTreeMap::new(),
            sweeps: BTreeMap::new(),
            rels: BTreeMap::new(),
            commanded: BTreeMap::new(),
        };
        for id in t.design.followers() {
            t.start(id);
        }
        t
    }

    fn fresh(&self, id: AgentId) -> FollowerStep {
        let AgentParams::Follower(p) = self.design.agent_params(id).unwrap() else { panic!("{id} is a follower") };
        FollowerStep::with_timing(p, self.timing)
    }

    /// Start follower `id` (again): it is replayed the history of every topic it subscribes to.
    fn start(&mut self, id: AgentId) {
        let mut n = self.fresh(id);
        if self.sim_time {
            n.follow_clock();
        }
        let mut outs = Vec::new();
        for i in n.neighbours() {
            for &(step, stamp, g_rel) in self.rels.get(&(id, i)).into_iter().flatten() {
                outs.extend(n.handle(Input::Relative { step, stamp, target: i, g_rel }).unwrap_or_default());
            }
            for &(step, stamp, kind, value) in self.sweeps.get(&i).into_iter().flatten() {
                outs.extend(n.handle(Input::Sweep { step, stamp, sender: i, kind, value }).unwrap_or_default());
            }
        }
        self.nodes.insert(id, n);
        let mut queue: VecDeque<(AgentId, Output)> = outs.into_iter().map(|o| (id, o)).collect();
        self.drain(&mut queue);
    }

    fn drain(&mut self, queue: &mut VecDeque<(AgentId, Output)>) {
        while let Some((sender, out)) = queue.pop_front() {
            match out {
                Output::Command { step, .. } => {
                    self.commanded.entry(sender).or_default().insert(step);
                }
                Output::Sweep { step, stamp, kind, value } => {
                    keep(self.sweeps.entry(sender).or_default(), (step, stamp, kind, value), self.history);
                    let receivers: Vec<AgentId> =
                        self.nodes.iter().filter(|(_, n)| n.neighbours().contains(&sender)).map(|(&k, _)| k).collect();
                    for k in receivers {
                        let outs = self
                            .nodes
                            .get_mut(&k)
                            .unwrap()
                            .handle(Input::Sweep { step, stamp, sender, kind, value })
                            .unwrap_or_default();
                        queue.extend(outs.into_iter().map(|o| (k, o)));
                    }
                }
            }
        }
    }

    /// One tick of the world: the leaders' velocities and every measurement of step `k`.
    fn tick(&mut self, k: u64) {
        let stamp = k as f64 * H;
        let g = |id: AgentId| {
            let i = id as f64;
            Vector3::new(i + 0.1 * (stamp + i).sin(), 0.3 * i * i, 0.05 * i * (stamp * 0.5).cos())
        };
        let mut queue: VecDeque<(AgentId, Output)> = VecDeque::new();
        // the world's /clock first
        if self.sim_time {
            for (&id, n) in self.nodes.iter_mut() {
                queue.extend(n.clock(stamp).into_iter().map(|o| (id, o)));
            }
        }
        for &l in &self.design.leaders {
            queue.push_back((
                l,
                Output::Sweep {
                    step: k,
                    stamp,
                    kind: SweepKind::Velocity,
                    value: Vector3::new(1.0, 0.5, 0.01 * l as f64),
                },
            ));
        }
        for (&obs, sensed) in &self.file.formation.sensing.clone() {
            for &i in sensed {
                let g_rel = g(i) - g(obs);
                keep(self.rels.entry((obs, i)).or_default(), (k, stamp, g_rel), self.history);
                if let Some(n) = self.nodes.get_mut(&obs) {
                    let outs = n.handle(Input::Relative { step: k, stamp, target: i, g_rel }).unwrap_or_default();
                    queue.extend(outs.into_iter().map(|o| (obs, o)));
                }
            }
        }
        self.drain(&mut queue);
    }

    fn all_commanded(&self, k: u64) -> Vec<AgentId> {
        self.design
            .followers()
            .into_iter()
            .filter(|id| !self.commanded.get(id).is_some_and(|s| s.contains(&k)))
            .collect()
    }
}

fn kill_and_restart(timing: Timing, history: usize, sim_time: bool) {
    let mut t = Team::new(timing, history, sim_time);
    for k in 0..1500 {
        t.tick(k);
        assert!(t.all_commanded(k).is_empty(), "{timing}: step {k} not commanded by {:?}", t.all_commanded(k));
    }
    t.nodes.remove(&5);
    for k in 1500..2000 {
        t.tick(k);
    }
    // the downstream followers (all but those that need neither 5 nor its downstream) stalled
    assert!(t.all_commanded(1999).contains(&4), "agent 4 could not complete a step without agent 5");
    t.start(5);
    for k in 2000..2100 {
        t.tick(k);
    }
    for k in 2001..2100 {
        assert!(
            t.all_commanded(k).is_empty(),
            "{timing}: after the restart, step {k} not commanded by {:?}",
            t.all_commanded(k)
        );
    }
    assert_eq!(t.nodes[&5].counters.sessions, 0, "{timing}: history replay taken for a world restart");
}

/// The replay of the last 20 samples (what keep-last 20 promises), without a clock: the step
/// numbers alone suffice.
#[test]
fn follower_restart_rejoins_after_a_short_replay() {
    for timing in [Timing::Reactive, Timing::Predictive] {
        kill_and_restart(timing, 20, false);
    }
}

/// The replay of every sample since the kill (what RustDDS does): with the world's clock the
/// old history is rejected as old and no world restart is seen.
#[test]
fn follower_restart_rejoins_after_the_whole_backlog() {
    for timing in [Timing::Reactive, Timing::Predictive] {
        kill_and_restart(timing, 600, true);
    }
}

/// Without the clock the whole backlog, replayed topic by topic, looks like the world starting
/// its steps again (why the follower follows the clock).
#[test]
fn the_step_numbers_alone_are_fooled_by_the_backlog() {
    let mut t = Team::new(Timing::Reactive, 600, false);
    for k in 0..2000 {
        if k == 1500 {
            t.nodes.remove(&5);
        }
        t.tick(k);
    }
    t.start(5);
    assert!(t.nodes[&5].counters.sessions > 0);
}

/// The world restarts (its clock and steps start again at 0): every follower starts a new
/// session once, from the clock, and completes the new steps. Its first tick's measurements may
/// come before its first /clock (rejected as old, then taken again on the jump back): the world
/// waits for tick 0's commands before its next tick, so they must not be lost.
#[test]
fn world_restart_is_a_new_session() {
    for (timing, clock_first) in
        [(Timing::Reactive, true), (Timing::Predictive, true), (Timing::Reactive, false), (Timing::Predictive, false)]
    {
        let mut t = Team::new(timing, 20, true);
        for k in 0..1000 {
            t.tick(k);
        }
        t.commanded.clear();
        if !clock_first {
            t.sim_time = false; // tick 0's measurements without the clock
            t.tick(0);
            t.sim_time = true;
            let mut queue = VecDeque::new();
            for (&id, n) in t.nodes.iter_mut() {
                queue.extend(n.clock(0.0).into_iter().map(|o| (id, o)));
            }
            t.drain(&mut queue);
            assert!(
                t.all_commanded(0).is_empty(),
                "{timing}: tick 0 of the new world not commanded by {:?}",
                t.all_commanded(0)
            );
        }
        for k in 0..100 {
            t.tick(k);
        }
        for k in 1..100 {
            assert!(
                t.all_commanded(k).is_empty(),
                "{timing}: after the world restart, step {k} not commanded by {:?}",
                t.all_commanded(k)
            );
        }
        for (id, n) in &t.nodes {
            assert_eq!(n.counters.sessions, 1, "{timing}: follower {id}");
        }
    }
}

/// Lockstep start: the world publishes its t = 0 clock once, before this follower's /clock
/// subscription matched, and waits for tick 0's answers. The held inputs, released by the
/// shell's wall-clock bound, complete tick 0; the clock is followed from its next value on.
#[test]
fn held_inputs_released_without_a_clock() {
    let mut t = Team::new(Timing::Reactive, 20, true);
    t.sim_time = false; // tick 0 without any /clock
    t.tick(0);
    assert!(t.all_commanded(0).len() == t.design.followers().len(), "nothing before the clock or the release");
    assert!(t.nodes.values().all(|n| n.is_holding()));
    let mut queue = VecDeque::new();
    for (&id, n) in t.nodes.iter_mut() {
        queue.extend(n.release_held().into_iter().map(|o| (id, o)));
    }
    t.drain(&mut queue);
    assert!(t.all_commanded(0).is_empty(), "tick 0 not commanded by {:?}", t.all_commanded(0));
    t.sim_time = true;
    for k in 1..100 {
        t.tick(k);
        assert!(t.all_commanded(k).is_empty(), "step {k} not commanded by {:?}", t.all_commanded(k));
    }
    // following the clock again: old history is rejected
    let n = t.nodes.get_mut(&4).unwrap();
    let i = n.neighbours()[0];
    assert!(matches!(
        n.handle(Input::Relative { step: 1, stamp: 0.01, target: i, g_rel: Vector3::zeros() }),
        Err(agent_node::Rejected::Old { .. })
    ));
}

/// Follower `id`, stopped (SIGSTOP) from tick `from` while the team runs on, resumes at the
/// world's tick `now_k`: it first sees the world's present clock (a keep-last-1 topic), then its
/// whole backlog in order, as a reliable writer replays every unacknowledged sample. Returns the
/// stamps of the backlog's inputs and the steps it commanded while working through it.
fn resume_after_stop(t: &mut Team, id: AgentId, mut n: FollowerStep, from: u64, now_k: u64) -> (Vec<f64>, Vec<u64>) {
    let mut outs = n.clock(now_k as f64 * H);
    let mut stamps = Vec::new();
    for i in n.neighbours() {
        for &(step, stamp, g_rel) in t.rels.get(&(id, i)).into_iter().flatten().filter(|r| r.0 >= from) {
            stamps.push(stamp);
            outs.extend(n.handle(Input::Relative { step, stamp, target: i, g_rel }).unwrap_or_default());
        }
        for &(step, stamp, kind, value) in t.sweeps.get(&i).into_iter().flatten().filter(|m| m.0 >= from) {
            stamps.push(stamp);
            outs.extend(n.handle(Input::Sweep { step, stamp, sender: i, kind, value }).unwrap_or_default());
        }
    }
    let commanded =
        outs.iter().filter_map(|o| if let Output::Command { step, .. } = o { Some(*step) } else { None }).collect();
    t.nodes.insert(id, n);
    let mut queue: VecDeque<(AgentId, Output)> = outs.into_iter().map(|o| (id, o)).collect();
    t.drain(&mut queue);
    (stamps, commanded)
}

/// Issue 21, bounded latency: a follower stopped for 30 ticks and resumed with its backlog sheds,
/// unprocessed, every input stamped more than its age bound (5 periods) before the world's clock —
/// exactly those (counted from the replayed stamps) — commands no step that is already past, and
/// the whole team commands every step again from the next tick on. With the default bound (64
/// periods) the same backlog is worked through: commands for steps long past.
#[test]
fn a_follower_behind_sheds_its_backlog_and_keeps_up() {
    for (bound, sheds) in [(5u64, true), (agent_node::STEP_WINDOW, false)] {
        let mut t = Team::new(Timing::Pipelined, 1000, true);
        for n in t.nodes.values_mut() {
            n.set_max_input_age(bound);
        }
        for k in 0..50 {
            t.tick(k);
        }
        let stopped = t.nodes.remove(&5).unwrap();
        for k in 50..80 {
            t.tick(k);
        }
        let before = stopped.counters.shed;
        let (stamps, commanded) = resume_after_stop(&mut t, 5, stopped, 50, 80);
        let now = 80.0 * H;
        let n = &t.nodes[&5];
        let expected = stamps.iter().filter(|&&s| s < now - bound as f64 * H).count() as u64;
        assert_eq!(n.counters.shed - before, expected, "bound {bound}: shed");
        assert_eq!(expected > 0, sheds, "bound {bound}: {} inputs replayed", stamps.len());
        let past = commanded.iter().filter(|&&k| k + 5 < 80).count(); // more than 5 ticks past
        if sheds {
            assert_eq!(past, 0, "bound {bound}: commanded steps long past: {commanded:?}");
        } else {
            assert!(past > 0, "bound {bound}: the backlog was not worked through: {commanded:?}");
        }
        for k in 80..120 {
            t.tick(k);
        }
        for k in 82..120 {
            assert!(t.all_commanded(k).is_empty(), "bound {bound}: step {k} not commanded by {:?}", t.all_commanded(k));
        }
    }
}
