//! What the world node's shell needs besides DDS: the wire checks of its inputs, the messages
//! of its outputs, building the core from the settings, and the files at the end of a run.

use std::collections::BTreeMap;
use std::time::Duration;

use anyhow::{Context as _, Result};
use formation_core::config::AgentId;
use formation_core::design::Design;
use formation_core::initial::initial_states;
use formation_core::maneuver::ManeuverTrajectory;
use formation_core::platform::initial_platforms;
use formation_msgs::geometry_msgs::TwistStamped;
use formation_msgs::msg::{AgentPose, AgentState, FormationState, ManeuverState, RelativeState, RelativeStates};
use formation_node::convert::{
    array_of, pose2d_of as pose, twist_of as twist, vector_of_twist, world_header as header,
};
use formation_node::reader::Verdict;

use crate::core::{CoreConfig, Event, InboxCounts, StateFrame, Timeout, WorldCore};
use crate::settings::{Mode, Settings};
use crate::{GpsOut, RelativeOut, TrajectoryCsv, World};

/// How many times the world publishes its t = 0 on `/clock` before its first tick, 5 ms apart:
/// every node's `/clock` filter (formation_node::clock::ClockFilter) takes a jump only from
/// consistent evidence, so a restarted world's agents follow its clock back before its first
/// measurements arrive (else they would reject them as old history).
pub const CLOCK_PREAMBLE: usize = 5;

/// A `cmd_vel_stamped` of agent `id`, checked (finite twist, valid stamp).
pub fn command_event(id: AgentId, m: &TwistStamped) -> Verdict<Event> {
    let velocity = vector_of_twist(&m.twist);
    if let Err(why) = formation_node::wire::finite(&format!("/agent_{id}/cmd_vel_stamped twist"), velocity.as_slice()) {
        return Verdict::Reject(why.to_string());
    }
    let what = format!("/agent_{id}/cmd_vel_stamped header.stamp");
    match formation_node::wire::stamp(&what, m.header.stamp.to_secs_f64(), None) {
        Ok(stamp) => Verdict::Forward(Event::Command { id, stamp, velocity, received: std::time::Instant::now() }),
        Err(why) => Verdict::Reject(why.to_string()),
    }
}

/// A `/formation/maneuver` sample, checked (finite, valid stamp; "not in the future" is checked
/// against the world's time when it is applied).
pub fn maneuver_event(m: &ManeuverState) -> Verdict<Event> {
    let s = formation_node::convert::maneuver_of_msg(m);
    if !s.is_finite() {
        return Verdict::Reject(format!("/formation/maneuver: non-finite value in {s:?}"));
    }
    match formation_node::wire::stamp("/formation/maneuver header.stamp", s.stamp, None) {
        Ok(_) => Verdict::Forward(Event::Maneuver(s)),
        Err(why) => Verdict::Reject(why.to_string()),
    }
}

/// `/agent_<k>/gps`.
pub fn gps_message(t: f64, step: u64, g: &GpsOut) -> AgentPose {
    AgentPose { header: header(t), agent_id: g.agent, step, pose: pose(&g.pose) }
}

/// `/agent_<k>/relative`: both neighbours' measurements of a tick in one message.
pub fn relative_states(t: f64, step: u64, observer: AgentId, states: &[RelativeOut]) -> RelativeStates {
    let states = states
        .iter()
        .map(|r| RelativeState {
            header: header(t),
            observer_id: r.observer,
            target_id: r.target,
            step,
            pose: pose(&r.pose),
            twist: twist(&r.velocity),
        })
        .collect();
    RelativeStates { header: header(t), observer_id: observer, states }
}

/// `/formation/state`.
pub fn formation_state(f: &StateFrame) -> FormationState {
    let agents = f
        .rows
        .iter()
        .map(|r| AgentState {
            id: r.id,
            is_leader: r.is_leader,
            pose: pose(&r.pose),
            target: pose(&r.target),
            command: array_of(&r.command),
            error: r.error,
        })
        .collect();
    FormationState {
        header: header(f.t),
        step: f.step,
        s: array_of(&f.s),
        tau: array_of(&f.tau),
        agents,
        max_error: f.max_error,
        missed_commands: f.missed,
    }
}

/// The core for these settings: the design, the initial states of the scenario, the sensors,
/// `out_dir/trajectory.csv` created (with its folder) before the run starts.
pub fn setup(st: &Settings) -> Result<WorldCore> {
    let design = Design::new(&st.file)?;
    let scenario = st.file.scenario.clone().context("the formation file has no scenario")?;
    let maneuver = ManeuverTrajectory::from_scenario(&scenario)?;
    let initial = initial_states(&design, &scenario, &maneuver);
    let sensing: BTreeMap<AgentId, [AgentId; 2]> =
        st.file.formation.sensing.iter().map(|(&k, v)| (k, [v[0], v[1]])).collect();
    // every agent's platform and its start, exactly as `formation simulate` starts them
    let (platforms, states) = initial_platforms(&st.file.platform, &design.ids, &initial, &scenario)?;
    let mut world = World::new(&design, sensing, initial).with_yaw(st.yaw).with_platforms(platforms, states);
    // the spares (issue 19, joining): bodies waiting still at their starts
    for sp in &st.file.formation.spares {
        let nominal = nalgebra::Vector3::new(sp.x.0, sp.y.0, sp.phi.0);
        world = world.with_spare(sp.id, nominal, nalgebra::Vector3::from(sp.start_state()));
    }
    let csv = match &st.out_dir {
        None => None,
        Some(dir) => {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            let path = dir.join("trajectory.csv");
            Some(
                TrajectoryCsv::create_with_platform(&path, world.ids(), world.has_bases())
                    .with_context(|| format!("creating {}", path.display()))?,
            )
        }
    };
    let cfg = CoreConfig {
        rate: st.rate,
        steps: st.steps(),
        timing: st.timing,
        substeps: st.substeps,
        state_every: st.state_every,
        dead_after: st.dead_after,
    };
    let sensors = crate::imperfect::Sensors::new(st.imperfect, st.mode == Mode::Lockstep);
    if !st.imperfect.is_perfect() {
        log::info!("world: imperfect: {}", st.imperfect.to_json());
    }
    log::info!(
        "world: {} agents, {:?} mode at {} Hz for {} s ({} steps), law {}, seed {:?}, platform {}",
        design.ids.len(),
        st.mode,
        st.rate,
        st.duration,
        st.steps(),
        st.law,
        st.seed,
        crate::core::platform_json(world.ids(), world.platforms())
    );
    let summary = formation_core::summary::SummaryBuilder::new(st.window);
    let core = WorldCore::new(world, sensors, st.imperfect.latency, cfg)
        .with_record(summary, csv)
        .with_cmd_timeout(st.cmd_timeout)
        .with_spares(st.file.formation.spares.iter().map(|s| s.id));
    if scenario.sensing.is_default() {
        return Ok(core);
    }
    log::info!(
        "world: sensing limits: range {:?} m, occlusion by {} obstacle(s) {}",
        scenario.sensing.range,
        scenario.obstacles.len(),
        if scenario.sensing.occlusion { "on" } else { "off" }
    );
    let obstacles = scenario.obstacles.iter().map(|o| (o.name.clone(), o.vertices.clone())).collect();
    Ok(core.with_sight(scenario.sensing, obstacles, design))
}

/// The log lines of a lockstep tick whose wait ran out.
pub fn log_timeout(k: u64, t: f64, timeout: Duration, dead_after: f64, out: &Timeout) {
    for (id, waited) in &out.declared_dead {
        log::warn!("agent {id} declared dead at t = {t:.3} s after {waited:.1} s of waiting in total (dead_agent_timeout {dead_after} s): no longer waited for, its last command held (until cmd_vel_timeout stops its base)");
    }
    if let Some(waited) = out.planner_lost {
        log::warn!("the planner declared lost at t = {t:.3} s after {waited:.1} s of waiting in total (dead_agent_timeout {dead_after} s): no longer waited for, its last s, τ held");
    }
    let newest: Vec<String> = out.newest.iter().map(|s| s.map_or("none".into(), |s| format!("{s:.3}"))).collect();
    log::warn!(
        "step {k} (t = {t:.3} s): timeout after {:.1} s waiting for agents {:?}{} (commands up to t = {:.3} s wanted; their newest: {})",
        timeout.as_secs_f64(),
        out.missing,
        if out.planner_missing { " and the planner" } else { "" },
        out.wanted,
        newest.join(", ")
    );
}

/// trajectory.csv completed, summary.json written (when out_dir is set), the closing log line.
pub fn write_outputs(
    core: &mut WorldCore,
    st: &Settings,
    inbox: InboxCounts,
    wall: f64,
    interrupted: bool,
) -> Result<()> {
    if let Some(csv) = core.record.csv.take() {
        if let Err(e) = csv.finish() {
            log::error!("world: trajectory.csv incomplete: {e}");
        }
    }
    if let (Some(dir), Some(s)) = (&st.out_dir, core.summary(st, inbox, wall, interrupted)) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&s)?)?;
        log::info!("wrote {}/summary.json: max_error_window {:.3e}", dir.display(), s.max_error_window);
    }
    let rec = &core.record;
    log::info!(
        "world done in {wall:.1} s wall: {} steps, missed {}, timeouts {}, latency {:?}",
        rec.summary.samples(),
        rec.missed,
        rec.step_timeouts,
        rec.latency.percentiles()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use formation_node::clock::{to_msg, ClockFilter, ClockVerdict};

    /// The world's `/clock` preamble before tick 0 is enough for every node's clock filter to
    /// follow a restarted world back to t = 0 before its first measurements (stamped 0) arrive:
    /// the filter of a node that was at t = 40 s accepts 0 within the preamble.
    #[test]
    fn the_clock_preamble_takes_every_node_back_to_zero() {
        let at = |s: f64| to_msg(ros2_client::ROSTime::from_nanos((s * 1e9) as i64));
        let mut f = ClockFilter::new();
        for k in 0..=4000 {
            assert!(matches!(f.observe(&at(k as f64 * 0.01)), ClockVerdict::Accept(_)));
        }
        let taken = (0..CLOCK_PREAMBLE).position(|_| matches!(f.observe(&at(0.0)), ClockVerdict::Accept(_)));
        assert!(taken.is_some(), "{CLOCK_PREAMBLE} preamble messages do not take the filter back to 0");
        // and it is the filter's own rule that takes it (not a lenient filter): the first is refused
        assert!(taken.unwrap() > 0);
    }
}
