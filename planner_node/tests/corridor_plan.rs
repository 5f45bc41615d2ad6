//! The corridor scenario (config/corridor.yaml) planned in-process: the straight transition hits
//! the wall, the optimizer's plan passes the gap by compressing s_y only and restores the goal.

mod common;

use planner_node::constraints::closest_obstacle;
use common::corridor_planner;

#[test]
fn corridor_goal_is_planned_through_the_gap() {
    let (mut p, goal, t0) = corridor_planner();
    let t = std::time::Instant::now();
    let st = p.on_goal(&goal, t0).unwrap_or_else(|e| panic!("rejected: {}", e.reason));
    eprintln!("planned in {:?}: {}", t.elapsed(), st.reason);
    assert!(st.reason.contains("shaped around 2 obstacle(s)"), "{}", st.reason);
    let nom = p.nominal().clone();
    let cons = p.config().constraints.clone();
    let (mut min_sy, mut max_dsx, mut min_clear) = (f64::INFINITY, 0.0_f64, f64::INFINITY);
    let mut t = t0;
    while t <= st.t_end + 0.5 {
        let k = p.kinematics(t);
        min_sy = min_sy.min(k.s[1]);
        max_dsx = max_dsx.max((k.s[0] - 1.0).abs());
        min_clear = min_clear.min(closest_obstacle(&nom, &cons.obstacles, &k).unwrap().0);
        t += 1e-3;
    }
    eprintln!("min s_y {min_sy:.4}, max |s_x - 1| {max_dsx:.3e}, min clearance {min_clear:.4}, T = {:.3}", st.t_end - t0);
    assert!(min_clear >= 0.3, "a target came within {min_clear} of a wall");
    // y-spread of the targets must fit the gap minus margins: 8 s_y <= 4 - 2·0.3
    assert!(min_sy <= 3.4 / 8.0 + 1e-9, "s_y never compressed enough: {min_sy}");
}
