//! The planner library's error type: why a request, a configuration or an obstacle is refused.

use thiserror::Error;

use crate::constraints::Violation;

/// Everything the planner refuses, each naming the field, constraint, agents or edge at fault.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PlannerError {
    /// A request or configuration field is malformed (NaN, negative duration, ...).
    #[error("{field} = {value}{why}")]
    Field { field: String, value: String, why: String },
    /// A constraint of Section "Discussions for Practical Scenarios" fails along the plan.
    #[error("{0}")]
    Violation(Box<Violation>),
    /// A violation, with what was tried (the duration, and the shortest one that would do).
    #[error("{violation}{context}")]
    ViolationIn { violation: Box<Violation>, context: String },
    /// No duration up to the search bound meets the constraints.
    #[error("no duration up to {max} s meets the constraints: {last}")]
    NoDuration { max: f64, last: Box<PlannerError> },
    /// The current maneuver itself already exceeds a limit at the junction.
    #[error("{0}")]
    StartExceeds(String),
    /// An obstacle-avoiding plan could not be found.
    #[error(
        "obstacle: no maneuver found around the obstacles ({detail}); the straight transition fails with: {straight}"
    )]
    NoDetour { detail: String, straight: Box<PlannerError> },
    /// A nominal configuration / initial plan problem (start-up).
    #[error("{0}")]
    Config(String),
    /// A waypoint table that formation_core refuses.
    #[error("{0}")]
    Table(#[from] formation_core::error::FormationError),
}

impl PlannerError {
    pub fn field(field: impl Into<String>, value: impl std::fmt::Display, why: impl Into<String>) -> Self {
        PlannerError::Field { field: field.into(), value: value.to_string(), why: why.into() }
    }

    /// The constraint violation behind this error, if it is one.
    pub fn violation(&self) -> Option<&Violation> {
        match self {
            PlannerError::Violation(v) | PlannerError::ViolationIn { violation: v, .. } => Some(v),
            PlannerError::NoDuration { last, .. } => last.violation(),
            _ => None,
        }
    }
}

impl From<Violation> for PlannerError {
    fn from(v: Violation) -> Self {
        PlannerError::Violation(Box::new(v))
    }
}

pub type Result<T> = std::result::Result<T, PlannerError>;
