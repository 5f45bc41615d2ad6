//! The one way a node reads its subscriptions: each subscription drained by its own task into
//! ONE bounded channel per node ([`Inbox`]), through a mapping that turns a wire message into the
//! node's event — or rejects it with a reason (counted, logged rate-limited, never fatal).
//!
//! Bounded everywhere: when the node's loop falls behind and the channel is full, the newest
//! message is dropped and counted ([`InboxStats::dropped`]) instead of memory growing without
//! limit. [`Inbox::stop`] ends the reader tasks before the node shuts down (so RustDDS does not
//! log spurious "Cannot remove Reader" errors).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use futures::StreamExt;
use ros2_client::{Message, Subscription};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

/// Default capacity of a node's inbox: many control periods of every input at 100 Hz.
pub const DEFAULT_CAPACITY: usize = 4096;

/// What a mapping says about one wire message.
pub enum Verdict<E> {
    /// Forward this event.
    Forward(E),
    /// Not for this node, silently skipped (not an error).
    Skip,
    /// Malformed or not allowed: rejected, with the reason (topic is prefixed when logged).
    Reject(String),
    /// A message that bundles several (e.g. a follower's relative measurements of both
    /// neighbours): each part forwarded, skipped or rejected on its own.
    Many(Vec<Verdict<E>>),
}

impl<E> Verdict<E> {
    /// The same verdict about `f(event)` (e.g. a node's own event type around a library's).
    pub fn map<F>(self, f: impl Fn(E) -> F + Copy) -> Verdict<F> {
        match self {
            Verdict::Forward(e) => Verdict::Forward(f(e)),
            Verdict::Skip => Verdict::Skip,
            Verdict::Reject(why) => Verdict::Reject(why),
            Verdict::Many(vs) => Verdict::Many(vs.into_iter().map(|v| v.map(f)).collect()),
        }
    }
}

/// Counters shared by a node's reader tasks.
#[derive(Debug, Default)]
pub struct InboxStats {
    received: AtomicU64,
    dropped: AtomicU64,
    rejected: AtomicU64,
    read_errors: AtomicU64,
}

impl InboxStats {
    /// Samples read from the subscriptions (each one DDS event), whatever became of them.
    pub fn received(&self) -> u64 {
        self.received.load(Ordering::Relaxed)
    }
    /// Messages dropped because the inbox was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
    /// Messages the mappings rejected.
    pub fn rejected(&self) -> u64 {
        self.rejected.load(Ordering::Relaxed)
    }
    /// DDS read (deserialization) errors.
    pub fn read_errors(&self) -> u64 {
        self.read_errors.load(Ordering::Relaxed)
    }
}

/// Log the first 10 of a kind, then every 100th.
fn worth_logging(n: u64) -> bool {
    n <= 10 || n.is_multiple_of(100)
}

/// Act on one verdict: forward (dropped and counted when the inbox is full), skip, or count and
/// log the rejection — the first ones *of this topic* (`topic_rejects`: a flood on one topic must
/// not hide the first rejections of another). False once the inbox is closed.
fn deliver<E>(
    verdict: Verdict<E>,
    tx: &mpsc::Sender<E>,
    stats: &InboxStats,
    topic: &str,
    topic_rejects: &mut u64,
) -> bool {
    match verdict {
        Verdict::Forward(ev) => match tx.try_send(ev) {
            Ok(()) => true,
            Err(mpsc::error::TrySendError::Full(_)) => {
                let n = stats.dropped.fetch_add(1, Ordering::Relaxed) + 1;
                if worth_logging(n) {
                    log::warn!("{topic}: inbox full, message dropped ({n} so far)");
                }
                true
            }
            Err(mpsc::error::TrySendError::Closed(_)) => false,
        },
        Verdict::Skip => true,
        Verdict::Reject(why) => {
            let n = stats.rejected.fetch_add(1, Ordering::Relaxed) + 1;
            *topic_rejects += 1;
            if worth_logging(*topic_rejects) {
                log::warn!("{topic}: rejected ({} on this topic, {n} in all so far): {why}", *topic_rejects);
            }
            true
        }
        Verdict::Many(parts) => parts.into_iter().all(|v| deliver(v, tx, stats, topic, topic_rejects)),
    }
}

/// Says when a reader task ends (its subscription dropped with it): at info for a removable
/// reader ([`Inbox::forward_keyed`]), else at debug.
struct DropLog(String, bool);

impl Drop for DropLog {
    fn drop(&mut self) {
        if self.1 {
            log::info!("reader of {} stopped (subscription dropped)", self.0);
        } else {
            log::debug!("reader of {} stopped (subscription dropped)", self.0);
        }
    }
}

/// A node's bounded inbox and the reader tasks that fill it.
pub struct Inbox<E> {
    rx: mpsc::Receiver<E>,
    tx: Option<mpsc::Sender<E>>,
    readers: Vec<JoinHandle<()>>,
    /// readers that can be removed again ([`Inbox::forward_keyed`]), by key
    keyed: std::collections::BTreeMap<String, JoinHandle<()>>,
    stats: Arc<InboxStats>,
}

impl<E: Send + 'static> Inbox<E> {
    pub fn new(capacity: usize) -> Self {
        let (tx, rx) = mpsc::channel(capacity.max(1));
        Inbox {
            rx,
            tx: Some(tx),
            readers: Vec::new(),
            keyed: Default::default(),
            stats: Arc::new(InboxStats::default()),
        }
    }

    /// [`Inbox::forward`], removable again by `key` ([`Inbox::unforward`]; a reader of the same
    /// key is replaced).
    pub fn forward_keyed<M>(
        &mut self,
        key: &str,
        sub: Subscription<M>,
        topic: &str,
        map: impl FnMut(M) -> Verdict<E> + Send + 'static,
    ) where
        M: Message + Send + Sync + 'static,
    {
        let handle = self.spawn_reader(sub, topic, map, true);
        if let Some(old) = self.keyed.insert(key.to_string(), handle) {
            old.abort();
        }
    }

    /// Stop the reader of `key` (its subscription is dropped when the task ends); false if none.
    pub fn unforward(&mut self, key: &str) -> bool {
        match self.keyed.remove(key) {
            Some(h) => {
                h.abort();
                true
            }
            None => false,
        }
    }

    /// The keys of the removable readers.
    pub fn keys(&self) -> Vec<String> {
        self.keyed.keys().cloned().collect()
    }

    /// Drain `sub` (on `topic`, for log lines) into the inbox through `map`.
    pub fn forward<M>(&mut self, sub: Subscription<M>, topic: &str, map: impl FnMut(M) -> Verdict<E> + Send + 'static)
    where
        M: Message + Send + Sync + 'static,
    {
        let handle = self.spawn_reader(sub, topic, map, false);
        self.readers.push(handle);
    }

    fn spawn_reader<M>(
        &mut self,
        sub: Subscription<M>,
        topic: &str,
        mut map: impl FnMut(M) -> Verdict<E> + Send + 'static,
        removable: bool,
    ) -> JoinHandle<()>
    where
        M: Message + Send + Sync + 'static,
    {
        let tx = self.tx.clone().expect("Inbox::forward after close");
        let stats = self.stats.clone();
        let topic = topic.to_string();
        tokio::spawn(async move {
            let _dropped = DropLog(topic.clone(), removable);
            let mut topic_rejects = 0;
            let mut s = std::pin::pin!(sub.async_stream());
            while let Some(r) = s.next().await {
                match r {
                    Ok((m, _info)) => {
                        stats.received.fetch_add(1, Ordering::Relaxed);
                        if !deliver(map(m), &tx, &stats, &topic, &mut topic_rejects) {
                            break;
                        }
                    }
                    Err(e) => {
                        let n = stats.read_errors.fetch_add(1, Ordering::Relaxed) + 1;
                        if worth_logging(n) {
                            log::warn!("{topic}: read error ({n} so far): {e:?}");
                        }
                    }
                }
            }
        })
    }

    /// A sender for events that come from elsewhere than a subscription (a worker thread's
    /// results: `blocking_send` there); None once closed.
    pub fn sender(&self) -> Option<mpsc::Sender<E>> {
        self.tx.clone()
    }

    /// No more subscriptions: the inbox ends (`recv` → None) when every reader task has ended.
    pub fn close(&mut self) {
        self.tx = None;
    }

    /// The next event (None when closed and every reader ended).
    pub async fn recv(&mut self) -> Option<E> {
        self.rx.recv().await
    }

    /// A non-blocking receive.
    pub fn try_recv(&mut self) -> Option<E> {
        self.rx.try_recv().ok()
    }

    pub fn stats(&self) -> Arc<InboxStats> {
        self.stats.clone()
    }

    /// Stop the reader tasks and wait for them (their subscriptions are dropped).
    pub async fn stop(mut self) {
        self.tx = None;
        let mut all = std::mem::take(&mut self.readers);
        all.extend(std::mem::take(&mut self.keyed).into_values());
        stop_readers(all).await;
    }
}

/// Stop the tasks that own subscriptions and wait for them, so the subscriptions are dropped
/// before the node shuts down (otherwise RustDDS logs spurious "Cannot remove Reader" errors).
pub async fn stop_readers(readers: Vec<JoinHandle<()>>) {
    for r in &readers {
        r.abort();
    }
    for r in readers {
        let _ = r.await;
    }
}
