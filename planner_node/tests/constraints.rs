//! Each constraint on an analytic case, the repeat-goal answer, and a property test: every
//! accepted plan, sampled at 1 ms, meets every constraint.

use formation_core::config::FormationFile;
use planner_node::constraints::{closest_obstacle, closest_pair, longest_edge};
use planner_node::*;
use proptest::prelude::*;

/// Two agents at (±1, 0) (pair offset 2 along θ-x), agent 2 senses 1, θ = 0.
fn two_agents() -> Nominal {
    Nominal {
        theta: 0.0,
        agents: vec![(1, nalgebra::Vector3::new(-1.0, 0.0, 0.0)), (2, nalgebra::Vector3::new(1.0, 0.0, 0.0))],
        edges: vec![(1, 2)],
    }
}

fn planner(nom: Nominal, c: Constraints) -> Planner {
    Planner::new(
        nom,
        PlannerConfig { constraints: c, ..Default::default() },
        InitialPlan::Hold { s: [1.0; 3], tau: [0.0; 3] },
    )
    .unwrap()
}

#[test]
fn collision_two_agents_minimal_scaling() {
    // ‖p*_1 − p*_2‖ = 2 s_x: with r = 0.5 the minimal s_x is 2r / 2 = 0.5 (eq:collision_constraint).
    let c = Constraints { safety_radius: Some(0.5), ..Default::default() };
    let mut p = planner(two_agents(), c.clone());
    let ok = Goal { s: [0.5 * (1.0 + 1e-6), 1.0, 1.0], tau: [0.0; 3], duration: 2.0 };
    assert!(p.on_goal(&ok, 0.0).is_ok());
    let mut p = planner(two_agents(), c);
    let bad = Goal { s: [0.5 * (1.0 - 1e-3), 1.0, 1.0], tau: [0.0; 3], duration: 2.0 };
    let st = p.on_goal(&bad, 0.0).unwrap_err();
    assert!(st.reason.contains("collision (eq:collision_constraint): agents 1 and 2"), "{}", st.reason);
    assert!(st.reason.contains("less than 2r = 1.0"), "{}", st.reason);
    // s_y does not matter for a pair offset along θ-x
    let mut p = planner(two_agents(), Constraints { safety_radius: Some(0.5), ..Default::default() });
    assert!(p.on_goal(&Goal { s: [1.0, 0.01, 1.0], tau: [0.0; 3], duration: 2.0 }, 0.0).is_ok());
}

#[test]
fn sensing_range_edge_must_stretch_past_its_range() {
    // edge (1, 2) has length 2 s_x; r_max = 3 → s_x ≤ 1.5; s_x = 2 stretches it to 4 at the end.
    let c = Constraints { sensing_range: Some(3.0), ..Default::default() };
    let mut p = planner(two_agents(), c.clone());
    let st = p.on_goal(&Goal { s: [2.0, 1.0, 1.0], tau: [0.0; 3], duration: 2.0 }, 0.0).unwrap_err();
    assert!(st.reason.contains("sensing range (eq:range_constraint): edge (1, 2)"), "{}", st.reason);
    assert!(st.reason.contains("more than sensing_range r_max = 3.0"), "{}", st.reason);
    assert!(st.reason.contains("the goal itself") && st.reason.contains("is 4.0 long"), "{}", st.reason);
    // along the plan: moving at ṡ_x = 0.5/s at s_x = 1.495 (edge 2.99), a goal to s_x = 1.49
    // (edge 2.98) over 0.5 s overshoots (C² junction keeps the rate): the edge passes 3 between
    let traj = formation_core::maneuver::ManeuverTrajectory::from_waypoints(
        &[0.0, 1.0],
        &[nalgebra::Vector3::new(1.0, 1.0, 1.0), nalgebra::Vector3::new(1.5, 1.0, 1.0)],
        &[nalgebra::Vector3::zeros(); 2],
        formation_core::config::Interpolation::NaturalCubic,
    )
    .unwrap();
    let init = InitialPlan::Table { traj, start_time: 0.0, duration: 1.0, origin: "ramp".into() };
    let mut p =
        Planner::new(two_agents(), PlannerConfig { constraints: c.clone(), ..Default::default() }, init).unwrap();
    let st = p.on_goal(&Goal { s: [1.49, 1.0, 1.0], tau: [0.0; 3], duration: 0.5 }, 0.99).unwrap_err();
    assert!(
        st.reason.contains("sensing range (eq:range_constraint): edge (1, 2)") && st.reason.contains("t = now + "),
        "{}",
        st.reason
    );
    assert!(!st.reason.contains("the goal itself"), "{}", st.reason);
    let mut p = planner(two_agents(), c);
    assert!(p.on_goal(&Goal { s: [1.5 * (1.0 - 1e-6), 1.0, 1.0], tau: [0.0; 3], duration: 2.0 }, 0.0).is_ok());
}

#[test]
fn speed_and_acceleration_closed_form() {
    // rest-to-rest translation by D over T: peak speed 15/8 D/T, peak acceleration 10/√3 D/T².
    let lim = Limits { max_speed: Some(1.0), max_accel: Some(1.0) };
    let c = Constraints { limits: lim, ..Default::default() };
    let mut p = planner(two_agents(), c.clone());
    let st = p.on_goal(&Goal { s: [1.0; 3], tau: [4.0, 0.0, 0.0], duration: 0.0 }, 0.0).unwrap();
    let want = (15.0 / 8.0 * 4.0_f64).max((10.0 / 3f64.sqrt() * 4.0_f64).sqrt());
    assert!((st.t_end - want).abs() < 1e-5 * want, "{} vs {want}", st.t_end);
    let mut p = planner(two_agents(), c);
    let st = p.on_goal(&Goal { s: [1.0; 3], tau: [4.0, 0.0, 0.0], duration: 6.0 }, 0.0).unwrap_err();
    assert!(st.reason.contains("max_speed: peak target speed 1.25"), "{}", st.reason);
}

#[test]
fn attitude_range_along_the_plan() {
    let mut nom = two_agents();
    nom.agents[0].1[2] = -0.5;
    nom.agents[1].1[2] = 0.5; // Δ = 1: |s_φ| < 2π
    let mut p = planner(nom, Constraints::default());
    let st = p.on_goal(&Goal { s: [1.0, 1.0, 7.0], tau: [0.0; 3], duration: 1.0 }, 0.0).unwrap_err();
    assert!(st.reason.contains("s[2] (s_phi) = 7"), "{}", st.reason);
}

#[test]
fn obstacle_in_the_way_is_named_or_planned_around() {
    // a square in the path of a pure translation, no way around it: τ_y bumps can go around
    let nom = two_agents();
    let sq = ConvexPolygon::new("block", &[[4.0, -0.5], [5.0, -0.5], [5.0, 0.5], [4.0, 0.5]]).unwrap();
    let c = Constraints { obstacle_margin: 0.2, obstacles: vec![sq.clone()], ..Default::default() };
    let mut p = planner(nom.clone(), c.clone());
    let st = p.on_goal(&Goal { s: [1.0; 3], tau: [10.0, 0.0, 0.0], duration: 8.0 }, 0.0);
    match st {
        Ok(st) => {
            assert!(st.reason.contains("shaped around 1 obstacle"), "{}", st.reason);
            for k in 0..=8000 {
                let kin = p.kinematics(k as f64 * 1e-3);
                assert!(closest_obstacle(&nom, &c.obstacles, &kin).unwrap().0 >= 0.2);
            }
        }
        Err(st) => assert!(st.reason.contains("obstacle"), "{}", st.reason),
    }
    // the message names the agent, the obstacle and the value when the goal itself is inside
    let mut p = planner(nom, c);
    let st = p.on_goal(&Goal { s: [1.0; 3], tau: [5.5, 0.0, 0.0], duration: 3.0 }, 0.0).unwrap_err();
    assert!(st.reason.contains("obstacle (eq:obstacle_constraint): agent"), "{}", st.reason);
    assert!(st.reason.contains("obstacle block"), "{}", st.reason);
}

#[test]
fn a_resent_goal_is_answered_without_replanning() {
    let mut p = planner(two_agents(), Constraints::default());
    let g = Goal { s: [1.0, 2.0, 1.0], tau: [3.0, 0.0, 0.0], duration: 4.0 };
    let first = p.on_goal(&g, 1.0).unwrap();
    assert_eq!(first.status, StatusCode::Accepted);
    // resent later while executing: same plan, answered as a repeat
    while p.poll_status(2.0).is_some() {}
    let plan = p.plan().clone();
    let again = p.on_goal(&Goal { tau: [3.0 + 1e-13, 0.0, 0.0], ..g }, 2.0).unwrap();
    assert_eq!(again.status, StatusCode::Executing);
    assert!(again.reason.starts_with("repeat of the goal being executed"), "{}", again.reason);
    assert_eq!(again.t_end, first.t_end);
    assert_eq!(p.plan(), &plan);
    // a different goal (1e-9 away) is planned anew, from the state at its time
    let other = p.on_goal(&Goal { tau: [3.0 + 1e-9, 0.0, 0.0], ..g }, 2.0).unwrap();
    assert_eq!(other.status, StatusCode::Accepted);
    assert_eq!(other.t_end, 6.0);
}

#[test]
fn dispatcher_answers_every_request_exactly_once() {
    use planner_node::worker::*;
    let mut p = planner(
        two_agents(),
        Constraints { limits: Limits { max_speed: Some(1.0), max_accel: None }, ..Default::default() },
    );
    let mut d = Dispatcher::new(0.1);
    let g = Goal { s: [1.0; 3], tau: [1.0, 0.0, 0.0], duration: 5.0 };
    let bad = Goal { duration: -1.0, ..g };
    let mut answers = vec![];
    let mut jobs = vec![];
    let handle = |acts: Vec<Action>, answers: &mut Vec<Status>, jobs: &mut Vec<Job>| {
        for a in acts {
            match a {
                Action::Answer(s) => answers.push(s),
                Action::Dispatch(j) => jobs.push(j),
            }
        }
    };
    handle(d.on_request(Request::Goal(g), &p, 0.0), &mut answers, &mut jobs);
    handle(d.on_request(Request::Goal(g), &p, 0.01), &mut answers, &mut jobs); // resend while planning
    handle(d.on_request(Request::Goal(bad), &p, 0.02), &mut answers, &mut jobs); // queued
    assert_eq!((answers.len(), jobs.len()), (0, 1));
    let j = jobs.remove(0);
    assert!((j.t_start - 0.1).abs() < 1e-12);
    let out = run_job(&j);
    handle(d.on_outcome(out, &mut p, 0.05, 0.05), &mut answers, &mut jobs);
    assert_eq!(answers.len(), 2, "{answers:?}");
    assert!(answers.iter().all(|a| a.status == StatusCode::Accepted));
    assert!(answers[1].reason.starts_with("repeat"));
    // the plan starts at the junction: before it the old hold
    assert_eq!(p.sample(0.09).tau[0], 0.0);
    assert_eq!(jobs.len(), 1);
    let j = jobs.remove(0);
    handle(d.on_outcome(run_job(&j), &mut p, 0.06, 0.06), &mut answers, &mut jobs);
    assert_eq!(answers.len(), 3);
    assert_eq!(answers[2].status, StatusCode::Rejected);
    assert!(answers[2].reason.contains("duration = -1 s is negative"));
    // a late outcome is re-planned further ahead, not installed
    handle(d.on_request(Request::Goal(Goal { tau: [2.0, 0.0, 0.0], ..g }), &p, 1.0), &mut answers, &mut jobs);
    let j = jobs.remove(0);
    handle(d.on_outcome(run_job(&j), &mut p, 1.2, 1.2), &mut answers, &mut jobs);
    assert_eq!((answers.len(), jobs.len()), (3, 1));
    assert!((jobs[0].t_start - (1.2 + 0.4)).abs() < 1e-9); // 4 × 0.1 ahead (> 2 × 0.2 s taken)
}

fn paper() -> FormationFile {
    FormationFile::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, .. ProptestConfig::default() })]
    /// Every accepted goal, sampled at 1 ms (offset from the checker's grid), meets every
    /// constraint: collision, sensing range, speed, acceleration, attitude, obstacles.
    #[test]
    fn accepted_plans_meet_every_constraint(
        sx in 0.2f64..2.5, sy in 0.2f64..2.5, sphi in -3.0f64..3.0,
        tx in -10.0f64..10.0, ty in -10.0f64..10.0, tphi in -1.0f64..1.0,
        dur in prop_oneof![Just(0.0), 1.0f64..8.0],
    ) {
        let nom = Nominal::from_file(&paper(), None).unwrap();
        let block = ConvexPolygon::new("block", &[[5.0, 5.0], [7.0, 5.0], [7.0, 7.0], [5.0, 7.0]]).unwrap();
        let c = Constraints {
            limits: Limits { max_speed: Some(6.0), max_accel: Some(4.0) },
            safety_radius: Some(0.3),
            sensing_range: Some(7.0),
            obstacle_margin: 0.2,
            obstacles: vec![block],
        };
        let mut p = Planner::new(nom.clone(), PlannerConfig { constraints: c.clone(), ..Default::default() }, InitialPlan::Hold { s: [1.0; 3], tau: [0.0; 3] }).unwrap();
        let g = Goal { s: [sx, sy, sphi], tau: [tx, ty, tphi], duration: dur };
        if let Ok(st) = p.on_goal(&g, 0.0) {
            let mut t = 0.0003;
            while t <= st.t_end + 0.01 {
                let k = p.kinematics(t);
                let (d, ..) = closest_pair(&nom, &k).unwrap();
                prop_assert!(d >= 0.6 - 1e-9, "pair {d} at {t}");
                let (l, ..) = longest_edge(&nom, &k).unwrap();
                prop_assert!(l <= 7.0 + 1e-9, "edge {l} at {t}");
                let (o, ..) = closest_obstacle(&nom, &c.obstacles, &k).unwrap();
                prop_assert!(o >= 0.2 - 1e-9, "obstacle {o} at {t}");
                prop_assert!(nom.peak_rate(&k.s_dot, &k.tau_dot).0 <= 6.0 * (1.0 + 1e-6));
                prop_assert!(nom.peak_rate(&k.s_ddot, &k.tau_ddot).0 <= 4.0 * (1.0 + 1e-6));
                prop_assert!(nom.check_attitude(k.s[2], k.tau[2]).is_ok());
                t += 1e-3;
            }
        }
    }
}
