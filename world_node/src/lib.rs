//! The simulated world, without DDS: true states, single-integrator physics, sensors, errors.
//!
//! The world is the only place that knows every agent's true state. It integrates
//! ġ_k = (u_k, ω_k) (equ_dy) with each agent's latest command held (zero-order hold), produces
//! each follower's relative measurements of exactly the agents it senses (relative yaw wrapped
//! to (−π, π] by default; parameter `yaw_measurement: linear` gives the plain difference, the
//! paper's linear law — see [`relative_pose`]), each leader's absolute pose, and the tracking
//! errors against g*(t).

pub mod imperfect;
pub mod liveness;
pub mod markers;

use std::collections::BTreeMap;

use formation_core::config::AgentId;
use formation_core::design::Design;
use formation_core::geometry::{self, wrap_angle};
use nalgebra::Vector3;

/// One planner sample (ManeuverState) as the world sees it.
pub use formation_core::maneuver::StampedManeuver as Maneuver;

/// A relative measurement to publish on `/agent_<observer>/relative/agent_<target>`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RelativeOut {
    pub observer: AgentId,
    pub target: AgentId,
    /// g_target − g_observer, yaw wrapped to (−π, π].
    pub pose: Vector3<f64>,
    /// ġ_target − ġ_observer (last applied commands).
    pub velocity: Vector3<f64>,
}

/// A leader's absolute pose (GPS) to publish on `/agent_<k>/gps`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GpsOut {
    pub agent: AgentId,
    /// (x, y, φ) with φ wrapped to (−π, π].
    pub pose: Vector3<f64>,
}

/// One agent's row of a FormationState.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgentRow {
    pub id: AgentId,
    pub is_leader: bool,
    pub pose: Vector3<f64>,
    pub target: Vector3<f64>,
    pub command: Vector3<f64>,
    pub error: f64,
}

pub use formation_core::sim::YawModel;

/// The relative measurement g_target − g_observer: yaw wrapped to (−π, π] ([`YawModel::Wrapped`],
/// a real sensor) or the plain difference ([`YawModel::Linear`]). The centralized reference
/// (`formation simulate --yaw`) models the same two.
pub fn relative_pose(target: &Vector3<f64>, observer: &Vector3<f64>, yaw: YawModel) -> Vector3<f64> {
    match yaw {
        YawModel::Wrapped => formation_core::sim::wrapped_relative(target, observer),
        YawModel::Linear => target - observer,
    }
}

/// The `yaw_measurement` parameter: `wrapped` (default) or `linear`.
pub fn yaw_measurement(value: &str) -> Result<YawModel, String> {
    value.parse().map_err(|e| format!("parameter yaw_measurement: {e}"))
}

/// Tracking error ‖g − g*‖ with the yaw difference taken modulo 2π (a heading φ and φ + 2π
/// are the same heading; the relative-yaw sensor cannot tell them apart).
pub fn tracking_error(g: &Vector3<f64>, g_star: &Vector3<f64>) -> f64 {
    let d = Vector3::new(g[0] - g_star[0], g[1] - g_star[1], wrap_angle(g[2] - g_star[2]));
    d.norm()
}

/// The world's state.
pub struct World {
    ids: Vec<AgentId>,
    leaders: [AgentId; 2],
    theta: f64,
    nominal: Vec<Vector3<f64>>,
    /// follower → the two agents it senses
    sensing: BTreeMap<AgentId, [AgentId; 2]>,
    g: Vec<Vector3<f64>>,
    u: Vec<Vector3<f64>>,
    /// stamp of the command currently held, per agent
    u_stamp: Vec<Option<f64>>,
    pub t: f64,
    yaw: YawModel,
}

impl World {
    /// `initial` by index in `design.ids`.
    pub fn new(design: &Design, sensing: BTreeMap<AgentId, [AgentId; 2]>, initial: Vec<Vector3<f64>>) -> Self {
        let n = design.ids.len();
        assert_eq!(initial.len(), n, "one initial state per agent");
        World {
            ids: design.ids.clone(),
            leaders: design.leaders,
            theta: design.theta,
            nominal: design.nominal.clone(),
            sensing,
            g: initial,
            u: vec![Vector3::zeros(); n],
            u_stamp: vec![None; n],
            t: 0.0,
            yaw: YawModel::Wrapped,
        }
    }

    /// The same world measuring relative yaw per `yaw` (default wrapped).
    pub fn with_yaw(mut self, yaw: YawModel) -> Self {
        self.yaw = yaw;
        self
    }

    pub fn ids(&self) -> &[AgentId] {
        &self.ids
    }

    pub fn is_leader(&self, id: AgentId) -> bool {
        self.leaders.contains(&id)
    }

    pub fn index_of(&self, id: AgentId) -> Option<usize> {
        self.ids.binary_search(&id).ok()
    }

    pub fn sensing(&self) -> &BTreeMap<AgentId, [AgentId; 2]> {
        &self.sensing
    }

    pub fn state(&self, id: AgentId) -> Option<Vector3<f64>> {
        self.index_of(id).map(|i| self.g[i])
    }

    /// Hold a new command for agent `id`, answering the sensor stamp `stamp`.
    pub fn set_command(&mut self, id: AgentId, stamp: f64, u: Vector3<f64>) -> Result<(), String> {
        let i = self.index_of(id).ok_or_else(|| format!("command from unknown agent {id}"))?;
        if !u.iter().all(|x| x.is_finite()) {
            return Err(format!("agent {id}: non-finite command {:?}", u.as_slice()));
        }
        self.u[i] = u;
        self.u_stamp[i] = Some(stamp);
        Ok(())
    }

    pub fn command_stamp(&self, id: AgentId) -> Option<f64> {
        self.index_of(id).and_then(|i| self.u_stamp[i])
    }

    /// Integrate the single integrators over `dt` with the held commands.
    pub fn integrate(&mut self, dt: f64) {
        for (g, u) in self.g.iter_mut().zip(&self.u) {
            *g += u * dt;
        }
        self.t += dt;
    }

    /// Every follower's measurements of the agents it senses.
    pub fn relatives(&self) -> Vec<RelativeOut> {
        let mut out = Vec::new();
        for (&k, sensed) in &self.sensing {
            let (Some(ik), Some(gk)) = (self.index_of(k), self.state(k)) else { continue };
            for &i in sensed {
                let Some(ii) = self.index_of(i) else { continue };
                let d = relative_pose(&self.g[ii], &gk, self.yaw);
                out.push(RelativeOut { observer: k, target: i, pose: d, velocity: self.u[ii] - self.u[ik] });
            }
        }
        out
    }

    /// Each leader's absolute pose.
    pub fn gps(&self) -> Vec<GpsOut> {
        self.leaders
            .iter()
            .filter_map(|&l| {
                let mut g = self.state(l)?;
                g[2] = wrap_angle(g[2]);
                Some(GpsOut { agent: l, pose: g })
            })
            .collect()
    }

    /// Targets g*(t) for s, τ.
    pub fn targets(&self, s: &Vector3<f64>, tau: &Vector3<f64>) -> Vec<Vector3<f64>> {
        self.nominal.iter().map(|n| geometry::target(n, self.theta, s, tau)).collect()
    }

    /// Truth, targets and errors of every agent for s, τ.
    pub fn rows(&self, s: &Vector3<f64>, tau: &Vector3<f64>) -> Vec<AgentRow> {
        let targets = self.targets(s, tau);
        self.ids
            .iter()
            .enumerate()
            .map(|(i, &id)| {
                let mut pose = self.g[i];
                pose[2] = wrap_angle(pose[2]);
                AgentRow {
                    id,
                    is_leader: self.is_leader(id),
                    pose,
                    target: targets[i],
                    command: self.u[i],
                    error: tracking_error(&self.g[i], &targets[i]),
                }
            })
            .collect()
    }

    /// States for the trajectory record: yaw shifted by a multiple of 2π to the branch nearest
    /// its target, so a CSV reader computes the same error as [`tracking_error`].
    pub fn recorded_states(&self, targets: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        self.g
            .iter()
            .zip(targets)
            .map(|(g, gs)| Vector3::new(g[0], g[1], gs[2] + wrap_angle(g[2] - gs[2])))
            .collect()
    }
}

/// Latency statistics (milliseconds) of sense → act.
#[derive(Debug, Default, Clone)]
pub struct LatencyStats {
    samples: Vec<f64>,
}

impl LatencyStats {
    pub fn push(&mut self, ms: f64) {
        if ms.is_finite() {
            self.samples.push(ms);
        }
    }

    pub fn len(&self) -> usize {
        self.samples.len()
    }

    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// (p50, p99, max) or None without samples.
    pub fn percentiles(&self) -> Option<(f64, f64, f64)> {
        if self.samples.is_empty() {
            return None;
        }
        let mut v = self.samples.clone();
        v.sort_by(|a, b| a.total_cmp(b));
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        Some((q(0.5), q(0.99), *v.last().unwrap()))
    }
}
