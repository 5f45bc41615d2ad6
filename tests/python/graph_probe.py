#!/usr/bin/env python3
"""Read the ROS 2 graph from outside every process, as `ros2 node info` would over rmw_cyclonedds.

Joins the DDS domain with Cyclone DDS, reads
  - ros_discovery_info (rmw_dds_common/ParticipantEntitiesInfo): which reader/writer GIDs belong
    to which ROS node, as each participant announces them;
  - the built-in DCPSSubscription / DCPSPublication topics: which topic each reader/writer GUID is on
    (DDS discovery data, not the node's own word about its topics);
and prints one JSON object: {"nodes": {"/ns/name": {"subscriptions": [...], "publications": [...]}}}
with ROS topic names (the `rt/` prefix removed). Unmatched GIDs are listed under "unresolved".

usage: graph_probe.py [--seconds S] [--expect-nodes N]
  collects for S seconds (default 5), or until N nodes are known and every GID of theirs is resolved.
Domain: $ROS_DOMAIN_ID (default 0). Run it inside launch_scripts/netns.sh.
"""

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

from interop_peer import ParticipantEntitiesInfo, qos  # noqa: E402


def ros_name(topic):
    for prefix in ("rt/", "rq/", "rr/"):
        if topic.startswith(prefix):
            return "/" + topic[len(prefix):]
    return topic


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--expect-nodes", type=int, default=0)
    a = ap.parse_args()

    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    # ros_discovery_info is keyless: every participant writes to the same instance, so the reader
    # needs depth for all of them (their transient-local samples arrive together at match)
    q = qos(transient_local=True, depth=256)
    info_reader = DataReader(dp, Topic(dp, "ros_discovery_info", ParticipantEntitiesInfo, qos=q), qos=q)
    subs_reader = BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)
    pubs_reader = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)

    nodes = {}      # fqn -> (reader gids, writer gids) from the newest announcement
    endpoints = {}  # guid hex -> (kind, topic)
    deadline = time.monotonic() + a.seconds
    while True:
        for s in info_reader.take(N=64):
            if not isinstance(s, ParticipantEntitiesInfo):
                continue
            for n in s.node_entities_info_seq:
                fqn = n.node_namespace.rstrip("/") + "/" + n.node_name
                nodes[fqn] = ([bytes(g.data).hex() for g in n.reader_gid_seq], [bytes(g.data).hex() for g in n.writer_gid_seq])
        for reader, kind in ((subs_reader, "sub"), (pubs_reader, "pub")):
            for e in reader.read(N=256):
                try:
                    endpoints[e.key.bytes.hex()] = (kind, e.topic_name)
                except AttributeError:
                    pass
        resolved = all(g in endpoints for r, w in nodes.values() for g in r + w)
        if a.expect_nodes and len(nodes) >= a.expect_nodes and resolved:
            break
        if time.monotonic() > deadline:
            break
        time.sleep(0.05)

    out = {"nodes": {}, "unresolved": []}
    for fqn, (readers, writers) in sorted(nodes.items()):
        subs, pubs = [], []
        for g in readers:
            if g in endpoints:
                subs.append(ros_name(endpoints[g][1]))
            else:
                out["unresolved"].append({"node": fqn, "gid": g, "kind": "reader"})
        for g in writers:
            if g in endpoints:
                pubs.append(ros_name(endpoints[g][1]))
            else:
                out["unresolved"].append({"node": fqn, "gid": g, "kind": "writer"})
        out["nodes"][fqn] = {"subscriptions": sorted(set(subs)), "publications": sorted(set(pubs))}
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
