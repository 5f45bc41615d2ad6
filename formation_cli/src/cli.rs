//! The command line: subcommands and options (clap).

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use formation_core::config::LawKind;
use formation_core::platform::PlatformKind;
use formation_core::shapes::ShapeKind;
use formation_core::sim::YawModel;

use crate::error::WindowError;

#[derive(Parser, Debug)]
#[command(
    name = "formation",
    version,
    about = "Distributed non-uniform scaling formation control (He & Jing): design, simulation, plots"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) cmd: Cmd,
}

#[derive(Subcommand, Debug)]
pub(crate) enum Cmd {
    /// Check a formation against the paper's conditions (exit 1 when not admissible).
    Check {
        file: PathBuf,
        /// Print the full report as JSON.
        #[arg(long)]
        json: bool,
        /// Control rate (Hz) for the pipeline depth (default: the file's control_rate).
        #[arg(long)]
        rate: Option<f64>,
        /// Per-hop latency (ms) for the pipeline depth (default: the measured 0.27).
        #[arg(long = "hop-ms")]
        hop_ms: Option<f64>,
    },
    /// Print the targets g*_k(t) and rates ġ*_k(t) of the scenario's maneuver as JSON.
    Targets {
        file: PathBuf,
        /// Time (s); repeatable.
        #[arg(long = "at", required = true, allow_negative_numbers = true)]
        at: Vec<f64>,
        /// Take the scenario from this file instead.
        #[arg(long)]
        scenario: Option<PathBuf>,
    },
    /// Run the centralized reference simulation; write trajectory.csv, summary.json, paths.png,
    /// errors.png into --out. Each agent runs on its platform model (the file's `platform:`;
    /// trajectory.csv gains psi<k>,payload_yaw<k> for bases with a heading, summary.json the
    /// saturated ticks).
    Simulate {
        file: PathBuf,
        /// Take the scenario from this file instead (a `scenario:` file or a formation file).
        #[arg(long)]
        scenario: Option<PathBuf>,
        /// Zero-order-hold control rate in Hz (default: formation.control_rate).
        #[arg(long, conflicts_with = "continuous")]
        rate: Option<f64>,
        /// Continuous time (RK4) instead of the sampled loop.
        #[arg(long)]
        continuous: bool,
        /// RK4 step for --continuous (s).
        #[arg(long, requires = "continuous")]
        step: Option<f64>,
        /// Follower law (default: formation.law).
        #[arg(long)]
        law: Option<LawKind>,
        /// Seconds (default: scenario.duration, else the last table time).
        #[arg(long)]
        duration: Option<f64>,
        /// Relative-yaw measurements: `wrapped` to (−π, π] as the world node measures them, or the
        /// paper's `linear` law on unwrapped states.
        #[arg(long, default_value = "wrapped")]
        yaw: YawModel,
        /// Seed of the random initial states (replaces explicit initial states by random ones).
        #[arg(long)]
        seed: Option<u64>,
        /// Every agent on this platform (single_integrator, omni, diff_drive_payload), replacing
        /// the file's `platform:` kind (its parameters and per-agent overrides stay).
        #[arg(long)]
        platform: Option<PlatformKind>,
        /// Window A:B (s) of `max_error_window` (default 40:45).
        #[arg(long, value_parser = parse_window, default_value = "40:45")]
        window: (f64, f64),
        /// Output directory (created).
        #[arg(long)]
        out: PathBuf,
        /// Skip the PNG plots.
        #[arg(long)]
        no_plots: bool,
        /// A reconfiguration schedule (YAML `losses: [{ lose: [5], lost_at_tick: 1500,
        /// switch_at_tick: 1500 }]`, and `joins: [{ join: [10], switch_at_tick: 1500 }]` for the
        /// file's spares): agents lost for good, spares joining, and the tick each new design
        /// (`formation redesign`) applies from. Sampled law at the design's rate, single
        /// integrators; summary.json has the members' errors and every design.
        #[arg(long, conflicts_with_all = ["continuous", "rate", "platform"])]
        reconfigure: Option<PathBuf>,
    },
    /// The survivors' design when agents are lost for good, or spares join (issue 19): nominal poses unchanged,
    /// the sensing graph designed anew, θ kept when still admissible, a lost leader replaced by
    /// the nearest `gps: true` follower. Writes the formation file (stdout without --out); exit 1
    /// with the reason when no admissible design exists.
    Redesign {
        file: PathBuf,
        /// The agents lost (comma-separated ids).
        #[arg(long, value_delimiter = ',', required_unless_present = "join")]
        lose: Vec<u32>,
        /// Spares of the file (`formation.spares`) that join (comma-separated ids).
        #[arg(long, value_delimiter = ',')]
        join: Vec<u32>,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write the ROS 2 parameter file of one agent (stdout) or of all agents (--all --out-dir).
    Params {
        file: PathBuf,
        #[arg(long, conflicts_with = "all", required_unless_present = "all")]
        agent: Option<u32>,
        #[arg(long, requires = "out_dir")]
        all: bool,
        #[arg(long)]
        out_dir: Option<PathBuf>,
    },
    /// The DDS Security enclaves of the formation (issue 20): per node its enclave and the DDS
    /// topics it may publish and subscribe to (`tools/make_keystore.sh` makes the keystore).
    Enclaves { file: PathBuf },
    /// Build the sensing graph for a SHAPE file (a formation file without `sensing:`, optional
    /// `max_range`) and write the complete formation file (stdout without --out).
    Design {
        shape: PathBuf,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Generate a formation of N agents (nominal shape, designed sensing graph, the paper's
    /// scenario with random initial states of --seed) and write it (stdout without --out).
    Generate {
        n: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, default_value = "random")]
        shape: ShapeKind,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Add the agents' closing counters (DIR/logs/agent_*.log, leader_*.log: what each shed,
    /// its inbox's drops and rejections) to DIR/summary.json as `agents_closing`
    /// (`run_example.sh` does it once the agents have stopped).
    Collect { dir: PathBuf },
    /// Plot DIR/trajectory.csv (from `simulate` or the world node) into DIR/paths.png and
    /// DIR/errors.png.
    Plot {
        dir: PathBuf,
        /// Formation file: sensing links in the snapshots and leaders marked.
        #[arg(long)]
        formation: Option<PathBuf>,
    },
}

/// `--window A:B`: two finite numbers, A <= B.
fn parse_window(s: &str) -> Result<(f64, f64), WindowError> {
    let (a, b) = s.split_once(':').ok_or_else(|| WindowError::NotARange { text: s.to_string() })?;
    let number = |x: &str| x.trim().parse::<f64>().map_err(|_| WindowError::NotANumber { text: x.to_string() });
    let (a, b) = (number(a)?, number(b)?);
    if !(a.is_finite() && b.is_finite() && a <= b) {
        return Err(WindowError::Order { text: s.to_string() });
    }
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_errors_name_the_text() {
        assert_eq!(parse_window(" 4 : 6"), Ok((4.0, 6.0)));
        let e = |s: &str| parse_window(s).unwrap_err().to_string();
        assert_eq!(e("5"), "`5`: expected A:B, e.g. 40:45");
        assert_eq!(e("x:6"), "`x` is not a number");
        assert_eq!(e("4: y"), "` y` is not a number");
        assert_eq!(e("6:4"), "`6:4`: need finite A <= B");
        assert_eq!(e("0:inf"), "`0:inf`: need finite A <= B");
    }
}
