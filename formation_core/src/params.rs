//! Per-agent parameters (docs/DESIGN.md, "Per-agent parameters"): exactly what agent k needs,
//! nothing about agents it does not sense. Written as ROS 2 parameter YAML, and rebuilt from a
//! flat key → value lookup (ROS parameters) by the nodes.

use std::fmt::Write as _;

use serde::Serialize;

use crate::config::{AgentId, LawKind};
use crate::error::{FormationError, Result};

pub use crate::param_file::ParamValue;

/// Parameters of follower k (C-triple (i, j, k), i = neighbors[0] < j = neighbors[1]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowerParams {
    pub agent_id: AgentId,
    pub law: LawKind,
    pub control_rate: f64,
    pub theta: f64,
    /// The two sensed agents in C-order (i < j).
    pub neighbors: [AgentId; 2],
    /// Diagonal of w_jk (equ_vvc).
    pub w_jk: [f64; 3],
    /// Diagonal of w_ki (equ_vvc).
    pub w_ki: [f64; 3],
    pub k_f: f64,
    /// Diagonal of D_k (gain law uk), θ-frame coordinates.
    pub d: [f64; 3],
    /// L: entry i (r = 1) or a_{r−1}.
    pub sweep_left: AgentId,
    /// true: L sends β; false: L's velocity is used.
    pub sweep_left_is_inner: bool,
    /// R: a_{r+1} or entry j (its velocity is used).
    pub sweep_right: AgentId,
    /// α_r per θ-frame coordinate.
    pub sweep_alpha: [f64; 3],
    /// pivot_r per θ-frame coordinate (non-zero ⇔ leading minors non-zero, Lemma PathG).
    pub sweep_pivot: [f64; 3],
    /// Which DEP (0-based, informational).
    pub dep_index: usize,
    /// r, 1-based position on the DEP's inner path (informational).
    pub dep_position: usize,
}

/// Parameters of leader k.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaderParams {
    pub agent_id: AgentId,
    pub control_rate: f64,
    pub theta: f64,
    /// g̃_k.
    pub nominal: [f64; 3],
    pub k_l: f64,
}

/// Either kind of agent.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "role", rename_all = "snake_case")]
pub enum AgentParams {
    Follower(FollowerParams),
    Leader(LeaderParams),
}

impl AgentParams {
    pub fn agent_id(&self) -> AgentId {
        match self {
            AgentParams::Follower(p) => p.agent_id,
            AgentParams::Leader(p) => p.agent_id,
        }
    }

    pub fn control_rate(&self) -> f64 {
        match self {
            AgentParams::Follower(p) => p.control_rate,
            AgentParams::Leader(p) => p.control_rate,
        }
    }

    /// The ROS 2 parameter file of docs/DESIGN.md (`/**: ros__parameters: ...`).
    pub fn to_ros_params_yaml(&self) -> String {
        let mut s = String::from("/**:\n  ros__parameters:\n");
        let mut kv = |k: &str, v: String| {
            let _ = writeln!(s, "    {k}: {v}");
        };
        match self {
            AgentParams::Follower(p) => {
                kv("agent_id", p.agent_id.to_string());
                kv("role", "follower".into());
                kv("law", p.law.to_string());
                kv("control_rate", fmt_f(p.control_rate));
                kv("theta", fmt_f(p.theta));
                kv("neighbors", format!("[{}, {}]", p.neighbors[0], p.neighbors[1]));
                kv("w_jk", fmt_arr(&p.w_jk));
                kv("w_ki", fmt_arr(&p.w_ki));
                kv("k_f", fmt_f(p.k_f));
                kv("d", fmt_arr(&p.d));
                kv("sweep_left", p.sweep_left.to_string());
                kv("sweep_left_is_inner", p.sweep_left_is_inner.to_string());
                kv("sweep_right", p.sweep_right.to_string());
                kv("sweep_alpha", fmt_arr(&p.sweep_alpha));
                kv("sweep_pivot", fmt_arr(&p.sweep_pivot));
                kv("dep_index", p.dep_index.to_string());
                kv("dep_position", p.dep_position.to_string());
            }
            AgentParams::Leader(p) => {
                kv("agent_id", p.agent_id.to_string());
                kv("role", "leader".into());
                kv("control_rate", fmt_f(p.control_rate));
                kv("theta", fmt_f(p.theta));
                kv("nominal", fmt_arr(&p.nominal));
                kv("k_l", fmt_f(p.k_l));
            }
        }
        s
    }

    /// Build from a lookup, dispatching on the `role` key (`follower` | `leader`).
    pub fn from_lookup(get: &dyn Fn(&str) -> Option<ParamValue>) -> Result<Self> {
        match get_str(get, "role")?.as_str() {
            "follower" => Ok(AgentParams::Follower(FollowerParams::from_lookup(get)?)),
            "leader" => Ok(AgentParams::Leader(LeaderParams::from_lookup(get)?)),
            other => Err(bad("role", format!("`{other}` (expected follower or leader)"))),
        }
    }
}

/// A double that ROS parses as a double (always has `.` or an exponent), round-trip exact.
fn fmt_f(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains('.') || s.contains('e') || s.contains("inf") || s.contains("NaN") {
        s
    } else {
        format!("{s}.0")
    }
}

fn fmt_arr(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| fmt_f(*x)).collect();
    format!("[{}]", parts.join(", "))
}

fn bad(key: &str, message: String) -> FormationError {
    FormationError::Invalid { item: format!("parameter `{key}`"), message }
}

fn need(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<ParamValue> {
    get(key).ok_or_else(|| bad(key, "missing".into()))
}

fn get_f(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<f64> {
    let v = match need(get, key)? {
        ParamValue::Double(v) => v,
        ParamValue::Int(i) => i as f64,
        other => return Err(bad(key, format!("expected a double, got {other:?}"))),
    };
    if !v.is_finite() {
        return Err(bad(key, format!("{v} is not finite")));
    }
    Ok(v)
}

fn get_pos(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<f64> {
    let v = get_f(get, key)?;
    if v <= 0.0 {
        return Err(bad(key, format!("{v} must be positive")));
    }
    Ok(v)
}

fn get_i(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<i64> {
    match need(get, key)? {
        ParamValue::Int(i) => Ok(i),
        other => Err(bad(key, format!("expected an integer, got {other:?}"))),
    }
}

fn get_id(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<AgentId> {
    let i = get_i(get, key)?;
    AgentId::try_from(i).ok().filter(|&id| id >= 1).ok_or_else(|| bad(key, format!("{i} is not an agent id (>= 1)")))
}

fn get_bool(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<bool> {
    match need(get, key)? {
        ParamValue::Bool(b) => Ok(b),
        other => Err(bad(key, format!("expected a bool, got {other:?}"))),
    }
}

fn get_str(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<String> {
    match need(get, key)? {
        ParamValue::Str(s) => Ok(s),
        other => Err(bad(key, format!("expected a string, got {other:?}"))),
    }
}

fn get_arr3(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = match need(get, key)? {
        ParamValue::DoubleArray(v) => v,
        ParamValue::IntArray(v) => v.into_iter().map(|i| i as f64).collect(),
        other => return Err(bad(key, format!("expected 3 doubles, got {other:?}"))),
    };
    if v.len() != 3 {
        return Err(bad(key, format!("expected 3 values, got {}", v.len())));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(bad(key, format!("{x} is not finite")));
    }
    Ok([v[0], v[1], v[2]])
}

fn get_usize(get: &dyn Fn(&str) -> Option<ParamValue>, key: &str) -> Result<usize> {
    let i = get_i(get, key)?;
    usize::try_from(i).map_err(|_| bad(key, format!("{i} must be >= 0")))
}

fn check_role(get: &dyn Fn(&str) -> Option<ParamValue>, want: &str) -> Result<()> {
    match get("role") {
        None => Ok(()),
        Some(ParamValue::Str(s)) if s == want => Ok(()),
        Some(other) => Err(bad("role", format!("{other:?}, expected `{want}`"))),
    }
}

impl FollowerParams {
    /// Build from ROS-style parameters (keys of docs/DESIGN.md); errors name the bad key.
    pub fn from_lookup(get: &dyn Fn(&str) -> Option<ParamValue>) -> Result<Self> {
        check_role(get, "follower")?;
        let agent_id = get_id(get, "agent_id")?;
        let law = get_str(get, "law")?.parse::<LawKind>().map_err(|e| bad("law", e.to_string()))?;
        let neighbors = match need(get, "neighbors")? {
            ParamValue::IntArray(v) if v.len() == 2 => {
                let id = |i: i64| AgentId::try_from(i).ok().filter(|&x| x >= 1);
                match (id(v[0]), id(v[1])) {
                    (Some(a), Some(b)) => [a, b],
                    _ => return Err(bad("neighbors", format!("{v:?} are not agent ids"))),
                }
            }
            other => return Err(bad("neighbors", format!("expected two agent ids, got {other:?}"))),
        };
        let p = FollowerParams {
            agent_id,
            law,
            control_rate: get_pos(get, "control_rate")?,
            theta: get_f(get, "theta")?,
            neighbors,
            w_jk: get_arr3(get, "w_jk")?,
            w_ki: get_arr3(get, "w_ki")?,
            k_f: get_pos(get, "k_f")?,
            d: get_arr3(get, "d")?,
            sweep_left: get_id(get, "sweep_left")?,
            sweep_left_is_inner: get_bool(get, "sweep_left_is_inner")?,
            sweep_right: get_id(get, "sweep_right")?,
            sweep_alpha: get_arr3(get, "sweep_alpha")?,
            sweep_pivot: get_arr3(get, "sweep_pivot")?,
            dep_index: get_usize(get, "dep_index")?,
            dep_position: get_usize(get, "dep_position")?,
        };
        p.validate()?;
        Ok(p)
    }

    /// Consistency: distinct C-ordered neighbours, sweep partners are the neighbours,
    /// W_kk = w_jk + w_ki non-singular (Assumption ass_c), pivots non-zero.
    pub fn validate(&self) -> Result<()> {
        let [i, j] = self.neighbors;
        if i == j || i == self.agent_id || j == self.agent_id {
            return Err(bad(
                "neighbors",
                format!("[{i}, {j}] must be two distinct agents other than {}", self.agent_id),
            ));
        }
        if i > j {
            return Err(bad("neighbors", format!("[{i}, {j}] must be in C-order (i < j)")));
        }
        let l = self.sweep_left;
        let r = self.sweep_right;
        if !((l == i && r == j) || (l == j && r == i)) {
            return Err(bad("sweep_left", format!("sweep partners ({l}, {r}) are not the neighbours [{i}, {j}]")));
        }
        for q in 0..3 {
            if self.w_jk[q] + self.w_ki[q] == 0.0 {
                return Err(bad(
                    "w_jk",
                    format!("w_jk + w_ki = 0 in coordinate {q}: W_kk singular (Assumption ass_c)"),
                ));
            }
            if self.sweep_pivot[q] == 0.0 {
                return Err(bad("sweep_pivot", format!("zero pivot in coordinate {q}")));
            }
        }
        if self.dep_position == 0 {
            return Err(bad("dep_position", "is 1-based".into()));
        }
        Ok(())
    }

    /// Per-coordinate coefficients (c_i, c_j) of the tracking law: c_i = w_jk/(w_jk + w_ki),
    /// c_j = w_ki/(w_jk + w_ki) (equ_mluf, DESIGN.md).
    pub fn coefficients(&self) -> ([f64; 3], [f64; 3]) {
        let mut ci = [0.0; 3];
        let mut cj = [0.0; 3];
        for q in 0..3 {
            let s = self.w_jk[q] + self.w_ki[q];
            ci[q] = self.w_jk[q] / s;
            cj[q] = self.w_ki[q] / s;
        }
        (ci, cj)
    }

    /// (c_L, c_R): the coefficients of the sweep partners L and R.
    pub fn sweep_coefficients(&self) -> ([f64; 3], [f64; 3]) {
        let (ci, cj) = self.coefficients();
        if self.sweep_left == self.neighbors[0] {
            (ci, cj)
        } else {
            (cj, ci)
        }
    }
}

impl LeaderParams {
    /// Build from ROS-style parameters; errors name the bad key.
    pub fn from_lookup(get: &dyn Fn(&str) -> Option<ParamValue>) -> Result<Self> {
        check_role(get, "leader")?;
        Ok(LeaderParams {
            agent_id: get_id(get, "agent_id")?,
            control_rate: get_pos(get, "control_rate")?,
            theta: get_f(get, "theta")?,
            nominal: get_arr3(get, "nominal")?,
            k_l: get_pos(get, "k_l")?,
        })
    }
}

/// Name of the parameter that carries the design fingerprint.
pub const FINGERPRINT_KEY: &str = "design_fingerprint";

/// The design fingerprint: FNV-1a (64 bit) over every agent's parameters (their ROS YAML, exact
/// floats, in id order), top bit cleared so that it is a non-negative ROS int64. Agent r's sweep
/// gains depend on agent r−1's (and the leaders' law on θ and g̃): two agents with different
/// fingerprints run different designs and must not exchange sweep messages. Never 0.
pub fn design_fingerprint<'a>(all: impl IntoIterator<Item = &'a AgentParams>) -> u64 {
    let mut ps: Vec<&AgentParams> = all.into_iter().collect();
    ps.sort_by_key(|p| p.agent_id());
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in ps {
        for b in p.to_ros_params_yaml().bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    (h & (u64::MAX >> 1)).max(1)
}

/// The fingerprint of a whole design (every agent's parameters).
pub fn fingerprint_of(design: &crate::Design) -> Result<u64> {
    let all: Result<Vec<AgentParams>> = design.ids.iter().map(|&id| design.agent_params(id)).collect();
    Ok(design_fingerprint(&all?))
}

impl AgentParams {
    /// [`AgentParams::to_ros_params_yaml`] plus `design_fingerprint: N` (see [`fingerprint_of`]).
    pub fn to_ros_params_yaml_signed(&self, fingerprint: u64) -> String {
        let mut s = self.to_ros_params_yaml();
        let _ = writeln!(s, "    {FINGERPRINT_KEY}: {fingerprint}");
        s
    }
}

/// The fingerprint an agent's parameters carry (0: none, from a file written without it).
pub fn fingerprint_param(get: &dyn Fn(&str) -> Option<ParamValue>) -> Result<u64> {
    match get(FINGERPRINT_KEY) {
        None => Ok(0),
        Some(ParamValue::Int(v)) if v >= 0 => Ok(v as u64),
        Some(other) => Err(bad(FINGERPRINT_KEY, format!("{other:?} (expected a non-negative integer)"))),
    }
}

/// Parse the YAML written by [`AgentParams::to_ros_params_yaml`] (its `/**:` section) into a
/// flat map, with the one params-file reader and typing of [`crate::param_file`] — the nodes'
/// `--params-file` reads the same text the same way.
pub fn parse_ros_params_yaml(text: &str) -> Result<std::collections::BTreeMap<String, ParamValue>> {
    let parse = |message: String| FormationError::Parse { path: "ros params".into(), message };
    let sections =
        crate::param_file::read_params_file(text, &|node| node == "/**").map_err(|e| parse(e.to_string()))?;
    if sections.is_empty() {
        return Err(parse("no `/**: ros__parameters:` mapping".into()));
    }
    Ok(sections.into_iter().flat_map(|s| s.params).collect())
}

/// The parameter keys of an agent's platform (docs/DESIGN.md, "Per-agent parameters"):
/// `platform` (kind), `platform_offset`, `platform_v_max`, `platform_omega_max`,
/// `platform_payload_rate_max`.
pub const PLATFORM_KEYS: [&str; 5] =
    ["platform", "platform_offset", "platform_v_max", "platform_omega_max", "platform_payload_rate_max"];

/// The parameter lines of agent `p`'s platform, to append to its parameter file (nothing for the
/// paper's single integrator without limits: a file without them means exactly that).
pub fn platform_params_yaml(p: &crate::platform::Platform) -> String {
    let mut s = String::new();
    if p.is_trivial() {
        return s;
    }
    let _ = writeln!(s, "    platform: {}", p.kind);
    if p.kind == crate::platform::PlatformKind::DiffDrivePayload {
        let _ = writeln!(s, "    platform_offset: {}", fmt_f(p.offset));
    }
    for (k, v) in [
        ("platform_v_max", p.v_max),
        ("platform_omega_max", p.omega_max),
        ("platform_payload_rate_max", p.payload_rate_max),
    ] {
        if let Some(v) = v {
            let _ = writeln!(s, "    {k}: {}", fmt_f(v));
        }
    }
    s
}

/// Agent `agent`'s platform from its parameters ([`PLATFORM_KEYS`]; absent: the single
/// integrator, no limits). An unknown kind, a non-finite or non-positive value, or a value of
/// the wrong type is an error naming the key and the value.
pub fn platform_from_lookup(
    get: &dyn Fn(&str) -> Option<ParamValue>,
    agent: AgentId,
) -> Result<crate::platform::Platform> {
    use crate::platform::{Platform, PlatformKind};
    let kind = match get("platform") {
        None => PlatformKind::SingleIntegrator,
        Some(ParamValue::Str(s)) => s.parse::<PlatformKind>().map_err(|_| {
            FormationError::from(crate::platform::PlatformError::UnknownKind { agent: Some(agent), value: s.clone() })
        })?,
        Some(other) => return Err(bad("platform", format!("expected a platform kind (string), got {other:?}"))),
    };
    let opt = |key: &str| -> Result<Option<f64>> {
        if get(key).is_none() {
            return Ok(None);
        }
        let v = get_f(get, key)?;
        if v <= 0.0 {
            return Err(bad(key, format!("agent {agent}: {v} must be a finite positive value")));
        }
        Ok(Some(v))
    };
    let mut p = Platform::of_kind(kind);
    if let Some(d) = opt("platform_offset")? {
        p.offset = d;
    }
    p.v_max = opt("platform_v_max")?;
    p.omega_max = opt("platform_omega_max")?;
    p.payload_rate_max = opt("platform_payload_rate_max")?;
    p.validate(agent).map_err(FormationError::from)?;
    Ok(p)
}
