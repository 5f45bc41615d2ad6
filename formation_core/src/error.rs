//! The library's one error type.

use thiserror::Error;

use crate::config::AgentId;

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

/// A number of a formation file that is not one ([`crate::config::parse_real`]), naming the text.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum RealError {
    #[error("empty number")]
    Empty,
    #[error("`{0}` is not a number or an expression like \"3*pi/16\"")]
    NotANumber(String),
    #[error("`{0}` divides by zero")]
    DividesByZero(String),
    #[error("`{0}` is not finite")]
    NotFinite(String),
}

/// A component of mutually sensing followers that is not a DEP (Definition def:dual_entry_path),
/// naming the followers, the path or the edge.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DepError {
    #[error(
        "followers {{{}}} sense each other in a cycle: no two path ends sensing agents outside (not a DEP, Definition def:dual_entry_path)",
        id_list(followers)
    )]
    Cycle { followers: Vec<AgentId> },
    #[error("followers {{{}}} do not form a bidirectional path", id_list(followers))]
    NotAPath { followers: Vec<AgentId> },
    #[error("path {path:?}: an end senses no agent outside the path")]
    NoEntry { path: Vec<AgentId> },
    #[error("agent {end} senses agent {entry} of its own path one way (edge ({entry}, {end}) without ({end}, {entry})): not a DEP")]
    OneWay { end: AgentId, entry: AgentId },
    #[error("path {path:?} has both ends sensing agent {entry}: the two entry agents of a DEP must be distinct")]
    SameEntries { path: Vec<AgentId>, entry: AgentId },
}

/// θ = auto is impossible: two agents share a nominal position (Remark design_feasibility).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "agents {u} and {v} have the same nominal position: no θ satisfies the assumptions (Remark design_feasibility)"
)]
pub struct ThetaError {
    pub u: AgentId,
    pub v: AgentId,
}

/// `1, 2, 3`.
fn id_list(ids: &[AgentId]) -> String {
    ids.iter().map(|a| a.to_string()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_item() {
        assert_eq!(
            RealError::NotANumber("pie".into()).to_string(),
            "`pie` is not a number or an expression like \"3*pi/16\""
        );
        assert_eq!(crate::config::parse_real("1/0"), Err(RealError::DividesByZero("1/0".into())));
        assert_eq!(crate::config::parse_real(" "), Err(RealError::Empty));
        assert_eq!(
            DepError::Cycle { followers: vec![3, 4, 5] }.to_string(),
            "followers {3, 4, 5} sense each other in a cycle: no two path ends sensing agents outside (not a DEP, Definition def:dual_entry_path)"
        );
        assert_eq!(
            DepError::NotAPath { followers: vec![3, 4] }.to_string(),
            "followers {3, 4} do not form a bidirectional path"
        );
        assert_eq!(
            DepError::OneWay { end: 4, entry: 3 }.to_string(),
            "agent 4 senses agent 3 of its own path one way (edge (3, 4) without (4, 3)): not a DEP"
        );
        assert_eq!(
            DepError::SameEntries { path: vec![3, 4], entry: 1 }.to_string(),
            "path [3, 4] has both ends sensing agent 1: the two entry agents of a DEP must be distinct"
        );
        assert_eq!(
            DepError::NoEntry { path: vec![3] }.to_string(),
            "path [3]: an end senses no agent outside the path"
        );
        assert_eq!(
            ThetaError { u: 2, v: 5 }.to_string(),
            "agents 2 and 5 have the same nominal position: no θ satisfies the assumptions (Remark design_feasibility)"
        );
    }
}
