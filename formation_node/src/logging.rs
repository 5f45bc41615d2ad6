//! Logging to stderr (ROS console format) and to `/rosout`.
//!
//! * [`init`] installs a `log` crate backend: `log::info!(..)` anywhere in the program prints
//!   `[INFO] [1712345678.123456789] [agent_3.agent_node]: text` on stderr and, once a node is
//!   attached ([`attach_rosout`], done by `NodeShell`), publishes it on `/rosout`.
//!   Records from the DDS stack (`rustdds`, `ros2_client`, `mio`, …) go to stderr only, at
//!   `warn` and above (`FORMATION_DDS_LOG=info|debug|…` changes that), each kind repeated at
//!   most 10 times and then once in 10 000 ([`Repeats`]; with `FORMATION_DDS_LOG` set, all).
//! * The level is `--log-level` (default `info`).
//! * Macros [`ros_info!`](crate::ros_info) etc. log through a specific [`NodeLogger`].

use std::{
    cell::Cell,
    io::Write,
    sync::{Arc, Mutex, OnceLock},
};

use ros2_client::{
    builtin_interfaces::Time,
    log::LogLevel as RosLevel,
    rosout::{NodeLoggingHandle, RosoutRaw},
};

use crate::args::LogLevel;

/// A node's logger: its ROS logger name (`agent_3.agent_node`) and its rosout writer.
#[derive(Clone)]
pub struct NodeLogger {
    name: Arc<str>,
    rosout: Option<Arc<NodeLoggingHandle>>,
    level: log::LevelFilter,
}

impl std::fmt::Debug for NodeLogger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeLogger").field("name", &self.name).field("rosout", &self.rosout.is_some()).finish()
    }
}

/// The ROS logger name of a node: namespace tokens and name joined by '.'.
pub fn logger_name(node_fqn: &str) -> String {
    node_fqn.trim_start_matches('/').replace('/', ".")
}

fn ros_level(l: log::Level, fatal: bool) -> RosLevel {
    match l {
        _ if fatal => RosLevel::Fatal,
        log::Level::Error => RosLevel::Error,
        log::Level::Warn => RosLevel::Warn,
        log::Level::Info => RosLevel::Info,
        log::Level::Debug | log::Level::Trace => RosLevel::Debug,
    }
}

fn level_tag(l: log::Level, fatal: bool) -> &'static str {
    match l {
        _ if fatal => "FATAL",
        log::Level::Error => "ERROR",
        log::Level::Warn => "WARN",
        log::Level::Info => "INFO",
        log::Level::Debug => "DEBUG",
        log::Level::Trace => "TRACE",
    }
}

thread_local! {
    /// Set while publishing to rosout, so that DDS logging from inside the publish does not
    /// recurse into rosout.
    static IN_ROSOUT: Cell<bool> = const { Cell::new(false) };
}

fn write_stderr(level: &str, logger: &str, msg: &std::fmt::Arguments<'_>) {
    let t = crate::clock::wall_now().to_nanos();
    let (s, ns) = (t.div_euclid(1_000_000_000), t.rem_euclid(1_000_000_000));
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "[{level}] [{s}.{ns:09}] [{logger}]: {msg}");
}

impl NodeLogger {
    /// A logger without rosout (stderr only).
    pub fn stderr_only(name: &str, level: impl Into<log::LevelFilter>) -> NodeLogger {
        NodeLogger { name: name.into(), rosout: None, level: level.into() }
    }

    pub fn level(&self) -> log::LevelFilter {
        self.level
    }

    /// A logger for a node (stderr + rosout).
    pub fn for_node(node: &ros2_client::Node, level: LogLevel) -> NodeLogger {
        NodeLogger {
            name: logger_name(&node.fully_qualified_name()).into(),
            rosout: Some(Arc::new(node.logging_handle())),
            level: level.to_filter(),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn enabled(&self, level: log::Level) -> bool {
        level <= self.level
    }

    /// Log one message (what the macros call).
    pub fn log(
        &self,
        level: log::Level,
        fatal: bool,
        file: &str,
        line: u32,
        function: &str,
        args: std::fmt::Arguments<'_>,
    ) {
        if !self.enabled(level) && !fatal {
            return;
        }
        write_stderr(level_tag(level, fatal), &self.name, &args);
        if let Some(h) = &self.rosout {
            if IN_ROSOUT.with(|c| c.replace(true)) {
                return; // already inside a rosout publish on this thread
            }
            let msg = args.to_string();
            h.rosout_raw(Time::now(), ros_level(level, fatal), &self.name, &msg, file, function, line);
            IN_ROSOUT.with(|c| c.set(false));
        }
    }
}

/// Things the `ros_*!` macros accept: `NodeShell`, `NodeLogger`.
pub trait AsLogger {
    fn as_logger(&self) -> &NodeLogger;
}
impl AsLogger for NodeLogger {
    fn as_logger(&self) -> &NodeLogger {
        self
    }
}
impl<T: AsLogger + ?Sized> AsLogger for &T {
    fn as_logger(&self) -> &NodeLogger {
        (**self).as_logger()
    }
}

/// `ros_info!(shell, "x = {}", x)`: log at info to stderr and rosout of that node.
#[macro_export]
macro_rules! ros_info {
    ($n:expr, $($arg:tt)+) => {
        $crate::logging::AsLogger::as_logger(&$n).log(::log::Level::Info, false, file!(), line!(), module_path!(), format_args!($($arg)+))
    };
}
/// Like [`ros_info!`] at debug level.
#[macro_export]
macro_rules! ros_debug {
    ($n:expr, $($arg:tt)+) => {
        $crate::logging::AsLogger::as_logger(&$n).log(::log::Level::Debug, false, file!(), line!(), module_path!(), format_args!($($arg)+))
    };
}
/// Like [`ros_info!`] at warn level.
#[macro_export]
macro_rules! ros_warn {
    ($n:expr, $($arg:tt)+) => {
        $crate::logging::AsLogger::as_logger(&$n).log(::log::Level::Warn, false, file!(), line!(), module_path!(), format_args!($($arg)+))
    };
}
/// Like [`ros_info!`] at error level.
#[macro_export]
macro_rules! ros_error {
    ($n:expr, $($arg:tt)+) => {
        $crate::logging::AsLogger::as_logger(&$n).log(::log::Level::Error, false, file!(), line!(), module_path!(), format_args!($($arg)+))
    };
}
/// Like [`ros_info!`] at fatal level (always printed).
#[macro_export]
macro_rules! ros_fatal {
    ($n:expr, $($arg:tt)+) => {
        $crate::logging::AsLogger::as_logger(&$n).log(::log::Level::Error, true, file!(), line!(), module_path!(), format_args!($($arg)+))
    };
}

// ------------------------------------------------------------------------------------------
// `log` crate backend

/// DDS-stack records of one kind (target and the message's first [`REPEAT_KEY`] characters)
/// that repeat: the first [`REPEAT_SHOWN`] are written, then one in [`REPEAT_EVERY`] with the
/// count (unless `FORMATION_DDS_LOG` is set: then every record is written). RustDDS 0.15.1 with security logs an error for every sample of an endpoint pair whose
/// crypto tokens never came (`Could not find a remote EndpointCryptoHandle ...`), about 2300 a
/// second in the secured world: writing them cost it most of its CPU (perf: 78 % in the kernel's
/// file write path) and the secured realtime run its 100 Hz (docs/upstream/rustdds-crypto-handle-flood.md).
#[derive(Debug, Default)]
pub struct Repeats {
    counts: std::collections::HashMap<String, u64>,
}

pub const REPEAT_SHOWN: u64 = 10;
pub const REPEAT_EVERY: u64 = 10_000;
pub const REPEAT_KEY: usize = 64;
/// At most this many kinds are counted (then every further kind is written).
const REPEAT_KINDS: usize = 4096;

/// Is the `n`-th occurrence of a repeating message said? The first [`REPEAT_SHOWN`] are, then
/// every `every`-th (the nodes' rate limit for bad input and faults that repeat every tick).
pub fn said(n: u64, every: u64) -> bool {
    n <= REPEAT_SHOWN || n.is_multiple_of(every)
}

impl Repeats {
    /// Is this record written? Some(n): yes, the n-th of its kind; None: dropped.
    pub fn admit(&mut self, target: &str, msg: &str) -> Option<u64> {
        let key: String = target.chars().chain(" ".chars()).chain(msg.chars().take(REPEAT_KEY)).collect();
        if self.counts.len() >= REPEAT_KINDS && !self.counts.contains_key(&key) {
            return Some(1);
        }
        let n = self.counts.entry(key).or_default();
        *n += 1;
        said(*n, REPEAT_EVERY).then_some(*n)
    }
}

struct Backend {
    repeats: Mutex<Repeats>,
    node: Mutex<Option<NodeLogger>>,
    default_name: Mutex<String>,
    app_level: Mutex<log::LevelFilter>,
    dds_level: log::LevelFilter,
    dds_level_explicit: bool,
}

static BACKEND: OnceLock<Backend> = OnceLock::new();

const DDS_TARGETS: &[&str] =
    &["rustdds", "ros2_client", "mio", "polling", "async_io", "async_channel", "tokio", "tracing", "socket2"];

/// DDS-stack warnings that are routine here: RustDDS warns on every UDP datagram above the MTU.
/// Shown only at error level unless `FORMATION_DDS_LOG` is set.
const NOISY_TARGETS: &[&str] = &["rustdds::network::udp_sender"];

fn dds_level_for(target: &str, configured: log::LevelFilter, explicit: bool) -> log::LevelFilter {
    if !explicit {
        let noisy = NOISY_TARGETS.iter().any(|t| target.starts_with(t))
            // ros2-client warns "ROS_DISTRO is not set" in every process started outside a ROS
            // environment (a mismatching ROS_DISTRO is still reported).
            || (target.starts_with("ros2_client::distributions") && std::env::var_os("ROS_DISTRO").is_none());
        if noisy {
            return configured.min(log::LevelFilter::Error);
        }
    }
    configured
}

fn is_dds_target(target: &str) -> bool {
    DDS_TARGETS.iter().any(|t| target == *t || target.starts_with(&format!("{t}::")))
}

struct Facade;

impl log::Log for Facade {
    fn enabled(&self, m: &log::Metadata<'_>) -> bool {
        let Some(b) = BACKEND.get() else { return false };
        let lvl = if is_dds_target(m.target()) {
            dds_level_for(m.target(), b.dds_level, b.dds_level_explicit)
        } else {
            *b.app_level.lock().unwrap_or_else(|e| e.into_inner())
        };
        m.level() <= lvl
    }

    fn log(&self, r: &log::Record<'_>) {
        if !self.enabled(r.metadata()) {
            return;
        }
        let Some(b) = BACKEND.get() else { return };
        if is_dds_target(r.target()) {
            if b.dds_level_explicit {
                // FORMATION_DDS_LOG asks for the DDS stack's records: all of them
                return write_stderr(level_tag(r.level(), false), r.target(), r.args());
            }
            let text = r.args().to_string();
            let n = b.repeats.lock().unwrap_or_else(|e| e.into_inner()).admit(r.target(), &text);
            match n {
                Some(n) if n == REPEAT_SHOWN => write_stderr(
                    level_tag(r.level(), false),
                    r.target(),
                    &format_args!("{text} [{n} like this: from now on 1 in {REPEAT_EVERY} is shown]"),
                ),
                Some(n) if n > REPEAT_SHOWN => write_stderr(
                    level_tag(r.level(), false),
                    r.target(),
                    &format_args!("{text} [{n} like this so far]"),
                ),
                Some(_) => write_stderr(level_tag(r.level(), false), r.target(), r.args()),
                None => {}
            }
            return;
        }
        let node = b.node.lock().unwrap_or_else(|e| e.into_inner()).clone();
        match node {
            Some(n) => n.log(
                r.level(),
                false,
                r.file().unwrap_or("?"),
                r.line().unwrap_or(0),
                r.module_path().unwrap_or("?"),
                *r.args(),
            ),
            None => {
                let name = b.default_name.lock().unwrap_or_else(|e| e.into_inner()).clone();
                write_stderr(level_tag(r.level(), false), &name, r.args());
            }
        }
    }

    fn flush(&self) {
        let _ = std::io::stderr().flush();
    }
}

/// Install the `log` backend (once per process; later calls only change the level and name).
/// `name` is the logger name used before a node is attached. Returns false if another `log`
/// backend was installed first (then only the `ros_*!` macros reach rosout).
pub fn init(name: &str, level: LogLevel) -> bool {
    let explicit = std::env::var("FORMATION_DDS_LOG").ok().and_then(|v| v.parse::<log::LevelFilter>().ok());
    let dds_level = explicit.unwrap_or(log::LevelFilter::Warn);
    let mut fresh = false;
    let b = BACKEND.get_or_init(|| {
        fresh = true;
        Backend {
            repeats: Mutex::new(Repeats::default()),
            node: Mutex::new(None),
            default_name: Mutex::new(name.to_string()),
            app_level: Mutex::new(level.to_filter()),
            dds_level,
            dds_level_explicit: explicit.is_some(),
        }
    });
    if fresh {
        if log::set_logger(&Facade).is_err() {
            return false;
        }
    } else {
        *b.default_name.lock().unwrap_or_else(|e| e.into_inner()) = name.to_string();
        *b.app_level.lock().unwrap_or_else(|e| e.into_inner()) = level.to_filter();
    }
    log::set_max_level(level.to_filter().max(dds_level));
    true
}

/// Route `log` records to this node's rosout as well.
pub fn attach_rosout(logger: &NodeLogger) {
    if let Some(b) = BACKEND.get() {
        *b.node.lock().unwrap_or_else(|e| e.into_inner()) = Some(logger.clone());
    }
}

/// Stop routing `log` records to rosout (before the node is dropped).
pub fn detach_rosout() {
    if let Some(b) = BACKEND.get() {
        *b.node.lock().unwrap_or_else(|e| e.into_inner()) = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// RustDDS's flood: one kind (the GUIDs after the first 64 characters differ) is written 10
    /// times, then once in 10 000; another kind and another target are counted apart.
    #[test]
    fn a_repeated_dds_record_is_written_ten_times_then_once_in_ten_thousand() {
        let mut r = Repeats::default();
        let flood = |i: u64| {
            format!("Could not find a remote EndpointCryptoHandle for the (local_endpoint_guid, proxy_guid) pair ({i})")
        };
        let t = "rustdds::security::security_plugins";
        let written: Vec<u64> = (1..=30_000).filter_map(|i| r.admit(t, &flood(i))).collect();
        let want: Vec<u64> = (1..=10).chain([10_000, 20_000, 30_000]).collect();
        assert_eq!(written, want);
        assert_eq!(r.admit(t, "Submessage decoding failed"), Some(1), "another kind");
        assert_eq!(r.admit("rustdds::rtps::message_receiver", &flood(1)), Some(1), "another target");
    }
}
