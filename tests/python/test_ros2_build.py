"""Real ROS 2 Jazzy from PyPI wheels, without DDS traffic (runs outside any network namespace, as
colcon must): `colcon build --packages-select formation_msgs` from the repository's msgs/, the
generated classes against the .msg files, and monitor/ros_io.dict_to_ros.

    bash -c '. tools/ros_env.sh && python -m unittest -v tests/python/test_ros2_build.py'
"""
import os
import subprocess
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

try:
    import rclpy  # noqa: F401
    import formation_msgs.msg  # noqa: F401
    HAVE_ROS = True
except ImportError:
    HAVE_ROS = False

if os.environ.get("FORMATION_REQUIRE_INTEROP") == "1" and not HAVE_ROS:
    raise SystemExit("test_ros2_build: FORMATION_REQUIRE_INTEROP=1 but rclpy/formation_msgs do not import "
                     "(run tools/setup_ros.sh, . tools/ros_env.sh)")


def msg_fields(path):
    """Field names of a .msg file, in order (constants and comments skipped)."""
    names = []
    with open(path, encoding="utf-8") as f:
        lines = f.readlines()
    for line in lines:
        parts = line.split("#", 1)[0].split()
        if len(parts) < 2 or "=" in " ".join(parts[1:]):
            continue  # blank, comment or constant (NAME=value)
        names.append(parts[1])
    return names


class ColconBuild(unittest.TestCase):
    """`colcon build --packages-select formation_msgs` from msgs/ with the Jazzy wheels."""

    @unittest.skipUnless(HAVE_ROS, "needs . tools/ros_env.sh (tools/setup_ros.sh)")
    def test_colcon_build_from_msgs_succeeds_and_matches_the_msg_files(self):
        ws = os.path.join(ROOT, ".ros")
        env = dict(os.environ)
        venv = os.path.join(ROOT, ".venv")
        env["AMENT_PREFIX_PATH"] = env["CMAKE_PREFIX_PATH"] = venv  # the underlay only, as for a user's build
        r = subprocess.run(
            ["colcon", "--log-base", "log", "build", "--base-paths", os.path.join(ROOT, "msgs"), "--packages-select",
             "formation_msgs", "--build-base", "build", "--install-base", "install",
             "--cmake-args", "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={venv}/bin/python"],
            cwd=ws, env=env, capture_output=True, text=True, timeout=600)
        self.assertEqual(r.returncode, 0, f"colcon build failed:\n{r.stdout[-3000:]}\n{r.stderr[-2000:]}")
        self.assertIn("Finished <<< formation_msgs", r.stdout)
        import importlib
        mod = importlib.import_module("formation_msgs.msg")
        msg_dir = os.path.join(ROOT, "msgs", "msg")
        files = sorted(f for f in os.listdir(msg_dir) if f.endswith(".msg"))
        self.assertGreaterEqual(len(files), 10)
        for f in files:
            cls = getattr(mod, f[:-4])
            self.assertEqual(list(cls.get_fields_and_field_types()), msg_fields(os.path.join(msg_dir, f)), f)


@unittest.skipUnless(HAVE_ROS, "needs . tools/ros_env.sh (tools/setup_ros.sh)")
class DictToRos(unittest.TestCase):
    """monitor/ros_io.dict_to_ros (what rosidl_runtime_py's set_message_fields does; not in the wheels)."""

    def test_nested_messages_and_numbers(self):
        sys.path.insert(0, os.path.join(ROOT, "monitor"))
        from ros_io import _ros_to_dict, dict_to_ros
        from formation_msgs.msg import ManeuverGoal, Mission
        g = dict_to_ros(ManeuverGoal, {"s": [1, 2, 1], "tau": [5, 0, 0.5], "duration": 4})
        self.assertEqual(_ros_to_dict(g), {"s": [1.0, 2.0, 1.0], "tau": [5.0, 0.0, 0.5], "duration": 4.0})
        m = dict_to_ros(Mission, {"interpolation": "pchip", "waypoints": [
            {"t": 0, "s": [1, 1, 1], "tau": [0, 0, 0]}, {"t": 2.5, "s": [2, 1, 1], "tau": [1, 0, 0]}]})
        self.assertEqual(m.interpolation, "pchip")
        self.assertEqual([w.t for w in m.waypoints], [0.0, 2.5])
        self.assertEqual(list(m.waypoints[1].s), [2.0, 1.0, 1.0])

    def test_errors_name_the_field(self):
        sys.path.insert(0, os.path.join(ROOT, "monitor"))
        from ros_io import BackendError, dict_to_ros
        from formation_msgs.msg import ManeuverGoal, Mission
        for bad, where in (({"s": [1, 2]}, "ManeuverGoal.s: needs exactly 3 values"),
                           ({"speed": 1}, "no field(s) ['speed']"),
                           ({"duration": "soon"}, "ManeuverGoal.duration: 'soon' is not a double")):
            with self.assertRaises(BackendError) as cm:
                dict_to_ros(ManeuverGoal, bad)
            self.assertIn(where, str(cm.exception))
        with self.assertRaises(BackendError) as cm:
            dict_to_ros(Mission, {"waypoints": [{"t": 0, "s": [1, 1, 1], "tau": [0, 0]}]})
        self.assertIn("Mission.waypoints[0].tau: needs exactly 3 values", str(cm.exception))


if __name__ == "__main__":
    unittest.main()
