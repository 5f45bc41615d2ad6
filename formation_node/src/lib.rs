//! `formation_node`: what every node binary of the formation-control system shares.
//!
//! * [`args`]: `--ros-args` parsing (`-p`, `--params-file`, `-r`, `__ns`, `__node`, `--log-level`);
//! * [`params`]: [`ParamValue`], params-file matching, typed access;
//! * [`context`]: the ros2-client `Context` on `ROS_DOMAIN_ID`, node creation;
//! * [`names`]: topic name expansion and remapping;
//! * [`qos`]: named QoS profiles;
//! * [`clock`]: ROS time, `use_sim_time` with `/clock` (`rosgraph_msgs/msg/Clock`);
//! * [`shutdown`]: SIGINT/SIGTERM handling and orderly teardown;
//! * [`spinner`]: the node's background task (parameter services, match tracking), in place of
//!   ros2-client's `Spinner`, which would also read `/clock` as `builtin_interfaces/Time`;
//! * [`logging`]: stderr + `/rosout`, `ros_info!` …;
//! * [`reader`]: subscriptions → one bounded inbox per node, with drop and reject counts;
//! * [`watchdog`]: the controllers' safe stop on stale inputs;
//! * [`NodeShell`]: all of the above in one start-up call.
//!
//! ```no_run
//! # async fn run() -> formation_node::Result<()> {
//! use formation_node::{qos, NodeShell};
//! use formation_msgs::msg::ManeuverGoal;
//! let mut shell = NodeShell::start("planner_node", "/", std::env::args())?;
//! let rate = shell.params().get_f64_or("control_rate", 100.0)?;
//! let sub = shell.subscription::<ManeuverGoal>("/formation/maneuver_goal", qos::commands())?;
//! formation_node::ros_info!(shell, "started at {rate} Hz");
//! shell.shutdown_token().wait().await;
//! drop(sub);
//! shell.shutdown().await
//! # }
//! ```

pub mod agent_io;
pub mod agent_params;
pub mod agent_shell;
pub mod args;
pub mod base;
pub mod clock;
pub mod context;
pub mod control;
pub mod convert;
pub mod core_params;
pub mod dds_watch;
pub mod design_msg;
pub mod error;
pub mod logging;
pub mod names;
pub mod params;
pub mod qos;
pub mod reader;
pub mod security;
pub mod shell;
pub mod shutdown;
pub mod spinner;
pub mod stamped;
pub mod timing;
pub mod usage;
pub mod watchdog;
pub mod wire;

pub use args::{LogLevel, RemapRule, RosArgs};
pub use clock::Clock;
pub use core_params::core_lookup;
pub use error::{Error, ParamSource, Result};
pub use logging::NodeLogger;
pub use names::NameResolver;
pub use params::{ParamValue, Params};
pub use shell::NodeShell;
pub use shutdown::ShutdownToken;
pub use timing::Timing;

/// Re-exports so that node crates need not name ros2-client for the common types.
pub use ros2_client::{Publisher, QosProfile, ROSTime, Subscription};
