//! The follower's event-driven control step, without DDS.
//!
//! A follower k senses exactly two agents. For each sensor tick (`step`) it receives two
//! relative measurements from the world and, with the tracking law, the sweep messages of its
//! two neighbours for the same step (NOTES.md, "Exact resolution"):
//!
//! 1. when both relative measurements and the left input x_L (β of the previous inner agent, or
//!    the velocity of the entry agent) are known: β_r = sweep_forward(..) — sent as `BETA`;
//! 2. when β_r and the right neighbour's velocity are known: v_r = sweep_backward(..) — sent as
//!    `VELOCITY` and applied as the command.
//!
//! With the gain law (uk) only the two relative measurements are needed.
//!
//! With [`Timing::Predictive`] the follower also runs step k+1 during period k: once step k is
//! done and it knows its own u_i(k), both neighbours' u_j(k) (their `VELOCITY` sweep messages)
//! and the *measured* rel_j(k), it predicts rel_j(k+1) = rel_j(k) + T·(u_j(k) − u_i(k)) (yaw
//! wrapped to (−π, π] as the world's sensor does) — exact under the zero-order hold — and feeds
//! the prediction to step k+1, whose command (stamped t_{k+1}) is then ready before t_{k+1}.
//! Predictions are made only from measurements, so the predictor is one step, not open loop; a
//! step whose prediction is missing (step 0, a lost message) runs reactively from its measurement.
//! With [`Timing::Pipelined`] the same runs two ticks ahead: rel_j(k+2) = rel_j(k) +
//! T·(u_j(k) − u_i(k)) + T·(u_j(k+1) − u_i(k+1)) from the measurement of t_k (the step-(k+1)
//! velocities are known by then), so each sweep has two periods to finish.
//! [`FollowerStep::handle`] is a pure state machine: inputs in, outputs out. The ROS shell in
//! `main.rs` only moves messages.

pub mod join;
pub mod node;
pub mod promote;
pub mod subscribe;
pub mod switch;
pub mod wire;

use std::collections::BTreeMap;

use formation_core::config::{AgentId, LawKind};
use formation_core::geometry::wrap_angle;
use formation_core::laws;
use formation_core::params::FollowerParams;
pub use formation_node::timing::{next_stamp, Timing};
use nalgebra::Vector3;

/// What the shell feeds in.
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    /// `g_target − g_self` measured at tick `step` (world-aligned frame, yaw wrapped).
    Relative { step: u64, stamp: f64, target: AgentId, g_rel: Vector3<f64> },
    /// A neighbour's sweep message.
    Sweep { step: u64, stamp: f64, sender: AgentId, kind: SweepKind, value: Vector3<f64> },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SweepKind {
    Beta,
    Velocity,
}

/// What the shell must publish.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// Publish on this agent's sweep topic.
    Sweep { step: u64, stamp: f64, kind: SweepKind, value: Vector3<f64> },
    /// Publish as `cmd_vel` / `cmd_vel_stamped`; `stamp` = t_step, the time the command applies
    /// from (reactive: the sensor stamp it answers, already past; predictive: the next tick).
    Command { step: u64, stamp: f64, velocity: Vector3<f64> },
}

/// Why an input was ignored (counted, never fatal).
#[derive(Debug, Clone, PartialEq)]
pub enum Rejected {
    NotANeighbour {
        sender: AgentId,
    },
    NotFinite {
        sender: AgentId,
    },
    Stale {
        step: u64,
        newest: u64,
    },
    /// Further ahead of the last completed step than the window (e.g. step = u64::MAX).
    Future {
        step: u64,
        newest: u64,
    },
    /// Stamped more than the input age bound (`periods`, [`FollowerStep::set_max_input_age`];
    /// default [`STEP_WINDOW`]) before the world's present (its `/clock`): old history replayed
    /// by DDS to a follower that (re)joined, or a backlog shed (issue 21).
    Old {
        stamp: f64,
        now: f64,
        periods: u64,
    },
}

impl std::fmt::Display for Rejected {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejected::NotANeighbour { sender } => write!(f, "message about agent {sender}, which this agent does not sense"),
            Rejected::NotFinite { sender } => write!(f, "non-finite value in a message about agent {sender}"),
            Rejected::Stale { step, newest } => write!(f, "message for step {step}, older than the window ending at step {newest}"),
            Rejected::Future { step, newest } => write!(f, "message for step {step}, more than {FUTURE_LIMIT} steps after the world's newest step {newest}"),
            Rejected::Old { stamp, now, periods } => write!(f, "message stamped {stamp:.3} s, more than {periods} periods before the world's clock {now:.3} s (old history, or a backlog shed)"),
        }
    }
}

#[derive(Debug, Default, Clone)]
struct StepState {
    stamp: f64,
    /// Relative measurements of neighbors[0], neighbors[1] used by the sweep (measured, or
    /// predicted from step − 1).
    rel: [Option<Vector3<f64>>; 2],
    /// What the world measured (for the prediction of the next step).
    measured: [Option<Vector3<f64>>; 2],
    /// The neighbours' velocities u_j(step) (their VELOCITY sweep messages).
    v_nb: [Option<Vector3<f64>>; 2],
    /// This follower's velocity for the step, once done.
    velocity: Option<Vector3<f64>>,
    /// The prediction of step + 1 has been made.
    predicted_next: bool,
    /// Left input x_L (β of the previous inner agent, or the entry's velocity).
    left: Option<Vector3<f64>>,
    /// Right neighbour's velocity.
    right: Option<Vector3<f64>>,
    beta: Option<Vector3<f64>>,
    done: bool,
}

/// How many steps may be in progress at once, and how far behind the last completed step an input
/// may be.
pub const STEP_WINDOW: u64 = 64;

/// How far after the world's newest step (as seen in the relative measurements) an input may be:
/// generous (a follower that rejoins sees its neighbours' current steps before the world's
/// backlog), but no u64::MAX.
pub const FUTURE_LIMIT: u64 = 1_000_000;

/// Counters a node reports.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counters {
    pub commands: u64,
    pub rejected: u64,
    /// Steps that completed after a newer step had already completed (their command is dropped).
    pub superseded: u64,
    /// Steps started from a prediction (predictive timing).
    pub predicted: u64,
    /// New world sessions (the world restarted: its clock jumped back, or its steps started
    /// again), each resetting the window.
    pub sessions: u64,
    /// Inputs held until the world's clock was known ([`FollowerStep::follow_clock`]) and
    /// dropped because too many were waiting.
    pub held_dropped: u64,
    /// Inputs shed unprocessed as [`Rejected::Old`]: stamped more than the input age bound
    /// before the world's clock (issue 21: a node that fell behind skips to the present instead of
    /// working through a backlog; also counted in `rejected`).
    pub shed: u64,
}

/// At most this many inputs wait for the first `/clock` (the newest are kept).
pub const HELD_MAX: usize = 4 * STEP_WINDOW as usize;

fn stamp_of(i: &Input) -> f64 {
    match i {
        Input::Relative { stamp, .. } | Input::Sweep { stamp, .. } => *stamp,
    }
}

/// rel(k+1) = rel(k) + T·(u_j(k) − u_i(k)) under the zero-order hold, yaw wrapped.
fn advance(rel: Vector3<f64>, v_j: Vector3<f64>, u_i: Vector3<f64>, h: f64) -> Vector3<f64> {
    let mut r = rel + (v_j - u_i) * h;
    r[2] = wrap_angle(r[2]);
    r
}

/// The follower's per-step state machine.
pub struct FollowerStep {
    p: FollowerParams,
    timing: Timing,
    /// Control period T = 1 / control_rate.
    h: f64,
    steps: BTreeMap<u64, StepState>,
    last_command_step: Option<u64>,
    /// The world's steps as seen in the relative measurements (restart detection).
    session: formation_node::wire::SessionWatch,
    /// Follow the world's clock (sim time): inputs wait for its first value, inputs stamped
    /// before its present minus the window are old history, a backward jump is a world restart.
    clock: ClockState,
    /// The input age bound, in control periods ([`Self::set_max_input_age`]).
    max_age: u64,
    pub counters: Counters,
}

#[derive(Debug, Default)]
enum ClockState {
    /// No clock (wall time): restarts are seen from the step numbers only.
    #[default]
    Off,
    /// Sim time, no `/clock` yet: inputs held.
    Waiting(std::collections::VecDeque<Input>),
    /// Sim time, but no `/clock` came in time ([`FollowerStep::release_held`]): inputs pass
    /// unchecked until it does.
    Free,
    /// The world's time; the newest inputs rejected as old (a restarted world's first
    /// messages may come before its first `/clock`: they are taken again on the jump back).
    At(f64, std::collections::VecDeque<Input>),
}

/// How many inputs rejected as old are kept to be taken again if the clock jumps back.
pub const OLD_KEPT: usize = 4 * STEP_WINDOW as usize;

impl FollowerStep {
    /// Reactive timing (each step waits for its measurements).
    pub fn new(p: FollowerParams) -> Self {
        Self::with_timing(p, Timing::Reactive)
    }

    /// With the given timing; T = 1 / `p.control_rate`.
    pub fn with_timing(p: FollowerParams, timing: Timing) -> Self {
        let h = 1.0 / p.control_rate;
        FollowerStep {
            p,
            timing,
            h,
            steps: BTreeMap::new(),
            last_command_step: None,
            session: Default::default(),
            clock: ClockState::Off,
            max_age: STEP_WINDOW,
            counters: Counters::default(),
        }
    }

    /// Shed inputs stamped more than `periods` control periods before the world's clock
    /// (with [`Self::follow_clock`]; at least 1, at most [`STEP_WINDOW`], the default). Such an
    /// input can no longer make a command on time: a realtime follower that fell behind skips to
    /// the present instead of working through its backlog (issue 21), and what it would have sent
    /// its sweep partners for that step is not sent (they would shed it too). In lockstep the
    /// clock waits for every tick's answers, so nothing is ever that old but a replayed history.
    pub fn set_max_input_age(&mut self, periods: u64) {
        self.max_age = periods.clamp(1, STEP_WINDOW);
    }

    /// The input age bound in control periods ([`Self::set_max_input_age`]).
    pub fn max_input_age(&self) -> u64 {
        self.max_age
    }

    /// The agents whose messages the oldest step in progress still waits for (ascending): a
    /// neighbour whose relative measurement is missing, the sweep partners (tracking law) and,
    /// with ahead timing, the neighbours whose velocities are missing. Empty when no step is in
    /// progress. `/agent_<k>/status` reports it once the watchdog has tripped (issue 19).
    pub fn waiting_for(&self) -> Vec<AgentId> {
        let Some(s) = self.steps.values().find(|s| !s.done) else { return vec![] };
        let p = &self.p;
        let mut v = Vec::new();
        for (i, &n) in p.neighbors.iter().enumerate() {
            if s.rel[i].is_none() || (self.timing.is_ahead() && s.v_nb[i].is_none()) {
                v.push(n);
            }
        }
        if p.law == LawKind::Tracking {
            if s.left.is_none() {
                v.push(p.sweep_left);
            }
            if s.right.is_none() {
                v.push(p.sweep_right);
            }
        }
        v.sort_unstable();
        v.dedup();
        v
    }

    /// The sweep messages this follower uses, (sender, kind): what its shell subscribes to (each
    /// kind has its own topic, so nothing it would drop is delivered: a DDS event each, issue 7).
    /// Tracking law: the left partner's β when it is an inner agent, else its velocity, and the
    /// right partner's velocity; ahead timing also predicts from both neighbours' velocities.
    /// Gain law: nothing, or with ahead timing both neighbours' velocities.
    pub fn sweep_inputs(&self) -> Vec<(AgentId, SweepKind)> {
        let p = &self.p;
        let mut v = Vec::new();
        if p.law == LawKind::Tracking {
            v.push((p.sweep_left, if p.sweep_left_is_inner { SweepKind::Beta } else { SweepKind::Velocity }));
            v.push((p.sweep_right, SweepKind::Velocity));
        }
        if self.timing.is_ahead() {
            v.extend(p.neighbors.iter().map(|&n| (n, SweepKind::Velocity)));
        }
        v.sort_by_key(|&(n, k)| (n, k == SweepKind::Velocity));
        v.dedup();
        v
    }

    /// Follow the world's clock (sim time, `/clock`): until [`Self::clock`] is first called the
    /// inputs are held (a follower that (re)joins a running team is first replayed the history
    /// of its topics, older than the present: a reliable transient-local writer keeps every
    /// sample a dead reader never acknowledged, and replays them all); then inputs stamped more
    /// than the input age bound ([`Self::set_max_input_age`]) before the clock are rejected as [`Rejected::Old`], and the
    /// clock jumping back (the world restarted: ROS's convention for a backward time jump) starts
    /// a new session.
    pub fn follow_clock(&mut self) {
        if matches!(self.clock, ClockState::Off) {
            self.clock = ClockState::Waiting(Default::default());
        }
    }

    /// The world's time now (call on every `/clock`, with [`Self::follow_clock`]); returns the
    /// outputs of the inputs held until the first one (rejections counted).
    pub fn clock(&mut self, now: f64) -> Vec<Output> {
        match std::mem::take(&mut self.clock) {
            ClockState::Off => Vec::new(),
            ClockState::Free => {
                self.clock = ClockState::At(now, Default::default());
                Vec::new()
            }
            ClockState::Waiting(held) => {
                self.clock = ClockState::At(now, Default::default());
                held.into_iter().filter_map(|i| self.handle(i).ok()).flatten().collect()
            }
            ClockState::At(prev, old) => {
                self.clock = ClockState::At(now, Default::default());
                if now + 0.5 * self.h < prev {
                    self.new_session();
                    // the new world's first messages, rejected as old before its clock was seen
                    let horizon = formation_node::wire::MAX_AHEAD_S;
                    return old
                        .into_iter()
                        .filter(|i| stamp_of(i) <= now + horizon)
                        .filter_map(|i| self.handle(i).ok())
                        .flatten()
                        .collect();
                }
                Vec::new()
            }
        }
    }

    /// Inputs are waiting for the first `/clock` ([`Self::follow_clock`]).
    pub fn is_holding(&self) -> bool {
        matches!(&self.clock, ClockState::Waiting(h) if !h.is_empty())
    }

    /// No `/clock` came in time (the shell's wall-clock bound): take the held inputs as they are
    /// and follow the clock from its first value on. A lockstep world publishes its t = 0 clock
    /// once, maybe before this node's subscription matched, and then waits for tick 0's answers:
    /// holding for ever would stall it.
    pub fn release_held(&mut self) -> Vec<Output> {
        match std::mem::take(&mut self.clock) {
            ClockState::Waiting(held) => {
                self.clock = ClockState::Free;
                held.into_iter().filter_map(|i| self.handle(i).ok()).flatten().collect()
            }
            other => {
                self.clock = other;
                Vec::new()
            }
        }
    }

    fn new_session(&mut self) {
        self.steps.clear();
        self.last_command_step = None;
        self.session = Default::default();
        self.counters.sessions += 1;
    }

    pub fn timing(&self) -> Timing {
        self.timing
    }

    pub fn params(&self) -> &FollowerParams {
        &self.p
    }

    /// The two agents whose topics this follower subscribes to.
    pub fn neighbours(&self) -> [AgentId; 2] {
        self.p.neighbors
    }

    fn slot(&self, id: AgentId) -> Option<usize> {
        self.p.neighbors.iter().position(|&n| n == id)
    }

    /// Feed one input; returns what to publish, or why the input was ignored.
    pub fn handle(&mut self, input: Input) -> Result<Vec<Output>, Rejected> {
        let (step, stamp) = match &input {
            Input::Relative { step, stamp, .. } | Input::Sweep { step, stamp, .. } => (*step, *stamp),
        };
        // What is wrong with the message itself comes first.
        if let Err(why) = self.validate(&input) {
            self.counters.rejected += 1;
            return Err(why);
        }
        match &mut self.clock {
            ClockState::Off | ClockState::Free => {}
            ClockState::Waiting(held) => {
                held.push_back(input);
                if held.len() > HELD_MAX {
                    held.pop_front();
                    self.counters.held_dropped += 1;
                }
                return Ok(Vec::new());
            }
            ClockState::At(now, old) => {
                let now = *now;
                let periods = self.max_age;
                if stamp < now - periods as f64 * self.h {
                    old.push_back(input);
                    if old.len() > OLD_KEPT {
                        old.pop_front();
                    }
                    self.counters.rejected += 1;
                    self.counters.shed += 1;
                    return Err(Rejected::Old { stamp, now, periods });
                }
            }
        }
        // The world numbers the steps: measurements far from the current steps, consistently,
        // mean it restarted (a new session): start the step window again.
        if matches!(input, Input::Relative { .. }) && self.session.observe(step, STEP_WINDOW) {
            self.new_session();
            self.session.observe(step, STEP_WINDOW);
        }
        // Outside the window around the last completed step: nothing can use it (saturating: a
        // step from the wire may be anything, u64::MAX included).
        if let Some(done) = self.last_command_step {
            if step.saturating_add(STEP_WINDOW) < done {
                self.counters.rejected += 1;
                return Err(Rejected::Stale { step, newest: done });
            }
        }
        // Far ahead of the world's newest step (the relative measurements' steps: a follower
        // that waited for a dead neighbour is far behind them, that is no reason to reject them).
        if let Some(newest) = self.session.newest() {
            if step > newest.saturating_add(FUTURE_LIMIT) {
                self.counters.rejected += 1;
                return Err(Rejected::Future { step, newest });
            }
        }
        let res = self.apply(input, step, stamp);
        if res.is_err() {
            self.counters.rejected += 1;
        }
        let out = res?;
        // Keep at most STEP_WINDOW steps in progress; drop the one farthest from the last completed
        // step (a stray message with an absurd step number cannot push real steps out) — or from
        // the world's newest step when that is further ahead than the window: a follower that
        // waited for a dead neighbour must drop its never-to-complete old steps, not the new
        // ones (anchored at its last completed step it kept the old ones for ever and never
        // completed a step again once the neighbour was back).
        while self.steps.len() > STEP_WINDOW as usize {
            let anchor = match (self.last_command_step, self.session.newest()) {
                (Some(done), Some(newest)) if newest > done.saturating_add(STEP_WINDOW) => newest,
                (Some(done), _) => done,
                (None, _) => step,
            };
            let far = *self.steps.keys().max_by_key(|&&k| k.abs_diff(anchor)).expect("non-empty");
            self.steps.remove(&far);
        }
        Ok(out)
    }

    fn validate(&self, input: &Input) -> Result<(), Rejected> {
        let (sender, finite) = match input {
            Input::Relative { target, g_rel, .. } => (*target, g_rel.iter().all(|v| v.is_finite())),
            Input::Sweep { sender, value, .. } => (*sender, value.iter().all(|v| v.is_finite())),
        };
        if self.slot(sender).is_none() {
            return Err(Rejected::NotANeighbour { sender });
        }
        if !finite {
            return Err(Rejected::NotFinite { sender });
        }
        Ok(())
    }

    fn apply(&mut self, input: Input, step: u64, stamp: f64) -> Result<Vec<Output>, Rejected> {
        match input {
            Input::Relative { target, g_rel, .. } => {
                let slot = self.slot(target).ok_or(Rejected::NotANeighbour { sender: target })?;
                if !g_rel.iter().all(|v| v.is_finite()) {
                    return Err(Rejected::NotFinite { sender: target });
                }
                let st = self.steps.entry(step).or_default();
                st.stamp = stamp;
                st.measured[slot] = Some(g_rel);
                // a prediction already in use is kept (the step's sweep must use one consistent
                // input); the measurement serves the prediction of the next step
                if st.rel[slot].is_none() {
                    st.rel[slot] = Some(g_rel);
                }
            }
            Input::Sweep { sender, kind, value, .. } => {
                if self.slot(sender).is_none() {
                    return Err(Rejected::NotANeighbour { sender });
                }
                if !value.iter().all(|v| v.is_finite()) {
                    return Err(Rejected::NotFinite { sender });
                }
                let slot = self.slot(sender).expect("checked above");
                if kind == SweepKind::Velocity && self.timing.is_ahead() {
                    self.steps.entry(step).or_default().v_nb[slot] = Some(value);
                }
                if self.p.law == LawKind::Gain {
                    return Ok(self.predict_from(step));
                }
                let st = self.steps.entry(step).or_default();
                st.stamp = stamp;
                if sender == self.p.sweep_left {
                    let wanted = if self.p.sweep_left_is_inner { SweepKind::Beta } else { SweepKind::Velocity };
                    if kind == wanted {
                        st.left = Some(value);
                    }
                }
                if sender == self.p.sweep_right && kind == SweepKind::Velocity {
                    st.right = Some(value);
                }
            }
        }
        let mut out = self.progress(step);
        out.extend(self.predict_from(step));
        Ok(out)
    }

    /// Ahead timing: the predictions that an input for `step` may have made possible — of
    /// step + 1 and, pipelined, of step + 2 (a measurement of t_k arrives when step k + 1 is
    /// already done: it feeds the prediction of step k + 2).
    fn predict_from(&mut self, step: u64) -> Vec<Output> {
        let mut out = Vec::new();
        for k in step..=step.saturating_add(self.timing.lookahead().saturating_sub(1)) {
            out.extend(self.predict(k));
        }
        out
    }

    /// rel(k) of both neighbours: as measured, or predicted from the measurement of a step at
    /// most `back` steps earlier and the velocities of the steps between (exact under the
    /// zero-order hold; yaw wrapped to (−π, π] as the world's sensor does).
    fn estimate(&self, k: u64, back: u64) -> Option<[Vector3<f64>; 2]> {
        let st = self.steps.get(&k)?;
        if let (Some(m0), Some(m1)) = (st.measured[0], st.measured[1]) {
            return Some([m0, m1]);
        }
        if back == 0 {
            return None;
        }
        let prev = self.steps.get(&k.checked_sub(1)?)?;
        let (Some(v0), Some(v1), Some(u)) = (prev.v_nb[0], prev.v_nb[1], prev.velocity) else { return None };
        let e = self.estimate(k - 1, back - 1)?;
        Some([advance(e[0], v0, u, self.h), advance(e[1], v1, u, self.h)])
    }

    /// Ahead timing: once step `k` is done, both neighbours' velocities are known and rel(k)
    /// is known ([`Self::estimate`]: measured, or pipelined from the measurement of step k − 1),
    /// predict the relative measurements of step k+1 and advance it.
    fn predict(&mut self, k: u64) -> Vec<Output> {
        let lookahead = self.timing.lookahead();
        if lookahead == 0 {
            return vec![];
        }
        let h = self.h;
        let Some(st) = self.steps.get(&k) else { return vec![] };
        if st.predicted_next {
            return vec![];
        }
        let (Some(v0), Some(v1), Some(u)) = (st.v_nb[0], st.v_nb[1], st.velocity) else {
            return vec![];
        };
        let Some([e0, e1]) = self.estimate(k, lookahead - 1) else { return vec![] };
        let Some(st) = self.steps.get_mut(&k) else { return vec![] };
        st.predicted_next = true;
        let stamp = next_stamp(st.stamp, h);
        let pred = [advance(e0, v0, u, h), advance(e1, v1, u, h)];
        let Some(k1) = k.checked_add(1) else { return vec![] };
        let next = self.steps.entry(k1).or_default();
        if next.done || (next.rel[0].is_some() && next.rel[1].is_some()) {
            return vec![]; // measured already (a late prediction): nothing to add
        }
        next.stamp = stamp;
        for (slot, r) in pred.into_iter().enumerate() {
            if next.rel[slot].is_none() {
                next.rel[slot] = Some(r);
            }
        }
        self.counters.predicted += 1;
        let mut out = self.progress(k1);
        // step k+1 may complete at once (gain law, or its sweep inputs already here)
        out.extend(self.predict(k1));
        out
    }

    /// Advance step `step` as far as its inputs allow.
    fn progress(&mut self, step: u64) -> Vec<Output> {
        let p = &self.p;
        let Some(st) = self.steps.get_mut(&step) else { return vec![] };
        if st.done {
            return vec![];
        }
        let (Some(r0), Some(r1)) = (st.rel[0], st.rel[1]) else { return vec![] };
        let mut out = Vec::new();
        let velocity = match p.law {
            LawKind::Gain => laws::gain_law(p, &r0, &r1),
            LawKind::Tracking => {
                let rel_of = |id: AgentId| if id == p.neighbors[0] { r0 } else { r1 };
                if st.beta.is_none() {
                    let Some(x_left) = st.left else { return out };
                    let beta = laws::sweep_forward(p, &rel_of(p.sweep_left), &rel_of(p.sweep_right), &x_left);
                    st.beta = Some(beta);
                    out.push(Output::Sweep { step, stamp: st.stamp, kind: SweepKind::Beta, value: beta });
                }
                let Some(v_right) = st.right else { return out };
                laws::sweep_backward(p, &st.beta.expect("set above"), &v_right)
            }
        };
        st.done = true;
        st.velocity = Some(velocity);
        let stamp = st.stamp;
        out.push(Output::Sweep { step, stamp, kind: SweepKind::Velocity, value: velocity });
        if self.last_command_step.is_some_and(|last| last > step) {
            self.counters.superseded += 1;
        } else {
            self.last_command_step = Some(step);
            self.counters.commands += 1;
            out.push(Output::Command { step, stamp, velocity });
        }
        out
    }
}
