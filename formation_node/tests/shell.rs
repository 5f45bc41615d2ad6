//! NodeShell end to end (inside netns.sh): sim time from /clock, remapped topics between two
//! nodes in one process, the shutdown token; and SIGTERM on the `demo_node` example process.

use std::{
    io::Read,
    process::Stdio,
    time::{Duration, Instant},
};

use formation_msgs::{builtin_interfaces::Time, geometry_msgs::Twist, rosgraph_msgs::Clock};
use formation_node::{clock, qos, shell::ShellOptions, NodeShell};
use formation_testkit::netns;

const T: Duration = Duration::from_secs(20);

fn opts() -> ShellOptions {
    ShellOptions { signal_handlers: false, ..Default::default() }
}

#[test]
fn sim_clock_and_remaps() {
    if netns::rerun_test_inside("sim_clock_and_remaps", &[("ROS_DOMAIN_ID", "23")], Duration::from_secs(120)).unwrap() {
        return;
    }
    let rt = tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build().unwrap();
    rt.block_on(async {
        let mut world = NodeShell::start_with("world_node", "/", ["w"], opts()).unwrap();
        assert!(!world.use_sim_time());
        let wall = world.now();
        assert!(clock::secs(wall) > 1.6e9, "wall time is epoch time");

        let mut agent = NodeShell::start_with(
            "agent_node",
            "/",
            ["a", "--ros-args", "-r", "__ns:=/agent_3", "-p", "use_sim_time:=true", "-r", "cmd_vel:=/robot/cmd_vel"],
            opts(),
        )
        .unwrap();
        assert_eq!(agent.fully_qualified_name(), "/agent_3/agent_node");
        assert!(agent.use_sim_time());
        assert_eq!(agent.now().to_nanos(), 0, "sim time is zero before the first /clock");
        assert_eq!(agent.resolve_topic("cmd_vel").unwrap(), "/robot/cmd_vel");

        // /clock from the world; the agent's clock follows.
        let clock_pub = world.publisher::<Clock>("/clock", qos::clock()).unwrap();
        let c = agent.clock().clone();
        let waiter = tokio::spawn(async move {
            c.wait_until(clock::add(formation_node::ROSTime::from_nanos(0), Duration::from_secs(10))).await
        });
        let t0 = Instant::now();
        let mut sim = 5.0;
        let mut first_seen = None;
        while !waiter.is_finished() {
            assert!(t0.elapsed() < T, "agent's sim clock did not reach 10 s (now {:?})", agent.now());
            clock_pub.publish(Clock { clock: Time::from_secs_f64(sim) }).unwrap();
            if first_seen.is_none() && agent.clock().is_running() {
                first_seen = Some(t0.elapsed());
                let now = clock::secs(agent.now());
                // (the clock's nanoseconds read back as seconds may exceed the published f64 by
                // an ulp: 7.5 came back as 7.500000000000001 once)
                assert!((5.0 - 1e-9..=sim + 1e-9).contains(&now), "sim now {now}, latest published {sim}");
            }
            sim += 0.5;
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
        waiter.await.unwrap().unwrap();
        assert!(clock::secs(agent.now()) >= 10.0);
        eprintln!(
            "first /clock seen {:?} after the first publish; sim 10 s reached after {:?}",
            first_seen,
            t0.elapsed()
        );

        // Remapped relative topic: agent's cmd_vel -> /robot/cmd_vel.
        let sub = world.subscription::<Twist>("/robot/cmd_vel", qos::control()).unwrap();
        let cmd = agent.publisher::<Twist>("cmd_vel", qos::control()).unwrap();
        let t1 = Instant::now();
        tokio::time::timeout(T, agent.wait_for_subscription(&cmd)).await.expect("cmd_vel subscription never matched");
        let mut tw = Twist::default();
        tw.linear.x = 0.25;
        tw.angular.z = -1.0;
        cmd.publish(tw).unwrap();
        let (got, _) = tokio::time::timeout(T, sub.async_take()).await.expect("no Twist on /robot/cmd_vel").unwrap();
        assert_eq!(got, tw);
        eprintln!("remapped cmd_vel matched+delivered in {:?}", t1.elapsed());

        // Shutdown token.
        let tok = agent.shutdown_token();
        assert!(!tok.is_triggered());
        let w = tok.clone();
        let h = tokio::spawn(async move { w.wait().await });
        tok.trigger();
        tokio::time::timeout(T, h).await.unwrap().unwrap();

        drop(sub);
        drop(cmd);
        drop(clock_pub);
        agent.shutdown().await.unwrap();
        world.shutdown().await.unwrap();
    });
}

#[test]
fn bad_arguments_are_errors() {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async {
        let e = NodeShell::start_with("n", "/", ["x", "--ros-args", "-p", "use_sim_time:=1"], opts()).err().unwrap();
        assert!(e.to_string().contains("use_sim_time") && e.to_string().contains("bool"), "{e}");
        let e = NodeShell::start_with("n", "/", ["x", "--ros-args", "--params-file", "/no/such.yaml"], opts())
            .err()
            .unwrap();
        assert!(e.to_string().contains("/no/such.yaml"), "{e}");
        let e = NodeShell::start_with("bad-name", "/", ["x"], opts()).err().unwrap();
        assert!(e.to_string().contains("bad-name"), "{e}");
    });
    // outside a runtime
    let e = NodeShell::start_with("n", "/", ["x"], opts()).err().unwrap();
    assert!(e.to_string().contains("tokio runtime"), "{e}");
}

#[test]
fn sigterm_shuts_the_example_down_cleanly() {
    if netns::rerun_test_inside("sigterm_shuts_the_example_down_cleanly", &[], Duration::from_secs(120)).unwrap() {
        return;
    }
    let exe = std::env::current_exe().unwrap();
    let demo = exe.parent().unwrap().parent().unwrap().join("examples/demo_node");
    assert!(demo.exists(), "{} not built (cargo test builds examples)", demo.display());
    let mut child = std::process::Command::new(&demo)
        .args(["--ros-args", "-r", "__ns:=/agent_9", "-p", "rate:=50.0"])
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    struct Kill(std::process::Child);
    impl Drop for Kill {
        fn drop(&mut self) {
            if let Ok(None) = self.0.try_wait() {
                let _ = self.0.kill();
            }
            let _ = self.0.wait();
        }
    }
    let mut err = child.stderr.take().unwrap();
    let mut child = Kill(child);
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    std::thread::sleep(Duration::from_millis(700));
    assert!(child.0.try_wait().unwrap().is_none(), "demo_node exited early");
    let pid = child.0.id().to_string();
    let t0 = Instant::now();
    assert!(std::process::Command::new("kill").args(["-TERM", &pid]).status().unwrap().success());
    let status = loop {
        if let Some(st) = child.0.try_wait().unwrap() {
            break st;
        }
        assert!(t0.elapsed() < T, "demo_node did not exit within {T:?} after SIGTERM");
        std::thread::sleep(Duration::from_millis(10));
    };
    let stderr = reader.join().unwrap();
    eprintln!("--- demo_node stderr ---\n{stderr}--- exit {status} after {:?} ---", t0.elapsed());
    assert!(status.success(), "{status}");
    assert!(stderr.contains("demo_node up as /agent_9/demo_node (cmd_vel -> /agent_9/cmd_vel)"), "{stderr}");
    assert!(stderr.contains("SIGTERM received"), "{stderr}");
    assert!(stderr.contains("clean shutdown"), "{stderr}");
    assert!(!stderr.contains("Cannot remove") && !stderr.contains("ERROR"), "spurious errors at shutdown:\n{stderr}");
}
