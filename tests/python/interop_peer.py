#!/usr/bin/env python3
"""Cyclone DDS (Python) interop peer for the Rust nodes (issue #3).

Behaves like the ROS 2 tools would over rmw_cyclonedds, and reports on stdout, one JSON object
per line (the Rust test formation_node/tests/interop.rs reads them). Exit status 0 = success,
1 = timeout / mismatch (a JSON line with "error" says why), 2 = usage.

Modes:
  pub-goal   --s 1 2 1 --tau 5 0 0 --duration 4
             like `ros2 topic pub --once /formation/maneuver_goal formation_msgs/msg/ManeuverGoal
             "{s: [1.0, 2.0, 1.0], tau: [5.0, 0.0, 0.0], duration: 4.0}"`: reliable, volatile,
             keep-last 10; waits for a matching subscription, publishes once, waits for the ack.
  read-state read the first formation_msgs/msg/ManeuverState on /formation/maneuver
             (latched QoS: reliable, transient-local, keep-last 1) and print it.
  discovery  --node /ns/name: read ros_discovery_info (rmw_dds_common ParticipantEntitiesInfo)
             until that node is listed.
  rosout     --contains TEXT: read /rosout (rcl_interfaces/msg/Log) until a message contains TEXT.

Domain: $ROS_DOMAIN_ID (default 0). Run it inside launch_scripts/netns.sh.
"""

import argparse
import dataclasses
import json
import os
import sys
import time
from dataclasses import dataclass, field

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "monitor"))  # formation_idl

from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
import cyclonedds.idl.types as types  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

from formation_idl import ManeuverGoal, ManeuverState, Time, to_dict  # noqa: E402

T0 = time.monotonic()


def emit(**kw):
    kw.setdefault("t", round(time.monotonic() - T0, 4))
    print(json.dumps(kw), flush=True)


# ------------------------------------------------------------------ ROS-internal types

@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    # Jazzy: uint8[16] data  (Humble: 24)
    data: types.array[types.uint8, 16] = field(default_factory=lambda: [0] * 16)


@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: types.bounded_str[256] = ""
    node_name: types.bounded_str[256] = ""
    reader_gid_seq: types.sequence[Gid] = field(default_factory=list)
    writer_gid_seq: types.sequence[Gid] = field(default_factory=list)


@dataclass
class ParticipantEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    gid: Gid = field(default_factory=Gid)
    node_entities_info_seq: types.sequence[NodeEntitiesInfo] = field(default_factory=list)


@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time = field(default_factory=Time)
    level: types.uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: types.uint32 = 0


# ------------------------------------------------------------------ QoS (as ROS 2 / rmw_cyclonedds)

def qos(transient_local=False, depth=10):
    return Qos(
        Policy.Reliability.Reliable(duration(seconds=1)),
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth),
    )


def take_until(reader, cls, pred, timeout):
    """Take samples until pred(sample) is true; returns the sample or None on timeout."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for s in reader.take(N=32):
            if isinstance(s, cls) and pred(s):
                return s
        time.sleep(0.01)
    return None


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["pub-goal", "read-state", "discovery", "rosout"])
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--s", type=float, nargs=3, default=[1.0, 2.0, 1.0])
    ap.add_argument("--tau", type=float, nargs=3, default=[5.0, 0.0, 0.0])
    ap.add_argument("--duration", type=float, default=4.0)
    ap.add_argument("--node", default="")
    ap.add_argument("--contains", default="")
    a = ap.parse_args()

    try:
        domain = int(os.environ.get("ROS_DOMAIN_ID", "0") or "0")
    except ValueError:
        emit(error=f"bad ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID')!r}")
        return 2
    dp = DomainParticipant(domain)
    emit(event="started", mode=a.mode, domain=domain)

    if a.mode == "pub-goal":
        q = qos()
        tp = Topic(dp, "rt/formation/maneuver_goal", ManeuverGoal, qos=q)
        w = DataWriter(dp, tp, qos=q)
        deadline = time.monotonic() + a.timeout
        while w.get_publication_matched_status().current_count == 0:
            if time.monotonic() > deadline:
                emit(error=f"no subscription on /formation/maneuver_goal matched within {a.timeout} s")
                return 1
            time.sleep(0.01)
        emit(event="matched")
        msg = ManeuverGoal(s=list(a.s), tau=list(a.tau), duration=a.duration)
        w.write(msg)
        acked = w.wait_for_acks(duration(seconds=a.timeout))
        emit(event="published", acked=bool(acked), msg=to_dict(msg))
        return 0

    if a.mode == "read-state":
        q = qos(transient_local=True, depth=1)
        tp = Topic(dp, "rt/formation/maneuver", ManeuverState, qos=q)
        r = DataReader(dp, tp, qos=q)
        s = take_until(r, ManeuverState, lambda s: True, a.timeout)
        if s is None:
            emit(error=f"no ManeuverState on /formation/maneuver within {a.timeout} s")
            return 1
        emit(event="received", msg=to_dict(s))
        return 0

    if a.mode == "discovery":
        q = qos(transient_local=True, depth=1)
        tp = Topic(dp, "ros_discovery_info", ParticipantEntitiesInfo, qos=q)
        r = DataReader(dp, tp, qos=q)
        seen = set()

        def has_node(s):
            for n in s.node_entities_info_seq:
                ns = n.node_namespace.rstrip("/")
                fqn = f"{ns}/{n.node_name}"
                if fqn not in seen:
                    seen.add(fqn)
                    emit(event="node", fqn=fqn, readers=len(n.reader_gid_seq), writers=len(n.writer_gid_seq))
                if fqn == a.node:
                    return True
            return False

        s = take_until(r, ParticipantEntitiesInfo, has_node, a.timeout)
        if s is None:
            emit(error=f"node {a.node} not in ros_discovery_info within {a.timeout} s", seen=sorted(seen))
            return 1
        emit(event="found", fqn=a.node, gid=bytes(s.gid.data).hex())
        return 0

    if a.mode == "rosout":
        q = qos(transient_local=True, depth=10)
        tp = Topic(dp, "rt/rosout", Log, qos=q)
        r = DataReader(dp, tp, qos=q)
        s = take_until(r, Log, lambda s: a.contains in s.msg, a.timeout)
        if s is None:
            emit(error=f"no /rosout message containing {a.contains!r} within {a.timeout} s")
            return 1
        emit(event="log", name=s.name, level=s.level, msg=s.msg, file=s.file, line=s.line)
        return 0
    return 2


if __name__ == "__main__":
    sys.exit(main())
