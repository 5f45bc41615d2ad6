//! Sensing edges whose target relative attitude leaves (−π, π] during the scenario.
//!
//! The world measures relative yaw wrapped to (−π, π] (`sim::wrapped_relative`), the paper's law
//! uses plain differences of unwrapped states. The two agree while every sensed relative attitude
//! stays inside (−π, π]. When an edge's target relative attitude φ*_i − φ*_k (eq:target: the
//! attitudes scaled by s_φ) passes ±π, the wrapped measurement jumps by 2π there and the law can
//! turn an agent through a full revolution — as agent 14 of `tools/gen_chain.py 21 --seed 1` does
//! at t ≈ 41 s in the centralized reference itself (docs/DESIGN.md, "Shedding old inputs").
//! `formation check` warns about such edges.

use std::f64::consts::PI;

use crate::config::{AgentId, FormationFile};
use crate::design::Design;
use crate::error::Result;
use crate::geometry::target;
use crate::maneuver::ManeuverTrajectory;

/// Sampling interval of the scenario (s).
pub const SAMPLE_S: f64 = 0.01;

/// One sensing edge (observer senses target) whose target relative attitude leaves (−π, π].
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AttitudeWrap {
    pub observer: AgentId,
    pub target: AgentId,
    /// max |φ*_target − φ*_observer| over the scenario (rad), > π
    pub max_abs: f64,
    /// the time of that maximum (s)
    pub at: f64,
}

/// The sensing edges of `file` whose target relative attitude leaves (−π, π] at some time of its
/// scenario (sampled every [`SAMPLE_S`] s), each pair once (the observer with the smaller id
/// first when both sense each other); none without a scenario.
pub fn attitude_wraps(file: &FormationFile, design: &Design) -> Result<Vec<AttitudeWrap>> {
    let Some(sc) = &file.scenario else { return Ok(vec![]) };
    let man = ManeuverTrajectory::from_scenario(sc)?;
    let duration = sc.duration.unwrap_or_else(|| man.end()).max(man.end());
    let mut pairs: Vec<(AgentId, AgentId, usize, usize)> = Vec::new();
    for (&k, sensed) in &file.formation.sensing {
        for &i in sensed {
            let dup = pairs.iter().any(|&(a, b, ..)| (a, b) == (i, k));
            if let (false, Some(pk), Some(pi)) = (dup, design.index_of(k), design.index_of(i)) {
                pairs.push((k, i, pk, pi));
            }
        }
    }
    let mut worst = vec![(0.0f64, 0.0f64); pairs.len()];
    let n = (duration / SAMPLE_S).ceil().max(1.0) as usize;
    for step in 0..=n {
        let t = duration * step as f64 / n as f64;
        let m = man.eval(t);
        let yaw = |a: usize| target(&design.nominal[a], design.theta, &m.s, &m.tau)[2];
        for (w, &(_, _, pk, pi)) in worst.iter_mut().zip(&pairs) {
            let d = (yaw(pi) - yaw(pk)).abs();
            if d > w.0 {
                *w = (d, t);
            }
        }
    }
    Ok(pairs
        .iter()
        .zip(worst)
        .filter(|(_, (d, _))| *d > PI)
        .map(|(&(observer, target, ..), (max_abs, at))| AttitudeWrap { observer, target, max_abs, at })
        .collect())
}
