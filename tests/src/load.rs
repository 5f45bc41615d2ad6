//! The load on the machine that is not the test's own, measured while a realtime run goes on.
//!
//! A realtime test asserts what its processes achieve on a machine they share. When another
//! tenant takes the CPU (a process outside the test's tree, or the hypervisor: steal), a failure
//! says nothing about the code under test. [`LoadWatch`] samples /proc (via `procfs`) twice a
//! second: the machine's busy and stolen time (/proc/stat) and the CPU time of every process in
//! the test's own tree (the test process, its threads, and all its descendants, also those that
//! exit between samples are counted up to their last sample). What is left is the others' load.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use procfs::prelude::*;
use procfs::KernelStats;

/// Cores' worth of CPU over a watch (1.0 = one core busy the whole time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Load {
    /// the machine's busy time (user, nice, system, irq, softirq), all processes
    pub machine: f64,
    /// the test's own process tree
    pub ours: f64,
    /// the hypervisor's steal
    pub steal: f64,
    /// wall seconds watched
    pub wall_s: f64,
}

impl Load {
    /// The load that is neither ours nor idle: other processes plus steal, in cores.
    pub fn others(&self) -> f64 {
        (self.machine - self.ours).max(0.0) + self.steal
    }
}

impl std::fmt::Display for Load {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "over {:.0} s: the machine busy {:.2} cores, this test's processes {:.2}, others {:.2} (steal {:.3})",
            self.wall_s,
            self.machine,
            self.ours,
            self.others(),
            self.steal
        )
    }
}

/// Machine busy and steal ticks (/proc/stat, aggregate line).
fn machine_ticks() -> Option<(u64, u64)> {
    let t = KernelStats::current().ok()?.total;
    let busy = t.user + t.nice + t.system + t.irq.unwrap_or(0) + t.softirq.unwrap_or(0);
    Some((busy, t.steal.unwrap_or(0)))
}

/// utime + stime ticks of every process in the tree rooted at `root` (pid → ticks).
fn tree_ticks(root: i32) -> HashMap<i32, u64> {
    let stats: Vec<_> = procfs::process::all_processes()
        .map(|it| it.flatten().filter_map(|p| p.stat().ok()).collect())
        .unwrap_or_default();
    let parent: HashMap<i32, i32> = stats.iter().map(|s| (s.pid, s.ppid)).collect();
    let in_tree = |mut pid: i32| {
        for _ in 0..64 {
            if pid == root {
                return true;
            }
            match parent.get(&pid) {
                Some(&p) if p > 0 => pid = p,
                _ => return false,
            }
        }
        false
    };
    stats.iter().filter(|s| in_tree(s.pid)).map(|s| (s.pid, s.utime + s.stime)).collect()
}

/// A background sampler of [`Load`]; [`LoadWatch::stop`] returns what it measured.
pub struct LoadWatch {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<Option<Load>>>,
}

impl LoadWatch {
    /// Start watching; the test's own tree is this process and its descendants.
    pub fn start() -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let root = std::process::id() as i32;
        let handle = std::thread::spawn(move || {
            let t0 = Instant::now();
            let (busy0, steal0) = machine_ticks()?;
            let first = tree_ticks(root);
            let mut last = first.clone();
            while !flag.load(Ordering::Relaxed) {
                std::thread::sleep(Duration::from_millis(500));
                for (pid, ticks) in tree_ticks(root) {
                    last.insert(pid, ticks);
                }
            }
            let (busy1, steal1) = machine_ticks()?;
            let ours: u64 = last.iter().map(|(pid, t)| t - first.get(pid).copied().unwrap_or(0).min(*t)).sum();
            let wall_s = t0.elapsed().as_secs_f64();
            let cores = |ticks: u64| ticks as f64 / procfs::ticks_per_second() as f64 / wall_s;
            Some(Load {
                machine: cores(busy1.saturating_sub(busy0)),
                ours: cores(ours),
                steal: cores(steal1.saturating_sub(steal0)),
                wall_s,
            })
        });
        LoadWatch { stop, handle: Some(handle) }
    }

    /// Stop and return the load over the watch (None when /proc could not be read).
    pub fn stop(mut self) -> Option<Load> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.take().and_then(|h| h.join().ok()).flatten()
    }
}

impl Drop for LoadWatch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A busy thread of this process and a busy grandchild process (under `timeout`) are both
    /// counted as ours: together more than one core's worth, which neither alone can reach.
    #[test]
    fn the_tests_own_busy_threads_and_children_are_ours() {
        let watch = LoadWatch::start();
        let end = Instant::now() + Duration::from_secs(3);
        let spin = std::thread::spawn(move || {
            let mut x = 0u64;
            while Instant::now() < end {
                x = std::hint::black_box(x.wrapping_add(1));
            }
        });
        let st = std::process::Command::new("timeout").args(["3", "sh", "-c", "while :; do :; done"]).status().unwrap();
        assert_eq!(st.code(), Some(124), "timeout ended the busy shell");
        spin.join().unwrap();
        let load = watch.stop().expect("/proc is readable");
        assert!(load.ours >= 1.2, "a busy thread and a busy grandchild for 3 s: {load}");
        assert!(load.machine + 0.1 >= load.ours, "the machine's busy time includes ours: {load}");
    }
}
