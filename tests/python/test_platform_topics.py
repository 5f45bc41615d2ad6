"""Robot bases against real ROS 2 Jazzy (issue 18): the paper example with every agent a
differential-drive base carrying a steerable payload (`platform: diff_drive_payload`), run by
`run_example.sh --host-network --mode lockstep` (every tick's command held over the whole
period, so the kinematics below hold to rounding), read from rclpy on Fast DDS (PyPI wheels) with
the standard message packages geometry_msgs, nav_msgs and std_msgs — and `/tf` from Cyclone DDS
Python (tf2_msgs is not a PyPI wheel: ../shared/notes/ros2-jazzy-wheels.md, item 15; the
Cyclone type is monitor/formation_idl.py's, byte-checked by msgs/tests/cdr_python.rs).

    launch_scripts/netns.sh bash -c '. tools/ros_env.sh && python -m unittest tests/python/test_platform_topics.py -v'

What is expected comes from elsewhere than the nodes: REP-103 (a diff drive's body-frame twist has
no linear.y), REP-105 frames, the unicycle's kinematics (a base without sideways motion moves along
the mean of its headings over a period), the README's table of the base topics (types, QoS), and
the offset of config (0.2 m, formation_core::platform::DEFAULT_OFFSET, also in the README).
"""
import math
import os
import sys
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(HERE)), "monitor"))  # formation_idl
import ros2_system as rs  # noqa: E402

ROOT = rs.ROOT
OFFSET = 0.2  # README, "Driving real bases": the diff drive's default offset d
AGENT = 3

try:
    import rclpy  # noqa: F401
    import nav_msgs.msg  # noqa: F401
    HAVE_ROS = True
except ImportError:
    HAVE_ROS = False

if os.environ.get("FORMATION_REQUIRE_ROS") == "1" and not (HAVE_ROS and rs.in_netns()):
    raise SystemExit("test_platform_topics: FORMATION_REQUIRE_ROS=1 but rclpy/nav_msgs do not import or this is not "
                     "inside launch_scripts/netns.sh (run tools/setup_ros.sh, . tools/ros_env.sh)")
needs_ros = unittest.skipUnless(HAVE_ROS and rs.in_netns(),
                                "needs rclpy + nav_msgs (. tools/ros_env.sh) inside launch_scripts/netns.sh")


def base_table(readme=os.path.join(ROOT, "README.md")):
    """The README's table of a base's topics (section "Driving real bases"): [(topic, type, qos)]."""
    rows, section, in_table = [], False, False
    with open(readme, encoding="utf-8") as f:
        for line in f:
            if line.startswith("## "):
                section = line.strip() == "## Driving real bases"
                continue
            if section and line.startswith("| topic | type | QoS |"):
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


def yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


@needs_ros
class DiffDriveTopics(rs.KeptOutput, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = rs.scratch_dir(cls, "platform_topics_")
        with open(os.path.join(ROOT, "config", "paper_example.yaml"), encoding="utf-8") as f:
            text = f.read()
        cls.file = os.path.join(cls.tmp, "formation.yaml")
        with open(cls.file, "w", encoding="utf-8") as f:
            f.write(text + "\nplatform: diff_drive_payload\n")
        cls.system = rs.System(os.path.join(cls.tmp, "run"), duration=45,
                               extra=("--mode", "lockstep", "--formation", cls.file))
        if not cls.system.wait_started():
            cls.system.stop()
            raise AssertionError(f"run_example.sh did not start its processes:\n{cls.system.tail()}")
        # join the domain only once the world has matched every reader and started ticking: once, a
        # world still waiting for its agents' readers when these two participants joined never saw
        # them all matched (63 s, no tick) — lockstep leaves over a minute of ticks to read anyway
        world_log = os.path.join(cls.tmp, "run", "logs", "world.log")
        end = time.monotonic() + 90
        while time.monotonic() < end and cls.system.alive():
            try:
                with open(world_log, encoding="utf-8", errors="replace") as f:
                    if "matched after" in f.read():
                        break
            except OSError:
                pass
            time.sleep(0.2)
        try:
            cls._subscribe_and_collect()
        except BaseException:
            cls.system.stop()
            raise

    @classmethod
    def _subscribe_and_collect(cls):
        import rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
        from geometry_msgs.msg import Twist
        from nav_msgs.msg import Odometry
        from std_msgs.msg import Float64
        rclpy.init()
        cls.node = rclpy.create_node("platform_topics_test")
        vol = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST)
        cls.twists, cls.odoms, cls.payload = [], [], []
        ns = f"/agent_{AGENT}"
        cls.node.create_subscription(Twist, f"{ns}/cmd_vel", cls.twists.append, vol)
        cls.node.create_subscription(Odometry, f"{ns}/odom", cls.odoms.append, vol)
        cls.node.create_subscription(Float64, f"{ns}/payload/cmd_vel", cls.payload.append, vol)
        # /tf from Cyclone DDS (the second DDS; tf2_msgs has no wheel)
        from cyclonedds.domain import DomainParticipant
        from cyclonedds.topic import Topic
        from cyclonedds.sub import DataReader
        from cyclonedds.core import Qos, Policy
        from cyclonedds.util import duration
        from formation_idl import TFMessage
        cls.dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
        cls.tf_reader = DataReader(cls.dp, Topic(cls.dp, "rt/tf", TFMessage),
                                   qos=Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.Durability.Volatile,
                                           Policy.History.KeepLast(1000)))
        cls.tfs = []
        # the world starts ticking once every reader is matched (up to run_example.sh's 90 s startup limit)
        end = time.monotonic() + 120
        while time.monotonic() < end and (len(cls.odoms) < 300 or len(cls.twists) < 300):
            rs.spin_for(cls.node, 0.2)
            cls.tfs.extend(cls.tf_reader.take(N=1000))
            if not cls.system.alive():
                break
        cls.tfs.extend(cls.tf_reader.take(N=1000))
        cls.graph = {t: ty for t, ty in cls.node.get_topic_names_and_types()}
        cls.info = {t: cls.node.get_publishers_info_by_topic(t) for t in cls.graph}

    @classmethod
    def tearDownClass(cls):
        import rclpy
        try:
            cls.node.destroy_node()
            rclpy.shutdown()
        finally:
            cls.system.stop()
            print(f"platform topics: {len(cls.twists)} cmd_vel, {len(cls.payload)} payload/cmd_vel, "
                  f"{len(cls.odoms)} odom, {len(cls.tfs)} /tf messages read")

    def test_cmd_vel_is_a_body_frame_twist_of_a_diff_drive(self):
        self.assertGreater(len(self.twists), 100, f"few cmd_vel messages:\n{self.system.tail()}")
        moving = [t for t in self.twists if abs(t.linear.x) > 1e-6 or abs(t.angular.z) > 1e-6]
        self.assertGreater(len(moving), 50, "the base is never commanded to move")
        for t in self.twists:
            # REP-103 body frame of a unicycle: forward speed and yaw rate only
            self.assertEqual((t.linear.y, t.linear.z, t.angular.x, t.angular.y), (0.0, 0.0, 0.0, 0.0), str(t))
        self.assertGreater(len(self.payload), 100, "few payload/cmd_vel messages")
        self.assertTrue(all(math.isfinite(p.data) for p in self.payload))

    def test_odometry_follows_rep105_and_a_unicycle(self):
        self.assertGreater(len(self.odoms), 100, f"few odom messages:\n{self.system.tail()}")
        for o in self.odoms:
            self.assertEqual(o.header.frame_id, "odom")
            self.assertEqual(o.child_frame_id, f"agent_{AGENT}/base_link")
            q = o.pose.pose.orientation
            self.assertAlmostEqual(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, places=9)
            self.assertEqual(len(o.pose.covariance), 36)
            self.assertEqual(o.twist.twist.linear.y, 0.0)
        # a base without sideways motion moves, over one period of a held (v, ω), along the mean of
        # its two headings (the chord of the arc): checked on every step long enough to have a direction
        stamp = lambda o: o.header.stamp.sec + o.header.stamp.nanosec * 1e-9  # noqa: E731
        odoms = sorted(self.odoms, key=stamp)
        checked = 0
        for a, b in zip(odoms, odoms[1:]):
            if abs(stamp(b) - stamp(a) - 0.01) > 1e-6:
                continue  # not consecutive ticks (a sample not read)
            dx = b.pose.pose.position.x - a.pose.pose.position.x
            dy = b.pose.pose.position.y - a.pose.pose.position.y
            if math.hypot(dx, dy) < 1e-4:
                continue
            pa, pb = yaw(a.pose.pose.orientation), yaw(b.pose.pose.orientation)
            mean = pa + wrap(pb - pa) / 2.0
            err = abs(wrap(2.0 * (math.atan2(dy, dx) - mean))) / 2.0  # modulo π: v may be negative
            self.assertLess(err, 1e-6, f"sideways motion between {stamp(a):.2f} and {stamp(b):.2f} s")
            checked += 1
        self.assertGreater(checked, 50, "too few consecutive moving odometry pairs to check the kinematics")

    def test_tf_has_every_base_and_payload(self):
        self.assertGreater(len(self.tfs), 10, "no /tf received (Cyclone DDS reader)")
        frames = {(t.header.frame_id, t.child_frame_id) for m in self.tfs for t in m.transforms}
        for k in range(1, 10):
            self.assertIn(("world", f"agent_{k}/base_link"), frames)
            self.assertIn((f"agent_{k}/base_link", f"agent_{k}/payload"), frames)
        for m in self.tfs[-5:]:
            for t in m.transforms:
                if t.child_frame_id.endswith("/payload"):
                    self.assertAlmostEqual(t.transform.translation.x, OFFSET, places=12)
                    self.assertEqual(t.transform.translation.y, 0.0)
        # the base's transform is its odometry pose at the same stamp
        by_stamp = {(o.header.stamp.sec, o.header.stamp.nanosec): o for o in self.odoms}
        matched = 0
        for m in self.tfs:
            for t in m.transforms:
                o = by_stamp.get((t.header.stamp.sec, t.header.stamp.nanosec))
                if t.child_frame_id == f"agent_{AGENT}/base_link" and o is not None:
                    self.assertAlmostEqual(t.transform.translation.x, o.pose.pose.position.x, places=12)
                    self.assertAlmostEqual(t.transform.translation.y, o.pose.pose.position.y, places=12)
                    matched += 1
        self.assertGreater(matched, 5, "no /tf sample at the stamp of an odometry sample")

    def test_readme_table_of_base_topics(self):
        rows = base_table()
        self.assertGreaterEqual(len(rows), 4, "README: no table of a base's topics under ## Driving real bases")
        for pattern, ty, qos in rows:
            topic = pattern.replace("<k>", str(AGENT))
            self.assertIn(topic, self.graph, f"README lists {topic}, not on the graph")
            self.assertIn(ty, self.graph[topic], f"{topic}: README says {ty}, graph {self.graph[topic]}")
            want = rs.qos_of(qos)
            for e in self.info[topic]:
                from rclpy.qos import ReliabilityPolicy, DurabilityPolicy
                got = (e.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                       e.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL)
                self.assertEqual(got, want, f"{topic}: publisher {e.node_name} QoS {got}, README {qos}")


if __name__ == "__main__":
    unittest.main()
