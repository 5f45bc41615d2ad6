//! `formation generate`: nominal shapes of any size, with the paper's scenario, for tests and
//! benchmarks. The sensing graph is then built by [`crate::sensing_design::design_graph`].
//!
//! Every shape: agents 1 and 2 are the leaders, two neighbouring agents near the centre; nominal
//! yaws uniform in [−π/4, π/4] (the paper's nominal yaws lie there), rounded to 1e-6 rad;
//! positions rounded to 1e-4 m; θ = auto. The scenario is the paper's (config/paper_example.yaml:
//! maneuver table, natural cubic, 45 s) with random initial states of the given seed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{AgentSpec, FormationFile, InitialSpec, RandomInitial, Real, ShapeFile, ShapeSpec, ThetaSpec};
use crate::error::{FormationError, Result};

/// Mean spacing of neighbouring agents (m); the paper's nine poses are about 2.5 m apart.
pub const SPACING: f64 = 2.5;

/// The paper's example, the source of the scenario of generated formations.
pub const PAPER_EXAMPLE: &str = include_str!("../../config/paper_example.yaml");

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// Uniform in a square of side SPACING·√n.
    Random,
    /// Row-major grid, ⌈√n⌉ columns, SPACING apart.
    Grid,
    /// A circle, neighbours SPACING apart (radius ≥ 3 m).
    Ring,
    /// A straight line along x, SPACING apart (collinear: needs θ off the line's direction).
    Line,
}

impl std::str::FromStr for ShapeKind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "random" => Ok(ShapeKind::Random),
            "grid" => Ok(ShapeKind::Grid),
            "ring" => Ok(ShapeKind::Ring),
            "line" => Ok(ShapeKind::Line),
            other => Err(format!("unknown shape `{other}` (expected random, grid, ring or line)")),
        }
    }
}

/// x rounded to `digits` decimals, as the shortest decimal (so the YAML shows it plainly).
fn round(x: f64, digits: usize) -> f64 {
    format!("{x:.digits$}").parse().unwrap_or(x)
}

/// Positions of `n` agents of the given kind.
fn positions(kind: ShapeKind, n: usize, rng: &mut ChaCha8Rng) -> Vec<[f64; 2]> {
    match kind {
        ShapeKind::Random => {
            let side = SPACING * (n as f64).sqrt();
            (0..n).map(|_| [side * (rng.gen::<f64>() - 0.5), side * (rng.gen::<f64>() - 0.5)]).collect()
        }
        ShapeKind::Grid => {
            let cols = (n as f64).sqrt().ceil() as usize;
            let rows = n.div_ceil(cols);
            (0..n)
                .map(|k| {
                    let (r, c) = (k / cols, k % cols);
                    [SPACING * (c as f64 - (cols as f64 - 1.0) / 2.0), SPACING * (r as f64 - (rows as f64 - 1.0) / 2.0)]
                })
                .collect()
        }
        ShapeKind::Ring => {
            let radius = (n as f64 * SPACING / (2.0 * std::f64::consts::PI)).max(3.0);
            (0..n)
                .map(|k| {
                    let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                    [radius * a.cos(), radius * a.sin()]
                })
                .collect()
        }
        ShapeKind::Line => (0..n).map(|k| [SPACING * (k as f64 - (n as f64 - 1.0) / 2.0), 0.0]).collect(),
    }
}

/// A SHAPE (no sensing graph) of `n` agents with the paper's scenario and initial seed `seed`.
pub fn generate_shape(n: usize, seed: u64, kind: ShapeKind) -> Result<ShapeFile> {
    if n < 3 {
        return Err(FormationError::Invalid {
            item: "N".into(),
            message: format!("{n} agents: a formation needs at least 3 (the two leaders and a follower)"),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_f0a7_1011_0000);
    let mut pos: Vec<[f64; 2]> =
        positions(kind, n, &mut rng).into_iter().map(|p| [round(p[0], 4), round(p[1], 4)]).collect();
    // Leaders: the agent nearest the centroid and its nearest neighbour, moved to ids 1 and 2.
    let c = pos.iter().fold([0.0, 0.0], |a, p| [a[0] + p[0] / n as f64, a[1] + p[1] / n as f64]);
    let d2 = |p: &[f64; 2], q: &[f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    let first = (0..n).min_by(|&a, &b| d2(&pos[a], &c).total_cmp(&d2(&pos[b], &c))).unwrap_or(0);
    pos.swap(0, first);
    let second = (1..n).min_by(|&a, &b| d2(&pos[a], &pos[0]).total_cmp(&d2(&pos[b], &pos[0]))).unwrap_or(1);
    pos.swap(1, second);
    let quarter = std::f64::consts::FRAC_PI_4;
    let agents = pos
        .iter()
        .enumerate()
        .map(|(k, p)| AgentSpec {
            id: k as u32 + 1,
            x: Real(p[0]),
            y: Real(p[1]),
            phi: Real(round(quarter * (2.0 * rng.gen::<f64>() - 1.0), 6)),
        })
        .collect();
    let paper = FormationFile::from_yaml(PAPER_EXAMPLE, "config/paper_example.yaml")?;
    let mut scenario = paper.scenario.ok_or_else(|| FormationError::Invalid {
        item: "config/paper_example.yaml".into(),
        message: "has no scenario".into(),
    })?;
    let spread = match scenario.initial {
        InitialSpec::Random(r) => r.position_spread,
        InitialSpec::Explicit(_) => 5.0,
    };
    scenario.initial = InitialSpec::Random(RandomInitial { seed, position_spread: spread });
    Ok(ShapeFile {
        formation: ShapeSpec {
            agents,
            leaders: vec![1, 2],
            theta: ThetaSpec::Auto,
            gains: paper.formation.gains,
            law: paper.formation.law,
            control_rate: paper.formation.control_rate,
            max_range: None,
        },
        scenario: Some(scenario),
        platform: Default::default(),
    })
}
