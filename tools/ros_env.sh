# tools/ros_env.sh — source me: the environment that rclpy (Fast DDS) and the formation_msgs built by
# tools/setup_ros.sh need, for ROS 2 Jazzy installed from PyPI wheels into .venv.
#   . tools/ros_env.sh                  # venv underlay + .ros/install/formation_msgs (+ the node
#                                       # packages of tools/setup_colcon.sh, when built)
#   . tools/ros_env.sh --underlay-only  # only the venv (what colcon needs to build formation_msgs)
# The wheels install every package's share/, lib/, include/ into the venv, so the venv is the
# underlay prefix: AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH name it.
_fr_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_fr_venv="$_fr_root/.venv"
_fr_pkg="$_fr_root/.ros/install/formation_msgs"
_fr_pyver=$("$_fr_venv/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || echo 3.11)
export VIRTUAL_ENV="$_fr_venv"
case ":$PATH:" in *":$_fr_venv/bin:"*) ;; *) export PATH="$_fr_venv/bin:$PATH" ;; esac
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export AMENT_PREFIX_PATH="$_fr_venv" CMAKE_PREFIX_PATH="$_fr_venv"
export LD_LIBRARY_PATH="$_fr_venv/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
if [ "${1:-}" != "--underlay-only" ]; then
  export AMENT_PREFIX_PATH="$_fr_pkg:$_fr_venv" CMAKE_PREFIX_PATH="$_fr_pkg:$_fr_venv"
  export LD_LIBRARY_PATH="$_fr_pkg/lib:$LD_LIBRARY_PATH"
  export PYTHONPATH="$_fr_pkg/lib/python$_fr_pyver/site-packages${PYTHONPATH:+:$PYTHONPATH}"
  # the node packages colcon built (tools/setup_colcon.sh: .ros/install/<pkg>, one prefix each, as
  # install/setup.bash adds them), so that the ament index (`ros2 run`'s lookup) finds them
  for _fr_p in "$_fr_root"/.ros/install/*/; do
    _fr_n=$(basename "$_fr_p")
    if [ "$_fr_n" != formation_msgs ] && [ -e "$_fr_p/share/ament_index/resource_index/packages/$_fr_n" ]; then
      export AMENT_PREFIX_PATH="${_fr_p%/}:$AMENT_PREFIX_PATH"
    fi
  done
fi
unset _fr_root _fr_venv _fr_pkg _fr_pyver _fr_p _fr_n
