//! The whole distributed loop without DDS: the world's physics and sensors, each leader's
//! `LeaderStep` and each follower's `FollowerStep`, messages routed only along the sensing graph,
//! compared with the centralized reference simulator (`formation_core::sim`, exact M_ff solve,
//! zero-order hold) on the paper's example. Same inputs, so the trajectories agree to rounding.
//! The world is the node's own core (`world_node::core::WorldCore`, its lockstep scheduler):
//! the test only routes messages, as DDS would.

use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

use agent_node::{FollowerStep, Input, Output, SweepKind, Timing};
use formation_core::config::{AgentId, FormationFile, LawKind};
use formation_core::initial::initial_states;
use formation_core::maneuver::ManeuverTrajectory;
use formation_core::params::AgentParams;
use formation_core::platform::{self, initial_platforms, PlatformKind, PlatformSpec};
use formation_core::sim::{simulate, SimMode, Simulator};
use formation_core::Design;
use leader_node::{Fix, LeaderStep, Maneuver};
use nalgebra::Vector3;
use std::time::Instant;
use world_node::core::{CoreConfig, Event, WorldCore};
use world_node::imperfect::{Imperfections, Sensors};
use world_node::World;

/// The world node's core in lockstep, perfect sensors, for this loop.
fn lockstep_core(world: World, rate: f64, duration: f64, timing: Timing) -> WorldCore {
    let cfg = CoreConfig {
        rate,
        steps: (duration * rate).round() as u64,
        timing,
        substeps: 1,
        state_every: 1,
        dead_after: 10.0,
    };
    let mut core = WorldCore::new(world, Sensors::new(Imperfections::default(), true), 0.0, cfg);
    core.start();
    core
}

fn command(id: AgentId, stamp: f64, velocity: Vector3<f64>) -> Event {
    Event::Command { id, stamp, velocity, received: Instant::now() }
}

/// The paper's example, set up for an in-process loop: random positions with yaw near the targets
/// (so no relative yaw needs wrapping: the reference does not wrap), the centralized sampled
/// reference over 12 s at 100 Hz, the world, and every agent's step with `timing`.
struct PaperLoop {
    design: Design,
    traj: ManeuverTrajectory,
    reference: formation_core::sim::Trajectory,
    world: World,
    leaders: BTreeMap<AgentId, LeaderStep>,
    followers: BTreeMap<AgentId, FollowerStep>,
    rate: f64,
    h: f64,
    duration: f64,
    /// the initial formation states and the scenario (for the platforms' start)
    g0: Vec<Vector3<f64>>,
    scenario: formation_core::config::ScenarioSpec,
}

fn paper_loop(timing: Timing) -> PaperLoop {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml");
    let file = FormationFile::load(&path).unwrap();
    let design = Design::new(&file).unwrap();
    let scenario = file.scenario.clone().unwrap();
    let traj = ManeuverTrajectory::from_scenario(&scenario).unwrap();
    let mut g0 = initial_states(&design, &scenario, &traj);
    let s0 = traj.eval(0.0);
    for (i, g) in g0.iter_mut().enumerate() {
        let target = formation_core::geometry::target(&design.nominal[i], design.theta, &s0.s, &s0.tau);
        g[2] = target[2] + 0.2 * ((i as f64) - 4.0) / 4.0;
    }
    let rate = 100.0;
    let duration = 12.0;
    let reference = simulate(&design, LawKind::Tracking, &traj, &g0, SimMode::Sampled { rate }, duration).unwrap();
    let sensing: BTreeMap<AgentId, [AgentId; 2]> =
        file.formation.sensing.iter().map(|(&k, v)| (k, [v[0], v[1]])).collect();
    let world = World::new(&design, sensing, g0.clone());
    let mut leaders = BTreeMap::new();
    let mut followers = BTreeMap::new();
    for &id in &design.ids {
        match design.agent_params(id).unwrap() {
            AgentParams::Leader(p) => {
                leaders.insert(id, LeaderStep::with_timing(p, true, timing));
            }
            AgentParams::Follower(p) => {
                followers.insert(id, FollowerStep::with_timing(p, timing));
            }
        }
    }
    PaperLoop { design, traj, reference, world, leaders, followers, rate, h: 1.0 / rate, duration, g0, scenario }
}

/// One lockstep tick of the distributed law, every node's step in process: the leaders' fixes
/// (sync: each waits for the tick's planner `sample`), the followers' relative measurements, then
/// the sweep messages delivered only to the followers subscribed to them, until every agent has
/// its command for t_k.
/// A follower as the loop drives it: a plain `FollowerStep`, or one across design switches.
trait Follows {
    fn take(&mut self, input: Input) -> Vec<Output>;
    fn reads(&self, sender: AgentId, kind: SweepKind) -> bool;
}

impl Follows for FollowerStep {
    fn take(&mut self, input: Input) -> Vec<Output> {
        self.handle(input).unwrap()
    }
    fn reads(&self, sender: AgentId, kind: SweepKind) -> bool {
        self.sweep_inputs().contains(&(sender, kind))
    }
}

impl Follows for agent_node::switch::FollowerSwitch {
    fn take(&mut self, input: Input) -> Vec<Output> {
        self.handle(input).unwrap()
    }
    fn reads(&self, sender: AgentId, kind: SweepKind) -> bool {
        self.sweep_inputs().contains(&(sender, kind))
    }
}

/// (A measurement of an observer not in `followers` — a lost agent's — is read by nobody.)
fn step_commands<F: Follows>(
    frame: &world_node::core::SensorFrame,
    k: u64,
    t: f64,
    sample: Maneuver,
    leaders: &mut BTreeMap<AgentId, LeaderStep>,
    followers: &mut BTreeMap<AgentId, F>,
) -> BTreeMap<AgentId, Vector3<f64>> {
    let mut queue: VecDeque<(AgentId, Output)> = VecDeque::new();
    let mut commands: BTreeMap<AgentId, Vector3<f64>> = BTreeMap::new();
    for gps in &frame.gps {
        let l = leaders.get_mut(&gps.agent).unwrap();
        assert!(l.on_fix(Fix { step: k, stamp: t, pose: gps.pose }).unwrap().is_empty(), "sync: waits for the sample");
        let c = l.on_maneuver(sample).unwrap().pop().expect("sample releases the command");
        commands.insert(gps.agent, c.velocity);
        queue.push_back((gps.agent, Output::Sweep { step: k, stamp: t, kind: SweepKind::Velocity, value: c.velocity }));
    }
    for r in frame.relative.values().flatten() {
        let Some(f) = followers.get_mut(&r.observer) else { continue };
        let outs = f.take(Input::Relative { step: k, stamp: t, target: r.target, g_rel: r.pose });
        queue.extend(outs.into_iter().map(|o| (r.observer, o)));
    }
    while let Some((sender, out)) = queue.pop_front() {
        match out {
            Output::Command { velocity, .. } => {
                commands.insert(sender, velocity);
            }
            Output::Sweep { step, stamp, kind, value } => {
                for (&k2, f) in followers.iter_mut() {
                    // only to the followers subscribed to it (sender's topic of this kind)
                    if f.reads(sender, kind) {
                        let outs = f.take(Input::Sweep { step, stamp, sender, kind, value });
                        queue.extend(outs.into_iter().map(|o| (k2, o)));
                    }
                }
            }
        }
    }
    commands
}

#[test]
fn distributed_steps_equal_the_centralized_reference() {
    let PaperLoop { design, traj, reference, world, mut leaders, mut followers, rate, h, duration, .. } =
        paper_loop(Timing::Reactive);
    let mut core = lockstep_core(world, rate, duration, Timing::Reactive);
    let steps = (duration * rate).round() as u64;
    let mut worst: f64 = 0.0;
    for k in 0..=steps {
        let t = k as f64 * h;
        let frame = core.lockstep_begin(k, Instant::now());
        assert_eq!(frame.t, t);
        let world = &core.world;
        // compare the state at t_k with the reference's sample at t_k
        let i = reference.t.iter().position(|&rt| (rt - t).abs() < 1e-9).expect("reference sampled at each tick");
        for (a, &id) in design.ids.iter().enumerate() {
            let d = (world.state(id).unwrap() - reference.g[i][a]).norm();
            worst = worst.max(d);
        }
        if k == steps {
            break;
        }
        // sensors, planner sample, leaders
        let m = traj.eval(t);
        let sample = Maneuver { stamp: t, s: m.s, tau: m.tau, s_dot: m.s_dot, tau_dot: m.tau_dot };
        core.apply(Event::Maneuver(sample));
        let commands = step_commands(&frame, k, t, sample, &mut leaders, &mut followers);
        assert_eq!(commands.len(), design.ids.len(), "step {k}: every agent commands");
        assert!(!core.lockstep_ready(k), "step {k}: the world waits for the commands");
        for (&id, v) in &commands {
            core.apply(command(id, t, *v));
        }
        assert!(core.lockstep_ready(k), "step {k}: every command is in");
        let state = core.lockstep_end(k).expect("every tick recorded and published");
        assert_eq!((state.step, state.rows.len()), (k, design.ids.len()));
    }
    assert_eq!((core.record.missed, core.record.step_timeouts, core.record.rejected), (0, 0, 0));
    eprintln!("max |g_distributed - g_reference| over {steps} steps: {worst:.3e}");
    assert!(worst < 1e-8, "distributed loop departs from the reference by {worst:.3e}");
}

#[test]
fn sensors_wrap_relative_yaw_and_errors_ignore_full_turns() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml");
    let file = FormationFile::load(&path).unwrap();
    let design = Design::new(&file).unwrap();
    let sensing: BTreeMap<AgentId, [AgentId; 2]> =
        file.formation.sensing.iter().map(|(&k, v)| (k, [v[0], v[1]])).collect();
    let mut g0: Vec<Vector3<f64>> = design.nominal.clone();
    let i3 = design.index_of(3).unwrap();
    let i2 = design.index_of(2).unwrap();
    g0[i3][2] = 3.0;
    g0[i2][2] = -3.0;
    let world = World::new(&design, sensing, g0.clone());
    let rel = world.relatives().into_iter().find(|r| r.observer == 3 && r.target == 2).unwrap();
    let want = -6.0 + 2.0 * std::f64::consts::PI;
    assert!((rel.pose[2] - want).abs() < 1e-12, "wrapped relative yaw {} (want {want})", rel.pose[2]);
    assert!((rel.pose[0] - (g0[i2][0] - g0[i3][0])).abs() < 1e-12);
    // a full turn is no error
    let e = world_node::tracking_error(
        &Vector3::new(1.0, 2.0, 0.5 + 2.0 * std::f64::consts::PI),
        &Vector3::new(1.0, 2.0, 0.5),
    );
    assert!(e < 1e-12);
    // every follower gets exactly its two measurements
    let mut count: BTreeMap<AgentId, usize> = BTreeMap::new();
    for r in world.relatives() {
        *count.entry(r.observer).or_default() += 1;
        assert!(file.formation.sensing[&r.observer].contains(&r.target));
    }
    assert!(count.values().all(|&c| c == 2) && count.len() == 7);
}

/// Predictive timing (one tick ahead), noise-free: each agent computes its command for t_{k+1}
/// during period k from the measurements of t_k, its own and its neighbours' u(k), and the
/// planner's sample for t_{k+1}; the world applies it at t_{k+1}. Under the zero-order hold the
/// prediction is exact, so the loop reproduces the centralized sampled reference to rounding;
/// and from step 1 on every command is ready one tick early (none is computed reactively).
#[test]
fn predictive_steps_equal_the_centralized_reference() {
    ahead_steps_equal_the_centralized_reference(Timing::Predictive);
}

/// Pipelined timing (two ticks ahead): the command for t_{k+2} is computed during period k from
/// the measurements of t_k and everyone's u(k), u(k+1); the planner publishes two ticks ahead.
/// Noise-free the two-step prediction is exact as well: the same trajectory to rounding.
#[test]
fn pipelined_steps_equal_the_centralized_reference() {
    ahead_steps_equal_the_centralized_reference(Timing::Pipelined);
}

/// Deeper pipelines (issue 21: a sweep whose critical path needs more than two periods): three
/// and four ticks ahead, the planner publishing as far ahead. Noise-free the chained prediction
/// is exact too.
#[test]
fn deeper_pipelines_equal_the_centralized_reference() {
    ahead_steps_equal_the_centralized_reference(Timing::Pipelined3);
    ahead_steps_equal_the_centralized_reference(Timing::Pipelined4);
}

fn ahead_steps_equal_the_centralized_reference(timing: Timing) {
    let lookahead = timing.lookahead();
    let PaperLoop { design, traj, reference, world, mut leaders, mut followers, rate, h, duration, .. } =
        paper_loop(timing);
    let mut core = lockstep_core(world, rate, duration, timing);
    let sample = |t: f64| {
        let m = traj.eval(t);
        Maneuver { stamp: t, s: m.s, tau: m.tau, s_dot: m.s_dot, tau_dot: m.tau_dot }
    };
    // (agent, step) -> (stamp, velocity)
    let mut commands: BTreeMap<(AgentId, u64), (f64, Vector3<f64>)> = BTreeMap::new();
    let route = |queue: &mut VecDeque<(AgentId, Output)>,
                 followers: &mut BTreeMap<AgentId, FollowerStep>,
                 commands: &mut BTreeMap<(AgentId, u64), (f64, Vector3<f64>)>| {
        while let Some((sender, out)) = queue.pop_front() {
            match out {
                Output::Command { step, stamp, velocity } => {
                    assert!(
                        commands.insert((sender, step), (stamp, velocity)).is_none(),
                        "agent {sender}: two commands for step {step}"
                    );
                }
                Output::Sweep { step, stamp, kind, value } => {
                    for (&k2, f) in followers.iter_mut() {
                        // only to the followers subscribed to it (sender's topic of this kind)
                        if f.sweep_inputs().contains(&(sender, kind)) {
                            let outs = f.handle(Input::Sweep { step, stamp, sender, kind, value }).unwrap();
                            queue.extend(outs.into_iter().map(|o| (k2, o)));
                        }
                    }
                }
            }
        }
    };
    // the planner's start-up sample (t_0)
    for l in leaders.values_mut() {
        assert!(l.on_maneuver(sample(0.0)).unwrap().is_empty());
    }
    let steps = (duration * rate).round() as u64;
    let mut worst: f64 = 0.0;
    let mut delivered = std::collections::BTreeSet::new();
    for k in 0..=steps {
        let t = k as f64 * h;
        let frame = core.lockstep_begin(k, Instant::now());
        let world = &core.world;
        let i = reference.t.iter().position(|&rt| (rt - t).abs() < 1e-9).expect("reference sampled at each tick");
        for (a, &id) in design.ids.iter().enumerate() {
            let d = (world.state(id).unwrap() - reference.g[i][a]).norm();
            worst = worst.max(d);
        }
        if k == steps {
            break;
        }
        if k >= 1 {
            // every command for t_k was computed during period k-1
            for &id in &design.ids {
                assert!(commands.contains_key(&(id, k)), "step {k}: agent {id} has no command computed ahead");
            }
        }
        let mut queue: VecDeque<(AgentId, Output)> = VecDeque::new();
        // at t_k: GPS and measurements of t_k, and the planner's samples up to t_{k+lookahead}
        // (all of them at the first tick, then the newest)
        for n in if k == 0 { 0 } else { lookahead }..=lookahead {
            core.apply(Event::Maneuver(sample((k + n) as f64 * h)));
        }
        for gps in &frame.gps {
            let l = leaders.get_mut(&gps.agent).unwrap();
            let mut cs = l.on_fix(Fix { step: k, stamp: t, pose: gps.pose }).unwrap();
            let first = if k == 0 { 1 } else { lookahead };
            for n in first..=lookahead {
                cs.extend(l.on_maneuver(sample((k + n) as f64 * h)).unwrap());
            }
            for c in cs {
                queue.push_back((gps.agent, Output::Command { step: c.step, stamp: c.stamp, velocity: c.velocity }));
                queue.push_back((
                    gps.agent,
                    Output::Sweep { step: c.step, stamp: c.stamp, kind: SweepKind::Velocity, value: c.velocity },
                ));
            }
        }
        for r in frame.relative.values().flatten() {
            let outs = followers
                .get_mut(&r.observer)
                .unwrap()
                .handle(Input::Relative { step: k, stamp: t, target: r.target, g_rel: r.pose })
                .unwrap();
            queue.extend(outs.into_iter().map(|o| (r.observer, o)));
        }
        route(&mut queue, &mut followers, &mut commands);
        for &id in &design.ids {
            let (stamp, _) = commands
                .get(&(id, k + lookahead))
                .unwrap_or_else(|| panic!("step {k}: agent {id} did not compute its command for t_{{k+{lookahead}}}"));
            assert!(
                (stamp - (t + lookahead as f64 * h)).abs() < 1e-9,
                "agent {id}: command for step {} stamped {stamp}",
                k + lookahead
            );
        }
        // every command goes to the world as it is published (those for later ticks are held
        // back until their stamp)
        for (&key, &(stamp, v)) in &commands {
            if key.1 >= k && delivered.insert(key) {
                core.apply(command(key.0, stamp, v));
            }
        }
        assert!(core.lockstep_ready(k), "step {k}: every command up to t_{{k+{lookahead}}} is in");
        core.lockstep_end(k).expect("every tick recorded");
    }
    assert_eq!((core.record.missed, core.record.step_timeouts, core.record.rejected), (0, 0, 0));
    let predicted: u64 = followers.values().map(|f| f.counters.predicted).sum::<u64>()
        + leaders.values().map(|l| l.counters.predicted).sum::<u64>();
    eprintln!(
        "{timing}: max |g_distributed - g_reference| over {steps} steps: {worst:.3e}; {predicted} steps predicted"
    );
    assert_eq!(
        predicted,
        (steps + lookahead - 1) * design.ids.len() as u64,
        "every agent predicts every step after the first"
    );
    assert!(worst < 1e-11, "{timing} loop departs from the reference by {worst:.3e}");
}

/// The paper's example with every agent on a platform of `spec` (random initial base headings
/// from the scenario's seed), reactive lockstep: each agent's command u converted at the heading
/// of the odometry the world sent with the tick's sensors (`formation_core::platform::command`,
/// what an agent node's base driver does), sent as its `platform_cmd`; compared with the
/// centralized `Simulator::run_platforms` on the same models. Returns the largest difference of
/// the formation states, of the platform states, and the world's and the reference's saturated
/// tick counts.
struct PlatformLoop {
    /// max |g − g_ref| and max over x, y, ψ of |x − x_ref|
    g: f64,
    x: f64,
    /// (saturated ticks, per agent in id order): the world's and the reference's
    world_sat: (usize, Vec<usize>),
    ref_sat: (usize, Vec<usize>),
}

fn platform_loop(spec: PlatformSpec) -> PlatformLoop {
    let PaperLoop { design, traj, world, mut leaders, mut followers, rate, h, duration, g0, scenario, .. } =
        paper_loop(Timing::Reactive);
    let (platforms, x0) = initial_platforms(&spec, &design.ids, &g0, &scenario).unwrap();
    let sim = Simulator::new(&design, LawKind::Tracking).unwrap();
    let run = sim.run_platforms(&traj, &platforms, &x0, SimMode::Sampled { rate }, duration).unwrap();
    let world = world.with_platforms(platforms.clone(), x0);
    let mut core = lockstep_core(world, rate, duration, Timing::Reactive);
    let steps = (duration * rate).round() as u64;
    let (mut worst_g, mut worst_x): (f64, f64) = (0.0, 0.0);
    for k in 0..=steps {
        let t = k as f64 * h;
        let frame = core.lockstep_begin(k, Instant::now());
        assert_eq!(frame.bases.len(), design.ids.len(), "every base's odometry goes out with the tick");
        let i = run.traj.t.iter().position(|&rt| (rt - t).abs() < 1e-9).expect("reference sampled at each tick");
        for (a, &id) in design.ids.iter().enumerate() {
            worst_g = worst_g.max((core.world.state(id).unwrap() - run.traj.g[i][a]).norm());
            let (x, r) = (core.world.platform_state(id).unwrap(), run.states[i][a]);
            worst_x = worst_x.max((x.x - r.x).abs().max((x.y - r.y).abs()).max((x.psi - r.psi).abs()));
        }
        if k == steps {
            break;
        }
        let m = traj.eval(t);
        let sample = Maneuver { stamp: t, s: m.s, tau: m.tau, s_dot: m.s_dot, tau_dot: m.tau_dot };
        core.apply(Event::Maneuver(sample));
        let commands = step_commands(&frame, k, t, sample, &mut leaders, &mut followers);
        assert_eq!(commands.len(), design.ids.len(), "step {k}: every agent commands");
        for (&id, u) in &commands {
            // the agent's base driver: the heading of the odometry stamped t_k
            let odom = frame.bases.iter().find(|b| b.agent == id).unwrap();
            let p = &platforms[design.index_of(id).unwrap()];
            let c = platform::command(p, &odom.state, u);
            if p.kind == PlatformKind::SingleIntegrator {
                let b = c.command;
                core.apply(command(id, t, Vector3::new(b.linear_x, b.linear_y, b.angular_z)));
            } else {
                core.apply(Event::Platform {
                    id,
                    stamp: t,
                    command: c.command,
                    scale: c.scale,
                    received: Instant::now(),
                });
            }
        }
        assert!(core.lockstep_ready(k), "step {k}: every command is in");
        core.lockstep_end(k).expect("every tick recorded");
    }
    assert_eq!((core.record.missed, core.record.step_timeouts, core.record.rejected), (0, 0, 0));
    let by_agent = |id: &AgentId| core.record.saturated_by_agent.get(id).copied().unwrap_or(0) as usize;
    let world_sat = (core.record.saturated_ticks as usize, design.ids.iter().map(by_agent).collect());
    assert_eq!(core.record.control_ticks, steps);
    PlatformLoop { g: worst_g, x: worst_x, world_sat, ref_sat: (run.saturated_ticks, run.saturated_by_agent.clone()) }
}

/// Every agent a diff drive with payload: the lockstep world equals `formation simulate`'s
/// model run (`Simulator::run_platforms`) to rounding, formation states and base states.
#[test]
fn diff_drive_lockstep_equals_the_platform_reference() {
    let PlatformLoop { g, x, world_sat, ref_sat } =
        platform_loop(PlatformSpec::of_kind(PlatformKind::DiffDrivePayload));
    eprintln!("diff_drive_payload: max |g - g_ref| {g:.3e}, max |x - x_ref| {x:.3e}");
    assert!(g < 1e-9 && x < 1e-9, "diff-drive loop departs from the reference: g {g:.3e}, x {x:.3e}");
    assert_eq!(world_sat.0, 0);
    assert_eq!(ref_sat.0, 0);
}

/// Every agent an omni base with limits that saturate during the maneuver (and one single
/// integrator with a speed limit): the same trajectories, and the world counts the saturated
/// ticks the reference counts, in all and per agent.
#[test]
fn saturating_bases_count_the_reference_saturated_ticks() {
    let json = r#"{"kind": "diff_drive_payload", "v_max": 6.0, "omega_max": 8.0,
        "agents": {"4": "omni", "5": {"kind": "single_integrator"}}}"#;
    let spec: PlatformSpec = serde_json::from_str(json).unwrap();
    let PlatformLoop { g, x, world_sat, ref_sat } = platform_loop(spec);
    eprintln!(
        "saturating: max |g - g_ref| {g:.3e}, max |x - x_ref| {x:.3e}; saturated ticks world {:?}, reference {:?}",
        world_sat, ref_sat
    );
    assert!(g < 1e-9 && x < 1e-9, "saturating loop departs from the reference: g {g:.3e}, x {x:.3e}");
    assert!(ref_sat.0 > 0 && ref_sat.0 < 1200, "the limits saturate during part of the maneuver");
    assert!(ref_sat.1[4] > 0, "the single integrator with a speed limit too (agent 5: counted on its limit)");
    assert_eq!(world_sat, ref_sat);
}

/// Follower 5 lost for good at tick 300 (3 s), the survivors' design from tick 310: the whole
/// distributed loop in process, every follower an `agent_node::switch::FollowerSwitch` taking
/// the supervisor's announcement, the world's core switching at the announced tick. It equals
/// the centralized reference across the switch (`formation_core::reconfig::simulate_reconfig`
/// with the same schedule) at every tick, for every agent, the lost one included (held where it
/// stopped).
#[test]
fn a_lost_follower_and_the_switch_equal_the_reference_across_it() {
    use agent_node::switch::{FollowerSwitch, Switch};
    use formation_core::reconfig::{
        dependents, simulate_reconfig, Decision, Evidence, Loss, ReconfigSchedule, Supervisor, SupervisorConfig,
    };
    use formation_core::sim::YawModel;
    use std::collections::BTreeSet;

    let PaperLoop { design, traj, world, mut leaders, followers, rate, h, g0, .. } = paper_loop(Timing::Reactive);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml");
    let file = FormationFile::load(&path).unwrap();
    let (lost_at, margin, duration) = (300u64, 10u64, 8.0);
    let steps = (duration * rate) as u64;
    let schedule = ReconfigSchedule {
        sensing_lost: vec![],
        joins: vec![],
        rates: vec![],
        losses: vec![Loss {
            lose: vec![5],
            lose_edges: vec![],
            lost_at_tick: lost_at,
            switch_at_tick: Some(lost_at + margin),
        }],
    };
    let reference = simulate_reconfig(&file, &schedule, &traj, &g0, steps, YawModel::Wrapped).unwrap();
    let mut supervisor = Supervisor::new(file, SupervisorConfig { switch_margin_ticks: margin }).unwrap();
    let mut followers: BTreeMap<AgentId, FollowerSwitch> =
        followers.into_iter().map(|(k, f)| (k, FollowerSwitch::new(f, Timing::Reactive, false))).collect();
    let mut core = lockstep_core(world, rate, duration, Timing::Reactive);
    let mut worst: f64 = 0.0;
    for k in 0..=steps {
        let t = k as f64 * h;
        if k == lost_at {
            // 5 is gone (its process killed between ticks): the supervisor decides, everyone takes it
            followers.remove(&5);
            let Decision::Switch(a) = supervisor.on_evidence(Evidence::Silent { id: 5 }, k) else { panic!() };
            assert_eq!(a.apply_tick, lost_at + margin);
            for f in followers.values_mut() {
                assert!(matches!(f.on_design(&a, k), Ok(Switch::Pending { epoch: 1, .. })));
            }
            let stalled = dependents(&design, &BTreeSet::from([5]));
            core.reconfigure(&a.lost, &a.lost_edges, stalled, a.apply_tick, supervisor.current().clone());
        }
        let frame = core.lockstep_begin(k, Instant::now());
        for (a, &id) in design.ids.iter().enumerate() {
            let d = (core.world.state(id).unwrap() - reference.traj.g[k as usize][a]).norm();
            worst = worst.max(d);
        }
        if k == steps {
            break;
        }
        let m = traj.eval(t);
        let sample = Maneuver { stamp: t, s: m.s, tau: m.tau, s_dot: m.s_dot, tau_dot: m.tau_dot };
        core.apply(Event::Maneuver(sample));
        let commands = step_commands(&frame, k, t, sample, &mut leaders, &mut followers);
        let degraded = (lost_at..lost_at + margin).contains(&k);
        let expected = if k < lost_at {
            9
        } else if degraded {
            2
        } else {
            8
        };
        assert_eq!(commands.len(), expected, "tick {k}: {:?}", commands.keys().collect::<Vec<_>>());
        for (&id, v) in &commands {
            core.apply(command(id, t, *v));
        }
        assert!(core.lockstep_ready(k), "tick {k}: every command the world waits for is in");
        core.lockstep_end(k).expect("recorded");
    }
    for f in followers.values() {
        assert_eq!(f.epoch(), 1, "follower {} switched", f.id());
    }
    eprintln!("max |g_distributed - g_reference| over {steps} ticks across the switch: {worst:.3e}");
    assert!(worst < 1e-8, "the distributed loop departs from the reference across the switch by {worst:.3e}");
    // and the survivors are in formation again at the end (the members' error: 5 excluded)
    let end = reference.survivor_max_errors()[steps as usize - 1]; // the last tick the loop recorded
    assert!(core.last_error() < 1e-2 && (core.last_error() - end).abs() < 1e-8, "{} vs {end}", core.last_error());
}

/// Spare 10 of config/paper_with_spare.yaml joins at tick 300 (3 s), the ten's design from tick
/// 310: the spare's body waits still at its start in the world (not waited for, not in the
/// error), its follower is made from the supervisor's announcement
/// (`agent_node::switch::FollowerSwitch::join`), every member takes the same announcement, the
/// world's core switches at the announced tick. It equals the centralized reference across the
/// join (`formation_core::reconfig::simulate_reconfig` with `joins:`) at every tick, for every
/// agent, the spare included.
#[test]
fn a_joining_spare_and_the_switch_equal_the_reference_across_it() {
    use agent_node::switch::{FollowerSwitch, Switch};
    use formation_core::reconfig::{simulate_reconfig, Decision, Join, ReconfigSchedule, Supervisor, SupervisorConfig};
    use formation_core::sim::YawModel;

    let PaperLoop { design, traj, world, mut leaders, followers, rate, h, g0, .. } = paper_loop(Timing::Reactive);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_with_spare.yaml");
    let file = FormationFile::load(&path).unwrap();
    assert_eq!(Design::new(&file).unwrap().ids, design.ids, "the spare is not in the team as launched");
    let spare = file.formation.spares[0].clone();
    let nominal = Vector3::new(spare.x.0, spare.y.0, spare.phi.0);
    let start = Vector3::from(spare.start_state());
    let (join_at, margin, duration) = (300u64, 10u64, 8.0);
    let steps = (duration * rate) as u64;
    let schedule = ReconfigSchedule {
        joins: vec![Join { join: vec![10], switch_at_tick: join_at + margin }],
        ..Default::default()
    };
    let reference = simulate_reconfig(&file, &schedule, &traj, &g0, steps, YawModel::Wrapped).unwrap();
    assert_eq!(reference.traj.ids, (1..=10).collect::<Vec<_>>());
    let mut supervisor = Supervisor::new(file, SupervisorConfig { switch_margin_ticks: margin }).unwrap();
    let mut followers: BTreeMap<AgentId, FollowerSwitch> =
        followers.into_iter().map(|(k, f)| (k, FollowerSwitch::new(f, Timing::Reactive, false))).collect();
    let mut core =
        lockstep_core(world.with_spare(10, nominal, start), rate, duration, Timing::Reactive).with_spares([10]);
    let mut worst: f64 = 0.0;
    for k in 0..=steps {
        let t = k as f64 * h;
        if k == join_at {
            // the spare's process announces itself: the supervisor decides, everyone takes it
            let Decision::Switch(a) = supervisor.on_join(10, Some([spare.x.0, spare.y.0, spare.phi.0]), k) else {
                panic!("the spare joins")
            };
            assert_eq!((a.epoch, a.apply_tick, a.params.len()), (1, join_at + margin, 10));
            for f in followers.values_mut() {
                assert!(matches!(f.on_design(&a, k), Ok(Switch::Pending { epoch: 1, .. })));
            }
            followers.insert(10, FollowerSwitch::join(&a, 10, k, Timing::Reactive, false).unwrap());
            core.reconfigure(&a.lost, &a.lost_edges, Default::default(), a.apply_tick, supervisor.current().clone());
        }
        let frame = core.lockstep_begin(k, Instant::now());
        for (a, &id) in reference.traj.ids.iter().enumerate() {
            let d = (core.world.state(id).unwrap() - reference.traj.g[k as usize][a]).norm();
            worst = worst.max(d);
        }
        assert_eq!(core.waiting().contains(&10), k < join_at + margin, "tick {k}");
        if k == steps {
            break;
        }
        let m = traj.eval(t);
        let sample = Maneuver { stamp: t, s: m.s, tau: m.tau, s_dot: m.s_dot, tau_dot: m.tau_dot };
        core.apply(Event::Maneuver(sample));
        let commands = step_commands(&frame, k, t, sample, &mut leaders, &mut followers);
        let expected = if k < join_at + margin { 9 } else { 10 };
        assert_eq!(commands.len(), expected, "tick {k}: {:?}", commands.keys().collect::<Vec<_>>());
        for (&id, v) in &commands {
            core.apply(command(id, t, *v));
        }
        assert!(core.lockstep_ready(k), "tick {k}: every command the world waits for is in");
        core.lockstep_end(k).expect("recorded");
    }
    assert!(core.world.state(10).unwrap() != start, "the spare moved");
    for f in followers.values() {
        assert_eq!(f.epoch(), 1, "follower {} switched", f.id());
    }
    eprintln!("max |g_distributed - g_reference| over {steps} ticks across the join: {worst:.3e}");
    assert!(worst < 1e-8, "the distributed loop departs from the reference across the join by {worst:.3e}");
    let end = reference.survivor_max_errors()[steps as usize - 1];
    assert!((core.last_error() - end).abs() < 1e-8, "members' error {} vs the reference's {end}", core.last_error());
}

/// A rate step down and back up (issue 21): at tick 300 the supervisor steps the paper's team to
/// 50 Hz (from tick 310), at tick 500 back to 100 Hz (from tick 520, a tick of the 50 Hz grid).
/// The whole distributed loop in process, every follower an `agent_node::switch::FollowerSwitch`
/// taking the announcements (its step machine in its own unit steps, mapped to the world's ticks),
/// the leaders' steps their grids, the world's core ticking only at the control ticks. It equals
/// the centralized reference with the same rate steps (`simulate_reconfig` with `rates:`) at
/// every tick it ran, for every agent, and between the steps it ran every second tick.
#[test]
fn a_rate_step_down_and_back_up_equals_the_reference_across_it() {
    use agent_node::switch::{FollowerSwitch, Switch};
    use formation_core::rate::TickGrid;
    use formation_core::reconfig::{
        simulate_reconfig, Decision, RateStep, ReconfigSchedule, Supervisor, SupervisorConfig,
    };
    use formation_core::sim::YawModel;

    let PaperLoop { design, traj, world, mut leaders, followers, rate, h, g0, .. } = paper_loop(Timing::Reactive);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/paper_example.yaml");
    let file = FormationFile::load(&path).unwrap();
    let (margin, duration) = (10u64, 8.0);
    let steps = (duration * rate) as u64;
    let schedule = ReconfigSchedule {
        rates: vec![RateStep { divisor: 2, switch_at_tick: 310 }, RateStep { divisor: 1, switch_at_tick: 520 }],
        ..Default::default()
    };
    let reference = simulate_reconfig(&file, &schedule, &traj, &g0, steps, YawModel::Wrapped).unwrap();
    let mut supervisor = Supervisor::new(file, SupervisorConfig { switch_margin_ticks: margin }).unwrap();
    let mut followers: BTreeMap<AgentId, FollowerSwitch> =
        followers.into_iter().map(|(k, f)| (k, FollowerSwitch::new(f, Timing::Reactive, false))).collect();
    let mut core = lockstep_core(world, rate, duration, Timing::Reactive);
    let mut worst: f64 = 0.0;
    let mut ran = vec![];
    for k in 0..=steps {
        for (at, divisor) in [(300, 2), (500, 1)] {
            if k == at {
                let Decision::Switch(a) = supervisor.on_rate(divisor, k) else { panic!() };
                for f in followers.values_mut() {
                    assert!(matches!(f.on_design(&a, k), Ok(Switch::Pending { .. })));
                }
                for l in leaders.values_mut() {
                    l.set_grid(TickGrid::new(a.apply_tick, divisor));
                }
                core.reconfigure(
                    &a.lost,
                    &a.lost_edges,
                    Default::default(),
                    a.apply_tick,
                    supervisor.current().clone(),
                );
            }
        }
        if !core.is_tick(k) {
            continue;
        }
        let row = ran.len();
        ran.push(k);
        let t = k as f64 * h;
        let frame = core.lockstep_begin(k, Instant::now());
        assert!((reference.traj.t[row] - t).abs() < 1e-9, "row {row}: the reference ran tick {k} too");
        for (a, &id) in design.ids.iter().enumerate() {
            let d = (core.world.state(id).unwrap() - reference.traj.g[row][a]).norm();
            worst = worst.max(d);
        }
        if k == steps {
            break;
        }
        let m = traj.eval(t);
        let sample = Maneuver { stamp: t, s: m.s, tau: m.tau, s_dot: m.s_dot, tau_dot: m.tau_dot };
        core.apply(Event::Maneuver(sample));
        let commands = step_commands(&frame, k, t, sample, &mut leaders, &mut followers);
        assert_eq!(commands.len(), 9, "tick {k}: {:?}", commands.keys().collect::<Vec<_>>());
        for (&id, v) in &commands {
            core.apply(command(id, t, *v));
        }
        assert!(core.lockstep_ready(k), "tick {k}: every command the world waits for is in");
        core.lockstep_end(k).expect("recorded");
    }
    assert_eq!(ran.len(), reference.traj.t.len());
    assert!(
        ran.contains(&310) && !ran.contains(&311) && ran.contains(&312) && ran.contains(&520) && ran.contains(&521)
    );
    assert_eq!(
        ran.len() as u64,
        310 + 105 + (steps - 520 + 1),
        "every tick, every second tick from 310 to 520, every tick"
    );
    for f in followers.values() {
        assert_eq!((f.epoch(), f.grid()), (2, TickGrid::new(520, 1)), "follower {} back at 100 Hz", f.id());
    }
    eprintln!("max |g_distributed - g_reference| over {} control ticks across two rate steps: {worst:.3e}", ran.len());
    assert!(worst < 1e-9, "the distributed loop departs from the reference across the rate steps by {worst:.3e}");
    assert_eq!(core.rate_changes.len(), 2);
}
