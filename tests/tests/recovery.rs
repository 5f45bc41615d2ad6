//! Recovery from a transient overload in realtime (issue 21), as processes: the paper example at
//! 100 Hz (debug build, pipelined) with a stall of one follower (`kill -STOP` for 1.5 s), or with
//! a CPU hog on the machine (busy threads on every core for 5 s), both at t = 15 s. Each run must
//! end within 1.5× the error of the centralized reference over 40–45 s: the transient is survived,
//! not turned into a backlog the formation never leaves. What the runs shed and missed is printed
//! (not asserted: timings are the machine's). Run inside launch_scripts/netns.sh, one at a time.

use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use formation_tests::faults::*;
use formation_tests::*;

/// The reference's max error over 40–45 s (`formation simulate --rate 100 --seed 7`).
fn reference(dir: &KeptDir) -> f64 {
    let out = dir.path().join("reference");
    let p = paper_example();
    formation(&["simulate", p.to_str().unwrap(), "--rate", "100", "--seed", "7", "--out", out.to_str().unwrap()])
        .unwrap();
    num(&read_json(&out.join("summary.json")).unwrap(), &["max_error_window"]).unwrap()
}

/// A realtime run of the paper example; `at15` is called once the world reaches t = 15 s with
/// the run's pid and folder (what it returns, e.g. a restarted node, lives until the run ends).
fn realtime_with<T>(domain: u16, prefix: &str, at15: impl FnOnce(u32, &Path) -> T) -> (f64, serde_json::Value) {
    let dir = KeptDir::new(prefix);
    let want = reference(&dir);
    let out = dir.path().join("run");
    let mut run =
        spawn_example(&out, domain, &["--mode", "realtime", "--debug", "--rate", "100", "--seed", "7"]).unwrap();
    wait_for_line(&out.join("logs/world.log"), &progress(15), Duration::from_secs(180)).unwrap();
    let _kept = at15(run.pid(), &out);
    let st = run
        .wait_until(Instant::now() + Duration::from_secs(300), "run_example.sh")
        .unwrap_or_else(|e| panic!("{e}\n{}", logs_tail(&out, 15)));
    assert!(st.success(), "the run failed ({st}):\n{}", logs_tail(&out, 15));
    let got = read_json(&out.join("summary.json")).unwrap();
    let g = num(&got, &["max_error_window"]).unwrap();
    let per_s = got["missed_per_second"].as_array().map(|a| a.len()).unwrap_or(0);
    eprintln!(
        "max error 40–45 s {g:.4e} = {:.3}× the reference {want:.4e}; missed {} agent-ticks (in {per_s} seconds), \
         late commands {}, inbox {}, latency {}",
        g / want,
        got["missed_deadlines"],
        got["late_commands"],
        got["inbox"],
        got["latency_ms"]
    );
    (g / want, got)
}

/// A follower stopped for 1.5 s (`kill -STOP`, then `-CONT`). rustdds 0.15.1 may end the
/// follower's DDS threads then (poll's EINTR after SIGCONT: formation_node::dds_watch): the node
/// says so and exits with an error, and the test restarts it as a supervisor would (a launch
/// file's `respawn`). Either way the run ends within 1.5× the reference.
#[test]
fn a_follower_stalled_for_1_5_s_recovers() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let (ratio, _) = realtime_with(37, "formation-recovery-stop-", |run, out| {
        let victim = wait_node(run, "agent_4", Duration::from_secs(5)).unwrap();
        let signal = |s: &str| {
            let st = Command::new("kill").arg(format!("-{s}")).arg(victim.pid.to_string()).status().unwrap();
            assert!(st.success(), "kill -{s} {}", victim.pid);
        };
        signal("STOP");
        std::thread::sleep(Duration::from_millis(1500));
        signal("CONT");
        eprintln!("follower 4 (pid {}) stopped for 1.5 s at world t = 15 s", victim.pid);
        let log = out.join("logs/agent_4.log");
        let end = Instant::now() + Duration::from_secs(5);
        while Instant::now() < end && proc_info(victim.pid).is_ok_and(|p| p.args == victim.args) {
            std::thread::sleep(Duration::from_millis(50));
        }
        if proc_info(victim.pid).is_ok_and(|p| p.args == victim.args) {
            eprintln!("follower 4 runs on (its DDS threads survived the stop)");
            return None;
        }
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        assert!(
            text.contains("ended: this node can no longer send or receive"),
            "follower 4 exited without saying why:\n{text}"
        );
        eprintln!("follower 4 exited: {}", text.lines().find(|l| l.contains("can no longer send")).unwrap_or_default());
        let restarted = respawn(&victim, &out.join("logs/agent_4.restarted.log")).unwrap();
        eprintln!("follower 4 restarted (pid {})", restarted.pid());
        Some(restarted)
    });
    assert!(ratio <= 1.5, "after a 1.5 s stall of follower 4 the error is {ratio:.3}× the reference");
}

#[test]
fn a_cpu_hog_for_5_s_is_survived() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    let (ratio, _) = realtime_with(38, "formation-recovery-hog-", |_, _| {
        // one busy thread per core, for 5 s: bounded, this test's own
        let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(2);
        let stop = Arc::new(AtomicBool::new(false));
        let hogs: Vec<_> = (0..cores)
            .map(|_| {
                let stop = stop.clone();
                std::thread::spawn(move || {
                    let mut x = 0u64;
                    while !stop.load(Ordering::Relaxed) {
                        x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                    }
                })
            })
            .collect();
        std::thread::sleep(Duration::from_secs(5));
        stop.store(true, Ordering::Relaxed);
        for h in hogs {
            h.join().unwrap();
        }
        eprintln!("{cores} busy threads for 5 s from world t = 15 s");
    });
    assert!(ratio <= 1.5, "after 5 s of a CPU hog on every core the error is {ratio:.3}× the reference");
}
