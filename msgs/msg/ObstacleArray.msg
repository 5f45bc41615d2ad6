# The static obstacles the planner keeps every target away from; replaces the previous set.
# Published (latched or not) on /formation/obstacles.
std_msgs/Header header
Obstacle[] obstacles
float64 margin    # r_a (m) of eq:obstacle_constraint; 0 = keep the planner's
