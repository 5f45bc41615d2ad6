"""The team re-forms, seen from real ROS 2 (rclpy on Fast DDS, colcon-built formation_msgs): the
paper example with `run_example.sh --host-network --mode realtime --supervise`, follower 5
`kill -9` and never restarted (issue 19).

    launch_scripts/netns.sh bash -c '. tools/ros_env.sh && python -m unittest tests/python/test_ros2_reconfig.py -v'

What is expected comes from elsewhere than the nodes: `formation redesign --lose 5` (the
survivors' formation file) and `formation params` of that file. rclpy checks three things:
- it reads the supervisor's latched /formation/design: epoch 1, only 5 lost;
- the members' parameters are, text for text, what `formation params` writes;
- it audits the graph after the switch: every surviving follower subscribes to its new
  neighbours' topics, and to nothing but /clock, its relative, /formation/design and its old and
  new neighbours' sweep topics. An old neighbour's topic is still listed only because rclpy keeps
  showing a dropped reader (docs/upstream/reader-removal.md); the follower's log shows the reader
  stopped at the switch.
A second test audits a join the same way: spare 10 of config/paper_with_spare.yaml joins at
t = 10 s (`--join 10:10`); the design is the ten's of `formation redesign --join 10`, and the
spare reads nothing but its new neighbours' topics.
The run is recorded (`--record`, with `--supervise` the supervision topics too) and the MCAP file
is read back with the mcap library's own ROS 2 decoder: the design message there equals the one
rclpy received, every agent's status heartbeats are there, the survivors' reach epoch 1 and the
lost follower's never do.
"""
import os
import subprocess
import sys
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import ros2_system as rs  # noqa: E402

ROOT = rs.ROOT
FORMATION_CLI = os.path.join(os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "debug", "formation")

try:
    import rclpy  # noqa: F401
    from formation_msgs.msg import FormationDesign  # noqa: F401
    from mcap.reader import make_reader  # noqa: F401
    from mcap_ros2.decoder import DecoderFactory  # noqa: F401
    HAVE_ROS = True
except ImportError:
    HAVE_ROS = False

if os.environ.get("FORMATION_REQUIRE_INTEROP") == "1" and not (HAVE_ROS and rs.in_netns()):
    raise SystemExit("test_ros2_reconfig: FORMATION_REQUIRE_INTEROP=1 but rclpy/formation_msgs (with FormationDesign) "
                     "or mcap / mcap_ros2 do not import, or this is not inside launch_scripts/netns.sh (tools/setup_ros.sh, . tools/ros_env.sh)")


def pid_of(namespace, executable):
    """The pid of the process running ``executable`` in ROS namespace ``namespace`` (from /proc)."""
    for p in os.listdir("/proc"):
        if not p.isdigit():
            continue
        try:
            with open(f"/proc/{p}/cmdline", "rb") as f:
                args = f.read().split(b"\0")
        except OSError:
            continue
        if args and args[0].endswith(executable.encode()) and f"__ns:={namespace}".encode() in args:
            return int(p)
    return None


@unittest.skipUnless(HAVE_ROS and rs.in_netns(), "needs rclpy + formation_msgs (. tools/ros_env.sh) inside launch_scripts/netns.sh")
class Reconfiguration(rs.KeptOutput, unittest.TestCase):
    def test_rclpy_reads_the_design_and_audits_the_graph_after_the_switch(self):
        import rclpy
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        tmp = rs.scratch_dir(self, "ros2_reconfig_")
        without5 = os.path.join(tmp, "without5.yaml")
        subprocess.run([FORMATION_CLI, "redesign", rs.FORMATION, "--lose", "5", "--out", without5], check=True)
        after = rs.Formation(without5)
        mcap_file = os.path.join(tmp, "run.mcap")
        system = rs.System(tmp, duration=60, extra=["--supervise", "--record", mcap_file])
        rclpy.init()
        node = None
        try:
            self.assertTrue(system.wait_started(), system.tail())
            node = rclpy.create_node("ros2_reconfig_test")
            before = rs.Formation()
            missing = rs.wait_for_nodes(node, ["/world_node", "/planner_node"] + [before.node_fqn(k) for k in before.ids], 90)
            self.assertEqual(missing, [], rs.graph_report(node))
            designs = []
            qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            node.create_subscription(FormationDesign, "/formation/design", designs.append, qos)
            rs.spin_for(node, 3.0)
            self.assertEqual(designs, [], "no design before a loss")
            victim = pid_of("/agent_5", "agent_node")
            self.assertIsNotNone(victim, "agent_node of /agent_5 not found")
            os.kill(victim, 9)
            killed = time.monotonic()
            self.assertTrue(rs.spin_for(node, 30.0, until=lambda: len(designs) > 0), system.tail("planner.log"))
            print(f"\n/formation/design read by rclpy {time.monotonic() - killed:.2f} s after the kill", file=sys.stderr)
            m = designs[-1]
            self.assertEqual((m.decision, m.epoch, list(m.lost)), (FormationDesign.DECISION_SWITCH, 1, [5]))
            self.assertEqual(list(m.members), sorted(after.ids))
            self.assertEqual(list(m.leaders), after.leaders)
            for k, text in zip(m.members, m.params):
                want = subprocess.run([FORMATION_CLI, "params", without5, "--agent", str(k)], check=True,
                                      capture_output=True, text=True).stdout
                self.assertEqual(text, want, f"parameters of member {k}")

            # the graph after the switch. Every survivor reads its new neighbours' topics, and nothing
            # outside its old and new neighbours'. A topic of an old neighbour only stays listed
            # because its dropped reader is still shown: RustDDS's SEDP dispose does not remove the
            # endpoint from Fast DDS's discovery, and ros2-client keeps the reader's gid in the
            # node's ros_discovery_info (docs/upstream/reader-removal.md). The node's own log says
            # each such reader stopped (its subscription dropped at the switch).
            def audit():
                bad, stale = {}, {}
                for k in after.followers:
                    subs = set(dict(node.get_subscriber_names_and_types_by_node("agent_node", f"/agent_{k}")))
                    new_allowed = {"/clock", f"/agent_{k}/relative", "/formation/design"}
                    for i in after.sensing[k]:
                        new_allowed |= {f"/agent_{i}/sweep/beta", f"/agent_{i}/sweep/velocity"}
                    old_allowed = {f"/agent_{i}/sweep/{kind}" for i in before.sensing.get(k, []) for kind in ("beta", "velocity")}
                    extra = subs - new_allowed - old_allowed
                    lacking = [i for i in after.sensing[k] if not any(t.startswith(f"/agent_{i}/sweep/") for t in subs)]
                    if extra or lacking or f"/agent_{k}/relative" not in subs:
                        bad[k] = {"not a neighbour's (either design)": sorted(extra), "no sweep topic of": lacking}
                    if subs - new_allowed:
                        stale[k] = sorted(subs - new_allowed)
                return bad, stale
            rs.spin_for(node, 2.0)  # past the apply tick (10 ticks after the decision), the switch made
            ok = rs.spin_for(node, 20.0, until=lambda: not audit()[0])
            bad, stale = audit()
            self.assertTrue(ok, f"isolation after the switch: {bad}")
            for k, topics in stale.items():
                with open(os.path.join(tmp, "logs", f"agent_{k}.log"), encoding="utf-8", errors="replace") as f:
                    log = f.read()
                for t in topics:
                    self.assertIn(f"reader of {t} stopped (subscription dropped)", log,
                                  f"follower {k} still lists {t} and its log does not say the reader stopped")
            print(f"isolation audit after the switch: held {time.monotonic() - killed:.2f} s after the kill; "
                  f"dropped readers still listed by rclpy: {stale}", file=sys.stderr)
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.shutdown()
            system.stop()
        self.check_recording(mcap_file, m, before, after)

    def test_rclpy_audits_a_joining_spare(self):
        """Spare 10 of config/paper_with_spare.yaml joins at t = 10 s (`--join 10:10`): rclpy reads
        the supervisor's design (epoch 1, nobody lost, the ten of `formation redesign --join 10`,
        each member's parameters text for text `formation params` of that file) and audits the
        graph after the switch: the spare's agent_node reads /clock, its relative, /formation/design
        and the sweep topics of its two neighbours in that file, and nothing else; every other
        follower reads nothing outside its old and new neighbours' (a dropped reader's topic stays
        listed only with the reader stopped in its log, as for a loss)."""
        import rclpy
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        tmp = rs.scratch_dir(self, "ros2_join_")
        spare_file = os.path.join(ROOT, "config", "paper_with_spare.yaml")
        ten = os.path.join(tmp, "ten.yaml")
        subprocess.run([FORMATION_CLI, "redesign", spare_file, "--join", "10", "--out", ten], check=True)
        before, after = rs.Formation(spare_file), rs.Formation(ten)
        self.assertNotIn(10, before.ids)
        self.assertIn(10, after.followers)
        system = rs.System(tmp, duration=60, extra=["--supervise", "--formation", spare_file, "--join", "10:10"])
        rclpy.init()
        node = None
        try:
            self.assertTrue(system.wait_started(), system.tail())
            # rclpy starts once the spare has joined: an rclpy participant running while a node
            # starts can miss it for good (System.wait_started)
            log10 = os.path.join(tmp, "logs", "agent_10.log")
            end = time.monotonic() + 120.0
            while time.monotonic() < end and system.alive():
                if os.path.exists(log10) and "spare 10: joined" in open(log10, encoding="utf-8", errors="replace").read():
                    break
                time.sleep(0.2)
            else:
                self.fail(f"spare 10 never joined: {system.tail('planner.log')}")
            time.sleep(2.0)
            node = rclpy.create_node("ros2_join_test")
            designs = []
            qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            node.create_subscription(FormationDesign, "/formation/design", designs.append, qos)
            self.assertTrue(rs.spin_for(node, 30.0, until=lambda: len(designs) > 0), system.tail("planner.log"))
            m = designs[-1]
            self.assertEqual((m.decision, m.epoch, list(m.lost)), (FormationDesign.DECISION_SWITCH, 1, []))
            self.assertEqual(list(m.members), sorted(after.ids))
            for k, text in zip(m.members, m.params):
                want = subprocess.run([FORMATION_CLI, "params", ten, "--agent", str(k)], check=True,
                                      capture_output=True, text=True).stdout
                self.assertEqual(text, want, f"parameters of member {k}")

            def audit():
                bad, stale = {}, {}
                for k in after.followers:
                    try:
                        subs = set(dict(node.get_subscriber_names_and_types_by_node("agent_node", f"/agent_{k}")))
                    except Exception as e:  # not discovered yet
                        bad[k] = f"not in rclpy's graph yet: {e}"
                        continue
                    new_allowed = {"/clock", f"/agent_{k}/relative", "/formation/design"}
                    for i in after.sensing[k]:
                        new_allowed |= {f"/agent_{i}/sweep/beta", f"/agent_{i}/sweep/velocity"}
                    old_allowed = {f"/agent_{i}/sweep/{kind}" for i in before.sensing.get(k, []) for kind in ("beta", "velocity")}
                    extra = subs - new_allowed - old_allowed
                    lacking = [i for i in after.sensing[k] if not any(t.startswith(f"/agent_{i}/sweep/") for t in subs)]
                    if extra or lacking or f"/agent_{k}/relative" not in subs:
                        bad[k] = {"not a neighbour's (either design)": sorted(extra), "no sweep topic of": lacking}
                    if subs - new_allowed:
                        stale[k] = sorted(subs - new_allowed)
                return bad, stale
            ok = rs.spin_for(node, 30.0, until=lambda: not audit()[0])
            bad, stale = audit()
            self.assertTrue(ok, f"isolation after the join: {bad}")
            self.assertNotIn(10, stale, "the spare reads only its neighbours' topics of the ten's design")
            for k, topics in stale.items():
                with open(os.path.join(tmp, "logs", f"agent_{k}.log"), encoding="utf-8", errors="replace") as f:
                    log = f.read()
                for t in topics:
                    self.assertIn(f"reader of {t} stopped (subscription dropped)", log,
                                  f"follower {k} still lists {t} and its log does not say the reader stopped")
            print(f"isolation audit after the join: the spare senses {after.sensing[10]}; "
                  f"dropped readers still listed by rclpy: {stale}", file=sys.stderr)
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.shutdown()
            system.stop()

    def check_recording(self, mcap_file, m, before, after):
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
        self.assertTrue(os.path.exists(mcap_file), "no MCAP file written")
        designs, status = [], {}
        with open(mcap_file, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            channels = {c.topic for c in reader.get_summary().channels.values()}
            for _schema, channel, _message, ros in reader.iter_decoded_messages():
                if channel.topic == "/formation/design":
                    designs.append(ros)
                elif channel.topic.endswith("/status"):
                    status.setdefault(int(channel.topic.split("/")[1].split("_")[1]), []).append(ros.epoch)
        self.assertIn("/formation/design", channels)
        self.assertEqual(sorted({d.epoch for d in designs}), [1], "one decision: the loss of 5")
        d = designs[-1]
        self.assertEqual((d.decision, d.epoch, list(d.lost), d.apply_tick, d.design_fingerprint, list(d.members)),
                         (m.decision, m.epoch, list(m.lost), m.apply_tick, m.design_fingerprint, list(m.members)))
        self.assertEqual(list(d.params), list(m.params))
        for k in before.ids:
            self.assertIn(f"/agent_{k}/status", channels)
            self.assertTrue(status.get(k), f"no status heartbeat of agent {k} recorded")
        for k in after.ids:
            self.assertIn(1, status[k], f"agent {k} never reported epoch 1")
        self.assertNotIn(1, status.get(5, []), "the lost follower reported the new epoch")
        print(f"recorded: 1 design, status heartbeats of {len(status)} agents "
              f"({sum(len(v) for v in status.values())} messages)", file=sys.stderr)


if __name__ == "__main__":
    unittest.main()
