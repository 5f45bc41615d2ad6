# Everything one observer agent senses at one sensor tick: the relative states of the neighbours
# it senses (two for a follower), in one message, so that a follower receives one measurement
# message a tick instead of one per neighbour (a DDS event each: issue 7).
# Published by the simulated world on /agent_<observer>/relative.
std_msgs/Header header          # stamp: time of the measurements
uint32 observer_id
RelativeState[] states          # one per neighbour measured this tick (a lost measurement is absent)
