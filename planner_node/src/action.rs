//! The action `formation_msgs/action/Maneuver` (served as `/formation/execute_maneuver`), without
//! DDS: which planner request an action goal is, and which action events the planner's answers
//! and reports mean.
//!
//! Action goals go through the same [`Dispatcher`](crate::worker::Dispatcher) as the topic
//! interface; [`ActionTracker`] follows them:
//!
//! * a goal waits for the planner's answer to its request ([`ActionTracker::on_answer`]): the
//!   answer with the request's s, τ (a mission: its last waypoint, or "mission rejected") is its
//!   answer: REJECTED → the goal is rejected with that reason, else accepted (and it becomes the
//!   running goal);
//! * any other accepted request (another action goal, a topic goal or mission) preempts the
//!   running goal: its result is PREEMPTED (status aborted) with the new plan's description;
//! * a cancel requests a hold ([`ActionTracker::on_cancel`]): a goal to where the formation comes
//!   to rest when braking from the state at the junction over [`HOLD_DURATION`] (a minimum-jerk
//!   quintic from that state: smooth); when the hold is DONE the result is CANCELED; if the
//!   planner rejects the hold, ABORTED with the reason (the plan goes on);
//! * the planner's DONE report of the running goal's plan ([`ActionTracker::on_report`]) ends it
//!   as SUCCEEDED.

use std::collections::VecDeque;

use formation_msgs::action::{ManeuverFeedback, ManeuverGoal, ManeuverResult};

use crate::planner::{Goal, MissionRequest, Planner, Status, Waypoint};
use crate::worker::Request;
use crate::StatusCode;

/// Duration (s) of the smooth stop after a cancel.
pub const HOLD_DURATION: f64 = 1.0;

/// The planner request of an action goal: a mission when it has waypoints, else a goal.
pub fn request_of(g: &ManeuverGoal) -> Request {
    if g.waypoints.is_empty() {
        Request::Goal(Goal { s: g.s, tau: g.tau, duration: g.duration })
    } else {
        Request::Mission(MissionRequest {
            interpolation: g.interpolation.clone(),
            waypoints: g.waypoints.iter().map(|w| Waypoint { t: w.t, s: w.s, tau: w.tau }).collect(),
        })
    }
}

fn same(a: &[f64; 3], b: &[f64; 3]) -> bool {
    a.iter().zip(b).all(|(x, y)| x == y || (x.is_nan() && y.is_nan()) || (x - y).abs() <= 1e-12)
}

/// Whether `st` is the planner's answer to `request`.
fn answers(request: &Request, st: &Status) -> bool {
    match request {
        Request::Goal(g) => same(&g.s, &st.s_goal) && same(&g.tau, &st.tau_goal) && !st.reason.starts_with("mission"),
        Request::Mission(m) => {
            if st.status == StatusCode::Rejected {
                st.reason.starts_with("mission rejected")
            } else {
                st.reason.contains("mission")
                    && m.waypoints.last().is_some_and(|w| same(&w.s, &st.s_goal) && same(&w.tau, &st.tau_goal))
            }
        }
    }
}

/// How an accepted action goal ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    Succeeded,
    Canceled,
    /// Preempted or aborted (ROS goal status ABORTED).
    Aborted,
}

/// What the node must do for the action.
#[derive(Debug, Clone, PartialEq)]
pub enum ActionEvent<Id> {
    /// Answer the goal request: accepted.
    Accept(Id),
    /// Answer the goal request: rejected (the reason is on /formation/planner_status too).
    Reject(Id, String),
    /// Plan this hold (a cancel): hand it to the dispatcher as a goal.
    Hold(Goal),
    /// The goal ended: send its result.
    Finish(Id, End, ManeuverResult),
}

#[derive(Debug, Clone)]
struct Running<Id> {
    id: Id,
    /// Planner time of acceptance, and the plan's end.
    t_begin: f64,
    t_end: f64,
    s_goal: [f64; 3],
    tau_goal: [f64; 3],
    /// A cancel: the hold asked for (waiting for its answer), then running.
    hold: Option<(Goal, bool)>,
}

/// The action's goals between the node and the dispatcher (see the module doc).
#[derive(Debug, Clone)]
pub struct ActionTracker<Id> {
    pending: VecDeque<(Id, Request)>,
    running: Option<Running<Id>>,
    /// The newest `max_error` of /formation/state (NaN: none yet).
    pub max_error: f64,
}

impl<Id: Copy + PartialEq> Default for ActionTracker<Id> {
    fn default() -> Self {
        Self::new()
    }
}

impl<Id: Copy + PartialEq> ActionTracker<Id> {
    pub fn new() -> Self {
        ActionTracker { pending: VecDeque::new(), running: None, max_error: f64::NAN }
    }

    /// The running (accepted, not ended) goal.
    pub fn running(&self) -> Option<Id> {
        self.running.as_ref().map(|r| r.id)
    }

    /// Whether a goal is waiting for the planner's answer.
    pub fn is_pending(&self, id: Id) -> bool {
        self.pending.iter().any(|(p, _)| *p == id)
    }

    /// A new action goal: the request to give the dispatcher.
    pub fn on_goal(&mut self, id: Id, goal: &ManeuverGoal) -> Request {
        let r = request_of(goal);
        self.pending.push_back((id, r.clone()));
        r
    }

    fn result(&self, outcome: u8, reason: String, planner: &Planner, t: f64) -> ManeuverResult {
        let k = planner.sample(t);
        ManeuverResult { outcome, reason, final_error: self.max_error, s: k.s.into(), tau: k.tau.into() }
    }

    /// An answer of the dispatcher (to some request) at planner time `t`.
    pub fn on_answer(&mut self, st: &Status, planner: &Planner, t: f64) -> Vec<ActionEvent<Id>> {
        let mut out = vec![];
        let accepted = matches!(st.status, StatusCode::Accepted | StatusCode::Executing | StatusCode::Done);
        // the answer to our hold?
        if let Some(r) = self.running.as_mut() {
            if let Some((g, started)) = r.hold.as_mut() {
                if !*started && same(&g.s, &st.s_goal) && same(&g.tau, &st.tau_goal) {
                    if accepted {
                        *started = true;
                        r.t_end = st.t_end;
                        r.s_goal = st.s_goal;
                        r.tau_goal = st.tau_goal;
                    } else {
                        let id = r.id;
                        let reason = format!("cancel: the hold was rejected, the maneuver goes on: {}", st.reason);
                        let res = self.result(ManeuverResult::OUTCOME_ABORTED, reason, planner, t);
                        self.running = None;
                        out.push(ActionEvent::Finish(id, End::Aborted, res));
                    }
                    return out;
                }
            }
        }
        let mine = self.pending.iter().position(|(_, r)| answers(r, st));
        if let Some(i) = mine {
            let (id, _) = self.pending.remove(i).expect("index in range");
            if st.status == StatusCode::Rejected {
                out.push(ActionEvent::Reject(id, st.reason.clone()));
                return out;
            }
            if let Some(r) = self.running.take() {
                let reason = format!("preempted by a newer action goal: {}", st.reason);
                let res = self.result(ManeuverResult::OUTCOME_PREEMPTED, reason, planner, t);
                out.push(ActionEvent::Finish(r.id, End::Aborted, res));
            }
            out.push(ActionEvent::Accept(id));
            self.running =
                Some(Running { id, t_begin: t, t_end: st.t_end, s_goal: st.s_goal, tau_goal: st.tau_goal, hold: None });
            if st.status == StatusCode::Done {
                out.extend(self.on_report(st, planner, t));
            }
            return out;
        }
        // someone else's request: a new plan preempts the running goal (a repeat does not)
        if accepted && !st.reason.contains("repeat") {
            if let Some(r) = self.running.take() {
                let reason = format!("preempted by a newer request: {}", st.reason);
                let res = self.result(ManeuverResult::OUTCOME_PREEMPTED, reason, planner, t);
                out.push(ActionEvent::Finish(r.id, End::Aborted, res));
            }
        }
        out
    }

    /// A progress report of the planner (EXECUTING, DONE, ...) at planner time `t`.
    pub fn on_report(&mut self, st: &Status, planner: &Planner, t: f64) -> Vec<ActionEvent<Id>> {
        let Some(r) = self.running.as_ref() else { return vec![] };
        let is_ours = same(&r.s_goal, &st.s_goal) && same(&r.tau_goal, &st.tau_goal) && r.t_end == st.t_end;
        if st.status != StatusCode::Done || !is_ours {
            return vec![];
        }
        let (end, outcome, reason) = match &r.hold {
            Some((_, true)) => (
                End::Canceled,
                ManeuverResult::OUTCOME_CANCELED,
                format!("canceled: holding s = {:?}, tau = {:?}", st.s_goal, st.tau_goal),
            ),
            Some((_, false)) => return vec![],
            None => (End::Succeeded, ManeuverResult::OUTCOME_SUCCEEDED, st.reason.clone()),
        };
        let id = r.id;
        let res = self.result(outcome, reason, planner, t);
        self.running = None;
        vec![ActionEvent::Finish(id, end, res)]
    }

    /// A cancel of goal `id` at planner time `t`, the new plan starting at `t_junction`: whether
    /// it is accepted (the running goal, not canceled yet), and the hold to plan.
    pub fn on_cancel(&mut self, id: Id, planner: &Planner, t_junction: f64) -> Option<ActionEvent<Id>> {
        let r = self.running.as_mut().filter(|r| r.id == id && r.hold.is_none())?;
        let hold = hold_goal(planner, t_junction);
        r.hold = Some((hold, false));
        Some(ActionEvent::Hold(hold))
    }

    /// Feedback for the running goal at planner time `t`.
    pub fn feedback(&self, planner: &Planner, t: f64) -> Option<(Id, ManeuverFeedback)> {
        let r = self.running.as_ref()?;
        let span = r.t_end - r.t_begin;
        let progress = if span > 0.0 { ((t - r.t_begin) / span).clamp(0.0, 1.0) } else { 1.0 };
        let k = planner.sample(t);
        Some((r.id, ManeuverFeedback { progress, s: k.s.into(), tau: k.tau.into(), max_error: self.max_error }))
    }
}

/// The hold of a cancel: where the plan's state at `t` comes to rest with a minimum-jerk stop
/// over [`HOLD_DURATION`] (rest point = state + velocity · T/2: the quintic from (p, v, a) to it
/// with zero end velocity and acceleration does not overshoot for a = 0).
pub fn hold_goal(planner: &Planner, t: f64) -> Goal {
    let k = planner.kinematics(t);
    let half = 0.5 * HOLD_DURATION;
    let s = k.s + k.s_dot * half;
    let tau = k.tau + k.tau_dot * half;
    Goal { s: [s[0], s[1], s[2]], tau: [tau[0], tau[1], tau[2]], duration: HOLD_DURATION }
}
