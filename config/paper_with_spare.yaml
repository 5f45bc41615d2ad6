# The paper's example with a spare (issue 19, joining): agent 10 is not in the team as launched; it
# waits at `start` and joins when its process announces itself (`formation simulate --reconfigure`
# with `joins:`, `formation redesign --join 10`). Otherwise config/paper_example.yaml.
# The paper's simulation example (Section "A Simulation Example"), with the sensing graph of
# ../shared/paper/NOTES.md: DEP 1: 2 -> 3 <-> 4 <-> 5 <- 1; DEP 2: 5 -> 6 <-> 7 <- 1; DEP 3: 3 -> 8 <-> 9 <- 2.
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
  spares:               # nominal pose of a spare; it waits at start [x, y, phi] (default: the nominal pose)
    - { id: 10, x: 2, y: -2.5, phi: "pi/8", start: [-12, -6, 0] }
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
  interpolation: natural_cubic   # natural_cubic (the paper) or pchip (shape-preserving)
  # t, s_x, tau_x, s_y, tau_y, s_phi, tau_phi  (the paper's Table "Key maneuver parameters")
  table:
    - [0,  5,   -47, 2.5, 4,  1,  0]
    - [5,  0,   -30, 2.5, 0,  0,  0]
    - [10, 0,   -15, 2.5, 0,  0,  0]
    - [15, 0,   -10, 2.5, 0,  -1, 0]
    - [20, 0,   0,   4.5, 0,  -1, 0]
    - [25, 0,   5,   4.5, 0,  0,  "pi/4"]
    - [30, 0,   15,  4.5, 10, 0,  "pi/4"]
    - [35, 4.5, 35,  4.5, 10, 1,  "-pi/4"]
    - [45, 2,   50,  2,   -5, 1,  "-pi/4"]
  duration: 45
  # The team's physical constraints, which the planner checks on every goal and mission (Section
  # "Discussions for Practical Scenarios"): r of eq:collision_constraint (targets >= 2r apart) is
  # the platforms' footprint radius (0.25 m, the platform default); r_max of eq:range_constraint
  # (every sensing edge <= r_max) covers this table's longest edge, 18.38 m, x 1.25
  # (formation_core::shapes::physical_constraints). Add `platform: diff_drive_payload` (one line,
  # top level) to run the same example on differential-drive bases with steerable payloads.
  constraints:
    safety_radius: 0.25    # r (m)
    sensing_range: 23.0    # r_max (m)
  initial:
    random: { seed: 7, position_spread: 5.0 }   # uniform around g*(0): +-spread m, yaw uniform in [-pi, pi)
