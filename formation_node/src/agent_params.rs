//! The agent nodes' own parameters (agent_node and leader_node), one typed struct read once
//! beside the formation's per-agent parameters (`core_params::ParamAudit::rest`): an unknown name
//! is an error naming it, and a leader's knob given to a follower is one too.

use serde::Deserialize;

use crate::agent_io::BaseKnobs;
use crate::params::opt_double;
use crate::qos::LoopQos;
use crate::Timing;

/// Every knob of an agent node, by its ROS name, with its default.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentNodeParams {
    /// reactive | predictive | pipelined (formation_node::timing)
    pub timing: Timing,
    /// the control loop topics' reliability: reliable | best_effort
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
    /// leader: lockstep, wait for the planner's sample of each tick
    pub sync_maneuver: Option<bool>,
    /// leader: s to wait for a tick's maneuver sample before extrapolating the newest (1)
    #[serde(deserialize_with = "opt_double")]
    pub maneuver_timeout: Option<f64>,
    /// leader: s without a newer planner sample before the last one is held
    #[serde(deserialize_with = "opt_double")]
    pub maneuver_hold: Option<f64>,
    /// leader: s to blend back onto the planner's samples
    #[serde(deserialize_with = "opt_double")]
    pub maneuver_rejoin: Option<f64>,
    /// s (wall) between two `/agent_<k>/status` heartbeats (issue 19: the supervisor's
    /// evidence); 0 = none (the default)
    #[serde(deserialize_with = "crate::params::double")]
    pub status_period: f64,
    /// take the supervisor's `/formation/design` (issue 19): switch at its apply tick
    pub follow_design: bool,
    /// s (sim time): inputs stamped longer than this before the world's clock are shed
    /// unprocessed (issue 21, bounded latency); default 64 control periods (only a replayed
    /// history is that old). `run_example.sh --max-input-age auto` gives (ticks ahead + 3) periods.
    #[serde(deserialize_with = "opt_double")]
    pub max_input_age: Option<f64>,
    /// a spare (issue 19, joining; `formation.spares`): started with `agent_id` and no design's
    /// parameters, it announces itself on `/agent_<k>/status` (STATE_JOINING) until a
    /// `/formation/design` adds it, then runs from that design's apply tick; needs `follow_design`
    pub join: bool,
    /// a spare's nominal pose [x, y, phi] (m, m, rad) in the formation, announced with its join
    /// request; the supervisor declines a pose that is not the formation file's (default: none
    /// announced, the file's is taken); only with `join`
    #[serde(deserialize_with = "crate::params::opt_doubles")]
    pub nominal_pose: Option<Vec<f64>>,
}

impl Default for AgentNodeParams {
    fn default() -> Self {
        AgentNodeParams {
            timing: Timing::Reactive,
            loop_qos: LoopQos::Reliable,
            watchdog_timeout: None,
            odom_frame: "odom".into(),
            base_frame: None,
            odom_timeout: None,
            odom_qos: LoopQos::Reliable,
            use_sim_time: false,
            sync_maneuver: None,
            maneuver_timeout: None,
            maneuver_hold: None,
            maneuver_rejoin: None,
            status_period: 0.0,
            follow_design: false,
            max_input_age: None,
            join: false,
            nominal_pose: None,
        }
    }
}

impl AgentNodeParams {
    pub fn base_knobs(&self) -> BaseKnobs {
        BaseKnobs {
            odom_frame: self.odom_frame.clone(),
            base_frame: self.base_frame.clone(),
            odom_timeout: self.odom_timeout,
            odom_qos: self.odom_qos,
        }
    }

    /// A follower reads none of the leader's knobs: one set is an error naming it — unless it
    /// follows `/formation/design`: then it may be promoted to leader (issue 19: a follower
    /// marked `gps: true` replaces a lost leader) and reads them for that.
    pub fn follower(self, node: &str) -> crate::Result<Self> {
        if self.join && !self.follow_design {
            return Err(crate::Error::ParamStruct {
                node: node.into(),
                name: "join".into(),
                source_desc: None,
                reason: "a spare joins through the supervisor's /formation/design: set follow_design:=true too".into(),
            });
        }
        if let Some(v) = &self.nominal_pose {
            let bad = |reason: String| crate::Error::ParamStruct {
                node: node.into(),
                name: "nominal_pose".into(),
                source_desc: None,
                reason,
            };
            if !self.join {
                return Err(bad("a spare's announced pose: only with join:=true".into()));
            }
            if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
                return Err(bad(format!("{v:?}: must be 3 finite numbers [x, y, phi] (m, m, rad)")));
            }
        }
        if self.follow_design {
            return Ok(self);
        }
        let leader_only = [
            ("sync_maneuver", self.sync_maneuver.is_some()),
            ("maneuver_timeout", self.maneuver_timeout.is_some()),
            ("maneuver_hold", self.maneuver_hold.is_some()),
            ("maneuver_rejoin", self.maneuver_rejoin.is_some()),
        ];
        match leader_only.iter().find(|(_, set)| *set) {
            Some((name, _)) => Err(crate::Error::ParamStruct {
                node: node.into(),
                name: (*name).into(),
                source_desc: None,
                reason: "a leader's parameter (leader_node); a follower does not read it".into(),
            }),
            None => Ok(self),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ParamValue, Params};

    fn params(kv: &[(&str, ParamValue)]) -> Params {
        let kv: Vec<(String, ParamValue)> = kv.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
        Params::resolve("/agent_3/agent_node", &[], &kv).unwrap()
    }

    #[test]
    fn defaults_and_a_typed_read() {
        let p: AgentNodeParams = params(&[
            ("timing", ParamValue::Str("pipelined".into())),
            ("watchdog_timeout", ParamValue::Int(1)),
            ("maneuver_timeout", ParamValue::Double(0.005)),
        ])
        .typed("leader_node")
        .unwrap();
        assert_eq!(p.timing, Timing::Pipelined);
        assert_eq!(p.watchdog_timeout, Some(1.0), "an integer where a double is expected");
        assert_eq!(p.maneuver_timeout, Some(0.005));
        assert_eq!(p.loop_qos, LoopQos::Reliable);
        assert_eq!(p.base_knobs().odom_frame, "odom");
    }

    #[test]
    fn a_leaders_knob_on_a_follower_and_a_bad_value_are_errors_naming_them() {
        let p: AgentNodeParams = params(&[("sync_maneuver", ParamValue::Bool(true))]).typed("agent_node").unwrap();
        let e = p.follower("agent_node").unwrap_err().to_string();
        assert!(e.contains("sync_maneuver") && e.contains("leader"), "{e}");
        // one that follows the designs may be promoted: it reads them
        let p: AgentNodeParams =
            params(&[("sync_maneuver", ParamValue::Bool(true)), ("follow_design", ParamValue::Bool(true))])
                .typed("agent_node")
                .unwrap();
        assert_eq!(p.follower("agent_node").unwrap().sync_maneuver, Some(true));
        let e =
            params(&[("timing", ParamValue::Str("fast".into()))]).typed::<AgentNodeParams>("agent_node").unwrap_err();
        assert!(e.to_string().contains("timing"), "{e}");
    }

    #[test]
    fn a_spares_nominal_pose_is_three_finite_numbers_given_with_join() {
        let spare = |pose: Vec<f64>, join: bool| {
            params(&[
                ("join", ParamValue::Bool(join)),
                ("follow_design", ParamValue::Bool(true)),
                ("nominal_pose", ParamValue::DoubleArray(pose)),
            ])
            .typed::<AgentNodeParams>("agent_node")
            .unwrap()
            .follower("agent_node")
        };
        let p = spare(vec![2.0, -2.5, 0.5], true).unwrap();
        assert_eq!(p.nominal_pose, Some(vec![2.0, -2.5, 0.5]));
        for (pose, join, says) in [
            (vec![2.0, -2.5], true, "must be 3 finite numbers"),
            (vec![2.0, f64::NAN, 0.0], true, "must be 3 finite numbers"),
            (vec![2.0, -2.5, 0.0], false, "only with join:=true"),
        ] {
            let e = spare(pose.clone(), join).unwrap_err().to_string();
            assert!(e.contains("nominal_pose") && e.contains(says), "{pose:?}: {e}");
        }
    }
}
