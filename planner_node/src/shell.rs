//! planner_node's ROS shell: it moves messages between DDS and the pure parts of the planner
//! (the [`Planner`], the request [`Dispatcher`] and its worker thread, the action's
//! [`crate::action::ActionTracker`], the sim-time [`PublishSchedule`]). Every subscription
//! goes through the node's one bounded [`Inbox`] (as in every node), the worker's outcomes too.

use std::time::Duration;

use formation_core::maneuver::ManeuverSample;
use formation_core::reconfig::{Decision, SupervisorConfig};
use formation_msgs::builtin_interfaces::Time;
use formation_msgs::msg::{
    AgentStatus, FormationDesign, FormationState, ManeuverGoal, ManeuverState, Mission, ObstacleArray, PlannerStatus,
};
use formation_msgs::rosgraph_msgs::Clock as ClockMsg;
use formation_msgs::std_msgs::Header;
use formation_node::clock::{ClockFilter, ClockVerdict};
use formation_node::logging::said;
use formation_node::reader::{self, Inbox, Verdict};
use formation_node::{qos, NodeShell, Publisher};

use crate::schedule::PublishSchedule;
use crate::settings::{build_planner, Settings, SettingsError, SuperviseSettings};
use crate::supervise::{Heartbeat, SuperviseCore};
use crate::worker::{spawn_worker, Action, Dispatcher, Job, Outcome, Request};
use crate::{ConvexPolygon, Goal, MissionRequest, Planner, Status, StatusCode, Waypoint};

/// What stops the planner node.
#[derive(Debug, thiserror::Error)]
pub enum ShellError {
    #[error(transparent)]
    Node(#[from] formation_node::Error),
    #[error(transparent)]
    Settings(#[from] SettingsError),
    #[error("creating the action server /formation/execute_maneuver: {0}")]
    ActionServer(String),
    #[error("starting the planning worker: {0}")]
    Worker(std::io::Error),
    #[error("the supervisor (supervise:=true): {0}")]
    Supervisor(formation_core::FormationError),
}

enum Event {
    Tick(Time),
    Goal(ManeuverGoal),
    Mission(Mission),
    Obstacles(ObstacleArray),
    Planned(Outcome),
    State(f64),
    Status(AgentStatus),
}

/// The supervisor (`supervise:=true`, issue 19): its pure core, `/formation/design` (latched).
struct Supervise {
    core: SuperviseCore,
    design: Publisher<FormationDesign>,
    started: std::time::Instant,
    frame_id: String,
    /// status messages that were no heartbeat (rejected, said)
    bad_status: u64,
    /// the rate rule's advice so far (said rate-limited)
    rate_advice: u64,
}

impl Supervise {
    fn start(shell: &mut NodeShell, st: &Settings, s: SuperviseSettings) -> Result<Supervise, ShellError> {
        let mut file =
            formation_core::config::FormationFile::load_with_scenario(&st.formation_file, st.scenario_file.as_deref())
                .map_err(|source| SettingsError::Load { path: st.formation_file.display().to_string(), source })?;
        // the team runs at the planner's rate (run_example.sh --rate sets it for every node): the
        // designs, their apply ticks and the rate rule use it, not the file's default
        if (file.formation.control_rate - st.publish_rate).abs() > 1e-9 {
            log::info!(
                "supervisor: the team runs at publish_rate {} Hz, not the file's control_rate {} Hz: designs carry {} Hz",
                st.publish_rate,
                file.formation.control_rate,
                st.publish_rate
            );
            file.formation.control_rate = st.publish_rate;
        }
        let cfg = SupervisorConfig { switch_margin_ticks: s.switch_margin_ticks };
        let core = SuperviseCore::new(file, cfg, s.silence)
            .map_err(ShellError::Supervisor)?
            .with_rate_steps(&s.rate_steps, s.rate_adapt);
        if !s.rate_steps.is_empty() || s.rate_adapt {
            log::info!(
                "supervisor: rate steps planned {:?} (s, divisor); the rate rule's advice {}",
                s.rate_steps,
                if s.rate_adapt { "adopted (rate_adapt:=true)" } else { "only said (rate_adapt:=false)" }
            );
        }
        log::info!(
            "supervisor: watching /agent_<k>/status of agents {:?} and spares {:?} (silence {} s, switch margin {} ticks); designs on /formation/design",
            core.supervisor().current().ids,
            core.supervisor().spares(),
            s.silence,
            s.switch_margin_ticks
        );
        Ok(Supervise {
            core,
            design: shell.publisher::<FormationDesign>("/formation/design", qos::latched())?,
            started: std::time::Instant::now(),
            frame_id: st.frame_id.clone(),
            bad_status: 0,
            rate_advice: 0,
        })
    }

    fn wall(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    fn decide(&mut self, decisions: Vec<Decision>, now: Time) {
        let header = Header { stamp: now, frame_id: self.frame_id.clone() };
        for d in decisions {
            let msg = match d {
                Decision::Switch(a) if a.notes.iter().any(|n| n.starts_with("control rate")) => {
                    log::warn!(
                        "supervisor: epoch {}: {}, fingerprint {}, from tick {}",
                        a.epoch,
                        a.notes.join("; "),
                        a.fingerprint,
                        a.apply_tick
                    );
                    formation_node::design_msg::switch_msg(&a, header.clone())
                }
                Decision::Switch(a) => {
                    log::warn!(
                        "supervisor: epoch {}: agents {:?} lost; new design for {:?} (leaders {:?}, theta {}{}), fingerprint {}, from tick {}{}",
                        a.epoch,
                        a.lost,
                        a.params.keys().collect::<Vec<_>>(),
                        a.leaders,
                        a.theta,
                        if a.theta_kept { ", kept" } else { ", re-chosen" },
                        a.fingerprint,
                        a.apply_tick,
                        a.notes.iter().map(|n| format!("; {n}")).collect::<String>()
                    );
                    formation_node::design_msg::switch_msg(&a, header.clone())
                }
                Decision::Stop { epoch, reason } => {
                    log::error!("supervisor: epoch {epoch}: the team stops: {reason}");
                    let lost: Vec<u32> = self.core.supervisor().lost().iter().copied().collect();
                    formation_node::design_msg::stop_msg(epoch, &lost, &reason, header.clone())
                }
                Decision::Noted(why) => {
                    log::info!("supervisor: {why}");
                    continue;
                }
                Decision::Declined { id, reason } => {
                    log::warn!("supervisor: spare {id} does not join: {reason}");
                    continue;
                }
                Decision::Ignored(why) => {
                    log::debug!("supervisor: ignored: {why}");
                    continue;
                }
            };
            if let Err(e) = self.design.publish(msg) {
                log::warn!("supervisor: publishing /formation/design: {e:?}");
            }
        }
    }

    fn on_status(&mut self, m: &AgentStatus) {
        match Heartbeat::from_status(m) {
            Ok(hb) => {
                let wall = self.wall();
                if let Some(a) = self.core.on_heartbeat(&hb, wall) {
                    // adopted at the next check (rate_adapt:=true), else only said
                    self.rate_advice += 1;
                    if said(self.rate_advice, 10) {
                        let what = if self.core.adapts() {
                            "adopting it".to_string()
                        } else {
                            format!("advice only (rate_adapt:=false): the team runs on at {} Hz", a.from_rate)
                        };
                        log::warn!("supervisor: rate: {} ({what}; {} so far)", a.why, self.rate_advice);
                    }
                }
            }
            // rejected, said (rate-limited), the supervisor goes on
            Err(e) => {
                self.bad_status += 1;
                if said(self.bad_status, 100) {
                    log::warn!("supervisor: ignored a status message ({} so far): {e}", self.bad_status);
                }
            }
        }
    }

    /// `planner` at its time `t`: a join is declined when the new team breaks a constraint of
    /// the running plan that the team as it is does not.
    fn on_check(&mut self, now: Time, planner: &Planner, t: f64) {
        use formation_core::reconfig::Refusal;
        let tick = self.core.tick_at(now.to_secs_f64());
        let vet = |r: &formation_core::reconfig::Redesign| {
            let p = planner.new_team_problems(&r.file, r.design.theta, t);
            if p.is_empty() {
                Ok(())
            } else {
                Err(Refusal::Constraint(p.join("; ")))
            }
        };
        let d = self.core.on_check_vetted(self.wall(), tick, &vet);
        self.decide(d, now);
    }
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
        if said(self.errors, 1000) {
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
            status: st.status.code(),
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
            log::info!("status {}: {}", st.status.name(), st.reason);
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
        jobs: &std::sync::mpsc::Sender<crate::worker::Job>,
    ) {
        let origin = self.origin_secs();
        for a in actions {
            match a {
                Action::Answer(st) => {
                    if st.status == StatusCode::Rejected {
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
/// [`crate::action::ActionTracker`], its events back out as goal responses, results and
/// the goal status array.
struct ActionGlue {
    server: ros2_client::action::ActionServer<ActionGoalMsg, ActionResultMsg, ActionFeedbackMsg>,
    tracker: crate::action::ActionTracker<GoalId>,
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

    fn new(shell: &mut NodeShell) -> Result<Self, ShellError> {
        use ros2_client::action::ActionServerQosPolicies;
        let name =
            ros2_client::Name::new("/formation", Self::NAME).map_err(|e| ShellError::ActionServer(format!("{e:?}")))?;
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
            .map_err(|e| ShellError::ActionServer(format!("{e:?}")))?;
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
        jobs: &std::sync::mpsc::Sender<crate::worker::Job>,
        now: Time,
        _lookahead: f64,
    ) {
        use crate::action::{ActionEvent, End};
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
        jobs: &std::sync::mpsc::Sender<crate::worker::Job>,
        now: Time,
        lookahead: f64,
    ) {
        self.receive_goals(core, io, dispatcher, jobs, now, lookahead);
        self.receive_cancels(core, io, dispatcher, jobs, now, lookahead);
        self.receive_result_requests();
        self.send_results();
        let t = core.t(&now);
        if let Some((id, fb)) = self.tracker.feedback(&core.planner, t) {
            if let Err(e) = self.server.send_feedback(id, fb) {
                log::warn!("action feedback: {e:?}");
            }
        }
    }
}

impl ActionGlue {
    fn receive_goals(
        &mut self,
        core: &mut Core,
        io: &mut Io,
        dispatcher: &mut Dispatcher,
        jobs: &std::sync::mpsc::Sender<crate::worker::Job>,
        now: Time,
        lookahead: f64,
    ) {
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
    }

    fn receive_cancels(
        &mut self,
        core: &mut Core,
        io: &mut Io,
        dispatcher: &mut Dispatcher,
        jobs: &std::sync::mpsc::Sender<crate::worker::Job>,
        now: Time,
        lookahead: f64,
    ) {
        use ros2_client::action_msgs::{CancelGoalResponse, CancelGoalResponseEnum, GoalInfo, GoalStatusEnum};
        let t = core.t(&now);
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
                        (Some(id), Some(crate::action::ActionEvent::Hold(g))) => {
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
    }

    fn receive_result_requests(&mut self) {
        use ros2_client::action_msgs::GoalStatusEnum;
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
    }
}

fn goal_of(m: &ManeuverGoal) -> Goal {
    Goal { s: m.s, tau: m.tau, duration: m.duration }
}

/// Obstacles of an ObstacleArray; Err names the bad one.
fn obstacles_of(m: &ObstacleArray) -> crate::Result<Vec<ConvexPolygon>> {
    m.obstacles
        .iter()
        .enumerate()
        .map(|(k, o)| {
            if o.x.len() != o.y.len() {
                return Err(crate::PlannerError::field(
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

/// The node between events: the planner and everything around it.
struct Node {
    st: Settings,
    sim: bool,
    core: Core,
    io: Io,
    glue: ActionGlue,
    dispatcher: Dispatcher,
    jobs: std::sync::mpsc::Sender<Job>,
    schedule: PublishSchedule,
    clock_filter: ClockFilter,
    clock_rejected: u64,
    supervise: Option<Supervise>,
}

impl Node {
    /// Clock "now" for requests: the last tick seen (sim) or the wall clock.
    fn now(&self, shell: &NodeShell) -> Time {
        if self.sim {
            Time::from_nanos(self.schedule.last_tick().unwrap_or(0))
        } else {
            formation_node::clock::to_msg(shell.now())
        }
    }

    /// Statuses published since the action glue last looked: to its tracker.
    fn pump(&mut self, now: Time) {
        if !self.io.log.is_empty() {
            self.glue.pump(&mut self.core, &mut self.io, &mut self.dispatcher, &self.jobs, now, self.st.plan_lookahead);
        }
    }

    fn poll_action(&mut self, now: Time) {
        self.glue.poll(&mut self.core, &mut self.io, &mut self.dispatcher, &self.jobs, now, self.st.plan_lookahead);
    }

    /// Wall time: one sample a period, stamped now.
    fn on_timer(&mut self, now: Time) {
        self.io.publish_sample(now, &self.core.planner.sample(self.core.t(&now)));
        self.core.drain_status(&mut self.io, now);
    }

    /// Sim time: a /clock tick (a stray time — another publisher, garbage — is not a tick).
    fn on_tick(&mut self, stamp: Time) {
        if let ClockVerdict::Reject(why) = self.clock_filter.observe(&stamp) {
            self.clock_rejected += 1;
            if said(self.clock_rejected, 100) {
                log::warn!("{why} (rejected /clock messages: {})", self.clock_rejected);
            }
            return;
        }
        let plan = self.schedule.on_tick(stamp.to_nanos());
        if let Some(last) = plan.went_back_from {
            log::warn!(
                "/clock went back from {:.6} s to {:.6} s; restarting the publish schedule",
                last as f64 * 1e-9,
                stamp.to_nanos() as f64 * 1e-9
            );
        }
        for at in plan.publish {
            let ahead = Time::from_nanos(at);
            self.io.publish_sample(ahead, &self.core.planner.sample(self.core.t(&ahead)));
        }
        self.core.drain_status(&mut self.io, stamp);
    }

    fn request(&mut self, now: Time, r: Request) {
        let actions = self.dispatcher.on_request(r, &self.core.planner, self.core.t(&now));
        self.core.act(&mut self.io, now, actions, &self.jobs);
    }

    fn on_event(&mut self, ev: Event, now: Time) {
        match ev {
            Event::Tick(stamp) => self.on_tick(stamp),
            Event::Goal(m) => {
                log::info!(
                    "goal received at t = {:.3} s: s = {:?}, tau = {:?}, duration = {}",
                    now.to_secs_f64(),
                    m.s,
                    m.tau,
                    m.duration
                );
                self.request(now, Request::Goal(goal_of(&m)));
            }
            Event::Mission(m) => {
                log::info!(
                    "mission received at t = {:.3} s: {} waypoints, interpolation {:?}",
                    now.to_secs_f64(),
                    m.waypoints.len(),
                    m.interpolation
                );
                self.request(now, Request::Mission(mission_of(&m)));
            }
            Event::Planned(o) => {
                log::info!("planned in {:.3} s (wall)", o.elapsed.as_secs_f64());
                let published = (self.io.published_ns.saturating_sub(self.core.origin_ns)) as f64 * 1e-9;
                let t = self.core.t(&now);
                let actions = self.dispatcher.on_outcome(o, &mut self.core.planner, t, published);
                self.core.act(&mut self.io, now, actions, &self.jobs);
            }
            Event::State(e) => self.glue.tracker.max_error = e,
            Event::Status(m) => {
                if let Some(s) = &mut self.supervise {
                    s.on_status(&m);
                }
            }
            Event::Obstacles(m) => self.on_obstacles(&m, now),
        }
    }

    fn on_obstacles(&mut self, m: &ObstacleArray, now: Time) {
        match obstacles_of(m) {
            Ok(obs) => {
                let n = obs.len();
                let margin = (m.margin > 0.0).then_some(m.margin);
                let warnings = self.core.planner.set_obstacles(obs, self.core.t(&now), margin);
                log::info!("obstacles: {n} received on /formation/obstacles (replacing the previous set)");
                for w in warnings {
                    log::warn!("the running maneuver violates the new obstacles (kept): {w}");
                }
            }
            Err(e) => log::warn!("/formation/obstacles rejected (obstacles unchanged): {e}"),
        }
    }
}

/// The node's subscriptions, each through the one inbox; the sim-time /clock reader is the
/// planner's own (reliable, queued: every tick is seen, in order — the shell's clock keeps only
/// the newest value).
fn subscribe(shell: &mut NodeShell, inbox: &mut Inbox<Event>, sim: bool, statuses: &[u32]) -> Result<(), ShellError> {
    let fwd = |e: Event| Verdict::Forward(e);
    let sub = shell.subscription::<ManeuverGoal>("/formation/maneuver_goal", qos::commands())?;
    inbox.forward(sub, "/formation/maneuver_goal", move |m| fwd(Event::Goal(m)));
    let sub = shell.subscription::<Mission>("/formation/mission", qos::commands())?;
    inbox.forward(sub, "/formation/mission", move |m| fwd(Event::Mission(m)));
    let sub = shell.subscription::<FormationState>("/formation/state", qos::commands())?;
    inbox.forward(sub, "/formation/state", move |m: FormationState| fwd(Event::State(m.max_error)));
    let sub = shell.subscription::<ObstacleArray>("/formation/obstacles", qos::latched())?;
    inbox.forward(sub, "/formation/obstacles", move |m| fwd(Event::Obstacles(m)));
    if sim {
        let q = qos::clock().history(ros2_client::qos::History::KeepLast { depth: 100 });
        let sub = shell.subscription::<ClockMsg>("/clock", q)?;
        inbox.forward(sub, "/clock", move |c: ClockMsg| fwd(Event::Tick(c.clock)));
    }
    // the supervisor's evidence: each member's heartbeat, checked to come from its owner
    for &k in statuses {
        let topic = format!("/agent_{k}/status");
        let sub = shell.subscription::<AgentStatus>(&topic, qos::commands())?;
        inbox.forward(sub, &topic, move |m: AgentStatus| {
            if m.agent_id == k {
                fwd(Event::Status(m))
            } else {
                Verdict::Reject(format!("agent_id {} on the status topic of agent {k}", m.agent_id))
            }
        });
    }
    Ok(())
}

/// Run the planner node until shutdown (the node's documentation: planner_node's main.rs).
pub async fn run(mut shell: NodeShell) -> Result<(), ShellError> {
    let st = Settings::from_params(shell.params().typed("planner_node")?)?;
    let sim = shell.use_sim_time();
    // Planner time origin: sim time 0, or the wall time at start.
    let origin_ns = if sim { 0 } else { shell.now().to_nanos() };
    let core = Core { planner: build_planner(&st)?, origin_ns };
    let io = Io {
        maneuver: shell.publisher::<ManeuverState>("/formation/maneuver", qos::latched())?,
        status: shell.publisher::<PlannerStatus>("/formation/planner_status", qos::latched())?,
        frame_id: st.frame_id.clone(),
        errors: 0,
        published_ns: i64::MIN,
        log: vec![],
    };
    let glue = ActionGlue::new(&mut shell)?;
    let mut inbox: Inbox<Event> = Inbox::new(reader::DEFAULT_CAPACITY);
    let supervise = match st.supervise {
        Some(ref s) => Some(Supervise::start(&mut shell, &st, s.clone())?),
        None => None,
    };
    // the members' heartbeats and the spares' (a spare asks to join on its status topic)
    let statuses: Vec<u32> = supervise
        .as_ref()
        .map(|s| {
            let sup = s.core.supervisor();
            sup.current().ids.iter().copied().chain(sup.spares()).collect()
        })
        .unwrap_or_default();
    subscribe(&mut shell, &mut inbox, sim, &statuses)?;
    // Planning off the control path: a worker thread, its outcomes back into the inbox.
    let worker_tx = inbox.sender().expect("the inbox is open");
    let (jobs, worker) = spawn_worker(move |o| {
        let _ = worker_tx.blocking_send(Event::Planned(o));
    })
    .map_err(ShellError::Worker)?;
    inbox.close();
    let schedule = PublishSchedule::at_rate(st.publish_rate, st.lookahead_ticks);
    let dispatcher = Dispatcher::new(st.plan_lookahead);
    log_start(&shell, &st, sim, &core.planner);
    let mut node = Node {
        st,
        sim,
        core,
        io,
        glue,
        dispatcher,
        jobs,
        schedule,
        clock_filter: ClockFilter::new(),
        clock_rejected: 0,
        supervise,
    };
    // Initial sample and status (latched): stamped with the clock now (0 before the first /clock).
    let now = formation_node::clock::to_msg(shell.now());
    node.io.publish_sample(now, &node.core.planner.sample(node.core.t(&now)));
    node.core.drain_status(&mut node.io, now);

    node.spin(&shell, &mut inbox).await;
    let Node { jobs, glue, io, .. } = node;
    drop(jobs);
    let _ = worker.join();
    drop(glue);
    inbox.stop().await;
    drop(io);
    shell.shutdown().await?;
    Ok(())
}

impl Node {
    /// The event loop: shutdown, the action and supervision timers, the wall-time publish timer
    /// (sim time publishes on /clock ticks, from the inbox) and every subscription's events.
    async fn spin(&mut self, shell: &NodeShell, inbox: &mut Inbox<Event>) {
        let token = shell.shutdown_token();
        let mut timer = tokio::time::interval(Duration::from_nanos(self.st.period_ns() as u64));
        timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut action_timer = tokio::time::interval(Duration::from_millis(50));
        action_timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut supervise_timer = tokio::time::interval(Duration::from_millis(100));
        supervise_timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let supervising = self.supervise.is_some();
        loop {
            self.pump(self.now(shell));
            tokio::select! {
                _ = token.wait() => { log::info!("shutdown requested"); break; }
                _ = action_timer.tick() => self.poll_action(self.now(shell)),
                _ = supervise_timer.tick(), if supervising => {
                    let now = self.now(shell);
                    if let Some(s) = &mut self.supervise {
                        let t = self.core.t(&now);
                        s.on_check(now, &self.core.planner, t);
                        // a rate step: the samples go out as far ahead as the leaders predict
                        self.schedule.set_grid(s.core.supervisor().grid());
                    }
                }
                _ = timer.tick(), if !self.sim => self.on_timer(formation_node::clock::to_msg(shell.now())),
                ev = inbox.recv() => {
                    let Some(ev) = ev else { log::warn!("all subscriptions closed"); break };
                    let now = self.now(shell);
                    self.on_event(ev, now);
                }
            }
        }
    }
}

fn log_start(shell: &NodeShell, st: &Settings, sim: bool, planner: &Planner) {
    log::info!(
        "planner {} started: {} ({}), publish_rate {} Hz, {}, limits: max_speed {}, max_accel {}; {}",
        shell.fully_qualified_name(),
        st.formation_file.display(),
        st.scenario_file.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "no scenario file".into()),
        st.publish_rate,
        if sim { "sim time (publishing on /clock ticks)" } else { "wall time" },
        st.limits.max_speed.map_or("none".into(), |v| v.to_string()),
        st.limits.max_accel.map_or("none".into(), |v| v.to_string()),
        planner.plan().description,
    );
    for w in planner.plan_warnings(f64::NEG_INFINITY) {
        log::warn!("the initial scenario violates a constraint (kept; goals will be checked): {w}");
    }
}
