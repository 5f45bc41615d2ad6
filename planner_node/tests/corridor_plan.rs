//! The corridor scenario (config/corridor.yaml) planned in-process: the straight transition hits
//! the wall, the optimizer's plan passes the gap by compressing s_y only and restores the goal.

mod common;

use common::corridor_planner;
use planner_node::constraints::closest_obstacle;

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
    let mut min_sy_away = f64::INFINITY; // s_y while the team is > 6 m from the wall
    let mut t = t0;
    let mut profile = vec![];
    while t <= st.t_end + 0.5 {
        if ((t - t0) * 1000.0).round() as i64 % 1000 == 0 {
            let k = p.kinematics(t);
            profile.push(format!("{:.0}:{:.2}/{:.1}", t - t0, k.s[1], k.tau[0]));
        }
        let k = p.kinematics(t);
        min_sy = min_sy.min(k.s[1]);
        if k.tau[0].abs() > 4.0 + 0.5 + 0.3 + 6.0 {
            min_sy_away = min_sy_away.min(k.s[1]);
        }
        max_dsx = max_dsx.max((k.s[0] - 1.0).abs());
        min_clear = min_clear.min(closest_obstacle(&nom, &cons.obstacles, &k).unwrap().0);
        t += 1e-3;
    }
    eprintln!("s_y/tau_x each second: {}", profile.join(" "));
    eprintln!(
        "min s_y {min_sy:.4}, max |s_x - 1| {max_dsx:.3e}, min clearance {min_clear:.4}, T = {:.3}",
        st.t_end - t0
    );
    assert!(min_clear >= 0.3, "a target came within {min_clear} of a wall");
    // y-spread of the targets must fit the gap minus margins: 8 s_y <= 4 - 2·0.3
    assert!(min_sy <= 3.4 / 8.0 + 1e-9, "s_y never compressed enough: {min_sy}");
    assert_eq!(max_dsx, 0.0, "s_x changed: one axis only");
    assert!(min_sy_away > 0.95, "s_y compressed far from the wall: {min_sy_away}");
}
