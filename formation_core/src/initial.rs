//! Initial states of a run (the paper: "The initial positions and yaw angles of the agents are
//! randomly assigned"). Deterministic: the centralized simulator and the distributed world node
//! call the same function and get bit-identical starts.
//!
//! Random draw, exactly: `rng = ChaCha8Rng::seed_from_u64(seed)`; for each agent in ascending id
//! order draw three `u = rng.gen::<f64>()` (uniform in [0, 1), rand 0.8's 53-bit conversion) in the
//! order **dx, dy, φ**:
//! `x = x*_k(0) + spread·(2u₁ − 1)`, `y = y*_k(0) + spread·(2u₂ − 1)`, `φ = π·(2u₃ − 1)` ∈ [−π, π).
//! g*_k(0) is the target at t = 0 of the scenario's maneuver (held at the first row if the table
//! starts later). The draws do not depend on `spread`, so spread 0 starts on the targets with
//! random yaw.

use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{AgentId, InitialSpec, ScenarioSpec};
use crate::design::Design;
use crate::geometry::target;
use crate::maneuver::ManeuverTrajectory;

/// Initial states by index in `design.ids`.
pub fn initial_states(design: &Design, scenario: &ScenarioSpec, maneuver: &ManeuverTrajectory) -> Vec<Vector3<f64>> {
    let m0 = maneuver.eval(0.0);
    let targets0: Vec<Vector3<f64>> = design.nominal.iter().map(|g| target(g, design.theta, &m0.s, &m0.tau)).collect();
    initial_states_for(&design.ids, &targets0, &scenario.initial)
}

/// The same without a [`Design`]: `ids` ascending, `targets0[a]` = g*_{ids[a]}(0).
/// Explicit states missing from the map (validation forbids it) start on their target.
pub fn initial_states_for(ids: &[AgentId], targets0: &[Vector3<f64>], initial: &InitialSpec) -> Vec<Vector3<f64>> {
    assert_eq!(ids.len(), targets0.len());
    match initial {
        InitialSpec::Explicit(map) => ids
            .iter()
            .zip(targets0)
            .map(|(k, g0)| match map.get(k) {
                Some(v) => Vector3::new(v[0].0, v[1].0, v[2].0),
                None => *g0,
            })
            .collect(),
        InitialSpec::Random(r) => random_states(targets0, r.seed, r.position_spread),
    }
}

/// The random draw described in the module documentation (targets0 in ascending id order).
pub fn random_states(targets0: &[Vector3<f64>], seed: u64, spread: f64) -> Vec<Vector3<f64>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let pi = std::f64::consts::PI;
    targets0
        .iter()
        .map(|g0| {
            let dx: f64 = rng.gen::<f64>();
            let dy: f64 = rng.gen::<f64>();
            let phi: f64 = rng.gen::<f64>();
            Vector3::new(g0.x + spread * (2.0 * dx - 1.0), g0.y + spread * (2.0 * dy - 1.0), pi * (2.0 * phi - 1.0))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{RandomInitial, Real};
    use std::collections::BTreeMap;

    #[test]
    fn deterministic_and_in_range() {
        let t0: Vec<Vector3<f64>> = (0..9).map(|i| Vector3::new(i as f64, -(i as f64), 0.3)).collect();
        let ids: Vec<AgentId> = (1..=9).collect();
        let spec = InitialSpec::Random(RandomInitial { seed: 7, position_spread: 5.0 });
        let a = initial_states_for(&ids, &t0, &spec);
        let b = initial_states_for(&ids, &t0, &spec);
        assert_eq!(a, b);
        for (g, g0) in a.iter().zip(&t0) {
            assert!((g.x - g0.x).abs() <= 5.0 && (g.y - g0.y).abs() <= 5.0);
            assert!(g.z >= -std::f64::consts::PI && g.z < std::f64::consts::PI);
        }
        let c = initial_states_for(&ids, &t0, &InitialSpec::Random(RandomInitial { seed: 8, position_spread: 5.0 }));
        assert_ne!(a, c);
        // the draw order is dx, dy, φ per agent: agent 1's dx is the first draw of the stream
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let u: f64 = rng.gen();
        assert_eq!(a[0].x, t0[0].x + 5.0 * (2.0 * u - 1.0));
        // spread 0: on target, yaw still drawn (identical yaw stream)
        let z = random_states(&t0, 7, 0.0);
        for (k, g) in z.iter().enumerate() {
            assert_eq!((g.x, g.y), (t0[k].x, t0[k].y));
            assert_eq!(g.z, a[k].z);
        }
    }

    #[test]
    fn explicit_states() {
        let mut map = BTreeMap::new();
        map.insert(1, [Real(1.0), Real(2.0), Real(3.0)]);
        map.insert(2, [Real(-1.0), Real(0.0), Real(0.5)]);
        let s = initial_states_for(&[1, 2], &[Vector3::zeros(), Vector3::zeros()], &InitialSpec::Explicit(map));
        assert_eq!(s, vec![Vector3::new(1.0, 2.0, 3.0), Vector3::new(-1.0, 0.0, 0.5)]);
    }
}
