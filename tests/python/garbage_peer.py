#!/usr/bin/env python3
"""Inject malformed traffic into a running formation, as a buggy or hostile peer would.

For --seconds S (default 4), at 20 Hz:
  - /agent_3/sweep/velocity SweepMessage with NaN values, a wrong sender id, an unknown kind, β's kind;
  - /agent_4/relative      RelativeStates with an element about the wrong agent, and one with NaN pose;
  - /agent_5/cmd_vel_stamped   TwistStamped with NaN, and one stamped far in the future;
  - /formation/maneuver_goal   ManeuverGoal with NaN s, and with a negative duration;
and (every other subscribed topic, the harsher cases):
  - /agent_3/sweep/velocity step = u64::MAX, +inf values, a stamp in the future (2e9 s), the wrong
                           design fingerprint (when SweepMessage has the field);
  - /agent_4/relative      step = u64::MAX, the wrong observer (of the message, of an element),
                           +inf, three elements in one message;
  - /agent_1/gps           NaN pose, the wrong agent id, step = u64::MAX, a future stamp;
  - /agent_5/cmd_vel_stamped   +inf;
  - /formation/maneuver    NaN s, and a sample stamped far in the future (must not freeze g*);
  - /clock                 a time far ahead (2e9 s), a jump back to 0, nanosec >= 1e9 (a second,
                           stray clock source: every use_sim_time node must keep the world's time).
Prints one JSON line with the counts. Domain: $ROS_DOMAIN_ID. Run inside launch_scripts/netns.sh.
"""
import argparse
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "monitor"))  # formation_idl

from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

import dataclasses  # noqa: E402

from formation_idl import AgentPose, Clock, Header, ManeuverGoal, ManeuverState, Pose2D, RelativeState, RelativeStates, SweepMessage, Time, Twist, TwistStamped, Vector3  # noqa: E402
from interop_peer import qos  # noqa: E402

NAN = math.nan
INF = math.inf
U64_MAX = 2**64 - 1
HAS_FINGERPRINT = "design_fingerprint" in {f.name for f in dataclasses.fields(SweepMessage)}


def bundle(h, *states):
    """A /agent_4/relative message (RelativeStates of observer 4) holding `states`."""
    return RelativeStates(header=h, observer_id=4, states=list(states))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=4.0)
    a = ap.parse_args()
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    ctl = qos(transient_local=True, depth=20)
    dflt = qos()
    w = {
        "sweep": DataWriter(dp, Topic(dp, "rt/agent_3/sweep/velocity", SweepMessage, qos=ctl), qos=ctl),
        "rel": DataWriter(dp, Topic(dp, "rt/agent_4/relative", RelativeStates, qos=ctl), qos=ctl),
        "cmd": DataWriter(dp, Topic(dp, "rt/agent_5/cmd_vel_stamped", TwistStamped, qos=ctl), qos=ctl),
        "goal": DataWriter(dp, Topic(dp, "rt/formation/maneuver_goal", ManeuverGoal, qos=dflt), qos=dflt),
        "gps": DataWriter(dp, Topic(dp, "rt/agent_1/gps", AgentPose, qos=ctl), qos=ctl),
        "clock": DataWriter(dp, Topic(dp, "rt/clock", Clock, qos=dflt), qos=dflt),
        "maneuver": DataWriter(dp, Topic(dp, "rt/formation/maneuver", ManeuverState, qos=qos(transient_local=True, depth=1)), qos=qos(transient_local=True, depth=1)),
    }
    sent = {k: 0 for k in w}
    sent["fingerprint_field"] = HAS_FINGERPRINT
    end = time.monotonic() + a.seconds
    k = 0
    while time.monotonic() < end:
        k += 1
        h = Header(stamp=Time(sec=0, nanosec=0), frame_id="world")
        w["sweep"].write(SweepMessage(header=h, sender_id=3, step=k, kind=0, value=[NAN, 0.0, 1.0]))
        w["sweep"].write(SweepMessage(header=h, sender_id=3, step=k, kind=1, value=[NAN, 0.0, 1.0]))
        w["sweep"].write(SweepMessage(header=h, sender_id=9, step=k, kind=1, value=[1.0, 2.0, 3.0]))
        w["sweep"].write(SweepMessage(header=h, sender_id=3, step=k, kind=7, value=[1.0, 2.0, 3.0]))
        sent["sweep"] += 4
        w["rel"].write(bundle(h, RelativeState(header=h, observer_id=4, target_id=9, step=k, pose=Pose2D(x=1.0, y=1.0, theta=0.0), twist=Twist())))
        w["rel"].write(bundle(h, RelativeState(header=h, observer_id=4, target_id=3, step=k, pose=Pose2D(x=NAN, y=1.0, theta=0.0), twist=Twist())))
        sent["rel"] += 2
        w["cmd"].write(TwistStamped(header=h, twist=Twist(linear=Vector3(x=NAN, y=0.0, z=0.0), angular=Vector3())))
        w["cmd"].write(TwistStamped(header=Header(stamp=Time(sec=2_000_000_000, nanosec=0), frame_id="world"), twist=Twist(linear=Vector3(x=9.0, y=9.0, z=0.0), angular=Vector3())))
        sent["cmd"] += 2
        w["goal"].write(ManeuverGoal(s=[NAN, 1.0, 1.0], tau=[0.0, 0.0, 0.0], duration=1.0))
        w["goal"].write(ManeuverGoal(s=[1.0, 1.0, 1.0], tau=[0.0, 0.0, 0.0], duration=-1.0))
        sent["goal"] += 2
        # the harsher cases
        fut = Header(stamp=Time(sec=2_000_000_000, nanosec=0), frame_id="world")
        w["sweep"].write(SweepMessage(header=h, sender_id=3, step=U64_MAX, kind=1, value=[1.0, 2.0, 3.0]))
        w["sweep"].write(SweepMessage(header=h, sender_id=3, step=k, kind=1, value=[INF, 0.0, 0.0]))
        w["sweep"].write(SweepMessage(header=fut, sender_id=3, step=k, kind=1, value=[0.0, 0.0, 0.0]))
        sent["sweep"] += 3
        if HAS_FINGERPRINT:
            w["sweep"].write(SweepMessage(header=h, sender_id=3, step=k, kind=1, value=[0.0, 0.0, 0.0], design_fingerprint=0xDEADBEEF))
            sent["sweep"] += 1
        w["rel"].write(bundle(h, RelativeState(header=h, observer_id=4, target_id=3, step=U64_MAX, pose=Pose2D(x=1.0, y=1.0, theta=0.0), twist=Twist())))
        w["rel"].write(bundle(h, RelativeState(header=h, observer_id=6, target_id=3, step=k, pose=Pose2D(x=1.0, y=1.0, theta=0.0), twist=Twist())))
        w["rel"].write(bundle(h, RelativeState(header=h, observer_id=4, target_id=3, step=k, pose=Pose2D(x=INF, y=1.0, theta=0.0), twist=Twist())))
        w["rel"].write(RelativeStates(header=h, observer_id=6, states=[RelativeState(header=h, observer_id=4, target_id=3, step=k, pose=Pose2D(x=1.0, y=1.0, theta=0.0), twist=Twist())]))
        w["rel"].write(RelativeStates(header=h, observer_id=4, states=[RelativeState(header=h, observer_id=4, target_id=3, step=k, pose=Pose2D(x=1.0, y=1.0, theta=0.0), twist=Twist())] * 3))
        sent["rel"] += 5
        w["gps"].write(AgentPose(header=h, agent_id=1, step=k, pose=Pose2D(x=NAN, y=0.0, theta=0.0)))
        w["gps"].write(AgentPose(header=h, agent_id=7, step=k, pose=Pose2D(x=0.0, y=0.0, theta=0.0)))
        w["gps"].write(AgentPose(header=h, agent_id=1, step=U64_MAX, pose=Pose2D(x=0.0, y=0.0, theta=0.0)))
        w["gps"].write(AgentPose(header=fut, agent_id=1, step=k, pose=Pose2D(x=0.0, y=0.0, theta=0.0)))
        sent["gps"] = sent.get("gps", 0) + 4
        w["cmd"].write(TwistStamped(header=h, twist=Twist(linear=Vector3(x=INF, y=0.0, z=0.0), angular=Vector3())))
        sent["cmd"] += 1
        w["maneuver"].write(ManeuverState(header=h, s=[NAN, 1.0, 1.0]))
        w["maneuver"].write(ManeuverState(header=fut, s=[9.0, 9.0, 9.0], tau=[100.0, 0.0, 0.0]))
        sent["maneuver"] = sent.get("maneuver", 0) + 2
        w["clock"].write(Clock(clock=Time(sec=2_000_000_000, nanosec=0)))
        w["clock"].write(Clock(clock=Time(sec=0, nanosec=0)))
        w["clock"].write(Clock(clock=Time(sec=1, nanosec=2_000_000_000)))
        sent["clock"] += 3
        time.sleep(0.05)
    print(json.dumps({"sent": sent}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
