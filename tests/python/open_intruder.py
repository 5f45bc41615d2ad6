#!/usr/bin/env python3
"""An unauthenticated participant of another DDS (Cyclone DDS Python, no security) on a secured
formation's domain (tests/tests/security.rs, issue 20).

For --seconds S it counts the samples it receives on /formation/state, /agent_3/relative and
/clock (best-effort readers: they match any writer), publishes a collapsing ManeuverGoal
(s = 0.5, 0.5, 1) on /formation/maneuver_goal every 0.5 s, and — the control that it is on the
formation's network and working — counts the participants and the formation's publications it
discovers (discovery is not protected by the formation's governance: docs/DESIGN.md, "Security").
Prints one line, as formation_node's `intruder` does:
`intruder: state=N relative=N clock=N goals=N sweeps=0 participants=N formation_publications=N`.
Domain: $ROS_DOMAIN_ID. Run inside launch_scripts/netns.sh.
"""
import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "monitor"))  # formation_idl

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsParticipant, BuiltinTopicDcpsPublication  # noqa: E402
from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

from formation_idl import Clock, FormationState, ManeuverGoal, RelativeStates  # noqa: E402
from interop_peer import qos  # noqa: E402

# what the formation publishes (the ones a listener wants)
FORMATION_TOPICS = ("rt/formation/state", "rt/clock", "rt/agent_3/relative", "rt/formation/maneuver")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=15.0)
    a = ap.parse_args()
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    be = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(10))
    readers = {
        "state": DataReader(dp, Topic(dp, "rt/formation/state", FormationState, qos=be), qos=be),
        "relative": DataReader(dp, Topic(dp, "rt/agent_3/relative", RelativeStates, qos=be), qos=be),
        "clock": DataReader(dp, Topic(dp, "rt/clock", Clock, qos=be), qos=be),
    }
    q = qos()
    goals = DataWriter(dp, Topic(dp, "rt/formation/maneuver_goal", ManeuverGoal, qos=q), qos=q)
    parts = BuiltinDataReader(dp, BuiltinTopicDcpsParticipant)
    pubs = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    counts = {k: 0 for k in readers}
    participants, publications = set(), set()
    sent, next_goal = 0, time.monotonic()
    deadline = time.monotonic() + a.seconds
    while time.monotonic() < deadline:
        for k, r in readers.items():
            counts[k] += len(r.take(N=64))
        for p in parts.take(N=64):
            participants.add(p.key.bytes.hex())
        for p in pubs.take(N=256):
            if getattr(p, "topic_name", "") in FORMATION_TOPICS:
                publications.add(p.key.bytes.hex())
        if time.monotonic() >= next_goal:
            goals.write(ManeuverGoal(s=[0.5, 0.5, 1.0], tau=[0.0, 0.0, 0.0], duration=1.0))
            sent += 1
            next_goal += 0.5
        time.sleep(0.02)
    # its own participant is one of those discovered
    print(f"intruder: state={counts['state']} relative={counts['relative']} clock={counts['clock']} goals={sent} "
          f"sweeps=0 participants={len(participants - {dp.guid.bytes.hex()})} formation_publications={len(publications)}",
          flush=True)


if __name__ == "__main__":
    main()
