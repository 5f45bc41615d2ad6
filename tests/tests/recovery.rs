//! Recovery from a transient overload in realtime (issue 21), as processes: the paper example at
//! 100 Hz (release build, pipelined) with a stall of one follower (`kill -STOP` for 1.5 s), or with
//! a CPU hog on the machine (busy threads on every core for 5 s), both at t = 15 s. Each run must
//! end within 1.5× the error of the centralized reference over 40–45 s: the transient is survived,
//! not turned into a backlog the formation never leaves. What the runs shed and missed is printed
//! (not asserted: timings are the machine's). Run inside launch_scripts/netns.sh, one at a time,
//! after the release build of the nodes (`formation_tests::RELEASE_BUILD`; tools/test.sh makes it).
//!
//! Why release: the debug build's nine agents, world and planner take 1.2–1.35 cores of this
//! 2-core machine at 100 Hz, the release build 0.55. A load the test does not control (another
//! tenant on the host) then adds a sustained overload of its own, which is not the transient under
//! test: with one busy core of someone else's and no fault at all, the debug run ended at 1.87×
//! the reference (640 agent-ticks missed), the release run at 1.000× (26 missed). A CI run of the
//! debug test failed so (2.5×, 16 % of agent-ticks missed through the whole run) while it passed
//! here at 1.00× in 8 of 8 runs. The load of others is measured during every run
//! ([`formation_tests::load::LoadWatch`]) and printed; a run that misses its bound while others
//! took more than [`OTHERS_MAX`] cores is run once more (said so), a second miss fails.

use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use formation_tests::faults::*;
use formation_tests::load::{Load, LoadWatch};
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
/// Returns the error ratio to the reference and the load on the machine during the run.
fn realtime_with<T>(domain: u16, prefix: &str, at15: &impl Fn(u32, &Path) -> T) -> (f64, Option<Load>) {
    let dir = KeptDir::new(prefix);
    let want = reference(&dir);
    let out = dir.path().join("run");
    let watch = LoadWatch::start();
    let mut run =
        spawn_example(&out, domain, &["--mode", "realtime", "--release", "--rate", "100", "--seed", "7"]).unwrap();
    wait_for_line(&out.join("logs/world.log"), &progress(15), Duration::from_secs(180)).unwrap();
    let kept = at15(run.pid(), &out);
    let st = run
        .wait_until(Instant::now() + Duration::from_secs(300), "run_example.sh")
        .unwrap_or_else(|e| panic!("{e}\n{}", logs_tail(&out, 15)));
    drop(kept);
    let load = watch.stop();
    assert!(st.success(), "the run failed ({st}):\n{}", logs_tail(&out, 15));
    let got = read_json(&out.join("summary.json")).unwrap();
    let g = num(&got, &["max_error_window"]).unwrap();
    let per_s: Vec<u64> =
        got["missed_per_second"].as_array().map(|a| a.iter().filter_map(|v| v.as_u64()).collect()).unwrap_or_default();
    let before: u64 = per_s.iter().take(15).sum();
    eprintln!(
        "max error 40–45 s {g:.4e} = {:.3}× the reference {want:.4e}; missed {} agent-ticks ({before} before t = 15 s, \
         in {} seconds of {}), late commands {}, inbox {}, latency {}; load {}",
        g / want,
        got["missed_deadlines"],
        per_s.iter().filter(|&&n| n > 0).count(),
        per_s.len(),
        got["late_commands"],
        got["inbox"],
        got["latency_ms"],
        load.map_or("not measured (/proc unreadable)".to_string(), |l| l.to_string())
    );
    (g / want, load)
}

/// Above this load of other tenants (cores: other processes plus the hypervisor's steal) a run
/// that misses its bound is run once more: it cannot tell recovery from that load.
const OTHERS_MAX: f64 = 0.25;

/// `at15`'s transient is survived: the run ends within 1.5× the reference. A run that misses
/// the bound while others loaded the machine (more than [`OTHERS_MAX`]) is said and run once
/// more; a second miss fails, naming the load. A miss on a machine that was ours fails at once.
fn recovers<T>(domain: u16, prefix: &str, what: &str, at15: impl Fn(u32, &Path) -> T) {
    for attempt in 1..=2 {
        let (ratio, load) = realtime_with(domain, prefix, &at15);
        if ratio <= 1.5 {
            return;
        }
        let loaded = load.is_some_and(|l| l.others() > OTHERS_MAX);
        let said = load.map_or("load not measured".to_string(), |l| l.to_string());
        assert!(attempt == 1 && loaded, "after {what} the error is {ratio:.3}× the reference (bound 1.5×); {said}");
        eprintln!(
            "after {what} the error is {ratio:.3}× the reference, but other tenants loaded the machine ({said}; \
             more than {OTHERS_MAX} cores): the run cannot tell recovery from that load, running it again"
        );
    }
}

/// A follower stopped for 1.5 s (`kill -STOP`, then `-CONT`). rustdds 0.15.1 may end the
/// follower's DDS threads then (poll's EINTR after SIGCONT: formation_node::dds_watch): the node
/// says so and exits with an error, and the test restarts it as a supervisor would (a launch
/// file's `respawn`). Either way the run ends within 1.5× the reference.
#[test]
fn a_follower_stalled_for_1_5_s_recovers() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    recovers(37, "formation-recovery-stop-", "a 1.5 s stall of follower 4", |run, out| {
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
}

#[test]
fn a_cpu_hog_for_5_s_is_survived() {
    assert_eq!(std::env::var("FORMATION_NETNS").as_deref(), Ok("1"), "run inside launch_scripts/netns.sh");
    recovers(38, "formation-recovery-hog-", "5 s of a CPU hog on every core", |_, _| {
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
}

/// Issue 21, above capacity: `formation generate 21 --seed 1` at 150 Hz, more than this machine's
/// two cores sustain (without the rate step 65 % of the agent-ticks were missed, docs/DESIGN.md),
/// with `--supervise --rate-adapt`. The supervisor's rule must step the rate down (an announced
/// switch, summary.json `rate_changes`), the run must stay bounded — sense→act p99 within 10
/// periods of the slowest rate it ran at — and end within 1.5× the error of the centralized
/// reference with the same rate steps (`formation simulate --reconfigure` with `rates:`) at
/// t = 45 s (the 40–45 s window is printed). A miss under others' load is run once more, as
/// [`recovers`] does.
#[test]
fn a_team_started_above_its_capacity_steps_its_rate_down_and_keeps_its_formation() {
    for attempt in 1..=2 {
        let dir = KeptDir::new("formation-recovery-rate-");
        let f = dir.path().join("gen21.yaml");
        formation(&["generate", "21", "--seed", "1", "--out", f.to_str().unwrap()]).unwrap();
        let out = dir.path().join("run");
        let watch = LoadWatch::start();
        let args = [
            "--mode",
            "realtime",
            "--release",
            "--formation",
            f.to_str().unwrap(),
            "--rate",
            "150",
            "--seed",
            "7",
            "--duration",
            "45",
            "--supervise",
            "--rate-adapt",
        ];
        let mut run = spawn_example(&out, 61, &args).unwrap();
        let st = run
            .wait_until(Instant::now() + Duration::from_secs(300), "run_example.sh")
            .unwrap_or_else(|e| panic!("{e}\n{}", logs_tail(&out, 15)));
        let load = watch.stop();
        assert!(st.success(), "the run failed ({st}):\n{}", logs_tail(&out, 15));
        let got = read_json(&out.join("summary.json")).unwrap();
        let changes = got["rate_changes"].as_array().cloned().unwrap_or_default();
        assert!(!changes.is_empty(), "no rate step at 150 Hz: {}", logs_tail(&out, 15));
        let first = &changes[0];
        assert!(first["to_hz"].as_f64().unwrap() < 150.0, "the first step is down: {first}");
        let slowest = changes.iter().filter_map(|c| c["to_hz"].as_f64()).fold(150.0, f64::min);
        let p99 = num(&got, &["latency_ms", "p99"]).unwrap();
        assert!(p99 <= 10.0 * 1e3 / slowest, "sense→act p99 {p99} ms: more than 10 periods of {slowest} Hz");
        // the reference at the rates the team ran at: the same file at 150 Hz from the same
        // initial seed, with the recorded steps
        let text = std::fs::read_to_string(&f).unwrap();
        assert!(text.contains("control_rate: 100") && text.contains("random: { seed: 1,"), "{text}");
        let f150 = dir.path().join("gen21_150.yaml");
        std::fs::write(
            &f150,
            text.replace("control_rate: 100", "control_rate: 150").replace("random: { seed: 1,", "random: { seed: 7,"),
        )
        .unwrap();
        let mut sched = String::from("rates:\n");
        for c in &changes {
            let divisor = (150.0 / c["to_hz"].as_f64().unwrap()).round();
            sched += &format!("  - {{ divisor: {divisor}, switch_at_tick: {} }}\n", c["tick"]);
        }
        let sched_path = dir.path().join("schedule.yaml");
        std::fs::write(&sched_path, &sched).unwrap();
        let refdir = dir.path().join("reference");
        formation(&[
            "simulate",
            f150.to_str().unwrap(),
            "--reconfigure",
            sched_path.to_str().unwrap(),
            "--duration",
            "45",
            "--out",
            refdir.to_str().unwrap(),
        ])
        .unwrap();
        let reference = read_json(&refdir.join("summary.json")).unwrap();
        let (want, want_end) =
            (num(&reference, &["max_error_window"]).unwrap(), num(&reference, &["error_at", "end"]).unwrap());
        let (g, g_end) = (num(&got, &["max_error_window"]).unwrap(), num(&got, &["error_at", "end"]).unwrap());
        let said = load.map_or("load not measured".to_string(), |l| l.to_string());
        eprintln!(
            "above capacity: {sched}error at the end {g_end:.4e} = {:.3}x the reference at those rates {want_end:.4e}; \
             max over 40-45 s {:.3}x ({g:.4e}, {want:.4e}); missed {} agent-ticks, per second {}; latency {}; load {said}",
            g_end / want_end,
            g / want,
            got["missed_deadlines"],
            got["missed_per_second"],
            got["latency_ms"]
        );
        // the run *ends* within 1.5x (issue 21): a step late in the run leaves its transient in
        // the 40-45 s window, which says when the rule acted, not whether the team recovered
        if g_end / want_end <= 1.5 {
            return;
        }
        let loaded = load.is_some_and(|l| l.others() > OTHERS_MAX);
        assert!(
            attempt == 1 && loaded,
            "above capacity the error at the end is {:.3}x the reference (bound 1.5x); {said}",
            g_end / want_end
        );
        eprintln!("other tenants loaded the machine ({said}): running it again");
    }
}
