//! formation_core — the mathematics of distributed non-uniform scaling formation control
//! (He & Jing, "Distributed Non-Uniform Scaling Control of Multi-Agent Formation via
//! Matrix-Valued Constraints"), with the corrections of `shared/paper/NOTES.md`.
//!
//! No ROS, no DDS: every node is a thin shell around these functions, and every law can be
//! tested here without a network.

pub mod attitude;
pub mod config;
pub mod error;

pub use error::{FormationError, Result};
pub mod design;
pub mod geometry;
pub mod graph;
pub mod laplacian;
pub mod laws;
pub mod names;
pub mod param_file;
pub mod params;
pub mod platform;
pub mod rate;
pub mod reconfig;

pub use design::{check, CheckReport, Design};
pub use params::{AgentParams, FollowerParams, LeaderParams, ParamValue};
pub mod initial;
pub mod maneuver;
pub mod sensing_design;
pub mod shapes;
pub mod sim;
pub mod summary;
