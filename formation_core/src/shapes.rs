//! `formation generate`: nominal shapes of any size, with the paper's scenario, for tests and
//! benchmarks. The sensing graph is then built by [`crate::sensing_design::design_graph`].
//!
//! Every shape: agents 1 and 2 are the leaders, two neighbouring agents near the centre; nominal
//! yaws uniform in [−π/4, π/4] (the paper's nominal yaws lie there), rounded to 1e-6 rad;
//! positions rounded to 1e-4 m; θ = auto. The scenario is the paper's (config/paper_example.yaml:
//! maneuver table, natural cubic, 45 s) with random initial states of the given seed; its
//! planner constraints are not copied (they describe the paper's team): `formation generate` /
//! `formation design` declare the new formation's own ([`declare_physical_constraints`]).
//!
//! Physical constraints ([`physical_constraints`]; also the planner's defaults for a file that
//! declares none): the safety radius r of eq:collision_constraint is the platforms' footprint
//! radius (crate::platform, default 0.25 m), reduced, if the nominal shape is tighter, to
//! r = d_min / (2·[`CLEARANCE_MARGIN`]) (d_min the closest nominal pair: the nominal shape keeps
//! 2r with a 25 % margin), rounded down to 1 mm. The sensing range r_max of
//! eq:range_constraint is [`RANGE_MARGIN`] times the longest sensing edge the file's own
//! maneuver ever asks for (the nominal edges, the scenario's table sampled every
//! [`RANGE_SAMPLE_INTERVAL`] and its goal), rounded up to 1 cm: the team's sensors cover the
//! scenario it was designed for with a 25 % margin, and a goal stretching the edges further is
//! rejected.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::config::{
    AgentSpec, ConstraintsSpec, FormationFile, InitialSpec, RandomInitial, Real, ShapeFile, ShapeSpec, ThetaSpec,
};
use crate::error::{FormationError, Result};
use crate::geometry::rot;
use crate::maneuver::ManeuverTrajectory;

/// Mean spacing of neighbouring agents (m); the paper's nine poses are about 2.5 m apart.
pub const SPACING: f64 = 2.5;

/// The paper's example, the source of the scenario of generated formations.
pub const PAPER_EXAMPLE: &str = include_str!("../../config/paper_example.yaml");

/// The shape of `formation generate` (serde names `random`, `grid`, `ring`, `line`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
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

impl ShapeKind {
    pub const ALL: [ShapeKind; 4] = [ShapeKind::Random, ShapeKind::Grid, ShapeKind::Ring, ShapeKind::Line];
}

crate::impl_names!(ShapeKind, "shape");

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
            gps: false,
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
    // the paper team's safety radius and sensing range are not this formation's
    if let Some(c) = scenario.constraints.as_mut() {
        c.safety_radius = None;
        c.sensing_range = None;
        if *c == ConstraintsSpec::default() {
            scenario.constraints = None;
        }
    }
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

/// r_max = RANGE_MARGIN × the longest sensing edge of the file's own maneuver.
pub const RANGE_MARGIN: f64 = 1.25;
/// The nominal shape keeps 2r·CLEARANCE_MARGIN between every pair.
pub const CLEARANCE_MARGIN: f64 = 1.25;
/// Sampling of the scenario's table for its longest edge (s).
pub const RANGE_SAMPLE_INTERVAL: f64 = 0.01;

/// The physical constraints of a formation file (module documentation), with what they come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhysicalConstraints {
    /// r of eq:collision_constraint (m).
    pub safety_radius: f64,
    /// r_max of eq:range_constraint (m).
    pub sensing_range: f64,
    /// The platforms' footprint radius (m).
    pub footprint_radius: f64,
    /// The closest pair of nominal positions d_min (m; +∞ for one agent).
    pub closest_pair: f64,
    /// The longest sensing edge of the nominal shape (m).
    pub longest_nominal_edge: f64,
    /// The longest sensing edge over the scenario's maneuver and goal (m; ≥ the nominal one).
    pub longest_edge: f64,
}

impl PhysicalConstraints {
    /// Whether r is below the footprint (the nominal shape is tighter than 2·footprint·margin).
    pub fn radius_reduced(&self) -> bool {
        self.safety_radius < self.footprint_radius
    }
}

fn floor_to(x: f64, step: f64) -> f64 {
    // shortest decimal of the rounded value, as written
    let v = (x / step).floor() * step;
    format!("{v:.6}").parse().unwrap_or(v)
}

fn ceil_to(x: f64, step: f64) -> f64 {
    let v = (x / step - 1e-9).ceil() * step;
    format!("{v:.6}").parse().unwrap_or(v)
}

/// r and r_max for `file` with scaling direction `theta` (the design's θ; module documentation).
pub fn physical_constraints(file: &FormationFile, theta: f64) -> Result<PhysicalConstraints> {
    let f = &file.formation;
    let pos = |id| f.agents.iter().find(|a| a.id == id).map(|a| Vector2::new(a.x.0, a.y.0));
    let ids = file.agent_ids();
    let footprint = file.platform.footprint_radius(&ids);
    let mut closest = f64::INFINITY;
    for (a, p) in f.agents.iter().enumerate() {
        for q in &f.agents[a + 1..] {
            closest = closest.min((p.x.0 - q.x.0).hypot(p.y.0 - q.y.0));
        }
    }
    // sensing edges in the θ-frame: ‖p*_i − p*_k‖ = ‖diag(s_x, s_y) R(θ)ᵀ (p̃_i − p̃_k)‖
    let rt = rot(theta).transpose();
    let mut edges = Vec::new();
    for (&k, sensed) in &f.sensing {
        for &i in sensed {
            if let (Some(pi), Some(pk)) = (pos(i), pos(k)) {
                edges.push(rt * (pi - pk));
            }
        }
    }
    let longest_at = |sx: f64, sy: f64| edges.iter().map(|e| (sx * e.x).hypot(sy * e.y)).fold(0.0, f64::max);
    let nominal = longest_at(1.0, 1.0);
    let mut longest = nominal;
    if let Some(sc) = &file.scenario {
        let man = ManeuverTrajectory::from_scenario(sc)?;
        let duration = sc.duration.unwrap_or_else(|| man.end()).max(man.end());
        let n = (duration / RANGE_SAMPLE_INTERVAL).ceil().max(1.0) as usize;
        for k in 0..=n {
            let m = man.eval(duration * k as f64 / n as f64);
            longest = longest.max(longest_at(m.s.x, m.s.y));
        }
        for row in &sc.table {
            longest = longest.max(longest_at(row[1].0, row[3].0));
        }
        if let Some(g) = &sc.goal {
            longest = longest.max(longest_at(g.s[0].0, g.s[1].0));
        }
    }
    let safety_radius = floor_to(footprint.min(closest / (2.0 * CLEARANCE_MARGIN)), 1e-3);
    let sensing_range = ceil_to(RANGE_MARGIN * longest, 1e-2);
    if !(safety_radius > 0.0 && sensing_range.is_finite() && sensing_range > 0.0) {
        return Err(FormationError::Invalid {
            item: "formation.agents".into(),
            message: format!(
                "no physical constraints: closest nominal pair {closest} m, longest sensing edge {longest} m (agents must be apart and sense someone)"
            ),
        });
    }
    Ok(PhysicalConstraints {
        safety_radius,
        sensing_range,
        footprint_radius: footprint,
        closest_pair: closest,
        longest_nominal_edge: nominal,
        longest_edge: longest,
    })
}

/// Write r and r_max into `file`'s `scenario.constraints` where the scenario does not declare
/// them (declared values are kept); returns one line per value for the file's header. A file
/// without a scenario gets nothing (the planner then uses [`physical_constraints`] with a warning).
pub fn declare_physical_constraints(file: &mut FormationFile, theta: f64) -> Result<Vec<String>> {
    let pc = physical_constraints(file, theta)?;
    let Some(sc) = file.scenario.as_mut() else {
        return Ok(vec![format!(
            "no scenario: the planner uses safety_radius r = {} m and sensing_range r_max = {} m by default",
            pc.safety_radius, pc.sensing_range
        )]);
    };
    let c = sc.constraints.get_or_insert_with(ConstraintsSpec::default);
    let mut notes = Vec::new();
    match c.safety_radius {
        Some(r) => notes.push(format!("safety_radius r = {r} m (declared)")),
        None => {
            c.safety_radius = Some(pc.safety_radius);
            notes.push(if pc.radius_reduced() {
                format!(
                    "safety_radius r = {} m (eq:collision_constraint): the footprint radius {} m reduced to the closest nominal pair {:.4} m / {}",
                    pc.safety_radius, pc.footprint_radius, pc.closest_pair, 2.0 * CLEARANCE_MARGIN
                )
            } else {
                format!("safety_radius r = {} m (eq:collision_constraint): the platforms' footprint radius", pc.safety_radius)
            });
        }
    }
    match c.sensing_range {
        Some(r) => notes.push(format!("sensing_range r_max = {r} m (declared)")),
        None => {
            c.sensing_range = Some(pc.sensing_range);
            notes.push(format!(
                "sensing_range r_max = {} m (eq:range_constraint): {RANGE_MARGIN} x the longest sensing edge of the scenario, {:.4} m (nominal {:.4} m)",
                pc.sensing_range, pc.longest_edge, pc.longest_nominal_edge
            ));
        }
    }
    Ok(notes)
}
