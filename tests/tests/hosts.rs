//! The paper's example spread over 11 "hosts": every process in its own network namespace behind
//! one Linux bridge (`run_example.sh --hosts`, launch_scripts/hosts.sh). DDS finds every peer by
//! plain multicast over the bridge; the lockstep run equals the centralized reference as on one
//! host. Run one at a time (`--test-threads=1`).

use std::collections::BTreeSet;
use std::time::{Duration, Instant};

use formation_tests::faults::{nodes_of_run, Trajectory};
use formation_tests::*;

fn tmp() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("formation-hosts-").tempdir().expect("temp dir")
}

/// 11 hosts, lockstep 100 Hz, full 45 s: every process in its own network namespace (read from
/// /proc while it runs), and the trajectory from 20 s on equal to `formation simulate` (same seed) to 1e-7
/// (headings modulo 2π), the max error over 40–45 s to rounding.
#[test]
fn paper_example_on_11_hosts_equals_the_reference() {
    let dir = tmp();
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
    let out = dir.path().join("hosts");
    let started = Instant::now();
    let mut run = spawn_example(&out, 21, &["--hosts", "--mode", "lockstep", "--rate", "100", "--seed", "7"]).unwrap();
    // while it runs: 11 node processes, 11 distinct network namespaces, none of them ours
    let mine = std::fs::read_link("/proc/self/ns/net").unwrap();
    let mut nets = BTreeSet::new();
    let end = Instant::now() + Duration::from_secs(60);
    let mut nodes = Default::default();
    while Instant::now() < end {
        nodes = nodes_of_run(run.pid());
        if nodes.len() == 11 {
            break;
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    assert_eq!(nodes.len(), 11, "node processes: {:?}", nodes.keys().collect::<Vec<_>>());
    for (name, p) in &nodes {
        let ns = std::fs::read_link(format!("/proc/{}/ns/net", p.pid)).unwrap();
        assert_ne!(ns, mine, "{name} runs in the test's own network namespace");
        nets.insert(ns);
    }
    assert_eq!(nets.len(), 11, "11 processes on 11 hosts: {nets:?}");
    let st = run
        .wait_until(Instant::now() + Duration::from_secs(600), "run_example.sh --hosts")
        .unwrap_or_else(|e| panic!("{e}\n{}", logs_tail(&out, 15)));
    assert!(st.success(), "{}", std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default());
    let wall = started.elapsed().as_secs_f64();
    let got = read_json(&out.join("summary.json")).unwrap();
    let want = read_json(&reference.join("summary.json")).unwrap();
    let (g, w) = (num(&got, &["max_error_window"]).unwrap(), num(&want, &["max_error_window"]).unwrap());
    assert_eq!(num(&got, &["step_timeouts"]).unwrap(), 0.0, "{got}");
    let a = Trajectory::read(&out.join("trajectory.csv")).unwrap();
    let b = Trajectory::read(&reference.join("trajectory.csv")).unwrap();
    assert_eq!(a.t.len(), b.t.len(), "same number of samples");
    // from 20 s on: in the first seconds a follower whose heading starts near π from its target
    // may turn the other way round than the reference (the nodes' sensors wrap relative yaw, the
    // reference does not); both then converge to the same trajectory
    let mut worst: f64 = 0.0;
    for r in 0..a.t.len() {
        assert!((a.t[r] - b.t[r]).abs() < 1e-9);
        if a.t[r] < 20.0 {
            continue;
        }
        for k in 0..a.ids.len() {
            for c in 0..6 {
                let mut d = a.rows[r][k][c] - b.rows[r][k][c];
                if c == 2 || c == 5 {
                    // headings: the same modulo 2π (the reference does not wrap yaw)
                    let tau = std::f64::consts::TAU;
                    d -= tau * (d / tau).round();
                }
                worst = worst.max(d.abs());
            }
        }
    }
    eprintln!("11 hosts, lockstep: max_error_window {g:.6e} (reference {w:.6e}), max |trajectory - reference| over 20-45 s {worst:.3e}, wall {wall:.1} s; latency {}", got["latency_ms"]);
    assert!(worst < 1e-7, "trajectory departs from the reference by {worst:.3e}");
    assert!((g - w).abs() <= 1e-9 * w.max(1e-12) + 1e-12, "max_error_window {g} vs reference {w}");
}

/// 11 hosts in realtime (wall-paced, 100 Hz, 20 s, predictive timing): converges; the error and
/// the sense → act latency across the bridge are reported (with `tc netem` delay when the kernel
/// has it; a kernel without CONFIG_NET_SCH_NETEM runs the bridge without added delay).
/// Measured (debug build, 2 cores, nothing else running): error 8.7e-3 at 10 s, 1.5e-3 at 20 s,
/// 28 % missed ticks, sense → act p50 7.6 ms.
#[test]
fn paper_example_on_11_hosts_realtime() {
    let dir = tmp();
    let out = dir.path().join("hosts-rt");
    let netem =
        std::process::Command::new("bash").arg(root().join("launch_scripts/hosts.sh")).arg("check").output().unwrap();
    let netem_ok = String::from_utf8_lossy(&netem.stdout).contains("netem: ok");
    let mut args = vec!["--hosts", "--mode", "realtime", "--debug", "--rate", "100", "--seed", "7", "--duration", "20"];
    if netem_ok {
        args.extend(["--netem", "delay 5ms"]);
    } else {
        eprintln!(
            "tc netem is not available here ({}): realtime over the bridge without added delay",
            String::from_utf8_lossy(&netem.stdout).trim()
        );
    }
    let got = run_example(&out, 22, &args, Duration::from_secs(300)).unwrap();
    let e10 = num(&got, &["error_at", "10"]).unwrap();
    let end = num(&got, &["error_at", "end"]).unwrap();
    eprintln!(
        "11 hosts, realtime{}: error at 10 s {e10:.3e}, at 20 s {end:.3e}; missed {}; latency {}",
        if netem_ok { ", netem delay 5ms per link" } else { "" },
        got["missed_deadlines"],
        got["latency_ms"]
    );
    assert!(e10 < 0.1, "far from the formation at 10 s across hosts: {got}");
    assert!(end < 5e-2, "did not converge across hosts: {got}");
}
