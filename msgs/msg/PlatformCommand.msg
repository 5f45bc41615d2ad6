# What one agent's robot base receives for one control period, stamped with the time it applies
# from: the command the simulated world integrates for an agent whose platform is not the paper's
# single integrator (docs/DESIGN.md, "Platforms"; README, "Driving real bases").
std_msgs/Header header          # stamp: applies from; frame_id: agent_<k>/base_link
geometry_msgs/Twist twist       # what cmd_vel carries: REP-103 body frame (omni: linear.x, linear.y,
                                # angular.z; diff_drive_payload: linear.x = v, angular.z = the base's yaw rate)
float64 payload_rate            # diff_drive_payload: the payload joint's rate relative to the base
                                # (rad/s; what payload/cmd_vel carries), 0 for the other kinds
uint8 platform                  # PLATFORM_* below: the model the command is for
uint8 PLATFORM_SINGLE_INTEGRATOR=0
uint8 PLATFORM_OMNI=1
uint8 PLATFORM_DIFF_DRIVE_PAYLOAD=2
float64 scale                   # the saturation factor c in (0, 1] the law's command was scaled by (1: within every limit)
