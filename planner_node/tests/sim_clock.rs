//! Multi-process check of the sim-time publishing contract: planner_node and a Cyclone DDS
//! (Python) peer in a private network namespace (launch_scripts/netns.sh). The peer drives
//! /clock tick by tick and requires exactly one /formation/maneuver sample stamped with every
//! tick time, two rejections (NaN goal, non-increasing mission) and a goal executed to DONE.
//! Without the namespace or the Python venv it is skipped with a note, except under
//! `FORMATION_REQUIRE_INTEROP=1` (tools/test.sh, so CI), where that is a failure.

use std::path::Path;
use std::process::Command;

/// A test that cannot run says so; where it must run (tools/test.sh sets FORMATION_REQUIRE_INTEROP=1) it fails.
fn skip(msg: &str) {
    assert!(std::env::var("FORMATION_REQUIRE_INTEROP").as_deref() != Ok("1"), "FORMATION_REQUIRE_INTEROP=1 but {msg}");
    eprintln!("skipped: {msg}");
}

#[test]
fn sim_time_sample_per_tick_and_goal_handling() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let netns = root.join("launch_scripts/netns.sh");
    let python = root.join(".venv/bin/python");
    if !netns.exists() || !python.exists() {
        skip(&format!("needs {} and {}", netns.display(), python.display()));
        return;
    }
    let bin = env!("CARGO_BIN_EXE_planner_node");
    let script = format!(
        r#"set -u
cd "{root}"
"{bin}" --ros-args -p formation_file:=config/paper_example.yaml -p use_scenario:=false \
  -p use_sim_time:=true -p publish_rate:=100.0 2>"$LOG" &
PL=$!
"{python}" planner_node/tests/smoke_peer.py 400 1
RC=$?
kill -INT $PL
wait $PL
PRC=$?
echo "planner exit $PRC"
[ $RC = 0 ] && [ $PRC = 0 ]"#,
        root = root.display(),
        python = python.display()
    );
    let log = std::env::temp_dir().join(format!("planner_sim_clock_{}.log", std::process::id()));
    let out = Command::new(&netns).arg("bash").arg("-c").arg(&script).env("LOG", &log).output().expect("run netns.sh");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(126) {
        skip(&format!("no private network namespace available: {stderr}"));
        return;
    }
    let planner_log = std::fs::read_to_string(&log).unwrap_or_default();
    let _ = std::fs::remove_file(&log);
    assert!(
        out.status.success(),
        "peer/planner failed\nstdout:\n{stdout}\nstderr:\n{stderr}\nplanner log:\n{planner_log}"
    );
    assert!(stdout.contains("\"goal_reached\": true"), "{stdout}");
    assert!(planner_log.contains("goal rejected: s[2] = NaN is not finite"), "{planner_log}");
    assert!(planner_log.contains("mission rejected: waypoints[1].t = 0 does not increase"), "{planner_log}");
}
