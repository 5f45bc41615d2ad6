//! The follower as the agent loop runs it: [`FollowerStep`] as a
//! [`ControlStep`](formation_node::control::ControlStep). The node's own parameters are
//! `formation_node::agent_params::AgentNodeParams` (the formation's per-agent parameters are read
//! by `formation_core::params::FollowerParams`; a name neither knows is an error).

use formation_node::control::{ControlStep, DesignAnswer, Emit};

use crate::{FollowerStep, Input, Output, Rejected};

/// How long inputs wait for the first `/clock` (s, wall) before they are taken unchecked
/// ([`FollowerStep::release_held`]).
pub const HOLD_FOR_CLOCK_S: f64 = 1.0;

fn emits(outputs: Vec<Output>) -> Vec<Emit> {
    outputs
        .into_iter()
        .map(|o| match o {
            Output::Sweep { step, stamp, kind, value } => {
                Emit::Sweep { step, stamp, kind: crate::wire::kind_code(kind), value }
            }
            Output::Command { stamp, velocity, .. } => Emit::Command { stamp, velocity },
        })
        .collect()
}

impl ControlStep for FollowerStep {
    type Input = Input;
    type Error = Rejected;

    fn label(&self) -> String {
        format!("follower {}", self.params().agent_id)
    }

    fn handle(&mut self, input: Input) -> Result<Vec<Emit>, Rejected> {
        FollowerStep::handle(self, input).map(emits)
    }

    fn sessions(&self) -> u64 {
        self.counters.sessions
    }

    fn restart_note(&self) -> &'static str {
        "its clock went back or its steps started again; step window reset"
    }

    fn fresh_inputs(&self) -> &'static str {
        "fresh inputs"
    }

    fn counters(&self) -> &dyn std::fmt::Debug {
        &self.counters
    }

    fn wants_clock(&self) -> bool {
        true
    }

    fn on_clock(&mut self, now: f64) -> Result<Vec<Emit>, Rejected> {
        Ok(emits(self.clock(now)))
    }

    fn waiting_for(&self) -> Vec<u32> {
        FollowerStep::waiting_for(self)
    }

    fn wake_after(&self) -> Option<f64> {
        self.is_holding().then_some(HOLD_FOR_CLOCK_S)
    }

    fn on_wake(&mut self) -> (Vec<Emit>, Vec<String>) {
        let note = format!(
            "{}: no /clock {HOLD_FOR_CLOCK_S:.1} s after the first input: taking the held inputs unchecked",
            self.label()
        );
        (emits(self.release_held()), vec![note])
    }
}

/// The wire checks' view of the designs a follower may receive messages of (issue 19): the
/// running design's neighbours and fingerprint and, around a switch, the other one's.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Accept {
    /// neighbour pairs, the running design's first
    pub neighbours: Vec<[formation_core::config::AgentId; 2]>,
    /// design fingerprints (0 in the list: any)
    pub fingerprints: Vec<u64>,
}

/// The follower as the agent loop runs it with design switches: a
/// [`FollowerSwitch`](crate::switch::FollowerSwitch) as a `ControlStep`, and the shared
/// [`Accept`] its shell's wire checks read.
pub struct Follower {
    pub sw: crate::switch::FollowerSwitch,
    pub accept: std::sync::Arc<std::sync::Mutex<Accept>>,
    rate: f64,
    epoch_seen: u32,
    /// world restarts counted by the steps of earlier designs
    sessions_before: u64,
    resubscribe: Option<Vec<(u32, u8)>>,
}

impl Follower {
    pub fn new(step: FollowerStep, timing: formation_node::Timing, follow_clock: bool, fingerprint: u64) -> Self {
        let accept = Accept { neighbours: vec![step.neighbours()], fingerprints: vec![fingerprint] };
        let rate = step.params().control_rate;
        Follower {
            sw: crate::switch::FollowerSwitch::new(step, timing, follow_clock),
            accept: std::sync::Arc::new(std::sync::Mutex::new(accept)),
            rate,
            epoch_seen: 0,
            sessions_before: 0,
            resubscribe: None,
        }
    }

    /// A spare that joined (agent_node::join): the design of `epoch` from step `from_step` on.
    pub fn joined_at(mut self, epoch: u32, from_step: u64) -> Self {
        self.sw = self.sw.joined_at(epoch, from_step);
        self.epoch_seen = epoch;
        self
    }

    fn accept(&self) -> std::sync::MutexGuard<'_, Accept> {
        self.accept.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// After an input: did the follower switch design? Then its sweep topics change.
    fn after_input(&mut self, sessions_of_old: u64) {
        if self.sw.epoch() != self.epoch_seen {
            self.epoch_seen = self.sw.epoch();
            self.sessions_before += sessions_of_old;
            let topics = self.sw.sweep_inputs().into_iter().map(|(a, k)| (a, crate::wire::kind_code(k))).collect();
            self.resubscribe = Some(topics);
            let now = self.sw.current().neighbours();
            let mut acc = self.accept();
            acc.neighbours.retain(|n| *n != now);
            acc.neighbours.insert(0, now);
            acc.neighbours.truncate(2);
        }
    }
}

impl ControlStep for Follower {
    type Input = Input;
    type Error = Rejected;

    fn label(&self) -> String {
        self.sw.current().label()
    }

    fn handle(&mut self, input: Input) -> Result<Vec<Emit>, Rejected> {
        let old = self.sw.current().counters.sessions;
        let r = self.sw.handle(input).map(emits);
        self.after_input(old);
        r
    }

    fn sessions(&self) -> u64 {
        self.sessions_before + self.sw.current().counters.sessions
    }

    fn restart_note(&self) -> &'static str {
        self.sw.current().restart_note()
    }

    fn fresh_inputs(&self) -> &'static str {
        "fresh inputs"
    }

    fn counters(&self) -> &dyn std::fmt::Debug {
        &self.sw.current().counters
    }

    fn wants_clock(&self) -> bool {
        true
    }

    fn on_clock(&mut self, now: f64) -> Result<Vec<Emit>, Rejected> {
        Ok(emits(self.sw.clock(now)))
    }

    fn wake_after(&self) -> Option<f64> {
        self.sw.current().is_holding().then_some(HOLD_FOR_CLOCK_S)
    }

    fn on_wake(&mut self) -> (Vec<Emit>, Vec<String>) {
        self.sw.current_mut().on_wake()
    }

    fn waiting_for(&self) -> Vec<u32> {
        self.sw.current().waiting_for()
    }

    fn epoch(&self) -> u32 {
        self.sw.epoch()
    }

    fn take_resubscribe(&mut self) -> Option<Vec<(u32, u8)>> {
        self.resubscribe.take()
    }

    fn on_design(&mut self, m: &formation_msgs::msg::FormationDesign, now: f64) -> DesignAnswer {
        use crate::switch::Switch;
        use formation_node::design_msg::{received, Received};
        let me = self.label();
        let tick = (now.max(0.0) * self.rate).round() as u64;
        let warn = |line: String| DesignAnswer { lines: vec![(true, line)], ..Default::default() };
        match received(m) {
            Err(e) => warn(format!("{me}: /formation/design rejected: {e}")),
            Ok(Received::Stop { epoch, reason, .. }) => {
                self.sw.on_stop(epoch, &reason);
                warn(format!("{me}: the team stops (epoch {epoch}): {reason}; commanding nothing more"))
            }
            Ok(Received::Switch(a)) => match self.sw.on_design(&a, tick) {
                Err(e) => warn(format!("{me}: /formation/design of epoch {} rejected: {e}", a.epoch)),
                Ok(Switch::Dropped { epoch }) => {
                    warn(format!("{me}: not a member of the design of epoch {epoch}: commanding nothing more"))
                }
                Ok(Switch::Pending { epoch, apply_tick, neighbours, stride }) => {
                    let mut acc = self.accept();
                    acc.neighbours.push(neighbours);
                    acc.fingerprints.retain(|&f| f != a.fingerprint);
                    acc.fingerprints.push(a.fingerprint);
                    if acc.fingerprints.len() > 2 {
                        acc.fingerprints.remove(0);
                    }
                    drop(acc);
                    // read the new partners' topics from now on, so they have matched at the switch
                    let topics = self
                        .sw
                        .sweep_inputs_with_pending()
                        .into_iter()
                        .map(|(a, k)| (a, crate::wire::kind_code(k)))
                        .collect();
                    self.resubscribe = Some(topics);
                    DesignAnswer {
                        lines: vec![(
                            false,
                            format!("{me}: design of epoch {epoch} (fingerprint {}) from tick {apply_tick}: senses {neighbours:?}", a.fingerprint),
                        )],
                        fingerprint_from: Some((apply_tick, a.fingerprint)),
                        stride_from: Some((apply_tick as f64 / self.rate, stride)),
                    }
                }
            },
        }
    }
}
