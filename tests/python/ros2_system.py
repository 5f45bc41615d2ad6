"""Helpers for the real-ROS-2 tests and measurements: start the paper example with
`launch_scripts/run_example.sh --host-network --mode realtime` in the caller's private network
namespace (the caller runs under launch_scripts/netns.sh, so rclpy and the Rust nodes share it),
wait for its nodes on the rclpy graph, and watch /formation/planner_status.

Needs tools/ros_env.sh's environment (rclpy, formation_msgs built by colcon) and the Rust binaries
already built (run_example.sh --no-build).
"""
import math
import os
import signal
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "monitor"))

import yaml  # noqa: E402
from kept_output import KeptOutput, scratch_dir  # noqa: E402,F401
from ros_io import QOS_LATCHED_READER, RclpyBackend, _ros_to_dict, parse_real  # noqa: E402

FORMATION = os.path.join(ROOT, "config", "paper_example.yaml")
STATUS_TOPIC = "/formation/planner_status"
GOAL_TOPIC, GOAL_TYPE = "/formation/maneuver_goal", "formation_msgs/msg/ManeuverGoal"
MISSION_TOPIC, MISSION_TYPE = "/formation/mission", "formation_msgs/msg/Mission"


def in_netns():
    return os.environ.get("FORMATION_NETNS") == "1"


class Formation:
    """Leaders, followers and who senses whom, read from the formation file (not from the nodes)."""

    def __init__(self, path=FORMATION):
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)["formation"]
        self.ids = [a["id"] for a in doc["agents"]]
        self.leaders = list(doc["leaders"])
        self.followers = [i for i in self.ids if i not in self.leaders]
        self.sensing = {int(k): list(v) for k, v in doc["sensing"].items()}

    def node_fqn(self, k):
        return f"/agent_{k}/" + ("leader_node" if k in self.leaders else "agent_node")


class System:
    """run_example.sh as a child process (ended by its PID in stop(); its own trap ends its nodes)."""

    def __init__(self, out_dir, duration=100000, extra=()):
        if not in_netns():
            raise RuntimeError("start me inside launch_scripts/netns.sh (the nodes join the host network)")
        self.out = out_dir
        os.makedirs(out_dir, exist_ok=True)
        self.log = open(os.path.join(out_dir, "run_example.out"), "w")
        script = os.path.join(ROOT, "launch_scripts", "run_example.sh")
        # the debug binaries that tools/test.sh builds (run_example.sh versions that default to
        # release binaries in realtime mode take --debug)
        with open(script, encoding="utf-8") as f:
            debug = ["--debug"] if "--debug)" in f.read() else []
        self.p = subprocess.Popen(
            ["bash", script, "--host-network", "--mode", "realtime", *debug,
             "--no-build", "--quiet", "--duration", str(duration), "--out", out_dir, *extra],
            stdout=self.log, stderr=subprocess.STDOUT, cwd=ROOT)

    def alive(self):
        return self.p.poll() is None

    def wait_started(self, n_logs=11, timeout=60.0, settle=2.0):
        """Wait until run_example.sh started every process (one non-empty log each) and ``settle``
        s more. Create the rclpy participant only then: an rclpy node already running while the 11
        nodes start up missed some nodes for good (all their endpoints shown as
        _CREATED_BY_BARE_DDS_APP_: a ros_discovery_info update from those participants never
        reached the rclpy graph), in about half of the runs under heavy load here."""
        logs = os.path.join(self.out, "logs")
        end = time.monotonic() + timeout
        while time.monotonic() < end and self.alive():
            try:
                ready = [f for f in os.listdir(logs) if os.path.getsize(os.path.join(logs, f)) > 0]
            except OSError:
                ready = []
            if len(ready) >= n_logs:
                time.sleep(settle)
                return True
            time.sleep(0.2)
        return False

    def stop(self):
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)
            try:
                self.p.wait(15)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        self.log.close()

    def tail(self, name="run_example.out", n=30):
        path = os.path.join(self.out, name) if name == "run_example.out" else os.path.join(self.out, "logs", name)
        try:
            with open(path, encoding="utf-8", errors="replace") as f:
                return "".join(f.readlines()[-n:])
        except OSError as e:
            return f"({path}: {e})"


class PlannerOnly(System):
    """planner_node alone (wall time, the formation file's scenario), from target/debug."""

    def __init__(self, out_dir, profile="debug"):
        if not in_netns():
            raise RuntimeError("start me inside launch_scripts/netns.sh")
        self.out = out_dir
        os.makedirs(os.path.join(out_dir, "logs"), exist_ok=True)
        self.log = open(os.path.join(out_dir, "logs", "planner.log"), "w")
        binary = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), profile, "planner_node")
        self.p = subprocess.Popen([binary, "--ros-args", "-r", "__node:=planner_node", "-p",
                                   f"formation_file:={FORMATION}"], stdout=self.log, stderr=subprocess.STDOUT, cwd=ROOT)

    def tail(self, name="planner.log", n=30):
        return System.tail(self, "planner.log", n)


def spin_for(node, seconds, until=None):
    import rclpy
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if until is not None and until():
            return True
    return until() if until is not None else True


def wait_for_nodes(node, fqns, timeout=60.0):
    """Spin until every node of ``fqns`` is on the graph; returns the ones still missing."""
    def missing():
        have = {(ns.rstrip("/") + "/" + n) for n, ns in node.get_node_names_and_namespaces()}
        return sorted(set(fqns) - have)
    spin_for(node, timeout, until=lambda: not missing())
    return missing()


def graph_report(node):
    """What the graph shows, for a failure message: the nodes, and the endpoints per owner
    (endpoints whose participant announced no node show as _NODE_NAME_UNKNOWN_)."""
    nodes = sorted((ns.rstrip("/") + "/" + n) for n, ns in node.get_node_names_and_namespaces())
    owners = {}
    for t, _ in node.get_topic_names_and_types():
        for e in node.get_publishers_info_by_topic(t) + node.get_subscriptions_info_by_topic(t):
            key = e.node_namespace.rstrip("/") + "/" + e.node_name
            owners.setdefault(key, set()).add(t)
    return (f"nodes on the graph: {nodes}\nendpoints per owner: " +
            ", ".join(f"{k}: {len(v)}" for k, v in sorted(owners.items())) +
            "\nunowned endpoints' topics: " + str(sorted(owners.get("_NODE_NAMESPACE_UNKNOWN_/_NODE_NAME_UNKNOWN_", []))))


class StatusWatch:
    """Every PlannerStatus received (as dicts), from a transient-local reader (depth 10)."""

    def __init__(self, node):
        from formation_msgs.msg import PlannerStatus
        self.all = []
        node.create_subscription(PlannerStatus, STATUS_TOPIC, lambda m: self.all.append(_ros_to_dict(m)),
                                 RclpyBackend._qos(QOS_LATCHED_READER))

    def answers(self, s, tau, since=0):
        """The statuses from index ``since`` on whose s_goal/tau_goal are (s, tau): the planner's
        answers to that goal (ACCEPTED/EXECUTING/DONE, or REJECTED with the request's s, tau)."""
        return [m for m in self.all[since:] if same(m["s_goal"], s) and same(m["tau_goal"], tau)]


def same(a, b, tol=1e-9):
    return len(a) == len(b) and all(math.isclose(x, y, rel_tol=tol, abs_tol=tol) for x, y in zip(a, b))


def goal(i, duration=1.0):
    """The i-th distinct goal of a run (distinct, so every answer can be told apart; well inside the
    planner's limits)."""
    return {"s": [1.0 + 0.001 * (i + 1), 1.0, 1.0], "tau": [0.01 * (i + 1), 0.0, 0.0], "duration": duration}


def readme_topics(readme=os.path.join(ROOT, "README.md")):
    """The README's topic table: [(topic pattern, type, qos text)]."""
    rows, in_table = [], False
    with open(readme, encoding="utf-8") as f:
        lines = f.readlines()
    for line in lines:
        if line.startswith("| topic | type | QoS |"):
            in_table = True
            continue
        if in_table:
            if not line.startswith("|"):
                break
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if set(cells[0]) <= {"-", " "}:
                continue
            rows.append((cells[0].strip("`"), cells[1].strip("`"), cells[2]))
    return rows


def qos_of(text):
    """(reliable, transient_local) of a README QoS cell: control / latched / default / rosout / cmd_vel, or
    'reliable, volatile, 10'."""
    t = text.lower()
    named = {"control": (True, True), "latched": (True, True), "default": (True, False), "rosout": (True, True),
             "cmd_vel": (True, False)}
    if t in named:
        return named[t]
    parts = [p.strip() for p in t.split(",")]
    return ("reliable" in parts, "transient-local" in parts or "transient_local" in parts)


def expand(pattern, f: Formation):
    """Concrete topic names of a README pattern (`/agent_<k>/relative`) for this formation."""
    if "/relative" in pattern or "/sweep/beta" in pattern:
        return [pattern.replace("<k>", str(k)) for k in f.followers]
    if "<i>" in pattern:
        return [pattern.replace("<k>", str(k)).replace("<i>", str(i)) for k in f.followers for i in f.sensing[k]]
    if "/gps" in pattern:
        return [pattern.replace("<k>", str(k)) for k in f.leaders]
    if "<k>" in pattern:
        return [pattern.replace("<k>", str(k)) for k in f.ids]
    return [pattern]


__all__ = ["Formation", "System", "StatusWatch", "wait_for_nodes", "spin_for", "goal", "same", "readme_topics",
           "qos_of", "expand", "parse_real", "in_netns"]
