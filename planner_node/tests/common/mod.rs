// (shared by the planner's integration tests; included with `mod common;`)
#![allow(dead_code)]

use formation_core::config::FormationFile;
use planner_node::*;

pub fn config_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config").join(name)
}

pub fn load(name: &str) -> FormationFile {
    FormationFile::load(&config_path(name)).unwrap()
}

/// The corridor scenario's planner: nominal, constraints and obstacles from config/corridor.yaml,
/// holding the table's first row.
pub fn corridor_planner() -> (Planner, Goal, f64) {
    let file = load("corridor.yaml");
    let sc = file.scenario.clone().unwrap();
    let c = sc.constraints.unwrap();
    let nominal = Nominal::from_file(&file, None).unwrap();
    let obstacles = sc.obstacles.iter().enumerate().map(|(k, o)| ConvexPolygon::from_spec(k, o).unwrap()).collect();
    let constraints = Constraints {
        limits: Limits { max_speed: c.max_speed, max_accel: c.max_accel },
        safety_radius: c.safety_radius,
        sensing_range: c.sensing_range,
        obstacle_margin: c.obstacle_margin.unwrap(),
        obstacles,
    };
    let row = &sc.table[0];
    let initial = InitialPlan::Hold { s: [row[1].0, row[3].0, row[5].0], tau: [row[2].0, row[4].0, row[6].0] };
    let p = Planner::new(nominal, PlannerConfig { constraints, ..Default::default() }, initial).unwrap();
    let g = sc.goal.unwrap();
    let goal = Goal { s: g.s.map(|x| x.0), tau: g.tau.map(|x| x.0), duration: g.duration };
    (p, goal, sc.table.last().unwrap()[0].0)
}
