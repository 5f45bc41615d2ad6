#!/usr/bin/env python3
"""Publish one message the way `ros2 topic pub --once TOPIC TYPE VALUES` does, with real rclpy:
a fresh node and publisher, wait until a subscription matched, publish once, keep the node
alive --keep-alive seconds (ros2cli: 0.1 s), exit. Nothing is resent and nothing waits for
an answer: this is the sender whose goals can be lost (README, "Real ROS 2 here").

  pub_once.py /formation/maneuver_goal formation_msgs/msg/ManeuverGoal \\
      "{s: [1.0, 2.0, 1.0], tau: [5.0, 0.0, 0.0], duration: 4.0}" [--keep-alive 0.1]

Prints one JSON line: {"matched_after": s, "published": true, "acked": bool|null}; exit 1 when
no subscription matched within --wait-timeout. Needs tools/ros_env.sh's environment.
`once(node, ...)` does the same on a caller's node (the "fresh node" variant of
tools/goal_loss.py).
"""
import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "monitor"))

import yaml  # noqa: E402
from ros_io import QOS_DEFAULT, RclpyBackend, _ros_class, dict_to_ros  # noqa: E402


def once(node, topic, type_name, values, keep_alive=0.1, wait_timeout=10.0, poll=0.05, wait_acks=None):
    """On ``node``: a new publisher, wait for a match, publish ``values`` once, spin
    ``keep_alive`` s, destroy the publisher. Returns a dict (matched_after, acked)."""
    import rclpy
    from rclpy.duration import Duration
    cls = _ros_class(type_name)
    msg = dict_to_ros(cls, values)
    pub = node.create_publisher(cls, topic, RclpyBackend._qos(QOS_DEFAULT))
    try:
        t0 = time.monotonic()
        while pub.get_subscription_count() == 0:
            if time.monotonic() - t0 > wait_timeout:
                return {"matched_after": None, "published": False, "acked": None}
            time.sleep(poll)  # ros2cli polls; it does not spin while waiting
        matched_after = time.monotonic() - t0
        pub.publish(msg)
        acked = None
        if wait_acks is not None:
            acked = bool(pub.wait_for_all_acked(Duration(seconds=wait_acks)))
        end = time.monotonic() + keep_alive
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=max(0.0, min(0.05, end - time.monotonic())))
        return {"matched_after": round(matched_after, 4), "published": True, "acked": acked}
    finally:
        node.destroy_publisher(pub)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("topic")
    ap.add_argument("type", help="e.g. formation_msgs/msg/ManeuverGoal")
    ap.add_argument("values", help="YAML, as for ros2 topic pub")
    ap.add_argument("--keep-alive", type=float, default=0.1, help="seconds after publishing (ros2cli: 0.1)")
    ap.add_argument("--wait-timeout", type=float, default=10.0)
    ap.add_argument("--wait-acks", type=float, default=None, metavar="S",
                    help="also wait up to S s for every reader's acknowledgement (ros2cli does not)")
    a = ap.parse_args(argv)
    import rclpy
    rclpy.init()
    node = rclpy.create_node(f"pub_once_{os.getpid()}")
    try:
        r = once(node, a.topic, a.type, yaml.safe_load(a.values) or {}, a.keep_alive, a.wait_timeout,
                 wait_acks=a.wait_acks)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    print(json.dumps(r), flush=True)
    return 0 if r["published"] else 1


if __name__ == "__main__":
    sys.exit(main())
