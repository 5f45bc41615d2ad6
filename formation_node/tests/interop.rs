//! Interop with an independent DDS implementation (Cyclone DDS via Python), issue #3:
//! (a) the peer publishes a ManeuverGoal like `ros2 topic pub --once`, our node receives it;
//! (b) our node publishes a latched ManeuverState, the peer reads equal values;
//! (c) the peer finds our node in `ros_discovery_info`;
//! (d) the peer reads our `ros_info!` on /rosout.
//!
//! The test re-runs itself inside `launch_scripts/netns.sh` (private loopback-only network),
//! on domain 17 (via ROS_DOMAIN_ID). Needs `/work/main/.venv` with `cyclonedds`
//! (tools/setup_python.sh) or `FORMATION_PYTHON`; without it the test is skipped with a message
//! (set FORMATION_REQUIRE_INTEROP=1 to make that a failure).

use std::{
    io::{BufRead, BufReader},
    path::PathBuf,
    process::{Child, Stdio},
    sync::mpsc,
    time::{Duration, Instant},
};

use formation_msgs::{
    msg::{ManeuverGoal, ManeuverState},
    std_msgs::Header,
};
use formation_node::{qos, shell::ShellOptions, NodeShell};
use formation_testkit::netns;
use futures::StreamExt;

const TEST_NAME: &str = "interop_with_cyclone_dds";
const DOMAIN: &str = "17";
const PEER_TIMEOUT_S: &str = "20";
const STEP_TIMEOUT: Duration = Duration::from_secs(30);

fn workspace() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn python() -> Option<PathBuf> {
    let p =
        std::env::var_os("FORMATION_PYTHON").map(PathBuf::from).unwrap_or_else(|| workspace().join(".venv/bin/python"));
    let ok = std::process::Command::new(&p)
        .args(["-c", "import cyclonedds.domain"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    ok.then_some(p)
}

/// A child process that is killed (by PID) and reaped when dropped, on every path.
struct Peer {
    name: String,
    child: Child,
    lines: mpsc::Receiver<String>,
    transcript: Vec<String>,
}

impl Peer {
    fn spawn(py: &PathBuf, args: &[&str]) -> Peer {
        let script = workspace().join("tests/python/interop_peer.py");
        // Already inside the namespace: netns.sh just execs (same PID).
        let mut cmd = netns::command(py);
        cmd.arg(&script).args(args).args(["--timeout", PEER_TIMEOUT_S]).stdout(Stdio::piped()).stderr(Stdio::inherit());
        let mut child = cmd.spawn().unwrap_or_else(|e| panic!("cannot start {} {script:?}: {e}", py.display()));
        let out = child.stdout.take().expect("piped stdout");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(|l| l.ok()) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Peer { name: args.join(" "), child, lines: rx, transcript: vec![] }
    }

    /// Wait (polling, async-friendly) for a JSON line with `"event": event`; panic with the
    /// transcript on an error line, on exit, or on timeout.
    async fn expect(&mut self, event: &str) -> serde_yaml::Value {
        let deadline = Instant::now() + STEP_TIMEOUT;
        loop {
            match self.lines.try_recv() {
                Ok(line) => {
                    eprintln!("peer[{}]: {line}", self.name);
                    self.transcript.push(line.clone());
                    let v: serde_yaml::Value = serde_yaml::from_str(&line).unwrap_or(serde_yaml::Value::Null);
                    if v.get("error").is_some() {
                        panic!("peer '{}' reported an error: {line}\ntranscript: {:#?}", self.name, self.transcript);
                    }
                    if v.get("event").and_then(|e| e.as_str()) == Some(event) {
                        return v;
                    }
                }
                Err(mpsc::TryRecvError::Disconnected) => {
                    let st = self.child.wait().ok();
                    panic!("peer '{}' exited ({st:?}) before '{event}'\ntranscript: {:#?}", self.name, self.transcript);
                }
                Err(mpsc::TryRecvError::Empty) => {
                    if Instant::now() > deadline {
                        panic!(
                            "timeout ({STEP_TIMEOUT:?}) waiting for '{event}' from peer '{}'\ntranscript: {:#?}",
                            self.name, self.transcript
                        );
                    }
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
            }
        }
    }

    async fn expect_success(mut self) {
        let deadline = Instant::now() + STEP_TIMEOUT;
        loop {
            if let Some(st) = self.child.try_wait().expect("try_wait") {
                assert!(st.success(), "peer '{}' failed: {st}\ntranscript: {:#?}", self.name, self.transcript);
                return;
            }
            assert!(Instant::now() < deadline, "peer '{}' did not exit within {STEP_TIMEOUT:?}", self.name);
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill(); // SIGKILL to this PID
        }
        let _ = self.child.wait();
    }
}

fn f3(v: &serde_yaml::Value) -> [f64; 3] {
    let s = v.as_sequence().unwrap_or_else(|| panic!("not a list: {v:?}"));
    assert_eq!(s.len(), 3, "{v:?}");
    [s[0].as_f64().unwrap(), s[1].as_f64().unwrap(), s[2].as_f64().unwrap()]
}

#[test]
fn interop_with_cyclone_dds() {
    let Some(py) = python() else {
        let msg = "SKIPPED interop_with_cyclone_dds: no Python with cyclonedds (run tools/setup_python.sh or set FORMATION_PYTHON)";
        if std::env::var("FORMATION_REQUIRE_INTEROP").as_deref() == Ok("1") {
            panic!("{msg}");
        }
        eprintln!("{msg}");
        return;
    };

    // Re-run exactly this test inside a private network namespace, on domain 17.
    if netns::rerun_test_inside(TEST_NAME, &[("ROS_DOMAIN_ID", DOMAIN)], Duration::from_secs(180)).unwrap() {
        return;
    }

    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    rt.block_on(inside_netns(py));
}

async fn inside_netns(py: PathBuf) {
    let t_start = Instant::now();
    let opts = ShellOptions { signal_handlers: false, ..Default::default() };
    let mut shell = NodeShell::start_with(
        "interop_node",
        "/",
        ["interop", "--ros-args", "-r", "__ns:=/interop", "-p", "answer:=42"],
        opts,
    )
    .expect("start node");
    assert_eq!(shell.domain_id(), 17, "ROS_DOMAIN_ID honoured");
    assert_eq!(shell.fully_qualified_name(), "/interop/interop_node");
    eprintln!("node {} started in {:?}", shell.fully_qualified_name(), t_start.elapsed());

    // (a) peer -> us: ManeuverGoal, as `ros2 topic pub --once` would.
    let goal_sub =
        shell.subscription::<ManeuverGoal>("/formation/maneuver_goal", qos::commands()).expect("subscribe goal");
    let t_a = Instant::now();
    let mut peer = Peer::spawn(&py, &["pub-goal", "--s", "1", "2", "1", "--tau", "5", "0", "0", "--duration", "4"]);
    let goal = {
        let stream = goal_sub.async_stream();
        futures::pin_mut!(stream);
        let next = tokio::time::timeout(STEP_TIMEOUT, stream.next()).await;
        match next {
            Ok(Some(Ok((g, _info)))) => g,
            Ok(Some(Err(e))) => panic!("(a) receive error: {e:?}"),
            Ok(None) => panic!("(a) subscription stream ended"),
            Err(_) => panic!(
                "(a) no ManeuverGoal from the Cyclone peer within {STEP_TIMEOUT:?} (transcript so far: {:?})",
                peer.transcript
            ),
        }
    };
    let t_goal = t_a.elapsed();
    let matched = peer.expect("matched").await;
    let published = peer.expect("published").await;
    peer.expect_success().await;
    assert_eq!(goal.s, [1.0, 2.0, 1.0]);
    assert_eq!(goal.tau, [5.0, 0.0, 0.0]);
    assert_eq!(goal.duration, 4.0);
    assert_eq!(published.get("acked").and_then(|v| v.as_bool()), Some(true), "peer's write acknowledged");
    eprintln!(
        "(a) ok: goal {goal:?} received {t_goal:?} after spawning the peer; peer matched at {:?} s after its start",
        matched.get("t")
    );
    drop(goal_sub);

    // (b) us -> peer: latched ManeuverState, published *before* the peer exists (transient-local).
    let state_pub = shell.publisher::<ManeuverState>("/formation/maneuver", qos::latched()).expect("publisher state");
    let state = ManeuverState {
        header: Header::new(formation_msgs::builtin_interfaces::Time { sec: 12, nanosec: 345_678_901 }, "world"),
        s: [1.0, 2.0, 0.5],
        tau: [5.0, -1.25, 0.1],
        s_dot: [0.1, 0.2, 0.3],
        tau_dot: [-0.4, 0.5, 1e-9],
    };
    state_pub.publish(state.clone()).expect("publish state");
    let t_b = Instant::now();
    let mut peer = Peer::spawn(&py, &["read-state"]);
    let got = peer.expect("received").await;
    let t_state = t_b.elapsed();
    peer.expect_success().await;
    let m = got.get("msg").expect("msg");
    let h = m.get("header").unwrap();
    assert_eq!(h.get("frame_id").and_then(|v| v.as_str()), Some("world"));
    assert_eq!(h.get("stamp").unwrap().get("sec").and_then(|v| v.as_i64()), Some(12));
    assert_eq!(h.get("stamp").unwrap().get("nanosec").and_then(|v| v.as_i64()), Some(345_678_901));
    assert_eq!(f3(m.get("s").unwrap()), state.s);
    assert_eq!(f3(m.get("tau").unwrap()), state.tau);
    assert_eq!(f3(m.get("s_dot").unwrap()), state.s_dot);
    assert_eq!(f3(m.get("tau_dot").unwrap()), state.tau_dot);
    eprintln!("(b) ok: peer (late joiner) read equal ManeuverState {t_state:?} after its spawn");

    // (c) the peer finds our node in ros_discovery_info.
    let t_c = Instant::now();
    let mut peer = Peer::spawn(&py, &["discovery", "--node", "/interop/interop_node"]);
    peer.expect("found").await;
    let t_disc = t_c.elapsed();
    peer.expect_success().await;
    eprintln!("(c) ok: /interop/interop_node found in ros_discovery_info {t_disc:?} after the peer's spawn");

    // (d) rosout: log a marker repeatedly until the peer has seen it.
    let marker = "interop-rosout-marker-42";
    let t_d = Instant::now();
    let mut peer = Peer::spawn(&py, &["rosout", "--contains", marker]);
    let log = loop {
        formation_node::ros_info!(shell, "{marker} answer={}", shell.params().get_i64("answer").unwrap());
        let step = tokio::time::timeout(Duration::from_millis(300), peer.expect("log")).await;
        if let Ok(v) = step {
            break v;
        }
        assert!(t_d.elapsed() < STEP_TIMEOUT, "(d) no rosout from us at the peer");
    };
    peer.expect_success().await;
    assert_eq!(log.get("name").and_then(|v| v.as_str()), Some("interop.interop_node"));
    assert_eq!(log.get("level").and_then(|v| v.as_i64()), Some(20));
    assert!(log.get("msg").and_then(|v| v.as_str()).unwrap().contains("answer=42"));
    eprintln!("(d) ok: /rosout seen by the peer {:?} after its spawn", t_d.elapsed());

    drop(state_pub);
    let t_stop = Instant::now();
    shell.shutdown().await.expect("clean shutdown");
    eprintln!("shutdown took {:?}; total {:?}", t_stop.elapsed(), t_start.elapsed());
}
