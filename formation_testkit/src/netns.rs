//! Running commands inside the project's private network namespace (`launch_scripts/netns.sh`):
//! only loopback, multicast on, so DDS traffic never leaves the machine.

use std::{path::PathBuf, process::Command};

use crate::NetnsError;

type Result<T> = std::result::Result<T, NetnsError>;

/// Path of `netns.sh`: `$FORMATION_NETNS_SCRIPT`, else `launch_scripts/netns.sh` of this
/// workspace (as built).
pub fn script_path() -> PathBuf {
    if let Some(p) = std::env::var_os("FORMATION_NETNS_SCRIPT") {
        return PathBuf::from(p);
    }
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join("launch_scripts").join("netns.sh")
}

/// Are we already inside a namespace made by `netns.sh` (`FORMATION_NETNS=1`)?
pub fn inside() -> bool {
    std::env::var("FORMATION_NETNS").as_deref() == Ok("1")
}

/// `netns.sh CMD`: a `Command` that runs `cmd` in a fresh private network namespace
/// (add arguments with `.arg(..)` as usual). If we are already inside one, the script just
/// execs `cmd`, so processes started this way from a test that runs under `netns.sh` share
/// the test's namespace and can talk to it.
pub fn command(cmd: impl AsRef<std::ffi::OsStr>) -> Command {
    let mut c = Command::new(script_path());
    c.arg(cmd);
    c
}

/// Check that the script exists and can create a namespace (runs `netns.sh true`).
pub fn check() -> Result<()> {
    let p = script_path();
    if !p.exists() {
        return Err(NetnsError(format!("{} not found", p.display())));
    }
    let out = command("true").output().map_err(|e| NetnsError(format!("cannot run {}: {e}", p.display())))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(NetnsError(format!(
            "{} cannot create a network namespace: {}",
            p.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        )))
    }
}

/// For `#[test]`s that use DDS. Outside a private namespace: re-run test `test_name` of this test
/// binary inside `netns.sh` (with `envs` added), wait at most `timeout` (then kill it by PID),
/// and return `Ok(true)` if it passed — the caller then returns. Inside: return `Ok(false)` —
/// the caller runs the test body.
///
/// ```no_run
/// #[test]
/// fn talks_dds() {
///     if formation_testkit::netns::rerun_test_inside("talks_dds", &[], std::time::Duration::from_secs(120)).unwrap() {
///         return;
///     }
///     // ... DDS code, now inside the namespace ...
/// }
/// ```
pub fn rerun_test_inside(test_name: &str, envs: &[(&str, &str)], timeout: std::time::Duration) -> Result<bool> {
    let env_ok = envs.iter().all(|(k, v)| std::env::var(k).as_deref() == Ok(*v));
    if inside() && env_ok {
        return Ok(false);
    }
    let exe = std::env::current_exe().map_err(|e| NetnsError(format!("current_exe: {e}")))?;
    // Already in a private namespace but with other environment: re-run here with `envs`.
    let mut cmd = if inside() {
        std::process::Command::new(&exe)
    } else {
        check()?;
        command(&exe)
    };
    cmd.args([test_name, "--exact", "--nocapture", "--test-threads=1"]);
    for (k, v) in envs {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().map_err(|e| NetnsError(format!("spawn {}: {e}", exe.display())))?;
    let deadline = std::time::Instant::now() + timeout;
    let status = loop {
        match child.try_wait() {
            Ok(Some(st)) => break st,
            Ok(None) => {}
            Err(e) => return Err(NetnsError(format!("wait: {e}"))),
        }
        if std::time::Instant::now() > deadline {
            let pid = child.id();
            let _ = child.kill();
            let _ = child.wait();
            return Err(NetnsError(format!(
                "test '{test_name}' inside netns.sh did not finish within {timeout:?}; killed pid {pid}"
            )));
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    if status.success() {
        Ok(true)
    } else {
        Err(NetnsError(format!("test '{test_name}' failed inside netns.sh: {status}")))
    }
}
