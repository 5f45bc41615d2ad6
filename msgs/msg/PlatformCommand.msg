# What one agent's robot base receives for one control period, stamped with the time it applies
# from: the command the simulated world integrates for an agent whose platform is not the paper's
# single integrator (docs/DESIGN.md, "Platforms"; README, "Driving real bases").

# stamp: the time the command applies from; frame_id: agent_<k>/base_link
std_msgs/Header header
# What cmd_vel carries, REP-103 body frame: omni linear.x, linear.y, angular.z;
# diff_drive_payload linear.x = v (forward speed), angular.z = the base's yaw rate
geometry_msgs/Twist twist
# diff_drive_payload: the payload joint's rate relative to the base (rad/s; what payload/cmd_vel
# carries); 0 for the other kinds
float64 payload_rate
# The model the command is for (PLATFORM_* below)
uint8 platform
uint8 PLATFORM_SINGLE_INTEGRATOR=0
uint8 PLATFORM_OMNI=1
uint8 PLATFORM_DIFF_DRIVE_PAYLOAD=2
# The saturation factor c in (0, 1] the law's command was scaled by (1: within every limit)
float64 scale
