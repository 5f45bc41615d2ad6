# An agent's absolute pose in the world frame (a leader's GPS), for sensor tick `step`.
std_msgs/Header header
uint32 agent_id
uint64 step
geometry_msgs/Pose2D pose
