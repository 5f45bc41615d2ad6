//! Issue #8 (2): the graph as an independent DDS participant sees it, and the parameter services.
//!
//! Two nodes run in this process, inside `launch_scripts/netns.sh` on domain 19: `/clock_source`
//! publishes `/clock` (`rosgraph_msgs/msg/Clock`) and `/agent_1/agent_node` runs with
//! `use_sim_time:=true`. A Cyclone DDS (Python) participant (`tests/python/graph_params_peer.py`)
//! then reads ros_discovery_info and the DDS built-in publication/subscription topics:
//! * `rt/clock` has exactly one type, `rosgraph_msgs::msg::dds_::Clock_`, one reader (the agent's)
//!   and one writer (the source's), and each belongs to the node that created it;
//! * every endpoint of our participants belongs to a node in ros_discovery_info, and every topic
//!   has one type;
//! * the six parameter services exist under the agent's name with the rcl_interfaces types.
//!
//! Then the peer calls the parameter services as `ros2 param list/get/set` would: list lists the
//! declared names, get returns the declared values, set changes them (seen by the node too), bad
//! values are rejected with a reason, set_atomically is all-or-nothing. Last, the match tracker:
//! the source's /clock publisher counts the agent's reader, and loses it when the agent stops.
//!
//! Needs Python with `cyclonedds` (`.venv` from tools/setup_python.sh, or `FORMATION_PYTHON`);
//! skipped with a message otherwise (`FORMATION_REQUIRE_INTEROP=1` makes that a failure).
//!
//! The second test does the same through real ROS 2 (rclpy on Fast DDS, `rclpy_params_peer.py`):
//! rclpy's `AsyncParameterClient` (what `ros2 param list/get/set/describe` use) and its graph API
//! (`get_topic_names_and_types`, `get_subscriptions_info_by_topic`, what `ros2 topic list -t` and
//! `ros2 topic info -v` show). Needs a venv with the ROS 2 Jazzy wheels (`FORMATION_ROS_PYTHON`,
//! else `.venv` if it has rclpy); skipped otherwise (`FORMATION_REQUIRE_ROS=1`: a failure).

use std::{
    collections::{BTreeMap, BTreeSet},
    io::{BufRead, BufReader},
    path::PathBuf,
    process::{Child, Stdio},
    sync::mpsc,
    time::{Duration, Instant},
};

use formation_msgs::{builtin_interfaces::Time, rosgraph_msgs::Clock};
use formation_node::{qos, shell::ShellOptions, NodeShell};
use formation_testkit::netns;
use ros2_client::ParameterValue;
use serde_json::{json, Value};

const TEST_NAME: &str = "clock_has_one_type_and_parameter_services_work";
const DOMAIN: &str = "19";
const STEP: Duration = Duration::from_secs(40);
const AGENT: &str = "/agent_1/agent_node";
const SOURCE: &str = "/clock_source";
const CLOCK_TYPE: &str = "rosgraph_msgs::msg::dds_::Clock_";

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
        .is_ok_and(|s| s.success());
    ok.then_some(p)
}

/// The peer process: killed (by PID) and reaped when dropped.
struct Peer {
    child: Child,
    lines: mpsc::Receiver<String>,
    transcript: Vec<String>,
}

impl Peer {
    fn spawn(py: &PathBuf, args: &[&str]) -> Peer {
        Self::spawn_script(py, "graph_params_peer.py", args, &[])
    }

    fn spawn_script(py: &PathBuf, script: &str, args: &[&str], env: &[(String, String)]) -> Peer {
        let script = workspace().join("formation_node/tests/python").join(script);
        let mut child = netns::command(py)
            .arg(&script)
            .args(args)
            .args(["--timeout", "30"])
            .envs(env.iter().cloned())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {script:?}: {e}"));
        let out = child.stdout.take().expect("piped");
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(|l| l.ok()) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        Peer { child, lines, transcript: vec![] }
    }

    /// The next JSON line with `"event": event` (panics on an "error" line, exit or timeout).
    async fn expect(&mut self, event: &str) -> Value {
        let deadline = Instant::now() + STEP;
        loop {
            match self.lines.try_recv() {
                Ok(line) => {
                    self.transcript.push(line.clone());
                    let v: Value = serde_json::from_str(&line).unwrap_or(Value::Null);
                    assert!(v.get("error").is_none(), "peer error: {line}\ntranscript: {:#?}", self.transcript);
                    if v["event"] == event {
                        return v;
                    }
                }
                Err(mpsc::TryRecvError::Disconnected) => {
                    panic!("peer exited ({:?}) before '{event}'\ntranscript: {:#?}", self.child.wait(), self.transcript)
                }
                Err(mpsc::TryRecvError::Empty) => {
                    assert!(
                        Instant::now() < deadline,
                        "no '{event}' from the peer within {STEP:?}: {:#?}",
                        self.transcript
                    );
                    tokio::time::sleep(Duration::from_millis(10)).await;
                }
            }
        }
    }
}

impl Drop for Peer {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

#[test]
fn clock_has_one_type_and_parameter_services_work() {
    let Some(py) = python() else {
        let msg = format!(
            "SKIPPED {TEST_NAME}: no Python with cyclonedds (run tools/setup_python.sh or set FORMATION_PYTHON)"
        );
        assert!(std::env::var("FORMATION_REQUIRE_INTEROP").as_deref() != Ok("1"), "{msg}");
        eprintln!("{msg}");
        return;
    };
    if netns::rerun_test_inside(TEST_NAME, &[("ROS_DOMAIN_ID", DOMAIN)], Duration::from_secs(240)).unwrap() {
        return;
    }
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    rt.block_on(inside(py));
}

fn str_set<'a>(v: impl IntoIterator<Item = &'a Value>) -> BTreeSet<String> {
    v.into_iter().map(|x| x.as_str().expect("string").to_string()).collect()
}

async fn inside(py: PathBuf) {
    let opts = || ShellOptions { signal_handlers: false, ..Default::default() };
    let mut source = NodeShell::start_with("clock_source", "/", ["s"], opts()).expect("start source");
    let agent_args = [
        "a",
        "--ros-args",
        "-r",
        "__ns:=/agent_1",
        "-p",
        "use_sim_time:=true",
        "-p",
        "answer:=42",
        "-p",
        "gain:=0.5",
        "-p",
        "label:=abc",
    ];
    let agent = NodeShell::start_with("agent_node", "/", agent_args, opts()).expect("start agent");
    assert_eq!(agent.fully_qualified_name(), AGENT);

    // /clock runs (the agent's sim clock follows) for the whole test.
    let clock_pub = source.publisher::<Clock>("/clock", qos::clock()).expect("clock publisher");
    let t0 = Instant::now();
    tokio::time::timeout(STEP, source.wait_for_subscription(&clock_pub))
        .await
        .expect("the agent's /clock reader never matched");
    eprintln!("/clock publisher matched the agent's reader {:?} after creation", t0.elapsed());
    assert_eq!(source.subscription_count(&clock_pub), 1, "one /clock reader: the agent's");
    let mut sim = 1.0;
    while !agent.clock().is_running() {
        assert!(t0.elapsed() < STEP, "the agent's sim clock never started");
        clock_pub.publish(Clock { clock: Time::from_secs_f64(sim) }).unwrap();
        sim += 0.1;
        tokio::time::sleep(Duration::from_millis(20)).await;
    }

    // ---- the graph from outside
    let mut peer = Peer::spawn(
        &py,
        &[
            "graph",
            "--nodes",
            SOURCE,
            AGENT,
            "--topic",
            "rt/clock",
            "--min-readers",
            "1",
            "--min-writers",
            "1",
            "--settle",
            "1.5",
        ],
    );
    let g = peer.expect("graph").await;
    let endpoints = g["endpoints"].as_array().expect("endpoints");
    let owner: BTreeMap<String, (String, &str)> = g["nodes"]
        .as_object()
        .expect("nodes")
        .iter()
        .flat_map(|(fqn, n)| {
            let r = n["readers"]
                .as_array()
                .unwrap()
                .iter()
                .map(move |x| (x.as_str().unwrap().to_string(), (fqn.clone(), "reader")));
            let w = n["writers"]
                .as_array()
                .unwrap()
                .iter()
                .map(move |x| (x.as_str().unwrap().to_string(), (fqn.clone(), "writer")));
            r.chain(w)
        })
        .collect();
    let clock: Vec<&Value> = endpoints.iter().filter(|e| e["topic"] == "rt/clock").collect();
    eprintln!("rt/clock endpoints seen by Cyclone DDS: {clock:#?}");
    assert_eq!(
        str_set(clock.iter().map(|e| &e["type"])),
        BTreeSet::from([CLOCK_TYPE.to_string()]),
        "rt/clock: {clock:#?}"
    );
    let kinds: Vec<(&str, String)> = clock
        .iter()
        .map(|e| {
            let guid = e["guid"].as_str().unwrap();
            let (node, kind) = owner
                .get(guid)
                .unwrap_or_else(|| panic!("rt/clock endpoint {e} belongs to no node in ros_discovery_info"));
            assert_eq!(e["kind"].as_str(), Some(*kind), "{e}: listed by {node} as a {kind}");
            (*kind, node.clone())
        })
        .collect();
    let mut kinds_sorted = kinds.clone();
    kinds_sorted.sort();
    assert_eq!(kinds_sorted, vec![("reader", AGENT.to_string()), ("writer", SOURCE.to_string())], "rt/clock endpoints");

    // Every endpoint of our participants belongs to a node; one type per topic.
    let mut types: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for e in endpoints {
        assert!(
            owner.contains_key(e["guid"].as_str().unwrap()),
            "endpoint {e} belongs to no node in ros_discovery_info"
        );
        types.entry(e["topic"].as_str().unwrap()).or_default().insert(e["type"].as_str().unwrap());
    }
    for (topic, ts) in &types {
        assert_eq!(ts.len(), 1, "topic {topic} has {} types: {ts:?}", ts.len());
    }
    // The parameter services, with ros2-client's names and types.
    for (base, ty) in [
        ("get_parameters", "GetParameters"),
        ("get_parameter_types", "GetParameterTypes"),
        ("set_parameters", "SetParameters"),
        ("set_parameters_atomically", "SetParametersAtomically"),
        ("list_parameters", "ListParameters"),
        ("describe_parameters", "DescribeParameters"),
    ] {
        for (prefix, kind, suffix, part) in
            [("rq", "reader", "Request", "Request"), ("rr", "writer", "Reply", "Response")]
        {
            let topic = format!("{prefix}{AGENT}/{base}{suffix}");
            let ty = format!("rcl_interfaces::srv::dds_::{ty}_{part}_");
            let found: Vec<&Value> = endpoints.iter().filter(|e| e["topic"] == topic.as_str()).collect();
            assert_eq!(found.len(), 1, "{topic}: {found:?}");
            assert_eq!(
                (found[0]["kind"].as_str(), found[0]["type"].as_str()),
                (Some(kind), Some(ty.as_str())),
                "{topic}"
            );
            assert_eq!(owner[found[0]["guid"].as_str().unwrap()].0, AGENT, "{topic} belongs to the agent");
        }
    }
    eprintln!("graph ok: {} endpoints on {} topics, all owned by a node", endpoints.len(), types.len());

    // ---- parameter services, as `ros2 param` uses them
    let names = ["answer", "gain", "label", "use_sim_time", "no_such_param"];
    let calls = json!([
        {"srv": "list"},
        {"srv": "get", "names": names},
        {"srv": "get_types", "names": names},
        {"srv": "describe", "names": ["gain", "no_such_param"]},
        {"srv": "set", "params": {"answer": 43, "gain": 1.5}},
        {"srv": "get", "names": ["answer", "gain"]},
        {"srv": "set", "params": {"use_sim_time": 1}},
        {"srv": "set_atomically", "params": {"label": "xyz", "use_sim_time": "yes"}},
        {"srv": "get", "names": ["label", "use_sim_time"]},
        {"srv": "set_atomically", "params": {"label": "xyz", "fresh": [1, 2, 3]}},
        {"srv": "get", "names": ["label", "fresh"]},
    ]);
    let calls = calls.to_string();
    let mut peer = Peer::spawn(&py, &["params", "--node", AGENT, "--calls", &calls]);
    let mut reply = Vec::new();
    for _ in 0..11 {
        reply.push(peer.expect("reply").await["reply"].clone());
    }
    eprintln!("parameter service replies: {reply:#?}");
    // list: exactly the declared parameters (use_sim_time is always there).
    assert_eq!(
        str_set(reply[0]["names"].as_array().unwrap()),
        str_set(&json!(["answer", "gain", "label", "use_sim_time"]).as_array().unwrap().clone())
    );
    // get: the declared values; NOT_SET (null, type 0) for an unknown name.
    assert_eq!(reply[1]["values"], json!([42, 0.5, "abc", true, null]));
    assert_eq!(reply[1]["types"], json!([2, 3, 4, 1, 0]));
    assert_eq!(reply[2]["types"], json!([2, 3, 4, 1, 0]), "get_parameter_types");
    assert_eq!(reply[3]["descriptors"][0]["name"], "gain");
    assert_eq!(reply[3]["descriptors"][0]["type"], 3);
    assert_eq!(reply[3]["descriptors"][1]["type"], 0, "unknown parameter");
    // set: both accepted, and the new values are what get returns and what the node holds.
    assert_eq!(reply[4]["results"], json!([{"successful": true, "reason": ""}, {"successful": true, "reason": ""}]));
    assert_eq!(reply[5]["values"], json!([43, 1.5]));
    assert_eq!(agent.node().get_parameter("answer"), Some(ParameterValue::Integer(43)));
    assert_eq!(agent.node().get_parameter("gain"), Some(ParameterValue::Double(1.5)));
    // use_sim_time must stay a bool: rejected with a reason naming it.
    assert_eq!(reply[6]["results"][0]["successful"], false);
    assert!(reply[6]["results"][0]["reason"].as_str().unwrap().contains("use_sim_time"), "{}", reply[6]);
    // set_atomically with one bad value sets nothing.
    assert_eq!(reply[7]["result"]["successful"], false);
    assert!(reply[7]["result"]["reason"].as_str().unwrap().contains("use_sim_time"), "{}", reply[7]);
    assert_eq!(reply[8]["values"], json!(["abc", true]));
    // ... and with good values sets all (a new, undeclared one too: the nodes allow them).
    assert_eq!(reply[9]["result"]["successful"], true, "{}", reply[9]);
    assert_eq!(reply[10]["values"], json!(["xyz", [1, 2, 3]]));
    assert_eq!(agent.node().get_parameter("label"), Some(ParameterValue::String("xyz".into())));
    drop(peer);

    // ---- match tracking: the agent's reader goes away with the agent
    agent.shutdown().await.expect("agent shutdown");
    let t1 = Instant::now();
    while source.subscription_count(&clock_pub) != 0 {
        assert!(t1.elapsed() < STEP, "the /clock publisher still counts the stopped agent's reader");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    eprintln!("the agent's /clock reader was lost {:?} after its shutdown", t1.elapsed());
    drop(clock_pub);
    source.shutdown().await.expect("source shutdown");
}

// ------------------------------------------------------------------------------------------
// rclpy

const RCLPY_TEST: &str = "rclpy_sees_one_clock_type_and_sets_parameters";

/// A Python with rclpy, and the environment the ROS 2 wheels need (the venv is the underlay).
fn ros_python() -> Option<(PathBuf, Vec<(String, String)>)> {
    let py = std::env::var_os("FORMATION_ROS_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace().join(".venv/bin/python"));
    let venv = py.parent()?.parent()?.to_path_buf();
    let v = venv.display().to_string();
    let ld = match std::env::var("LD_LIBRARY_PATH") {
        Ok(old) if !old.is_empty() => format!("{v}/lib:{old}"),
        _ => format!("{v}/lib"),
    };
    let env = vec![
        ("AMENT_PREFIX_PATH".to_string(), v.clone()),
        ("CMAKE_PREFIX_PATH".to_string(), v.clone()),
        ("LD_LIBRARY_PATH".to_string(), ld),
        (
            "RMW_IMPLEMENTATION".to_string(),
            std::env::var("RMW_IMPLEMENTATION").unwrap_or_else(|_| "rmw_fastrtps_cpp".into()),
        ),
    ];
    let ok = std::process::Command::new(&py)
        .args(["-c", "import rclpy, rclpy.parameter_client, rosgraph_msgs.msg"])
        .envs(env.iter().cloned())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some((py, env))
}

#[test]
fn rclpy_sees_one_clock_type_and_sets_parameters() {
    let Some((py, env)) = ros_python() else {
        let msg = format!("SKIPPED {RCLPY_TEST}: no Python with rclpy (ROS 2 Jazzy wheels; set FORMATION_ROS_PYTHON)");
        assert!(std::env::var("FORMATION_REQUIRE_ROS").as_deref() != Ok("1"), "{msg}");
        eprintln!("{msg}");
        return;
    };
    if netns::rerun_test_inside(RCLPY_TEST, &[("ROS_DOMAIN_ID", "21")], Duration::from_secs(240)).unwrap() {
        return;
    }
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    rt.block_on(async {
        let opts = ShellOptions { signal_handlers: false, ..Default::default() };
        let args = ["a", "--ros-args", "-r", "__ns:=/agent_2", "-p", "use_sim_time:=true", "-p", "rate:=50.0"];
        let agent = NodeShell::start_with("agent_node", "/", args, opts).expect("start agent");
        let fqn = agent.fully_qualified_name();
        let mut peer = Peer::spawn_script(&py, "rclpy_params_peer.py", &["--node", &fqn, "--param", "rate"], &env);
        let list = peer.expect("list").await;
        assert_eq!(str_set(list["names"].as_array().unwrap()), str_set(&[json!("rate"), json!("use_sim_time")]));
        let get = peer.expect("get").await;
        assert_eq!((&get["types"], &get["double"], &get["use_sim_time"]), (&json!([3, 1]), &json!(50.0), &json!(true)));
        let set = peer.expect("set").await;
        assert_eq!(set["results"], json!([[true, ""]]));
        assert_eq!(peer.expect("get_after_set").await["double"], json!(100.0));
        assert_eq!(
            agent.node().get_parameter("rate"),
            Some(ParameterValue::Double(100.0)),
            "the node holds the new value"
        );
        let bad = peer.expect("set_bad").await;
        assert_eq!(bad["results"][0][0], false);
        assert!(bad["results"][0][1].as_str().unwrap().contains("use_sim_time"), "{bad}");
        assert_eq!(peer.expect("describe").await["descriptors"], json!([["rate", 3]]));
        let g = peer.expect("graph").await;
        eprintln!("rclpy graph: {g}");
        assert_eq!(g["clock_types"], json!([["rosgraph_msgs/msg/Clock"]]), "one type on /clock");
        assert_eq!(g["clock_subscriptions"], json!([["/agent_2", "agent_node", "rosgraph_msgs/msg/Clock"]]));
        assert_eq!(g["clock_publishers"], json!([["/", "rclpy_params_peer", "rosgraph_msgs/msg/Clock"]]));
        drop(peer);
        agent.shutdown().await.expect("shutdown");
    });
}
