//! ROS 2 parameters: the [`ParamValue`] type, YAML typing, `--params-file` loading with node-name
//! matching, and typed access ([`Params::get_f64`] …).
//!
//! The value type, its YAML typing and the params-file reader (sections, node-name matching)
//! are `formation_core::param_file`'s, the one of the project; this module merges the files and
//! the `-p` arguments of one node and keeps where each value came from. Later matching sections,
//! later files, and finally `-p` arguments override earlier ones.

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
};

pub use formation_core::param_file::{node_pattern_matches, ParamValue};

use crate::error::{Error, ParamSource, ParamsFileProblem, Result};

/// ros2-client's value of `v` (to declare it on the node): the one place the project's
/// [`ParamValue`] meets the wire type.
pub fn to_ros(v: &ParamValue) -> ros2_client::ParameterValue {
    use ros2_client::ParameterValue as R;
    match v.clone() {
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
        let source = ParamSource::File(path.to_path_buf());
        let sections = formation_core::param_file::read_params_file(text, &|key| node_pattern_matches(key, node_fqn))
            .map_err(|problem| match problem {
            ParamsFileProblem::BadValue { name, reason } => {
                Error::BadParamValue { name, source_desc: source.clone(), reason: reason.to_string() }
            }
            reason => Error::ParamsFileFormat { path: path.to_path_buf(), reason },
        })?;
        for (name, value) in sections.into_iter().flat_map(|s| s.params) {
            self.map.insert(name, ParamEntry { value, source: source.clone() });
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

    /// A lookup closure converting with `convert` (e.g. to one field type:
    /// `params.as_lookup(ParamValue::as_f64)`).
    pub fn as_lookup<'a, T>(
        &'a self,
        convert: impl Fn(&ParamValue) -> Option<T> + 'a,
    ) -> impl Fn(&str) -> Option<T> + 'a {
        move |name| self.get(name).and_then(&convert)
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

/// [`double`] for each element of an `Option<Vec<f64>>` field (a double array: `.nan`, `.inf`
/// as the YAML reader gives them; absent = `None`; use with `#[serde(default)]`).
pub fn opt_doubles<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Option<Vec<f64>>, D::Error> {
    #[derive(serde::Deserialize)]
    struct Elem(#[serde(deserialize_with = "double")] f64);
    let v: Vec<Elem> = serde::Deserialize::deserialize(d)?;
    Ok(Some(v.into_iter().map(|e| e.0).collect()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A node reading its `formation params` file and the design message's reader
    /// (`parse_ros_params_yaml`) see the same values, with the same types, for every agent of
    /// the paper's example: one reader.
    #[test]
    fn a_node_and_the_design_reader_see_the_same_parameters() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml");
        let file = formation_core::config::FormationFile::load(&path).unwrap();
        let design = formation_core::design::Design::new(&file).unwrap();
        for id in file.formation.agents.iter().map(|a| a.id) {
            let text = design.agent_params(id).unwrap().to_ros_params_yaml_signed(0xfeed);
            let flat = formation_core::params::parse_ros_params_yaml(&text).unwrap();
            let mut node = Params::new();
            node.load_str(&text, Path::new("agent.yaml"), &format!("/agent_{id}/agent_node")).unwrap();
            let seen: BTreeMap<String, ParamValue> = node.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
            assert_eq!(seen, flat, "agent {id}");
            assert!(flat.len() >= 5, "agent {id}: {flat:?}");
        }
        // the cases where the two readers once disagreed: an empty list and a list of strings
        let text = "/**:\n  ros__parameters:\n    e: []\n    s: [a, b]\n";
        let flat = formation_core::params::parse_ros_params_yaml(text).unwrap();
        assert_eq!(flat["e"], ParamValue::DoubleArray(vec![]));
        assert_eq!(flat["s"], ParamValue::StrArray(vec!["a".into(), "b".into()]));
    }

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
