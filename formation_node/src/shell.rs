//! [`NodeShell`]: args → params → context → node → spinner → clock, in one call, and the
//! orderly reverse on [`NodeShell::shutdown`].

use std::{
    future::Future,
    sync::{Arc, Mutex, RwLock, RwLockReadGuard, RwLockWriteGuard},
    time::Duration,
};

use formation_msgs::RosMessage;
use ros2_client::{Context, Message, Node, Publisher, QosProfile, ROSTime, Subscription};
use tokio::task::JoinHandle;

use crate::{
    args::{LogLevel, RosArgs},
    clock::{self, Clock},
    context,
    dds_watch::{self, DdsThreads},
    error::{Error, Result},
    logging::{self, AsLogger, NodeLogger},
    names::NameResolver,
    params::Params,
    shutdown::{self, ShutdownToken},
    spinner::{MatchTracker, Spinner},
};

/// Options of [`NodeShell::start_with`].
#[derive(Debug, Clone)]
pub struct ShellOptions {
    /// Trigger the shutdown token on SIGINT/SIGTERM (default true).
    pub signal_handlers: bool,
    /// Install the `log` backend (default true).
    pub install_logger: bool,
    /// Domain id; `None` = from `ROS_DOMAIN_ID`.
    pub domain_id: Option<u16>,
    /// How long [`NodeShell::shutdown`] waits for the spinner (default 5 s).
    pub stop_timeout: Duration,
}

impl Default for ShellOptions {
    fn default() -> Self {
        ShellOptions {
            signal_handlers: true,
            install_logger: true,
            domain_id: None,
            stop_timeout: Duration::from_secs(5),
        }
    }
}

/// A running ROS 2 node with everything a formation node needs.
///
/// Drop every publisher and subscription obtained from it before calling
/// [`Self::shutdown`] (they belong to the node's DDS participant).
pub struct NodeShell {
    args: RosArgs,
    params: Params,
    names: NameResolver,
    clock: Clock,
    logger: NodeLogger,
    token: ShutdownToken,
    stop_timeout: Duration,
    // Teardown order: clock task, spinner, node, context.
    clock_task: Option<JoinHandle<()>>,
    signal_task: Option<JoinHandle<()>>,
    /// [`crate::dds_watch`]: the participant's threads, checked once a second
    dds_task: Option<JoinHandle<()>>,
    dds_failure: Arc<Mutex<Option<String>>>,
    spinner: Option<Spinner>,
    matches: Arc<MatchTracker>,
    node: Option<Arc<RwLock<Node>>>,
    context: Option<Context>,
}

/// One participant created at a time by [`NodeShell::start_with`] (see [`DdsThreads::since`]).
static DDS_CREATE: Mutex<()> = Mutex::new(());

/// The node's context and its participant's own rustdds threads: those that appear while it is
/// created (one participant at a time in this process, so that two nodes started together do not
/// take each other's).
fn create_context_watched(
    domain: u16,
    enclave: Option<&str>,
    fqn: &str,
    fingerprint: Option<u64>,
) -> Result<(Context, DdsThreads)> {
    let _one = DDS_CREATE.lock().unwrap_or_else(|e| e.into_inner());
    let before = DdsThreads::of_this_process();
    let ctx = context::create_node_context(domain, enclave, fqn, fingerprint)?;
    Ok((ctx, DdsThreads::new_since(&before, Duration::from_millis(500)).one_participant()))
}

impl NodeShell {
    /// Start a node called `default_name` in `default_ns` (both overridable with
    /// `-r __node:=` / `-r __ns:=`), from the full command line `argv` (e.g. `std::env::args()`).
    /// Must be called inside a tokio runtime.
    pub fn start<I, S>(default_name: &str, default_ns: &str, argv: I) -> Result<NodeShell>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Self::start_with(default_name, default_ns, argv, ShellOptions::default())
    }

    /// [`Self::start`] with options.
    pub fn start_with<I, S>(default_name: &str, default_ns: &str, argv: I, opts: ShellOptions) -> Result<NodeShell>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        tokio::runtime::Handle::try_current().map_err(|_| Error::NoRuntime("NodeShell::start"))?;
        let args = RosArgs::parse(argv)?;
        let name = args.node_name(default_name);
        let ns = args.namespace(default_name, default_ns);
        let names = NameResolver::new(&ns, &name, default_name, args.remaps())?;
        let fqn = names.node_fqn();
        let lname = logging::logger_name(&fqn);
        let level = args.log_level_for(&lname).unwrap_or(LogLevel::Info);
        if opts.install_logger {
            logging::init(&lname, level);
        }
        for ign in args.ignored() {
            log::warn!("ignoring ROS argument '{ign}' (not supported)");
        }
        let params = args.params_for(&fqn)?;
        let use_sim_time = params.get_bool_or("use_sim_time", false)?;

        let domain = match opts.domain_id {
            Some(d) => d,
            None => context::domain_id_from_env()?,
        };
        let fingerprint = match params.get("design_fingerprint").and_then(|v| v.as_i64()) {
            Some(f) if f != 0 => Some(f as u64),
            _ => None,
        };
        let (ctx, dds_own) = create_context_watched(domain, args.enclave(), &fqn, fingerprint)?;
        let mut node = context::create_node(&ctx, &names, &params)?;
        let logger = NodeLogger::for_node(&node, level);
        if opts.install_logger {
            logging::attach_rosout(&logger);
        }

        // Our own spinner, not ros2-client's `node.spinner()`: that one would also read `/clock`
        // as `builtin_interfaces/Time` (see `crate::spinner`).
        let (clock, clock_task) = if use_sim_time {
            let topic = names.resolve_name("/clock")?;
            let (c, t) = clock::spawn_sim_clock(&mut node, &topic)?;
            (c, Some(t))
        } else {
            (Clock::wall(), None)
        };
        let node = Arc::new(RwLock::new(node));
        let spinner = Spinner::start(&node, &ctx)?;
        let matches = Arc::clone(spinner.matches());

        let token = ShutdownToken::new();
        let signal_task = if opts.signal_handlers { Some(shutdown::install_signal_handlers(&token)?) } else { None };
        let dds_failure = Arc::new(Mutex::new(None));
        let dds_task = match dds_own.is_empty() {
            // no /proc, or other thread names (another rustdds): nothing to watch
            true => None,
            false => Some(dds_watch::spawn_watch(dds_own, token.clone(), dds_failure.clone(), Duration::from_secs(1))),
        };

        log::debug!("node {fqn} on domain {domain}, use_sim_time={use_sim_time}, {} parameters", params.len());
        Ok(NodeShell {
            args,
            params,
            names,
            clock,
            logger,
            token,
            stop_timeout: opts.stop_timeout,
            clock_task,
            signal_task,
            dds_task,
            dds_failure,
            spinner: Some(spinner),
            matches,
            node: Some(node),
            context: Some(ctx),
        })
    }

    /// The parsed command line.
    pub fn args(&self) -> &RosArgs {
        &self.args
    }
    /// Non-ROS arguments (program name first if it was in `argv`), for clap.
    pub fn app_args(&self) -> &[String] {
        self.args.app_args()
    }
    /// The node's parameters (files + `-p`).
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Base name after `__node` remapping.
    pub fn name(&self) -> &str {
        self.names.node_name()
    }
    /// Namespace after `__ns` remapping.
    pub fn namespace(&self) -> &str {
        self.names.namespace()
    }
    /// `/ns/name`.
    pub fn fully_qualified_name(&self) -> String {
        self.names.node_fqn()
    }
    /// The name resolver (expansion + remaps).
    pub fn names(&self) -> &NameResolver {
        &self.names
    }
    /// Fully qualified, remapped topic name.
    pub fn resolve_topic(&self, topic: &str) -> Result<String> {
        self.names.resolve(topic)
    }
    /// The ros2-client node (for services, parameters, graph queries). The node is shared with
    /// the spinner (it answers the parameter services from it): do not keep the guard across
    /// an `.await`.
    pub fn node(&self) -> RwLockReadGuard<'_, Node> {
        self.node.as_ref().expect("the node exists until shutdown").read().unwrap_or_else(|e| e.into_inner())
    }
    /// The node, for creating readers, writers and services. Do not keep the guard across an
    /// `.await`.
    pub fn node_mut(&mut self) -> RwLockWriteGuard<'_, Node> {
        self.node.as_ref().expect("the node exists until shutdown").write().unwrap_or_else(|e| e.into_inner())
    }

    /// Number of subscriptions (remote readers, in any process) matched with `publisher` now.
    /// ros2-client's `Publisher::get_subscription_count(&node)` needs ros2-client's spinner,
    /// which NodeShell does not run: use this.
    pub fn subscription_count<T: serde::Serialize>(&self, publisher: &Publisher<T>) -> usize {
        self.matches.subscription_count(publisher.guid())
    }
    /// Number of publishers (remote writers) matched with `subscription` now.
    pub fn publisher_count<T>(&self, subscription: &Subscription<T>) -> usize
    where
        T: 'static,
    {
        self.matches.publisher_count(subscription.guid())
    }
    /// Resolves once `publisher` has a matched subscription (at once if it has one). The future
    /// does not borrow the shell. In place of ros2-client's `Publisher::wait_for_subscription`.
    pub fn wait_for_subscription<T: serde::Serialize>(
        &self,
        publisher: &Publisher<T>,
    ) -> impl Future<Output = ()> + Send + 'static {
        self.matches.wait_for_subscription(publisher.guid())
    }
    /// Resolves once `subscription` has a matched publisher (at once if it has one).
    pub fn wait_for_publisher<T>(&self, subscription: &Subscription<T>) -> impl Future<Output = ()> + Send + 'static
    where
        T: 'static,
    {
        self.matches.wait_for_publisher(subscription.guid())
    }
    /// The match tracker behind [`Self::subscription_count`] and friends.
    pub fn matches(&self) -> &Arc<MatchTracker> {
        &self.matches
    }
    pub fn context(&self) -> &Context {
        self.context.as_ref().expect("the context exists until shutdown")
    }
    /// DDS domain id in use.
    pub fn domain_id(&self) -> u16 {
        self.context().domain_id()
    }
    pub fn clock(&self) -> &Clock {
        &self.clock
    }
    /// ROS time now (sim time if `use_sim_time`).
    pub fn now(&self) -> ROSTime {
        self.clock.now()
    }
    /// [`Self::now`] as a message time, for headers.
    pub fn now_msg(&self) -> formation_msgs::builtin_interfaces::Time {
        self.clock.now_msg()
    }
    pub fn use_sim_time(&self) -> bool {
        self.clock.is_sim()
    }
    pub fn logger(&self) -> &NodeLogger {
        &self.logger
    }
    /// Triggered by SIGINT/SIGTERM or [`ShutdownToken::trigger`].
    pub fn shutdown_token(&self) -> ShutdownToken {
        self.token.clone()
    }

    /// A publisher on `topic` (relative names are in the node namespace; remaps apply).
    pub fn publisher<T>(&mut self, topic: &str, qos: QosProfile) -> Result<Publisher<T>>
    where
        T: Message + RosMessage,
    {
        let name = self.names.resolve_name(topic)?;
        let mut node = self.node_mut();
        let t = node
            .create_topic(&name, T::message_type_name(), &qos)
            .map_err(|e| Error::dds(format!("create topic {name} ({})", T::ros_type_name()), e))?;
        node.create_publisher::<T>(&t, Some(qos)).map_err(|e| Error::dds(format!("create publisher on {name}"), e))
    }

    /// A subscription on `topic` (relative names are in the node namespace; remaps apply).
    pub fn subscription<T>(&mut self, topic: &str, qos: QosProfile) -> Result<Subscription<T>>
    where
        T: Message + RosMessage + 'static,
    {
        let name = self.names.resolve_name(topic)?;
        let mut node = self.node_mut();
        let t = node
            .create_topic(&name, T::message_type_name(), &qos)
            .map_err(|e| Error::dds(format!("create topic {name} ({})", T::ros_type_name()), e))?;
        node.create_subscription::<T>(&t, Some(qos))
            .map_err(|e| Error::dds(format!("create subscription on {name}"), e))
    }

    /// Orderly teardown: stop the clock task, stop the spinner and wait for it, drop the node,
    /// then the context. Drop publishers and subscriptions first.
    pub async fn shutdown(mut self) -> Result<()> {
        logging::detach_rosout();
        // Our logger holds the node's rosout writer: release it before the context goes.
        self.logger = NodeLogger::stderr_only(self.logger.name(), self.logger.level());
        if let Some(t) = self.clock_task.take() {
            t.abort();
            let _ = t.await;
        }
        if let Some(t) = self.signal_task.take() {
            t.abort();
        }
        if let Some(t) = self.dds_task.take() {
            t.abort();
        }
        let node = self.node.take();
        let ctx = self.context.take();
        let stopped = match (node, ctx) {
            (Some(node), Some(ctx)) => shutdown::stop_node(node, self.spinner.take(), ctx, self.stop_timeout).await,
            _ => Ok(()),
        };
        // a node whose DDS stopped ends with that error (its teardown errors are its consequence)
        match self.dds_failure.lock().unwrap_or_else(|e| e.into_inner()).take() {
            Some(why) => Err(Error::DdsStopped(why)),
            None => stopped,
        }
    }
}

impl AsLogger for NodeShell {
    fn as_logger(&self) -> &NodeLogger {
        &self.logger
    }
}

impl Drop for NodeShell {
    /// Best effort when [`NodeShell::shutdown`] was not called: stop tasks, node, context.
    fn drop(&mut self) {
        if self.node.is_none() {
            return;
        }
        logging::detach_rosout();
        self.logger = NodeLogger::stderr_only(self.logger.name(), self.logger.level());
        if let Some(t) = self.clock_task.take() {
            t.abort(); // the subscription is dropped when the runtime next polls / drops the task
        }
        if let Some(t) = self.signal_task.take() {
            t.abort();
        }
        if let Some(t) = self.dds_task.take() {
            t.abort(); // the participant's threads end with it: no loss to report
        }
        // Dropping the spinner stops its task at its next poll; the task and the context may
        // outlive this.
        self.spinner.take();
        self.node.take();
        self.context.take();
    }
}
