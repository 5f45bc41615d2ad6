//! What every agent process (leader or follower) publishes, in its namespace: `sweep`
//! (formation_msgs/SweepMessage), `cmd_vel` (geometry_msgs/Twist) and `cmd_vel_stamped`
//! (geometry_msgs/TwistStamped, stamped with the sensor stamp the command answers), all with the
//! [`qos::control`] profile; and the orderly stop of the tasks that own its subscriptions.

use formation_msgs::geometry_msgs::{Twist, TwistStamped};
use formation_msgs::msg::SweepMessage;
use nalgebra::Vector3;
use ros2_client::Publisher;
use tokio::task::JoinHandle;

use crate::convert::{array_of, twist_of, world_header};
use crate::error::Result;
use crate::{qos, NodeShell};

/// The publishers of agent `id`.
pub struct AgentOutputs {
    id: u32,
    sweep: Publisher<SweepMessage>,
    cmd: Publisher<Twist>,
    cmd_stamped: Publisher<TwistStamped>,
}

impl AgentOutputs {
    pub fn new(shell: &mut NodeShell, id: u32) -> Result<Self> {
        Ok(AgentOutputs {
            id,
            sweep: shell.publisher("sweep", qos::control())?,
            cmd: shell.publisher("cmd_vel", qos::control())?,
            cmd_stamped: shell.publisher("cmd_vel_stamped", qos::control())?,
        })
    }

    /// Publish a sweep message (`kind`: [`SweepMessage::KIND_BETA`] or `KIND_VELOCITY`).
    pub fn sweep(&self, step: u64, stamp: f64, kind: u8, value: &Vector3<f64>) {
        let msg = SweepMessage { header: world_header(stamp), sender_id: self.id, step, kind, value: array_of(value) };
        if let Err(e) = self.sweep.publish(msg) {
            log::warn!("publish sweep: {e:?}");
        }
    }

    /// Publish a velocity command on `cmd_vel` and `cmd_vel_stamped`.
    pub fn command(&self, stamp: f64, velocity: &Vector3<f64>) {
        if let Err(e) = self.cmd.publish(twist_of(velocity)) {
            log::warn!("publish cmd_vel: {e:?}");
        }
        let stamped = TwistStamped { header: world_header(stamp), twist: twist_of(velocity) };
        if let Err(e) = self.cmd_stamped.publish(stamped) {
            log::warn!("publish cmd_vel_stamped: {e:?}");
        }
    }
}

/// Stop the tasks that own subscriptions and wait for them, so the subscriptions are dropped
/// before the node shuts down (otherwise RustDDS logs spurious "Cannot remove Reader" errors).
pub async fn stop_readers(readers: Vec<JoinHandle<()>>) {
    for r in &readers {
        r.abort();
    }
    for r in readers {
        let _ = r.await;
    }
}
