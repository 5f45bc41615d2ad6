//! Fault injection for the system tests: find one process of a running `run_example.sh`, kill it
//! with SIGKILL, start it again with the same command line and environment; wait for a line in a
//! log; and read back from `trajectory.csv` what happened (independently of what the nodes say
//! about themselves): when an agent's command froze or went to zero, when every error was back
//! under a bound.

use std::collections::BTreeMap;
use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};

use crate::Guard;

/// One process as /proc shows it.
#[derive(Debug, Clone)]
pub struct Proc {
    pub pid: u32,
    pub args: Vec<String>,
    pub env: Vec<(OsString, OsString)>,
    pub cwd: PathBuf,
}

/// The fields of /proc/PID/stat after the command name: state, ppid, ...
fn stat_fields(pid: u32) -> Option<Vec<String>> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // "pid (comm) state ppid ...": comm may contain spaces and parentheses
    let rest = &stat[stat.rfind(')')? + 2..];
    Some(rest.split_whitespace().map(str::to_string).collect())
}

fn ppid_of(pid: u32) -> Option<u32> {
    stat_fields(pid)?.get(1)?.parse().ok()
}

/// Every descendant of `root` (children, grandchildren, ...).
pub fn descendants(root: u32) -> Vec<u32> {
    let mut parent: BTreeMap<u32, u32> = BTreeMap::new();
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            if let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<u32>().ok()) {
                if let Some(pp) = ppid_of(pid) {
                    parent.insert(pid, pp);
                }
            }
        }
    }
    let mut out = Vec::new();
    let mut frontier = vec![root];
    while let Some(p) = frontier.pop() {
        for (&c, &pp) in &parent {
            if pp == p && !out.contains(&c) {
                out.push(c);
                frontier.push(c);
            }
        }
    }
    out
}

/// Read a process's command line, environment and working directory.
///
/// A process caught in the middle of `execve` (its parent already running again, the new image's
/// argument pages not yet set up) shows an empty command line for a moment: read again until it
/// has one, for up to a second.
pub fn proc_info(pid: u32) -> Result<Proc> {
    let start = Instant::now();
    loop {
        let p = proc_info_once(pid)?;
        if !p.args.is_empty() {
            return Ok(p);
        }
        // a zombie (or a dead process) never gets one
        if stat_fields(pid).and_then(|f| f.first().cloned()).is_none_or(|state| state == "Z" || state == "X") {
            bail!("process {pid} has exited");
        }
        if start.elapsed() > Duration::from_secs(1) {
            bail!("process {pid} shows no command line after 1 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn proc_info_once(pid: u32) -> Result<Proc> {
    let split = |b: Vec<u8>| b.split(|&c| c == 0).filter(|s| !s.is_empty()).map(|s| s.to_vec()).collect::<Vec<_>>();
    let args = split(std::fs::read(format!("/proc/{pid}/cmdline")).with_context(|| format!("process {pid} is gone"))?)
        .into_iter()
        .map(|a| String::from_utf8_lossy(&a).into_owned())
        .collect();
    let env =
        split(std::fs::read(format!("/proc/{pid}/environ")).with_context(|| format!("process {pid}: environment"))?)
            .into_iter()
            .filter_map(|kv| {
                let i = kv.iter().position(|&c| c == b'=')?;
                Some((OsString::from_vec(kv[..i].to_vec()), OsString::from_vec(kv[i + 1..].to_vec())))
            })
            .collect();
    let cwd =
        std::fs::read_link(format!("/proc/{pid}/cwd")).with_context(|| format!("process {pid}: working directory"))?;
    Ok(Proc { pid, args, env, cwd })
}

/// The node processes of a run: role name (`world`, `planner`, `agent_4`, `leader_1` — the
/// names of run_example.sh's logs) → process.
pub fn nodes_of_run(run_pid: u32) -> BTreeMap<String, Proc> {
    let mut out = BTreeMap::new();
    for pid in descendants(run_pid) {
        let Ok(p) = proc_info(pid) else { continue };
        let Some(exe) = p.args.first().and_then(|a| Path::new(a).file_name()).map(|f| f.to_string_lossy().into_owned())
        else {
            continue;
        };
        let ns = p.args.iter().find_map(|a| a.strip_prefix("__ns:=/agent_")).map(str::to_string);
        let name = match (exe.as_str(), ns) {
            ("world_node", _) => "world".to_string(),
            ("planner_node", _) => "planner".to_string(),
            ("agent_node", Some(id)) => format!("agent_{id}"),
            ("leader_node", Some(id)) => format!("leader_{id}"),
            _ => continue,
        };
        out.insert(name, p);
    }
    out
}

/// Wait until `name` runs as part of the run (up to `limit`).
pub fn wait_node(run_pid: u32, name: &str, limit: Duration) -> Result<Proc> {
    let end = Instant::now() + limit;
    loop {
        if let Some(p) = nodes_of_run(run_pid).remove(name) {
            return Ok(p);
        }
        if Instant::now() > end {
            bail!(
                "no process {name} in run {run_pid} after {limit:?}: {:?}",
                nodes_of_run(run_pid).keys().collect::<Vec<_>>()
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// SIGKILL, and wait until it is gone (a zombie of its parent counts as gone).
pub fn kill9(p: &Proc) -> Result<()> {
    let st = Command::new("kill").arg("-KILL").arg(p.pid.to_string()).status()?;
    if !st.success() {
        bail!("kill -KILL {} failed", p.pid);
    }
    let end = Instant::now() + Duration::from_secs(5);
    while Instant::now() < end {
        let state = std::fs::read_to_string(format!("/proc/{}/stat", p.pid)).unwrap_or_default();
        if state.is_empty() || state[state.rfind(')').unwrap_or(0)..].starts_with(") Z") {
            return Ok(());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    bail!("process {} did not die", p.pid)
}

/// Start the process again, same command line, environment and directory; output appended to
/// `log`. The returned guard stops it when dropped.
pub fn respawn(p: &Proc, log: &Path) -> Result<Guard> {
    let f = std::fs::OpenOptions::new().create(true).append(true).open(log)?;
    let child = Command::new(&p.args[0])
        .args(&p.args[1..])
        .env_clear()
        .envs(p.env.iter().map(|(k, v)| (k, v)))
        .current_dir(&p.cwd)
        .stdin(Stdio::null())
        .stdout(f.try_clone()?)
        .stderr(f)
        .spawn()
        .with_context(|| format!("restarting {:?}", p.args))?;
    Ok(Guard(Some(child)))
}

/// Wait until the file contains `needle` (up to `limit`); returns the wall instant it was seen.
pub fn wait_for_line(path: &Path, needle: &str, limit: Duration) -> Result<Instant> {
    let end = Instant::now() + limit;
    loop {
        if std::fs::read_to_string(path).unwrap_or_default().contains(needle) {
            return Ok(Instant::now());
        }
        if Instant::now() > end {
            bail!("{} has no line with {needle:?} after {limit:?}", path.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `trajectory.csv`: t, and per agent (x, y, φ) and its target (x*, y*, φ*).
#[derive(Debug, Clone)]
pub struct Trajectory {
    pub ids: Vec<u32>,
    pub t: Vec<f64>,
    /// [row][agent index] = (x, y, φ, x*, y*, φ*)
    pub rows: Vec<Vec<[f64; 6]>>,
}

impl Trajectory {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().context("empty trajectory")?.split(',').collect();
        let mut ids = Vec::new();
        for h in &head[1..] {
            if let Some(id) = h.strip_prefix('x').and_then(|s| s.parse::<u32>().ok()) {
                ids.push(id);
            }
        }
        let col = |name: String| head.iter().position(|h| *h == name).with_context(|| format!("no column {name}"));
        let mut cols = Vec::new();
        for &id in &ids {
            let c: Result<Vec<usize>> = ["x", "y", "phi"]
                .iter()
                .map(|q| col(format!("{q}{id}")))
                .chain(["x", "y", "phi"].iter().map(|q| col(format!("{q}{id}_star"))))
                .collect();
            cols.push(c?);
        }
        let (mut t, mut rows) = (Vec::new(), Vec::new());
        for line in lines {
            let v: Vec<f64> = line.split(',').map(|x| x.trim().parse::<f64>().unwrap_or(f64::NAN)).collect();
            t.push(v[0]);
            rows.push(cols.iter().map(|c| [v[c[0]], v[c[1]], v[c[2]], v[c[3]], v[c[4]], v[c[5]]]).collect());
        }
        Ok(Trajectory { ids, t, rows })
    }

    pub fn index(&self, id: u32) -> Result<usize> {
        self.ids.iter().position(|&i| i == id).with_context(|| format!("agent {id} not in the trajectory"))
    }

    /// Tracking error of agent index `a` at row `r` (yaw already on the target's branch).
    pub fn error(&self, r: usize, a: usize) -> f64 {
        let q = self.rows[r][a];
        ((q[0] - q[3]).powi(2) + (q[1] - q[4]).powi(2) + (q[2] - q[5]).powi(2)).sqrt()
    }

    pub fn max_error(&self, r: usize) -> f64 {
        (0..self.ids.len()).map(|a| self.error(r, a)).fold(0.0, f64::max)
    }

    /// Velocity of agent index `a` between rows r and r + 1 (finite difference).
    pub fn velocity(&self, r: usize, a: usize) -> [f64; 3] {
        let dt = self.t[r + 1] - self.t[r];
        let (p, q) = (self.rows[r][a], self.rows[r + 1][a]);
        [(q[0] - p[0]) / dt, (q[1] - p[1]) / dt, (q[2] - p[2]) / dt]
    }

    /// First time ≥ `from` from which agent `id` stands still (speed ≤ `eps`) for at least
    /// `hold` s; None if never.
    pub fn stopped_from(&self, id: u32, from: f64, hold: f64, eps: f64) -> Result<Option<f64>> {
        let a = self.index(id)?;
        let mut start: Option<usize> = None;
        for r in 0..self.t.len().saturating_sub(1) {
            if self.t[r] < from {
                continue;
            }
            let v = self.velocity(r, a);
            if v.iter().all(|x| x.abs() <= eps) {
                let s = *start.get_or_insert(r);
                if self.t[r + 1] - self.t[s] >= hold {
                    return Ok(Some(self.t[s]));
                }
            } else {
                start = None;
            }
        }
        Ok(None)
    }

    /// First time ≥ `from` at which agent `id`'s velocity stops changing (its command frozen: the
    /// process behind it died and the world holds its last command, until its base's
    /// `cmd_vel_timeout` stops it) for at least `hold` s.
    pub fn frozen_from(&self, id: u32, from: f64, hold: f64) -> Result<Option<f64>> {
        let a = self.index(id)?;
        let mut start: Option<usize> = None;
        for r in 0..self.t.len().saturating_sub(2) {
            if self.t[r] < from {
                continue;
            }
            let (v, w) = (self.velocity(r, a), self.velocity(r + 1, a));
            if v.iter().zip(&w).all(|(x, y)| (x - y).abs() <= 1e-9 * (1.0 + x.abs())) {
                let s = *start.get_or_insert(r);
                if self.t[r + 2] - self.t[s] >= hold {
                    return Ok(Some(self.t[s]));
                }
            } else {
                start = None;
            }
        }
        Ok(None)
    }

    /// First time ≥ `from` from which the max error stays below `bound` until the end.
    pub fn settled_below(&self, bound: f64, from: f64) -> Option<f64> {
        let mut since = None;
        for r in 0..self.t.len() {
            if self.t[r] < from {
                continue;
            }
            if self.max_error(r) < bound {
                since.get_or_insert(self.t[r]);
            } else {
                since = None;
            }
        }
        since
    }

    /// Max error over rows with t in [a, b].
    pub fn max_error_between(&self, a: f64, b: f64) -> f64 {
        (0..self.t.len()).filter(|&r| self.t[r] >= a && self.t[r] <= b).map(|r| self.max_error(r)).fold(0.0, f64::max)
    }

    /// Largest jump of any target component between consecutive rows (a discontinuity of g*).
    pub fn max_target_jump(&self, a: f64, b: f64) -> f64 {
        let mut worst: f64 = 0.0;
        for r in 0..self.t.len().saturating_sub(1) {
            if self.t[r] < a || self.t[r] > b {
                continue;
            }
            for k in 0..self.ids.len() {
                for c in 3..6 {
                    worst = worst.max((self.rows[r + 1][k][c] - self.rows[r][k][c]).abs());
                }
            }
        }
        worst
    }
}

/// The followers that depend on agent `dead` through the sensing graph (sense it, or sense an
/// agent that does, ...): with the tracking law's sweep none of them can complete a step without it.
pub fn downstream(sensing: &BTreeMap<u32, [u32; 2]>, dead: u32) -> Vec<u32> {
    let mut out: Vec<u32> = Vec::new();
    let mut frontier = vec![dead];
    while let Some(x) = frontier.pop() {
        for (&k, s) in sensing {
            if s.contains(&x) && k != dead && !out.contains(&k) {
                out.push(k);
                frontier.push(k);
            }
        }
    }
    out.sort();
    out
}

/// The sensing graph of a formation file ("sensing:" block, `k: [i, j]` lines).
pub fn sensing_of(file: &Path) -> Result<BTreeMap<u32, [u32; 2]>> {
    let text = std::fs::read_to_string(file)?;
    let mut out = BTreeMap::new();
    let mut inside = false;
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with("sensing:") {
            inside = true;
            continue;
        }
        if inside {
            if let Some((k, rest)) = t.split_once(": [") {
                if let Ok(k) = k.parse::<u32>() {
                    let ij: Vec<u32> =
                        rest.trim_end_matches(']').split(',').filter_map(|x| x.trim().parse().ok()).collect();
                    if ij.len() == 2 {
                        out.insert(k, [ij[0], ij[1]]);
                        continue;
                    }
                }
            }
            if !t.starts_with('#') && !t.is_empty() {
                inside = false;
            }
        }
    }
    if out.is_empty() {
        bail!("no sensing graph in {}", file.display());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn downstream_of_the_paper_example() {
        let s = sensing_of(&crate::paper_example()).unwrap();
        assert_eq!(s.len(), 7);
        for &k in s.keys() {
            let d = downstream(&s, k);
            assert!(!d.contains(&k) && !d.contains(&1) && !d.contains(&2), "{k}: {d:?}");
            // every direct sensor of k is in it
            for (&j, ij) in &s {
                if ij.contains(&k) {
                    assert!(d.contains(&j));
                }
            }
        }
        // the leaders' downstream: every follower (the graph is leader-rooted)
        let all: Vec<u32> = s.keys().copied().collect();
        let mut both = downstream(&s, 1);
        both.extend(downstream(&s, 2));
        both.sort();
        both.dedup();
        assert_eq!(both, all);
    }

    #[test]
    fn finds_this_process_tree() {
        let mut child = Command::new("sleep").arg("5").spawn().unwrap();
        let me = std::process::id();
        assert!(descendants(me).contains(&child.id()));
        let p = proc_info(child.id()).unwrap();
        assert_eq!(p.args, vec!["sleep".to_string(), "5".to_string()]);
        kill9(&p).unwrap();
        // a zombie has no command line (nor environment): said at once, not waited for
        let err = format!("{:#}", proc_info(child.id()).unwrap_err());
        assert!(err.contains(&child.id().to_string()), "{err}");
        let _ = child.wait();
        assert!(proc_info(child.id()).is_err());
    }

    #[test]
    fn trajectory_analysis() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("trajectory.csv");
        // agent 1 moves at 1 m/s until t = 0.5, then stops; agent 2 accelerates until 0.3 then
        // keeps a constant velocity
        let mut s = String::from("t,x1,y1,phi1,x1_star,y1_star,phi1_star,x2,y2,phi2,x2_star,y2_star,phi2_star\n");
        for r in 0..=100 {
            let t = r as f64 * 0.01;
            let x1 = t.min(0.5);
            let x2 = if t < 0.3 { t * t } else { 0.09 + 0.6 * (t - 0.3) };
            s += &format!("{t},{x1},0,0,{x1},0,0,{x2},0,0,{},0,0\n", x2 + if t < 0.7 { 0.1 } else { 0.001 });
        }
        std::fs::write(&path, s).unwrap();
        let tr = Trajectory::read(&path).unwrap();
        assert_eq!(tr.ids, vec![1, 2]);
        let stop = tr.stopped_from(1, 0.0, 0.2, 1e-9).unwrap().unwrap();
        assert!((stop - 0.5).abs() < 1e-9, "{stop}");
        let frozen = tr.frozen_from(2, 0.0, 0.2).unwrap().unwrap();
        assert!((frozen - 0.3).abs() < 0.011, "{frozen}");
        let settled = tr.settled_below(0.01, 0.0).unwrap();
        assert!((settled - 0.7).abs() < 1e-9, "{settled}");
        assert!((tr.max_error_between(0.0, 0.69) - 0.1).abs() < 1e-9);
    }
}
