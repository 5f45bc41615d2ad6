//! Running commands inside the project's private network namespace (`launch_scripts/netns.sh`):
//! only loopback, multicast on, so DDS traffic never leaves the machine.

use std::{
    path::PathBuf,
    process::Command,
};

use crate::error::{Error, Result};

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
        return Err(Error::Netns(format!("{} not found", p.display())));
    }
    let out = command("true").output().map_err(|e| Error::Netns(format!("cannot run {}: {e}", p.display())))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(Error::Netns(format!(
            "{} cannot create a network namespace: {}",
            p.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        )))
    }
}
