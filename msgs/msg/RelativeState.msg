# What observer agent senses of one neighbour (target): the target's pose and velocity relative
# to the observer, g_target - g_observer, in the world-aligned frame (the paper's common frame).
# One element of a RelativeStates message, which the simulated world publishes on
# /agent_<observer>/relative.
std_msgs/Header header          # stamp: time of the measurement
uint32 observer_id
uint32 target_id
uint64 step                     # sensor tick index (lockstep and sweep matching)
geometry_msgs/Pose2D pose       # x, y: p_target - p_observer; theta: phi_target - phi_observer wrapped to (-pi, pi]
geometry_msgs/Twist twist       # linear.x, linear.y, angular.z: relative velocity (last commanded)
