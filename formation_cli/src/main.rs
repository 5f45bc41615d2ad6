//! `formation` — design checks, targets, per-agent parameters, the centralized reference
//! simulation and plots for distributed non-uniform scaling formation control (He & Jing).
//!
//! Exit status: 0 success; 1 the formation is not admissible (`check`, or a command that needs an
//! admissible design); 2 bad input (unreadable or malformed file, unknown field, invalid item,
//! bad option), reported as one line `error: ...` naming the item.

mod error;
mod plot;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use formation_core::config::ShapeFile;
use formation_core::config::{FormationFile, InitialSpec, LawKind, RandomInitial, ScenarioSpec};
use formation_core::design::{check, Design};
use formation_core::geometry::{target, target_rate};
use formation_core::initial::initial_states;
use formation_core::maneuver::ManeuverTrajectory;
use formation_core::platform::{initial_platforms, Platform, PlatformKind, PlatformState};
use formation_core::sensing_design::design_graph;
use formation_core::shapes::{declare_physical_constraints, generate_shape, ShapeKind};
use formation_core::sim::{PlatformRun, SimMode, Simulator, Trajectory, YawModel, DEFAULT_STEP};
use formation_core::summary::{
    read_trajectory_csv_with_platform, summarize, write_trajectory_csv, write_trajectory_csv_with_platform, Summary,
};
use formation_core::FormationError;
use serde_json::json;

use error::WindowError;
use plot::{plot_all, plot_headings, PlotInfo};

#[derive(Parser, Debug)]
#[command(
    name = "formation",
    version,
    about = "Distributed non-uniform scaling formation control (He & Jing): design, simulation, plots"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Check a formation against the paper's conditions (exit 1 when not admissible).
    Check {
        file: PathBuf,
        /// Print the full report as JSON.
        #[arg(long)]
        json: bool,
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

/// A failure with its exit status.
struct Fail {
    code: u8,
    message: String,
}

impl From<FormationError> for Fail {
    fn from(e: FormationError) -> Self {
        let code = match e {
            FormationError::NotAdmissible { .. } => 1,
            _ => 2,
        };
        Fail { code, message: e.to_string() }
    }
}

impl From<anyhow::Error> for Fail {
    fn from(e: anyhow::Error) -> Self {
        Fail { code: 2, message: format!("{e:#}") }
    }
}

fn fail(message: impl Into<String>) -> Fail {
    Fail { code: 2, message: message.into() }
}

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
        Cmd::Check { file, json } => cmd_check(&file, json),
        Cmd::Targets { file, at, scenario } => cmd_targets(&file, scenario.as_deref(), &at),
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
        } => {
            let mode = if continuous {
                SimMode::Continuous { step: step.unwrap_or(DEFAULT_STEP) }
            } else {
                SimMode::Sampled { rate: rate.unwrap_or(f64::NAN) }
            };
            let opts = SimOptions { law, duration, yaw, seed, platform, window, plots: !no_plots };
            cmd_simulate(&file, scenario.as_deref(), mode, &opts, &out)
        }
        Cmd::Params { file, agent, all, out_dir } => cmd_params(&file, agent, all, out_dir.as_deref()),
        Cmd::Plot { dir, formation } => cmd_plot(&dir, formation.as_deref()),
        Cmd::Design { shape, out } => {
            let file = ShapeFile::load(&shape)?;
            let header = vec![format!("formation design {}", shape.display())];
            cmd_design(&file, header, out.as_deref())
        }
        Cmd::Generate { n, seed, shape, out } => {
            let file = generate_shape(n, seed, shape)?;
            let header =
                vec![format!("formation generate {n} --seed {seed} --shape {}", format!("{shape:?}").to_lowercase())];
            cmd_design(&file, header, out.as_deref())
        }
    }
}

fn cmd_check(path: &Path, as_json: bool) -> Result<u8, Fail> {
    let file = FormationFile::load(path)?;
    let report = check(&file);
    if as_json {
        let text = serde_json::to_string_pretty(&report).map_err(|e| fail(format!("report: {e}")))?;
        emit(&(text + "\n"));
    } else {
        emit(&report.to_human());
    }
    Ok(if report.admissible { 0 } else { 1 })
}

fn scenario_of(file: &FormationFile) -> Result<&formation_core::config::ScenarioSpec, Fail> {
    file.scenario
        .as_ref()
        .ok_or_else(|| fail("scenario: the file has no `scenario:` section (give one with --scenario FILE)"))
}

fn cmd_targets(path: &Path, scenario: Option<&Path>, at: &[f64]) -> Result<u8, Fail> {
    let file = FormationFile::load_with_scenario(path, scenario)?;
    let sc = scenario_of(&file)?;
    let man = ManeuverTrajectory::from_scenario(sc)?;
    // Targets are geometry only: θ from the design report (resolves `auto`), nominal from the file.
    let report = check(&file);
    let theta = report.theta;
    let mut agents: Vec<_> =
        file.formation.agents.iter().map(|a| (a.id, nalgebra::Vector3::new(a.x.0, a.y.0, a.phi.0))).collect();
    agents.sort_by_key(|a| a.0);
    #[derive(serde::Serialize)]
    struct AgentTarget {
        id: u32,
        g: [f64; 3],
        g_dot: [f64; 3],
    }
    #[derive(serde::Serialize)]
    struct Sample {
        t: f64,
        s: [f64; 3],
        tau: [f64; 3],
        s_dot: [f64; 3],
        tau_dot: [f64; 3],
        agents: Vec<AgentTarget>,
    }
    let a3 = |v: &nalgebra::Vector3<f64>| [v.x, v.y, v.z];
    let mut out = Vec::new();
    for &t in at {
        if !t.is_finite() {
            return Err(fail(format!("--at {t}: not a finite time")));
        }
        let m = man.eval(t);
        let agents = agents
            .iter()
            .map(|(id, g)| AgentTarget {
                id: *id,
                g: a3(&target(g, theta, &m.s, &m.tau)),
                g_dot: a3(&target_rate(g, theta, &m.s_dot, &m.tau_dot)),
            })
            .collect();
        out.push(Sample { t, s: a3(&m.s), tau: a3(&m.tau), s_dot: a3(&m.s_dot), tau_dot: a3(&m.tau_dot), agents });
    }
    emit(&(serde_json::to_string_pretty(&out).expect("json") + "\n"));
    Ok(0)
}

/// Write to stdout; a closed pipe (`| head`) ends the program quietly instead of panicking.
fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if out.write_all(text.as_bytes()).and_then(|_| out.flush()).is_err() {
        std::process::exit(0);
    }
}

fn plot_info(file: &FormationFile) -> PlotInfo {
    let f = &file.formation;
    PlotInfo {
        leaders: f.leaders.clone(),
        edges: f.sensing.iter().flat_map(|(&k, s)| s.iter().map(move |&i| (i, k))).collect(),
        title: String::new(),
        obstacles: file.scenario.iter().flat_map(|s| s.obstacles.iter().map(|o| o.vertices.clone())).collect(),
    }
}

/// The options of `simulate` besides the files and the mode.
struct SimOptions {
    law: Option<LawKind>,
    duration: Option<f64>,
    yaw: YawModel,
    seed: Option<u64>,
    platform: Option<PlatformKind>,
    window: (f64, f64),
    plots: bool,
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

fn cmd_simulate(path: &Path, scenario: Option<&Path>, mode: SimMode, o: &SimOptions, out: &Path) -> Result<u8, Fail> {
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

fn cmd_params(path: &Path, agent: Option<u32>, all: bool, out_dir: Option<&Path>) -> Result<u8, Fail> {
    let file = FormationFile::load(path)?;
    let design = Design::new(&file)?;
    let fp = formation_core::params::fingerprint_of(&design)?;
    if all {
        let dir = out_dir.ok_or_else(|| fail("--all needs --out-dir DIR"))?;
        std::fs::create_dir_all(dir).map_err(|e| fail(format!("{}: {e}", dir.display())))?;
        for &k in &design.ids {
            let p = design.agent_params(k)?;
            let target = dir.join(format!("agent_{k}.yaml"));
            let text = p.to_ros_params_yaml_signed(fp)
                + &formation_core::params::platform_params_yaml(&file.platform.for_agent(k));
            std::fs::write(&target, text).map_err(|e| fail(format!("{}: {e}", target.display())))?;
        }
        println!("wrote {} parameter files to {}", design.ids.len(), dir.display());
    } else {
        let k = agent.expect("clap requires --agent or --all");
        if design.index_of(k).is_none() {
            return Err(fail(format!("agent {k}: is not an agent of this formation (agents: {:?})", design.ids)));
        }
        emit(
            &(design.agent_params(k)?.to_ros_params_yaml_signed(fp)
                + &formation_core::params::platform_params_yaml(&file.platform.for_agent(k))),
        );
    }
    Ok(0)
}

/// Design the sensing graph, write the formation file, re-check what was written.
fn cmd_design(shape: &ShapeFile, mut header: Vec<String>, out: Option<&Path>) -> Result<u8, Fail> {
    let mut d = design_graph(shape)?;
    // r (eq:collision_constraint) and r_max (eq:range_constraint) for the planner, unless declared
    let constraint_notes = declare_physical_constraints(&mut d.file, d.stats.theta)?;
    let st = &d.stats;
    header.push(format!(
        "{} agents, {} DEPs (longest {} inner); longest sensing edge {:.4} m (lower bound {:.4}, {}); total {:.4} m (lower bound {:.4})",
        st.n, st.deps, st.longest_dep, st.longest_edge, st.lower_bound_longest, st.lower_bound_method, st.total_length, st.lower_bound_total
    ));
    header.push(format!(
        "theta = {} rad ({})",
        st.theta,
        match shape.formation.theta {
            formation_core::config::ThetaSpec::Auto => "chosen by theta: auto",
            _ => "given",
        }
    ));
    if let Some(r) = shape.formation.max_range {
        header.push(format!("max_range = {r} m (every sensing edge is within it)"));
    }
    header.extend(constraint_notes);
    let text = d.file.to_yaml(&header);
    // What is written must pass `formation check` as written.
    let back = FormationFile::from_yaml(&text, "designed formation")?;
    let report = check(&back);
    if !report.admissible {
        return Err(Fail {
            code: 1,
            message: format!("internal: the written formation is not admissible: {}", report.failures.join("; ")),
        });
    }
    match out {
        Some(p) => {
            std::fs::write(p, &text).map_err(|e| fail(format!("{}: {e}", p.display())))?;
            eprintln!("{}; wrote {}", st.to_human(), p.display());
        }
        None => {
            eprintln!("{}", st.to_human());
            emit(&text);
        }
    }
    Ok(0)
}

fn cmd_plot(dir: &Path, formation: Option<&Path>) -> Result<u8, Fail> {
    let ((ids, t, g, gs), platform) = read_trajectory_csv_with_platform(&dir.join("trajectory.csv"))?;
    let mut info = match formation {
        Some(p) => plot_info(&FormationFile::load(p)?),
        None => PlotInfo::default(),
    };
    if info.title.is_empty() {
        info.title = dir.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    }
    if t.is_empty() {
        return Err(fail(format!("{}: no samples", dir.join("trajectory.csv").display())));
    }
    plot_all(dir, &ids, &t, &g, &gs, &info)?;
    if let Some(pf) = &platform {
        plot_headings(&dir.join("headings.png"), &ids, &t, pf, &info)?;
        println!("wrote {}", dir.join("headings.png").display());
    }
    println!("wrote {} and {}", dir.join("paths.png").display(), dir.join("errors.png").display());
    Ok(0)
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
