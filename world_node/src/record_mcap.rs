//! Recording a run as MCAP, the pure part of `formation_record` (no DDS here): which topics a
//! formation has (the README's topic table expanded for its agents), their ROS 2 schemas
//! (`ros2msg`: the `.msg` text with its dependencies, as `ros2 bag` stores them), CDR payloads,
//! and a writer over the `mcap` crate that `ros2 bag info`, Foxglove and PyPI
//! `mcap-ros2-support` read.
//!
//! Schema data is what rosbag2 writes: the type's `.msg` text, then for each type it depends on
//! (depth first, once each) a line of 80 `=`, a line `MSG: pkg/Type` and that type's text.
//! Messages are CDR little-endian with the 4-byte encapsulation header (`00 01 00 00`), exactly
//! the bytes a ROS 2 publisher puts on the wire.

use std::collections::{BTreeMap, BTreeSet};
use std::io::{Seek, Write};

use anyhow::{anyhow, bail, Context as _, Result};
use formation_core::config::{AgentId, FormationFile};
use formation_core::platform::PlatformKind;

/// The `.msg` texts known here: `(package, type, text)`. The formation's own (msgs/msg) and the
/// standard ones it uses (msgs/std_defs), plus `rcl_interfaces/Log` (`/rosout`).
pub const MSG_TEXTS: &[(&str, &str, &str)] = &[
    ("formation_msgs", "AgentPose", include_str!("../../msgs/msg/AgentPose.msg")),
    ("formation_msgs", "AgentState", include_str!("../../msgs/msg/AgentState.msg")),
    ("formation_msgs", "AgentStatus", include_str!("../../msgs/msg/AgentStatus.msg")),
    ("formation_msgs", "FormationDesign", include_str!("../../msgs/msg/FormationDesign.msg")),
    ("formation_msgs", "FormationState", include_str!("../../msgs/msg/FormationState.msg")),
    ("formation_msgs", "ManeuverGoal", include_str!("../../msgs/msg/ManeuverGoal.msg")),
    ("formation_msgs", "ManeuverState", include_str!("../../msgs/msg/ManeuverState.msg")),
    ("formation_msgs", "ManeuverWaypoint", include_str!("../../msgs/msg/ManeuverWaypoint.msg")),
    ("formation_msgs", "Mission", include_str!("../../msgs/msg/Mission.msg")),
    ("formation_msgs", "Obstacle", include_str!("../../msgs/msg/Obstacle.msg")),
    ("formation_msgs", "ObstacleArray", include_str!("../../msgs/msg/ObstacleArray.msg")),
    ("formation_msgs", "PlannerStatus", include_str!("../../msgs/msg/PlannerStatus.msg")),
    ("formation_msgs", "PlatformCommand", include_str!("../../msgs/msg/PlatformCommand.msg")),
    ("formation_msgs", "RelativeState", include_str!("../../msgs/msg/RelativeState.msg")),
    ("formation_msgs", "RelativeStates", include_str!("../../msgs/msg/RelativeStates.msg")),
    ("formation_msgs", "SweepMessage", include_str!("../../msgs/msg/SweepMessage.msg")),
    ("builtin_interfaces", "Duration", include_str!("../../msgs/std_defs/builtin_interfaces/Duration.msg")),
    ("builtin_interfaces", "Time", include_str!("../../msgs/std_defs/builtin_interfaces/Time.msg")),
    ("geometry_msgs", "Point", include_str!("../../msgs/std_defs/geometry_msgs/Point.msg")),
    ("geometry_msgs", "Pose", include_str!("../../msgs/std_defs/geometry_msgs/Pose.msg")),
    ("geometry_msgs", "Pose2D", include_str!("../../msgs/std_defs/geometry_msgs/Pose2D.msg")),
    ("geometry_msgs", "PoseWithCovariance", include_str!("../../msgs/std_defs/geometry_msgs/PoseWithCovariance.msg")),
    ("geometry_msgs", "Quaternion", include_str!("../../msgs/std_defs/geometry_msgs/Quaternion.msg")),
    ("geometry_msgs", "Transform", include_str!("../../msgs/std_defs/geometry_msgs/Transform.msg")),
    ("geometry_msgs", "TransformStamped", include_str!("../../msgs/std_defs/geometry_msgs/TransformStamped.msg")),
    ("geometry_msgs", "Twist", include_str!("../../msgs/std_defs/geometry_msgs/Twist.msg")),
    ("geometry_msgs", "TwistStamped", include_str!("../../msgs/std_defs/geometry_msgs/TwistStamped.msg")),
    ("geometry_msgs", "TwistWithCovariance", include_str!("../../msgs/std_defs/geometry_msgs/TwistWithCovariance.msg")),
    ("geometry_msgs", "Vector3", include_str!("../../msgs/std_defs/geometry_msgs/Vector3.msg")),
    ("nav_msgs", "Odometry", include_str!("../../msgs/std_defs/nav_msgs/Odometry.msg")),
    ("rosgraph_msgs", "Clock", include_str!("../../msgs/std_defs/rosgraph_msgs/Clock.msg")),
    ("sensor_msgs", "CompressedImage", include_str!("../../msgs/std_defs/sensor_msgs/CompressedImage.msg")),
    ("std_msgs", "ColorRGBA", include_str!("../../msgs/std_defs/std_msgs/ColorRGBA.msg")),
    ("std_msgs", "Float64", include_str!("../../msgs/std_defs/std_msgs/Float64.msg")),
    ("std_msgs", "Header", include_str!("../../msgs/std_defs/std_msgs/Header.msg")),
    ("tf2_msgs", "TFMessage", include_str!("../../msgs/std_defs/tf2_msgs/TFMessage.msg")),
    ("visualization_msgs", "Marker", include_str!("../../msgs/std_defs/visualization_msgs/Marker.msg")),
    ("visualization_msgs", "MarkerArray", include_str!("../../msgs/std_defs/visualization_msgs/MarkerArray.msg")),
    ("visualization_msgs", "MeshFile", include_str!("../../msgs/std_defs/visualization_msgs/MeshFile.msg")),
    ("visualization_msgs", "UVCoordinate", include_str!("../../msgs/std_defs/visualization_msgs/UVCoordinate.msg")),
    ("rcl_interfaces", "Log", LOG_MSG),
];

/// `rcl_interfaces/msg/Log` of ROS 2 Jazzy (without its comments), the type of `/rosout`.
pub const LOG_MSG: &str = "byte DEBUG=10
byte INFO=20
byte WARN=30
byte ERROR=40
byte FATAL=50
builtin_interfaces/Time stamp
uint8 level
string name
string msg
string file
string function
uint32 line
";

/// The separator line between the definitions of a `ros2msg` schema.
pub const SEPARATOR: &str = "================================================================================";

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "float32",
    "float64", "string", "wstring",
];

fn msg_text(pkg: &str, name: &str) -> Result<&'static str> {
    MSG_TEXTS
        .iter()
        .find(|(p, n, _)| *p == pkg && *n == name)
        .map(|(_, _, t)| *t)
        .ok_or_else(|| anyhow!("no .msg definition of {pkg}/msg/{name} in formation_record"))
}

/// The nested types a `.msg` text uses, in field order, as (package, type).
pub fn dependencies(pkg: &str, text: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let Some(ty) = line.split_whitespace().next() else { continue };
        let rest = &line[ty.len()..];
        // a constant `TYPE NAME=value` is always of a primitive type
        if rest.split_whitespace().next().is_some_and(|n| n.contains('=')) {
            continue;
        }
        let base = ty.split('[').next().unwrap_or(ty);
        let base = base.split("<=").next().unwrap_or(base);
        if PRIMITIVES.contains(&base) {
            continue;
        }
        let (p, n) = match base.split('/').collect::<Vec<_>>()[..] {
            [p, n] | [p, "msg", n] => (p.to_string(), n.to_string()),
            _ => (pkg.to_string(), base.to_string()),
        };
        out.push((p, n));
    }
    out
}

/// The `ros2msg` schema data of `pkg/msg/name`: its text and every dependency's, rosbag2's way.
pub fn schema_text(pkg: &str, name: &str) -> Result<String> {
    let mut out = msg_text(pkg, name)?.to_string();
    let mut seen = BTreeSet::from([(pkg.to_string(), name.to_string())]);
    let mut stack: Vec<(String, String)> = dependencies(pkg, &out).into_iter().rev().collect();
    while let Some((p, n)) = stack.pop() {
        if !seen.insert((p.clone(), n.clone())) {
            continue;
        }
        let text = msg_text(&p, &n)?;
        if !out.ends_with('\n') {
            out.push('\n');
        }
        out.push_str(&format!("{SEPARATOR}\nMSG: {p}/{n}\n{text}"));
        stack.extend(dependencies(&p, text).into_iter().rev());
    }
    Ok(out)
}

/// The QoS a recorder's subscription uses to match the publishers of a topic (formation_node::qos).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosKind {
    /// reliable, volatile (`clock`, `commands`, `cmd_vel` publishers)
    Volatile,
    /// reliable, transient-local (`control`, `latched`, `/rosout` publishers)
    TransientLocal,
}

/// One topic to record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicSpec {
    pub topic: String,
    pub package: String,
    pub type_name: String,
    pub qos: QosKind,
}

impl TopicSpec {
    fn new(topic: impl Into<String>, package: &str, type_name: &str, qos: QosKind) -> Self {
        TopicSpec { topic: topic.into(), package: package.into(), type_name: type_name.into(), qos }
    }

    /// `pkg/msg/Type`.
    pub fn ros_type(&self) -> String {
        format!("{}/msg/{}", self.package, self.type_name)
    }
}

/// Every topic of the README table, expanded for a formation's leaders and followers (every
/// agent the paper's single integrator).
pub fn topics(leaders: &[AgentId], followers: &[AgentId]) -> Vec<TopicSpec> {
    topics_with_platforms(leaders, followers, &BTreeMap::new())
}

/// [`topics`] with each agent on its platform (`kinds`; absent: the single integrator): a base
/// (omni, diff drive) has `platform_cmd` (formation_msgs/PlatformCommand) instead of
/// `cmd_vel_stamped`, and `odom` (nav_msgs/Odometry, recorded with a volatile reader, which
/// matches the world's writer and a real base's), a diff drive `payload/cmd_vel`
/// (std_msgs/Float64); with some base, `/tf` (tf2_msgs/TFMessage).
pub fn topics_with_platforms(
    leaders: &[AgentId],
    followers: &[AgentId],
    kinds: &BTreeMap<AgentId, PlatformKind>,
) -> Vec<TopicSpec> {
    use QosKind::{TransientLocal as Tl, Volatile as Vo};
    let f = "formation_msgs";
    let mut v = vec![
        TopicSpec::new("/clock", "rosgraph_msgs", "Clock", Vo),
        TopicSpec::new("/formation/maneuver", f, "ManeuverState", Tl),
        TopicSpec::new("/formation/maneuver_goal", f, "ManeuverGoal", Vo),
        TopicSpec::new("/formation/mission", f, "Mission", Vo),
        TopicSpec::new("/formation/obstacles", f, "ObstacleArray", Tl),
        TopicSpec::new("/formation/planner_status", f, "PlannerStatus", Tl),
        TopicSpec::new("/formation/state", f, "FormationState", Vo),
        TopicSpec::new("/formation/markers", "visualization_msgs", "MarkerArray", Vo),
    ];
    let mut all: Vec<(AgentId, bool)> =
        leaders.iter().map(|&l| (l, true)).chain(followers.iter().map(|&k| (k, false))).collect();
    all.sort();
    for (k, leader) in all {
        let t = |name: &str| format!("/agent_{k}/{name}");
        if leader {
            v.push(TopicSpec::new(t("gps"), f, "AgentPose", Tl));
        } else {
            v.push(TopicSpec::new(t("relative"), f, "RelativeStates", Tl));
        }
        v.push(TopicSpec::new(t("sweep/velocity"), f, "SweepMessage", Tl));
        if !leader {
            v.push(TopicSpec::new(t("sweep/beta"), f, "SweepMessage", Tl));
        }
        v.push(TopicSpec::new(t("cmd_vel"), "geometry_msgs", "Twist", Vo));
        match kinds.get(&k).copied().unwrap_or_default() {
            PlatformKind::SingleIntegrator => {
                v.push(TopicSpec::new(t("cmd_vel_stamped"), "geometry_msgs", "TwistStamped", Tl))
            }
            kind => {
                v.push(TopicSpec::new(t("platform_cmd"), f, "PlatformCommand", Tl));
                v.push(TopicSpec::new(t("odom"), "nav_msgs", "Odometry", Vo));
                if kind == PlatformKind::DiffDrivePayload {
                    v.push(TopicSpec::new(t("payload/cmd_vel"), "std_msgs", "Float64", Vo));
                }
            }
        }
    }
    if kinds.values().any(|&k| k != PlatformKind::SingleIntegrator) {
        v.push(TopicSpec::new("/tf", "tf2_msgs", "TFMessage", Vo));
    }
    v.push(TopicSpec::new("/rosout", "rcl_interfaces", "Log", Tl));
    v
}

/// The supervision topics of a `--supervise` run (issue 19), for the recorder's `supervise:=true`:
/// the supervisor's `/formation/design` (latched) and every agent's `/agent_k/status` heartbeat
/// (formation_msgs/AgentStatus, volatile). They exist only when the team is supervised, so they
/// are not in [`topics`] (the README's table).
pub fn supervision_topics(agents: &[AgentId]) -> Vec<TopicSpec> {
    let f = "formation_msgs";
    let mut v = vec![TopicSpec::new("/formation/design", f, "FormationDesign", QosKind::TransientLocal)];
    let mut ids = agents.to_vec();
    ids.sort_unstable();
    ids.dedup();
    v.extend(
        ids.into_iter().map(|k| TopicSpec::new(format!("/agent_{k}/status"), f, "AgentStatus", QosKind::Volatile)),
    );
    v
}

/// [`topics`] of a formation file.
pub fn formation_topics(file: &FormationFile) -> Vec<TopicSpec> {
    let leaders = &file.formation.leaders;
    let followers: Vec<AgentId> =
        file.formation.agents.iter().map(|a| a.id).filter(|id| !leaders.contains(id)).collect();
    let kinds = file.formation.agents.iter().map(|a| (a.id, file.platform.for_agent(a.id).kind)).collect();
    topics_with_platforms(leaders, &followers, &kinds)
}

/// CDR little-endian with its encapsulation header, as a ROS 2 publisher sends `msg`.
pub fn to_cdr<T: serde::Serialize>(msg: &T) -> Result<Vec<u8>> {
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(msg).map_err(|e| anyhow!("CDR: {e}"))?;
    let mut out = Vec::with_capacity(4 + body.len());
    out.extend_from_slice(&[0x00, 0x01, 0x00, 0x00]);
    out.extend_from_slice(&body);
    Ok(out)
}

struct Channel {
    id: u16,
    topic: String,
    count: u64,
}

/// An MCAP file being written: profile `ros2`, one `ros2msg` schema per type, one `cdr`
/// channel per topic (registered up front: a topic nobody published is present, with 0
/// messages). [`Self::finish`] writes the summary and the indexes.
pub struct McapRecorder<W: Write + Seek> {
    writer: mcap::Writer<W>,
    channels: Vec<Channel>,
    by_topic: BTreeMap<String, usize>,
}

impl<W: Write + Seek> McapRecorder<W> {
    /// A recorder of `topics` writing to `w`.
    pub fn new(w: W, topics: &[TopicSpec]) -> Result<Self> {
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("formation_record ", env!("CARGO_PKG_VERSION"), " (mcap crate)"))
            .compression(None);
        let mut writer = opts.create(w).context("MCAP header")?;
        let mut schemas: BTreeMap<String, u16> = BTreeMap::new();
        let mut channels = Vec::new();
        let mut by_topic = BTreeMap::new();
        for t in topics {
            if by_topic.contains_key(&t.topic) {
                bail!("topic {} listed twice", t.topic);
            }
            let ty = t.ros_type();
            let schema = match schemas.get(&ty) {
                Some(&id) => id,
                None => {
                    let data = schema_text(&t.package, &t.type_name)?;
                    let id = writer.add_schema(&ty, "ros2msg", data.as_bytes()).context("MCAP schema")?;
                    schemas.insert(ty.clone(), id);
                    id
                }
            };
            let id = writer.add_channel(schema, &t.topic, "cdr", &BTreeMap::new()).context("MCAP channel")?;
            by_topic.insert(t.topic.clone(), channels.len());
            channels.push(Channel { id, topic: t.topic.clone(), count: 0 });
        }
        Ok(McapRecorder { writer, channels, by_topic })
    }

    /// The index of `topic` for [`Self::write`].
    pub fn index_of(&self, topic: &str) -> Option<usize> {
        self.by_topic.get(topic).copied()
    }

    /// One message of channel `index` (CDR with its header), received at `log_time` (ns),
    /// stamped `publish_time` (ns).
    pub fn write(&mut self, index: usize, log_time: u64, publish_time: u64, cdr: &[u8]) -> Result<()> {
        let ch = self.channels.get_mut(index).ok_or_else(|| anyhow!("no channel {index}"))?;
        ch.count += 1;
        let header =
            mcap::records::MessageHeader { channel_id: ch.id, sequence: ch.count as u32, log_time, publish_time };
        self.writer.write_to_known_channel(&header, cdr).with_context(|| format!("MCAP message on {}", ch.topic))
    }

    /// A metadata record (`name`, key → value).
    pub fn metadata(&mut self, name: &str, values: BTreeMap<String, String>) -> Result<()> {
        self.writer.write_metadata(&mcap::records::Metadata { name: name.into(), metadata: values })?;
        Ok(())
    }

    /// Messages written so far, per topic (in registration order).
    pub fn counts(&self) -> Vec<(String, u64)> {
        self.channels.iter().map(|c| (c.topic.clone(), c.count)).collect()
    }

    /// Write the summary section and footer; the counts per topic.
    pub fn finish(mut self) -> Result<Vec<(String, u64)>> {
        self.writer.finish().context("MCAP summary")?;
        Ok(self.counts())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_msgs::RosMessage;

    /// Every .msg file of msgs/msg and msgs/std_defs is here with its exact text (so a new type
    /// cannot be recorded without a schema), and every schema resolves all its dependencies.
    #[test]
    fn every_msg_file_has_a_schema() {
        let msgs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../msgs");
        let mut dirs = vec![("formation_msgs".to_string(), msgs.join("msg"))];
        for e in std::fs::read_dir(msgs.join("std_defs")).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                dirs.push((p.file_name().unwrap().to_str().unwrap().to_string(), p));
            }
        }
        let mut n = 0;
        for (pkg, dir) in dirs {
            for e in std::fs::read_dir(&dir).unwrap() {
                let p = e.unwrap().path();
                if p.extension().is_some_and(|x| x == "msg") {
                    let name = p.file_stem().unwrap().to_str().unwrap();
                    assert_eq!(msg_text(&pkg, name).unwrap(), std::fs::read_to_string(&p).unwrap(), "{pkg}/{name}");
                    schema_text(&pkg, name).unwrap();
                    n += 1;
                }
            }
        }
        assert_eq!(n + 1, MSG_TEXTS.len());
        for (p, n) in formation_msgs::ALL_MESSAGE_TYPES.iter().filter(|(p, _)| *p != "formation_msgs") {
            schema_text(p, n).unwrap();
        }
        schema_text("rcl_interfaces", "Log").unwrap();
    }

    #[test]
    fn schema_concatenates_dependencies_once() {
        let s = schema_text("formation_msgs", "FormationState").unwrap();
        let deps: Vec<&str> = s.lines().filter_map(|l| l.strip_prefix("MSG: ")).collect();
        assert_eq!(
            deps,
            ["std_msgs/Header", "builtin_interfaces/Time", "formation_msgs/AgentState", "geometry_msgs/Pose2D"]
        );
        assert_eq!(s.matches(SEPARATOR).count(), 4);
        assert!(s.lines().all(|l| !l.starts_with('=') || l == SEPARATOR));
        let m = schema_text("visualization_msgs", "MarkerArray").unwrap();
        assert!(m.contains("MSG: visualization_msgs/Marker\n") && m.contains("MSG: geometry_msgs/Quaternion\n"));
    }

    #[test]
    fn dependencies_skip_constants_and_primitives() {
        let d = dependencies("formation_msgs", msg_text("formation_msgs", "PlannerStatus").unwrap());
        assert_eq!(d, [("std_msgs".to_string(), "Header".to_string())]);
        let d = dependencies("formation_msgs", "Obstacle[] o\nstring<=5 s\nfloat64[3] x\npkg/msg/T t\n");
        assert_eq!(d, [("formation_msgs".into(), "Obstacle".into()), ("pkg".into(), "T".into())]);
    }

    #[test]
    fn topics_of_the_paper_example() {
        let v = topics(&[1, 2], &[3, 4]);
        let names: Vec<&str> = v.iter().map(|t| t.topic.as_str()).collect();
        assert!(names.contains(&"/agent_1/gps") && !names.contains(&"/agent_1/relative"));
        assert!(names.contains(&"/agent_3/sweep/beta") && !names.contains(&"/agent_2/sweep/beta"));
        assert_eq!(v.len(), 8 + 2 * 4 + 2 * 5 + 1);
        for t in &v {
            schema_text(&t.package, &t.type_name).unwrap();
        }
    }

    /// The supervision topics: the design once, a status per agent (in id order, each once),
    /// none of them in the README table's topics, every schema known.
    #[test]
    fn supervision_topics_of_the_paper_example() {
        let v = supervision_topics(&[3, 1, 2, 3]);
        let names: Vec<&str> = v.iter().map(|t| t.topic.as_str()).collect();
        assert_eq!(names, ["/formation/design", "/agent_1/status", "/agent_2/status", "/agent_3/status"]);
        assert_eq!(v[0].qos, QosKind::TransientLocal);
        assert!(v[1..].iter().all(|t| t.qos == QosKind::Volatile && t.ros_type() == "formation_msgs/msg/AgentStatus"));
        let table: Vec<String> = topics(&[1, 2], &[3]).into_iter().map(|t| t.topic).collect();
        for t in &v {
            assert!(!table.contains(&t.topic), "{}", t.topic);
            schema_text(&t.package, &t.type_name).unwrap();
        }
    }

    #[test]
    fn topics_of_bases() {
        let kinds = BTreeMap::from([(1, PlatformKind::Omni), (3, PlatformKind::DiffDrivePayload)]);
        let v = topics_with_platforms(&[1, 2], &[3, 4], &kinds);
        let names: Vec<&str> = v.iter().map(|t| t.topic.as_str()).collect();
        for want in
            ["/agent_1/platform_cmd", "/agent_1/odom", "/agent_3/payload/cmd_vel", "/agent_2/cmd_vel_stamped", "/tf"]
        {
            assert!(names.contains(&want), "{want}");
        }
        for not in ["/agent_1/cmd_vel_stamped", "/agent_1/payload/cmd_vel", "/agent_2/odom", "/agent_4/platform_cmd"] {
            assert!(!names.contains(&not), "{not}");
        }
        for t in &v {
            schema_text(&t.package, &t.type_name).unwrap();
        }
        assert!(!topics(&[1, 2], &[3]).iter().any(|t| t.topic == "/tf"), "no /tf without bases");
    }

    #[test]
    fn cdr_has_the_encapsulation_header() {
        let c = formation_msgs::rosgraph_msgs::Clock {
            clock: formation_msgs::builtin_interfaces::Time { sec: 3, nanosec: 5 },
        };
        assert_eq!(to_cdr(&c).unwrap(), [0, 1, 0, 0, 3, 0, 0, 0, 5, 0, 0, 0]);
        assert_eq!(formation_msgs::rosgraph_msgs::Clock::ros_type_name(), "rosgraph_msgs/msg/Clock");
    }

    #[test]
    fn writes_a_readable_file() {
        let mut buf = std::io::Cursor::new(Vec::new());
        let specs = topics(&[1, 2], &[3]);
        let mut r = McapRecorder::new(&mut buf, &specs).unwrap();
        let i = r.index_of("/clock").unwrap();
        let c = formation_msgs::rosgraph_msgs::Clock::default();
        r.write(i, 10, 0, &to_cdr(&c).unwrap()).unwrap();
        r.write(i, 20, 0, &to_cdr(&c).unwrap()).unwrap();
        let counts = r.finish().unwrap();
        assert_eq!(counts[i], ("/clock".to_string(), 2));
        let bytes = buf.into_inner();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.channels.len(), specs.len());
        assert_eq!(summary.stats.unwrap().message_count, 2);
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes).unwrap().collect::<Result<_, _>>().unwrap();
        assert_eq!(msgs.len(), 2);
        assert_eq!(msgs[0].channel.topic, "/clock");
        assert_eq!(msgs[0].channel.schema.as_ref().unwrap().name, "rosgraph_msgs/msg/Clock");
        assert_eq!(msgs[0].channel.message_encoding, "cdr");
    }
}
