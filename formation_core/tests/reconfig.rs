//! The centralized reference across switches (formation_core::reconfig::simulate_reconfig),
//! checked against independent runs of the plain simulator: no switch = `Simulator::run`; a
//! switch at tick T = the team's run to T, then the survivors' design run from the states at T
//! (a second `Simulator` on the maneuver shifted by T); degraded ticks hold the lost agent and
//! its sweep dependents still and let the others run; the survivors re-form.

use std::collections::BTreeSet;
use std::path::Path;

use formation_core::config::FormationFile;
use formation_core::initial::initial_states;
use formation_core::maneuver::{Maneuver, ManeuverSample, ManeuverTrajectory};
use formation_core::reconfig::{redesign, simulate_reconfig, Loss, ReconfigSchedule};
use formation_core::sim::{SimMode, Simulator, YawModel};
use formation_core::Design;
use nalgebra::Vector3;

fn paper() -> FormationFile {
    FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap()
}

/// The maneuver seen from tick `t0` on.
struct Shifted<'a>(&'a dyn Maneuver, f64);
impl Maneuver for Shifted<'_> {
    fn eval(&self, t: f64) -> ManeuverSample {
        self.0.eval(t + self.1)
    }
}

fn rel(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    (a - b).norm() / b.norm().max(1.0)
}

#[test]
fn without_losses_it_is_the_plain_sampled_run() {
    let file = paper();
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    let run = simulate_reconfig(&file, &ReconfigSchedule::default(), &man, &g0, 500, YawModel::Wrapped).unwrap();
    let plain = Simulator::new(&d, d.law).unwrap().run(&man, &g0, SimMode::Sampled { rate: 100.0 }, 5.0).unwrap();
    assert_eq!(run.traj.t.len(), plain.t.len());
    for (a, b) in run.traj.g.iter().zip(&plain.g) {
        for (x, y) in a.iter().zip(b) {
            assert!(rel(x, y) < 1e-12, "{x} vs {y}");
        }
    }
    assert_eq!(run.segments.len(), 1);
}

#[test]
fn a_switch_is_the_survivors_design_run_from_the_states_at_the_switch() {
    let file = paper();
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    let (t_switch, ticks) = (1500u64, 2500u64); // follower 5 lost at t = 15 s, as in issue 19
    let schedule = ReconfigSchedule {
        sensing_lost: vec![],
        joins: vec![],
        rates: vec![],
        losses: vec![Loss { lose: vec![5], lose_edges: vec![], lost_at_tick: t_switch, switch_at_tick: None }],
    };
    let run = simulate_reconfig(&file, &schedule, &man, &g0, ticks, YawModel::Linear).unwrap();
    // independent: the team to T, then the survivors' design from the states at T
    let before = Simulator::new(&d, d.law)
        .unwrap()
        .with_yaw(YawModel::Linear)
        .run(&man, &g0, SimMode::Sampled { rate: 100.0 }, t_switch as f64 / 100.0)
        .unwrap();
    let at_switch = before.g.last().unwrap();
    let r = redesign(&file, &BTreeSet::from([5])).unwrap();
    let survivors: Vec<usize> = r.design.ids.iter().map(|k| d.index_of(*k).unwrap()).collect();
    let g_t: Vec<Vector3<f64>> = survivors.iter().map(|&a| at_switch[a]).collect();
    let shifted = Shifted(&man, t_switch as f64 / 100.0);
    let after = Simulator::new(&r.design, r.design.law)
        .unwrap()
        .with_yaw(YawModel::Linear)
        .run(&shifted, &g_t, SimMode::Sampled { rate: 100.0 }, (ticks - t_switch) as f64 / 100.0)
        .unwrap();
    let mut worst: f64 = 0.0;
    for (i, g) in before.g.iter().enumerate() {
        for (x, y) in run.traj.g[i].iter().zip(g) {
            worst = worst.max(rel(x, y));
        }
    }
    let a5 = d.index_of(5).unwrap();
    for (i, g) in after.g.iter().enumerate() {
        let row = &run.traj.g[t_switch as usize + i];
        for (j, &a) in survivors.iter().enumerate() {
            worst = worst.max(rel(&row[a], &g[j]));
        }
        assert_eq!(row[a5], at_switch[a5], "the lost agent stays where it stopped");
    }
    assert!(worst < 1e-9, "reference across the switch vs two plain runs: {worst:e}");
    assert_eq!(run.segments.len(), 2);
    assert_eq!(run.segments[1].ids, vec![1, 2, 3, 4, 6, 7, 8, 9]);
    // the survivors re-form: the error of the last second is small (the maneuver goes on)
    let errs = run.survivor_max_errors();
    let tail = errs[(ticks - 100) as usize..].iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(tail < 1e-2, "survivors' error over the last second {tail:e}");
}

#[test]
fn degraded_ticks_hold_the_dependents_and_let_the_rest_run() {
    let file = paper();
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    // 7 lost at tick 300, the survivors' design from tick 320: 20 degraded ticks
    let schedule = ReconfigSchedule {
        sensing_lost: vec![],
        joins: vec![],
        rates: vec![],
        losses: vec![Loss { lose: vec![7], lose_edges: vec![], lost_at_tick: 300, switch_at_tick: Some(320) }],
    };
    let run = simulate_reconfig(&file, &schedule, &man, &g0, 400, YawModel::Wrapped).unwrap();
    let plain = Simulator::new(&d, d.law).unwrap().run(&man, &g0, SimMode::Sampled { rate: 100.0 }, 4.0).unwrap();
    let idx = |k: u32| d.index_of(k).unwrap();
    for tick in 300..=320usize {
        // 7 (lost) and 6 (its DEP partner) stand still; everyone else moves as in the plain run
        assert_eq!(run.traj.g[tick][idx(7)], run.traj.g[300][idx(7)]);
        // (6's recorded yaw is shifted to the branch of its moving target: equal up to rounding)
        assert!(rel(&run.traj.g[tick][idx(6)], &run.traj.g[300][idx(6)]) < 1e-15, "6 at tick {tick}");
        for k in [1, 2, 3, 4, 5, 8, 9] {
            assert!(rel(&run.traj.g[tick][idx(k)], &plain.g[tick][idx(k)]) < 1e-12, "agent {k} at tick {tick}");
        }
    }
    assert!(rel(&run.traj.g[321][idx(6)], &run.traj.g[320][idx(6)]) > 0.0, "6 moves again after the switch");
}

#[test]
fn a_refused_redesign_is_an_error_naming_the_loss() {
    let file = paper();
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    let schedule = ReconfigSchedule {
        sensing_lost: vec![],
        joins: vec![],
        rates: vec![],
        losses: vec![Loss { lose: vec![1], lose_edges: vec![], lost_at_tick: 10, switch_at_tick: None }],
    };
    let e = simulate_reconfig(&file, &schedule, &man, &g0, 20, YawModel::Wrapped).unwrap_err();
    assert!(e.to_string().contains("losses[0]") && e.to_string().contains("gps: true"), "{e}");
}

/// Members' max error over the ticks [from, to).
fn members_max(run: &formation_core::reconfig::ReconfigRun, from: usize, to: usize) -> f64 {
    run.survivor_max_errors()[from..to].iter().fold(0.0f64, |a, &b| a.max(b))
}

#[test]
fn a_generated_21_agent_team_loses_three_followers_one_after_another_and_keeps_going() {
    use formation_core::sensing_design::design_graph;
    use formation_core::shapes::{generate_shape, ShapeKind};
    let file = design_graph(&generate_shape(21, 1, ShapeKind::Random).unwrap()).unwrap().file;
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    // three followers, each lost 5 s after the previous, each switched 0.1 s after its loss
    let followers = d.followers();
    let lose = [followers[0], followers[followers.len() / 2], followers[followers.len() - 1]];
    let schedule = ReconfigSchedule {
        sensing_lost: vec![],
        joins: vec![],
        rates: vec![],
        losses: lose
            .iter()
            .enumerate()
            .map(|(n, &k)| {
                let at = 1000 + 500 * n as u64;
                Loss { lose: vec![k], lose_edges: vec![], lost_at_tick: at, switch_at_tick: Some(at + 10) }
            })
            .collect(),
    };
    let run = simulate_reconfig(&file, &schedule, &man, &g0, 4500, YawModel::Wrapped).unwrap();
    assert_eq!(run.segments.len(), 4);
    assert_eq!(run.segments[3].ids.len(), 18);
    for (n, s) in run.segments.iter().enumerate().skip(1) {
        for k in &lose[..n] {
            assert!(!s.ids.contains(k), "design {n} still has lost agent {k}");
        }
    }
    // before each next loss, and over the paper's window, the members are back in formation
    for n in 0..3 {
        let next = 1000 + 500 * (n + 1);
        let e = members_max(&run, next - 100, next);
        assert!(e < 1e-2, "after loss {n}: members' error in the second before the next loss {e:e}");
    }
    assert!(members_max(&run, 4000, 4501) < 1e-2);
}

#[test]
fn a_lost_leader_is_replaced_and_the_maneuver_goes_on() {
    let mut file = paper();
    for a in &mut file.formation.agents {
        a.gps = a.id == 6 || a.id == 7;
    }
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    let schedule = ReconfigSchedule {
        sensing_lost: vec![],
        joins: vec![],
        rates: vec![],
        losses: vec![Loss { lose: vec![1], lose_edges: vec![], lost_at_tick: 1500, switch_at_tick: Some(1510) }],
    };
    let run = simulate_reconfig(&file, &schedule, &man, &g0, 4500, YawModel::Wrapped).unwrap();
    assert_eq!(run.segments[1].leaders, [6, 2]);
    assert!(run.segments[1].notes.iter().any(|n| n.contains("follower 6 (gps: true) promoted")));
    // the promoted leader tracks its own target under the same maneuver: the members re-form
    let e = members_max(&run, 4000, 4501);
    assert!(e < 1e-2, "members' error over 40-45 s after the leader's loss {e:e}");
}

/// A sensing pair lost (occluded, out of range) at tick 300, switched at 320: on the degraded
/// ticks the followers blind through it and their sweep dependents stand still, the others run
/// the plain law; from the switch the whole team runs the design that avoids the pair, from the
/// states at the switch (an independent second Simulator), and re-forms.
#[test]
fn a_lost_edge_holds_the_blind_and_the_team_reforms_without_it() {
    use formation_core::reconfig::{blind, edge, redesign_avoiding};
    let file = paper();
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    // paper: 9 senses [8, 2], 8 senses [3, 9]: the pair 8-9 is sensed both ways (DEP 3: 3 -> 8 <-> 9 <- 2)
    let cut = BTreeSet::from([edge(9, 8)]);
    assert_eq!(blind(&d, &cut), BTreeSet::from([8, 9]));
    let (lost_at, switch, ticks) = (300u64, 320u64, 1500u64);
    let schedule = ReconfigSchedule {
        sensing_lost: vec![],
        joins: vec![],
        rates: vec![],
        losses: vec![Loss {
            lose: vec![],
            lose_edges: vec![[9, 8]],
            lost_at_tick: lost_at,
            switch_at_tick: Some(switch),
        }],
    };
    let run = simulate_reconfig(&file, &schedule, &man, &g0, ticks, YawModel::Linear).unwrap();
    let plain = Simulator::new(&d, d.law)
        .unwrap()
        .with_yaw(YawModel::Linear)
        .run(&man, &g0, SimMode::Sampled { rate: 100.0 }, switch as f64 / 100.0)
        .unwrap();
    let idx = |k: u32| d.index_of(k).unwrap();
    for tick in lost_at as usize..=switch as usize {
        for k in [8, 9] {
            assert_eq!(run.traj.g[tick][idx(k)], run.traj.g[lost_at as usize][idx(k)], "{k} blind at {tick}");
        }
        for k in [1, 2, 3, 4, 5, 6, 7] {
            assert!(rel(&run.traj.g[tick][idx(k)], &plain.g[tick][idx(k)]) < 1e-12, "agent {k} at tick {tick}");
        }
    }
    let r = redesign_avoiding(&file, &BTreeSet::new(), &cut).unwrap();
    assert_eq!(r.design.ids, d.ids, "nobody is lost");
    for k in r.design.followers() {
        let n = r.design.row(k).unwrap().neighbors;
        assert!(!n.iter().any(|&j| cut.contains(&edge(k, j))), "{k} senses {n:?} through the lost pair");
    }
    let at_switch = &run.traj.g[switch as usize];
    let after = Simulator::new(&r.design, r.design.law)
        .unwrap()
        .with_yaw(YawModel::Linear)
        .run(
            &Shifted(&man, switch as f64 / 100.0),
            at_switch,
            SimMode::Sampled { rate: 100.0 },
            (ticks - switch) as f64 / 100.0,
        )
        .unwrap();
    let mut worst: f64 = 0.0;
    for (i, g) in after.g.iter().enumerate() {
        for (x, y) in run.traj.g[switch as usize + i].iter().zip(g) {
            worst = worst.max(rel(x, y));
        }
    }
    assert!(worst < 1e-9, "after the switch vs the avoiding design's plain run: {worst:e}");
    assert_eq!(run.edges_lost_at, std::collections::BTreeMap::from([([8, 9], lost_at)]));
    let errs = run.survivor_max_errors();
    let tail = errs[(ticks - 100) as usize..].iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(tail < 1e-2, "the team's error over the last second {tail:e}");
}

/// The paper's team with one spare, agent 10: nominal pose (2, −2.5, π/8), waiting at
/// (−12, −6, 0) (near where the formation is at t = 15 s).
fn paper_with_spare() -> FormationFile {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml"))
        .unwrap()
        .replace(
            "  leaders: [1, 2]\n",
            "  spares:\n    - { id: 10, x: 2, y: -2.5, phi: \"pi/8\", start: [-12, -6, 0] }\n  leaders: [1, 2]\n",
        );
    let f = FormationFile::from_yaml(&text, "paper + spare 10").unwrap();
    assert_eq!(f.formation.spares.len(), 1);
    assert_eq!(FormationFile::from_yaml(&f.to_yaml(&[]), "written back").unwrap(), f, "spares round-trip");
    f
}

#[test]
fn a_joining_spare_is_the_new_teams_design_run_from_the_states_at_the_switch() {
    use formation_core::reconfig::{redesign_team, Join};
    let file = paper_with_spare();
    let d = Design::new(&file).unwrap();
    assert_eq!(d.ids, (1..=9).collect::<Vec<_>>(), "a spare is not in the team as launched");
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    let (t_join, ticks) = (1500u64, 3000u64);
    let schedule =
        ReconfigSchedule { joins: vec![Join { join: vec![10], switch_at_tick: t_join }], ..Default::default() };
    let run = simulate_reconfig(&file, &schedule, &man, &g0, ticks, YawModel::Linear).unwrap();
    assert_eq!(run.traj.ids, (1..=10).collect::<Vec<_>>());
    // independent: the team of nine to T (the spare waits), then the ten's design from the states at T
    let before = Simulator::new(&d, d.law)
        .unwrap()
        .with_yaw(YawModel::Linear)
        .run(&man, &g0, SimMode::Sampled { rate: 100.0 }, t_join as f64 / 100.0)
        .unwrap();
    let start = Vector3::new(-12.0, -6.0, 0.0);
    let mut worst: f64 = 0.0;
    for (i, g) in before.g.iter().enumerate() {
        for (x, y) in run.traj.g[i].iter().zip(g) {
            worst = worst.max(rel(x, y));
        }
        assert_eq!(run.traj.g[i][9], start, "the spare waits where it was parked (tick {i})");
    }
    let r = redesign_team(&file, &BTreeSet::new(), &BTreeSet::new(), &BTreeSet::from([10])).unwrap();
    assert_eq!(r.design.ids, (1..=10).collect::<Vec<_>>());
    assert!(r.notes.iter().any(|n| n == "spare 10 joined"), "{:?}", r.notes);
    assert!(r.file.formation.spares.is_empty() && r.file.formation.sensing.contains_key(&10));
    let mut g_t: Vec<Vector3<f64>> = before.g.last().unwrap().clone();
    g_t.push(start);
    let after = Simulator::new(&r.design, r.design.law)
        .unwrap()
        .with_yaw(YawModel::Linear)
        .run(
            &Shifted(&man, t_join as f64 / 100.0),
            &g_t,
            SimMode::Sampled { rate: 100.0 },
            (ticks - t_join) as f64 / 100.0,
        )
        .unwrap();
    for (i, g) in after.g.iter().enumerate() {
        for (x, y) in run.traj.g[t_join as usize + i].iter().zip(g) {
            worst = worst.max(rel(x, y));
        }
    }
    assert!(worst < 1e-9, "reference across the join vs two plain runs: {worst:e}");
    assert!(run.traj.g[t_join as usize + 1][9] != start, "the spare moves once it is a member");
    assert_eq!(run.segments.len(), 2);
    assert_eq!(run.segments[1].ids, (1..=10).collect::<Vec<_>>());
    assert!(!run.is_member(10, t_join - 1) && run.is_member(10, t_join));
    // the ten re-form: every member, the spare too, is on its target over the last second
    let errs = run.survivor_max_errors();
    let tail = errs[(ticks - 100) as usize..].iter().fold(0.0f64, |a, &b| a.max(b));
    assert!(tail < 1e-2, "members' error over the last second {tail:e}");
    let a10 = (run.traj.g[ticks as usize][9] - run.traj.g_star[ticks as usize][9]).norm();
    assert!(a10 < 1e-2, "the spare's own error at the end {a10:e}");
}

#[test]
fn a_join_schedule_names_what_is_wrong() {
    use formation_core::reconfig::Join;
    let file = paper_with_spare();
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    let g0 = initial_states(&d, file.scenario.as_ref().unwrap(), &man);
    let sim =
        |s: ReconfigSchedule| simulate_reconfig(&file, &s, &man, &g0, 50, YawModel::Wrapped).unwrap_err().to_string();
    let not_spare =
        sim(ReconfigSchedule { joins: vec![Join { join: vec![3], switch_at_tick: 20 }], ..Default::default() });
    assert!(not_spare.contains("joins[0] agent 3") && not_spare.contains("not a spare"), "{not_spare}");
    let twice = sim(ReconfigSchedule {
        joins: vec![Join { join: vec![10], switch_at_tick: 20 }, Join { join: vec![10], switch_at_tick: 30 }],
        ..Default::default()
    });
    assert!(twice.contains("joins[1] agent 10"), "{twice}");
    let pending = sim(ReconfigSchedule {
        losses: vec![Loss { lose: vec![5], lose_edges: vec![], lost_at_tick: 10, switch_at_tick: Some(30) }],
        joins: vec![Join { join: vec![10], switch_at_tick: 20 }],
        ..Default::default()
    });
    assert!(pending.contains("joins[0]") && pending.contains("one reconfiguration at a time"), "{pending}");
    // a spare lost after it joined: the team of nine again, the spare held where it stopped
    let s = ReconfigSchedule {
        losses: vec![Loss { lose: vec![10], lose_edges: vec![], lost_at_tick: 40, switch_at_tick: None }],
        joins: vec![Join { join: vec![10], switch_at_tick: 20 }],
        ..Default::default()
    };
    let run = simulate_reconfig(&file, &s, &man, &g0, 50, YawModel::Wrapped).unwrap();
    assert_eq!(run.segments.iter().map(|s| s.ids.len()).collect::<Vec<_>>(), vec![9, 10, 9]);
    assert_eq!(run.traj.g[50][9], run.traj.g[40][9]);
    assert!(run.is_member(10, 39) && !run.is_member(10, 40));
}

/// A rate step (issue 21) keeps the tick numbering and holds each command over the stride: the
/// reference stepping the paper's team down to 50 Hz at t = 10 s and back up to 100 Hz at 20 s is
/// three independent plain sampled runs (100 Hz to 10 s, then 50 Hz from the states at 10 s, then
/// 100 Hz from those at 20 s), row for row at the ticks it ran; between the steps only every
/// second tick is a row.
#[test]
fn a_rate_step_is_the_plain_run_at_the_lower_rate_from_the_states_at_the_step() {
    use formation_core::reconfig::RateStep;
    let file = paper();
    let d = Design::new(&file).unwrap();
    let man = ManeuverTrajectory::from_scenario(file.scenario.as_ref().unwrap()).unwrap();
    // off the formation, so that the sensing graph matters for the trajectory
    let g0: Vec<Vector3<f64>> = initial_states(&d, file.scenario.as_ref().unwrap(), &man)
        .iter()
        .enumerate()
        .map(|(i, g)| g + Vector3::new(0.3, -0.2, 0.1) * (i as f64 + 1.0))
        .collect();
    let schedule = ReconfigSchedule {
        rates: vec![RateStep { divisor: 2, switch_at_tick: 1000 }, RateStep { divisor: 1, switch_at_tick: 2000 }],
        ..Default::default()
    };
    let run = simulate_reconfig(&file, &schedule, &man, &g0, 3000, YawModel::Linear).unwrap();
    assert_eq!(run.traj.t.len(), 1000 + 500 + 1001, "every tick to 10 s, every second to 20 s, every tick to 30 s");
    let mut slow_file = file.clone();
    slow_file.formation.control_rate = 50.0;
    let slow = Design::new(&slow_file).unwrap();
    let plain = |d: &Design, m: &dyn Maneuver, g: &[Vector3<f64>], rate: f64, secs: f64| {
        Simulator::new(d, d.law).unwrap().with_yaw(YawModel::Linear).run(m, g, SimMode::Sampled { rate }, secs).unwrap()
    };
    let a = plain(&d, &man, &g0, 100.0, 10.0);
    let b = plain(&slow, &Shifted(&man, 10.0), a.g.last().unwrap(), 50.0, 10.0);
    let c = plain(&d, &Shifted(&man, 20.0), b.g.last().unwrap(), 100.0, 10.0);
    let expected: Vec<(f64, &Vec<Vector3<f64>>)> = a.g[..1000]
        .iter()
        .enumerate()
        .map(|(i, g)| (i as f64 / 100.0, g))
        .chain(b.g[..500].iter().enumerate().map(|(i, g)| (10.0 + i as f64 / 50.0, g)))
        .chain(c.g.iter().enumerate().map(|(i, g)| (20.0 + i as f64 / 100.0, g)))
        .collect();
    assert_eq!(expected.len(), run.traj.t.len());
    let mut worst: f64 = 0.0;
    for (r, (t, g)) in expected.iter().enumerate() {
        assert!((run.traj.t[r] - t).abs() < 1e-9, "row {r}: t {} vs {t}", run.traj.t[r]);
        for (x, y) in run.traj.g[r].iter().zip(g.iter()) {
            worst = worst.max(rel(x, y));
        }
    }
    assert!(worst < 1e-9, "reference across two rate steps vs three plain runs: {worst:e}");
    let moved = (b.g.last().unwrap()[4] - b.g[0][4]).norm();
    assert!(moved > 0.1, "the 50 Hz segment is a real motion ({moved})");
    assert_eq!(run.segments.len(), 3);
    assert_ne!(run.segments[1].fingerprint, run.segments[0].fingerprint, "the rate is in the parameters");
    assert_eq!(run.segments[2].fingerprint, run.segments[0].fingerprint, "back to the design as launched");
    // a step off the grid before it, or a divisor 0, is named
    let bad = ReconfigSchedule {
        rates: vec![RateStep { divisor: 4, switch_at_tick: 1000 }, RateStep { divisor: 1, switch_at_tick: 1002 }],
        ..Default::default()
    };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("rates[1]") && e.contains("1002") && e.contains("every 4"), "{e}");
    let zero = ReconfigSchedule { rates: vec![RateStep { divisor: 0, switch_at_tick: 10 }], ..Default::default() };
    assert!(zero.validate().unwrap_err().to_string().contains("divisor 0"));
}
