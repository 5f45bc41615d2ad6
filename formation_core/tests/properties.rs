//! Property tests against independent (global, dense) computations.

use std::collections::BTreeMap;
use std::f64::consts::PI;

use formation_core::config::{AgentSpec, FormationFile, FormationSpec, Gains, LawKind, Real, ThetaSpec};
use formation_core::design::{check, Design};
use formation_core::geometry::{a_matrix, maneuver_from_leaders, target, w_matrix};
use formation_core::laws::{gain_law, sweep_backward, sweep_forward, tracking_law};
use formation_core::params::{AgentParams, FollowerParams};
use nalgebra::{DMatrix, DVector, Vector3};
use proptest::prelude::*;

/// A random DEP-induced formation: DEPs with ℓ in 1..=max_l attached to random earlier agents.
#[derive(Debug, Clone)]
struct Spec {
    poses: Vec<(f64, f64, f64)>,
    /// (entry choice seeds, ℓ)
    deps: Vec<(usize, usize, usize)>,
    theta: f64,
}

fn spec(max_deps: usize, max_l: usize) -> impl Strategy<Value = Spec> {
    let deps = prop::collection::vec((0usize..1000, 0usize..1000, 1usize..=max_l), 1..=max_deps);
    (deps, -PI..PI).prop_flat_map(|(deps, theta)| {
        let n = 2 + deps.iter().map(|d| d.2).sum::<usize>();
        let poses = prop::collection::vec((-5.0..5.0f64, -5.0..5.0f64, -PI..PI), n);
        (poses, Just(deps), Just(theta)).prop_map(|(poses, deps, theta)| Spec { poses, deps, theta })
    })
}

fn build(s: &Spec) -> FormationFile {
    let n = s.poses.len();
    let agents = (0..n)
        .map(|i| AgentSpec {
            id: i as u32 + 1,
            x: Real(s.poses[i].0),
            y: Real(s.poses[i].1),
            phi: Real(s.poses[i].2),
            gps: false,
        })
        .collect();
    let mut sensing: BTreeMap<u32, Vec<u32>> = BTreeMap::new();
    let mut next = 3u32;
    for &(a, b, l) in &s.deps {
        let have = next - 1; // agents 1..=have exist
        let i = (a as u32 % have) + 1;
        let mut j = (b as u32 % (have - 1)) + 1;
        if j >= i {
            j += 1;
        }
        let inner: Vec<u32> = (next..next + l as u32).collect();
        for r in 0..l {
            let left = if r == 0 { i } else { inner[r - 1] };
            let right = if r + 1 == l { j } else { inner[r + 1] };
            sensing.insert(inner[r], vec![left, right]);
        }
        next += l as u32;
    }
    FormationFile {
        formation: FormationSpec {
            agents,
            leaders: vec![1, 2],
            sensing,
            deps: None,
            theta: ThetaSpec::Value(s.theta),
            gains: Gains { k_l: 3.0, k_f: 2.0 },
            law: LawKind::Tracking,
            control_rate: 100.0,
            spares: vec![],
        },
        scenario: None,
        platform: Default::default(),
    }
}

fn design_of(s: &Spec) -> Option<Design> {
    let f = build(s);
    f.validate().unwrap();
    Design::new(&f).ok()
}

fn follower_idx(d: &Design) -> (Vec<usize>, Vec<usize>) {
    let fl: Vec<usize> = d.leaders.iter().map(|&k| d.index_of(k).unwrap()).collect();
    let ff: Vec<usize> = d.followers().iter().map(|&k| d.index_of(k).unwrap()).collect();
    let ex = |v: &[usize]| v.iter().flat_map(|&i| [3 * i, 3 * i + 1, 3 * i + 2]).collect::<Vec<_>>();
    (ex(&fl), ex(&ff))
}

fn sub(m: &DMatrix<f64>, r: &[usize], c: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(r.len(), c.len(), |i, j| m[(r[i], c[j])])
}

fn stack(v: &[Vector3<f64>], idx: &[usize]) -> DVector<f64> {
    DVector::from_iterator(idx.len(), idx.iter().map(|&i| v[i / 3][i % 3]))
}

/// Eigenvalues with a bounded Schur iteration (nalgebra's complex_eigenvalues may not return).
fn eigs(m: &DMatrix<f64>) -> Vec<nalgebra::Complex<f64>> {
    let s = m.clone().try_schur(1e-13, 1_000_000).expect("Schur did not converge");
    s.complex_eigenvalues().iter().copied().collect()
}

fn v3(rng: &mut impl FnMut() -> f64) -> Vector3<f64> {
    Vector3::new(rng(), rng(), rng())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 40, ..ProptestConfig::default() })]

    /// Lemma lem:2: the constraint (equ_vvc) holds for S g̃ + τ of the nominal triple.
    #[test]
    fn lemma2_invariance(gi in prop::array::uniform3(-5.0..5.0f64), gj in prop::array::uniform3(-5.0..5.0f64),
                         gk in prop::array::uniform3(-5.0..5.0f64), s in prop::array::uniform3(-3.0..3.0f64),
                         tau in prop::array::uniform3(-10.0..10.0f64), theta in -PI..PI) {
        let (gi, gj, gk) = (Vector3::from(gi), Vector3::from(gj), Vector3::from(gk));
        let (s, tau) = (Vector3::from(s), Vector3::from(tau));
        let w_jk = w_matrix(&gj, &gk, theta);
        let w_ki = w_matrix(&gk, &gi, theta);
        let t = |g: &Vector3<f64>| target(g, theta, &s, &tau);
        let res = w_jk * (t(&gi) - t(&gk)) + w_ki * (t(&gj) - t(&gk));
        prop_assert!(res.norm() < 1e-10, "{res}");
        // A non-transformation (a different s per agent) generally breaks it: sanity that the test can fail.
        let s2 = s + Vector3::new(0.5, 0.5, 0.5);
        let res2 = w_jk * (target(&gi, theta, &s2, &tau) - t(&gk)) + w_ki * (t(&gj) - t(&gk));
        let gi_t = gi - gk;
        prop_assume!(gi_t.norm() > 0.1);
        prop_assert!(res2.norm() > 0.0);
    }

    /// M·A = 0 (Lemma LaplacianProperties: Π ⊆ null M), and z from the leaders recovers (s, τ).
    #[test]
    fn m_times_a_is_zero(sp in spec(3, 5), s in prop::array::uniform3(-3.0..3.0f64), tau in prop::array::uniform3(-9.0..9.0f64)) {
        let Some(d) = design_of(&sp) else { return Ok(()) };
        let a = a_matrix(&d.nominal, d.theta);
        let m = d.laplacian_dense();
        prop_assert!((&m * &a).norm() < 1e-9 * (1.0 + m.norm()));
        let (s, tau) = (Vector3::from(s), Vector3::from(tau));
        let g = d.targets(&s, &tau);
        let gl = [g[d.index_of(1).unwrap()], g[d.index_of(2).unwrap()]];
        let nl = [d.nominal_of(1).unwrap(), d.nominal_of(2).unwrap()];
        let (s2, t2) = maneuver_from_leaders(&nl, d.theta, &gl).unwrap();
        prop_assert!((s2 - s).norm() < 1e-6 * (1.0 + s.norm()) && (t2 - tau).norm() < 1e-6 * (1.0 + tau.norm()), "{s2} {t2}");
    }

    /// eq_gf by a global dense solve equals the transformed nominal followers; the DEP-wise
    /// Design::followers_from_leaders agrees.
    #[test]
    fn eq_gf_from_leaders(sp in spec(3, 6), s in prop::array::uniform3(-3.0..3.0f64), tau in prop::array::uniform3(-9.0..9.0f64)) {
        let Some(d) = design_of(&sp) else { return Ok(()) };
        let (s, tau) = (Vector3::from(s), Vector3::from(tau));
        let g = d.targets(&s, &tau);
        let (il, iff) = follower_idx(&d);
        let m = d.laplacian_dense();
        let mff = sub(&m, &iff, &iff);
        let mfl = sub(&m, &iff, &il);
        let gf = mff.lu().solve(&(-(mfl * stack(&g, &il)))).unwrap();
        let want = stack(&g, &iff);
        prop_assert!((&gf - &want).norm() < 1e-6 * (1.0 + want.norm()), "{}", (&gf - &want).norm());
        let gl = [g[d.index_of(1).unwrap()], g[d.index_of(2).unwrap()]];
        let all = d.followers_from_leaders(&gl);
        for (k, x) in all {
            let want = g[d.index_of(k).unwrap()];
            prop_assert!((x - want).norm() < 1e-6 * (1.0 + want.norm()), "agent {k}: {x} vs {want}");
        }
    }

    /// The sweep chained along each DEP equals ġ_f = −M_ff⁻¹(M_fl ġ_l + k_f M_f g), and the
    /// direct tracking law equals it given the exact neighbour velocities.
    #[test]
    fn sweep_equals_central_solve(sp in spec(3, 6), seed in 0u64..1_000_000) {
        let Some(d) = design_of(&sp) else { return Ok(()) };
        let mut state = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut rng = move || { state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407); ((state >> 11) as f64 / (1u64 << 53) as f64) * 10.0 - 5.0 };
        let n = d.ids.len();
        let g: Vec<Vector3<f64>> = (0..n).map(|_| v3(&mut rng)).collect();
        let mut v: Vec<Vector3<f64>> = vec![Vector3::zeros(); n];
        for &l in &d.leaders { v[d.index_of(l).unwrap()] = v3(&mut rng); }
        let k_f = d.gains.k_f;
        // Central (dense) solve.
        let (il, iff) = follower_idx(&d);
        let m = d.laplacian_dense();
        let mff = sub(&m, &iff, &iff);
        let mfl = sub(&m, &iff, &il);
        let mf = sub(&m, &iff, &(0..3 * n).collect::<Vec<_>>());
        let gall = DVector::from_iterator(3 * n, g.iter().flat_map(|x| x.iter().copied()));
        let rhs = -(mfl * stack(&v, &il) + k_f * (mf * gall));
        let vf = mff.lu().solve(&rhs).unwrap();
        // Distributed sweep: each agent uses only its params and its two partners' data.
        let idx = |k: u32| d.index_of(k).unwrap();
        let fp = |k: u32| match d.agent_params(k).unwrap() { AgentParams::Follower(p) => p, _ => unreachable!() };
        for dep in &d.deps {
            let ps: Vec<FollowerParams> = dep.inner.iter().map(|&a| fp(a)).collect();
            let mut beta: Vec<Vector3<f64>> = Vec::new();
            for (r, p) in ps.iter().enumerate() {
                let k = idx(p.agent_id);
                let x_left = if p.sweep_left_is_inner { beta[r - 1] } else { v[idx(p.sweep_left)] };
                let b = sweep_forward(p, &(g[idx(p.sweep_left)] - g[k]), &(g[idx(p.sweep_right)] - g[k]), &x_left);
                beta.push(b);
            }
            for (r, p) in ps.iter().enumerate().rev() {
                let vr = sweep_backward(p, &beta[r], &v[idx(p.sweep_right)]);
                v[idx(p.agent_id)] = vr;
            }
        }
        let sweep = stack(&v, &iff);
        prop_assert!((&sweep - &vf).norm() < 1e-6 * (1.0 + vf.norm()), "sweep {} central {}", sweep, vf);
        for k in d.followers() {
            let p = fp(k);
            let [i, j] = p.neighbors;
            let direct = tracking_law(&p, &(g[idx(i)] - g[idx(k)]), &(g[idx(j)] - g[idx(k)]), &v[idx(i)], &v[idx(j)]);
            prop_assert!((direct - v[idx(k)]).norm() < 1e-6 * (1.0 + direct.norm()), "agent {k}");
        }
    }

    /// The designed D gives Re λ(D M̂_ff) > 0 (global dense eigenvalues) for random admissible
    /// DEPs with ℓ up to 6, and the sampled gain law (uk) at h = 1/rate is a contraction; the gain
    /// law of every follower is −Θ D_k (row k of M̂ Θᵀ g).
    #[test]
    fn d_stabilizes(sp in spec(2, 6)) {
        let f = build(&sp);
        let r = check(&f);
        prop_assume!(r.admissible);
        let d = Design::new(&f).unwrap();
        let (_, iff) = follower_idx(&d);
        let mh = d.m_hat_dense();
        let mff = sub(&mh, &iff, &iff);
        let dm = DMatrix::from_diagonal(&DVector::from_vec(r.d.clone()));
        let prod = &dm * &mff;
        let e = eigs(&prod);
        prop_assert!(e.iter().all(|c| c.re > 0.0), "{e:?}");
        let h = 1.0 / d.control_rate;
        let step = DMatrix::identity(iff.len(), iff.len()) - h * prod;
        let rho = eigs(&step).iter().map(|c| c.norm()).fold(0.0, f64::max);
        prop_assert!(rho < 1.0, "rho {rho}");
        // Gain law vs. the dense form −diag(Θ) D M̂_f diag(Θᵀ) g.
        let n = d.ids.len();
        let g: Vec<Vector3<f64>> = (0..n).map(|i| Vector3::new(i as f64 * 0.3 - 1.0, (i as f64).sin(), 0.1 * i as f64)).collect();
        let m = d.laplacian_dense();
        let gall = DVector::from_iterator(3 * n, g.iter().flat_map(|x| x.iter().copied()));
        let mg = &m * &gall;
        let t = formation_core::geometry::big_theta(d.theta);
        for k in d.followers() {
            let p = match d.agent_params(k).unwrap() { AgentParams::Follower(p) => p, _ => unreachable!() };
            let ik = d.index_of(k).unwrap();
            let [i, j] = p.neighbors;
            let u = gain_law(&p, &(g[d.index_of(i).unwrap()] - g[ik]), &(g[d.index_of(j).unwrap()] - g[ik]));
            let row = Vector3::new(mg[3 * ik], mg[3 * ik + 1], mg[3 * ik + 2]);
            let want = -(t * Vector3::from(p.d).component_mul(&row));
            prop_assert!((u - want).norm() < 1e-9 * (1.0 + want.norm()));
        }
    }
}

/// The random generator produces admissible formations most of the time (the properties above
/// are not vacuous), and reports the failures of the others.
#[test]
fn generator_is_mostly_admissible() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strat = spec(3, 6);
    let mut ok = 0;
    let total = 60;
    for _ in 0..total {
        let s = strat.new_tree(&mut runner).unwrap().current();
        let r = check(&build(&s));
        if r.admissible {
            ok += 1;
        } else {
            eprintln!("not admissible: {:?}", r.failures);
        }
    }
    eprintln!("{ok}/{total} admissible");
    assert!(ok * 10 >= total * 9, "{ok}/{total}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// check never panics on arbitrary (valid-input) sensing graphs, and Design::new succeeds
    /// exactly when check says admissible.
    #[test]
    fn check_never_panics(n in 3usize..9, picks in prop::collection::vec((0usize..100, 0usize..100), 7),
                          poses in prop::collection::vec((-3i32..3, -3i32..3, -3i32..3), 9), theta_auto in any::<bool>()) {
        let agents = (0..n).map(|i| AgentSpec { id: i as u32 + 1, x: Real(poses[i].0 as f64), y: Real(poses[i].1 as f64), phi: Real(poses[i].2 as f64 * 0.5), gps: false }).collect();
        let mut sensing = BTreeMap::new();
        for k in 3..=n as u32 {
            let (a, b) = picks[(k - 3) as usize];
            let others: Vec<u32> = (1..=n as u32).filter(|&x| x != k).collect();
            let i = others[a % others.len()];
            let rest: Vec<u32> = others.iter().copied().filter(|&x| x != i).collect();
            let j = rest[b % rest.len()];
            sensing.insert(k, vec![i, j]);
        }
        let f = FormationFile { formation: FormationSpec {
            agents, leaders: vec![1, 2], sensing, deps: None,
            theta: if theta_auto { ThetaSpec::Auto } else { ThetaSpec::Value(0.0) },
            gains: Gains::default(), law: LawKind::Gain, control_rate: 50.0, spares: vec![] }, scenario: None, platform: Default::default() };
        let r = check(&f);
        prop_assert_eq!(r.admissible, Design::new(&f).is_ok());
        if !r.admissible { prop_assert!(!r.failures.is_empty()); }
        let _ = r.to_human();
        let _ = serde_json::to_string(&r).unwrap();
    }
}
