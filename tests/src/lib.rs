//! Helpers for the multi-process system tests: locate the built binaries, run
//! `launch_scripts/run_example.sh` or `formation` with a deadline, read summaries.
//!
//! The binaries must have been built (`cargo build --workspace`, as `tools/test.sh` does); the
//! tests fail with that instruction otherwise. DDS traffic stays in a private network namespace:
//! `run_example.sh` enters one unless the tests already run inside `launch_scripts/netns.sh`.

pub mod faults;
pub mod load;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use serde_json::Value;

/// The repository root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("tests/ has a parent").to_path_buf()
}

/// Directory of the built binaries (debug profile).
pub fn bin_dir() -> PathBuf {
    profile_dir("debug")
}

/// Directory of the built binaries of a cargo profile (`debug`, `release`).
fn profile_dir(profile: &str) -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR").map(PathBuf::from).unwrap_or_else(|| root().join("target"));
    target.join(profile)
}

/// Path of a built binary, or an error saying how to build it.
pub fn binary(name: &str) -> Result<PathBuf> {
    let p = bin_dir().join(name);
    if !p.exists() {
        bail!("{} is not built: run `cargo build --workspace` first (tools/test.sh does)", p.display());
    }
    Ok(p)
}

/// Path of a release-built node binary, or an error saying how to build it.
pub fn release_binary(name: &str) -> Result<PathBuf> {
    let p = profile_dir("release").join(name);
    if !p.exists() {
        bail!("{} is not built: run `{RELEASE_BUILD}` first (tools/test.sh does)", p.display());
    }
    Ok(p)
}

/// The release build of the nodes that tools/test.sh makes for the realtime tests run with
/// `--release` (tests/tests/recovery.rs).
pub const RELEASE_BUILD: &str =
    "cargo build --release -p world_node -p planner_node -p leader_node -p agent_node -p formation_cli";

/// A child killed (SIGTERM, then SIGKILL) when dropped: tests never leave processes behind.
pub struct Guard(pub Option<Child>);

impl Guard {
    pub fn pid(&self) -> u32 {
        self.0.as_ref().map(|c| c.id()).unwrap_or(0)
    }

    /// Wait for exit until `deadline`; on timeout, stop the child and fail.
    pub fn wait_until(&mut self, deadline: Instant, what: &str) -> Result<ExitStatus> {
        let child = self.0.as_mut().context("no child")?;
        loop {
            if let Some(st) = child.try_wait()? {
                self.0 = None;
                return Ok(st);
            }
            if Instant::now() > deadline {
                self.stop();
                bail!("{what}: did not finish in time; stopped it");
            }
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// SIGTERM, up to 10 s for a clean exit, then SIGKILL.
    pub fn stop(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = Command::new("kill").arg("-TERM").arg(child.id().to_string()).status();
            let end = Instant::now() + Duration::from_secs(10);
            while Instant::now() < end {
                if let Ok(Some(_)) = child.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

impl Drop for Guard {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Start `run_example.sh` with `args` (plus `--no-build --quiet --out out`) in the background.
pub fn spawn_example(out: &Path, domain: u16, args: &[&str]) -> Result<Guard> {
    let release = args.contains(&"--release");
    for b in ["world_node", "planner_node", "leader_node", "agent_node", "formation"] {
        if release {
            release_binary(b)?;
        } else {
            binary(b)?;
        }
    }
    let script = root().join("launch_scripts/run_example.sh");
    let log = std::fs::File::create(out.with_extension("console.log"))?;
    let child = Command::new("bash")
        .arg(script)
        .args(["--no-build", "--quiet", "--out"])
        .arg(out)
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::null())
        .stdout(log.try_clone()?)
        .stderr(log)
        .spawn()
        .context("starting run_example.sh")?;
    Ok(Guard(Some(child)))
}

/// The node logs of the run in `out` (`out/logs/*`), sorted by name; none when there are none.
pub fn run_logs(out: &Path) -> Vec<PathBuf> {
    let mut logs: Vec<PathBuf> =
        std::fs::read_dir(out.join("logs")).map(|r| r.flatten().map(|e| e.path()).collect()).unwrap_or_default();
    logs.sort();
    logs
}

/// The last `n` lines of the console log and of every node log of the run in `out` (what a test
/// that failed on a run prints: the world's timeouts, a node that exited).
pub fn logs_tail(out: &Path, n: usize) -> String {
    let mut files = vec![out.with_extension("console.log")];
    files.extend(run_logs(out));
    let mut text = String::new();
    for f in files {
        let body = std::fs::read_to_string(&f).unwrap_or_default();
        let lines: Vec<&str> = body.lines().collect();
        let from = lines.len().saturating_sub(n);
        text += &format!(
            "== {} (last {} of {} lines)\n{}\n",
            f.display(),
            lines.len() - from,
            lines.len(),
            lines[from..].join("\n")
        );
    }
    text
}

/// The other processes in this process's network namespace: neither this process nor one of its
/// ancestors (the cargo and netns.sh that started it). At the start of a test that has started
/// nothing, they are what an earlier test left running: `pid comm: cmdline` lines.
pub fn netns_others() -> Vec<String> {
    let Ok(me) = std::fs::read_link("/proc/self/ns/net") else { return Vec::new() };
    let mut mine = vec![std::process::id()];
    let parent = |pid: u32| -> Option<u32> {
        let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
        status.lines().find_map(|l| l.strip_prefix("PPid:")).and_then(|v| v.trim().parse().ok())
    };
    while let Some(pp) = parent(*mine.last().unwrap()).filter(|&p| p > 1) {
        mine.push(pp);
    }
    let mut others = Vec::new();
    for e in std::fs::read_dir("/proc").into_iter().flatten().flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else { continue };
        if mine.contains(&pid) || std::fs::read_link(e.path().join("ns/net")).ok().as_ref() != Some(&me) {
            continue;
        }
        let comm = std::fs::read_to_string(e.path().join("comm")).unwrap_or_default();
        let cmd = std::fs::read(e.path().join("cmdline")).unwrap_or_default();
        let cmd: String = String::from_utf8_lossy(&cmd).replace('\0', " ").chars().take(160).collect();
        others.push(format!("{pid} {}: {}", comm.trim(), cmd.trim()));
    }
    others
}

/// Run `run_example.sh` to completion (deadline `limit`) and return its summary.json.
pub fn run_example(out: &Path, domain: u16, args: &[&str], limit: Duration) -> Result<Value> {
    let mut g = spawn_example(out, domain, args)?;
    let st = g.wait_until(Instant::now() + limit, "run_example.sh")?;
    if !st.success() {
        let console = std::fs::read_to_string(out.with_extension("console.log")).unwrap_or_default();
        let world = std::fs::read_to_string(out.join("logs/world.log")).unwrap_or_default();
        let tail =
            |s: &str| s.lines().rev().take(30).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n");
        bail!("run_example.sh {args:?} failed ({st}):\n{}\n--- world.log ---\n{}", tail(&console), tail(&world));
    }
    read_json(&out.join("summary.json"))
}

/// Run the `formation` CLI; returns stdout.
pub fn formation(args: &[&str]) -> Result<String> {
    let out = Command::new(binary("formation")?).args(args).output()?;
    if !out.status.success() {
        bail!("formation {args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    }
    Ok(String::from_utf8(out.stdout)?)
}

pub fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
}

/// A number field of a summary, or an error naming it.
pub fn num(v: &Value, path: &[&str]) -> Result<f64> {
    let mut cur = v;
    for p in path {
        cur = cur.get(p).with_context(|| format!("summary has no field {path:?}: {v}"))?;
    }
    cur.as_f64().with_context(|| format!("summary field {path:?} is not a number: {cur}"))
}

/// The paper example's formation file.
pub fn paper_example() -> PathBuf {
    root().join("config/paper_example.yaml")
}

/// A run's temporary folder: removed when dropped, unless the test is failing (panicking) or
/// FORMATION_KEEP_FAULTS=1; then kept and its path printed.
pub struct KeptDir(Option<tempfile::TempDir>);

impl KeptDir {
    /// A new folder named `prefix…` in the system temp dir.
    pub fn new(prefix: &str) -> Self {
        KeptDir(Some(tempfile::Builder::new().prefix(prefix).tempdir().expect("temp dir")))
    }

    pub fn path(&self) -> &Path {
        self.0.as_ref().expect("present until dropped").path()
    }
}

impl Drop for KeptDir {
    fn drop(&mut self) {
        if std::thread::panicking() || std::env::var("FORMATION_KEEP_FAULTS").as_deref() == Ok("1") {
            if let Some(d) = self.0.take() {
                eprintln!("output kept in {}", d.keep().display());
            }
        }
    }
}

/// The world's progress line for sim time `t` (world_node logs one every 5 s).
pub fn progress(t: u32) -> String {
    format!("t = {:5.1} s", t as f64)
}
