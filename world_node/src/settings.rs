//! The world node's parameters: one typed struct ([`WorldParams`], read once with
//! `formation_node::Params::typed`: an unknown or mistyped name is an error naming it), and the
//! validated [`Settings`] the core and the shell run on.

use std::path::{Path, PathBuf};
use std::time::Duration;

use formation_core::config::{FormationFile, InitialSpec};
use formation_core::sim::YawModel;
use formation_node::params::{double, opt_double};
use formation_node::qos::LoopQos;
use formation_node::Timing;
use serde::Deserialize;

use crate::imperfect::Imperfections;

/// Lockstep (tick k waits for every agent's command for tick k) or realtime (wall-paced).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    #[default]
    Lockstep,
    Realtime,
}

impl Mode {
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Lockstep => "lockstep",
            Mode::Realtime => "realtime",
        }
    }
}

/// Every parameter of world_node, by its ROS name, with its default. Unknown names are rejected.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldParams {
    /// path of the formation YAML (required)
    pub formation_file: String,
    /// a scenario file replacing the formation file's `scenario:` ("" = none)
    pub scenario_file: String,
    pub mode: Mode,
    /// Hz; default the formation's `control_rate`
    #[serde(deserialize_with = "opt_double")]
    pub rate: Option<f64>,
    /// s; default the scenario's duration (or its table's last time, else 10)
    #[serde(deserialize_with = "opt_double")]
    pub duration: Option<f64>,
    /// the random initial states' seed (< 0: the scenario's own)
    pub seed: i64,
    #[serde(deserialize_with = "double")]
    pub real_time_factor: f64,
    /// realtime: integration substeps per tick
    pub physics_substeps: i64,
    /// lockstep: s to wait for one tick's commands
    #[serde(deserialize_with = "double")]
    pub step_timeout: f64,
    /// s to wait for every subscriber and the planner's first sample
    #[serde(deserialize_with = "double")]
    pub startup_timeout: f64,
    /// realtime: s of discovery before tick 0
    #[serde(deserialize_with = "double")]
    pub startup_settle: f64,
    /// where trajectory.csv and summary.json go ("" = nowhere)
    pub out_dir: String,
    #[serde(deserialize_with = "double")]
    pub window_start: f64,
    #[serde(deserialize_with = "double")]
    pub window_end: f64,
    /// Hz of `/formation/state` and `/formation/markers`
    #[serde(deserialize_with = "double")]
    pub state_rate: f64,
    /// the followers' law, for the summary (default the formation's)
    pub law: Option<String>,
    pub timing: Timing,
    pub loop_qos: LoopQos,
    /// σ (m, rad) of the relative measurements' noise
    #[serde(deserialize_with = "double")]
    pub noise_pos: f64,
    #[serde(deserialize_with = "double")]
    pub noise_yaw: f64,
    pub noise_seed: i64,
    /// probability that one sensor message is lost
    #[serde(deserialize_with = "double")]
    pub loss: f64,
    /// added sense → act latency (s)
    #[serde(deserialize_with = "double")]
    pub latency: f64,
    #[serde(deserialize_with = "double")]
    pub max_speed: f64,
    #[serde(deserialize_with = "double")]
    pub max_turn_rate: f64,
    /// lockstep: total wait (s) for one agent, or for the planner, before it is declared dead (lost)
    #[serde(deserialize_with = "double")]
    pub dead_agent_timeout: f64,
    /// s of sim time a base keeps its last command without a new one before it stops (zero
    /// command), as a robot base's `cmd_vel_timeout`; 0 = never
    #[serde(deserialize_with = "double")]
    pub cmd_vel_timeout: f64,
    /// `wrapped` (default) or `linear`
    pub yaw_measurement: String,
    /// the standard ROS parameter (the world is the clock: it has no effect here)
    pub use_sim_time: bool,
    /// take the supervisor's `/formation/design` (issue 19): sense for the new design from its
    /// apply tick, hold the lost agents (and until then their sweep dependents) still
    pub follow_design: bool,
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            formation_file: String::new(),
            scenario_file: String::new(),
            mode: Mode::Lockstep,
            rate: None,
            duration: None,
            seed: -1,
            real_time_factor: 1.0,
            physics_substeps: 4,
            step_timeout: 2.0,
            startup_timeout: 60.0,
            startup_settle: 2.0,
            out_dir: String::new(),
            window_start: 40.0,
            window_end: 45.0,
            state_rate: 10.0,
            law: None,
            timing: Timing::Reactive,
            loop_qos: LoopQos::Reliable,
            noise_pos: 0.0,
            noise_yaw: 0.0,
            noise_seed: 1,
            loss: 0.0,
            latency: 0.0,
            max_speed: f64::INFINITY,
            max_turn_rate: f64::INFINITY,
            dead_agent_timeout: 10.0,
            cmd_vel_timeout: DEFAULT_CMD_VEL_TIMEOUT,
            yaw_measurement: "wrapped".into(),
            use_sim_time: false,
            follow_design: false,
        }
    }
}

/// A parameter value the world cannot run with.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    #[error("parameter formation_file (path of the formation YAML) is required")]
    NoFormationFile,
    #[error("parameter {name}: {value} {why}")]
    Value { name: &'static str, value: f64, why: &'static str },
    #[error("parameter {name}: `{value}` {why}")]
    Text { name: &'static str, value: String, why: String },
    #[error("the formation file has no scenario (needed for the initial states)")]
    NoScenario,
    #[error(transparent)]
    Formation(#[from] formation_core::FormationError),
    #[error("{0}")]
    Imperfections(String),
}

/// What the world runs with, validated.
#[derive(Debug, Clone)]
pub struct Settings {
    pub file: FormationFile,
    pub mode: Mode,
    pub rate: f64,
    pub duration: f64,
    pub rtf: f64,
    pub substeps: u32,
    pub step_timeout: Duration,
    pub startup_timeout: Duration,
    /// realtime: how long the world lets discovery settle after every sensor matched, before tick 0
    pub startup_settle: Duration,
    pub out_dir: Option<PathBuf>,
    pub window: (f64, f64),
    pub state_every: u64,
    pub seed: Option<u64>,
    /// the followers' law, for the summary (the agents take it from their own parameters)
    pub law: String,
    pub timing: Timing,
    pub loop_qos: LoopQos,
    /// the imperfect world (crate::imperfect): noise, loss, latency, saturation
    pub imperfect: Imperfections,
    /// lockstep: total wait for one agent before it is declared dead (crate::liveness)
    pub dead_after: f64,
    /// a base's command timeout (s of sim time; `None`: never)
    pub cmd_timeout: Option<f64>,
    pub yaw: YawModel,
    /// take `/formation/design` (issue 19)
    pub follow_design: bool,
}

/// `cmd_vel_timeout`'s default (s): ros2_control's diff_drive_controller's.
pub const DEFAULT_CMD_VEL_TIMEOUT: f64 = 0.5;

/// `cmd_vel_timeout`: 0 is off; else at least two control periods (a reactive agent's newest
/// command is one period old when the next tick begins).
fn cmd_timeout(value: f64, rate: f64) -> Result<Option<f64>, SettingsError> {
    if value == 0.0 {
        return Ok(None);
    }
    if value.is_finite() && value >= 2.0 / rate {
        Ok(Some(value))
    } else {
        Err(SettingsError::Value {
            name: "cmd_vel_timeout",
            value,
            why: "must be 0 (never) or at least two control periods (2 / rate s)",
        })
    }
}

fn positive(name: &'static str, value: f64) -> Result<f64, SettingsError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(SettingsError::Value { name, value, why: "must be a positive finite number" })
    }
}

fn non_negative(name: &'static str, value: f64) -> Result<f64, SettingsError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(SettingsError::Value { name, value, why: "must be a finite number >= 0" })
    }
}

impl Settings {
    /// Load the formation file (and scenario) and check every value.
    pub fn new(p: WorldParams) -> Result<Settings, SettingsError> {
        if p.formation_file.is_empty() {
            return Err(SettingsError::NoFormationFile);
        }
        let scenario = (!p.scenario_file.is_empty()).then(|| Path::new(p.scenario_file.as_str()));
        let mut file = FormationFile::load_with_scenario(Path::new(&p.formation_file), scenario)?;
        let seed = (p.seed >= 0).then_some(p.seed as u64);
        if let (Some(seed), Some(sc)) = (seed, file.scenario.as_mut()) {
            if let InitialSpec::Random(r) = &mut sc.initial {
                r.seed = seed;
            }
        }
        let sc = file.scenario.as_ref().ok_or(SettingsError::NoScenario)?;
        let scenario_duration = sc.duration.unwrap_or_else(|| sc.table.last().map(|r| r[0].0).unwrap_or(0.0));
        let rate = positive("rate", p.rate.unwrap_or(file.formation.control_rate))?;
        let duration = non_negative("duration", p.duration.unwrap_or(scenario_duration))?;
        let law = p.law.clone().unwrap_or_else(|| file.formation.law.to_string());
        if law != "tracking" && law != "gain" {
            return Err(SettingsError::Text { name: "law", value: law, why: "is not tracking or gain".into() });
        }
        let imperfect = Imperfections {
            noise_position: non_negative("noise_pos", p.noise_pos)?,
            noise_yaw: non_negative("noise_yaw", p.noise_yaw)?,
            loss: p.loss,
            latency: p.latency,
            max_speed: p.max_speed,
            max_turn_rate: p.max_turn_rate,
            seed: p.noise_seed.max(0) as u64,
        };
        imperfect.validate().map_err(|e| SettingsError::Imperfections(e.to_string()))?;
        let yaw: YawModel = p.yaw_measurement.parse::<YawModel>().map_err(|why| SettingsError::Text {
            name: "yaw_measurement",
            value: p.yaw_measurement.clone(),
            why: why.to_string(),
        })?;
        let secs = |name, v| positive(name, v).map(|v| Duration::from_secs_f64(v.max(0.001)));
        Ok(Settings {
            mode: p.mode,
            rate,
            duration,
            rtf: positive("real_time_factor", p.real_time_factor)?,
            substeps: p.physics_substeps.clamp(1, u32::MAX as i64) as u32,
            step_timeout: secs("step_timeout", p.step_timeout)?,
            startup_timeout: secs("startup_timeout", p.startup_timeout)?,
            startup_settle: Duration::from_secs_f64(non_negative("startup_settle", p.startup_settle)?),
            out_dir: (!p.out_dir.is_empty()).then(|| PathBuf::from(&p.out_dir)),
            window: (p.window_start, p.window_end),
            state_every: ((rate / positive("state_rate", p.state_rate)?).round() as u64).max(1),
            seed,
            law,
            timing: p.timing,
            loop_qos: p.loop_qos,
            imperfect,
            dead_after: positive("dead_agent_timeout", p.dead_agent_timeout)?,
            cmd_timeout: cmd_timeout(p.cmd_vel_timeout, rate)?,
            yaw,
            file,
            follow_design: p.follow_design,
        })
    }

    /// The control period h = 1 / rate.
    pub fn h(&self) -> f64 {
        1.0 / self.rate
    }

    /// Ticks of the run (the last one, `steps`, is recorded and not integrated).
    pub fn steps(&self) -> u64 {
        (self.duration * self.rate).round() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_node::params::{ParamValue, Params};

    fn paper() -> String {
        concat!(env!("CARGO_MANIFEST_DIR"), "/../config/paper_example.yaml").to_string()
    }

    fn params(pairs: &[(&str, ParamValue)]) -> Params {
        let mut p = Params::new();
        for (k, v) in pairs {
            p.set(k, v.clone());
        }
        p
    }

    #[test]
    fn defaults_and_types() {
        let p = params(&[
            ("formation_file", ParamValue::Str(paper())),
            ("rate", ParamValue::Int(50)),
            ("mode", ParamValue::Str("realtime".into())),
            ("timing", ParamValue::Str("pipelined".into())),
        ]);
        let st = Settings::new(p.typed::<WorldParams>("/world_node").unwrap()).unwrap();
        assert_eq!(st.rate, 50.0, "an integer is taken for a double");
        assert_eq!(st.mode, Mode::Realtime);
        assert_eq!(st.timing, Timing::Pipelined);
        assert_eq!(st.loop_qos, LoopQos::Reliable);
        assert_eq!(st.state_every, 5);
        assert_eq!(st.substeps, 4);
        assert_eq!(st.law, "tracking");
        assert!(st.out_dir.is_none());
        assert_eq!(st.cmd_timeout, Some(DEFAULT_CMD_VEL_TIMEOUT), "a base stops by default");
        let off = params(&[("formation_file", ParamValue::Str(paper())), ("cmd_vel_timeout", ParamValue::Double(0.0))]);
        assert_eq!(Settings::new(off.typed::<WorldParams>("/world_node").unwrap()).unwrap().cmd_timeout, None);
    }

    #[test]
    fn unknown_and_mistyped_names_are_errors_naming_them() {
        let p = params(&[("formation_file", ParamValue::Str(paper())), ("rat", ParamValue::Double(100.0))]);
        let e = p.typed::<WorldParams>("/world_node").unwrap_err().to_string();
        assert!(e.contains("parameter 'rat'") && e.contains("unknown field"), "{e}");
        let p = params(&[("formation_file", ParamValue::Str(paper())), ("seed", ParamValue::Double(2.5))]);
        let e = p.typed::<WorldParams>("/world_node").unwrap_err().to_string();
        assert!(e.contains("parameter 'seed'") && e.contains("floating point"), "{e}");
        let p = params(&[("formation_file", ParamValue::Str(paper())), ("timing", ParamValue::Str("fast".into()))]);
        let e = p.typed::<WorldParams>("/world_node").unwrap_err().to_string();
        assert!(e.contains("parameter 'timing'") && e.contains("fast"), "{e}");
    }

    #[test]
    fn bad_values_are_errors_naming_them() {
        for (name, v, want) in [
            ("rate", ParamValue::Double(0.0), "parameter rate: 0"),
            ("real_time_factor", ParamValue::Double(-1.0), "parameter real_time_factor: -1"),
            ("noise_pos", ParamValue::Double(f64::NAN), "parameter noise_pos: NaN"),
            ("law", ParamValue::Str("fast".into()), "parameter law: `fast`"),
            ("yaw_measurement", ParamValue::Str("x".into()), "parameter yaw_measurement: `x`"),
            ("dead_agent_timeout", ParamValue::Double(0.0), "parameter dead_agent_timeout: 0"),
            // the paper example runs at 100 Hz: two periods are 0.02 s
            ("cmd_vel_timeout", ParamValue::Double(0.015), "parameter cmd_vel_timeout: 0.015 must be 0 (never)"),
            ("cmd_vel_timeout", ParamValue::Double(-1.0), "parameter cmd_vel_timeout: -1"),
        ] {
            let p = params(&[("formation_file", ParamValue::Str(paper())), (name, v)]);
            let e = Settings::new(p.typed::<WorldParams>("/world_node").unwrap()).unwrap_err().to_string();
            assert!(e.contains(want), "{name}: {e}");
        }
        let e = Settings::new(WorldParams::default()).unwrap_err().to_string();
        assert!(e.contains("formation_file"), "{e}");
    }
}
