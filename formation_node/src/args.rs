//! `--ros-args` parsing, as `ros2 run` and `ros2 launch` pass them.
//!
//! Everything between `--ros-args` and `--` (or the end) is a ROS argument; there may be several
//! such sections. Everything else is an application argument, returned in order by
//! [`RosArgs::app_args`] (pass `std::env::args()` and `app_args()` starts with the program name,
//! ready for `clap::Parser::parse_from`).
//!
//! Understood: `-p/--param name:=value`, `--params-file FILE`, `-r/--remap [node:]from:=to`
//! (with `__ns`, `__node`/`__name`), `--log-level [logger:=]LEVEL`, `-e/--enclave X` (the DDS
//! Security enclave, [`crate::security`]). Accepted and ignored with a
//! warning: `--log-config-file X`, `--log-file-name X`, `--enable-*`,
//! `--disable-*` (rosout/stdout/external-lib logs).

use std::path::PathBuf;

use crate::{
    error::{Error, ParamSource, Result},
    params::ParamValue,
};

/// A `-r [node:]from:=to` rule (not `__ns` / `__node`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RemapRule {
    /// Only for the node with this (original, default) base name.
    pub node: Option<String>,
    pub from: String,
    pub to: String,
}

/// ROS log levels (`--log-level`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum LogLevel {
    Debug,
    Info,
    Warn,
    Error,
    Fatal,
}

impl From<LogLevel> for log::LevelFilter {
    fn from(l: LogLevel) -> Self {
        l.to_filter()
    }
}

impl LogLevel {
    pub fn parse(s: &str) -> Option<LogLevel> {
        match s.to_ascii_lowercase().as_str() {
            "debug" => Some(LogLevel::Debug),
            "info" => Some(LogLevel::Info),
            "warn" | "warning" => Some(LogLevel::Warn),
            "error" => Some(LogLevel::Error),
            "fatal" => Some(LogLevel::Fatal),
            _ => None,
        }
    }
    /// For the `log` crate (fatal maps to error).
    pub fn to_filter(self) -> log::LevelFilter {
        match self {
            LogLevel::Debug => log::LevelFilter::Debug,
            LogLevel::Info => log::LevelFilter::Info,
            LogLevel::Warn => log::LevelFilter::Warn,
            LogLevel::Error | LogLevel::Fatal => log::LevelFilter::Error,
        }
    }
}

/// Parsed command line.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    app_args: Vec<String>,
    /// `__node` rules: (node prefix, new name); the first matching one wins.
    node_rules: Vec<(Option<String>, String)>,
    /// `__ns` rules: (node prefix, new namespace).
    ns_rules: Vec<(Option<String>, String)>,
    remaps: Vec<RemapRule>,
    params_files: Vec<PathBuf>,
    /// `-p [node:]name:=value`: (node pattern, name, value).
    param_overrides: Vec<(Option<String>, String, ParamValue)>,
    log_level: Option<LogLevel>,
    logger_levels: Vec<(String, LogLevel)>,
    /// `-e/--enclave X` (the last one wins, as in rcl).
    enclave: Option<String>,
    ignored: Vec<String>,
}

fn split_assign(s: &str) -> Option<(&str, &str)> {
    s.split_once(":=")
}

/// Split `node:from` (node-specific rule) from `from`. A leading `~`/`/` cannot be a node prefix.
fn split_node_prefix(lhs: &str) -> (Option<String>, String) {
    match lhs.split_once(':') {
        Some((node, rest)) if !node.is_empty() && !node.contains('/') && !node.starts_with('~') => {
            (Some(node.to_string()), rest.to_string())
        }
        _ => (None, lhs.to_string()),
    }
}

impl RosArgs {
    /// Parse a full argument list (typically `std::env::args()`; the program name, if present,
    /// just ends up first in `app_args`).
    pub fn parse<I, S>(argv: I) -> Result<RosArgs>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let argv: Vec<String> = argv.into_iter().map(Into::into).collect();
        let mut r = RosArgs::default();
        let mut i = 0;
        let mut in_ros = false;
        while i < argv.len() {
            let a = argv[i].as_str();
            if !in_ros {
                if a == "--ros-args" {
                    in_ros = true;
                } else {
                    r.app_args.push(a.to_string());
                }
                i += 1;
                continue;
            }
            // inside a --ros-args section
            let mut value = |flag: &str| -> Result<String> {
                i += 1;
                argv.get(i).cloned().ok_or_else(|| Error::Args(format!("'{flag}' needs a value")))
            };
            match a {
                "--" => in_ros = false,
                "--ros-args" => {}
                "-p" | "--param" => {
                    let v = value(a)?;
                    r.add_param(&v)?;
                }
                "--params-file" => {
                    let v = value(a)?;
                    r.params_files.push(PathBuf::from(v));
                }
                "-r" | "--remap" => {
                    let v = value(a)?;
                    r.add_remap(&v)?;
                }
                "--log-level" => {
                    let v = value(a)?;
                    r.add_log_level(&v)?;
                }
                "-e" | "--enclave" => r.enclave = Some(value(a)?),
                "--log-config-file" | "--log-file-name" => {
                    let v = value(a)?;
                    log::warn!("ignoring ROS argument '{a} {v}' (not supported by this node)");
                    r.ignored.push(format!("{a} {v}"));
                }
                _ if a.starts_with("--enable-") || a.starts_with("--disable-") => {
                    log::warn!("ignoring ROS argument '{a}' (not supported by this node)");
                    r.ignored.push(a.to_string());
                }
                _ => {
                    // rcl also accepts the "-p" value glued on, e.g. -pfoo:=1? No: it rejects
                    // unknown arguments. So do we.
                    return Err(Error::Args(format!(
                        "unknown ROS argument '{a}' (expected -p/--param, --params-file, -r/--remap, --log-level, -e/--enclave, or '--' to end --ros-args)"
                    )));
                }
            }
            i += 1;
        }
        Ok(r)
    }

    fn add_param(&mut self, v: &str) -> Result<()> {
        let (lhs, val) = split_assign(v).ok_or_else(|| Error::Args(format!("-p expects name:=value, got '{v}'")))?;
        let (node, name) = match lhs.rsplit_once(':') {
            Some((n, p)) => (Some(n.to_string()), p),
            None => (None, lhs),
        };
        if name.is_empty() {
            return Err(Error::Args(format!("-p '{v}': empty parameter name")));
        }
        if name.contains(':') || name.contains('/') {
            return Err(Error::Args(format!("-p '{v}': invalid parameter name '{name}'")));
        }
        let value = ParamValue::parse_cli(val).map_err(|reason| Error::BadParamValue {
            name: name.to_string(),
            source_desc: ParamSource::CommandLine,
            reason: format!("value '{val}': {reason}"),
        })?;
        self.param_overrides.push((node, name.to_string(), value));
        Ok(())
    }

    fn add_remap(&mut self, v: &str) -> Result<()> {
        let (lhs, to) = split_assign(v).ok_or_else(|| Error::Args(format!("-r expects from:=to, got '{v}'")))?;
        let (node, from) = split_node_prefix(lhs);
        if from.is_empty() || to.is_empty() {
            return Err(Error::Args(format!("-r '{v}': empty name")));
        }
        match from.as_str() {
            "__ns" => {
                if !to.starts_with('/') {
                    return Err(Error::Name {
                        name: to.to_string(),
                        reason: "__ns must be an absolute namespace (start with '/')".into(),
                    });
                }
                crate::names::validate_namespace(to)?;
                self.ns_rules.push((node, to.to_string()));
            }
            "__node" | "__name" => {
                crate::names::validate_node_name(to)?;
                self.node_rules.push((node, to.to_string()));
            }
            _ if from.starts_with("__") => {
                return Err(Error::Args(format!("-r '{v}': unknown special remap '{from}'")));
            }
            _ => self.remaps.push(RemapRule { node, from, to: to.to_string() }),
        }
        Ok(())
    }

    fn add_log_level(&mut self, v: &str) -> Result<()> {
        let bad = || Error::Args(format!("--log-level '{v}': expected debug, info, warn, error or fatal"));
        match split_assign(v) {
            Some((logger, lvl)) => {
                let l = LogLevel::parse(lvl).ok_or_else(bad)?;
                self.logger_levels.push((logger.to_string(), l));
            }
            None => self.log_level = Some(LogLevel::parse(v).ok_or_else(bad)?),
        }
        Ok(())
    }

    /// Application (non-ROS) arguments, in order.
    pub fn app_args(&self) -> &[String] {
        &self.app_args
    }
    /// The node's base name: the first `__node` rule for this node (or for any node), else `default`.
    pub fn node_name(&self, default: &str) -> String {
        first_rule(&self.node_rules, default).unwrap_or_else(|| default.to_string())
    }
    /// The node's namespace: the first `__ns` rule, else `default_ns` (made absolute).
    pub fn namespace(&self, default_name: &str, default_ns: &str) -> String {
        first_rule(&self.ns_rules, default_name).unwrap_or_else(|| {
            if default_ns.starts_with('/') {
                default_ns.to_string()
            } else {
                format!("/{default_ns}")
            }
        })
    }
    /// Topic remap rules, in order (first match wins).
    pub fn remaps(&self) -> &[RemapRule] {
        &self.remaps
    }
    /// `--params-file` paths, in order.
    pub fn params_files(&self) -> &[PathBuf] {
        &self.params_files
    }
    /// `-p` overrides that apply to the node `node_fqn`, in order (`-p name:=v` applies to every
    /// node, `-p node:name:=v` to the nodes the `node` pattern matches, as in params files).
    pub fn param_overrides_for(&self, node_fqn: &str) -> Vec<(String, ParamValue)> {
        self.param_overrides
            .iter()
            .filter(|(n, _, _)| n.as_deref().is_none_or(|n| crate::params::node_pattern_matches(n, node_fqn)))
            .map(|(_, k, v)| (k.clone(), v.clone()))
            .collect()
    }
    /// `--log-level LEVEL` (the global one).
    pub fn log_level(&self) -> Option<LogLevel> {
        self.log_level
    }
    /// `--log-level logger:=LEVEL` entries.
    pub fn logger_levels(&self) -> &[(String, LogLevel)] {
        &self.logger_levels
    }
    /// The log level for a node's logger (`agent_3.agent_node`), else the global one.
    pub fn log_level_for(&self, logger: &str) -> Option<LogLevel> {
        self.logger_levels.iter().rev().find(|(l, _)| l == logger).map(|(_, l)| *l).or(self.log_level)
    }
    /// The DDS Security enclave given with `-e/--enclave` (see [`crate::security`]).
    pub fn enclave(&self) -> Option<&str> {
        self.enclave.as_deref()
    }
    /// ROS arguments that were accepted but ignored.
    pub fn ignored(&self) -> &[String] {
        &self.ignored
    }
    /// Merge the params files and `-p` overrides for the node `node_fqn`.
    pub fn params_for(&self, node_fqn: &str) -> Result<crate::params::Params> {
        crate::params::Params::resolve(node_fqn, &self.params_files, &self.param_overrides_for(node_fqn))
    }
}

fn first_rule(rules: &[(Option<String>, String)], default_name: &str) -> Option<String> {
    rules.iter().find(|(node, _)| node.as_deref().is_none_or(|n| n == default_name)).map(|(_, v)| v.clone())
}
