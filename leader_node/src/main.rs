//! `leader_node`: one leader as a ROS 2 process.
//!
//! Subscribes to its GPS (`gps`, in its namespace) and to `/formation/maneuver`; publishes
//! `cmd_vel`, `cmd_vel_stamped` and its `sweep` velocity (what the followers that sense it need).
//! Parameters: the output of `formation params FILE --agent K`, plus `sync_maneuver` (lockstep:
//! wait for the planner's sample of each tick), `maneuver_timeout` (s) and `timing` (`reactive`,
//! the default, or `predictive`: the command for t_{k+1} from the fix of t_k and the planner's
//! sample for t_{k+1}, see `formation_node::timing`; `cmd_vel` then goes out when the node's clock
//! reaches t_{k+1}). On shutdown it publishes a zero `cmd_vel`.

use std::time::Duration;

use anyhow::{Context as _, Result};
use formation_core::params::LeaderParams;
use formation_msgs::msg::{AgentPose, ManeuverState, SweepMessage};
use formation_node::agent_io::{stop_readers, wait_until_secs, AgentOutputs, TwistSchedule};
use formation_node::convert::vector_of_pose2d;
use formation_node::{core_lookup, qos, NodeShell, Timing};
use futures::StreamExt;
use leader_node::{Command, Fix, LeaderStep, Maneuver};
use nalgebra::Vector3;
use tokio::sync::mpsc;

enum Event {
    Fix(Fix),
    Maneuver(Maneuver),
}

async fn run(mut shell: NodeShell) -> Result<()> {
    let p = LeaderParams::from_lookup(&core_lookup(shell.params())).context("leader parameters (see `formation params FILE --agent K`)")?;
    let sync = shell.params().get_bool_or("sync_maneuver", false)?;
    let timeout = Duration::from_secs_f64(shell.params().get_f64_or("maneuver_timeout", 1.0)?.max(0.001));
    let timing: Timing = shell.params().get_string_or("timing", "reactive".into())?.parse().map_err(anyhow::Error::msg)?;
    let loop_qos: qos::LoopQos = shell.params().get_string_or("loop_qos", "reliable".into())?.parse().map_err(anyhow::Error::msg)?;
    let id = p.agent_id;
    log::info!("leader {id}: nominal {:?}, k_l {}, sync_maneuver {sync}, timing {timing}, loop_qos {loop_qos}, rate {} Hz", p.nominal, p.k_l, p.control_rate);
    let mut step = LeaderStep::with_timing(p, sync, timing);

    let outputs = AgentOutputs::new(&mut shell, id)?;

    let mut readers: Vec<tokio::task::JoinHandle<()>> = Vec::new();
    let (tx, mut rx) = mpsc::unbounded_channel::<Event>();
    let gps = shell.subscription::<AgentPose>("gps", qos::control_reader(loop_qos))?;
    let tx1 = tx.clone();
    readers.push(tokio::spawn(async move {
        let mut s = std::pin::pin!(gps.async_stream());
        while let Some(r) = s.next().await {
            match r {
                Ok((m, _)) => {
                    let fix = Fix { step: m.step, stamp: m.header.stamp.to_secs_f64(), pose: vector_of_pose2d(&m.pose) };
                    if tx1.send(Event::Fix(fix)).is_err() {
                        break;
                    }
                }
                Err(e) => log::warn!("gps: read error {e:?}"),
            }
        }
    }));
    let man = shell.subscription::<ManeuverState>("/formation/maneuver", qos::latched())?;
    let tx2 = tx.clone();
    readers.push(tokio::spawn(async move {
        let mut s = std::pin::pin!(man.async_stream());
        while let Some(r) = s.next().await {
            match r {
                Ok((m, _)) => {
                    let v = Vector3::from;
                    let ev = Event::Maneuver(Maneuver {
                        stamp: m.header.stamp.to_secs_f64(),
                        s: v(m.s),
                        tau: v(m.tau),
                        s_dot: v(m.s_dot),
                        tau_dot: v(m.tau_dot),
                    });
                    if tx2.send(ev).is_err() {
                        break;
                    }
                }
                Err(e) => log::warn!("/formation/maneuver: read error {e:?}"),
            }
        }
    }));
    drop(tx);

    let clock = shell.clock().clone();
    let mut schedule = TwistSchedule::default();
    let publish = |cs: Vec<Command>, schedule: &mut TwistSchedule| {
        for c in cs {
            outputs.sweep(c.step, c.stamp, SweepMessage::KIND_VELOCITY, &c.velocity);
            match timing {
                Timing::Reactive => outputs.command(c.stamp, &c.velocity),
                Timing::Predictive => {
                    outputs.stamped(c.stamp, &c.velocity);
                    schedule.push(c.stamp, c.velocity);
                }
            }
        }
    };

    let token = shell.shutdown_token();
    let started = std::time::Instant::now();
    let mut waiting_since: Option<tokio::time::Instant> = None;
    loop {
        let flush_at = waiting_since.map(|t| t + timeout);
        tokio::select! {
            ev = rx.recv() => {
                let Some(ev) = ev else { break };
                let r = match ev {
                    Event::Fix(f) => step.on_fix(f),
                    Event::Maneuver(m) => step.on_maneuver(m),
                };
                match r {
                    Ok(cs) => publish(cs, &mut schedule),
                    Err(e) => log::warn!("leader {id}: ignored input: {e}"),
                }
                waiting_since = if step.has_pending() { waiting_since.or(Some(tokio::time::Instant::now())) } else { None };
            }
            _ = async { match flush_at { Some(t) => tokio::time::sleep_until(t).await, None => std::future::pending().await } } => {
                let cs = step.flush();
                if let Some(c) = cs.last() {
                    log::warn!("leader {id}: no maneuver sample for t = {:.3} s after {:.3} s; extrapolated {:.3} s", c.stamp, timeout.as_secs_f64(), c.extrapolated);
                }
                publish(cs, &mut schedule);
                waiting_since = None;
            }
            _ = wait_until_secs(&clock, schedule.next_due()) => {
                if let Some(v) = schedule.pop_due(clock.now_secs()) {
                    outputs.twist(&v);
                }
            }
            _ = token.wait() => break,
        }
    }
    log::info!("leader {id}: stopping; {:?}", step.counters);
    outputs.stop();
    formation_node::usage::log_usage(&format!("leader {id}"), started.elapsed().as_secs_f64());
    stop_readers(readers).await;
    drop(outputs);
    shell.shutdown().await?;
    Ok(())
}

fn main() -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    rt.block_on(async {
        let shell = NodeShell::start("leader_node", "/", std::env::args())?;
        run(shell).await
    })
}
