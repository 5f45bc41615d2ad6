//! planner_node — the maneuver planner's logic, without DDS.
//!
//! The planner holds the current plan of the maneuver parameters s(t), τ(t) of the paper's target
//! formation (eq. equ_nc, g*_k = S(θ, s) g̃_k + τ) as a function of (clock) time, and answers
//! `ManeuverGoal` and `Mission` requests by replacing it:
//!
//! * initially the scenario table of the formation file (natural cubic spline or PCHIP, via
//!   [`ManeuverTrajectory`](formation_core::maneuver::ManeuverTrajectory)), started at
//!   `start_time`; without a scenario a constant (s, τ);
//! * a goal replaces it by a quintic from the current state to the goal: value, velocity **and
//!   acceleration** match the previous plan at the junction (C²), and the goal is reached
//!   exactly, with zero velocity and acceleration, at the end ([`segment::Quintic`], built on
//!   formation_core's minimum-jerk `smooth_transition`). If that transition would sweep a target
//!   through an obstacle, the optimizer shapes it around ([`avoid`]), or the goal is refused.
//! * a mission replaces it by a waypoint table (times relative to the junction).
//!
//! Every request is checked along the whole plan against every constraint of the paper's
//! Section "Discussions for Practical Scenarios" ([`constraints`]); a rejected request leaves the
//! plan untouched and yields a reason naming the constraint, the agents / edge, the time and the
//! value. A resend of the goal being executed is answered without re-planning.
//!
//! Modules: [`nominal`] (g̃, θ, G), [`constraints`] (validation), [`segment`] (trajectory
//! segments), [`planner`] (goal and mission planning), [`obstacles`] and [`avoid`] (obstacle
//! planning), [`worker`] (planning off the control path).
//!
//! Nothing here panics on any input: every message field may be NaN, huge or negative.

pub mod action;
pub mod avoid;
pub mod constraints;
pub mod error;
pub mod nominal;
pub mod obstacles;
pub mod planner;
pub mod schedule;
pub mod segment;
pub mod settings;
pub mod shell;
pub mod supervise;
pub mod worker;

#[cfg(test)]
mod status_tests {
    use super::StatusCode;

    #[test]
    fn codes_are_the_messages_and_round_trip() {
        use formation_msgs::msg::PlannerStatus as M;
        assert_eq!(StatusCode::Rejected.code(), M::STATUS_REJECTED);
        assert_eq!(StatusCode::Idle.code(), M::STATUS_IDLE);
        for c in 0..=255u8 {
            if let Some(s) = StatusCode::from_code(c) {
                assert_eq!(s.code(), c);
            }
        }
        let all: Vec<u8> = (0..=255u8).filter(|c| StatusCode::from_code(*c).is_some()).collect();
        assert_eq!(all.len(), 5, "five distinct codes: {all:?}");
    }
}

pub use constraints::{ConstraintKind, Constraints, Limits, Violation};
pub use error::{PlannerError, Result};
pub use nominal::Nominal;
pub use obstacles::ConvexPolygon;
pub use planner::{
    Goal, InitialPlan, MissionRequest, Plan, Planner, PlannerConfig, Prepared, Status, Waypoint, REPEAT_TOLERANCE,
};
pub use segment::{Kinematics, Quintic, Segment};

/// The planner's status (formation_msgs/msg/PlannerStatus `status`): one enum, its wire code
/// from the message's own constants (defined once, in the .msg).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StatusCode {
    Idle,
    Accepted,
    Executing,
    Done,
    Rejected,
}

impl StatusCode {
    /// The code on the wire.
    pub fn code(self) -> u8 {
        use formation_msgs::msg::PlannerStatus as M;
        match self {
            StatusCode::Idle => M::STATUS_IDLE,
            StatusCode::Accepted => M::STATUS_ACCEPTED,
            StatusCode::Executing => M::STATUS_EXECUTING,
            StatusCode::Done => M::STATUS_DONE,
            StatusCode::Rejected => M::STATUS_REJECTED,
        }
    }

    /// The code of a message (None: not one of the five).
    pub fn from_code(code: u8) -> Option<StatusCode> {
        use StatusCode::*;
        [Idle, Accepted, Executing, Done, Rejected].into_iter().find(|s| s.code() == code)
    }

    /// As the log lines say it: `IDLE`, `ACCEPTED`, ...
    pub fn name(self) -> &'static str {
        match self {
            StatusCode::Idle => "IDLE",
            StatusCode::Accepted => "ACCEPTED",
            StatusCode::Executing => "EXECUTING",
            StatusCode::Done => "DONE",
            StatusCode::Rejected => "REJECTED",
        }
    }
}

/// Shortest accepted explicit goal duration (s). Shorter ones would be a jump in all but name.
pub const MIN_DURATION: f64 = 1e-3;
/// Longest duration the shortest-duration search tries (s).
pub const MAX_SEARCH_DURATION: f64 = 1e5;

#[cfg(test)]
mod tests;
