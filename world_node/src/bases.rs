//! The world's side of the robot bases (issue 18; docs/DESIGN.md, "Platforms"), without DDS: the
//! wire check of a base's `/agent_<k>/platform_cmd`, and the messages of its `/agent_<k>/odom`
//! and of `/tf`.
//!
//! Frames (REP-105): `odom` is world-aligned with the world's origin (the simulated odometry
//! does not drift), `agent_<k>/base_link` is base k (x forward, y left, REP-103), and
//! `agent_<k>/payload` its steerable payload. `/tf` carries `world` → `agent_<k>/base_link` (the
//! base's pose) and `agent_<k>/base_link` → `agent_<k>/payload` (diff drive: translation (d, 0, 0),
//! yaw φ − ψ; otherwise the identity) for every agent. No `world` → `odom` transform is published
//! (each `base_link` has `world` as its one parent; `odom` coincides with `world`).
//!
//! Odometry covariance, honestly: the simulated odometry is the exact state, so x, y and yaw get
//! the tiny variance [`EXACT_VARIANCE`] (not 0, which tools read as "unknown"), and z, roll,
//! pitch — which a planar base does not measure — the large [`UNMEASURED_VARIANCE`]; the twist,
//! the command the base holds and executes exactly, the same.

use formation_core::config::AgentId;
use formation_core::platform::{BaseCommand, PlatformKind};
use formation_msgs::builtin_interfaces::Time;
use formation_msgs::geometry_msgs::{
    Point, Pose, PoseWithCovariance, Quaternion, Transform, TransformStamped, Twist, TwistWithCovariance,
    Vector3 as Vector3Msg,
};
use formation_msgs::msg::PlatformCommand;
use formation_msgs::nav_msgs::Odometry;
use formation_msgs::std_msgs::Header;
use formation_msgs::tf2_msgs::TFMessage;
use formation_node::reader::Verdict;
use formation_node::wire::WireError;

use crate::core::Event;
use crate::BaseOut;

/// The odometry frame (REP-105): world-aligned, its origin the world's.
pub const ODOM_FRAME: &str = "odom";
/// The fixed frame of `/tf` (the frame of every world message).
pub const WORLD_FRAME: &str = formation_node::convert::WORLD_FRAME;
/// The variance (m², rad²) of what the simulated odometry gives exactly: x, y, yaw (and vx, vy, ω_z).
pub const EXACT_VARIANCE: f64 = 1e-9;
/// The variance of what a planar base does not measure: z, roll, pitch (and their rates).
pub const UNMEASURED_VARIANCE: f64 = 1e6;
/// Depth of the `/tf` publisher's history (tf2's `DynamicBroadcasterQoS` is keep-last 100).
pub const TF_DEPTH: usize = 100;

/// `agent_<k>/base_link`.
pub fn base_frame(id: AgentId) -> String {
    format!("agent_{id}/base_link")
}

/// `agent_<k>/payload`.
pub fn payload_frame(id: AgentId) -> String {
    format!("agent_{id}/payload")
}

/// The `PlatformCommand.platform` code of a kind.
pub fn platform_code(kind: PlatformKind) -> u8 {
    match kind {
        PlatformKind::SingleIntegrator => PlatformCommand::PLATFORM_SINGLE_INTEGRATOR,
        PlatformKind::Omni => PlatformCommand::PLATFORM_OMNI,
        PlatformKind::DiffDrivePayload => PlatformCommand::PLATFORM_DIFF_DRIVE_PAYLOAD,
    }
}

/// The kind of a `PlatformCommand.platform` code (None: no such code).
pub fn kind_of_code(code: u8) -> Option<PlatformKind> {
    PlatformKind::ALL.into_iter().find(|&k| platform_code(k) == code)
}

fn code_name(code: u8) -> String {
    kind_of_code(code).map_or_else(|| "no such platform".to_string(), |k| k.to_string())
}

/// A `platform_cmd` the world rejects, naming the agent, the field and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlatformCommandError {
    #[error("agent {agent}: header.frame_id = `{got}`, expected `agent_{agent}/base_link`")]
    WrongFrame { agent: AgentId, got: String },
    #[error(
        "agent {agent}: platform = {code} ({}), expected {} ({want}: agent {agent}'s configured platform)",
        code_name(*code),
        platform_code(*want)
    )]
    WrongPlatform { agent: AgentId, code: u8, want: PlatformKind },
    #[error("agent {agent}: {field} = {value} is not finite")]
    NonFinite { agent: AgentId, field: &'static str, value: f64 },
    #[error("agent {agent}: scale = {value}: the saturation factor must be in (0, 1]")]
    BadScale { agent: AgentId, value: f64 },
    #[error("agent {agent}: {source}")]
    Stamp { agent: AgentId, source: WireError },
}

impl PlatformCommandError {
    /// The agent whose topic the message came on.
    pub fn agent(&self) -> AgentId {
        match self {
            PlatformCommandError::WrongFrame { agent, .. }
            | PlatformCommandError::WrongPlatform { agent, .. }
            | PlatformCommandError::NonFinite { agent, .. }
            | PlatformCommandError::BadScale { agent, .. }
            | PlatformCommandError::Stamp { agent, .. } => *agent,
        }
    }
}

/// A checked `platform_cmd` of agent `id`, configured as `kind`: what it applies from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckedCommand {
    pub stamp: f64,
    pub command: BaseCommand,
    pub scale: f64,
}

/// The wire check of `/agent_<id>/platform_cmd` for an agent whose platform is `kind`:
/// header.frame_id `agent_<id>/base_link`, `platform` the code of `kind`, every number finite
/// (the twist's six, `payload_rate`, `scale`), `scale` in (0, 1], a valid stamp. The twist's
/// linear.z, angular.x, angular.y are ignored (a planar base), and so is linear.y of a diff drive
/// (a unicycle cannot move sideways: `formation_core::platform::integrate`).
pub fn check_platform_command(
    id: AgentId,
    kind: PlatformKind,
    m: &PlatformCommand,
) -> Result<CheckedCommand, PlatformCommandError> {
    if m.header.frame_id != base_frame(id) {
        return Err(PlatformCommandError::WrongFrame { agent: id, got: m.header.frame_id.clone() });
    }
    if m.platform != platform_code(kind) {
        return Err(PlatformCommandError::WrongPlatform { agent: id, code: m.platform, want: kind });
    }
    let (l, a) = (&m.twist.linear, &m.twist.angular);
    for (field, value) in [
        ("twist.linear.x", l.x),
        ("twist.linear.y", l.y),
        ("twist.linear.z", l.z),
        ("twist.angular.x", a.x),
        ("twist.angular.y", a.y),
        ("twist.angular.z", a.z),
        ("payload_rate", m.payload_rate),
        ("scale", m.scale),
    ] {
        if !value.is_finite() {
            return Err(PlatformCommandError::NonFinite { agent: id, field, value });
        }
    }
    if !(m.scale > 0.0 && m.scale <= 1.0) {
        return Err(PlatformCommandError::BadScale { agent: id, value: m.scale });
    }
    let stamp = formation_node::wire::stamp("header.stamp", m.header.stamp.to_secs_f64(), None)
        .map_err(|source| PlatformCommandError::Stamp { agent: id, source })?;
    let linear_y = if kind == PlatformKind::DiffDrivePayload { 0.0 } else { l.y };
    let command = BaseCommand { linear_x: l.x, linear_y, angular_z: a.z, payload_rate: m.payload_rate };
    Ok(CheckedCommand { stamp, command, scale: m.scale })
}

/// A `platform_cmd` of agent `id` (platform `kind`), checked, as the core's event.
pub fn platform_command_event(id: AgentId, kind: PlatformKind, m: &PlatformCommand) -> Verdict<Event> {
    match check_platform_command(id, kind, m) {
        Ok(c) => Verdict::Forward(Event::Platform {
            id,
            stamp: c.stamp,
            command: c.command,
            scale: c.scale,
            received: std::time::Instant::now(),
        }),
        Err(e) => Verdict::Reject(e.to_string()),
    }
}

/// The covariance (row-major 6×6 over x, y, z, roll, pitch, yaw) of the simulated odometry.
pub fn odometry_covariance() -> [f64; 36] {
    let mut c = [0.0; 36];
    for (i, v) in
        [EXACT_VARIANCE, EXACT_VARIANCE, UNMEASURED_VARIANCE, UNMEASURED_VARIANCE, UNMEASURED_VARIANCE, EXACT_VARIANCE]
            .into_iter()
            .enumerate()
    {
        c[i * 6 + i] = v;
    }
    c
}

/// The body twist a base holds (REP-103; a diff drive's linear.y is 0).
fn body_twist(b: &BaseOut) -> Twist {
    let c = &b.command;
    let vy = if b.platform.kind == PlatformKind::DiffDrivePayload { 0.0 } else { c.linear_y };
    Twist { linear: Vector3Msg::new(c.linear_x, vy, 0.0), angular: Vector3Msg::new(0.0, 0.0, c.angular_z) }
}

/// `/agent_<k>/odom` at `t`: header.frame_id `odom`, child_frame_id `agent_<k>/base_link`, the
/// base's position (a diff drive's axle centre) and heading ψ, the held command's body twist,
/// the covariances of [`odometry_covariance`].
pub fn odometry(t: f64, b: &BaseOut) -> Odometry {
    let x = &b.state;
    Odometry {
        header: Header::new(Time::from_secs_f64(t), ODOM_FRAME),
        child_frame_id: base_frame(b.agent),
        pose: PoseWithCovariance {
            pose: Pose { position: Point::new(x.x, x.y, 0.0), orientation: Quaternion::from_yaw(x.psi) },
            covariance: odometry_covariance(),
        },
        twist: TwistWithCovariance { twist: body_twist(b), covariance: odometry_covariance() },
    }
}

/// `/tf` at `t`: for every agent `world` → `agent_<k>/base_link` and `agent_<k>/base_link` →
/// `agent_<k>/payload` (module documentation).
pub fn tf_message(t: f64, bases: &[BaseOut]) -> TFMessage {
    let stamp = Time::from_secs_f64(t);
    let mut transforms = Vec::with_capacity(2 * bases.len());
    for b in bases {
        let x = &b.state;
        transforms.push(TransformStamped {
            header: Header::new(stamp, WORLD_FRAME),
            child_frame_id: base_frame(b.agent),
            transform: Transform { translation: Vector3Msg::new(x.x, x.y, 0.0), rotation: Quaternion::from_yaw(x.psi) },
        });
        let (offset, yaw) = match b.platform.kind {
            PlatformKind::DiffDrivePayload => (b.platform.offset, x.phi - x.psi),
            PlatformKind::SingleIntegrator | PlatformKind::Omni => (0.0, 0.0),
        };
        transforms.push(TransformStamped {
            header: Header::new(stamp, base_frame(b.agent)),
            child_frame_id: payload_frame(b.agent),
            transform: Transform {
                translation: Vector3Msg::new(offset, 0.0, 0.0),
                rotation: Quaternion::from_yaw(yaw),
            },
        });
    }
    TFMessage { transforms }
}

/// The `/tf` publisher's QoS, as tf2's broadcaster: reliable, volatile, keep-last [`TF_DEPTH`].
pub fn tf_qos() -> ros2_client::qos::QosProfile {
    use ros2_client::qos::{Durability, History, Liveliness, QosProfile, Reliability, WhenFull};
    QosProfile::subscription_default()
        .reliability(Reliability::Reliable { when_full: WhenFull::Wait(formation_node::qos::RELIABLE_MAX_BLOCKING) })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: TF_DEPTH })
        .deadline(None)
        .lifespan(None)
        .liveliness(Liveliness::Automatic)
        .liveliness_lease(None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_core::platform::{Platform, PlatformState};

    fn msg(id: AgentId, kind: PlatformKind) -> PlatformCommand {
        PlatformCommand {
            header: Header::new(Time::from_secs_f64(1.25), base_frame(id)),
            twist: Twist { linear: Vector3Msg::new(0.4, 0.0, 0.0), angular: Vector3Msg::new(0.0, 0.0, -0.3) },
            payload_rate: 0.2,
            platform: platform_code(kind),
            scale: 0.5,
        }
    }

    #[test]
    fn a_good_command_passes() {
        let dd = PlatformKind::DiffDrivePayload;
        let c = check_platform_command(3, dd, &msg(3, dd)).unwrap();
        assert_eq!(c.stamp, 1.25);
        assert_eq!(c.command, BaseCommand { linear_x: 0.4, linear_y: 0.0, angular_z: -0.3, payload_rate: 0.2 });
        assert_eq!(c.scale, 0.5);
        assert!(matches!(platform_command_event(3, dd, &msg(3, dd)), Verdict::Forward(Event::Platform { id: 3, .. })));
    }

    #[test]
    fn the_wire_check_names_agent_field_and_value() {
        let dd = PlatformKind::DiffDrivePayload;
        let e = check_platform_command(3, dd, &msg(3, PlatformKind::Omni)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "agent 3: platform = 1 (omni), expected 2 (diff_drive_payload: agent 3's configured platform)"
        );
        let mut m = msg(3, dd);
        m.platform = 7;
        assert!(check_platform_command(3, dd, &m).unwrap_err().to_string().contains("platform = 7 (no such platform)"));
        let mut m = msg(3, dd);
        m.twist.angular.z = f64::NAN;
        let e = check_platform_command(3, dd, &m).unwrap_err();
        assert_eq!(e.to_string(), "agent 3: twist.angular.z = NaN is not finite");
        assert_eq!(e.agent(), 3);
        let mut m = msg(3, dd);
        m.payload_rate = f64::INFINITY;
        assert_eq!(
            check_platform_command(3, dd, &m).unwrap_err().to_string(),
            "agent 3: payload_rate = inf is not finite"
        );
        let e = check_platform_command(4, dd, &msg(3, dd)).unwrap_err();
        assert_eq!(e.to_string(), "agent 4: header.frame_id = `agent_3/base_link`, expected `agent_4/base_link`");
        for bad in [0.0, 1.5, -0.1] {
            let mut m = msg(3, dd);
            m.scale = bad;
            let e = check_platform_command(3, dd, &m).unwrap_err().to_string();
            assert!(e.starts_with(&format!("agent 3: scale = {bad}:")), "{e}");
        }
        let mut m = msg(3, dd);
        m.header.stamp = Time { sec: -1, nanosec: 0 };
        let e = check_platform_command(3, dd, &m).unwrap_err().to_string();
        assert!(e.starts_with("agent 3: header.stamp -1"), "{e}");
        // rejected, never a panic
        assert!(
            matches!(platform_command_event(3, dd, &msg(3, PlatformKind::Omni)), Verdict::Reject(w) if w.contains("platform = 1"))
        );
    }

    #[test]
    fn a_diff_drive_cannot_be_commanded_sideways() {
        let dd = PlatformKind::DiffDrivePayload;
        let mut m = msg(3, dd);
        m.twist.linear.y = 0.7;
        assert_eq!(check_platform_command(3, dd, &m).unwrap().command.linear_y, 0.0);
        let omni = PlatformKind::Omni;
        let mut m = msg(3, omni);
        m.twist.linear.y = 0.7;
        assert_eq!(check_platform_command(3, omni, &m).unwrap().command.linear_y, 0.7);
    }

    #[test]
    fn odometry_and_tf_of_a_diff_drive() {
        let p = Platform { offset: 0.3, ..Platform::of_kind(PlatformKind::DiffDrivePayload) };
        let b = BaseOut {
            agent: 5,
            platform: p,
            state: PlatformState { x: 1.0, y: -2.0, psi: 0.6, phi: 1.0 },
            command: BaseCommand { linear_x: 0.5, linear_y: 0.0, angular_z: 0.2, payload_rate: -0.1 },
        };
        let o = odometry(2.5, &b);
        assert_eq!((o.header.frame_id.as_str(), o.child_frame_id.as_str()), ("odom", "agent_5/base_link"));
        assert_eq!(o.header.stamp, Time { sec: 2, nanosec: 500_000_000 });
        let q = o.pose.pose.orientation;
        assert!(((2.0 * q.w * q.z).atan2(1.0 - 2.0 * q.z * q.z) - 0.6).abs() < 1e-12);
        assert_eq!((o.pose.pose.position.x, o.pose.pose.position.y), (1.0, -2.0));
        assert_eq!((o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.angular.z), (0.5, 0.0, 0.2));
        let cov = o.pose.covariance;
        assert_eq!((cov[0], cov[7], cov[14], cov[21], cov[28], cov[35]), (1e-9, 1e-9, 1e6, 1e6, 1e6, 1e-9));
        assert_eq!(cov.iter().filter(|&&v| v != 0.0).count(), 6, "diagonal");
        let tf = tf_message(2.5, &[b]);
        assert_eq!(tf.transforms.len(), 2);
        let (base, payload) = (&tf.transforms[0], &tf.transforms[1]);
        assert_eq!((base.header.frame_id.as_str(), base.child_frame_id.as_str()), ("world", "agent_5/base_link"));
        assert_eq!(
            (payload.header.frame_id.as_str(), payload.child_frame_id.as_str()),
            ("agent_5/base_link", "agent_5/payload")
        );
        assert_eq!(payload.transform.translation.x, 0.3);
        let q = payload.transform.rotation;
        assert!(((2.0 * q.w * q.z).atan2(1.0 - 2.0 * q.z * q.z) - 0.4).abs() < 1e-12, "payload yaw φ − ψ");
        // an omni base: the payload frame is the base frame
        let omni = BaseOut { platform: Platform::of_kind(PlatformKind::Omni), ..b };
        let tf = tf_message(0.0, &[omni]);
        assert_eq!(
            tf.transforms[1].transform,
            Transform { translation: Vector3Msg::new(0.0, 0.0, 0.0), rotation: Quaternion::from_yaw(0.0) }
        );
    }

    #[test]
    fn codes_round_trip() {
        for k in PlatformKind::ALL {
            assert_eq!(kind_of_code(platform_code(k)), Some(k));
        }
        assert_eq!(kind_of_code(9), None);
    }
}
