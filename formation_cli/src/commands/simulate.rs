//! `formation simulate`: the centralized reference simulation, its trajectory.csv, summary.json
//! and plots.

use std::path::Path;

use formation_core::config::{FormationFile, InitialSpec, LawKind, RandomInitial, ScenarioSpec};
use formation_core::design::Design;
use formation_core::initial::initial_states;
use formation_core::maneuver::ManeuverTrajectory;
use formation_core::platform::{initial_platforms, Platform, PlatformKind, PlatformState};
use formation_core::sim::{PlatformRun, SimMode, Simulator, Trajectory, YawModel};
use formation_core::summary::{summarize, write_trajectory_csv, write_trajectory_csv_with_platform, Summary};
use formation_core::FormationError;
use serde_json::json;

use super::{plot_info, scenario_of};
use crate::error::{fail, Fail};
use crate::plot::{plot_all, plot_headings};

/// The options of `simulate` besides the files and the mode.
pub(crate) struct SimOptions {
    pub(crate) law: Option<LawKind>,
    pub(crate) duration: Option<f64>,
    pub(crate) yaw: YawModel,
    pub(crate) seed: Option<u64>,
    pub(crate) platform: Option<PlatformKind>,
    pub(crate) window: (f64, f64),
    pub(crate) plots: bool,
}

/// summary.json's `platform`: the kind when every agent has the same, else {"id": kind}.
fn platform_json(ids: &[u32], platforms: &[Platform]) -> serde_json::Value {
    match platforms.first() {
        Some(p0) if platforms.iter().all(|p| p.kind == p0.kind) => json!(p0.kind.to_string()),
        _ => serde_json::Value::Object(
            ids.iter().zip(platforms).map(|(k, p)| (k.to_string(), json!(p.kind.to_string()))).collect(),
        ),
    }
}

/// summary.json's `platforms`: {"id": every parameter of the agent's platform}.
fn platforms_json(ids: &[u32], platforms: &[Platform]) -> Result<serde_json::Value, Fail> {
    let mut m = serde_json::Map::new();
    for (k, p) in ids.iter().zip(platforms) {
        m.insert(k.to_string(), serde_json::to_value(p).map_err(|e| fail(format!("platform of agent {k}: {e}")))?);
    }
    Ok(serde_json::Value::Object(m))
}

pub(crate) fn cmd_simulate(
    path: &Path,
    scenario: Option<&Path>,
    mode: SimMode,
    o: &SimOptions,
    out: &Path,
) -> Result<u8, Fail> {
    let file = load_for_simulation(path, scenario, o)?;
    let sc = scenario_of(&file)?.clone();
    let design = Design::new(&file)?;
    let law = design.law;
    let mode = resolve_mode(mode, design.control_rate)?;
    let man = ManeuverTrajectory::from_scenario(&sc)?;
    let duration = o.duration.or(sc.duration).unwrap_or_else(|| man.end());
    if !(duration.is_finite() && duration > 0.0) {
        return Err(fail(format!("--duration {duration}: must be a finite positive number of seconds")));
    }
    let g0 = initial_states(&design, &sc, &man);
    let sim = Simulator::new(&design, law)?.with_yaw(o.yaw);
    let (platforms, x0) = initial_platforms(&file.platform, &design.ids, &g0, &sc).map_err(FormationError::from)?;
    std::fs::create_dir_all(out).map_err(|e| fail(format!("{}: {e}", out.display())))?;
    let start = SimStart { man: &man, g0: &g0, platforms: &platforms, x0: &x0, mode, duration };
    let run = run_and_record(&sim, &start, &out.join("trajectory.csv"))?;
    let summary = simulation_summary(&run, &design, &start, &sc, o)?;
    summary.write_json(&out.join("summary.json"))?;
    if o.plots {
        plot_simulation(out, &file, &run, mode, law)?;
    }
    println!("{}", simulation_line(&summary, &run, &design.ids, &platforms, mode, law, o.window, out));
    Ok(0)
}

/// The formation file with the options' replacements: the law, every agent's platform kind,
/// random initial states of `seed` (keeping the file's spread).
fn load_for_simulation(path: &Path, scenario: Option<&Path>, o: &SimOptions) -> Result<FormationFile, Fail> {
    let mut file = FormationFile::load_with_scenario(path, scenario)?;
    if let Some(l) = o.law {
        file.formation.law = l;
    }
    if let Some(k) = o.platform {
        file.platform.all.kind = Some(k);
        for a in file.platform.agents.values_mut() {
            a.kind = None;
        }
    }
    if let Some(seed) = o.seed {
        let sc = file.scenario.as_mut().ok_or_else(|| fail("scenario: the file has no `scenario:` section"))?;
        let spread = match &sc.initial {
            InitialSpec::Random(r) => r.position_spread,
            InitialSpec::Explicit(_) => RandomInitial { seed: 0, position_spread: 5.0 }.position_spread,
        };
        sc.initial = InitialSpec::Random(RandomInitial { seed, position_spread: spread });
    }
    Ok(file)
}

/// The mode with the design's control rate where --rate was not given; a rate or step that is
/// not a finite positive number is refused.
fn resolve_mode(mode: SimMode, control_rate: f64) -> Result<SimMode, Fail> {
    let mode = match mode {
        SimMode::Sampled { rate } if rate.is_nan() => SimMode::Sampled { rate: control_rate },
        m => m,
    };
    match mode {
        SimMode::Sampled { rate } if !(rate.is_finite() && rate > 0.0) => {
            Err(fail(format!("--rate {rate}: must be a finite positive number of Hz")))
        }
        SimMode::Continuous { step } if !(step.is_finite() && step > 0.0) => {
            Err(fail(format!("--step {step}: must be a finite positive number of seconds")))
        }
        m => Ok(m),
    }
}

/// What a simulation starts from.
struct SimStart<'a> {
    man: &'a ManeuverTrajectory,
    g0: &'a [nalgebra::Vector3<f64>],
    platforms: &'a [Platform],
    x0: &'a [PlatformState],
    mode: SimMode,
    duration: f64,
}

/// What a simulation recorded.
struct SimRun {
    tr: Trajectory,
    /// The platform run, unless every agent is a plain single integrator.
    platform_run: Option<PlatformRun>,
    /// (ψ, payload yaw) per sample and agent, for platforms with a base heading.
    headings: Option<Vec<Vec<[f64; 2]>>>,
}

/// Run the simulation and write trajectory.csv (with ψ and payload yaw for bases with a heading).
fn run_and_record(sim: &Simulator<'_>, st: &SimStart<'_>, csv: &Path) -> Result<SimRun, Fail> {
    // the paper's single integrators without limits: the plain run, exactly as before platforms
    if st.platforms.iter().all(Platform::is_trivial) {
        let tr = sim.run(st.man, st.g0, st.mode, st.duration)?;
        write_trajectory_csv(csv, &tr.ids, &tr.t, &tr.g, &tr.g_star)?;
        return Ok(SimRun { tr, platform_run: None, headings: None });
    }
    let run = sim.run_platforms(st.man, st.platforms, st.x0, st.mode, st.duration)?;
    let mut headings = None;
    if st.platforms.iter().any(|p| p.kind != PlatformKind::SingleIntegrator) {
        let pf: Vec<Vec<[f64; 2]>> =
            run.states.iter().map(|row| row.iter().map(|x| [x.psi, x.phi]).collect()).collect();
        write_trajectory_csv_with_platform(csv, &run.traj.ids, &run.traj.t, &run.traj.g, &run.traj.g_star, &pf)?;
        headings = Some(pf);
    } else {
        write_trajectory_csv(csv, &run.traj.ids, &run.traj.t, &run.traj.g, &run.traj.g_star)?;
    }
    Ok(SimRun { tr: run.traj.clone(), platform_run: Some(run), headings })
}

/// "sampled" or "continuous".
fn mode_name(mode: SimMode) -> &'static str {
    match mode {
        SimMode::Sampled { .. } => "sampled",
        SimMode::Continuous { .. } => "continuous",
    }
}

/// summary.json: the errors, the run's settings and, for platforms, their parameters and the
/// saturated ticks.
fn simulation_summary(
    run: &SimRun,
    design: &Design,
    st: &SimStart<'_>,
    sc: &ScenarioSpec,
    o: &SimOptions,
) -> Result<Summary, Fail> {
    let (rate, step) = match st.mode {
        SimMode::Sampled { rate } => (json!(rate), json!(null)),
        SimMode::Continuous { step } => (json!(null), json!(step)),
    };
    let seed = match &sc.initial {
        InitialSpec::Random(r) => json!(r.seed),
        InitialSpec::Explicit(_) => json!(null),
    };
    let mut summary = summarize(&run.tr.t, &run.tr.max_errors(), o.window)
        .with("mode", mode_name(st.mode))
        .with("rate", rate)
        .with("step", step)
        .with("law", design.law.to_string())
        .with("yaw", o.yaw.to_string())
        .with("seed", seed)
        .with("duration", st.duration)
        .with("interpolation", sc.interpolation.to_string())
        .with("n", design.ids.len())
        .with("source", "centralized");
    if let Some(pr) = &run.platform_run {
        let by_agent: Vec<(u32, usize)> =
            design.ids.iter().copied().zip(pr.saturated_by_agent.iter().copied()).collect();
        summary = summary
            .with("platform", platform_json(&design.ids, st.platforms))
            .with("platforms", platforms_json(&design.ids, st.platforms)?)
            .with_saturation(pr.ticks, pr.saturated_ticks, &by_agent);
    }
    Ok(summary)
}

/// paths.png, errors.png and (bases with a heading) headings.png into `out`.
fn plot_simulation(out: &Path, file: &FormationFile, run: &SimRun, mode: SimMode, law: LawKind) -> Result<(), Fail> {
    let tr = &run.tr;
    let mut info = plot_info(file);
    info.title = match mode {
        SimMode::Sampled { rate } => format!("{law} law, sampled {rate} Hz"),
        SimMode::Continuous { .. } => format!("{law} law, continuous"),
    };
    plot_all(out, &tr.ids, &tr.t, &tr.g, &tr.g_star, &info)?;
    if let Some(pf) = &run.headings {
        plot_headings(&out.join("headings.png"), &tr.ids, &tr.t, pf, &info)?;
    }
    Ok(())
}

/// The one line `simulate` prints: the errors over the window and at 5, 10, 20 s and the end.
#[allow(clippy::too_many_arguments)]
fn simulation_line(
    summary: &Summary,
    run: &SimRun,
    ids: &[u32],
    platforms: &[Platform],
    mode: SimMode,
    law: LawKind,
    window: (f64, f64),
    out: &Path,
) -> String {
    let fmt = |v: Option<&f64>| v.map(|x| format!("{x:.3e}")).unwrap_or_else(|| "-".into());
    let platform_note = match &run.platform_run {
        Some(pr) => format!(
            " ({} platforms; {} of {} ticks saturated)",
            platform_json(ids, platforms).to_string().trim_matches('"'),
            pr.saturated_ticks,
            pr.ticks
        ),
        None => String::new(),
    };
    let mode_name = mode_name(mode);
    format!(
        "{mode_name} {law}{platform_note}: max error over [{}, {}] = {:.3e}; at 5 s {}, 10 s {}, 20 s {}, end {}; wrote {}",
        window.0,
        window.1,
        summary.max_error_window,
        fmt(summary.error_at.get("5")),
        fmt(summary.error_at.get("10")),
        fmt(summary.error_at.get("20")),
        fmt(summary.error_at.get("end")),
        out.display()
    )
}
