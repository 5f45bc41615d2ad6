//! A participant that tries to read and steer a running formation (DDS Security tests, issue 20).
//! It is a formation_node node, so `ROS_SECURITY_*` decide what it is: no variables, an
//! unauthenticated participant; a forged keystore (`tools/make_keystore.sh --rogue`), a
//! certificate of another identity CA; an enclave of the formation's keystore
//! (`ROS_SECURITY_ENCLAVE_OVERRIDE=/agent_4/agent_node`), a genuine identity without the
//! permission.
//!
//! `intruder SECONDS [--goal] [--sweep-as K] [--until N]`: for SECONDS s it counts what it
//! receives on `/formation/state`, `/agent_3/relative` and `/clock` (`--until N`: it stops as soon
//! as it has N states and N clocks, the genuine operator's control); `--goal` publishes a collapsing
//! ManeuverGoal (s = 0.5, 0.5, 1) every 0.5 s; `--sweep-as K` publishes a SweepMessage on
//! `/agent_K/sweep/velocity` every 0.1 s. Prints one line
//! `intruder: state=N relative=N clock=N goals=N sweeps=N`; a publisher its permissions refuse is
//! `intruder: REFUSED ...` and exit status 3.

use std::time::Duration;

use anyhow::{Context as _, Result};
use formation_msgs::msg::{FormationState, ManeuverGoal, RelativeStates, SweepMessage};
use formation_msgs::rosgraph_msgs::Clock as ClockMsg;
use formation_node::{qos, NodeShell, Subscription};
use futures::{stream::LocalBoxStream, StreamExt};

struct Opts {
    seconds: f64,
    goal: bool,
    sweep_as: Option<u32>,
    until: Option<u64>,
}

fn opts(args: &[String]) -> Result<Opts> {
    let seconds = args.get(1).context("usage: intruder SECONDS [--goal] [--sweep-as K] [--until N]")?.parse()?;
    let mut o = Opts { seconds, goal: false, sweep_as: None, until: None };
    let mut i = 2;
    while i < args.len() {
        match args[i].as_str() {
            "--goal" => o.goal = true,
            "--sweep-as" => {
                i += 1;
                o.sweep_as = Some(args.get(i).context("--sweep-as needs K")?.parse()?);
            }
            "--until" => {
                i += 1;
                o.until = Some(args.get(i).context("--until needs N")?.parse()?);
            }
            a => anyhow::bail!("unknown argument {a}"),
        }
        i += 1;
    }
    Ok(o)
}

fn refused(what: &str, e: impl std::fmt::Display) -> ! {
    println!("intruder: REFUSED {what}: {e}");
    std::process::exit(3)
}

fn subscribe<T>(shell: &mut NodeShell, topic: &str, q: formation_node::QosProfile) -> Option<Subscription<T>>
where
    T: ros2_client::Message + formation_msgs::RosMessage + 'static,
{
    shell.subscription::<T>(topic, q).map_err(|e| println!("intruder: REFUSED subscription {topic}: {e}")).ok()
}

/// The samples of `sub` (none when it was refused).
fn stream<T: ros2_client::Message + 'static>(sub: &Option<Subscription<T>>) -> LocalBoxStream<'_, ()> {
    match sub {
        Some(s) => s.async_stream().filter_map(|r| async move { r.ok().map(|_| ()) }).boxed_local(),
        None => futures::stream::pending().boxed_local(),
    }
}

async fn run(mut shell: NodeShell, o: Opts) -> Result<()> {
    // a subscription its permissions refuse is said and left out; the others still count
    let state = subscribe::<FormationState>(&mut shell, "/formation/state", qos::commands());
    let rel = subscribe::<RelativeStates>(&mut shell, "/agent_3/relative", qos::control());
    let clock = subscribe::<ClockMsg>(&mut shell, "/clock", qos::clock_subscription());
    let goal = match o.goal {
        true => Some(
            shell
                .publisher::<ManeuverGoal>("/formation/maneuver_goal", qos::commands())
                .unwrap_or_else(|e| refused("publisher /formation/maneuver_goal", e)),
        ),
        false => None,
    };
    let sweep = o.sweep_as.map(|k| {
        let topic = format!("/agent_{k}/sweep/velocity");
        let p = shell.publisher::<SweepMessage>(&topic, qos::control()).unwrap_or_else(|e| refused(&topic, e));
        (k, p)
    });
    let (mut s, mut r, mut c) = (stream(&state), stream(&rel), stream(&clock));
    let (mut n_state, mut n_rel, mut n_clock, mut n_goal, mut n_sweep) = (0u64, 0u64, 0u64, 0u64, 0u64);
    let mut goal_tick = tokio::time::interval(Duration::from_millis(500));
    let mut sweep_tick = tokio::time::interval(Duration::from_millis(100));
    let end = tokio::time::sleep(Duration::from_secs_f64(o.seconds));
    tokio::pin!(end);
    loop {
        tokio::select! {
            Some(()) = s.next() => n_state += 1,
            Some(()) = r.next() => n_rel += 1,
            Some(()) = c.next() => n_clock += 1,
            _ = goal_tick.tick(), if goal.is_some() => {
                let g = ManeuverGoal { s: [0.5, 0.5, 1.0], tau: [0.0, 0.0, 0.0], duration: 1.0 };
                if goal.as_ref().is_some_and(|p| p.publish(g).is_ok()) { n_goal += 1 }
            }
            _ = sweep_tick.tick(), if sweep.is_some() => if let Some((k, p)) = &sweep {
                let m = SweepMessage {
                    header: formation_node::convert::world_header(0.0),
                    sender_id: *k,
                    step: n_sweep,
                    kind: SweepMessage::KIND_VELOCITY,
                    value: [9.0, 9.0, 0.0],
                    design_fingerprint: 0,
                };
                if p.publish(m).is_ok() { n_sweep += 1 }
            },
            _ = &mut end => break,
        }
        if o.until.is_some_and(|n| n_state >= n && n_clock >= n) {
            break;
        }
    }
    println!("intruder: state={n_state} relative={n_rel} clock={n_clock} goals={n_goal} sweeps={n_sweep}");
    drop((goal, sweep));
    Ok(())
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    rt.block_on(async {
        let shell = match NodeShell::start("intruder", "/", args.clone()) {
            Ok(s) => s,
            Err(e) => refused("participant", e),
        };
        let o = opts(shell.app_args())?;
        run(shell, o).await
    })
}
