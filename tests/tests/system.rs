//! The paper's example as separate OS processes (world, planner, 2 leaders, 7 agents), checked
//! against the centralized reference simulator. Run one at a time (`--test-threads=1`); each test
//! uses its own ROS_DOMAIN_ID.

use std::time::Duration;

use formation_tests::*;

fn tmp() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("formation-system-").tempdir().expect("temp dir")
}

/// Relative difference |a − b| / |b|.
fn rel_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The centralized reference (`formation simulate`, 100 Hz, seed 7) and a lockstep run of the
/// paper example with the same rate and seed plus `extra`: (reference summary, run summary, run dir).
fn lockstep_beside_reference(
    dir: &tempfile::TempDir,
    name: &str,
    domain: u16,
    extra: &[&str],
) -> (serde_json::Value, serde_json::Value, std::path::PathBuf) {
    let reference = dir.path().join("reference");
    formation(&[
        "simulate",
        paper_example().to_str().unwrap(),
        "--rate",
        "100",
        "--seed",
        "7",
        "--out",
        reference.to_str().unwrap(),
    ])
    .unwrap();
    let want = read_json(&reference.join("summary.json")).unwrap();
    let out = dir.path().join(name);
    let mut args = vec!["--mode", "lockstep", "--rate", "100", "--seed", "7"];
    args.extend_from_slice(extra);
    let got = run_example(&out, domain, &args, Duration::from_secs(900)).unwrap();
    (want, got, out)
}

/// Lockstep at 100 Hz for the full 45 s (natural spline, k_l = 3, k_f = 2, seed 7): the
/// distributed run reproduces the centralized sampled reference to rounding (1e-9 relative).
#[test]
fn paper_example_lockstep_matches_reference() {
    let dir = tmp();
    let (want, got, out) = lockstep_beside_reference(&dir, "lockstep", 11, &[]);
    let (w, g) = (num(&want, &["max_error_window"]).unwrap(), num(&got, &["max_error_window"]).unwrap());
    eprintln!("max_error_window over [40, 45]: distributed {g:.4e}, centralized {w:.4e}; summary {got}");
    assert!(w > 0.0 && g.is_finite());
    assert!(
        rel_diff(g, w) < 1e-9,
        "distributed max_error_window {g:.12e} differs from the reference {w:.12e} by {:.2e} relative",
        rel_diff(g, w)
    );
    // (earlier times differ: the random initial headings put some neighbours more than π apart,
    // the world's sensor wraps the relative yaw and the reference does not; the difference has
    // decayed long before 40 s — `any_start_order_and_a_late_node` starts without wrapping and
    // compares every time)
    let (a, b) = (num(&got, &["error_at", "end"]).unwrap(), num(&want, &["error_at", "end"]).unwrap());
    assert!(rel_diff(a, b) < 1e-9, "error at the end: distributed {a:.12e}, reference {b:.12e}");
    assert_eq!(num(&got, &["step_timeouts"]).unwrap(), 0.0, "lockstep timeouts: {got}");
    // the sweep's critical path of the design as launched: the hand count of docs/BENCHMARKS.md
    assert_eq!(num(&got, &["sweep_critical_path", "hops"]).unwrap(), 10.0, "{got}");
    for png in ["paths.png", "errors.png"] {
        assert!(out.join(png).exists(), "{png} was not written");
    }
    // 11 processes: one log per process
    let logs = std::fs::read_dir(out.join("logs"))
        .unwrap()
        .filter(|e| {
            e.as_ref().unwrap().path().extension().is_some_and(|x| x == "log")
                && !e.as_ref().unwrap().file_name().to_string_lossy().starts_with("plot")
        })
        .count();
    assert!(logs >= 11, "expected >= 11 process logs, found {logs}");
}

/// Realtime mode at 100 Hz (wall-paced at real time, pipelined timing (the default), the debug build the
/// tests use): converges, and the summary reports missed deadlines and the sense → act latency.
#[test]
fn paper_example_realtime_converges_and_reports_latency() {
    let dir = tmp();
    let out = dir.path().join("realtime");
    let got = run_example(
        &out,
        12,
        &["--mode", "realtime", "--debug", "--rate", "100", "--real-time-factor", "1", "--seed", "7"],
        Duration::from_secs(600),
    )
    .unwrap();
    eprintln!("realtime summary: {got}");
    let end = num(&got, &["error_at", "end"]).unwrap();
    let e20 = num(&got, &["error_at", "20"]).unwrap();
    assert!(e20 < 0.1 && end < 0.1, "realtime run did not converge: error at 20 s {e20:.3e}, at the end {end:.3e}");
    num(&got, &["missed_deadlines"]).unwrap();
    assert_eq!(got["timing"], "pipelined", "realtime defaults to pipelined timing: {got}");
    let p50 = num(&got, &["latency_ms", "p50"]).unwrap();
    let p99 = num(&got, &["latency_ms", "p99"]).unwrap();
    assert!(p50 > 0.0 && p99 >= p50, "latency p50 {p50} p99 {p99}");
}

/// Lockstep with pipelined timing (every command two ticks ahead, the planner publishing two
/// ticks ahead, t_1 and t_2 at its first tick): the same max error over 40–45 s as the centralized
/// reference to 1e-9 relative, no step timeout, and no leader ever extrapolated a maneuver sample
/// (each tick had its own).
#[test]
fn paper_example_lockstep_pipelined_matches_reference() {
    lockstep_ahead_matches_reference("pipelined", 17);
}

/// The same three ticks ahead (issue 21: a deeper pipeline for a longer sweep), the planner
/// publishing three ticks ahead: still the reference to 1e-9.
#[test]
fn paper_example_lockstep_pipelined_3_matches_reference() {
    lockstep_ahead_matches_reference("pipelined_3", 24);
}

fn lockstep_ahead_matches_reference(timing: &str, domain: u16) {
    let dir = tmp();
    let (want, got, out) = lockstep_beside_reference(&dir, timing, domain, &["--timing", timing]);
    assert_eq!(got["timing"], timing, "{got}");
    let (w, g) = (num(&want, &["max_error_window"]).unwrap(), num(&got, &["max_error_window"]).unwrap());
    eprintln!("pipelined lockstep: max_error_window distributed {g:.12e}, centralized {w:.12e}");
    assert!(
        rel_diff(g, w) < 1e-9,
        "pipelined max_error_window {g:.12e} differs from the reference {w:.12e} by {:.2e} relative",
        rel_diff(g, w)
    );
    assert_eq!(num(&got, &["step_timeouts"]).unwrap(), 0.0, "lockstep timeouts: {got}");
    for l in [1, 2] {
        let log = std::fs::read_to_string(out.join(format!("logs/leader_{l}.log"))).unwrap();
        assert!(!log.contains("no maneuver sample"), "leader {l} extrapolated a maneuver sample:\n{log}");
    }
}

/// Reactive timing in realtime starts on time: the world's pacing begins after its startup
/// settle (a regression: the 2 s of ticks "missed" while settling were fired at once, every agent
/// started 2 s behind, 891 and 900 agent-ticks missed in the first two seconds, and once the
/// transient left agents 8 and 9 at ±2π/3 of yaw for good). Each second of the run may miss a
/// few ticks on a loaded machine, never most of them; and the run converges.
#[test]
fn reactive_realtime_starts_on_time() {
    let dir = tmp();
    let out = dir.path().join("reactive");
    let got = run_example(
        &out,
        10,
        &["--mode", "realtime", "--debug", "--timing", "reactive", "--seed", "7", "--duration", "12"],
        Duration::from_secs(600),
    )
    .unwrap();
    eprintln!("reactive realtime summary: {got}");
    assert_eq!(got["timing"], "reactive", "{got}");
    let per_second: Vec<f64> =
        got["missed_per_second"].as_array().map(|v| v.iter().filter_map(|x| x.as_f64()).collect()).unwrap_or_default();
    let ticks_per_second = 9.0 * 100.0;
    if let Some(first) = per_second.first() {
        assert!(*first < 0.5 * ticks_per_second, "most of the first second's agent-ticks missed ({first} of {ticks_per_second}): the run started behind: {per_second:?}");
    }
    let end = num(&got, &["error_at", "end"]).unwrap();
    let e5 = num(&got, &["error_at", "5"]).unwrap();
    assert!(
        end < 0.1 && e5 < 0.5,
        "reactive realtime run did not converge: error at 5 s {e5:.3e}, at the end {end:.3e}"
    );
}

/// The gain law (uk) with stationary leaders converges from a random start.
#[test]
fn gain_law_with_stationary_leaders_converges() {
    let dir = tmp();
    let out = dir.path().join("gain");
    let scenario = root().join("config/stationary_scenario.yaml");
    let got = run_example(
        &out,
        13,
        &["--mode", "lockstep", "--law", "gain", "--scenario", scenario.to_str().unwrap()],
        Duration::from_secs(600),
    )
    .unwrap();
    eprintln!("gain-law summary: {got}");
    let e5 = num(&got, &["error_at", "5"]).unwrap();
    let end = num(&got, &["error_at", "end"]).unwrap();
    assert!(end < 1e-3, "gain law did not converge: error at the end {end:.3e}");
    assert_eq!(got["law"], "gain", "the run must use the gain law: {got}");
    let log = std::fs::read_to_string(out.join("logs/agent_4.log")).unwrap();
    assert!(log.contains("law gain"), "agent 4 does not run the gain law: {log}");
    assert!(end < e5, "error did not decrease: {e5:.3e} at 5 s, {end:.3e} at the end");
}

/// The paper's maneuver table, started 2 m and 0.2–0.5 rad off the targets g*(0) with no two
/// neighbours' headings π apart (so the sensor's yaw wrap never acts and the centralized
/// reference, which does not wrap, sees the same relative yaws).
const NEAR_START_SCENARIO: &str = "scenario:
  interpolation: natural_cubic
  table:
    - [0,  5,   -47, 2.5, 4,  1,  0]
    - [5,  0,   -30, 2.5, 0,  0,  0]
    - [10, 0,   -15, 2.5, 0,  0,  0]
    - [15, 0,   -10, 2.5, 0,  -1, 0]
    - [20, 0,   0,   4.5, 0,  -1, 0]
    - [25, 0,   5,   4.5, 0,  0,  \"pi/4\"]
    - [30, 0,   15,  4.5, 10, 0,  \"pi/4\"]
    - [35, 4.5, 35,  4.5, 10, 1,  \"-pi/4\"]
    - [45, 2,   50,  2,   -5, 1,  \"-pi/4\"]
  duration: 45
  initial:
    explicit:
      1: [-65, -3, 0.8]
      2: [-39, 15, -1.1]
      3: [-45, 5, 0.2]
      4: [-44, 3, -0.2]
      5: [-50, 2, 0.4]
      6: [-59, -2, 0.2]
      7: [-60, -8, 1.2]
      8: [-34, 11, -0.8]
      9: [-25, 10, -0.2]
";

/// Nodes started in reverse order (agents first, world last), and one agent 5 s late, with
/// predictive timing (every command computed one tick ahead and applied at its stamp): the run
/// completes and, noise-free, reproduces the centralized sampled reference to rounding.
#[test]
fn any_start_order_and_a_late_node() {
    let dir = tmp();
    let scenario = dir.path().join("near_start.yaml");
    std::fs::write(&scenario, NEAR_START_SCENARIO).unwrap();
    let sc = scenario.to_str().unwrap();
    let reference = dir.path().join("reference");
    formation(&[
        "simulate",
        paper_example().to_str().unwrap(),
        "--scenario",
        sc,
        "--rate",
        "100",
        "--duration",
        "12",
        "--no-plots",
        "--out",
        reference.to_str().unwrap(),
    ])
    .unwrap();
    let want = read_json(&reference.join("summary.json")).unwrap();
    let out = dir.path().join("order");
    let got = run_example(
        &out,
        14,
        &[
            "--mode",
            "lockstep",
            "--timing",
            "predictive",
            "--scenario",
            sc,
            "--duration",
            "12",
            "--reverse-order",
            "--late",
            "5:5",
        ],
        Duration::from_secs(600),
    )
    .unwrap();
    eprintln!("late-start summary: {got}");
    assert_eq!(got["timing"], "predictive");
    for key in ["5", "10", "end"] {
        let (a, b) = (num(&got, &["error_at", key]).unwrap(), num(&want, &["error_at", key]).unwrap());
        assert!(rel_diff(a, b) < 1e-9, "predictive, error at {key}: distributed {a:.12e}, reference {b:.12e}");
    }
    assert_eq!(num(&got, &["step_timeouts"]).unwrap(), 0.0);
    let log = std::fs::read_to_string(out.join("logs/agent_5.log")).unwrap();
    assert!(log.contains("follower 5"), "agent 5 log: {log}");
}

/// Each follower process subscribes to its two neighbours' topics and to nothing else about other
/// agents — read from outside the processes: ros_discovery_info (which reader belongs to which
/// node) joined with the DDS built-in subscription topic (which topic each reader is on), by a
/// Python Cyclone DDS peer.
#[test]
fn followers_subscribe_only_to_their_neighbours() {
    assert_eq!(
        std::env::var("FORMATION_NETNS").as_deref(),
        Ok("1"),
        "run this test inside the private network namespace: launch_scripts/netns.sh cargo test -p formation_tests"
    );
    let python = root().join(".venv/bin/python");
    assert!(python.exists(), "no Python venv: run `bash tools/setup_python.sh`");
    let dir = tmp();
    let out = dir.path().join("graph");
    let domain = 15u16;
    let mut run =
        spawn_example(&out, domain, &["--mode", "realtime", "--debug", "--duration", "60", "--seed", "7"]).unwrap();
    let probe = std::process::Command::new(&python)
        .arg(root().join("tests/python/graph_probe.py"))
        .args(["--seconds", "60", "--expect-nodes", "11"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    run.stop();
    assert!(probe.status.success(), "graph_probe failed: {}", String::from_utf8_lossy(&probe.stderr));
    let graph: serde_json::Value = serde_json::from_slice(&probe.stdout).unwrap();
    let nodes = graph["nodes"].as_object().unwrap();
    let file = std::fs::read_to_string(paper_example()).unwrap();
    // the sensing graph, from the formation file: "  k: [i, j]"
    let mut sensing = Vec::new();
    let mut in_sensing = false;
    for line in file.lines() {
        let t = line.trim();
        if t.starts_with("sensing:") {
            in_sensing = true;
            continue;
        }
        if in_sensing {
            if let Some((k, rest)) = t.split_once(": [") {
                if let Ok(k) = k.parse::<u32>() {
                    let ij: Vec<u32> =
                        rest.trim_end_matches(']').split(',').map(|x| x.trim().parse().unwrap()).collect();
                    sensing.push((k, ij));
                    continue;
                }
            }
            if !t.starts_with('#') && !t.is_empty() {
                in_sensing = false;
            }
        }
    }
    assert_eq!(sensing.len(), 7, "parsed sensing graph {sensing:?}");
    assert!(nodes.len() >= 11, "expected 11 nodes, the probe saw {:?}", nodes.keys().collect::<Vec<_>>());
    for (k, ij) in &sensing {
        let fqn = format!("/agent_{k}/agent_node");
        let node =
            nodes.get(&fqn).unwrap_or_else(|| panic!("{fqn} not in the graph: {:?}", nodes.keys().collect::<Vec<_>>()));
        let subs: Vec<String> =
            node["subscriptions"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
        // its measurements, and only sweep topics of its two neighbours, at least one of each
        // (which kinds: agent_node::FollowerStep::sweep_inputs)
        let allowed: Vec<String> = ij
            .iter()
            .flat_map(|i| [format!("/agent_{i}/sweep/beta"), format!("/agent_{i}/sweep/velocity")])
            .chain([format!("/agent_{k}/relative")])
            .collect();
        // what is about agents at all (its own parameter services and /clock are not)
        let about_agents: Vec<String> =
            subs.iter().filter(|s| s.starts_with("/agent_") && !s.starts_with(&format!("{fqn}/"))).cloned().collect();
        assert!(about_agents.iter().all(|s| allowed.contains(s)), "{fqn} subscribes to {subs:?}, allowed {allowed:?}");
        assert!(about_agents.contains(&format!("/agent_{k}/relative")), "{fqn} subscribes to {subs:?}");
        for i in ij {
            assert!(
                about_agents.iter().any(|s| s.starts_with(&format!("/agent_{i}/sweep/"))),
                "{fqn} subscribes to no sweep topic of agent {i}: {subs:?}"
            );
        }
        let others: Vec<&String> = subs
            .iter()
            .filter(|s| !s.starts_with("/agent_") && s.as_str() != "/clock" && s.as_str() != "/parameter_events")
            .collect();
        assert!(others.is_empty(), "{fqn} also subscribes to {others:?}");
    }
    assert!(graph["unresolved"].as_array().unwrap().is_empty(), "unresolved endpoints: {}", graph["unresolved"]);
}

/// Malformed traffic from a foreign peer (NaN sweep values, wrong senders, unknown kinds, NaN and
/// future-stamped commands, bad goals): every node rejects it, says why, and keeps going.
#[test]
fn nodes_reject_garbage_and_keep_going() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let python = root().join(".venv/bin/python");
    assert!(python.exists(), "no Python venv: run `bash tools/setup_python.sh`");
    let dir = tmp();
    let out = dir.path().join("garbage");
    let domain = 16u16;
    // predictive timing here (realtime's default is pipelined): both ahead timings run realtime
    let mut run = spawn_example(
        &out,
        domain,
        &["--mode", "realtime", "--debug", "--timing", "predictive", "--duration", "20", "--seed", "7"],
    )
    .unwrap();
    std::thread::sleep(Duration::from_secs(6));
    let peer = std::process::Command::new(&python)
        .arg(root().join("tests/python/garbage_peer.py"))
        .args(["--seconds", "4"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    assert!(peer.status.success(), "garbage_peer failed: {}", String::from_utf8_lossy(&peer.stderr));
    let st = run.wait_until(std::time::Instant::now() + Duration::from_secs(120), "run_example.sh").unwrap();
    assert!(
        st.success(),
        "the run failed after garbage: {}",
        std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default()
    );
    let got = read_json(&out.join("summary.json")).unwrap();
    eprintln!("after garbage: {got}");
    assert!(num(&got, &["rejected_messages"]).unwrap() > 0.0, "the world rejected nothing: {got}");
    let end = num(&got, &["error_at", "end"]).unwrap();
    assert!(end < 0.1, "did not keep converging: error at the end {end:.3e}");
    let log = |name: &str| std::fs::read_to_string(out.join(format!("logs/{name}.log"))).unwrap();
    let a4 = log("agent_4");
    assert!(
        a4.contains("non-finite") && a4.contains("does not sense"),
        "agent 4 did not say why it ignored input:\n{a4}"
    );
    assert!(log("planner").contains("rejected"), "planner did not reject the bad goals");
    assert!(log("world").contains("rejected"), "world did not reject the bad commands");
    for name in ["world", "planner", "agent_4", "agent_5"] {
        assert!(!log(name).contains("panicked"), "{name} panicked");
    }
}
