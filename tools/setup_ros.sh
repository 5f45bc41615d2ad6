#!/usr/bin/env bash
# tools/setup_ros.sh — real ROS 2 Jazzy in the repo venv, as a ROS 2 user would set it up:
#   1. pip-installs tests/python/requirements-ros.txt into .venv (rclpy on Fast DDS, the message
#      packages, the rosidl/ament_cmake toolchain, colcon, PyYAML; all PyPI wheels);
#   2. rewrites the build-container include paths that the wheels' exported CMake files keep
#      (/opt/python/cp311-cp311/...) to this interpreter's and numpy's;
#   3. `colcon build --packages-select formation_msgs` from the repository's msgs/ into .ros/
#      (build/, install/, log/), with cmake from PyPI (the `cmake` wheel, in .venv) and a C/C++
#      compiler and make from the system.
#   (the Rust node packages: tools/setup_colcon.sh, `colcon build` of the repository into the same
#   .ros/ with colcon-cargo, colcon-ros-cargo and cargo-ament-build, which step 1 installs)
# Warm runs cost seconds: pip is skipped when every pin is installed, and colcon/cmake rebuild only
# what changed (a no-op build is a few seconds).
#   tools/setup_ros.sh            # set up / rebuild what changed
#   . tools/ros_env.sh            # then: the environment for rclpy + formation_msgs
# Needs: python3.11 (the wheels are cp311), gcc/g++, make (cmake comes from PyPI). Needs the registries
# (pip): run it outside any network namespace.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
req="$root/tests/python/requirements-ros.txt"
ws="$root/.ros"
say() { echo "setup_ros: $*"; }
die() { echo "setup_ros: $*" >&2; exit 1; }

[ "${FORMATION_NETNS:-}" = 1 ] && die "run me outside the private network namespace (pip needs the registry)"
for tool in make gcc g++; do
  command -v "$tool" >/dev/null 2>&1 || die "'$tool' not found (Debian/Ubuntu: apt-get install g++ make)"
done
[ -x "$venv/bin/python" ] || FORMATION_NO_ROS=1 bash "$root/tools/setup_python.sh"
pyver=$("$venv/bin/python" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
[ "$pyver" = 3.11 ] || die "the ROS 2 Jazzy wheels are built for CPython 3.11; .venv has Python $pyver (recreate it: rm -rf .venv; PYTHON=python3.11 tools/setup_python.sh)"

# 1. wheels (fast path: every pin already installed)
if "$venv/bin/python" "$root/tools/pins_satisfied.py" "$req"; then
  say "ROS 2 wheels up to date"
else
  say "installing $req"
  "$venv/bin/python" -m pip install --disable-pip-version-check -q -r "$req"
fi

# cmake is the venv's own (PyPI wheel), never a system one that happens to be on PATH
[ -x "$venv/bin/cmake" ] || die "cmake missing from $venv/bin after the pip install (tests/python/requirements-ros.txt pins it)"

# 2. the wheels' exported CMake files name the build container's Python/numpy include dirs
"$venv/bin/python" - "$venv" <<'PY'
import glob, os, re, sys, sysconfig
import numpy
venv = sys.argv[1]
py_inc, np_inc = sysconfig.get_paths()["include"], numpy.get_include()
pat = re.compile(r"/opt/python/cp311-cp311/(include/python3\.11|lib/python3\.11/site-packages/numpy/_core/include)")
fixed = 0
for f in glob.glob(os.path.join(venv, "share", "*", "cmake", "*.cmake")):
    with open(f, encoding="utf-8") as fh:
        text = fh.read()
    if "/opt/python/" not in text:
        continue
    new = pat.sub(lambda m: py_inc if m.group(1).startswith("include") else np_inc, text)
    if "/opt/python/" in new:
        sys.exit(f"setup_ros: {f} still names /opt/python/ after the rewrite; look at it")
    with open(f, "w", encoding="utf-8") as fh:
        fh.write(new)
    fixed += 1
if fixed:
    print(f"setup_ros: rewrote the Python/numpy include paths in {fixed} exported CMake files")
PY

# 3. formation_msgs with colcon, from msgs/ (colcon and cmake skip what is up to date)
mkdir -p "$ws"
# shellcheck source=/dev/null
. "$root/tools/ros_env.sh" --underlay-only
say "colcon build --packages-select formation_msgs (from msgs/, into .ros/)"
t0=$(date +%s.%N)
if ! (cd "$ws" && colcon --log-base log build --base-paths "$root/msgs" --packages-select formation_msgs \
        --build-base build --install-base install \
        --cmake-args -DBUILD_TESTING=OFF "-DPython3_EXECUTABLE=$venv/bin/python" \
        > "$ws/colcon_build.log" 2>&1); then
  tail -n 40 "$ws/colcon_build.log" >&2
  die "colcon build of formation_msgs failed (full log: .ros/colcon_build.log, .ros/log/latest_build/)"
fi
t1=$(date +%s.%N)
say "formation_msgs built in $(python3 -c "print(f'{$t1 - $t0:.1f}')") s (log: .ros/colcon_build.log)"
. "$root/tools/ros_env.sh"
"$venv/bin/python" -c "import rclpy, formation_msgs.msg, yaml; formation_msgs.msg.ManeuverGoal" \
  || die "import of rclpy / formation_msgs failed after the build"
