//! Garbage on every subscribed topic (tests/python/garbage_peer.py, from a foreign Cyclone DDS
//! participant): u64::MAX steps, a wrong sender on the right topic, NaN and inf, future stamps,
//! the wrong design fingerprint, stray `/clock` times — every node rejects and counts it, none
//! exits, the run converges.
//! Inside launch_scripts/netns.sh, with the Python venv (tools/setup_python.sh).

use std::time::{Duration, Instant};

use formation_tests::*;

#[test]
fn garbage_on_every_topic_is_rejected_and_counted() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let python = root().join(".venv/bin/python");
    assert!(python.exists(), "no Python venv: run `bash tools/setup_python.sh`");
    let dir = tempfile::Builder::new().prefix("formation-garbage-").tempdir().unwrap();
    let out = dir.path().join("run");
    let mut run =
        spawn_example(&out, 42, &["--mode", "realtime", "--debug", "--duration", "20", "--seed", "7"]).unwrap();
    formation_tests::faults::wait_for_line(&out.join("logs/world.log"), "t =   5.0 s", Duration::from_secs(120))
        .unwrap();
    let peer = std::process::Command::new(&python)
        .arg(root().join("tests/python/garbage_peer.py"))
        .args(["--seconds", "4"])
        .env("ROS_DOMAIN_ID", "42")
        .output()
        .unwrap();
    assert!(peer.status.success(), "garbage_peer failed: {}", String::from_utf8_lossy(&peer.stderr));
    eprintln!("garbage sent: {}", String::from_utf8_lossy(&peer.stdout).trim());
    let st = run.wait_until(Instant::now() + Duration::from_secs(120), "run_example.sh").unwrap();
    let console = std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default();
    assert!(st.success(), "the run failed after garbage: {console}");
    assert!(!console.contains("exited early"), "a node exited: {console}");
    let got = read_json(&out.join("summary.json")).unwrap();
    let log = |name: &str| std::fs::read_to_string(out.join(format!("logs/{name}.log"))).unwrap_or_default();
    for name in [
        "world", "planner", "leader_1", "leader_2", "agent_3", "agent_4", "agent_5", "agent_6", "agent_7", "agent_8",
        "agent_9",
    ] {
        assert!(!log(name).contains("panicked"), "{name} panicked:\n{}", log(name));
    }
    // rejected with reasons (the log is rate-limited: the first 10 reasons, then every 100th)
    // and counted (each node's final line: "inbox dropped D, rejected N")
    let rejected_of = |text: &str| -> u64 {
        text.lines()
            .filter(|l| l.contains("stopping;"))
            .filter_map(|l| {
                l.split("rejected ").nth(1).and_then(|r| r.split(',').next()).and_then(|n| n.trim().parse().ok())
            })
            .next_back()
            .unwrap_or(0)
    };
    let a4 = log("agent_4");
    let l1 = log("leader_1");
    for (who, text, why) in [
        ("agent_4", &a4, "does not sense"),
        ("agent_4", &a4, "non-finite"),
        ("agent_4", &a4, "observer_id = 6"),
        ("agent_4", &a4, "3 states in one message"),
        ("leader_1", &l1, "/agent_1/gps"),
        ("agent_4", &a4, "/clock jumps"),
        ("leader_1", &l1, "/clock jumps"),
        ("agent_4", &a4, "nanosec"),
        ("world", &log("world"), "rejected"),
    ] {
        assert!(
            text.contains(why),
            "{who} did not reject garbage with '{why}':\n{}",
            text.lines().filter(|l| l.contains("WARN")).take(40).collect::<Vec<_>>().join("\n")
        );
    }
    let (n4, n1) = (rejected_of(&a4), rejected_of(&l1));
    eprintln!("rejected and counted: agent 4 {n4}, leader 1 {n1}, world {}", got["rejected_messages"]);
    assert!(n4 > 0 && n1 > 0, "agent 4 rejected {n4}, leader 1 {n1}");
    assert!(num(&got, &["rejected_messages"]).unwrap() > 0.0, "{got}");
    let end = num(&got, &["error_at", "end"]).unwrap();
    eprintln!("after garbage: error at the end {end:.3e}; world rejected {}; summary {got}", got["rejected_messages"]);
    assert!(end < 0.1, "did not keep converging: error at the end {end:.3e}");
}
