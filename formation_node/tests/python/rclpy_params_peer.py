#!/usr/bin/env python3
"""Real ROS 2 (rclpy, Jazzy, Fast DDS) looking at one of our nodes, as `ros2 param` and
`ros2 topic list -t` would. Used by formation_node/tests/graph_params.rs (rclpy variant).

usage: rclpy_params_peer.py --node /ns/name --param NAME [--timeout S]
  1. publishes rosgraph_msgs/msg/Clock on /clock (so a /clock publisher exists on the graph);
  2. with rclpy's AsyncParameterClient: list, get NAME and use_sim_time, set NAME to 2 * its value
     (a double), get it again, set use_sim_time to an integer (must be refused), describe NAME;
  3. reads the graph: the types of /clock, and who subscribes to it (node, namespace, type).
Prints one JSON object per step on stdout; exit 0 = done, 1 = failure (a line with "error").
Needs the ROS environment (AMENT_PREFIX_PATH, LD_LIBRARY_PATH, RMW_IMPLEMENTATION); run it inside
launch_scripts/netns.sh.
"""

import argparse
import json
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock


def emit(**kw):
    print(json.dumps(kw), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", required=True)
    ap.add_argument("--param", required=True)
    ap.add_argument("--timeout", type=float, default=20.0)
    a = ap.parse_args()
    rclpy.init()
    n = Node("rclpy_params_peer")
    pub = n.create_publisher(Clock, "/clock", 10)

    def done(fut):
        rclpy.spin_until_future_complete(n, fut, timeout_sec=a.timeout)
        if not fut.done():
            raise TimeoutError("no reply within the timeout")
        return fut.result()

    c = AsyncParameterClient(n, a.node)
    if not c.wait_for_services(timeout_sec=a.timeout):
        emit(error=f"parameter services of {a.node} not found")
        return 1
    emit(event="list", names=list(done(c.list_parameters()).result.names))
    vals = done(c.get_parameters([a.param, "use_sim_time"])).values
    emit(event="get", types=[v.type for v in vals], double=vals[0].double_value, use_sim_time=vals[1].bool_value)
    new = 2.0 * vals[0].double_value
    r = done(c.set_parameters([Parameter(a.param, Parameter.Type.DOUBLE, new)])).results
    emit(event="set", value=new, results=[[x.successful, x.reason] for x in r])
    emit(event="get_after_set", double=done(c.get_parameters([a.param])).values[0].double_value)
    r = done(c.set_parameters([Parameter("use_sim_time", Parameter.Type.INTEGER, 3)])).results
    emit(event="set_bad", results=[[x.successful, x.reason] for x in r])
    d = done(c.describe_parameters([a.param])).descriptors
    emit(event="describe", descriptors=[[x.name, x.type] for x in d])

    # the graph, with our /clock publisher on it
    deadline = time.monotonic() + a.timeout
    subs = []
    while time.monotonic() < deadline:
        pub.publish(Clock())
        rclpy.spin_once(n, timeout_sec=0.05)
        subs = [[i.node_namespace, i.node_name, i.topic_type] for i in n.get_subscriptions_info_by_topic("/clock")]
        if subs:
            break
    time.sleep(1.0)  # let late endpoints (a second /clock reader of another type) show up
    rclpy.spin_once(n, timeout_sec=0.05)
    types = [t for (name, t) in n.get_topic_names_and_types() if name == "/clock"]
    subs = [[i.node_namespace, i.node_name, i.topic_type] for i in n.get_subscriptions_info_by_topic("/clock")]
    pubs = [[i.node_namespace, i.node_name, i.topic_type] for i in n.get_publishers_info_by_topic("/clock")]
    emit(event="graph", clock_types=types, clock_subscriptions=subs, clock_publishers=pubs)
    n.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except TimeoutError as e:
        emit(error=str(e))
        sys.exit(1)
