# One agent's truth, target and error (inside FormationState).
uint32 id
bool is_leader
geometry_msgs/Pose2D pose       # true g_k
geometry_msgs/Pose2D target     # g_k*(t)
float64[3] command              # last applied (u_x, u_y, omega)
float64 error                   # |g_k - g_k*|
