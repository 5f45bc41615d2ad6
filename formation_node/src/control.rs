//! The one control loop of every agent process, leader or follower, as a pure core.
//!
//! A node's law is a [`ControlStep`] (agent_node's `FollowerStep`, leader_node's `LeaderStep`):
//! inputs in, [`Emit`]s out. [`AgentCore`] wraps it with what every agent does around its law —
//! the base driver (formation_node::base: the law's u → the platform's command), the `cmd_vel`
//! schedule of predictive and pipelined timing, the watchdog's safe stop, the world-restart reset
//! and the rate-limited log lines — and answers every event with [`Action`]s for the ROS shell
//! (formation_node::agent_shell) to carry out. Nothing here touches ROS or a clock: the shell
//! passes the times in (`watch_now`: the watchdog's clock, sim time or wall seconds since start;
//! `wall`: wall seconds since start), so every path is unit-tested below.

use std::fmt;

use formation_core::platform::BaseCommand;
use nalgebra::Vector3;

use crate::base::{BaseDriver, BaseOutput, OdomFix};
use crate::logging::said;
use crate::stamped::TwistSchedule;
use crate::watchdog::{Transition, Watchdog};
use crate::Timing;

/// What a law gives the loop, in the order it is to go out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Emit {
    /// Publish on this agent's sweep topic of `kind` (a `SweepMessage::KIND_*` code).
    Sweep { step: u64, stamp: f64, kind: u8, value: Vector3<f64> },
    /// The law's velocity u for the tick at `stamp`: to the base driver, then out.
    Command { stamp: f64, velocity: Vector3<f64> },
    /// The inputs are fresh (the watchdog's clock restarts) although no command may follow
    /// (a leader's GPS fix waiting for its maneuver sample).
    Fresh,
}

/// One agent's law as the loop sees it. Only `handle` is required; the other hooks default to
/// "not used".
pub trait ControlStep {
    /// One message from the node's inbox (already checked on the wire).
    type Input;
    /// Why an input was ignored (counted and logged, never fatal).
    type Error: fmt::Display;

    /// For log lines: `follower 3`, `leader 1`.
    fn label(&self) -> String;
    /// One input in, what to send out.
    fn handle(&mut self, input: Self::Input) -> Result<Vec<Emit>, Self::Error>;
    /// The world-restart count: when it changes, the scheduled commands and the base driver's
    /// state are dropped (the commands of the old session must never reach the base).
    fn sessions(&self) -> u64;
    /// Said after "the world restarted": what the law saw and did.
    fn restart_note(&self) -> &'static str;
    /// What makes its inputs fresh, for the watchdog lines: "fresh inputs", "a fresh GPS fix".
    fn fresh_inputs(&self) -> &'static str;
    /// A command that went out marks the inputs fresh (a follower); else only [`Emit::Fresh`]
    /// does (a leader).
    fn fresh_on_command(&self) -> bool {
        true
    }
    /// The law's counters (the closing line, the periodic debug line).
    fn counters(&self) -> &dyn fmt::Debug;
    /// Whether the law follows the world's `/clock` (sim time): [`ControlStep::on_clock`].
    fn wants_clock(&self) -> bool {
        false
    }
    /// The node's sim-time clock moved to `now`.
    fn on_clock(&mut self, _now: f64) -> Result<Vec<Emit>, Self::Error> {
        Ok(vec![])
    }
    /// After an input: Some(d) when the law now waits for something that may never come, and
    /// wants [`ControlStep::on_wake`] d s (wall) after the first such input; None: not waiting.
    fn wake_after(&self) -> Option<f64> {
        None
    }
    /// The wake-up asked for by `wake_after` (a clock step cancels it): what to send, and lines
    /// to log.
    fn on_wake(&mut self) -> (Vec<Emit>, Vec<String>) {
        (vec![], vec![])
    }
    /// Whether the law wants [`ControlStep::poll`] every [`AgentCore::POLL_S`] s (wall).
    fn wants_poll(&self) -> bool {
        false
    }
    /// The periodic poll: a line to log on a change of state.
    fn poll(&mut self) -> Option<String> {
        None
    }
    /// The agents whose messages the law waits for now (ascending): what `/agent_<k>/status`
    /// reports as stale once the watchdog has tripped (issue 19's evidence).
    fn waiting_for(&self) -> Vec<u32> {
        vec![]
    }
    /// A `/formation/design` message at clock time `now` (issue 19): what the law did with it.
    fn on_design(&mut self, _m: &formation_msgs::msg::FormationDesign, _now: f64) -> DesignAnswer {
        DesignAnswer {
            lines: vec![(false, format!("{}: /formation/design ignored", self.label()))],
            ..Default::default()
        }
    }
    /// The sweep topics to read now, once, after the law switched design: (sender, kind code).
    fn take_resubscribe(&mut self) -> Option<Vec<(u32, u8)>> {
        None
    }
    /// The design epoch the law runs (0: as launched).
    fn epoch(&self) -> u32 {
        0
    }
}

/// What a law did with a `/formation/design` message ([`ControlStep::on_design`]).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DesignAnswer {
    /// Lines to log: (a warning?, text).
    pub lines: Vec<(bool, String)>,
    /// From this tick on, the law's sweep messages carry this fingerprint: (apply tick, fingerprint).
    pub fingerprint_from: Option<(u64, u64)>,
    /// From this clock time (s) on, the control period is this many nominal periods (a rate step,
    /// issue 21): the watchdog's timeout scales with it.
    pub stride_from: Option<(f64, u64)>,
}

/// What the shell does for the core, in order.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Sweep {
        step: u64,
        stamp: f64,
        kind: u8,
        value: Vector3<f64>,
    },
    /// Reactive timing: `cmd_vel` and the stamped command, now.
    Command(BaseOutput),
    /// Predictive / pipelined: the stamped command now (`cmd_vel` follows at its stamp, as
    /// [`Action::Twist`]).
    Stamped(BaseOutput),
    /// `cmd_vel`, now (a scheduled command came due).
    Twist(BaseCommand),
    /// The watchdog tripped: a zero command (stamped after `last_stamp`).
    SafeStop {
        last_stamp: Option<f64>,
    },
    /// Sweep messages of steps from `step` on carry `fingerprint` (a design switch).
    FingerprintFrom {
        step: u64,
        fingerprint: u64,
    },
    /// Read these sweep topics now, and no others: (sender, kind code).
    Resubscribe(Vec<(u32, u8)>),
    Warn(String),
    Info(String),
    Debug(String),
}

/// The watchdog's timeout: the `watchdog_timeout` parameter (s, positive) or 5 control periods.
pub fn watchdog_timeout(node: &str, set: Option<f64>, control_rate: f64) -> crate::Result<f64> {
    let t = set.unwrap_or(5.0 / control_rate);
    if !(t.is_finite() && t > 0.0) {
        return Err(crate::Error::ParamStruct {
            node: node.into(),
            name: "watchdog_timeout".into(),
            source_desc: None,
            reason: format!("{t} must be a positive number of seconds"),
        });
    }
    Ok(t)
}

/// The input age bound when `max_input_age` is not given, in control periods: only a history
/// replayed to a (re)joining node is that old.
pub const DEFAULT_INPUT_AGE_PERIODS: u64 = 64;

/// The `max_input_age` parameter (s, positive) in whole control periods (rounded up, at least
/// 1, at most [`DEFAULT_INPUT_AGE_PERIODS`]); the default when it is not given.
pub fn max_input_age_periods(node: &str, set: Option<f64>, control_rate: f64) -> crate::Result<u64> {
    let Some(t) = set else { return Ok(DEFAULT_INPUT_AGE_PERIODS) };
    if !(t.is_finite() && t > 0.0) {
        return Err(crate::Error::ParamStruct {
            node: node.into(),
            name: "max_input_age".into(),
            source_desc: None,
            reason: format!("{t} must be a positive number of seconds"),
        });
    }
    let periods = (t * control_rate - 1e-9).ceil().max(1.0);
    Ok((periods as u64).min(DEFAULT_INPUT_AGE_PERIODS))
}

/// An agent's loop around its law `S` (module docs).
pub struct AgentCore<S> {
    pub step: S,
    pub driver: BaseDriver,
    timing: Timing,
    schedule: TwistSchedule,
    pub watchdog: Watchdog,
    last_stamp: Option<f64>,
    /// wall s of the pending wake-up
    wake_at: Option<f64>,
    rejected: u64,
    /// The newest sim-time clock ([`AgentCore::on_clock`]; None: no sim clock).
    clock_now: Option<f64>,
    /// Commands held back in a safe stop: for a tick too far behind the clock.
    pub held_back: u64,
    /// Commands that went out for a tick whose time had passed on the sim clock (not reactive
    /// timing): `AgentStatus.late_commands`, the supervisor's evidence of an overload.
    pub late: u64,
    /// The watchdog's timeout at the nominal rate, and a rate step's pending one: (from clock
    /// time, timeout)
    base_timeout: f64,
    timeout_from: Option<(f64, f64)>,
}

impl<S: ControlStep> AgentCore<S> {
    /// How often [`ControlStep::poll`] runs (s, wall).
    pub const POLL_S: f64 = 0.25;

    pub fn new(step: S, driver: BaseDriver, timing: Timing, watchdog_timeout: f64) -> Self {
        AgentCore {
            step,
            driver,
            timing,
            schedule: TwistSchedule::default(),
            watchdog: Watchdog::new(watchdog_timeout),
            last_stamp: None,
            wake_at: None,
            rejected: 0,
            clock_now: None,
            held_back: 0,
            late: 0,
            base_timeout: watchdog_timeout,
            timeout_from: None,
        }
    }

    /// The wall time (s since start) of the law's pending wake-up.
    pub fn next_wake(&self) -> Option<f64> {
        self.wake_at
    }

    /// The node-clock time the next scheduled `cmd_vel` is due.
    pub fn next_due(&self) -> Option<f64> {
        self.schedule.next_due()
    }

    /// The watchdog's deadline (on its clock).
    pub fn watchdog_deadline(&self) -> Option<f64> {
        self.watchdog.deadline()
    }

    /// For `/agent_<k>/status`: safe-stopped (the watchdog tripped) and then the agents whose
    /// messages the law waits for in vain; running: no stale inputs.
    pub fn health(&self) -> (bool, Vec<u32>) {
        if self.watchdog.is_tripped() {
            (true, self.step.waiting_for())
        } else {
            (false, vec![])
        }
    }

    /// A `/formation/design` message at clock time `now`.
    pub fn on_design(&mut self, m: &formation_msgs::msg::FormationDesign, now: f64) -> Vec<Action> {
        let a = self.step.on_design(m, now);
        let mut acts: Vec<Action> = a
            .lines
            .into_iter()
            .map(|(warn, line)| if warn { Action::Warn(line) } else { Action::Info(line) })
            .collect();
        if let Some((step, fingerprint)) = a.fingerprint_from {
            acts.push(Action::FingerprintFrom { step, fingerprint });
        }
        if let Some((at, stride)) = a.stride_from {
            // the longer of the two until the step (a step down: at once; up: at its tick)
            let timeout = self.base_timeout * stride.max(1) as f64;
            if timeout > self.watchdog.timeout() {
                self.watchdog.set_timeout(timeout);
            }
            self.timeout_from = Some((at, timeout));
        }
        if let Some(topics) = self.step.take_resubscribe() {
            acts.push(Action::Resubscribe(topics));
        }
        acts
    }

    /// An input from the inbox.
    pub fn on_input(&mut self, input: S::Input, watch_now: f64, wall: f64) -> Vec<Action> {
        let sessions = self.step.sessions();
        let r = self.step.handle(input);
        self.wake_at = self.step.wake_after().map(|d| self.wake_at.unwrap_or(wall + d));
        let mut acts = self.finish(sessions, r, watch_now);
        if let Some(topics) = self.step.take_resubscribe() {
            acts.insert(0, Action::Resubscribe(topics));
        }
        acts
    }

    /// The base's odometry: commands waiting for their heading may go out.
    pub fn on_odom(&mut self, fix: OdomFix, watch_now: f64) -> Vec<Action> {
        let outs = self.driver.on_odom(fix);
        let mut acts = vec![];
        self.deliver(&outs, watch_now, &mut acts);
        acts
    }

    /// The sim-time clock moved to `now`.
    pub fn on_clock(&mut self, now: f64, watch_now: f64) -> Vec<Action> {
        self.wake_at = None;
        self.clock_now = Some(now);
        if let Some((_, timeout)) = self.timeout_from.filter(|&(at, _)| now + 1e-9 >= at) {
            self.watchdog.set_timeout(timeout);
            self.timeout_from = None;
        }
        let sessions = self.step.sessions();
        let r = self.step.on_clock(now);
        self.finish(sessions, r, watch_now)
    }

    /// The wake-up at [`AgentCore::next_wake`] came.
    pub fn on_wake(&mut self, watch_now: f64) -> Vec<Action> {
        self.wake_at = None;
        let sessions = self.step.sessions();
        let (emits, notes) = self.step.on_wake();
        let mut acts: Vec<Action> = notes.into_iter().map(Action::Warn).collect();
        acts.extend(self.finish(sessions, Ok(emits), watch_now));
        acts
    }

    /// The periodic poll.
    pub fn on_poll(&mut self) -> Vec<Action> {
        self.step.poll().map(Action::Warn).into_iter().collect()
    }

    /// The node's clock reached [`AgentCore::next_due`] (`now`).
    pub fn on_due(&mut self, now: f64) -> Vec<Action> {
        self.schedule.pop_due(now).map(Action::Twist).into_iter().collect()
    }

    /// The watchdog's deadline passed: a safe stop if no fresh input came meanwhile.
    pub fn on_watchdog(&mut self, watch_now: f64) -> Vec<Action> {
        let Some(Transition::Tripped { age }) = self.watchdog.check(watch_now) else { return vec![] };
        // the scheduled commands are dropped: a stopped robot is never replayed old commands
        self.schedule = TwistSchedule::default();
        vec![
            Action::SafeStop { last_stamp: self.last_stamp },
            Action::Warn(format!(
                "{}: safe stop: no command from {} for {age:.3} s (watchdog_timeout {} s); zero command (stop {})",
                self.step.label(),
                self.step.fresh_inputs(),
                self.watchdog.timeout(),
                self.watchdog.trips
            )),
        ]
    }

    /// The closing lines: the base driver's counters (a platform that needs odometry).
    pub fn closing(&self) -> Option<String> {
        self.driver.needs_odometry().then(|| format!("{}: base {:?}", self.step.label(), self.driver.counters))
    }

    fn finish(&mut self, sessions: u64, r: Result<Vec<Emit>, S::Error>, watch_now: f64) -> Vec<Action> {
        let mut acts = vec![];
        if self.step.sessions() != sessions {
            acts.push(Action::Warn(format!(
                "{}: the world restarted ({}): new session {}",
                self.step.label(),
                self.step.restart_note(),
                self.step.sessions()
            )));
            self.schedule = TwistSchedule::default();
            self.driver.reset();
        }
        match r {
            Ok(emits) => {
                for e in emits {
                    match e {
                        Emit::Sweep { step, stamp, kind, value } => {
                            acts.push(Action::Sweep { step, stamp, kind, value })
                        }
                        Emit::Command { stamp, velocity } => {
                            let outs = self.driver.on_command(stamp, velocity);
                            self.deliver(&outs, watch_now, &mut acts);
                        }
                        Emit::Fresh => self.fresh(watch_now, &mut acts),
                    }
                }
            }
            Err(why) => {
                // say why, without flooding the log: the first few, then every 100th
                self.rejected += 1;
                if said(self.rejected, 100) {
                    acts.push(Action::Warn(format!(
                        "{}: ignored input ({} so far): {why}",
                        self.step.label(),
                        self.rejected
                    )));
                }
            }
        }
        acts
    }

    /// What the base driver released: out now (reactive) or stamped now and `cmd_vel` at its
    /// stamp; a zero command for want of odometry is said (rate-limited); a command that went out
    /// marks the inputs fresh (a follower).
    ///
    /// In a safe stop, a command for a tick more than the watchdog's timeout behind the sim
    /// clock is held back: a robot that stopped resumes on a current command, never on one
    /// computed from a backlog (the pipeline catching up after a neighbour's restart), which
    /// its base would take for the current one and then time out on.
    fn deliver(&mut self, outs: &[BaseOutput], watch_now: f64, acts: &mut Vec<Action>) {
        for o in outs {
            if let Some(behind) = self.behind_in_safe_stop(o) {
                self.held_back += 1;
                if said(self.held_back, 100) {
                    acts.push(Action::Warn(format!(
                        "{}: in safe stop: held back the command for t = {:.3}, {behind:.3} s behind the clock (more than watchdog_timeout {} s): a stopped robot resumes on a current command ({} so far)",
                        self.step.label(),
                        o.stamp,
                        self.watchdog.timeout(),
                        self.held_back
                    )));
                }
                continue;
            }
            if self.timing != Timing::Reactive && self.clock_now.is_some_and(|now| now >= o.stamp - 1e-9) {
                self.late += 1;
            }
            match self.timing {
                Timing::Reactive => acts.push(Action::Command(*o)),
                _ => {
                    acts.push(Action::Stamped(*o));
                    self.schedule.push(o.stamp, o.command);
                }
            }
            let n = self.driver.counters.stale;
            match o.stale {
                Some(why) if said(n, 100) => acts.push(Action::Warn(format!(
                    "{}: zero command for t = {:.3}: {why} ({n} so far)",
                    self.step.label(),
                    o.stamp
                ))),
                Some(_) => {}
                None => {
                    self.last_stamp = Some(o.stamp);
                    if self.step.fresh_on_command() {
                        self.fresh(watch_now, acts);
                    }
                }
            }
        }
    }

    /// How far (s) a command of a tripped watchdog lies behind the sim clock, if more than the
    /// timeout.
    fn behind_in_safe_stop(&self, o: &BaseOutput) -> Option<f64> {
        let behind = self.clock_now? - o.stamp;
        (self.watchdog.is_tripped() && o.stale.is_none() && behind > self.watchdog.timeout() + 1e-9).then_some(behind)
    }

    fn fresh(&mut self, watch_now: f64, acts: &mut Vec<Action>) {
        if let Some(Transition::Resumed { down }) = self.watchdog.fresh(watch_now) {
            acts.push(Action::Warn(format!(
                "{}: resumed after {down:.3} s of safe stop ({} again)",
                self.step.label(),
                self.step.fresh_inputs()
            )));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_input_age_is_whole_periods_rounded_up_within_the_window() {
        // 0.05 s at 100 Hz: 5 periods (not 6 from 5.000000000000001)
        assert_eq!(max_input_age_periods("n", Some(0.05), 100.0).unwrap(), 5);
        assert_eq!(max_input_age_periods("n", Some(0.051), 100.0).unwrap(), 6);
        assert_eq!(max_input_age_periods("n", Some(1e-6), 100.0).unwrap(), 1);
        assert_eq!(max_input_age_periods("n", Some(100.0), 100.0).unwrap(), DEFAULT_INPUT_AGE_PERIODS);
        assert_eq!(max_input_age_periods("n", None, 100.0).unwrap(), DEFAULT_INPUT_AGE_PERIODS);
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let e = max_input_age_periods("agent_node", Some(bad), 100.0).unwrap_err().to_string();
            assert!(e.contains("max_input_age") && e.contains("agent_node"), "{e}");
        }
    }
    use formation_core::platform::{Platform, PlatformKind};

    /// A law that answers input `x` with a sweep message and the command (x, 0, 0) for the
    /// tick at x / 100, rejects negative inputs, restarts its session on input 0, and waits
    /// (wake-up after 0.5 s) while `waiting`.
    #[derive(Default)]
    struct Toy {
        sessions: u64,
        waiting: bool,
        fresh_on_command: bool,
        woken: u32,
        clocks: Vec<f64>,
        /// what `on_design` answers: a rate step (from s, stride)
        stride_from: Option<(f64, u64)>,
    }

    impl ControlStep for Toy {
        type Input = f64;
        type Error = String;
        fn label(&self) -> String {
            "toy 1".into()
        }
        fn handle(&mut self, x: f64) -> Result<Vec<Emit>, String> {
            if x < 0.0 {
                return Err(format!("negative {x}"));
            }
            if x == 0.0 {
                self.sessions += 1;
            }
            let stamp = x / 100.0;
            let mut out = vec![Emit::Sweep { step: x as u64, stamp, kind: 1, value: Vector3::new(x, 0.0, 0.0) }];
            if !self.fresh_on_command {
                out.insert(0, Emit::Fresh);
            }
            if !self.waiting {
                out.push(Emit::Command { stamp, velocity: Vector3::new(x, 0.0, 0.0) });
            }
            Ok(out)
        }
        fn sessions(&self) -> u64 {
            self.sessions
        }
        fn restart_note(&self) -> &'static str {
            "input 0"
        }
        fn fresh_inputs(&self) -> &'static str {
            "fresh toys"
        }
        fn fresh_on_command(&self) -> bool {
            self.fresh_on_command
        }
        fn counters(&self) -> &dyn fmt::Debug {
            &self.woken
        }
        fn wants_clock(&self) -> bool {
            true
        }
        fn on_clock(&mut self, now: f64) -> Result<Vec<Emit>, String> {
            self.clocks.push(now);
            Ok(vec![])
        }
        fn on_design(&mut self, _m: &formation_msgs::msg::FormationDesign, _now: f64) -> DesignAnswer {
            DesignAnswer { stride_from: self.stride_from, ..Default::default() }
        }
        fn wake_after(&self) -> Option<f64> {
            self.waiting.then_some(0.5)
        }
        fn on_wake(&mut self) -> (Vec<Emit>, Vec<String>) {
            self.woken += 1;
            self.waiting = false;
            (vec![Emit::Command { stamp: 9.0, velocity: Vector3::zeros() }], vec!["woke".into()])
        }
    }

    fn core(timing: Timing) -> AgentCore<Toy> {
        let step = Toy { fresh_on_command: true, ..Toy::default() };
        AgentCore::new(step, BaseDriver::new(Platform::default(), timing == Timing::Reactive, 0.05), timing, 0.1)
    }

    fn commands(acts: &[Action]) -> Vec<(f64, f64)> {
        acts.iter()
            .filter_map(|a| match a {
                Action::Command(o) | Action::Stamped(o) => Some((o.stamp, o.command.linear_x)),
                _ => None,
            })
            .collect()
    }

    /// Issue 21: a rate step scales the watchdog's timeout with the control period — a step down
    /// at once (the longer timeout is the safe side until the step), a step back up only from its
    /// tick (before it the commands still come at the lower rate).
    #[test]
    fn a_rate_step_scales_the_watchdog_timeout_from_its_tick() {
        let mut c = core(Timing::Predictive);
        let m = formation_msgs::msg::FormationDesign::default();
        c.step.stride_from = Some((10.0, 4));
        c.on_design(&m, 9.0);
        assert!((c.watchdog.timeout() - 0.4).abs() < 1e-12, "at once: {}", c.watchdog.timeout());
        c.step.stride_from = Some((20.0, 1));
        c.on_design(&m, 18.0);
        c.on_clock(19.99, 0.0);
        assert!((c.watchdog.timeout() - 0.4).abs() < 1e-12, "still 4 periods before the step up");
        c.on_clock(20.0, 0.0);
        assert!((c.watchdog.timeout() - 0.1).abs() < 1e-12, "the nominal timeout from its tick");
    }

    #[test]
    fn reactive_sends_the_sweep_then_the_command_at_once() {
        let mut c = core(Timing::Reactive);
        let acts = c.on_input(3.0, 0.0, 0.0);
        assert!(matches!(acts[0], Action::Sweep { step: 3, .. }), "{acts:?}");
        assert!(matches!(acts[1], Action::Command(o) if o.stamp == 0.03 && o.command.linear_x == 3.0), "{acts:?}");
        assert_eq!(acts.len(), 2);
        assert_eq!(c.next_due(), None, "reactive timing schedules nothing");
    }

    #[test]
    fn predictive_stamps_now_and_releases_cmd_vel_at_the_stamp() {
        let mut c = core(Timing::Predictive);
        let acts = c.on_input(2.0, 0.0, 0.0);
        assert_eq!(commands(&acts), vec![(0.02, 2.0)]);
        assert!(acts.iter().any(|a| matches!(a, Action::Stamped(_))));
        assert_eq!(c.next_due(), Some(0.02));
        assert!(c.on_due(0.019).is_empty(), "not before its stamp");
        assert!(matches!(c.on_due(0.02)[..], [Action::Twist(v)] if v.linear_x == 2.0));
        assert_eq!(c.next_due(), None);
    }

    #[test]
    fn the_watchdog_trips_once_drops_the_schedule_and_resumes_on_a_command() {
        let mut c = core(Timing::Pipelined);
        c.on_input(5.0, 1.0, 1.0);
        assert_eq!(c.watchdog_deadline(), Some(1.1));
        assert!(c.on_watchdog(1.05).is_empty(), "not before the timeout");
        let acts = c.on_watchdog(1.2);
        assert_eq!(acts[0], Action::SafeStop { last_stamp: Some(0.05) });
        assert!(
            matches!(&acts[1], Action::Warn(w) if w.contains("toy 1: safe stop: no command from fresh toys for 0.200 s")),
            "{acts:?}"
        );
        assert_eq!(c.next_due(), None, "the scheduled command was dropped, never replayed");
        assert!(c.on_watchdog(1.3).is_empty(), "trips once");
        let acts = c.on_input(6.0, 1.5, 1.5);
        assert!(
            acts.iter().any(
                |a| matches!(a, Action::Warn(w) if w.contains("resumed after 0.300 s of safe stop (fresh toys again)"))
            ),
            "{acts:?}"
        );
        assert_eq!(c.watchdog.trips, 1);
    }

    /// A neighbour restarted: the pipeline catches up through a backlog. In a safe stop the
    /// commands for ticks more than the timeout (0.1 s) behind the clock are held back (not
    /// sent, no resume); the first within it resumes; once running, a late command goes out.
    #[test]
    fn a_safe_stop_resumes_on_a_current_command_not_a_backlog() {
        let mut c = core(Timing::Pipelined);
        c.on_clock(0.05, 0.05);
        c.on_input(5.0, 0.05, 0.05);
        assert!(matches!(c.on_watchdog(0.2)[0], Action::SafeStop { .. }));
        c.on_clock(1.0, 1.0);
        for x in [50.0, 80.0, 89.0] {
            let acts = c.on_input(x, 1.0, 1.0);
            assert!(commands(&acts).is_empty(), "t = {}: held back: {acts:?}", x / 100.0);
            assert!(c.watchdog.is_tripped(), "no resume on a backlog");
        }
        let acts = c.on_input(50.0, 1.0, 1.0);
        let said = acts.iter().find_map(|a| if let Action::Warn(w) = a { Some(w.clone()) } else { None });
        assert!(said.is_some_and(|w| w.contains("held back the command for t = 0.500, 0.500 s behind the clock")));
        assert_eq!(c.held_back, 4);
        let acts = c.on_input(90.0, 1.0, 1.0);
        assert_eq!(commands(&acts), vec![(0.9, 90.0)], "0.1 s behind: current enough");
        assert!(!c.watchdog.is_tripped(), "resumed");
        c.on_clock(2.0, 2.0);
        assert_eq!(commands(&c.on_input(150.0, 2.0, 2.0)), vec![(1.5, 150.0)], "running: a late command goes out");
        assert_eq!(c.held_back, 4);
    }

    /// A command that goes out for a tick the sim clock has reached or passed is counted late
    /// (pipelined and predictive timing: `AgentStatus.late_commands`); one ahead of the clock is
    /// not; reactive timing, and a node without a sim clock, count none.
    #[test]
    fn a_command_for_a_tick_the_clock_has_reached_is_counted_late() {
        for timing in [Timing::Pipelined, Timing::Predictive] {
            let mut c = core(timing);
            for x in [12.0, 10.0, 9.0] {
                c.on_input(x, 0.1, 0.1);
            }
            assert_eq!(c.late, 0, "{timing:?}: no sim clock yet");
            c.on_clock(0.10, 0.1);
            assert_eq!(commands(&c.on_input(12.0, 0.1, 0.1)), vec![(0.12, 12.0)]);
            assert_eq!(c.late, 0, "{timing:?}: t = 0.12 is ahead of the clock");
            c.on_input(10.0, 0.1, 0.1);
            c.on_input(9.0, 0.1, 0.1);
            assert_eq!(c.late, 2, "{timing:?}: t = 0.10 (now) and 0.09 (past)");
        }
        let mut r = core(Timing::Reactive);
        r.on_clock(0.10, 0.1);
        r.on_input(9.0, 0.1, 0.1);
        assert_eq!(r.late, 0, "reactive: every command follows its tick by design");
    }

    #[test]
    fn a_leader_style_law_is_fresh_on_its_marker_not_on_commands() {
        let step = Toy { fresh_on_command: false, waiting: true, ..Toy::default() };
        let mut c = AgentCore::new(step, BaseDriver::new(Platform::default(), true, 0.05), Timing::Reactive, 0.1);
        // a fix that only marks fresh (no command while waiting) keeps the watchdog from tripping
        c.on_input(1.0, 0.0, 0.0);
        c.on_input(2.0, 0.09, 0.09);
        assert!(c.on_watchdog(0.15).is_empty(), "fresh at 0.09: not stale at 0.15");
        assert!(matches!(c.on_watchdog(0.2)[0], Action::SafeStop { last_stamp: None }));
    }

    #[test]
    fn a_restart_drops_the_schedule_and_is_said() {
        let mut c = core(Timing::Predictive);
        c.on_input(4.0, 0.0, 0.0);
        assert_eq!(c.next_due(), Some(0.04));
        let acts = c.on_input(0.0, 0.01, 0.01);
        assert!(
            matches!(&acts[0], Action::Warn(w) if w == "toy 1: the world restarted (input 0): new session 1"),
            "{acts:?}"
        );
        // the old session's command is gone; the new one (stamp 0) is scheduled
        assert_eq!(c.next_due(), Some(0.0));
        assert!(matches!(c.on_due(1.0)[..], [Action::Twist(v)] if v.linear_x == 0.0));
    }

    #[test]
    fn rejected_inputs_are_said_the_first_ten_times_then_every_hundredth() {
        let mut c = core(Timing::Reactive);
        let said: Vec<u64> = (1..=300)
            .filter(|_| {
                let acts = c.on_input(-1.0, 0.0, 0.0);
                assert!(commands(&acts).is_empty());
                !acts.is_empty()
            })
            .collect::<Vec<_>>()
            .into_iter()
            .map(|n| n as u64)
            .collect();
        let expect: Vec<u64> = (1..=10).chain([100, 200, 300]).collect();
        assert_eq!(said, expect);
        let acts = c.on_input(-2.0, 0.0, 0.0);
        assert!(acts.is_empty());
        let mut c = core(Timing::Reactive);
        assert_eq!(
            c.on_input(-2.5, 0.0, 0.0),
            vec![Action::Warn("toy 1: ignored input (1 so far): negative -2.5".into())]
        );
    }

    #[test]
    fn a_waiting_law_is_woken_once_after_its_first_waiting_input() {
        let step = Toy { fresh_on_command: true, waiting: true, ..Toy::default() };
        let mut c = AgentCore::new(step, BaseDriver::new(Platform::default(), true, 0.05), Timing::Reactive, 1.0);
        assert!(commands(&c.on_input(1.0, 0.0, 10.0)).is_empty());
        c.on_input(2.0, 0.0, 10.2);
        assert_eq!(c.next_wake(), Some(10.5), "from the first waiting input, not the latest");
        let acts = c.on_wake(0.0);
        assert_eq!(acts[0], Action::Warn("woke".into()));
        assert_eq!(commands(&acts), vec![(9.0, 0.0)]);
        assert_eq!(c.next_wake(), None);
        assert_eq!(format!("{:?}", c.step.counters()), "1");
        // not waiting any more: no wake-up is asked for
        c.on_input(3.0, 0.0, 11.0);
        assert_eq!(c.next_wake(), None);
    }

    #[test]
    fn the_clock_reaches_the_law_and_cancels_a_pending_wake() {
        let step = Toy { fresh_on_command: true, waiting: true, ..Toy::default() };
        let mut c = AgentCore::new(step, BaseDriver::new(Platform::default(), true, 0.05), Timing::Reactive, 1.0);
        c.on_input(1.0, 0.0, 0.0);
        assert!(c.next_wake().is_some());
        assert!(c.on_clock(0.25, 0.25).is_empty());
        assert_eq!(c.step.clocks, vec![0.25]);
        assert_eq!(c.next_wake(), None);
    }

    #[test]
    fn a_base_without_odometry_gets_a_zero_command_and_it_is_said() {
        let p = Platform { kind: PlatformKind::Omni, ..Platform::default() };
        let mut c = AgentCore::new(
            Toy { fresh_on_command: true, ..Toy::default() },
            BaseDriver::new(p, false, 0.05),
            Timing::Reactive,
            1.0,
        );
        let acts = c.on_input(7.0, 0.0, 0.0);
        let zero = acts.iter().find_map(|a| match a {
            Action::Command(o) => Some(*o),
            _ => None,
        });
        let zero = zero.expect("a command goes out");
        assert!(zero.stale.is_some(), "no odometry yet: {zero:?}");
        assert_eq!(zero.command, BaseCommand::default());
        assert!(
            acts.iter().any(|a| matches!(a, Action::Warn(w) if w.starts_with("toy 1: zero command for t = 0.070"))),
            "{acts:?}"
        );
        // a stale (zero) command does not count as fresh for the watchdog
        assert_eq!(c.watchdog_deadline(), None);
        assert!(c.closing().unwrap().starts_with("toy 1: base "));
    }
}
