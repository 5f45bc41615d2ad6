//! Faults in a running formation (issue 9), measured from outside the nodes: the world's
//! trajectory.csv says when a robot stopped (zero command) or kept a frozen command, and when
//! every error was back under 1e-2. Realtime runs at 100 Hz (timings carry the machine-load
//! caveat); run one at a time (`--test-threads=1`), inside launch_scripts/netns.sh.

use std::time::{Duration, Instant};

use formation_tests::faults::*;
use formation_tests::*;

/// Nodes left without their run_example.sh: stopped (SIGTERM, then SIGKILL) when dropped.
struct Orphans(Vec<Proc>);

impl Drop for Orphans {
    fn drop(&mut self) {
        // only the processes we recorded, still running the same command (never a reused pid)
        self.0.retain(|p| proc_info(p.pid).is_ok_and(|now| now.args == p.args));
        for p in &self.0 {
            let _ = std::process::Command::new("kill").arg("-TERM").arg(p.pid.to_string()).status();
        }
        std::thread::sleep(Duration::from_secs(2));
        for p in &self.0 {
            let _ = std::process::Command::new("kill")
                .arg("-KILL")
                .arg(p.pid.to_string())
                .stderr(std::process::Stdio::null())
                .status();
        }
    }
}

struct Outcome {
    dir: KeptDir,
    traj: Trajectory,
    summary: serde_json::Value,
    console: String,
}

/// A realtime run of `duration` s; `name` (a run_example.sh log name: agent_5, leader_1, planner,
/// world) is killed with SIGKILL when the world reaches t = `kill_at` and started again, with the
/// same command line, at t = `restart_at`.
fn kill_and_restart(domain: u16, name: &str, kill_at: u32, restart_at: u32, duration: u32) -> Outcome {
    let dir = KeptDir::new("formation-faults-");
    let out = dir.path().join("run");
    let d = duration.to_string();
    let mut run = spawn_example(
        &out,
        domain,
        &["--mode", "realtime", "--debug", "--rate", "100", "--seed", "7", "--duration", &d],
    )
    .unwrap();
    let world_log = out.join("logs/world.log");
    wait_for_line(&world_log, &progress(kill_at), Duration::from_secs(120)).unwrap();
    let victim = wait_node(run.pid(), name, Duration::from_secs(5)).unwrap();
    let all = nodes_of_run(run.pid());
    if name == "world" {
        // run_example.sh ends the run (and every node) when the world exits: take it out of the
        // way first (SIGKILL: its clean-up trap does not run), the nodes keep running
        let script = proc_info(run.pid()).unwrap();
        kill9(&script).unwrap();
    }
    let _others = Orphans(if name == "world" {
        all.into_iter().filter(|(n, _)| n != name).map(|(_, p)| p).collect()
    } else {
        Vec::new()
    });
    kill9(&victim).unwrap();
    eprintln!("{name} (pid {}) killed at world t = {kill_at} s", victim.pid);
    let restart_log = out.join(format!("logs/{name}.restarted.log"));
    let mut restarted = if name == "world" {
        // the world is the clock: wait the same 5 s of wall time
        std::thread::sleep(Duration::from_secs((restart_at - kill_at) as u64));
        respawn(&victim, &restart_log).unwrap()
    } else {
        wait_for_line(&world_log, &progress(restart_at), Duration::from_secs(60)).unwrap();
        respawn(&victim, &restart_log).unwrap()
    };
    eprintln!("{name} restarted (pid {})", restarted.pid());
    let limit = Instant::now() + Duration::from_secs(duration as u64 + 120);
    if name == "world" {
        // the restarted world runs the whole scenario again and ends the run
        let st = restarted.wait_until(limit, "restarted world").unwrap();
        assert!(st.success(), "restarted world failed: {}", std::fs::read_to_string(&restart_log).unwrap_or_default());
        run.stop();
    } else {
        let st = run.wait_until(limit, "run_example.sh").unwrap();
        assert!(
            st.success(),
            "the run failed: {}",
            std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default()
        );
    }
    let console = std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default();
    let traj = Trajectory::read(&out.join("trajectory.csv")).unwrap();
    let summary = read_json(&out.join("summary.json")).unwrap();
    Outcome { dir, traj, summary, console }
}

fn log_of(o: &Outcome, name: &str) -> String {
    std::fs::read_to_string(o.dir.path().join(format!("run/logs/{name}.log"))).unwrap_or_default()
}

/// Nobody but the victim died, nobody panicked.
fn nothing_else_crashed(o: &Outcome, victim: &str) {
    for line in o.console.lines().filter(|l| l.contains("exited early")) {
        assert!(line.contains(victim), "another process died: {line}\n{}", o.console);
    }
    let logs = std::fs::read_dir(o.dir.path().join("run/logs")).unwrap();
    for e in logs.flatten() {
        let text = std::fs::read_to_string(e.path()).unwrap_or_default();
        assert!(!text.contains("panicked"), "{} panicked:\n{text}", e.path().display());
    }
}

/// Watchdog timeout of the agents (agent_node / leader_node parameter `watchdog_timeout`,
/// default 5 control periods at 100 Hz).
const WATCHDOG_S: f64 = 0.05;

/// What the fault did, from the trajectory: when `victim`'s command froze, when each of
/// `stopped` went to zero, when the victim moved again, when the error settled under 1e-2.
fn measure_stop_and_recovery(o: &Outcome, victim: u32, stopped: &[u32], kill_at: f64, restart_at: f64) -> (f64, f64) {
    let tr = &o.traj;
    // the world holds a dead agent's last command until its base's cmd_vel_timeout (0.5 s)
    // stops it: a freeze is a constant velocity for 0.3 s
    let frozen = tr
        .frozen_from(victim, kill_at - 1.0, 0.3)
        .unwrap()
        .unwrap_or_else(|| panic!("agent {victim}'s command never froze after {kill_at} s"));
    let mut worst_stop: f64 = 0.0;
    for &k in stopped {
        let stop = tr.stopped_from(k, frozen - 0.5, 1.0, 1e-9).unwrap().unwrap_or_else(|| {
            let log = log_of(o, &format!("agent_{k}"));
            let tail: Vec<&str> = log.lines().filter(|l| l.contains("WARN")).take(20).collect();
            panic!(
                "agent {k} never went to a zero command after agent {victim} died at {frozen:.2} s; its log:\n{}",
                tail.join("\n")
            )
        });
        let dt = stop - frozen;
        eprintln!("  agent {k}: zero command {:.0} ms after agent {victim}'s last command", dt * 1e3);
        worst_stop = worst_stop.max(dt);
    }
    // it moves again (re-joined) after the restart, and the error settles
    let a = tr.index(victim).unwrap();
    let back = (0..tr.t.len() - 2)
        .find(|&r| {
            tr.t[r] > restart_at - 1.0 && {
                let (v, w) = (tr.velocity(r, a), tr.velocity(r + 1, a));
                v.iter().zip(&w).any(|(x, y)| (x - y).abs() > 1e-9 * (1.0 + x.abs()))
            }
        })
        .map(|r| tr.t[r])
        .unwrap_or_else(|| panic!("agent {victim} never commanded again after its restart"));
    let settled = tr.settled_below(1e-2, back).unwrap_or_else(|| {
        panic!(
            "error never back under 1e-2 after the restart at {back:.2} s; at the end {:.3e}",
            tr.max_error(tr.t.len() - 1)
        )
    });
    eprintln!(
        "  agent {victim}: frozen at {frozen:.2} s, moving again at {back:.2} s; max error before the fault {:.3e}, during {:.3e}; every error < 1e-2 again {:.2} s after it re-joined",
        tr.max_error_between(kill_at - 5.0, frozen),
        tr.max_error_between(frozen, back),
        settled - back
    );
    (worst_stop, settled - back)
}

/// kill -9 follower 5 at t = 15 s: every follower that depends on it (all of them, through the
/// sweep) goes to a zero command within the watchdog timeout (+ one tick and the transport);
/// the leaders keep moving; restarted at t = 20 s it re-joins and the errors settle under 1e-2.
///
/// The restarted follower is replayed seconds of its topics' history (a RustDDS reliable writer
/// keeps every sample its dead reader never acknowledged): it must reject it as old (the world's
/// clock) and never take it for a world restart.
#[test]
fn follower_killed_and_restarted() {
    let o = kill_and_restart(31, "agent_5", 15, 20, 60);
    let s = sensing_of(&paper_example()).unwrap();
    let down = downstream(&s, 5);
    eprintln!("follower 5 killed; downstream {down:?}");
    let (stop, recover) = measure_stop_and_recovery(&o, 5, &down, 15.0, 20.0);
    for l in [1, 2] {
        assert!(o.traj.stopped_from(l, 15.0, 1.0, 1e-9).unwrap().is_none_or(|t| t > 20.0), "leader {l} stopped");
    }
    assert!(
        stop <= WATCHDOG_S + 0.1,
        "zero command {:.0} ms after the fault (watchdog {:.0} ms)",
        stop * 1e3,
        WATCHDOG_S * 1e3
    );
    // 3.4-21.7 s measured on the shared machine; more than 25 s once in a CI run (the run was
    // 45 s then): the run now lasts 60 s, and recovery must come within 37 s of the re-join
    assert!(recover < 37.0, "recovery took {recover:.1} s");
    nothing_else_crashed(&o, "agent_5");
    // its base's cmd_vel_timeout (world_node, 0.5 s) stopped the dead follower: it stands still
    // from then until its restart, and it is the one base stopped so (the others stood still)
    let frozen = o.traj.frozen_from(5, 14.0, 0.3).unwrap().unwrap();
    let still = o.traj.stopped_from(5, frozen, 1.0, 1e-9).unwrap().expect("the dead follower 5 never stopped");
    eprintln!("  agent 5: its last command held from {frozen:.2} s, its base stopped at {still:.2} s");
    assert!((still - frozen - 0.5).abs() <= 0.05, "stopped {:.3} s after its last command", still - frozen);
    let stops = o.summary["cmd_timeouts"].as_array().cloned().unwrap_or_default();
    assert!(
        stops.len() == 1 && stops[0]["agent"] == 5 && stops[0]["resumed_t"].as_f64().is_some_and(|t| t > 20.0),
        "summary.json cmd_timeouts: {stops:?}"
    );
    assert!(log_of(&o, "agent_4").contains("safe stop"), "agent 4 did not say it stopped");
    assert!(log_of(&o, "agent_4").contains("resumed"), "agent 4 did not say it resumed");
    let restarted = log_of(&o, "agent_5.restarted");
    assert!(
        !restarted.contains("new session"),
        "the restarted follower took the replayed history for a world restart:\n{restarted}"
    );
    eprintln!("summary: {}", o.summary);
}

/// kill -9 leader 1 at 15 s: the followers that depend on it stop within the watchdog timeout,
/// leader 2 keeps going; restarted at 20 s the formation settles again.
#[test]
fn leader_killed_and_restarted() {
    let o = kill_and_restart(32, "leader_1", 15, 20, 60);
    let s = sensing_of(&paper_example()).unwrap();
    let down = downstream(&s, 1);
    eprintln!("leader 1 killed; downstream {down:?}");
    let (stop, recover) = measure_stop_and_recovery(&o, 1, &down, 15.0, 20.0);
    assert!(o.traj.stopped_from(2, 15.0, 1.0, 1e-9).unwrap().is_none_or(|t| t > 20.0), "leader 2 stopped");
    assert!(stop <= WATCHDOG_S + 0.1, "zero command {:.0} ms after the fault", stop * 1e3);
    // 3.4-21.7 s measured on the shared machine; more than 25 s once in a CI run (the run was
    // 45 s then): the run now lasts 60 s, and recovery must come within 37 s of the re-join
    assert!(recover < 37.0, "recovery took {recover:.1} s");
    nothing_else_crashed(&o, "leader_1");
}

/// kill -9 the planner at 15 s: the leaders hold the last maneuver state (nothing stops); the
/// planner restarted at 20 s resumes its timeline at the clock's time; the leaders catch up with
/// it over twice the outage (leader_node::LeaderStep), without a jump of their speed.
#[test]
fn planner_killed_and_restarted() {
    let o = kill_and_restart(33, "planner", 15, 20, 35);
    let tr = &o.traj;
    for k in tr.ids.clone() {
        assert!(tr.stopped_from(k, 14.0, 1.0, 1e-9).unwrap().is_none(), "agent {k} stopped while the planner was away");
    }
    // the leaders' commands stay bounded (no jump): speed from the trajectory, before vs after
    let speed = |r: usize, a: usize| {
        let v = tr.velocity(r, a);
        (v[0] * v[0] + v[1] * v[1]).sqrt()
    };
    let max_speed = |a: f64, b: f64, k: u32| {
        let i = tr.index(k).unwrap();
        (0..tr.t.len() - 1).filter(|&r| tr.t[r] >= a && tr.t[r] <= b).map(|r| speed(r, i)).fold(0.0, f64::max)
    };
    for l in [1, 2] {
        let before = max_speed(5.0, 15.0, l);
        let around = max_speed(19.0, 25.0, l);
        eprintln!("  leader {l}: max speed 5-15 s {before:.3} m/s, 19-25 s (planner back) {around:.3} m/s");
        assert!(
            around <= 3.0 * before + 0.5,
            "leader {l} jumped when the planner came back: {around:.3} m/s vs {before:.3}"
        );
    }
    let leader = log_of(&o, "leader_1");
    assert!(leader.contains("holding"), "leader 1 did not say it holds the maneuver state:\n{leader}");
    let end = tr.max_error(tr.t.len() - 1);
    eprintln!("  max error at the end {end:.3e}; summary {}", o.summary);
    assert!(end < 0.1, "did not settle after the planner came back: {end:.3e}");
    nothing_else_crashed(&o, "planner");
}

/// kill -9 the world at 10 s and start it again 2 s later: the agents see its /clock jump back
/// (a new session: followers reset their step windows, leaders forget the old session's commands
/// and planner samples), answer its tick 0 at once (the restarted world waits for it, up to
/// startup_timeout = 90 s) and the new run converges as a fresh one.
#[test]
fn world_killed_and_restarted() {
    let o = kill_and_restart(34, "world", 10, 12, 20);
    let e10 = num(&o.summary, &["error_at", "10"]).unwrap();
    eprintln!("restarted world: error at 10 s {e10:.3e}; summary {}", o.summary);
    // a fresh realtime run has 1.6e-3 at 10 s on an idle machine, up to ~1e-2 under load; agents
    // that did not follow the new world would be metres off (6.2 m at t = 0)
    assert!(e10 < 5e-2, "the agents did not follow the restarted world: {e10:.3e}");
    assert!(log_of(&o, "agent_4").contains("new session"), "agent 4 did not notice the world restart");
    assert!(log_of(&o, "leader_1").contains("new session"), "leader 1 did not notice the world restart");
    let world = std::fs::read_to_string(o.dir.path().join("run/logs/world.restarted.log")).unwrap_or_default();
    assert!(
        !world.contains("not every agent answered tick 0"),
        "the restarted world waited for tick 0's answers:\n{world}"
    );
}

/// Lockstep with the planner killed for good at t = 5 s: the world waits for its samples
/// `dead_agent_timeout` s in total (3 s here), declares it lost (summary `planner_lost`) and no
/// longer waits for it. The leaders, which in lockstep wait for the planner's sample of every
/// fix, are declared dead the same way (and the followers, which wait for the leaders' sweep
/// messages), and the run ends. Before, every remaining tick cost one
/// step timeout: 1500 ticks × 1 s here, 25 minutes.
#[test]
fn lockstep_planner_lost_for_good_the_run_ends() {
    let dir = KeptDir::new("formation-faults-");
    let out = dir.path().join("run");
    let args = ["--mode", "lockstep", "--rate", "100", "--seed", "7", "--duration", "20", "--step-timeout", "1"];
    let mut run = spawn_example(&out, 36, &[&args[..], &["--world-param", "dead_agent_timeout:=3"]].concat()).unwrap();
    wait_for_line(&out.join("logs/world.log"), &progress(5), Duration::from_secs(120)).unwrap();
    let planner = wait_node(run.pid(), "planner", Duration::from_secs(5)).unwrap();
    kill9(&planner).unwrap();
    eprintln!("planner (pid {}) killed at world t = 5 s", planner.pid);
    let started = Instant::now();
    let st = run.wait_until(Instant::now() + Duration::from_secs(300), "run_example.sh").unwrap_or_else(|e| {
        panic!("{e}\n{}", logs_tail(&out, 15));
    });
    let console = std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default();
    let s = read_json(&out.join("summary.json")).unwrap_or_else(|e| panic!("{e}: {st}\n{console}"));
    eprintln!(
        "ended {:.1} s after the kill ({st}); planner_lost {}, dead_agents {}, step_timeouts {}",
        started.elapsed().as_secs_f64(),
        s["planner_lost"],
        s["dead_agents"],
        s["step_timeouts"]
    );
    let lost = s["planner_lost"].as_array().expect("summary planner_lost");
    assert_eq!(lost.len(), 1, "{s}");
    let (t, waited) = (lost[0]["t"].as_f64().unwrap(), lost[0]["waited_s"].as_f64().unwrap());
    assert!((5.0..=5.5).contains(&t), "declared lost at t = {t}, killed at 5 s");
    assert!((3.0..4.0).contains(&waited), "waited {waited} s for it (dead_agent_timeout 3 s, timeouts of 1 s)");
    let dead: Vec<u64> = s["dead_agents"].as_array().unwrap().iter().filter_map(|d| d["agent"].as_u64()).collect();
    // the leaders wait for the planner's samples in lockstep, the followers for the leaders' sweep
    assert!(dead.contains(&1) && dead.contains(&2), "the leaders were not declared dead: {s}");
    // every wait is bounded: the planner's 3 s and each leader's 3 s, in timeouts of 1 s
    let timeouts = s["step_timeouts"].as_u64().unwrap();
    assert!(timeouts <= 12, "{timeouts} step timeouts: the lost planner is still waited for");
    let world = std::fs::read_to_string(out.join("logs/world.log")).unwrap();
    assert!(world.contains("the planner declared lost at t = "), "{world}");
}
