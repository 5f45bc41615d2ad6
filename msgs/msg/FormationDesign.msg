# A design for the team to switch to, or the reason the team stops: published latched (reliable,
# transient-local, keep-last 1) by the supervisor (planner_node) on /formation/design (issue 19;
# formation_core::reconfig::Announcement). Every node checks it before it switches at apply_tick:
# a stale epoch, a fingerprint that is not the parameters' own, parameters that do not match their
# own graph or an apply tick already past are rejected with a log line naming what is wrong.
uint8 DECISION_SWITCH=0
uint8 DECISION_STOP=1
std_msgs/Header header          # stamp: when it was decided (the supervisor's clock)
uint8 decision
uint32 epoch                    # 0: the team as launched; each decision the next
uint64 apply_tick               # the control tick from which the new design applies (t = apply_tick / control_rate)
uint64 design_fingerprint       # formation_core::params::design_fingerprint of `params`
uint32[2] leaders
uint32[] lost                   # every agent lost so far
uint32[] lost_edges             # every sensing pair lost so far, flattened: [a0, b0, a1, b1, ...] (neither senses the other)
float64 theta                   # θ of the new design (rad)
bool theta_kept                 # false: θ was re-chosen (see notes)
uint32[] members                # ascending; params[i] belongs to members[i]
string[] params                 # each member's ROS 2 parameter YAML (as `formation params FILE --agent K` writes it)
string[] notes                  # what changed, for a user (θ re-chosen, a leader promoted)
string reason                   # DECISION_STOP: why no admissible design exists
