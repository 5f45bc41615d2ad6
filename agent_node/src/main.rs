//! `agent_node`: one follower as a ROS 2 process.
//!
//! Subscribes only to topics about its two neighbours: `relative/agent_<i>` (its own
//! measurements, in its namespace) and `/agent_<i>/sweep` (their sweep messages). Publishes its
//! `sweep`, `cmd_vel` (geometry_msgs/Twist) and `cmd_vel_stamped` (TwistStamped, stamped with the
//! time the command applies from). Parameters: the output of `formation params FILE --agent K`,
//! plus `timing` (`reactive`, the default, or `predictive`: see `formation_node::timing`; with
//! `predictive`, `cmd_vel` is published when the node's clock reaches the command's tick). On
//! shutdown it publishes a zero `cmd_vel`.

use anyhow::{Context as _, Result};
use agent_node::{FollowerStep, Input, Output, SweepKind};
use formation_core::params::FollowerParams;
use formation_msgs::msg::{RelativeState, SweepMessage};
use formation_node::agent_io::{stop_readers, wait_until_secs, AgentOutputs, TwistSchedule};
use formation_node::convert::vector_of_pose2d;
use formation_node::{core_lookup, qos, NodeShell, Timing};
use futures::StreamExt;
use nalgebra::Vector3;
use tokio::sync::mpsc;

async fn run(mut shell: NodeShell) -> Result<()> {
    let p = FollowerParams::from_lookup(&core_lookup(shell.params())).context("agent parameters (see `formation params FILE --agent K`)")?;
    let timing: Timing = shell.params().get_string_or("timing", "reactive".into())?.parse().map_err(anyhow::Error::msg)?;
    let loop_qos: qos::LoopQos = shell.params().get_string_or("loop_qos", "reliable".into())?.parse().map_err(anyhow::Error::msg)?;
    let id = p.agent_id;
    let neighbours = p.neighbors;
    log::info!(
        "follower {id}: senses {neighbours:?}, law {}, timing {timing}, loop_qos {loop_qos}, rate {} Hz, DEP {} position {}, sweep left {} ({}), right {}",
        p.law,
        p.control_rate,
        p.dep_index,
        p.dep_position,
        p.sweep_left,
        if p.sweep_left_is_inner { "beta" } else { "velocity" },
        p.sweep_right
    );
    let mut step = FollowerStep::with_timing(p, timing);

    let publishers = AgentOutputs::new(&mut shell, id)?;

    let mut readers: Vec<tokio::task::JoinHandle<()>> = Vec::new();
    let (tx, mut rx) = mpsc::unbounded_channel::<Input>();
    for &i in &neighbours {
        let rel = shell.subscription::<RelativeState>(&format!("relative/agent_{i}"), qos::control_reader(loop_qos))?;
        let tx1 = tx.clone();
        readers.push(tokio::spawn(async move {
            let mut s = std::pin::pin!(rel.async_stream());
            while let Some(r) = s.next().await {
                match r {
                    Ok((m, _)) => {
                        if m.target_id != i {
                            log::warn!("relative/agent_{i}: message about agent {} ignored", m.target_id);
                            continue;
                        }
                        let input = Input::Relative {
                            step: m.step,
                            stamp: m.header.stamp.to_secs_f64(),
                            target: m.target_id,
                            g_rel: vector_of_pose2d(&m.pose),
                        };
                        if tx1.send(input).is_err() {
                            break;
                        }
                    }
                    Err(e) => log::warn!("relative/agent_{i}: read error {e:?}"),
                }
            }
        }));
        let sw = shell.subscription::<SweepMessage>(&format!("/agent_{i}/sweep"), qos::control_reader(loop_qos))?;
        let tx2 = tx.clone();
        readers.push(tokio::spawn(async move {
            let mut s = std::pin::pin!(sw.async_stream());
            while let Some(r) = s.next().await {
                match r {
                    Ok((m, _)) => {
                        let kind = match m.kind {
                            SweepMessage::KIND_BETA => SweepKind::Beta,
                            SweepMessage::KIND_VELOCITY => SweepKind::Velocity,
                            other => {
                                log::warn!("/agent_{i}/sweep: unknown kind {other} ignored");
                                continue;
                            }
                        };
                        let input = Input::Sweep {
                            step: m.step,
                            stamp: m.header.stamp.to_secs_f64(),
                            sender: m.sender_id,
                            kind,
                            value: Vector3::from(m.value),
                        };
                        if tx2.send(input).is_err() {
                            break;
                        }
                    }
                    Err(e) => log::warn!("/agent_{i}/sweep: read error {e:?}"),
                }
            }
        }));
    }
    drop(tx);
    let token = shell.shutdown_token();
    let started = std::time::Instant::now();
    let mut rejected_logged: u64 = 0;
    let mut report = tokio::time::interval(std::time::Duration::from_secs(10));
    let clock = shell.clock().clone();
    let mut schedule = TwistSchedule::default();
    loop {
        tokio::select! {
            input = rx.recv() => {
                let Some(input) = input else { break };
                match step.handle(input) {
                    Ok(outputs) => for out in outputs {
                        match out {
                            Output::Sweep { step: k, stamp, kind, value } => {
                                let kind = match kind { SweepKind::Beta => SweepMessage::KIND_BETA, SweepKind::Velocity => SweepMessage::KIND_VELOCITY };
                                publishers.sweep(k, stamp, kind, &value);
                            }
                            Output::Command { stamp, velocity, .. } => match timing {
                                Timing::Reactive => publishers.command(stamp, &velocity),
                                Timing::Predictive => {
                                    publishers.stamped(stamp, &velocity);
                                    schedule.push(stamp, velocity);
                                }
                            },
                        }
                    },
                    Err(why) => {
                        // say why, without flooding the log: the first few, then every 100th
                        rejected_logged += 1;
                        if rejected_logged <= 10 || rejected_logged % 100 == 0 {
                            log::warn!("follower {id}: ignored input ({rejected_logged} so far): {why}");
                        }
                    }
                }
            }
            _ = wait_until_secs(&clock, schedule.next_due()) => {
                if let Some(v) = schedule.pop_due(clock.now_secs()) {
                    publishers.twist(&v);
                }
            }
            _ = report.tick() => {
                log::debug!("follower {id}: {:?}", step.counters);
            }
            _ = token.wait() => break,
        }
    }
    log::info!("follower {id}: stopping; {:?}", step.counters);
    publishers.stop();
    formation_node::usage::log_usage(&format!("follower {id}"), started.elapsed().as_secs_f64());
    stop_readers(readers).await;
    drop(publishers);
    shell.shutdown().await?;
    Ok(())
}

fn main() -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    rt.block_on(async {
        let shell = NodeShell::start("agent_node", "/", std::env::args())?;
        run(shell).await
    })
}
