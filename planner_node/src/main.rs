//! `planner_node`: the maneuver planner as a ROS 2 process (node `/planner_node`).
//!
//! Publishes `/formation/maneuver` (ManeuverState, latched) at `publish_rate` and
//! `/formation/planner_status` (PlannerStatus, latched); subscribes `/formation/maneuver_goal`
//! (ManeuverGoal), `/formation/mission` (Mission), reliable volatile keep-last 10, and
//! `/formation/obstacles` (ObstacleArray, latched: replaces the obstacles).
//!
//! The same requests as the action `/formation/execute_maneuver` (formation_msgs/action/Maneuver;
//! planner_node::action): accepted or rejected with the planner's reason, feedback at 20 Hz
//! (progress, s, τ, the max error of `/formation/state`, which it subscribes to), a new goal
//! preempts the running one, cancel holds smoothly.
//!
//! Requests are planned on a worker thread (planner_node::worker), never on the publishing
//! loop: the new plan starts `plan_lookahead` s after the request, from the old plan's state
//! there, and is swapped in when ready. Every goal and mission gets exactly one answer on
//! planner_status; a resend of the goal being executed is answered without re-planning. A
//! scenario's `goal:` is planned at start-up (before the first sample), to start when the table
//! ends.
//!
//! Timing: with `use_sim_time:=true` the node publishes on `/clock` ticks: whenever the clock
//! reaches the next publish instant t_k (a multiple of 1/publish_rate), one sample stamped
//! t_{k+lookahead_ticks} (one tick ahead by default, so that a leader can compute its command for
//! t_{k+1} during period k; receivers pick samples by stamp); one more sample, stamped 0, at
//! start-up (the world waits for it before its first tick). Otherwise it publishes on a wall-clock timer, stamped with the wall time.
//!
//! Parameters (`-p name:=value` or a params file):
//!
//! | name | default | meaning |
//! |---|---|---|
//! | `formation_file` | (required) | formation YAML (nominal configuration; its `scenario:` if any) |
//! | `scenario_file` | "" | a scenario YAML replacing the formation file's scenario |
//! | `use_scenario` | true | false: ignore any scenario, start holding `initial_s/initial_tau` |
//! | `start_time` | 0.0 | clock time (s) of the table's t = 0; sim time: absolute, wall time: after node start |
//! | `initial_s`, `initial_tau` | [1,1,1], [0,0,0] | held when there is no scenario |
//! | `publish_rate` | 100.0 | Hz |
//! | `max_speed`, `max_accel` | 0.0 | limits of eq:vel_constraint / eq:acc_constraint (0 = the scenario's `constraints:`, else none) |
//! | `safety_radius`, `sensing_range`, `obstacle_margin` | 0.0 | r, r_max, r_a of eq:collision_constraint / eq:range_constraint / eq:obstacle_constraint (0 = the scenario's; r and r_max else the documented defaults of planner_node::constraints, with a warning; r_a else none) |
//! | `plan_lookahead` | 0.1 | s from a request to the junction where its plan starts |
//! | `lookahead_ticks` | 1 | sim time: at tick t_k the samples up to t_{k+lookahead_ticks} not yet published (t_{k+1} ..= t_{k+lookahead_ticks} at the first tick, then one a tick; 0 = t_k) |
//! | `default_duration` | 5.0 | s, for goals with duration 0 when no limit is set |
//! | `theta` | from the file | θ (rad); needed only to override, `theta: auto` is resolved by the design |
//! | `frame_id` | "world" | header frame id |

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{bail, Context as _, Result};
use formation_core::config::FormationFile;
use formation_core::maneuver::{ManeuverSample, ManeuverTrajectory};
use formation_msgs::builtin_interfaces::Time;
use formation_msgs::msg::ObstacleArray;
use formation_msgs::msg::{ManeuverGoal, ManeuverState, Mission, PlannerStatus};
use formation_msgs::rosgraph_msgs::Clock as ClockMsg;
use formation_msgs::std_msgs::Header;
use formation_node::{qos, NodeShell, Params, Publisher};
use futures::StreamExt;
use planner_node::constraints::{constraints_of_file, ConstraintOverrides};
use planner_node::worker::{spawn_worker, Action, Dispatcher, Outcome, Request};
use planner_node::{
    ConvexPolygon, Goal, InitialPlan, Limits, MissionRequest, Nominal, Planner, PlannerConfig, Status, Waypoint,
};
use tokio::sync::mpsc;

/// Everything read from the parameters.
#[derive(Debug, Clone)]
struct Settings {
    formation_file: PathBuf,
    scenario_file: Option<PathBuf>,
    use_scenario: bool,
    start_time: f64,
    initial_s: [f64; 3],
    initial_tau: [f64; 3],
    publish_rate: f64,
    limits: Limits,
    safety_radius: Option<f64>,
    sensing_range: Option<f64>,
    obstacle_margin: Option<f64>,
    plan_lookahead: f64,
    default_duration: f64,
    theta: Option<f64>,
    frame_id: String,
    lookahead_ticks: i64,
}

fn array3(params: &Params, name: &str, default: [f64; 3]) -> Result<[f64; 3]> {
    let v = params.get_f64_array_or(name, default.to_vec())?;
    let a: [f64; 3] =
        v.as_slice().try_into().map_err(|_| anyhow::anyhow!("parameter {name}: expected 3 numbers, got {v:?}"))?;
    Ok(a)
}

fn limit(params: &Params, name: &str) -> Result<Option<f64>> {
    let v = params.get_f64_or(name, 0.0)?;
    if v.is_nan() {
        bail!("parameter {name} = NaN (use 0 for no limit)");
    }
    Ok(if v > 0.0 { Some(v) } else { None })
}

fn settings(params: &Params) -> Result<Settings> {
    let formation_file = params.get_string_or("formation_file", String::new())?;
    if formation_file.is_empty() {
        bail!("parameter formation_file is required (-p formation_file:=PATH): the planner needs the nominal formation for the attitude range and the limits");
    }
    let scenario_file = params.get_string_or("scenario_file", String::new())?;
    let publish_rate = params.get_f64_or("publish_rate", 100.0)?;
    if !(publish_rate.is_finite() && publish_rate > 0.0 && publish_rate <= 1e6) {
        bail!("parameter publish_rate = {publish_rate}: must be a positive rate in Hz (at most 1e6)");
    }
    let start_time = params.get_f64_or("start_time", 0.0)?;
    if !start_time.is_finite() {
        bail!("parameter start_time = {start_time} is not finite");
    }
    let theta = if params.contains("theta") { Some(params.get_f64("theta")?) } else { None };
    Ok(Settings {
        formation_file: PathBuf::from(formation_file),
        scenario_file: (!scenario_file.is_empty()).then(|| PathBuf::from(scenario_file)),
        use_scenario: params.get_bool_or("use_scenario", true)?,
        start_time,
        initial_s: array3(params, "initial_s", [1.0, 1.0, 1.0])?,
        initial_tau: array3(params, "initial_tau", [0.0, 0.0, 0.0])?,
        publish_rate,
        limits: Limits { max_speed: limit(params, "max_speed")?, max_accel: limit(params, "max_accel")? },
        safety_radius: limit(params, "safety_radius")?,
        sensing_range: limit(params, "sensing_range")?,
        obstacle_margin: limit(params, "obstacle_margin")?,
        plan_lookahead: {
            let v = params.get_f64_or("plan_lookahead", 0.1)?;
            if !(v.is_finite() && v > 0.0 && v <= 60.0) {
                bail!("parameter plan_lookahead = {v}: must be in (0, 60] s");
            }
            v
        },
        default_duration: params.get_f64_or("default_duration", 5.0)?,
        theta,
        frame_id: params.get_string_or("frame_id", "world".to_string())?,
        lookahead_ticks: match params.get_i64_or("lookahead_ticks", 1)? {
            n @ 0..=100 => n,
            n => bail!("parameter lookahead_ticks = {n}: must be 0 ..= 100"),
        },
    })
}

/// Planner time is clock time minus the origin (0 in sim time, node start in wall time), so
/// `start_time` is absolute in sim time and relative to the node start in wall time.
fn build_planner(st: &Settings) -> Result<Planner> {
    let file = FormationFile::load_with_scenario(&st.formation_file, st.scenario_file.as_deref())
        .with_context(|| format!("loading {}", st.formation_file.display()))?;
    let theta = match (st.theta, file.formation.theta) {
        (Some(t), _) => Some(t),
        (None, formation_core::config::ThetaSpec::Auto) => {
            let d = formation_core::design::Design::new(&file).context("resolving theta: auto (design)")?;
            Some(d.theta)
        }
        _ => None,
    };
    let nominal = Nominal::from_file(&file, theta)?;
    let initial = match (&file.scenario, st.use_scenario) {
        (Some(sc), true) => {
            let traj = ManeuverTrajectory::from_scenario(sc)?;
            let duration = sc.duration.unwrap_or(traj.end());
            let origin = st.scenario_file.as_ref().unwrap_or(&st.formation_file).display().to_string();
            InitialPlan::Table { traj, start_time: st.start_time, duration, origin }
        }
        _ => InitialPlan::Hold { s: st.initial_s, tau: st.initial_tau },
    };
    // Constraints: a parameter > 0 wins over the file; r and r_max always set (defaults warned).
    let overrides = ConstraintOverrides {
        limits: st.limits,
        safety_radius: st.safety_radius,
        sensing_range: st.sensing_range,
        obstacle_margin: st.obstacle_margin,
    };
    let (constraints, warnings) = constraints_of_file(&file, nominal.theta, &overrides)?;
    for w in &warnings {
        log::warn!("{w}");
    }
    let config = PlannerConfig { constraints, default_duration: st.default_duration, ..Default::default() };
    let mut planner = Planner::new(nominal, config, initial)?;
    // The scenario's goal: planned now, starting when the table ends.
    if let (Some(sc), true) = (&file.scenario, st.use_scenario) {
        if let Some(g) = &sc.goal {
            let goal = Goal { s: g.s.map(|x| x.0), tau: g.tau.map(|x| x.0), duration: g.duration };
            let t_start = planner.plan().segment.span().map_or(st.start_time, |(_, b)| b).max(0.0);
            let t = std::time::Instant::now();
            let prepared = planner.prepare_goal(&goal, 0.0, t_start).context("the scenario's goal")?;
            log::info!("scenario goal planned in {:.3} s: {}", t.elapsed().as_secs_f64(), prepared.plan.description);
            planner.install(prepared, 0.0);
        }
    }
    Ok(planner)
}

enum Event {
    Tick(Time),
    Goal(ManeuverGoal),
    Mission(Mission),
    Obstacles(ObstacleArray),
    Planned(Outcome),
    State(f64),
}

/// Forward a subscription's messages into the event channel; read errors are logged and skipped.
/// (A macro: the subscription stream's `Send`-ness is only known for concrete message types.)
macro_rules! forward {
    ($sub:expr, $topic:expr, $tx:expr, $wrap:expr) => {{
        let sub = $sub;
        let tx: mpsc::UnboundedSender<Event> = $tx;
        let topic: &'static str = $topic;
        tokio::spawn(async move {
            let mut s = std::pin::pin!(sub.async_stream());
            while let Some(r) = s.next().await {
                match r {
                    Ok((m, _)) => {
                        if tx.send($wrap(m)).is_err() {
                            break;
                        }
                    }
                    Err(e) => log::warn!("{topic}: message dropped (read/deserialization error: {e:?})"),
                }
            }
        })
    }};
}

struct Io {
    maneuver: Publisher<ManeuverState>,
    status: Publisher<PlannerStatus>,
    frame_id: String,
    errors: u64,
    /// Stamp (clock ns) of the newest sample published: a new plan may start only after it.
    published_ns: i64,
    /// Statuses published since the action glue last looked: (an answer to a request?, status).
    log: Vec<(bool, Status)>,
}

impl Io {
    fn header(&self, stamp: Time) -> Header {
        Header { stamp, frame_id: self.frame_id.clone() }
    }

    fn note_error(&mut self, what: &str, e: impl std::fmt::Debug) {
        self.errors += 1;
        if self.errors <= 10 || self.errors.is_multiple_of(1000) {
            log::warn!("publish {what} failed ({} so far): {e:?}", self.errors);
        }
    }

    fn publish_sample(&mut self, stamp: Time, m: &ManeuverSample) {
        self.published_ns = self.published_ns.max(stamp.to_nanos());
        let msg = formation_node::convert::msg_of_maneuver(self.header(stamp), m);
        if let Err(e) = self.maneuver.publish(msg) {
            self.note_error("/formation/maneuver", e);
        }
    }

    fn publish_status(&mut self, stamp: Time, st: &Status, origin: f64) {
        let msg = PlannerStatus {
            header: self.header(stamp),
            status: st.status,
            reason: st.reason.clone(),
            s_goal: st.s_goal,
            tau_goal: st.tau_goal,
            t_end: st.t_end + origin,
        };
        if let Err(e) = self.status.publish(msg) {
            self.note_error("/formation/planner_status", e);
        }
    }
}

/// The planner plus the mapping between clock time and planner time.
struct Core {
    planner: Planner,
    /// Clock nanoseconds of planner t = 0.
    origin_ns: i64,
}

impl Core {
    fn t(&self, stamp: &Time) -> f64 {
        (stamp.to_nanos() - self.origin_ns) as f64 * 1e-9
    }
    fn origin_secs(&self) -> f64 {
        self.origin_ns as f64 * 1e-9
    }

    fn drain_status(&mut self, io: &mut Io, stamp: Time) {
        let t = self.t(&stamp);
        let origin = self.origin_secs();
        while let Some(st) = self.planner.poll_status(t) {
            log::info!("status {}: {}", status_name(st.status), st.reason);
            io.publish_status(stamp, &st, origin);
            io.log.push((false, st));
        }
    }

    /// Carry out the dispatcher's actions: publish answers, hand jobs to the worker.
    fn act(
        &mut self,
        io: &mut Io,
        stamp: Time,
        actions: Vec<Action>,
        jobs: &std::sync::mpsc::Sender<planner_node::worker::Job>,
    ) {
        let origin = self.origin_secs();
        for a in actions {
            match a {
                Action::Answer(st) => {
                    if st.status == planner_node::STATUS_REJECTED {
                        log::warn!("{}", st.reason);
                    } else {
                        log::info!("{}", st.reason);
                    }
                    io.publish_status(stamp, &st, origin);
                    io.log.push((true, st));
                }
                Action::Dispatch(job) => {
                    if jobs.send(job).is_err() {
                        log::error!("the planning worker has stopped");
                    }
                }
            }
        }
        self.drain_status(io, stamp);
    }
}

type ActionGoalMsg = formation_msgs::action::ManeuverGoal;
type ActionResultMsg = formation_msgs::action::ManeuverResult;
type ActionFeedbackMsg = formation_msgs::action::ManeuverFeedback;
type GoalId = ros2_client::action::GoalId;

/// The action `/formation/execute_maneuver` on ros2-client's (synchronous) ActionServer, polled
/// from the node's loop: goals into the dispatcher, the planner's statuses into
/// [`planner_node::action::ActionTracker`], its events back out as goal responses, results and
/// the goal status array.
struct ActionGlue {
    server: ros2_client::action::ActionServer<ActionGoalMsg, ActionResultMsg, ActionFeedbackMsg>,
    tracker: planner_node::action::ActionTracker<GoalId>,
    /// Goal requests waiting for the planner's answer.
    goal_requests: std::collections::BTreeMap<GoalId, ros2_client::service::request_id::RmwRequestId>,
    /// Result requests of goals not ended yet.
    result_requests: Vec<(GoalId, ros2_client::service::request_id::RmwRequestId)>,
    /// Ended goals' results (the newest 100).
    results: std::collections::VecDeque<(GoalId, ros2_client::action_msgs::GoalStatusEnum, ActionResultMsg)>,
    /// The status array: accepted goals not ended, and the newest ended ones.
    statuses: Vec<ros2_client::action_msgs::GoalStatus>,
}

impl ActionGlue {
    const NAME: &'static str = "execute_maneuver";

    fn new(shell: &mut NodeShell) -> Result<Self> {
        use ros2_client::action::ActionServerQosPolicies;
        let name = ros2_client::Name::new("/formation", Self::NAME).map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let q = ActionServerQosPolicies {
            goal_service: qos::commands(),
            result_service: qos::commands(),
            cancel_service: qos::commands(),
            feedback_publisher: qos::commands(),
            status_publisher: qos::latched(),
        };
        let server = shell
            .node_mut()
            .create_action_server::<ActionGoalMsg, ActionResultMsg, ActionFeedbackMsg>(
                ros2_client::ServiceMapping::Enhanced,
                &name,
                &ros2_client::ActionTypeName::new("formation_msgs", "Maneuver"),
                q,
            )
            .map_err(|e| anyhow::anyhow!("creating the action server /formation/{}: {e:?}", Self::NAME))?;
        Ok(ActionGlue {
            server,
            tracker: Default::default(),
            goal_requests: Default::default(),
            result_requests: vec![],
            results: Default::default(),
            statuses: vec![],
        })
    }

    fn set_status(&mut self, id: GoalId, status: ros2_client::action_msgs::GoalStatusEnum) {
        use ros2_client::action_msgs::{GoalInfo, GoalStatus};
        match self.statuses.iter_mut().find(|g| g.goal_info.goal_id == id) {
            Some(g) => g.status = status,
            None => self.statuses.push(GoalStatus {
                goal_info: GoalInfo { goal_id: id, stamp: ros2_client::builtin_interfaces::Time::now() },
                status,
            }),
        }
        let ended = |g: &GoalStatus| (g.status as i8) >= 4;
        while self.statuses.iter().filter(|g| ended(g)).count() > 20 {
            let i = self.statuses.iter().position(ended).expect("an ended goal");
            self.statuses.remove(i);
        }
        let array = ros2_client::action_msgs::GoalStatusArray { status_list: self.statuses.clone() };
        if let Err(e) = self.server.send_goal_statuses(array) {
            log::warn!("action status: {e:?}");
        }
    }

    fn answer_goal(&mut self, id: GoalId, accepted: bool) {
        if let Some(req) = self.goal_requests.remove(&id) {
            let stamp = ros2_client::builtin_interfaces::Time::now();
            let r = self.server.send_goal_response(req, ros2_client::action::SendGoalResponse { accepted, stamp });
            if let Err(e) = r {
                log::warn!("action goal response: {e:?}");
            }
        }
    }

    fn send_results(&mut self) {
        let mut i = 0;
        while i < self.result_requests.len() {
            let (id, req) = self.result_requests[i];
            if let Some((_, status, result)) = self.results.iter().find(|(g, _, _)| *g == id) {
                let resp = ros2_client::action::GetResultResponse { status: *status, result: result.clone() };
                if let Err(e) = self.server.send_result(req, resp) {
                    log::warn!("action result: {e:?}");
                }
                self.result_requests.remove(i);
            } else {
                i += 1;
            }
        }
    }

    /// Hand the statuses published since the last call to the tracker; carry out its events.
    fn pump(
        &mut self,
        core: &mut Core,
        io: &mut Io,
        dispatcher: &mut Dispatcher,
        jobs: &std::sync::mpsc::Sender<planner_node::worker::Job>,
        now: Time,
        _lookahead: f64,
    ) {
        use planner_node::action::{ActionEvent, End};
        use ros2_client::action_msgs::GoalStatusEnum;
        let t = core.t(&now);
        while !io.log.is_empty() {
            let log = std::mem::take(&mut io.log);
            for (answer, st) in log {
                let events = if answer {
                    self.tracker.on_answer(&st, &core.planner, t)
                } else {
                    self.tracker.on_report(&st, &core.planner, t)
                };
                for ev in events {
                    match ev {
                        ActionEvent::Accept(id) => {
                            log::info!("action goal {id:?} accepted");
                            self.answer_goal(id, true);
                            self.set_status(id, GoalStatusEnum::Executing);
                        }
                        ActionEvent::Reject(id, reason) => {
                            log::info!("action goal {id:?} rejected: {reason}");
                            self.answer_goal(id, false);
                        }
                        ActionEvent::Hold(g) => {
                            let actions = dispatcher.on_request(Request::Goal(g), &core.planner, t);
                            core.act(io, now, actions, jobs);
                        }
                        ActionEvent::Finish(id, end, result) => {
                            let status = match end {
                                End::Succeeded => GoalStatusEnum::Succeeded,
                                End::Canceled => GoalStatusEnum::Canceled,
                                End::Aborted => GoalStatusEnum::Aborted,
                            };
                            log::info!("action goal {id:?} ended ({status:?}): {}", result.reason);
                            self.results.push_back((id, status, result));
                            if self.results.len() > 100 {
                                self.results.pop_front();
                            }
                            self.set_status(id, status);
                        }
                    }
                }
            }
        }
        self.send_results();
    }

    /// Read the action's requests (goals, cancels, result requests); publish feedback.
    fn poll(
        &mut self,
        core: &mut Core,
        io: &mut Io,
        dispatcher: &mut Dispatcher,
        jobs: &std::sync::mpsc::Sender<planner_node::worker::Job>,
        now: Time,
        lookahead: f64,
    ) {
        use ros2_client::action_msgs::{CancelGoalResponse, CancelGoalResponseEnum, GoalInfo, GoalStatusEnum};
        let t = core.t(&now);
        loop {
            match self.server.receive_goal() {
                Ok(Some((req, g))) => {
                    log::info!(
                        "action goal {:?}: s = {:?}, tau = {:?}, duration = {}, {} waypoints",
                        g.goal_id,
                        g.goal.s,
                        g.goal.tau,
                        g.goal.duration,
                        g.goal.waypoints.len()
                    );
                    self.goal_requests.insert(g.goal_id, req);
                    let request = self.tracker.on_goal(g.goal_id, &g.goal);
                    let actions = dispatcher.on_request(request, &core.planner, t);
                    core.act(io, now, actions, jobs);
                    self.pump(core, io, dispatcher, jobs, now, lookahead);
                }
                Ok(None) => break,
                Err(e) => {
                    log::warn!("action goal request: {e:?}");
                    break;
                }
            }
        }
        loop {
            match self.server.receive_cancel_request() {
                Ok(Some((req, c))) => {
                    // ros2-client keeps the request's goal id private: read it from the Debug
                    // text (the UUID in simple hex); the zero UUID means "all goals"
                    let text = format!("{c:?}");
                    let running = self.tracker.running();
                    let wanted = running.filter(|id| {
                        text.contains(&format!("{id:?}")) || text.contains(&format!("{:?}", GoalId::ZERO))
                    });
                    let hold = wanted.and_then(|id| self.tracker.on_cancel(id, &core.planner, t + lookahead));
                    let resp = match (wanted, hold) {
                        (Some(id), Some(planner_node::action::ActionEvent::Hold(g))) => {
                            log::info!("action goal {id:?}: cancel, holding s = {:?}, tau = {:?}", g.s, g.tau);
                            let stamp = self
                                .statuses
                                .iter()
                                .find(|s| s.goal_info.goal_id == id)
                                .map_or(ros2_client::builtin_interfaces::Time::ZERO, |s| s.goal_info.stamp);
                            self.set_status(id, GoalStatusEnum::Canceling);
                            let actions = dispatcher.on_request(Request::Goal(g), &core.planner, t);
                            core.act(io, now, actions, jobs);
                            CancelGoalResponse {
                                return_code: CancelGoalResponseEnum::None,
                                goals_canceling: vec![GoalInfo { goal_id: id, stamp }],
                            }
                        }
                        _ => CancelGoalResponse {
                            return_code: CancelGoalResponseEnum::Rejected,
                            goals_canceling: vec![],
                        },
                    };
                    if let Err(e) = self.server.send_cancel_response(req, resp) {
                        log::warn!("action cancel response: {e:?}");
                    }
                    self.pump(core, io, dispatcher, jobs, now, lookahead);
                }
                Ok(None) => break,
                Err(e) => {
                    log::warn!("action cancel request: {e:?}");
                    break;
                }
            }
        }
        loop {
            match self.server.receive_result_request() {
                Ok(Some((req, r))) => {
                    let known = self.results.iter().any(|(g, _, _)| *g == r.goal_id)
                        || self.tracker.running() == Some(r.goal_id)
                        || self.tracker.is_pending(r.goal_id);
                    if known {
                        self.result_requests.push((r.goal_id, req));
                    } else {
                        let resp = ros2_client::action::GetResultResponse {
                            status: GoalStatusEnum::Unknown,
                            result: ActionResultMsg::default(),
                        };
                        if let Err(e) = self.server.send_result(req, resp) {
                            log::warn!("action result: {e:?}");
                        }
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    log::warn!("action result request: {e:?}");
                    break;
                }
            }
        }
        self.send_results();
        if let Some((id, fb)) = self.tracker.feedback(&core.planner, t) {
            if let Err(e) = self.server.send_feedback(id, fb) {
                log::warn!("action feedback: {e:?}");
            }
        }
    }
}

fn status_name(code: u8) -> &'static str {
    match code {
        PlannerStatus::STATUS_IDLE => "IDLE",
        PlannerStatus::STATUS_ACCEPTED => "ACCEPTED",
        PlannerStatus::STATUS_EXECUTING => "EXECUTING",
        PlannerStatus::STATUS_DONE => "DONE",
        PlannerStatus::STATUS_REJECTED => "REJECTED",
        _ => "?",
    }
}

fn goal_of(m: &ManeuverGoal) -> Goal {
    Goal { s: m.s, tau: m.tau, duration: m.duration }
}

/// Obstacles of an ObstacleArray; Err names the bad one.
fn obstacles_of(m: &ObstacleArray) -> planner_node::Result<Vec<ConvexPolygon>> {
    m.obstacles
        .iter()
        .enumerate()
        .map(|(k, o)| {
            if o.x.len() != o.y.len() {
                return Err(planner_node::PlannerError::field(
                    format!("obstacles[{k}] ({:?})", o.name),
                    format!("{} x / {} y", o.x.len(), o.y.len()),
                    ": x and y differ in length",
                ));
            }
            let v: Vec<[f64; 2]> = o.x.iter().zip(&o.y).map(|(x, y)| [*x, *y]).collect();
            ConvexPolygon::new(if o.name.is_empty() { format!("#{k}") } else { o.name.clone() }, &v)
        })
        .collect()
}

fn mission_of(m: &Mission) -> MissionRequest {
    MissionRequest {
        interpolation: m.interpolation.clone(),
        waypoints: m.waypoints.iter().map(|w| Waypoint { t: w.t, s: w.s, tau: w.tau }).collect(),
    }
}

async fn run(mut shell: NodeShell) -> Result<()> {
    let st = settings(shell.params())?;
    let sim = shell.use_sim_time();
    let period_ns = ((1e9 / st.publish_rate).round() as i64).max(1);
    // Planner time origin: sim time 0, or the wall time at start.
    let origin_ns = if sim { 0 } else { shell.now().to_nanos() };
    let planner = build_planner(&st)?;
    let mut core = Core { planner, origin_ns };

    let mut io = Io {
        maneuver: shell.publisher::<ManeuverState>("/formation/maneuver", qos::latched())?,
        status: shell.publisher::<PlannerStatus>("/formation/planner_status", qos::latched())?,
        frame_id: st.frame_id.clone(),
        errors: 0,
        published_ns: i64::MIN,
        log: vec![],
    };
    let mut glue = ActionGlue::new(&mut shell)?;
    let (tx, mut rx) = mpsc::unbounded_channel::<Event>();
    let mut tasks = vec![
        forward!(
            shell.subscription::<ManeuverGoal>("/formation/maneuver_goal", qos::commands())?,
            "/formation/maneuver_goal",
            tx.clone(),
            Event::Goal
        ),
        forward!(
            shell.subscription::<Mission>("/formation/mission", qos::commands())?,
            "/formation/mission",
            tx.clone(),
            Event::Mission
        ),
        forward!(
            shell.subscription::<formation_msgs::msg::FormationState>("/formation/state", qos::commands())?,
            "/formation/state",
            tx.clone(),
            |m: formation_msgs::msg::FormationState| Event::State(m.max_error)
        ),
        forward!(
            shell.subscription::<ObstacleArray>("/formation/obstacles", qos::latched())?,
            "/formation/obstacles",
            tx.clone(),
            Event::Obstacles
        ),
    ];
    // Planning off the control path: a worker thread, its outcomes back into the event channel.
    let worker_tx = tx.clone();
    let (jobs, worker) = spawn_worker(move |o| {
        let _ = worker_tx.send(Event::Planned(o));
    })?;
    let mut dispatcher = Dispatcher::new(st.plan_lookahead);
    if sim {
        // Our own reliable, queued /clock reader: every tick is seen, in order (the shell's clock
        // keeps only the newest value).
        let mut q = qos::clock();
        q = q.history(ros2_client::qos::History::KeepLast { depth: 100 });
        tasks.push(forward!(shell.subscription::<ClockMsg>("/clock", q)?, "/clock", tx.clone(), |c: ClockMsg| {
            Event::Tick(c.clock)
        }));
    }
    drop(tx);

    log::info!(
        "planner {} started: {} ({}), publish_rate {} Hz, {}, limits: max_speed {}, max_accel {}; {}",
        shell.fully_qualified_name(),
        st.formation_file.display(),
        st.scenario_file.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "no scenario file".into()),
        st.publish_rate,
        if sim { "sim time (publishing on /clock ticks)" } else { "wall time" },
        st.limits.max_speed.map_or("none".into(), |v| v.to_string()),
        st.limits.max_accel.map_or("none".into(), |v| v.to_string()),
        core.planner.plan().description,
    );

    for w in core.planner.plan_warnings(f64::NEG_INFINITY) {
        log::warn!("the initial scenario violates a constraint (kept; goals will be checked): {w}");
    }

    // Initial sample and status (latched): stamped with the clock now (0 before the first /clock).
    let now = formation_node::clock::to_msg(shell.now());
    io.publish_sample(now, &core.planner.sample(core.t(&now)));
    core.drain_status(&mut io, now);

    let token = shell.shutdown_token();
    let mut last_tick: Option<i64> = None;
    let mut next_ns: i64 = i64::MIN; // publish at the first tick
    let mut ahead_until: Option<i64> = None; // stamp (ns) of the furthest sample published
    let mut timer = tokio::time::interval(Duration::from_nanos(period_ns as u64));
    timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    // Clock "now" for requests: the last tick seen (sim) or the wall clock.
    let clock_now = |last_tick: Option<i64>, shell: &NodeShell| -> Time {
        if sim {
            Time::from_nanos(last_tick.unwrap_or(0))
        } else {
            formation_node::clock::to_msg(shell.now())
        }
    };
    let mut clock_filter = formation_node::clock::ClockFilter::new();
    let mut clock_rejected: u64 = 0;
    let mut action_timer = tokio::time::interval(Duration::from_millis(50));
    action_timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        if !io.log.is_empty() {
            let now = clock_now(last_tick, &shell);
            glue.pump(&mut core, &mut io, &mut dispatcher, &jobs, now, st.plan_lookahead);
        }
        tokio::select! {
            _ = token.wait() => { log::info!("shutdown requested"); break; }
            _ = action_timer.tick() => {
                let now = clock_now(last_tick, &shell);
                glue.poll(&mut core, &mut io, &mut dispatcher, &jobs, now, st.plan_lookahead);
            }
            _ = timer.tick(), if !sim => {
                let now = clock_now(None, &shell);
                io.publish_sample(now, &core.planner.sample(core.t(&now)));
                core.drain_status(&mut io, now);
            }
            ev = rx.recv() => {
                let Some(ev) = ev else { log::warn!("all subscriptions closed"); break };
                match ev {
                    Event::Tick(stamp) => {
                        // a stray /clock time (another publisher, garbage) is not a tick
                        match clock_filter.observe(&stamp) {
                            formation_node::clock::ClockVerdict::Accept(_) => {}
                            formation_node::clock::ClockVerdict::Reject(why) => {
                                clock_rejected += 1;
                                if clock_rejected <= 10 || clock_rejected.is_multiple_of(100) {
                                    log::warn!("{why} (rejected /clock messages: {clock_rejected})");
                                }
                                continue;
                            }
                        }
                        let ns = stamp.to_nanos();
                        if let Some(last) = last_tick {
                            if ns < last {
                                log::warn!("/clock went back from {:.6} s to {:.6} s; restarting the publish schedule", last as f64 * 1e-9, ns as f64 * 1e-9);
                                next_ns = i64::MIN;
                                ahead_until = None;
                            }
                        }
                        last_tick = Some(ns);
                        if ns >= next_ns {
                            // the samples for t_(k+1) ..= t_(k+lookahead_ticks) not yet published
                            // (all of them at the first tick, then one a tick): with a lookahead of
                            // two or more every tick up to the horizon still has its own sample
                            let horizon = ns.saturating_add(st.lookahead_ticks * period_ns);
                            let first = match ahead_until {
                                Some(a) if a > ns => a.saturating_add(period_ns),
                                _ if st.lookahead_ticks == 0 => ns,
                                _ => ns.saturating_add(period_ns),
                            };
                            let mut at = first;
                            while at <= horizon {
                                let ahead = Time::from_nanos(at);
                                io.publish_sample(ahead, &core.planner.sample(core.t(&ahead)));
                                at = at.saturating_add(period_ns);
                            }
                            ahead_until = Some(horizon);
                            next_ns = (ns.div_euclid(period_ns) + 1).saturating_mul(period_ns);
                        }
                        core.drain_status(&mut io, stamp);
                    }
                    Event::Goal(m) => {
                        let now = clock_now(last_tick, &shell);
                        let t = core.t(&now);
                        log::info!("goal received at t = {:.3} s: s = {:?}, tau = {:?}, duration = {}", now.to_secs_f64(), m.s, m.tau, m.duration);
                        let actions = dispatcher.on_request(Request::Goal(goal_of(&m)), &core.planner, t);
                        core.act(&mut io, now, actions, &jobs);
                    }
                    Event::Mission(m) => {
                        let now = clock_now(last_tick, &shell);
                        let t = core.t(&now);
                        log::info!("mission received at t = {:.3} s: {} waypoints, interpolation {:?}", now.to_secs_f64(), m.waypoints.len(), m.interpolation);
                        let actions = dispatcher.on_request(Request::Mission(mission_of(&m)), &core.planner, t);
                        core.act(&mut io, now, actions, &jobs);
                    }
                    Event::Planned(o) => {
                        let now = clock_now(last_tick, &shell);
                        let t = core.t(&now);
                        log::info!("planned in {:.3} s (wall)", o.elapsed.as_secs_f64());
                        let published = (io.published_ns.saturating_sub(core.origin_ns)) as f64 * 1e-9;
                        let actions = dispatcher.on_outcome(o, &mut core.planner, t, published);
                        core.act(&mut io, now, actions, &jobs);
                    }
                    Event::State(e) => glue.tracker.max_error = e,
                    Event::Obstacles(m) => {
                        let now = clock_now(last_tick, &shell);
                        match obstacles_of(&m) {
                            Ok(obs) => {
                                let n = obs.len();
                                let warnings = core.planner.set_obstacles(obs, core.t(&now), (m.margin > 0.0).then_some(m.margin));
                                log::info!("obstacles: {n} received on /formation/obstacles (replacing the previous set)");
                                for w in warnings {
                                    log::warn!("the running maneuver violates the new obstacles (kept): {w}");
                                }
                            }
                            Err(e) => log::warn!("/formation/obstacles rejected (obstacles unchanged): {e}"),
                        }
                    }
                }
            }
        }
    }
    drop(jobs);
    let _ = worker.join();
    drop(glue);
    for t in &tasks {
        t.abort();
    }
    for t in tasks {
        let _ = t.await;
    }
    drop(io);
    shell.shutdown().await?;
    Ok(())
}

fn main() -> std::process::ExitCode {
    let rt = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("planner_node: cannot start the runtime: {e}");
            return std::process::ExitCode::FAILURE;
        }
    };
    let r = rt.block_on(async {
        let shell = NodeShell::start("planner_node", "/", std::env::args())?;
        run(shell).await
    });
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("planner_node: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
