//! ROS 2 name validation, expansion (relative, absolute, `~` private, `{node}`/`{ns}`
//! substitutions) and remapping, producing ros2-client [`Name`]s.
//!
//! Rules (ROS 2 "Topic and Service name mapping" design / rcl):
//! * `/foo/bar` is absolute; `foo/bar` is relative to the node namespace; `~` / `~/foo` is
//!   the node's private namespace (`/ns/node`, `/ns/node/foo`).
//! * Remap rules `from:=to` are expanded the same way and compared with the *expanded* name;
//!   the first matching rule wins, its `to` is the result.

use ros2_client::{Name, NodeName};

use crate::{
    args::RemapRule,
    error::{Error, Result},
};

fn name_err(name: &str, reason: impl Into<String>) -> Error {
    Error::Name { name: name.to_string(), reason: reason.into() }
}

fn check_token(full: &str, tok: &str) -> Result<()> {
    if tok.is_empty() {
        return Err(name_err(full, "empty token (repeated or trailing '/')"));
    }
    if let Some(c) = tok.chars().find(|c| !(c.is_ascii_alphanumeric() || *c == '_')) {
        return Err(name_err(full, format!("character {c:?} not allowed (only a-z, A-Z, 0-9, _)")));
    }
    if tok.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(name_err(full, format!("token '{tok}' starts with a digit")));
    }
    if tok.contains("__") {
        return Err(name_err(full, "repeated underscores '__' are not allowed"));
    }
    Ok(())
}

/// A node base name: `[A-Za-z_][A-Za-z0-9_]*`.
pub fn validate_node_name(name: &str) -> Result<()> {
    if name.is_empty() {
        return Err(name_err(name, "node name is empty"));
    }
    if name.contains('/') {
        return Err(name_err(name, "node name must not contain '/' (use __ns for the namespace)"));
    }
    check_token(name, name)
}

/// An absolute namespace: `/` or `/a/b`.
pub fn validate_namespace(ns: &str) -> Result<()> {
    if ns == "/" {
        return Ok(());
    }
    let Some(rest) = ns.strip_prefix('/') else {
        return Err(name_err(ns, "namespace must be absolute (start with '/')"));
    };
    if rest.ends_with('/') {
        return Err(name_err(ns, "namespace must not end with '/'"));
    }
    rest.split('/').try_for_each(|t| check_token(ns, t))
}

/// A fully qualified topic name: `/a/b/c`.
pub fn validate_full_topic_name(name: &str) -> Result<()> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err(name_err(name, "not absolute"));
    };
    if rest.is_empty() {
        return Err(name_err(name, "topic name is just '/'"));
    }
    rest.split('/').try_for_each(|t| check_token(name, t))
}

/// Convert a fully qualified, valid topic name into a ros2-client [`Name`].
pub fn to_ros_name(full: &str) -> Result<Name> {
    validate_full_topic_name(full)?;
    Name::parse(full).map_err(|e| name_err(full, e.to_string()))
}

/// Expands and remaps names for one node.
#[derive(Debug, Clone)]
pub struct NameResolver {
    namespace: String,
    node_name: String,
    /// The node's original (default) base name: node-specific rules `node:from:=to` use it.
    original_name: String,
    remaps: Vec<RemapRule>,
}

impl NameResolver {
    /// `namespace` absolute, `node_name` the (final) base name, `original_name` the name the
    /// program asked for before `__node` remapping, `remaps` from [`crate::args::RosArgs::remaps`].
    pub fn new(namespace: &str, node_name: &str, original_name: &str, remaps: &[RemapRule]) -> Result<Self> {
        validate_namespace(namespace)?;
        validate_node_name(node_name)?;
        Ok(NameResolver {
            namespace: namespace.to_string(),
            node_name: node_name.to_string(),
            original_name: original_name.to_string(),
            remaps: remaps.to_vec(),
        })
    }

    pub fn namespace(&self) -> &str {
        &self.namespace
    }
    pub fn node_name(&self) -> &str {
        &self.node_name
    }
    /// `/ns/node`.
    pub fn node_fqn(&self) -> String {
        join(&self.namespace, &self.node_name)
    }
    /// A ros2-client [`NodeName`].
    pub fn ros_node_name(&self) -> Result<NodeName> {
        NodeName::new(&self.namespace, &self.node_name).map_err(|e| name_err(&self.node_fqn(), e.to_string()))
    }

    /// Expand to a fully qualified name without remapping.
    pub fn expand(&self, name: &str) -> Result<String> {
        if name.is_empty() {
            return Err(name_err(name, "empty name"));
        }
        let subst = name
            .replace("{node}", &self.node_name)
            .replace("{namespace}", self.namespace.trim_start_matches('/'))
            .replace("{ns}", self.namespace.trim_start_matches('/'));
        if subst.contains('{') || subst.contains('}') {
            return Err(name_err(name, "unknown {substitution} (only {node}, {ns}, {namespace})"));
        }
        let full = if subst == "~" {
            self.node_fqn()
        } else if let Some(rest) = subst.strip_prefix("~/") {
            join(&self.node_fqn(), rest)
        } else if subst.starts_with('~') {
            return Err(name_err(name, "'~' must be followed by '/' (use ~/name)"));
        } else if subst.starts_with('/') {
            subst.clone()
        } else {
            join(&self.namespace, &subst)
        };
        // A substitution with an empty namespace may produce "//": collapse that one case.
        let full = if full.starts_with("//") { full[1..].to_string() } else { full };
        validate_full_topic_name(&full).map_err(|e| match e {
            Error::Name { reason, .. } => name_err(name, format!("{reason} (expanded to '{full}')")),
            other => other,
        })?;
        Ok(full)
    }

    /// Expand and apply the first matching remap rule.
    pub fn resolve(&self, name: &str) -> Result<String> {
        let full = self.expand(name)?;
        for rule in &self.remaps {
            if let Some(n) = &rule.node {
                if n != &self.original_name && n != &self.node_name {
                    continue;
                }
            }
            let from = self
                .expand(&rule.from)
                .map_err(|e| Error::Args(format!("remap rule '{}:={}': {e}", rule.from, rule.to)))?;
            if from == full {
                return self
                    .expand(&rule.to)
                    .map_err(|e| Error::Args(format!("remap rule '{}:={}': {e}", rule.from, rule.to)));
            }
        }
        Ok(full)
    }

    /// [`Self::resolve`] as a ros2-client [`Name`] (always absolute).
    pub fn resolve_name(&self, name: &str) -> Result<Name> {
        to_ros_name(&self.resolve(name)?)
    }
}

fn join(ns: &str, rest: &str) -> String {
    if ns.ends_with('/') {
        format!("{ns}{rest}")
    } else {
        format!("{ns}/{rest}")
    }
}
