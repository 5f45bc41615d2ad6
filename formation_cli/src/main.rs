//! `formation` — design checks, targets, per-agent parameters, the centralized reference
//! simulation and plots for distributed non-uniform scaling formation control (He & Jing).
//!
//! Exit status: 0 success; 1 the formation is not admissible (`check`, or a command that needs an
//! admissible design); 2 bad input (unreadable or malformed file, unknown field, invalid item,
//! bad option), reported as one line `error: ...` naming the item.

mod cli;
mod commands;
mod error;
mod plot;

use std::process::ExitCode;

use clap::Parser;
use formation_core::config::ShapeFile;
use formation_core::shapes::generate_shape;
use formation_core::sim::{SimMode, DEFAULT_STEP};

use cli::{Cli, Cmd};
use error::Fail;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            // one line, whatever the underlying message looks like
            let one: String = f.message.split_whitespace().collect::<Vec<_>>().join(" ");
            eprintln!("error: {one}");
            ExitCode::from(f.code)
        }
    }
}

fn run(cli: Cli) -> Result<u8, Fail> {
    match cli.cmd {
        Cmd::Check { file, json, rate, hop_ms } => commands::check::cmd_check(&file, json, rate, hop_ms),
        Cmd::Targets { file, at, scenario } => commands::targets::cmd_targets(&file, scenario.as_deref(), &at),
        Cmd::Simulate {
            file,
            scenario,
            rate,
            continuous,
            step,
            law,
            duration,
            yaw,
            seed,
            platform,
            window,
            out,
            no_plots,
            reconfigure,
        } => {
            if let Some(schedule) = reconfigure {
                let mut file = formation_core::config::FormationFile::load_with_scenario(&file, scenario.as_deref())?;
                if let Some(l) = law {
                    file.formation.law = l;
                }
                if seed.is_some() {
                    return Err(error::fail("--reconfigure with --seed: not supported; set the file's initial seed"));
                }
                return commands::reconfig::cmd_simulate_reconfig(&file, &schedule, duration, yaw, window, &out);
            }
            let mode = if continuous {
                SimMode::Continuous { step: step.unwrap_or(DEFAULT_STEP) }
            } else {
                SimMode::Sampled { rate: rate.unwrap_or(f64::NAN) }
            };
            let opts = commands::simulate::SimOptions { law, duration, yaw, seed, platform, window, plots: !no_plots };
            commands::simulate::cmd_simulate(&file, scenario.as_deref(), mode, &opts, &out)
        }
        Cmd::Params { file, agent, all, out_dir } => {
            commands::params::cmd_params(&file, agent, all, out_dir.as_deref())
        }
        Cmd::Enclaves { file } => commands::enclaves::cmd_enclaves(&file),
        Cmd::Redesign { file, lose, join, out } => {
            commands::reconfig::cmd_redesign(&file, &lose, &join, out.as_deref())
        }
        Cmd::Collect { dir } => commands::collect::cmd_collect(&dir),
        Cmd::Plot { dir, formation } => commands::plot::cmd_plot(&dir, formation.as_deref()),
        Cmd::Design { shape, out } => {
            let file = ShapeFile::load(&shape)?;
            let header = vec![format!("formation design {}", shape.display())];
            commands::design::cmd_design(&file, header, out.as_deref())
        }
        Cmd::Generate { n, seed, shape, out } => {
            let file = generate_shape(n, seed, shape)?;
            let header =
                vec![format!("formation generate {n} --seed {seed} --shape {}", format!("{shape:?}").to_lowercase())];
            commands::design::cmd_design(&file, header, out.as_deref())
        }
    }
}
