"""The node packages as ROS 2 tools see them after `colcon build` of the repository
(tools/setup_colcon.sh, run by tools/setup_ros.sh outside any network namespace: .ros/install/):

* the ament index resolves every node, as `ros2 run PACKAGE EXECUTABLE` does (ros2run's
  get_executable_path: get_package_prefix(PACKAGE)/lib/PACKAGE/, the executable file named
  EXECUTABLE there), to the executable colcon installed in .ros/install/PACKAGE, identical to
  the one cargo built for it;
* the launch file resolves through the installed share directory as `ros2 launch planner_node
  formation_example.launch.py` finds it (a recursive search of get_package_share_directory), and,
  evaluated with stand-ins for the `launch` API (not on PyPI for Jazzy), starts those executables;
* the paper example started from the ament-resolved executables (run_example.sh --installed) in
  lockstep equals the centralized reference of the installed `formation simulate`: every value of
  trajectory.csv to 1e-9 relative (as tests/tests/generated.rs compares the whole run) and the
  summary's errors to 1e-9 relative (as tests/tests/system.rs).

ros2cli (`ros2 run`) and launch are not on PyPI for Jazzy; ament_index_python is
(ros-jazzy-ament-index-python). DDS traffic: run inside the private network namespace:

    launch_scripts/netns.sh bash -c '. tools/ros_env.sh && exec python -m unittest -v tests/python/test_colcon_nodes.py'

Under FORMATION_REQUIRE_ROS=1 (tools/test.sh) a missing piece fails the tests instead of skipping them.
"""
import filecmp
import glob
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import types
import unittest
from unittest import mock

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
INSTALL = os.path.join(ROOT, ".ros", "install")
BUILD = os.path.join(ROOT, ".ros", "build")
REQUIRE = os.environ.get("FORMATION_REQUIRE_ROS") == "1"
# (package, executable): what `ros2 run` is given
NODES = [("world_node", "world_node"), ("planner_node", "planner_node"), ("leader_node", "leader_node"),
         ("agent_node", "agent_node"), ("formation_cli", "formation")]
LAUNCH_PACKAGE, LAUNCH_FILE = "planner_node", "formation_example.launch.py"

try:
    from ament_index_python.packages import (PackageNotFoundError, get_package_prefix,
                                             get_package_share_directory, get_packages_with_prefixes)
    HAVE_AMENT = True
except ImportError:
    HAVE_AMENT = False


def missing():
    """Why the tests cannot run here, or None."""
    if not HAVE_AMENT:
        return "ament_index_python does not import (tools/setup_ros.sh; . tools/ros_env.sh)"
    for pkg, exe in NODES:
        if not os.path.exists(os.path.join(INSTALL, pkg, "share", "ament_index", "resource_index", "packages", pkg)):
            return f"{pkg} is not installed in .ros/install (tools/setup_colcon.sh, outside the namespace)"
    return None


def setUpModule():
    why = missing()
    if why is None:
        return
    if REQUIRE:
        raise RuntimeError(f"test_colcon_nodes: FORMATION_REQUIRE_ROS=1 but {why}")
    raise unittest.SkipTest(why)


def ros2_run_executable(package, executable):
    """The file `ros2 run package executable` starts (ros2run.api.get_executable_path, ros2cli 0.32:
    every executable file under get_package_prefix(package)/lib/package, dot-directories skipped,
    whose name is `executable`; none or several is an error)."""
    base = os.path.join(get_package_prefix(package), "lib", package)
    found = []
    for dirpath, dirnames, filenames in os.walk(base):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        for name in sorted(filenames):
            path = os.path.join(dirpath, name)
            if name == executable and os.access(path, os.X_OK):
                found.append(path)
    if len(found) != 1:
        raise AssertionError(f"ros2 run {package} {executable}: {len(found)} executables under {base}: {found}")
    return found[0]


def read_csv(path):
    with open(path, encoding="utf-8") as f:
        lines = [l for l in f.read().splitlines() if l.strip()]
    return lines[0], [[float(x) for x in l.split(",")] for l in lines[1:]]


def rel_diff(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


def load_launch_file(path):
    """The launch file's module, with minimal stand-ins for the `launch` API it imports:
    LaunchDescription is the list of its entities, LaunchConfiguration.perform reads the context
    (a dict name -> value), ExecuteProcess keeps its cmd."""
    launch = types.ModuleType("launch")
    actions = types.ModuleType("launch.actions")
    substitutions = types.ModuleType("launch.substitutions")
    launch.LaunchDescription = list

    class DeclareLaunchArgument:
        def __init__(self, name, default_value=None, description=None):
            self.name, self.default_value = name, default_value

    class OpaqueFunction:
        def __init__(self, function):
            self.function = function

    class ExecuteProcess:
        def __init__(self, cmd, **kwargs):
            self.cmd, self.kwargs = cmd, kwargs

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context[self.name]

    actions.DeclareLaunchArgument, actions.OpaqueFunction, actions.ExecuteProcess = (
        DeclareLaunchArgument, OpaqueFunction, ExecuteProcess)
    substitutions.LaunchConfiguration = LaunchConfiguration
    launch.actions, launch.substitutions = actions, substitutions
    with mock.patch.dict(sys.modules, {"launch": launch, "launch.actions": actions,
                                       "launch.substitutions": substitutions}):
        spec = importlib.util.spec_from_file_location("formation_example_launch", path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        description = module.generate_launch_description()
    return module, description, DeclareLaunchArgument, OpaqueFunction


class AmentIndex(unittest.TestCase):
    """`ros2 run`'s resolution and `ros2 launch`'s, with ament_index_python."""

    def test_every_node_resolves_to_its_executable_in_install(self):
        indexed = get_packages_with_prefixes()
        for pkg, exe in NODES:
            with self.subTest(package=pkg):
                want_prefix = os.path.join(INSTALL, pkg)
                self.assertIn(pkg, indexed, "not in the ament index (AMENT_PREFIX_PATH)")
                self.assertEqual(os.path.realpath(get_package_prefix(pkg)), os.path.realpath(want_prefix))
                path = ros2_run_executable(pkg, exe)
                self.assertEqual(os.path.realpath(path), os.path.realpath(os.path.join(want_prefix, "lib", pkg, exe)))
                self.assertTrue(os.path.isfile(path) and os.access(path, os.X_OK), path)
                # the very file cargo built for this package (colcon-ros-cargo: --target-dir .ros/build/<pkg>)
                built = os.path.join(BUILD, pkg, "debug", exe)
                self.assertTrue(filecmp.cmp(path, built, shallow=False), f"{path} differs from {built}")
                from catkin_pkg.package import parse_package
                manifest = parse_package(os.path.join(get_package_share_directory(pkg), "package.xml"))
                self.assertEqual((manifest.name, manifest.get_build_type()), (pkg, "ament_cargo"))
        r = subprocess.run([ros2_run_executable("formation_cli", "formation"), "--help"],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("simulate", r.stdout)

    def test_launch_file_resolves_through_the_share_directory_and_starts_the_installed_nodes(self):
        share = get_package_share_directory(LAUNCH_PACKAGE)
        self.assertEqual(os.path.realpath(share), os.path.realpath(os.path.join(INSTALL, LAUNCH_PACKAGE, "share",
                                                                               LAUNCH_PACKAGE)))
        # ros2launch.api.get_share_file_path_from_package: the file anywhere under the share directory
        found = glob.glob(os.path.join(share, "**", LAUNCH_FILE), recursive=True)
        self.assertEqual(len(found), 1, found)
        self.assertTrue(filecmp.cmp(found[0], os.path.join(ROOT, "launch_scripts", LAUNCH_FILE), shallow=False),
                        "the installed launch file is not the repository's (re-run tools/setup_colcon.sh)")
        installed_config = os.path.join(share, "config", "paper_example.yaml")
        self.assertTrue(filecmp.cmp(installed_config, os.path.join(ROOT, "config", "paper_example.yaml"),
                                    shallow=False))
        module, description, Declare, Opaque = load_launch_file(found[0])
        context = {e.name: e.default_value for e in description if isinstance(e, Declare)}
        (opaque,) = [e for e in description if isinstance(e, Opaque)]
        with tempfile.TemporaryDirectory(prefix="formation-launch-") as out:
            context.update(out_dir=out, mode="lockstep")
            processes = opaque.function(context)
            params = sorted(os.listdir(os.path.join(out, "params")))
        self.assertEqual(module.default_formation_file(), installed_config)
        cmds = [p.cmd for p in processes]
        exes = {os.path.basename(c[0]): c[0] for c in cmds}
        self.assertEqual(sorted(exes), ["agent_node", "leader_node", "planner_node", "world_node"])
        for exe, path in exes.items():
            self.assertEqual(path, ros2_run_executable(exe, exe))
        self.assertIn(f"formation_file:={installed_config}", cmds[0])
        # the paper example: world, planner, 2 leaders, 7 followers, one params file each agent
        self.assertEqual(len(cmds), 11)
        self.assertEqual(len([p for p in params if p.startswith("agent_")]), 9, params)


class InstalledPaperExample(unittest.TestCase):
    """The paper example (lockstep, 100 Hz, seed 7, 10 s) from the ament-resolved executables."""

    DURATION = "10"

    def test_lockstep_from_the_installed_executables_matches_the_reference(self):
        if os.environ.get("FORMATION_NETNS") != "1" and REQUIRE:
            self.fail("run inside launch_scripts/netns.sh (DDS traffic must stay in a private namespace)")
        formation = ros2_run_executable("formation_cli", "formation")
        paper = os.path.join(ROOT, "config", "paper_example.yaml")
        with tempfile.TemporaryDirectory(prefix="formation-colcon-") as d:
            ref, run = os.path.join(d, "reference"), os.path.join(d, "run")
            subprocess.run([formation, "simulate", paper, "--rate", "100", "--seed", "7", "--duration", self.DURATION,
                            "--no-plots", "--out", ref], check=True, capture_output=True, timeout=300)
            env = dict(os.environ, ROS_DOMAIN_ID="61")
            r = subprocess.run(["bash", os.path.join(ROOT, "launch_scripts", "run_example.sh"), "--installed",
                                "--mode", "lockstep", "--rate", "100", "--seed", "7", "--duration", self.DURATION,
                                "--quiet", "--out", run], env=env, capture_output=True, text=True, timeout=900)
            world = ""
            if os.path.exists(os.path.join(run, "logs", "world.log")):
                with open(os.path.join(run, "logs", "world.log"), encoding="utf-8", errors="replace") as f:
                    world = f.read()[-3000:]
            self.assertEqual(r.returncode, 0, f"run_example.sh --installed failed:\n{r.stdout[-2000:]}\n"
                                              f"{r.stderr[-3000:]}\n--- world.log ---\n{world}")
            with open(os.path.join(run, "logs", "executables.txt"), encoding="utf-8") as f:
                used = dict(line.split(" ", 1) for line in f.read().splitlines())
            for pkg, exe in NODES:
                self.assertEqual(used[exe], ros2_run_executable(pkg, exe), f"run_example.sh --installed ran {exe}")
            with open(os.path.join(ref, "summary.json"), encoding="utf-8") as f:
                want = json.load(f)
            with open(os.path.join(run, "summary.json"), encoding="utf-8") as f:
                got = json.load(f)
            hw, rows_w = read_csv(os.path.join(ref, "trajectory.csv"))
            hg, rows_g = read_csv(os.path.join(run, "trajectory.csv"))
        self.assertEqual(got.get("step_timeouts"), 0, got)
        self.assertEqual(hw, hg, "same columns")
        self.assertEqual(len(rows_w), len(rows_g), "same number of samples")
        self.assertGreaterEqual(len(rows_w), 100 * int(self.DURATION))
        cols = hw.split(",")
        worst = (0.0, 0, 0)
        for r_i, (a, b) in enumerate(zip(rows_w, rows_g)):
            self.assertEqual(len(a), len(b), f"row {r_i}")
            for c, (x, y) in enumerate(zip(a, b)):
                d = abs(x - y) / max(abs(x), 1.0)
                if d > worst[0]:
                    worst = (d, r_i, c)
        print(f"\n{len(rows_w)} samples x {len(cols)} columns: max |reference - installed run| / max(|reference|, 1)"
              f" = {worst[0]:.3e} (row {worst[1]}, column {cols[worst[2]]})", file=sys.stderr)
        self.assertLessEqual(worst[0], 1e-9, f"column {cols[worst[2]]} row {worst[1]}")
        for key in ["5", "end"]:
            a, b = got["error_at"][key], want["error_at"][key]
            self.assertLess(rel_diff(a, b), 1e-9, f"error at {key}: installed run {a:.12e}, reference {b:.12e}")


if __name__ == "__main__":
    unittest.main()
