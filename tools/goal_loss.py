#!/usr/bin/env python3
"""Measure how many `ros2 topic pub --once`-style ManeuverGoals from real rclpy (Fast DDS) the
planner receives and answers on /formation/planner_status.

Starts the paper example (run_example.sh --host-network --mode realtime --no-build) in this
private network namespace, waits for its 11 nodes, then sends COUNT distinct goals one after the
other and counts, for each, whether a PlannerStatus answering it (s_goal/tau_goal equal to the
goal's s/tau) arrived within --answer-wait s after the sender finished.

  launch_scripts/netns.sh bash -c '. tools/ros_env.sh && python tools/goal_loss.py --count 100 --sender process'

--sender process     a fresh Python process per goal (tests/python/pub_once.py: new node and
                     publisher, wait for the match, publish once, keep alive --keep-alive s, exit)
--sender node        a fresh rclpy node + publisher per goal, in this process (same DDS participant)
--sender send_goal   a fresh monitor/send_goal.py --backend rclpy --wait-status process per goal
                     (the mitigation: it republishes until the planner answered)

Prints one JSON object: sent, answered, lost (+ indices), the loss rate, answer latency. Needs the
Rust binaries built (cargo build) and tools/setup_ros.sh done.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, os.path.join(ROOT, "tests", "python"))

import ros2_system as rs  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--count", type=int, default=100)
    ap.add_argument("--sender", choices=["process", "node", "send_goal"], default="process")
    ap.add_argument("--keep-alive", type=float, default=1.0, help="pub_once keep-alive (ros2cli: 0.1; default 1)")
    ap.add_argument("--answer-wait", type=float, default=2.0, help="s to wait for the answer after the sender ended")
    ap.add_argument("--system", choices=["example", "planner"], default="example",
                    help="example: the whole paper example (11 processes); planner: planner_node alone, on wall "
                         "time (the minimal reproduction of docs/upstream/)")
    ap.add_argument("--out", default=None, help="run_example output folder (default: a temporary one)")
    ap.add_argument("--send-goal-args", default="", metavar="ARGS",
                    help='extra send_goal.py arguments, e.g. "--settle 0 --resend 0.5"')
    ap.add_argument("--verbose", action="store_true", help="one line per goal on stderr")
    a = ap.parse_args(argv)
    if not rs.in_netns():
        sys.exit("goal_loss: run me inside launch_scripts/netns.sh (see --help)")

    import rclpy
    f = rs.Formation()
    out = a.out or tempfile.mkdtemp(prefix="goal_loss_")
    system = rs.System(out) if a.system == "example" else rs.PlannerOnly(out)
    if not system.wait_started(n_logs=11 if a.system == "example" else 1):
        system.stop()
        sys.exit(f"goal_loss: the system did not start\n{system.tail()}")
    rclpy.init()
    node = rclpy.create_node("goal_loss_watch")
    watch = rs.StatusWatch(node)
    results = []
    try:
        want = ["/planner_node"] + (["/world_node"] + [f.node_fqn(k) for k in f.ids] if a.system == "example" else [])
        missing = rs.wait_for_nodes(node, want, 90)
        if missing:
            sys.exit(f"goal_loss: nodes not on the graph after 90 s: {missing}\n{rs.graph_report(node)}\n"
                     f"{system.tail()}")
        rs.spin_for(node, 2.0)  # the latched status, and the system settling
        py = sys.executable
        for i in range(a.count):
            g = rs.goal(i)
            since = len(watch.all)
            t0 = time.monotonic()
            if a.sender == "node":
                import pub_once
                sender = rclpy.create_node(f"pub_once_{i}")
                try:
                    r = pub_once.once(sender, rs.GOAL_TOPIC, rs.GOAL_TYPE, g, keep_alive=a.keep_alive)
                finally:
                    sender.destroy_node()
                ok = r["published"]
            else:
                if a.sender == "process":
                    cmd = [py, os.path.join(ROOT, "tests", "python", "pub_once.py"), rs.GOAL_TOPIC, rs.GOAL_TYPE,
                           json.dumps(g), "--keep-alive", str(a.keep_alive)]
                else:
                    cmd = [py, os.path.join(ROOT, "monitor", "send_goal.py"), json.dumps(g), "--backend", "rclpy",
                           "--wait-status", "--json", "--timeout", "20", *a.send_goal_args.split()]
                p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                while p.poll() is None:  # keep the watcher spinning while the sender runs
                    rclpy.spin_once(node, timeout_sec=0.05)
                so, se = p.communicate()
                ok = p.returncode == 0
                r = {"rc": p.returncode, "stdout": so.strip().splitlines()[-3:], "stderr": se.strip()[-300:],
                     "resends": so.count('"event": "resent"')}
            t_sent = time.monotonic()
            rs.spin_for(node, a.answer_wait, until=lambda: watch.answers(g["s"], g["tau"], since))
            ans = watch.answers(g["s"], g["tau"], since)
            t_ans = time.monotonic()
            rec = {"i": i, "sent": ok, "answered": bool(ans), "sender_s": round(t_sent - t0, 3),
                   "wait_s": round(t_ans - t_sent, 3) if ans else None,
                   "status": ans[0]["status"] if ans else None}
            if a.sender == "send_goal":
                rec["resends"] = r["resends"]
            if not ok:
                rec["sender"] = r
            results.append(rec)
            if a.verbose:
                print(json.dumps(rec), file=sys.stderr, flush=True)
            if not system.alive():
                sys.exit(f"goal_loss: the system stopped\n{system.tail()}")
    finally:
        system.stop()
        node.destroy_node()
        rclpy.shutdown()
    # every goal the tool meant to send counts: a sender that failed or timed out and whose goal
    # was not answered is lost, not left out of both counts
    sent = [r for r in results if r["sent"]]
    answered = [r for r in results if r["answered"]]
    lost = [r["i"] for r in results if not r["answered"]]
    sender_failed = [r["i"] for r in results if not r["sent"]]
    per_goal = [r["sender_s"] + r["wait_s"] for r in answered]
    summary = {
        "system": a.system, "sender": a.sender, "send_goal_args": a.send_goal_args or None, "keep_alive": a.keep_alive if a.sender != "send_goal" else None,
        "count": a.count, "attempted": len(results), "sent": len(sent), "sender_failed": len(sender_failed),
        "sender_failed_indices": sender_failed, "answered": len(answered), "lost": len(lost), "lost_indices": lost,
        "loss_rate": round(len(lost) / len(results), 4) if results else None,
        "rejected": sum(1 for r in answered if r["status"] == 4),
        "resends": sum(r.get("resends", 0) for r in results) if a.sender == "send_goal" else None,
        "goals_resent": sum(1 for r in results if r.get("resends")) if a.sender == "send_goal" else None,
        "seconds_per_goal_p50": round(statistics.median(per_goal), 3) if per_goal else None,
        "seconds_per_goal_max": round(max(per_goal), 3) if per_goal else None,
        "out": out,
    }
    print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
