# A corridor on the path of the paper example: the paper's formation (nominal width 8 m in y, agents
# at x = -4..4, every agent at a different x) moves along x through a 4 m gap in a wall at x = 0 (where
# the paper example's formation passes at t = 20 s). The planner (planner_node) plans the scenario's
# goal at start-up: the straight transition would sweep targets through the wall, so the obstacle
# optimizer compresses s_y only (s_x stays 1) while the team passes, keeps every target >= r_a
# = obstacle_margin from both wall parts, and spreads back to the goal shape s = (1, 1, 1) after.
formation:
  agents:               # id, nominal pose g~_k = (x, y, phi); angles are numbers or "a*pi/b" strings
    - { id: 1, x: -4, y: -2, phi: "pi/8" }
    - { id: 2, x: 2,  y: 4,  phi: "-pi/4" }
    - { id: 3, x: 0,  y: 1,  phi: "-pi/16" }
    - { id: 4, x: 1,  y: -1, phi: "pi/16" }
    - { id: 5, x: -1, y: 0,  phi: 0 }
    - { id: 6, x: -2, y: -3, phi: "3*pi/16" }
    - { id: 7, x: -3, y: -4, phi: "pi/4" }
    - { id: 8, x: 3,  y: 2,  phi: "-pi/8" }
    - { id: 9, x: 4,  y: 3,  phi: "-3*pi/16" }
  leaders: [1, 2]
  # For each follower, the two agents it senses (edges (i, k): k senses i).
  sensing:
    3: [2, 4]
    4: [3, 5]
    5: [4, 1]
    6: [5, 7]
    7: [6, 1]
    8: [3, 9]
    9: [8, 2]
  # Optional: the DEP decomposition; found automatically when omitted.
  # deps:
  #   - { entries: [2, 1], inner: [3, 4, 5] }
  theta: 0              # scaling direction (rad), or "auto" (Remark design_feasibility)
  gains: { k_l: 3.0, k_f: 2.0 }
  law: tracking         # tracking (Theorem the_dd) or gain (Theorem th convergence)
  control_rate: 100.0   # Hz
scenario:
  interpolation: pchip
  # t, s_x, tau_x, s_y, tau_y, s_phi, tau_phi: hold the nominal shape at tau = (-14, 0) for 3 s
  table:
    - [0, 1, -14, 1, 0, 1, 0]
    - [3, 1, -14, 1, 0, 1, 0]
  duration: 24
  initial:
    random: { seed: 7, position_spread: 0.5 }
  # the wall at x = 0 with a gap y in (-2, 2): two convex parts
  obstacles:
    - { name: wall_south, vertices: [[-0.5, -12], [0.5, -12], [0.5, -2], [-0.5, -2]] }
    - { name: wall_north, vertices: [[-0.5, 2], [0.5, 2], [0.5, 12], [-0.5, 12]] }
  constraints:
    obstacle_margin: 0.3     # r_a (m)
    safety_radius: 0.25      # r (m): targets >= 2r = 0.5 m apart
    sensing_range: 4.5       # r_max (m) on every sensing edge (longest nominal edge: 3.61 m)
    max_speed: 4.0
    max_accel: 3.0
  # planned at start-up, from the end of the table (t = 3 s); duration 0 = shortest meeting the limits
  goal: { s: [1, 1, 1], tau: [14, 0, 0], duration: 0 }
