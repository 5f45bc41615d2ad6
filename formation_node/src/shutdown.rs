//! Graceful shutdown: a [`ShutdownToken`] triggered by SIGINT / SIGTERM (or by the program),
//! and [`stop_node`], which tears a node down in the order RustDDS needs.

use std::{
    sync::{Arc, RwLock},
    time::Duration,
};

use ros2_client::{Context, Node};
use tokio::{sync::watch, task::JoinHandle};

use crate::{
    error::{Error, Result},
    spinner::Spinner,
};

/// Which signal arrived.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    Interrupt,
    Terminate,
}

/// A cloneable "stop now" flag that can be awaited.
#[derive(Clone, Debug)]
pub struct ShutdownToken {
    tx: Arc<watch::Sender<bool>>,
    rx: watch::Receiver<bool>,
}

impl Default for ShutdownToken {
    fn default() -> Self {
        Self::new()
    }
}

impl ShutdownToken {
    pub fn new() -> Self {
        let (tx, rx) = watch::channel(false);
        ShutdownToken { tx: Arc::new(tx), rx }
    }
    /// Request shutdown (idempotent).
    pub fn trigger(&self) {
        self.tx.send_replace(true);
    }
    pub fn is_triggered(&self) -> bool {
        *self.rx.borrow()
    }
    /// Resolves once [`Self::trigger`] was called (at once if it already was).
    pub async fn wait(&self) {
        let mut rx = self.rx.clone();
        // The sender lives in `self`, so this cannot fail while we wait.
        let _ = rx.wait_for(|v| *v).await;
    }
}

/// Resolves on the first SIGINT or SIGTERM. Must run inside a tokio runtime.
pub async fn wait_for_signal() -> Result<Signal> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        let mut int = signal(SignalKind::interrupt()).map_err(Error::Signal)?;
        let mut term = signal(SignalKind::terminate()).map_err(Error::Signal)?;
        tokio::select! {
            _ = int.recv() => Ok(Signal::Interrupt),
            _ = term.recv() => Ok(Signal::Terminate),
        }
    }
    #[cfg(not(unix))]
    {
        tokio::signal::ctrl_c().await.map_err(Error::Signal)?;
        Ok(Signal::Interrupt)
    }
}

/// Trigger `token` on SIGINT/SIGTERM. A second signal exits the process at once (status 130).
/// The handlers are installed before this returns.
pub fn install_signal_handlers(token: &ShutdownToken) -> Result<JoinHandle<()>> {
    let handle = tokio::runtime::Handle::try_current().map_err(|_| Error::NoRuntime("install_signal_handlers"))?;
    #[cfg(unix)]
    {
        use tokio::signal::unix::{signal, SignalKind};
        // Create the streams here (inside the runtime) so that a signal arriving right after
        // start-up is not lost.
        let _guard = handle.enter();
        let mut int = signal(SignalKind::interrupt()).map_err(Error::Signal)?;
        let mut term = signal(SignalKind::terminate()).map_err(Error::Signal)?;
        let token = token.clone();
        Ok(handle.spawn(async move {
            let first = tokio::select! {
                _ = int.recv() => "SIGINT",
                _ = term.recv() => "SIGTERM",
            };
            log::info!("{first} received, shutting down");
            token.trigger();
            tokio::select! {
                _ = int.recv() => {},
                _ = term.recv() => {},
            }
            eprintln!("second signal: exiting immediately");
            std::process::exit(130);
        }))
    }
    #[cfg(not(unix))]
    {
        let token = token.clone();
        Ok(handle.spawn(async move {
            if tokio::signal::ctrl_c().await.is_ok() {
                token.trigger();
            }
        }))
    }
}

/// Tear down a node: stop the [`Spinner`] and wait (at most `timeout`) for it (its parameter
/// services go with it), drop the node, then the context. Drop every publisher, subscription
/// and rosout handle ([`crate::logging::NodeLogger`]) of the node first.
///
/// Why this order: a DDS writer dropped after its participant logs "Cannot remove Writer", so the
/// context goes last, after the spinner's service writers and the node's own writers
/// (parameter events, rosout).
pub async fn stop_node(
    node: Arc<RwLock<Node>>,
    spinner: Option<Spinner>,
    context: Context,
    timeout: Duration,
) -> Result<()> {
    let res = match spinner {
        Some(s) => s.stop(timeout).await,
        None => Ok(()),
    };
    // The spinner holds only a weak reference: this is the last one unless the caller kept a clone.
    match Arc::try_unwrap(node) {
        Ok(lock) => drop(lock.into_inner().unwrap_or_else(|e| e.into_inner())),
        Err(shared) => {
            log::warn!("node still shared at shutdown; it is dropped with its last reference");
            drop(shared);
        }
    }
    drop(context);
    res
}
