//! The paper's worked examples and its simulation example (config/paper_example.yaml),
//! compared against independent computations.

use std::f64::consts::PI;

use formation_core::config::{FormationFile, ThetaSpec};
use formation_core::design::{check, Design};
use formation_core::geometry::{w_diag, w_matrix};
use formation_core::params::{parse_ros_params_yaml, AgentParams, FollowerParams, LeaderParams};
use formation_core::FormationError;
use nalgebra::{DMatrix, Matrix3, Vector3};

fn paper_text() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml")).unwrap()
}

fn paper_file() -> FormationFile {
    FormationFile::from_yaml(&paper_text(), "paper_example.yaml").unwrap()
}

/// Follower-follower block of a dense 3n×3n matrix (agents in id order).
fn ff_block(m: &DMatrix<f64>, d: &Design) -> DMatrix<f64> {
    let f: Vec<usize> = d.followers().iter().map(|&k| d.index_of(k).unwrap()).collect();
    let idx: Vec<usize> = f.iter().flat_map(|&i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    DMatrix::from_fn(idx.len(), idx.len(), |r, c| m[(idx[r], idx[c])])
}

fn eig(m: &DMatrix<f64>) -> Vec<(f64, f64)> {
    m.clone().try_schur(1e-13, 1_000_000).expect("Schur").complex_eigenvalues().iter().map(|c| (c.re, c.im)).collect()
}

#[test]
fn worked_w_example_section_ss_mvlfmm() {
    // g̃_i = (−2, 1, π/2), g̃_j = (1.5, 0.5, π/4), g̃_k = 0, θ = 0.
    let gi = Vector3::new(-2.0, 1.0, PI / 2.0);
    let gj = Vector3::new(1.5, 0.5, PI / 4.0);
    let gk = Vector3::zeros();
    let w_jk = w_matrix(&gj, &gk, 0.0);
    let w_ki = w_matrix(&gk, &gi, 0.0);
    assert!((w_jk - Matrix3::from_diagonal(&Vector3::new(1.5, 0.5, PI / 4.0))).norm() < 1e-15);
    assert!((w_ki - Matrix3::from_diagonal(&Vector3::new(2.0, -1.0, -PI / 2.0))).norm() < 1e-15);
    // And the constraint holds on the nominal triple itself (equ_vvc).
    let res = w_jk * (gi - gk) + w_ki * (gj - gk);
    assert!(res.norm() < 1e-14);
    // With θ ≠ 0, w's diagonal is the θ-frame difference.
    let th = 0.3;
    let d = w_diag(&gj, &gk, th);
    assert!((d[0] - (1.5 * th.cos() + 0.5 * th.sin())).abs() < 1e-14);
    assert!((d[1] - (-1.5 * th.sin() + 0.5 * th.cos())).abs() < 1e-14);
}

#[test]
fn paper_example_is_admissible_with_rank_21() {
    let file = paper_file();
    let r = check(&file);
    assert!(r.admissible, "{}", r.to_human());
    assert_eq!(r.n, 9);
    assert_eq!(r.rank_m, Some(21));
    assert_eq!(r.theta, 0.0);
    let deps: Vec<(Vec<u32>, [u32; 2])> = r.deps.iter().map(|d| (d.inner.clone(), d.entries)).collect();
    assert_eq!(deps, vec![(vec![3, 4, 5], [2, 1]), (vec![6, 7], [5, 1]), (vec![8, 9], [3, 2])]);
    for name in [
        "2_rooted",
        "dep_decomposition",
        "two_neighbours",
        "leaders_nonsingular",
        "ass_2rootrank",
        "ass_2rootstab",
        "ass_c",
        "rank_m",
        "m_ff_nonsingular",
        "d_stable",
        "sampled_stable",
    ] {
        assert!(r.assumptions[name].ok, "{name}");
    }
    assert_eq!(r.d.len(), 21);
    let lap = r.laplacian.as_ref().unwrap();
    assert_eq!(lap.len(), 27);

    let d = Design::new(&file).unwrap();
    let m = d.laplacian_dense();
    // Independent rank via SVD with our own tolerance.
    let sv = m.clone().singular_values();
    assert_eq!(sv.iter().filter(|&&s| s > 1e-8).count(), 21);
    // Report's matrix is the same matrix.
    for i in 0..27 {
        for j in 0..27 {
            assert_eq!(lap[i][j], m[(i, j)]);
        }
    }
    // Every block row of M sums to zero (NOTES §1).
    for k in 0..9 {
        let mut s = Matrix3::zeros();
        for c in 0..9 {
            s += m.fixed_view::<3, 3>(3 * k, 3 * c);
        }
        assert!(s.norm() < 1e-12, "row {k}: {s}");
    }
    // Leaders' rows are zero; M̂_ff non-singular.
    assert!(m.rows(0, 6).norm() == 0.0);
    let mff = ff_block(&d.m_hat_dense(), &d);
    let svf = mff.clone().singular_values();
    assert!(svf.min() > 1e-6 * svf.max(), "M̂_ff singular: {svf}");
    // D·M̂_ff: every eigenvalue has Re > 0 (global, independent dense eigen-solve).
    let dmat = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(r.d.clone()));
    let e = eig(&(&dmat * &mff));
    assert!(e.iter().all(|x| x.0 > 0.0), "{e:?}");
    // Sampled gain law stable at 100 Hz.
    let h = 0.01;
    let step = DMatrix::identity(21, 21) - h * &dmat * &mff;
    let rho = eig(&step).iter().map(|x| x.0.hypot(x.1)).fold(0.0, f64::max);
    assert!(rho < 1.0, "rho = {rho}");
}

/// Theorem the_dsm ℓ = 2, as printed, vs. with the row-sign fix of NOTES §2, on DEP 2 of the
/// example (5 → 6 ↔ 7 ← 1): computed here from the paper's formula and the dense M̂.
#[test]
fn closed_form_l2_needs_the_sign_fix() {
    let d = Design::new(&paper_file()).unwrap();
    let mh = d.m_hat_dense();
    let g = |k: u32| d.nominal_of(k).unwrap();
    let (i, j, k, l) = (5u32, 1u32, 6u32, 7u32);
    let (ik, il) = (d.index_of(k).unwrap(), d.index_of(l).unwrap());
    let mut any_negative = false;
    let mut closed = Vec::new();
    for q in 0..3 {
        let w = |u: u32, v: u32| g(u)[q] - g(v)[q];
        let d1 = w(i, l).signum() * (w(k, l) * w(i, j) * w(k, j)).abs() + w(i, l);
        let d2 = w(k, l) * w(i, j) * w(i, l);
        let blk = DMatrix::from_row_slice(
            2,
            2,
            &[
                mh[(3 * ik + q, 3 * ik + q)],
                mh[(3 * ik + q, 3 * il + q)],
                mh[(3 * il + q, 3 * ik + q)],
                mh[(3 * il + q, 3 * il + q)],
            ],
        );
        let printed = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![d1, d2])) * &blk;
        let ep = eig(&printed);
        if ep.iter().any(|x| x.0 < 0.0) {
            any_negative = true;
        }
        // Row of agent 7 has C-triple (1, 6, 7): opposite to the proof's (6, 1, 7) → flip d2.
        let fixed = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![d1, -d2])) * &blk;
        let ef = eig(&fixed);
        assert!(ef.iter().all(|x| x.0 > 0.0), "q={q}: {ef:?}");
        closed.push(ef);
    }
    assert!(any_negative, "the printed formula should fail on this DEP (NOTES §2)");
    // NOTES §3: complex pair 8 ± 5.66i (y coordinate of DEP 2).
    let ey = &closed[1];
    assert!(ey.iter().all(|x| (x.0 - 8.0).abs() < 1e-9 && (x.1.abs() - 32f64.sqrt()).abs() < 1e-9), "{ey:?}");
}

#[test]
fn auto_theta_is_midpoint_of_largest_gap() {
    let mut file = paper_file();
    file.formation.theta = ThetaSpec::Auto;
    let r = check(&file);
    assert!(r.admissible, "{}", r.to_human());
    assert!(r.theta_auto && (0.0..PI / 2.0).contains(&r.theta));
    // Brute force: the pairs the assumptions use; θ maximising the distance to the forbidden set.
    let d = Design::new(&file).unwrap();
    let g = |k: u32| d.nominal_of(k).unwrap();
    let mut pairs = vec![(1u32, 2u32)];
    for k in d.followers() {
        let row = d.row(k).unwrap();
        pairs.push((row.neighbors[0], row.neighbors[1]));
    }
    for dep in &d.deps {
        pairs.push((dep.entries[0], dep.entries[1]));
        for w in dep.inner.windows(2) {
            pairs.push((w[0], w[1]));
        }
        for &a in &dep.inner[1..] {
            pairs.push((dep.entries[0], a));
        }
    }
    let dist = |th: f64| {
        pairs
            .iter()
            .map(|&(u, v)| {
                let p = g(u) - g(v);
                let x = (p[1].atan2(p[0]) - th).rem_euclid(PI / 2.0);
                x.min(PI / 2.0 - x)
            })
            .fold(f64::INFINITY, f64::min)
    };
    let best = (0..20000).map(|s| dist(s as f64 * PI / 2.0 / 20000.0)).fold(0.0, f64::max);
    assert!((dist(r.theta) - best).abs() < 1e-3, "chosen {} dist {} best {}", r.theta, dist(r.theta), best);
}

const COLLINEAR: &str = r#"
formation:
  agents:
    - { id: 1, x: -4, y: 0, phi: 0.1 }
    - { id: 2, x: 2,  y: 0, phi: 0.7 }
    - { id: 3, x: 0,  y: 0, phi: -0.3 }
  leaders: [1, 2]
  sensing:
    3: [1, 2]
"#;

#[test]
fn all_on_x_axis_is_singular() {
    let file = FormationFile::from_yaml(COLLINEAR, "collinear").unwrap();
    let r = check(&file);
    assert!(!r.admissible);
    assert!(!r.assumptions["leaders_nonsingular"].ok);
    assert!(
        r.failures.iter().any(|f| f.contains("singular leader configuration") && f.contains("y_theta")),
        "{:?}",
        r.failures
    );
    match Design::new(&file) {
        Err(FormationError::NotAdmissible { reasons }) => assert!(reasons.iter().any(|f| f.contains("singular"))),
        other => panic!("{other:?}"),
    }
}

const NOT_2_ROOTED: &str = r#"
formation:
  agents:
    - { id: 1, x: -4, y: -2, phi: 0.1 }
    - { id: 2, x: 2,  y: 4,  phi: 0.7 }
    - { id: 3, x: 0,  y: 1,  phi: -0.3 }
    - { id: 4, x: 1,  y: -1, phi: 0.2 }
    - { id: 5, x: -1, y: 0.5, phi: 0.4 }
  leaders: [1, 2]
  sensing:
    3: [1, 2]
    4: [3, 5]
    5: [3, 4]
"#;

#[test]
fn not_2_rooted_names_the_cut_agent() {
    let file = FormationFile::from_yaml(NOT_2_ROOTED, "cut").unwrap();
    let r = check(&file);
    assert!(!r.admissible);
    let a = &r.assumptions["2_rooted"];
    assert!(!a.ok);
    assert_eq!(a.offending[0].agents, vec![3, 4, 5]);
    assert!(r.failures.iter().any(|f| f.contains("removing agent 3") && f.contains("[4, 5]")), "{:?}", r.failures);
    assert!(!r.assumptions["dep_decomposition"].ok);
    assert!(Design::new(&file).is_err());
}

fn bad(text: &str) -> String {
    match FormationFile::from_yaml(text, "bad.yaml") {
        Err(e) => e.to_string(),
        Ok(f) => {
            let r = check(&f);
            assert!(!r.admissible);
            match Design::new(&f) {
                Err(e) => e.to_string(),
                Ok(_) => panic!("accepted"),
            }
        }
    }
}

#[test]
fn bad_input_is_named() {
    let base = paper_text();
    let e = bad("formation: [1, 2");
    assert!(e.contains("bad.yaml"), "{e}");
    let e = bad(&base.replace("  law: tracking", "  law: tracking\n  colour: red"));
    assert!(e.contains("colour"), "{e}");
    let e = bad(&base.replace("{ id: 4,", "{ id: 3,"));
    assert!(e.contains("agent 3") && e.contains("duplicate"), "{e}");
    let e = bad(&base.replace("9: [8, 2]", "9: [8, 12]"));
    assert!(e.contains("(12, 9)"), "{e}");
    let e = bad(&base.replace("9: [8, 2]", "9: [8]"));
    assert!(e.contains("follower 9") && e.contains("exactly two"), "{e}");
    let e = bad(&base.replace("9: [8, 2]", "9: [8, 2, 1]"));
    assert!(e.contains("follower 9") && e.contains("3 agents"), "{e}");
    let e = bad(&base.replace("{ id: 5, x: -1,", "{ id: 5, x: .nan,"));
    assert!(e.contains("agent 5") && e.contains("not finite"), "{e}");
    // Singular leader configuration: same y for both leaders.
    let e = bad(&base.replace("{ id: 2, x: 2,  y: 4,", "{ id: 2, x: 2,  y: -2,"));
    assert!(e.contains("singular leader configuration") && e.contains("leaders 1 and 2"), "{e}");
    // Given DEP list that does not match the sensing.
    let e = bad(&base.replace(
        "  # deps:\n  #   - { entries: [2, 1], inner: [3, 4, 5] }",
        "  deps:\n    - { entries: [1, 2], inner: [3, 4, 5] }",
    ));
    assert!(e.contains("deps[0]") && e.contains("inner agent 3"), "{e}");
}

#[test]
fn given_deps_are_validated_and_used() {
    let text = paper_text().replace(
        "  # deps:\n  #   - { entries: [2, 1], inner: [3, 4, 5] }",
        "  deps:\n    - { entries: [2, 1], inner: [3, 4, 5] }\n    - { entries: [3, 2], inner: [8, 9] }\n    - { entries: [5, 1], inner: [6, 7] }",
    );
    let f = FormationFile::from_yaml(&text, "deps").unwrap();
    let d = Design::new(&f).unwrap();
    assert_eq!(d.deps[1].inner, vec![8, 9]);
    // Out of order: DEP (8, 9) before the DEP of its entry 3.
    let text = paper_text().replace(
        "  # deps:\n  #   - { entries: [2, 1], inner: [3, 4, 5] }",
        "  deps:\n    - { entries: [3, 2], inner: [8, 9] }\n    - { entries: [2, 1], inner: [3, 4, 5] }\n    - { entries: [5, 1], inner: [6, 7] }",
    );
    let f = FormationFile::from_yaml(&text, "deps").unwrap();
    let r = check(&f);
    assert!(!r.admissible);
    assert!(r.failures.iter().any(|m| m.contains("deps[0]") && m.contains("entry agent 3")), "{:?}", r.failures);
}

#[test]
fn params_round_trip_and_locality() {
    let d = Design::new(&paper_file()).unwrap();
    for &k in &d.ids {
        let p = d.agent_params(k).unwrap();
        let yaml = p.to_ros_params_yaml();
        assert!(yaml.starts_with("/**:\n  ros__parameters:\n    agent_id: "), "{yaml}");
        let map = parse_ros_params_yaml(&yaml).unwrap();
        let get = |key: &str| map.get(key).cloned();
        let back = AgentParams::from_lookup(&get).unwrap();
        assert_eq!(back, p, "{yaml}");
        if let AgentParams::Follower(f) = &p {
            // Only the agents k senses appear.
            let sensed: Vec<u32> = f.neighbors.to_vec();
            assert!(sensed.contains(&f.sweep_left) && sensed.contains(&f.sweep_right));
            assert!(f.neighbors[0] < f.neighbors[1]);
            assert!(yaml.contains("role: follower") && yaml.contains("law: tracking"));
        }
    }
    // Agent 4 (DEP 1, r = 2): L = 3 (inner, sends β), R = 5.
    match d.agent_params(4).unwrap() {
        AgentParams::Follower(f) => {
            assert_eq!((f.neighbors, f.sweep_left, f.sweep_left_is_inner, f.sweep_right), ([3, 5], 3, true, 5));
            assert_eq!((f.dep_index, f.dep_position), (0, 2));
            // w_jk = g̃_5 − g̃_4, w_ki = g̃_4 − g̃_3 (θ = 0).
            assert_eq!(f.w_jk, [-2.0, 1.0, -PI / 16.0]);
            assert_eq!(f.w_ki, [1.0, -2.0, PI / 8.0]);
        }
        _ => panic!(),
    }
    // Missing / bad keys are named.
    let p = d.agent_params(3).unwrap();
    let map = parse_ros_params_yaml(&p.to_ros_params_yaml()).unwrap();
    let without = |key: &'static str| move |k: &str| if k == key { None } else { map.get(k).cloned() };
    let e = FollowerParams::from_lookup(&without("sweep_pivot")).unwrap_err().to_string();
    assert!(e.contains("sweep_pivot") && e.contains("missing"), "{e}");
    let map2 = parse_ros_params_yaml(&d.agent_params(1).unwrap().to_ros_params_yaml()).unwrap();
    let e = LeaderParams::from_lookup(&|k: &str| {
        if k == "k_l" {
            Some(formation_core::ParamValue::Double(f64::NAN))
        } else {
            map2.get(k).cloned()
        }
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("k_l"), "{e}");
    assert!(d.agent_params(42).is_err());
}

/// A long chain of DEPs (n ≈ 900): design stays fast and uses the per-DEP rank reasoning.
#[test]
fn large_formation_is_linear() {
    let mut agents = String::new();
    let mut sensing = String::new();
    let n = 900u32;
    for k in 1..=n {
        let t = k as f64;
        agents += &format!(
            "    - {{ id: {k}, x: {}, y: {}, phi: {} }}\n",
            t.sin() * 10.0 + 0.01 * t,
            (1.3 * t).cos() * 10.0 - 0.02 * t,
            (0.7 * t).sin() + 0.001 * t
        );
    }
    // DEPs of ℓ = 3: inner (k, k+1, k+2); a_1 senses k−2 and k+1; a_3 senses k+1 and k−1.
    let mut k = 3;
    while k + 2 <= n {
        sensing += &format!("    {}: [{}, {}]\n", k, k - 2, k + 1);
        sensing += &format!("    {}: [{}, {}]\n", k + 1, k, k + 2);
        sensing += &format!("    {}: [{}, {}]\n", k + 2, k + 1, k - 1);
        k += 3;
    }
    let n_used = k - 1;
    let agents: String = agents.lines().take(n_used as usize).map(|l| format!("{l}\n")).collect();
    let text = format!("formation:\n  agents:\n{agents}  leaders: [1, 2]\n  sensing:\n{sensing}  theta: auto\n");
    let f = FormationFile::from_yaml(&text, "large").unwrap();
    let t0 = std::time::Instant::now();
    let r = check(&f);
    let dt = t0.elapsed();
    assert!(r.admissible, "{:?}", &r.failures[..r.failures.len().min(5)]);
    assert_eq!(r.rank_m, Some(3 * n_used as usize - 6));
    assert!(r.rank_method.contains("per-DEP"));
    assert!(r.laplacian.is_none());
    assert!(dt.as_secs_f64() < 20.0, "{dt:?}");
}

/// Prints the example's design numbers (run with --nocapture).
#[test]
fn print_paper_design() {
    let r = check(&paper_file());
    println!("{}", r.to_human());
    let d = Design::new(&paper_file()).unwrap();
    for (n, k) in d.followers().iter().enumerate() {
        println!("agent {k}: d = {:?}", &r.d[3 * n..3 * n + 3]);
    }
    for s in &r.d_spectra {
        println!(
            "DEP {} {} {}: unscaled {:?} scale {:.4}",
            s.dep + 1,
            s.coord,
            s.method,
            s.eigenvalues_unscaled,
            s.scale
        );
    }
    if let formation_core::AgentParams::Follower(p) = d.agent_params(4).unwrap() {
        println!("{}", formation_core::AgentParams::Follower(p).to_ros_params_yaml());
    }
}
