//! Formation and scenario files (YAML).
//!
//! A file has a `formation:` section (agents, leaders, sensing graph, θ, gains, law, rate), an
//! optional `scenario:` section (maneuver table, interpolation, duration, initial states) and an
//! optional top-level `platform:` (each agent's platform model, [`crate::platform`]; default:
//! every agent the paper's single integrator). A scenario may also come from a second file
//! holding only a `scenario:` section (the platform stays the formation file's).
//!
//! Parsing is strict (`deny_unknown_fields`); [`FormationFile::validate`] then checks everything
//! that does not need the paper's mathematics (ids, references, finiteness) and names the item
//! that is wrong. Angles may be numbers or strings such as `"pi/8"`, `"-3*pi/16"`, `"0.25*pi"`.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use serde::{Deserialize, Deserializer, Serialize};

use crate::error::{FormationError, RealError, Result};
use crate::platform::PlatformSpec;

/// An agent identifier (1-based, as in the paper).
pub type AgentId = u32;

/// A real number that may be written as an expression of π in YAML (`"pi/8"`, `"-3*pi/16"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Real(pub f64);

impl Real {
    pub fn value(self) -> f64 {
        self.0
    }
}

/// Parse `a`, `pi`, `-pi`, `a*pi`, `pi/b`, `a*pi/b`, `a/b` (a, b decimal numbers).
pub fn parse_real(text: &str) -> std::result::Result<f64, RealError> {
    let s: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    if s.is_empty() {
        return Err(RealError::Empty);
    }
    let num = |t: &str| -> std::result::Result<f64, RealError> {
        if t.eq_ignore_ascii_case("pi") {
            return Ok(std::f64::consts::PI);
        }
        if let Some(rest) = t.strip_prefix('-') {
            if rest.eq_ignore_ascii_case("pi") {
                return Ok(-std::f64::consts::PI);
            }
        }
        t.parse::<f64>().map_err(|_| RealError::NotANumber(text.to_string()))
    };
    let (top, bottom) = match s.split_once('/') {
        Some((a, b)) => (a, Some(b)),
        None => (s.as_str(), None),
    };
    let mut value = 1.0;
    for factor in top.split('*') {
        value *= num(factor)?;
    }
    if let Some(b) = bottom {
        let d = num(b)?;
        if d == 0.0 {
            return Err(RealError::DividesByZero(text.to_string()));
        }
        value /= d;
    }
    if !value.is_finite() {
        return Err(RealError::NotFinite(text.to_string()));
    }
    Ok(value)
}

impl<'de> Deserialize<'de> for Real {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Num(f64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Num(v) => Ok(Real(v)),
            Raw::Text(t) => parse_real(&t).map(Real).map_err(serde::de::Error::custom),
        }
    }
}

/// One agent's nominal pose g̃_k = (x, y, φ).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentSpec {
    pub id: AgentId,
    pub x: Real,
    pub y: Real,
    pub phi: Real,
    /// The agent has an absolute pose sensor (GPS) and can be promoted to leader when a leader is
    /// lost ([`crate::reconfig`]); leaders have one anyway.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub gps: bool,
}

/// θ: a number (rad) or `auto` (choose per Remark design_feasibility, extended per NOTES.md §6).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum ThetaSpec {
    Value(f64),
    Auto,
}

impl Default for ThetaSpec {
    fn default() -> Self {
        ThetaSpec::Value(0.0)
    }
}

impl<'de> Deserialize<'de> for ThetaSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Num(f64),
            Text(String),
        }
        match Raw::deserialize(d)? {
            Raw::Num(v) => Ok(ThetaSpec::Value(v)),
            Raw::Text(t) if t.trim() == "auto" => Ok(ThetaSpec::Auto),
            Raw::Text(t) => parse_real(&t)
                .map(ThetaSpec::Value)
                .map_err(|e| serde::de::Error::custom(format!("theta: {e} (or write `auto`)"))),
        }
    }
}

/// The follower control law.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// Moving-leader law equ_mluf (Theorem the_dd), loop resolved by the per-DEP sweep.
    #[default]
    Tracking,
    /// Stationary-leader law (uk) with the diagonal stabilizing matrix D (Theorem th convergence).
    Gain,
}

impl LawKind {
    pub const ALL: [LawKind; 2] = [LawKind::Tracking, LawKind::Gain];
}

crate::impl_names!(LawKind, "law");

fn default_k_l() -> f64 {
    3.0
}
fn default_k_f() -> f64 {
    2.0
}
fn default_rate() -> f64 {
    100.0
}

/// Control gains k_l (leaders) and k_f (followers) of equ_mluf.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    #[serde(default = "default_k_l")]
    pub k_l: f64,
    #[serde(default = "default_k_f")]
    pub k_f: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains { k_l: default_k_l(), k_f: default_k_f() }
    }
}

/// A DEP given explicitly: entry agents [i, j] (a_1 senses i, a_ℓ senses j) and inner path a_1..a_ℓ.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepSpec {
    pub entries: [AgentId; 2],
    pub inner: Vec<AgentId>,
}

/// The `formation:` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationSpec {
    pub agents: Vec<AgentSpec>,
    pub leaders: Vec<AgentId>,
    /// follower id → the agents it senses (must be exactly two).
    pub sensing: BTreeMap<AgentId, Vec<AgentId>>,
    #[serde(default)]
    pub deps: Option<Vec<DepSpec>>,
    #[serde(default)]
    pub theta: ThetaSpec,
    #[serde(default)]
    pub gains: Gains,
    #[serde(default)]
    pub law: LawKind,
    #[serde(default = "default_rate")]
    pub control_rate: f64,
    /// Spares (issue 19, joining): agents not in the team as launched, each parked at its
    /// `start`, that join when their process announces itself ([`crate::reconfig`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub spares: Vec<SpareSpec>,
}

/// A spare ([`FormationSpec::spares`]): its nominal pose g̃_k (used by the design that adds it)
/// and where it waits until then.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpareSpec {
    pub id: AgentId,
    pub x: Real,
    pub y: Real,
    pub phi: Real,
    /// It has GPS (can be promoted to leader once it is a member).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub gps: bool,
    /// Where it waits, [x, y, φ] in the world frame; default: its nominal pose.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<[Real; 3]>,
}

impl SpareSpec {
    /// The spare as a member: its nominal pose.
    pub fn agent(&self) -> AgentSpec {
        AgentSpec { id: self.id, x: self.x, y: self.y, phi: self.phi, gps: self.gps }
    }

    /// Where it waits.
    pub fn start_state(&self) -> [f64; 3] {
        match self.start {
            Some([x, y, phi]) => [x.0, y.0, phi.0],
            None => [self.x.0, self.y.0, self.phi.0],
        }
    }
}

/// The `formation:` section of a SHAPE file for `formation design`: a formation without
/// `sensing:` (and without `deps:`), optionally with the longest sensing edge allowed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeSpec {
    pub agents: Vec<AgentSpec>,
    pub leaders: Vec<AgentId>,
    #[serde(default)]
    pub theta: ThetaSpec,
    #[serde(default)]
    pub gains: Gains,
    #[serde(default)]
    pub law: LawKind,
    #[serde(default = "default_rate")]
    pub control_rate: f64,
    /// Longest sensing edge allowed (m, distance of nominal positions); none: no limit.
    #[serde(default)]
    pub max_range: Option<f64>,
}

/// A SHAPE file: `formation:` (a [`ShapeSpec`]) and optionally `scenario:`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapeFile {
    pub formation: ShapeSpec,
    #[serde(default)]
    pub scenario: Option<ScenarioSpec>,
    /// Each agent's platform (copied into the designed file).
    #[serde(default, skip_serializing_if = "PlatformSpec::is_default")]
    pub platform: PlatformSpec,
}

impl ShapeFile {
    /// Parse YAML text (strict) and validate everything but the sensing graph.
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self> {
        let file: ShapeFile = serde_yaml::from_str(text).map_err(|e| {
            let mut message = e.to_string();
            if message.contains("unknown field `sensing`") || message.contains("unknown field `deps`") {
                message += " (a SHAPE file has no sensing graph: `formation design` builds it; `formation check` checks a complete file)";
            }
            FormationError::Parse { path: origin.to_string(), message }
        })?;
        file.validate()?;
        Ok(file)
    }

    /// Read and validate a SHAPE file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::from_yaml(&read(path)?, &path.display().to_string())
    }

    /// The formation file with the given sensing graph and DEPs (validated).
    pub fn with_graph(
        &self,
        sensing: BTreeMap<AgentId, Vec<AgentId>>,
        deps: Option<Vec<DepSpec>>,
        theta: ThetaSpec,
    ) -> FormationFile {
        let f = &self.formation;
        FormationFile {
            formation: FormationSpec {
                agents: f.agents.clone(),
                leaders: f.leaders.clone(),
                sensing,
                deps,
                theta,
                gains: f.gains,
                law: f.law,
                control_rate: f.control_rate,
                spares: vec![],
            },
            scenario: self.scenario.clone(),
            platform: self.platform.clone(),
        }
    }

    /// The checks of [`FormationFile::validate`] that do not concern the sensing graph, and
    /// `max_range` finite and positive.
    pub fn validate(&self) -> Result<()> {
        if let Some(r) = self.formation.max_range {
            if !(r.is_finite() && r > 0.0) {
                return Err(FormationError::Invalid {
                    item: "formation.max_range".into(),
                    message: format!("{r} must be a finite positive distance (m)"),
                });
            }
        }
        // Validate as a formation whose followers sense the two leaders (a placeholder graph
        // that is structurally valid whenever the leaders are).
        let f = &self.formation;
        let leaders: Vec<AgentId> = f.leaders.clone();
        let mut sensing = BTreeMap::new();
        if leaders.len() == 2 {
            for a in &f.agents {
                if !leaders.contains(&a.id) {
                    sensing.insert(a.id, leaders.clone());
                }
            }
        }
        self.with_graph(sensing, None, f.theta).validate()
    }
}

/// Interpolation of the maneuver table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    #[default]
    NaturalCubic,
    Pchip,
}

impl Interpolation {
    pub const ALL: [Interpolation; 2] = [Interpolation::NaturalCubic, Interpolation::Pchip];
    /// What a mission's empty `interpolation` means (msgs/msg/Mission.msg: "" = pchip).
    pub const MISSION_UNSET: Interpolation = Interpolation::Pchip;
}

/// The serde names; the empty string is [`Interpolation::MISSION_UNSET`] (the Mission message's
/// and the Maneuver action's "" = pchip, msgs/msg/Mission.msg), not the `#[default]` of a
/// scenario without `interpolation:` (natural_cubic).
impl std::str::FromStr for Interpolation {
    type Err = crate::names::UnknownName;
    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        if s.is_empty() {
            return Ok(Interpolation::MISSION_UNSET);
        }
        crate::names::parse_name("interpolation", s)
    }
}

crate::impl_names!(@display Interpolation);

fn default_spread() -> f64 {
    5.0
}

/// Seeded random initial states: x, y uniform in g*_k(0) ± spread; φ uniform in [−π, π).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomInitial {
    pub seed: u64,
    #[serde(default = "default_spread")]
    pub position_spread: f64,
}

/// Initial states: explicit per agent, or seeded random.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, rename_all = "snake_case")]
pub enum InitialSpec {
    /// agent id → [x, y, φ]
    Explicit(BTreeMap<AgentId, [Real; 3]>),
    Random(RandomInitial),
}

impl Default for InitialSpec {
    fn default() -> Self {
        InitialSpec::Random(RandomInitial { seed: 0, position_spread: default_spread() })
    }
}

/// One row of the maneuver table in the paper's column order: t, s_x, τ_x, s_y, τ_y, s_φ, τ_φ.
pub type TableRow = [Real; 7];

/// The `scenario:` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    #[serde(default)]
    pub interpolation: Interpolation,
    pub table: Vec<TableRow>,
    /// Seconds; defaults to the last table time.
    #[serde(default)]
    pub duration: Option<f64>,
    #[serde(default, with = "serde_yaml::with::singleton_map")]
    pub initial: InitialSpec,
    /// Initial base headings ψ_k(0) (rad) of platforms that have a base heading (omni,
    /// diff_drive_payload), by agent; unset agents draw theirs from the random initial state's
    /// seed ([`crate::platform::initial_headings`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub initial_headings: BTreeMap<AgentId, Real>,
    /// Static convex obstacles (eq:obstacle_constraint) the planner keeps the targets away from.
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// The planner's constraints (Section "Discussions for Practical Scenarios"); its parameters
    /// override them.
    #[serde(default)]
    pub constraints: Option<ConstraintsSpec>,
    /// A goal the planner plans at start-up, when the table ends (e.g. through the obstacles).
    #[serde(default)]
    pub goal: Option<GoalSpec>,
    /// What the simulated world's relative sensing can see (issue 19); off by default.
    #[serde(default, skip_serializing_if = "WorldSensingSpec::is_default")]
    pub sensing: WorldSensingSpec,
}

/// What the simulated world's relative sensing can see (issue 19). Off by default: every sensing
/// edge is measured whatever the geometry. A sensing edge of the running design that is lost
/// (longer than `range`, or its line of sight through an obstacle polygon with `occlusion`) is
/// lost for good: the world no longer measures it, and the team re-forms without it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSensingSpec {
    /// m, between the agents' actual positions; unset: unlimited.
    #[serde(default)]
    pub range: Option<f64>,
    /// A line of sight through a `scenario.obstacles` polygon is lost.
    #[serde(default)]
    pub occlusion: bool,
}

impl WorldSensingSpec {
    pub fn is_default(&self) -> bool {
        *self == WorldSensingSpec::default()
    }
}

/// A static convex polygon obstacle: its vertices in order (either orientation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    #[serde(default)]
    pub name: String,
    pub vertices: Vec<[f64; 2]>,
}

/// Planner constraints: r of eq:collision_constraint, r_max of eq:range_constraint, r_a of
/// eq:obstacle_constraint, v_max / a_max of eq:vel_constraint / eq:acc_constraint. Unset = none.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintsSpec {
    #[serde(default)]
    pub safety_radius: Option<f64>,
    #[serde(default)]
    pub sensing_range: Option<f64>,
    #[serde(default)]
    pub obstacle_margin: Option<f64>,
    #[serde(default)]
    pub max_speed: Option<f64>,
    #[serde(default)]
    pub max_accel: Option<f64>,
}

impl ConstraintsSpec {
    /// (name, value) of each constraint, in the file's order.
    fn fields(&self) -> [(&'static str, Option<f64>); 5] {
        [
            ("safety_radius", self.safety_radius),
            ("sensing_range", self.sensing_range),
            ("obstacle_margin", self.obstacle_margin),
            ("max_speed", self.max_speed),
            ("max_accel", self.max_accel),
        ]
    }
}

/// A maneuver goal (the fields of ManeuverGoal); duration 0 = as fast as the limits allow.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    pub s: [Real; 3],
    pub tau: [Real; 3],
    #[serde(default)]
    pub duration: f64,
}

/// Whether `v` (≥ 3 finite vertices) is a convex polygon with non-zero area, in either order.
pub fn is_convex_polygon(v: &[[f64; 2]]) -> bool {
    let n = v.len();
    if n < 3 || v.iter().flatten().any(|x| !x.is_finite()) {
        return false;
    }
    let mut sign = 0.0_f64;
    let mut area = 0.0;
    for i in 0..n {
        let (a, b, c) = (v[i], v[(i + 1) % n], v[(i + 2) % n]);
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        area += a[0] * b[1] - b[0] * a[1];
        if cross != 0.0 {
            if sign != 0.0 && cross.signum() != sign {
                return false;
            }
            sign = cross.signum();
        }
    }
    area.abs() > 0.0
}

/// A whole file: `formation:` and optionally `scenario:`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FormationFile {
    pub formation: FormationSpec,
    #[serde(default)]
    pub scenario: Option<ScenarioSpec>,
    /// Each agent's platform model (top-level `platform:`, [`PlatformSpec`]); default: every
    /// agent the paper's single integrator.
    #[serde(default, skip_serializing_if = "PlatformSpec::is_default")]
    pub platform: PlatformSpec,
}

/// A file holding only a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub scenario: ScenarioSpec,
}

fn read(path: &Path) -> Result<String> {
    std::fs::read_to_string(path)
        .map_err(|e| FormationError::Io { path: path.display().to_string(), message: e.to_string() })
}

impl FormationFile {
    /// Parse YAML text (strict) and validate it.
    pub fn from_yaml(text: &str, origin: &str) -> Result<Self> {
        let file: FormationFile = serde_yaml::from_str(text)
            .map_err(|e| FormationError::Parse { path: origin.to_string(), message: e.to_string() })?;
        file.validate()?;
        Ok(file)
    }

    /// Read and validate a formation file.
    pub fn load(path: &Path) -> Result<Self> {
        Self::from_yaml(&read(path)?, &path.display().to_string())
    }

    /// Read a formation file and, if given, replace its scenario by the one in `scenario_path`
    /// (a file with a `scenario:` section, or a full formation file whose scenario is used).
    pub fn load_with_scenario(path: &Path, scenario_path: Option<&Path>) -> Result<Self> {
        let mut file = Self::load(path)?;
        if let Some(sp) = scenario_path {
            let text = read(sp)?;
            let origin = sp.display().to_string();
            let scenario = match serde_yaml::from_str::<ScenarioFile>(&text) {
                Ok(s) => s.scenario,
                Err(first) => match serde_yaml::from_str::<FormationFile>(&text) {
                    Ok(FormationFile { scenario: Some(s), .. }) => s,
                    _ => return Err(FormationError::Parse { path: origin, message: first.to_string() }),
                },
            };
            file.scenario = Some(scenario);
            file.validate()?;
        }
        Ok(file)
    }

    /// Checks that need no mathematics: ids, references, counts, finiteness (section by
    /// section, in this order; the first failure is returned).
    pub fn validate(&self) -> Result<()> {
        let f = &self.formation;
        let ids = validate_agents(&f.agents)?;
        validate_spares(&f.spares, &ids)?;
        let leaders = validate_leaders(&f.leaders, &ids)?;
        validate_sensing(&f.sensing, &ids, &leaders)?;
        validate_numbers(f)?;
        if let Some(deps) = &f.deps {
            validate_deps(deps, &ids)?;
        }
        let id_list: Vec<AgentId> = ids.iter().copied().collect();
        self.platform.validate(&id_list)?;
        if let Some(s) = &self.scenario {
            validate_scenario(s, &ids)?;
        }
        Ok(())
    }

    /// The file as YAML that [`FormationFile::from_yaml`] reads back to an equal value (numbers
    /// in Rust's shortest round-trip form), preceded by `header` lines as comments.
    pub fn to_yaml(&self, header: &[String]) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        for h in header {
            let _ = writeln!(s, "# {h}");
        }
        if let Some(p) = self.platform.to_yaml_value() {
            let _ = writeln!(s, "platform: {p}");
        }
        write_formation_yaml(&mut s, &self.formation);
        if let Some(sc) = &self.scenario {
            write_scenario_yaml(&mut s, sc);
        }
        s
    }

    /// Agent ids in ascending order.
    pub fn agent_ids(&self) -> Vec<AgentId> {
        let mut v: Vec<AgentId> = self.formation.agents.iter().map(|a| a.id).collect();
        v.sort_unstable();
        v
    }
}

/// A structural error naming `item`.
fn invalid<T>(item: String, message: String) -> Result<T> {
    Err(FormationError::Invalid { item, message })
}

/// `formation.agents`: at least one, ids from 1 and distinct, finite poses. Returns the ids.
fn validate_agents(agents: &[AgentSpec]) -> Result<BTreeSet<AgentId>> {
    if agents.is_empty() {
        return invalid("formation.agents".into(), "no agents".into());
    }
    let mut ids = BTreeSet::new();
    for a in agents {
        if a.id == 0 {
            return invalid(format!("agent {}", a.id), "ids start at 1".into());
        }
        if !ids.insert(a.id) {
            return invalid(format!("agent {}", a.id), "duplicate id".into());
        }
        for (name, v) in [("x", a.x.0), ("y", a.y.0), ("phi", a.phi.0)] {
            if !v.is_finite() {
                return invalid(format!("agent {}", a.id), format!("{name} = {v} is not finite"));
            }
        }
    }
    Ok(ids)
}

/// `formation.spares`: ids from 1, distinct from each other and from the team's, finite poses.
/// (A spare named in `sensing:`, `leaders:`, `deps:`, `platform:` or `scenario:` is an error
/// there: it is not a listed agent.)
fn validate_spares(spares: &[SpareSpec], ids: &BTreeSet<AgentId>) -> Result<()> {
    let mut seen = BTreeSet::new();
    for s in spares {
        let item = format!("formation.spares agent {}", s.id);
        if s.id == 0 {
            return invalid(item, "ids start at 1".into());
        }
        if ids.contains(&s.id) {
            return invalid(item, "is also a member of the team as launched".into());
        }
        if !seen.insert(s.id) {
            return invalid(item, "duplicate id".into());
        }
        let start = s.start_state();
        for (name, v) in [
            ("x", s.x.0),
            ("y", s.y.0),
            ("phi", s.phi.0),
            ("start x", start[0]),
            ("start y", start[1]),
            ("start phi", start[2]),
        ] {
            if !v.is_finite() {
                return invalid(item, format!("{name} = {v} is not finite"));
            }
        }
    }
    Ok(())
}

/// `formation.leaders`: exactly two distinct listed agents. Returns them.
fn validate_leaders(leaders: &[AgentId], ids: &BTreeSet<AgentId>) -> Result<BTreeSet<AgentId>> {
    let mut set = BTreeSet::new();
    for &l in leaders {
        if !ids.contains(&l) {
            return invalid(format!("leader {l}"), "is not a listed agent".into());
        }
        if !set.insert(l) {
            return invalid(format!("leader {l}"), "listed twice".into());
        }
    }
    if set.len() != 2 {
        return invalid(
            "formation.leaders".into(),
            format!(
                "{} leaders given; the method uses exactly two (Lemma leader_selection, DEP-induced graph)",
                set.len()
            ),
        );
    }
    Ok(set)
}

/// `formation.sensing`: every follower, and only followers, senses two distinct other listed agents.
fn validate_sensing(
    sensing: &BTreeMap<AgentId, Vec<AgentId>>,
    ids: &BTreeSet<AgentId>,
    leaders: &BTreeSet<AgentId>,
) -> Result<()> {
    for (&k, sensed) in sensing {
        if !ids.contains(&k) {
            return invalid(format!("sensing of agent {k}"), "agent is not listed".into());
        }
        if leaders.contains(&k) {
            return invalid(
                format!("sensing of agent {k}"),
                "leaders sense no one in this method (they use their absolute pose)".into(),
            );
        }
        if sensed.len() != 2 {
            return invalid(
                format!("follower {k}"),
                format!("senses {} agents {:?}; every follower must sense exactly two", sensed.len(), sensed),
            );
        }
        for &i in sensed {
            if !ids.contains(&i) {
                return invalid(format!("edge ({i}, {k})"), format!("agent {i} is not listed"));
            }
            if i == k {
                return invalid(format!("edge ({i}, {k})"), "an agent cannot sense itself".into());
            }
        }
        if sensed[0] == sensed[1] {
            return invalid(format!("follower {k}"), format!("senses agent {} twice", sensed[0]));
        }
    }
    for &k in ids {
        if !leaders.contains(&k) && !sensing.contains_key(&k) {
            return invalid(
                format!("follower {k}"),
                "has no sensing entry; every follower must sense exactly two agents".into(),
            );
        }
    }
    Ok(())
}

/// θ finite; gains and control rate finite and positive.
fn validate_numbers(f: &FormationSpec) -> Result<()> {
    if let ThetaSpec::Value(t) = f.theta {
        if !t.is_finite() {
            return invalid("formation.theta".into(), format!("{t} is not finite"));
        }
    }
    for (name, v) in [("gains.k_l", f.gains.k_l), ("gains.k_f", f.gains.k_f)] {
        if !(v.is_finite() && v > 0.0) {
            return invalid(format!("formation.{name}"), format!("{v} must be a finite positive number"));
        }
    }
    if !(f.control_rate.is_finite() && f.control_rate > 0.0) {
        return invalid(
            "formation.control_rate".into(),
            format!("{} must be a finite positive rate in Hz", f.control_rate),
        );
    }
    Ok(())
}

/// `formation.deps`: listed agents, at least one inner agent each.
fn validate_deps(deps: &[DepSpec], ids: &BTreeSet<AgentId>) -> Result<()> {
    for (h, d) in deps.iter().enumerate() {
        for &a in d.entries.iter().chain(d.inner.iter()) {
            if !ids.contains(&a) {
                return invalid(format!("deps[{h}]"), format!("agent {a} is not listed"));
            }
        }
        if d.inner.is_empty() {
            return invalid(format!("deps[{h}]"), "a DEP has at least one inner agent".into());
        }
    }
    Ok(())
}

/// The `scenario:` section: headings, table, duration, initial states, obstacles, constraints, goal.
fn validate_scenario(s: &ScenarioSpec, ids: &BTreeSet<AgentId>) -> Result<()> {
    for (k, psi) in &s.initial_headings {
        if !ids.contains(k) {
            return invalid(format!("scenario.initial_headings agent {k}"), "is not a listed agent".into());
        }
        if !psi.0.is_finite() {
            return invalid(format!("scenario.initial_headings agent {k}"), format!("{} is not finite", psi.0));
        }
    }
    validate_table(&s.table)?;
    if let Some(d) = s.duration {
        if !(d.is_finite() && d > 0.0) {
            return invalid("scenario.duration".into(), format!("{d} must be a finite positive number of seconds"));
        }
    }
    validate_initial(&s.initial, ids)?;
    validate_obstacles(&s.obstacles)?;
    if let Some(r) = s.sensing.range {
        if !(r.is_finite() && r > 0.0) {
            return invalid("scenario.sensing.range".into(), format!("{r} must be a finite positive number"));
        }
    }
    if let Some(c) = &s.constraints {
        validate_constraints(c)?;
    }
    if let Some(g) = &s.goal {
        if g.s.iter().chain(g.tau.iter()).any(|x| !x.0.is_finite()) || !(g.duration.is_finite() && g.duration >= 0.0) {
            return invalid("scenario.goal".into(), format!("{g:?}: s, tau must be finite and duration >= 0"));
        }
    }
    Ok(())
}

/// `scenario.table`: not empty, finite, times increasing.
fn validate_table(table: &[TableRow]) -> Result<()> {
    if table.is_empty() {
        return invalid("scenario.table".into(), "empty maneuver table".into());
    }
    let mut last = f64::NEG_INFINITY;
    for (r, row) in table.iter().enumerate() {
        for (c, v) in row.iter().enumerate() {
            if !v.0.is_finite() {
                return invalid(format!("scenario.table row {r} column {c}"), format!("{} is not finite", v.0));
            }
        }
        if row[0].0 <= last {
            return invalid(format!("scenario.table row {r}"), format!("time {} does not increase", row[0].0));
        }
        last = row[0].0;
    }
    Ok(())
}

/// `scenario.initial`: explicit states for exactly the listed agents, finite; or a valid spread.
fn validate_initial(initial: &InitialSpec, ids: &BTreeSet<AgentId>) -> Result<()> {
    match initial {
        InitialSpec::Explicit(map) => {
            for &k in ids {
                match map.get(&k) {
                    None => return invalid(format!("scenario.initial agent {k}"), "missing initial state".into()),
                    Some(v) if v.iter().any(|x| !x.0.is_finite()) => {
                        return invalid(format!("scenario.initial agent {k}"), "not finite".into())
                    }
                    _ => {}
                }
            }
            for k in map.keys() {
                if !ids.contains(k) {
                    return invalid(format!("scenario.initial agent {k}"), "is not a listed agent".into());
                }
            }
        }
        InitialSpec::Random(r) => {
            if !(r.position_spread.is_finite() && r.position_spread >= 0.0) {
                return invalid("scenario.initial.random.position_spread".into(), "must be finite and >= 0".into());
            }
        }
    }
    Ok(())
}

/// `scenario.obstacles`: convex polygons.
fn validate_obstacles(obstacles: &[ObstacleSpec]) -> Result<()> {
    for (k, o) in obstacles.iter().enumerate() {
        if !is_convex_polygon(&o.vertices) {
            return invalid(
                format!("scenario.obstacles[{k}] {:?}", o.name),
                format!(
                    "vertices {:?} are not a convex polygon (>= 3 finite vertices in order, non-zero area)",
                    o.vertices
                ),
            );
        }
    }
    Ok(())
}

/// `scenario.constraints`: each one set is finite and positive.
fn validate_constraints(c: &ConstraintsSpec) -> Result<()> {
    for (name, v) in c.fields() {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return invalid(
                    format!("scenario.constraints.{name}"),
                    format!("{v} must be a finite positive number"),
                );
            }
        }
    }
    Ok(())
}

/// `1, 2, 3`.
fn id_list(v: &[AgentId]) -> String {
    v.iter().map(|a| a.to_string()).collect::<Vec<_>>().join(", ")
}

/// The `formation:` section of [`FormationFile::to_yaml`].
fn write_formation_yaml(s: &mut String, f: &FormationSpec) {
    use std::fmt::Write;
    *s += "formation:\n  agents:\n";
    for a in &f.agents {
        let gps = if a.gps { ", gps: true" } else { "" };
        let _ = writeln!(s, "    - {{ id: {}, x: {}, y: {}, phi: {}{gps} }}", a.id, a.x.0, a.y.0, a.phi.0);
    }
    if !f.spares.is_empty() {
        *s += "  spares:\n";
        for a in &f.spares {
            let gps = if a.gps { ", gps: true" } else { "" };
            let start = match a.start {
                Some([x, y, p]) => format!(", start: [{}, {}, {}]", x.0, y.0, p.0),
                None => String::new(),
            };
            let _ = writeln!(s, "    - {{ id: {}, x: {}, y: {}, phi: {}{gps}{start} }}", a.id, a.x.0, a.y.0, a.phi.0);
        }
    }
    let _ = writeln!(s, "  leaders: [{}]", id_list(&f.leaders));
    *s += "  sensing:\n";
    for (k, v) in &f.sensing {
        let _ = writeln!(s, "    {k}: [{}]", id_list(v));
    }
    if let Some(deps) = &f.deps {
        *s += "  deps:\n";
        for d in deps {
            let _ = writeln!(s, "    - {{ entries: [{}], inner: [{}] }}", id_list(&d.entries), id_list(&d.inner));
        }
    }
    match f.theta {
        ThetaSpec::Value(t) => {
            let _ = writeln!(s, "  theta: {t}");
        }
        ThetaSpec::Auto => *s += "  theta: auto\n",
    }
    let _ = writeln!(s, "  gains: {{ k_l: {}, k_f: {} }}", f.gains.k_l, f.gains.k_f);
    let _ = writeln!(s, "  law: {}", f.law);
    let _ = writeln!(s, "  control_rate: {}", f.control_rate);
}

/// The `scenario:` section of [`FormationFile::to_yaml`].
fn write_scenario_yaml(s: &mut String, sc: &ScenarioSpec) {
    use std::fmt::Write;
    let _ = writeln!(s, "scenario:\n  interpolation: {}\n  table:", sc.interpolation);
    for row in &sc.table {
        let _ = writeln!(s, "    - [{}]", row.iter().map(|x| x.0.to_string()).collect::<Vec<_>>().join(", "));
    }
    if let Some(d) = sc.duration {
        let _ = writeln!(s, "  duration: {d}");
    }
    if !sc.obstacles.is_empty() {
        *s += "  obstacles:\n";
        for o in &sc.obstacles {
            let v: Vec<String> = o.vertices.iter().map(|p| format!("[{}, {}]", p[0], p[1])).collect();
            let name = serde_json::to_string(&o.name).unwrap_or_default();
            let _ = writeln!(s, "    - {{ name: {name}, vertices: [{}] }}", v.join(", "));
        }
    }
    if let Some(c) = &sc.constraints {
        let fields: Vec<String> = c.fields().iter().filter_map(|(k, v)| v.map(|v| format!("{k}: {v}"))).collect();
        let _ = writeln!(s, "  constraints: {{ {} }}", fields.join(", "));
    }
    if let Some(g) = &sc.goal {
        let l = |a: &[Real; 3]| a.iter().map(|x| x.0.to_string()).collect::<Vec<_>>().join(", ");
        let _ = writeln!(s, "  goal: {{ s: [{}], tau: [{}], duration: {} }}", l(&g.s), l(&g.tau), g.duration);
    }
    *s += "  initial:\n";
    match &sc.initial {
        InitialSpec::Random(r) => {
            let _ = writeln!(s, "    random: {{ seed: {}, position_spread: {} }}", r.seed, r.position_spread);
        }
        InitialSpec::Explicit(map) => {
            *s += "    explicit:\n";
            for (k, v) in map {
                let _ = writeln!(s, "      {k}: [{}, {}, {}]", v[0].0, v[1].0, v[2].0);
            }
        }
    }
    if !sc.initial_headings.is_empty() {
        let h: Vec<String> = sc.initial_headings.iter().map(|(k, v)| format!("{k}: {}", v.0)).collect();
        let _ = writeln!(s, "  initial_headings: {{ {} }}", h.join(", "));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_pi_expressions() {
        let pi = std::f64::consts::PI;
        assert_eq!(parse_real("pi/8").unwrap(), pi / 8.0);
        assert_eq!(parse_real("-3*pi/16").unwrap(), -3.0 * pi / 16.0);
        assert_eq!(parse_real("-pi/4").unwrap(), -pi / 4.0);
        assert_eq!(parse_real("0.5").unwrap(), 0.5);
        assert!(parse_real("pie").is_err());
        assert!(parse_real("1/0").is_err());
    }
}
