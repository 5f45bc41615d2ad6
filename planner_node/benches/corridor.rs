//! Planning time of the corridor goal (config/corridor.yaml) and the jitter of 100 Hz samples
//! computed while it plans on the worker thread (the node's arrangement: a tokio interval loop
//! sampling the plan, planning on `planner_node::worker`). Prints numbers; asserts nothing.
//!
//!   cargo bench -p planner_node --bench corridor              (release)
//!   cargo bench -p planner_node --bench corridor --profile dev (as the nodes are built)

#[path = "../tests/common/mod.rs"]
mod common;

use std::time::{Duration, Instant};

use planner_node::worker::{spawn_worker, Action, Dispatcher, Request};

fn percentile(v: &mut [f64], p: f64) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[((v.len() - 1) as f64 * p).round() as usize]
}

/// Tick the 100 Hz loop for `secs`, optionally handing the corridor goal to the worker again
/// whenever it is idle; returns the tick-to-tick intervals (ms) and the planning times (s).
fn run(secs: f64, plan: bool) -> (Vec<f64>, Vec<f64>) {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().unwrap();
    rt.block_on(async move {
        let (mut planner, goal, t0) = common::corridor_planner();
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
        let (jobs, worker) = spawn_worker(move |o| {
            let _ = tx.send(o);
        })
        .unwrap();
        let mut d = Dispatcher::new(1e6); // junction far ahead: always installable; re-plan each time
        let mut timer = tokio::time::interval(Duration::from_millis(10));
        timer.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let start = Instant::now();
        let mut last: Option<Instant> = None;
        let mut intervals = vec![];
        let mut busy = false;
        let mut sink = 0.0;
        let mut plan_times = vec![];
        while start.elapsed().as_secs_f64() < secs {
            tokio::select! {
                _ = timer.tick() => {
                    let now = Instant::now();
                    if let Some(l) = last { intervals.push((now - l).as_secs_f64() * 1e3); }
                    last = Some(now);
                    sink += planner.sample(t0 + start.elapsed().as_secs_f64()).tau[0];
                    if plan && !busy {
                        // a fresh planner each time so the goal is never a repeat
                        let (fresh, _, _) = common::corridor_planner();
                        planner = fresh;
                        d = Dispatcher::new(1e6);
                        for a in d.on_request(Request::Goal(goal), &planner, t0) {
                            if let Action::Dispatch(j) = a { jobs.send(j).unwrap(); busy = true; }
                        }
                    }
                }
                Some(o) = rx.recv() => {
                    busy = false;
                    plan_times.push(o.elapsed.as_secs_f64());
                    let _ = d.on_outcome(o, &mut planner, t0, t0);
                }
            }
        }
        std::hint::black_box(sink);
        drop(jobs);
        worker.join().unwrap();
        let _ = &d;
        (intervals, plan_times)
    })
}

fn main() {
    let (p, goal, t0) = common::corridor_planner();
    let mut times = vec![];
    for _ in 0..3 {
        let t = Instant::now();
        let r = p.prepare_goal(&goal, t0, t0);
        times.push(t.elapsed().as_secs_f64());
        assert!(r.is_ok(), "corridor goal rejected: {:?}", r.err());
    }
    println!(
        "corridor goal planning time (s), 3 runs: {:?} (min {:.3})",
        times.iter().map(|t| format!("{t:.3}")).collect::<Vec<_>>(),
        times.iter().cloned().fold(f64::INFINITY, f64::min)
    );
    for (label, plan) in [("idle", false), ("while planning the corridor goal", true)] {
        let (mut iv, pt) = run(20.0, plan);
        let n = iv.len();
        let dev: Vec<f64> = iv.iter().map(|x| (x - 10.0).abs()).collect();
        let max_dev = dev.iter().cloned().fold(0.0, f64::max);
        println!(
            "100 Hz sample loop, {label}: {n} intervals, p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms, max |interval - 10 ms| {:.3} ms; plans finished {}",
            percentile(&mut iv, 0.5),
            percentile(&mut iv, 0.99),
            iv.last().copied().unwrap_or(0.0),
            max_dev,
            pt.len()
        );
    }
}
