"""Tests of monitor/formation_monitor.py and monitor/send_goal.py (plain unittest, no extra deps).

The DDS tests talk to Cyclone DDS stand-ins (tests/synthetic_peer.py) and must run inside a
private network namespace; from the repo root:

    launch_scripts/netns.sh .venv/bin/python -m unittest discover -s monitor/tests -v

Outside one (FORMATION_NETNS unset) the DDS tests are skipped, the pure ones still run.
Each DDS test uses its own ROS_DOMAIN_ID, so leftovers of one cannot reach another.
"""

import csv
import itertools
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
MONITOR = os.path.dirname(HERE)
ROOT = os.path.dirname(MONITOR)
sys.path.insert(0, MONITOR)
sys.path.insert(0, HERE)

import yaml  # noqa: E402
import send_goal  # noqa: E402
from formation_monitor import FormationView  # noqa: E402
from ros_io import parse_real  # noqa: E402

PY = sys.executable
IN_NETNS = os.environ.get("FORMATION_NETNS") == "1"
_domains = itertools.count(40 + os.getpid() % 50)

try:
    import cyclonedds  # noqa: F401
    HAVE_CYCLONE = True
except ImportError:
    HAVE_CYCLONE = False

if os.environ.get("FORMATION_REQUIRE_INTEROP") == "1" and not (IN_NETNS and HAVE_CYCLONE):
    # tools/test.sh (so CI) requires these tests to run: a skip there is a failure
    raise SystemExit("test_monitor: FORMATION_REQUIRE_INTEROP=1 but "
                     + ("cyclonedds does not import" if not HAVE_CYCLONE else "not inside a private network namespace"))
needs_dds = unittest.skipUnless(
    IN_NETNS and HAVE_CYCLONE,
    "needs cyclonedds and a private network namespace: run under launch_scripts/netns.sh")


class Peer:
    """A synthetic_peer.py process (started and ended by this test, by its PID)."""

    def __init__(self, role, env, duration=30.0, extra=()):
        self.p = subprocess.Popen([PY, os.path.join(HERE, "synthetic_peer.py"), role, "--duration", str(duration),
                                   *extra],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        line = self.p.stdout.readline()
        if json.loads(line or "{}").get("event") != "ready":
            self.stop()
            raise AssertionError(f"synthetic {role} did not start: {line!r}")

    def stop(self):
        """Ends the process (if still running) and returns the JSON lines it printed; idempotent."""
        if self.p.stdout.closed:
            return self._lines
        if self.p.poll() is None:
            self.p.terminate()
            try:
                self.p.wait(5)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait()
        out = self.p.stdout.read()
        self.p.stdout.close()
        self.p.stderr.close()
        self._lines = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
        return self._lines


def run(script, args, env, timeout=30):
    return subprocess.run([PY, os.path.join(MONITOR, script), *args], capture_output=True, text=True, env=env,
                          timeout=timeout)


def fresh_env():
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(next(_domains))
    # The stand-ins are Cyclone DDS; rclpy (tools/ros_env.sh) is tested in tests/python/test_ros2_system.py.
    env["FORMATION_MONITOR_BACKEND"] = "cyclonedds"
    return env


def vec_close(tc, a, b, tol=1e-12):
    tc.assertEqual(len(a), len(b), f"{a} vs {b}")
    for x, y in zip(a, b):
        tc.assertTrue(math.isclose(x, y, rel_tol=tol, abs_tol=tol), f"{a} vs {b}")


# ====================================================================== formation_monitor.py

@needs_dds
class MonitorDdsTest(unittest.TestCase):
    def setUp(self):
        from synthetic_peer import SCENE
        self.scene = SCENE
        self.env = fresh_env()
        self.world = Peer("world", self.env)

    def tearDown(self):
        self.world.stop()

    def test_once_reports_the_published_values(self):
        r = run("formation_monitor.py", ["--once", "--timeout", "15", "--backend", "cyclonedds"], self.env)
        self.assertEqual(r.returncode, 0, r.stderr)
        snap = json.loads(r.stdout)
        sc = self.scene
        self.assertEqual(snap["backend"], "cyclonedds")
        st = snap["state"]
        self.assertIsNotNone(st)
        self.assertGreaterEqual(st["step"], 1000)
        self.assertAlmostEqual(st["stamp"], st["step"] * 0.01, places=6)
        self.assertEqual(st["frame_id"], "world")
        vec_close(self, st["s"], sc["s"])
        vec_close(self, st["tau"], sc["tau"])
        self.assertEqual(st["max_error"], sc["max_error"])
        self.assertEqual(st["missed_commands"], sc["missed_commands"])
        self.assertEqual(st["worst_agent"], 3)
        self.assertEqual(len(st["agents"]), len(sc["agents"]))
        for got, (i, leader, pose, target, cmd, err) in zip(st["agents"], sc["agents"]):
            self.assertEqual(got["id"], i)
            self.assertEqual(got["is_leader"], leader)
            vec_close(self, got["pose"], pose)
            vec_close(self, got["target"], target)
            vec_close(self, got["command"], cmd)
            self.assertEqual(got["error"], err)
        man = snap["maneuver"]
        self.assertIsNotNone(man, "latched /formation/maneuver not received")
        # The newest of the replayed history, not the first or last to arrive.
        self.assertGreater(snap["received"]["maneuver"], 1, "the stand-in replays 50 samples")
        self.assertEqual(man["stamp"], 10.0)
        vec_close(self, man["s"], sc["s"])
        vec_close(self, man["tau"], sc["tau"])
        vec_close(self, man["s_dot"], sc["s_dot"])
        vec_close(self, man["tau_dot"], sc["tau_dot"])
        ps = snap["planner_status"]
        self.assertIsNotNone(ps, "latched /formation/planner_status not received")
        self.assertEqual(ps["status"], 2)
        self.assertEqual(ps["status_name"], "EXECUTING")
        self.assertEqual(ps["reason"], sc["reason"])
        vec_close(self, ps["s_goal"], sc["s_goal"])
        vec_close(self, ps["tau_goal"], sc["tau_goal"])
        self.assertEqual(ps["t_end"], sc["t_end"])

    def test_auto_backend_is_cyclonedds_without_formation_msgs(self):
        # The no-ROS fallback: without the colcon-built formation_msgs on the path (even with the
        # rclpy wheel in the venv), --backend auto is Cyclone DDS.
        env = dict(self.env)
        env.pop("FORMATION_MONITOR_BACKEND")
        env["PYTHONPATH"] = os.pathsep.join(p for p in env.get("PYTHONPATH", "").split(os.pathsep)
                                            if p and "formation_msgs" not in p)
        r = run("formation_monitor.py", ["--once", "--timeout", "15"], env)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout)["backend"], "cyclonedds")

    def test_live_table_and_csv(self):
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "err.csv")
            r = run("formation_monitor.py", ["--timeout", "3", "--rate", "4", "--csv", path, "--backend", "cyclonedds"],
                    self.env)
            self.assertEqual(r.returncode, 0, r.stderr)
            # The table (not a tty: printed block after block).
            self.assertIn("max error 2.00000  (agent 3)", r.stdout)
            self.assertIn("EXECUTING", r.stdout)
            self.assertIn("follower", r.stdout)
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
        self.assertEqual(rows[0], ["wall_time", "stamp", "step", "max_error", "missed_commands",
                                   "error_1", "error_2", "error_3"])
        data = rows[1:]
        self.assertGreater(len(data), 5, "the world publishes at 20 Hz for the 3 s")
        steps = [int(r[2]) for r in data]
        self.assertEqual(steps, sorted(steps))
        for r in data:
            self.assertEqual(float(r[3]), 2.0)
            self.assertEqual(int(r[4]), 7)
            self.assertEqual([float(x) for x in r[5:]], [0.5, 0.25, 2.0])
            self.assertAlmostEqual(float(r[1]), int(r[2]) * 0.01, places=6)


@needs_dds
class MonitorNoDataTest(unittest.TestCase):
    def test_once_times_out_without_state(self):
        t0 = time.monotonic()
        r = run("formation_monitor.py", ["--once", "--timeout", "1", "--backend", "cyclonedds"], fresh_env())
        self.assertEqual(r.returncode, 1)
        self.assertLess(time.monotonic() - t0, 15)
        snap = json.loads(r.stdout)
        self.assertIsNone(snap["state"])
        self.assertIn("no FormationState", r.stderr)


# ====================================================================== send_goal.py

@needs_dds
class SendGoalDdsTest(unittest.TestCase):
    def setUp(self):
        self.env = fresh_env()
        self.planner = Peer("planner", self.env)

    def tearDown(self):
        self.planner.stop()

    def events(self, stdout):
        return [json.loads(x) for x in stdout.splitlines()]

    def test_goal_is_received_and_accepted(self):
        r = run("send_goal.py", ["--s", "1", "2", "1", "--tau", "5", "0", "0", "--duration", "4",
                                 "--wait-status", "--json", "--backend", "cyclonedds"], self.env)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        ev = self.events(r.stdout)
        kinds = [e["event"] for e in ev]
        self.assertEqual(kinds[:2], ["waiting", "matched"])
        self.assertEqual([e for e in ev if e["event"] == "resent"], [], "answered at once: no resend")
        st = [e for e in ev if e["event"] == "status"]
        self.assertEqual(len(st), 1, ev)
        # The reply, not the stale latched status that was there before.
        prev = next(e for e in ev if e["event"] == "previous_status")
        self.assertIn("before the goal", prev["status"]["reason"])
        self.assertEqual(st[0]["status"]["status_name"], "ACCEPTED")
        self.assertEqual(st[0]["status"]["reason"], "accepted: transition over 4.0 s")
        self.assertEqual(st[0]["status"]["s_goal"], [1.0, 2.0, 1.0])
        got = [e for e in self.planner.stop() if e["event"] == "goal"]
        self.assertEqual(len(got), 1, "published exactly once")
        self.assertEqual(got[0]["msg"], {"s": [1.0, 2.0, 1.0], "tau": [5.0, 0.0, 0.0], "duration": 4.0})

    def test_ros2_style_values_and_pi(self):
        r = run("send_goal.py", ["{s: [0.5, 2, 1], tau: [-3, 4.25, 'pi/4'], duration: 2.5}",
                                 "--backend", "cyclonedds"], self.env)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        self.assertIn("published on /formation/maneuver_goal", r.stdout)
        got = [e for e in self.planner.stop() if e["event"] == "goal"]
        self.assertEqual(len(got), 1)
        self.assertEqual(got[0]["msg"]["s"], [0.5, 2.0, 1.0])
        self.assertEqual(got[0]["msg"]["tau"], [-3.0, 4.25, math.pi / 4])
        self.assertEqual(got[0]["msg"]["duration"], 2.5)

    def test_no_confirm_publishes_once_and_does_not_wait(self):
        r = run("send_goal.py", ["--s", "1", "1.5", "1", "--no-confirm", "--json", "--backend", "cyclonedds"], self.env)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        ev = self.events(r.stdout)
        self.assertEqual([e["event"] for e in ev], ["waiting", "matched", "published"])
        self.assertTrue(ev[-1]["acked"])
        time.sleep(0.5)
        got = [e for e in self.planner.stop() if e["event"] == "goal"]
        self.assertEqual([g["msg"]["s"] for g in got], [[1.0, 1.5, 1.0]])

    def test_rejected_goal_exits_3(self):
        r = run("send_goal.py", ["--duration", "-1", "--wait-status", "--json", "--backend", "cyclonedds"], self.env)
        self.assertEqual(r.returncode, 3, r.stdout + r.stderr)
        st = [e for e in self.events(r.stdout) if e["event"] == "status"]
        self.assertEqual(st[-1]["status"]["status_name"], "REJECTED")
        self.assertIn("negative", st[-1]["status"]["reason"])

    def test_mission_from_the_paper_example(self):
        r = run("send_goal.py", ["--mission", os.path.join(ROOT, "config", "paper_example.yaml"),
                                 "--interpolation", "pchip", "--follow", "--timeout", "2", "--json",
                                 "--backend", "cyclonedds"], self.env)
        # --follow: ACCEPTED, EXECUTING, then (the stand-in never says DONE) a timeout.
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        ev = self.events(r.stdout)
        names = [e["status"]["status_name"] for e in ev if e["event"] == "status"]
        self.assertEqual(names, ["ACCEPTED", "EXECUTING"])
        got = [e for e in self.planner.stop() if e["event"] == "mission"]
        self.assertEqual(len(got), 1)
        m = got[0]["msg"]
        self.assertEqual(m["interpolation"], "pchip")
        wps = m["waypoints"]
        self.assertEqual([w["t"] for w in wps], [0, 5, 10, 15, 20, 25, 30, 35, 45])
        # Row [25, 0, 5, 4.5, 0, 0, "pi/4"]: s = (s_x, s_y, s_phi), tau = (tau_x, tau_y, tau_phi).
        self.assertEqual(wps[5]["s"], [0.0, 4.5, 0.0])
        self.assertEqual(wps[5]["tau"], [5.0, 0.0, math.pi / 4])
        self.assertEqual(wps[0]["s"], [5.0, 2.5, 1.0])
        self.assertEqual(wps[0]["tau"], [-47.0, 4.0, 0.0])
        self.assertEqual(wps[-1]["tau"], [50.0, -5.0, -math.pi / 4])

    def test_mission_rejected(self):
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
            f.write("waypoints:\n  - {t: 1, s: [1, 1, 1], tau: [0, 0, 0]}\n")
        try:
            r = run("send_goal.py", ["--mission", f.name, "--wait-status", "--backend", "cyclonedds"], self.env)
        finally:
            os.unlink(f.name)
        self.assertEqual(r.returncode, 3, r.stdout + r.stderr)
        self.assertIn("REJECTED", r.stdout)
        self.assertIn("warning: the first waypoint has t = 1.0", r.stderr)


@needs_dds
class SendGoalResendTest(unittest.TestCase):
    """A planner stand-in that drops the first goal it receives (as a goal lost between Fast DDS
    and RustDDS): send_goal.py publishes it again until the answer comes."""

    def setUp(self):
        self.env = fresh_env()
        self.planner = Peer("planner", self.env, extra=("--drop-first",))

    def tearDown(self):
        self.planner.stop()

    def test_a_dropped_goal_is_resent_until_answered(self):
        r = run("send_goal.py", ["--s", "1", "2", "1", "--tau", "1", "0", "0", "--duration", "3", "--resend", "0.5",
                                 "--json", "--backend", "cyclonedds"], self.env)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        ev = [json.loads(x) for x in r.stdout.splitlines()]
        self.assertEqual(len([e for e in ev if e["event"] == "resent"]), 1, ev)
        st = [e for e in ev if e["event"] == "status"]
        self.assertEqual(st[0]["status"]["s_goal"], [1.0, 2.0, 1.0])
        self.assertEqual(st[0]["sends"], 2)
        got = [e for e in self.planner.stop() if e["event"] in ("goal", "dropped")]
        self.assertEqual([e["event"] for e in got], ["dropped", "goal"])
        self.assertEqual(got[0]["msg"], got[1]["msg"])

    def test_no_answer_is_an_error_after_the_timeout(self):
        r = run("send_goal.py", ["--s", "1", "2", "1", "--resend", "5", "--timeout", "1.5", "--json",
                                 "--backend", "cyclonedds"], self.env)
        self.assertEqual(r.returncode, 1, r.stdout + r.stderr)
        err = [json.loads(x) for x in r.stdout.splitlines()][-1]
        self.assertEqual(err["event"], "error")
        self.assertIn("no answer (sent 1 times)", err["error"])


@needs_dds
class SendGoalNoPlannerTest(unittest.TestCase):
    def test_no_subscriber(self):
        r = run("send_goal.py", ["--timeout", "1", "--backend", "cyclonedds"], fresh_env())
        self.assertEqual(r.returncode, 1)
        self.assertIn("no subscription on /formation/maneuver_goal matched", r.stdout)


# ====================================================================== pure parts

class PureTest(unittest.TestCase):
    def test_parse_real(self):
        self.assertEqual(parse_real(3), 3.0)
        self.assertEqual(parse_real("pi/8"), math.pi / 8)
        self.assertEqual(parse_real("-3*pi/16"), -3 * math.pi / 16)
        self.assertEqual(parse_real("-pi/4"), -math.pi / 4)
        self.assertEqual(parse_real("0.25*pi"), 0.25 * math.pi)
        self.assertEqual(parse_real("pi"), math.pi)
        self.assertEqual(parse_real("1/4"), 0.25)
        self.assertEqual(parse_real("-1.5"), -1.5)
        for bad in ("pie", "", "x", True, None, "pi/0"):
            with self.assertRaises(ValueError, msg=repr(bad)):
                parse_real(bad)

    def test_pyyaml_reads_the_configs_as_send_goal_expects(self):
        doc = send_goal.load_yaml_file(os.path.join(ROOT, "config", "paper_example.yaml"))
        self.assertEqual(doc["formation"]["leaders"], [1, 2])
        self.assertEqual(doc["formation"]["agents"][0], {"id": 1, "x": -4, "y": -2, "phi": "pi/8"})
        self.assertEqual(doc["formation"]["sensing"][3], [2, 4])
        self.assertEqual(doc["formation"]["gains"], {"k_l": 3.0, "k_f": 2.0})
        self.assertEqual(doc["scenario"]["interpolation"], "natural_cubic")
        self.assertEqual(doc["scenario"]["table"][5], [25, 0, 5, 4.5, 0, 0, "pi/4"])
        self.assertEqual(doc["scenario"]["initial"], {"random": {"seed": 7, "position_spread": 5.0}})
        st = send_goal.load_yaml_file(os.path.join(ROOT, "config", "stationary_scenario.yaml"))
        self.assertEqual(st["scenario"]["table"], [[0, 1.5, 0, 1.0, 0, 1, 0]])
        m = send_goal.mission_from_doc(doc)
        self.assertEqual(m["waypoints"][5], {"t": 25.0, "s": [0.0, 4.5, 0.0], "tau": [5.0, 0.0, math.pi / 4]})

    def test_bad_yaml_is_an_input_error_naming_the_input(self):
        for bad in ("a: [1, 2", "{s: [1, 2, 1]", "a: 1\n  b: 2\n"):
            with self.assertRaises(send_goal.InputError, msg=repr(bad)) as cm:
                send_goal.load_yaml_text(bad, "VALUES")
            self.assertIn("VALUES: not valid YAML", str(cm.exception))
        with self.assertRaises(send_goal.InputError) as cm:
            send_goal.load_yaml_file("/nonexistent/m.yaml")
        self.assertIn("cannot read /nonexistent/m.yaml", str(cm.exception))

    def test_mission_formats(self):
        table = yaml.safe_load("interpolation: pchip\ntable:\n  - [0, 1, 0, 1, 0, 1, 0]\n"
                                "  - [10, 2, 5, 3, -1, 1, \"-pi/4\"]\n")
        m = send_goal.mission_from_doc(table)
        self.assertEqual(m, {"interpolation": "pchip", "waypoints": [
            {"t": 0.0, "s": [1.0, 1.0, 1.0], "tau": [0.0, 0.0, 0.0]},
            {"t": 10.0, "s": [2.0, 3.0, 1.0], "tau": [5.0, -1.0, -math.pi / 4]}]})
        wps = yaml.safe_load("waypoints:\n  - {t: 0, s: [1, 1, 1], tau: [0, 0, 0]}\n"
                              "  - t: 4\n    s: [2, 2, 1]\n    tau: [1, 0, pi/2]\n")
        m = send_goal.mission_from_doc(wps, interpolation="natural_cubic")
        self.assertEqual(m["interpolation"], "natural_cubic")
        self.assertEqual(m["waypoints"][1], {"t": 4.0, "s": [2.0, 2.0, 1.0], "tau": [1.0, 0.0, math.pi / 2]})
        for bad in ({"table": [[0, 1, 2]]}, {}, {"table": []}, {"table": [[0] * 7], "interpolation": "linear"},
                    {"waypoints": [{"t": 0, "q": 1}]}, {"table": [[0, "x", 0, 0, 0, 0, 0]]}):
            with self.assertRaises(send_goal.InputError, msg=repr(bad)):
                send_goal.mission_from_doc(bad)

    def test_goal_values(self):
        self.assertEqual(send_goal.goal_from_values({"s": [1, 2, 1], "tau": [5, 0, "pi"], "duration": 4}),
                         {"s": [1.0, 2.0, 1.0], "tau": [5.0, 0.0, math.pi], "duration": 4.0})
        for bad in ({"s": [1, 2]}, {"speed": 1}, {"duration": "soon"}, [1, 2, 3]):
            with self.assertRaises(send_goal.InputError, msg=repr(bad)):
                send_goal.goal_from_values(bad)

    def test_dry_run_cli(self):
        r = run("send_goal.py", ["--dry-run", "--s", "1", "2", "1", "--tau", "5", "0", "0", "--duration", "4"],
                dict(os.environ))
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(json.loads(r.stdout), {"topic": "/formation/maneuver_goal",
                                                "type": "formation_msgs/msg/ManeuverGoal",
                                                "msg": {"s": [1.0, 2.0, 1.0], "tau": [5.0, 0.0, 0.0],
                                                        "duration": 4.0}})
        r = run("send_goal.py", ["--dry-run", "--s", "1", "2", "1", "--mission", "x.yaml"], dict(os.environ))
        self.assertEqual(r.returncode, 2)

    def test_view_keeps_the_newest_maneuver(self):
        v = FormationView()
        mk = lambda t, s0: {"header": {"stamp": {"sec": t, "nanosec": 0}, "frame_id": ""},  # noqa: E731
                            "s": [s0, 1, 1], "tau": [0, 0, 0], "s_dot": [0, 0, 0], "tau_dot": [0, 0, 0]}
        v.on_maneuver(mk(5, 5.0))
        v.on_maneuver(mk(3, 3.0))
        v.on_maneuver(mk(6, 6.0))
        v.on_maneuver(mk(4, 4.0))
        snap = v.snapshot()
        self.assertEqual(snap["maneuver"]["s"][0], 6.0)
        self.assertEqual(snap["received"], {"state": 0, "maneuver": 4, "status": 0, "stale_maneuver": 2})

    def test_status_watch_ignores_replayed_statuses(self):
        w = send_goal.StatusWatch()
        mk = lambda t, code, r: {"header": {"stamp": {"sec": t, "nanosec": 0}, "frame_id": ""}, "status": code,  # noqa: E731
                                 "reason": r, "s_goal": [1, 1, 1], "tau_goal": [0, 0, 0], "t_end": 0.0}
        w.on_status(mk(3, 2, "newest old"))
        w.on_status(mk(1, 3, "older"))
        self.assertEqual(w.before["reason"], "newest old")
        w.published = True
        w.on_status(mk(3, 2, "newest old"))  # delivered again
        w.on_status(mk(2, 4, "stale"))
        w.on_status(mk(4, 1, "accepted: ours"))
        self.assertEqual([m["reason"] for m in w.replies], ["accepted: ours"])

    def test_view_handles_nan_and_empty(self):
        v = FormationView()
        self.assertEqual(v.snapshot()["state"], None)
        self.assertIn("waiting for /formation/state", v.table("test"))
        pose = {"x": 0.0, "y": 0.0, "theta": 0.0}
        v.on_state({"header": {"stamp": {"sec": 1, "nanosec": 500000000}, "frame_id": ""}, "step": 3,
                    "s": [1, 1, 1], "tau": [0, 0, 0], "max_error": float("nan"), "missed_commands": 0,
                    "agents": [{"id": 1, "is_leader": True, "pose": pose, "target": pose, "command": [0, 0, 0],
                                "error": float("nan")}]})
        snap = v.snapshot()
        json.dumps(snap, allow_nan=False)  # valid JSON
        self.assertEqual(snap["state"]["stamp"], 1.5)
        self.assertEqual(snap["state"]["max_error"], "nan")
        self.assertIn("nan", v.table("test"))


if __name__ == "__main__":
    unittest.main()
