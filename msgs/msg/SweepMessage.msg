# The message neighbouring agents exchange within one control step to resolve the tracking law's
# algebraic loop (NOTES.md, "Exact resolution"). Published by every agent on /agent_<k>/sweep.
#  - KIND_BETA: the forward term beta_r of inner agent a_r of a DEP, for a_(r+1);
#  - KIND_VELOCITY: the agent's velocity g_dot_k for this step, for whoever senses it.
# value is in the world frame: (x, y, phi) components.
uint8 KIND_BETA=0
uint8 KIND_VELOCITY=1
std_msgs/Header header          # stamp: the sensor stamp of the step
uint32 sender_id
uint64 step
uint8 kind
float64[3] value
uint64 design_fingerprint       # formation_core::params::fingerprint_of the sender's design (0: unknown); receivers reject a mismatch
