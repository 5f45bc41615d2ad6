"""`run_example.sh --record FILE.mcap`: a 10 s lockstep run of the paper example recorded by
formation_record, read back with PyPI `mcap` + `mcap-ros2-support` (no ROS installation):

* every topic of README.md's topic table (expanded for config/paper_example.yaml's leaders and
  followers) is a channel with its type as schema name (`ros2msg`, CDR messages, profile `ros2`);
* the message counts of what the world publishes equal what the run's own figures imply:
  summary.json's steps_recorded ticks, one `/clock`, one GPS per leader and one `relative` per
  follower each tick (plus the world's 5 `/clock` = 0 before tick 0), one `/formation/state` and
  `/formation/markers` every rate / state_rate ticks;
* every decoded `/formation/state` equals trajectory.csv's row of its tick (1e-9).

    launch_scripts/netns.sh .venv/bin/python -m unittest -v tests/python/test_mcap_record.py

Needs the debug binaries (`cargo build -p world_node -p planner_node -p leader_node -p agent_node
-p formation_cli`, outside the namespace). Under FORMATION_REQUIRE_INTEROP=1 it fails, never skips.
"""
import csv
import json
import math
import os
import re
import subprocess
import sys
import unittest

import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import kept_output  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FORMATION = os.path.join(ROOT, "config", "paper_example.yaml")
DURATION = 10
RATE = 100
STATE_RATE = 10  # world_node's default state_rate (Hz)
CLOCK_PREAMBLE = 5  # /clock = 0 before tick 0 (world_node::shell::CLOCK_PREAMBLE)
TOL = 1e-9

try:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    HAVE_MCAP = True
except ImportError:
    HAVE_MCAP = False

IN_NETNS = os.environ.get("FORMATION_NETNS") == "1"
if os.environ.get("FORMATION_REQUIRE_INTEROP") == "1" and not (HAVE_MCAP and IN_NETNS):
    raise SystemExit("test_mcap_record: FORMATION_REQUIRE_INTEROP=1 but mcap / mcap_ros2 do not import "
                     "(pip install -r tests/python/requirements.txt) or this is not inside launch_scripts/netns.sh")


def readme_topics():
    """(topic pattern, type) of README.md's "Topics" table."""
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        text = f.read()
    table = text.split("\n## Topics", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `([^`]+)` \| ([\w/]+) \|", table, re.M)
    assert len(rows) >= 15, rows
    return rows


def expected_topics():
    """topic → type, the README table expanded for the formation's agents."""
    with open(FORMATION, encoding="utf-8") as f:
        doc = yaml.safe_load(f)["formation"]
    ids = [a["id"] for a in doc["agents"]]
    leaders = list(doc["leaders"])
    followers = [k for k in ids if k not in leaders]
    out = {}
    for pattern, ty in readme_topics():
        if "/_action/" in pattern:  # an action's topics: not recorded yet (docs/DESIGN.md, "Recording (MCAP)")
            continue
        if "<k>" not in pattern:
            out[pattern] = ty
            continue
        who = ids
        if pattern.endswith("/gps"):
            who = leaders
        elif pattern.endswith("/relative") or pattern.endswith("/sweep/beta"):
            who = followers
        for k in who:
            out[pattern.replace("<k>", str(k))] = ty
    return out, leaders, followers


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


@unittest.skipUnless(HAVE_MCAP and IN_NETNS, "needs mcap + mcap-ros2-support, inside launch_scripts/netns.sh")
class McapRecord(kept_output.KeptOutput, unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = kept_output.scratch_dir(cls, "mcap_record_")
        cls.mcap = os.path.join(cls.out, "run.mcap")
        script = os.path.join(ROOT, "launch_scripts", "run_example.sh")
        with open(os.path.join(cls.out, "run_example.out"), "w") as log:
            rc = subprocess.run(["bash", script, "--mode", "lockstep", "--duration", str(DURATION), "--rate", str(RATE),
                                 "--record", cls.mcap, "--out", cls.out, "--no-build", "--quiet"],
                                stdout=log, stderr=subprocess.STDOUT, cwd=ROOT, timeout=600).returncode
        with open(os.path.join(cls.out, "run_example.out")) as f:
            cls.run_log = f.read()
        if rc != 0:
            raise AssertionError(f"run_example.sh --record failed ({rc}):\n{cls.run_log[-3000:]}")
        with open(os.path.join(cls.out, "summary.json")) as f:
            cls.summary = json.load(f)
        with open(cls.mcap, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            cls.header = reader.get_header()
            cls.file_summary = reader.get_summary()
            cls.states, cls.decoded = [], {}
            for _schema, channel, message, ros in reader.iter_decoded_messages():
                cls.decoded[channel.topic] = cls.decoded.get(channel.topic, 0) + 1
                if channel.topic == "/formation/state":
                    cls.states.append((message.publish_time, ros))

    def channels(self):
        s = self.file_summary
        return {c.topic: (c, s.schemas[c.schema_id]) for c in s.channels.values()}

    def counts(self):
        s = self.file_summary
        return {s.channels[cid].topic: n for cid, n in s.statistics.channel_message_counts.items()}

    def test_every_readme_topic_with_its_type(self):
        self.assertEqual(self.header.profile, "ros2")
        want, _, _ = expected_topics()
        chans = self.channels()
        self.assertEqual(set(want) - set(chans), set(), "README topics missing from the recording")
        for topic, ty in want.items():
            channel, schema = chans[topic]
            self.assertEqual(schema.name, ty, topic)
            self.assertEqual(schema.encoding, "ros2msg", topic)
            self.assertEqual(channel.message_encoding, "cdr", topic)
        # every message decodes with its schema (mcap_ros2 parses the ros2msg text, reads the CDR)
        self.assertEqual(self.decoded, {t: n for t, n in self.counts().items() if n})
        print(f"\n{len(want)} topics, {self.file_summary.statistics.message_count} messages in {self.mcap}, "
              "every one decoded")

    def test_counts_equal_the_worlds(self):
        s = self.summary
        ticks = DURATION * RATE + 1
        self.assertEqual(s["steps_recorded"], ticks, "every tick recorded")
        self.assertEqual(s["step_timeouts"], 0)
        every = max(1, round(s["rate"] / STATE_RATE))
        states = len(range(0, s["steps_recorded"], every))
        _, leaders, followers = expected_topics()
        want = {"/clock": CLOCK_PREAMBLE + ticks, "/formation/state": states, "/formation/markers": states}
        want.update({f"/agent_{k}/gps": ticks for k in leaders})
        want.update({f"/agent_{k}/relative": ticks for k in followers})
        got = self.counts()
        self.assertEqual({t: got.get(t, 0) for t in want}, want)
        # the agents: one stamped command each tick at least; the planner: its latched maneuver
        for k in leaders + followers:
            self.assertGreaterEqual(got.get(f"/agent_{k}/cmd_vel_stamped", 0), ticks, k)
        self.assertGreater(got.get("/formation/maneuver", 0), 0)
        self.assertGreater(got.get("/rosout", 0), 0)
        print(f"\ncounts: /clock {got['/clock']}, /formation/state {got['/formation/state']}, "
              f"gps {[got[f'/agent_{k}/gps'] for k in leaders]}, relative {[got[f'/agent_{k}/relative'] for k in followers]}")

    def test_state_equals_trajectory_csv(self):
        with open(os.path.join(self.out, "trajectory.csv")) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), self.summary["steps_recorded"])
        self.assertGreater(len(self.states), 0)
        worst = 0.0
        for publish_time, m in self.states:
            row = rows[m.step]
            t = float(row["t"])
            stamp = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            self.assertLessEqual(abs(stamp - t), TOL, m.step)
            self.assertEqual(publish_time, m.header.stamp.sec * 10**9 + m.header.stamp.nanosec)
            for a in m.agents:
                k = a.id
                d = [a.pose.x - float(row[f"x{k}"]), a.pose.y - float(row[f"y{k}"]),
                     wrap(a.pose.theta - float(row[f"phi{k}"])),
                     a.target.x - float(row[f"x{k}_star"]), a.target.y - float(row[f"y{k}_star"]),
                     a.target.theta - float(row[f"phi{k}_star"])]
                worst = max(worst, max(abs(x) for x in d))
        self.assertLessEqual(worst, TOL)
        print(f"\n{len(self.states)} /formation/state messages = trajectory.csv rows, max difference {worst:.1e}")


if __name__ == "__main__":
    unittest.main()
