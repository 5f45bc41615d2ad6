//! Test infrastructure for the formation workspace: a dev-dependency only, never linked into a node.
//!
//! * [`netns`]: run DDS tests inside the project's private network namespace (`launch_scripts/netns.sh`).

pub mod netns;

/// What went wrong with the private network namespace wrapper.
#[derive(Debug, thiserror::Error)]
#[error("netns: {0}")]
pub struct NetnsError(pub String);
