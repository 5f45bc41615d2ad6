//! DDS Security (issue 20) as processes: the paper example secured (`run_example.sh --secure`,
//! one identity per node from `tools/make_keystore.sh`, Enforce) equals the centralized reference
//! as the open run does, while intruders try to read and steer it:
//!
//! - an unauthenticated participant (no `ROS_SECURITY_*`) receives nothing of the formation and
//!   its collapsing goals are not executed; the same for one of another DDS (Cyclone DDS Python,
//!   tests/python/open_intruder.py), which does discover the formation's participants (the
//!   control: it is on the network) but none of their publications of the formation's topics;
//! - agent 4's genuine identity may not publish `/agent_5/sweep/velocity` (refused);
//! - a forged `/operator` (certificate of another identity CA) receives nothing and its goals are
//!   not executed;
//! - the genuine `/operator` identity does receive `/formation/state` (the intruder counts what
//!   it gets: the zeros above are not a broken intruder); in up to 4 tries, since rustdds 0.15.1
//!   sometimes never delivers to a participant that joins a secured run (docs/upstream).
//!
//! Needs the nodes built with the cargo feature `security` in `target/secure` (tools/test.sh does:
//! `cargo build --target-dir target/secure --features formation_node/security,...`); set
//! `FORMATION_SECURE_TARGET_DIR` for another place. Without them the test fails, saying so.
//! Run inside the private network namespace, like every DDS test (tools/test.sh).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use formation_tests::*;

/// The genuine operator: up to 40 s, done once it has 5 states and 5 clocks.
const OPERATOR: &[&str] = &["40", "--until", "5"];

fn secure_target() -> PathBuf {
    std::env::var_os("FORMATION_SECURE_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root().join("target/secure"))
}

fn secure_bin(name: &str) -> PathBuf {
    let p = secure_target().join("debug").join(name);
    assert!(
        p.exists(),
        "{} is not built: cargo build --target-dir target/secure --features \
         formation_node/security,world_node/security,planner_node/security,leader_node/security,agent_node/security \
         -p formation_node -p world_node -p planner_node -p leader_node -p agent_node -p formation_cli",
        p.display()
    );
    p
}

/// An intruder process with `env` (ROS_SECURITY_* or none) and `args`; stdout captured; stderr
/// to `log` (with rustdds's debug lines: the handshakes) or inherited.
fn intruder(domain: u16, env: &[(&str, &Path)], enclave: Option<&str>, args: &[&str], log: Option<&Path>) -> Child {
    let mut c = Command::new(secure_bin("intruder"));
    c.args(args).env("ROS_DOMAIN_ID", domain.to_string()).stdin(Stdio::null()).stdout(Stdio::piped());
    for v in ["ROS_SECURITY_ENABLE", "ROS_SECURITY_STRATEGY", "ROS_SECURITY_KEYSTORE", "ROS_SECURITY_ENCLAVE_OVERRIDE"]
    {
        c.env_remove(v);
    }
    if let Some(e) = enclave {
        c.env("ROS_SECURITY_ENABLE", "true").env("ROS_SECURITY_STRATEGY", "Enforce");
        c.env("ROS_SECURITY_ENCLAVE_OVERRIDE", e);
        // it poses as the node of that identity (its parameter services are that node's)
        let (ns, node) = e.rsplit_once('/').unwrap();
        let ns = if ns.is_empty() { "/" } else { ns };
        c.args(["--ros-args", "-r", &format!("__ns:={ns}"), "-r", &format!("__node:={node}")]);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    if let Some(log) = log {
        c.env("FORMATION_DDS_LOG", "debug").stderr(std::fs::File::create(log).expect("intruder log"));
    }
    c.spawn().expect("start intruder")
}

/// A participant's handshakes, from its rustdds debug log: per remote participant (GUID prefix)
/// the last step and how many steps; and how many remotes authenticated.
fn handshakes(log: &Path) -> String {
    let text = std::fs::read_to_string(log).unwrap_or_default();
    let mut last: std::collections::BTreeMap<String, (usize, String)> = Default::default();
    for line in text.lines().filter(|l| l.contains("secure_discovery") && !l.contains("Access control check")) {
        let lower = line.to_ascii_lowercase();
        let Some(at) = lower.find("participant ") else { continue };
        let id: String = line[at + 12..].chars().take_while(|c| c.is_ascii_hexdigit()).collect();
        if id.len() != 24 {
            continue;
        }
        let msg = line.split("]: ").nth(1).unwrap_or(line).replace(&id, "P");
        let e = last.entry(id).or_default();
        *e = (e.0 + 1, msg.chars().take(140).collect());
    }
    let ok = text.matches("Authenticated successfully").count();
    let mut d =
        format!("{} remote participants seen, {ok} authenticated successfully ({})\n", last.len(), log.display());
    for (id, (n, msg)) in last {
        d += &format!("  {id}: {n} steps, the last: {msg}\n");
    }
    d
}

/// An unauthenticated participant of another DDS: tests/python/open_intruder.py (Cyclone DDS
/// Python, from the venv of tools/setup_python.sh) for 15 s, collapsing goals every 0.5 s.
fn open_intruder(domain: u16) -> Child {
    let python = root().join(".venv/bin/python");
    assert!(python.exists(), "no Python venv: run `bash tools/setup_python.sh`");
    Command::new(python)
        .arg(root().join("tests/python/open_intruder.py"))
        .args(["--seconds", "15"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start tests/python/open_intruder.py")
}

/// Exit status and the `intruder: ...` lines.
fn finish(c: Child) -> (i32, String) {
    let out = c.wait_with_output().expect("intruder output");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The count `key=N` of the intruder's summary line.
fn count(text: &str, key: &str) -> u64 {
    let line = text.lines().find(|l| l.starts_with("intruder: state=")).unwrap_or_else(|| panic!("no summary: {text}"));
    let field = line.split_whitespace().find_map(|w| w.strip_prefix(&format!("{key}="))).expect(key);
    field.parse().expect("a count")
}

/// `run_example.sh --secure` in lockstep, the paper example, into `out`.
fn secured_run(out: &Path, ks: &Path, domain: u16) -> Command {
    let mut run = Command::new("bash");
    run.arg(root().join("launch_scripts/run_example.sh"))
        .args(["--no-build", "--quiet", "--secure", "--mode", "lockstep", "--rate", "100", "--seed", "7"])
        // lockstep waits as long as it takes: a secured debug build on a loaded machine (the
        // intruders' handshakes) must not turn a slow tick into a dead agent (5 s / 10 s by default)
        .args([
            "--step-timeout",
            "30",
            "--world-param",
            "dead_agent_timeout:=300",
            "--world-param",
            "startup_timeout:=60",
            "--out",
        ])
        .arg(out)
        .arg("--keystore")
        .arg(ks)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("CARGO_TARGET_DIR", secure_target())
        .stdin(Stdio::null())
        .stdout(Stdio::null());
    run
}

/// Until the secured formation runs (the world's progress line for t = 5 s, with no step
/// timeout before it), or why not: a step timeout (a follower that never answers: a handshake
/// that never completed), the run exited (the world's start-up timeout), or `limit` passed.
fn started(out: &Path, run: &mut Guard, limit: Duration) -> Result<(), String> {
    let log = out.join("logs/world.log");
    let end = Instant::now() + limit;
    loop {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let timeout = text.lines().find(|l| l.contains("timeout after") && !l.contains("[rustdds::"));
        if text.contains(&progress(5)) && timeout.is_none() {
            return Ok(());
        }
        let exited = run.0.as_mut().and_then(|c| c.try_wait().ok().flatten());
        if timeout.is_some() || exited.is_some() || Instant::now() > end {
            let tail: Vec<&str> = text.lines().filter(|l| !l.contains("[rustdds::")).collect();
            let tail = tail[tail.len().saturating_sub(5)..].join("\n  ");
            let what = match (exited, timeout) {
                (Some(st), _) => format!("the run exited ({st})"),
                (None, Some(l)) => format!("a step timed out: {l}"),
                (None, None) => format!("not at t = 5 s in {limit:?}"),
            };
            return Err(format!("{what}; world.log:\n  {tail}"));
        }
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// What a failed run tells: the world's timeouts and declared-dead agents (summary.json and
/// world.log), and the tail of every log that warned.
fn diagnosis(out: &Path, summary: &serde_json::Value) -> String {
    let mut d = String::new();
    for key in ["step_timeouts", "missed_deadlines", "missed_by_agent", "dead_agents"] {
        d += &format!("summary {key}: {}\n", summary.get(key).map(|v| v.to_string()).unwrap_or_default());
    }
    for log in run_logs(out) {
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let warned: Vec<&str> = text
            .lines()
            .filter(|l| !l.contains("[rustdds::"))
            .filter(|l| ["WARN", "ERROR", "timeout", "panicked", "exited", "dead"].iter().any(|w| l.contains(w)))
            .collect();
        let dds = text.lines().filter(|l| l.contains("[ERROR]") && l.contains("[rustdds::")).count();
        if dds > 0 {
            d += &format!("{}: {dds} rustdds errors\n", log.display());
        }
        if !warned.is_empty() {
            let from = warned.len().saturating_sub(12);
            d += &format!(
                "{} ({} warnings), the last:\n  {}\n",
                log.display(),
                warned.len(),
                warned[from..].join("\n  ")
            );
        }
    }
    d
}

#[test]
fn secured_paper_example_matches_the_reference_and_refuses_intruders() {
    let dir = tempfile::Builder::new().prefix("formation-security-").tempdir().unwrap();
    let t0 = Instant::now();
    // a domain no other test uses
    let (domain, ks) = (71u16, dir.path().join("keystore"));
    let others = netns_others();
    if !others.is_empty() {
        eprintln!(
            "LEFTOVER: {} processes of earlier tests share this network namespace:\n  {}",
            others.len(),
            others.join("\n  ")
        );
    }
    let st = Command::new("bash")
        .arg(root().join("tools/make_keystore.sh"))
        .arg(paper_example())
        .arg(&ks)
        .arg("--rogue")
        .env("FORMATION_BIN", secure_bin("formation"))
        .status()
        .unwrap();
    assert!(st.success(), "make_keystore.sh failed");
    let reference = dir.path().join("reference");
    let p = paper_example();
    formation(&["simulate", p.to_str().unwrap(), "--rate", "100", "--seed", "7", "--out", reference.to_str().unwrap()])
        .unwrap();
    let want = read_json(&reference.join("summary.json")).unwrap();

    let out = dir.path().join("secure");
    std::fs::create_dir_all(&out).unwrap();
    // The secured run, started again (new participants, new handshakes) if its start-up fails:
    // rustdds 0.15.1 sometimes never completes a handshake (docs/upstream/rustdds-handshake-
    // resend-expiry.md; a CI run had the world time out waiting for follower 6's subscription,
    // a run here had every follower wait for its neighbours' sweep at tick 0 for ever).
    let mut run = None;
    for attempt in 1..=3 {
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).unwrap();
        let mut g = Guard(Some(secured_run(&out, &ks, domain).spawn().unwrap()));
        match started(&out, &mut g, Duration::from_secs(300)) {
            Ok(()) => {
                run = Some(g);
                break;
            }
            Err(why) if attempt < 3 => {
                eprintln!("RETRY: the secured run did not start ({why}); starting it again");
                g.stop();
            }
            Err(why) => {
                panic!("the secured run did not start in 2 tries: {why}\n{}", diagnosis(&out, &serde_json::Value::Null))
            }
        }
    }
    let mut run = run.expect("started");
    eprintln!("the secured run reached t = 5 s at {:.1} s", t0.elapsed().as_secs_f64());

    let ks_env = [("ROS_SECURITY_KEYSTORE", ks.as_path())];
    let rogue = ks.join("rogue");
    let rogue_env = [("ROS_SECURITY_KEYSTORE", rogue.as_path())];
    let open = intruder(domain, &[], None, &["15", "--goal"], None);
    let forged = intruder(domain, &rogue_env, Some("/operator"), &["15", "--goal"], None);
    let op_log = |n: u32| dir.path().join(format!("operator_{n}.log"));
    let operator = intruder(domain, &ks_env, Some("/operator"), OPERATOR, Some(&op_log(1)));
    let agent4 = intruder(domain, &ks_env, Some("/agent_4/agent_node"), &["5", "--sweep-as", "5"], None);
    let cyclone = open_intruder(domain);

    let (rc, text) = finish(agent4);
    eprintln!("agent 4's identity on /agent_5/sweep/velocity (exit {rc}):\n{text}");
    assert_eq!(rc, 3, "{text}");
    assert!(text.contains("REFUSED /agent_5/sweep/velocity"), "{text}");
    assert!(text.contains("Not allowed to create a DataWriter to topic rt/agent_5/sweep/velocity"), "{text}");
    // The control. rustdds 0.15.1 sometimes never delivers to a participant that joins a secured
    // run (docs/upstream/rustdds-protected-discovery.md: CI runs had this operator receive 0 and
    // 0). So a genuine operator that got nothing is started again, at most 4 times in all, while
    // the run goes on; every try is printed, a failed one with its handshakes.
    let mut operator = operator;
    for attempt in 1..=4 {
        let (rc, text) = finish(operator);
        eprintln!(
            "the genuine /operator, try {attempt} of 4 at {:.1} s (exit {rc}):\n{text}",
            t0.elapsed().as_secs_f64()
        );
        assert_eq!(rc, 0, "{text}");
        if count(&text, "state") > 0 && count(&text, "clock") > 0 {
            break;
        }
        let hs = handshakes(&op_log(attempt));
        eprintln!("its handshakes: {hs}");
        let running = run.0.as_mut().is_some_and(|c| c.try_wait().ok().flatten().is_none());
        assert!(
            attempt < 4 && running,
            "the genuine /operator received nothing in {attempt} tries (the run {}): {text}\n{hs}\n{}",
            if running { "still running" } else { "ended" },
            diagnosis(&out, &serde_json::Value::Null)
        );
        eprintln!("RETRY: the genuine /operator received nothing (a rustdds start-up loss); starting it again");
        operator = intruder(domain, &ks_env, Some("/operator"), OPERATOR, Some(&op_log(attempt + 1)));
    }
    let (rc, text) = finish(cyclone);
    eprintln!("unauthenticated Cyclone DDS (exit {rc}):\n{text}");
    assert_eq!(rc, 0, "{text}");
    // the control: it is on the formation's network and discovers the formation's participants
    // (SPDP is open); their publications of the formation's topics it does not see (in the open
    // run it sees them: the same script, tests/python/open_intruder.py)
    assert!(count(&text, "participants") >= 11, "{text}");
    assert_eq!(count(&text, "formation_publications"), 0, "{text}");
    let cyclone_text = text;
    for (what, c) in [("unauthenticated", open), ("forged /operator", forged)] {
        let (rc, text) = finish(c);
        eprintln!("{what} (exit {rc}):\n{text}");
        assert_eq!(rc, 0, "{text}");
        assert!(count(&text, "goals") > 0, "{what} published no goal: {text}");
        for key in ["state", "relative", "clock"] {
            assert_eq!(count(&text, key), 0, "{what} received {key}: {text}");
        }
    }
    assert!(count(&cyclone_text, "goals") > 0, "{cyclone_text}");
    for key in ["state", "relative", "clock"] {
        assert_eq!(count(&cyclone_text, key), 0, "unauthenticated Cyclone DDS received {key}: {cyclone_text}");
    }

    let st = run
        .wait_until(Instant::now() + Duration::from_secs(900), "run_example.sh --secure")
        .unwrap_or_else(|e| panic!("{e}\n{}", diagnosis(&out, &serde_json::Value::Null)));
    assert!(st.success(), "the secured run failed: {}", std::fs::read_to_string(out.join("logs/world.log")).unwrap());
    let got = read_json(&out.join("summary.json")).unwrap();
    let (w, g) = (num(&want, &["max_error_window"]).unwrap(), num(&got, &["max_error_window"]).unwrap());
    eprintln!(
        "secured lockstep max_error_window {g:.12e}, reference {w:.12e}; step timeouts {}, lockstep latency {}, wall {} s",
        got["step_timeouts"], got["latency_ms"], got["wall_time_s"]
    );
    assert!(
        (g - w).abs() / w < 1e-9,
        "the secured run's error {g:.12e} is not the reference {w:.12e}\n{}",
        diagnosis(&out, &got)
    );
    let (a, b) = (num(&got, &["error_at", "end"]).unwrap(), num(&want, &["error_at", "end"]).unwrap());
    assert!((a - b).abs() / b < 1e-9, "error at the end: secured {a:.12e}, reference {b:.12e} (a goal executed?)");
    let planner = std::fs::read_to_string(out.join("logs/planner.log")).unwrap();
    // a goal that reached the planner is answered (ACCEPTED, or REJECTED: s = 0.5 collapses it)
    assert!(
        !planner.contains("goal received")
            && !planner.contains("status ACCEPTED")
            && !planner.contains("status REJECTED"),
        "{planner}"
    );
    for log in ["world", "planner", "leader_1", "agent_4"] {
        let text = std::fs::read_to_string(out.join(format!("logs/{log}.log"))).unwrap();
        assert!(text.contains("DDS Security: enclave /"), "{log} did not say it is secured:\n{text}");
    }
}
