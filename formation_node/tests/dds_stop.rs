//! A node whose DDS stopped ends, saying why (`formation_node::dds_watch`): an idle node's
//! rustdds threads sit in `poll`, and `kill -STOP` / `kill -CONT` make that poll fail with EINTR,
//! which ends them (rustdds 0.15.1; docs/upstream/rustdds-poll-eintr.md). The node (`pingpong
//! pong`) must then exit non-zero with the watch's message, and must not before the stop.
//! Run inside launch_scripts/netns.sh (DDS).

use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn signal(pid: u32, s: &str) {
    let st = Command::new("kill").arg(format!("-{s}")).arg(pid.to_string()).status().unwrap();
    assert!(st.success(), "kill -{s} {pid}");
}

#[test]
fn a_stopped_and_continued_node_whose_dds_ended_exits_saying_so() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let mut node = Command::new(env!("CARGO_BIN_EXE_pingpong"))
        .arg("pong")
        .env("ROS_DOMAIN_ID", "73")
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // the control: an idle node left alone runs on (no false alarm from the watch)
    std::thread::sleep(Duration::from_secs(3));
    assert!(node.try_wait().unwrap().is_none(), "pingpong pong exited before any stop");
    signal(node.id(), "STOP");
    std::thread::sleep(Duration::from_millis(300));
    signal(node.id(), "CONT");
    let end = Instant::now() + Duration::from_secs(10);
    let status = loop {
        if let Some(st) = node.try_wait().unwrap() {
            break st;
        }
        if Instant::now() > end {
            let _ = node.kill();
            let _ = node.wait();
            panic!("pingpong pong still runs 10 s after SIGSTOP / SIGCONT");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut err = String::new();
    node.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    eprintln!(
        "exit {status}; its errors:\n{}",
        err.lines().filter(|l| l.contains("ERROR") || l.starts_with("Error")).collect::<Vec<_>>().join("\n")
    );
    assert!(!status.success(), "exit {status}:\n{err}");
    assert!(err.contains("ended: this node can no longer send or receive"), "{err}");
    assert!(err.lines().any(|l| l.starts_with("Error: the DDS ")), "main's error is the watch's: {err}");
}
