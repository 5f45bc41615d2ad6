//! A node whose DDS stopped says so and ends. RustDDS 0.15.1 ends its participant's event-loop
//! thread (and its discovery thread) when `poll` returns an error, and Linux's `epoll_wait`
//! returns EINTR after the process was stopped and continued: `kill -STOP` / `-CONT`, Ctrl-Z and
//! `fg` in a terminal, a debugger. The node then can neither send nor receive, for good, and
//! nothing in the DDS API says so (docs/upstream/rustdds-poll-eintr.md). Its controller cannot
//! even publish the zero command of its watchdog.
//!
//! [`DdsThreads`] records this participant's threads (the ones that appeared while its context
//! was created) by thread id. [`spawn_watch`] checks them once a second. When one has ended, it
//! logs an error naming it, keeps the reason for [`crate::NodeShell::shutdown`] (which then
//! returns [`crate::Error::DdsStopped`], so the process exits non-zero) and triggers the node's
//! shutdown, so that a supervisor (a launch file's `respawn`, systemd) can start it again.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::task::JoinHandle;

use crate::shutdown::ShutdownToken;

/// RustDDS's thread names as the kernel keeps them (15 bytes), and what each thread is.
pub const KNOWN: [(&str, &str); 2] = [("RustDDS Partici", "event loop"), ("RustDDS discove", "discovery")];

/// Threads of RustDDS, by thread id: what each is.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DdsThreads(pub BTreeMap<u32, &'static str>);

/// What a thread name is, if it is one of RustDDS's.
pub fn kind_of(comm: &str) -> Option<&'static str> {
    KNOWN.iter().find(|(prefix, _)| comm.trim_end().starts_with(prefix)).map(|(_, what)| *what)
}

impl DdsThreads {
    /// From (thread id, name) pairs.
    pub fn from_names<'a>(threads: impl IntoIterator<Item = (u32, &'a str)>) -> Self {
        DdsThreads(threads.into_iter().filter_map(|(tid, comm)| kind_of(comm).map(|k| (tid, k))).collect())
    }

    /// This process's RustDDS threads now (`/proc/self/task`); empty where there is no /proc.
    pub fn of_this_process() -> Self {
        let mut v = Vec::new();
        for e in std::fs::read_dir("/proc/self/task").into_iter().flatten().flatten() {
            let Some(tid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else { continue };
            if let Ok(comm) = std::fs::read_to_string(e.path().join("comm")) {
                v.push((tid, comm));
            }
        }
        Self::from_names(v.iter().map(|(t, c)| (*t, c.as_str())))
    }

    /// This process's threads that `before` did not have, once one of each known kind is there
    /// or `wait` has passed (a new thread names itself when it starts, a moment after it exists).
    pub fn new_since(before: &DdsThreads, wait: Duration) -> DdsThreads {
        let end = std::time::Instant::now() + wait;
        loop {
            let own = DdsThreads::of_this_process().since(before);
            let all = KNOWN.iter().all(|(_, what)| own.0.values().any(|k| k == what));
            if all || std::time::Instant::now() >= end {
                return own;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// The threads of `self` that `before` did not have (a participant's own, created between).
    pub fn since(&self, before: &DdsThreads) -> DdsThreads {
        DdsThreads(self.0.iter().filter(|(t, _)| !before.0.contains_key(t)).map(|(t, k)| (*t, *k)).collect())
    }

    /// These threads if they are one participant's (at most one of each kind), else none: a
    /// participant created meanwhile elsewhere in the process makes them ambiguous, and a watch
    /// of another participant's threads would stop this node when that one ends.
    pub fn one_participant(self) -> DdsThreads {
        let one = KNOWN.iter().all(|(_, what)| self.0.values().filter(|k| *k == what).count() <= 1);
        if one {
            self
        } else {
            DdsThreads::default()
        }
    }

    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The threads of `self` missing from `now`, said in a sentence; None when all are there.
    pub fn lost_in(&self, now: &DdsThreads) -> Option<String> {
        let lost: Vec<String> = self
            .0
            .iter()
            .filter(|(t, k)| now.0.get(t) != Some(k))
            .map(|(t, k)| format!("{k} thread (tid {t})"))
            .collect();
        (!lost.is_empty()).then(|| {
            format!(
                "the DDS {} ended: this node can no longer send or receive (rustdds 0.15.1 ends them \
                 when poll fails, e.g. with EINTR after the process was stopped and continued: \
                 SIGSTOP/SIGCONT, Ctrl-Z); stopping the node so that it can be started again",
                lost.join(" and ")
            )
        })
    }
}

/// Check `own` every `period`; on a loss, log it, keep it in `failure` and trigger `token`.
/// Must run inside a tokio runtime.
pub fn spawn_watch(
    own: DdsThreads,
    token: ShutdownToken,
    failure: Arc<Mutex<Option<String>>>,
    period: Duration,
) -> JoinHandle<()> {
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(period);
        loop {
            tick.tick().await;
            if let Some(why) = own.lost_in(&DdsThreads::of_this_process()) {
                log::error!("{why}");
                *failure.lock().unwrap_or_else(|e| e.into_inner()) = Some(why);
                token.trigger();
                return;
            }
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_participants_own_threads_and_their_loss() {
        let before = DdsThreads::from_names([(10, "main"), (11, "RustDDS Partici\n"), (12, "RustDDS discove")]);
        let after = DdsThreads::from_names([
            (10, "main"),
            (11, "RustDDS Partici"),
            (12, "RustDDS discove"),
            (20, "tokio-runtime-w"),
            (21, "RustDDS Partici\n"),
            (22, "RustDDS discove\n"),
        ]);
        let own = after.since(&before);
        assert_eq!(own.0.into_iter().collect::<Vec<_>>(), vec![(21, "event loop"), (22, "discovery")]);
        let own = after.since(&before).one_participant();
        assert_eq!(own.0.len(), 2, "one participant's");
        assert_eq!(own.lost_in(&after), None, "all there");
        // two participants' threads together are ambiguous: not watched
        assert!(after.since(&DdsThreads::default()).one_participant().is_empty());
        // another participant of the process ending is not ours
        let other_gone = DdsThreads::from_names([(21, "RustDDS Partici"), (22, "RustDDS discove")]);
        assert_eq!(own.lost_in(&other_gone), None);
        // our event loop gone (a reused thread id with another name counts as gone)
        let now = DdsThreads::from_names([(21, "tokio-runtime-w"), (22, "RustDDS discove")]);
        let why = own.lost_in(&now).expect("lost");
        assert!(why.starts_with("the DDS event loop thread (tid 21) ended"), "{why}");
        assert!(!why.contains("tid 22"), "{why}");
    }

    /// This process's own threads: a thread named as RustDDS's is seen, and seen gone.
    #[test]
    fn reads_this_process_threads() {
        let before = DdsThreads::of_this_process();
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let t = std::thread::Builder::new().name("RustDDS Participant 7 event loop".into()).spawn(move || {
            let _ = rx.recv();
        });
        let t = t.unwrap();
        let mut own = DdsThreads::of_this_process().since(&before);
        for _ in 0..200 {
            if own.0.values().any(|k| *k == "event loop") {
                break;
            }
            std::thread::sleep(Duration::from_millis(5)); // it names itself once it runs
            own = DdsThreads::of_this_process().since(&before);
        }
        // (other tests of this process may start participants meanwhile: at least ours)
        assert!(own.0.values().any(|k| *k == "event loop"), "{own:?}");
        drop(tx);
        t.join().unwrap();
        assert!(own.lost_in(&DdsThreads::of_this_process()).is_some(), "the thread ended");
    }
}
