//! Graph structure: 2-rootedness and DEP decomposition on hand-made graphs.

use std::collections::BTreeMap;

use formation_core::graph::{Dep, SensingGraph};

fn graph(n: u32, sensing: &[(u32, [u32; 2])]) -> SensingGraph {
    let s: BTreeMap<u32, [u32; 2]> = sensing
        .iter()
        .map(|&(k, mut v)| {
            v.sort_unstable();
            (k, v)
        })
        .collect();
    SensingGraph { ids: (1..=n).collect(), leaders: [1, 2], sensing: s }
}

#[test]
fn paper_graph_decomposes_like_notes() {
    let g = graph(9, &[(3, [2, 4]), (4, [3, 5]), (5, [4, 1]), (6, [5, 7]), (7, [6, 1]), (8, [3, 9]), (9, [8, 2])]);
    assert!(g.two_rooted().ok);
    let d = g.find_deps().unwrap();
    assert_eq!(
        d,
        vec![
            Dep { entries: [2, 1], inner: vec![3, 4, 5] },
            Dep { entries: [5, 1], inner: vec![6, 7] },
            Dep { entries: [3, 2], inner: vec![8, 9] },
        ]
    );
}

#[test]
fn single_agent_deps_and_order() {
    // 3 senses 1, 2; 4 senses 2, 3; 5 senses 3, 4 (ℓ = 1 each, chained).
    let g = graph(5, &[(5, [3, 4]), (3, [1, 2]), (4, [2, 3])]);
    assert!(g.two_rooted().ok);
    let d = g.find_deps().unwrap();
    let inner: Vec<Vec<u32>> = d.iter().map(|x| x.inner.clone()).collect();
    assert_eq!(inner, vec![vec![3], vec![4], vec![5]]);
    assert_eq!(d[2].entries, [3, 4]);
}

#[test]
fn mutual_cycle_is_not_a_dep() {
    // 3, 4, 5 sense each other in a ring; nobody senses a leader.
    let g = graph(5, &[(3, [4, 5]), (4, [3, 5]), (5, [3, 4])]);
    let tr = g.two_rooted();
    assert!(!tr.ok);
    assert_eq!(tr.unreachable, vec![3, 4, 5]);
    let e = g.find_deps().unwrap_err();
    assert!(e[0].contains("cycle"), "{e:?}");
}

#[test]
fn same_entry_twice_is_rejected() {
    // 4 ↔ 5 path whose both ends sense 3: the closure's cut agent is 3.
    let g = graph(5, &[(3, [1, 2]), (4, [3, 5]), (5, [3, 4])]);
    let tr = g.two_rooted();
    assert_eq!(tr.cuts, vec![(3, vec![4, 5])]);
    let e = g.find_deps().unwrap_err();
    assert!(e[0].contains("distinct") && e[0].contains("agent 3"), "{e:?}");
}

#[test]
fn dependency_cycle_between_paths_is_rejected() {
    // Path {3, 4}: 3 senses 5 one way (entry), 4 senses 1. Path {5, 6}: 5 senses 2, 6 senses 4
    // one way. Each path needs the other attached first.
    let g = graph(6, &[(3, [4, 5]), (4, [3, 1]), (5, [6, 2]), (6, [5, 4])]);
    let e = g.find_deps().unwrap_err();
    assert!(e.iter().any(|m| m.contains("cycle")), "{e:?}");
    // Missing sensing entries are an error, not a panic.
    let g = graph(4, &[(3, [1, 2])]);
    assert!(g.find_deps().unwrap_err()[0].contains("[4]"));
}

#[test]
fn leaders_removal_is_a_cut() {
    // 3 senses 1 and 4, 4 senses 3 and 1: everything hangs on leader 1.
    let g = graph(4, &[(3, [1, 4]), (4, [3, 1])]);
    let tr = g.two_rooted();
    assert!(!tr.ok);
    assert_eq!(tr.cuts, vec![(1, vec![3, 4])]);
    assert!(g.find_deps().is_err());
}
