# A scenario with stationary leaders (constant s, tau): the setting of the gain law (uk),
# Theorem "th convergence". Use with the paper's formation:
#   launch_scripts/run_example.sh --law gain --scenario config/stationary_scenario.yaml
scenario:
  interpolation: pchip
  # t, s_x, tau_x, s_y, tau_y, s_phi, tau_phi
  table:
    - [0, 1.5, 0, 1.0, 0, 1, 0]
  duration: 30
  # the paper team's physical constraints (as in paper_example.yaml): r (eq:collision_constraint)
  # and r_max (eq:range_constraint)
  constraints:
    safety_radius: 0.25
    sensing_range: 23.0
  initial:
    random: { seed: 3, position_spread: 3.0 }
