//! A minimal node on `NodeShell`: publishes a ManeuverState (latched) and a Twist on `cmd_vel`
//! (relative: remappable) at 10 Hz until SIGINT/SIGTERM, then shuts down cleanly.
//!
//!   launch_scripts/netns.sh cargo run -p formation_node --example demo_node -- \
//!       --ros-args -r __ns:=/agent_3 -p rate:=10.0 --log-level debug

use formation_msgs::{geometry_msgs::Twist, msg::ManeuverState, std_msgs::Header};
use formation_node::{qos, ros_info, NodeShell};

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() {
    if let Err(e) = run().await {
        eprintln!("demo_node: {e}");
        std::process::exit(1);
    }
}

async fn run() -> formation_node::Result<()> {
    let mut shell = NodeShell::start("demo_node", "/", std::env::args())?;
    let rate = shell.params().get_f64_or("rate", 10.0)?;
    if !(rate > 0.0 && rate.is_finite()) {
        return Err(formation_node::Error::ParamType {
            name: "rate".into(),
            expected: "positive double",
            found: rate.to_string(),
            source_desc: formation_node::ParamSource::CommandLine,
        });
    }
    let state_pub = shell.publisher::<ManeuverState>("/formation/maneuver", qos::latched())?;
    let cmd_pub = shell.publisher::<Twist>("cmd_vel", qos::control())?;
    ros_info!(
        shell,
        "demo_node up as {} (cmd_vel -> {}), {rate} Hz",
        shell.fully_qualified_name(),
        shell.resolve_topic("cmd_vel")?
    );
    let token = shell.shutdown_token();
    let mut tick = tokio::time::interval(std::time::Duration::from_secs_f64(1.0 / rate));
    let mut n = 0u64;
    loop {
        tokio::select! {
            _ = token.wait() => break,
            _ = tick.tick() => {
                n += 1;
                let st = ManeuverState { header: Header::new(shell.now_msg(), "world"), s: [1.0; 3], ..Default::default() };
                if let Err(e) = state_pub.publish(st) { log::warn!("publish state: {e:?}"); }
                let mut tw = Twist::default();
                tw.linear.x = n as f64;
                if let Err(e) = cmd_pub.publish(tw) { log::warn!("publish cmd_vel: {e:?}"); }
            }
        }
    }
    ros_info!(shell, "stopping after {n} ticks");
    drop(state_pub);
    drop(cmd_pub);
    shell.shutdown().await?;
    eprintln!("demo_node: clean shutdown");
    Ok(())
}
