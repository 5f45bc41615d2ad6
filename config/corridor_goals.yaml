# Scenario for sending goals by hand (or by tests/tests/planner_goals.rs) to the corridor world of
# corridor.yaml, without its start-up goal: the paper's formation holds s = (1, 1, 1) at
# tau = (-14, 0, 0) west of a wall with a 4 m gap; the planner enforces every constraint below.
#   launch_scripts/run_example.sh --formation config/corridor.yaml --scenario config/corridor_goals.yaml --mode realtime
#   monitor/send_goal.py "{s: [1, 1, 1], tau: [14, 0, 0], duration: 0}" --wait-status   # through the gap
scenario:
  interpolation: pchip
  table:
    - [0, 1, -14, 1, 0, 1, 0]
  duration: 60
  initial:
    random: { seed: 7, position_spread: 0.5 }
  obstacles:
    - { name: wall_south, vertices: [[-0.5, -12], [0.5, -12], [0.5, -2], [-0.5, -2]] }
    - { name: wall_north, vertices: [[-0.5, 2], [0.5, 2], [0.5, 12], [-0.5, 12]] }
  constraints:
    obstacle_margin: 0.3
    safety_radius: 0.25
    sensing_range: 4.5
    max_speed: 4.0
    max_accel: 3.0
