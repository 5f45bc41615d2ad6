//! The simulated world, without DDS: true states, platform physics, sensors, errors.
//!
//! The world is the only place that knows every agent's true state. It integrates each agent's
//! platform (docs/DESIGN.md, "Platforms") with its latest command held (zero-order hold): the
//! paper's single integrator ġ_k = (u_k, ω_k) (equ_dy) from the world-frame `cmd_vel_stamped`,
//! an omni or diff-drive-with-payload base from its body-frame `platform_cmd` with the exact arc
//! of `formation_core::platform::integrate`. The formation state g_k of a base is
//! `formation_core::platform::formation_state`. It produces
//! each follower's relative measurements of exactly the agents it senses (relative yaw wrapped
//! to (−π, π] by default; parameter `yaw_measurement: linear` gives the plain difference, the
//! paper's linear law — see [`relative_pose`]), each leader's absolute pose, and the tracking
//! errors against g*(t).

pub mod bases;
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
use formation_core::platform::{self, BaseCommand, Platform, PlatformKind, PlatformState};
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

/// A command the world holds for one agent from its stamp on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// `cmd_vel_stamped`: a single integrator's world-frame u = (u_x, u_y, ω).
    Velocity(Vector3<f64>),
    /// `platform_cmd`: an omni or diff-drive base's command (REP-103 body frame, payload joint
    /// rate) and the saturation factor c ∈ (0, 1] the agent scaled it by (< 1: saturated).
    Base { command: BaseCommand, scale: f64 },
}

/// A command the world cannot apply.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error("command from unknown agent {0}")]
    UnknownAgent(AgentId),
    #[error("agent {id}: non-finite command {u:?}")]
    NonFinite { id: AgentId, u: [f64; 3] },
    #[error("agent {id}: non-finite base command {command:?} (scale {scale})")]
    NonFiniteBase { id: AgentId, command: BaseCommand, scale: f64 },
    #[error("agent {id}: base command scale = {scale}: must be in (0, 1]")]
    BadScale { id: AgentId, scale: f64 },
    #[error("agent {id}: {got} for a {kind} platform (it takes {want})")]
    WrongPlatform { id: AgentId, kind: PlatformKind, got: &'static str, want: &'static str },
}

impl CommandError {
    fn wrong_platform(id: AgentId, kind: PlatformKind) -> Self {
        let (got, want) = if kind == PlatformKind::SingleIntegrator {
            ("a base command (platform_cmd)", "a world-frame velocity on cmd_vel_stamped")
        } else {
            ("a world-frame velocity (cmd_vel_stamped)", "a base command on platform_cmd")
        };
        CommandError::WrongPlatform { id, kind, got, want }
    }
}

/// One agent's base for odometry and `/tf`: its platform, its state as integrated and the
/// command it holds (body frame; a single integrator's world-frame u).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseOut {
    pub agent: AgentId,
    pub platform: Platform,
    pub state: PlatformState,
    pub command: BaseCommand,
}

/// Relative tolerance under which a single integrator's command is on one of its limits: its
/// `cmd_vel_stamped` carries no saturation factor, and a command the agent scaled down to a
/// limit is on it up to rounding.
pub const ON_LIMIT_TOLERANCE: f64 = 1e-9;

/// A single integrator's world-frame command is on one of the platform's limits (v_max on
/// |u_xy|, omega_max on |ω|, within [`ON_LIMIT_TOLERANCE`]): what the world counts as a
/// saturated command of an agent whose topic carries no scale.
pub fn on_limit(p: &Platform, u: &Vector3<f64>) -> bool {
    let near = |value: f64, limit: Option<f64>| limit.is_some_and(|l| value >= l * (1.0 - ON_LIMIT_TOLERANCE));
    near(u.x.hypot(u.y), p.v_max) || near(u.z.abs(), p.omega_max)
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
    /// each agent's platform (default: the paper's single integrator)
    platforms: Vec<Platform>,
    /// each agent's platform state: integrated for a base, g itself for a single integrator
    x: Vec<PlatformState>,
    /// the held base command (a single integrator's: its u)
    base: Vec<BaseCommand>,
    /// the held command was saturated (scale < 1; a single integrator: on a limit)
    saturated: Vec<bool>,
}

/// The platform state of a single integrator at g (ψ = φ).
fn integrator_state(g: &Vector3<f64>) -> PlatformState {
    PlatformState { x: g.x, y: g.y, psi: g.z, phi: g.z }
}

impl World {
    /// `initial` by index in `design.ids`.
    pub fn new(design: &Design, sensing: BTreeMap<AgentId, [AgentId; 2]>, initial: Vec<Vector3<f64>>) -> Self {
        let n = design.ids.len();
        assert_eq!(initial.len(), n, "one initial state per agent");
        let x = initial.iter().map(integrator_state).collect();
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
            platforms: vec![Platform::default(); n],
            x,
            base: vec![BaseCommand::default(); n],
            saturated: vec![false; n],
        }
    }

    /// The same world with each agent on its platform (index in `design.ids`), started in
    /// `states` (`formation_core::platform::initial_platforms`, as `formation simulate` starts):
    /// g becomes each platform's formation state (unchanged for a single integrator).
    pub fn with_platforms(mut self, platforms: Vec<Platform>, states: Vec<PlatformState>) -> Self {
        let n = self.ids.len();
        assert!(platforms.len() == n && states.len() == n, "one platform and one platform state per agent");
        for (i, (p, x)) in platforms.iter().zip(&states).enumerate() {
            if p.kind == PlatformKind::SingleIntegrator {
                self.g[i] = Vector3::new(x.x, x.y, x.phi);
                self.x[i] = integrator_state(&self.g[i]);
            } else {
                self.g[i] = platform::formation_state(p, x);
                self.x[i] = *x;
            }
            self.u[i] = Vector3::zeros();
            self.base[i] = BaseCommand::default();
        }
        self.platforms = platforms;
        self
    }

    /// Each agent's platform, by index in [`World::ids`].
    pub fn platforms(&self) -> &[Platform] {
        &self.platforms
    }

    pub fn platform(&self, id: AgentId) -> Option<&Platform> {
        self.index_of(id).map(|i| &self.platforms[i])
    }

    /// Agent `id`'s platform state (a single integrator's: g with ψ = φ).
    pub fn platform_state(&self, id: AgentId) -> Option<PlatformState> {
        self.index_of(id).map(|i| self.x[i])
    }

    /// Some agent is a base (omni or diff drive): odometry, `/tf` and the CSV's platform columns.
    pub fn has_bases(&self) -> bool {
        self.platforms.iter().any(|p| p.kind != PlatformKind::SingleIntegrator)
    }

    /// Every agent is the paper's single integrator without limits (nothing of platforms to report).
    pub fn all_trivial(&self) -> bool {
        self.platforms.iter().all(Platform::is_trivial)
    }

    /// Per agent (index in [`World::ids`]): is the held command saturated?
    pub fn saturated(&self) -> &[bool] {
        &self.saturated
    }

    /// Every agent's base: platform, state, held command (ids ascending).
    pub fn bases(&self) -> Vec<BaseOut> {
        self.ids
            .iter()
            .enumerate()
            .map(|(i, &agent)| BaseOut { agent, platform: self.platforms[i], state: self.x[i], command: self.base[i] })
            .collect()
    }

    /// (ψ, payload yaw φ) of every agent as integrated: the CSV's platform columns.
    pub fn platform_columns(&self) -> Vec<[f64; 2]> {
        self.x.iter().map(|x| [x.psi, x.phi]).collect()
    }

    /// The same world with a spare (issue 19, `formation.spares`): a body at `start`, a single
    /// integrator holding still, sensed by nobody until a design with it applies
    /// ([`World::reconfigure`]); its target is its nominal pose `nominal` at the running θ.
    pub fn with_spare(mut self, id: AgentId, nominal: Vector3<f64>, start: Vector3<f64>) -> Self {
        let Err(i) = self.ids.binary_search(&id) else {
            panic!("spare {id} is already an agent of the world");
        };
        self.ids.insert(i, id);
        self.nominal.insert(i, nominal);
        self.g.insert(i, start);
        self.u.insert(i, Vector3::zeros());
        self.u_stamp.insert(i, None);
        self.platforms.insert(i, Platform::default());
        self.x.insert(i, integrator_state(&start));
        self.base.insert(i, BaseCommand::default());
        self.saturated.insert(i, false);
        self
    }

    /// The same world measuring relative yaw per `yaw` (default wrapped).
    pub fn with_yaw(mut self, yaw: YawModel) -> Self {
        self.yaw = yaw;
        self
    }

    pub fn ids(&self) -> &[AgentId] {
        &self.ids
    }

    /// Switch to `design` (issue 19, formation_core::reconfig): its leaders get GPS, its
    /// followers' sensing is `sensing`, its members' targets are its nominal poses at its θ.
    /// Agents not in `design` stay bodies in the world (held, measured by nobody, their old
    /// targets' nominal poses kept).
    pub fn reconfigure(&mut self, design: &Design, sensing: BTreeMap<AgentId, [AgentId; 2]>) {
        self.leaders = design.leaders;
        self.theta = design.theta;
        for (j, &id) in design.ids.iter().enumerate() {
            if let Some(i) = self.index_of(id) {
                self.nominal[i] = design.nominal[j];
            }
        }
        self.sensing = sensing;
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

    /// Hold a new world-frame command for single integrator `id`, answering the sensor stamp `stamp`.
    pub fn set_command(&mut self, id: AgentId, stamp: f64, u: Vector3<f64>) -> Result<(), CommandError> {
        self.hold(id, stamp, Command::Velocity(u))
    }

    /// Can agent `id` hold `cmd`? A known agent, the command for its platform (a velocity for a
    /// single integrator, a base command for a base), finite, a scale in (0, 1].
    pub fn check(&self, id: AgentId, cmd: &Command) -> Result<usize, CommandError> {
        let i = self.index_of(id).ok_or(CommandError::UnknownAgent(id))?;
        let kind = self.platforms[i].kind;
        match cmd {
            Command::Velocity(u) => {
                if kind != PlatformKind::SingleIntegrator {
                    return Err(CommandError::wrong_platform(id, kind));
                }
                if !u.iter().all(|x| x.is_finite()) {
                    return Err(CommandError::NonFinite { id, u: [u[0], u[1], u[2]] });
                }
            }
            Command::Base { command: c, scale } => {
                if kind == PlatformKind::SingleIntegrator {
                    return Err(CommandError::wrong_platform(id, kind));
                }
                if ![c.linear_x, c.linear_y, c.angular_z, c.payload_rate, *scale].iter().all(|v| v.is_finite()) {
                    return Err(CommandError::NonFiniteBase { id, command: *c, scale: *scale });
                }
                if !(*scale > 0.0 && *scale <= 1.0) {
                    return Err(CommandError::BadScale { id, scale: *scale });
                }
            }
        }
        Ok(i)
    }

    /// Hold a new command for agent `id` from `stamp` on ([`World::check`]ed). The formation-state
    /// rate of a base's command (for the relative velocities) is `from_command` at its current
    /// heading.
    pub fn hold(&mut self, id: AgentId, stamp: f64, cmd: Command) -> Result<(), CommandError> {
        let i = self.check(id, &cmd)?;
        let p = self.platforms[i];
        match cmd {
            Command::Velocity(u) => {
                self.u[i] = u;
                self.base[i] = BaseCommand { linear_x: u.x, linear_y: u.y, angular_z: u.z, payload_rate: 0.0 };
                self.saturated[i] = on_limit(&p, &u);
            }
            Command::Base { command, scale } => {
                self.base[i] = command;
                self.u[i] = platform::from_command(&p, self.x[i].psi, &command);
                self.saturated[i] = scale < 1.0;
            }
        }
        self.u_stamp[i] = Some(stamp);
        Ok(())
    }

    pub fn command_stamp(&self, id: AgentId) -> Option<f64> {
        self.index_of(id).and_then(|i| self.u_stamp[i])
    }

    /// Is agent `id`'s held command zero (it stands still)?
    pub fn is_still(&self, id: AgentId) -> bool {
        self.index_of(id).is_some_and(|i| {
            let c = &self.base[i];
            [c.linear_x, c.linear_y, c.angular_z, c.payload_rate].iter().all(|&v| v == 0.0)
        })
    }

    /// Integrate every platform over `dt` with the held commands: a single integrator by
    /// g += u·dt, a base by its exact arc (`formation_core::platform::integrate`; arcs of one
    /// held command compose, so substeps give the arc of the whole period).
    pub fn integrate(&mut self, dt: f64) {
        for i in 0..self.g.len() {
            let p = &self.platforms[i];
            if p.kind == PlatformKind::SingleIntegrator {
                self.g[i] += self.u[i] * dt;
                self.x[i] = integrator_state(&self.g[i]);
            } else {
                self.x[i] = platform::integrate(p, &self.x[i], &self.base[i], dt);
                self.g[i] = platform::formation_state(p, &self.x[i]);
                self.u[i] = platform::from_command(p, self.x[i].psi, &self.base[i]);
            }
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
    /// the platform columns `psi<k>,payload_yaw<k>` follow the six of every agent
    platform: bool,
}

impl TrajectoryCsv {
    /// Create `path` and write the header for these agents (six columns per agent).
    pub fn create(path: &std::path::Path, ids: &[AgentId]) -> std::io::Result<Self> {
        Self::create_with_platform(path, ids, false)
    }

    /// Create `path` and write the header for these agents, with the platform columns
    /// `psi<k>,payload_yaw<k>` when `platform` (`formation_core::summary`, as `formation
    /// simulate` writes them for any platform but the single integrator).
    pub fn create_with_platform(path: &std::path::Path, ids: &[AgentId], platform: bool) -> std::io::Result<Self> {
        use std::io::Write as _;
        let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
        let header = if platform {
            formation_core::summary::trajectory_csv_header_with_platform(ids)
        } else {
            formation_core::summary::trajectory_csv_header(ids)
        };
        writeln!(w, "{header}")?;
        Ok(TrajectoryCsv { path: path.to_path_buf(), w, failed: None, platform })
    }

    /// The file has the platform columns.
    pub fn has_platform(&self) -> bool {
        self.platform
    }

    /// Append the row of time `t`.
    pub fn row(&mut self, t: f64, g: &[Vector3<f64>], g_star: &[Vector3<f64>]) {
        let line = formation_core::summary::trajectory_csv_row(t, g, g_star);
        self.line(&line);
    }

    /// Append the row of time `t` with the platform columns (ψ, payload yaw) of every agent.
    pub fn row_with_platform(&mut self, t: f64, g: &[Vector3<f64>], g_star: &[Vector3<f64>], pf: &[[f64; 2]]) {
        let line = formation_core::summary::trajectory_csv_row_with_platform(t, g, g_star, pf);
        self.line(&line);
    }

    fn line(&mut self, line: &str) {
        use std::io::Write as _;
        if self.failed.is_none() {
            if let Err(e) = writeln!(self.w, "{line}") {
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
