//! ROS time: wall clock, or simulated time from `/clock` (`rosgraph_msgs/msg/Clock`) when the
//! `use_sim_time` parameter is true.
//!
//! ros2-client's own sim time listens to `/clock` as `builtin_interfaces/Time`, which ROS tools
//! and simulators do not publish; this module subscribes the real `rosgraph_msgs/msg/Clock`.
//! As in ROS, sim time is zero until the first `/clock` message arrives.
//!
//! Any process on the network may publish on `/clock`. A lone stray time (a second simulator, a
//! replayed bag, a buggy or hostile peer) would otherwise move every node's time: a jump far ahead
//! makes every real message "old", a jump back looks like a restart of the world. [`ClockFilter`]
//! applies a jump (backward, or more than [`MAX_STEP_S`] ahead) only once
//! [`JUMP_EVIDENCE`] consecutive messages agree with it; the rejected times are counted
//! ([`Clock::rejected`]) and logged.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use formation_msgs::{builtin_interfaces, rosgraph_msgs::Clock as ClockMsg};
use futures::StreamExt;
use ros2_client::{Node, ROSTime};
use tokio::{sync::watch, task::JoinHandle};

use crate::error::{Error, Result};

/// Wall-clock ROS time (nanoseconds since the Unix epoch).
pub fn wall_now() -> ROSTime {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos().min(i64::MAX as u128) as i64)
        .unwrap_or(0);
    ROSTime::from_nanos(nanos)
}

/// `ROSTime` → message time.
pub fn to_msg(t: ROSTime) -> builtin_interfaces::Time {
    builtin_interfaces::Time::from_nanos(t.to_nanos())
}

/// Message time → `ROSTime`.
pub fn from_msg(t: &builtin_interfaces::Time) -> ROSTime {
    ROSTime::from_nanos(t.to_nanos())
}

/// Seconds (f64) of a `ROSTime`.
pub fn secs(t: ROSTime) -> f64 {
    t.to_nanos() as f64 * 1e-9
}

/// `t + d` on ROS time.
pub fn add(t: ROSTime, d: Duration) -> ROSTime {
    ROSTime::from_nanos(t.to_nanos().saturating_add(d.as_nanos().min(i64::MAX as u128) as i64))
}

/// The largest forward step (s) between consecutive `/clock` messages taken without evidence.
pub const MAX_STEP_S: f64 = 5.0;

/// Consecutive messages consistent with a jump that make it real (a restarted world, a seek).
pub const JUMP_EVIDENCE: u32 = 3;

/// What [`ClockFilter::observe`] decided about one `/clock` message.
#[derive(Debug, Clone, PartialEq)]
pub enum ClockVerdict {
    /// The new time.
    Accept(ROSTime),
    /// A jump not (yet) confirmed, or an invalid time: ignored, with the reason.
    Reject(String),
}

/// Accepts `/clock` times that continue from the current one (forward by at most [`MAX_STEP_S`]);
/// a jump back, or further ahead, is applied only once [`JUMP_EVIDENCE`] consecutive messages
/// continue from it (each within [`MAX_STEP_S`] after the previous, not earlier). A world that
/// starts (or restarts) publishes its t = 0 several times before its first tick
/// (world_node: `CLOCK_PREAMBLE`), so every node follows it before the tick's sensors arrive.
#[derive(Debug, Clone, Default)]
pub struct ClockFilter {
    now: Option<ROSTime>,
    candidate: Option<(ROSTime, u32)>,
}

impl ClockFilter {
    pub fn new() -> Self {
        Self::default()
    }

    /// One `/clock` message.
    pub fn observe(&mut self, msg: &builtin_interfaces::Time) -> ClockVerdict {
        if msg.sec < 0 || msg.nanosec >= 1_000_000_000 {
            return ClockVerdict::Reject(format!(
                "/clock {}.{:09} s is not a valid time (sec < 0 or nanosec ≥ 1e9)",
                msg.sec, msg.nanosec
            ));
        }
        let t = from_msg(msg);
        let max = (MAX_STEP_S * 1e9) as i64;
        let follows = |from: ROSTime| t.to_nanos() >= from.to_nanos() && t.to_nanos() - from.to_nanos() <= max;
        let Some(now) = self.now else {
            self.now = Some(t);
            return ClockVerdict::Accept(t);
        };
        if follows(now) {
            self.now = Some(t);
            self.candidate = None;
            return ClockVerdict::Accept(t);
        }
        let evidence = match self.candidate {
            Some((c, n)) if follows(c) => n + 1,
            _ => 1,
        };
        if evidence >= JUMP_EVIDENCE {
            self.now = Some(t);
            self.candidate = None;
            return ClockVerdict::Accept(t);
        }
        self.candidate = Some((t, evidence));
        ClockVerdict::Reject(format!(
            "/clock jumps from {:.3} s to {:.3} s: ignored until {JUMP_EVIDENCE} consecutive messages agree ({evidence} so far)",
            secs(now),
            secs(t)
        ))
    }
}

/// The node's clock. Cheap to clone.
#[derive(Clone, Debug)]
pub struct Clock {
    /// `None` = wall time. `Some(rx)`: sim time, `None` inside until the first `/clock`.
    sim: Option<watch::Receiver<Option<ROSTime>>>,
    /// `/clock` messages rejected by the [`ClockFilter`].
    rejected: Arc<AtomicU64>,
}

impl Clock {
    /// The wall clock.
    pub fn wall() -> Clock {
        Clock { sim: None, rejected: Arc::default() }
    }

    /// A sim clock driven by the given channel (what [`spawn_sim_clock`] does; also for tests).
    pub fn from_watch(rx: watch::Receiver<Option<ROSTime>>) -> Clock {
        Clock { sim: Some(rx), rejected: Arc::default() }
    }

    /// `/clock` messages rejected so far (a jump not confirmed, an invalid time).
    pub fn rejected(&self) -> u64 {
        self.rejected.load(Ordering::Relaxed)
    }

    /// Is this sim time?
    pub fn is_sim(&self) -> bool {
        self.sim.is_some()
    }

    /// Current ROS time: wall, or the last `/clock` (zero before the first one).
    pub fn now(&self) -> ROSTime {
        match &self.sim {
            None => wall_now(),
            Some(rx) => rx.borrow().unwrap_or(ROSTime::ZERO),
        }
    }

    /// Current time as a message `builtin_interfaces/Time` (for headers).
    pub fn now_msg(&self) -> builtin_interfaces::Time {
        to_msg(self.now())
    }

    /// Current time in seconds.
    pub fn now_secs(&self) -> f64 {
        secs(self.now())
    }

    /// Has sim time started (always true for wall time)?
    pub fn is_running(&self) -> bool {
        match &self.sim {
            None => true,
            Some(rx) => rx.borrow().is_some(),
        }
    }

    /// The sim-time channel (`None` for wall time): `changed().await` on every `/clock`.
    pub fn sim_watch(&self) -> Option<watch::Receiver<Option<ROSTime>>> {
        self.sim.clone()
    }

    /// Wait for the first `/clock` (returns at once for wall time).
    pub async fn wait_running(&self) -> Result<()> {
        match &self.sim {
            None => Ok(()),
            Some(rx) => {
                let mut rx = rx.clone();
                rx.wait_for(|v| v.is_some()).await.map_err(|_| Error::ClockClosed)?;
                Ok(())
            }
        }
    }

    /// Wait until `now() >= t`. Wall time: a tokio sleep. Sim time: until a `/clock` at or
    /// after `t` (error if the clock source goes away).
    pub async fn wait_until(&self, t: ROSTime) -> Result<()> {
        match &self.sim {
            None => {
                let now = wall_now();
                let dt = t.to_nanos().saturating_sub(now.to_nanos());
                if dt > 0 {
                    tokio::time::sleep(Duration::from_nanos(dt as u64)).await;
                }
                Ok(())
            }
            Some(rx) => {
                let mut rx = rx.clone();
                rx.wait_for(|v| v.is_some_and(|now| now >= t)).await.map_err(|_| Error::ClockClosed)?;
                Ok(())
            }
        }
    }

    /// Sleep `d` of ROS time.
    pub async fn sleep(&self, d: Duration) -> Result<()> {
        self.wait_until(add(self.now(), d)).await
    }
}

/// Subscribe `topic` (normally `/clock`, resolved by the caller) as `rosgraph_msgs/msg/Clock`
/// and feed a sim [`Clock`]. The returned task owns the subscription: abort it (and await it)
/// before dropping the node.
pub fn spawn_sim_clock(node: &mut Node, topic: &ros2_client::Name) -> Result<(Clock, JoinHandle<()>)> {
    use formation_msgs::RosMessage;
    let qos = crate::qos::clock_subscription();
    let t = node
        .create_topic(topic, ClockMsg::message_type_name(), &qos)
        .map_err(|e| Error::dds(format!("create topic {topic}"), e))?;
    let sub =
        node.create_subscription::<ClockMsg>(&t, Some(qos)).map_err(|e| Error::dds(format!("subscribe {topic}"), e))?;
    let (tx, rx) = watch::channel(None);
    let clock = Clock::from_watch(rx);
    let rejected = clock.rejected.clone();
    let handle = tokio::runtime::Handle::try_current().map_err(|_| Error::NoRuntime("spawn_sim_clock"))?;
    let task = handle.spawn(async move {
        let stream = sub.async_stream();
        futures::pin_mut!(stream);
        let mut filter = ClockFilter::new();
        while let Some(item) = stream.next().await {
            match item {
                Ok((msg, _info)) => match filter.observe(&msg.clock) {
                    ClockVerdict::Accept(t) => {
                        if tx.send(Some(t)).is_err() {
                            break; // every Clock dropped
                        }
                    }
                    ClockVerdict::Reject(why) => {
                        // rate-limited: the first 10, then every 100th
                        let n = rejected.fetch_add(1, Ordering::Relaxed) + 1;
                        if n <= 10 || n.is_multiple_of(100) {
                            log::warn!("{why} (rejected /clock messages: {n})");
                        }
                    }
                },
                Err(e) => log::warn!("/clock receive error: {e:?}"),
            }
        }
    });
    Ok((clock, task))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(s: f64) -> builtin_interfaces::Time {
        to_msg(ROSTime::from_nanos((s * 1e9).round() as i64))
    }

    fn accepted(f: &mut ClockFilter, s: f64) -> bool {
        matches!(f.observe(&t(s)), ClockVerdict::Accept(_))
    }

    #[test]
    fn stray_times_are_rejected_between_real_ticks() {
        let mut f = ClockFilter::new();
        for k in 0..500 {
            assert!(accepted(&mut f, k as f64 * 0.01));
        }
        // garbage interleaved with the real ticks at 100 Hz: far ahead, back to zero, invalid
        for k in 500..600 {
            assert!(!accepted(&mut f, 2e9));
            assert!(accepted(&mut f, k as f64 * 0.01));
            assert!(!accepted(&mut f, 0.0));
            assert!(accepted(&mut f, k as f64 * 0.01 + 0.005));
        }
        let bad = builtin_interfaces::Time { sec: 3, nanosec: 2_000_000_000 };
        match f.observe(&bad) {
            ClockVerdict::Reject(why) => assert!(why.contains("nanosec"), "{why}"),
            v => panic!("{v:?}"),
        }
        // two bogus times in a row are not enough, the next real tick wins
        assert!(!accepted(&mut f, 2e9));
        assert!(!accepted(&mut f, 2e9));
        assert!(accepted(&mut f, 6.0));
        // going back by more than the evidence window breaks a candidate's chain
        assert!(!accepted(&mut f, 100.0));
        assert!(!accepted(&mut f, 90.0));
        assert!(!accepted(&mut f, 90.01));
        assert!(accepted(&mut f, 90.02), "90, 90.01, 90.02: three consistent times");
    }

    #[test]
    fn a_restarted_world_is_followed_after_the_evidence() {
        let mut f = ClockFilter::new();
        for k in 0..1000 {
            assert!(accepted(&mut f, k as f64 * 0.01));
        }
        // the world restarts: 0, 0.01, 0.02, ... — the third consistent message is taken
        let got: Vec<bool> = (0..5).map(|k| accepted(&mut f, k as f64 * 0.01)).collect();
        assert_eq!(got, vec![false, false, true, true, true]);
        // its preamble: t = 0 repeated
        for k in 0..100 {
            accepted(&mut f, k as f64 * 0.01);
        }
        let got: Vec<bool> = (0..4).map(|_| accepted(&mut f, 0.0)).collect();
        assert_eq!(got, vec![false, false, true, true]);
        // a forward seek of an hour, confirmed the same way
        let got: Vec<bool> = (0..4).map(|k| accepted(&mut f, 3600.0 + k as f64 * 0.01)).collect();
        assert_eq!(got, vec![false, false, true, true]);
        // steps up to MAX_STEP_S are normal (a slow simulation)
        assert!(accepted(&mut f, 3600.03 + MAX_STEP_S));
    }
}
