//! `formation_record`: records every topic of a formation's run (the README's topic table) into
//! an MCAP file with ROS 2 schemas (`ros2msg`) and CDR payloads, as `ros2 bag record -s mcap`
//! does. Parameters: `formation_file` (the world's), `output` (the .mcap path), `use_sim_time`
//! (receive times on the simulated clock, as `ros2 bag record --use-sim-time`).
//!
//! Runs until SIGINT/SIGTERM, then takes what is still arriving (until 0.3 s pass without a
//! sample, at most 3 s), writes the summary and indexes, and logs the count of every topic.

use std::collections::BTreeMap;
use std::time::Duration;

use anyhow::{Context as _, Result};
use formation_core::config::FormationFile;
use formation_msgs::builtin_interfaces::Time;
use formation_msgs::{geometry_msgs, msg, nav_msgs, rosgraph_msgs, std_msgs, tf2_msgs, visualization_msgs, RosMessage};
use formation_node::{Clock, NodeShell, QosProfile, Subscription};
use ros2_client::qos::{Durability, History};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;
use world_node::record_mcap::{formation_topics, supervision_topics, to_cdr, McapRecorder, QosKind, TopicSpec};

/// Reader history: deep enough that nothing is dropped while the recorder is busy writing.
const READER_DEPTH: usize = 5000;

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RecordParams {
    formation_file: String,
    output: String,
    #[serde(default)]
    use_sim_time: bool,
    /// Also record the supervision topics (`/formation/design`, `/agent_k/status`) of a
    /// `--supervise` run.
    #[serde(default)]
    supervise: bool,
}

/// (channel index, log time ns, publish time ns, CDR bytes)
type Sample = (usize, u64, u64, Vec<u8>);

fn qos_for(kind: QosKind) -> QosProfile {
    let q = match kind {
        QosKind::Volatile => formation_node::qos::commands(),
        QosKind::TransientLocal => formation_node::qos::control().durability(Durability::TransientLocal),
    };
    q.history(History::KeepLast { depth: READER_DEPTH })
}

fn nanos(t: i64) -> u64 {
    t.max(0) as u64
}

fn spawn_reader<T>(
    sub: Subscription<T>,
    index: usize,
    clock: Clock,
    tx: mpsc::UnboundedSender<Sample>,
    stamp: fn(&T) -> Option<Time>,
) -> JoinHandle<()>
where
    T: serde::Serialize + serde::de::DeserializeOwned + Send + Sync + 'static,
{
    use futures::StreamExt as _;
    tokio::spawn(async move {
        let mut s = std::pin::pin!(sub.async_stream());
        while let Some(r) = s.next().await {
            match r {
                Ok((m, _info)) => {
                    let log_time = nanos(clock.now().to_nanos());
                    let publish_time = stamp(&m).map_or(log_time, |t| nanos(t.to_nanos()));
                    match to_cdr(&m) {
                        Ok(bytes) => {
                            if tx.send((index, log_time, publish_time, bytes)).is_err() {
                                break;
                            }
                        }
                        Err(e) => log::warn!("channel {index}: {e:#}"),
                    }
                }
                Err(e) => log::warn!("channel {index}: read error {e:?}"),
            }
        }
    })
}

fn subscribe<T>(
    shell: &mut NodeShell,
    spec: &TopicSpec,
    index: usize,
    tx: &mpsc::UnboundedSender<Sample>,
    stamp: fn(&T) -> Option<Time>,
) -> Result<JoinHandle<()>>
where
    T: ros2_client::Message + RosMessage + Send + Sync + 'static,
{
    let sub = shell.subscription::<T>(&spec.topic, qos_for(spec.qos))?;
    Ok(spawn_reader(sub, index, shell.clock().clone(), tx.clone(), stamp))
}

fn rosout(
    shell: &mut NodeShell,
    spec: &TopicSpec,
    index: usize,
    tx: &mpsc::UnboundedSender<Sample>,
) -> Result<JoinHandle<()>> {
    let qos = qos_for(spec.qos);
    let clock = shell.clock().clone();
    let sub = {
        let mut node = shell.node_mut();
        let name = ros2_client::Name::new("/", "rosout").map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let topic = node
            .create_topic(&name, ros2_client::MessageTypeName::new("rcl_interfaces", "Log"), &qos)
            .map_err(|e| anyhow::anyhow!("create topic /rosout: {e:?}"))?;
        node.create_subscription::<ros2_client::Log>(&topic, Some(qos))
            .map_err(|e| anyhow::anyhow!("subscribe /rosout: {e:?}"))?
    };
    Ok(spawn_reader(sub, index, clock, tx.clone(), |m: &ros2_client::Log| Some(Time::from_nanos(m.stamp.to_nanos()))))
}

fn start_reader(
    shell: &mut NodeShell,
    spec: &TopicSpec,
    index: usize,
    tx: &mpsc::UnboundedSender<Sample>,
) -> Result<JoinHandle<()>> {
    let ty = spec.ros_type();
    match ty.as_str() {
        "rosgraph_msgs/msg/Clock" => subscribe(shell, spec, index, tx, |m: &rosgraph_msgs::Clock| Some(m.clock)),
        "formation_msgs/msg/ManeuverState" => {
            subscribe(shell, spec, index, tx, |m: &msg::ManeuverState| Some(m.header.stamp))
        }
        "formation_msgs/msg/ManeuverGoal" => subscribe(shell, spec, index, tx, |_: &msg::ManeuverGoal| None),
        "formation_msgs/msg/Mission" => subscribe(shell, spec, index, tx, |_: &msg::Mission| None),
        "formation_msgs/msg/ObstacleArray" => {
            subscribe(shell, spec, index, tx, |m: &msg::ObstacleArray| Some(m.header.stamp))
        }
        "formation_msgs/msg/PlannerStatus" => {
            subscribe(shell, spec, index, tx, |m: &msg::PlannerStatus| Some(m.header.stamp))
        }
        "formation_msgs/msg/FormationState" => {
            subscribe(shell, spec, index, tx, |m: &msg::FormationState| Some(m.header.stamp))
        }
        "visualization_msgs/msg/MarkerArray" => {
            subscribe(shell, spec, index, tx, |m: &visualization_msgs::MarkerArray| {
                m.markers.first().map(|k| k.header.stamp)
            })
        }
        "formation_msgs/msg/AgentPose" => subscribe(shell, spec, index, tx, |m: &msg::AgentPose| Some(m.header.stamp)),
        "formation_msgs/msg/RelativeStates" => {
            subscribe(shell, spec, index, tx, |m: &msg::RelativeStates| Some(m.header.stamp))
        }
        "formation_msgs/msg/SweepMessage" => {
            subscribe(shell, spec, index, tx, |m: &msg::SweepMessage| Some(m.header.stamp))
        }
        "geometry_msgs/msg/Twist" => subscribe(shell, spec, index, tx, |_: &geometry_msgs::Twist| None),
        "geometry_msgs/msg/TwistStamped" => {
            subscribe(shell, spec, index, tx, |m: &geometry_msgs::TwistStamped| Some(m.header.stamp))
        }
        "formation_msgs/msg/PlatformCommand" => {
            subscribe(shell, spec, index, tx, |m: &msg::PlatformCommand| Some(m.header.stamp))
        }
        "nav_msgs/msg/Odometry" => subscribe(shell, spec, index, tx, |m: &nav_msgs::Odometry| Some(m.header.stamp)),
        "std_msgs/msg/Float64" => subscribe(shell, spec, index, tx, |_: &std_msgs::Float64| None),
        "tf2_msgs/msg/TFMessage" => {
            subscribe(shell, spec, index, tx, |m: &tf2_msgs::TFMessage| m.transforms.first().map(|t| t.header.stamp))
        }
        "formation_msgs/msg/FormationDesign" => {
            subscribe(shell, spec, index, tx, |m: &msg::FormationDesign| Some(m.header.stamp))
        }
        "formation_msgs/msg/AgentStatus" => {
            subscribe(shell, spec, index, tx, |m: &msg::AgentStatus| Some(m.header.stamp))
        }
        "rcl_interfaces/msg/Log" => rosout(shell, spec, index, tx),
        other => anyhow::bail!("{}: no subscriber for type {other}", spec.topic),
    }
}

async fn run(mut shell: NodeShell) -> Result<()> {
    let p: RecordParams = shell.params().typed("formation_record")?;
    anyhow::ensure!(!p.output.is_empty(), "parameter output (the .mcap file) is required");
    let file = FormationFile::load(std::path::Path::new(&p.formation_file))
        .with_context(|| format!("formation_file {}", p.formation_file))?;
    let mut specs = formation_topics(&file);
    if p.supervise {
        let ids: Vec<u32> = file.formation.agents.iter().map(|a| a.id).collect();
        specs.extend(supervision_topics(&ids));
    }
    let out = std::fs::File::create(&p.output).with_context(|| format!("create {}", p.output))?;
    let mut rec = McapRecorder::new(std::io::BufWriter::new(out), &specs)?;
    rec.metadata(
        "formation_record",
        BTreeMap::from([
            ("formation_file".to_string(), p.formation_file.clone()),
            ("use_sim_time".to_string(), p.use_sim_time.to_string()),
            ("log_time".to_string(), if p.use_sim_time { "sim time" } else { "wall time" }.to_string()),
        ]),
    )?;

    let (tx, mut rx) = mpsc::unbounded_channel::<Sample>();
    let mut readers = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        readers.push(start_reader(&mut shell, spec, i, &tx)?);
    }
    drop(tx);
    log::info!("recording {} topics into {}", specs.len(), p.output);

    let token = shell.shutdown_token();
    loop {
        tokio::select! {
            s = rx.recv() => match s {
                Some((i, log_time, publish_time, bytes)) => rec.write(i, log_time, publish_time, &bytes)?,
                None => break,
            },
            _ = token.wait() => break,
        }
    }
    // What is still arriving (the last samples of a run that just ended).
    let grace_end = tokio::time::Instant::now() + Duration::from_secs(3);
    while let Ok(Some((i, log_time, publish_time, bytes))) =
        tokio::time::timeout_at(grace_end.min(tokio::time::Instant::now() + Duration::from_millis(300)), rx.recv())
            .await
    {
        rec.write(i, log_time, publish_time, &bytes)?;
    }
    for r in &readers {
        r.abort();
    }
    for r in readers {
        let _ = r.await;
    }
    while let Ok((i, log_time, publish_time, bytes)) = rx.try_recv() {
        rec.write(i, log_time, publish_time, &bytes)?;
    }
    let counts = rec.finish()?;
    let total: u64 = counts.iter().map(|(_, n)| n).sum();
    for (topic, n) in &counts {
        log::info!("{topic}: {n} messages");
    }
    log::info!("wrote {} ({total} messages on {} topics)", p.output, counts.len());
    shell.shutdown().await?;
    Ok(())
}

fn main() -> Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?;
    rt.block_on(async { run(NodeShell::start("formation_record", "/", std::env::args())?).await })
}
