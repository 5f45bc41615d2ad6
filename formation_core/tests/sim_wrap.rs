//! The centralized reference with wrapped relative yaw (the world's sensor) against the paper's
//! linear law: equal when nothing wraps, invariant under φ_k → φ_k + 2π when wrapped (the linear
//! law is not), and convergent to the formation modulo 2π per agent (docs/PAPER_NOTES.md).
//!
//! `cargo test -p formation_core --test sim_wrap -- --nocapture` prints the measured windings.

use formation_core::config::{FormationFile, InitialSpec};
use formation_core::design::Design;
use formation_core::geometry::{target, wrap_angle};
use formation_core::initial::initial_states;
use formation_core::maneuver::{Maneuver, ManeuverTrajectory};
use formation_core::sensing_design::design_graph;
use formation_core::shapes::{generate_shape, ShapeKind};
use formation_core::sim::{SimMode, Simulator, YawModel};
use nalgebra::Vector3;
use std::f64::consts::PI;
use std::path::Path;

fn paper() -> FormationFile {
    FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap()
}

fn max_diff(a: &[Vec<Vector3<f64>>], b: &[Vec<Vector3<f64>>]) -> f64 {
    a.iter().zip(b).flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).amax())).fold(0.0, f64::max)
}

#[test]
fn wrapped_equals_linear_when_no_yaw_wraps() {
    let file = paper();
    let design = Design::new(&file).unwrap();
    let sc = file.scenario.clone().unwrap();
    let man = ManeuverTrajectory::from_scenario(&sc).unwrap();
    let mut g0 = initial_states(&design, &sc, &man);
    let m0 = man.eval(0.0);
    for (i, g) in g0.iter_mut().enumerate() {
        g[2] = target(&design.nominal[i], design.theta, &m0.s, &m0.tau)[2] + 0.2 * (i as f64 - 4.0) / 4.0;
    }
    let run = |yaw| {
        Simulator::new(&design, design.law)
            .unwrap()
            .with_yaw(yaw)
            .run(&man, &g0, SimMode::Sampled { rate: 100.0 }, 45.0)
            .unwrap()
    };
    let (w, l) = (run(YawModel::Wrapped), run(YawModel::Linear));
    let d = max_diff(&w.g, &l.g);
    assert!(d < 1e-9, "wrapped vs linear without wraps: {d:e}");
}

/// Shift every agent's initial yaw by ±2π: the wrapped system's recorded trajectory is the same;
/// the linear law's is not (it turns the agents back by 2π).
#[test]
fn wrapped_model_is_invariant_under_2pi_shifts() {
    let file = paper();
    let design = Design::new(&file).unwrap();
    let sc = file.scenario.clone().unwrap();
    let man = ManeuverTrajectory::from_scenario(&sc).unwrap();
    let g0 = initial_states(&design, &sc, &man);
    let shifted: Vec<Vector3<f64>> = g0
        .iter()
        .enumerate()
        .map(|(i, g)| Vector3::new(g[0], g[1], g[2] + if i % 2 == 0 { 2.0 * PI } else { -2.0 * PI }))
        .collect();
    for (yaw, same) in [(YawModel::Wrapped, true), (YawModel::Linear, false)] {
        let sim = Simulator::new(&design, design.law).unwrap().with_yaw(yaw);
        let a = sim.run(&man, &g0, SimMode::Sampled { rate: 100.0 }, 20.0).unwrap();
        let b = sim.run(&man, &shifted, SimMode::Sampled { rate: 100.0 }, 20.0).unwrap();
        // compare headings modulo 2π (the linear record keeps the unwrapped yaw)
        let d =
            a.g.iter()
                .zip(&b.g)
                .flat_map(|(x, y)| {
                    x.iter()
                        .zip(y)
                        .map(|(u, v)| (u[0] - v[0]).abs().max((u[1] - v[1]).abs()).max(wrap_angle(u[2] - v[2]).abs()))
                })
                .fold(0.0, f64::max);
        if same {
            assert!(d < 1e-9, "{yaw}: shifted run differs by {d:e}");
        } else {
            assert!(d > 0.1, "{yaw}: the linear law should see the 2π shifts ({d:e})");
        }
    }
}

/// Sampled steps by hand (g ← g + h u, the simulator's sampled mode) returning the final raw
/// states, so the winding m_k = round((φ_k − φ*_k) / 2π) can be read.
fn final_states(
    sim: &Simulator,
    man: &dyn Maneuver,
    g0: &[Vector3<f64>],
    rate: f64,
    duration: f64,
) -> Vec<Vector3<f64>> {
    let h = 1.0 / rate;
    let mut g = g0.to_vec();
    for k in 0..(duration * rate).round() as usize {
        let u = sim.velocity(man, k as f64 * h, &g);
        for (x, v) in g.iter_mut().zip(&u) {
            *x += h * v;
        }
    }
    g
}

/// Generated formations, seeds 1..=6: the wrapped system converges to the formation modulo 2π
/// per agent (some agents end a full turn away from φ*), the linear law to the formation itself.
#[test]
fn wrapped_converges_modulo_2pi_per_agent() {
    let mut lines = Vec::new();
    for n in [9usize, 21, 51] {
        for seed in 1..=6u64 {
            let shape = generate_shape(n, seed, ShapeKind::Random).unwrap();
            let file = design_graph(&shape).unwrap().file;
            let design = Design::new(&file).unwrap();
            let sc = file.scenario.clone().unwrap();
            assert!(matches!(sc.initial, InitialSpec::Random(_)));
            let man = ManeuverTrajectory::from_scenario(&sc).unwrap();
            let g0 = initial_states(&design, &sc, &man);
            let t_end = 45.0;
            let m = man.eval(t_end);
            let targets: Vec<Vector3<f64>> =
                design.nominal.iter().map(|g| target(g, design.theta, &m.s, &m.tau)).collect();
            let mut row = format!("n = {n:>2}, seed {seed}:");
            for yaw in [YawModel::Wrapped, YawModel::Linear] {
                let sim = Simulator::new(&design, design.law).unwrap().with_yaw(yaw);
                let g = final_states(&sim, &man, &g0, 100.0, t_end);
                let windings: Vec<i64> =
                    g.iter().zip(&targets).map(|(x, s)| ((x[2] - s[2]) / (2.0 * PI)).round() as i64).collect();
                let err_mod: f64 = g
                    .iter()
                    .zip(&targets)
                    .map(|(x, s)| Vector3::new(x[0] - s[0], x[1] - s[1], wrap_angle(x[2] - s[2])).norm())
                    .fold(0.0, f64::max);
                let err_raw: f64 = g.iter().zip(&targets).map(|(x, s)| (x - s).norm()).fold(0.0, f64::max);
                let turned = windings.iter().filter(|&&w| w != 0).count();
                let max_m = windings.iter().map(|w| w.abs()).max().unwrap_or(0);
                row += &format!(
                    " {yaw}: {turned:>2} agents at φ* + 2πm, m ≠ 0 (max |m| {max_m:>2}), error mod 2π {err_mod:.2e};"
                );
                assert!(err_mod < 2e-2, "{row}");
                if yaw == YawModel::Linear {
                    assert_eq!(turned, 0, "{row}");
                    assert!(err_raw < 2e-2, "{row}");
                }
            }
            lines.push(row);
        }
    }
    for l in &lines {
        eprintln!("{l}");
    }
}

/// `formation check`'s attitude warning (formation_core::attitude): none for the paper example
/// (whose wrapped and linear runs are equal, above); for a `tools/gen_chain.py 21 --seed 1` chain,
/// the edges whose target relative attitude passes π (6–7, 13–14, 20–21 at t ≈ 39.2 s, read
/// independently off the reference's φ* columns with a script: 3.323, 3.279, 3.280 rad), and the
/// wrapped reference of that chain does turn an agent away from the linear one by about π.
#[test]
fn the_attitude_warning_names_the_edges_that_spin_the_chain() {
    use formation_core::attitude::attitude_wraps;
    let file = paper();
    assert_eq!(attitude_wraps(&file, &Design::new(&file).unwrap()).unwrap(), vec![]);

    let chain =
        FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gen_chain_21_seed1.yaml")).unwrap();
    let design = Design::new(&chain).unwrap();
    let wraps = attitude_wraps(&chain, &design).unwrap();
    let pairs: Vec<(u32, u32)> = wraps.iter().map(|w| (w.observer.min(w.target), w.observer.max(w.target))).collect();
    for (pair, want) in [((6, 7), 3.323), ((13, 14), 3.279), ((20, 21), 3.280)] {
        let w = wraps.iter().find(|w| (w.observer.min(w.target), w.observer.max(w.target)) == pair);
        let w = w.unwrap_or_else(|| panic!("edge {pair:?} not reported: {pairs:?}"));
        assert!((w.max_abs - want).abs() < 5e-3 && (w.at - 39.2).abs() < 0.15, "{w:?}");
    }
    assert!(wraps.iter().all(|w| w.max_abs > PI));
    let sc = chain.scenario.clone().unwrap();
    let man = ManeuverTrajectory::from_scenario(&sc).unwrap();
    let g0 = initial_states(&design, &sc, &man);
    let run = |yaw| {
        Simulator::new(&design, design.law)
            .unwrap()
            .with_yaw(yaw)
            .run(&man, &g0, SimMode::Sampled { rate: 100.0 }, 45.0)
            .unwrap()
    };
    let (w, l) = (run(YawModel::Wrapped), run(YawModel::Linear));
    let turn =
        w.g.iter()
            .zip(&l.g)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| wrap_angle(u[2] - v[2]).abs()))
            .fold(0.0, f64::max);
    eprintln!("edges past ±π: {wraps:?}; wrapped vs linear attitude, at most {turn:.3} rad apart");
    assert!(turn > 2.5, "the wrapped chain did not turn an agent away from the linear one: {turn}");
}
