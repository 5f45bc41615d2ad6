//! Byte-exact CDR interop test: every message type, serialized exactly as ros2-client/RustDDS puts
//! it on the wire (`CDRSerializerAdapter<T, LittleEndian>` + the 4-byte encapsulation header of
//! `SerializedPayload`), must equal what Eclipse Cyclone DDS's Python binding produces for the
//! same values with the hand-written `IdlStruct`s of `monitor/formation_idl.py`
//! (DDS type names `<pkg>::msg::dds_::<Name>_`); and each side must decode the other's bytes.
//!
//! Needs the Python venv: `tools/setup_python.sh` (creates `.venv` at the repo root).
//! `FORMATION_SKIP_PYTHON=1` skips the Python half (the Rust self-checks still run).

use std::fmt::Debug;
use std::path::PathBuf;
use std::process::Command;

use byteorder::LittleEndian;
use formation_msgs::builtin_interfaces::{Duration, Time};
use formation_msgs::geometry_msgs::*;
use formation_msgs::msg::*;
use formation_msgs::nav_msgs::Odometry;
use formation_msgs::rosgraph_msgs::Clock;
use formation_msgs::sensor_msgs::CompressedImage;
use formation_msgs::std_msgs::{ColorRGBA, Float64, Header};
use formation_msgs::tf2_msgs::TFMessage;
use formation_msgs::visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate};
use formation_msgs::{RosMessage, ALL_MESSAGE_TYPES};
use rustdds::bytes::Bytes;
use rustdds::no_key::SerializerAdapter;
use rustdds::serialization::{deserialize_from_cdr_with_rep_id, CDRSerializerAdapter};
use rustdds::{RepresentationIdentifier, SerializedPayload};
use serde::{de::DeserializeOwned, Serialize};

type Check = Box<dyn Fn(&[u8]) -> Result<(), String>>;

struct Case {
    ty: String,
    label: &'static str,
    json: serde_json::Value,
    rust: Vec<u8>,
    /// Decodes bytes (from Python) as this type and compares with the sample value.
    decode: Check,
}

/// The bytes RustDDS sends for `value`: encapsulation header + CDR body.
fn wire_bytes<T: Serialize>(value: &T) -> Vec<u8> {
    let body =
        <CDRSerializerAdapter<T, LittleEndian> as SerializerAdapter<T>>::to_bytes(value).expect("CDR serialization");
    let rep = <CDRSerializerAdapter<T, LittleEndian> as SerializerAdapter<T>>::output_encoding();
    assert_eq!(rep, RepresentationIdentifier::CDR_LE);
    Bytes::from(SerializedPayload::new_from_bytes(rep, body)).to_vec()
}

/// Decodes wire bytes as a ros2-client subscription would (CDRDeserializerAdapter).
fn from_wire<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, String> {
    let sp = SerializedPayload::from_bytes(&Bytes::copy_from_slice(bytes)).map_err(|e| format!("bad payload: {e}"))?;
    let (v, used) = deserialize_from_cdr_with_rep_id::<T>(&sp.value, sp.representation_identifier)
        .map_err(|e| format!("CDR decode failed: {e}"))?;
    if used != sp.value.len() {
        return Err(format!("decoded {used} of {} body bytes", sp.value.len()));
    }
    Ok(v)
}

fn case<T>(label: &'static str, value: T) -> Case
where
    T: RosMessage + Serialize + DeserializeOwned + PartialEq + Debug + 'static,
{
    let rust = wire_bytes(&value);
    // Rust self-check: ros2-client's decoder reads back what its encoder wrote.
    let back: T = from_wire(&rust).unwrap_or_else(|e| panic!("{}: {e}", T::ros_type_name()));
    assert_eq!(back, value, "{}: Rust round trip", T::ros_type_name());
    // `default` cases send `{}`: Python must build the same value from its own defaults.
    let json = if label == "default" { serde_json::json!({}) } else { serde_json::to_value(&value).unwrap() };
    Case {
        ty: T::ros_type_name(),
        label,
        json,
        rust,
        decode: Box::new(move |bytes| {
            let v: T = from_wire(bytes)?;
            if v == value {
                Ok(())
            } else {
                Err(format!("decoded {v:?}\n  expected {value:?}"))
            }
        }),
    }
}

fn defaults<T>() -> Case
where
    T: RosMessage + Serialize + DeserializeOwned + PartialEq + Debug + Default + 'static,
{
    case("default", T::default())
}

fn t(sec: i32, nanosec: u32) -> Time {
    Time { sec, nanosec }
}

fn header(sec: i32, nanosec: u32, frame: &str) -> Header {
    Header::new(t(sec, nanosec), frame)
}

fn marker(id: i32, ns: &str, npoints: usize) -> Marker {
    Marker {
        header: header(12, 34, "world"),
        ns: ns.into(),
        id,
        r#type: Marker::LINE_STRIP,
        action: Marker::ADD,
        pose: Pose { position: Point::new(1.5, -2.25, 0.125), orientation: Quaternion::from_yaw(0.3) },
        scale: Vector3::new(0.05, 0.0, -0.0),
        color: ColorRGBA::new(0.1, 0.2, 0.3, 1.0),
        lifetime: Duration { sec: 0, nanosec: 500_000_000 },
        frame_locked: true,
        points: (0..npoints).map(|i| Point::new(i as f64, -(i as f64) * 0.5, 1e-9)).collect(),
        colors: (0..npoints).map(|i| ColorRGBA::new(i as f32 * 0.25, 1.0, -0.5, 0.75)).collect(),
        texture_resource: "embedded://tex".into(),
        texture: CompressedImage {
            header: header(-3, 7, "cam"),
            format: "png".into(),
            data: vec![0x89, b'P', b'N', b'G', 0, 255, 7],
        },
        uv_coordinates: vec![UVCoordinate { u: 0.0, v: 1.0 }, UVCoordinate { u: 0.5, v: -0.125 }],
        text: "agent φ_3".into(),
        mesh_resource: "".into(),
        mesh_file: MeshFile { filename: "m.stl".into(), data: vec![1, 2, 3] },
        mesh_use_embedded_materials: true,
    }
}

/// A row-major 6x6 covariance with 36 distinct entries (so a transposed or shifted element shows).
fn covariance(scale: f64) -> [f64; 36] {
    std::array::from_fn(|i| if i % 7 == 0 { scale * (i as f64 + 1.0) } else { -scale * 1e-3 * (i as f64 + 1.0) })
}

fn transform(frame: &str, child: &str, x: f64, yaw: f64) -> TransformStamped {
    TransformStamped {
        header: header(1_700_000_123, 456_789, frame),
        child_frame_id: child.into(),
        transform: Transform { translation: Vector3::new(x, -0.5 * x, 0.0), rotation: Quaternion::from_yaw(yaw) },
    }
}

fn agent(id: u32, lead: bool) -> AgentState {
    AgentState {
        id,
        is_leader: lead,
        pose: Pose2D::new(id as f64 * 1.5, -(id as f64), 0.1 * id as f64),
        target: Pose2D::new(-0.0, 1e300, -std::f64::consts::PI),
        command: [0.5, -0.25, f64::MIN_POSITIVE],
        error: 1.0 / 3.0,
    }
}

fn cases() -> Vec<Case> {
    let twist = Twist { linear: Vector3::new(0.3, -0.4, 0.0), angular: Vector3::new(0.0, 0.0, -1.75) };
    vec![
        // builtin_interfaces
        case("sample", t(-7, 123_456_789)),
        defaults::<Time>(),
        case("sample", Duration { sec: 3, nanosec: 999_999_999 }),
        // std_msgs
        case("sample", header(1_700_000_000, 5, "map")),
        defaults::<Header>(),
        case("sample", ColorRGBA::new(0.25, -0.5, 1.0, 0.1)),
        case("sample", Float64 { data: -1.0 / 3.0 }),
        // geometry_msgs
        case("sample", Pose2D::new(-1.25, 3.5e-3, 3.25159)),
        case("sample", Vector3::new(1.0, -2.0, 1e-12)),
        case("sample", Point::new(-1e6, 0.0, 42.0)),
        case("sample", Quaternion { x: 0.1, y: -0.2, z: 0.3, w: -0.9 }),
        defaults::<Quaternion>(),
        case("sample", Pose { position: Point::new(1.0, 2.0, 3.0), orientation: Quaternion::from_yaw(-2.0) }),
        defaults::<Pose>(),
        case("sample", twist),
        // frame_id of 12 chars: 4 + 13 bytes, then padding before the f64s
        case("sample", TwistStamped { header: header(100, 999, "agent_3/base"), twist }),
        case(
            "sample",
            PoseWithCovariance {
                pose: Pose { position: Point::new(4.0, -1.5, 0.0), orientation: Quaternion::from_yaw(0.75) },
                covariance: covariance(0.01),
            },
        ),
        defaults::<PoseWithCovariance>(),
        case("sample", TwistWithCovariance { twist, covariance: covariance(-2.5) }),
        case("sample", Transform { translation: Vector3::new(0.1, 0.2, -0.3), rotation: Quaternion::from_yaw(1.0) }),
        defaults::<Transform>(),
        // child_frame_id of 6 chars: 4 + 7 bytes, then padding before the f64s
        case("sample", transform("world", "agent1", 2.5, -0.4)),
        // nav_msgs
        case(
            "sample",
            Odometry {
                header: header(42, 7, "agent_2/odom"),
                child_frame_id: "agent_2/base_link".into(),
                pose: PoseWithCovariance {
                    pose: Pose { position: Point::new(-3.0, 1.25, 0.0), orientation: Quaternion::from_yaw(2.5) },
                    covariance: covariance(0.05),
                },
                twist: TwistWithCovariance { twist, covariance: covariance(1e-4) },
            },
        ),
        defaults::<Odometry>(),
        // tf2_msgs
        case(
            "sample",
            TFMessage {
                transforms: vec![transform("world", "agent_1/base_link", 1.0, 0.5), transform("odom", "a", -2.0, 3.0)],
            },
        ),
        defaults::<TFMessage>(),
        // rosgraph_msgs
        case("sample", Clock { clock: t(2_000_000_000, 1) }),
        // sensor_msgs
        case("sample", CompressedImage { header: header(1, 2, "c"), format: "jpeg".into(), data: vec![9, 8, 7, 6, 5] }),
        // visualization_msgs
        case("sample", UVCoordinate { u: -0.75, v: 0.1 }),
        case("sample", MeshFile { filename: "mesh.dae".into(), data: vec![] }),
        case("sample", marker(7, "formation", 3)),
        defaults::<Marker>(),
        case(
            "sample",
            MarkerArray { markers: vec![marker(1, "agents", 2), marker(-2, "t", 0), marker(3, "edges", 1)] },
        ),
        defaults::<MarkerArray>(),
        // formation_msgs
        case(
            "sample",
            AgentPose {
                header: header(5, 250_000_000, "world"),
                agent_id: 3,
                step: (1 << 40) + 7,
                pose: Pose2D::new(2.0, -3.5, 0.25),
            },
        ),
        case("sample", agent(4, false)),
        case(
            "sample",
            FormationState {
                header: header(-1, 999_999_999, "world"),
                step: 12345,
                s: [1.0, 2.0, -1.0],
                tau: [5.0, -0.5, 0.125],
                agents: vec![agent(1, true), agent(2, true), agent(3, false)],
                max_error: 0.0625,
                missed_commands: u64::MAX,
            },
        ),
        defaults::<FormationState>(),
        case("sample", ManeuverGoal { s: [1.0, 2.0, 1.0], tau: [5.0, 0.0, 0.0], duration: 4.0 }),
        case(
            "sample",
            ManeuverState {
                header: header(17, 3, "w"),
                s: [1.5, 0.5, 1.0],
                tau: [-2.0, 3.0, std::f64::consts::FRAC_PI_4],
                s_dot: [0.01, -0.02, 0.0],
                tau_dot: [1e-3, -1e-3, -0.0],
            },
        ),
        case("sample", ManeuverWaypoint { t: 2.5, s: [1.0, 1.0, 1.0], tau: [0.0, -1.0, 0.5] }),
        case(
            "sample",
            Mission {
                interpolation: "natural_cubic".into(),
                waypoints: vec![
                    ManeuverWaypoint { t: 0.0, s: [1.0, 1.0, 1.0], tau: [0.0, 0.0, 0.0] },
                    ManeuverWaypoint { t: 4.0, s: [2.0, 0.5, 1.0], tau: [3.0, -1.0, 0.25] },
                    ManeuverWaypoint { t: 9.5, s: [-1.0, 1.0, 1.5], tau: [6.0, 2.0, -0.5] },
                ],
            },
        ),
        defaults::<Mission>(),
        case(
            "sample",
            Obstacle { name: "wall_north".into(), x: vec![-0.5, 0.5, 0.5, -0.5], y: vec![2.0, 2.0, 12.0, 12.0] },
        ),
        case(
            "sample",
            ObstacleArray {
                header: header(4, 5, "world"),
                obstacles: vec![
                    Obstacle { name: "a".into(), x: vec![0.0, 1.0, 0.0], y: vec![0.0, 0.0, 1.0] },
                    Obstacle { name: String::new(), x: vec![], y: vec![] },
                ],
                margin: 0.3,
            },
        ),
        defaults::<ObstacleArray>(),
        case(
            "sample",
            PlatformCommand {
                header: header(8, 100_000_000, "agent_3/base_link"),
                twist: Twist { linear: Vector3::new(0.4, 0.0, 0.0), angular: Vector3::new(0.0, 0.0, -0.6) },
                payload_rate: 0.35,
                platform: PlatformCommand::PLATFORM_DIFF_DRIVE_PAYLOAD,
                scale: 0.8125,
            },
        ),
        case(
            "sample",
            PlatformCommand {
                header: header(8, 100_000_000, "agent_1/base_link"),
                twist: Twist { linear: Vector3::new(0.2, -0.1, 0.0), angular: Vector3::new(0.0, 0.0, 0.05) },
                payload_rate: 0.0,
                platform: PlatformCommand::PLATFORM_OMNI,
                scale: 1.0,
            },
        ),
        defaults::<PlatformCommand>(),
        case(
            "sample",
            FormationDesign {
                header: header(15, 100_000_000, "planner"),
                decision: FormationDesign::DECISION_SWITCH,
                epoch: 1,
                apply_tick: 1510,
                design_fingerprint: 4_821_506_346_664_654_572,
                leaders: [6, 2],
                lost: vec![1, 5],
                lost_edges: vec![3, 4, 6, 8],
                theta: -0.25,
                theta_kept: false,
                members: vec![2, 3, 4],
                params: vec!["/**:\n  ros__parameters:\n    agent_id: 2\n".into(), String::new(), "é ∞".into()],
                notes: vec!["leader 1 lost: follower 6 (gps: true) promoted to leader".into()],
                reason: String::new(),
            },
        ),
        defaults::<FormationDesign>(),
        case(
            "sample",
            AgentStatus {
                header: header(15, 5, "agent_4"),
                agent_id: 4,
                epoch: 3,
                design_fingerprint: u64::MAX >> 1,
                state: AgentStatus::STATE_SAFE_STOP,
                stale_inputs: vec![5, 7],
                nominal_pose: vec![2.0, -2.5, std::f64::consts::FRAC_PI_8],
                late_commands: u64::MAX - 7,
            },
        ),
        defaults::<AgentStatus>(),
        case(
            "sample",
            PlannerStatus {
                header: header(9, 8, "planner"),
                status: PlannerStatus::STATUS_REJECTED,
                reason: "s_x out of range".into(),
                s_goal: [0.0, -2.0, 1.0],
                tau_goal: [1.0, 2.0, 3.0],
                t_end: -1.0,
            },
        ),
        case(
            "sample",
            RelativeState {
                header: header(3, 141_592_653, "agent_5"),
                observer_id: 5,
                target_id: 2,
                step: 987_654_321_012,
                pose: Pose2D::new(-0.5, 0.75, -3.0),
                twist,
            },
        ),
        case(
            "sample",
            RelativeStates {
                header: header(3, 141_592_653, "world"),
                observer_id: 5,
                states: vec![
                    RelativeState {
                        header: header(3, 141_592_653, "world"),
                        observer_id: 5,
                        target_id: 2,
                        step: 314,
                        pose: Pose2D::new(-0.5, 0.75, -3.0),
                        twist,
                    },
                    RelativeState {
                        header: header(3, 141_592_653, "world"),
                        observer_id: 5,
                        target_id: 4,
                        step: 314,
                        pose: Pose2D::new(1.5, -0.25, 3.0),
                        twist: Twist::default(),
                    },
                ],
            },
        ),
        defaults::<RelativeStates>(),
        case(
            "sample",
            SweepMessage {
                header: header(3, 141_592_653, "agent_4"),
                sender_id: 4,
                step: 77,
                kind: SweepMessage::KIND_VELOCITY,
                value: [0.1, -0.2, 0.3],
                design_fingerprint: 0x8f3a_11c2_dead_beef,
            },
        ),
    ]
}

fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn first_diff(a: &[u8], b: &[u8]) -> usize {
    a.iter().zip(b).position(|(x, y)| x != y).unwrap_or(a.len().min(b.len()))
}

#[test]
fn every_type_has_a_case() {
    let mut have: Vec<String> = cases().iter().map(|c| c.ty.clone()).collect();
    have.sort();
    have.dedup();
    let mut all: Vec<String> = ALL_MESSAGE_TYPES.iter().map(|(p, n)| format!("{p}/msg/{n}")).collect();
    all.sort();
    assert_eq!(have, all, "add a case for every generated type");
}

#[test]
fn encapsulation_header_is_cdr_le() {
    let b = wire_bytes(&Time { sec: -1, nanosec: 2 });
    assert_eq!(b, [0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff, 2, 0, 0, 0]);
}

#[test]
fn cdr_matches_cyclonedds_python() {
    if std::env::var("FORMATION_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("FORMATION_SKIP_PYTHON=1: Python half of the CDR test skipped");
        return;
    }
    let root = repo_root();
    let python = root.join(".venv/bin/python");
    if !python.exists() {
        panic!(
            "no Python venv at {}: create it with `tools/setup_python.sh` (in {}), \
             or set FORMATION_SKIP_PYTHON=1 to skip this test",
            python.display(),
            root.display()
        );
    }
    let cases = cases();
    let input = serde_json::json!({
        "cases": cases.iter().map(|c| serde_json::json!({
            "type": c.ty, "label": c.label, "value": c.json, "rust_hex": hex(&c.rust),
        })).collect::<Vec<_>>()
    });
    let dir = tempdir();
    let path = dir.join("cases.json");
    std::fs::write(&path, serde_json::to_vec_pretty(&input).unwrap()).unwrap();
    let out = Command::new(&python).arg(root.join("tests/python/cdr_dump.py")).arg(&path).output().expect("run python");
    let _ = std::fs::remove_dir_all(&dir);
    assert!(out.status.success(), "cdr_dump.py failed ({}):\n{}", out.status, String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON report");

    let mut py_types: Vec<String> =
        report["types"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
    py_types.sort();
    let mut all: Vec<String> = ALL_MESSAGE_TYPES.iter().map(|(p, n)| format!("{p}/msg/{n}")).collect();
    all.sort();
    let mut failures = Vec::new();
    if py_types != all {
        failures.push(format!("formation_idl.py defines {py_types:?}\n  Rust has {all:?}"));
    }

    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), cases.len());
    for (c, r) in cases.iter().zip(results) {
        let name = format!("{} ({})", c.ty, c.label);
        if let Some(e) = r["error"].as_str() {
            failures.push(format!("{name}: Python error:\n{e}"));
            continue;
        }
        let py = unhex(r["python_hex"].as_str().unwrap());
        if py == c.rust {
            println!("ok   {name}: {} bytes identical", py.len());
        } else {
            let at = first_diff(&py, &c.rust);
            failures.push(format!(
                "{name}: bytes differ at offset {at} (Rust {} bytes, Python {} bytes)\n  rust   {}\n  python {}",
                c.rust.len(),
                py.len(),
                hex(&c.rust),
                hex(&py)
            ));
        }
        if r["python_reencodes_rust"] != serde_json::Value::Bool(true) {
            failures.push(format!("{name}: Python did not decode and re-encode the Rust bytes identically"));
        }
        if let Err(e) = (c.decode)(&py) {
            failures.push(format!("{name}: Rust decoding the Python bytes: {e}"));
        }
    }
    assert!(failures.is_empty(), "{} CDR interop failure(s):\n{}", failures.len(), failures.join("\n"));
    println!("{} cases over {} types: Rust and Cyclone DDS bytes identical", cases.len(), all.len());
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len()).step_by(2).map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap()).collect()
}

fn tempdir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("formation_cdr_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}
