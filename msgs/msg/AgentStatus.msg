# An agent's heartbeat and health on /agent_<k>/status (issue 19): the supervisor's evidence that
# an agent is alive, and which of its inputs went stale. Published by every agent node at a fixed
# wall-clock rate (reliable, volatile, keep-last 1).
uint8 STATE_RUNNING=0
uint8 STATE_SAFE_STOP=1         # the watchdog commands zero: inputs stale
uint8 STATE_JOINING=2           # a spare (join:=true) asking to join: no design yet, commanding nothing
std_msgs/Header header          # stamp: the node's clock
uint32 agent_id
uint32 epoch                    # the design epoch the node runs (0: as launched)
uint64 design_fingerprint
uint8 state
uint32[] stale_inputs           # agents whose messages the node waits for in vain (ascending)
float64[] nominal_pose          # STATE_JOINING: the nominal pose (x, y, phi) the spare was started with,
                                # 3 values, checked against the formation file's; empty: none given (the
                                # file's is taken), and in every other state
uint64 late_commands            # commands computed for a tick whose time had passed on the node's clock
                                # when they went out, since the node started (pipelined and predictive
                                # timing; 0 when reactive, or with no sim clock): the supervisor's
                                # evidence of an overload (issue 21), where there is no world to count
