"""The planner's action /formation/execute_maneuver (formation_msgs/action/Maneuver) from rclpy's
ActionClient (real ROS 2 Jazzy, Fast DDS), against `run_example.sh --host-network --mode realtime`
in the private network namespace of this process:

    launch_scripts/netns.sh bash -c '. tools/ros_env.sh && python -m unittest -v tests/python/test_ros2_action.py'

20 goals, each from a fresh `monitor/send_goal.py` process (which uses the action when it is
there): 15 feasible goals followed to their result (accepted, feedback, SUCCEEDED); 2 that
collapse the formation, rejected naming eq:collision_constraint; one cancelled 1 s after
acceptance (CANCELED, and /formation/maneuver then holds still near the state at the cancel); a
running goal preempted by a newer one (PREEMPTED; the newer SUCCEEDED). None lost: every process
ends with its answer. FORMATION_REQUIRE_ROS=1 makes a missing rclpy/namespace a failure.
"""
import json
import math
import os
import subprocess
import sys
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import ros2_system as rs  # noqa: E402

ROOT = rs.ROOT
PY = sys.executable
SEND = os.path.join(ROOT, "monitor", "send_goal.py")

try:
    import rclpy  # noqa: F401
    import action_msgs.msg  # noqa: F401
    from formation_msgs.action import Maneuver  # noqa: F401
    HAVE_ROS = True
except ImportError:
    HAVE_ROS = False

if os.environ.get("FORMATION_REQUIRE_ROS") == "1" and not (HAVE_ROS and rs.in_netns()):
    raise SystemExit("test_ros2_action: FORMATION_REQUIRE_ROS=1 but rclpy/action_msgs/formation_msgs.action do not "
                     "import or this is not inside launch_scripts/netns.sh (tools/setup_ros.sh, . tools/ros_env.sh)")


def send(*args, timeout=60):
    """send_goal.py in a fresh process through the action: (rc, [events])."""
    p = subprocess.run([PY, SEND, "--json", "--action", "on", "--action-wait", "20", "--timeout", "20", *args],
                       capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    events = []
    for line in p.stdout.splitlines():
        try:
            events.append(json.loads(line))
        except ValueError:
            pass
    return p.returncode, events, p.stderr


def first(events, name):
    return next((e for e in events if e["event"] == name), None)


def goal_args(g):
    return ["--s", *map(str, g["s"]), "--tau", *map(str, g["tau"]), "--duration", str(g["duration"])]


@unittest.skipUnless(HAVE_ROS and rs.in_netns(), "needs rclpy + formation_msgs.action inside launch_scripts/netns.sh")
class ActionAgainstTheExample(rs.KeptOutput, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = rs.scratch_dir(cls, "ros2_action_")
        cls.system = rs.System(cls.tmp)
        if not cls.system.wait_started():
            cls.system.stop()
            raise AssertionError(f"run_example.sh did not start its processes:\n{cls.system.tail()}")

    @classmethod
    def tearDownClass(cls):
        cls.system.stop()

    def test_twenty_goals_from_fresh_processes(self):
        answered = 0
        log = []

        def check_followed(rc, ev, err, what):
            self.assertEqual(rc, 0, f"{what}: rc {rc}\n{ev}\n{err}\n{self.system.tail('planner.log')}")
            self.assertIsNotNone(first(ev, "accepted"), f"{what}: not accepted: {ev}")
            self.assertIsNotNone(first(ev, "feedback"), f"{what}: no feedback: {ev}")
            r = first(ev, "result")
            self.assertIsNotNone(r, f"{what}: no result: {ev}")
            return r

        # 15 feasible goals, followed to the result
        for i in range(15):
            g = rs.goal(i, duration=1.0)
            rc, ev, err = send(*goal_args(g), "--follow")
            r = check_followed(rc, ev, err, f"goal {i}")
            self.assertEqual(r["outcome"], "SUCCEEDED", r)
            self.assertTrue(rs.same(r["s"], g["s"], 1e-6), r)
            self.assertTrue(math.isfinite(r["final_error"]), r)
            answered += 1
            log.append(("succeeded", r["feedback"], r["final_error"]))

        # 2 goals violating the collision constraint: rejected naming it
        for i in range(2):
            rc, ev, err = send("--s", "0.001", str(0.001 * (i + 1)), "1", "--duration", "2")
            self.assertEqual(rc, 3, f"collapse {i}: {ev}\n{err}")
            rej = first(ev, "rejected")
            self.assertIsNotNone(rej, ev)
            self.assertIn("eq:collision_constraint", rej["reason"])
            answered += 1
            log.append(("rejected", rej["reason"]))

        # a cancelled goal holds
        rc, ev, err = send("--s", "2", "1", "1", "--tau", "0", "0", "0", "--duration", "4", "--cancel-after", "1")
        r = check_followed(rc, ev, err, "cancelled goal")
        self.assertEqual(r["outcome"], "CANCELED", r)
        at = first(ev, "cancel")["at_s"]
        self.assertLess(abs(r["s"][0] - at[0]), 0.35, f"held {r['s']} far from the state at cancel {at}")
        self.assertLess(r["s"][0], 1.9, "the cancelled goal was not stopped")
        # the stop is a smooth 1 s transition; the result can arrive before the samples of its end
        # (seen once: s still 0.28 from the hold right after CANCELED): the formation must be at rest
        # within 2.5 s of the result and then hold still, near the state at the cancel
        samples = self.maneuver_samples(4.0)
        held = samples[len(samples) * 5 // 8:]  # the last 1.5 s
        self.assertGreater(len(held), 10)
        spread = max(abs(s[0] - held[-1][0]) for s in held)
        self.assertLess(spread, 1e-6, f"s moves 2.5 s after the cancel's result: {spread}")
        self.assertLess(abs(held[-1][0] - at[0]), 0.35, f"held at {held[-1]} far from the state at cancel {at}")
        answered += 1
        log.append(("canceled", at, r["s"]))

        # a running goal preempted by a newer one. B is sent once A is accepted and has feedback, and
        # A lasts 30 s: a fresh rclpy process can take several seconds to discover the action server
        # (CI once saw an 8 s A succeed before B, sent 3 s after A's start, arrived)
        a = subprocess.Popen([PY, SEND, "--json", "--action", "on", "--action-wait", "20", "--timeout", "60",
                              "--s", "1", "1.5", "1", "--tau", "0", "0", "0", "--duration", "30", "--follow"],
                             stdout=subprocess.PIPE, text=True, cwd=ROOT)
        ev_a = []
        for line in a.stdout:
            if line.startswith("{"):
                ev_a.append(json.loads(line))
                if ev_a[-1]["event"] in ("feedback", "result", "rejected", "error"):
                    break
        self.assertIsNotNone(first(ev_a, "feedback"), f"goal A has no feedback before B: {ev_a}")
        t_b = time.monotonic()
        rc_b, ev_b, err_b = send("--s", "1", "1", "1", "--tau", "0.5", "0", "0", "--duration", "1", "--follow")
        t_b = time.monotonic() - t_b
        out_a, _ = a.communicate(timeout=90)
        ev_a += [json.loads(x) for x in out_a.splitlines() if x.startswith("{")]
        r_a = check_followed(a.returncode, ev_a, "", "preempted goal")
        self.assertEqual(r_a["outcome"], "PREEMPTED", f"{r_a}\nB took {t_b:.1f} s: {ev_b}\n{err_b}")
        r_b = check_followed(rc_b, ev_b, err_b, "preempting goal")
        self.assertEqual(r_b["outcome"], "SUCCEEDED", r_b)
        answered += 2
        log.append(("preempted", r_a["reason"], f"B answered in {t_b:.1f} s"))
        self.assertEqual(answered, 20, "goals lost")
        print(f"\n20 of 20 answered: {json.dumps(log)}", file=sys.stderr)

    def maneuver_samples(self, seconds):
        import rclpy
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from formation_msgs.msg import ManeuverState
        rclpy.init()
        node = rclpy.create_node("action_test_probe")
        got = []
        try:
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
            node.create_subscription(ManeuverState, "/formation/maneuver", lambda m: got.append(list(m.s)), qos)
            end = time.monotonic() + 10
            while not got and time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
            got.clear()
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
        finally:
            node.destroy_node()
            rclpy.shutdown()
        return got


if __name__ == "__main__":
    unittest.main()
