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

/// Why (s_φ, τ_φ) leaves the attitude range (Section "Scaling and Translation of an Attitude
/// Formation"): each names the field, its value and the bound.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum AttitudeError {
    /// |s_φ| ≥ 2π/Δ (Δ = max − min nominal attitude), or s_φ is NaN.
    #[error(
        "s[2] (s_phi) = {s_phi}: |s_phi| must be < 2*pi/Delta = {bound:.6} (Delta = max - min nominal attitude = {spread:.6} rad)"
    )]
    ScaleTooLarge { s_phi: f64, bound: f64, spread: f64 },
    /// Agent `agent`'s target attitude φ* = s_φ φ̃ + τ_φ is outside [−π, π); τ_φ must lie in [lo, hi).
    #[error(
        "tau[2] (tau_phi) = {tau_phi} with s_phi = {s_phi}: agent {agent} attitude phi* = {phi:.6} leaves [-pi, pi) (tau_phi must lie in [{lo:.6}, {hi:.6}))"
    )]
    OutOfRange { tau_phi: f64, s_phi: f64, agent: u32, phi: f64, lo: f64, hi: f64 },
}

/// One starting guess of the obstacle optimizer that found no feasible detour.
#[derive(Debug, Clone, PartialEq)]
pub struct DetourAttempt {
    /// The starting (s_x, s_y) bump coefficient.
    pub start: (f64, f64),
    /// COBYLA's final status (its `Debug` name).
    pub status: String,
    /// Cost / constraint evaluations of this run.
    pub evaluations: usize,
    /// The smallest constraint value at COBYLA's last iterate (< 0: infeasible, in m).
    pub worst: f64,
}

impl std::fmt::Display for DetourAttempt {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (cx, cy) = self.start;
        write!(
            f,
            "start ({cx}, {cy}): COBYLA {} after {} evaluations, worst constraint {:.4}",
            self.status, self.evaluations, self.worst
        )
    }
}

/// No starting guess led the obstacle optimizer to a feasible detour: every attempt, in order.
#[derive(Debug, Error, Clone, PartialEq)]
#[error("{}", attempts.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
pub struct DetourError {
    pub attempts: Vec<DetourAttempt>,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attitude_and_detour_texts() {
        let e = AttitudeError::ScaleTooLarge { s_phi: -4.5, bound: 4.0, spread: 1.25 };
        assert_eq!(
            e.to_string(),
            "s[2] (s_phi) = -4.5: |s_phi| must be < 2*pi/Delta = 4.000000 (Delta = max - min nominal attitude = 1.250000 rad)"
        );
        let e = AttitudeError::OutOfRange { tau_phi: 2.0, s_phi: 1.0, agent: 3, phi: 3.5, lo: -1.0, hi: 0.5 };
        assert_eq!(
            e.to_string(),
            "tau[2] (tau_phi) = 2 with s_phi = 1: agent 3 attitude phi* = 3.500000 leaves [-pi, pi) (tau_phi must lie in [-1.000000, 0.500000))"
        );
        let a = |cx, status: &str| DetourAttempt {
            start: (cx, -0.7),
            status: status.into(),
            evaluations: 12,
            worst: -0.25,
        };
        let e = DetourError { attempts: vec![a(0.0, "MaxEvalsReached"), a(-0.5, "RoundoffLimited")] };
        assert_eq!(
            e.to_string(),
            "start (0, -0.7): COBYLA MaxEvalsReached after 12 evaluations, worst constraint -0.2500; \
             start (-0.5, -0.7): COBYLA RoundoffLimited after 12 evaluations, worst constraint -0.2500"
        );
    }
}
