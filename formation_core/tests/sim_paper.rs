//! The centralized reference simulator on the paper's example (Section "A Simulation Example",
//! config/paper_example.yaml: natural spline, k_l = 3, k_f = 2, seeded random start).

use formation_core::config::{FormationFile, Interpolation, LawKind};
use formation_core::design::Design;
use formation_core::initial::initial_states;
use formation_core::maneuver::ManeuverTrajectory;
use formation_core::sim::{simulate, SimMode, Trajectory};
use formation_core::summary::summarize;

fn example() -> FormationFile {
    FormationFile::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml")))
        .expect("paper example loads")
}

fn run(file: &FormationFile, law: LawKind, mode: SimMode, duration: f64) -> Trajectory {
    let design = Design::new(file).expect("example is admissible");
    let sc = file.scenario.as_ref().unwrap();
    let man = ManeuverTrajectory::from_scenario(sc).unwrap();
    let g0 = initial_states(&design, sc, &man);
    simulate(&design, law, &man, &g0, mode, duration).unwrap()
}

fn err_at(tr: &Trajectory, t: f64) -> f64 {
    let e = tr.max_errors();
    let i = formation_core::summary::nearest_index(&tr.t, t);
    e[i]
}

#[test]
fn continuous_tracking_converges_by_20s() {
    let file = example();
    // 30 s of RK4 at the default 1e-3 s step (the full 45 s costs ~3x as much in debug builds)
    let tr = run(&file, LawKind::Tracking, SimMode::continuous(), 30.0);
    let e = tr.max_errors();
    assert!(e[0] > 1.0, "random start should be far from the targets: {}", e[0]);
    let e20 = err_at(&tr, 20.0);
    let worst_after: f64 = tr.t.iter().zip(&e).filter(|(t, _)| **t >= 20.0).map(|(_, e)| *e).fold(0.0, f64::max);
    eprintln!(
        "continuous: e(0)={:.3e} e(5)={:.3e} e(10)={:.3e} e(20)={:.3e} max[20,30]={:.3e} end={:.3e}",
        e[0],
        err_at(&tr, 5.0),
        err_at(&tr, 10.0),
        e20,
        worst_after,
        e.last().unwrap()
    );
    assert!(e20 < 1e-6, "continuous error at 20 s = {e20:e}");
    assert!(worst_after < 1e-6, "continuous error after 20 s = {worst_after:e}");
    assert!((tr.t.last().unwrap() - 30.0).abs() < 1e-9);
    assert!(tr.t.windows(2).all(|w| (w[1] - w[0] - 0.01).abs() < 1e-9), "recorded every 0.01 s");
}

#[test]
fn sampled_100hz_window_error() {
    let file = example();
    for (rate, bound) in [(100.0, 2e-3), (50.0, 4e-3), (20.0, 1e-2)] {
        let tr = run(&file, LawKind::Tracking, SimMode::Sampled { rate }, 45.0);
        let s = summarize(&tr.t, &tr.max_errors(), (40.0, 45.0));
        eprintln!(
            "sampled {rate} Hz: max_error_window[40,45] = {:.4e}, error_at = {:?}",
            s.max_error_window, s.error_at
        );
        assert!(s.max_error_window < bound, "{rate} Hz: {:e} >= {bound:e}", s.max_error_window);
        assert!(s.max_error_window > 0.0);
        assert_eq!(tr.t.len(), (45.0 * rate) as usize + 1);
    }
}

#[test]
fn sampled_error_is_first_order_in_the_step() {
    // the ZOH error floor is O(h): halving the period halves it (within 10 %)
    let file = example();
    let w = |rate: f64| {
        let tr = run(&file, LawKind::Tracking, SimMode::Sampled { rate }, 45.0);
        summarize(&tr.t, &tr.max_errors(), (40.0, 45.0)).max_error_window
    };
    let (a, b) = (w(50.0), w(100.0));
    assert!((a / b - 2.0).abs() < 0.2, "50 Hz {a:e} vs 100 Hz {b:e}");
}

#[test]
fn pchip_maneuver_also_tracks() {
    let mut file = example();
    file.scenario.as_mut().unwrap().interpolation = Interpolation::Pchip;
    let tr = run(&file, LawKind::Tracking, SimMode::Continuous { step: 2e-3 }, 21.0);
    assert!(err_at(&tr, 20.0) < 1e-6, "{:e}", err_at(&tr, 20.0));
}

#[test]
fn gain_law_with_stationary_leaders_converges() {
    let mut file = example();
    {
        let sc = file.scenario.as_mut().unwrap();
        // one-row table: constant maneuver (s_x, s_y, s_φ) = (1.5, 2, 0.8), τ = (3, -1, 0.2)
        use formation_core::config::Real;
        sc.table = vec![[Real(0.0), Real(1.5), Real(3.0), Real(2.0), Real(-1.0), Real(0.8), Real(0.2)]];
    }
    file.formation.law = LawKind::Gain;
    let rate = file.formation.control_rate;
    let tr = run(&file, LawKind::Gain, SimMode::Sampled { rate }, 60.0);
    let e = tr.max_errors();
    let end = *e.last().unwrap();
    eprintln!(
        "gain law {rate} Hz: e(0)={:.3e} e(10)={:.3e} e(30)={:.3e} end(60)={:.3e}",
        e[0],
        err_at(&tr, 10.0),
        err_at(&tr, 30.0),
        end
    );
    assert!(e[0] > 1.0);
    assert!(end < 1e-3 * e[0], "gain law did not converge: {end:e}");
    assert!(err_at(&tr, 2.0) > err_at(&tr, 10.0), "error should decrease");
    assert!(err_at(&tr, 30.0) < 1e-9, "gain law error at 30 s = {:e}", err_at(&tr, 30.0));
    // continuous too
    let tr = run(&file, LawKind::Gain, SimMode::continuous(), 20.0);
    let end_c = *tr.max_errors().last().unwrap();
    eprintln!("gain law continuous: end(20)={end_c:.3e}");
    assert!(end_c < 1e-3 * e[0]);
}

#[test]
fn leaders_follow_the_leader_law_exactly() {
    // Leaders are decoupled: δ_l(t) = δ_l(0) e^{−k_l t} in continuous time.
    let file = example();
    let design = Design::new(&file).unwrap();
    let tr = run(&file, LawKind::Tracking, SimMode::continuous(), 2.0);
    for &l in &design.leaders {
        let a = design.index_of(l).unwrap();
        let d0 = (tr.g[0][a] - tr.g_star[0][a]).norm();
        let i = formation_core::summary::nearest_index(&tr.t, 1.0);
        let d1 = (tr.g[i][a] - tr.g_star[i][a]).norm();
        let want = d0 * (-3.0 * tr.t[i]).exp();
        assert!((d1 - want).abs() < 1e-6 * d0.max(1.0), "leader {l}: {d1} vs {want}");
    }
}

#[test]
fn starting_on_target_stays_on_target() {
    use formation_core::config::InitialSpec;
    use formation_core::config::Real;
    let mut file = example();
    let design = Design::new(&file).unwrap();
    let sc = file.scenario.as_ref().unwrap();
    let man = ManeuverTrajectory::from_scenario(sc).unwrap();
    let m0 = man.eval(0.0);
    let g0 = design.targets(&m0.s, &m0.tau);
    let map = design.ids.iter().zip(&g0).map(|(&k, g)| (k, [Real(g.x), Real(g.y), Real(g.z)])).collect();
    file.scenario.as_mut().unwrap().initial = InitialSpec::Explicit(map);
    let tr = run(&file, LawKind::Tracking, SimMode::continuous(), 12.0);
    let worst = tr.max_errors().into_iter().fold(0.0, f64::max);
    assert!(worst < 1e-9, "drifted off the target: {worst:e}");
}

#[test]
fn gain_law_lags_moving_leaders() {
    // NOTES: the stationary-leader law converges for stationary leaders and lags moving ones.
    let file = example();
    let tr = run(&file, LawKind::Gain, SimMode::Sampled { rate: 100.0 }, 45.0);
    let s = summarize(&tr.t, &tr.max_errors(), (40.0, 45.0));
    let tk = run(&file, LawKind::Tracking, SimMode::Sampled { rate: 100.0 }, 45.0);
    let sk = summarize(&tk.t, &tk.max_errors(), (40.0, 45.0));
    eprintln!(
        "gain law on the moving example, 100 Hz: max_error_window = {:.3e} (tracking {:.3e})",
        s.max_error_window, sk.max_error_window
    );
    assert!(s.max_error_window > 10.0 * sk.max_error_window);
}
