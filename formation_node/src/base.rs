//! The robot base behind an agent (issue 18; docs/DESIGN.md, "Platforms"; README, "Driving real
//! bases"): what an agent or leader node sends to its base, and when.
//!
//! [`BaseDriver`] is a pure state machine (no DDS, no clock): in, the law's world-frame commands
//! u = (u_x, u_y, ω) with the stamp they apply from ([`BaseDriver::on_command`]) and the base's
//! heading ψ from its odometry ([`BaseDriver::on_odom`], checked by [`odom_fix`]); out,
//! [`BaseOutput`]s: the platform's command (`formation_core::platform::to_command`, then
//! `saturate`) — REP-103 body frame for `omni` and `diff_drive_payload`, u itself for the
//! paper's single integrator.
//!
//! Which heading converts a command stamped t:
//! * the odometry stamped t, when it has arrived (lockstep: the world publishes tick k's
//!   odometry with its sensors, so the conversion is the reference's exactly);
//! * with `wait_for_stamp` (reactive timing) the command waits for it; it is converted without
//!   it only once odometry newer than t has arrived;
//! * otherwise (pipelined and predictive timing compute a command a tick or two before its
//!   stamp) the newest odometry before t, carried forward to t with the yaw rates this driver
//!   itself sent since (`ψ(t) = ψ(t_o) + Σ ω_z,i Δt_i`: what a base that executes its commands
//!   turns by);
//! * never odometry older than `stale_after` seconds before t: then the output is a **zero**
//!   command marked [`Stale`] (fail safe; the node says so). A command waiting for odometry that
//!   never comes produces nothing, and the node's watchdog stops the base.

use std::collections::VecDeque;

use formation_core::platform::{saturate, to_command, BaseCommand, Platform, PlatformKind};
use formation_msgs::nav_msgs::Odometry;
use nalgebra::Vector3;
use thiserror::Error;

use crate::stamped::insert_by_stamp;

/// Stamps closer than this are the same tick (s).
const EPS: f64 = 1e-6;
/// How many odometry fixes, sent yaw rates and waiting commands are kept.
const KEEP: usize = 32;

/// The base's heading at a stamp, from its odometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomFix {
    pub stamp: f64,
    /// ψ (rad), world-aligned (the odometry frame's axes are the formation's common frame).
    pub psi: f64,
}

/// Why a command went out as zero.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stale {
    /// No odometry at or before the command's stamp.
    NoOdometry,
    /// The newest odometry before the stamp is `age` seconds older than it.
    TooOld { age: f64 },
}

impl std::fmt::Display for Stale {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stale::NoOdometry => write!(f, "no odometry at or before the command's stamp"),
            Stale::TooOld { age } => write!(f, "the newest odometry is {age:.3} s older than the command's stamp"),
        }
    }
}

/// What the base receives from `stamp` on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseOutput {
    pub stamp: f64,
    pub command: BaseCommand,
    /// The saturation factor c ∈ (0, 1] (1: within every limit).
    pub scale: f64,
    pub saturated: bool,
    /// The heading the command was converted at (None: the single integrator needs none).
    pub psi: Option<f64>,
    /// Some: no fresh odometry, the command is zero.
    pub stale: Option<Stale>,
}

/// What the driver did, for the node's closing line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BaseCounters {
    pub commands: u64,
    pub odometry: u64,
    /// converted at the odometry of their own stamp
    pub exact: u64,
    /// converted at a heading carried forward from older odometry
    pub predicted: u64,
    /// zero commands for want of fresh odometry
    pub stale: u64,
    pub saturated: u64,
    /// commands that waited for odometry and were pushed out by newer ones
    pub dropped: u64,
}

impl BaseOutput {
    /// A zero command from `stamp` (a safe stop).
    pub fn zero(stamp: f64) -> Self {
        BaseOutput { stamp, command: BaseCommand::default(), scale: 1.0, saturated: false, psi: None, stale: None }
    }
}

enum Heading {
    Exact(f64),
    Predicted(f64),
    Wait,
    Stale(Stale),
}

/// The base of one agent (module documentation).
#[derive(Debug, Clone)]
pub struct BaseDriver {
    platform: Platform,
    wait_for_stamp: bool,
    stale_after: f64,
    /// ordered by stamp
    odom: VecDeque<OdomFix>,
    /// (stamp, angular_z) of every command output, ordered by stamp
    sent: VecDeque<(f64, f64)>,
    /// commands waiting for odometry, ordered by stamp
    pending: VecDeque<(f64, Vector3<f64>)>,
    pub counters: BaseCounters,
}

impl BaseDriver {
    /// `wait_for_stamp`: a command waits for the odometry of its own stamp (reactive timing);
    /// `stale_after` (s, > 0): the oldest odometry a command may be converted at.
    pub fn new(platform: Platform, wait_for_stamp: bool, stale_after: f64) -> Self {
        BaseDriver {
            platform,
            wait_for_stamp,
            stale_after,
            odom: VecDeque::new(),
            sent: VecDeque::new(),
            pending: VecDeque::new(),
            counters: BaseCounters::default(),
        }
    }

    pub fn platform(&self) -> &Platform {
        &self.platform
    }

    /// Whether the base's odometry is needed (every kind but the single integrator).
    pub fn needs_odometry(&self) -> bool {
        self.platform.kind != PlatformKind::SingleIntegrator
    }

    /// Commands waiting for odometry.
    pub fn waiting(&self) -> usize {
        self.pending.len()
    }

    /// Forget everything about the past (the world restarted: a new session).
    pub fn reset(&mut self) {
        self.odom.clear();
        self.sent.clear();
        self.pending.clear();
    }

    /// The law's command `u` (world frame) that applies from `stamp`: what goes to the base now
    /// (nothing while it waits for odometry).
    pub fn on_command(&mut self, stamp: f64, u: Vector3<f64>) -> Vec<BaseOutput> {
        self.counters.commands += 1;
        if !self.needs_odometry() {
            return vec![self.output(stamp, &u, None, None)];
        }
        insert_by_stamp(&mut self.pending, (stamp, u), |c| c.0);
        while self.pending.len() > KEEP {
            self.pending.pop_front();
            self.counters.dropped += 1;
        }
        self.release()
    }

    /// A checked odometry fix ([`odom_fix`]): the commands it lets go.
    pub fn on_odom(&mut self, fix: OdomFix) -> Vec<BaseOutput> {
        self.counters.odometry += 1;
        insert_by_stamp(&mut self.odom, fix, |o| o.stamp);
        while self.odom.len() > KEEP {
            self.odom.pop_front();
        }
        self.release()
    }

    fn release(&mut self) -> Vec<BaseOutput> {
        let mut out = vec![];
        while let Some(&(stamp, u)) = self.pending.front() {
            let o = match self.heading_at(stamp) {
                Heading::Wait => break,
                Heading::Exact(psi) => {
                    self.counters.exact += 1;
                    self.output(stamp, &u, Some(psi), None)
                }
                Heading::Predicted(psi) => {
                    self.counters.predicted += 1;
                    self.output(stamp, &u, Some(psi), None)
                }
                Heading::Stale(why) => {
                    self.counters.stale += 1;
                    self.output(stamp, &Vector3::zeros(), None, Some(why))
                }
            };
            self.pending.pop_front();
            out.push(o);
        }
        out
    }

    fn heading_at(&self, stamp: f64) -> Heading {
        let newer = self.odom.back().is_some_and(|o| o.stamp > stamp + EPS);
        let Some(o) = self.odom.iter().rev().find(|o| o.stamp <= stamp + EPS) else {
            return if self.wait_for_stamp && !newer { Heading::Wait } else { Heading::Stale(Stale::NoOdometry) };
        };
        if (o.stamp - stamp).abs() < EPS {
            return Heading::Exact(o.psi);
        }
        if self.wait_for_stamp && !newer {
            return Heading::Wait;
        }
        let age = stamp - o.stamp;
        if age > self.stale_after {
            return Heading::Stale(Stale::TooOld { age });
        }
        Heading::Predicted(o.psi + self.turned(o.stamp, stamp))
    }

    /// ∫ ω_z dt over [from, to) under the commands sent (each holds from its stamp to the next).
    fn turned(&self, from: f64, to: f64) -> f64 {
        let mut total = 0.0;
        for (i, &(s, w)) in self.sent.iter().enumerate() {
            let end = self.sent.get(i + 1).map_or(f64::INFINITY, |n| n.0);
            let (a, b) = (s.max(from), end.min(to));
            if b > a {
                total += w * (b - a);
            }
        }
        total
    }

    fn output(&mut self, stamp: f64, u: &Vector3<f64>, psi: Option<f64>, stale: Option<Stale>) -> BaseOutput {
        let sat = saturate(&self.platform, &to_command(&self.platform, psi.unwrap_or(0.0), u));
        if sat.saturated {
            self.counters.saturated += 1;
        }
        if self.needs_odometry() {
            insert_by_stamp(&mut self.sent, (stamp, sat.command.angular_z), |c| c.0);
            while self.sent.len() > KEEP {
                self.sent.pop_front();
            }
        }
        BaseOutput { stamp, command: sat.command, scale: sat.scale, saturated: sat.saturated, psi, stale }
    }
}

/// An odometry message that cannot be used, naming the field and the value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OdomError {
    #[error("odometry: {field} = `{got}`, expected `{want}`")]
    WrongFrame { field: &'static str, got: String, want: String },
    #[error("odometry: {field} = {value} is not finite")]
    NonFinite { field: &'static str, value: f64 },
    #[error("odometry: pose.pose.orientation has norm {norm} (a rotation has norm 1)")]
    NotARotation { norm: f64 },
}

/// The heading fix of an odometry message: its header.frame_id must be `frame` (the world-aligned
/// odometry frame, REP-105 `odom`), its child_frame_id `child` (the base, `agent_<k>/base_link`),
/// every pose value finite and the orientation a unit quaternion (within 1e-3). ψ is the yaw of
/// the orientation (about z; a planar base).
pub fn odom_fix(m: &Odometry, frame: &str, child: &str) -> Result<OdomFix, OdomError> {
    if m.header.frame_id != frame {
        return Err(OdomError::WrongFrame {
            field: "header.frame_id",
            got: m.header.frame_id.clone(),
            want: frame.into(),
        });
    }
    if m.child_frame_id != child {
        return Err(OdomError::WrongFrame {
            field: "child_frame_id",
            got: m.child_frame_id.clone(),
            want: child.into(),
        });
    }
    let p = &m.pose.pose;
    let q = &p.orientation;
    for (field, value) in [
        ("pose.pose.position.x", p.position.x),
        ("pose.pose.position.y", p.position.y),
        ("pose.pose.orientation.x", q.x),
        ("pose.pose.orientation.y", q.y),
        ("pose.pose.orientation.z", q.z),
        ("pose.pose.orientation.w", q.w),
    ] {
        if !value.is_finite() {
            return Err(OdomError::NonFinite { field, value });
        }
    }
    let norm = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if (norm - 1.0).abs() > 1e-3 {
        return Err(OdomError::NotARotation { norm });
    }
    let psi = (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
    Ok(OdomFix { stamp: m.header.stamp.to_secs_f64(), psi })
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_core::platform::{from_command, integrate, PlatformState};
    use formation_msgs::geometry_msgs::Quaternion;

    fn dd() -> Platform {
        Platform::of_kind(PlatformKind::DiffDrivePayload)
    }

    #[test]
    fn single_integrator_passes_u_through_without_odometry() {
        let mut b = BaseDriver::new(Platform::default(), true, 0.1);
        let u = Vector3::new(0.3, -0.2, 0.1);
        let out = b.on_command(1.0, u);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].command, BaseCommand { linear_x: 0.3, linear_y: -0.2, angular_z: 0.1, payload_rate: 0.0 });
        assert!(!b.needs_odometry());
    }

    #[test]
    fn reactive_waits_for_the_odometry_of_its_stamp_and_converts_exactly() {
        let mut b = BaseDriver::new(dd(), true, 0.1);
        let u = Vector3::new(0.5, 0.2, -0.3);
        b.on_odom(OdomFix { stamp: 0.99, psi: 0.0 });
        assert!(b.on_command(1.0, u).is_empty(), "waits for the odometry stamped 1.0");
        let out = b.on_odom(OdomFix { stamp: 1.0, psi: 0.7 });
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].psi, Some(0.7));
        // the base command realises u at that heading (the inverse map, an independent computation)
        let g_dot = from_command(&dd(), 0.7, &out[0].command);
        assert!((g_dot - u).norm() < 1e-12, "{g_dot} vs {u}");
        assert_eq!(b.counters.exact, 1);
    }

    #[test]
    fn a_command_ahead_is_converted_at_the_heading_its_own_commands_turn_the_base_to() {
        // pipelined: the command for t = 0.02 is computed with odometry of t = 0; the base turns
        // under the command of [0, 0.01) and of [0.01, 0.02) — the exact unicycle integration agrees
        let p = dd();
        let mut b = BaseDriver::new(p, false, 0.1);
        let mut x = PlatformState { x: 0.0, y: 0.0, psi: 0.4, phi: 0.0 };
        b.on_odom(OdomFix { stamp: 0.0, psi: x.psi });
        let c0 = b.on_command(0.0, Vector3::new(0.1, 0.3, 0.0))[0];
        let c1 = b.on_command(0.01, Vector3::new(-0.2, 0.4, 0.1))[0];
        assert_eq!(b.counters.predicted, 1);
        x = integrate(&p, &x, &c0.command, 0.01);
        x = integrate(&p, &x, &c1.command, 0.01);
        let c2 = b.on_command(0.02, Vector3::new(0.3, 0.1, 0.0))[0];
        assert!((c2.psi.unwrap() - x.psi).abs() < 1e-12, "{:?} vs {}", c2.psi, x.psi);
    }

    #[test]
    fn stale_odometry_gives_a_zero_command_and_says_why() {
        let mut b = BaseDriver::new(dd(), false, 0.05);
        let none = b.on_command(1.0, Vector3::new(1.0, 0.0, 0.0));
        assert_eq!(none[0].stale, Some(Stale::NoOdometry));
        assert_eq!(none[0].command, BaseCommand::default());
        b.on_odom(OdomFix { stamp: 1.0, psi: 0.0 });
        let old = b.on_command(1.2, Vector3::new(1.0, 0.0, 0.0));
        assert!(matches!(old[0].stale, Some(Stale::TooOld { age }) if (age - 0.2).abs() < 1e-9));
        assert_eq!(old[0].command, BaseCommand::default());
        assert_eq!(b.counters.stale, 2);
        // reactive: a command whose odometry never comes waits (the node's watchdog stops the base)
        let mut r = BaseDriver::new(dd(), true, 0.05);
        assert!(r.on_command(1.0, Vector3::new(1.0, 0.0, 0.0)).is_empty());
        assert_eq!(r.waiting(), 1);
        // ... until newer odometry shows it never will: too old → zero
        let out = r.on_odom(OdomFix { stamp: 2.0, psi: 0.0 });
        assert_eq!(out[0].stale, Some(Stale::NoOdometry));
    }

    #[test]
    fn limits_scale_the_command_and_are_counted() {
        let p = Platform { v_max: Some(0.5), ..dd() };
        let mut b = BaseDriver::new(p, true, 0.1);
        b.on_odom(OdomFix { stamp: 0.0, psi: 0.0 });
        let u = Vector3::new(2.0, 0.0, 0.0);
        let out = b.on_command(0.0, u)[0];
        assert!(out.saturated);
        assert!((out.command.linear_x - 0.5).abs() < 1e-12);
        assert!((out.scale - 0.25).abs() < 1e-12);
        assert_eq!(b.counters.saturated, 1);
    }

    fn odom(frame: &str, child: &str, yaw: f64) -> Odometry {
        let mut m = Odometry::default();
        m.header.frame_id = frame.into();
        m.header.stamp = formation_msgs::builtin_interfaces::Time { sec: 3, nanosec: 250_000_000 };
        m.child_frame_id = child.into();
        m.pose.pose.orientation = Quaternion::from_yaw(yaw);
        m
    }

    #[test]
    fn odometry_is_checked_field_by_field() {
        let f = odom_fix(&odom("odom", "agent_3/base_link", -2.5), "odom", "agent_3/base_link").unwrap();
        assert!((f.psi + 2.5).abs() < 1e-12 && (f.stamp - 3.25).abs() < 1e-12);
        let e = odom_fix(&odom("map", "agent_3/base_link", 0.0), "odom", "agent_3/base_link").unwrap_err();
        assert_eq!(e.to_string(), "odometry: header.frame_id = `map`, expected `odom`");
        let e = odom_fix(&odom("odom", "agent_4/base_link", 0.0), "odom", "agent_3/base_link").unwrap_err();
        assert!(e.to_string().contains("child_frame_id = `agent_4/base_link`"), "{e}");
        let mut m = odom("odom", "b", 0.0);
        m.pose.pose.position.x = f64::NAN;
        assert!(odom_fix(&m, "odom", "b").unwrap_err().to_string().contains("pose.pose.position.x = NaN"));
        let mut m = odom("odom", "b", 0.0);
        m.pose.pose.orientation.w = 2.0;
        assert!(matches!(odom_fix(&m, "odom", "b"), Err(OdomError::NotARotation { .. })));
    }
}
