//! Planning off the control path.
//!
//! The node's loop publishes a sample every tick; requests go through a [`Dispatcher`] (a pure
//! state machine: queue, repeats, answers) which hands one [`Job`] at a time to a planning
//! thread ([`spawn_worker`]). A job plans from a junction `t_start = now + lookahead` on a
//! snapshot of the planner; when its [`Outcome`] comes back and no sample at or after `t_start`
//! has been published yet, the plan is swapped in (the old plan ran until the junction, so the
//! samples stay C²). If the junction has already passed, the job is re-planned with a lookahead
//! 4× longer and at least twice the clock time the attempt took (at most [`MAX_ATTEMPTS`]
//! times), then rejected.
//!
//! Every goal and mission received gets exactly one answer: ACCEPTED (or a repeat's
//! ACCEPTED/EXECUTING/DONE) or REJECTED with the reason. A goal equal to the one being executed,
//! planned or queued (same s, τ, duration within 1e-12) is not planned again.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use crate::error::PlannerError;
use crate::planner::{Goal, MissionRequest, Planner, Prepared, Status, REPEAT_TOLERANCE};
use crate::StatusCode;

/// Most planning attempts per request (the lookahead grows 4× each time).
pub const MAX_ATTEMPTS: u32 = 4;

/// A request to plan.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    Goal(Goal),
    Mission(MissionRequest),
}

impl Request {
    fn same_goal(&self, g: &Goal) -> bool {
        matches!(self, Request::Goal(q) if q.same_as(g, REPEAT_TOLERANCE))
    }
}

/// One planning job for the worker.
#[derive(Debug, Clone)]
pub struct Job {
    pub id: u64,
    pub request: Request,
    pub planner: Planner,
    pub now: f64,
    pub t_start: f64,
}

/// The worker's answer to a job.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub id: u64,
    pub result: Result<Prepared, PlannerError>,
    /// Wall time the planning took.
    pub elapsed: Duration,
}

/// Plan a job (what the worker thread runs).
pub fn run_job(job: &Job) -> Outcome {
    let t = Instant::now();
    let result = match &job.request {
        Request::Goal(g) => job.planner.prepare_goal(g, job.now, job.t_start),
        Request::Mission(m) => job.planner.prepare_mission(m, job.now, job.t_start),
    };
    Outcome { id: job.id, result, elapsed: t.elapsed() }
}

/// A planning thread: jobs in, outcomes to `deliver` (e.g. into the node's event channel). A
/// panic while planning (a bug) is caught and delivered as a rejection. The thread ends when
/// the returned sender is dropped.
pub fn spawn_worker(
    deliver: impl Fn(Outcome) + Send + 'static,
) -> std::io::Result<(std::sync::mpsc::Sender<Job>, std::thread::JoinHandle<()>)> {
    let (tx, rx) = std::sync::mpsc::channel::<Job>();
    let h = std::thread::Builder::new().name("planner-worker".into()).spawn(move || {
        while let Ok(job) = rx.recv() {
            let t = Instant::now();
            let out =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_job(&job))).unwrap_or_else(|_| Outcome {
                    id: job.id,
                    result: Err(PlannerError::Config(
                        "internal error while planning (bug; see stderr); plan unchanged".into(),
                    )),
                    elapsed: t.elapsed(),
                });
            deliver(out);
        }
    })?;
    Ok((tx, h))
}

/// What the node must do.
#[derive(Debug, Clone)]
pub enum Action {
    /// Publish this status on /formation/planner_status.
    Answer(Status),
    /// Hand this job to the worker.
    Dispatch(Job),
}

#[derive(Debug, Clone)]
struct Pending {
    request: Request,
    /// Resends received for it (each gets its own answer).
    repeats: u32,
}

#[derive(Debug, Clone)]
struct InFlight {
    id: u64,
    pending: Pending,
    lookahead: f64,
    attempts: u32,
    /// Clock time the job was handed out.
    dispatched: f64,
}

/// The request queue between the node's loop and the worker.
#[derive(Debug, Clone)]
pub struct Dispatcher {
    lookahead: f64,
    next_id: u64,
    queue: VecDeque<Pending>,
    in_flight: Option<InFlight>,
    /// Planning times of the finished jobs (wall), for the log / a benchmark.
    pub planning_times: Vec<Duration>,
}

impl Dispatcher {
    /// `lookahead` (s of clock time): how far ahead of the request the new plan starts.
    pub fn new(lookahead: f64) -> Self {
        Dispatcher { lookahead, next_id: 1, queue: VecDeque::new(), in_flight: None, planning_times: Vec::new() }
    }

    pub fn busy(&self) -> bool {
        self.in_flight.is_some()
    }

    /// A request arrived at clock time `now`.
    pub fn on_request(&mut self, request: Request, planner: &Planner, now: f64) -> Vec<Action> {
        if let Request::Goal(g) = &request {
            if let Some(f) = self.in_flight.as_mut().filter(|f| f.pending.request.same_goal(g)) {
                f.pending.repeats += 1;
                return vec![];
            }
            if let Some(p) = self.queue.iter_mut().find(|p| p.request.same_goal(g)) {
                p.repeats += 1;
                return vec![];
            }
            if self.in_flight.is_none() && self.queue.is_empty() {
                if let Some(st) = planner.repeat_answer(g, now) {
                    return vec![Action::Answer(st)];
                }
            }
        }
        self.queue.push_back(Pending { request, repeats: 0 });
        self.next(planner, now)
    }

    fn next(&mut self, planner: &Planner, now: f64) -> Vec<Action> {
        let mut out = vec![];
        while self.in_flight.is_none() {
            let Some(p) = self.queue.pop_front() else { break };
            // a queued goal may have become the executed one meanwhile
            if let Request::Goal(g) = &p.request {
                if let Some(st) = planner.repeat_answer(g, now) {
                    for _ in 0..=p.repeats {
                        out.push(Action::Answer(st.clone()));
                    }
                    continue;
                }
            }
            out.push(self.dispatch(p, planner, now, self.lookahead, 1));
        }
        out
    }

    fn dispatch(&mut self, pending: Pending, planner: &Planner, now: f64, lookahead: f64, attempts: u32) -> Action {
        let id = self.next_id;
        self.next_id += 1;
        let t_start = now + lookahead;
        let job = Job { id, request: pending.request.clone(), planner: planner.clone(), now, t_start };
        self.in_flight = Some(InFlight { id, pending, lookahead, attempts, dispatched: now });
        Action::Dispatch(job)
    }

    /// The worker's outcome arrived at clock time `now`; `published_until` is the stamp of the
    /// newest sample already published (the plan may change only after it).
    pub fn on_outcome(
        &mut self,
        outcome: Outcome,
        planner: &mut Planner,
        now: f64,
        published_until: f64,
    ) -> Vec<Action> {
        let Some(f) = self.in_flight.take_if(|f| f.id == outcome.id) else {
            return vec![]; // stale
        };
        self.planning_times.push(outcome.elapsed);
        let mut out = vec![];
        let answer = match outcome.result {
            Ok(prepared) if published_until < prepared.t_start => Some(planner.install(prepared, now)),
            Ok(_) if f.attempts < MAX_ATTEMPTS => {
                // 4× further ahead, and at least twice the clock time this attempt took
                let next = (f.lookahead * 4.0).max(2.0 * (now - f.dispatched));
                log::warn!(
                    "planning took {:.3} s of wall time, past the junction {:.3} s ahead; re-planning {next:.3} s ahead",
                    outcome.elapsed.as_secs_f64(),
                    f.lookahead,
                );
                out.push(self.dispatch(f.pending.clone(), planner, now, next, f.attempts + 1));
                None
            }
            Ok(_) => Some(self.reject(&f.pending.request, planner, &PlannerError::Config(format!(
                "planning did not finish before the junction in {MAX_ATTEMPTS} attempts (last lookahead {:.3} s, took {:.3} s); plan unchanged",
                f.lookahead,
                outcome.elapsed.as_secs_f64()
            )), now)),
            Err(e) => Some(self.reject(&f.pending.request, planner, &e, now)),
        };
        if let Some(st) = answer {
            out.push(Action::Answer(st.clone()));
            for _ in 0..f.pending.repeats {
                let mut r = st.clone();
                r.reason = format!("repeat (answered with the original): {}", st.reason);
                out.push(Action::Answer(r));
            }
            out.extend(self.next(planner, now));
        }
        out
    }

    fn reject(&self, request: &Request, planner: &Planner, e: &PlannerError, now: f64) -> Status {
        let st = match request {
            Request::Goal(g) => planner.reject_goal(g, e, now),
            Request::Mission(_) => planner.reject_mission(e),
        };
        debug_assert_eq!(st.status, StatusCode::Rejected);
        st
    }
}
