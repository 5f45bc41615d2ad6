//! The leader as the agent loop runs it: [`LeaderNode`] ([`LeaderStep`] with its maneuver
//! timeout and the planner-silence state) as a
//! [`ControlStep`](formation_node::control::ControlStep), and the node's own parameters, one typed
//! struct ([`NodeParams`]; the formation's per-agent parameters are read by
//! `formation_core::params::LeaderParams`, and a name neither knows is an error).

use formation_msgs::msg::SweepMessage;
use formation_node::control::{ControlStep, Emit};
use formation_node::params::{double, opt_double};
use formation_node::qos::LoopQos;
use formation_node::Timing;
use serde::Deserialize;

use crate::{Command, Fix, LeaderError, LeaderStep, Maneuver};

/// leader_node's own parameters, beside the formation's (`formation params FILE --agent K`).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    /// reactive | predictive | pipelined (formation_node::timing)
    pub timing: Timing,
    /// the GPS topic's reliability: reliable | best_effort
    pub loop_qos: LoopQos,
    /// s without a command from a fresh GPS fix before the safe stop (default 5 control periods)
    #[serde(deserialize_with = "opt_double")]
    pub watchdog_timeout: Option<f64>,
    /// lockstep: wait for the planner's sample of each tick
    pub sync_maneuver: bool,
    /// s to wait for a tick's maneuver sample before extrapolating the newest
    #[serde(deserialize_with = "double")]
    pub maneuver_timeout: f64,
    /// s without a newer planner sample before the last one is held
    #[serde(deserialize_with = "double")]
    pub maneuver_hold: f64,
    /// s to blend back onto the planner's samples
    #[serde(deserialize_with = "double")]
    pub maneuver_rejoin: f64,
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
            sync_maneuver: false,
            maneuver_timeout: 1.0,
            maneuver_hold: crate::DEFAULT_HOLD_S,
            maneuver_rejoin: crate::DEFAULT_REJOIN_S,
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
}

impl LeaderNode {
    pub fn new(step: LeaderStep, maneuver_timeout: f64) -> Self {
        LeaderNode { step, maneuver_timeout: maneuver_timeout.max(0.001), flushes: 0, was_holding: false }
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

    fn handle(&mut self, input: Input) -> Result<Vec<Emit>, LeaderError> {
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
            if self.flushes <= 10 || self.flushes.is_multiple_of(1000) {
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
