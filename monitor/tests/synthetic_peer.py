#!/usr/bin/env python3
"""Cyclone DDS stand-ins for world_node and planner_node, for the monitor tests.

  synthetic_peer.py world   --duration S   publishes synthetic FormationState (20 Hz), and latched
                                           ManeuverState and PlannerStatus (values: SCENE below)
  synthetic_peer.py planner --duration S   a fake planner: subscribes /formation/maneuver_goal and
                                           /formation/mission, prints every sample received as a JSON
                                           line, and answers each with a latched PlannerStatus
                                           (ACCEPTED then EXECUTING; REJECTED when duration < 0 or a
                                           mission's first waypoint has t != 0)

Prints {"event": "ready"} once its entities exist. Run inside launch_scripts/netns.sh.
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "monitor"))

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

from formation_idl import (AgentState, FormationState, Header, ManeuverGoal, ManeuverState,  # noqa: E402
                           Mission, PlannerStatus, Pose2D, Time, to_dict)

# The synthetic scene the monitor test checks for (3 agents).
SCENE = {
    "agents": [
        # id, is_leader, pose, target, command, error
        (1, True, (1.0, 2.0, 0.5), (1.5, 2.0, 0.5), (0.1, 0.0, 0.0), 0.5),
        (2, True, (-1.0, 0.25, -0.75), (-1.0, 0.0, -0.75), (0.0, -0.2, 0.0), 0.25),
        (3, False, (3.0, -4.0, 3.0), (3.0, -4.0, 1.0), (0.0, 0.0, 0.3), 2.0),
    ],
    "s": (1.0, 2.0, 0.5),
    "tau": (5.0, -3.0, 0.25),
    "s_dot": (0.1, 0.2, 0.3),
    "tau_dot": (-0.1, -0.2, -0.3),
    "max_error": 2.0,
    "missed_commands": 7,
    "status": PlannerStatus.STATUS_EXECUTING,
    "reason": "executing: synthetic test plan (ünïcode ok)",
    "s_goal": (4.0, 2.0, 1.0),
    "tau_goal": (50.0, -5.0, -0.785),
    "t_end": 45.0,
}


def qos(transient_local=False, depth=10):
    policies = [
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
    ]
    if transient_local and depth > 1:
        # What Cyclone keeps for late joiners (its default: the last sample only).
        policies.append(Policy.DurabilityService(cleanup_delay=0, history=Policy.History.KeepLast(depth),
                                                 max_samples=-1, max_instances=-1, max_samples_per_instance=-1))
    return Qos(*policies)


def emit(**kw):
    print(json.dumps(kw), flush=True)


def world(dp, a):
    ql, qd = qos(True, 1), qos()
    # The maneuver writer keeps 50 samples, so that a late reader is sent a replay of older ones
    # before the current one (what the RustDDS planner does); the monitor must show the newest.
    qh = qos(True, 50)
    w_state = DataWriter(dp, Topic(dp, "rt/formation/state", FormationState, qos=qd), qos=qd)
    w_man = DataWriter(dp, Topic(dp, "rt/formation/maneuver", ManeuverState, qos=ql), qos=qh)
    w_stat = DataWriter(dp, Topic(dp, "rt/formation/planner_status", PlannerStatus, qos=ql), qos=ql)
    sc = SCENE
    t0 = 10.0
    for k in range(49):
        w_man.write(ManeuverState(header=Header(stamp=Time.from_sec(t0 - 0.5 + 0.01 * k)), s=[9.0, 9.0, 9.0]))
    w_man.write(ManeuverState(header=Header(stamp=Time.from_sec(t0), frame_id="world"), s=list(sc["s"]),
                              tau=list(sc["tau"]), s_dot=list(sc["s_dot"]), tau_dot=list(sc["tau_dot"])))
    w_stat.write(PlannerStatus(header=Header(stamp=Time.from_sec(t0)), status=sc["status"], reason=sc["reason"],
                               s_goal=list(sc["s_goal"]), tau_goal=list(sc["tau_goal"]), t_end=sc["t_end"]))
    emit(event="ready")
    end = time.monotonic() + a.duration
    step = 1000
    while time.monotonic() < end:
        agents = [AgentState(id=i, is_leader=ld, pose=Pose2D(*p), target=Pose2D(*g), command=list(c), error=e)
                  for i, ld, p, g, c, e in sc["agents"]]
        w_state.write(FormationState(header=Header(stamp=Time.from_sec(step * 0.01), frame_id="world"), step=step,
                                     s=list(sc["s"]), tau=list(sc["tau"]), agents=agents,
                                     max_error=sc["max_error"], missed_commands=sc["missed_commands"]))
        step += 1
        time.sleep(0.05)
    return 0


def planner(dp, a):
    qd, ql = qos(), qos(True, 1)
    r_goal = DataReader(dp, Topic(dp, "rt/formation/maneuver_goal", ManeuverGoal, qos=qd), qos=qd)
    r_mis = DataReader(dp, Topic(dp, "rt/formation/mission", Mission, qos=qd), qos=qd)
    # Stale latched statuses, as a real planner has: send_goal must not take them for the reply.
    # The writer keeps 5, so a late reader gets a replay of old ones (as from the RustDDS planner).
    w_stat = DataWriter(dp, Topic(dp, "rt/formation/planner_status", PlannerStatus, qos=ql), qos=qos(True, 5))
    w_stat.write(PlannerStatus(header=Header(stamp=Time.from_sec(0.0)), status=PlannerStatus.STATUS_EXECUTING,
                               reason="executing: scenario table (old)"))
    w_stat.write(PlannerStatus(header=Header(stamp=Time.from_sec(0.5)), status=PlannerStatus.STATUS_REJECTED,
                               reason="goal rejected: an old one"))
    w_stat.write(PlannerStatus(header=Header(stamp=Time.from_sec(1.0)), status=PlannerStatus.STATUS_EXECUTING,
                               reason="executing: scenario table (before the goal)"))
    emit(event="ready")
    end = time.monotonic() + a.duration
    now = 2.0

    def answer(ok, reason, s, tau, t_end):
        nonlocal now
        codes = [PlannerStatus.STATUS_ACCEPTED, PlannerStatus.STATUS_EXECUTING] if ok else [PlannerStatus.STATUS_REJECTED]
        for code in codes:
            now += 0.01
            w_stat.write(PlannerStatus(header=Header(stamp=Time.from_sec(now)), status=code, reason=reason,
                                       s_goal=list(s), tau_goal=list(tau), t_end=t_end))

    drop = a.drop_first
    while time.monotonic() < end:
        for g in r_goal.take(N=16):
            if isinstance(g, ManeuverGoal):
                if drop:  # as a goal lost in transport: no answer
                    drop = False
                    emit(event="dropped", msg=to_dict(g))
                    continue
                emit(event="goal", msg=to_dict(g))
                if g.duration < 0:
                    answer(False, f"goal rejected: duration = {g.duration} s is negative", [1, 1, 1], [0, 0, 0], 0.0)
                else:
                    answer(True, f"accepted: transition over {g.duration} s", g.s, g.tau, now + g.duration)
        for m in r_mis.take(N=16):
            if isinstance(m, Mission):
                emit(event="mission", msg=to_dict(m))
                wps = m.waypoints
                if not wps or wps[0].t != 0:
                    answer(False, "mission rejected: waypoints[0].t must be 0", [1, 1, 1], [0, 0, 0], 0.0)
                else:
                    answer(True, f"accepted: mission of {len(wps)} waypoints", wps[-1].s, wps[-1].tau, now + wps[-1].t)
        time.sleep(0.01)
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("role", choices=["world", "planner"])
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--drop-first", action="store_true", help="planner: ignore the first goal (no answer)")
    a = ap.parse_args()
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0") or "0"))
    return world(dp, a) if a.role == "world" else planner(dp, a)


if __name__ == "__main__":
    sys.exit(main())
