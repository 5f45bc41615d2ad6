//! `formation design` (formation_core::sensing_design) and `formation generate`
//! (formation_core::shapes): every output passes the full check, its edges are measured against
//! independent computations, and each impossible shape is refused with a message naming why.

use std::collections::BTreeMap;
use std::path::Path;

use formation_core::config::{AgentId, AgentSpec, FormationFile, Real, ShapeFile, ThetaSpec};
use formation_core::design::{check, Design};
use formation_core::geometry::a_matrix;
use formation_core::sensing_design::{design_graph, GraphDesign, SEP_MARGIN};
use formation_core::shapes::{generate_shape, ShapeKind};
use formation_core::FormationError;
use proptest::prelude::*;

fn paper() -> FormationFile {
    FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap()
}

/// The paper example's nine nominal poses, leaders, θ and scenario, without its graph.
fn paper_shape() -> ShapeFile {
    let f = paper();
    let text = f.to_yaml(&[]);
    let mut shape_text = String::new();
    let mut skip = false;
    for l in text.lines() {
        if l == "  sensing:" || l == "  deps:" {
            skip = true;
            continue;
        }
        if skip && l.starts_with("    ") {
            continue;
        }
        skip = false;
        shape_text += l;
        shape_text += "\n";
    }
    ShapeFile::from_yaml(&shape_text, "paper shape").unwrap()
}

fn positions(f: &FormationFile) -> BTreeMap<AgentId, (f64, f64)> {
    f.formation.agents.iter().map(|a| (a.id, (a.x.0, a.y.0))).collect()
}

/// Longest and total sensing edge of a complete file, from its `sensing:` map.
fn edge_lengths(f: &FormationFile) -> (f64, f64) {
    let p = positions(f);
    let d = |a: AgentId, b: AgentId| (p[&a].0 - p[&b].0).hypot(p[&a].1 - p[&b].1);
    let mut longest: f64 = 0.0;
    let mut total = 0.0;
    for (&k, s) in &f.formation.sensing {
        for &i in s {
            longest = longest.max(d(i, k));
            total += d(i, k);
        }
    }
    (longest, total)
}

/// Everything a designed file must satisfy, checked on the YAML as written.
fn assert_good(d: &GraphDesign, shape: &ShapeFile) {
    let text = d.file.to_yaml(&["test".into()]);
    let back = FormationFile::from_yaml(&text, "designed").unwrap();
    assert_eq!(back, d.file, "YAML round trip");
    let rep = check(&back);
    assert!(rep.admissible, "not admissible: {:?}", rep.failures);
    for name in ["ass_c", "ass_2rootrank", "ass_2rootstab", "2_rooted", "rank_m", "m_ff_nonsingular"] {
        assert!(rep.assumptions[name].ok, "{name}");
    }
    let n = shape.formation.agents.len();
    assert_eq!(back.formation.sensing.len(), n - 2, "every follower senses");
    assert!(back.formation.sensing.values().all(|s| s.len() == 2 && s[0] != s[1]));
    let (longest, total) = edge_lengths(&back);
    assert!((longest - d.stats.longest_edge).abs() < 1e-9 && (total - d.stats.total_length).abs() < 1e-6);
    assert!(longest >= d.stats.lower_bound_longest - 1e-12, "bound above the result: {:?}", d.stats);
    assert!(total >= d.stats.lower_bound_total - 1e-9, "total bound above the result: {:?}", d.stats);
    if let Some(r) = shape.formation.max_range {
        assert!(longest <= r + 1e-12, "edge {longest} beyond max_range {r}");
    }
    // the nominal poses and the scenario are the shape's
    assert_eq!(back.formation.agents, shape.formation.agents);
    assert_eq!(back.scenario, shape.scenario);
}

/// The shape's two leaders share a θ-frame coordinate (only the yaw for θ = auto, which is chosen
/// off their direction) to within the designer's margin, SEP_MARGIN of the largest |coordinate|
/// (at least 1): then the designer must refuse (Lemma lemma_leader_selection; the leaders are the
/// shape's, not the designer's to choose). Computed here from the poses, independently.
fn leaders_within_margin(shape: &ShapeFile) -> bool {
    let a = &shape.formation.agents;
    let pose = |id: AgentId| a.iter().find(|s| s.id == id).map(|s| (s.x.0, s.y.0, s.phi.0)).unwrap();
    let scale_p = a.iter().map(|s| s.x.0.abs().max(s.y.0.abs())).fold(1.0, f64::max);
    let scale_phi = a.iter().map(|s| s.phi.0.abs()).fold(1.0, f64::max);
    let (p, q) = (pose(shape.formation.leaders[0]), pose(shape.formation.leaders[1]));
    let (dx, dy, dphi) = (p.0 - q.0, p.1 - q.1, p.2 - q.2);
    let yaw = dphi.abs() <= SEP_MARGIN * scale_phi;
    match shape.formation.theta {
        ThetaSpec::Auto => yaw,
        ThetaSpec::Value(t) => {
            let (s, c) = t.sin_cos();
            let near = |d: f64| d.abs() <= SEP_MARGIN * scale_p;
            yaw || near(c * dx + s * dy) || near(-s * dx + c * dy)
        }
    }
}

/// The design, or None after checking that it was refused because of the leaders (and only then).
fn design_unless_leaders_refused(shape: &ShapeFile) -> Option<GraphDesign> {
    if leaders_within_margin(shape) {
        let e = design_graph(shape).unwrap_err().to_string();
        assert!(e.contains("leaders 1 and 2") && e.contains("singular leader configuration"), "{e}");
        return None;
    }
    Some(design_graph(shape).unwrap())
}

proptest! {
    // Fresh seeds every run (proptest's default); a failing case is saved, shrunk, in
    // sensing_design.proptest-regressions and re-run first from then on.
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]
    /// Random shapes, n = 9 … 500: every design passes the full check, edges ≥ the bounds (or the
    /// leaders are refused, see `leaders_within_margin`).
    #[test]
    fn random_shapes_always_designed(n in 9usize..=500, seed in 0u64..1_000_000) {
        let shape = generate_shape(n, seed, ShapeKind::Random).unwrap();
        if let Some(d) = design_unless_leaders_refused(&shape) {
            assert_good(&d, &shape);
        }
    }

    /// The same with a given θ (not auto) and with a max_range just above the found optimum.
    #[test]
    fn random_shapes_given_theta_and_range(n in 9usize..=120, seed in 0u64..1_000_000) {
        let mut shape = generate_shape(n, seed, ShapeKind::Random).unwrap();
        shape.formation.theta = ThetaSpec::Value(0.3);
        let Some(d) = design_unless_leaders_refused(&shape) else { return Ok(()) };
        assert_good(&d, &shape);
        shape.formation.max_range = Some(d.stats.longest_edge * 1.000001);
        let d2 = design_graph(&shape).unwrap();
        assert_good(&d2, &shape);
    }
}

/// Found by a fresh draw of `random_shapes_given_theta_and_range`: at θ = 0.3 the leaders of this
/// shape differ by 1.21e-3 m in x_θ, within the designer's margin (SEP_MARGIN × 12.1 m = 1.21e-3 m):
/// refused, naming the leaders and the coordinate; with θ = auto the same shape is designed.
#[test]
fn refuses_theta_with_leaders_level_within_margin() {
    let mut shape = generate_shape(99, 526_202, ShapeKind::Random).unwrap();
    shape.formation.theta = ThetaSpec::Value(0.3);
    assert!(leaders_within_margin(&shape));
    let e = refusal(&shape);
    assert!(
        e.contains("leaders 1 and 2") && e.contains("x_theta") && e.contains("singular leader configuration"),
        "{e}"
    );
    assert!(e.contains("theta: auto"), "{e}");
    shape.formation.theta = ThetaSpec::Auto;
    assert!(!leaders_within_margin(&shape));
    assert_good(&design_graph(&shape).unwrap(), &shape);
}

/// Found by a random draw of `random_shapes_given_theta_and_range` (CI, 2026-12-15): with θ = 0.3
/// the designed graph of this 91-agent shape failed the dense-SVD rank check of M by one (rank
/// 3n − 7 = 266).
///
/// Cause: the check's tolerance, not the graph. M (273 × 273, σ_max = 7.52) has six singular
/// values ≤ 2.3e-16 (the kernel A(g̃, θ) of Lemma LaplacianProperties, rounded zeros) and its
/// smallest non-zero one, σ_267 = 6.90e-9 (coordinate y_θ), is real: 6.89791e-9 again in 60-digit
/// arithmetic (mpmath), and det M̂_ff^y = −5.04e-11 ≠ 0 (block triangular over the DEPs, nearly all
/// ℓ = 1: the product of the w_ij). So rank M = 3n − 6 exactly (Theorem the:rankL), as the per-DEP
/// checks said. The old tolerance, 1e-9·√(3n)·σ_max = 1.24e-7, was a bound on the condition number
/// (6e7; this M has 1.1e9) posing as a rank test, and only below DENSE_LIMIT agents. The check now
/// counts as zero what is within the SVD's rounding, 3n·ε·σ_max = 4.6e-13 (`design::dense_rank`):
/// four orders of magnitude below σ_267, three above the zeros.
///
/// Why M is ill-conditioned (left to the designer, which does not optimise it): entry pairs nearly
/// level in y_θ (|w_ij| down to 2.9e-3 m for edges of metres) make followers extrapolate with
/// coefficients up to 270, compounded down the DEP cascade (cond M̂_ff^y ≈ 1.5e9).
#[test]
fn designer_with_given_theta_on_shape_91_277342() {
    let mut shape = generate_shape(91, 277_342, ShapeKind::Random).unwrap();
    shape.formation.theta = ThetaSpec::Value(0.3);
    let d = design_graph(&shape).unwrap();
    assert_good(&d, &shape);
    let n = 91;
    assert_eq!(d.report.rank_m, Some(3 * n - 6), "{}", d.report.rank_method);
    // Independently: M's singular values have a clear gap at 3n − 6, the six below it are the
    // kernel the theory predicts (M·A = 0, rank A = 6), the ones above are far above rounding.
    let design = Design::new(&d.file).unwrap();
    let m = design.laplacian_dense();
    let mut sv: Vec<f64> = m.clone().singular_values().iter().copied().collect();
    sv.sort_by(|a, b| b.total_cmp(a));
    let rounding = f64::EPSILON * sv[0];
    eprintln!(
        "σ_max {:.3e}, σ_(3n-6) {:.3e}, σ_(3n-5) {:.3e}, ε·σ_max {rounding:.1e}",
        sv[0],
        sv[3 * n - 7],
        sv[3 * n - 6]
    );
    assert!(sv[3 * n - 7] > 1e5 * rounding, "σ_(3n-6) = {:.3e}", sv[3 * n - 7]);
    assert!(sv[3 * n - 6..].iter().all(|&s| s < 10.0 * rounding), "{:?}", &sv[3 * n - 6..]);
    let a = a_matrix(&design.nominal, design.theta);
    assert!((&m * &a).norm() < 1e-12 * m.norm() * a.norm());
    assert_eq!(a.clone().svd(false, false).rank(1e-9 * a.norm()), 6);
}

#[test]
fn every_generated_kind_is_designed() {
    for kind in [ShapeKind::Random, ShapeKind::Grid, ShapeKind::Ring, ShapeKind::Line] {
        for n in [3usize, 4, 9, 21, 51, 200] {
            let shape = generate_shape(n, 1, kind).unwrap();
            let d = design_graph(&shape).unwrap_or_else(|e| panic!("{kind:?} n = {n}: {e}"));
            assert_good(&d, &shape);
        }
    }
}

/// The generated 21- and 51-agent formations the system tests run are deterministic.
#[test]
fn generate_is_deterministic() {
    for n in [21, 51] {
        let a = design_graph(&generate_shape(n, 1, ShapeKind::Random).unwrap()).unwrap();
        let b = design_graph(&generate_shape(n, 1, ShapeKind::Random).unwrap()).unwrap();
        assert_eq!(a.file.to_yaml(&[]), b.file.to_yaml(&[]));
        let c = design_graph(&generate_shape(n, 2, ShapeKind::Random).unwrap()).unwrap();
        assert_ne!(a.file.formation.agents, c.file.formation.agents, "another seed, another shape");
    }
}

/// The paper's nine poses (θ = 0): an admissible graph whose longest edge is no longer than
/// the paper's graph (NOTES.md) and equal to the lower bound √10 (so optimal).
#[test]
fn paper_poses_designed_no_longer_than_papers_graph() {
    let shape = paper_shape();
    let d = design_graph(&shape).unwrap();
    assert_good(&d, &shape);
    let (paper_longest, paper_total) = edge_lengths(&paper());
    assert!((paper_longest - 13f64.sqrt()).abs() < 1e-12, "the paper's graph: edges (2,3), (1,5) of length √13");
    let (longest, total) = edge_lengths(&d.file);
    eprintln!("paper graph: longest {paper_longest:.4}, total {paper_total:.4}; designed: longest {longest:.4}, total {total:.4}, bound {:.4}", d.stats.lower_bound_longest);
    assert!(longest <= paper_longest + 1e-12);
    assert!((d.stats.lower_bound_longest - 10f64.sqrt()).abs() < 1e-12, "{:?}", d.stats);
    assert!((longest - d.stats.lower_bound_longest).abs() < 1e-12, "optimal: {:?}", d.stats);
    // 2-connectivity below √10 fails: with every pair shorter than √10 some agent is a cut or
    // unreachable, so max_range = 3.1 must be refused naming agents.
    let mut tight = shape.clone();
    tight.formation.max_range = Some(3.1);
    let e = design_graph(&tight).unwrap_err().to_string();
    assert!(e.contains("max_range") || e.contains("<= 3.1"), "{e}");
    assert!(e.contains("agents ["), "{e}");
}

fn shape_of(points: &[(f64, f64, f64)], theta: ThetaSpec) -> ShapeFile {
    let mut s = paper_shape();
    s.formation.agents = points
        .iter()
        .enumerate()
        .map(|(k, &(x, y, phi))| AgentSpec { id: k as AgentId + 1, x: Real(x), y: Real(y), phi: Real(phi), gps: false })
        .collect();
    s.formation.theta = theta;
    s
}

fn refusal(s: &ShapeFile) -> String {
    match design_graph(s) {
        Ok(d) => panic!("designed {:?}", d.file.formation.sensing),
        Err(e) => e.to_string(),
    }
}

#[test]
fn refuses_fewer_than_three_agents() {
    let s = shape_of(&[(0.0, 0.0, 0.1), (1.0, 2.0, 0.3)], ThetaSpec::Auto);
    let e = refusal(&s);
    assert!(e.contains("2 agents") && e.contains("at least 3"), "{e}");
    assert!(matches!(design_graph(&s), Err(FormationError::Invalid { .. })));
}

#[test]
fn refuses_leaders_at_the_same_point() {
    let s = shape_of(&[(1.0, 1.0, 0.1), (1.0, 1.0, 0.5), (3.0, 2.0, -0.2), (0.0, 4.0, 0.3)], ThetaSpec::Auto);
    let e = refusal(&s);
    assert!(e.contains("leaders 1 and 2") && e.contains("same nominal position"), "{e}");
}

#[test]
fn refuses_unreachable_agents_under_max_range() {
    // agent 5 is 10 m from everyone else
    let mut s = shape_of(
        &[(0.0, 0.0, 0.1), (1.0, 0.5, 0.5), (0.4, 1.2, -0.2), (1.3, 1.5, 0.3), (11.0, 12.0, -0.4)],
        ThetaSpec::Auto,
    );
    s.formation.max_range = Some(3.0);
    let e = refusal(&s);
    assert!(e.contains("agents [5]") && e.contains("3"), "{e}");
    // agent 4 reaches the others only through agent 3 within range
    let mut s = shape_of(&[(0.0, 0.0, 0.1), (1.0, 0.5, 0.5), (0.5, 2.0, -0.2), (0.8, 4.5, 0.3)], ThetaSpec::Auto);
    s.formation.max_range = Some(2.6);
    let e = refusal(&s);
    assert!(e.contains("agents [4] reach the leaders only through agent 3"), "{e}");
    // without the range both are designed
    s.formation.max_range = None;
    assert_good(&design_graph(&s).unwrap(), &s);
}

#[test]
fn refuses_collinear_shapes_that_make_m_ff_singular() {
    // a line along x at θ = 0: every y_theta difference is zero
    let pts: Vec<(f64, f64, f64)> = (0..6).map(|k| (k as f64, 2.0, 0.1 * k as f64)).collect();
    let e = refusal(&shape_of(&pts, ThetaSpec::Value(0.0)));
    assert!(e.contains("collinear") && e.contains("y_theta") && e.contains("singular"), "{e}");
    // along y at θ = π/2 … the same in x_theta… and one yaw for everyone
    let pts: Vec<(f64, f64, f64)> = (0..6).map(|k| (k as f64, 0.5 * k as f64 + 0.1 * (k % 2) as f64, 0.25)).collect();
    let e = refusal(&shape_of(&pts, ThetaSpec::Auto));
    assert!(e.contains("same nominal yaw") && e.contains("singular"), "{e}");
    // the same line at θ = auto is admissible (θ off the line's direction)
    let pts: Vec<(f64, f64, f64)> = (0..6).map(|k| (k as f64, 2.0, 0.1 * k as f64)).collect();
    let s = shape_of(&pts, ThetaSpec::Auto);
    assert_good(&design_graph(&s).unwrap(), &s);
}

#[test]
fn shape_files_with_a_graph_are_refused_with_a_hint() {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
    let e = ShapeFile::from_yaml(&text, "paper_example.yaml").unwrap_err().to_string();
    assert!(
        e.contains("sensing") && e.contains("formation design builds it") || e.contains("`formation design` builds it"),
        "{e}"
    );
}

/// The YAML writer keeps every scenario field (obstacles, constraints, goal).
#[test]
fn yaml_round_trip_keeps_planner_fields() {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
    // (constraints only if the example has none of its own: a second one is a duplicate field)
    let constraints =
        if text.contains("\n  constraints:") { "" } else { "  constraints: { safety_radius: 0.5, max_speed: 4 }\n" };
    let text = text.replacen(
        "  duration: 45\n",
        &format!("  duration: 45\n  obstacles:\n    - {{ name: \"rock: 1\", vertices: [[0, 0], [1, 0], [0.5, 1]] }}\n{constraints}  goal: {{ s: [1, 1, 1], tau: [3, \"pi/4\", 0], duration: 10 }}\n"),
        1,
    );
    let f = FormationFile::from_yaml(&text, "with planner fields").unwrap();
    let sc = f.scenario.as_ref().unwrap();
    assert_eq!(sc.obstacles.len(), 1);
    assert!(sc.constraints.is_some() && sc.goal.is_some());
    let back = FormationFile::from_yaml(&f.to_yaml(&["x".into()]), "written").unwrap();
    assert_eq!(back, f);
    // and every complete formation file of config/
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
    let mut count = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if let Ok(f) = FormationFile::load(&p) {
            let back = FormationFile::from_yaml(&f.to_yaml(&[]), "written").unwrap();
            assert_eq!(back, f, "{}", p.display());
            count += 1;
        }
    }
    assert!(count >= 2, "config/ formation files: {count}");
}
