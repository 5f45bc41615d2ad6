//! This process's CPU time and memory, from `/proc/self` (Linux), for the line every node logs on
//! exit (`tools/bench.sh` reads it).

/// CPU seconds (user + system) since start, resident set now and at its peak (kB).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Usage {
    pub cpu_s: f64,
    pub rss_kb: u64,
    pub peak_rss_kb: u64,
}

/// Read `/proc/self/stat` and `/proc/self/status`; None where they are not available.
pub fn current() -> Option<Usage> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // fields after the command name (which may contain spaces) in parentheses
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime, stime are fields 14, 15 of stat (1-based), i.e. 11, 12 after the name and state
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb = |key: &str| {
        status
            .lines()
            .find(|l| l.starts_with(key))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse::<u64>().ok())
    };
    // USER_HZ is 100 on every Linux configuration Rust supports
    Some(Usage { cpu_s: ticks / 100.0, rss_kb: kb("VmRSS:")?, peak_rss_kb: kb("VmHWM:")? })
}

/// Log one line `usage: cpu X s over Y s wall (Z %), rss A MB, peak B MB` (`wall_s`: the time the
/// node ran its loop; the bench computes its own percentages from the CPU seconds).
pub fn log_usage(what: &str, wall_s: f64) {
    if let Some(u) = current() {
        log::info!(
            "{what} usage: cpu {:.3} s over {:.3} s wall ({:.2} %), rss {:.1} MB, peak {:.1} MB",
            u.cpu_s,
            wall_s,
            100.0 * u.cpu_s / wall_s.max(1e-9),
            u.rss_kb as f64 / 1024.0,
            u.peak_rss_kb as f64 / 1024.0
        );
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn reads_own_usage() {
        let u = super::current().expect("/proc/self on Linux");
        assert!(u.cpu_s >= 0.0 && u.rss_kb > 0 && u.peak_rss_kb >= u.rss_kb / 2);
    }
}
