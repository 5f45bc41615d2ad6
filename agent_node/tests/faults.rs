//! A follower against hostile or restarted inputs (FollowerStep): a step of u64::MAX is rejected
//! (no overflow), a lone stale message is rejected, and a world that starts its steps again (a
//! restart) resets the step window after a few consistent measurements.

use std::path::Path;

use agent_node::{FollowerStep, Input, Output, Rejected};
use formation_core::config::{FormationFile, LawKind};
use formation_core::params::AgentParams;
use formation_core::Design;
use nalgebra::Vector3;

fn follower(id: u32) -> FollowerStep {
    let file =
        FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
    let d = Design::new(&file).unwrap();
    match d.agent_params(id).unwrap() {
        AgentParams::Follower(mut p) => {
            p.law = LawKind::Gain; // completes a step from the two measurements alone
            FollowerStep::new(p)
        }
        _ => panic!("{id} is a leader"),
    }
}

/// Both measurements of `step`; true when a command came out.
fn tick(f: &mut FollowerStep, step: u64) -> Result<bool, Rejected> {
    let [i, j] = f.neighbours();
    let mut commanded = false;
    for n in [i, j] {
        let out = f.handle(Input::Relative {
            step,
            stamp: step as f64 * 0.01,
            target: n,
            g_rel: Vector3::new(1.0, 0.5, 0.1),
        })?;
        commanded |= out.iter().any(|o| matches!(o, Output::Command { .. }));
    }
    Ok(commanded)
}

#[test]
fn u64_max_steps_and_world_restarts() {
    let mut f = follower(4);
    for k in 1000..1010 {
        assert!(tick(&mut f, k).unwrap(), "step {k} completes");
    }
    let [i, _] = f.neighbours();
    // u64::MAX: rejected as too far ahead, no overflow panic
    let e = f.handle(Input::Relative { step: u64::MAX, stamp: 1.0, target: i, g_rel: Vector3::zeros() }).unwrap_err();
    assert!(matches!(e, Rejected::Future { step: u64::MAX, newest: 1009 }), "{e:?}");
    assert!(e.to_string().contains("18446744073709551615"), "{e}");
    let e = f
        .handle(Input::Sweep {
            step: u64::MAX,
            stamp: 1.0,
            sender: i,
            kind: agent_node::SweepKind::Velocity,
            value: Vector3::zeros(),
        })
        .unwrap_err();
    assert!(matches!(e, Rejected::Future { .. }));
    // a lone old message: stale
    assert!(matches!(
        f.handle(Input::Relative { step: 3, stamp: 0.03, target: i, g_rel: Vector3::zeros() }),
        Err(Rejected::Stale { .. })
    ));
    assert!(tick(&mut f, 1010).unwrap(), "still running");
    assert_eq!(f.counters.sessions, 0);
    // the world restarted: steps 0, 1, 2, ... — a new session after a few, then steps complete
    let mut first_ok = None;
    for k in 0..10 {
        if let Ok(true) = tick(&mut f, k) {
            first_ok.get_or_insert(k);
        }
    }
    assert_eq!(f.counters.sessions, 1, "one new session");
    assert!(first_ok.is_some_and(|k| k <= 3), "steps complete again soon after the restart: {first_ok:?}");
    assert!(tick(&mut f, 10).unwrap());
}

/// The tracking-law follower `id` of the paper's example.
fn tracking_follower(id: u32) -> FollowerStep {
    let file =
        FormationFile::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml")).unwrap();
    match Design::new(&file).unwrap().agent_params(id).unwrap() {
        AgentParams::Follower(p) => FollowerStep::new(p),
        _ => panic!("{id} is a leader"),
    }
}

#[test]
fn waiting_for_names_the_agents_whose_messages_are_missing() {
    // follower 5 senses [1, 4] (C-order); DEP 2 -> 3 <-> 4 <-> 5 <- 1: its left partner is 4 (β),
    // its right partner the entry 1 (velocity)
    let mut f = tracking_follower(5);
    assert!(f.waiting_for().is_empty(), "no step in progress");
    let rel = |target| Input::Relative { step: 7, stamp: 0.07, target, g_rel: Vector3::new(1.0, 0.5, 0.1) };
    f.handle(rel(4)).unwrap();
    assert_eq!(f.waiting_for(), vec![1, 4], "1's measurement and both partners' messages missing");
    f.handle(rel(1)).unwrap();
    let beta =
        Input::Sweep { step: 7, stamp: 0.07, sender: 4, kind: agent_node::SweepKind::Beta, value: Vector3::zeros() };
    f.handle(beta).unwrap();
    assert_eq!(f.waiting_for(), vec![1], "only the entry 1's velocity is missing");
    let v1 = Input::Sweep {
        step: 7,
        stamp: 0.07,
        sender: 1,
        kind: agent_node::SweepKind::Velocity,
        value: Vector3::zeros(),
    };
    let out = f.handle(v1).unwrap();
    assert!(out.iter().any(|o| matches!(o, Output::Command { .. })), "{out:?}");
    assert!(f.waiting_for().is_empty(), "step 7 done");
}
