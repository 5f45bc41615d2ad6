# Ground truth of the simulated world, for monitors: every agent's state, target and error.
std_msgs/Header header
uint64 step
float64[3] s
float64[3] tau
AgentState[] agents
float64 max_error
uint64 missed_commands          # commands that were late or missing so far
