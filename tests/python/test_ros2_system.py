"""The formation against real ROS 2 Jazzy: rclpy on Fast DDS (PyPI wheels, tools/setup_ros.sh) and
formation_msgs built by colcon from msgs/, meeting the Rust nodes of
`run_example.sh --host-network --mode realtime` in one private network namespace.

    launch_scripts/netns.sh bash -c '. tools/ros_env.sh && python -m unittest tests/python/test_ros2_system.py -v'

What is expected comes from elsewhere than the nodes: the topic table of README.md (types, QoS),
config/paper_example.yaml (leaders, who senses whom), the params files run_example.sh writes.
The colcon build itself: test_ros2_build.py (outside the namespace).
"""
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import ros2_system as rs  # noqa: E402

ROOT = rs.ROOT
PY = sys.executable
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
# Not in the README table: the standard per-node topic of ROS 2 parameters.
ROS_STANDARD_TOPICS = {"/parameter_events"}

try:
    import rclpy  # noqa: F401
    import formation_msgs.msg  # noqa: F401
    HAVE_ROS = True
except ImportError:
    HAVE_ROS = False

if os.environ.get("FORMATION_REQUIRE_INTEROP") == "1" and not (HAVE_ROS and rs.in_netns()):
    raise SystemExit("test_ros2_system: FORMATION_REQUIRE_INTEROP=1 but rclpy/formation_msgs do not import or this "
                     "is not inside launch_scripts/netns.sh (run tools/setup_ros.sh, . tools/ros_env.sh)")
needs_ros = unittest.skipUnless(HAVE_ROS and rs.in_netns(),
                                "needs rclpy + formation_msgs (. tools/ros_env.sh) inside launch_scripts/netns.sh")


@needs_ros
class RealSystem(rs.KeptOutput, unittest.TestCase):
    """One run of the paper example (11 processes, realtime) for every test of the class."""

    @classmethod
    def setUpClass(cls):
        import rclpy
        cls.tmp = rs.scratch_dir(cls, "ros2_system_")
        cls.formation = rs.Formation()
        cls.system = rs.System(cls.tmp)
        if not cls.system.wait_started():
            cls.system.stop()
            raise AssertionError(f"run_example.sh did not start its processes:\n{cls.system.tail()}")
        rclpy.init()
        cls.node = rclpy.create_node("ros2_system_test")
        cls.status = rs.StatusWatch(cls.node)
        want = ["/world_node", "/planner_node"] + [cls.formation.node_fqn(k) for k in cls.formation.ids]
        missing = rs.wait_for_nodes(cls.node, want, 90)
        if missing:
            out = cls.system.tail() + "\n" + rs.graph_report(cls.node)
            cls.tearDownClass()
            raise AssertionError(f"nodes not on the rclpy graph after 90 s: {missing}\n{out}")
        # every node's endpoints discovered (not just the node): wait until the graph stops growing
        last, stable_since = None, time.monotonic()
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            rs.spin_for(cls.node, 0.3)
            n = sum(len(cls.node.get_publishers_info_by_topic(t)) + len(cls.node.get_subscriptions_info_by_topic(t))
                    for t, _ in cls.node.get_topic_names_and_types())
            if n != last:
                last, stable_since = n, time.monotonic()
            elif time.monotonic() - stable_since > 1.5:
                break

    @classmethod
    def tearDownClass(cls):
        import rclpy
        cls.system.stop()
        cls.node.destroy_node()
        rclpy.shutdown()

    # ------------------------------------------------------------------ graph: types, QoS, owners

    def readme_rows(self):
        rows = rs.readme_topics()
        self.assertGreaterEqual(len(rows), 12, "README topic table not found / too short")
        return [(t, ty, qos) for pat, ty, qos in rows for t in rs.expand(pat, self.formation)]

    def test_every_readme_topic_has_its_declared_type_qos_and_only_node_endpoints(self):
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
        graph = dict(self.node.get_topic_names_and_types())
        for topic, ty, qos_text in self.readme_rows():
            with self.subTest(topic=topic):
                self.assertIn(topic, graph, f"{topic} is not on the graph")
                self.assertEqual(graph[topic], [ty], f"{topic}: types on the graph")
                reliable, transient = rs.qos_of(qos_text)
                pubs = [p for p in self.node.get_publishers_info_by_topic(topic) if p.node_name != self.node.get_name()]
                subs = [s for s in self.node.get_subscriptions_info_by_topic(topic)
                        if s.node_name != self.node.get_name()]
                self.assertTrue(pubs or subs, f"{topic}: no endpoint")
                for e in pubs + subs:
                    self.assertNotEqual(e.node_name, UNKNOWN_NODE,
                                        f"{topic}: an endpoint ({e.topic_type}) belongs to no node")
                    self.assertEqual(e.topic_type, ty)
                for p in pubs:
                    where = f"{topic} publisher of {p.node_namespace}/{p.node_name}"
                    self.assertEqual(p.qos_profile.reliability,
                                     ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT, where)
                    self.assertEqual(p.qos_profile.durability,
                                     DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE, where)
                for s in subs:  # a reader must match the declared writer: no stronger request
                    where = f"{topic} subscription of {s.node_namespace}/{s.node_name}"
                    if not reliable:
                        self.assertEqual(s.qos_profile.reliability, ReliabilityPolicy.BEST_EFFORT, where)
                    if not transient:
                        self.assertEqual(s.qos_profile.durability, DurabilityPolicy.VOLATILE, where)

    def test_clock_and_every_topic_have_exactly_one_type(self):
        graph = dict(self.node.get_topic_names_and_types())
        self.assertEqual(graph.get("/clock"), ["rosgraph_msgs/msg/Clock"])
        several = {t: tys for t, tys in graph.items() if len(tys) != 1}
        self.assertEqual(several, {}, "topics with more than one type")
        clock_owners = {(e.node_namespace, e.node_name) for e in self.node.get_subscriptions_info_by_topic("/clock")}
        self.assertNotIn(UNKNOWN_NODE, {n for _, n in clock_owners}, "a /clock reader that belongs to no node")

    def test_every_topic_on_the_graph_is_in_the_readme_table(self):
        documented = {t for t, _, _ in self.readme_rows()} | ROS_STANDARD_TOPICS
        graph = {t for t, _ in self.node.get_topic_names_and_types()}
        self.assertEqual(sorted(graph - documented), [], "topics on the graph that README.md does not list")

    def test_rclpy_echoes_every_published_topic_with_the_declared_type_and_qos(self):
        import importlib
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        got, subs = {}, []
        for topic, ty, qos_text in self.readme_rows():
            if "/_action/" in topic:
                continue  # the action's own topics carry samples only while a goal runs: test_ros2_action.py
            if not [p for p in self.node.get_publishers_info_by_topic(topic) if p.node_name != self.node.get_name()]:
                continue  # user inputs (maneuver_goal, mission): nothing publishes them here
            pkg, _, name = ty.partition("/msg/")
            cls = getattr(importlib.import_module(f"{pkg}.msg"), name)
            reliable, transient = rs.qos_of(qos_text)
            q = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                           reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)
            got[topic] = 0
            subs.append(self.node.create_subscription(
                cls, topic, lambda m, t=topic: got.__setitem__(t, got[t] + 1), q))
        try:
            self.assertGreaterEqual(len(got), 40)
            rs.spin_for(self.node, 15, until=lambda: all(got.values()))
            self.assertEqual(sorted(t for t, n in got.items() if n == 0), [], "topics rclpy received nothing on")
        finally:
            for s in subs:
                self.node.destroy_subscription(s)

    # ------------------------------------------------------------------ isolation audit

    def test_isolation_each_follower_subscribes_only_to_its_two_neighbours(self):
        f = self.formation
        for k in f.followers:
            with self.subTest(agent=k):
                subs = dict(self.node.get_subscriber_names_and_types_by_node("agent_node", f"/agent_{k}"))
                # its measurements and only sweep topics of its two neighbours, at least one of each
                allowed = {"/clock", f"/agent_{k}/relative"}
                for i in f.sensing[k]:
                    allowed |= {f"/agent_{i}/sweep/beta", f"/agent_{i}/sweep/velocity"}
                self.assertLessEqual(set(subs), allowed)
                self.assertIn(f"/agent_{k}/relative", subs)
                for i in f.sensing[k]:
                    self.assertTrue(any(t.startswith(f"/agent_{i}/sweep/") for t in subs), f"no sweep topic of agent {i}: {subs}")
                for t in subs:
                    if t != "/clock":
                        self.assertEqual(len(subs[t]), 1)

    def test_isolation_each_leader_subscribes_to_its_gps_and_the_maneuver(self):
        for k in self.formation.leaders:
            with self.subTest(agent=k):
                subs = dict(self.node.get_subscriber_names_and_types_by_node("leader_node", f"/agent_{k}"))
                self.assertEqual(subs, {"/clock": ["rosgraph_msgs/msg/Clock"],
                                        f"/agent_{k}/gps": ["formation_msgs/msg/AgentPose"],
                                        "/formation/maneuver": ["formation_msgs/msg/ManeuverState"]})

    # ------------------------------------------------------------------ parameters (ros2 param get/set)

    def test_ros2_param_get_and_set_through_the_rclpy_parameter_client(self):
        import rclpy
        from rclpy.parameter import Parameter, parameter_value_to_python
        from rclpy.parameter_client import AsyncParameterClient
        import yaml
        k = self.formation.followers[0]
        with open(os.path.join(self.tmp, "params", f"agent_{k}.yaml"), encoding="utf-8") as fh:
            want = yaml.safe_load(fh)["/**"]["ros__parameters"]
        client = AsyncParameterClient(self.node, f"/agent_{k}/agent_node")
        self.assertTrue(client.wait_for_services(timeout_sec=20), "parameter services of the agent not found")

        def call(fut):
            rclpy.spin_until_future_complete(self.node, fut, timeout_sec=10)
            self.assertTrue(fut.done(), "parameter service did not answer within 10 s")
            return fut.result()

        names = ["agent_id", "neighbors", "k_f", "use_sim_time"]
        listed = call(client.list_parameters()).result.names
        for n in names:
            self.assertIn(n, listed)
        got = [parameter_value_to_python(v) for v in call(client.get_parameters(names)).values]
        self.assertEqual(got[0], want["agent_id"])
        self.assertEqual(list(got[1]), want["neighbors"])
        self.assertTrue(math.isclose(got[2], want["k_f"]))
        self.assertIs(got[3], True)
        # ros2 param set: an undeclared parameter (the node allows them), then read it back
        res = call(client.set_parameters([Parameter("audit_note", value="set by rclpy")])).results
        self.assertTrue(res[0].successful, res[0].reason)
        back = [parameter_value_to_python(v) for v in call(client.get_parameters(["audit_note"])).values]
        self.assertEqual(back, ["set by rclpy"])

    # ------------------------------------------------------------------ goals and missions

    def _wait_answer(self, s, tau, since, timeout=5.0):
        rs.spin_for(self.node, timeout, until=lambda: self.status.answers(s, tau, since))
        return self.status.answers(s, tau, since)

    def test_goals_from_fresh_send_goal_processes_are_all_answered(self):
        """20 consecutive goals, each from a fresh `send_goal.py --backend rclpy` process (the
        mitigation: resend until answered): every one answered, none lost."""
        n, resends, unanswered = 20, 0, []
        for i in range(n):
            g = rs.goal(1000 + i)
            since = len(self.status.all)
            p = subprocess.Popen([PY, os.path.join(ROOT, "monitor", "send_goal.py"), json.dumps(g), "--backend",
                                  "rclpy", "--json", "--timeout", "15"], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True)
            while p.poll() is None:
                rs.spin_for(self.node, 0.05)
            out, err = p.communicate()
            events = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
            resends += sum(1 for e in events if e["event"] == "resent")
            self.assertEqual(p.returncode, 0, f"goal {i}: send_goal.py failed: {out[-800:]} {err[-800:]}")
            st = [e for e in events if e["event"] == "status"]
            self.assertTrue(st and rs.same(st[0]["status"]["s_goal"], g["s"]), f"goal {i}: {events}")
            if not self._wait_answer(g["s"], g["tau"], since):
                unanswered.append(i)
        print(f"\n  {n} goals from fresh send_goal.py processes: {n - len(unanswered)} answered, "
              f"{resends} resends", file=sys.stderr)
        self.assertEqual(unanswered, [])

    def test_goal_and_mission_sent_like_ros2_topic_pub_once_are_executed(self):
        """A ManeuverGoal and a Mission, each from a fresh rclpy process that publishes once
        (pub_once.py) and then waits for the readers' acknowledgement (--wait-acks 5, which covers
        Fast DDS's 3 s heartbeat): the planner executes both."""
        g = {"s": [1.0, 1.3, 1.0], "tau": [0.5, 0.0, 0.0], "duration": 1.0}
        since = len(self.status.all)
        r = subprocess.run([PY, os.path.join(HERE, "pub_once.py"), rs.GOAL_TOPIC, rs.GOAL_TYPE, json.dumps(g),
                            "--keep-alive", "0.1", "--wait-acks", "5"], capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        ans = self._wait_answer(g["s"], g["tau"], since)
        self.assertTrue(ans, "the goal was not answered")
        self.assertIn(ans[0]["status"], (1, 2), ans[0]["reason"])
        mission = {"interpolation": "pchip", "waypoints": [
            {"t": 0.0, "s": [1.0, 1.3, 1.0], "tau": [0.5, 0.0, 0.0]},
            {"t": 2.0, "s": [1.2, 1.1, 1.0], "tau": [0.7, 0.1, 0.05]}]}
        since = len(self.status.all)
        r = subprocess.run([PY, os.path.join(HERE, "pub_once.py"), rs.MISSION_TOPIC, rs.MISSION_TYPE,
                            json.dumps(mission), "--keep-alive", "0.1", "--wait-acks", "5"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        last = mission["waypoints"][-1]
        ans = self._wait_answer(last["s"], last["tau"], since)
        self.assertTrue(ans, "the mission was not answered")
        self.assertIn(ans[0]["status"], (1, 2), ans[0]["reason"])
        self.assertIn("mission", ans[0]["reason"])

    # ------------------------------------------------------------------ the monitor scripts on rclpy

    def test_formation_monitor_once_on_rclpy(self):
        # --backend auto: rclpy, since rclpy and formation_msgs import here
        r = subprocess.run([PY, os.path.join(ROOT, "monitor", "formation_monitor.py"), "--once", "--timeout", "15"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        snap = json.loads(r.stdout)
        self.assertEqual(snap["backend"], "rclpy")
        self.assertEqual(sorted(a["id"] for a in snap["state"]["agents"]), sorted(self.formation.ids))
        self.assertEqual(sorted(a["id"] for a in snap["state"]["agents"] if a["is_leader"]),
                         sorted(self.formation.leaders))
        self.assertTrue(math.isfinite(snap["state"]["max_error"]))
        self.assertIsNotNone(snap["maneuver"])
        self.assertIsNotNone(snap["planner_status"])

    def test_send_goal_mission_on_rclpy_waits_for_the_answer(self):
        table = tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False, dir=self.tmp)
        table.write("interpolation: natural_cubic\n# t, s_x, tau_x, s_y, tau_y, s_phi, tau_phi\ntable:\n"
                    "  - [0, 1, 0, 1, 0, 1, 0]\n  - [3, 1.5, 1, 1.2, -0.5, 1, \"pi/16\"]\n")
        table.close()
        r = subprocess.run([PY, os.path.join(ROOT, "monitor", "send_goal.py"), "--mission", table.name, "--backend",
                            "rclpy", "--wait-status", "--json", "--timeout", "15"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        st = [json.loads(x) for x in r.stdout.splitlines() if '"status"' in x and x.startswith("{")]
        st = [e for e in st if e["event"] == "status"]
        self.assertTrue(st, r.stdout)
        self.assertTrue(rs.same(st[0]["status"]["s_goal"], [1.5, 1.2, 1.0]), st[0])
        self.assertTrue(rs.same(st[0]["status"]["tau_goal"], [1.0, -0.5, math.pi / 16]), st[0])


if __name__ == "__main__":
    unittest.main()
