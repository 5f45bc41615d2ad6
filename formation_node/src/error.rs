//! Typed errors of `formation_node`.

use std::path::PathBuf;

pub use formation_core::param_file::{ParamValueError, ParamsFileProblem};

/// Where a parameter value came from (used in error messages).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ParamSource {
    /// `-p name:=value` / `--param name:=value` on the command line.
    CommandLine,
    /// A `--params-file` YAML file.
    File(PathBuf),
    /// Set by the program (a default or `Params::set`).
    Program,
}

impl std::fmt::Display for ParamSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ParamSource::CommandLine => write!(f, "command line (-p)"),
            ParamSource::File(p) => write!(f, "file {}", p.display()),
            ParamSource::Program => write!(f, "program"),
        }
    }
}

/// Why a parameter service request (`ros2 param set`) refuses a value; the text is the
/// reason string of the answer, as ros2-client's parameter store words it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamSetError {
    /// The node allows no undeclared parameters and `name` is not declared.
    #[error("Setting undeclared parameter '{name}' is not allowed.")]
    Undeclared { name: String },
    /// The node allows no type changes and the value's type differs from the declared one.
    #[error("Cannot change type of parameter '{name}' from {from:?} to {to:?}.")]
    TypeChange {
        name: String,
        from: ros2_client::parameters::ParameterType,
        to: ros2_client::parameters::ParameterType,
    },
    /// `use_sim_time` set to anything but a bool.
    #[error("Parameter '{name}' must be Boolean.")]
    NotBoolean { name: String },
    /// The node's parameter store refused the value (its own reason).
    #[error("{reason}")]
    Refused { name: String, reason: String },
}

/// Every error this crate reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The participant's DDS threads ended while the node ran ([`crate::dds_watch`]).
    #[error("{0}")]
    DdsStopped(String),

    /// Malformed `--ros-args` section.
    #[error("bad --ros-args: {0}")]
    Args(String),

    /// A `-p` value or a params-file value that is not a supported ROS parameter value.
    #[error("parameter '{name}' from {source_desc}: {reason}")]
    BadParamValue { name: String, source_desc: ParamSource, reason: String },

    /// A params file that cannot be read.
    #[error("cannot read parameters file {}: {source}", path.display())]
    ParamsFileIo {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    /// A params file that is not valid YAML or has the wrong structure.
    #[error("parameters file {}: {reason}", path.display())]
    ParamsFileFormat { path: PathBuf, reason: ParamsFileProblem },

    /// A required parameter that nobody set.
    #[error("missing parameter '{name}' (expected {expected}); set it in a --params-file or with -p {name}:=VALUE")]
    MissingParam { name: String, expected: &'static str },

    /// A node's parameters that do not fit its typed parameter struct: an unknown name, a value
    /// of another type, or a value out of range (`name` is the parameter, `source_desc` where it
    /// was set).
    #[error("node {node}: parameter '{name}'{}: {reason}", source_desc.as_ref().map(|s| format!(" (from {s})")).unwrap_or_default())]
    ParamStruct { node: String, name: String, source_desc: Option<ParamSource>, reason: String },

    /// A parameter of the wrong type.
    #[error("parameter '{name}' (from {source_desc}): expected {expected}, found {found}")]
    ParamType { name: String, expected: &'static str, found: String, source_desc: ParamSource },

    /// An invalid node name, namespace or topic name.
    #[error("invalid name '{name}': {reason}")]
    Name { name: String, reason: String },

    /// `ROS_DOMAIN_ID` is not a domain id.
    #[error("invalid ROS_DOMAIN_ID '{value}': {reason}")]
    DomainId { value: String, reason: String },

    /// DDS / ros2-client entity creation failed.
    #[error("{what}: {reason}")]
    Dds { what: String, reason: String },

    /// DDS Security (issue 20) cannot be set up as `ROS_SECURITY_*` asks (the node refuses to
    /// start: never an open participant with `Enforce`).
    #[error("DDS Security: {0}")]
    Security(#[from] crate::security::SecurityError),

    /// Called outside a tokio runtime.
    #[error("{0} must be called inside a tokio runtime")]
    NoRuntime(&'static str),

    /// Installing signal handlers failed.
    #[error("cannot install signal handler: {0}")]
    Signal(#[source] std::io::Error),

    /// The sim-time clock stopped (its subscription ended).
    #[error("the /clock source is gone (node shutting down)")]
    ClockClosed,

    /// Shutdown problem (e.g. the spinner task failed).
    #[error("shutdown: {0}")]
    Shutdown(String),
}

impl Error {
    pub(crate) fn dds(what: impl Into<String>, e: impl std::fmt::Debug) -> Self {
        Error::Dds { what: what.into(), reason: format!("{e:?}") }
    }
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
