use super::*;
use formation_core::config::Interpolation;
use formation_core::maneuver::ManeuverTrajectory;
use nalgebra::Vector3;
use std::f64::consts::PI;

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}
use formation_core::config::FormationFile;
use formation_core::maneuver::smooth_transition;

fn paper_file() -> FormationFile {
    FormationFile::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml")))
        .unwrap()
}

fn paper_traj() -> ManeuverTrajectory {
    ManeuverTrajectory::from_scenario(paper_file().scenario.as_ref().unwrap()).unwrap()
}

fn nominal() -> Nominal {
    Nominal::from_file(&paper_file(), None).unwrap()
}

fn planner_with(limits: Limits, initial: InitialPlan) -> Planner {
    Planner::new(
        nominal(),
        PlannerConfig { constraints: Constraints { limits, ..Default::default() }, ..Default::default() },
        initial,
    )
    .unwrap()
}

fn hold_planner(limits: Limits) -> Planner {
    planner_with(limits, InitialPlan::Hold { s: [1.0, 1.0, 1.0], tau: [0.0; 3] })
}

fn table_planner(start_time: f64) -> Planner {
    planner_with(
        Limits::default(),
        InitialPlan::Table { traj: paper_traj(), start_time, duration: 45.0, origin: "paper_example.yaml".into() },
    )
}

fn drain(p: &mut Planner, now: f64) -> Vec<StatusCode> {
    std::iter::from_fn(|| p.poll_status(now)).map(|s| s.status).collect()
}

fn close(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
    (a - b).norm() <= tol
}

#[test]
fn samples_the_paper_table_exactly() {
    let traj = paper_traj();
    for start in [0.0, 3.25] {
        let p = table_planner(start);
        for k in 0..=5000 {
            let t = -2.0 + k as f64 * 0.01;
            let got = p.sample(t + start);
            let want = traj.eval(t);
            if start == 0.0 {
                assert_eq!(got, want, "t = {t}");
            } else {
                // (t + start) − start differs from t by rounding only
                let want = traj.eval((t + start) - start);
                assert_eq!(got, want, "t = {t}, start = {start}");
                let w0 = traj.eval(t);
                assert!(close(&got.s, &w0.s, 1e-12) && close(&got.tau_dot, &w0.tau_dot, 1e-12));
            }
        }
    }
}

#[test]
fn nominal_attitude_range_of_the_paper_example() {
    let n = nominal();
    // φ̃ ∈ [−π/4, π/4]: Δ = π/2, |s_φ| < 4.
    assert!((n.attitude_spread() - PI / 2.0).abs() < 1e-12);
    assert!((n.s_phi_bound() - 4.0).abs() < 1e-12);
    assert!(n.check_attitude(3.9, 0.0).is_ok());
    assert!(n.check_attitude(4.0, 0.0).is_err());
    assert!(n.check_attitude(-4.5, 0.0).is_err());
    // s_φ = 1: τ_φ ∈ [−π + π/4, π − π/4) = [−3π/4, 3π/4).
    let (lo, hi) = n.tau_phi_interval(1.0);
    assert!((lo + 0.75 * PI).abs() < 1e-12 && (hi - 0.75 * PI).abs() < 1e-12);
    assert!(n.check_attitude(1.0, -0.75 * PI).is_ok());
    assert!(n.check_attitude(1.0, 0.75 * PI).is_err());
    // the paper's table stays inside
    let tr = paper_traj();
    for k in 0..=4500 {
        let m = tr.eval(k as f64 * 0.01);
        n.check_attitude(m.s[2], m.tau[2]).unwrap();
    }
}

#[test]
fn agent_rate_matches_the_target_formula() {
    // ġ*_i = Θ diag(ṡ) Θᵀ g̃_i + τ̇ against a finite difference of g*_i = Θ diag(s) Θᵀ g̃_i + τ.
    let mut n = nominal();
    n.theta = 0.3;
    let big = |th: f64| {
        let (sn, cs) = th.sin_cos();
        nalgebra::Matrix3::new(cs, -sn, 0.0, sn, cs, 0.0, 0.0, 0.0, 1.0)
    };
    let target = |s: &Vector3<f64>, tau: &Vector3<f64>, g: &Vector3<f64>| {
        big(0.3) * nalgebra::Matrix3::from_diagonal(s) * big(0.3).transpose() * g + tau
    };
    let (s, tau) = (Vector3::new(1.2, 0.7, -0.4), Vector3::new(3.0, -1.0, 0.2));
    let (ds, dtau) = (Vector3::new(0.3, -0.2, 0.1), Vector3::new(0.5, 0.25, -0.05));
    let h = 1e-6;
    for (_, g) in &n.agents {
        let fd =
            (target(&(s + ds * h), &(tau + dtau * h), g) - target(&(s - ds * h), &(tau - dtau * h), g)) / (2.0 * h);
        assert!(close(&fd, &n.agent_rate(g, &ds, &dtau), 1e-8));
    }
}

#[test]
fn goal_from_rest_starts_at_current_and_ends_exactly_at_goal() {
    let mut p = hold_planner(Limits::default());
    assert_eq!(drain(&mut p, 0.0), vec![StatusCode::Idle]);
    let goal = Goal { s: [1.0, 2.0, 0.5], tau: [5.0, -2.0, 0.3], duration: 4.0 };
    let now = 10.0;
    let st = p.on_goal(&goal, now).unwrap();
    assert_eq!(st.status, StatusCode::Accepted);
    assert_eq!(st.t_end, 14.0);
    assert_eq!(st.s_goal, goal.s);
    assert_eq!(st.tau_goal, goal.tau);
    // start: exactly the held value, zero rate
    let a = p.sample(now);
    assert_eq!(a.s, Vector3::new(1.0, 1.0, 1.0));
    assert_eq!(a.tau, Vector3::zeros());
    assert!(a.s_dot.norm() < 1e-15 && a.tau_dot.norm() < 1e-15);
    // end (and after): exactly the goal, zero velocity
    for t in [14.0, 14.01, 100.0] {
        let b = p.sample(t);
        assert_eq!(b.s, v3(goal.s));
        assert_eq!(b.tau, v3(goal.tau));
        assert_eq!(b.s_dot, Vector3::zeros());
        assert_eq!(b.tau_dot, Vector3::zeros());
    }
    // just before the end: close to the goal, velocity close to zero (continuity)
    let c = p.sample(14.0 - 1e-6);
    assert!(close(&c.tau, &v3(goal.tau), 1e-9) && c.tau_dot.norm() < 1e-9);
    // from rest it is exactly formation_core's minimum-jerk segment
    let mj = smooth_transition((Vector3::new(1.0, 1.0, 1.0), Vector3::zeros()), (v3(goal.s), v3(goal.tau)), now, 4.0);
    for k in 0..=400 {
        let t = now + k as f64 * 0.01;
        let (x, y) = (p.sample(t), mj.eval(t));
        assert!(close(&x.s, &y.s, 1e-12) && close(&x.tau, &y.tau, 1e-12), "t = {t}");
        assert!(close(&x.s_dot, &y.s_dot, 1e-12) && close(&x.tau_dot, &y.tau_dot, 1e-12), "t = {t}");
    }
    // statuses: EXECUTING, then DONE at the end
    assert_eq!(drain(&mut p, 11.0), vec![StatusCode::Executing]);
    assert_eq!(drain(&mut p, 13.99), Vec::<StatusCode>::new());
    assert_eq!(drain(&mut p, 14.0), vec![StatusCode::Done]);
    assert_eq!(drain(&mut p, 15.0), Vec::<StatusCode>::new());
}

#[test]
fn goal_during_the_scenario_is_c2_at_the_junction() {
    let mut p = table_planner(0.0);
    assert_eq!(drain(&mut p, 0.0), vec![StatusCode::Executing]);
    let now = 12.3; // mid-table: the spline moves here
    let before = p.kinematics(now);
    assert!(before.tau_dot.norm() > 0.1);
    let goal = Goal { s: [2.0, 2.0, 1.0], tau: [0.0, 0.0, 0.0], duration: 6.0 };
    p.on_goal(&goal, now).unwrap();
    let after = p.kinematics(now);
    assert_eq!(after.s, before.s);
    assert_eq!(after.tau, before.tau);
    assert!(close(&after.s_dot, &before.s_dot, 1e-12) && close(&after.tau_dot, &before.tau_dot, 1e-12));
    assert!(close(&after.s_ddot, &before.s_ddot, 1e-12) && close(&after.tau_ddot, &before.tau_ddot, 1e-12));
    // derivatives are consistent with the values (finite differences) inside the segment
    for t in [now + 0.5, now + 3.0, now + 5.9] {
        let h = 1e-6;
        let fd = (p.sample(t + h).tau - p.sample(t - h).tau) / (2.0 * h);
        assert!(close(&fd, &p.sample(t).tau_dot, 1e-6));
        let fd = (p.sample(t + h).s_dot - p.sample(t - h).s_dot) / (2.0 * h);
        assert!(close(&fd, &p.kinematics(t).s_ddot, 1e-5));
    }
    let end = p.sample(now + 6.0);
    assert_eq!(
        (end.s, end.tau, end.s_dot, end.tau_dot),
        (v3(goal.s), v3(goal.tau), Vector3::zeros(), Vector3::zeros())
    );
    assert_eq!(drain(&mut p, now), vec![StatusCode::Executing]);
    assert_eq!(drain(&mut p, now + 6.0), vec![StatusCode::Done]);
}

#[test]
fn rejected_goals_name_the_field_and_keep_the_plan() {
    let mut p = hold_planner(Limits { max_speed: Some(2.0), max_accel: None });
    drain(&mut p, 0.0);
    let plan_before = p.plan().clone();
    let ok = Goal { s: [1.0, 1.0, 1.0], tau: [1.0, 0.0, 0.0], duration: 5.0 };
    let cases: Vec<(Goal, &str)> = vec![
        (Goal { s: [f64::NAN, 1.0, 1.0], ..ok }, "s[0] = NaN"),
        (Goal { tau: [0.0, f64::INFINITY, 0.0], ..ok }, "tau[1] = inf"),
        (Goal { duration: f64::NAN, ..ok }, "duration = NaN"),
        (Goal { duration: -1.0, ..ok }, "duration = -1 s is negative"),
        (Goal { duration: 1e-9, ..ok }, "shorter than the minimum"),
        (Goal { s: [1.0, 1.0, 4.5], ..ok }, "s[2] (s_phi) = 4.5"),
        (Goal { s: [1.0, 1.0, -4.0], ..ok }, "|s_phi| must be < 2*pi/Delta = 4.0"),
        (Goal { tau: [0.0, 0.0, 3.0], ..ok }, "tau[2] (tau_phi) = 3"),
        // 100 m in 1 s: peak speed 187.5 > 2
        (Goal { tau: [100.0, 0.0, 0.0], duration: 1.0, ..ok }, "max_speed: peak target speed 187.5"),
    ];
    for (g, want) in cases {
        let st = p.on_goal(&g, 1.0).unwrap_err();
        assert_eq!(st.status, StatusCode::Rejected);
        assert!(st.reason.contains(want), "{:?}: reason {:?} lacks {want:?}", g, st.reason);
        assert_eq!(p.plan(), &plan_before, "a rejected goal must not change the plan");
    }
    // the speed rejection also says which duration would do
    let st = p.on_goal(&Goal { tau: [100.0, 0.0, 0.0], duration: 1.0, ..ok }, 1.0).unwrap_err();
    assert!(st.reason.contains("max_speed = 2.0 over duration = 1.0 s"), "{}", st.reason);
    assert!(st.reason.contains("shortest feasible duration: 93.750 s"), "{}", st.reason);
    // no status emitted for the unchanged plan
    assert_eq!(drain(&mut p, 2.0), Vec::<StatusCode>::new());
    assert!(p.on_goal(&ok, 1.0).is_ok());
}

#[test]
fn acceleration_limit_rejects_and_shortest_duration_meets_it() {
    let lim = Limits { max_speed: None, max_accel: Some(1.0) };
    let mut p = hold_planner(lim);
    let g = Goal { s: [1.0, 1.0, 1.0], tau: [10.0, 0.0, 0.0], duration: 2.0 };
    let st = p.on_goal(&g, 0.0).unwrap_err();
    assert!(st.reason.contains("max_accel: peak target acceleration"), "{}", st.reason);
    // duration 0: rest-to-rest min-jerk peak accel = 10/√3 · Δ / T² → T = sqrt(10/√3 · 10 / 1)
    let st = p.on_goal(&Goal { duration: 0.0, ..g }, 0.0).unwrap();
    let want = (10.0 / 3f64.sqrt() * 10.0f64).sqrt();
    assert!((st.t_end - want).abs() < 1e-6 * want, "{} vs {want}", st.t_end);
}

#[test]
fn zero_duration_is_the_shortest_meeting_the_limits() {
    // Rest-to-rest: ‖ġ*_i‖ = ‖Δ_i‖·σ'(u)/T, peak σ' = 15/8 → T = 15/8 · max_i‖Δ_i‖ / v_max.
    let vmax = 1.5;
    let mut p = hold_planner(Limits { max_speed: Some(vmax), max_accel: None });
    let g = Goal { s: [2.0, 0.5, 1.5], tau: [3.0, -4.0, 0.2], duration: 0.0 };
    let st = p.on_goal(&g, 0.0).unwrap();
    let n = nominal();
    let (m, _) = n.peak_rate(&(v3(g.s) - Vector3::new(1.0, 1.0, 1.0)), &v3(g.tau));
    let want = 15.0 / 8.0 * m / vmax;
    assert!((st.t_end - want).abs() < 1e-6 * want, "{} vs {want}", st.t_end);
    // the planned maneuver respects the limit everywhere and touches it
    let mut peak: f64 = 0.0;
    for k in 0..=2000 {
        let s = p.sample(st.t_end * k as f64 / 2000.0);
        peak = peak.max(n.peak_rate(&s.s_dot, &s.tau_dot).0);
    }
    assert!(peak <= vmax * (1.0 + 1e-9) && peak > vmax * 0.999, "peak {peak}");
    // both limits: the longer of the two wins
    let mut p = hold_planner(Limits { max_speed: Some(vmax), max_accel: Some(0.1) });
    let st2 = p.on_goal(&g, 0.0).unwrap();
    let t_acc = (10.0 / 3f64.sqrt() * m / 0.1).sqrt();
    assert!((st2.t_end - want.max(t_acc)).abs() < 1e-6 * t_acc, "{} vs {}", st2.t_end, want.max(t_acc));
}

#[test]
fn zero_duration_without_limits_uses_the_default() {
    let mut p = hold_planner(Limits::default());
    let st = p.on_goal(&Goal { s: [2.0, 2.0, 1.0], tau: [0.0; 3], duration: 0.0 }, 3.0).unwrap();
    assert_eq!(st.t_end, 8.0);
    assert!(st.reason.contains("(default)"));
    // a goal equal to the held state completes at once
    let st = p.on_goal(&Goal { s: [2.0, 2.0, 1.0], tau: [0.0; 3], duration: 0.0 }, 9.0).unwrap();
    assert_eq!(st.t_end, 9.0);
    assert_eq!(drain(&mut p, 9.0), vec![StatusCode::Executing, StatusCode::Done]);
}

#[test]
fn goal_while_moving_faster_than_the_limit_is_rejected_with_the_reason() {
    let mut p = planner_with(
        Limits { max_speed: Some(0.5), max_accel: None },
        InitialPlan::Table { traj: paper_traj(), start_time: 0.0, duration: 45.0, origin: "x".into() },
    );
    let st = p.on_goal(&Goal { s: [1.0; 3], tau: [0.0; 3], duration: 0.0 }, 2.0).unwrap_err();
    assert!(st.reason.contains("max_speed: the current maneuver already moves at"), "{}", st.reason);
}

fn wp(t: f64, s: [f64; 3], tau: [f64; 3]) -> Waypoint {
    Waypoint { t, s, tau }
}

#[test]
fn mission_is_the_waypoint_table_relative_to_now() {
    let mut p = hold_planner(Limits::default());
    drain(&mut p, 0.0);
    let w = vec![
        wp(0.0, [1.0, 1.0, 1.0], [0.0; 3]),
        wp(2.0, [2.0, 1.0, 1.0], [1.0, 0.0, 0.0]),
        wp(5.0, [2.0, 3.0, 0.5], [4.0, 1.0, 0.2]),
    ];
    let now = 7.5;
    for (name, kind) in
        [("natural_cubic", Interpolation::NaturalCubic), ("pchip", Interpolation::Pchip), ("", Interpolation::Pchip)]
    {
        let st = p.on_mission(&MissionRequest { interpolation: name.into(), waypoints: w.clone() }, now).unwrap();
        assert_eq!(st.status, StatusCode::Accepted);
        assert_eq!(st.t_end, now + 5.0);
        assert_eq!(st.s_goal, [2.0, 3.0, 0.5]);
        let times = [0.0, 2.0, 5.0];
        let s: Vec<_> = w.iter().map(|p| v3(p.s)).collect();
        let tau: Vec<_> = w.iter().map(|p| v3(p.tau)).collect();
        let tr = ManeuverTrajectory::from_waypoints(&times, &s, &tau, kind).unwrap();
        for k in 0..=600 {
            let t = k as f64 * 0.01;
            assert_eq!(p.sample(now + t), tr.eval((now + t) - now), "{name} at {t}");
        }
        assert_eq!(drain(&mut p, now + 1.0), vec![StatusCode::Executing]);
        assert_eq!(drain(&mut p, now + 5.0), vec![StatusCode::Done]);
    }
}

#[test]
fn bad_missions_are_rejected_naming_the_field() {
    let mut p = hold_planner(Limits { max_speed: Some(5.0), max_accel: None });
    let good = vec![wp(0.0, [1.0, 1.0, 1.0], [0.0; 3]), wp(10.0, [1.0, 1.0, 1.0], [1.0, 0.0, 0.0])];
    let plan_before = p.plan().clone();
    let mk = |interp: &str, w: Vec<Waypoint>| MissionRequest { interpolation: interp.into(), waypoints: w };
    let mut non_inc = good.clone();
    non_inc.push(wp(10.0, [1.0; 3], [2.0, 0.0, 0.0]));
    let mut dec = good.clone();
    dec.push(wp(4.0, [1.0; 3], [2.0, 0.0, 0.0]));
    let mut nan = good.clone();
    nan[1].tau[2] = f64::NAN;
    let mut first = good.clone();
    first[0].t = 0.5;
    let mut phi = good.clone();
    phi[1].s[2] = 5.0;
    let mut fast = good.clone();
    fast[1].tau[0] = 500.0;
    let cases = vec![
        (mk("linear", good.clone()), "interpolation = \"linear\""),
        (mk("pchip", vec![]), "waypoints: empty"),
        (mk("pchip", non_inc), "waypoints[2].t = 10 does not increase (waypoints[1].t = 10)"),
        (mk("pchip", dec), "waypoints[2].t = 4 does not increase"),
        (mk("pchip", nan), "waypoints[1].tau[2] = NaN is not finite"),
        (mk("pchip", first), "waypoints[0].t = 0.5: the first waypoint must have t = 0"),
        (mk("pchip", phi), "waypoints[1]: s[2] (s_phi) = 5"),
        (mk("pchip", fast), "max_speed: peak target speed"),
    ];
    for (m, want) in cases {
        let st = p.on_mission(&m, 1.0).unwrap_err();
        assert_eq!(st.status, StatusCode::Rejected);
        assert!(st.reason.starts_with("mission rejected: "));
        assert!(st.reason.contains(want), "reason {:?} lacks {want:?}", st.reason);
        assert_eq!(p.plan(), &plan_before);
    }
    assert!(p.on_mission(&mk("pchip", good), 1.0).is_ok());
}

#[test]
fn mission_leaving_the_attitude_range_between_waypoints_is_rejected() {
    // Natural spline overshoot: waypoints inside the range, the curve between them outside.
    let mut p = hold_planner(Limits::default());
    let w = vec![
        wp(0.0, [1.0; 3], [0.0; 3]),
        wp(1.0, [1.0; 3], [0.0, 0.0, 2.3]),
        wp(2.0, [1.0; 3], [0.0, 0.0, -2.3]),
        wp(3.0, [1.0; 3], [0.0, 0.0, 2.3]),
    ];
    let st =
        p.on_mission(&MissionRequest { interpolation: "natural_cubic".into(), waypoints: w.clone() }, 0.0).unwrap_err();
    assert!(st.reason.contains("leaves the attitude range"), "{}", st.reason);
    // PCHIP does not overshoot: accepted
    assert!(p.on_mission(&MissionRequest { interpolation: "pchip".into(), waypoints: w }, 0.0).is_ok());
}

#[test]
fn initial_scenario_statuses_and_hold_parameters() {
    let mut p = table_planner(2.0);
    let st = p.poll_status(0.0).unwrap();
    assert_eq!(st.status, StatusCode::Executing);
    assert_eq!(st.t_end, 47.0);
    assert_eq!(st.s_goal, [2.0, 2.0, 1.0]);
    assert!(p.poll_status(46.9).is_none());
    assert_eq!(p.poll_status(47.0).unwrap().status, StatusCode::Done);
    // initial hold from parameters
    let p = planner_with(Limits::default(), InitialPlan::Hold { s: [2.0, 3.0, 0.5], tau: [1.0, 2.0, 0.1] });
    let m = p.sample(123.0);
    assert_eq!((m.s, m.tau), (Vector3::new(2.0, 3.0, 0.5), Vector3::new(1.0, 2.0, 0.1)));
    // invalid initial hold / limits are refused at start-up (the node exits with the reason)
    assert!(Planner::new(nominal(), PlannerConfig::default(), InitialPlan::Hold { s: [1.0, 1.0, 9.0], tau: [0.0; 3] })
        .is_err());
    let bad = PlannerConfig {
        constraints: Constraints {
            limits: Limits { max_speed: Some(f64::NAN), max_accel: None },
            ..Default::default()
        },
        ..Default::default()
    };
    assert!(Planner::new(nominal(), bad, InitialPlan::Hold { s: [1.0; 3], tau: [0.0; 3] }).is_err());
}

#[test]
fn garbage_never_panics() {
    // Deterministic pseudo-random fields, including NaN, ±inf, huge, tiny, negative.
    let specials = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308, 1e-300, 0.0, -0.0, 1.0, -3.5, 7.0, 1e6];
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn pick(&mut self, specials: &[f64]) -> f64 {
            let r = self.next();
            if r.is_multiple_of(3) {
                specials[(r >> 8) as usize % specials.len()]
            } else {
                ((r >> 11) as f64 / (1u64 << 53) as f64) * 8.0 - 2.0
            }
        }
    }
    let mut rng = Rng(0x9e3779b97f4a7c15);
    for lim in [Limits::default(), Limits { max_speed: Some(3.0), max_accel: Some(2.0) }] {
        let mut p = planner_with(
            lim,
            InitialPlan::Table { traj: paper_traj(), start_time: 0.0, duration: 45.0, origin: "x".into() },
        );
        let mut now = 0.0;
        for _ in 0..300 {
            let mut pick = || rng.pick(&specials);
            let g = Goal { s: [pick(), pick(), pick()], tau: [pick(), pick(), pick()], duration: pick().abs() };
            let _ = p.on_goal(&g, now);
            let n = (rng.next() % 4) as usize;
            let mut t = 0.0;
            let w: Vec<Waypoint> = (0..n)
                .map(|_| {
                    let mut pick = || rng.pick(&specials);
                    let wpt = wp(t, [pick(), pick(), pick()], [pick(), pick(), pick()]);
                    t += pick();
                    wpt
                })
                .collect();
            let _ = p.on_mission(
                &MissionRequest {
                    interpolation: ["pchip", "natural_cubic", "x"][(rng.next() % 3) as usize].into(),
                    waypoints: w,
                },
                now,
            );
            now += 0.37;
            let m = p.sample(now);
            for v in [m.s, m.tau, m.s_dot, m.tau_dot] {
                assert!(v.iter().all(|c| c.is_finite()), "non-finite sample {m:?}");
            }
            while p.poll_status(now).is_some() {}
        }
    }
}

#[test]
fn goal_handling_is_fast_enough_for_a_node() {
    // Worst cases: an infeasible goal (scan to MAX_SEARCH_DURATION), a rejected explicit duration
    // (plus the shortest-duration hint), a shortest-duration search from a moving state.
    let lim = Limits { max_speed: Some(3.0), max_accel: Some(2.0) };
    let mut p = planner_with(
        lim,
        InitialPlan::Table { traj: paper_traj(), start_time: 0.0, duration: 45.0, origin: "x".into() },
    );
    let t0 = std::time::Instant::now();
    let _ = p.on_goal(&Goal { s: [1e9, 1.0, 1.0], tau: [0.0; 3], duration: 0.0 }, 50.0);
    let _ = p.on_goal(&Goal { s: [1.0, 1.0, 1.0], tau: [100.0, 0.0, 0.0], duration: 1.0 }, 50.0);
    let _ = p.on_goal(&Goal { s: [1.0, 1.0, 1.0], tau: [100.0, 0.0, 0.0], duration: 0.0 }, 50.0);
    let el = t0.elapsed();
    eprintln!("three worst-case goals: {el:?}");
    assert!(el.as_secs_f64() < 20.0);
}

#[test]
fn initial_scenario_warnings() {
    assert!(table_planner(0.0).plan_warnings(0.0).is_empty());
    let p = planner_with(
        Limits { max_speed: Some(2.0), max_accel: None },
        InitialPlan::Table { traj: paper_traj(), start_time: 0.0, duration: 45.0, origin: "x".into() },
    );
    let w = p.plan_warnings(0.0);
    assert_eq!(w.len(), 1);
    assert!(w[0].starts_with("max_speed: peak target speed"), "{w:?}");
}

// ---- ActionTracker (the action /formation/execute_maneuver as a pure state machine), driven by a
// real planner: its statuses are the answers and reports the node hands over.

fn action_goal(s: [f64; 3], tau: [f64; 3], duration: f64) -> formation_msgs::action::ManeuverGoal {
    formation_msgs::action::ManeuverGoal { s, tau, duration, ..Default::default() }
}

fn goal_of(r: &crate::worker::Request) -> Goal {
    match r {
        crate::worker::Request::Goal(g) => *g,
        other => panic!("expected a goal request, got {other:?}"),
    }
}

#[test]
fn action_goal_accepted_then_succeeds_at_the_planners_done() {
    use crate::action::{ActionEvent, ActionTracker, End};
    let mut p = hold_planner(Limits::default());
    drain(&mut p, 0.0);
    let mut a: ActionTracker<u32> = ActionTracker::new();
    let g = goal_of(&a.on_goal(7, &action_goal([1.0, 2.0, 1.0], [3.0, 0.0, 0.0], 2.0)));
    assert!(a.is_pending(7));
    let st = p.on_goal(&g, 1.0).unwrap();
    assert_eq!(a.on_answer(&st, &p, 1.0), vec![ActionEvent::Accept(7)]);
    assert_eq!(a.running(), Some(7));
    // feedback: progress from the plan's own times
    let (id, fb) = a.feedback(&p, 2.0).unwrap();
    assert_eq!(id, 7);
    assert!((fb.progress - 0.5).abs() < 1e-12, "{}", fb.progress);
    let mut ends = vec![];
    for t in [1.5, 2.5, 3.0, 3.5] {
        while let Some(st) = p.poll_status(t) {
            ends.extend(a.on_report(&st, &p, t));
        }
    }
    assert_eq!(ends.len(), 1, "{ends:?}");
    let ActionEvent::Finish(7, End::Succeeded, res) = &ends[0] else { panic!("{ends:?}") };
    assert_eq!(res.s, [1.0, 2.0, 1.0]);
    assert_eq!(res.tau, [3.0, 0.0, 0.0]);
    assert_eq!(a.running(), None);
}

#[test]
fn action_goal_rejected_names_the_planners_reason() {
    use crate::action::{ActionEvent, ActionTracker};
    let mut p = hold_planner(Limits { max_speed: Some(0.1), ..Default::default() });
    drain(&mut p, 0.0);
    let mut a: ActionTracker<u32> = ActionTracker::new();
    let g = goal_of(&a.on_goal(1, &action_goal([1.0, 1.0, 1.0], [50.0, 0.0, 0.0], 1.0)));
    let st = p.on_goal(&g, 0.0).unwrap_err();
    assert_eq!(st.status, StatusCode::Rejected);
    assert_eq!(a.on_answer(&st, &p, 0.0), vec![ActionEvent::Reject(1, st.reason.clone())]);
    assert!(!a.is_pending(1) && a.running().is_none());
}

#[test]
fn another_accepted_request_preempts_the_running_action_goal() {
    use crate::action::{ActionEvent, ActionTracker, End};
    let mut p = hold_planner(Limits::default());
    drain(&mut p, 0.0);
    let mut a: ActionTracker<u32> = ActionTracker::new();
    let g = goal_of(&a.on_goal(1, &action_goal([1.0, 1.0, 1.0], [4.0, 0.0, 0.0], 4.0)));
    let st = p.on_goal(&g, 0.0).unwrap();
    a.on_answer(&st, &p, 0.0);
    // a topic goal (not the tracker's) accepted at t = 1
    let other = Goal { s: [1.0, 1.0, 1.0], tau: [-2.0, 0.0, 0.0], duration: 3.0 };
    let st2 = p.on_goal(&other, 1.0).unwrap();
    let ev = a.on_answer(&st2, &p, 1.0);
    assert!(
        matches!(&ev[..], [ActionEvent::Finish(1, End::Aborted, r)] if r.reason.starts_with("preempted by a newer request")),
        "{ev:?}"
    );
    assert_eq!(a.running(), None);
}

#[test]
fn cancel_plans_a_smooth_hold_and_ends_canceled_at_rest() {
    use crate::action::{ActionEvent, ActionTracker, End, HOLD_DURATION};
    let mut p = hold_planner(Limits::default());
    drain(&mut p, 0.0);
    let mut a: ActionTracker<u32> = ActionTracker::new();
    let g = goal_of(&a.on_goal(3, &action_goal([1.5, 1.0, 1.0], [10.0, 0.0, 0.0], 10.0)));
    let st = p.on_goal(&g, 0.0).unwrap();
    a.on_answer(&st, &p, 0.0);
    // cancel mid-maneuver, while the plan is moving
    let tj = 4.0;
    assert!(p.kinematics(tj).tau_dot.norm() > 0.1);
    let Some(ActionEvent::Hold(hold)) = a.on_cancel(3, &p, tj) else { panic!("cancel refused") };
    assert_eq!(a.on_cancel(3, &p, tj), None, "a second cancel of the same goal");
    assert_eq!(hold.duration, HOLD_DURATION);
    let st = p.on_goal(&hold, tj).unwrap();
    assert_eq!(a.on_answer(&st, &p, tj), vec![], "the hold's acceptance ends nothing");
    assert_eq!(a.running(), Some(3));
    let mut ends = vec![];
    let mut t = tj;
    while t < tj + 2.0 * HOLD_DURATION {
        t += 0.01;
        while let Some(st) = p.poll_status(t) {
            for e in a.on_report(&st, &p, t) {
                ends.push((t, e));
            }
        }
    }
    assert_eq!(ends.len(), 1, "{ends:?}");
    let (t_end, ActionEvent::Finish(3, End::Canceled, res)) = &ends[0] else { panic!("{ends:?}") };
    // the result comes when the planned stop is complete: at rest, where the hold said
    assert!(*t_end >= tj + HOLD_DURATION - 1e-9, "CANCELED at {t_end}, before the stop's end {}", tj + HOLD_DURATION);
    let k = p.kinematics(*t_end);
    assert!(k.s_dot.norm() == 0.0 && k.tau_dot.norm() == 0.0, "not at rest at the result: {k:?}");
    assert_eq!(res.tau, hold.tau);
    assert_eq!(res.s, hold.s);
}

#[test]
fn a_rejected_hold_aborts_the_goal_and_the_plan_goes_on() {
    use crate::action::{ActionEvent, ActionTracker, End};
    let mut p = hold_planner(Limits::default());
    drain(&mut p, 0.0);
    let mut a: ActionTracker<u32> = ActionTracker::new();
    let g = goal_of(&a.on_goal(5, &action_goal([1.0, 1.0, 1.0], [6.0, 0.0, 0.0], 6.0)));
    let st = p.on_goal(&g, 0.0).unwrap();
    a.on_answer(&st, &p, 0.0);
    let Some(ActionEvent::Hold(hold)) = a.on_cancel(5, &p, 2.0) else { panic!("cancel refused") };
    let rejected = p.reject_goal(&hold, &PlannerError::Config("test: no".into()), 2.0);
    let ev = a.on_answer(&rejected, &p, 2.0);
    assert!(
        matches!(&ev[..], [ActionEvent::Finish(5, End::Aborted, r)] if r.reason.starts_with("cancel: the hold was rejected")),
        "{ev:?}"
    );
}

/// Issue 19, a spare joins: the supervisor's vet. With a safety radius, a spare whose nominal
/// position is 0.5 m from agent 3's collides with it under the running plan (the targets of two
/// agents are S(s)·(p_i − p_j) apart: 0.5·s_x here, below 2r for every s_x ≤ 1), a spare far from
/// everyone does not; a problem the team already has is not the spare's.
#[test]
fn a_joining_spare_that_would_collide_is_a_new_team_problem() {
    use formation_core::reconfig::redesign_team;
    use std::collections::BTreeSet;
    let with_spare = |x: f64, y: f64| {
        let mut f = paper_file();
        f.formation.spares.push(formation_core::config::SpareSpec {
            id: 10,
            x: formation_core::config::Real(x),
            y: formation_core::config::Real(y),
            phi: formation_core::config::Real(0.0),
            gps: false,
            start: None,
        });
        redesign_team(&f, &BTreeSet::new(), &BTreeSet::new(), &BTreeSet::from([10])).unwrap()
    };
    let constraints = Constraints { safety_radius: Some(0.3), ..Default::default() };
    let p = Planner::new(
        nominal(),
        PlannerConfig { constraints, ..Default::default() },
        InitialPlan::Hold { s: [1.0, 1.0, 1.0], tau: [0.0; 3] },
    )
    .unwrap();
    assert!(p.plan_warnings(0.0).is_empty(), "the nine keep 2r = 0.6 m at s = 1");
    let near = with_spare(0.5, 1.0);
    let problems = p.new_team_problems(&near.file, near.design.theta, 0.0);
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems[0].contains("3") && problems[0].contains("10"), "names the pair: {problems:?}");
    let far = with_spare(2.0, -2.5);
    assert!(p.new_team_problems(&far.file, far.design.theta, 0.0).is_empty());
}
