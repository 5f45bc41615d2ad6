//! Goal and mission planning: the plan of s(t), τ(t), requests that replace it, and what the
//! planner reports on /formation/planner_status.
//!
//! Planning is split in two so that it can run off the control path: [`Planner::prepare_goal`] /
//! [`Planner::prepare_mission`] (`&self`, any thread, any duration) compute a [`Prepared`] plan
//! that starts at a junction time `t_start ≥ now` from the current plan's exact state there;
//! [`Planner::install`] swaps it in (the old plan runs until `t_start`). [`Planner::on_goal`] /
//! [`Planner::on_mission`] do both at once with `t_start = now`.

// `!(x < bound)` is deliberate: it rejects NaN, which `x >= bound` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use formation_core::config::Interpolation;
use formation_core::maneuver::{ManeuverSample, ManeuverTrajectory};
use nalgebra::Vector3;

use crate::avoid::{plan_detour, DetourSettings};
use crate::constraints::{fmt_num, Checker, ConstraintKind, Constraints, Limits};
use crate::error::{PlannerError, Result};
use crate::nominal::Nominal;
use crate::obstacles::ConvexPolygon;
use crate::segment::{Kinematics, Quintic, Segment};
use crate::{StatusCode, MAX_SEARCH_DURATION, MIN_DURATION};

/// Planner settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannerConfig {
    pub constraints: Constraints,
    /// Duration used for a goal with `duration = 0` when no limit is set (s).
    pub default_duration: f64,
    /// The obstacle optimizer's settings.
    pub detour: DetourSettings,
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig { constraints: Constraints::default(), default_duration: 5.0, detour: DetourSettings::default() }
    }
}

/// A maneuver goal (the fields of `ManeuverGoal`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    pub s: [f64; 3],
    pub tau: [f64; 3],
    pub duration: f64,
}

impl Goal {
    /// Same s, τ and duration within `tol` (a resent goal).
    pub fn same_as(&self, other: &Goal, tol: f64) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= tol;
        (0..3).all(|i| close(self.s[i], other.s[i]) && close(self.tau[i], other.tau[i]))
            && close(self.duration, other.duration)
    }
}

/// Tolerance under which a goal equals the one being executed (a resend, not a new goal).
pub const REPEAT_TOLERANCE: f64 = 1e-12;

/// One mission waypoint (the fields of `ManeuverWaypoint`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    pub t: f64,
    pub s: [f64; 3],
    pub tau: [f64; 3],
}

/// A mission (the fields of `Mission`).
#[derive(Debug, Clone, PartialEq)]
pub struct MissionRequest {
    pub interpolation: String,
    pub waypoints: Vec<Waypoint>,
}

/// A status report (the fields of `PlannerStatus` but the header).
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    pub status: StatusCode,
    pub reason: String,
    pub s_goal: [f64; 3],
    pub tau_goal: [f64; 3],
    /// Planned end time (clock seconds).
    pub t_end: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Nothing reported yet for this plan.
    New,
    Accepted,
    Executing,
    Done,
    /// A hold with nothing to execute (reported as IDLE).
    Idle,
}

/// A plan: its shape, its end, its goal and what to say about it.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    pub segment: Segment,
    pub t_end: f64,
    pub s_goal: Vector3<f64>,
    pub tau_goal: Vector3<f64>,
    pub description: String,
    /// The goal as requested (for recognising a resend).
    pub request: Option<Goal>,
    phase: Phase,
    /// Report ACCEPTED first (goals and missions) rather than starting at EXECUTING.
    announce_accept: bool,
}

impl Plan {
    fn status(&self, code: StatusCode, reason: String) -> Status {
        Status { status: code, reason, s_goal: self.s_goal.into(), tau_goal: self.tau_goal.into(), t_end: self.t_end }
    }
}

/// A plan computed by `prepare_*`, to be swapped in by [`Planner::install`] before `t_start`.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    pub plan: Plan,
    /// Junction: the old plan runs until here, the new one from here.
    pub t_start: f64,
}

/// What the planner starts with.
#[derive(Debug, Clone, PartialEq)]
pub enum InitialPlan {
    /// Hold (s, τ).
    Hold { s: [f64; 3], tau: [f64; 3] },
    /// Run a table starting at clock time `start_time`; `duration` (≥ last table time) is
    /// reported as the end.
    Table { traj: ManeuverTrajectory, start_time: f64, duration: f64, origin: String },
}

/// The planner.
#[derive(Debug, Clone)]
pub struct Planner {
    nominal: Nominal,
    config: PlannerConfig,
    plan: Plan,
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

pub(crate) fn fmt3(v: &Vector3<f64>) -> String {
    format!("[{}, {}, {}]", fmt_num(v[0]), fmt_num(v[1]), fmt_num(v[2]))
}

/// Samples for a quintic's distance checks: its shape in u = (t − t0)/T does not depend on T.
const QUINTIC_GEO_SAMPLES: usize = 4096;
/// Samples for a quintic's peak search: speed and acceleration norms of a degree-5 polynomial
/// have few local maxima (each refined).
const QUINTIC_SAMPLES: usize = 256;
/// Samples per interval of a piecewise-cubic table (peaks) and for its distance checks.
const TABLE_SAMPLES_PER_INTERVAL: usize = 32;
const TABLE_GEO_SAMPLES_PER_INTERVAL: usize = 512;
/// Samples for a detour (bumps are narrower than a quintic).
const DETOUR_GEO_SAMPLES: usize = 16384;
const DETOUR_SAMPLES: usize = 2048;

impl Planner {
    pub fn new(nominal: Nominal, config: PlannerConfig, initial: InitialPlan) -> Result<Self> {
        let c = &config.constraints;
        for (name, lim) in [
            ("max_speed", c.limits.max_speed),
            ("max_accel", c.limits.max_accel),
            ("safety_radius", c.safety_radius),
            ("sensing_range", c.sensing_range),
        ] {
            if let Some(v) = lim {
                if !(v.is_finite() && v > 0.0) {
                    return Err(PlannerError::field(
                        name,
                        v,
                        " must be a finite positive number (or unset / <= 0 for none)",
                    ));
                }
            }
        }
        if !(c.obstacle_margin.is_finite() && c.obstacle_margin >= 0.0) {
            return Err(PlannerError::field("obstacle_margin", c.obstacle_margin, " must be a finite number >= 0"));
        }
        if !(config.default_duration.is_finite() && config.default_duration >= MIN_DURATION) {
            return Err(PlannerError::field(
                "default_duration",
                config.default_duration,
                format!(" must be a finite number >= {MIN_DURATION} s"),
            ));
        }
        let plan = match initial {
            InitialPlan::Hold { s, tau } => {
                for (k, v) in s.iter().chain(tau.iter()).enumerate() {
                    if !v.is_finite() {
                        let f = if k < 3 { format!("initial_s[{k}]") } else { format!("initial_tau[{}]", k - 3) };
                        return Err(PlannerError::field(f, v, " is not finite"));
                    }
                }
                nominal
                    .check_attitude(s[2], tau[2])
                    .map_err(|e| PlannerError::Config(format!("initial state: {e}")))?;
                Plan {
                    segment: Segment::Hold { s: v3(s), tau: v3(tau) },
                    t_end: 0.0,
                    s_goal: v3(s),
                    tau_goal: v3(tau),
                    description: format!("holding s = {}, tau = {}", fmt3(&v3(s)), fmt3(&v3(tau))),
                    request: None,
                    phase: Phase::New,
                    announce_accept: false,
                }
            }
            InitialPlan::Table { traj, start_time, duration, origin } => {
                if !start_time.is_finite() {
                    return Err(PlannerError::field("start_time", start_time, " is not finite"));
                }
                let last = traj.end();
                let end = traj.eval(last + 1.0); // clamped: exactly the last row
                let seg = Segment::Table { traj, t0: start_time };
                let t_end = start_time + duration.max(last);
                Plan {
                    segment: seg,
                    t_end,
                    s_goal: end.s,
                    tau_goal: end.tau,
                    description: format!("scenario table of {origin} from t = {}", fmt_num(start_time)),
                    request: None,
                    phase: Phase::New,
                    announce_accept: false,
                }
            }
        };
        Ok(Planner { nominal, config, plan })
    }

    pub fn nominal(&self) -> &Nominal {
        &self.nominal
    }

    pub fn config(&self) -> &PlannerConfig {
        &self.config
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Replace the obstacles (e.g. from /formation/obstacles). The running plan is kept; the
    /// returned list says what of it now violates the constraints (from `now` on).
    pub fn set_obstacles(&mut self, obstacles: Vec<ConvexPolygon>, now: f64, margin: Option<f64>) -> Vec<String> {
        self.config.constraints.obstacles = obstacles;
        if let Some(m) = margin.filter(|m| m.is_finite() && *m >= 0.0) {
            self.config.constraints.obstacle_margin = m;
        }
        self.plan_warnings(now)
    }

    /// The maneuver parameters and their derivatives at clock time t.
    pub fn sample(&self, t: f64) -> ManeuverSample {
        self.plan.segment.eval(t).sample()
    }

    /// Full kinematics (with second derivatives) at t.
    pub fn kinematics(&self, t: f64) -> Kinematics {
        self.plan.segment.eval(t)
    }

    fn checker(&self) -> Checker<'_> {
        Checker { nominal: &self.nominal, constraints: &self.config.constraints }
    }

    /// The next status report due at `now`, if any (call until `None`): IDLE for a hold, or
    /// ACCEPTED → EXECUTING → DONE for a plan.
    pub fn poll_status(&mut self, now: f64) -> Option<Status> {
        let p = &mut self.plan;
        let finished = now >= p.t_end;
        let (next, code, reason) = match p.phase {
            Phase::New if p.announce_accept => {
                (Phase::Accepted, StatusCode::Accepted, format!("accepted: {}", p.description))
            }
            Phase::New if matches!(p.segment, Segment::Hold { .. }) => {
                (Phase::Idle, StatusCode::Idle, p.description.clone())
            }
            Phase::New | Phase::Accepted => {
                (Phase::Executing, StatusCode::Executing, format!("executing: {}", p.description))
            }
            Phase::Executing if finished => (Phase::Done, StatusCode::Done, format!("done: {}", p.description)),
            Phase::Executing | Phase::Done | Phase::Idle => return None,
        };
        p.phase = next;
        Some(p.status(code, reason))
    }

    /// The REJECTED answer to a goal: names the request (its s, τ), t_end = now.
    pub fn reject_goal(&self, goal: &Goal, err: &PlannerError, now: f64) -> Status {
        Status {
            status: StatusCode::Rejected,
            reason: format!("goal rejected: {err}"),
            s_goal: goal.s,
            tau_goal: goal.tau,
            t_end: now,
        }
    }

    /// The REJECTED answer to a mission (s_goal, τ_goal: the plan that goes on).
    pub fn reject_mission(&self, err: &PlannerError) -> Status {
        self.plan.status(StatusCode::Rejected, format!("mission rejected: {err}"))
    }

    /// If `goal` is the goal being executed (same s, τ, duration within [`REPEAT_TOLERANCE`],
    /// not yet DONE), the answer to its resend: ACCEPTED or EXECUTING (the plan's phase) saying
    /// it is a repeat; the plan is not touched.
    pub fn repeat_answer(&self, goal: &Goal, now: f64) -> Option<Status> {
        let req = self.plan.request?;
        if !req.same_as(goal, REPEAT_TOLERANCE) || now >= self.plan.t_end {
            return None;
        }
        let code = match self.plan.phase {
            Phase::Executing => StatusCode::Executing,
            Phase::New | Phase::Accepted => StatusCode::Accepted,
            // finished: a new request (planned again, e.g. "already at")
            Phase::Done | Phase::Idle => return None,
        };
        Some(
            self.plan
                .status(code, format!("repeat of the goal being executed (not re-planned): {}", self.plan.description)),
        )
    }

    /// Handle a ManeuverGoal at clock time `now`: `Ok(ACCEPTED status)` with the plan replaced,
    /// or `Err(REJECTED status)` with the plan unchanged. A resend of the goal being executed is
    /// answered by [`Self::repeat_answer`] without re-planning.
    pub fn on_goal(&mut self, goal: &Goal, now: f64) -> std::result::Result<Status, Status> {
        if let Some(st) = self.repeat_answer(goal, now) {
            return Ok(st);
        }
        match self.prepare_goal(goal, now, now) {
            Ok(p) => Ok(self.install(p, now)),
            Err(e) => Err(self.reject_goal(goal, &e, now)),
        }
    }

    /// Handle a Mission at clock time `now` (waypoint times relative to `now`).
    pub fn on_mission(&mut self, mission: &MissionRequest, now: f64) -> std::result::Result<Status, Status> {
        match self.prepare_mission(mission, now, now) {
            Ok(p) => Ok(self.install(p, now)),
            Err(e) => Err(self.reject_mission(&e)),
        }
    }

    /// Swap a prepared plan in (call before its `t_start`; the old plan runs until then).
    /// Returns the ACCEPTED status.
    pub fn install(&mut self, prepared: Prepared, now: f64) -> Status {
        let Prepared { mut plan, t_start } = prepared;
        if t_start > now {
            let before =
                std::mem::replace(&mut self.plan.segment, Segment::Hold { s: Vector3::zeros(), tau: Vector3::zeros() });
            plan.segment = Segment::Spliced {
                before: Box::new(before.from_time(now)),
                at: t_start,
                after: Box::new(plan.segment),
            };
        }
        self.plan = plan;
        self.poll_status(now).expect("a new plan reports ACCEPTED")
    }

    /// Problems of the current plan against every constraint over [from, its end] (for a
    /// start-up warning about the initial scenario; the plan is kept either way).
    pub fn plan_warnings(&self, from: f64) -> Vec<String> {
        self.plan_warnings_for(&self.nominal, from)
    }

    /// The problems of the current plan from `from` for another team (issue 19, a spare joins:
    /// the new team's formation file at θ `theta`) that the team it runs does not have. The
    /// supervisor declines a join for any.
    pub fn new_team_problems(
        &self,
        file: &formation_core::config::FormationFile,
        theta: f64,
        from: f64,
    ) -> Vec<String> {
        let nominal = match Nominal::from_file(file, Some(theta)) {
            Ok(n) => n,
            Err(e) => return vec![format!("the new team's nominal poses: {e}")],
        };
        let have = self.plan_warnings(from);
        self.plan_warnings_for(&nominal, from).into_iter().filter(|w| !have.contains(w)).collect()
    }

    fn plan_warnings_for(&self, nominal: &Nominal, from: f64) -> Vec<String> {
        let checker = Checker { nominal, constraints: &self.config.constraints };
        let seg = &self.plan.segment;
        let Some((a, b)) = seg.span() else {
            // a hold: check its one state
            let k = seg.eval(from);
            return checker
                .check_geometry(&Segment::Hold { s: k.s, tau: k.tau }, from, from, 1, from)
                .err()
                .map(|v| v.message)
                .into_iter()
                .collect();
        };
        let a = a.max(from);
        if !(b > a) {
            return vec![];
        }
        let (n_geo, n) = self.samples_for(seg);
        let ch = checker;
        [ch.check_geometry(seg, a, b, n_geo, a), ch.check_limits(seg, a, b, n, a, "")]
            .into_iter()
            .filter_map(|r| r.err().map(|v| v.message))
            .collect()
    }

    fn samples_for(&self, seg: &Segment) -> (usize, usize) {
        match seg {
            Segment::Table { traj, .. } => {
                let m = traj.times().len().max(2);
                (
                    (TABLE_GEO_SAMPLES_PER_INTERVAL * m).clamp(4096, 200_000),
                    (TABLE_SAMPLES_PER_INTERVAL * m).clamp(64, 64_000),
                )
            }
            Segment::Detour(_) => (DETOUR_GEO_SAMPLES, DETOUR_SAMPLES),
            Segment::Spliced { after, .. } => self.samples_for(after),
            _ => (QUINTIC_GEO_SAMPLES, QUINTIC_SAMPLES),
        }
    }

    /// Every constraint along a candidate segment over [a, b].
    fn check_segment(&self, seg: &Segment, a: f64, b: f64, now: f64, extra: &str) -> Result<()> {
        let (n_geo, n) = self.samples_for(seg);
        self.checker().check(seg, a, b, n_geo, n, now, extra).map_err(PlannerError::from)
    }

    /// Check a straight transition: every constraint over its whole span.
    fn check_transition(&self, q: &Quintic, now: f64, extra: &str) -> Result<()> {
        self.check_segment(&Segment::Transition(q.clone()), q.t0, q.end(), now, extra)
    }

    /// The shortest duration (on a geometric scan refined by bisection) whose transition meets
    /// every constraint. From rest, a failing geometric constraint (attitude, collision, range,
    /// obstacle) fails for every duration (the path does not depend on it): reported at once.
    fn shortest_duration(
        &self,
        start: &Kinematics,
        s: Vector3<f64>,
        tau: Vector3<f64>,
        t0: f64,
        now: f64,
    ) -> Result<f64> {
        // From rest the path (hence attitude, collision, range, obstacles) is the same for every
        // duration: check it once, then search on the limits only.
        let rest = start.at_rest();
        if rest {
            let q = Quintic::new(start, s, tau, t0, 1.0);
            self.checker()
                .check_geometry(&Segment::Transition(q.clone()), q.t0, q.end(), QUINTIC_GEO_SAMPLES, t0)
                .map_err(|v| PlannerError::NoDuration { max: MAX_SEARCH_DURATION, last: Box::new(v.into()) })?;
        }
        let feasible = |t: f64| {
            let q = Quintic::new(start, s, tau, t0, t);
            if rest {
                let seg = Segment::Transition(q.clone());
                self.checker().check_limits(&seg, q.t0, q.end(), QUINTIC_SAMPLES, now, "").map_err(PlannerError::from)
            } else {
                self.check_transition(&q, now, "")
            }
        };
        let mut prev = MIN_DURATION;
        let mut t = MIN_DURATION;
        loop {
            let err = match feasible(t) {
                Ok(()) => break,
                Err(e) => e,
            };
            let geometric =
                err.violation().is_some_and(|v| !matches!(v.kind, ConstraintKind::Speed | ConstraintKind::Accel));
            if (geometric && start.at_rest()) || t >= MAX_SEARCH_DURATION {
                return Err(PlannerError::NoDuration { max: MAX_SEARCH_DURATION, last: Box::new(err) });
            }
            prev = t;
            t = (t * 1.5).min(MAX_SEARCH_DURATION);
        }
        if t == MIN_DURATION {
            return Ok(t);
        }
        let (mut lo, mut hi) = (prev, t);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if feasible(mid).is_ok() {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo < 1e-7 * hi {
                break;
            }
        }
        Ok(hi)
    }

    fn check_fields(goal: &Goal) -> Result<()> {
        for (name, arr) in [("s", &goal.s), ("tau", &goal.tau)] {
            for (i, v) in arr.iter().enumerate() {
                if !v.is_finite() {
                    return Err(PlannerError::field(format!("{name}[{i}]"), v, " is not finite"));
                }
            }
        }
        if !goal.duration.is_finite() {
            return Err(PlannerError::field("duration", goal.duration, " is not finite"));
        }
        if goal.duration < 0.0 {
            return Err(PlannerError::field("duration", goal.duration, " s is negative"));
        }
        if goal.duration > 0.0 && goal.duration < MIN_DURATION {
            return Err(PlannerError::field(
                "duration",
                goal.duration,
                format!(" s is shorter than the minimum {MIN_DURATION} s (0 = as fast as the limits allow)"),
            ));
        }
        Ok(())
    }

    /// The limits apply from the junction on; the current state itself may already exceed them.
    fn check_start(&self, start: &Kinematics) -> Result<()> {
        let lim = self.config.constraints.limits;
        let (v0, _) = self.nominal.peak_rate(&start.s_dot, &start.tau_dot);
        let (a0, _) = self.nominal.peak_rate(&start.s_ddot, &start.tau_ddot);
        if let Some(vmax) = lim.max_speed {
            if !(v0 <= vmax * (1.0 + 1e-9)) {
                return Err(PlannerError::StartExceeds(format!(
                    "max_speed: the current maneuver already moves at {} > max_speed = {}",
                    fmt_num(v0),
                    fmt_num(vmax)
                )));
            }
        }
        if let Some(amax) = lim.max_accel {
            if !(a0 <= amax * (1.0 + 1e-9)) {
                return Err(PlannerError::StartExceeds(format!(
                    "max_accel: the current maneuver already accelerates at {} > max_accel = {}",
                    fmt_num(a0),
                    fmt_num(amax)
                )));
            }
        }
        Ok(())
    }

    /// Plan `goal` from the current plan's state at `t_start` (≥ `now`; messages count time
    /// from `now`). Does not change the planner.
    pub fn prepare_goal(&self, goal: &Goal, now: f64, t_start: f64) -> Result<Prepared> {
        Self::check_fields(goal)?;
        self.nominal.check_attitude(goal.s[2], goal.tau[2]).map_err(|e| PlannerError::Config(e.to_string()))?;
        let (s, tau) = (v3(goal.s), v3(goal.tau));
        let t0 = t_start.max(now);
        let start = self.kinematics(t0);
        self.check_start(&start)?;
        // The goal shape itself must meet the geometric constraints (no detour can fix it).
        self.checker().check_geometry(&Segment::Hold { s, tau }, t0, t0, 1, now).map_err(|mut v| {
            v.message =
                format!("the goal itself: {}", v.message.replace(&format!(" at t = now + {:.3} s", t0 - now), ""));
            PlannerError::from(v)
        })?;
        let (segment, t_end, description) = if start.at_rest() && start.s == s && start.tau == tau {
            (Segment::Hold { s, tau }, t0, format!("already at s = {}, tau = {}", fmt3(&s), fmt3(&tau)))
        } else {
            match self.straight(goal, &start, t0, now) {
                Ok((q, how)) => {
                    let d = q.duration;
                    (
                        Segment::Transition(q),
                        t0 + d,
                        format!("transition to s = {}, tau = {} over {d:.3} s{how}", fmt3(&s), fmt3(&tau)),
                    )
                }
                Err(e) if e.violation().is_some_and(|v| v.kind == ConstraintKind::Obstacle) => {
                    let d = self.detour(goal, &start, t0, now, e)?;
                    let dur = d.base.duration;
                    let how = self.how(goal);
                    let desc = format!(
                        "transition to s = {}, tau = {} over {dur:.3} s{how}, shaped around {} obstacle(s) by the optimizer",
                        fmt3(&s),
                        fmt3(&tau),
                        self.config.constraints.obstacles.len()
                    );
                    (Segment::Detour(d), t0 + dur, desc)
                }
                Err(e) => return Err(e),
            }
        };
        let plan = Plan {
            segment,
            t_end,
            s_goal: s,
            tau_goal: tau,
            description,
            request: Some(*goal),
            phase: Phase::New,
            announce_accept: true,
        };
        Ok(Prepared { plan, t_start: t0 })
    }

    fn how(&self, goal: &Goal) -> &'static str {
        if goal.duration > 0.0 {
            ""
        } else if self.config.constraints.limits.any() {
            " (shortest meeting the limits)"
        } else {
            " (default)"
        }
    }

    /// The straight (minimum-jerk) transition and how its duration was chosen.
    fn straight(&self, goal: &Goal, start: &Kinematics, t0: f64, now: f64) -> Result<(Quintic, &'static str)> {
        let (s, tau) = (v3(goal.s), v3(goal.tau));
        let lim = self.config.constraints.limits;
        let duration = if goal.duration > 0.0 {
            let q = Quintic::new(start, s, tau, t0, goal.duration);
            if let Err(e) = self.check_transition(&q, now, &format!(" over duration = {} s", fmt_num(goal.duration))) {
                let limit_kind =
                    e.violation().is_some_and(|v| matches!(v.kind, ConstraintKind::Speed | ConstraintKind::Accel));
                let hint = if lim.any() && limit_kind {
                    match self.shortest_duration(start, s, tau, t0, now) {
                        Ok(t) => format!(" (shortest feasible duration: {t:.3} s)"),
                        Err(_) => String::new(),
                    }
                } else {
                    String::new()
                };
                return Err(match e {
                    PlannerError::Violation(v) => PlannerError::ViolationIn { violation: v, context: hint },
                    other => other,
                });
            }
            goal.duration
        } else if lim.any() {
            self.shortest_duration(start, s, tau, t0, now)?
        } else {
            let d = self.config.default_duration;
            self.check_transition(&Quintic::new(start, s, tau, t0, d), now, "")?;
            d
        };
        Ok((Quintic::new(start, s, tau, t0, duration), self.how(goal)))
    }

    /// Plan around the obstacles (the straight transition failed with `straight`): the shape
    /// from the optimizer, then the duration — the request's; without limits the default; with
    /// limits the shortest that meets them (from rest, speed ∝ 1/T and acceleration ∝ 1/T² for a
    /// fixed shape in u: scaled in closed form, then checked, grown by 10 % while it fails).
    fn detour(
        &self,
        goal: &Goal,
        start: &Kinematics,
        t0: f64,
        now: f64,
        straight: PlannerError,
    ) -> Result<crate::segment::Detour> {
        let (s, tau) = (v3(goal.s), v3(goal.tau));
        let lim = self.config.constraints.limits;
        let t_shape = if goal.duration > 0.0 { goal.duration } else { self.config.default_duration };
        let checker = self.checker();
        let mut d = plan_detour(&checker, start, s, tau, t0, t_shape, &self.config.detour)
            .map_err(|e| PlannerError::NoDetour { detail: e.to_string(), straight: Box::new(straight.clone()) })?;
        let extra =
            if goal.duration > 0.0 { format!(" over duration = {} s", fmt_num(goal.duration)) } else { String::new() };
        if goal.duration == 0.0 && lim.any() {
            let seg = Segment::Detour(d.clone());
            let (sp, ac) = checker.peaks(&seg, t0, d.base.end(), DETOUR_SAMPLES);
            let mut ratio: f64 = 1e-3;
            if let Some(v) = lim.max_speed {
                ratio = ratio.max(sp.0 / v);
            }
            if let Some(a) = lim.max_accel {
                ratio = ratio.max((ac.0 / a).sqrt());
            }
            let mut t = (t_shape * ratio * 1.001).max(MIN_DURATION);
            for _ in 0..40 {
                let cand = crate::segment::Detour { base: Quintic::new(start, s, tau, t0, t), coef: d.coef.clone() };
                let r = self.check_segment(&Segment::Detour(cand.clone()), t0, cand.base.end(), now, "");
                d = cand;
                // only the limits depend on the duration (from rest): stop on anything else
                if !r
                    .as_ref()
                    .err()
                    .and_then(|e| e.violation())
                    .is_some_and(|v| matches!(v.kind, ConstraintKind::Speed | ConstraintKind::Accel))
                {
                    break;
                }
                t *= 1.1;
            }
        }
        // The optimizer works on coarse samples: the plan must pass the full check.
        let seg = Segment::Detour(d.clone());
        if let Err(e) = self.check_segment(&seg, t0, d.base.end(), now, &extra) {
            return Err(PlannerError::NoDetour {
                detail: format!("the best plan found fails: {e}"),
                straight: Box::new(straight),
            });
        }
        Ok(d)
    }

    /// Plan a mission (waypoint times relative to `t_start` ≥ `now`). Does not change the planner.
    pub fn prepare_mission(&self, mission: &MissionRequest, now: f64, t_start: f64) -> Result<Prepared> {
        let t0 = t_start.max(now);
        let interpolation: Interpolation =
            mission.interpolation.parse().map_err(|e: formation_core::names::UnknownName| {
                PlannerError::field("interpolation", format!("{:?}", mission.interpolation), format!(": {e}"))
            })?;
        let w = &mission.waypoints;
        if w.is_empty() {
            return Err(PlannerError::Config("waypoints: empty (at least one waypoint, with t = 0)".into()));
        }
        for (r, p) in w.iter().enumerate() {
            if !p.t.is_finite() {
                return Err(PlannerError::field(format!("waypoints[{r}].t"), p.t, " is not finite"));
            }
            for (name, arr) in [("s", &p.s), ("tau", &p.tau)] {
                for (i, v) in arr.iter().enumerate() {
                    if !v.is_finite() {
                        return Err(PlannerError::field(format!("waypoints[{r}].{name}[{i}]"), v, " is not finite"));
                    }
                }
            }
        }
        if w[0].t != 0.0 {
            return Err(PlannerError::field("waypoints[0].t", w[0].t, ": the first waypoint must have t = 0"));
        }
        for r in 1..w.len() {
            if !(w[r].t > w[r - 1].t) {
                return Err(PlannerError::field(
                    format!("waypoints[{r}].t"),
                    w[r].t,
                    format!(" does not increase (waypoints[{}].t = {})", r - 1, w[r - 1].t),
                ));
            }
        }
        let last = w.last().expect("non-empty");
        if last.t > MAX_SEARCH_DURATION {
            return Err(PlannerError::field(
                format!("waypoints[{}].t", w.len() - 1),
                last.t,
                format!(" s is longer than {MAX_SEARCH_DURATION} s"),
            ));
        }
        for (r, p) in w.iter().enumerate() {
            self.nominal
                .check_attitude(p.s[2], p.tau[2])
                .map_err(|e| PlannerError::Config(format!("waypoints[{r}]: {e}")))?;
        }
        let times: Vec<f64> = w.iter().map(|p| p.t).collect();
        let s: Vec<Vector3<f64>> = w.iter().map(|p| v3(p.s)).collect();
        let tau: Vec<Vector3<f64>> = w.iter().map(|p| v3(p.tau)).collect();
        let traj = ManeuverTrajectory::from_waypoints(&times, &s, &tau, interpolation)?;
        let total = traj.end();
        let seg = Segment::Table { traj, t0 };
        self.check_segment(&seg, t0, t0 + total, now, "")?;
        let cur = self.kinematics(t0);
        let jump = ((cur.s - s[0]).norm_squared() + (cur.tau - tau[0]).norm_squared()).sqrt();
        let mut description = format!("mission of {} waypoints ({interpolation}) over {} s", w.len(), fmt_num(total));
        if jump > 1e-9 {
            description
                .push_str(&format!("; note: starts with a jump of {jump:.6} in (s, tau) from the current state"));
        }
        let plan = Plan {
            segment: seg,
            t_end: t0 + total,
            s_goal: *s.last().expect("non-empty"),
            tau_goal: *tau.last().expect("non-empty"),
            description,
            request: None,
            phase: Phase::New,
            announce_accept: true,
        };
        Ok(Prepared { plan, t_start: t0 })
    }

    /// The limits in force.
    pub fn limits(&self) -> Limits {
        self.config.constraints.limits
    }
}
