//! The follower as the agent loop runs it: [`FollowerStep`] as a
//! [`ControlStep`](formation_node::control::ControlStep). The node's own parameters are
//! `formation_node::agent_params::AgentNodeParams` (the formation's per-agent parameters are read
//! by `formation_core::params::FollowerParams`; a name neither knows is an error).

use formation_node::control::{ControlStep, Emit};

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
