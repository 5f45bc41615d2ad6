#!/usr/bin/env bash
# tools/setup_colcon.sh — `colcon build` of the repository into .ros/ (build/, install/, log/, beside
# tools/setup_ros.sh's formation_msgs), as a ROS 2 user builds a workspace: formation_msgs
# (ament_cmake, msgs/) and the five node packages (ament_cargo: agent_node, leader_node,
# planner_node, world_node, formation_cli; a package.xml beside each Cargo.toml), with the ROS 2
# Rust toolchain: colcon-cargo + colcon-ros-cargo and cargo-ament-build (PyPI, pinned in
# tests/python/requirements-ros.txt; tools/setup_ros.sh installs them). colcon finds the packages
# through the root Cargo.toml's [workspace] members (colcon-cargo).
#
# Each node package is installed into .ros/install/<pkg>: its executable in lib/<pkg>/ (where
# `ros2 run <pkg> <exe>` looks), the ament index marker share/ament_index/resource_index/packages/<pkg>,
# share/<pkg>/package.xml; planner_node also share/planner_node/formation_example.launch.py and
# share/planner_node/config/ (its Cargo.toml: [package.metadata.ros] install_to_share), where
# `ros2 launch planner_node formation_example.launch.py` finds them. `. tools/ros_env.sh` puts
# the packages on AMENT_PREFIX_PATH.
#
# One compilation for everything: colcon-ros-cargo gives each package its own
# `--target-dir .ros/build/<pkg>` (where cargo-ament-build picks the executables up), which alone
# would compile the dependency tree once per package. Here
#   * CARGO_BUILD_BUILD_DIR (cargo's build.build-dir, the intermediate artifacts) is the
#     repository's cargo target directory (${CARGO_TARGET_DIR:-target}), shared by the five builds
#     and with the cargo workflow; only the final artifacts land in .ros/build/<pkg>/debug/;
#   * --cargo-args --workspace --all-targets: every package's build is the one
#     `cargo build --workspace --all-targets` does (tools/test.sh's build stage), the same
#     features, so the same compiled units: after that stage this costs seconds (no compilation),
#     and the installed executables are the binaries that build linked. (A plain per-package
#     `colcon build` resolves features per package: other units, compiled again; see README.md.)
#   * --packages-up-to the five: formation_msgs and the node packages; the library crates
#     (formation_core, formation_node, formation_tests), which plain `colcon build` also finds and
#     builds as cargo packages, are compiled as part of the nodes anyway.
# The cargo workflow (target/debug/<exe>) is untouched. Profile: dev (the debug build).
#
#   tools/setup_colcon.sh     # build / rebuild what changed (tools/test.sh runs it after its build)
# Needs tools/setup_ros.sh first (the venv: colcon, the Rust plugins, cmake; formation_msgs' build).
# Needs the registries (cargo may fetch crates): run it outside any network namespace.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
ws="$root/.ros"
# cargo-ament-build: PyPI wheel (a dependency of colcon-ros-cargo, pinned in requirements-ros.txt);
# when that binary cannot run here, the same version from crates.io into .ros/cargo.
cab_version=0.1.11
NODE_PACKAGES=(agent_node leader_node planner_node world_node formation_cli)
say() { echo "setup_colcon: $*"; }
die() { echo "setup_colcon: $*" >&2; exit 1; }

[ "${FORMATION_NETNS:-}" = 1 ] && die "run me outside the private network namespace (cargo may need the registry)"
[ -x "$venv/bin/colcon" ] || die "no colcon in $venv (run tools/setup_ros.sh)"
"$venv/bin/python" -c "import colcon_cargo, colcon_ros_cargo" 2>/dev/null \
  || die "colcon-cargo / colcon-ros-cargo missing from $venv (run tools/setup_ros.sh: tests/python/requirements-ros.txt)"
command -v cargo >/dev/null 2>&1 || die "cargo not found (https://rustup.rs)"

# the underlay only (the venv): colcon adds formation_msgs' prefix for its dependents itself
# shellcheck source=/dev/null
. "$root/tools/ros_env.sh" --underlay-only
if ! cargo ament-build --help >/dev/null 2>&1 || [ "${FORMATION_CARGO_AMENT_BUILD_FROM_CRATES:-}" = 1 ]; then
  if [ ! -x "$ws/cargo/bin/cargo-ament-build" ]; then
    say "cargo install --locked cargo-ament-build@$cab_version --root .ros/cargo"
    cargo install -q --locked "cargo-ament-build@$cab_version" --root "$ws/cargo"
  fi
  export PATH="$ws/cargo/bin:$PATH"
fi
cargo ament-build --help >/dev/null 2>&1 || die "'cargo ament-build' does not run"

export CARGO_BUILD_BUILD_DIR="${CARGO_BUILD_BUILD_DIR:-${CARGO_TARGET_DIR:-$root/target}}"
mkdir -p "$ws"
say "colcon build --packages-up-to ${NODE_PACKAGES[*]} (from the repository, into .ros/; cargo build dir $CARGO_BUILD_BUILD_DIR)"
t0=$(date +%s.%N)
# From .ros/ with --base-paths the repository root: colcon-ros-cargo writes .cargo/config.toml
# ([patch.crates-io] for the Rust packages it finds installed) into colcon's working directory,
# which must not be the repository's, where every cargo command would read it. The cmake
# arguments are those of tools/setup_ros.sh's build, so formation_msgs stays up to date.
if ! (cd "$ws" && colcon --log-base log build --base-paths "$root" \
        --build-base build --install-base install --packages-up-to "${NODE_PACKAGES[@]}" \
        --cmake-args -DBUILD_TESTING=OFF "-DPython3_EXECUTABLE=$venv/bin/python" \
        --cargo-args " --workspace" " --all-targets" \
        > "$ws/colcon_build_nodes.log" 2>&1); then
  grep -v '^{"packages"' "$ws/colcon_build_nodes.log" | tail -n 60 >&2
  die "colcon build failed (full log: .ros/colcon_build_nodes.log, .ros/log/latest_build/)"
fi
t1=$(date +%s.%N)
say "built in $(python3 -c "print(f'{$t1 - $t0:.1f}')") s ($(grep -c '^Finished <<<' "$ws/colcon_build_nodes.log") packages; log: .ros/colcon_build_nodes.log)"
for pe in agent_node/agent_node leader_node/leader_node planner_node/planner_node world_node/world_node \
          formation_cli/formation; do
  pkg=${pe%/*}
  [ -e "$ws/install/$pkg/share/ament_index/resource_index/packages/$pkg" ] || die "$pkg is not in the ament index after the build"
  [ -x "$ws/install/$pkg/lib/$pe" ] || die "missing executable .ros/install/$pkg/lib/$pe after the build"
done
