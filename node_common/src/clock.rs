//! ROS time: wall clock, or simulated time from `/clock` (`rosgraph_msgs/msg/Clock`) when the
//! `use_sim_time` parameter is true.
//!
//! ros2-client's own sim time listens to `/clock` as `builtin_interfaces/Time`, which ROS tools
//! and simulators do not publish; this module subscribes the real `rosgraph_msgs/msg/Clock`.
//! As in ROS, sim time is zero until the first `/clock` message arrives.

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

/// The node's clock. Cheap to clone.
#[derive(Clone, Debug)]
pub struct Clock {
    /// `None` = wall time. `Some(rx)`: sim time, `None` inside until the first `/clock`.
    sim: Option<watch::Receiver<Option<ROSTime>>>,
}

impl Clock {
    /// The wall clock.
    pub fn wall() -> Clock {
        Clock { sim: None }
    }

    /// A sim clock driven by the given channel (what [`spawn_sim_clock`] does; also for tests).
    pub fn from_watch(rx: watch::Receiver<Option<ROSTime>>) -> Clock {
        Clock { sim: Some(rx) }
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
    let sub = node
        .create_subscription::<ClockMsg>(&t, Some(qos))
        .map_err(|e| Error::dds(format!("subscribe {topic}"), e))?;
    let (tx, rx) = watch::channel(None);
    let handle = tokio::runtime::Handle::try_current().map_err(|_| Error::NoRuntime("spawn_sim_clock"))?;
    let task = handle.spawn(async move {
        let stream = sub.async_stream();
        futures::pin_mut!(stream);
        while let Some(item) = stream.next().await {
            match item {
                Ok((msg, _info)) => {
                    if tx.send(Some(from_msg(&msg.clock))).is_err() {
                        break; // every Clock dropped
                    }
                }
                Err(e) => log::warn!("/clock receive error: {e:?}"),
            }
        }
    });
    Ok((Clock::from_watch(rx), task))
}
