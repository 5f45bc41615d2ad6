# The planner's maneuver parameters s(t), tau(t) of the paper's target formation (eq. equ_nc),
# with their time derivatives, valid at header.stamp. Published latched on /formation/maneuver.
std_msgs/Header header
float64[3] s        # s_x, s_y, s_phi  (scaling along theta, along theta + pi/2, of attitudes)
float64[3] tau      # tau_x, tau_y, tau_phi (translation)
float64[3] s_dot
float64[3] tau_dot
