//! Goals sent to the running system the way `ros2 topic pub --once` sends them: each by a fresh
//! process (monitor/send_goal.py: new participant and publisher, publish once, wait for the
//! planner's answer, leave). The corridor world (config/corridor.yaml with the goal-free
//! scenario config/corridor_goals.yaml) runs in realtime: a feasible goal is executed, its resend
//! is answered as a repeat, one goal violating each constraint is rejected naming it, one through
//! the wall's gap is planned around, and nothing stops.

use std::process::Command;
use std::time::{Duration, Instant};

use formation_tests::*;

fn send(domain: u16, goal: &str, timeout: f64) -> (i32, String) {
    let python = root().join(".venv/bin/python");
    let out = Command::new(&python)
        .arg(root().join("monitor/send_goal.py"))
        .arg(goal)
        .args(["--wait-status", "--json", "--timeout", &timeout.to_string()])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    let text = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    eprintln!("send {goal}: exit {:?}: {}", out.status.code(), text.trim());
    (out.status.code().unwrap_or(-1), text)
}

#[test]
fn goals_published_once_are_answered() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    assert!(root().join(".venv/bin/python").exists(), "no Python venv: run `bash tools/setup_python.sh`");
    let dir = tempfile::Builder::new().prefix("formation-goals-").tempdir().unwrap();
    let out = dir.path().join("goals");
    let domain = 22u16;
    let formation = root().join("config/corridor.yaml");
    let scenario = root().join("config/corridor_goals.yaml");
    let mut run = spawn_example(
        &out,
        domain,
        &[
            "--mode",
            "realtime",
            "--debug",
            "--duration",
            "50",
            "--formation",
            formation.to_str().unwrap(),
            "--scenario",
            scenario.to_str().unwrap(),
        ],
    )
    .unwrap();
    std::thread::sleep(Duration::from_secs(6));
    let feasible = "{s: [1, 1, 1], tau: [-10, 0, 0], duration: 3}";
    let (rc, text) = send(domain, feasible, 20.0);
    assert_eq!(rc, 0, "feasible goal not accepted: {text}");
    assert!(text.contains("accepted: transition"), "{text}");
    let (rc, text) = send(domain, feasible, 10.0);
    assert_eq!(rc, 0, "resend not answered: {text}");
    assert!(text.contains("repeat of the goal being executed"), "{text}");
    std::thread::sleep(Duration::from_secs(4));
    for (goal, want) in [
        ("{s: [0.1, 0.1, 1], tau: [-10, 0, 0], duration: 3}", "collision (eq:collision_constraint): agents"),
        ("{s: [2, 2, 1], tau: [-10, 0, 0], duration: 3}", "sensing range (eq:range_constraint): edge"),
        ("{s: [1, 1, 1], tau: [-5, 0, 0], duration: 0.5}", "max_speed: peak target speed"),
        ("{s: [1, 1, 1], tau: [-9, 0, 0], duration: 0.5}", "max_accel: peak target acceleration"),
        ("{s: [1, 1, 5], tau: [-10, 0, 0], duration: 3}", "s[2] (s_phi) = 5"),
        ("{s: [1, 1, 1], tau: [0, 0, 0], duration: 5}", "obstacle (eq:obstacle_constraint): agent"),
    ] {
        let (rc, text) = send(domain, goal, 20.0);
        assert_eq!(rc, 3, "{goal} was not rejected: {text}");
        assert!(text.contains(want), "{goal}: the rejection lacks {want:?}: {text}");
    }
    let t = Instant::now();
    let (rc, text) = send(domain, "{s: [1, 1, 1], tau: [14, 0, 0], duration: 0}", 60.0);
    eprintln!("through the gap: answered after {:.1} s", t.elapsed().as_secs_f64());
    assert_eq!(rc, 0, "the goal through the gap was not accepted: {text}");
    assert!(text.contains("shaped around 2 obstacle(s)"), "{text}");
    let st = run.wait_until(Instant::now() + Duration::from_secs(120), "run_example.sh").unwrap();
    let console = std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default();
    assert!(st.success(), "the run failed: {console}");
    assert!(!console.contains("exited early"), "a node stopped: {console}");
    let planner = std::fs::read_to_string(out.join("logs/planner.log")).unwrap();
    assert!(!planner.contains("panicked"), "{planner}");
    let summary = read_json(&out.join("summary.json")).unwrap();
    eprintln!("summary {summary}");
    let end = num(&summary, &["error_at", "end"]).unwrap();
    assert!(end < 0.1, "error at the end {end}");
}
