//! The followers' message protocol, run in-process: every follower's `FollowerStep` exchanges
//! sweep messages only with the agents it senses, and the velocities they reach must equal the
//! centralized solve ġ_f = −M_ff⁻¹(M_fl ġ_l + k_f M_f g) (NOTES.md, "Exact resolution").

use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

use agent_node::{FollowerStep, Input, Output, SweepKind};
use formation_core::config::{AgentId, FormationFile, LawKind};
use formation_core::params::AgentParams;
use formation_core::Design;
use nalgebra::{DMatrix, DVector, Vector3};
use rand::{Rng, SeedableRng};

fn example() -> (FormationFile, Design) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml");
    let file = FormationFile::load(&path).expect("paper example loads");
    let design = Design::new(&file).expect("paper example is admissible");
    (file, design)
}

/// Centralized reference: dense global solve of the follower velocities.
fn central(
    design: &Design,
    g: &[Vector3<f64>],
    v_leaders: &BTreeMap<AgentId, Vector3<f64>>,
) -> BTreeMap<AgentId, Vector3<f64>> {
    let m = design.laplacian_dense();
    let ids = &design.ids;
    let fol: Vec<usize> = (0..ids.len()).filter(|&i| !design.is_leader(ids[i])).collect();
    let lea: Vec<usize> = (0..ids.len()).filter(|&i| design.is_leader(ids[i])).collect();
    let rows = |set: &[usize]| set.iter().flat_map(|&i| (0..3).map(move |c| 3 * i + c)).collect::<Vec<_>>();
    let (rf, rl) = (rows(&fol), rows(&lea));
    let sub = |r: &[usize], c: &[usize]| DMatrix::from_fn(r.len(), c.len(), |a, b| m[(r[a], c[b])]);
    let m_ff = sub(&rf, &rf);
    let m_fl = sub(&rf, &rl);
    let m_f_all = sub(&rf, &(0..3 * ids.len()).collect::<Vec<_>>());
    let g_all = DVector::from_iterator(3 * ids.len(), g.iter().flat_map(|v| v.iter().copied()));
    let v_l = DVector::from_iterator(
        rl.len(),
        lea.iter().flat_map(|&i| v_leaders[&ids[i]].iter().copied().collect::<Vec<_>>()),
    );
    let rhs = -(m_fl * v_l + design.gains.k_f * (m_f_all * g_all));
    let v_f = m_ff.lu().solve(&rhs).expect("M_ff non-singular");
    fol.iter().enumerate().map(|(a, &i)| (ids[i], Vector3::new(v_f[3 * a], v_f[3 * a + 1], v_f[3 * a + 2]))).collect()
}

/// Run one control step of the distributed protocol; returns each follower's command.
fn distributed(
    file: &FormationFile,
    design: &Design,
    g: &[Vector3<f64>],
    v_leaders: &BTreeMap<AgentId, Vector3<f64>>,
    law: LawKind,
) -> BTreeMap<AgentId, Vector3<f64>> {
    let mut nodes: BTreeMap<AgentId, FollowerStep> = BTreeMap::new();
    for id in design.followers() {
        let AgentParams::Follower(mut p) = design.agent_params(id).unwrap() else { panic!("{id} is a follower") };
        p.law = law;
        nodes.insert(id, FollowerStep::new(p));
    }
    let state = |id: AgentId| g[design.index_of(id).unwrap()];
    let mut queue: VecDeque<(AgentId, Output)> = VecDeque::new();
    let mut commands = BTreeMap::new();
    let step = 7;
    // leaders' velocities first, then measurements in reverse id order (order must not matter)
    for (&l, v) in v_leaders {
        queue.push_back((l, Output::Sweep { step, stamp: 0.07, kind: SweepKind::Velocity, value: *v }));
    }
    let mut meas = Vec::new();
    for (&k, sensed) in &file.formation.sensing {
        for &i in sensed {
            meas.push((k, Input::Relative { step, stamp: 0.07, target: i, g_rel: state(i) - state(k) }));
        }
    }
    meas.reverse();
    for (k, input) in meas {
        for out in nodes.get_mut(&k).unwrap().handle(input).unwrap() {
            queue.push_back((k, out));
        }
    }
    while let Some((sender, out)) = queue.pop_front() {
        match out {
            Output::Command { velocity, .. } => {
                assert!(commands.insert(sender, velocity).is_none(), "agent {sender} commanded twice");
            }
            Output::Sweep { step, stamp, kind, value } => {
                // delivered only to the followers that subscribe to it (`sweep_inputs`: a
                // neighbour of `sender` that uses this kind), as over DDS
                let receivers: Vec<AgentId> =
                    nodes.iter().filter(|(_, n)| n.sweep_inputs().contains(&(sender, kind))).map(|(&k, _)| k).collect();
                assert!(
                    nodes
                        .iter()
                        .filter(|(_, n)| n.sweep_inputs().iter().any(|&(s, _)| s == sender))
                        .all(|(_, n)| n.neighbours().contains(&sender)),
                    "a follower subscribes to the sweep of {sender}, which it does not sense"
                );
                for k in receivers {
                    let outs =
                        nodes.get_mut(&k).unwrap().handle(Input::Sweep { step, stamp, sender, kind, value }).unwrap();
                    for o in outs {
                        queue.push_back((k, o));
                    }
                }
            }
        }
    }
    commands
}

#[test]
fn sweep_protocol_equals_central_solve() {
    let (file, design) = example();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    for trial in 0..20 {
        let g: Vec<Vector3<f64>> = (0..design.ids.len())
            .map(|_| Vector3::new(rng.gen_range(-10.0..10.0), rng.gen_range(-10.0..10.0), rng.gen_range(-1.0..1.0)))
            .collect();
        let v_leaders: BTreeMap<AgentId, Vector3<f64>> = design
            .leaders
            .iter()
            .map(|&l| (l, Vector3::new(rng.gen_range(-3.0..3.0), rng.gen_range(-3.0..3.0), rng.gen_range(-1.0..1.0))))
            .collect();
        let want = central(&design, &g, &v_leaders);
        let got = distributed(&file, &design, &g, &v_leaders, LawKind::Tracking);
        assert_eq!(got.len(), want.len(), "trial {trial}: every follower commands once");
        for (id, w) in &want {
            let d = (got[id] - w).norm();
            assert!(
                d < 1e-9 * (1.0 + w.norm()),
                "trial {trial}, agent {id}: distributed {:?} vs central {:?}",
                got[id],
                w
            );
        }
    }
}

#[test]
fn gain_law_needs_only_measurements() {
    let (file, design) = example();
    let g: Vec<Vector3<f64>> =
        (0..design.ids.len()).map(|i| Vector3::new(i as f64, (i * i) as f64 * 0.3, 0.1 * i as f64)).collect();
    let got = distributed(&file, &design, &g, &BTreeMap::new(), LawKind::Gain);
    assert_eq!(got.len(), design.followers().len());
    for (id, v) in got {
        let AgentParams::Follower(p) = design.agent_params(id).unwrap() else { unreachable!() };
        let s = |j: AgentId| g[design.index_of(j).unwrap()] - g[design.index_of(id).unwrap()];
        let want = formation_core::laws::gain_law(&p, &s(p.neighbors[0]), &s(p.neighbors[1]));
        assert!((v - want).norm() < 1e-12, "agent {id}");
    }
}

#[test]
fn ignores_strangers_and_garbage() {
    let (_file, design) = example();
    let AgentParams::Follower(p) = design.agent_params(4).unwrap() else { unreachable!() };
    let mut n = FollowerStep::new(p);
    assert!(n.handle(Input::Relative { step: 0, stamp: 0.0, target: 9, g_rel: Vector3::zeros() }).is_err());
    assert!(n
        .handle(Input::Sweep {
            step: 0,
            stamp: 0.0,
            sender: 3,
            kind: SweepKind::Beta,
            value: Vector3::new(f64::NAN, 0.0, 0.0)
        })
        .is_err());
    assert_eq!(n.counters.rejected, 2);
}

#[test]
fn stray_step_numbers_do_not_block_real_steps() {
    let (_file, design) = example();
    let AgentParams::Follower(mut p) = design.agent_params(3).unwrap() else { unreachable!() };
    p.law = LawKind::Gain; // needs only the two measurements
    let mut n = FollowerStep::new(p.clone());
    // a flood of finite messages for absurd step numbers
    for k in 0..200u64 {
        let _ = n.handle(Input::Relative {
            step: 1_000_000_000 + k,
            stamp: 0.0,
            target: p.neighbors[0],
            g_rel: Vector3::zeros(),
        });
    }
    // a real step still completes
    let outs: Vec<Output> = p
        .neighbors
        .iter()
        .flat_map(|&i| {
            n.handle(Input::Relative { step: 5, stamp: 0.05, target: i, g_rel: Vector3::new(1.0, 2.0, 0.1) }).unwrap()
        })
        .collect();
    assert!(outs.iter().any(|o| matches!(o, Output::Command { step: 5, .. })), "step 5 completes: {outs:?}");
}
