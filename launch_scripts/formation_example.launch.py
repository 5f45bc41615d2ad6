"""ROS 2 launch file: the paper's example as separate processes (for users who have ROS 2).

From the colcon-built packages (tools/setup_colcon.sh installs this file as
share/planner_node/formation_example.launch.py; `. tools/ros_env.sh` or
`. .ros/install/setup.bash`):

    ros2 launch planner_node formation_example.launch.py mode:=realtime

Every executable is then the one `ros2 run <package> <executable>` starts (the ament index:
get_package_prefix(package)/lib/<package>/<executable>), formation_file defaults to the installed
share/planner_node/config/paper_example.yaml, and the per-agent parameter files are written by the
installed `formation params FILE --all` into out_dir/params unless params_dir is given.
From the source tree with cargo-built executables, as before:

    formation params config/paper_example.yaml --all --out-dir /tmp/formation_params
    ros2 launch launch_scripts/formation_example.launch.py \
        formation_file:=$PWD/config/paper_example.yaml params_dir:=/tmp/formation_params \
        bin_dir:=$PWD/target/debug mode:=realtime

Starts world_node, planner_node, one leader_node per leader and one agent_node per follower,
each agent in its namespace /agent_<k> with its own parameters file.
"""
import os
import re
import subprocess

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch.actions import ExecuteProcess

# executable -> the package that installs it (lib/<package>/<executable>)
PACKAGES = {"world_node": "world_node", "planner_node": "planner_node", "leader_node": "leader_node",
            "agent_node": "agent_node", "formation": "formation_cli"}


def executable(bin_dir, exe):
    """bin_dir/exe if bin_dir is given, else where `ros2 run PACKAGE exe` finds it (the ament index)."""
    if bin_dir:
        return os.path.join(bin_dir, exe)
    from ament_index_python.packages import get_package_prefix
    pkg = PACKAGES[exe]
    return os.path.join(get_package_prefix(pkg), "lib", pkg, exe)


def default_formation_file():
    """The installed share/planner_node/config/paper_example.yaml, else the source tree's."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory("planner_node"), "config", "paper_example.yaml")
        if os.path.isfile(path):
            return path
    except Exception:  # not installed (ament_index_python missing or package not found)
        pass
    return os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "config", "paper_example.yaml")


def _agents(params_dir):
    out = []
    for name in sorted(os.listdir(params_dir)):
        m = re.fullmatch(r"agent_(\d+)\.yaml", name)
        if not m:
            continue
        with open(os.path.join(params_dir, name), encoding="utf-8") as f:
            text = f.read()
        role = "leader" if re.search(r"role:\s*leader", text) else "follower"
        out.append((int(m.group(1)), role, os.path.join(params_dir, name)))
    return sorted(out)


def _setup(context):
    get = lambda k: LaunchConfiguration(k).perform(context)
    bin_dir, params_dir, formation = get("bin_dir"), get("params_dir"), get("formation_file")
    formation = formation or default_formation_file()
    mode, rate = get("mode"), get("rate")
    if not params_dir:
        params_dir = os.path.join(get("out_dir"), "params")
        os.makedirs(params_dir, exist_ok=True)
        subprocess.run([executable(bin_dir, "formation"), "params", formation, "--all", "--out-dir", params_dir],
                       check=True, stdout=subprocess.DEVNULL)
    sim = ["-p", "use_sim_time:=true"]
    actions = [
        ExecuteProcess(cmd=[executable(bin_dir, "world_node"), "--ros-args", "-r", "__node:=world_node",
                            "-p", f"formation_file:={formation}", "-p", f"mode:={mode}", "-p", f"rate:={rate}",
                            "-p", f"out_dir:={get('out_dir')}"], output="screen", name="world_node"),
        ExecuteProcess(cmd=[executable(bin_dir, "planner_node"), "--ros-args", "-r", "__node:=planner_node",
                            "-p", f"formation_file:={formation}", "-p", f"publish_rate:={rate}"] + sim,
                       output="screen", name="planner_node"),
    ]
    for k, role, path in _agents(params_dir):
        exe = "leader_node" if role == "leader" else "agent_node"
        extra = ["-p", f"sync_maneuver:={'true' if mode == 'lockstep' else 'false'}"] if role == "leader" else []
        actions.append(ExecuteProcess(
            cmd=[executable(bin_dir, exe), "--ros-args", "-r", f"__node:={exe}", "-r", f"__ns:=/agent_{k}",
                 "--params-file", path] + sim + extra,
            output="screen", name=f"{exe}_{k}"))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("formation_file", default_value="",
                              description="formation YAML (default: the installed config/paper_example.yaml)"),
        DeclareLaunchArgument("params_dir", default_value="",
                              description="output of `formation params FILE --all --out-dir DIR` "
                                          "(default: written into out_dir/params)"),
        DeclareLaunchArgument("bin_dir", default_value="",
                              description="directory of the executables (default: the ament index, as ros2 run)"),
        DeclareLaunchArgument("mode", default_value="realtime"),
        DeclareLaunchArgument("rate", default_value="100.0"),
        DeclareLaunchArgument("out_dir", default_value="/tmp/formation_out"),
        OpaqueFunction(function=_setup),
    ])
