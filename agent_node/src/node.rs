//! The follower as the agent loop runs it: [`FollowerStep`] as a
//! [`ControlStep`](formation_node::control::ControlStep), and the node's own parameters, one typed
//! struct ([`NodeParams`]; the formation's per-agent parameters are read by
//! `formation_core::params::FollowerParams`, and a name neither knows is an error).

use formation_node::control::{ControlStep, Emit};
use formation_node::params::opt_double;
use formation_node::qos::LoopQos;
use formation_node::Timing;
use serde::Deserialize;

use crate::{FollowerStep, Input, Output, Rejected};

/// How long inputs wait for the first `/clock` (s, wall) before they are taken unchecked
/// ([`FollowerStep::release_held`]).
pub const HOLD_FOR_CLOCK_S: f64 = 1.0;

/// agent_node's own parameters, beside the formation's (`formation params FILE --agent K`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    /// reactive | predictive | pipelined (formation_node::timing)
    pub timing: Timing,
    /// the sweep and relative topics' reliability: reliable | best_effort
    pub loop_qos: LoopQos,
    /// s without a command from fresh inputs before the safe stop (default 5 control periods)
    #[serde(deserialize_with = "opt_double")]
    pub watchdog_timeout: Option<f64>,
    /// the base's odometry frames (REP-105)
    pub odom_frame: String,
    /// default `agent_<k>/base_link`
    pub base_frame: Option<String>,
    /// s: the oldest odometry a command may be converted at (default 5 control periods)
    #[serde(deserialize_with = "opt_double")]
    pub odom_timeout: Option<f64>,
    pub odom_qos: LoopQos,
    /// the standard ROS parameter (read by the node's clock)
    pub use_sim_time: bool,
}

impl Default for NodeParams {
    fn default() -> Self {
        NodeParams {
            timing: Timing::Reactive,
            loop_qos: LoopQos::Reliable,
            watchdog_timeout: None,
            odom_frame: "odom".into(),
            base_frame: None,
            odom_timeout: None,
            odom_qos: LoopQos::Reliable,
            use_sim_time: false,
        }
    }
}

impl NodeParams {
    pub fn base_knobs(&self) -> formation_node::agent_io::BaseKnobs {
        formation_node::agent_io::BaseKnobs {
            odom_frame: self.odom_frame.clone(),
            base_frame: self.base_frame.clone(),
            odom_timeout: self.odom_timeout,
            odom_qos: self.odom_qos,
        }
    }
}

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
