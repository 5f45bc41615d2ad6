"""ROS 2 launch file: the paper's example as separate processes (for users who have ROS 2).

    formation params config/paper_example.yaml --all --out-dir /tmp/formation_params
    ros2 launch launch_scripts/formation_example.launch.py \
        formation_file:=$PWD/config/paper_example.yaml params_dir:=/tmp/formation_params \
        bin_dir:=$PWD/target/debug mode:=realtime

Starts world_node, planner_node, one leader_node per leader and one agent_node per follower,
each agent in its namespace /agent_<k> with its own parameters file.
"""
import os
import re

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch.actions import ExecuteProcess


def _agents(params_dir):
    out = []
    for name in sorted(os.listdir(params_dir)):
        m = re.fullmatch(r"agent_(\d+)\.yaml", name)
        if not m:
            continue
        text = open(os.path.join(params_dir, name)).read()
        role = "leader" if re.search(r"role:\s*leader", text) else "follower"
        out.append((int(m.group(1)), role, os.path.join(params_dir, name)))
    return sorted(out)


def _setup(context):
    get = lambda k: LaunchConfiguration(k).perform(context)
    bin_dir, params_dir, formation = get("bin_dir"), get("params_dir"), get("formation_file")
    mode, rate = get("mode"), get("rate")
    sim = ["-p", "use_sim_time:=true"]
    actions = [
        ExecuteProcess(cmd=[os.path.join(bin_dir, "world_node"), "--ros-args", "-r", "__node:=world_node",
                            "-p", f"formation_file:={formation}", "-p", f"mode:={mode}", "-p", f"rate:={rate}",
                            "-p", f"out_dir:={get('out_dir')}"], output="screen", name="world_node"),
        ExecuteProcess(cmd=[os.path.join(bin_dir, "planner_node"), "--ros-args", "-r", "__node:=planner_node",
                            "-p", f"formation_file:={formation}", "-p", f"publish_rate:={rate}"] + sim,
                       output="screen", name="planner_node"),
    ]
    for k, role, path in _agents(params_dir):
        exe = "leader_node" if role == "leader" else "agent_node"
        extra = ["-p", f"sync_maneuver:={'true' if mode == 'lockstep' else 'false'}"] if role == "leader" else []
        actions.append(ExecuteProcess(
            cmd=[os.path.join(bin_dir, exe), "--ros-args", "-r", f"__node:={exe}", "-r", f"__ns:=/agent_{k}",
                 "--params-file", path] + sim + extra,
            output="screen", name=f"{exe}_{k}"))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("formation_file", description="formation YAML (config/paper_example.yaml)"),
        DeclareLaunchArgument("params_dir", description="output of `formation params FILE --all --out-dir DIR`"),
        DeclareLaunchArgument("bin_dir", default_value=os.path.join(os.getcwd(), "target", "debug")),
        DeclareLaunchArgument("mode", default_value="realtime"),
        DeclareLaunchArgument("rate", default_value="100.0"),
        DeclareLaunchArgument("out_dir", default_value="/tmp/formation_out"),
        OpaqueFunction(function=_setup),
    ])
