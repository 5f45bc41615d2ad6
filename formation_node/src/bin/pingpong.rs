//! Raw ros2-client/RustDDS round trip, the floor under the control loop's per-hop latency
//! (`tools/bench.sh` runs it). `pingpong pong` echoes `/bench/ping` to `/bench/pong`;
//! `pingpong ping [RATE_HZ] [COUNT] [best_effort]` publishes SweepMessage samples (the size of the
//! loop's messages) at RATE_HZ, waits for each echo and prints one JSON line: one-way latency
//! (round trip / 2) p50, p99 and max in µs, and the samples lost. QoS: the loop's
//! [`qos::control`] (reliable), or best-effort volatile keep-last 1 with `best_effort`.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use formation_msgs::msg::SweepMessage;
use formation_node::{qos, NodeShell, Publisher, QosProfile};
use futures::{Stream, StreamExt};

fn msg(step: u64) -> SweepMessage {
    SweepMessage {
        header: formation_node::convert::world_header(0.0),
        sender_id: 0,
        step,
        kind: SweepMessage::KIND_VELOCITY,
        value: [1.0, 2.0, 3.0],
        design_fingerprint: 0,
    }
}

fn profile(best_effort: bool) -> QosProfile {
    if best_effort {
        qos::sensor_data().history(ros2_client::qos::History::KeepLast { depth: 1 })
    } else {
        qos::control()
    }
}

/// `pingpong pong`: echo every ping until shutdown.
async fn pong(shell: &mut NodeShell, q: QosProfile) -> Result<()> {
    let token = shell.shutdown_token();
    let sub = shell.subscription::<SweepMessage>("/bench/ping", q.clone())?;
    let publ = shell.publisher::<SweepMessage>("/bench/pong", q)?;
    let mut s = std::pin::pin!(sub.async_stream());
    loop {
        tokio::select! {
            m = s.next() => match m {
                Some(Ok((m, _))) => { let _ = publ.publish(m); }
                Some(Err(e)) => log::warn!("read error {e:?}"),
                None => break,
            },
            _ = token.wait() => break,
        }
    }
    Ok(())
}

/// One sample of the echoes' stream (`/bench/pong`).
type Echo = ros2_client::ReadResult<(SweepMessage, ros2_client::MessageInfo)>;

/// The echo path must be up too: ping until one comes back (at most 30 s).
async fn warm_up(publ: &Publisher<SweepMessage>, s: &mut (impl Stream<Item = Echo> + Unpin)) -> Result<()> {
    let warm = Instant::now();
    loop {
        let _ = publ.publish(msg(u64::MAX));
        match tokio::time::timeout(Duration::from_millis(100), s.next()).await {
            Ok(Some(Ok((m, _)))) if m.step == u64::MAX => return Ok(()),
            _ => {}
        }
        if warm.elapsed() > Duration::from_secs(30) {
            bail!("no echo from `pingpong pong` within 30 s");
        }
    }
}

/// What one measurement found: one-way latencies (µs, in arrival order) and the pings
/// without an echo.
struct Measured {
    lat_us: Vec<f64>,
    lost: usize,
}

/// Send `count` pings at `rate` Hz, each timed until its echo; stop 0.5 s after the last one
/// (or once every echo is in, or at shutdown).
async fn measure(
    shell: &NodeShell,
    publ: &Publisher<SweepMessage>,
    s: &mut (impl Stream<Item = Echo> + Unpin),
    rate: f64,
    count: u64,
) -> Measured {
    let token = shell.shutdown_token();
    let mut sent: HashMap<u64, Instant> = HashMap::new();
    let mut lat_us: Vec<f64> = Vec::new();
    let mut timer = tokio::time::interval(Duration::from_secs_f64(1.0 / rate));
    let mut i = 0u64;
    let end_grace = Duration::from_millis(500);
    let mut done_at: Option<Instant> = None;
    loop {
        tokio::select! {
            _ = timer.tick(), if i < count => {
                sent.insert(i, Instant::now());
                let _ = publ.publish(msg(i));
                i += 1;
                if i == count { done_at = Some(Instant::now()); }
            }
            m = s.next() => if let Some(Ok((m, _))) = m {
                if let Some(t0) = sent.remove(&m.step) { lat_us.push(t0.elapsed().as_secs_f64() * 1e6 / 2.0); }
            },
            _ = async { match done_at { Some(t) => tokio::time::sleep_until((t + end_grace).into()).await, None => std::future::pending().await } } => break,
            _ = token.wait() => break,
        }
        if i == count && sent.is_empty() {
            break;
        }
    }
    Measured { lat_us, lost: sent.len() }
}

/// The JSON line of one measurement.
fn report(m: &mut Measured, best_effort: bool, rate: f64) -> String {
    let lat_us = &mut m.lat_us;
    lat_us.sort_by(|a, b| a.total_cmp(b));
    let q = |p: f64| lat_us.get(((lat_us.len().max(1) - 1) as f64 * p).round() as usize).copied().unwrap_or(f64::NAN);
    format!(
        "{{\"qos\": \"{}\", \"rate_hz\": {rate}, \"samples\": {}, \"lost\": {}, \"one_way_us\": {{\"p50\": {:.1}, \"p99\": {:.1}, \"max\": {:.1}}}}}",
        if best_effort { "best_effort" } else { "reliable" },
        lat_us.len(),
        m.lost,
        q(0.5),
        q(0.99),
        lat_us.last().copied().unwrap_or(f64::NAN)
    )
}

/// `pingpong ping [RATE_HZ] [COUNT] [best_effort]`: measure and print the JSON line.
async fn ping(shell: &mut NodeShell, q: QosProfile, args: &[String], best_effort: bool) -> Result<()> {
    let rate: f64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(100.0);
    let count: u64 = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(2000);
    let publ = shell.publisher::<SweepMessage>("/bench/ping", q.clone())?;
    let sub = shell.subscription::<SweepMessage>("/bench/pong", q)?;
    let mut s = std::pin::pin!(sub.async_stream());
    shell.wait_for_subscription(&publ).await;
    warm_up(&publ, &mut s).await?;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let mut m = measure(shell, &publ, &mut s, rate, count).await;
    println!("{}", report(&mut m, best_effort, rate));
    Ok(())
}

async fn run(mut shell: NodeShell) -> Result<()> {
    let args: Vec<String> = shell.app_args().iter().skip(1).cloned().collect();
    let role = args.first().map(String::as_str).unwrap_or("");
    let best_effort = args.iter().any(|a| a == "best_effort");
    let q = profile(best_effort);
    match role {
        "pong" => pong(&mut shell, q).await?,
        "ping" => ping(&mut shell, q, &args, best_effort).await?,
        other => bail!("usage: pingpong pong | pingpong ping [RATE_HZ] [COUNT] [best_effort] (got `{other}`)"),
    }
    shell.shutdown().await?;
    Ok(())
}

fn main() -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    rt.block_on(async {
        let shell = NodeShell::start("pingpong", "/", std::env::args())?;
        run(shell).await
    })
}
