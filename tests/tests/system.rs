//! The paper's example as separate OS processes (world, planner, 2 leaders, 7 agents), checked
//! against the centralized reference simulator. Run one at a time (`--test-threads=1`); each test
//! uses its own ROS_DOMAIN_ID.

use std::time::Duration;

use formation_tests::*;

fn tmp() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("formation-system-").tempdir().expect("temp dir")
}

/// Lockstep at 100 Hz for the full 45 s (natural spline, k_l = 3, k_f = 2, seed 7): the
/// distributed run matches the centralized sampled reference.
#[test]
fn paper_example_lockstep_matches_reference() {
    let dir = tmp();
    let reference = dir.path().join("reference");
    formation(&["simulate", paper_example().to_str().unwrap(), "--rate", "100", "--seed", "7", "--out", reference.to_str().unwrap()]).unwrap();
    let want = read_json(&reference.join("summary.json")).unwrap();
    let out = dir.path().join("lockstep");
    let got = run_example(&out, 11, &["--mode", "lockstep", "--rate", "100", "--seed", "7"], Duration::from_secs(900)).unwrap();
    let (w, g) = (num(&want, &["max_error_window"]).unwrap(), num(&got, &["max_error_window"]).unwrap());
    eprintln!("max_error_window over [40, 45]: distributed {g:.4e}, centralized {w:.4e}; summary {got}");
    assert!(w > 0.0 && g.is_finite());
    assert!(g <= 1.5 * w, "distributed max_error_window {g:.4e} exceeds 1.5 x reference {w:.4e}");
    let e10 = num(&got, &["error_at", "10"]).unwrap();
    assert!(e10 < 1e-2, "error at t = 10 s is {e10:.3e}");
    assert_eq!(num(&got, &["step_timeouts"]).unwrap(), 0.0, "lockstep timeouts: {got}");
    for png in ["paths.png", "errors.png"] {
        assert!(out.join(png).exists(), "{png} was not written");
    }
    // 11 processes: one log per process
    let logs = std::fs::read_dir(out.join("logs")).unwrap().filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "log") && !e.as_ref().unwrap().file_name().to_string_lossy().starts_with("plot")).count();
    assert!(logs >= 11, "expected >= 11 process logs, found {logs}");
}

/// Realtime mode at 100 Hz (wall-paced, real-time factor 2): converges, and the summary reports
/// missed deadlines and the sense → act latency.
#[test]
fn paper_example_realtime_converges_and_reports_latency() {
    let dir = tmp();
    let out = dir.path().join("realtime");
    let got = run_example(&out, 12, &["--mode", "realtime", "--rate", "100", "--real-time-factor", "2", "--seed", "7"], Duration::from_secs(600)).unwrap();
    eprintln!("realtime summary: {got}");
    let end = num(&got, &["error_at", "end"]).unwrap();
    let e20 = num(&got, &["error_at", "20"]).unwrap();
    assert!(e20 < 0.1 && end < 0.1, "realtime run did not converge: error at 20 s {e20:.3e}, at the end {end:.3e}");
    num(&got, &["missed_deadlines"]).unwrap();
    let p50 = num(&got, &["latency_ms", "p50"]).unwrap();
    let p99 = num(&got, &["latency_ms", "p99"]).unwrap();
    assert!(p50 > 0.0 && p99 >= p50, "latency p50 {p50} p99 {p99}");
}

/// The gain law (uk) with stationary leaders converges from a random start.
#[test]
fn gain_law_with_stationary_leaders_converges() {
    let dir = tmp();
    let out = dir.path().join("gain");
    let scenario = root().join("config/stationary_scenario.yaml");
    let got = run_example(&out, 13, &["--mode", "lockstep", "--law", "gain", "--scenario", scenario.to_str().unwrap()], Duration::from_secs(600)).unwrap();
    eprintln!("gain-law summary: {got}");
    let e5 = num(&got, &["error_at", "5"]).unwrap();
    let end = num(&got, &["error_at", "end"]).unwrap();
    assert!(end < 1e-3, "gain law did not converge: error at the end {end:.3e}");
    assert!(end < e5, "error did not decrease: {e5:.3e} at 5 s, {end:.3e} at the end");
}

/// Nodes started in reverse order (agents first, world last), and one agent 5 s late: the run
/// still completes and converges.
#[test]
fn any_start_order_and_a_late_node() {
    let dir = tmp();
    let out = dir.path().join("order");
    let got = run_example(&out, 14, &["--mode", "lockstep", "--duration", "12", "--seed", "7", "--reverse-order", "--late", "5:5"], Duration::from_secs(600)).unwrap();
    eprintln!("late-start summary: {got}");
    let e10 = num(&got, &["error_at", "10"]).unwrap();
    assert!(e10 < 1e-2, "error at 10 s is {e10:.3e}");
    assert_eq!(num(&got, &["step_timeouts"]).unwrap(), 0.0);
    let log = std::fs::read_to_string(out.join("logs/agent_5.log")).unwrap();
    assert!(log.contains("follower 5"), "agent 5 log: {log}");
}
