//! The corridor scenario (config/corridor.yaml) as separate OS processes in lockstep: the planner
//! plans the scenario's goal through a 4 m gap in a wall (the formation is 8 m wide), compressing
//! s_y only; the run's trajectory.csv is checked independently of the planner: every target stays
//! ≥ r_a from both wall parts, the x-extent never changes (one axis compressed), the y-extent
//! shrinks below the gap and comes back to the goal shape, and the agents track their targets as
//! closely as in the paper example.

use std::time::Duration;

use formation_tests::*;

/// Distance from (x, y) to the axis-aligned rectangle [x0, x1] × [y0, y1] (0 inside).
fn rect_dist(x: f64, y: f64, r: [f64; 4]) -> f64 {
    let dx = (r[0] - x).max(0.0).max(x - r[1]);
    let dy = (r[2] - y).max(0.0).max(y - r[3]);
    dx.hypot(dy)
}

#[test]
fn corridor_passage_lockstep() {
    let dir = tempfile::Builder::new().prefix("formation-corridor-").tempdir().unwrap();
    let out = dir.path().join("corridor");
    let formation = root().join("config/corridor.yaml");
    let t = std::time::Instant::now();
    let summary = run_example(
        &out,
        21,
        &["--mode", "lockstep", "--rate", "100", "--formation", formation.to_str().unwrap()],
        Duration::from_secs(300),
    )
    .unwrap();
    eprintln!("corridor lockstep: {:.1} s wall; summary {summary}", t.elapsed().as_secs_f64());
    assert_eq!(num(&summary, &["step_timeouts"]).unwrap(), 0.0);
    let planner_log = std::fs::read_to_string(out.join("logs/planner.log")).unwrap();
    assert!(
        planner_log.contains("shaped around 2 obstacle(s)"),
        "the planner did not plan around the wall:\n{planner_log}"
    );

    // trajectory.csv: t, then per agent x, y, phi, x_star, y_star, phi_star
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let n = (header.len() - 1) / 6;
    assert_eq!(n, 9);
    // the walls of config/corridor.yaml and r_a
    let walls = [[-0.5, 0.5, -12.0, -2.0], [-0.5, 0.5, 2.0, 12.0]];
    let r_a = 0.3;
    let (mut min_target_clear, mut min_agent_clear) = (f64::INFINITY, f64::INFINITY);
    let (mut min_yspread, mut max_xspread_dev) = (f64::INFINITY, 0.0_f64);
    let mut max_err_after = 0.0_f64;
    let mut last: Vec<f64> = vec![];
    let mut rows = 0;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let t = v[0];
        let (mut xs, mut ys) = (vec![], vec![]);
        for k in 0..n {
            let (x, y, xs_, ys_) = (v[1 + 6 * k], v[2 + 6 * k], v[4 + 6 * k], v[5 + 6 * k]);
            for w in walls {
                min_target_clear = min_target_clear.min(rect_dist(xs_, ys_, w));
                min_agent_clear = min_agent_clear.min(rect_dist(x, y, w));
            }
            xs.push(xs_);
            ys.push(ys_);
            if t >= 8.0 {
                let e = ((x - xs_).powi(2) + (y - ys_).powi(2) + (v[3 + 6 * k] - v[6 + 6 * k]).powi(2)).sqrt();
                max_err_after = max_err_after.max(e);
            }
        }
        let spread = |a: &[f64]| {
            a.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - a.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        min_yspread = min_yspread.min(spread(&ys));
        max_xspread_dev = max_xspread_dev.max((spread(&xs) - 8.0).abs());
        last = v;
        rows += 1;
    }
    eprintln!(
        "rows {rows}: min target clearance {min_target_clear:.4} (r_a {r_a}), min agent clearance {min_agent_clear:.4}, \
         min target y-extent {min_yspread:.3} (nominal 8, gap 4), max |x-extent - 8| {max_xspread_dev:.2e}, max tracking error after 8 s {max_err_after:.3e}"
    );
    assert!(rows > 1000);
    assert!(min_target_clear >= r_a - 1e-9, "a target came within {min_target_clear} of a wall");
    assert!(min_agent_clear >= r_a - 2.0 * max_err_after - 1e-9, "an agent came within {min_agent_clear} of a wall");
    assert!(min_yspread <= 4.0 - 2.0 * r_a + 1e-9, "the formation was never compressed below the gap: {min_yspread}");
    assert!(max_xspread_dev < 1e-6, "the x-extent changed by {max_xspread_dev}: more than one axis scaled");
    // the goal shape after the gap: targets = nominal + (14, 0, 0), s = (1, 1, 1)
    let nominal = [
        (-4.0, -2.0),
        (2.0, 4.0),
        (0.0, 1.0),
        (1.0, -1.0),
        (-1.0, 0.0),
        (-2.0, -3.0),
        (-3.0, -4.0),
        (3.0, 2.0),
        (4.0, 3.0),
    ];
    for (k, (x, y)) in nominal.iter().enumerate() {
        assert!(
            (last[4 + 6 * k] - (x + 14.0)).abs() < 1e-9 && (last[5 + 6 * k] - y).abs() < 1e-9,
            "agent {} target at the end: {:?}",
            k + 1,
            &last[4 + 6 * k..6 + 6 * k]
        );
    }
    // tracking as in the paper example (its lockstep error at 10 s is below 1e-2)
    assert!(max_err_after < 1e-2, "tracking error after 8 s reached {max_err_after:.3e}");
    assert!(out.join("paths.png").exists());
}
