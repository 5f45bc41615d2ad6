//! planner_node's parameters as one typed struct ([`PlannerParams`], read once with
//! `formation_node::Params::typed`: an unknown or mistyped name is an error naming it), the
//! validated [`Settings`], and the planner they build ([`build_planner`]).

use std::path::PathBuf;

use formation_core::config::FormationFile;
use formation_core::maneuver::ManeuverTrajectory;
use formation_node::params::{double, opt_double};
use serde::Deserialize;

use crate::constraints::{constraints_of_file, ConstraintOverrides};
use crate::{Goal, InitialPlan, Limits, Nominal, Planner, PlannerConfig};

/// Every parameter of planner_node, by its ROS name, with its default (the table of the node's
/// documentation). Unknown names are rejected.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerParams {
    /// formation YAML (required)
    pub formation_file: String,
    /// a scenario YAML replacing the formation file's scenario ("" = none)
    pub scenario_file: String,
    /// false: ignore any scenario, start holding `initial_s` / `initial_tau`
    pub use_scenario: bool,
    /// clock time (s) of the table's t = 0
    #[serde(deserialize_with = "double")]
    pub start_time: f64,
    pub initial_s: [f64; 3],
    pub initial_tau: [f64; 3],
    /// Hz
    #[serde(deserialize_with = "double")]
    pub publish_rate: f64,
    /// limits and radii: > 0 overrides the scenario's, 0 = the scenario's
    #[serde(deserialize_with = "double")]
    pub max_speed: f64,
    #[serde(deserialize_with = "double")]
    pub max_accel: f64,
    #[serde(deserialize_with = "double")]
    pub safety_radius: f64,
    #[serde(deserialize_with = "double")]
    pub sensing_range: f64,
    #[serde(deserialize_with = "double")]
    pub obstacle_margin: f64,
    /// s from a request to the junction where its plan starts
    #[serde(deserialize_with = "double")]
    pub plan_lookahead: f64,
    /// sim time: samples published up to t_(k + lookahead_ticks) at tick t_k
    pub lookahead_ticks: i64,
    /// s, for goals with duration 0 when no limit is set
    #[serde(deserialize_with = "double")]
    pub default_duration: f64,
    /// θ (rad), to override the file's
    #[serde(deserialize_with = "opt_double")]
    pub theta: Option<f64>,
    pub frame_id: String,
    /// the standard ROS parameter (read by the node's clock)
    pub use_sim_time: bool,
    /// run the supervisor (issue 19): read `/agent_<k>/status`, publish `/formation/design`
    pub supervise: bool,
    /// supervisor: s (wall) without a heartbeat from a member before it is declared lost
    #[serde(deserialize_with = "double")]
    pub agent_silence_timeout: f64,
    /// supervisor: ticks between the evidence and the new design's first tick
    pub switch_margin_ticks: i64,
    /// supervisor: planned control rate steps (issue 21), "T:DIVISOR,…" (s of sim/clock time,
    /// the nominal rate divided by a whole number from the first control tick at or after T)
    pub rate_steps: String,
    /// supervisor: adopt the rate rule's advice (issue 21: step the team's rate down when its
    /// late commands persist, back up when they stop); false: the advice is only said
    pub rate_adapt: bool,
}

impl Default for PlannerParams {
    fn default() -> Self {
        PlannerParams {
            formation_file: String::new(),
            scenario_file: String::new(),
            use_scenario: true,
            start_time: 0.0,
            initial_s: [1.0, 1.0, 1.0],
            initial_tau: [0.0, 0.0, 0.0],
            publish_rate: 100.0,
            max_speed: 0.0,
            max_accel: 0.0,
            safety_radius: 0.0,
            sensing_range: 0.0,
            obstacle_margin: 0.0,
            plan_lookahead: 0.1,
            lookahead_ticks: 1,
            default_duration: 5.0,
            theta: None,
            frame_id: "world".into(),
            use_sim_time: false,
            supervise: false,
            agent_silence_timeout: 1.0,
            switch_margin_ticks: 10,
            rate_steps: String::new(),
            rate_adapt: false,
        }
    }
}

/// Everything the node runs with, checked.
#[derive(Debug, Clone)]
pub struct Settings {
    pub formation_file: PathBuf,
    pub scenario_file: Option<PathBuf>,
    pub use_scenario: bool,
    pub start_time: f64,
    pub initial_s: [f64; 3],
    pub initial_tau: [f64; 3],
    pub publish_rate: f64,
    pub limits: Limits,
    pub safety_radius: Option<f64>,
    pub sensing_range: Option<f64>,
    pub obstacle_margin: Option<f64>,
    pub plan_lookahead: f64,
    pub default_duration: f64,
    pub theta: Option<f64>,
    pub frame_id: String,
    pub lookahead_ticks: i64,
    /// The supervisor's knobs, when it runs.
    pub supervise: Option<SuperviseSettings>,
}

/// `supervise:=true`: the supervisor's knobs, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct SuperviseSettings {
    pub silence: f64,
    pub switch_margin_ticks: u64,
    /// planned rate steps: (s, divisor), in time
    pub rate_steps: Vec<(f64, u64)>,
    pub rate_adapt: bool,
}

/// What is wrong with one item of `rate_steps`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{item}`: {why}")]
pub struct RateStepsError {
    pub item: String,
    pub why: String,
}

/// `rate_steps` ("T:DIVISOR,…"): each T a finite time ≥ 0 after the previous one, each divisor
/// a whole number ≥ 1; what is wrong named.
pub fn parse_rate_steps(text: &str) -> Result<Vec<(f64, u64)>, RateStepsError> {
    let mut out: Vec<(f64, u64)> = Vec::new();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let bad = |why: String| RateStepsError { item: item.to_string(), why };
        let (t, d) = item.split_once(':').ok_or_else(|| bad("is not T:DIVISOR".into()))?;
        let t: f64 = t.trim().parse().map_err(|_| bad(format!("time `{t}` is not a number")))?;
        let d: u64 = d.trim().parse().map_err(|_| bad(format!("divisor `{d}` is not a whole number")))?;
        if !(t.is_finite() && t >= 0.0) {
            return Err(bad("the time must be a finite number of seconds >= 0".into()));
        }
        if d == 0 {
            return Err(bad("the divisor must be at least 1 (1: the nominal rate)".into()));
        }
        if out.last().is_some_and(|&(p, _)| t <= p) {
            return Err(bad("the steps must be in time, each after the previous".into()));
        }
        out.push((t, d));
    }
    Ok(out)
}

/// A parameter the planner cannot run with, or a formation it cannot plan for.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    #[error("parameter formation_file is required (-p formation_file:=PATH): the planner needs the nominal formation for the attitude range and the limits")]
    NoFormationFile,
    #[error("parameter {name} = {value}: {why}")]
    Bad { name: &'static str, value: String, why: &'static str },
    #[error("parameter {name} = {value:?}: {why}")]
    BadText { name: &'static str, value: String, why: String },
    #[error("loading {path}: {source}")]
    Load { path: String, source: formation_core::FormationError },
    #[error("resolving theta: auto (design): {0}")]
    Design(formation_core::FormationError),
    #[error("{what}: {source}")]
    Planner { what: &'static str, source: crate::PlannerError },
}

fn bad_text(name: &'static str, value: &str, why: &str) -> SettingsError {
    SettingsError::BadText { name, value: value.to_string(), why: why.to_string() }
}

fn bad(name: &'static str, value: impl std::fmt::Display, why: &'static str) -> SettingsError {
    SettingsError::Bad { name, value: value.to_string(), why }
}

/// A limit: > 0 is a limit, 0 (or less) none; NaN is an error.
fn limit(name: &'static str, v: f64) -> Result<Option<f64>, SettingsError> {
    if v.is_nan() {
        return Err(bad(name, "NaN", "use 0 for no limit"));
    }
    Ok((v > 0.0).then_some(v))
}

impl Settings {
    pub fn from_params(p: PlannerParams) -> Result<Settings, SettingsError> {
        if p.formation_file.is_empty() {
            return Err(SettingsError::NoFormationFile);
        }
        if !(p.publish_rate.is_finite() && p.publish_rate > 0.0 && p.publish_rate <= 1e6) {
            return Err(bad("publish_rate", p.publish_rate, "must be a positive rate in Hz (at most 1e6)"));
        }
        if !p.start_time.is_finite() {
            return Err(bad("start_time", p.start_time, "is not finite"));
        }
        if !(p.plan_lookahead.is_finite() && p.plan_lookahead > 0.0 && p.plan_lookahead <= 60.0) {
            return Err(bad("plan_lookahead", p.plan_lookahead, "must be in (0, 60] s"));
        }
        if !(0..=100).contains(&p.lookahead_ticks) {
            return Err(bad("lookahead_ticks", p.lookahead_ticks, "must be 0 ..= 100"));
        }
        if !(p.agent_silence_timeout.is_finite() && p.agent_silence_timeout > 0.0) {
            return Err(bad("agent_silence_timeout", p.agent_silence_timeout, "must be a positive number of seconds"));
        }
        if !(0..=1_000_000).contains(&p.switch_margin_ticks) {
            return Err(bad("switch_margin_ticks", p.switch_margin_ticks, "must be 0 ..= 1000000"));
        }
        let rate_steps =
            parse_rate_steps(&p.rate_steps).map_err(|e| bad_text("rate_steps", &p.rate_steps, &e.to_string()))?;
        if !p.supervise && (!rate_steps.is_empty() || p.rate_adapt) {
            return Err(bad_text(
                if p.rate_adapt { "rate_adapt" } else { "rate_steps" },
                if p.rate_adapt { "true" } else { &p.rate_steps },
                "needs supervise:=true (the supervisor announces a rate step)",
            ));
        }
        let supervise = p.supervise.then_some(SuperviseSettings {
            silence: p.agent_silence_timeout,
            switch_margin_ticks: p.switch_margin_ticks as u64,
            rate_steps,
            rate_adapt: p.rate_adapt,
        });
        Ok(Settings {
            formation_file: PathBuf::from(p.formation_file),
            scenario_file: (!p.scenario_file.is_empty()).then(|| PathBuf::from(p.scenario_file)),
            use_scenario: p.use_scenario,
            start_time: p.start_time,
            initial_s: p.initial_s,
            initial_tau: p.initial_tau,
            publish_rate: p.publish_rate,
            limits: Limits { max_speed: limit("max_speed", p.max_speed)?, max_accel: limit("max_accel", p.max_accel)? },
            safety_radius: limit("safety_radius", p.safety_radius)?,
            sensing_range: limit("sensing_range", p.sensing_range)?,
            obstacle_margin: limit("obstacle_margin", p.obstacle_margin)?,
            plan_lookahead: p.plan_lookahead,
            default_duration: p.default_duration,
            theta: p.theta,
            frame_id: p.frame_id,
            lookahead_ticks: p.lookahead_ticks,
            supervise,
        })
    }

    /// The publish period (ns, ≥ 1).
    pub fn period_ns(&self) -> i64 {
        ((1e9 / self.publish_rate).round() as i64).max(1)
    }
}

fn planner_err(what: &'static str) -> impl FnOnce(crate::PlannerError) -> SettingsError {
    move |source| SettingsError::Planner { what, source }
}

/// The planner of `st`: the nominal formation, the scenario's table (or a hold), the
/// constraints (a parameter > 0 wins over the file; r and r_max always set, defaults warned), and
/// the scenario's goal planned now, to start when the table ends. Planner time is clock time
/// minus the origin (0 in sim time, node start in wall time), so `start_time` is absolute in sim
/// time and relative to the node start in wall time.
pub fn build_planner(st: &Settings) -> Result<Planner, SettingsError> {
    let file = FormationFile::load_with_scenario(&st.formation_file, st.scenario_file.as_deref())
        .map_err(|source| SettingsError::Load { path: st.formation_file.display().to_string(), source })?;
    let theta = match (st.theta, file.formation.theta) {
        (Some(t), _) => Some(t),
        (None, formation_core::config::ThetaSpec::Auto) => {
            Some(formation_core::design::Design::new(&file).map_err(SettingsError::Design)?.theta)
        }
        _ => None,
    };
    let nominal = Nominal::from_file(&file, theta).map_err(planner_err("the nominal formation"))?;
    let initial = match (&file.scenario, st.use_scenario) {
        (Some(sc), true) => {
            let traj = ManeuverTrajectory::from_scenario(sc).map_err(|source| SettingsError::Load {
                path: st.scenario_file.as_ref().unwrap_or(&st.formation_file).display().to_string(),
                source,
            })?;
            let duration = sc.duration.unwrap_or(traj.end());
            let origin = st.scenario_file.as_ref().unwrap_or(&st.formation_file).display().to_string();
            InitialPlan::Table { traj, start_time: st.start_time, duration, origin }
        }
        _ => InitialPlan::Hold { s: st.initial_s, tau: st.initial_tau },
    };
    let overrides = ConstraintOverrides {
        limits: st.limits,
        safety_radius: st.safety_radius,
        sensing_range: st.sensing_range,
        obstacle_margin: st.obstacle_margin,
    };
    let (constraints, warnings) =
        constraints_of_file(&file, nominal.theta, &overrides).map_err(planner_err("the constraints"))?;
    for w in &warnings {
        log::warn!("{w}");
    }
    let config = PlannerConfig { constraints, default_duration: st.default_duration, ..Default::default() };
    let mut planner = Planner::new(nominal, config, initial).map_err(planner_err("the initial plan"))?;
    if let (Some(sc), true) = (&file.scenario, st.use_scenario) {
        if let Some(g) = &sc.goal {
            let goal = Goal { s: g.s.map(|x| x.0), tau: g.tau.map(|x| x.0), duration: g.duration };
            let t_start = planner.plan().segment.span().map_or(st.start_time, |(_, b)| b).max(0.0);
            let t = std::time::Instant::now();
            let prepared = planner.prepare_goal(&goal, 0.0, t_start).map_err(planner_err("the scenario's goal"))?;
            log::info!("scenario goal planned in {:.3} s: {}", t.elapsed().as_secs_f64(), prepared.plan.description);
            planner.install(prepared, 0.0);
        }
    }
    Ok(planner)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_documented_ones_and_need_a_formation_file() {
        assert!(matches!(Settings::from_params(PlannerParams::default()), Err(SettingsError::NoFormationFile)));
        let st =
            Settings::from_params(PlannerParams { formation_file: "f.yaml".into(), ..Default::default() }).unwrap();
        assert_eq!(st.publish_rate, 100.0);
        assert_eq!(st.period_ns(), 10_000_000);
        assert_eq!(st.lookahead_ticks, 1);
        assert_eq!(st.limits.max_speed, None);
        assert_eq!(st.frame_id, "world");
    }

    #[test]
    fn bad_values_are_named() {
        let with = |f: fn(&mut PlannerParams)| {
            let mut p = PlannerParams { formation_file: "f.yaml".into(), ..Default::default() };
            f(&mut p);
            Settings::from_params(p).unwrap_err().to_string()
        };
        assert_eq!(
            with(|p| p.publish_rate = 0.0),
            "parameter publish_rate = 0: must be a positive rate in Hz (at most 1e6)"
        );
        assert_eq!(with(|p| p.lookahead_ticks = 101), "parameter lookahead_ticks = 101: must be 0 ..= 100");
        assert_eq!(with(|p| p.max_speed = f64::NAN), "parameter max_speed = NaN: use 0 for no limit");
        assert_eq!(with(|p| p.plan_lookahead = 61.0), "parameter plan_lookahead = 61: must be in (0, 60] s");
    }

    #[test]
    fn an_unknown_or_mistyped_parameter_is_an_error_naming_it() {
        let mut params = formation_node::Params::new();
        params.set("formation_file", formation_node::ParamValue::Str("f.yaml".into()));
        params.set("publish_rte", formation_node::ParamValue::Double(50.0));
        let e = params.typed::<PlannerParams>("planner_node").unwrap_err().to_string();
        assert!(e.contains("publish_rte") && e.contains("unknown field"), "{e}");
        let mut params = formation_node::Params::new();
        params.set("lookahead_ticks", formation_node::ParamValue::Str("two".into()));
        let e = params.typed::<PlannerParams>("planner_node").unwrap_err().to_string();
        assert!(e.contains("lookahead_ticks"), "{e}");
        let mut params = formation_node::Params::new();
        params.set("initial_s", formation_node::ParamValue::IntArray(vec![2, 1, 1]));
        params.set("publish_rate", formation_node::ParamValue::Int(50));
        let p = params.typed::<PlannerParams>("planner_node").unwrap();
        assert_eq!((p.initial_s, p.publish_rate), ([2.0, 1.0, 1.0], 50.0));
    }
}
