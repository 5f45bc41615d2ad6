#!/usr/bin/env python3
"""Smoke test peer for planner_node in sim time (Cyclone DDS, Python), as ROS 2 tools would talk.

Run inside a private network namespace, with a planner started as
  planner_node --ros-args -p formation_file:=config/paper_example.yaml -p use_scenario:=false \
      -p use_sim_time:=true -p publish_rate:=100.0 [-p max_speed:=...]
It waits for the planner's latched initial sample, publishes /clock ticks k/100 s (k = 0..N),
waiting after each tick k for the sample stamped t_(k+lookahead) (argv[2], default 1: the planner publishes one tick ahead); at t = 1 s it sends a bad goal
(NaN), a bad mission (non-increasing times) and a good goal; it prints one JSON line per event
and a final summary; exit 0 if every tick got exactly one sample stamped with its time and the
goal was reached.
"""

import json
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "monitor"))

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

from formation_idl import Clock, ManeuverGoal, ManeuverState, ManeuverWaypoint, Mission, PlannerStatus, Time  # noqa: E402


def emit(**kw):
    print(json.dumps(kw), flush=True)


def qos(transient_local=False, depth=10):
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
    )


def main():
    n_ticks = int(sys.argv[1]) if len(sys.argv) > 1 else 400
    lookahead = int(sys.argv[2]) if len(sys.argv) > 2 else 1  # the planner's lookahead_ticks
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0") or "0"))
    latched = qos(True, 1)
    # Reader depth larger than the writer's keep-last 1 so no sample is overwritten before take.
    rd_q = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.TransientLocal, Policy.History.KeepLast(200))
    man = DataReader(dp, Topic(dp, "rt/formation/maneuver", ManeuverState, qos=latched), qos=rd_q)
    sts = DataReader(dp, Topic(dp, "rt/formation/planner_status", PlannerStatus, qos=latched), qos=rd_q)
    clock_w = DataWriter(dp, Topic(dp, "rt/clock", Clock, qos=qos()), qos=qos())
    goal_w = DataWriter(dp, Topic(dp, "rt/formation/maneuver_goal", ManeuverGoal, qos=qos()), qos=qos())
    mis_w = DataWriter(dp, Topic(dp, "rt/formation/mission", Mission, qos=qos()), qos=qos())

    statuses = []

    def read_status():
        for s in sts.take(N=64):
            if isinstance(s, PlannerStatus):
                statuses.append(s)
                emit(event="status", status=s.status, reason=s.reason, t_end=s.t_end,
                     stamp=s.header.stamp.sec + s.header.stamp.nanosec * 1e-9)

    deadline = time.monotonic() + 20
    first = None
    while first is None and time.monotonic() < deadline:
        for s in man.take(N=8):
            if isinstance(s, ManeuverState):
                first = s
        time.sleep(0.01)
    if first is None:
        emit(error="no initial /formation/maneuver sample")
        return 1
    emit(event="initial", stamp=[first.header.stamp.sec, first.header.stamp.nanosec], s=list(first.s), tau=list(first.tau))
    for w in (clock_w, goal_w, mis_w):
        while w.get_publication_matched_status().current_count == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
    bad_stamp, missing, extra, samples = 0, 0, 0, {}
    lat = []
    for k in range(n_ticks + 1):
        ns = k * 10_000_000
        t_clock = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        # the planner publishes, at tick t_k, the sample for t_(k + lookahead)
        ens = (k + lookahead) * 10_000_000
        t = Time(sec=ens // 1_000_000_000, nanosec=ens % 1_000_000_000)
        t0 = time.monotonic()
        clock_w.write(Clock(clock=t_clock))
        if k == 100:
            goal_w.write(ManeuverGoal(s=[1.0, 1.0, float("nan")], tau=[0.0, 0.0, 0.0], duration=1.0))
            mis_w.write(Mission(interpolation="pchip", waypoints=[
                ManeuverWaypoint(t=0.0, s=[1.0, 1.0, 1.0], tau=[0.0, 0.0, 0.0]),
                ManeuverWaypoint(t=0.0, s=[1.0, 1.0, 1.0], tau=[1.0, 0.0, 0.0])]))
            goal_w.write(ManeuverGoal(s=[2.0, 1.5, 1.0], tau=[5.0, -1.0, 0.2], duration=2.0))
        got = None
        wait_until = time.monotonic() + 2.0
        while got is None and time.monotonic() < wait_until:
            for s in man.take(N=16):
                if not isinstance(s, ManeuverState):
                    continue
                st = (s.header.stamp.sec, s.header.stamp.nanosec)
                if st == (t.sec, t.nanosec) and got is None:
                    got = s
                elif st == (t.sec, t.nanosec):
                    extra += 1
                elif st == (0, 0) and k == 0:
                    pass
                else:
                    bad_stamp += 1
                    emit(event="unexpected stamp", stamp=list(st), tick=k)
            if got is None:
                time.sleep(0.0005)
        lat.append(time.monotonic() - t0)
        if got is None:
            missing += 1
            emit(event="missing sample", tick=k)
        else:
            samples[k] = got
        read_status()
    time.sleep(0.3)
    read_status()
    last = samples.get(n_ticks)  # the sample for t = (n_ticks + lookahead) / 100
    ok_goal = last is not None and list(last.s) == [2.0, 1.5, 1.0] and list(last.tau) == [5.0, -1.0, 0.2] \
        and all(v == 0.0 for v in list(last.s_dot) + list(last.tau_dot))
    # continuity at the goal instant: the sample at t = 1.00 (before/at the goal) and 1.01
    mid = samples.get(200)
    codes = [s.status for s in statuses]
    summary = dict(event="summary", ticks=n_ticks + 1, missing=missing, bad_stamp=bad_stamp, extra=extra,
                   goal_reached=ok_goal, statuses=codes,
                   s_at_2s=list(mid.s) if mid else None, tau_dot_at_2s=list(mid.tau_dot) if mid else None,
                   latency_ms_p50=sorted(lat)[len(lat) // 2] * 1e3, latency_ms_max=max(lat) * 1e3)
    emit(**summary)
    rejected = [s for s in statuses if s.status == 4]
    ok = missing == 0 and bad_stamp == 0 and extra == 0 and ok_goal and len(rejected) == 2 and 3 in codes
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
