//! The library's one error type.

use thiserror::Error;

/// Everything the formation library can refuse, each naming the item that is wrong.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FormationError {
    #[error("{path}: {message}")]
    Io { path: String, message: String },
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    /// A structural problem in the input (unknown agent, duplicate id, NaN, ...).
    #[error("{item}: {message}")]
    Invalid { item: String, message: String },
    /// The design is not admissible (a condition of the paper fails); `reasons` lists each failure.
    #[error("formation not admissible: {}", reasons.join("; "))]
    NotAdmissible { reasons: Vec<String> },
    /// A numeric step failed (singular pivot, no stabilizing D, unstable sampled law...).
    #[error("{item}: {message}")]
    Numeric { item: String, message: String },
}

pub type Result<T> = std::result::Result<T, FormationError>;
