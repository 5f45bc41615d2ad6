//! The supervisor as processes (issue 19): the paper's example in realtime with `--supervise`;
//! follower 5 `kill -9` at t = 15 s and never restarted, then leader 1 at t = 20 s. The planner's
//! supervisor must announce, once, the survivors' design: exactly agent 5 lost (the stall that
//! propagates down the sweep is no loss), and the fingerprint `formation redesign --lose 5`
//! computes on its own. Losing leader 1 then leaves no admissible design: the paper's file marks
//! no follower `gps: true`, so the team stops and the supervisor says why. Timings are printed,
//! not asserted. Inside launch_scripts/netns.sh, one test at a time.

use std::time::{Duration, Instant};

use formation_tests::faults::*;
use formation_tests::*;

fn progress(t: u32) -> String {
    format!("t = {:5.1} s", t as f64)
}

/// The `supervisor: epoch N:` lines of the planner's log.
fn epoch_lines(log: &str) -> Vec<String> {
    log.lines().filter(|l| l.contains("supervisor: epoch ")).map(str::to_string).collect()
}

#[test]
fn a_lost_follower_is_announced_once_and_a_lost_leader_stops_the_team_with_the_reason() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let dir = tempfile::Builder::new().prefix("formation-reconfig-").tempdir().unwrap();
    let out = dir.path().join("run");
    let mut run = spawn_example(
        &out,
        43,
        &["--mode", "realtime", "--debug", "--rate", "100", "--seed", "7", "--duration", "30", "--supervise"],
    )
    .unwrap();
    let (world_log, planner_log) = (out.join("logs/world.log"), out.join("logs/planner.log"));
    wait_for_line(&world_log, &progress(15), Duration::from_secs(180)).unwrap();
    let victim = wait_node(run.pid(), "agent_5", Duration::from_secs(5)).unwrap();
    kill9(&victim).unwrap();
    let killed = Instant::now();
    let seen = wait_for_line(&planner_log, "supervisor: epoch 1:", Duration::from_secs(30)).unwrap();
    eprintln!(
        "follower 5 killed at world t = 15 s; the new design announced {:.2} s (wall) later",
        (seen - killed).as_secs_f64()
    );
    // the survivors' design, computed here independently of the nodes
    let redesign = formation(&["redesign", paper_example().to_str().unwrap(), "--lose", "5"]).unwrap();
    let fingerprint = redesign
        .lines()
        .find_map(|l| l.split("design fingerprint ").nth(1))
        .expect("redesign prints its fingerprint")
        .trim()
        .to_string();
    wait_for_line(&world_log, &progress(20), Duration::from_secs(60)).unwrap();
    let log = std::fs::read_to_string(&planner_log).unwrap();
    let lines = epoch_lines(&log);
    assert_eq!(lines.len(), 1, "one decision for one loss (a stall down the sweep is no loss): {lines:#?}");
    let l = &lines[0];
    assert!(l.contains("agents [5] lost"), "{l}");
    assert!(l.contains("new design for [1, 2, 3, 4, 6, 7, 8, 9]"), "{l}");
    assert!(
        l.contains(&format!("fingerprint {fingerprint},")),
        "fingerprint of `formation redesign --lose 5`: {fingerprint}; {l}"
    );
    // leader 1: no gps follower to promote, no design: the team stops and says why
    let leader = wait_node(run.pid(), "leader_1", Duration::from_secs(5)).unwrap();
    kill9(&leader).unwrap();
    let killed = Instant::now();
    let seen = wait_for_line(&planner_log, "supervisor: epoch 2: the team stops:", Duration::from_secs(30)).unwrap();
    eprintln!(
        "leader 1 killed at world t = 20 s; the stop announced {:.2} s (wall) later",
        (seen - killed).as_secs_f64()
    );
    let log = std::fs::read_to_string(&planner_log).unwrap();
    assert!(
        log.contains("leader 1 is lost and no surviving follower is marked `gps: true` to take its place"),
        "{:#?}",
        epoch_lines(&log)
    );
    let st = run.wait_until(Instant::now() + Duration::from_secs(120), "run_example.sh").unwrap();
    let console = std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default();
    assert!(!log.contains("panicked") && !console.contains("panicked"), "{console}");
    eprintln!("run_example.sh: {st}");
}
