//! The team re-forms as processes (issue 19): the paper's example with `--supervise`, follower 5
//! `kill -9` and never restarted.
//!
//! * Lockstep: the run across the switch equals the centralized reference with the same schedule
//!   (`formation simulate --reconfigure`, the loss and apply ticks the world recorded), to 1e-9
//!   relative, for every agent. Follower 4 reads exactly its new neighbours' sweep topics after
//!   the switch.
//! * Realtime: the supervisor announces the survivors' design once (only 5 lost: the stall down
//!   the sweep is no loss; the fingerprint `formation redesign --lose 5` computes on its own), the
//!   team switches and re-forms (members' error back below 1e-2). Then leader 1 `kill -9`: the
//!   paper's file marks no follower `gps: true`, so no design exists, and the supervisor stops the
//!   team and says why.
//!
//! Timings are printed, not asserted. Inside launch_scripts/netns.sh, one test at a time.

use std::time::{Duration, Instant};

use formation_tests::faults::*;
use formation_tests::*;

/// The `supervisor: epoch N:` lines of the planner's log.
fn epoch_lines(log: &str) -> Vec<String> {
    log.lines().filter(|l| l.contains("supervisor: epoch ")).map(str::to_string).collect()
}

/// Max over the members (agents not in `lost`) of the tracking error at row `r`.
fn members_error(tr: &Trajectory, r: usize, lost: &[u32]) -> f64 {
    tr.ids.iter().enumerate().filter(|(_, k)| !lost.contains(k)).map(|(a, _)| tr.error(r, a)).fold(0.0, f64::max)
}

/// A lockstep `--supervise` run of `formation` for `duration` s; each (t, id) of `kills`: agent
/// `id` (follower or leader) killed when the world reaches t. Returns the run's folder, the world's recorded
/// reconfigurations, and the largest relative difference from `formation simulate --reconfigure`
/// with those recorded ticks (every agent, every tick).
fn lockstep_losses(
    domain: u16,
    formation_file: &std::path::Path,
    duration: u32,
    kills: &[(u32, u32)],
) -> (KeptDir, serde_json::Value, f64) {
    let dir = KeptDir::new("formation-reconfig-ls-");
    let out = dir.path().join("run");
    let d = duration.to_string();
    let f = formation_file.to_str().unwrap();
    let mut run =
        spawn_example(&out, domain, &["--mode", "lockstep", "--formation", f, "--duration", &d, "--supervise"])
            .unwrap();
    let world_log = out.join("logs/world.log");
    for (n, &(t, id)) in kills.iter().enumerate() {
        wait_for_line(&world_log, &progress(t), Duration::from_secs(300)).unwrap();
        // a follower's process is agent_<id>, a leader's leader_<id>
        let victim = wait_node(run.pid(), &format!("agent_{id}"), Duration::from_secs(2))
            .or_else(|_| wait_node(run.pid(), &format!("leader_{id}"), Duration::from_secs(3)))
            .unwrap();
        kill9(&victim).unwrap();
        let killed = Instant::now();
        let switched = wait_for_line(&world_log, &format!("world: epoch {}:", n + 1), Duration::from_secs(30)).unwrap();
        eprintln!(
            "lockstep: agent {id} killed at t = {t} s; the world took the new design {:.2} s (wall) later",
            (switched - killed).as_secs_f64()
        );
    }
    let st = run.wait_until(Instant::now() + Duration::from_secs(300), "run_example.sh").unwrap();
    assert!(st.success(), "{}", std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default());
    let summary = read_json(&out.join("summary.json")).unwrap();
    let rc = summary["reconfigurations"].clone();
    let planner = std::fs::read_to_string(out.join("logs/planner.log")).unwrap_or_default();
    assert_eq!(rc.as_array().map(Vec::len), Some(kills.len()), "{rc}\nplanner: {:#?}", epoch_lines(&planner));
    let lost: Vec<u32> = kills.iter().map(|k| k.1).collect();
    let worst = against_reference(&dir, formation_file, duration, &summary, &lost);
    (dir, rc, worst)
}

/// The run in `dir/run` against `formation simulate --reconfigure` with the schedule the world
/// recorded in `rc` (summary.json `reconfigurations`: the agents lost at `lost_at_tick`, the
/// sensing edges at the ticks the world lost them): the largest relative difference, every
/// agent, every tick. Also asserts the members' error at the end is below 1e-2.
fn against_reference(
    dir: &KeptDir,
    formation_file: &std::path::Path,
    duration: u32,
    summary: &serde_json::Value,
    lost: &[u32],
) -> f64 {
    let rc = &summary["reconfigurations"];
    let out = dir.path().join("run");
    let (f, d) = (formation_file.to_str().unwrap(), duration.to_string());
    let mut sched = String::new();
    let mut joins = String::new();
    let (mut before, mut edges_before): (Vec<u64>, Vec<serde_json::Value>) = (Vec::new(), Vec::new());
    // issue 21: a rate step is an epoch of its own (the same team at another control rate)
    let nominal = summary["rate"].as_f64().unwrap();
    let mut rate = nominal;
    let mut rates = String::new();
    for r in rc.as_array().unwrap() {
        let r_rate = r["control_rate"].as_f64().unwrap_or(rate);
        if (r_rate - rate).abs() > 1e-9 {
            let same_team = r["lost"].as_array().unwrap().len() == before.len()
                && r["lost_edges"].as_array().map_or(0, Vec::len) == edges_before.len()
                && r["joined"].as_array().is_none_or(Vec::is_empty);
            assert!(same_team, "a rate step changes nothing else: {r}");
            rates += &format!(
                "  - {{ divisor: {}, switch_at_tick: {} }}\n",
                (nominal / r_rate).round(),
                r["switch_at_tick"]
            );
            rate = r_rate;
            continue;
        }
        let lost: Vec<u64> = r["lost"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
        let new: Vec<String> = lost.iter().filter(|k| !before.contains(k)).map(|k| k.to_string()).collect();
        let edges = r["lost_edges"].as_array().cloned().unwrap_or_default();
        let ticks = r["edges_lost_at_tick"].as_array().cloned().unwrap_or_default();
        let new_edges: Vec<(String, u64)> = edges
            .iter()
            .zip(&ticks)
            .filter(|(e, _)| !edges_before.contains(e))
            .map(|(e, t)| (e.to_string(), t.as_u64().unwrap_or_else(|| panic!("edge {e} not lost by the world: {r}"))))
            .collect();
        let joined: Vec<String> =
            r["joined"].as_array().cloned().unwrap_or_default().iter().map(|v| v.to_string()).collect();
        if !joined.is_empty() && new.is_empty() && new_edges.is_empty() {
            // a spare joined (issue 19): it waits still until the switch
            joins += &format!("  - {{ join: [{}], switch_at_tick: {} }}\n", joined.join(", "), r["switch_at_tick"]);
            continue;
        }
        // an agent loss is dated by the tick the world took it; an edge by the tick it was lost
        let at = if new.is_empty() {
            new_edges.iter().map(|e| e.1).min().expect("a loss")
        } else {
            r["lost_at_tick"].as_u64().unwrap()
        };
        let pairs: Vec<String> = new_edges.iter().map(|e| e.0.clone()).collect();
        if sched.is_empty() {
            sched += "losses:\n";
        }
        sched += &format!(
            "  - {{ lose: [{}], lose_edges: [{}], lost_at_tick: {at}, switch_at_tick: {} }}\n",
            new.join(", "),
            pairs.join(", "),
            r["switch_at_tick"]
        );
        before = lost;
        edges_before = edges;
    }
    if !joins.is_empty() {
        sched += "joins:\n";
        sched += &joins;
    }
    if let Some(cut) = summary["sensing_lost"].as_array().filter(|v| !v.is_empty()) {
        sched += "sensing_lost:\n";
        for c in cut {
            sched += &format!("  - {{ edge: {}, tick: {} }}\n", c["edge"], c["tick"]);
        }
    }
    if !rates.is_empty() {
        sched += "rates:\n";
        sched += &rates;
    }
    if sched.is_empty() {
        sched = "joins: []\n".into(); // no change: the reference is the plain run
    }
    eprintln!("lockstep: the world recorded\n{sched}");
    let sched_path = dir.path().join("schedule.yaml");
    std::fs::write(&sched_path, sched).unwrap();
    let refdir = dir.path().join("ref");
    formation(&[
        "simulate",
        f,
        "--reconfigure",
        sched_path.to_str().unwrap(),
        "--duration",
        &d,
        "--out",
        refdir.to_str().unwrap(),
    ])
    .unwrap();
    let (got, want) = (
        Trajectory::read(&out.join("trajectory.csv")).unwrap(),
        Trajectory::read(&refdir.join("trajectory.csv")).unwrap(),
    );
    assert_eq!((got.t.len(), &got.ids), (want.t.len(), &want.ids));
    let mut worst: f64 = 0.0;
    for (r, (a, b)) in got.rows.iter().zip(&want.rows).enumerate() {
        assert!((got.t[r] - want.t[r]).abs() < 1e-9);
        for (p, q) in a.iter().zip(b) {
            for c in 0..2 {
                worst = worst.max((p[c] - q[c]).abs() / q[c].abs().max(1.0));
            }
            // yaw: each file records it on the branch of its own target (a lost agent's differ)
            let dy = (p[2] - q[2]).rem_euclid(std::f64::consts::TAU);
            worst = worst.max(dy.min(std::f64::consts::TAU - dy));
        }
    }
    let end = members_error(&got, got.t.len() - 1, lost);
    eprintln!("lockstep across the switches: max relative difference from the reference {worst:.3e}; members' error at the end {end:.3e}");
    assert!(end < 1e-2, "members' error at the end {end:e}");
    worst
}

/// Issue 21, the rate step: the supervisor steps the paper's team down to 50 Hz at t = 10 s and
/// back up to 100 Hz at 20 s (`--rate-steps 10:2,20:1`), pipelined lockstep processes: the world
/// ticks every second tick in between (1000 + 500 + 1001 rows), each node switches at the
/// announced ticks, and the run equals `formation simulate --reconfigure` with the recorded rate
/// steps (`rates:`) to 1e-9; at most one step timeout, at an apply tick (a known stall).
#[test]
fn lockstep_a_rate_step_down_and_back_up_equals_the_reference() {
    let dir = KeptDir::new("formation-reconfig-rate-");
    let out = dir.path().join("run");
    let args =
        ["--mode", "lockstep", "--timing", "pipelined", "--duration", "30", "--supervise", "--rate-steps", "10:2,20:1"];
    let mut run = spawn_example(&out, 58, &args).unwrap();
    let st = run.wait_until(Instant::now() + Duration::from_secs(600), "run_example.sh").unwrap();
    assert!(st.success(), "{}", std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default());
    let summary = read_json(&out.join("summary.json")).unwrap();
    let changes: Vec<(u64, f64)> = summary["rate_changes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| (c["tick"].as_u64().unwrap(), c["to_hz"].as_f64().unwrap()))
        .collect();
    assert_eq!(changes, vec![(1000, 50.0), (2000, 100.0)], "{}", summary["rate_changes"]);
    assert_eq!(summary["steps_recorded"].as_u64(), Some(1000 + 500 + 1001));
    // Known, intermittent (2 of 6 runs): the world waits one step timeout (5 s) at a rate step's
    // apply tick, every agent's newest command one control tick short of the two it waits for
    // (issue 21's note). It delays the run, the equality below holds. Any other wait fails.
    let world = std::fs::read_to_string(out.join("logs/world.log")).unwrap();
    let waits: Vec<&str> = world.lines().filter(|l| l.contains("timeout after")).collect();
    assert!(
        waits.len() <= 1 && waits.iter().all(|l| l.contains("step 1000 ") || l.contains("step 2000 ")),
        "the world waited other than once at a step's apply tick: {waits:#?}"
    );
    assert_eq!(summary["step_timeouts"].as_u64(), Some(waits.len() as u64));
    let worst = against_reference(&dir, &paper_example(), 30, &summary, &[]);
    assert!(worst < 1e-9, "the processes depart from the reference across the rate steps by {worst:.3e}");
    let planner = std::fs::read_to_string(out.join("logs/planner.log")).unwrap();
    assert!(planner.contains("control rate 100 Hz -> 50 Hz") && planner.contains("control rate 50 Hz -> 100 Hz"));
}

#[test]
fn lockstep_across_the_switch_equals_the_reference() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let (dir, rc, worst) = lockstep_losses(44, &paper_example(), 20, &[(10, 5)]);
    assert_eq!(rc[0]["lost"], serde_json::json!([5]));
    assert!(worst < 1e-9, "the processes depart from the reference across the switch by {worst:.3e}");
    // follower 4 (sensed [3, 5], now [3, 6]) reads its new partner's topic, not 5's
    let log4 = std::fs::read_to_string(dir.path().join("run/logs/agent_4.log")).unwrap();
    assert!(
        log4.contains("unsubscribed /agent_5/sweep/velocity") && log4.contains("subscribed /agent_6/sweep/velocity"),
        "{log4}"
    );
}

/// Leader 1 `kill -9` and never restarted, follower 6 marked `gps: true` (issue 19): the
/// supervisor promotes 6 (the nearest gps follower), its agent_node process runs the leader's law
/// from the apply tick on GPS the world gives it from then, and the maneuver goes on: equal to
/// `formation simulate --reconfigure` with the recorded ticks (1e-9), the members back in
/// formation by the end.
#[test]
fn lockstep_a_lost_leader_is_replaced_by_a_gps_follower() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let files = KeptDir::new("formation-reconfig-gps-");
    let file = paper_with_gps6(&files);
    let (dir, rc, worst) = lockstep_losses(46, &file, 20, &[(10, 1)]);
    assert_eq!(rc[0]["lost"], serde_json::json!([1]));
    assert!(worst < 1e-9, "the processes depart from the reference across the promotion by {worst:.3e}");
    let log6 = std::fs::read_to_string(dir.path().join("run/logs/agent_6.log")).unwrap();
    assert!(
        log6.contains("promoted to leader from tick") && log6.contains("subscribed /agent_6/gps"),
        "agent 6 did not say it was promoted:\n{log6}"
    );
    let planner = std::fs::read_to_string(dir.path().join("run/logs/planner.log")).unwrap();
    assert!(planner.contains("follower 6 (gps: true) promoted"), "{:#?}", epoch_lines(&planner));
}

/// The sensed pair of agent `k` in a formation file's `sensing:` (`    k: [a, b]`).
fn sensed_pair(yaml: &str, k: u32) -> Vec<u32> {
    let line = yaml.lines().find(|l| l.trim_start().starts_with(&format!("{k}: ["))).expect("a sensing line");
    let inner = line.split('[').nth(1).unwrap().trim_end_matches(']');
    inner.split(',').map(|x| x.trim().parse().unwrap()).collect()
}

/// Spare 10 of config/paper_with_spare.yaml joins a running lockstep team (issue 19): its
/// agent_node process (`join:=true`, no parameter file) starts when the world reaches t = 10 s,
/// asks to join on its status topic, the supervisor announces the ten's design, every node
/// switches at its apply tick. The run equals `formation simulate --reconfigure` with the
/// recorded join (1e-9), the ten are in formation at the end, and the spare's process reads only
/// its two neighbours' sweep topics, those `formation redesign --join 10` gives it.
#[test]
fn lockstep_a_spare_joins_and_the_run_equals_the_reference() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let file = root().join("config/paper_with_spare.yaml");
    let dir = KeptDir::new("formation-reconfig-join-");
    let out = dir.path().join("run");
    let f = file.to_str().unwrap();
    // it announces the file's nominal pose (the realtime test's spare announces none)
    let join = format!("10:10:2,-2.5,{}", std::f64::consts::FRAC_PI_8);
    let args = ["--mode", "lockstep", "--formation", f, "--duration", "20", "--supervise", "--join", &join];
    let mut run = spawn_example(&out, 52, &args).unwrap();
    let st = run.wait_until(Instant::now() + Duration::from_secs(300), "run_example.sh").unwrap();
    assert!(st.success(), "{}", std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default());
    let summary = read_json(&out.join("summary.json")).unwrap();
    let rc = &summary["reconfigurations"];
    let planner = std::fs::read_to_string(out.join("logs/planner.log")).unwrap_or_default();
    assert_eq!(rc.as_array().map(Vec::len), Some(1), "{rc}\nplanner: {:#?}", epoch_lines(&planner));
    assert_eq!((rc[0]["joined"].clone(), rc[0]["lost"].clone()), (serde_json::json!([10]), serde_json::json!([])));
    assert!(planner.contains("spare 10 joined"), "{:#?}", epoch_lines(&planner));
    let switch = rc[0]["switch_at_tick"].as_u64().unwrap();
    assert!(switch > 1000, "the spare started at t = 10 s, the design applies from tick {switch}");
    let worst = against_reference(&dir, &file, 20, &summary, &[]);
    eprintln!("lockstep: spare 10 joined from tick {switch}; max relative difference from the reference {worst:.3e}");
    assert!(worst < 1e-9, "the processes depart from the reference across the join by {worst:.3e}");
    // isolation: the spare reads the sweep topics of exactly the pair the ten's design gives it
    let ten = formation(&["redesign", f, "--join", "10"]).unwrap();
    let pair = sensed_pair(&ten, 10);
    let log10 = std::fs::read_to_string(out.join("logs/agent_10.log")).unwrap();
    assert!(log10.contains(&format!("senses {pair:?}")), "agent 10 does not sense {pair:?}:\n{log10}");
    let read: std::collections::BTreeSet<u32> = log10
        .lines()
        .filter_map(|l| l.split("reader of /agent_").nth(1))
        .map(|r| r.split('/').next().unwrap().parse().unwrap())
        .collect();
    assert!(!read.is_empty() && read.iter().all(|k| pair.contains(k)), "agent 10 read {read:?}, senses {pair:?}");
}

/// Lockstep: spare 10 announces a nominal pose (`nominal_pose:=[2.5, -2.5, π/8]`, on its status
/// topic) that is not the formation file's (2, -2.5, π/8). The supervisor declines it, naming
/// both, and the team runs on as launched: no reconfiguration, and the nine equal the plain
/// reference (the spare waiting at its start) to 1e-9.
#[test]
fn lockstep_a_spare_announcing_another_pose_is_declined_and_the_team_runs_on() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let file = root().join("config/paper_with_spare.yaml");
    let dir = KeptDir::new("formation-reconfig-decline-");
    let out = dir.path().join("run");
    let join = format!("10:5:2.5,-2.5,{}", std::f64::consts::FRAC_PI_8);
    let args = [
        "--mode",
        "lockstep",
        "--formation",
        file.to_str().unwrap(),
        "--duration",
        "20",
        "--supervise",
        "--join",
        &join,
    ];
    let mut run = spawn_example(&out, 55, &args).unwrap();
    let st = run.wait_until(Instant::now() + Duration::from_secs(300), "run_example.sh").unwrap();
    assert!(st.success(), "{}", std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default());
    let summary = read_json(&out.join("summary.json")).unwrap();
    let planner = std::fs::read_to_string(out.join("logs/planner.log")).unwrap_or_default();
    let declined: Vec<&str> = planner.lines().filter(|l| l.contains("spare 10 does not join")).collect();
    assert_eq!(declined.len(), 1, "one decision:\n{:#?}", epoch_lines(&planner));
    assert!(declined[0].contains("not the file's") && declined[0].contains("2.5, -2.5"), "{}", declined[0]);
    assert_eq!(summary["reconfigurations"].as_array().map(Vec::len), Some(0), "{}", summary["reconfigurations"]);
    let log10 = std::fs::read_to_string(out.join("logs/agent_10.log")).unwrap();
    assert!(log10.contains("nominal pose [2.5, -2.5, 0.392"), "the spare did not announce its pose:\n{log10}");
    assert!(log10.contains("shut down before a design added it"), "the spare did not end cleanly:\n{log10}");
    // the spare never joined: not a member, its error not the team's
    let worst = against_reference(&dir, &file, 20, &summary, &[10]);
    eprintln!("lockstep: spare 10 declined ({}); max relative difference from the plain run {worst:.3e}", declined[0]);
    assert!(worst < 1e-9, "the team departs from its plain run by {worst:.3e}");
}

/// A realtime (debug build, 100 Hz, seed 7) `--supervise` run of `formation` for `duration` s on
/// `domain`, in `dir/run`.
fn spawn_supervised_realtime(
    dir: &KeptDir,
    formation: &std::path::Path,
    domain: u16,
    duration: &str,
) -> (std::path::PathBuf, Guard) {
    spawn_supervised_realtime_with(dir, formation, domain, duration, &[])
}

/// [`spawn_supervised_realtime`] with `extra` options of run_example.sh.
fn spawn_supervised_realtime_with(
    dir: &KeptDir,
    formation: &std::path::Path,
    domain: u16,
    duration: &str,
    extra: &[&str],
) -> (std::path::PathBuf, Guard) {
    let out = dir.path().join("run");
    let f = formation.to_str().unwrap();
    let args = ["--mode", "realtime", "--debug", "--rate", "100", "--seed", "7", "--duration", duration, "--supervise"];
    let run = spawn_example(&out, domain, &[&args[..], &["--formation", f], extra].concat()).unwrap();
    (out, run)
}

/// Realtime (pipelined, 100 Hz): spare 10 of config/paper_with_spare.yaml started at t = 10 s
/// joins the running team: one decision, the spare's follower runs from its apply tick, and the
/// ten are in formation (error < 1e-2, the spare included) before the end. Times printed: the
/// spare's start → the design, → its switch, → error < 1e-2.
#[test]
fn realtime_a_spare_joins_the_running_team() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let dir = KeptDir::new("formation-reconfig-join-rt-");
    let file = root().join("config/paper_with_spare.yaml");
    let (out, mut run) = spawn_supervised_realtime_with(&dir, &file, 53, "30", &["--join", "10:10"]);
    let (log10, planner_log) = (out.join("logs/agent_10.log"), out.join("logs/planner.log"));
    let asked = wait_for_line(&log10, "spare 10: joining", Duration::from_secs(180)).unwrap();
    let decided = wait_for_line(&planner_log, "supervisor: epoch 1:", Duration::from_secs(30)).unwrap();
    let joined = wait_for_line(&log10, "spare 10: joined", Duration::from_secs(30)).unwrap();
    eprintln!(
        "realtime: spare 10 asked to join; the design announced {:.2} s and taken by the spare {:.2} s (wall) later",
        (decided - asked).as_secs_f64(),
        (joined - asked).as_secs_f64()
    );
    let st = run.wait_until(Instant::now() + Duration::from_secs(180), "run_example.sh").unwrap();
    let console = std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default();
    assert!(st.success(), "{console}");
    let planner = std::fs::read_to_string(&planner_log).unwrap();
    let lines = epoch_lines(&planner);
    assert_eq!(lines.len(), 1, "one decision for one join: {lines:#?}");
    assert!(planner.contains("spare 10 joined"), "{lines:#?}");
    let summary = read_json(&out.join("summary.json")).unwrap();
    let rc = &summary["reconfigurations"][0];
    assert_eq!((rc["joined"].clone(), rc["lost"].clone()), (serde_json::json!([10]), serde_json::json!([])), "{rc}");
    let switch_t = rc["switch_at_tick"].as_f64().unwrap() / 100.0;
    let tr = Trajectory::read(&out.join("trajectory.csv")).unwrap();
    assert!(tr.ids.contains(&10), "the spare's columns are in trajectory.csv");
    let from = tr.t.iter().position(|&t| t >= switch_t).unwrap();
    let peak = (from..tr.t.len()).map(|r| members_error(&tr, r, &[])).fold(0.0, f64::max);
    let settled =
        (from..tr.t.len()).find(|&r| (r..tr.t.len()).all(|q| members_error(&tr, q, &[]) < 1e-2)).map(|r| tr.t[r]);
    eprintln!(
        "realtime: spare 10 a member from t = {switch_t:.2} s; members' peak error {peak:.3e}; below 1e-2 from t = {settled:?} s; missed {}",
        summary["missed_deadlines"]
    );
    assert!(settled.is_some(), "the ten never settled below 1e-2 after the join (peak {peak:e})");
}

/// The paper's example with follower 6 marked `gps: true`, in `dir`.
fn paper_with_gps6(dir: &KeptDir) -> std::path::PathBuf {
    let text = std::fs::read_to_string(paper_example()).unwrap();
    let six = r#"{ id: 6, x: -2, y: -3, phi: "3*pi/16" }"#;
    assert!(text.contains(six), "the paper example's agent 6 line changed");
    let file = dir.path().join("paper_gps6.yaml");
    std::fs::write(&file, text.replace(six, r#"{ id: 6, x: -2, y: -3, phi: "3*pi/16", gps: true }"#)).unwrap();
    file
}

/// Realtime (pipelined, 100 Hz): leader 1 `kill -9` at 15 s with follower 6 marked `gps: true`:
/// 6 is promoted, the maneuver goes on, and the members are back in formation (error < 1e-2)
/// before the end. Times printed: kill → design, → switch, → error < 1e-2.
#[test]
fn realtime_a_lost_leader_is_replaced_by_a_gps_follower() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let dir = KeptDir::new("formation-reconfig-gps-rt-");
    let file = paper_with_gps6(&dir);
    let (out, mut run) = spawn_supervised_realtime(&dir, &file, 49, "35");
    let (world_log, planner_log) = (out.join("logs/world.log"), out.join("logs/planner.log"));
    wait_for_line(&world_log, &progress(15), Duration::from_secs(180)).unwrap();
    let victim = wait_node(run.pid(), "leader_1", Duration::from_secs(5)).unwrap();
    kill9(&victim).unwrap();
    let killed = Instant::now();
    let seen = wait_for_line(&planner_log, "supervisor: epoch 1:", Duration::from_secs(30)).unwrap();
    eprintln!(
        "realtime: leader 1 killed at t = 15 s; the new design announced {:.2} s (wall) later",
        (seen - killed).as_secs_f64()
    );
    let st = run.wait_until(Instant::now() + Duration::from_secs(180), "run_example.sh").unwrap();
    let console = std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default();
    assert!(st.success(), "{console}");
    let planner = std::fs::read_to_string(&planner_log).unwrap();
    let lines = epoch_lines(&planner);
    assert_eq!(lines.len(), 1, "one decision for one loss: {lines:#?}");
    assert!(planner.contains("follower 6 (gps: true) promoted"), "{lines:#?}");
    let log6 = std::fs::read_to_string(out.join("logs/agent_6.log")).unwrap();
    assert!(log6.contains("promoted to leader from tick"), "{log6}");
    let summary = read_json(&out.join("summary.json")).unwrap();
    let rc = &summary["reconfigurations"][0];
    assert_eq!(rc["lost"], serde_json::json!([1]), "{rc}");
    let (lost_t, switch_t) =
        (rc["lost_at_tick"].as_f64().unwrap() / 100.0, rc["switch_at_tick"].as_f64().unwrap() / 100.0);
    let tr = Trajectory::read(&out.join("trajectory.csv")).unwrap();
    let peak = (0..tr.t.len()).filter(|&r| tr.t[r] >= 15.0).map(|r| members_error(&tr, r, &[1])).fold(0.0, f64::max);
    let settled =
        tr.t.iter()
            .position(|&t| t >= switch_t)
            .and_then(|s| (s..tr.t.len()).find(|&r| (r..tr.t.len()).all(|q| members_error(&tr, q, &[1]) < 1e-2)))
            .map(|r| tr.t[r]);
    eprintln!(
        "realtime: leader 1 lost from t = {lost_t:.2} s, 6 leads from t = {switch_t:.2} s; members' peak error {peak:.3e}; below 1e-2 from t = {settled:?} s; missed {}",
        summary["missed_deadlines"]
    );
    assert!(
        settled.is_some(),
        "the members did not re-form by the end (peak {peak:e}, end {:e})",
        members_error(&tr, tr.t.len() - 1, &[1])
    );
}

/// An obstacle occludes the sensing edge 8–9 (issue 19, `scenario.sensing.occlusion`): a 2 cm
/// square placed where that line of sight passes at t = 12 s in the reference (no other edge
/// meets it first: the first tick any edge does is 1199, edge 8–9 alone). The world loses
/// the edge, 8 and 9 (each senses the other) stand still, their reports (each waits for the
/// other, both heard) make the supervisor design around the pair — or first around another
/// edge the formation loses meanwhile — and the team re-forms with every agent: equal to the
/// reference with the recorded ticks (1e-9). Passing the obstacle, the
/// formation loses further edges and re-forms each time; by the end (45 s) it has passed.
#[test]
fn lockstep_an_occluded_sensing_edge_the_team_re_forms_without_it() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let dir = KeptDir::new("formation-reconfig-occl-");
    let file = occluded_paper(&dir);
    let out = dir.path().join("run");
    let f = file.to_str().unwrap();
    // 2 s of silence (default 1): after a switch, a pair whose new topics match late under load
    // waits for each other longer than 1.5 s, which the supervisor once took for a lost link (CI,
    // 2026-12-24: edge 3-4, never lost by the world)
    let args = ["--mode", "lockstep", "--formation", f, "--duration", "45", "--supervise"];
    let mut run =
        spawn_example(&out, 47, &[&args[..], &["--planner-param", "agent_silence_timeout:=2"]].concat()).unwrap();
    let st = run.wait_until(Instant::now() + Duration::from_secs(400), "run_example.sh").unwrap();
    assert!(st.success(), "{}", std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default());
    let summary = read_json(&out.join("summary.json")).unwrap();
    edge_decisions(&out, &summary);
    let worst = against_reference(&dir, &file, 45, &summary, &[]);
    assert!(worst < 1e-9, "the processes depart from the reference across the edge loss by {worst:.3e}");
}

/// The same obstacle in realtime (pipelined, 100 Hz): the same protocol without exactness —
/// the world loses 8–9 first, every decision keeps the 9 agents and avoids only edges the world
/// lost, and the team has passed the obstacle in formation by the end (error < 1e-2).
#[test]
fn realtime_an_occluded_sensing_edge_the_team_re_forms_without_it() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let dir = KeptDir::new("formation-reconfig-occl-rt-");
    let file = occluded_paper(&dir);
    let (out, mut run) = spawn_supervised_realtime(&dir, &file, 48, "45");
    let st = run.wait_until(Instant::now() + Duration::from_secs(300), "run_example.sh").unwrap();
    assert!(st.success(), "{}", std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default());
    let summary = read_json(&out.join("summary.json")).unwrap();
    let rc = edge_decisions(&out, &summary);
    let tr = Trajectory::read(&out.join("trajectory.csv")).unwrap();
    let lost: Vec<f64> = summary["sensing_lost"].as_array().unwrap().iter().map(|c| c["t"].as_f64().unwrap()).collect();
    let switches: Vec<f64> =
        rc.as_array().unwrap().iter().map(|r| r["switch_at_tick"].as_f64().unwrap() / 100.0).collect();
    let peak = (0..tr.t.len()).map(|r| members_error(&tr, r, &[])).fold(0.0, f64::max);
    let end = members_error(&tr, tr.t.len() - 1, &[]);
    eprintln!(
        "realtime occlusion: edges lost at t = {lost:?} s, designs from t = {switches:?} s; peak error {peak:.3e}, at the end {end:.3e}; missed {}",
        summary["missed_deadlines"]
    );
    assert!(end < 1e-2, "the team did not re-form after the obstacle: error at the end {end:e}");
}

/// The paper's example with a 2 cm square obstacle (occlusion on) where the 8–9 line of sight
/// passes at t = 12 s in the reference, in `dir`.
fn occluded_paper(dir: &KeptDir) -> std::path::PathBuf {
    let plain = dir.path().join("plain");
    let paper = paper_example();
    formation(&["simulate", paper.to_str().unwrap(), "--duration", "12", "--out", plain.to_str().unwrap()]).unwrap();
    let tr = Trajectory::read(&plain.join("trajectory.csv")).unwrap();
    let last = &tr.rows[tr.rows.len() - 1];
    let (p8, p9) = (last[tr.index(8).unwrap()], last[tr.index(9).unwrap()]);
    let (xm, ym, h) = ((p8[0] + p9[0]) / 2.0, (p8[1] + p9[1]) / 2.0, 0.01);
    let mut text = std::fs::read_to_string(&paper).unwrap();
    text += &format!(
        "  sensing: {{ occlusion: true }}\n  obstacles:\n    - {{ name: blocker, vertices: [[{}, {}], [{}, {}], [{}, {}], [{}, {}]] }}\n",
        xm - h, ym - h, xm + h, ym - h, xm + h, ym + h, xm - h, ym + h
    );
    let file = dir.path().join("occluded.yaml");
    std::fs::write(&file, text).unwrap();
    file
}

/// The edge decisions of the run in `out`: 8–9 lost first, no agent lost, 9 members each time,
/// 8–9 designed around by the last. Returns summary.json `reconfigurations`.
fn edge_decisions(out: &std::path::Path, summary: &serde_json::Value) -> serde_json::Value {
    let planner = std::fs::read_to_string(out.join("logs/planner.log")).unwrap_or_default();
    let lost = summary["sensing_lost"].clone();
    eprintln!("occlusion: the world lost {lost}");
    assert_eq!(lost[0]["edge"], serde_json::json!([8, 9]), "{lost}");
    let rc = summary["reconfigurations"].clone();
    eprintln!("occlusion: reconfigurations {rc}\nplanner: {:#?}", epoch_lines(&planner));
    // every decision avoids edges the world lost (against_reference refuses any other) and keeps
    // every agent; which lost edge is designed around first depends on when the reports ripen
    for r in rc.as_array().unwrap() {
        assert_eq!(r["lost"], serde_json::json!([]), "no agent lost: {rc}");
        assert_eq!(r["members"].as_array().map(Vec::len), Some(9), "{rc}");
    }
    let last = &rc[rc.as_array().unwrap().len() - 1];
    assert!(last["lost_edges"].as_array().unwrap().contains(&serde_json::json!([8, 9])), "8-9 designed around: {rc}");
    rc
}

#[test]
fn lockstep_a_generated_21_agent_team_loses_three_followers_one_after_another() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let dir = KeptDir::new("formation-reconfig-g21-");
    let file = dir.path().join("g21.yaml");
    formation(&["generate", "21", "--seed", "1", "--out", file.to_str().unwrap()]).unwrap();
    // 9 (sensed by 11 and 20), 16 (sensed by nobody), 4 (sensed by 8, 10 and 12)
    let (_run, rc, worst) = lockstep_losses(45, &file, 25, &[(5, 9), (10, 16), (15, 4)]);
    assert_eq!(rc[2]["lost"], serde_json::json!([4, 9, 16]));
    assert!(worst < 1e-9, "the processes depart from the reference across three switches by {worst:.3e}");
}

#[test]
fn realtime_the_team_re_forms_and_a_lost_leader_stops_it_with_the_reason() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let dir = KeptDir::new("formation-reconfig-rt-");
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
        "realtime: follower 5 killed at t = 15 s; the new design announced {:.2} s (wall) later",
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
        "realtime: leader 1 killed at t = 20 s; the stop announced {:.2} s (wall) later",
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
    assert!(st.success(), "{console}");
    assert!(!log.contains("panicked") && !console.contains("panicked"), "{console}");
    // the switch, as the world recorded it, and the members back in formation before 20 s
    let summary = read_json(&out.join("summary.json")).unwrap();
    let rc = &summary["reconfigurations"][0];
    let switch_t = rc["switch_at_tick"].as_f64().unwrap() / 100.0;
    let tr = Trajectory::read(&out.join("trajectory.csv")).unwrap();
    let peak = (0..tr.t.len())
        .filter(|&r| tr.t[r] >= 15.0 && tr.t[r] < 20.0)
        .map(|r| members_error(&tr, r, &[5]))
        .fold(0.0, f64::max);
    let settled = (0..tr.t.len())
        .filter(|&r| tr.t[r] >= switch_t && tr.t[r] < 20.0)
        .find(|&r| (r..tr.t.len()).take_while(|&q| tr.t[q] < 20.0).all(|q| members_error(&tr, q, &[5]) < 1e-2))
        .map(|r| tr.t[r]);
    eprintln!(
        "realtime: 5 lost from tick {}, the survivors' design from t = {switch_t:.2} s; members' peak error {peak:.3e}; below 1e-2 from t = {settled:?} s",
        rc["lost_at_tick"]
    );
    assert!(settled.is_some(), "the members did not re-form before 20 s (peak {peak:e})");
}
