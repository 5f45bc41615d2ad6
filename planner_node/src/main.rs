//! `planner_node`: the maneuver planner as a ROS 2 process (node `/planner_node`).
//!
//! Publishes `/formation/maneuver` (ManeuverState, latched) at `publish_rate` and
//! `/formation/planner_status` (PlannerStatus, latched); subscribes `/formation/maneuver_goal`
//! (ManeuverGoal), `/formation/mission` (Mission), reliable volatile keep-last 10, and
//! `/formation/obstacles` (ObstacleArray, latched: replaces the obstacles).
//!
//! The same requests as the action `/formation/execute_maneuver` (formation_msgs/action/Maneuver;
//! planner_node::action): accepted or rejected with the planner's reason, feedback at 20 Hz
//! (progress, s, τ, the max error of `/formation/state`, which it subscribes to), a new goal
//! preempts the running one, cancel holds smoothly.
//!
//! Requests are planned on a worker thread (planner_node::worker), never on the publishing
//! loop: the new plan starts `plan_lookahead` s after the request, from the old plan's state
//! there, and is swapped in when ready. Every goal and mission gets exactly one answer on
//! planner_status; a resend of the goal being executed is answered without re-planning. A
//! scenario's `goal:` is planned at start-up (before the first sample), to start when the table
//! ends.
//!
//! Timing: with `use_sim_time:=true` the node publishes on `/clock` ticks: whenever the clock
//! reaches the next publish instant t_k (a multiple of 1/publish_rate), one sample stamped
//! t_{k+lookahead_ticks} (one tick ahead by default, so that a leader can compute its command for
//! t_{k+1} during period k; receivers pick samples by stamp); one more sample, stamped 0, at
//! start-up (the world waits for it before its first tick). Otherwise it publishes on a wall-clock timer, stamped with the wall time.
//!
//! Parameters (`-p name:=value` or a params file):
//!
//! | name | default | meaning |
//! |---|---|---|
//! | `formation_file` | (required) | formation YAML (nominal configuration; its `scenario:` if any) |
//! | `scenario_file` | "" | a scenario YAML replacing the formation file's scenario |
//! | `use_scenario` | true | false: ignore any scenario, start holding `initial_s/initial_tau` |
//! | `start_time` | 0.0 | clock time (s) of the table's t = 0; sim time: absolute, wall time: after node start |
//! | `initial_s`, `initial_tau` | [1,1,1], [0,0,0] | held when there is no scenario |
//! | `publish_rate` | 100.0 | Hz |
//! | `max_speed`, `max_accel` | 0.0 | limits of eq:vel_constraint / eq:acc_constraint (0 = the scenario's `constraints:`, else none) |
//! | `safety_radius`, `sensing_range`, `obstacle_margin` | 0.0 | r, r_max, r_a of eq:collision_constraint / eq:range_constraint / eq:obstacle_constraint (0 = the scenario's; r and r_max else the documented defaults of planner_node::constraints, with a warning; r_a else none) |
//! | `plan_lookahead` | 0.1 | s from a request to the junction where its plan starts |
//! | `lookahead_ticks` | 1 | sim time: at tick t_k the samples up to t_{k+lookahead_ticks} not yet published (t_{k+1} ..= t_{k+lookahead_ticks} at the first tick, then one a tick; 0 = t_k) |
//! | `default_duration` | 5.0 | s, for goals with duration 0 when no limit is set |
//! | `theta` | from the file | θ (rad); needed only to override, `theta: auto` is resolved by the design |
//! | `frame_id` | "world" | header frame id |
//!
//! The node is `planner_node::shell::run` (the ROS shell) around the pure planner, dispatcher,
//! action tracker and publish schedule (planner_node::schedule); its parameters are one typed
//! struct, `planner_node::settings::PlannerParams` (an unknown or mistyped name is an error).

fn main() -> std::process::ExitCode {
    let r = formation_node::agent_shell::node_main("planner_node", |shell| async move {
        planner_node::shell::run(shell).await.map_err(anyhow::Error::from)
    });
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("planner_node: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
