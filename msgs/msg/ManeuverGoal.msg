# A maneuver command: move the formation smoothly from the current s, tau to these values.
# Example (one command line):
#   ros2 topic pub --once /formation/maneuver_goal formation_msgs/msg/ManeuverGoal "{s: [1.0, 2.0, 1.0], tau: [5.0, 0.0, 0.0], duration: 4.0}"
# (no comment line here may end in a backslash: rosidl_adapter copies comments into IDL strings.)
float64[3] s        # target s_x, s_y, s_phi
float64[3] tau      # target tau_x, tau_y, tau_phi
float64 duration    # seconds; 0 = as fast as the planner's limits allow
