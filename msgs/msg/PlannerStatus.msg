# The planner's answer to a ManeuverGoal or Mission. Published latched on /formation/planner_status.
uint8 STATUS_IDLE=0
uint8 STATUS_ACCEPTED=1
uint8 STATUS_EXECUTING=2
uint8 STATUS_DONE=3
uint8 STATUS_REJECTED=4
std_msgs/Header header
uint8 status
string reason                   # human-readable: why rejected, what is executing
float64[3] s_goal               # the goal being executed; for REJECTED: the rejected request's s
float64[3] tau_goal             # likewise tau
float64 t_end                   # planned end time of the current maneuver (s, sim time); REJECTED: time of rejection
