//! Named QoS profiles. Every policy is set explicitly (ros2-client's defaults are *not* ROS's:
//! its default subscription is best-effort keep-last 1).
//!
//! | profile | reliability | durability | history | use |
//! |---|---|---|---|---|
//! | [`sensor_data`] | best-effort | volatile | keep-last 5 | high-rate data where only the newest sample matters (ROS `SensorDataQoS`) |
//! | [`control`] | reliable | transient-local | keep-last 20 | in-loop measurements, sweep messages, stamped commands (`/agent_k/gps`, `relative/*`, `sweep`, `cmd_vel_stamped`) |
//! | [`control_reader`]`(BestEffort)` | best-effort | volatile | keep-last 20 | the in-loop *readers* with `loop_qos:=best_effort` (matches the control writers; no ACKNACK/heartbeat traffic, a lost sample is a missed tick) |
//! | [`cmd_vel`] | reliable | volatile | keep-last 1 | `cmd_vel` (a robot base must never be replayed a stale command) |
//! | [`commands`] | reliable | volatile | keep-last 10 | user commands (`/formation/maneuver_goal`, `mission`), `/formation/state`; the ROS default profile, what `ros2 topic pub` uses |
//! | [`latched`] | reliable | transient-local | keep-last 1 | state a late joiner needs (`/formation/maneuver`, `planner_status`) |
//! | [`clock`] | reliable | volatile | keep-last 10 | the `/clock` publisher (DESIGN.md) |
//! | [`clock_subscription`] | best-effort | volatile | keep-last 1 | the `/clock` subscription (rclcpp `ClockQoS`); matches both reliable and best-effort clock publishers |
//!
//! Common to all: deadline, lifespan and liveliness lease infinite, automatic liveliness; a
//! reliable `publish` waits up to 100 ms for send-window space (then returns `WouldBlock`).
//! Reliable/best-effort and volatile/transient-local match as in DDS: a best-effort reader
//! matches a reliable writer, not the other way round; a transient-local reader needs a
//! transient-local writer.

use std::time::Duration;

use ros2_client::qos::{Durability, History, Liveliness, QosProfile, Reliability, WhenFull};

/// How long a reliable `publish` waits for send-window space.
pub const RELIABLE_MAX_BLOCKING: Duration = Duration::from_millis(100);

fn base(reliability: Reliability, durability: Durability, depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability(reliability)
        .durability(durability)
        .history(History::KeepLast { depth })
        .deadline(None)
        .lifespan(None)
        .liveliness(Liveliness::Automatic)
        .liveliness_lease(None)
}

fn reliable() -> Reliability {
    Reliability::Reliable { when_full: WhenFull::Wait(RELIABLE_MAX_BLOCKING) }
}

/// Best-effort, volatile, keep-last 5.
pub fn sensor_data() -> QosProfile {
    base(Reliability::BestEffort, Durability::Volatile, 5)
}

/// Reliable, transient-local, keep-last [`CONTROL_DEPTH`]: in-loop measurements, commands,
/// sweep messages. Transient-local so that a participant matched late (a node started late, or
/// discovery finishing after the first tick) still receives the recent samples of the control
/// loop instead of stalling it; receivers ignore steps they no longer need.
pub fn control() -> QosProfile {
    base(reliable(), Durability::TransientLocal, CONTROL_DEPTH)
}

/// Reliability of the in-loop readers (node parameter `loop_qos`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopQos {
    #[default]
    /// [`control`] on both sides (lockstep: every sample must arrive).
    Reliable,
    /// Best-effort, volatile readers: data stale one tick later is not repaired (realtime).
    BestEffort,
}

impl LoopQos {
    pub const ALL: [LoopQos; 2] = [LoopQos::Reliable, LoopQos::BestEffort];
}

// `FromStr::Err` stays `String`: agent_io's odom_qos keeps the message as a string.
formation_core::impl_names!(LoopQos, "loop_qos");

/// The QoS of an in-loop reader (measurements, sweep messages, stamped commands): [`control`],
/// or best-effort volatile keep-last [`CONTROL_DEPTH`], which matches a [`control`] writer.
pub fn control_reader(q: LoopQos) -> QosProfile {
    match q {
        LoopQos::Reliable => control(),
        LoopQos::BestEffort => base(Reliability::BestEffort, Durability::Volatile, CONTROL_DEPTH),
    }
}

/// The QoS of an agent's `odom` reader: volatile (it matches a base that publishes its odometry
/// volatile, as real bases do, and the world's [`control`] writer), reliable or best-effort
/// (parameter `odom_qos`: a base that publishes with the sensor-data profile needs best_effort).
pub fn odometry_reader(q: LoopQos) -> QosProfile {
    match q {
        LoopQos::Reliable => base(reliable(), Durability::Volatile, CONTROL_DEPTH),
        LoopQos::BestEffort => base(Reliability::BestEffort, Durability::Volatile, CONTROL_DEPTH),
    }
}

/// History depth of [`control`].
pub const CONTROL_DEPTH: usize = 20;

/// Reliable, volatile, keep-last 1: `cmd_vel`. Volatile so that a base that (re)connects never
/// gets an old command replayed; matches ROS's default (reliable, volatile) subscriptions.
pub fn cmd_vel() -> QosProfile {
    base(reliable(), Durability::Volatile, 1)
}

/// Reliable, volatile, keep-last 10: user commands (the ROS default profile).
pub fn commands() -> QosProfile {
    base(reliable(), Durability::Volatile, 10)
}

/// Reliable, transient-local, keep-last 1: latched state. Use it on *both* sides.
pub fn latched() -> QosProfile {
    base(reliable(), Durability::TransientLocal, 1)
}

/// Reliable, volatile, keep-last 10: the `/clock` publisher.
pub fn clock() -> QosProfile {
    base(reliable(), Durability::Volatile, 10)
}

/// Best-effort, volatile, keep-last 1: the `/clock` subscription.
pub fn clock_subscription() -> QosProfile {
    base(Reliability::BestEffort, Durability::Volatile, 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loop_qos_names_round_trip() {
        for q in LoopQos::ALL {
            assert_eq!(q.to_string().parse::<LoopQos>(), Ok(q));
            assert_eq!(serde_json::to_value(q).unwrap(), serde_json::json!(q.to_string()), "one spelling");
        }
        assert_eq!(["reliable", "best_effort"].map(|s| s.parse::<LoopQos>().unwrap()), LoopQos::ALL);
        assert_eq!(
            "fast".parse::<LoopQos>().unwrap_err().to_string(),
            "unknown loop_qos `fast` (expected reliable or best_effort)"
        );
    }
}
