//! Platform models: how the law's single-integrator command reaches a real base (Section
//! "Extension to Complex Dynamics", subsec:complex_dynamic).
//!
//! The law (equ_mluf, (uk), the leader law) commands each agent's formation state
//! g = (p, φ) = (x, y, φ) as a single integrator, ġ = u = (u_x, u_y, ω), world frame. The paper
//! notes the method suits platforms whose position and attitude are actuated independently: a
//! fully actuated base, or a composite platform (a possibly nonholonomic base carrying an
//! independently steerable payload). One model per [`PlatformKind`]:
//!
//! - [`PlatformKind::SingleIntegrator`] — the paper's ġ = u (the default; what the project did
//!   before platforms existed). The command is u itself, world frame.
//! - [`PlatformKind::Omni`] — a holonomic base; the formation attitude is the base yaw, ψ = φ,
//!   and the base takes its REP-103 body-frame twist (eq. P-omni)
//!   `(v_x, v_y) = R(φ)ᵀ (u_x, u_y)`, `ω_z = ω`.
//! - [`PlatformKind::DiffDrivePayload`] — a unicycle base (x_b, y_b, ψ) with forward speed v and
//!   yaw rate ω_b, carrying a payload whose yaw φ (world frame) is turned by its own joint at rate
//!   ω_j relative to the base (φ̇ = ω_b + ω_j). The formation point is the point at distance
//!   d = `offset` ahead of the axle, p = (x_b, y_b) + d (cos ψ, sin ψ). The near-identity map
//!   (Fathian et al. 2021's standard technique; eq. P-dd)
//!   `v = cos ψ u_x + sin ψ u_y`, `ω_b = (−sin ψ u_x + cos ψ u_y) / d`, `ω_j = ω − ω_b`
//!   makes ṗ = v (cos ψ, sin ψ) + d ω_b (−sin ψ, cos ψ) = (u_x, u_y) and φ̇ = ω **exactly** in
//!   continuous time: the formation point is a single integrator, the payload compensates the
//!   base's rotation (the paper's "active compensation for base-induced disturbances").
//!
//! Under a zero-order hold the base receives commands that are constant over a control period
//! h. A rotating base then moves on an arc, so the formation point of an omni or diff-drive
//! platform does not move by h·u per period (it does in the limit h → 0). [`integrate`] is the
//! exact flow of the held command (eq. P-arc), never Euler, so that a simulation of a sampled
//! run shows that difference honestly.
//!
//! Limits (`v_max`, `omega_max`, `payload_rate_max`, none unless set) are enforced by
//! [`saturate`]: the whole command is scaled by one factor c ∈ (0, 1], so the direction of u
//! (position and attitude together) is kept (eq. P-sat).
//!
//! Platform state ([`PlatformState`]): (x, y) the base position (the axle centre of a diff
//! drive; the formation point itself for the other kinds), ψ the base heading, φ the payload yaw
//! (the formation attitude). For the single integrator and the omni base ψ = φ.

use std::collections::BTreeMap;

use nalgebra::{Matrix2, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Deserializer, Serialize};
use thiserror::Error;

use crate::config::{AgentId, InitialSpec, Real};
use crate::error::FormationError;

/// Default offset d of the diff-drive formation point ahead of the axle (m): about a
/// TurtleBot-class base's radius, so the point (or payload mount) is at the front edge.
pub const DEFAULT_OFFSET: f64 = 0.2;
/// Default footprint radius (m): a TurtleBot-class base (0.1–0.22 m) with a margin. It is the
/// planner's safety radius r (eq:collision_constraint) unless the scenario sets one.
pub const DEFAULT_FOOTPRINT_RADIUS: f64 = 0.25;
/// Below this |ω h / 2| the sinc of the arc uses its series (relative error < 1e-18).
const SINC_SERIES_BELOW: f64 = 1e-4;

/// The platform an agent is (serde names `single_integrator`, `omni`, `diff_drive_payload`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlatformKind {
    /// The paper's ġ = u; the command is u, world frame.
    #[default]
    SingleIntegrator,
    /// Holonomic base; formation attitude = base yaw; body-frame twist R(φ)ᵀ u.
    Omni,
    /// Unicycle base with the formation point `offset` ahead of the axle and a payload joint.
    DiffDrivePayload,
}

impl PlatformKind {
    pub const ALL: [PlatformKind; 3] =
        [PlatformKind::SingleIntegrator, PlatformKind::Omni, PlatformKind::DiffDrivePayload];

    /// The serde name.
    pub fn name(self) -> &'static str {
        crate::names::name_of(&self)
    }
}

crate::impl_names!(@display PlatformKind);

/// `single_integrator, omni or diff_drive_payload`.
fn kinds() -> String {
    crate::names::one_of(&PlatformKind::ALL.map(PlatformKind::name))
}

/// The message for a kind that is none of [`PlatformKind::ALL`] (the YAML path names where).
fn unknown_kind(value: &str, every_agent: bool) -> String {
    let scope = if every_agent { " (every agent)" } else { "" };
    format!("kind = `{value}`{scope}: unknown platform kind (expected {})", kinds())
}

/// A `kind:` field: the derived names, with the message of [`unknown_kind`] (docs/DESIGN.md
/// quotes it) instead of serde's.
fn kind_field<'de, D: Deserializer<'de>>(d: D) -> Result<PlatformKind, D::Error> {
    let s = String::deserialize(d)?;
    s.parse().map_err(|_| serde::de::Error::custom(unknown_kind(&s, false)))
}

/// An optional `kind:` field ([`kind_field`]; null is none).
fn optional_kind_field<'de, D: Deserializer<'de>>(d: D) -> Result<Option<PlatformKind>, D::Error> {
    match Option::<String>::deserialize(d)? {
        Some(s) => s.parse().map(Some).map_err(|_| serde::de::Error::custom(unknown_kind(&s, false))),
        None => Ok(None),
    }
}

/// The names of [`PlatformKind`], with the error [`PlatformError::UnknownKind`].
impl std::str::FromStr for PlatformKind {
    type Err = PlatformError;
    fn from_str(s: &str) -> Result<Self, PlatformError> {
        crate::names::parse_name("platform kind", s)
            .map_err(|e| PlatformError::UnknownKind { agent: None, value: e.value })
    }
}

/// Who a platform setting applies to, for messages: one agent or every agent.
fn who(agent: Option<AgentId>) -> String {
    match agent {
        Some(k) => format!("agent {k}"),
        None => "every agent".to_string(),
    }
}

/// A platform setting that is wrong, naming the agent (or "every agent" for the file-wide
/// `platform:`), the field and the value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlatformError {
    #[error("{}: platform.kind = `{value}`: unknown platform kind (expected {})", who(*agent), kinds())]
    UnknownKind { agent: Option<AgentId>, value: String },
    #[error("{}: platform.{field} = {value}: {reason}", who(*agent))]
    Invalid { agent: Option<AgentId>, field: &'static str, value: f64, reason: &'static str },
    #[error("platform.agents.{agent}: agent {agent} is not an agent of this formation")]
    UnknownAgent { agent: AgentId },
}

impl PlatformError {
    /// The agent named (None: every agent).
    pub fn agent(&self) -> Option<AgentId> {
        match self {
            PlatformError::UnknownKind { agent, .. } | PlatformError::Invalid { agent, .. } => *agent,
            PlatformError::UnknownAgent { agent } => Some(*agent),
        }
    }
}

impl From<PlatformError> for FormationError {
    fn from(e: PlatformError) -> Self {
        let (item, message) = match &e {
            PlatformError::UnknownKind { agent, value } => {
                (who(*agent), format!("platform.kind = `{value}`: unknown platform kind (expected {})", kinds()))
            }
            PlatformError::Invalid { agent, field, value, reason } => {
                (who(*agent), format!("platform.{field} = {value}: {reason}"))
            }
            PlatformError::UnknownAgent { agent } => {
                (format!("platform.agents.{agent}"), format!("agent {agent} is not an agent of this formation"))
            }
        };
        FormationError::Invalid { item, message }
    }
}

fn default_offset() -> f64 {
    DEFAULT_OFFSET
}
fn default_footprint_radius() -> f64 {
    DEFAULT_FOOTPRINT_RADIUS
}

/// One agent's platform, every parameter resolved (named defaults for what is not set).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Platform {
    #[serde(default, deserialize_with = "kind_field")]
    pub kind: PlatformKind,
    /// d (m): the diff-drive formation point ahead of the axle ([`DEFAULT_OFFSET`]); used by
    /// `diff_drive_payload` only.
    #[serde(default = "default_offset")]
    pub offset: f64,
    /// Largest base speed (m/s): |u_xy| (single integrator), |(v_x, v_y)| (omni), |v| (diff drive).
    #[serde(default)]
    pub v_max: Option<f64>,
    /// Largest base yaw rate (rad/s): |ω| (single integrator, omni), |ω_b| (diff drive).
    #[serde(default)]
    pub omega_max: Option<f64>,
    /// Largest payload joint rate |ω_j| (rad/s); used by `diff_drive_payload` only.
    #[serde(default)]
    pub payload_rate_max: Option<f64>,
    /// Footprint radius (m): the planner's safety radius r (eq:collision_constraint) unless
    /// the scenario sets one ([`DEFAULT_FOOTPRINT_RADIUS`]).
    #[serde(default = "default_footprint_radius")]
    pub footprint_radius: f64,
}

impl Default for Platform {
    fn default() -> Self {
        Platform {
            kind: PlatformKind::SingleIntegrator,
            offset: DEFAULT_OFFSET,
            v_max: None,
            omega_max: None,
            payload_rate_max: None,
            footprint_radius: DEFAULT_FOOTPRINT_RADIUS,
        }
    }
}

fn positive(agent: Option<AgentId>, field: &'static str, v: f64, reason: &'static str) -> Result<(), PlatformError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(PlatformError::Invalid { agent, field, value: v, reason })
    }
}

impl Platform {
    /// A platform of `kind` with every default.
    pub fn of_kind(kind: PlatformKind) -> Self {
        Platform { kind, ..Default::default() }
    }

    /// The paper's single integrator without limits: the model that changes nothing.
    pub fn is_trivial(&self) -> bool {
        self.kind == PlatformKind::SingleIntegrator && !self.has_limits()
    }

    pub fn has_limits(&self) -> bool {
        self.v_max.is_some() || self.omega_max.is_some() || self.payload_rate_max.is_some()
    }

    /// Every parameter finite and positive; the error names `agent`, the field and the value.
    pub fn validate(&self, agent: AgentId) -> Result<(), PlatformError> {
        fields_valid(
            Some(agent),
            Some(self.offset),
            self.v_max,
            self.omega_max,
            self.payload_rate_max,
            Some(self.footprint_radius),
        )
    }
}

fn fields_valid(
    agent: Option<AgentId>,
    offset: Option<f64>,
    v_max: Option<f64>,
    omega_max: Option<f64>,
    payload_rate_max: Option<f64>,
    footprint_radius: Option<f64>,
) -> Result<(), PlatformError> {
    if let Some(d) = offset {
        positive(agent, "offset", d, "must be a finite positive distance (m)")?;
    }
    for (field, v) in [("v_max", v_max), ("omega_max", omega_max), ("payload_rate_max", payload_rate_max)] {
        if let Some(v) = v {
            positive(agent, field, v, "must be a finite positive limit (omit it for none)")?;
        }
    }
    if let Some(r) = footprint_radius {
        positive(agent, "footprint_radius", r, "must be a finite positive radius (m)")?;
    }
    Ok(())
}

/// Platform settings as written in a file: each field optional (unset = inherited).
///
/// YAML: a kind alone (`omni`) or a mapping
/// `{ kind: diff_drive_payload, offset: 0.3, v_max: 1.0, omega_max: 2.0, payload_rate_max: 3.0,
/// footprint_radius: 0.3 }` with any subset of the fields.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PlatformFields {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kind: Option<PlatformKind>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub offset: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub v_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub omega_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub payload_rate_max: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub footprint_radius: Option<f64>,
}

impl PlatformFields {
    pub fn is_empty(&self) -> bool {
        *self == PlatformFields::default()
    }

    /// `base` with the fields set here replacing its own.
    pub fn apply(&self, base: Platform) -> Platform {
        Platform {
            kind: self.kind.unwrap_or(base.kind),
            offset: self.offset.unwrap_or(base.offset),
            v_max: self.v_max.or(base.v_max),
            omega_max: self.omega_max.or(base.omega_max),
            payload_rate_max: self.payload_rate_max.or(base.payload_rate_max),
            footprint_radius: self.footprint_radius.unwrap_or(base.footprint_radius),
        }
    }

    fn validate(&self, agent: Option<AgentId>) -> Result<(), PlatformError> {
        fields_valid(agent, self.offset, self.v_max, self.omega_max, self.payload_rate_max, self.footprint_radius)
    }

    /// YAML flow text: the kind alone when only it is set, else `{ kind: .., offset: .., .. }`.
    pub fn to_yaml_flow(&self) -> String {
        let mut parts = Vec::new();
        if let Some(k) = self.kind {
            parts.push(format!("kind: {k}"));
        }
        for (name, v) in [
            ("offset", self.offset),
            ("v_max", self.v_max),
            ("omega_max", self.omega_max),
            ("payload_rate_max", self.payload_rate_max),
            ("footprint_radius", self.footprint_radius),
        ] {
            if let Some(v) = v {
                parts.push(format!("{name}: {}", yaml_number(v)));
            }
        }
        match (self.kind, parts.len()) {
            (Some(k), 1) => k.to_string(),
            _ => format!("{{ {} }}", parts.join(", ")),
        }
    }
}

/// A float as YAML reads it back (NaN and ±∞ spelled the YAML way).
fn yaml_number(v: f64) -> String {
    if v.is_nan() {
        ".nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { ".inf" } else { "-.inf" }.into()
    } else {
        v.to_string()
    }
}

/// A kind alone or a mapping of fields (see [`PlatformFields`]).
impl<'de> Deserialize<'de> for PlatformFields {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Map {
            #[serde(default, deserialize_with = "optional_kind_field")]
            kind: Option<PlatformKind>,
            #[serde(default)]
            offset: Option<f64>,
            #[serde(default)]
            v_max: Option<f64>,
            #[serde(default)]
            omega_max: Option<f64>,
            #[serde(default)]
            payload_rate_max: Option<f64>,
            #[serde(default)]
            footprint_radius: Option<f64>,
        }
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PlatformFields;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a platform kind (single_integrator, omni, diff_drive_payload) or a mapping { kind, offset, v_max, omega_max, payload_rate_max, footprint_radius }")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<PlatformFields, E> {
                let kind = s.parse::<PlatformKind>().map_err(|_| E::custom(unknown_kind(s, false)))?;
                Ok(PlatformFields { kind: Some(kind), ..Default::default() })
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, a: A) -> Result<PlatformFields, A::Error> {
                let m = Map::deserialize(serde::de::value::MapAccessDeserializer::new(a))?;
                Ok(PlatformFields {
                    kind: m.kind,
                    offset: m.offset,
                    v_max: m.v_max,
                    omega_max: m.omega_max,
                    payload_rate_max: m.payload_rate_max,
                    footprint_radius: m.footprint_radius,
                })
            }
        }
        d.deserialize_any(V)
    }
}

/// The file's `platform:`: settings for every agent, and per-agent overrides on top.
///
/// ```yaml
/// platform: diff_drive_payload            # every agent, every parameter at its default
/// platform: { kind: diff_drive_payload, offset: 0.3, v_max: 1.0 }
/// platform:
///   kind: diff_drive_payload
///   v_max: 1.0
///   agents:                                # overrides; unset fields inherit from above
///     1: omni
///     4: { offset: 0.25, omega_max: 2.0 }
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PlatformSpec {
    /// Every agent.
    #[serde(flatten)]
    pub all: PlatformFields,
    /// Per agent, applied after `all`.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub agents: BTreeMap<AgentId, PlatformFields>,
}

impl<'de> Deserialize<'de> for PlatformSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Map {
            #[serde(default, deserialize_with = "optional_kind_field")]
            kind: Option<PlatformKind>,
            #[serde(default)]
            offset: Option<f64>,
            #[serde(default)]
            v_max: Option<f64>,
            #[serde(default)]
            omega_max: Option<f64>,
            #[serde(default)]
            payload_rate_max: Option<f64>,
            #[serde(default)]
            footprint_radius: Option<f64>,
            #[serde(default)]
            agents: BTreeMap<AgentId, PlatformFields>,
        }
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = PlatformSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a platform kind (single_integrator, omni, diff_drive_payload) or a mapping { kind, offset, v_max, omega_max, payload_rate_max, footprint_radius, agents }")
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<PlatformSpec, E> {
                let kind = s.parse::<PlatformKind>().map_err(|_| E::custom(unknown_kind(s, true)))?;
                Ok(PlatformSpec {
                    all: PlatformFields { kind: Some(kind), ..Default::default() },
                    agents: BTreeMap::new(),
                })
            }
            fn visit_unit<E: serde::de::Error>(self) -> Result<PlatformSpec, E> {
                Ok(PlatformSpec::default())
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, a: A) -> Result<PlatformSpec, A::Error> {
                let m = Map::deserialize(serde::de::value::MapAccessDeserializer::new(a))?;
                Ok(PlatformSpec {
                    all: PlatformFields {
                        kind: m.kind,
                        offset: m.offset,
                        v_max: m.v_max,
                        omega_max: m.omega_max,
                        payload_rate_max: m.payload_rate_max,
                        footprint_radius: m.footprint_radius,
                    },
                    agents: m.agents,
                })
            }
        }
        d.deserialize_any(V)
    }
}

impl PlatformSpec {
    /// Every agent `kind`, every parameter at its default.
    pub fn of_kind(kind: PlatformKind) -> Self {
        PlatformSpec { all: PlatformFields { kind: Some(kind), ..Default::default() }, agents: BTreeMap::new() }
    }

    /// Nothing set: every agent the default single integrator.
    pub fn is_default(&self) -> bool {
        self.all.is_empty() && self.agents.values().all(PlatformFields::is_empty)
    }

    /// Agent `id`'s platform: defaults, then `all`, then the agent's override.
    pub fn for_agent(&self, id: AgentId) -> Platform {
        let base = self.all.apply(Platform::default());
        match self.agents.get(&id) {
            Some(o) => o.apply(base),
            None => base,
        }
    }

    /// Platforms of `ids` (in that order), each validated; overrides must name listed agents.
    pub fn resolve(&self, ids: &[AgentId]) -> Result<Vec<Platform>, PlatformError> {
        self.validate(ids)?;
        ids.iter().map(|&k| Ok(self.for_agent(k))).collect()
    }

    /// Every setting finite and positive, every override for a listed agent; errors name the
    /// agent ("every agent" for the file-wide settings), the field and the value.
    pub fn validate(&self, ids: &[AgentId]) -> Result<(), PlatformError> {
        self.all.validate(None)?;
        for (&k, o) in &self.agents {
            if !ids.contains(&k) {
                return Err(PlatformError::UnknownAgent { agent: k });
            }
            o.validate(Some(k))?;
        }
        for &k in ids {
            self.for_agent(k).validate(k)?;
        }
        Ok(())
    }

    /// Whether any agent's footprint radius is set in the file (not the default).
    pub fn footprint_declared(&self) -> bool {
        self.all.footprint_radius.is_some() || self.agents.values().any(|o| o.footprint_radius.is_some())
    }

    /// The largest footprint radius over `ids` (the planner's safety radius r by default).
    pub fn footprint_radius(&self, ids: &[AgentId]) -> f64 {
        if ids.is_empty() {
            return self.all.apply(Platform::default()).footprint_radius;
        }
        ids.iter().map(|&k| self.for_agent(k).footprint_radius).fold(0.0, f64::max)
    }

    /// The YAML of `platform:` (without the key), or None when nothing is set.
    pub fn to_yaml_value(&self) -> Option<String> {
        if self.is_default() {
            return None;
        }
        if self.agents.is_empty() {
            return Some(self.all.to_yaml_flow());
        }
        let mut parts = Vec::new();
        let all = self.all.to_yaml_flow();
        if !self.all.is_empty() {
            // the inner fields of `{ .. }` (or `kind: K` for a kind alone)
            let inner = all.strip_prefix("{ ").and_then(|s| s.strip_suffix(" }")).map(str::to_string);
            parts.push(inner.unwrap_or_else(|| format!("kind: {all}")));
        }
        let agents: Vec<String> = self
            .agents
            .iter()
            .filter(|(_, o)| !o.is_empty())
            .map(|(k, o)| format!("{k}: {}", o.to_yaml_flow()))
            .collect();
        if !agents.is_empty() {
            parts.push(format!("agents: {{ {} }}", agents.join(", ")));
        }
        Some(format!("{{ {} }}", parts.join(", ")))
    }
}

/// What a base receives for one control period: REP-103 body frame for `omni` (linear.x,
/// linear.y, angular.z) and `diff_drive_payload` (linear.x = v, linear.y = 0, angular.z = ω_b,
/// `payload_rate` = ω_j, the payload joint's rate relative to the base); the world-frame
/// (u_x, u_y, ω) itself for `single_integrator`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct BaseCommand {
    pub linear_x: f64,
    pub linear_y: f64,
    pub angular_z: f64,
    pub payload_rate: f64,
}

impl BaseCommand {
    fn scaled(&self, c: f64) -> BaseCommand {
        BaseCommand {
            linear_x: c * self.linear_x,
            linear_y: c * self.linear_y,
            angular_z: c * self.angular_z,
            payload_rate: c * self.payload_rate,
        }
    }
}

/// A platform's state: (x, y) the base position (the axle centre of a diff drive, the formation
/// point for the other kinds), ψ the base heading, φ the payload yaw = the formation attitude
/// (all world frame, angles unwrapped). ψ = φ for `single_integrator` and `omni`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PlatformState {
    pub x: f64,
    pub y: f64,
    pub psi: f64,
    pub phi: f64,
}

/// R(a) (2×2 rotation).
fn rot(a: f64) -> Matrix2<f64> {
    let (s, c) = a.sin_cos();
    Matrix2::new(c, -s, s, c)
}

/// sin(a)/a, stable at a → 0.
fn sinc(a: f64) -> f64 {
    if a.abs() < SINC_SERIES_BELOW {
        1.0 - a * a / 6.0
    } else {
        a.sin() / a
    }
}

/// The formation state g = (p, φ) of a platform state (eq. P-point): p = (x_b, y_b) +
/// d (cos ψ, sin ψ) for the diff drive, p = (x, y) otherwise.
pub fn formation_state(p: &Platform, x: &PlatformState) -> Vector3<f64> {
    match p.kind {
        PlatformKind::SingleIntegrator | PlatformKind::Omni => Vector3::new(x.x, x.y, x.phi),
        PlatformKind::DiffDrivePayload => {
            let (s, c) = x.psi.sin_cos();
            Vector3::new(x.x + p.offset * c, x.y + p.offset * s, x.phi)
        }
    }
}

/// The platform state with formation state `g` and base heading `psi` (the inverse of
/// [`formation_state`]); `psi` is used by the diff drive only (ψ = φ for the other kinds).
pub fn platform_state(p: &Platform, g: &Vector3<f64>, psi: f64) -> PlatformState {
    match p.kind {
        PlatformKind::SingleIntegrator | PlatformKind::Omni => PlatformState { x: g.x, y: g.y, psi: g.z, phi: g.z },
        PlatformKind::DiffDrivePayload => {
            let (s, c) = psi.sin_cos();
            PlatformState { x: g.x - p.offset * c, y: g.y - p.offset * s, psi, phi: g.z }
        }
    }
}

/// The base command for the law's u = (u_x, u_y, ω) (world frame) at base heading ψ, before
/// limits: u itself (single integrator); (R(ψ)ᵀ u_xy, ω) with ψ = φ (omni, eq. P-omni);
/// v = cos ψ u_x + sin ψ u_y, ω_b = (−sin ψ u_x + cos ψ u_y)/d, ω_j = ω − ω_b (diff drive,
/// eq. P-dd).
pub fn to_command(p: &Platform, psi: f64, u: &Vector3<f64>) -> BaseCommand {
    match p.kind {
        PlatformKind::SingleIntegrator => {
            BaseCommand { linear_x: u.x, linear_y: u.y, angular_z: u.z, payload_rate: 0.0 }
        }
        PlatformKind::Omni => {
            let b = rot(psi).transpose() * Vector2::new(u.x, u.y);
            BaseCommand { linear_x: b.x, linear_y: b.y, angular_z: u.z, payload_rate: 0.0 }
        }
        PlatformKind::DiffDrivePayload => {
            let (s, c) = psi.sin_cos();
            let v = c * u.x + s * u.y;
            let omega_b = (-s * u.x + c * u.y) / p.offset;
            BaseCommand { linear_x: v, linear_y: 0.0, angular_z: omega_b, payload_rate: u.z - omega_b }
        }
    }
}

/// The formation state's rate ġ = (ṗ, φ̇) that command `c` produces at base heading ψ (the
/// inverse of [`to_command`]): for the diff drive ṗ = v (cos ψ, sin ψ) + d ω_b (−sin ψ, cos ψ),
/// φ̇ = ω_b + ω_j (a `linear_y` is ignored: a unicycle cannot move sideways).
pub fn from_command(p: &Platform, psi: f64, c: &BaseCommand) -> Vector3<f64> {
    match p.kind {
        PlatformKind::SingleIntegrator => Vector3::new(c.linear_x, c.linear_y, c.angular_z),
        PlatformKind::Omni => {
            let w = rot(psi) * Vector2::new(c.linear_x, c.linear_y);
            Vector3::new(w.x, w.y, c.angular_z)
        }
        PlatformKind::DiffDrivePayload => {
            let (s, co) = psi.sin_cos();
            let d = p.offset;
            Vector3::new(
                c.linear_x * co - d * c.angular_z * s,
                c.linear_x * s + d * c.angular_z * co,
                c.angular_z + c.payload_rate,
            )
        }
    }
}

/// A command within the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Saturation {
    pub command: BaseCommand,
    /// The factor c ∈ (0, 1] the command was scaled by (1: within every limit).
    pub scale: f64,
    pub saturated: bool,
}

/// The command scaled by the largest c ∈ (0, 1] that meets every limit (eq. P-sat):
/// c = min(1, v_max/|v|, ω_max/|ω_z|, ω_j,max/|ω_j|), |v| the planar speed of the command. One
/// factor for every component, so the direction of u is kept (the maps are linear in u).
pub fn saturate(p: &Platform, c: &BaseCommand) -> Saturation {
    let speed = match p.kind {
        PlatformKind::DiffDrivePayload => c.linear_x.abs(),
        _ => c.linear_x.hypot(c.linear_y),
    };
    let payload = match p.kind {
        PlatformKind::DiffDrivePayload => c.payload_rate.abs(),
        _ => 0.0,
    };
    let mut scale: f64 = 1.0;
    for (value, limit) in [(speed, p.v_max), (c.angular_z.abs(), p.omega_max), (payload, p.payload_rate_max)] {
        if let Some(l) = limit {
            if value > l {
                scale = scale.min(l / value);
            }
        }
    }
    if scale < 1.0 {
        Saturation { command: c.scaled(scale), scale, saturated: true }
    } else {
        Saturation { command: *c, scale: 1.0, saturated: false }
    }
}

/// [`to_command`] then [`saturate`]: what the base receives for the law's `u` in state `x`;
/// `u_applied` is the formation-state rate it realises (c·u).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Commanded {
    pub command: BaseCommand,
    pub u_applied: Vector3<f64>,
    pub scale: f64,
    pub saturated: bool,
}

/// The base command for the law's `u` in state `x`, within the limits.
pub fn command(p: &Platform, x: &PlatformState, u: &Vector3<f64>) -> Commanded {
    let s = saturate(p, &to_command(p, x.psi, u));
    Commanded { command: s.command, u_applied: u * s.scale, scale: s.scale, saturated: s.saturated }
}

/// The platform state's time derivative under command `c` (continuous time):
/// single integrator ẋ = u; omni (ẋ, ẏ) = R(ψ)(v_x, v_y), ψ̇ = φ̇ = ω_z; diff drive
/// ẋ_b = v cos ψ, ẏ_b = v sin ψ, ψ̇ = ω_b, φ̇ = ω_b + ω_j.
pub fn state_rate(p: &Platform, x: &PlatformState, c: &BaseCommand) -> PlatformState {
    match p.kind {
        PlatformKind::SingleIntegrator => {
            PlatformState { x: c.linear_x, y: c.linear_y, psi: c.angular_z, phi: c.angular_z }
        }
        PlatformKind::Omni => {
            let w = rot(x.psi) * Vector2::new(c.linear_x, c.linear_y);
            PlatformState { x: w.x, y: w.y, psi: c.angular_z, phi: c.angular_z }
        }
        PlatformKind::DiffDrivePayload => {
            let (s, co) = x.psi.sin_cos();
            PlatformState { x: c.linear_x * co, y: c.linear_x * s, psi: c.angular_z, phi: c.angular_z + c.payload_rate }
        }
    }
}

/// The exact state after `h` seconds of the held command `c` (eq. P-arc; not Euler). With
/// Δ = ω_z h the base turns by Δ and moves along the chord of its arc,
/// Δ(x, y) = h sinc(Δ/2) R(ψ + Δ/2) b, b = (v, 0) for the diff drive and the body twist
/// (v_x, v_y) for the omni base (exact as Δ → 0 too: sinc by its series there); the payload
/// turns by (ω_b + ω_j) h. The single integrator moves by h u.
pub fn integrate(p: &Platform, x: &PlatformState, c: &BaseCommand, h: f64) -> PlatformState {
    match p.kind {
        PlatformKind::SingleIntegrator => PlatformState {
            x: x.x + h * c.linear_x,
            y: x.y + h * c.linear_y,
            psi: x.phi + h * c.angular_z,
            phi: x.phi + h * c.angular_z,
        },
        PlatformKind::Omni | PlatformKind::DiffDrivePayload => {
            let delta = c.angular_z * h;
            let body = match p.kind {
                PlatformKind::Omni => Vector2::new(c.linear_x, c.linear_y),
                _ => Vector2::new(c.linear_x, 0.0),
            };
            let chord = rot(x.psi + 0.5 * delta) * body * (h * sinc(0.5 * delta));
            let psi = x.psi + delta;
            let phi = match p.kind {
                PlatformKind::Omni => psi,
                _ => x.phi + (c.angular_z + c.payload_rate) * h,
            };
            PlatformState { x: x.x + chord.x, y: x.y + chord.y, psi, phi }
        }
    }
}

/// Initial base headings ψ_k(0), agents in the order of `ids` (ascending), `g0` their initial
/// formation states: `given` (e.g. `scenario.initial_headings`) where set; otherwise, for a
/// random initial state with seed s, ψ = π(2u − 1) ∈ [−π, π) with one u = `rng.gen::<f64>()`
/// per agent in ascending id order from `ChaCha8Rng::seed_from_u64(s)` switched to stream 1
/// (`set_stream(1)`; stream 0 draws the states, crate::initial), so headings never change the
/// states; for explicit initial states ψ = φ(0) (payload joint at zero). The draw is made for
/// every agent whether or not its heading is given or used.
pub fn initial_headings(
    ids: &[AgentId],
    g0: &[Vector3<f64>],
    initial: &InitialSpec,
    given: &BTreeMap<AgentId, Real>,
) -> Vec<f64> {
    assert_eq!(ids.len(), g0.len(), "initial_headings: ids and g0 differ in length");
    let drawn: Vec<f64> = match initial {
        InitialSpec::Random(r) => {
            let mut rng = ChaCha8Rng::seed_from_u64(r.seed);
            rng.set_stream(1);
            let pi = std::f64::consts::PI;
            ids.iter().map(|_| pi * (2.0 * rng.gen::<f64>() - 1.0)).collect()
        }
        InitialSpec::Explicit(_) => g0.iter().map(|g| g.z).collect(),
    };
    ids.iter().zip(drawn).map(|(k, psi)| given.get(k).map_or(psi, |r| r.0)).collect()
}

/// Initial platform states: the formation states `g0` (as for a single integrator) with the
/// bases behind them at `headings` ([`platform_state`]).
pub fn initial_platform_states(platforms: &[Platform], g0: &[Vector3<f64>], headings: &[f64]) -> Vec<PlatformState> {
    platforms.iter().zip(g0).zip(headings).map(|((p, g), &psi)| platform_state(p, g, psi)).collect()
}

/// Every agent's platform and initial platform state for a run: `spec` resolved for `ids`
/// (ascending), the formation states `g0` (crate::initial) and the headings of
/// [`initial_headings`] from `scenario`. The centralized simulator and the world node call
/// this one function, so both start bit-identically.
pub fn initial_platforms(
    spec: &PlatformSpec,
    ids: &[AgentId],
    g0: &[Vector3<f64>],
    scenario: &crate::config::ScenarioSpec,
) -> Result<(Vec<Platform>, Vec<PlatformState>), PlatformError> {
    let platforms = spec.resolve(ids)?;
    let headings = initial_headings(ids, g0, &scenario.initial, &scenario.initial_headings);
    let states = initial_platform_states(&platforms, g0, &headings);
    Ok((platforms, states))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sinc_is_continuous_at_the_series_switch() {
        let a = SINC_SERIES_BELOW;
        assert!((sinc(a * (1.0 - 1e-12)) - a.sin() / a).abs() < 5e-16);
        assert_eq!(sinc(0.0), 1.0);
    }

    #[test]
    fn kind_names() {
        for k in PlatformKind::ALL {
            assert_eq!(k.name().parse::<PlatformKind>().unwrap(), k);
        }
        assert!("tank".parse::<PlatformKind>().unwrap_err().to_string().contains("`tank`"));
    }
}
