//! The sweep's critical path (`Design::sweep_critical_path`, issue 21) against an independent
//! computation: message rounds over the agents' own parameters (`formation params`: each
//! follower's sweep partners), iterated to a fixed point, and the paper example's hand count in
//! docs/BENCHMARKS.md (ten sequential messages).

use std::collections::BTreeMap;
use std::path::Path;

use formation_core::config::{AgentId, FormationFile};
use formation_core::design::{Design, SweepQuantity};
use formation_core::params::AgentParams;
use formation_core::sensing_design::design_graph;
use formation_core::shapes::{generate_shape, ShapeKind};

/// Hops per step by rounds: a leader's velocity is known after one message (its GPS fix); a
/// follower's β one message after its left partner's β (inner) or velocity (entry), and not
/// before its own measurement (one message); its velocity when its β is known and one message
/// after its right partner's velocity; every command one message more to the world.
fn rounds(d: &Design) -> usize {
    let params: BTreeMap<AgentId, AgentParams> = d.ids.iter().map(|&k| (k, d.agent_params(k).unwrap())).collect();
    let mut t: BTreeMap<(AgentId, SweepQuantity), usize> = BTreeMap::new();
    for &l in &d.leaders {
        t.insert((l, SweepQuantity::Velocity), 1);
    }
    for _ in 0..=4 * d.ids.len() {
        for (&k, p) in &params {
            let AgentParams::Follower(f) = p else { continue };
            let left = if f.sweep_left_is_inner { SweepQuantity::Beta } else { SweepQuantity::Velocity };
            if let Some(&tl) = t.get(&(f.sweep_left, left)) {
                t.insert((k, SweepQuantity::Beta), (tl + 1).max(1));
            }
            if let (Some(&b), Some(&r)) =
                (t.get(&(k, SweepQuantity::Beta)), t.get(&(f.sweep_right, SweepQuantity::Velocity)))
            {
                t.insert((k, SweepQuantity::Velocity), b.max(r + 1));
            }
        }
    }
    let vel: Vec<usize> = d.ids.iter().map(|&k| t[&(k, SweepQuantity::Velocity)]).collect();
    vel.into_iter().max().unwrap() + 1
}

/// The chain is a path of the sweep: each step is one of the agent's inputs, and its hops are
/// the messages between different agents plus the first (world → agent) and the last (→ world).
fn check_chain(d: &Design) {
    let p = d.sweep_critical_path();
    let mut messages = 2;
    for w in p.chain.windows(2) {
        let ((a, qa), (b, qb)) = (w[0], w[1]);
        if a == b {
            assert_eq!((qa, qb), (SweepQuantity::Beta, SweepQuantity::Velocity), "{p}");
            continue;
        }
        messages += 1;
        let AgentParams::Follower(f) = d.agent_params(b).unwrap() else { panic!("{b} is a leader inside {p}") };
        let ok = match qb {
            SweepQuantity::Beta => a == f.sweep_left && (qa == SweepQuantity::Beta) == f.sweep_left_is_inner,
            SweepQuantity::Velocity => a == f.sweep_right && qa == SweepQuantity::Velocity,
        };
        assert!(ok, "{a} ({qa}) is not an input of {b} ({qb}): {p}");
    }
    assert_eq!(messages, p.hops, "{p}");
    assert_eq!(p.hops, rounds(d), "{p}");
}

#[test]
fn the_paper_example_has_ten_sequential_messages() {
    let file =
        FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
    let d = Design::new(&file).unwrap();
    let p = d.sweep_critical_path();
    assert_eq!(p.hops, 10, "{p}");
    check_chain(&d);
    // it starts at a leader and ends at the follower that gives the world its last command
    assert!(d.is_leader(p.chain[0].0), "{p}");
    assert_eq!(p.chain[0].1, SweepQuantity::Velocity);
}

#[test]
fn designed_teams_agree_with_message_rounds() {
    let mut longest = 0;
    for (n, seed) in [(5, 1), (9, 2), (21, 1), (21, 7), (40, 3)] {
        let shape = generate_shape(n, seed, ShapeKind::Random).unwrap();
        let g = design_graph(&shape).unwrap();
        let d = Design::new(&g.file).unwrap();
        check_chain(&d);
        longest = longest.max(d.sweep_critical_path().hops);
    }
    // a chain of DEPs is longer than one DEP: the check above is not about trivial paths only
    assert!(longest > 4, "{longest}");
}

/// The depth rule: 2 (pipelined) unless the sweep at twice the per-hop latency needs more
/// periods; at most 4, said when even that does not fit.
#[test]
fn pipeline_depth_from_the_critical_path() {
    let file =
        FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
    let path = Design::new(&file).unwrap().sweep_critical_path();
    // 10 hops × 0.27 ms × 2 = 5.4 ms
    let at = |rate: f64| path.pipeline_depth(rate, formation_core::design::DEFAULT_HOP_S);
    assert!((at(100.0).needed_s - 5.4e-3).abs() < 1e-12);
    assert_eq!((at(100.0).lookahead, at(100.0).fits), (2, true));
    assert_eq!((at(400.0).lookahead, at(400.0).fits), (3, true)); // 2.5 ms periods: 5.4 ms needs 3
    assert_eq!((at(700.0).lookahead, at(700.0).fits), (4, true)); // 1.43 ms: 4 periods = 5.71 ms
    assert_eq!((at(800.0).lookahead, at(800.0).fits), (4, false)); // 1.25 ms: 5 ms < 5.4 ms
    assert_eq!(path.pipeline_depth(100.0, 0.9e-3).lookahead, 2); // 18 ms in 2 periods
    assert_eq!(path.pipeline_depth(100.0, 1.1e-3).lookahead, 3);
}
