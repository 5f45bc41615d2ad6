//! The simulated world, without DDS: true states, single-integrator physics, sensors, errors.
//!
//! The world is the only place that knows every agent's true state. It integrates
//! ġ_k = (u_k, ω_k) (equ_dy) with each agent's latest command held (zero-order hold), produces
//! each follower's relative measurements of exactly the agents it senses (relative yaw wrapped
//! to (−π, π] by default; parameter `yaw_measurement: linear` gives the plain difference, the
//! paper's linear law — see [`relative_pose`]), each leader's absolute pose, and the tracking
//! errors against g*(t).

pub mod core;
pub mod imperfect;
pub mod liveness;
pub mod markers;
pub mod record_mcap;
pub mod ros;
pub mod settings;
pub mod shell;

use std::collections::BTreeMap;

use formation_core::config::AgentId;
use formation_core::design::Design;
use formation_core::geometry::{self, wrap_angle};
use nalgebra::Vector3;

/// One planner sample (ManeuverState) as the world sees it.
pub use formation_core::maneuver::StampedManeuver as Maneuver;

/// A relative measurement to publish on `/agent_<observer>/relative` (with the other neighbour's).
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

/// Tracking error ‖g − g*‖ with the yaw difference taken modulo 2π (a heading φ and φ + 2π
/// are the same heading; the relative-yaw sensor cannot tell them apart).
pub fn tracking_error(g: &Vector3<f64>, g_star: &Vector3<f64>) -> f64 {
    let d = Vector3::new(g[0] - g_star[0], g[1] - g_star[1], wrap_angle(g[2] - g_star[2]));
    d.norm()
}

/// A command the world cannot apply.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error("command from unknown agent {0}")]
    UnknownAgent(AgentId),
    #[error("agent {id}: non-finite command {u:?}")]
    NonFinite { id: AgentId, u: [f64; 3] },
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

    /// The two leaders.
    pub fn leaders(&self) -> [AgentId; 2] {
        self.leaders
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
    pub fn set_command(&mut self, id: AgentId, stamp: f64, u: Vector3<f64>) -> Result<(), CommandError> {
        let i = self.index_of(id).ok_or(CommandError::UnknownAgent(id))?;
        if !u.iter().all(|x| x.is_finite()) {
            return Err(CommandError::NonFinite { id, u: [u[0], u[1], u[2]] });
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
        self.g.iter().zip(targets).map(|(g, gs)| Vector3::new(g[0], g[1], gs[2] + wrap_angle(g[2] - gs[2]))).collect()
    }
}

/// Latency statistics (milliseconds) of sense → act.
#[derive(Debug, Clone)]
pub struct LatencyStats {
    /// microseconds, 3 significant digits: fixed memory however long the run (issue 9 soak)
    hist: hdrhistogram::Histogram<u64>,
}

impl Default for LatencyStats {
    fn default() -> Self {
        LatencyStats {
            hist: hdrhistogram::Histogram::new(3).expect("3 significant digits is a valid histogram precision"),
        }
    }
}

impl LatencyStats {
    pub fn push(&mut self, ms: f64) {
        if ms.is_finite() && ms >= 0.0 {
            // auto-resizing histogram: never fails for a finite non-negative value
            let _ = self.hist.record((ms * 1e3).round() as u64);
        }
    }

    pub fn len(&self) -> usize {
        self.hist.len() as usize
    }

    pub fn is_empty(&self) -> bool {
        self.hist.is_empty()
    }

    /// (p50, p99, max) in ms (to 3 significant digits) or None without samples.
    pub fn percentiles(&self) -> Option<(f64, f64, f64)> {
        if self.hist.is_empty() {
            return None;
        }
        let ms = |us: u64| us as f64 * 1e-3;
        Some((ms(self.hist.value_at_quantile(0.5)), ms(self.hist.value_at_quantile(0.99)), ms(self.hist.max())))
    }
}

/// A write of trajectory.csv failed (the file and the OS error).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct CsvError(pub String);

/// The trajectory, streamed to `trajectory.csv` row by row as the run goes (the world keeps no
/// per-tick poses in memory: its RSS stays flat over a long run).
pub struct TrajectoryCsv {
    path: std::path::PathBuf,
    w: std::io::BufWriter<std::fs::File>,
    /// the first write error (later rows are dropped, the error is reported at the end)
    failed: Option<String>,
}

impl TrajectoryCsv {
    /// Create `path` and write the header for these agents.
    pub fn create(path: &std::path::Path, ids: &[AgentId]) -> std::io::Result<Self> {
        use std::io::Write as _;
        let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(w, "{}", formation_core::summary::trajectory_csv_header(ids))?;
        Ok(TrajectoryCsv { path: path.to_path_buf(), w, failed: None })
    }

    /// Append the row of time `t`.
    pub fn row(&mut self, t: f64, g: &[Vector3<f64>], g_star: &[Vector3<f64>]) {
        use std::io::Write as _;
        if self.failed.is_none() {
            if let Err(e) = writeln!(self.w, "{}", formation_core::summary::trajectory_csv_row(t, g, g_star)) {
                self.failed = Some(format!("{}: {e}", self.path.display()));
            }
        }
    }

    /// Flush; the first write error, if any, naming the file.
    pub fn finish(mut self) -> Result<(), CsvError> {
        use std::io::Write as _;
        if let Some(e) = self.failed.take() {
            return Err(CsvError(e));
        }
        self.w.flush().map_err(|e| CsvError(format!("{}: {e}", self.path.display())))
    }
}

#[cfg(test)]
mod record_tests {
    use super::*;

    /// The histogram's percentiles agree with a sort of the samples to its 3 significant digits.
    #[test]
    fn latency_percentiles_match_a_sort() {
        let mut stats = LatencyStats::default();
        let mut v: Vec<f64> = (0..5000).map(|i| 0.5 + ((i * 7919) % 5000) as f64 * 0.01).collect();
        for &x in &v {
            stats.push(x);
        }
        stats.push(f64::NAN); // ignored
        v.sort_by(|a, b| a.total_cmp(b));
        let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
        let (p50, p99, max) = stats.percentiles().unwrap();
        assert_eq!(stats.len(), 5000);
        for (got, want) in [(p50, q(0.5)), (p99, q(0.99)), (max, *v.last().unwrap())] {
            assert!((got - want).abs() <= 2e-3 * want + 1e-3, "{got} vs {want}");
        }
    }

    /// Rows streamed to the CSV read back as written.
    #[test]
    fn streamed_trajectory_reads_back() {
        let dir = std::env::temp_dir().join(format!("world-csv-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("trajectory.csv");
        let mut csv = TrajectoryCsv::create(&path, &[3, 7]).unwrap();
        let g = [Vector3::new(1.0, 2.0, 0.5), Vector3::new(-1.0, 0.25, -3.0)];
        let gs = [Vector3::new(1.5, 2.5, 0.0), Vector3::new(0.0, 0.0, 1.0)];
        csv.row(0.0, &g, &gs);
        csv.row(0.01, &gs, &g);
        csv.finish().unwrap();
        let (ids, t, gg, gg_star) = formation_core::summary::read_trajectory_csv(&path).unwrap();
        assert_eq!(ids, vec![3, 7]);
        assert_eq!(t, vec![0.0, 0.01]);
        assert_eq!(gg[0], g.to_vec());
        assert_eq!(gg_star[0], gs.to_vec());
        assert_eq!(gg[1], gs.to_vec());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
