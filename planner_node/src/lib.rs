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
pub mod segment;
pub mod worker;

pub use constraints::{ConstraintKind, Constraints, Limits, Violation};
pub use error::{PlannerError, Result};
pub use nominal::Nominal;
pub use obstacles::ConvexPolygon;
pub use planner::{
    Goal, InitialPlan, MissionRequest, Plan, Planner, PlannerConfig, Prepared, Status, Waypoint, REPEAT_TOLERANCE,
};
pub use segment::{Kinematics, Quintic, Segment};

/// PlannerStatus codes: the constants of `formation_msgs/msg/PlannerStatus` (defined once, in the .msg).
pub const STATUS_IDLE: u8 = formation_msgs::msg::PlannerStatus::STATUS_IDLE;
pub const STATUS_ACCEPTED: u8 = formation_msgs::msg::PlannerStatus::STATUS_ACCEPTED;
pub const STATUS_EXECUTING: u8 = formation_msgs::msg::PlannerStatus::STATUS_EXECUTING;
pub const STATUS_DONE: u8 = formation_msgs::msg::PlannerStatus::STATUS_DONE;
pub const STATUS_REJECTED: u8 = formation_msgs::msg::PlannerStatus::STATUS_REJECTED;

/// Shortest accepted explicit goal duration (s). Shorter ones would be a jump in all but name.
pub const MIN_DURATION: f64 = 1e-3;
/// Longest duration the shortest-duration search tries (s).
pub const MAX_SEARCH_DURATION: f64 = 1e5;

#[cfg(test)]
mod tests;
