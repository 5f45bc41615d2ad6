//! ROS 2 parameters: the [`ParamValue`] type, YAML typing, `--params-file` loading with node-name
//! matching, and typed access ([`Params::get_f64`] …).
//!
//! Typing follows the ROS 2 YAML rules: `1` is an integer, `1.0` / `1e3` a double, `true` /
//! `false` a bool, anything else a string (quote it to force a string: `'1'`), `[1.0, 2.0]` a
//! double array, `[1, 2]` an integer array, `[true, false]` a bool array, `[a, b]` a string array.
//! Two leniencies (ROS itself is stricter): an integer is accepted where a double is asked for,
//! and a mixed integer/double list is a double array. Empty lists `[]` are accepted by every
//! array getter.
//!
//! Params-file node matching follows rclcpp: a section key is a fully qualified node name, a key
//! without a leading `/` gets one (so `agent_node:` matches only `/agent_node`), `*` matches one
//! name token (or part of one), `**` any number of tokens (`/**` = every node,
//! `/**/agent_node` = `agent_node` in any namespace). Nested section keys are joined
//! (`/agent_3:` → `agent_node:` → `ros__parameters:`). Later matching sections, later files, and
//! finally `-p` arguments override earlier ones.

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
};

use crate::error::{Error, ParamSource, ParamValueError, ParamsFileProblem, Result};

/// A ROS 2 parameter value. The first six variants are the same as
/// `formation_core::params::ParamValue`; ROS also has bool and string arrays.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Int(i64),
    Double(f64),
    Str(String),
    DoubleArray(Vec<f64>),
    IntArray(Vec<i64>),
    BoolArray(Vec<bool>),
    StrArray(Vec<String>),
}

impl ParamValue {
    /// The ROS type name, for messages ("double", "integer array", …).
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Bool(_) => "bool",
            ParamValue::Int(_) => "integer",
            ParamValue::Double(_) => "double",
            ParamValue::Str(_) => "string",
            ParamValue::DoubleArray(_) => "double array",
            ParamValue::IntArray(_) => "integer array",
            ParamValue::BoolArray(_) => "bool array",
            ParamValue::StrArray(_) => "string array",
        }
    }

    /// The value as JSON (for [`Params::typed`]): numbers, strings, bools and arrays of them.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::Value as J;
        // non-finite doubles (YAML `.inf`, `.nan`) as their YAML spelling: JSON has no number for
        // them; [`double`] reads both forms back
        let num = |x: f64| {
            serde_json::Number::from_f64(x).map_or_else(|| J::String(yaml_float_name(x).to_string()), J::Number)
        };
        match self {
            ParamValue::Bool(b) => J::Bool(*b),
            ParamValue::Int(i) => J::from(*i),
            ParamValue::Double(x) => num(*x),
            ParamValue::Str(s) => J::String(s.clone()),
            ParamValue::DoubleArray(v) => J::Array(v.iter().map(|&x| num(x)).collect()),
            ParamValue::IntArray(v) => J::Array(v.iter().map(|&i| J::from(i)).collect()),
            ParamValue::BoolArray(v) => J::Array(v.iter().map(|&b| J::Bool(b)).collect()),
            ParamValue::StrArray(v) => J::Array(v.iter().map(|s| J::String(s.clone())).collect()),
        }
    }

    /// Type and value, for messages: `string "fast"`.
    pub fn describe(&self) -> String {
        match self {
            ParamValue::Str(s) => format!("string {s:?}"),
            other => format!("{} {}", other.type_name(), other),
        }
    }

    /// Parse a `-p name:=VALUE` value with the ROS YAML rules.
    pub fn parse_cli(text: &str) -> std::result::Result<ParamValue, ParamValueError> {
        if text.trim().is_empty() {
            return Ok(ParamValue::Str(text.to_string()));
        }
        let t = text.trim();
        let digits = t.strip_prefix(['-', '+']).unwrap_or(t);
        if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) && t.parse::<i64>().is_err() {
            return Err(ParamValueError::IntegerOverflow { text: t.to_string() });
        }
        let v: serde_yaml::Value = serde_yaml::from_str(text).map_err(ParamValueError::NotYaml)?;
        ParamValue::from_yaml(&v)
    }

    /// Convert a YAML node (scalar or flat list) to a parameter value.
    pub fn from_yaml(v: &serde_yaml::Value) -> std::result::Result<ParamValue, ParamValueError> {
        use serde_yaml::Value as Y;
        match v {
            Y::Bool(b) => Ok(ParamValue::Bool(*b)),
            Y::Number(n) => number(n),
            Y::String(s) => Ok(ParamValue::Str(s.clone())),
            Y::Null => Err(ParamValueError::Null),
            Y::Tagged(t) => ParamValue::from_yaml(&t.value),
            Y::Mapping(_) => Err(ParamValueError::Mapping),
            Y::Sequence(seq) => {
                let items: Vec<ParamValue> = seq
                    .iter()
                    .map(|x| match x {
                        Y::Sequence(_) | Y::Mapping(_) => Err(ParamValueError::NestedInList),
                        other => ParamValue::from_yaml(other),
                    })
                    .collect::<std::result::Result<_, _>>()?;
                array(items)
            }
        }
    }

    /// As f64 (accepts Int).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Double(x) => Some(*x),
            ParamValue::Int(i) => Some(*i as f64),
            _ => None,
        }
    }
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            ParamValue::Int(i) => Some(*i),
            _ => None,
        }
    }
    pub fn as_bool(&self) -> Option<bool> {
        match self {
            ParamValue::Bool(b) => Some(*b),
            _ => None,
        }
    }
    pub fn as_str(&self) -> Option<&str> {
        match self {
            ParamValue::Str(s) => Some(s),
            _ => None,
        }
    }
    /// As `Vec<f64>` (accepts an integer array and any empty array).
    pub fn as_f64_array(&self) -> Option<Vec<f64>> {
        match self {
            ParamValue::DoubleArray(v) => Some(v.clone()),
            ParamValue::IntArray(v) => Some(v.iter().map(|&i| i as f64).collect()),
            ParamValue::BoolArray(v) if v.is_empty() => Some(vec![]),
            ParamValue::StrArray(v) if v.is_empty() => Some(vec![]),
            _ => None,
        }
    }
    /// As `Vec<i64>` (accepts any empty array).
    pub fn as_i64_array(&self) -> Option<Vec<i64>> {
        match self {
            ParamValue::IntArray(v) => Some(v.clone()),
            ParamValue::DoubleArray(v) if v.is_empty() => Some(vec![]),
            ParamValue::BoolArray(v) if v.is_empty() => Some(vec![]),
            ParamValue::StrArray(v) if v.is_empty() => Some(vec![]),
            _ => None,
        }
    }

    /// Convert to ros2-client's value (to declare it on the node).
    pub fn to_ros(&self) -> ros2_client::ParameterValue {
        use ros2_client::ParameterValue as R;
        match self.clone() {
            ParamValue::Bool(b) => R::Boolean(b),
            ParamValue::Int(i) => R::Integer(i),
            ParamValue::Double(x) => R::Double(x),
            ParamValue::Str(s) => R::String(s),
            ParamValue::DoubleArray(v) => R::DoubleArray(v),
            ParamValue::IntArray(v) => R::IntegerArray(v),
            ParamValue::BoolArray(v) => R::BooleanArray(v),
            ParamValue::StrArray(v) => R::StringArray(v),
        }
    }
}

impl std::fmt::Display for ParamValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        fn list<T: std::fmt::Debug>(f: &mut std::fmt::Formatter<'_>, v: &[T]) -> std::fmt::Result {
            write!(f, "[")?;
            for (i, x) in v.iter().enumerate() {
                if i > 0 {
                    write!(f, ", ")?;
                }
                write!(f, "{x:?}")?;
            }
            write!(f, "]")
        }
        match self {
            ParamValue::Bool(b) => write!(f, "{b}"),
            ParamValue::Int(i) => write!(f, "{i}"),
            ParamValue::Double(x) => write!(f, "{x:?}"),
            ParamValue::Str(s) => write!(f, "{s}"),
            ParamValue::DoubleArray(v) => list(f, v),
            ParamValue::IntArray(v) => list(f, v),
            ParamValue::BoolArray(v) => list(f, v),
            ParamValue::StrArray(v) => list(f, v),
        }
    }
}

fn number(n: &serde_yaml::Number) -> std::result::Result<ParamValue, ParamValueError> {
    if let Some(i) = n.as_i64() {
        Ok(ParamValue::Int(i))
    } else if n.is_f64() {
        Ok(ParamValue::Double(n.as_f64().unwrap_or(f64::NAN)))
    } else {
        Err(ParamValueError::IntegerOverflow { text: n.to_string() })
    }
}

fn array(items: Vec<ParamValue>) -> std::result::Result<ParamValue, ParamValueError> {
    if items.is_empty() {
        return Ok(ParamValue::DoubleArray(vec![]));
    }
    if items.iter().all(|x| matches!(x, ParamValue::Int(_))) {
        return Ok(ParamValue::IntArray(items.iter().filter_map(ParamValue::as_i64).collect()));
    }
    if items.iter().all(|x| matches!(x, ParamValue::Int(_) | ParamValue::Double(_))) {
        return Ok(ParamValue::DoubleArray(items.iter().filter_map(ParamValue::as_f64).collect()));
    }
    if items.iter().all(|x| matches!(x, ParamValue::Bool(_))) {
        return Ok(ParamValue::BoolArray(items.iter().filter_map(ParamValue::as_bool).collect()));
    }
    if items.iter().all(|x| matches!(x, ParamValue::Str(_))) {
        return Ok(ParamValue::StrArray(items.iter().filter_map(|x| x.as_str().map(str::to_string)).collect()));
    }
    Err(ParamValueError::MixedList { kinds: items.iter().map(ParamValue::type_name).collect() })
}

/// One parameter: its value and where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamEntry {
    pub value: ParamValue,
    pub source: ParamSource,
}

/// The parameters of one node, after files and `-p` overrides are merged.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Params {
    map: BTreeMap<String, ParamEntry>,
}

macro_rules! getter {
    ($get:ident, $get_or:ident, $ty:ty, $conv:expr, $expected:expr) => {
        #[doc = concat!("The parameter as ", $expected, "; error if missing or of another type.")]
        pub fn $get(&self, name: &str) -> Result<$ty> {
            match self.map.get(name) {
                None => Err(Error::MissingParam { name: name.to_string(), expected: $expected }),
                Some(e) => ($conv)(&e.value).ok_or_else(|| self.type_error(name, $expected, e)),
            }
        }
        #[doc = concat!("The parameter as ", $expected, ", `default` if missing; error if of another type.")]
        pub fn $get_or(&self, name: &str, default: $ty) -> Result<$ty> {
            match self.map.get(name) {
                None => Ok(default),
                Some(e) => ($conv)(&e.value).ok_or_else(|| self.type_error(name, $expected, e)),
            }
        }
    };
}

impl Params {
    pub fn new() -> Self {
        Self::default()
    }

    /// Merge params files (in order) and then `-p` overrides for the node `node_fqn`
    /// (e.g. `/agent_3/agent_node`).
    pub fn resolve(node_fqn: &str, files: &[PathBuf], overrides: &[(String, ParamValue)]) -> Result<Params> {
        let mut p = Params::new();
        for f in files {
            p.load_file(f, node_fqn)?;
        }
        for (name, value) in overrides {
            p.map.insert(name.clone(), ParamEntry { value: value.clone(), source: ParamSource::CommandLine });
        }
        Ok(p)
    }

    /// Read one params file and merge the sections that match `node_fqn`.
    pub fn load_file(&mut self, path: &Path, node_fqn: &str) -> Result<()> {
        let text =
            std::fs::read_to_string(path).map_err(|source| Error::ParamsFileIo { path: path.to_path_buf(), source })?;
        self.load_str(&text, path, node_fqn)
    }

    /// Like [`Self::load_file`] with the file's text given; `path` is only used in messages.
    pub fn load_str(&mut self, text: &str, path: &Path, node_fqn: &str) -> Result<()> {
        let ferr = |reason: ParamsFileProblem| Error::ParamsFileFormat { path: path.to_path_buf(), reason };
        let doc: serde_yaml::Value = serde_yaml::from_str(text).map_err(|e| ferr(ParamsFileProblem::NotYaml(e)))?;
        let root = match doc {
            serde_yaml::Value::Null => return Ok(()), // empty file
            serde_yaml::Value::Mapping(m) => m,
            _ => return Err(ferr(ParamsFileProblem::TopLevelNotMapping)),
        };
        let mut sections = Vec::new();
        collect_sections(&root, "", &mut sections).map_err(ferr)?;
        for (node_key, params) in sections {
            if !node_pattern_matches(&node_key, node_fqn) {
                continue;
            }
            let mut flat = Vec::new();
            flatten(params, "", &mut flat).map_err(|problem| {
                ferr(ParamsFileProblem::InSection { section: node_key.clone(), problem: Box::new(problem) })
            })?;
            for (name, yv) in flat {
                let value = ParamValue::from_yaml(yv).map_err(|e| Error::BadParamValue {
                    name: name.clone(),
                    source_desc: ParamSource::File(path.to_path_buf()),
                    reason: e.to_string(),
                })?;
                self.map.insert(name, ParamEntry { value, source: ParamSource::File(path.to_path_buf()) });
            }
        }
        Ok(())
    }

    /// Set (or replace) a value.
    pub fn set(&mut self, name: &str, value: ParamValue) {
        self.map.insert(name.to_string(), ParamEntry { value, source: ParamSource::Program });
    }

    pub fn get(&self, name: &str) -> Option<&ParamValue> {
        self.map.get(name).map(|e| &e.value)
    }
    pub fn entry(&self, name: &str) -> Option<&ParamEntry> {
        self.map.get(name)
    }
    pub fn contains(&self, name: &str) -> bool {
        self.map.contains_key(name)
    }
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.map.keys().map(String::as_str)
    }
    pub fn iter(&self) -> impl Iterator<Item = (&str, &ParamValue)> {
        self.map.iter().map(|(k, e)| (k.as_str(), &e.value))
    }
    pub fn len(&self) -> usize {
        self.map.len()
    }
    pub fn is_empty(&self) -> bool {
        self.map.is_empty()
    }

    getter!(get_f64, get_f64_or, f64, ParamValue::as_f64, "double");
    getter!(get_i64, get_i64_or, i64, ParamValue::as_i64, "integer");
    getter!(get_bool, get_bool_or, bool, ParamValue::as_bool, "bool");
    getter!(get_string, get_string_or, String, |v: &ParamValue| v.as_str().map(str::to_string), "string");
    getter!(get_f64_array, get_f64_array_or, Vec<f64>, ParamValue::as_f64_array, "double array");
    getter!(get_i64_array, get_i64_array_or, Vec<i64>, ParamValue::as_i64_array, "integer array");

    fn type_error(&self, name: &str, expected: &'static str, e: &ParamEntry) -> Error {
        Error::ParamType { name: name.to_string(), expected, found: e.value.describe(), source_desc: e.source.clone() }
    }

    /// The parameters as one typed struct `T` (serde; give it `#[serde(deny_unknown_fields)]` and
    /// named defaults), parsed once: an unknown name, a value of another type or a missing
    /// required one is an error naming the node, the parameter and where it was set. Integers
    /// are accepted where a double is expected (as `-p rate:=100`), not the other way round.
    pub fn typed<T: serde::de::DeserializeOwned>(&self, node: &str) -> Result<T> {
        self.typed_except(node, &|_| false)
    }

    /// [`Self::typed`] over the parameters whose name `skip` does not take (those another part
    /// of the node reads: `core_params::ParamAudit`).
    pub fn typed_except<T: serde::de::DeserializeOwned>(&self, node: &str, skip: &dyn Fn(&str) -> bool) -> Result<T> {
        let map: serde_json::Map<String, serde_json::Value> =
            self.map.iter().filter(|(k, _)| !skip(k)).map(|(k, e)| (k.clone(), e.value.to_json())).collect();
        serde_path_to_error::deserialize(serde_json::Value::Object(map)).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            // serde names an unknown field in its message, not in the path
            let name = match inner.strip_prefix("unknown field `").and_then(|r| r.split('`').next()) {
                Some(unknown) => unknown.to_string(),
                None if path != "." => path,
                None => {
                    inner.strip_prefix("missing field `").and_then(|r| r.split('`').next()).unwrap_or("?").to_string()
                }
            };
            let source_desc = self.map.get(&name).map(|e| e.source.clone());
            Error::ParamStruct { node: node.to_string(), name, source_desc, reason: inner }
        })
    }

    /// A lookup closure `name -> Option<ParamValue>` (clones the value).
    pub fn lookup(&self) -> impl Fn(&str) -> Option<ParamValue> + '_ {
        move |name| self.get(name).cloned()
    }

    /// A lookup closure converting with `convert`, e.g. to `formation_core::params::ParamValue`:
    ///
    /// ```text
    /// let lookup = params.as_lookup(|v| Some(match v {
    ///     ParamValue::Bool(b) => core::ParamValue::Bool(*b),
    ///     ParamValue::Int(i) => core::ParamValue::Int(*i),
    ///     ParamValue::Double(x) => core::ParamValue::Double(*x),
    ///     ParamValue::Str(s) => core::ParamValue::Str(s.clone()),
    ///     ParamValue::DoubleArray(v) => core::ParamValue::DoubleArray(v.clone()),
    ///     ParamValue::IntArray(v) => core::ParamValue::IntArray(v.clone()),
    ///     _ => return None,
    /// }));
    /// let fp = FollowerParams::from_lookup(&lookup)?;
    /// ```
    pub fn as_lookup<'a, T>(
        &'a self,
        convert: impl Fn(&ParamValue) -> Option<T> + 'a,
    ) -> impl Fn(&str) -> Option<T> + 'a {
        move |name| self.get(name).and_then(&convert)
    }
}

fn yaml_float_name(x: f64) -> &'static str {
    if x.is_nan() {
        ".nan"
    } else if x > 0.0 {
        ".inf"
    } else {
        "-.inf"
    }
}

/// `#[serde(deserialize_with = "formation_node::params::double")]` for an `f64` parameter field:
/// a number, or a non-finite double (`.inf`, `-.inf`, `.nan`), so that the field's own check can
/// name the value ("max_speed: .inf" is a valid "no limit"; "rate: .nan" is rejected by the node).
pub fn double<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    #[derive(serde::Deserialize)]
    #[serde(untagged)]
    enum Num {
        N(f64),
        S(String),
    }
    match <Num as serde::Deserialize>::deserialize(d)? {
        Num::N(x) => Ok(x),
        Num::S(s) => match s.as_str() {
            ".nan" => Ok(f64::NAN),
            ".inf" => Ok(f64::INFINITY),
            "-.inf" => Ok(f64::NEG_INFINITY),
            other => Err(serde::de::Error::custom(format!("expected a double, found string {other:?}"))),
        },
    }
}

/// [`double`] for an `Option<f64>` field (absent = `None`; use with `#[serde(default)]`).
pub fn opt_double<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Option<f64>, D::Error> {
    double(d).map(Some)
}

/// Walk the document: keys until `ros__parameters` form the node name.
fn collect_sections<'a>(
    m: &'a serde_yaml::Mapping,
    prefix: &str,
    out: &mut Vec<(String, &'a serde_yaml::Mapping)>,
) -> std::result::Result<(), ParamsFileProblem> {
    for (k, v) in m {
        let key = yaml_key(k)?;
        if key == "ros__parameters" {
            if prefix.is_empty() {
                return Err(ParamsFileProblem::ParametersWithoutNode);
            }
            match v {
                serde_yaml::Value::Mapping(pm) => out.push((prefix.to_string(), pm)),
                serde_yaml::Value::Null => {}
                _ => return Err(ParamsFileProblem::ParametersNotMapping { node: prefix.to_string() }),
            }
            continue;
        }
        let name = if prefix.is_empty() {
            key.clone()
        } else {
            format!("{}/{}", prefix.trim_end_matches('/'), key.trim_start_matches('/'))
        };
        match v {
            serde_yaml::Value::Mapping(sub) => collect_sections(sub, &name, out)?,
            serde_yaml::Value::Null => {}
            _ => return Err(ParamsFileProblem::NodeNotMapping { key: name }),
        }
    }
    Ok(())
}

fn flatten<'a>(
    m: &'a serde_yaml::Mapping,
    prefix: &str,
    out: &mut Vec<(String, &'a serde_yaml::Value)>,
) -> std::result::Result<(), ParamsFileProblem> {
    for (k, v) in m {
        let key = yaml_key(k)?;
        let name = if prefix.is_empty() { key } else { format!("{prefix}.{key}") };
        match v {
            serde_yaml::Value::Mapping(sub) => flatten(sub, &name, out)?,
            other => out.push((name, other)),
        }
    }
    Ok(())
}

fn yaml_key(k: &serde_yaml::Value) -> std::result::Result<String, ParamsFileProblem> {
    match k {
        serde_yaml::Value::String(s) => Ok(s.clone()),
        serde_yaml::Value::Number(n) => Ok(n.to_string()),
        serde_yaml::Value::Bool(b) => Ok(b.to_string()),
        other => Err(ParamsFileProblem::UnsupportedKey { key: other.clone() }),
    }
}

/// Does a params-file section key (`/**`, `/ns/node`, `node`, `/**/node`, `/agent_*/agent_node`)
/// match the fully qualified node name?
pub fn node_pattern_matches(pattern: &str, node_fqn: &str) -> bool {
    let pattern = if pattern.starts_with('/') { pattern.to_string() } else { format!("/{pattern}") };
    let p: Vec<&str> = pattern.split('/').filter(|s| !s.is_empty()).collect();
    let n: Vec<&str> = node_fqn.split('/').filter(|s| !s.is_empty()).collect();
    match_tokens(&p, &n)
}

fn match_tokens(p: &[&str], n: &[&str]) -> bool {
    match p.first() {
        None => n.is_empty(),
        Some(&"**") => (0..=n.len()).any(|skip| match_tokens(&p[1..], &n[skip..])),
        Some(tok) => !n.is_empty() && glob(tok.as_bytes(), n[0].as_bytes()) && match_tokens(&p[1..], &n[1..]),
    }
}

/// `*` matches any run of characters inside one token.
fn glob(p: &[u8], s: &[u8]) -> bool {
    match p.first() {
        None => s.is_empty(),
        Some(b'*') => (0..=s.len()).any(|i| glob(&p[1..], &s[i..])),
        Some(c) => s.first() == Some(c) && glob(&p[1..], &s[1..]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_and_file_errors_keep_their_texts() {
        let e = |t: &str| ParamValue::parse_cli(t).unwrap_err().to_string();
        assert_eq!(e("99999999999999999999"), "integer 99999999999999999999 does not fit in a 64-bit signed integer");
        assert_eq!(e("~"), "empty (null) value is not a ROS parameter value");
        assert_eq!(e("{a: 1}"), "a mapping is not a parameter value (nested keys are only allowed in params files)");
        assert_eq!(e("[1, [2]]"), "nested lists / mappings inside a list are not ROS parameter values");
        assert_eq!(e("[1, a, true]"), "a list must hold one type, found a mix of integer, string, bool");
        let f = |text: &str| Params::new().load_str(text, Path::new("p.yaml"), "/n").unwrap_err().to_string();
        let file = "parameters file p.yaml: ";
        assert_eq!(f("- 1"), format!("{file}top level must be a mapping of node names"));
        assert_eq!(
            f("ros__parameters: {}"),
            format!("{file}'ros__parameters' must be under a node name (e.g. '/**:')")
        );
        assert_eq!(
            f("n: 3"),
            format!("{file}'n' must contain 'ros__parameters:' (found a value instead of a mapping)")
        );
        assert_eq!(f("n: {ros__parameters: 3}"), format!("{file}'n: ros__parameters' must be a mapping"));
        assert!(f("a: [").starts_with(&format!("{file}not valid YAML: ")));
        let v = Params::new().load_str("/n: {ros__parameters: {x: ~}}", Path::new("p.yaml"), "/n").unwrap_err();
        assert_eq!(v.to_string(), "parameter 'x' from file p.yaml: empty (null) value is not a ROS parameter value");
    }
}
