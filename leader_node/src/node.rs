//! The leader as the agent loop runs it: [`LeaderNode`] ([`LeaderStep`] with its maneuver
//! timeout and the planner-silence state) as a
//! [`ControlStep`](formation_node::control::ControlStep). The node's own parameters are
//! `formation_node::agent_params::AgentNodeParams` (the formation's per-agent parameters are read
//! by `formation_core::params::LeaderParams`; a name neither knows is an error).

use formation_msgs::msg::SweepMessage;
use formation_node::control::{ControlStep, DesignAnswer, Emit};
use formation_node::logging::said;

use crate::{Command, Fix, LeaderError, LeaderStep, Maneuver};

/// What a leader's inbox carries besides odometry.
pub enum Input {
    Fix(Fix),
    Maneuver(Maneuver),
}

/// The leader's law with what its loop needs around it: how long a tick waits for its maneuver
/// sample, and whether the planner is silent (said on each change).
pub struct LeaderNode {
    pub step: LeaderStep,
    /// s (wall) a fix waits for its tick's maneuver sample before [`LeaderStep::flush`]
    pub maneuver_timeout: f64,
    flushes: u64,
    was_holding: bool,
    /// the design epoch (issue 19): the accepted designs', the newest
    epoch: u32,
    /// why it commands nothing more (not a member of a new design, or the team stopped)
    stopped: Option<String>,
}

impl LeaderNode {
    pub fn new(step: LeaderStep, maneuver_timeout: f64) -> Self {
        LeaderNode {
            step,
            maneuver_timeout: maneuver_timeout.max(0.001),
            flushes: 0,
            was_holding: false,
            epoch: 0,
            stopped: None,
        }
    }

    fn id(&self) -> u32 {
        self.step.params().agent_id
    }
}

/// The sweep message first (the followers that sense this leader wait for it), then the command.
fn emits(cs: Vec<Command>) -> impl Iterator<Item = Emit> {
    cs.into_iter().flat_map(|c| {
        [
            Emit::Sweep { step: c.step, stamp: c.stamp, kind: SweepMessage::KIND_VELOCITY, value: c.velocity },
            Emit::Command { stamp: c.stamp, velocity: c.velocity },
        ]
    })
}

impl ControlStep for LeaderNode {
    type Input = Input;
    type Error = LeaderError;

    fn label(&self) -> String {
        format!("leader {}", self.id())
    }

    fn epoch(&self) -> u32 {
        self.epoch
    }

    /// A leader keeps its law across a design switch when its parameters are unchanged (the
    /// survivors' design keeps θ): only its sweep messages' fingerprint changes at the apply tick.
    /// A changed θ is not carried yet (said); not a member, or a stopped team: nothing more.
    fn on_design(&mut self, m: &formation_msgs::msg::FormationDesign, now: f64) -> DesignAnswer {
        use formation_core::params::{AgentParams, LeaderParams};
        use formation_core::reconfig::Role;
        use formation_node::design_msg::{received, Received};
        let me = self.label();
        let warn = |line: String| DesignAnswer { lines: vec![(true, line)], ..Default::default() };
        let a = match received(m) {
            Err(e) => return warn(format!("{me}: /formation/design rejected: {e}")),
            Ok(Received::Stop { epoch, reason, .. }) => {
                self.stopped = Some(reason.clone());
                return warn(format!("{me}: the team stops (epoch {epoch}): {reason}; commanding nothing more"));
            }
            Ok(Received::Switch(a)) => a,
        };
        let tick = (now.max(0.0) * self.step.params().control_rate).round() as u64;
        match a.accept_for(self.id(), self.epoch, tick) {
            Err(e) => warn(format!("{me}: /formation/design of epoch {} rejected: {e}", a.epoch)),
            Ok(Role::Dropped) => {
                self.stopped = Some(format!("not a member of the design of epoch {}", a.epoch));
                warn(format!("{me}: not a member of the design of epoch {}: commanding nothing more", a.epoch))
            }
            // the same law, maybe at another rate (issue 21: a rate step keeps the numbering;
            // the step predicts to the next control tick of the new grid from the apply tick)
            Ok(Role::Member(AgentParams::Leader(p)))
                if LeaderParams { control_rate: self.step.params().control_rate, ..p.clone() } == *self.step.params() =>
            {
                let nominal = self.step.params().control_rate;
                let Some(stride) = formation_core::rate::stride_of(nominal, p.control_rate) else {
                    return warn(format!(
                        "{me}: /formation/design of epoch {} rejected: {} Hz is not the nominal {nominal} Hz divided by a whole number",
                        a.epoch, p.control_rate
                    ));
                };
                self.step.set_grid(formation_core::rate::TickGrid::new(a.apply_tick, stride));
                self.epoch = a.epoch;
                let rate = if stride == 1 { String::new() } else { format!(" at {} Hz (every {stride} ticks)", p.control_rate) };
                DesignAnswer {
                    lines: vec![(
                        false,
                        format!("{me}: design of epoch {} (fingerprint {}) from tick {}: same law{rate}", a.epoch, a.fingerprint, a.apply_tick),
                    )],
                    fingerprint_from: Some((a.apply_tick, a.fingerprint)),
                    stride_from: Some((a.apply_tick as f64 / nominal, stride)),
                }
            }
            Ok(Role::Member(_)) => warn(format!(
                "{me}: the design of epoch {} changes this leader's parameters (θ re-chosen or a role change): not carried yet; keeping the running design",
                a.epoch
            )),
        }
    }

    fn handle(&mut self, input: Input) -> Result<Vec<Emit>, LeaderError> {
        if self.stopped.is_some() {
            return Ok(vec![]);
        }
        let is_fix = matches!(input, Input::Fix(_));
        let cs = match input {
            Input::Fix(f) => self.step.on_fix(f)?,
            Input::Maneuver(m) => self.step.on_maneuver(m)?,
        };
        // a fresh GPS fix keeps the watchdog quiet even while it waits for its maneuver sample;
        // a silent planner is not a fault (the last maneuver state is held)
        let fresh = (is_fix || !cs.is_empty()).then_some(Emit::Fresh);
        Ok(fresh.into_iter().chain(emits(cs)).collect())
    }

    fn sessions(&self) -> u64 {
        self.step.counters.sessions
    }

    fn restart_note(&self) -> &'static str {
        "a GPS fix older than the newest; old commands dropped"
    }

    fn fresh_inputs(&self) -> &'static str {
        "a fresh GPS fix"
    }

    fn fresh_on_command(&self) -> bool {
        false
    }

    fn counters(&self) -> &dyn std::fmt::Debug {
        &self.step.counters
    }

    fn wake_after(&self) -> Option<f64> {
        self.step.has_pending().then_some(self.maneuver_timeout)
    }

    fn on_wake(&mut self) -> (Vec<Emit>, Vec<String>) {
        let cs = self.step.flush();
        let mut notes = vec![];
        if let Some(c) = cs.last() {
            self.flushes += 1;
            if said(self.flushes, 1000) {
                notes.push(format!(
                    "leader {}: no maneuver sample for t = {:.3} s after {:.3} s; extrapolated {:.3} s ({} so far)",
                    self.id(),
                    c.stamp,
                    self.maneuver_timeout,
                    c.extrapolated,
                    self.flushes
                ));
            }
        }
        if self.step.is_holding() != self.was_holding {
            self.was_holding = self.step.is_holding();
            if self.was_holding {
                notes.push(format!("leader {}: the planner is silent: holding the last maneuver state", self.id()));
            }
        }
        (emits(cs).collect(), notes)
    }

    fn wants_poll(&self) -> bool {
        true
    }

    fn poll(&mut self) -> Option<String> {
        if self.step.is_holding() == self.was_holding {
            return None;
        }
        self.was_holding = self.step.is_holding();
        Some(format!(
            "leader {}: {}",
            self.id(),
            if self.was_holding {
                "the planner is silent: holding the last maneuver state"
            } else {
                "the planner is back: blending onto its samples"
            }
        ))
    }
}
