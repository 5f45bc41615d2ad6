//! The nominal configuration (G, g̃, θ) every constraint depends on, and the target formation
//! g*_k = Θ diag(s) Θᵀ g̃_k + τ (eq. equ_nc) it maps to.

// `!(x < bound)` is deliberate: it rejects NaN, which `x >= bound` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use std::f64::consts::PI;

use formation_core::config::{FormationFile, ThetaSpec};
use nalgebra::{Vector2, Vector3};

use crate::error::{AttitudeError, PlannerError, Result};

/// The nominal configuration (g̃, θ) and the sensing edges.
#[derive(Debug, Clone, PartialEq)]
pub struct Nominal {
    /// Scaling direction θ (rad).
    pub theta: f64,
    /// (agent id, g̃_k = (x, y, φ)).
    pub agents: Vec<(u32, Vector3<f64>)>,
    /// Sensing edges (i, k): k senses i (indices into `agents` are looked up by id).
    pub edges: Vec<(u32, u32)>,
}

impl Nominal {
    /// From a formation file. `theta_override` is used when given (required when the file says
    /// `theta: auto`, which needs the design step to resolve).
    pub fn from_file(file: &FormationFile, theta_override: Option<f64>) -> Result<Self> {
        let theta = match (theta_override, file.formation.theta) {
            (Some(t), _) => t,
            (None, ThetaSpec::Value(t)) => t,
            (None, ThetaSpec::Auto) => {
                return Err(PlannerError::Config(
                    "formation.theta is `auto`: pass the resolved θ with -p theta:=VALUE".into(),
                ))
            }
        };
        if !theta.is_finite() {
            return Err(PlannerError::field("theta", theta, " is not finite"));
        }
        let agents = file.formation.agents.iter().map(|a| (a.id, Vector3::new(a.x.0, a.y.0, a.phi.0))).collect();
        let mut edges = Vec::new();
        for (k, sensed) in &file.formation.sensing {
            for i in sensed {
                edges.push((*i, *k));
            }
        }
        Ok(Nominal { theta, agents, edges })
    }

    /// Δ = max φ̃ − min φ̃.
    pub fn attitude_spread(&self) -> f64 {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for (_, g) in &self.agents {
            lo = lo.min(g[2]);
            hi = hi.max(g[2]);
        }
        if self.agents.is_empty() {
            0.0
        } else {
            hi - lo
        }
    }

    /// The bound 2π/Δ on |s_φ| (infinite when Δ = 0).
    pub fn s_phi_bound(&self) -> f64 {
        let d = self.attitude_spread();
        if d > 0.0 {
            2.0 * PI / d
        } else {
            f64::INFINITY
        }
    }

    /// The admissible τ_φ interval [max_i(−π − s_φ φ̃_i), min_i(π − s_φ φ̃_i)) for this s_φ.
    pub fn tau_phi_interval(&self, s_phi: f64) -> (f64, f64) {
        let mut lo = f64::NEG_INFINITY;
        let mut hi = f64::INFINITY;
        for (_, g) in &self.agents {
            lo = lo.max(-PI - s_phi * g[2]);
            hi = hi.min(PI - s_phi * g[2]);
        }
        (lo, hi)
    }

    /// The attitude-range condition (Section "Scaling and Translation of an Attitude Formation"):
    /// |s_φ| < 2π/Δ and every φ*_i = s_φ φ̃_i + τ_φ in [−π, π). The error names the field
    /// (`s[2]`, `tau[2]`), the value and the bound.
    pub fn check_attitude(&self, s_phi: f64, tau_phi: f64) -> std::result::Result<(), AttitudeError> {
        let bound = self.s_phi_bound();
        if !(s_phi.abs() < bound) {
            return Err(AttitudeError::ScaleTooLarge { s_phi, bound, spread: self.attitude_spread() });
        }
        for (id, g) in &self.agents {
            let phi = s_phi * g[2] + tau_phi;
            if !(-PI..PI).contains(&phi) {
                let (lo, hi) = self.tau_phi_interval(s_phi);
                return Err(AttitudeError::OutOfRange { tau_phi, s_phi, agent: *id, phi, lo, hi });
            }
        }
        Ok(())
    }

    /// Θ diag(v) Θᵀ g̃ + w: the target g*_i for (s, τ) = (v, w), and likewise its rate (or
    /// acceleration) for parameter rates v of s and w of τ (eq:vel_constraint / eq:acc_constraint).
    pub fn agent_rate(&self, g: &Vector3<f64>, ds: &Vector3<f64>, dtau: &Vector3<f64>) -> Vector3<f64> {
        let (sn, cs) = self.theta.sin_cos();
        // Θᵀ g (θ-frame), scale, rotate back.
        let a = cs * g[0] + sn * g[1];
        let b = -sn * g[0] + cs * g[1];
        let (a, b) = (ds[0] * a, ds[1] * b);
        Vector3::new(cs * a - sn * b + dtau[0], sn * a + cs * b + dtau[1], ds[2] * g[2] + dtau[2])
    }

    /// The target position p*_i = R(θ) diag(s_x, s_y) R(θ)ᵀ p̃_i + τ_p.
    pub fn position(&self, g: &Vector3<f64>, s: &Vector3<f64>, tau: &Vector3<f64>) -> Vector2<f64> {
        let p = self.agent_rate(g, s, tau);
        Vector2::new(p[0], p[1])
    }

    /// p̃_ij,θ = R(θ)ᵀ (p̃_i − p̃_j): the pair's nominal offset in the θ-frame.
    pub fn offset_theta(&self, gi: &Vector3<f64>, gj: &Vector3<f64>) -> Vector2<f64> {
        let (sn, cs) = self.theta.sin_cos();
        let (dx, dy) = (gi[0] - gj[0], gi[1] - gj[1]);
        Vector2::new(cs * dx + sn * dy, -sn * dx + cs * dy)
    }

    /// The nominal pose of agent `id`.
    pub fn agent(&self, id: u32) -> Option<&Vector3<f64>> {
        self.agents.iter().find(|(k, _)| *k == id).map(|(_, g)| g)
    }

    /// max_i ‖Θ diag(ds) Θᵀ g̃_i + dτ‖ and the agent attaining it.
    pub fn peak_rate(&self, ds: &Vector3<f64>, dtau: &Vector3<f64>) -> (f64, u32) {
        let mut best = (0.0_f64, self.agents.first().map(|a| a.0).unwrap_or(0));
        for (id, g) in &self.agents {
            let n = self.agent_rate(g, ds, dtau).norm();
            if n > best.0 || n.is_nan() {
                best = (if n.is_nan() { f64::INFINITY } else { n }, *id);
                if n.is_nan() {
                    break;
                }
            }
        }
        best
    }
}
