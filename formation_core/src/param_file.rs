//! ROS 2 parameter values and params files: the one [`ParamValue`] type of the project, its YAML
//! typing, and the one params-file reader ([`read_params_file`]) that the nodes' `--params-file`
//! and `formation_core::params::parse_ros_params_yaml` share. No ROS dependency.
//!
//! Typing follows the ROS 2 YAML rules: `1` is an integer, `1.0` / `1e3` a double, `true` /
//! `false` a bool, anything else a string (quote it to force a string: `'1'`), `[1.0, 2.0]` a
//! double array, `[1, 2]` an integer array, `[true, false]` a bool array, `[a, b]` a string array.
//! Two leniencies (ROS itself is stricter): a mixed integer/double list is a double array, and
//! the empty list `[]` is a double array that every array accessor accepts.
//!
//! Params-file node matching follows rclcpp: a section key is a fully qualified node name, a key
//! without a leading `/` gets one (so `agent_node:` matches only `/agent_node`), `*` matches one
//! name token (or part of one), `**` any number of tokens (`/**` = every node,
//! `/**/agent_node` = `agent_node` in any namespace). Nested section keys are joined
//! (`/agent_3:` → `agent_node:` → `ros__parameters:`).

/// A ROS 2 parameter value (every type a params file or `-p` can hold; byte arrays are not used).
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

/// Why a YAML node (of a params file, or a `-p` value) is not a ROS parameter value; the
/// parameter's name and source are added by the reader (`formation_node`'s `Error::BadParamValue`, [`ParamsFileProblem::BadValue`]).
#[derive(Debug, thiserror::Error)]
pub enum ParamValueError {
    /// An integer literal outside i64 (`text` as written).
    #[error("integer {text} does not fit in a 64-bit signed integer")]
    IntegerOverflow { text: String },
    /// A `-p` value that YAML cannot parse.
    #[error("not a YAML value: {0}")]
    NotYaml(serde_yaml::Error),
    /// `name:` with nothing after it (`~`, `null`).
    #[error("empty (null) value is not a ROS parameter value")]
    Null,
    /// A mapping where a value belongs.
    #[error("a mapping is not a parameter value (nested keys are only allowed in params files)")]
    Mapping,
    /// A list holding a list or a mapping.
    #[error("nested lists / mappings inside a list are not ROS parameter values")]
    NestedInList,
    /// A list of several element types (`kinds`: each element's ROS type name, in order).
    #[error("a list must hold one type, found a mix of {}", kinds.join(", "))]
    MixedList { kinds: Vec<&'static str> },
}

/// What is wrong with the structure of a params file (the file is named by the
/// caller: `formation_node`'s `Error::ParamsFileFormat`).
#[derive(Debug, thiserror::Error)]
pub enum ParamsFileProblem {
    /// The text is not YAML.
    #[error("not valid YAML: {0}")]
    NotYaml(serde_yaml::Error),
    /// The document is a scalar or a list.
    #[error("top level must be a mapping of node names")]
    TopLevelNotMapping,
    /// `ros__parameters:` directly at the top.
    #[error("'ros__parameters' must be under a node name (e.g. '/**:')")]
    ParametersWithoutNode,
    /// `node: ros__parameters:` holding a value instead of a mapping.
    #[error("'{node}: ros__parameters' must be a mapping")]
    ParametersNotMapping { node: String },
    /// A node key holding a value instead of a mapping.
    #[error("'{key}' must contain 'ros__parameters:' (found a value instead of a mapping)")]
    NodeNotMapping { key: String },
    /// A key that is not a string, number or bool.
    #[error("unsupported key {key:?}")]
    UnsupportedKey { key: serde_yaml::Value },
    /// A problem inside the parameters of one node section.
    #[error("section '{section}': {problem}")]
    InSection { section: String, problem: Box<ParamsFileProblem> },
    /// A value that is not a parameter value.
    #[error("parameter '{name}': {reason}")]
    BadValue { name: String, reason: ParamValueError },
}

/// One node section of a params file: its key (`/**`, `/agent_3/agent_node`) and its
/// parameters, nested keys joined with `.`, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamsSection {
    pub node: String,
    pub params: Vec<(String, ParamValue)>,
}

/// Read a params file's text: every node section whose key `wanted` takes, with its values typed
/// by [`ParamValue::from_yaml`] (sections `wanted` does not take are not typed, so a value another
/// node's section holds is not this reader's concern). An empty file has no sections.
pub fn read_params_file(
    text: &str,
    wanted: &dyn Fn(&str) -> bool,
) -> std::result::Result<Vec<ParamsSection>, ParamsFileProblem> {
    let doc: serde_yaml::Value = serde_yaml::from_str(text).map_err(ParamsFileProblem::NotYaml)?;
    let root = match doc {
        serde_yaml::Value::Null => return Ok(vec![]),
        serde_yaml::Value::Mapping(m) => m,
        _ => return Err(ParamsFileProblem::TopLevelNotMapping),
    };
    let mut sections = Vec::new();
    collect_sections(&root, "", &mut sections)?;
    let mut out = Vec::new();
    for (node, params) in sections {
        if !wanted(&node) {
            continue;
        }
        let in_section = |problem| ParamsFileProblem::InSection { section: node.clone(), problem: Box::new(problem) };
        let mut flat = Vec::new();
        flatten(params, "", &mut flat).map_err(in_section)?;
        let params = flat
            .into_iter()
            .map(|(name, yv)| match ParamValue::from_yaml(yv) {
                Ok(v) => Ok((name, v)),
                Err(reason) => Err(ParamsFileProblem::BadValue { name, reason }),
            })
            .collect::<std::result::Result<_, _>>()?;
        out.push(ParamsSection { node, params });
    }
    Ok(out)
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

fn yaml_float_name(x: f64) -> &'static str {
    if x.is_nan() {
        ".nan"
    } else if x > 0.0 {
        ".inf"
    } else {
        "-.inf"
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_the_wanted_sections_typed_and_names_a_bad_value() {
        let text = "/**:\n  ros__parameters:\n    a: 1\n    b: {c: 2.5, d: [1, 2.0]}\n\
                    /other:\n  ros__parameters:\n    bad: ~\n";
        let s = read_params_file(text, &|node| node_pattern_matches(node, "/x/agent_node")).unwrap();
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].node, "/**");
        assert_eq!(
            s[0].params,
            vec![
                ("a".to_string(), ParamValue::Int(1)),
                ("b.c".to_string(), ParamValue::Double(2.5)),
                ("b.d".to_string(), ParamValue::DoubleArray(vec![1.0, 2.0])),
            ]
        );
        // the other node's null is that node's problem, until it is read
        let e = read_params_file(text, &|_| true).unwrap_err();
        assert!(
            matches!(&e, ParamsFileProblem::BadValue { name, reason: ParamValueError::Null } if name == "bad"),
            "{e}"
        );
        assert_eq!(e.to_string(), "parameter 'bad': empty (null) value is not a ROS parameter value");
        assert!(read_params_file("", &|_| true).unwrap().is_empty());
    }
}
