//! Physical constraints by default (issue 18): on the README's paper example, on a
//! `formation generate` output and on a file that declares nothing, the planner built as the node
//! builds it (planner_node::constraints::constraints_of_file) rejects a goal collapsing the team
//! (eq:collision_constraint) and one stretching every sensing edge 40× (eq:range_constraint),
//! and still accepts a feasible goal.

use formation_core::config::{FormationFile, ThetaSpec};
use formation_core::design::Design;
use formation_core::maneuver::ManeuverTrajectory;
use formation_core::sensing_design::design_graph;
use formation_core::shapes::{declare_physical_constraints, generate_shape, ShapeKind};
use planner_node::constraints::{constraints_of_file, ConstraintOverrides};
use planner_node::*;

fn paper_text() -> String {
    std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml"))
        .unwrap()
}

/// What `formation generate N --seed S --shape K` writes, read back.
fn generated(n: usize, seed: u64, kind: ShapeKind) -> FormationFile {
    let mut d = design_graph(&generate_shape(n, seed, kind).unwrap()).unwrap();
    declare_physical_constraints(&mut d.file, d.stats.theta).unwrap();
    FormationFile::from_yaml(&d.file.to_yaml(&[]), "generated").unwrap()
}

/// The planner as planner_node's main builds it: θ resolved, the constraints of the file, the
/// scenario table from t = 0. Returns it with the warnings about defaults.
fn planner_of(file: &FormationFile) -> (Planner, Vec<String>) {
    let theta = match file.formation.theta {
        ThetaSpec::Value(t) => t,
        ThetaSpec::Auto => Design::new(file).unwrap().theta,
    };
    let nominal = Nominal::from_file(file, Some(theta)).unwrap();
    let (constraints, warnings) = constraints_of_file(file, theta, &ConstraintOverrides::default()).unwrap();
    let sc = file.scenario.as_ref().unwrap();
    let traj = ManeuverTrajectory::from_scenario(sc).unwrap();
    let duration = sc.duration.unwrap_or(traj.end());
    let initial = InitialPlan::Table { traj, start_time: 0.0, duration, origin: "test".into() };
    let p = Planner::new(nominal, PlannerConfig { constraints, ..Default::default() }, initial).unwrap();
    (p, warnings)
}

const COLLAPSE: Goal = Goal { s: [0.001, 0.001, 1.0], tau: [0.0, 0.0, 0.0], duration: 5.0 };
const STRETCH: Goal = Goal { s: [40.0, 40.0, 1.0], tau: [0.0, 0.0, 0.0], duration: 5.0 };
const FEASIBLE: Goal = Goal { s: [1.0, 1.0, 1.0], tau: [0.0, 0.0, 0.0], duration: 5.0 };

/// The three goals at clock time `now` (each on a fresh planner).
fn check_goals(name: &str, file: &FormationFile, now: f64) {
    for (goal, want) in
        [(COLLAPSE, Some("eq:collision_constraint")), (STRETCH, Some("eq:range_constraint")), (FEASIBLE, None)]
    {
        let (mut p, _) = planner_of(file);
        match (p.on_goal(&goal, now), want) {
            (Err(st), Some(w)) => {
                assert!(
                    st.reason.contains(w),
                    "{name} at t = {now}: {goal:?} rejected without naming {w}: {}",
                    st.reason
                );
                eprintln!("{name} at t = {now}: {:?} rejected: {}", goal.s, st.reason);
            }
            (Ok(st), None) => eprintln!("{name} at t = {now}: {:?} accepted: {}", goal.s, st.reason),
            (Ok(st), Some(w)) => {
                panic!("{name} at t = {now}: {goal:?} accepted ({}), expected a rejection naming {w}", st.reason)
            }
            (Err(st), None) => panic!("{name} at t = {now}: feasible {goal:?} rejected: {}", st.reason),
        }
    }
}

#[test]
fn the_paper_example_rejects_collapse_and_stretch() {
    let file = FormationFile::from_yaml(&paper_text(), "config/paper_example.yaml").unwrap();
    let c = file.scenario.as_ref().unwrap().constraints.unwrap();
    assert!(c.safety_radius.is_some() && c.sensing_range.is_some(), "the shipped example declares r and r_max");
    let (p, warnings) = planner_of(&file);
    assert!(warnings.is_empty(), "{warnings:?}");
    assert!(p.plan_warnings(f64::NEG_INFINITY).is_empty(), "the example's own table meets its constraints");
    for now in [0.0, 12.0, 46.0] {
        check_goals("paper_example", &file, now);
    }
}

#[test]
fn a_generated_formation_rejects_collapse_and_stretch() {
    for (n, seed, kind) in [(12, 1, ShapeKind::Random), (16, 2, ShapeKind::Grid), (30, 1, ShapeKind::Random)] {
        let file = generated(n, seed, kind);
        let c = file.scenario.as_ref().unwrap().constraints.unwrap();
        assert!(c.safety_radius.is_some() && c.sensing_range.is_some(), "generate declares r and r_max");
        let (_, warnings) = planner_of(&file);
        assert!(warnings.is_empty(), "{warnings:?}");
        // at the end of the table (holding s = (2, 2, 1)): the table's s_x = 0 phase may bring
        // the targets of a random shape closer than 2r, which the planner reports and keeps
        check_goals(&format!("generate {n} --seed {seed} --shape {kind:?}"), &file, 46.0);
    }
}

#[test]
fn a_file_without_the_values_gets_the_defaults_and_a_warning() {
    let text = paper_text();
    let start = text.find("  constraints:\n").unwrap();
    let end = text[start..].find("  initial:").unwrap() + start;
    let bare = format!("{}{}", &text[..start], &text[end..]);
    let file = FormationFile::from_yaml(&bare, "bare").unwrap();
    assert!(file.scenario.as_ref().unwrap().constraints.is_none());
    let (p, warnings) = planner_of(&file);
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    assert!(warnings[0].contains("no safety radius") && warnings[0].contains("r = 0.25 m"), "{}", warnings[0]);
    assert!(warnings[1].contains("no sensing range") && warnings[1].contains("r_max = 22.99 m"), "{}", warnings[1]);
    let c = &p.config().constraints;
    assert_eq!((c.safety_radius, c.sensing_range), (Some(0.25), Some(22.99)));
    for now in [0.0, 46.0] {
        check_goals("paper_example without constraints", &file, now);
    }
    // a declared platform footprint is the safety radius (no warning for it)
    let file =
        FormationFile::from_yaml(&format!("platform: {{ kind: omni, footprint_radius: 0.3 }}\n{bare}"), "fp").unwrap();
    let (p, warnings) = planner_of(&file);
    assert_eq!(warnings.len(), 1, "{warnings:?}");
    assert_eq!(p.config().constraints.safety_radius, Some(0.3));
    // parameters win over everything
    let o = ConstraintOverrides { safety_radius: Some(0.1), sensing_range: Some(50.0), ..Default::default() };
    let (c, warnings) = constraints_of_file(&file, 0.0, &o).unwrap();
    assert!(warnings.is_empty());
    assert_eq!((c.safety_radius, c.sensing_range), (Some(0.1), Some(50.0)));
}
